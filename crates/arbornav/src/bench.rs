//! The benchmark: scenarios × methods × runs, episodes in parallel, results appended as they finish,
//! a cost cap, clean interruption, and resumption.

use crate::results::{EpisodeKey, EpisodeLine, LineWriter, episode_seed, read_lines};
use crate::table::{Table, aggregate};
use anyhow::{Context, Result};
use arbornav_llm::ChatModel;
use arbornav_planner::{EpisodeSummary, Method};
use arbornav_sim::Scenario;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::{Semaphore, watch};

/// What to run.
#[derive(Clone, Debug)]
pub struct BenchConfig {
    pub scenarios: Vec<Arc<Scenario>>,
    pub methods: Vec<Method>,
    pub runs: u32,
    pub seed: u64,
    /// Episodes in flight at once.
    pub jobs: usize,
    /// Stop starting episodes once the cost so far reaches this, USD.
    pub cost_cap_usd: Option<f64>,
    /// Skip episodes already in `episodes.jsonl`.
    pub resume: bool,
    pub out_dir: PathBuf,
    /// Write one MCAP file per episode under `out_dir/mcap/`.
    pub record: bool,
    /// Minimum wall time per episode (for watching a run live, and for interruption tests).
    pub pace: Option<Duration>,
    pub planner: crate::PlannerOptions,
    /// What executes the primitives (policies loaded once, shared by every episode).
    pub executor: crate::Executor,
    /// Reference labels known in advance, by scenario name (a suite's index); the others are computed with
    /// the reference planner when the table is built.
    pub references: BTreeMap<String, arbornav_sim::Reference>,
}

/// Progress reports, called from the benchmark's tasks.
pub trait Progress: Send + Sync {
    fn start(&self, total: u64, already_done: u64);
    fn episode_done(&self, line: &EpisodeLine, totals: &Totals);
    fn message(&self, text: &str);
    fn finish(&self);
}

/// Running totals.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Totals {
    pub done: u64,
    pub successes: u64,
    /// What every episode of this run cost, those that ended in an error included (their calls were
    /// billed): the number the cost cap reads.
    pub cost_usd: f64,
    /// The part of `cost_usd` spent by episodes that did not run to a result.
    pub not_run_cost_usd: f64,
}

/// How a benchmark ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Ending {
    Complete,
    Interrupted,
    CostCapReached,
}

/// The result of a benchmark.
#[derive(Clone, Debug)]
pub struct BenchOutcome {
    pub lines: Vec<EpisodeLine>,
    pub table: Table,
    pub ending: Ending,
    pub wall_time: Duration,
    /// Episodes that failed to run at all (an error, not an unsuccessful episode), with the error.
    pub errors: Vec<(EpisodeKey, String)>,
    /// Episodes skipped because `--resume` found them done.
    pub resumed: usize,
    /// The totals at the end (resumed episodes included).
    pub totals: Totals,
}

/// Results, resumption and episode seeds are keyed by a scenario's `name`: two scenarios of one name
/// would be merged into one row and share their seeds, so that is refused before anything runs.
fn check_unique_names(scenarios: &[Arc<Scenario>]) -> Result<()> {
    let mut by_name: BTreeMap<&str, &str> = BTreeMap::new();
    for sc in scenarios {
        if let Some(first) = by_name.insert(sc.name.as_str(), sc.origin.as_str()) {
            if first == sc.origin {
                anyhow::bail!("scenario `{}` ({first}) is listed twice", sc.name);
            }
            anyhow::bail!(
                "two scenarios are named `{}`: {first} and {}; results and episode seeds are keyed by a \
                 scenario's name, so each scenario of a benchmark needs a name of its own (change `name` in \
                 one of the files)",
                sc.name,
                sc.origin
            );
        }
    }
    Ok(())
}

