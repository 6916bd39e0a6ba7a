//! Benchmark progress: a progress bar on a terminal, plain lines otherwise.

use crate::bench::{Progress, Totals};
use crate::results::EpisodeLine;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;

/// Chooses a bar when stdout is a terminal, plain lines otherwise; `quiet` prints nothing per episode.
pub fn progress_for_stdout(quiet: bool) -> Box<dyn Progress> {
    if quiet {
        Box::new(Quiet)
    } else if std::io::stdout().is_terminal() {
        Box::new(Bar::new())
    } else {
        Box::new(Lines)
    }
}

struct Quiet;
impl Progress for Quiet {
    fn start(&self, _: u64, _: u64) {}
    fn episode_done(&self, _: &EpisodeLine, _: &Totals) {}
    fn message(&self, text: &str) {
        eprintln!("{text}");
    }
    fn finish(&self) {}
}

struct Lines;
impl Progress for Lines {
    fn start(&self, total: u64, already_done: u64) {
        println!(
            "running {} episodes ({already_done} already done)",
            total - already_done
        );
    }
    fn episode_done(&self, l: &EpisodeLine, t: &Totals) {
        let s = &l.summary;
        println!(
            "[{}] {}: {} in {} primitives, {} replans, {:.4} USD (successes {}, cost {:.4} USD)",
            t.done,
            l.key.stem(),
            if s.success { "success" } else { "failure" },
            s.plan_length,
            s.replans,
            s.cost_usd,
            t.successes,
            t.cost_usd
        );
    }
    fn message(&self, text: &str) {
        println!("{text}");
    }
    fn finish(&self) {}
}

struct Bar(ProgressBar);
impl Bar {
    fn new() -> Self {
        let bar = ProgressBar::new(0);
        if let Ok(style) =
            ProgressStyle::with_template("{bar:30} {pos}/{len} episodes  {msg}  [{elapsed}]")
        {
            bar.set_style(style);
        }
        Bar(bar)
    }
}
impl Progress for Bar {
    fn start(&self, total: u64, already_done: u64) {
        self.0.set_length(total);
        self.0.set_position(already_done);
    }
    fn episode_done(&self, _: &EpisodeLine, t: &Totals) {
        self.0.set_position(t.done);
        self.0
            .set_message(format!("{} successes, {:.4} USD", t.successes, t.cost_usd));
    }
    fn message(&self, text: &str) {
        self.0.println(text);
    }
    fn finish(&self) {
        self.0.finish_and_clear();
    }
}
