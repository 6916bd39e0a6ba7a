//! Skill policies: an ONNX graph, run in a fixed order of operations by [`crate::graph`] so that it
//! acts the same on every CPU, and its JSON sidecar (`docs/policies.md`).
//!
//! Loading checks everything a wrong file could get wrong before the first step: the sidecar's format,
//! skill, observation layout (dimension and names, against [`SkillLayout`]), action layout and control
//! rate; the graph's declared input shape; and one forward pass on zeros that must give `[1, 3]` finite
//! actions. Every error names the file and, for shapes, the shape expected.

use crate::SkillError;
use crate::graph::{Graph, runtime_inputs};
use crate::skill::{ACTION_NAMES, ACTION_SCALE, CONTROL_HZ, SkillLayout};
use arbornav_core::SkillKind;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tract_onnx::pb;
use tract_onnx::prelude::Framework;

/// The sidecar format this version reads.
pub const SIDECAR_FORMAT: &str = "arbornav-policy/1";

/// The JSON file beside a policy's ONNX graph.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sidecar {
    pub format: String,
    pub skill: SkillKind,
    /// File name of the graph, relative to the sidecar.
    pub onnx: String,
    pub observation: ObservationSpec,
    pub action: ActionSpec,
    /// `"in_graph"`: the observation normalizer is part of the graph.
    pub normalization: String,
    pub control_hz: f64,
    pub training: serde_json::Value,
    pub evaluation: Evaluation,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationSpec {
    pub dim: usize,
    pub names: Vec<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionSpec {
    pub dim: usize,
    pub names: Vec<String>,
    pub scale: Vec<f64>,
    pub clip: f64,
}

/// How the policy did when it was trained.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    pub episodes: u32,
    pub success_rate: f64,
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

/// One loaded skill policy.
#[derive(Clone)]
pub struct Policy {
    skill: SkillKind,
    obs_dim: usize,
    sidecar: Sidecar,
    origin: PathBuf,
    /// `sha256:<hex>` of the graph's bytes.
    digest: String,
    /// The graph, run in a fixed order of operations ([`crate::graph`]).
    graph: Arc<Graph>,
}

impl std::fmt::Debug for Policy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Policy")
            .field("skill", &self.skill)
            .field("obs_dim", &self.obs_dim)
            .field("origin", &self.origin)
            .finish()
    }
}

fn shape_text(dim: usize) -> String {
    format!("[1, {dim}]")
}

impl Policy {
    /// Loads `<dir>/<skill>.json` and the graph it names.
    pub fn load(dir: &Path, skill: SkillKind) -> Result<Self, SkillError> {
        let sidecar_path = dir.join(format!("{}.json", skill.as_str()));
        let text = std::fs::read_to_string(&sidecar_path)
            .map_err(|e| SkillError::policy(&sidecar_path, format!("cannot read: {e}")))?;
        let sidecar = parse_sidecar(&text, &sidecar_path, skill)?;
        let graph_path = dir.join(&sidecar.onnx);
        let bytes = std::fs::read(&graph_path)
            .map_err(|e| SkillError::policy(&graph_path, format!("cannot read: {e}")))?;
        Self::from_parts(sidecar, &bytes, graph_path)
    }

    /// A policy from a sidecar's text and a graph's bytes; `origin` names them in errors.
    pub fn from_bytes(
        skill: SkillKind,
        sidecar_json: &str,
        onnx: &[u8],
        origin: impl Into<PathBuf>,
    ) -> Result<Self, SkillError> {
        let origin = origin.into();
        let sidecar = parse_sidecar(sidecar_json, &origin, skill)?;
        Self::from_parts(sidecar, onnx, origin)
    }