/// Runs the benchmark. `interrupt` turning `true` stops starting episodes and cancels those in flight (their
/// recordings are closed so they stay readable; their lines are not written, so `--resume` reruns them).
pub async fn run_benchmark(
    cfg: &BenchConfig,
    model: Arc<dyn ChatModel>,
    progress: Arc<dyn Progress>,
    mut interrupt: watch::Receiver<bool>,
) -> Result<BenchOutcome> {
    let started = Instant::now();
    check_unique_names(&cfg.scenarios)?;
    std::fs::create_dir_all(&cfg.out_dir)
        .with_context(|| format!("cannot create output folder {}", cfg.out_dir.display()))?;
    if cfg.record {
        std::fs::create_dir_all(cfg.out_dir.join("mcap"))?;
    }
    let jsonl = cfg.out_dir.join("episodes.jsonl");
    let (mut done, torn) = if cfg.resume {
        read_lines(&jsonl)?
    } else {
        (BTreeMap::new(), None)
    };
    let executor = cfg.executor.kind();
    if let Some(other) = done.values().find(|l| l.executor != executor) {
        anyhow::bail!(
            "{} holds episodes run with the {} executor (e.g. {}), this run uses {}: results of two \
             executors are not mixed; resume with --executor {}, or write to another --out",
            jsonl.display(),
            other.executor,
            other.key.stem(),
            executor,
            other.executor
        );
    }
    if let Some(line) = torn {
        progress.message(&format!(
            "{}:{line}: ignoring a torn last line (the run was killed while writing it)",
            jsonl.display()
        ));
    }
    let scenario_names: Vec<String> = cfg.scenarios.iter().map(|s| s.name.clone()).collect();
    let mut wanted = Vec::new();
    for sc in &cfg.scenarios {
        for &method in &cfg.methods {
            for run in 0..cfg.runs {
                wanted.push((
                    EpisodeKey {
                        scenario: sc.name.clone(),
                        method,
                        run,
                    },
                    sc.clone(),
                ));
            }
        }
    }
    let resumed = wanted.iter().filter(|(k, _)| done.contains_key(k)).count();
    let mut writer = LineWriter::open(&jsonl, cfg.resume, &done)?;
    let todo: Vec<_> = wanted
        .iter()
        .filter(|(k, _)| !done.contains_key(k))
        .cloned()
        .collect();
    progress.start(wanted.len() as u64, resumed as u64);

    let mut totals = Totals {
        done: resumed as u64,
        successes: wanted
            .iter()
            .filter(|(k, _)| done.get(k).is_some_and(|l| l.summary.success))
            .count() as u64,
        cost_usd: wanted
            .iter()
            .filter_map(|(k, _)| done.get(k))
            .map(|l| l.summary.cost_usd)
            // A fold from +0.0: an empty `sum` of floats is -0.0, printed "-0.0000 USD".
            .fold(0.0, |a, b| a + b),
        not_run_cost_usd: 0.0,
    };

    let semaphore = Arc::new(Semaphore::new(cfg.jobs.max(1)));
    let (tx, mut rx) =
        tokio::sync::mpsc::channel::<(EpisodeKey, Result<EpisodeLine>)>(cfg.jobs.max(1) * 2);
    let mut ending = Ending::Complete;
    let mut errors = Vec::new();
    let mut in_flight = 0usize;
    let mut queue = todo.into_iter();
    let cap_reached = |t: &Totals| cfg.cost_cap_usd.is_some_and(|cap| t.cost_usd >= cap);
    let mut stop_starting = cap_reached(&totals);
    if stop_starting {
        ending = Ending::CostCapReached;
    }

    let flag = interrupt.clone();
    loop {
        // start as many as allowed
        while !stop_starting && semaphore.available_permits() > 0 {
            let Some((key, scenario)) = queue.next() else {
                break;
            };
            let permit = semaphore.clone().acquire_owned().await?;
            let seed = episode_seed(cfg.seed, &key);
            let model = model.clone();
            let tx = tx.clone();
            let mcap = cfg.record.then(|| {
                cfg.out_dir
                    .join("mcap")
                    .join(format!("{}.mcap", key.stem()))
            });
            let rel_mcap = mcap.as_ref().map(|_| format!("mcap/{}.mcap", key.stem()));
            let opts = cfg.planner.clone();
            let exec = cfg.executor.clone();
            let pace = cfg.pace;
            let mut stop = interrupt.clone();
            in_flight += 1;
            tokio::spawn(async move {
                let t0 = Instant::now();
                let run = crate::episode::run_episode(
                    &scenario,
                    key.method,
                    seed,
                    model,
                    &opts,
                    &exec,
                    mcap.as_deref(),
                );
                let result = tokio::select! {
                    r = run => r,
                    _ = stop.wait_for(|v| *v) => Err(anyhow::anyhow!("interrupted")),
                };
                if let (Some(p), Ok(_)) = (pace, &result) {
                    let left = p.saturating_sub(t0.elapsed());
                    tokio::select! {
                        _ = tokio::time::sleep(left) => {},
                        _ = stop.wait_for(|v| *v) => {},
                    }
                }
                let line = result.map(|summary: EpisodeSummary| EpisodeLine {
                    key: key.clone(),
                    episode_seed: seed,
                    executor: exec.kind(),
                    summary,
                    mcap: rel_mcap,
                });
                drop(permit);
                let _ = tx.send((key, line)).await;
            });
        }
        if in_flight == 0 {
            break;
        }
        tokio::select! {
            Some((key, line)) = rx.recv() => {
                in_flight -= 1;
                let failed = match line {
                    Ok(line) if !*flag.borrow() => {
                        writer.append(&line)?;
                        totals.done += 1;
                        totals.successes += u64::from(line.summary.success);
                        totals.cost_usd += line.summary.cost_usd;
                        progress.episode_done(&line, &totals);
                        done.insert(key, line);
                        false
                    }
                    Ok(_) => false,
                    Err(_) if *flag.borrow() => false,
                    Err(e) => {
                        progress.message(&format!("episode {} failed to run: {e:#}", key.stem()));
                        errors.push((key, format!("{e:#}")));
                        // Its calls were billed although it has no result: they count, in the totals
                        // and for the cost cap.
                        let spent = e
                            .downcast_ref::<arbornav_planner::PlannerError>()
                            .and_then(|p| p.spent())
                            .map_or(0.0, |s| s.cost_usd);
                        totals.cost_usd += spent;
                        totals.not_run_cost_usd += spent;
                        true
                    }
                };
                if !stop_starting && cap_reached(&totals) {
                    stop_starting = true;
                    ending = Ending::CostCapReached;
                    progress.message(&format!("cost cap reached ({:.4} USD): no new episodes", totals.cost_usd));
                }
                // An episode that cannot run (the model unreachable, a cassette without the answer) says
                // nothing about the method, and the next ones would fail alike: stop starting episodes;
                // what finished is kept for --resume.
                if failed && !stop_starting {
                    stop_starting = true;
                    progress.message("no new episodes: fix the cause and rerun with --resume");
                }
            }
            _ = interrupt.wait_for(|v| *v), if !stop_starting || ending != Ending::Interrupted => {
                stop_starting = true;
                ending = Ending::Interrupted;
                progress.message("interrupted: closing recordings; rerun with --resume to finish");
            }
        }
    }
    progress.finish();

    let lines: Vec<EpisodeLine> = wanted
        .iter()
        .filter_map(|(k, _)| done.get(k).cloned())
        .collect();
    let summaries: Vec<EpisodeSummary> = lines.iter().map(|l| l.summary.clone()).collect();
    let optimal = cfg
        .scenarios
        .iter()
        .map(|s| {
            let label = cfg
                .references
                .get(&s.name)
                .copied()
                .unwrap_or_else(|| crate::episode::reference_label(s));
            (s.name.clone(), label)
        })
        .collect();
    let table = Table {
        rows: aggregate(&summaries, &scenario_names),
        optimal,
        caption: cfg.planner.caption(model.info(), executor),
    };
    Ok(BenchOutcome {
        lines,
        table,
        ending,
        wall_time: started.elapsed(),
        errors,
        resumed,
        totals,
    })
}
