//! `arbornav._native`: the Rust half of the `arbornav` Python package (the Python half, in `python/arbornav`,
//! holds the vocabulary types, the environment protocol and the typed front functions).
//!
//! Everything here calls the Rust crates' own code paths: the planner options and the backend are built by
//! `arbornav::options::planner_options` and `arbornav::backend::build_model` (as the CLI's flags are), an
//! episode runs through `arbornav::EpisodeRun` (as `arbornav run` and `bench` run it), the benchmark is
//! `arbornav::run_benchmark`, a recording is read by `arbornav_record::read_episode`. While the planner
//! runs the GIL is released; calls into a Python environment take it back for the call only.
//!
//! No input from Python may panic: wrong types are `TypeError`s and bad values `ValueError`s naming the
//! argument, failures of the Rust code are `arbornav.ArbornavError`s carrying its message.

mod convert;
mod env;
mod training;

use arbornav::backend::{BackendKind, ModelArgs, build_model};
use arbornav::bench::{BenchConfig, Ending, Progress, Totals};
use arbornav::options::{
    BackupKind, OnOff, OpenPlans, PlannerArgs, load_scenario, planner_options,
};
use arbornav::results::EpisodeLine;
use arbornav::{EpisodeRun, Executor, ExecutorKind, PlannerOptions};
use arbornav_core::Environment;
use arbornav_trace::GroundTruth;
use arbornav_llm::ChatModel;
use arbornav_planner::{EpisodeEvent, Method, VecSink};
use arbornav_sim::{PerfectEnv, Scenario};
use convert::{serialize, to_py, to_vocabulary, vocabulary};
use env::{PyEnvironment, Raised};
use pyo3::create_exception;
use pyo3::exceptions::{PyFileNotFoundError, PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

create_exception!(
    arbornav,
    ArbornavError,
    PyRuntimeError,
    "An error of arbornav's Rust code (a scenario that does not load, a backend that cannot be built, a \
     model that is unavailable, a recording that cannot be written or read), with its message."
);

/// The text of a caught panic's payload.
pub(crate) fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".to_string())
}

/// A Rust error as an `ArbornavError` with its whole chain of causes.
fn rust_error(e: impl Into<anyhow::Error>) -> PyErr {
    ArbornavError::new_err(format!("{:#}", e.into()))
}

/// A CLI message for Python: `--step-cost` becomes `step_cost`, the argument of that name.
fn as_arguments(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while let Some(i) = rest.find("--") {
        out.push_str(&rest[..i]);
        let flag = &rest[i + 2..];
        let end = flag
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
            .unwrap_or(flag.len());
        out.push_str(&flag[..end].replace('-', "_"));
        rest = &flag[end..];
    }
    out.push_str(rest);
    out
}

/// The runtime every episode and benchmark runs on (the HTTP client's I/O and timers live here).
fn runtime() -> PyResult<&'static tokio::runtime::Runtime> {
    static RUNTIME: OnceLock<tokio::runtime::Runtime> = OnceLock::new();
    if let Some(rt) = RUNTIME.get() {
        return Ok(rt);
    }
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("arbornav")
        .build()
        .map_err(|e| ArbornavError::new_err(format!("cannot start the async runtime: {e}")))?;
    Ok(RUNTIME.get_or_init(|| rt))
}

/// A non-negative integer argument that fits `T`, or a `ValueError` naming it.
fn count<T: TryFrom<i64>>(name: &str, value: i64, min: i64) -> PyResult<T> {
    if value < min {
        return Err(PyValueError::new_err(format!(
            "{name} must be at least {min}, got {value}"
        )));
    }
    T::try_from(value).map_err(|_| PyValueError::new_err(format!("{name} is too large: {value}")))
}

fn parse_method(name: &str, what: &str) -> PyResult<Method> {
    name.parse::<Method>()
        .map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}

/// The planner: a method, a seed, the planner options of the CLI and a language-model backend.
#[pyclass(name = "Planner", module = "arbornav", frozen)]
struct PyPlanner {
    method: Method,
    seed: u64,
    opts: PlannerOptions,
    model: Arc<dyn ChatModel>,
}

