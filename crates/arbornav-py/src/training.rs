//! `arbornav.training`: arbornav's vectorized skill environments for Python.
//!
//! A thin PyO3 wrapper over [`arbornav_skills::train::SkillVecEnv`]: the same Rust simulator (Rapier world,
//! locomotion layer, skill observations and rewards) that the physics executor runs, batched for PPO.
//! Everything that defines a skill (observation, reward, reset randomization, success) lives in
//! `arbornav-skills`; this module only converts between numpy arrays and the flat row-major buffers of the
//! Rust API, and turns every error into a Python `ValueError`. It must never panic on input from Python.
//!
//! ```python
//! import numpy as np
//! from arbornav import training
//! env = training.SkillVecEnv("walk_to", num_envs=64, seed=0)
//! obs = env.reset()                                   # float32 (64, env.obs_dim)
//! obs, reward, terminated, truncated, success = env.step(np.zeros((64, 3), np.float32))
//! ```
//!
//! Built with maturin (`pip install ./crates/arbornav-py`); see `training/README.md`.

use crate::panic_text;
use arbornav_core::SkillKind;
use arbornav_skills::Policy;
use arbornav_skills::train::SkillVecEnv as RustSkillVecEnv;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// The skill named `name` ("walk_to", "push_to", "climb_onto"), or a `ValueError` listing the names.
fn parse_skill(name: &str) -> PyResult<SkillKind> {
    SkillKind::ALL
        .into_iter()
        .find(|kind| kind.as_str() == name)
        .ok_or_else(|| {
            let known: Vec<&str> = SkillKind::ALL.iter().map(|kind| kind.as_str()).collect();
            PyValueError::new_err(format!(
                "unknown skill {name:?}: expected one of {}",
                known.join(", ")
            ))
        })
}

/// The five arrays returned by `SkillVecEnv.step`.
type StepArrays<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
);

/// `num_envs` independent episodes of one skill, stepped together at the skill's control rate.
///
/// `SkillVecEnv(skill, num_envs, seed)`: `skill` is "walk_to", "push_to" or "climb_onto". The same seed gives
/// the same episodes. Episodes reset automatically: an environment whose episode ended (terminated or
/// truncated) returns the first observation of its next episode from `step`.
///
/// A panic inside the simulator (a bug, never expected) does not abort Python: `step` raises
/// `RuntimeError` naming it, and every later `step` raises too until `reset()` rebuilds all the episodes.
#[pyclass(name = "SkillVecEnv", module = "arbornav.training", unsendable)]
struct SkillVecEnv {
    inner: RustSkillVecEnv,
    skill: SkillKind,
    /// Set when the simulator panicked: its state may be half-updated until the next `reset()`.
    poisoned: Option<String>,
}

#[pymethods]
impl SkillVecEnv {
    #[new]
    #[pyo3(signature = (skill, num_envs, seed = 0))]
    fn new(skill: &str, num_envs: i64, seed: u64) -> PyResult<Self> {
        let kind = parse_skill(skill)?;
        let num_envs = usize::try_from(num_envs)
            .ok()
            .filter(|&n| n > 0)
            .ok_or_else(|| {
                PyValueError::new_err(format!("num_envs must be at least 1, got {num_envs}"))
            })?;
        let inner = RustSkillVecEnv::new(kind, num_envs, seed).map_err(|err| {
            PyValueError::new_err(format!("cannot create the {skill} environments: {err}"))
        })?;
        Ok(Self {
            inner,
            skill: kind,
            poisoned: None,
        })
    }

