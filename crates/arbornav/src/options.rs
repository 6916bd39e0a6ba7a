//! The planner and scenario options shared by the CLI's `bench` and `run` and by the Python package: the
//! flags as a struct, and the one function that turns them into [`PlannerOptions`].

use crate::PlannerOptions;
use crate::backend::{BackendKind, ModelArgs};
use anyhow::{Context, Result, bail};
use arbornav_llm::Pricing;
use arbornav_planner::{Aggregator, OpenEnd};
use arbornav_sim::Scenario;
use clap::Args;
use std::path::{Path, PathBuf};

/// The backup of the tree method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BackupKind {
    Robust,
    Paper,
}

/// What the robust backup counts after a plan that ends without reaching the goal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OpenPlans {
    /// The best goal-reaching plan the robot could start now (looking first only delays it).
    BestPlan,
    /// Nothing, as eq. (1).
    Nothing,
}

/// A switch flag's value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

/// The planner flags of `bench` and `run` (each field is the flag of its name).
#[derive(Args, Debug, Clone)]
pub struct PlannerArgs {
    /// Plans proposed per expansion by the tree method.
    #[arg(long, default_value_t = 3)]
    pub k: u32,
    /// Discount factor γ of the backup, eq. (1).
    #[arg(long, default_value_t = 0.9)]
    pub gamma: f64,
    /// Backup aggregator over children: sum (eq. (1)) or max.
    #[arg(long, default_value = "sum")]
    pub aggregator: Aggregator,
    /// Backup: robust (ratings are costs, every node costs --step-cost: does not reward length) or
    /// paper (eq. (1) exactly as written: ratings in [-1, 1], no step cost).
    #[arg(long, value_enum, default_value_t = BackupKind::Robust)]
    pub backup: BackupKind,
    /// Cost of every node in the robust backup.
    #[arg(long, default_value_t = 0.1)]
    pub step_cost: f64,
    /// What the robust backup counts after a plan that explores or clears the way without reaching the
    /// goal: best-plan (the best goal-reaching plan the robot could start now: exploring first only delays
    /// it) or nothing (as eq. (1): with ratings as costs a quick look then outranks any goal plan rated
    /// risky). `--backup paper` is eq. (1) and counts nothing.
    #[arg(long, value_enum, default_value_t = OpenPlans::BestPlan)]
    pub open_plans: OpenPlans,
    /// Prompts: v3 (v2 and the cells not yet seen), v4 (v3, cells seen only as a whole, and the walks that
    /// would reveal them: for real models), v5 (v4 with one list of unseen cells for every role, the
    /// cells the robot stood in left out), v2 (geometry computed, rules stated exactly, exploring plans)
    /// or v1 (the first prompts).
    #[arg(long, default_value = "v3")]
    pub prompts: String,
    /// Prompts v2: ask for a reasoning field first in every answer (v1 has none).
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    pub reasoning: OnOff,
    /// Sampling temperature sent with every request.
    #[arg(long, default_value_t = 0.7)]
    pub temperature: f32,
    /// Pricing table (TOML); default: the embedded assets/pricing.toml.
    #[arg(long)]
    pub pricing: Option<PathBuf>,
    /// Model id that tokens are priced as (default: the table's paper price list for the offline backend,
    /// else the model id).
    #[arg(long)]
    pub price_as: Option<String>,
}

/// A built-in scenario by name, else a file.
pub fn load_scenario(s: &str) -> Result<Scenario> {
    let path = Path::new(s);
    if path.exists() || s.ends_with(".toml") {
        return Ok(Scenario::from_path(path)?);
    }
    Scenario::builtin(s).map_err(|e| {
        anyhow::anyhow!(
            "{e}\n(`{s}` is neither a file nor a built-in scenario: {})",
            arbornav_sim::builtin_names().join(", ")
        )
    })
}

/// The planner options the flags describe, checked (aggregator, backup, step cost, prompts, a price for the
/// model tokens are priced as); `model` says which backend answers, for the default pricing model.
pub fn planner_options(args: &PlannerArgs, model: &ModelArgs) -> Result<PlannerOptions> {
    let pricing = match &args.pricing {
        Some(p) => Pricing::from_file(p)
            .with_context(|| format!("cannot load pricing table {}", p.display()))?,
        None => Pricing::embedded()?,
    };
    let mut opts = PlannerOptions::with_pricing(pricing);
    opts.k = args.k;
    opts.gamma = args.gamma;
    opts.temperature = args.temperature;
    opts.aggregator = args.aggregator;
    (opts.step_cost, opts.max_reward) = match args.backup {
        BackupKind::Robust => {
            if !(args.step_cost.is_finite() && (0.0..=1.0).contains(&args.step_cost)) {
                bail!("--step-cost must be within [0, 1]");
            }
            (args.step_cost, 0.0)
        }
        BackupKind::Paper => (0.0, 1.0),
    };
    opts.open_end = match (args.backup, args.open_plans) {
        (BackupKind::Robust, OpenPlans::BestPlan) => OpenEnd::BestPlan,
        (BackupKind::Robust, OpenPlans::Nothing) | (BackupKind::Paper, _) => OpenEnd::Nothing,
    };
    opts.prompts = args.prompts.parse().map_err(anyhow::Error::msg)?;
    opts.reasoning = args.reasoning == OnOff::On;

    if let Some(m) = &args.price_as {
        opts.pricing_model = m.clone();
    } else if model.backend == BackendKind::Openai
        && let Some(m) = model
            .model
            .clone()
            .or_else(|| std::env::var("ARBORNAV_MODEL").ok())
    {
        opts.pricing_model = m;
    }
    if opts.pricing.price(&opts.pricing_model).is_none() {
        bail!(
            "no price for model `{}` in the pricing table; pass --price-as MODEL or --pricing FILE",
            opts.pricing_model
        );
    }
    Ok(opts)
}