#[pymethods]
impl PyPlanner {
    #[new]
    #[pyo3(signature = (
        method = "tree", backend = "offline", *, seed = 0, k = 3, gamma = 0.9, aggregator = "sum",
        backup = "robust", step_cost = 0.1, open_plans = "best_plan", prompts = "v3", reasoning = true,
        temperature = 0.7,
        pricing = None, price_as = None, base_url = None, model = None, structured = "auto",
        timeout_secs = 120.0, max_retries = 4, max_concurrency = 8, rpm = None, tpm = None,
        cassette = None, record_cassette = None, manual_dir = PathBuf::from("manual")
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        method: &str,
        backend: &str,
        seed: i64,
        k: i64,
        gamma: f64,
        aggregator: &str,
        backup: &str,
        step_cost: f64,
        open_plans: &str,
        prompts: &str,
        reasoning: bool,
        temperature: f64,
        pricing: Option<PathBuf>,
        price_as: Option<String>,
        base_url: Option<String>,
        model: Option<String>,
        structured: &str,
        timeout_secs: f64,
        max_retries: i64,
        max_concurrency: i64,
        rpm: Option<i64>,
        tpm: Option<i64>,
        cassette: Option<PathBuf>,
        record_cassette: Option<PathBuf>,
        manual_dir: PathBuf,
    ) -> PyResult<Self> {
        let method = parse_method(method, "method")?;
        let backend = match backend {
            "offline" => BackendKind::Offline,
            "openai" => BackendKind::Openai,
            "replay" => BackendKind::Replay,
            "manual" => BackendKind::Manual,
            other => {
                return Err(PyValueError::new_err(format!(
                    "backend: unknown backend {other:?} (offline, openai, replay or manual)"
                )));
            }
        };
        let backup = match backup {
            "robust" => BackupKind::Robust,
            "paper" => BackupKind::Paper,
            other => {
                return Err(PyValueError::new_err(format!(
                    "backup: unknown backup {other:?} (robust or paper)"
                )));
            }
        };
        let open_plans = match open_plans {
            "best_plan" => OpenPlans::BestPlan,
            "nothing" => OpenPlans::Nothing,
            other => {
                return Err(PyValueError::new_err(format!(
                    "open_plans: unknown value {other:?} (best_plan or nothing)"
                )));
            }
        };
        if !gamma.is_finite() {
            return Err(PyValueError::new_err("gamma must be a finite number"));
        }
        if !(temperature.is_finite() && temperature >= 0.0) {
            return Err(PyValueError::new_err(
                "temperature must be a non-negative number",
            ));
        }
        if !(timeout_secs.is_finite() && timeout_secs > 0.0) {
            return Err(PyValueError::new_err(
                "timeout_secs must be a positive number of seconds",
            ));
        }
        let structured = structured
            .parse::<arbornav_llm::StructuredPolicy>()
            .map_err(|e| PyValueError::new_err(format!("structured: {e}")))?;
        if backend == BackendKind::Replay && cassette.is_none() {
            return Err(PyValueError::new_err(
                "cassette: backend=\"replay\" needs cassette=PATH",
            ));
        }
        let model_args = ModelArgs {
            backend,
            base_url,
            model,
            structured,
            timeout_secs,
            max_retries: count("max_retries", max_retries, 0)?,
            max_concurrency: count("max_concurrency", max_concurrency, 1)?,
            rpm: rpm.map(|v| count("rpm", v, 1)).transpose()?,
            tpm: tpm.map(|v| count("tpm", v, 1)).transpose()?,
            cassette,
            record_cassette,
            manual_dir,
        };
        let planner_args = PlannerArgs {
            k: count("k", k, 1)?,
            gamma,
            aggregator: aggregator
                .parse()
                .map_err(|e: String| PyValueError::new_err(format!("aggregator: {e}")))?,
            backup,
            step_cost,
            open_plans,
            prompts: prompts.to_owned(),
            reasoning: if reasoning { OnOff::On } else { OnOff::Off },
            temperature: temperature as f32,
            pricing,
            price_as,
        };
        // The CLI's own checks: their messages name the flag, which is the argument's name here.
        let opts = planner_options(&planner_args, &model_args)
            .map_err(|e| PyValueError::new_err(as_arguments(&format!("{e:#}"))))?;
        let model = build_model(&model_args)
            .map_err(|e| ArbornavError::new_err(as_arguments(&format!("{e:#}"))))?;
        // Built once with the planner's settings, so that wrong ones fail here rather than per episode.
        opts.planner(method, 0, model.clone()).map_err(rust_error)?;
        Ok(Self {
            method,
            seed: count("seed", seed, 0)?,
            opts,
            model,
        })
    }

    /// The method's name (`tree`, `cognition_based`, ...).
    #[getter]
    fn method(&self) -> String {
        self.method.to_string()
    }

    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }

    /// The backend kind (`offline`, `openai`, `replay`, `manual`; `+cassette` when recording one).
    #[getter]
    fn backend(&self) -> String {
        self.model.info().backend
    }

    /// The model id requests are made for.
    #[getter]
    fn model(&self) -> String {
        self.model.info().model
    }

    /// The same planner with another seed (and, if given, another method); the backend is shared.
    #[pyo3(signature = (seed, method = None))]
    fn with_seed(&self, seed: i64, method: Option<&str>) -> PyResult<Self> {
        Ok(Self {
            method: method
                .map(|m| parse_method(m, "method"))
                .transpose()?
                .unwrap_or(self.method),
            seed: count("seed", seed, 0)?,
            opts: self.opts.clone(),
            model: self.model.clone(),
        })
    }

    /// The table caption of this configuration (model, pricing, prompts, K, γ, backup).
    fn caption(&self) -> String {
        self.opts.caption(self.model.info(), ExecutorKind::Perfect)
    }

    fn __repr__(&self) -> String {
        let info = self.model.info();
        format!(
            "Planner(method={:?}, backend={:?}, model={:?}, seed={}, k={}, gamma={}, prompts={:?})",
            self.method.to_string(),
            info.backend,
            info.model,
            self.seed,
            self.opts.k,
            self.opts.gamma,
            self.opts.prompts.to_string()
        )
    }
}