    /// The skill's name.
    #[getter]
    fn skill(&self) -> &'static str {
        self.skill.as_str()
    }

    /// Number of environments stepped together.
    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }

    /// Length of one observation vector.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }

    /// Length of one action vector (3: vx, vy, wz, each in [-1, 1] before scaling).
    #[getter]
    fn act_dim(&self) -> usize {
        self.inner.act_dim()
    }

    /// Control steps after which an episode is truncated.
    #[getter]
    fn max_episode_steps(&self) -> u32 {
        self.inner.max_episode_steps()
    }

    /// The observation and action layout as a JSON string (the policy sidecar's source of names).
    fn layout_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner.layout())
            .map_err(|err| PyValueError::new_err(format!("cannot serialize the layout: {err}")))
    }

    /// The observation and action layout as a dict (skill, observation names, action names and scales,
    /// control rate).
    fn layout<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let text = self.layout_json()?;
        let value = py.import("json")?.call_method1("loads", (text,))?;
        Ok(value.cast_into::<PyDict>()?)
    }

    /// Start a new episode in every environment; returns float32 observations (num_envs, obs_dim).
    fn reset<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let obs = catch_unwind(AssertUnwindSafe(|| self.inner.reset()))
            .map_err(|payload| {
                let text = panic_text(payload.as_ref());
                self.poisoned = Some(text.clone());
                PyRuntimeError::new_err(format!("the simulator panicked in reset: {text}"))
            })?
            .map_err(|err| PyValueError::new_err(format!("reset failed: {err}")))?;
        self.poisoned = None;
        self.rows(py, obs, "reset")
    }

    /// Apply one action per environment, float32-convertible of shape (num_envs, act_dim); returns
    /// `(obs, reward, terminated, truncated, success)`: obs float32 (num_envs, obs_dim), reward float32
    /// (num_envs,), the flags bool (num_envs,).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<StepArrays<'py>> {
        if let Some(text) = &self.poisoned {
            return Err(PyRuntimeError::new_err(format!(
                "the simulator panicked ({text}): call reset() before stepping again"
            )));
        }
        let (num_envs, act_dim) = (self.inner.num_envs(), self.inner.act_dim());
        let array = py
            .import("numpy")?
            .call_method1("ascontiguousarray", (actions, "float32"))
            .map_err(|err| {
                PyValueError::new_err(format!(
                    "actions must be a float array of shape ({num_envs}, {act_dim}): {err}"
                ))
            })?;
        let array = array.cast_into::<PyArray2<f32>>().map_err(|_| {
            PyValueError::new_err(format!(
                "actions must be a 2-D array of shape ({num_envs}, {act_dim})"
            ))
        })?;
        let shape = array.shape();
        if shape != [num_envs, act_dim] {
            return Err(PyValueError::new_err(format!(
                "actions have shape ({}, {}), expected ({num_envs}, {act_dim})",
                shape[0], shape[1]
            )));
        }
        let readonly = array.readonly();
        let flat = readonly
            .as_slice()
            .map_err(|err| PyValueError::new_err(format!("actions are not contiguous: {err}")))?;
        if let Some(index) = flat.iter().position(|a| !a.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "action {} of environment {} is not finite ({})",
                index % act_dim,
                index / act_dim,
                flat[index]
            )));
        }
        let batch = catch_unwind(AssertUnwindSafe(|| self.inner.step(flat)))
            .map_err(|payload| {
                let text = panic_text(payload.as_ref());
                self.poisoned = Some(text.clone());
                PyRuntimeError::new_err(format!("the simulator panicked in step: {text}"))
            })?
            .map_err(|err| PyValueError::new_err(format!("step failed: {err}")))?;
        let obs = self.rows(py, batch.obs, "step")?;
        Ok((
            obs,
            batch.reward.into_pyarray(py),
            batch.terminated.into_pyarray(py),
            batch.truncated.into_pyarray(py),
            batch.success.into_pyarray(py),
        ))
    }

    fn __repr__(&self) -> String {
        format!(
            "SkillVecEnv(skill={:?}, num_envs={}, obs_dim={}, act_dim={})",
            self.skill.as_str(),
            self.inner.num_envs(),
            self.inner.obs_dim(),
            self.inner.act_dim()
        )
    }
}

