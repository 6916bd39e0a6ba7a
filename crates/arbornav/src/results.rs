//! The benchmark's JSON Lines file: one line per finished episode, appended as each finishes, so that an
//! interrupted run loses nothing and `--resume` can skip what is done.

use anyhow::{Context, Result};
use arbornav_planner::{EpisodeSummary, Method};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

/// Identifies one episode of a benchmark: which scenario, which method, which repetition.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct EpisodeKey {
    pub scenario: String,
    pub method: Method,
    pub run: u32,
}

impl EpisodeKey {
    /// A file-name-safe stem, e.g. `S1-tree-03`.
    pub fn stem(&self) -> String {
        let safe: String = self
            .scenario
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        format!("{safe}-{}-{:02}", self.method.as_str(), self.run)
    }
}

/// One line of `episodes.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeLine {
    #[serde(flatten)]
    pub key: EpisodeKey,
    /// The episode's own seed, derived from the benchmark seed and the key (the same for both
    /// executors, so that they can be compared episode by episode).
    pub episode_seed: u64,
    /// What executed the primitives; lines written before executors existed are `perfect`.
    #[serde(default)]
    pub executor: crate::ExecutorKind,
    pub summary: EpisodeSummary,
    /// The recording, relative to the output folder.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mcap: Option<String>,
}

/// The seed of one episode: a function of the benchmark seed and the episode's key only, so that an
/// episode gives the same result whatever order, parallelism or resumption it runs under.
pub fn episode_seed(base_seed: u64, key: &EpisodeKey) -> u64 {
    // FNV-1a over the key, then the splitmix64 finaliser mixed with the base seed.
    use arbornav_core::seed::{GOLDEN_GAMMA, fnv1a64, mix64};
    let h = fnv1a64(
        key.scenario
            .bytes()
            .chain([0])
            .chain(key.method.as_str().bytes())
            .chain(key.run.to_le_bytes()),
    );
    mix64(h ^ base_seed.wrapping_mul(GOLDEN_GAMMA))
}

/// Reads the finished episodes of a previous run. A torn last line (the process was killed while writing
/// it) is ignored, and reported in the second value; any other malformed line is an error naming the line.
pub fn read_lines(path: &Path) -> Result<(BTreeMap<EpisodeKey, EpisodeLine>, Option<usize>)> {
    let mut done = BTreeMap::new();
    if !path.exists() {
        return Ok((done, None));
    }
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let lines: Vec<String> = BufReader::new(file)
        .lines()
        .collect::<std::io::Result<_>>()
        .with_context(|| format!("cannot read {}", path.display()))?;
    let mut torn = None;
    let n = lines.len();
    for (i, line) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<EpisodeLine>(line) {
            Ok(l) => {
                done.insert(l.key.clone(), l);
            }
            Err(_) if i + 1 == n => torn = Some(i + 1),
            Err(e) => anyhow::bail!("{}:{}: not an episode line: {e}", path.display(), i + 1),
        }
    }
    Ok((done, torn))
}

/// Appends episode lines, flushing each one to disk as it is written.
pub struct LineWriter {
    path: PathBuf,
    file: std::fs::File,
}

impl LineWriter {
    /// Opens `path` for appending (`resume`) or truncates it. On resume, rewrites the file first without a
    /// torn last line so that appended lines start on a line of their own.
    pub fn open(
        path: &Path,
        resume: bool,
        keep: &BTreeMap<EpisodeKey, EpisodeLine>,
    ) -> Result<Self> {
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .truncate(true)
            .open(path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        if resume {
            for line in keep.values() {
                writeln!(file, "{}", serde_json::to_string(line)?)?;
            }
            file.sync_data().ok();
        }
        Ok(Self {
            path: path.to_path_buf(),
            file,
        })
    }

    pub fn append(&mut self, line: &EpisodeLine) -> Result<()> {
        let text = serde_json::to_string(line)?;
        writeln!(self.file, "{text}")
            .with_context(|| format!("cannot append to {}", self.path.display()))?;
        self.file.flush()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_depend_on_key_and_base_only() {
        let k = EpisodeKey {
            scenario: "S1".into(),
            method: Method::Tree,
            run: 3,
        };
        assert_eq!(episode_seed(7, &k), episode_seed(7, &k.clone()));
        assert_ne!(episode_seed(7, &k), episode_seed(8, &k));
        let k2 = EpisodeKey {
            run: 4,
            ..k.clone()
        };
        assert_ne!(episode_seed(7, &k), episode_seed(7, &k2));
        assert_eq!(k.stem(), "S1-tree-03");
    }

    #[test]
    fn lines_without_an_executor_are_perfect_controller_lines() {
        let summary = EpisodeSummary {
            scenario: "S1".into(),
            method: Method::Tree,
            seed: 9,
            success: true,
            plan_length: 4,
            replans: 1,
            roles: BTreeMap::new(),
            cost_usd: 0.01,
            sim_time_s: 12.5,
            wall_time_s: 0.1,
            end_reason: "goal reached".into(),
        };
        let line = EpisodeLine {
            key: EpisodeKey {
                scenario: "S1".into(),
                method: Method::Tree,
                run: 2,
            },
            episode_seed: 9,
            executor: crate::ExecutorKind::Physics,
            summary,
            mcap: None,
        };
        let mut json: serde_json::Value = serde_json::to_value(&line).unwrap();
        assert_eq!(json["executor"], "physics");
        assert_eq!(
            serde_json::from_value::<EpisodeLine>(json.clone()).unwrap(),
            line
        );
        json.as_object_mut().unwrap().remove("executor");
        let old: EpisodeLine = serde_json::from_value(json).unwrap();
        assert_eq!(old.executor, crate::ExecutorKind::Perfect);
    }

    #[test]
    fn torn_last_line_is_skipped_but_garbage_is_not() {
        let dir = std::env::temp_dir().join(format!("arbornav-results-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("e.jsonl");
        std::fs::write(&p, "{\"scenario\":\"S1\",\"meth").unwrap();
        let (done, torn) = read_lines(&p).unwrap();
        assert!(done.is_empty());
        assert_eq!(torn, Some(1));
        std::fs::write(&p, "garbage\n{}\n").unwrap();
        let err = read_lines(&p).unwrap_err().to_string();
        assert!(err.contains("e.jsonl:1"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
