//! What a recording says about itself: the file's `arbornav` metadata record and the scenario attachment.

use arbornav_llm::BackendInfo;
use arbornav_trace::Method;
use std::collections::BTreeMap;

/// Name of the MCAP metadata record that describes the episode.
pub const METADATA_NAME: &str = "arbornav";

/// Value of the `format` metadata key; changes when the layout of the file changes incompatibly.
pub const FORMAT: &str = "arbornav-episode/1";

/// The executor of recordings whose metadata names none (written before executors could be chosen).
pub const DEFAULT_EXECUTOR: &str = "perfect";

/// Prefix of the metadata keys that carry component versions (`version.arbornav-record` = `0.1.0`).
const VERSION_PREFIX: &str = "version.";

/// Describes the episode a recording holds. Written as the file's `arbornav` metadata record (and the
/// scenario file as an attachment) before any message, so that even a truncated file has it.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordingMeta {
    /// Scenario name ("S1").
    pub scenario: String,
    pub method: Method,
    pub seed: u64,
    /// Backend kind ("openai", "replay", "offline", ...).
    pub backend: String,
    /// Model id.
    pub model: String,
    /// Component name → version (this crate adds its own as `arbornav-record`).
    pub versions: BTreeMap<String, String>,
    /// File name of the scenario file, stored as the attachment's name.
    pub scenario_file_name: Option<String>,
    /// Text of the scenario file, stored as an attachment so that the recording can be replayed alone.
    pub scenario_text: Option<String>,
    /// The planner's configuration as JSON (`arbornav_trace::PlannerConfig`), so that a replay can rebuild
    /// the same planner.
    pub planner_config: Option<String>,
    /// Which executor ran the primitives: `perfect` (the perfect controller) or `physics` (the skill
    /// policies in Rapier). Metadata key `executor`; a recording without it was made by `perfect`.
    pub executor: String,
}

impl RecordingMeta {
    /// Metadata for an episode, with this crate's version already in `versions`.
    pub fn new(
        scenario: impl Into<String>,
        method: Method,
        seed: u64,
        backend: &BackendInfo,
    ) -> Self {
        let mut versions = BTreeMap::new();
        versions.insert(
            "arbornav-record".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        );
        Self {
            scenario: scenario.into(),
            method,
            seed,
            backend: backend.backend.clone(),
            model: backend.model.clone(),
            versions,
            scenario_file_name: None,
            scenario_text: None,
            planner_config: None,
            executor: DEFAULT_EXECUTOR.to_string(),
        }
    }

    /// Names the executor that ran the primitives (`perfect`, `physics`).
    pub fn with_executor(mut self, executor: impl Into<String>) -> Self {
        self.executor = executor.into();
        self
    }

    /// Attaches the scenario file (its name, e.g. `S1.toml`, and its text).
    pub fn with_scenario_file(
        mut self,
        file_name: impl Into<String>,
        text: impl Into<String>,
    ) -> Self {
        self.scenario_file_name = Some(file_name.into());
        self.scenario_text = Some(text.into());
        self
    }

    /// Stores the planner configuration (JSON) for replays.
    pub fn with_planner_config(mut self, json: impl Into<String>) -> Self {
        self.planner_config = Some(json.into());
        self
    }

    /// Adds a component version.
    pub fn with_version(
        mut self,
        component: impl Into<String>,
        version: impl Into<String>,
    ) -> Self {
        self.versions.insert(component.into(), version.into());
        self
    }

    /// A file name for this episode's recording: `S1-tree-seed3.mcap` (characters other than ASCII
    /// letters, digits, `-`, `_` and `.` in the scenario name become `_`).
    pub fn file_name(&self) -> String {
        let scenario: String = self
            .scenario
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        format!("{scenario}-{}-seed{}.mcap", self.method.as_str(), self.seed)
    }

    /// Name of the scenario attachment, if there is a scenario text to attach.
    pub(crate) fn attachment_name(&self) -> Option<String> {
        self.scenario_text.as_ref().map(|_| {
            self.scenario_file_name
                .clone()
                .unwrap_or_else(|| "scenario.txt".to_string())
        })
    }

    /// The key/value pairs of the metadata record.
    pub(crate) fn to_metadata(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        m.insert("format".to_string(), FORMAT.to_string());
        m.insert("scenario".to_string(), self.scenario.clone());
        m.insert("method".to_string(), self.method.as_str().to_string());
        m.insert("seed".to_string(), self.seed.to_string());
        m.insert("backend".to_string(), self.backend.clone());
        m.insert("model".to_string(), self.model.clone());
        m.insert("executor".to_string(), self.executor.clone());
        if let Some(name) = self.attachment_name() {
            m.insert("scenario_file".to_string(), name);
        }
        if let Some(config) = &self.planner_config {
            m.insert("planner_config".to_string(), config.clone());
        }
        for (component, version) in &self.versions {
            m.insert(format!("{VERSION_PREFIX}{component}"), version.clone());
        }
        m
    }