/// The trace as plain Python values, and the summary.
fn episode_output<'py>(
    py: Python<'py>,
    summary: &arbornav_planner::EpisodeSummary,
    trace: &VecSink,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyList>)> {
    let events = PyList::empty(py);
    for e in &trace.0 {
        events.append(serialize(py, e)?)?;
    }
    Ok((serialize(py, summary)?, events))
}

/// Runs one episode of the Python environment `env` with `planner`, recording it to `record` when given.
/// Returns (summary, trace, the exception the environment raised or None).
#[pyfunction]
#[pyo3(signature = (env, planner, record = None))]
fn run_episode<'py>(
    py: Python<'py>,
    env: &Bound<'py, PyAny>,
    planner: &PyPlanner,
    record: Option<PathBuf>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyList>, Option<PyErr>)> {
    let raised: Raised = Arc::new(Mutex::new(None));
    let environment = PyEnvironment::new(env, raised.clone())?;
    let episode = EpisodeRun::with_environment(
        Box::new(environment),
        planner.method,
        planner.seed,
        planner.model.clone(),
        &planner.opts,
        "python",
    )
    .map_err(rust_error)?;
    let rt = runtime()?;
    let mut trace = VecSink::default();
    let result = py.detach(|| rt.block_on(episode.run_recorded(record.as_deref(), &mut trace)));
    let raised = raised.lock().ok().and_then(|mut r| r.take());
    let summary = result.map_err(rust_error)?;
    let (summary, events) = episode_output(py, &summary, &trace)?;
    Ok((summary, events, raised))
}

