//! A Python object as an `arbornav_core::Environment`: any object with `task()`, `observe()`,
//! `execute(primitive)` and `goal_reached()` (and optionally `snapshot()` and `take_motion()`).
//!
//! The planner runs with the GIL released; every call into the object takes it back for the call only. An
//! exception raised by the object (or a wrong return type) is kept, reported as the environment's
//! [`Environment::fault`], and the planner ends the episode as a failure with its message.

use crate::convert::{to_vocabulary, vocabulary};
use arbornav_core::{Environment, FailureReason, Observation, Primitive, RobotState, SkillOutcome, TaskSpec, Vec3};
use arbornav_trace::{GroundTruth, WorldSnapshot};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyList;
use std::cell::RefCell;
use std::sync::{Arc, Mutex};

/// The first exception an environment raised, shared with the caller of the episode.
pub type Raised = Arc<Mutex<Option<PyErr>>>;

pub struct PyEnvironment {
    obj: Py<PyAny>,
    task: TaskSpec,
    has_snapshot: bool,
    has_motion: bool,
    /// Why the environment cannot go on (the first exception's message); a cell, because `goal_reached`
    /// and `snapshot` take `&self` and may fail too.
    fault: RefCell<Option<String>>,
    raised: Raised,
    last_observation: Option<Observation>,
}

/// `Type: message` of a Python exception.
pub fn describe(py: Python<'_>, err: &PyErr) -> String {
    let name = err
        .get_type(py)
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "Exception".to_string());
    format!("{name}: {}", err.value(py))
}

impl PyEnvironment {
    /// Checks that `obj` has the protocol's methods and reads its task (an error here is raised to the
    /// caller: no episode has started).
    pub fn new(obj: &Bound<'_, PyAny>, raised: Raised) -> PyResult<Self> {
        for method in ["task", "observe", "execute", "goal_reached"] {
            let callable = obj
                .getattr(method)
                .map(|m| m.is_callable())
                .unwrap_or(false);
            if !callable {
                return Err(PyTypeError::new_err(format!(
                    "env: {} has no method {method}() (an environment needs task(), observe(), \
                     execute(primitive) and goal_reached())",
                    obj.get_type().name()?
                )));
            }
        }
        let has = |name: &str| obj.getattr(name).map(|m| m.is_callable()).unwrap_or(false);
        let task_obj = obj.call_method0("task")?;
        let task: TaskSpec = vocabulary(&task_obj, "TaskSpec", "env.task()")?;
        Ok(Self {
            obj: obj.clone().unbind(),
            task,
            has_snapshot: has("snapshot"),
            has_motion: has("take_motion"),
            fault: RefCell::new(None),
            raised,
            last_observation: None,
        })
    }

    /// Keeps the first failure: its message becomes the fault, the exception goes to the caller.
    fn fail(&self, py: Python<'_>, call: &str, err: PyErr) {
        let mut fault = self.fault.borrow_mut();
        if fault.is_none() {
            *fault = Some(format!("{call} raised {}", describe(py, &err)));
            if let Ok(mut slot) = self.raised.lock() {
                slot.get_or_insert(err);
            }
        }
    }

    /// What the planner is shown when `observe()` failed: the last good observation, or the robot at the
    /// origin with nothing seen (the episode ends right after).
    fn failed(&self) -> bool {
        self.fault.borrow().is_some()
    }

    fn stand_in(&self) -> Observation {
        self.last_observation.clone().unwrap_or(Observation {
            step: 0,
            time_s: 0.0,
            robot: RobotState {
                position_m: Vec3::new(0.0, 0.0, 0.0),
                yaw_rad: 0.0,
                standing_on: None,
            },
            objects: Vec::new(),
            new_objects: Vec::new(),
            revised_objects: Vec::new(),
            seen_on_the_way: Vec::new(),
        })
    }
}

impl Environment for PyEnvironment {
    fn task(&self) -> &TaskSpec {
        &self.task
    }

    fn observe(&mut self) -> Observation {
        if self.failed() {
            return self.stand_in();
        }
        Python::attach(|py| {
            let result = self
                .obj
                .bind(py)
                .call_method0("observe")
                .and_then(|o| vocabulary::<Observation>(&o, "Observation", "env.observe()"));
            match result {
                Ok(obs) => {
                    self.last_observation = Some(obs.clone());
                    obs
                }
                Err(err) => {
                    self.fail(py, "observe()", err);
                    self.stand_in()
                }
            }
        })
    }

    fn execute(&mut self, primitive: &Primitive) -> SkillOutcome {
        if let Some(fault) = self.fault() {
            return SkillOutcome::failed(FailureReason::Stuck, fault, 0.0);
        }
        Python::attach(|py| {
            let result = to_vocabulary(py, primitive, "Primitive")
                .and_then(|p| self.obj.bind(py).call_method1("execute", (p,)))
                .and_then(|o| {
                    vocabulary::<SkillOutcome>(&o, "SkillOutcome", "env.execute(primitive)")
                });
            match result {
                Ok(outcome) => outcome,
                Err(err) => {
                    self.fail(py, "execute()", err);
                    let detail = self.fault().unwrap_or_default();
                    SkillOutcome::failed(FailureReason::Stuck, detail, 0.0)
                }
            }
        })
    }

    fn goal_reached(&self) -> bool {
        if self.failed() {
            return false;
        }
        Python::attach(|py| {
            let result = self
                .obj
                .bind(py)
                .call_method0("goal_reached")
                .and_then(|v| {
                    v.extract::<bool>().map_err(|_| {
                        PyTypeError::new_err(format!(
                            "env.goal_reached() must return a bool, got {}",
                            v.get_type()
                                .name()
                                .map(|n| n.to_string())
                                .unwrap_or_default()
                        ))
                    })
                });
            result.unwrap_or_else(|err| {
                self.fail(py, "goal_reached()", err);
                false
            })
        })
    }

    fn fault(&self) -> Option<String> {
        self.fault.borrow().clone()
    }
}

impl GroundTruth for PyEnvironment {
    fn snapshot(&self) -> Option<WorldSnapshot> {
        if !self.has_snapshot || self.failed() {
            return None;
        }
        Python::attach(|py| {
            let result = self.obj.bind(py).call_method0("snapshot").and_then(|v| {
                if v.is_none() {
                    Ok(None)
                } else {
                    vocabulary::<WorldSnapshot>(&v, "WorldSnapshot", "env.snapshot()").map(Some)
                }
            });
            result.unwrap_or_else(|err| {
                self.fail(py, "snapshot()", err);
                None
            })
        })
    }

    fn take_motion(&mut self) -> Vec<WorldSnapshot> {
        if !self.has_motion || self.failed() {
            return Vec::new();
        }
        Python::attach(|py| {
            let result = self
                .obj
                .bind(py)
                .call_method0("take_motion")
                .and_then(|frames| {
                    let list = frames.cast_into::<PyList>().map_err(|_| {
                        PyTypeError::new_err(
                            "env.take_motion() must return a list of arbornav.WorldSnapshot",
                        )
                    })?;
                    list.iter()
                        .enumerate()
                        .map(|(i, f)| {
                            vocabulary::<WorldSnapshot>(
                                &f,
                                "WorldSnapshot",
                                &format!("env.take_motion()[{i}]"),
                            )
                        })
                        .collect::<PyResult<Vec<_>>>()
                });
            match result {
                Ok(frames) => frames,
                Err(err) => {
                    self.fail(py, "take_motion()", err);
                    Vec::new()
                }
            }
        })
    }
}