impl SkillVecEnv {
    /// A flat row-major buffer as a (num_envs, obs_dim) array; a length mismatch (a bug on the Rust side)
    /// is a `ValueError`, not a panic.
    fn rows<'py>(
        &self,
        py: Python<'py>,
        flat: Vec<f32>,
        what: &str,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let shape = (self.inner.num_envs(), self.inner.obs_dim());
        let len = flat.len();
        Array2::from_shape_vec(shape, flat)
            .map(|array| array.into_pyarray(py))
            .map_err(|err| {
                PyValueError::new_err(format!(
                    "{what} returned {len} observation values, expected {} x {}: {err}",
                    shape.0, shape.1
                ))
            })
    }
}

/// A committed-format policy (`<dir>/<skill>.json` + its ONNX graph) loaded exactly as the physics executor
/// loads it (`arbornav_skills::Policy`: sidecar checks, then tract), so that training can check its exported
/// files with the runtime that will run them.
///
/// `TractPolicy(dir, skill)`; `act(obs)` takes float32 (n, obs_dim) and returns the clipped actions (n, 3).
#[pyclass(name = "TractPolicy", module = "arbornav.training", unsendable)]
struct TractPolicy {
    inner: Policy,
}

#[pymethods]
impl TractPolicy {
    #[new]
    fn new(dir: std::path::PathBuf, skill: &str) -> PyResult<Self> {
        let kind = parse_skill(skill)?;
        let inner =
            Policy::load(&dir, kind).map_err(|err| PyValueError::new_err(err.to_string()))?;
        Ok(Self { inner })
    }

    /// Length of the observation vector the policy takes.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }

    /// One tract forward pass per row: float32 (n, obs_dim) -> float32 (n, 3), clipped to [-1, 1].
    fn act<'py>(
        &self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let dim = self.inner.obs_dim();
        let array = py
            .import("numpy")?
            .call_method1("ascontiguousarray", (obs, "float32"))?
            .cast_into::<PyArray2<f32>>()
            .map_err(|_| {
                PyValueError::new_err(format!("observations must be a 2-D array (n, {dim})"))
            })?;
        let readonly = array.readonly();
        let view = readonly.as_array();
        if view.ncols() != dim {
            return Err(PyValueError::new_err(format!(
                "observations have {} columns, the policy takes {dim}",
                view.ncols()
            )));
        }
        let mut out = Vec::with_capacity(view.nrows() * 3);
        for row in view.rows() {
            let row: Vec<f32> = row.iter().copied().collect();
            let a = self
                .inner
                .act(&row)
                .map_err(|err| PyValueError::new_err(err.to_string()))?;
            out.extend(a);
        }
        Array2::from_shape_vec((view.nrows(), 3), out)
            .map(|a| a.into_pyarray(py))
            .map_err(|err| PyValueError::new_err(format!("cannot shape the actions: {err}")))
    }
}

/// The fingerprint of the simulator this binding was built with, as `skill`'s policy meets it
/// (`arbornav_skills::simulator_fingerprint`): training writes it into each sidecar, and CI fails when a
/// committed policy's differs from the current one.
#[pyfunction]
fn simulator_fingerprint(py: Python<'_>, skill: &str) -> PyResult<String> {
    let kind = parse_skill(skill)?;
    py.detach(|| arbornav_skills::simulator_fingerprint(kind))
        .map_err(|err| PyRuntimeError::new_err(err.to_string()))
}

/// Fills the submodule `arbornav._native.training` (re-exported as `arbornav.training`).
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<SkillVecEnv>()?;
    m.add_class::<TractPolicy>()?;
    m.add_function(wrap_pyfunction!(simulator_fingerprint, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    let skills: Vec<&str> = SkillKind::ALL.iter().map(|kind| kind.as_str()).collect();
    m.add("SKILLS", skills)?;
    Ok(())
}