/// Runs one episode of a scenario (a built-in name or a file) in arbornav-sim, driven from Rust: the
/// episode `arbornav run` runs. Returns (summary, trace).
#[pyfunction]
#[pyo3(signature = (scenario, planner, executor = "perfect", record = None))]
fn run_scenario<'py>(
    py: Python<'py>,
    scenario: &str,
    planner: &PyPlanner,
    executor: &str,
    record: Option<PathBuf>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyList>)> {
    let scenario = load_scenario(scenario).map_err(rust_error)?;
    let kind: ExecutorKind = executor
        .parse()
        .map_err(|e: String| PyValueError::new_err(format!("executor: {e}")))?;
    let executor = Executor::load(kind).map_err(rust_error)?;
    let episode = EpisodeRun::new(
        &scenario,
        planner.method,
        planner.seed,
        planner.model.clone(),
        &planner.opts,
        &executor,
    )
    .map_err(rust_error)?;
    let rt = runtime()?;
    let mut trace = VecSink::default();
    let summary = py
        .detach(|| rt.block_on(episode.run_recorded(record.as_deref(), &mut trace)))
        .map_err(rust_error)?;
    episode_output(py, &summary, &trace)
}

/// A benchmark that reports nothing while it runs (the records are the result).
struct Quiet;

impl Progress for Quiet {
    fn start(&self, _total: u64, _already_done: u64) {}
    fn episode_done(&self, _line: &EpisodeLine, _totals: &Totals) {}
    fn message(&self, _text: &str) {}
    fn finish(&self) {}
}

/// One line of `episodes.jsonl` as a flat record (one column per field, the role statistics summed).
fn flat_record<'py>(py: Python<'py>, line: &EpisodeLine) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let s = &line.summary;
    d.set_item("scenario", &line.key.scenario)?;
    d.set_item("method", line.key.method.to_string())?;
    d.set_item("run", line.key.run)?;
    d.set_item("episode_seed", line.episode_seed)?;
    d.set_item("executor", line.executor.as_str())?;
    d.set_item("success", s.success)?;
    d.set_item("plan_length", s.plan_length)?;
    d.set_item("replans", s.replans)?;
    d.set_item("llm_calls", s.roles.values().map(|r| r.calls).sum::<u32>())?;
    d.set_item(
        "prompt_tokens",
        s.roles.values().map(|r| r.prompt_tokens).sum::<u64>(),
    )?;
    d.set_item(
        "completion_tokens",
        s.roles.values().map(|r| r.completion_tokens).sum::<u64>(),
    )?;
    d.set_item(
        "invalid_answers",
        s.roles.values().map(|r| r.invalid_answers).sum::<u32>(),
    )?;
    d.set_item("cost_usd", s.cost_usd)?;
    d.set_item("sim_time_s", s.sim_time_s)?;
    d.set_item("wall_time_s", s.wall_time_s)?;
    d.set_item("end_reason", s.end_reason.to_string())?;
    d.set_item("mcap", line.mcap.as_deref())?;
    Ok(d)
}

