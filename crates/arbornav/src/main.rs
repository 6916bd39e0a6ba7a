//! The `arbornav` command line: the benchmark (default), single episodes, scenarios, replays.

use anyhow::{Context, Result, bail};
use arbornav::bench::{BenchConfig, Ending};
use arbornav::planner::Method;
use arbornav::sim::Scenario;
use arbornav::{Executor, ExecutorKind, progress_for_stdout};
use clap::{Args, Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::time::{Duration, Instant};

mod commands;

use arbornav::backend::{ModelArgs, build_model};
use arbornav::options::{OnOff, PlannerArgs, load_scenario, planner_options};

/// Interactive navigation for quadrupeds with language-model task planning.
///
/// Without a subcommand, runs the benchmark (Table 1 of the paper) with the offline backend.
#[derive(Parser, Debug)]
#[command(name = "arbornav", version, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    bench: BenchArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run scenarios × methods × runs and print the table beside the paper's (the default command).
    Bench(BenchArgs),
    /// Run one episode and print its trace.
    Run(commands::RunArgs),
    /// Validate or describe scenario files.
    #[command(subcommand)]
    Scenario(ScenarioCommand),
    /// Print a recorded episode's timeline; optionally rerun the planner against its recorded answers.
    Replay(ReplayArgs),
    /// Write DIR/report.html: the table beside the paper's, plots, and per recorded episode a map, the
    /// primitive tree at every change and the timeline (one self-contained file, no network).
    Report(ReportArgs),
}

#[derive(Args, Debug)]
struct ReportArgs {
    /// A results folder (with episodes.jsonl; recordings under mcap/ when run with --record).
    #[arg(default_value = "results")]
    dir: PathBuf,
    /// Also write one recorded episode's map and last tree as SVG files into this folder
    /// (`<stem>-map.svg`, `<stem>-tree.svg`), e.g. for documentation.
    #[arg(long)]
    figures: Option<PathBuf>,
    /// The episode for --figures, by stem (`S4-tree-00`); default: the page's example episode.
    #[arg(long, requires = "figures")]
    episode: Option<String>,
}

