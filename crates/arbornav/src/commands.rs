//! The subcommands other than the benchmark.

use crate::{RunArgs, build_model, load_scenario, planner_options};
use anyhow::Result;
use arbornav::planner::{EpisodeEvent, EventSink, Method, TimedEvent};
use arbornav::record::{McapRecorder, timeline_line};
use arbornav::sim::Scenario;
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

/// `arbornav scenario show FILE|NAME`
pub fn scenario_show(which: &str) -> Result<ExitCode> {
    let scenario = load_scenario(which)?;
    println!("{}", scenario.describe());
    let result = arbornav::sim::reference_plan(&scenario);
    match result.plans.first() {
        Some(plan) => {
            println!(
                "\nOptimal plan (full-information reference planner): {} primitives, ≈ {:.1} s",
                plan.primitives.len(),
                plan.cost_s
            );
            for (i, p) in plan.primitives.iter().enumerate() {
                println!("  {}. {p}", i + 1);
            }
        }
        None if result.complete => {
            println!(
                "\nNo plan reaches the goal within {} primitives (search exhausted).",
                scenario.max_primitives
            )
        }
        None => {
            println!("\nNo plan found; the search stopped at its expansion limit without a proof.")
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Prints each event as it comes, and forwards it to an optional recorder.
struct PrintSink {
    json: bool,
    recorder: Option<McapRecorder>,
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
    }
}

/// `arbornav run`
pub fn run(args: RunArgs) -> Result<ExitCode> {
    let scenario = load_scenario(&args.scenario)?;
    let method: Method = args.method.parse().map_err(anyhow::Error::msg)?;
    let opts = planner_options(&args.planner, &args.model)?;
    let model = build_model(&args.model)?;
    let executor = arbornav::Executor::load(args.executor)?;
    let planner = opts.planner(method, args.seed, model.clone())?;
    let recorder = match &args.record {
        Some(path) => Some(McapRecorder::create(
            path,
            &arbornav::recording_meta(&scenario, &planner, &model.info(), executor.kind()),
        )?),
        None => None,
    };
    let mut sink = PrintSink {
        json: args.json,
        recorder,
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    let mut env = executor.environment(&scenario, args.seed);
    let result = rt.block_on(async {
        tokio::select! {
            r = planner.run_episode(env.as_mut(), &mut sink) => Some(r),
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