/// Runs the benchmark with `planner`'s options and backend (its method and seed are the benchmark's).
/// Returns (records, ending, errors, table as markdown). Ctrl-C stops it cleanly (recordings closed,
/// finished episodes kept in `out/episodes.jsonl` for `resume=True`) and raises `KeyboardInterrupt`.
#[pyfunction]
#[pyo3(name = "bench", signature = (planner, scenarios, methods, runs, seed, jobs, out, record, resume, cost_cap_usd, executor))]
#[allow(clippy::too_many_arguments)]
fn run_bench<'py>(
    py: Python<'py>,
    planner: &PyPlanner,
    scenarios: Vec<String>,
    methods: Vec<String>,
    runs: i64,
    seed: i64,
    jobs: Option<i64>,
    out: PathBuf,
    record: bool,
    resume: bool,
    cost_cap_usd: Option<f64>,
    executor: &str,
) -> PyResult<(
    Vec<Bound<'py, PyDict>>,
    &'static str,
    Vec<(String, String)>,
    String,
)> {
    if scenarios.is_empty() {
        return Err(PyValueError::new_err("scenarios: none given"));
    }
    if methods.is_empty() {
        return Err(PyValueError::new_err("methods: none given"));
    }
    let methods = methods
        .iter()
        .map(|m| parse_method(m, "methods"))
        .collect::<PyResult<Vec<_>>>()?;
    if let Some(cap) = cost_cap_usd
        && !(cap.is_finite() && cap >= 0.0)
    {
        return Err(PyValueError::new_err(
            "cost_cap_usd must be a non-negative number",
        ));
    }
    let kind: ExecutorKind = executor
        .parse()
        .map_err(|e: String| PyValueError::new_err(format!("executor: {e}")))?;
    let scenarios = scenarios
        .iter()
        .map(|s| load_scenario(s).map(Arc::new))
        .collect::<anyhow::Result<Vec<Arc<Scenario>>>>()
        .map_err(rust_error)?;
    let jobs = match jobs {
        Some(j) => count("jobs", j, 1)?,
        None => std::thread::available_parallelism().map_or(2, |n| n.get()),
    };
    let cfg = BenchConfig {
        scenarios,
        methods,
        runs: count("runs", runs, 1)?,
        seed: count("seed", seed, 0)?,
        jobs,
        cost_cap_usd,
        resume,
        out_dir: out,
        record,
        pace: None,
        planner: planner.opts.clone(),
        executor: Executor::load(kind).map_err(rust_error)?,
        references: Default::default(),
    };
    let rt = runtime()?;
    let model = planner.model.clone();
    let (stop, interrupt) = tokio::sync::watch::channel(false);
    let mut task =
        rt.spawn(
            async move { arbornav::run_benchmark(&cfg, model, Arc::new(Quiet), interrupt).await },
        );
    // Waits in slices, taking the GIL between them to let Python handle Ctrl-C.
    let mut interrupted = false;
    let joined = loop {
        let waited = py.detach(|| {
            rt.block_on(async { tokio::time::timeout(Duration::from_millis(100), &mut task).await })
        });
        if let Ok(joined) = waited {
            break joined;
        }
        if !interrupted && py.check_signals().is_err() {
            interrupted = true;
            let _ = stop.send(true);
        }
    };
    let outcome = joined
        .map_err(|e| ArbornavError::new_err(format!("the benchmark stopped: {e}")))?
        .map_err(rust_error)?;
    if interrupted || outcome.ending == Ending::Interrupted {
        return Err(PyKeyboardInterrupt::new_err(
            "benchmark interrupted: recordings closed; rerun with resume=True to finish",
        ));
    }
    let records = outcome
        .lines
        .iter()
        .map(|l| flat_record(py, l))
        .collect::<PyResult<Vec<_>>>()?;
    let ending = match outcome.ending {
        Ending::Complete => "complete",
        Ending::CostCapReached => "cost_cap_reached",
        Ending::Interrupted => "interrupted",
    };
    let errors = outcome
        .errors
        .iter()
        .map(|(k, e)| (k.stem(), e.clone()))
        .collect();
    Ok((records, ending, errors, outcome.table.to_markdown()))
}