#[derive(Subcommand, Debug)]
enum ScenarioCommand {
    /// Validate scenario files; exits non-zero if any has an error.
    Check {
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Generate seeded scenes (`--seed N --level L [--count C]`) or a whole named suite (`--suite NAME`),
    /// each validated and labelled by the reference planner; see docs/scenarios.md, "Generating scenes".
    Generate {
        /// Seed of the scenes (scene i of a level is the same for every --count above i).
        #[arg(long, required_unless_present = "suite", conflicts_with = "suite")]
        seed: Option<u64>,
        /// Difficulty level, 1 (easiest) to 5.
        #[arg(long, required_unless_present = "suite", conflicts_with = "suite")]
        level: Option<u32>,
        /// Number of scenes.
        #[arg(long, default_value_t = 1, conflicts_with = "suite")]
        count: usize,
        /// A named suite (standard, smoke): every scene of it and its index, suite.toml.
        #[arg(long)]
        suite: Option<String>,
        /// Output folder (created if missing).
        #[arg(long)]
        out: PathBuf,
    },
    /// Describe a scenario's layout in words and print the optimal plan of the reference planner.
    Show {
        /// A scenario file, or a built-in name (S1..S4).
        scenario: String,
        /// Also write the scenario's top-down map as an SVG file.
        #[arg(long)]
        svg: Option<PathBuf>,
    },
}

#[derive(Args, Debug, Clone)]
struct BenchArgs {
    /// Scenarios: built-in names (S1..S4) or files, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "S1,S2,S3,S4")]
    scenarios: Vec<String>,
    /// Run a generated suite instead: assets/suites/NAME (or a folder holding a suite.toml); the table
    /// then reports success rates by level (docs/scenarios.md, "Generating scenes").
    #[arg(long, conflicts_with = "scenarios")]
    suite: Option<String>,
    /// With --suite: only the scenes of these levels, comma-separated (e.g. 1,2).
    #[arg(long, value_delimiter = ',', requires = "suite")]
    levels: Vec<u32>,
    /// With --suite: only the scenes with these reference labels, comma-separated: optimum (solvable, the
    /// scenes the success rate is over), infeasible, unproven. `--labels optimum,infeasible` runs every
    /// scene the issue-11 measures count, without the unproven ones (most of the suite's time).
    #[arg(long, value_delimiter = ',', requires = "suite", value_parser = ["optimum", "infeasible", "unproven"])]
    labels: Vec<String>,
    /// Methods, comma-separated: without_replan, step_based, failure_based, cognition_based, tree.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "without_replan,step_based,failure_based,cognition_based,tree"
    )]
    methods: Vec<Method>,
    /// Runs per scenario and method.
    #[arg(long, default_value_t = 10)]
    runs: u32,
    /// Benchmark seed; each episode's seed derives from it and the episode's key.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Episodes in parallel (sharing one rate-limited client). Default: the number of cores.
    #[arg(long)]
    jobs: Option<usize>,
    /// Stop starting episodes once the cost so far reaches this many USD.
    #[arg(long)]
    cost_cap_usd: Option<f64>,
    /// Skip episodes already in OUT/episodes.jsonl.
    #[arg(long)]
    resume: bool,
    /// Output folder.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Record one MCAP file per episode under OUT/mcap/.
    #[arg(long)]
    record: bool,
    /// Do not write OUT/report.html at the end.
    #[arg(long)]
    no_report: bool,
    /// Serve the run over the Foxglove WebSocket protocol at ADDR: each episode's recording is replayed
    /// there as it finishes, pausing --pace-ms (default 300) after each primitive. Implies --record.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = arbornav::live::DEFAULT_LIVE_ADDR)]
    live: Option<String>,
    /// Minimum wall time per episode in milliseconds (to watch a run live).
    #[arg(long)]
    pace_ms: Option<u64>,
    /// No per-episode output.
    #[arg(long, short)]
    quiet: bool,
    /// What executes the primitives: perfect (the perfect controller, the paper's Table 1 setting) or
    /// physics (the learned skill policies in policies/, closed-loop in Rapier).
    #[arg(long, default_value = "perfect")]
    executor: ExecutorKind,
    /// Whether the robot also sees from the poses it passes during a primitive (docs/perception.md,
    /// "Seeing on the way"); `off` observes only where primitives end, as the simulator did before
    /// 2026-12-25 (what the committed cassettes were recorded with).
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    sees_on_the_way: OnOff,
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    planner: PlannerArgs,
}