    fn from_parts(sidecar: Sidecar, onnx: &[u8], origin: PathBuf) -> Result<Self, SkillError> {
        let skill = sidecar.skill;
        let dim = sidecar.observation.dim;
        let err = |reason: String| SkillError::policy(&origin, reason);
        let model = tract_onnx::onnx()
            .proto_model_for_read(&mut std::io::Cursor::new(onnx))
            .map_err(|e| err(format!("not a readable ONNX model: {e}")))?;
        let Some(graph_proto) = model.graph.as_ref() else {
            return Err(err("not a readable ONNX model: it holds no graph".into()));
        };
        // The declared input shape, where the graph declares one, must be the layout's.
        let declared: Vec<Option<i64>> = runtime_inputs(graph_proto)
            .first()
            .and_then(|i| i.r#type.as_ref())
            .and_then(|t| match &t.value {
                Some(pb::type_proto::Value::TensorType(t)) => t.shape.as_ref(),
                None => None,
            })
            .map(|shape| {
                shape
                    .dim
                    .iter()
                    .map(|d| match d.value {
                        Some(pb::tensor_shape_proto::dimension::Value::DimValue(v)) => Some(v),
                        _ => None,
                    })
                    .collect()
            })
            .unwrap_or_default();
        let fits = match declared.as_slice() {
            [] | [_, None] => true,
            [_, Some(n)] => i64::try_from(dim).ok() == Some(*n),
            _ => false,
        };
        if !fits {
            let shown: Vec<String> = declared
                .iter()
                .map(|d| d.map_or_else(|| "?".to_string(), |d| d.to_string()))
                .collect();
            return Err(err(format!(
                "the graph takes input [{}], but the {} observation is {}",
                shown.join(", "),
                skill.as_str(),
                shape_text(dim)
            )));
        }
        let graph = Graph::compile(&model, dim).map_err(|reason| {
            err(format!(
                "the graph does not run on a {} f32 input: {reason}",
                shape_text(dim)
            ))
        })?;
        if graph.output_dim() != 3 {
            return Err(err(format!(
                "the graph gives output [1, {}], a policy gives [1, 3] actions",
                graph.output_dim()
            )));
        }
        let policy = Policy {
            skill,
            obs_dim: dim,
            sidecar,
            origin: origin.clone(),
            digest: format!(
                "sha256:{}",
                Sha256::digest(onnx)
                    .iter()
                    .map(|b| format!("{b:02x}"))
                    .collect::<String>()
            ),
            graph: Arc::new(graph),
        };
        let probe = policy.act(&vec![0.0; dim])?;
        if probe.iter().any(|a| !a.is_finite()) {
            return Err(err(
                "the graph gives non-finite actions on a zero observation".into(),
            ));
        }
        Ok(policy)
    }

    pub fn skill(&self) -> SkillKind {
        self.skill
    }
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    pub fn sidecar(&self) -> &Sidecar {
        &self.sidecar
    }
    /// `sha256:<hex>` of the ONNX graph's bytes (recorded with every physics episode).
    pub fn digest(&self) -> &str {
        &self.digest
    }

    /// The file the policy was loaded from.
    pub fn origin(&self) -> &Path {
        &self.origin
    }

    /// The action for one observation, clipped to [-1, 1] (non-finite outputs read as 0).
    pub fn act(&self, obs: &[f32]) -> Result<[f32; 3], SkillError> {
        let err = |reason: String| SkillError::policy(&self.origin, reason);
        if obs.len() != self.obs_dim {
            return Err(err(format!(
                "observation of {} values given, the policy takes {}",
                obs.len(),
                shape_text(self.obs_dim)
            )));
        }
        let out = self.graph.run(obs);
        let mut a = [0.0f32; 3];
        for (slot, x) in a.iter_mut().zip(&out) {
            *slot = if x.is_finite() {
                x.clamp(-1.0, 1.0)
            } else {
                0.0
            };
        }
        Ok(a)
    }
}

fn parse_sidecar(text: &str, path: &Path, skill: SkillKind) -> Result<Sidecar, SkillError> {
    let err = |reason: String| SkillError::policy(path, reason);
    let s: Sidecar =
        serde_json::from_str(text).map_err(|e| err(format!("not a policy sidecar: {e}")))?;
    if s.format != SIDECAR_FORMAT {
        return Err(err(format!(
            "format `{}`, this version reads `{SIDECAR_FORMAT}`",
            s.format
        )));
    }
    if s.skill != skill {
        return Err(err(format!(
            "is a {} policy, {} was expected",
            s.skill.as_str(),
            skill.as_str()
        )));
    }
    let layout = SkillLayout::of(skill);
    if s.observation.dim != layout.obs_dim() || s.observation.names != layout.observation_names {
        return Err(err(format!(
            "observation layout ({} values) differs from this version's {} layout (expected shape {}: {})",
            s.observation.dim,
            skill.as_str(),
            shape_text(layout.obs_dim()),
            layout.observation_names.join(", ")
        )));
    }
    if s.action.dim != 3
        || s.action.names != ACTION_NAMES
        || s.action.scale != ACTION_SCALE
        || s.action.clip != 1.0
    {
        return Err(err(format!(
            "action layout differs from this version's: 3 actions {:?} scaled by {:?}, clipped to 1",
            ACTION_NAMES, ACTION_SCALE
        )));
    }
    if s.normalization != "in_graph" {
        return Err(err(format!(
            "normalization `{}`: this version runs graphs with the normalizer inside (`in_graph`)",
            s.normalization
        )));
    }
    if (s.control_hz - CONTROL_HZ).abs() > 1e-9 {
        return Err(err(format!(
            "trained at {} Hz, this version runs policies at {CONTROL_HZ} Hz",
            s.control_hz
        )));
    }
    if Path::new(&s.onnx).components().count() != 1 {
        return Err(err(format!(
            "`onnx` must be a file name beside the sidecar, got `{}`",
            s.onnx
        )));
    }
    Ok(s)
}

/// Where the embedded policies say they come from (their [`Policy::origin`] lies below it).
pub const EMBEDDED_POLICIES: &str = "embedded:policies";

/// The committed `policies/` of the repository, built into the binary (as the scenarios are), so that a
/// copied or installed binary runs the physics executor wherever it is: (skill, sidecar, graph file name,
/// graph bytes). Cargo rebuilds the crate when one of these files changes.
const EMBEDDED: [(SkillKind, &str, &str, &[u8]); 3] = [
    (
        SkillKind::WalkTo,
        include_str!("../../../policies/walk_to.json"),
        "walk_to.onnx",
        include_bytes!("../../../policies/walk_to.onnx"),
    ),
    (
        SkillKind::PushTo,
        include_str!("../../../policies/push_to.json"),
        "push_to.onnx",
        include_bytes!("../../../policies/push_to.onnx"),
    ),
    (
        SkillKind::ClimbOnto,
        include_str!("../../../policies/climb_onto.json"),
        "climb_onto.onnx",
        include_bytes!("../../../policies/climb_onto.onnx"),
    ),
];

/// The three skill policies the physics executor runs.
#[derive(Clone, Debug)]
pub struct PolicySet {
    pub walk_to: Policy,
    pub push_to: Policy,
    pub climb_onto: Policy,
}

impl PolicySet {
    /// Loads `walk_to`, `push_to` and `climb_onto` from `dir` (each `<skill>.json` + its graph).
    pub fn load_dir(dir: &Path) -> Result<Self, SkillError> {
        Ok(Self {
            walk_to: Policy::load(dir, SkillKind::WalkTo)?,
            push_to: Policy::load(dir, SkillKind::PushTo)?,
            climb_onto: Policy::load(dir, SkillKind::ClimbOnto)?,
        })
    }