    /// Parses the metadata record; the scenario text comes from the attachment, found by the caller.
    pub(crate) fn from_metadata(m: &BTreeMap<String, String>) -> Result<Self, String> {
        let get = |key: &str| {
            m.get(key)
                .cloned()
                .ok_or_else(|| format!("metadata key `{key}` is missing"))
        };
        let format = get("format")?;
        if format != FORMAT {
            return Err(format!(
                "unsupported format `{format}` (this reader knows `{FORMAT}`)"
            ));
        }
        let method: Method = get("method")?.parse()?;
        let seed_text = get("seed")?;
        let seed = seed_text
            .parse()
            .map_err(|_| format!("metadata `seed` = `{seed_text}` is not a u64"))?;
        let versions = m
            .iter()
            .filter_map(|(k, v)| {
                k.strip_prefix(VERSION_PREFIX)
                    .map(|c| (c.to_string(), v.clone()))
            })
            .collect();
        Ok(Self {
            scenario: get("scenario")?,
            method,
            seed,
            backend: get("backend")?,
            model: get("model")?,
            versions,
            scenario_file_name: m.get("scenario_file").cloned(),
            scenario_text: None,
            planner_config: m.get("planner_config").cloned(),
            executor: m
                .get("executor")
                .cloned()
                .unwrap_or_else(|| DEFAULT_EXECUTOR.to_string()),
        })
    }
}

/// The media type of an attachment, from its file name.
pub(crate) fn media_type(file_name: &str) -> &'static str {
    match file_name
        .rsplit_once('.')
        .map(|(_, ext)| ext.to_ascii_lowercase())
    {
        Some(ext) if ext == "toml" => "application/toml",
        Some(ext) if ext == "json" => "application/json",
        _ => "text/plain",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metadata_round_trips() {
        let backend = BackendInfo {
            backend: "offline".into(),
            model: "planner-v1".into(),
            endpoint: None,
        };
        let meta = RecordingMeta::new("S2", Method::Tree, 7, &backend)
            .with_version("arbornav", "0.1.0")
            .with_planner_config(r#"{"k":3}"#);
        let map = meta.to_metadata();
        assert_eq!(map.get("method").map(String::as_str), Some("tree"));
        assert_eq!(
            map.get("planner_config").map(String::as_str),
            Some(r#"{"k":3}"#)
        );
        assert_eq!(
            map.get("version.arbornav").map(String::as_str),
            Some("0.1.0")
        );
        assert_eq!(RecordingMeta::from_metadata(&map), Ok(meta.clone()));
        assert_eq!(meta.file_name(), "S2-tree-seed7.mcap");
        assert_eq!(map.get("executor").map(String::as_str), Some("perfect"));
        let physics = meta.clone().with_executor("physics");
        let map = physics.to_metadata();
        assert_eq!(map.get("executor").map(String::as_str), Some("physics"));
        assert_eq!(RecordingMeta::from_metadata(&map), Ok(physics));
        // A recording made before executors existed says nothing: the perfect controller ran it.
        let mut old = meta.to_metadata();
        old.remove("executor");
        assert_eq!(
            RecordingMeta::from_metadata(&old).map(|m| m.executor),
            Ok("perfect".to_string())
        );
        let odd = RecordingMeta {
            scenario: "my scene/1".into(),
            ..meta
        };
        assert_eq!(odd.file_name(), "my_scene_1-tree-seed7.mcap");
        assert_eq!(
            odd.with_scenario_file("a.toml", "x")
                .attachment_name()
                .as_deref(),
            Some("a.toml")
        );
    }

    #[test]
    fn bad_metadata_is_explained() {
        let backend = BackendInfo {
            backend: "offline".into(),
            model: "m".into(),
            endpoint: None,
        };
        let mut map = RecordingMeta::new("S1", Method::StepBased, 1, &backend).to_metadata();
        map.insert("seed".into(), "minus one".into());
        let err = RecordingMeta::from_metadata(&map).unwrap_err();
        assert!(err.contains("seed"), "{err}");
        map.remove("format");
        assert!(
            RecordingMeta::from_metadata(&map)
                .unwrap_err()
                .contains("format")
        );
        assert_eq!(media_type("S1.toml"), "application/toml");
        assert_eq!(media_type("notes"), "text/plain");
    }
}