#[derive(Args, Debug)]
struct ReplayArgs {
    /// A recording made by `arbornav run --record` or `arbornav bench --record`.
    file: PathBuf,
    /// Rerun the planner against the recorded answers and report whether every decision reproduces.
    #[arg(long)]
    rerun: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None => commands_bench(cli.bench),
        Some(Command::Bench(args)) => commands_bench(args),
        Some(Command::Run(args)) => commands::run(args),
        Some(Command::Scenario(ScenarioCommand::Check { files })) => {
            commands::scenario_check(&files)
        }
        Some(Command::Scenario(ScenarioCommand::Generate {
            seed,
            level,
            count,
            suite,
            out,
        })) => commands::scenario_generate(seed, level, count, suite.as_deref(), &out),
        Some(Command::Scenario(ScenarioCommand::Show { scenario, svg })) => {
            commands::scenario_show(&scenario, svg.as_deref())
        }
        Some(Command::Replay(args)) => commands::replay(&args.file, args.rerun),
        Some(Command::Report(args)) => {
            commands::report(&args.dir, args.figures.as_deref(), args.episode.as_deref())
        }
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Ctrl-C handling: the first interrupt asks the run to stop cleanly, the second exits at once.
fn install_interrupt(rt: &tokio::runtime::Runtime) -> tokio::sync::watch::Receiver<bool> {
    let (tx, rx) = tokio::sync::watch::channel(false);
    rt.spawn(async move {
        if tokio::signal::ctrl_c().await.is_ok() {
            eprintln!(
                "\ninterrupt: finishing open recordings (press Ctrl-C again to exit at once)"
            );
            let _ = tx.send(true);
            if tokio::signal::ctrl_c().await.is_ok() {
                std::process::exit(130);
            }
        }
    });
    rx
}

/// A suite by name (`assets/suites/NAME`) or folder: its scenes, their levels and labels by name.
struct LoadedSuite {
    name: String,
    scenarios: Vec<Arc<Scenario>>,
    levels: std::collections::BTreeMap<String, u32>,
    references: std::collections::BTreeMap<String, arbornav::sim::Reference>,
}

/// The suite `which`, only the scenes of `levels` and `labels` (each: all when empty).
fn load_suite(which: &str, levels: &[u32], labels: &[String]) -> Result<LoadedSuite> {
    let direct = Path::new(which);
    let dir = if direct.join("suite.toml").is_file() {
        direct.to_path_buf()
    } else {
        Path::new("assets/suites").join(which)
    };
    if !dir.join("suite.toml").is_file() {
        bail!(
            "no suite `{which}`: neither {} nor {} holds a suite.toml (generate one with \
             `arbornav scenario generate --suite NAME --out DIR`)",
            direct.display(),
            dir.display()
        );
    }
    let index = arbornav::sim::generate::SuiteIndex::load(&dir)?;
    let mut out = LoadedSuite {
        name: index.name.clone(),
        scenarios: Vec::new(),
        levels: Default::default(),
        references: Default::default(),
    };
    let wanted = |entry: &arbornav::sim::generate::SuiteEntry| {
        (levels.is_empty() || levels.contains(&entry.level))
            && (labels.is_empty() || labels.contains(&entry.reference))
    };
    for entry in index.scenes.iter().filter(|e| wanted(e)) {
        let scenario = Scenario::from_path(&dir.join(&entry.file))?;
        out.levels.insert(scenario.name.clone(), entry.level);
        out.references.insert(scenario.name.clone(), entry.label());
        out.scenarios.push(Arc::new(scenario));
    }
    if out.scenarios.is_empty() {
        if index.scenes.is_empty() {
            bail!("suite {} lists no scenes", dir.display());
        }
        bail!(
            "suite {} has no scene of level {} with label {} ({} scenes in all)",
            dir.display(),
            if levels.is_empty() {
                "any".to_owned()
            } else {
                levels
                    .iter()
                    .map(u32::to_string)
                    .collect::<Vec<_>>()
                    .join(",")
            },
            if labels.is_empty() {
                "any".to_owned()
            } else {
                labels.join(",")
            },
            index.scenes.len()
        );
    }
    Ok(out)
}

fn commands_bench(args: BenchArgs) -> Result<ExitCode> {
    let suite = args
        .suite
        .as_deref()
        .map(|which| load_suite(which, &args.levels, &args.labels))
        .transpose()?;
    let mut scenarios: Vec<Arc<Scenario>> = match &suite {
        Some(s) => s.scenarios.clone(),
        None => args
            .scenarios
            .iter()
            .map(|s| load_scenario(s).map(Arc::new))
            .collect::<Result<_>>()?,
    };
    if args.sees_on_the_way == OnOff::Off {
        for s in &mut scenarios {
            Arc::make_mut(s).perception.sees_on_the_way = false;
        }
    }
    let methods = args.methods.clone();
    if args.runs == 0 {
        bail!("--runs must be at least 1");
    }
    if let Some(cap) = args.cost_cap_usd
        && !(cap.is_finite() && cap >= 0.0)
    {
        bail!("--cost-cap-usd must be a non-negative number");
    }
    let jobs = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(2)
    });
    let planner = planner_options(&args.planner, &args.model)?;
    let model = build_model(&args.model)?;
    // Loaded once for the whole run; every episode builds its own environment from it.
    let executor = Executor::load(args.executor)?;
    if let Some(source) = executor.policy_source() {
        eprintln!("skill policies: {source}");
    }
    let cfg = BenchConfig {
        scenarios,
        methods,
        runs: args.runs,
        seed: args.seed,
        jobs,
        cost_cap_usd: args.cost_cap_usd,
        resume: args.resume,
        out_dir: args.out.clone(),
        record: args.record || args.live.is_some(),
        pace: args.pace_ms.map(Duration::from_millis),
        planner,
        executor,
        references: suite
            .as_ref()
            .map(|s| s.references.clone())
            .unwrap_or_default(),
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(jobs.max(1))
        .enable_all()
        .build()
        .context("cannot start the async runtime")?;
    let interrupt = install_interrupt(&rt);
    let started = Instant::now();
    let mut progress: Arc<dyn arbornav::Progress> = Arc::from(progress_for_stdout(args.quiet));
    if let Some(addr) = &args.live {
        // Started outside async code: the server runs on its own runtime.
        let server = arbornav::live::LiveServer::start(addr)?;
        progress = Arc::new(arbornav::live::LiveReplay::new(
            progress,
            server,
            cfg.out_dir.clone(),
            Some(Duration::from_millis(args.pace_ms.unwrap_or(300))),
            Duration::from_secs(10),
        ));
    }
    let outcome = rt.block_on(arbornav::run_benchmark(&cfg, model, progress, interrupt))?;
    let wall = started.elapsed();

    let text = match &suite {
        Some(s) => {
            let summaries: Vec<_> = outcome.lines.iter().map(|l| l.summary.clone()).collect();
            let table = arbornav::table::SuiteTable::new(
                &s.name,
                &summaries,
                &s.levels,
                &s.references,
                outcome.table.caption.clone(),
            );
            std::fs::write(cfg.out_dir.join("table.md"), table.to_markdown())?;
            std::fs::write(cfg.out_dir.join("table.csv"), table.to_csv())?;
            table.to_text()
        }
        None => {
            std::fs::write(cfg.out_dir.join("table.md"), outcome.table.to_markdown())?;
            std::fs::write(cfg.out_dir.join("table.csv"), outcome.table.to_csv())?;
            outcome.table.to_text()
        }
    };
    std::fs::write(cfg.out_dir.join("table.txt"), &text)?;
    println!("\n{text}");
    let total = cfg.scenarios.len() * cfg.methods.len() * cfg.runs as usize;
    println!(
        "{} of {} episodes ({} resumed) in {:.3} s wall time{}, {:.4} USD{}; results in {}",
        outcome.lines.len(),
        total,
        outcome.resumed,
        wall.as_secs_f64(),
        if cfg.record { ", recorded" } else { "" },
        outcome.totals.cost_usd,
        if outcome.totals.not_run_cost_usd > 0.0 {
            format!(
                " ({:.4} USD of it by episodes that did not run)",
                outcome.totals.not_run_cost_usd
            )
        } else {
            String::new()
        },
        cfg.out_dir.display()
    );
    for (key, err) in &outcome.errors {
        eprintln!("episode {} did not run: {err}", key.stem());
    }
    if !args.no_report {
        // The results are written whatever happens here; a report that cannot be built is said, not fatal.
        match arbornav::report::write_report(&cfg.out_dir) {
            Ok(r) => println!("{}", commands::report_line(&r)),
            Err(e) => eprintln!("warning: no report: {e:#}"),
        }
    }
    Ok(match outcome.ending {
        Ending::Complete if outcome.errors.is_empty() => ExitCode::SUCCESS,
        Ending::Complete => ExitCode::FAILURE,
        Ending::CostCapReached => {
            println!(
                "stopped at the cost cap; rerun with --resume and a higher --cost-cap-usd to continue"
            );
            ExitCode::from(3)
        }
        Ending::Interrupted => {
            println!("interrupted; rerun the same command with --resume to finish");
            ExitCode::from(130)
        }
    })
}