    /// The committed policies as built into the binary (checked like files on disk).
    pub fn embedded() -> Result<Self, SkillError> {
        let load = |skill: SkillKind| {
            let Some((_, sidecar, graph_name, graph)) = EMBEDDED.iter().find(|(s, ..)| *s == skill)
            else {
                return Err(SkillError::policy(
                    Path::new(EMBEDDED_POLICIES),
                    format!("no embedded {} policy", skill.as_str()),
                ));
            };
            let dir = Path::new(EMBEDDED_POLICIES);
            let sidecar_path = dir.join(format!("{}.json", skill.as_str()));
            let parsed = parse_sidecar(sidecar, &sidecar_path, skill)?;
            if parsed.onnx != *graph_name {
                return Err(SkillError::policy(
                    &sidecar_path,
                    format!(
                        "names the graph `{}`, but `{graph_name}` is the one embedded",
                        parsed.onnx
                    ),
                ));
            }
            Policy::from_parts(parsed, graph, dir.join(graph_name))
        };
        Ok(Self {
            walk_to: load(SkillKind::WalkTo)?,
            push_to: load(SkillKind::PushTo)?,
            climb_onto: load(SkillKind::ClimbOnto)?,
        })
    }

    /// The policies of the folder named by the `ARBORNAV_POLICIES` environment variable when it is set,
    /// else the committed ones built into the binary ([`PolicySet::embedded`]).
    pub fn builtin() -> Result<Arc<PolicySet>, SkillError> {
        Ok(Arc::new(match std::env::var_os("ARBORNAV_POLICIES") {
            Some(dir) => Self::load_dir(&PathBuf::from(dir))?,
            None => Self::embedded()?,
        }))
    }

    /// Where the policies were loaded from: a folder, or [`EMBEDDED_POLICIES`].
    pub fn source(&self) -> &Path {
        self.walk_to.origin().parent().unwrap_or(Path::new(""))
    }

    /// The policy of a skill.
    pub fn get(&self, skill: SkillKind) -> &Policy {
        match skill {
            SkillKind::WalkTo => &self.walk_to,
            SkillKind::PushTo => &self.push_to,
            SkillKind::ClimbOnto => &self.climb_onto,
        }
    }
}
