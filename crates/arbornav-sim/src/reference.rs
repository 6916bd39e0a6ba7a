//! The reference planner: the full-information shortest plans of a scenario, the yardstick the planners
//! are measured against, and the label it gives a scene.

use crate::perfect::ground_truth_model;
use crate::scenario::Scenario;
use crate::world::World;
use arbornav_rules::{SearchBudget, SearchLimits, SearchResult, SearchStop, shortest_plans_within};

/// Primitive evaluations the reference planner may spend ([`SearchBudget::max_evaluations`]): the
/// deterministic bound of [`reference_plan`], the same on every machine. The paper's scenarios need at most
/// a few thousand; a 100-box field reaches it within a few seconds of a release build.
pub const REFERENCE_MAX_EVALUATIONS: u64 = 200_000;

/// Wall time the reference planner may spend, a safety net behind [`REFERENCE_MAX_EVALUATIONS`] (a result
/// it stopped says so: [`SearchStop::Time`]).
pub const REFERENCE_TIME_LIMIT: std::time::Duration = std::time::Duration::from_secs(5);

/// The budget of [`reference_plan`]: [`REFERENCE_MAX_EVALUATIONS`] evaluations, [`REFERENCE_TIME_LIMIT`].
pub fn reference_budget() -> SearchBudget {
    SearchBudget {
        max_evaluations: Some(REFERENCE_MAX_EVALUATIONS),
        time_limit: Some(REFERENCE_TIME_LIMIT),
    }
}

/// The full-information shortest plans of a scenario from its start (at most
/// [`SearchLimits::default`]'s 10 primitives), or, when `plans` is empty and `complete` is true, the proof
/// that none exists; within [`reference_budget`] (a result that ran out is not `complete`: see
/// [`Reference::of`]). This is the yardstick the planners are measured against.
pub fn reference_plan(scenario: &Scenario) -> SearchResult {
    reference_plan_within(scenario, &reference_budget())
}

/// [`reference_plan`] within another budget (the scenario generator labels its scenes with evaluations
/// only, so that a label never depends on the machine's speed).
pub fn reference_plan_within(scenario: &Scenario, budget: &SearchBudget) -> SearchResult {
    let world = World::new(scenario);
    let task = scenario.task();
    let model = ground_truth_model(&task, &world);
    shortest_plans_within(&model, &task.goal_object, &SearchLimits::default(), budget)
}

/// What the reference planner established about a scenario: its label in tables and suites.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reference {
    /// A shortest plan of this many primitives (proven: every shorter length was searched in full).
    Optimum { length: usize },
    /// No plan of at most the search's length exists (proven).
    Infeasible,
    /// The budget ran out first: no plan is shorter than `lower_bound`; `found` is the length of a plan it
    /// found anyway that is longer than the bound (none so far: `None`).
    Unproven {
        lower_bound: usize,
        found: Option<usize>,
        stopped: SearchStop,
    },
}

impl Reference {
    /// The label of a search result.
    pub fn of(result: &SearchResult) -> Reference {
        match result.plans.first() {
            Some(p) if result.length_proven() => Reference::Optimum { length: p.len() },
            None if result.complete => Reference::Infeasible,
            first => Reference::Unproven {
                lower_bound: result.lower_bound,
                found: first.map(|p| p.len()),
                stopped: result.stopped.unwrap_or(SearchStop::Expansions),
            },
        }
    }

    /// The proven optimum's length, if there is one.
    pub fn optimum(&self) -> Option<usize> {
        match self {
            Reference::Optimum { length } => Some(*length),
            _ => None,
        }
    }

    /// Whether a plan is known to exist (proven optimum, or a plan found within the budget).
    pub fn solvable(&self) -> Option<bool> {
        match self {
            Reference::Optimum { .. } | Reference::Unproven { found: Some(_), .. } => Some(true),
            Reference::Infeasible => Some(false),
            Reference::Unproven { found: None, .. } => None,
        }
    }

    /// The short form tables print after "opt": `4`, `none` (proven infeasible), `≥5?` (unproven, nothing
    /// found), `5..7?` (unproven, a plan of 7 found).
    pub fn short(&self) -> String {
        match self {
            Reference::Optimum { length } => length.to_string(),
            Reference::Infeasible => "none".to_string(),
            Reference::Unproven {
                lower_bound,
                found: None,
                ..
            } => format!("≥{lower_bound}?"),
            Reference::Unproven {
                lower_bound,
                found: Some(n),
                ..
            } => format!("{lower_bound}..{n}?"),
        }
    }
}