/// Reads a recording back: a dict of its metadata, events, LLM calls, primitives, summary, timeline and
/// integrity. A missing file is a `FileNotFoundError`, a file that is no recording an `ArbornavError`.
#[pyfunction]
fn read_recording<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    if !path.exists() {
        return Err(PyFileNotFoundError::new_err(format!(
            "no such recording: {}",
            path.display()
        )));
    }
    let ep = py
        .detach(|| arbornav_record::read_episode(&path))
        .map_err(rust_error)?;
    let d = PyDict::new(py);
    let meta = PyDict::new(py);
    let m = &ep.meta;
    meta.set_item("scenario", &m.scenario)?;
    meta.set_item("method", m.method.to_string())?;
    meta.set_item("seed", m.seed)?;
    meta.set_item("backend", &m.backend)?;
    meta.set_item("model", &m.model)?;
    meta.set_item("executor", &m.executor)?;
    meta.set_item("versions", m.versions.clone())?;
    meta.set_item("scenario_file_name", m.scenario_file_name.as_deref())?;
    meta.set_item("scenario_text", m.scenario_text.as_deref())?;
    let config = m
        .planner_config
        .as_deref()
        .and_then(|c| serde_json::from_str::<Value>(c).ok());
    meta.set_item("planner_config", config.map(|c| to_py(py, &c)).transpose()?)?;
    d.set_item("meta", meta)?;
    let events = PyList::empty(py);
    let trees = PyList::empty(py);
    for e in &ep.events {
        events.append(serialize(py, e)?)?;
        if let EpisodeEvent::Tree(t) = &e.event {
            let tree = serialize(py, t)?;
            tree.set_item("time_s", e.time_s)?;
            trees.append(tree)?;
        }
    }
    d.set_item("events", events)?;
    d.set_item("trees", trees)?;
    let calls = PyList::empty(py);
    for c in &ep.llm_calls {
        calls.append(serialize(py, c)?)?;
    }
    d.set_item("llm_calls", calls)?;
    let primitives = PyList::empty(py);
    for p in &ep.primitives {
        let item = PyDict::new(py);
        item.set_item("time_s", p.time_s)?;
        item.set_item("step", p.step)?;
        item.set_item("node", p.node.map(|n| n.0))?;
        item.set_item("primitive", to_vocabulary(py, &p.primitive, "Primitive")?)?;
        item.set_item("outcome", to_vocabulary(py, &p.outcome, "SkillOutcome")?)?;
        primitives.append(item)?;
    }
    d.set_item("primitives", primitives)?;
    d.set_item(
        "summary",
        ep.summary.as_ref().map(|s| serialize(py, s)).transpose()?,
    )?;
    d.set_item("message_counts", ep.message_counts.clone())?;
    d.set_item("truncated", ep.truncated)?;
    d.set_item("integrity", ep.integrity.as_str())?;
    d.set_item("notes", ep.notes.clone())?;
    d.set_item("timeline", ep.timeline())?;
    Ok(d)
}

/// arbornav-sim's world of one scenario with the perfect controller (`PerfectEnv`), seen through the
/// Python vocabulary: the methods of the environment protocol, for a Python environment to delegate to.
#[pyclass(name = "SimWorld", module = "arbornav", unsendable)]
struct SimWorld {
    env: PerfectEnv,
}

#[pymethods]
impl SimWorld {
    #[new]
    #[pyo3(signature = (scenario = "S1", seed = 0))]
    fn new(scenario: &str, seed: i64) -> PyResult<Self> {
        let scenario = load_scenario(scenario).map_err(rust_error)?;
        Ok(Self {
            env: PerfectEnv::new(&scenario, count("seed", seed, 0)?),
        })
    }

    fn task<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_vocabulary(py, self.env.task(), "TaskSpec")
    }

    fn observe<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let obs = self.env.observe();
        to_vocabulary(py, &obs, "Observation")
    }

    fn execute<'py>(
        &mut self,
        py: Python<'py>,
        primitive: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let p: arbornav_core::Primitive = vocabulary(primitive, "Primitive", "primitive")?;
        let outcome = self.env.execute(&p);
        to_vocabulary(py, &outcome, "SkillOutcome")
    }

    fn goal_reached(&self) -> bool {
        self.env.goal_reached()
    }

    fn snapshot<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.env
            .snapshot()
            .map(|s| to_vocabulary(py, &s, "WorldSnapshot"))
            .transpose()
    }
}

/// The default robot (`arbornav_core::RobotSpec::default()`), as the plain values of its fields.
#[pyfunction]
fn _default_robot<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
    serialize(py, &arbornav_core::RobotSpec::default())
}

/// The built-in scenario names.
#[pyfunction]
fn builtin_scenarios() -> Vec<&'static str> {
    arbornav_sim::builtin_names()
}

/// The Python module `arbornav._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ArbornavError", py.get_type::<ArbornavError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<PyPlanner>()?;
    m.add_class::<SimWorld>()?;
    m.add_function(wrap_pyfunction!(run_episode, m)?)?;
    m.add_function(wrap_pyfunction!(run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(run_bench, m)?)?;
    m.add_function(wrap_pyfunction!(read_recording, m)?)?;
    m.add_function(wrap_pyfunction!(_default_robot, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_scenarios, m)?)?;
    let training = PyModule::new(py, "training")?;
    training::register(&training)?;
    m.add_submodule(&training)?;
    Ok(())
}
