//! The subcommands other than the benchmark.

use anyhow::{Context, Result};
use arbornav::ExecutorKind;
use arbornav::backend::{ModelArgs, build_model};
use arbornav::options::{PlannerArgs, load_scenario, planner_options};
use arbornav::planner::Method;
use arbornav::planner::{EpisodeEvent, EventSink, TimedEvent};
use arbornav::record::{McapRecorder, timeline_line};
use arbornav::sim::Scenario;
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// `arbornav scenario check FILE...`
pub fn scenario_check(files: &[PathBuf]) -> Result<ExitCode> {
    let mut bad = 0;
    for f in files {
        match Scenario::from_path(f) {
            Ok(s) => println!(
                "ok     {}  ({}: {} objects)",
                f.display(),
                s.name,
                s.objects.len()
            ),
            Err(e) => {
                bad += 1;
                println!("error  {e}");
            }
        }
    }
    if bad > 0 {
        println!("{bad} of {} file(s) invalid", files.len());
        Ok(ExitCode::FAILURE)
    } else {
        Ok(ExitCode::SUCCESS)
    }
}

/// `arbornav scenario generate (--seed N --level L [--count C] | --suite NAME) --out DIR`
pub fn scenario_generate(
    seed: Option<u64>,
    level: Option<u32>,
    count: usize,
    suite: Option<&str>,
    out: &Path,
) -> Result<ExitCode> {
    use arbornav::sim::generate::{SuiteSpec, generate};
    let (scenes, index) = match (suite, seed, level) {
        (Some(name), _, _) => {
            let (scenes, index) = SuiteSpec::named(name)?.generate()?;
            (scenes, Some(index))
        }
        (None, Some(seed), Some(level)) => (generate(seed, level, count)?, None),
        _ => anyhow::bail!("give --seed and --level, or --suite NAME"),
    };
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    for g in &scenes {
        let path = out.join(&g.file_name);
        std::fs::write(&path, &g.text)
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!(
            "wrote  {}  (level {}, {} objects, opt {})",
            path.display(),
            g.level,
            g.scenario.objects.len(),
            g.reference.short()
        );
    }
    if let Some(index) = index {
        let path = out.join("suite.toml");
        std::fs::write(&path, index).with_context(|| format!("cannot write {}", path.display()))?;
        println!("wrote  {}  ({} scenes)", path.display(), scenes.len());
        // Files of an older generation would be run by nobody but confuse a reader: name them.
        let wanted: std::collections::BTreeSet<&str> =
            scenes.iter().map(|g| g.file_name.as_str()).collect();
        let mut stale: Vec<String> = std::fs::read_dir(out)?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|f| f.ends_with(".toml") && f != "suite.toml" && !wanted.contains(f.as_str()))
            .collect();
        stale.sort();
        if !stale.is_empty() {
            eprintln!(
                "warning: {} holds files the suite does not list: {}",
                out.display(),
                stale.join(", ")
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `arbornav scenario show FILE|NAME [--svg OUT]`
pub fn scenario_show(which: &str, svg: Option<&Path>) -> Result<ExitCode> {
    let scenario = load_scenario(which)?;
    if let Some(out) = svg {
        std::fs::write(out, arbornav::report::scenario_svg(&scenario))
            .with_context(|| format!("cannot write {}", out.display()))?;
        eprintln!("map of {} written to {}", scenario.name, out.display());
    }
    println!("{}", scenario.describe());
    let t0 = std::time::Instant::now();
    let result = arbornav::sim::reference_plan(&scenario);
    let took = t0.elapsed().as_secs_f64();
    let label = arbornav::sim::Reference::of(&result);
    let heading = match label {
        arbornav::sim::Reference::Optimum { .. } => "Optimal plan".to_string(),
        arbornav::sim::Reference::Infeasible => {
            format!(
                "\nNo plan reaches the goal within {} primitives (search exhausted: proven).",
                arbornav::rules::SearchLimits::default().max_len
            )
        }
        arbornav::sim::Reference::Unproven {
            lower_bound,
            found,
            stopped,
        } => format!(
            "\nUnproven: the reference search stopped at its {} ({} evaluations, {} expansions, {took:.1} s); \
             no plan is shorter than {lower_bound} primitives{}.",
            stopped.as_str(),
            result.evaluations,
            result.expanded,
            if found.is_some() {
                "; the best plan found so far"
            } else {
                ", and none was found"
            }
        ),
    };
    match result.plans.first() {
        Some(plan) => {
            if label.optimum().is_some() {
                println!(
                    "\n{heading} (full-information reference planner): {} primitives, ≈ {:.1} s \
                     (search: {} evaluations, {took:.2} s)",
                    plan.primitives.len(),
                    plan.cost_s,
                    result.evaluations
                );
            } else {
                println!(
                    "{heading}: {} primitives, ≈ {:.1} s",
                    plan.primitives.len(),
                    plan.cost_s
                );
            }
            for (i, p) in plan.primitives.iter().enumerate() {
                println!("  {}. {p}", i + 1);
            }
        }
        None => println!("{heading}"),
    }
    Ok(ExitCode::SUCCESS)
}

/// Prints each event as it comes, and forwards it to an optional recorder (or live view, which records).
struct PrintSink {
    json: bool,
    recorder: Option<McapRecorder>,
    live: Option<arbornav::live::LiveSink>,
}

impl EventSink for PrintSink {
    fn on_event(&mut self, event: &TimedEvent) {
        if self.json {
            match serde_json::to_string(event) {
                Ok(line) => println!("{line}"),
                Err(e) => eprintln!("cannot print event: {e}"),
            }
        } else if !matches!(event.event, EpisodeEvent::Observed { .. }) {
            println!("{}", timeline_line(event));
        }
        if let Some(r) = &mut self.recorder {
            r.on_event(event);
        }
        if let Some(l) = &mut self.live {
            l.on_event(event);
        }
    }
}

/// The options of `arbornav run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// A built-in scenario name (S1..S4) or a scenario file.
    #[arg(long, default_value = "S1")]
    scenario: String,
    /// The method: without_replan, step_based, failure_based, cognition_based or tree (also: ours).
    #[arg(long, default_value = "tree")]
    method: Method,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Record the episode to this MCAP file.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Print the events as JSON Lines instead of a readable timeline.
    #[arg(long)]
    json: bool,
    /// What executes the primitives: perfect or physics (the learned skill policies in Rapier; the
    /// recording then plays the motion back at the physics' sampling rate).
    #[arg(long, default_value = "perfect")]
    executor: ExecutorKind,
    /// Serve the episode live over the Foxglove WebSocket protocol (same topics and schemas as a
    /// recording) at ADDR; in Foxglove: Open connection → Foxglove WebSocket → ws://ADDR.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = arbornav::live::DEFAULT_LIVE_ADDR)]
    live: Option<String>,
    /// With --live: wall time to wait after each executed primitive, so that a person can watch.
    #[arg(long, default_value_t = 500)]
    pace_ms: u64,
    /// With --live: seconds to wait at the start for a Foxglove client to subscribe.
    #[arg(long, default_value_t = 10)]
    live_wait_s: u64,
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    planner: PlannerArgs,
}

/// `arbornav run`
pub fn run(args: RunArgs) -> Result<ExitCode> {
    let scenario = load_scenario(&args.scenario)?;
    let method = args.method;
    let opts = planner_options(&args.planner, &args.model)?;
    let model = build_model(&args.model)?;
    let executor = arbornav::Executor::load(args.executor)?;
    if let Some(source) = executor.policy_source() {
        eprintln!("skill policies: {source}");
    }
    // The episode as `bench` runs it: the same planner, environment and recording metadata.
    let episode = arbornav::EpisodeRun::new(&scenario, method, args.seed, model, &opts, &executor)?;
    let meta = episode.meta().clone();
    // The live view serves what is recorded: to the --record file, or to a temporary one.
    let server = match &args.live {
        Some(addr) => {
            let server = arbornav::live::LiveServer::start(addr)?;
            eprintln!(
                "live view: {} (Foxglove: Open connection → Foxglove WebSocket); waiting up to {} s for a client",
                server.url(),
                args.live_wait_s
            );
            Some(server)
        }
        None => None,
    };
    let (recorder, live) = match (&args.record, &server) {
        (Some(path), None) => (Some(McapRecorder::create(path, &meta)?), None),
        (None, None) => (None, None),
        (path, Some(server)) => {
            let (temp, path) = match path {
                Some(p) => (None, p.clone()),
                None => {
                    let (dir, p) = arbornav::live::LiveSink::temp_recording()?;
                    (Some(dir), p)
                }
            };
            let recorder = McapRecorder::create(&path, &meta)?;
            let live = arbornav::live::LiveSink::new(
                server,
                recorder,
                Some(std::time::Duration::from_millis(args.pace_ms)),
                std::time::Duration::from_secs(args.live_wait_s),
                temp,
            );
            (None, Some(live))
        }
    };
    let mut sink = PrintSink {
        json: args.json,
        recorder,
        live,
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    let result = rt.block_on(async {
        tokio::select! {
            r = episode.run(&mut sink) => Some(r),
            _ = tokio::signal::ctrl_c() => None,
        }
    });
    if let Some(mut r) = sink.recorder.take() {
        let stats = r.finish().context("closing the recording")?;
        eprintln!(
            "recorded {} messages ({} bytes) to {}",
            stats.messages.values().sum::<u64>(),
            stats.bytes,
            r.path().display()
        );
    }
    if let Some(mut live) = sink.live.take() {
        let stats = live
            .recorder_mut()
            .finish()
            .context("closing the recording")?;
        if args.record.is_some() {
            eprintln!(
                "recorded {} messages ({} bytes) to {}",
                stats.messages.values().sum::<u64>(),
                stats.bytes,
                stats.path.display()
            );
        }
        if let Some(e) = live.error() {
            eprintln!("warning: the live view missed messages: {e}");
        }
        // A moment for clients to receive the last messages before the server goes.
        std::thread::sleep(std::time::Duration::from_millis(500));
        drop(live);
    }
    if let Some(server) = server {
        server.stop();
    }
    let Some(result) = result else {
        eprintln!("interrupted");
        return Ok(ExitCode::from(130));
    };
    let s = result?;
    if !args.json {
        println!(
            "\n{} {} seed {} ({} executor): {} after {} primitives, {} replans, {:.5} USD ({})",
            s.scenario,
            s.method,
            s.seed,
            executor.kind(),
            if s.success { "SUCCESS" } else { "FAILURE" },
            s.plan_length,
            s.replans,
            s.cost_usd,
            s.end_reason
        );
    }
    Ok(if s.success {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}

/// `arbornav replay FILE [--rerun]` (see [`arbornav::replay::command`] for the exit statuses).
pub fn replay(file: &Path, rerun: bool) -> Result<ExitCode> {
    arbornav::replay::command(file, rerun)
}

/// One line about a written report.
pub fn report_line(r: &arbornav::report::ReportStats) -> String {
    format!(
        "report: {} ({:.2} MB, {} episode(s), {} with recordings, built in {:.2} s){}",
        r.path.display(),
        r.bytes as f64 / 1e6,
        r.episodes,
        r.recorded,
        r.elapsed.as_secs_f64(),
        if r.notes.is_empty() {
            String::new()
        } else {
            format!("; {} note(s) on the page", r.notes.len())
        }
    )
}

/// `arbornav report DIR [--figures OUT [--episode STEM]]`
pub fn report(dir: &Path, figures: Option<&Path>, episode: Option<&str>) -> Result<ExitCode> {
    let r = arbornav::report::write_report(dir)?;
    println!("{}", report_line(&r));
    for n in &r.notes {
        eprintln!("note: {n}");
    }
    if let Some(out) = figures {
        let (stem, recording) = arbornav::report::figure_episode(dir, episode)?;
        let (map, tree) = arbornav::report::episode_figures(&recording)?;
        std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
        for (kind, svg) in [("map", map), ("tree", tree)] {
            let path = out.join(format!("{stem}-{kind}.svg"));
            std::fs::write(&path, svg)
                .with_context(|| format!("cannot write {}", path.display()))?;
            println!("{kind}: {}", path.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}
