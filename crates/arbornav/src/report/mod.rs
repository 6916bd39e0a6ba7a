//! `arbornav report DIR`: one self-contained HTML page (`DIR/report.html`) from a results folder — the table
//! beside the paper's, plots, and for every recorded episode a map, the primitive tree at every change and
//! the timeline of primitives, decisions and language-model calls.
//!
//! Built only from `episodes.jsonl` and the MCAP files it names, so it works on any results folder (a real
//! model, the physics executor, a resumed run). Everything is inline (SVG, CSS, a little JavaScript): no
//! network, opens from a `file:` URL. Each episode's details are gzip-compressed into the page and unpacked by
//! the browser (`DecompressionStream`) when opened, which keeps the page of a 200-episode run small and quick
//! to open. Output is deterministic: episodes in key order, no hash-map iteration.
//!
//! Never panics on input: a malformed `episodes.jsonl` is an error naming the line, a recording that does
//! not read is a note on the page.

mod map;
mod page;
mod plots;
mod svg;
mod tree;

pub use map::{MapScene, render_map};
pub use tree::{primitive_words, render_tree};

use crate::results::{EpisodeLine, read_lines};
use anyhow::{Context, Result, bail};
use arbornav_planner::EpisodeEvent;
use arbornav_record::{RecordedEpisode, read_episode};
use arbornav_sim::Scenario;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// What [`write_report`] wrote.
#[derive(Clone, Debug)]
pub struct ReportStats {
    pub path: PathBuf,
    pub bytes: u64,
    pub episodes: usize,
    /// Episodes whose recording was read and drawn.
    pub recorded: usize,
    pub elapsed: Duration,
    /// Recordings that could not be read, and other oddities (also shown on the page).
    pub notes: Vec<String>,
}

/// The name of the page in a results folder.
pub const REPORT_FILE: &str = "report.html";

/// One episode as the page needs it.
pub(crate) struct EpisodeView {
    pub line: EpisodeLine,
    pub recording: Option<Result<RecordedEpisode, String>>,
}

/// Reads `dir/episodes.jsonl` and the recordings it names, and writes `dir/report.html`.
pub fn write_report(dir: &Path) -> Result<ReportStats> {
    let started = Instant::now();
    let html = build_report(dir)?;
    let path = dir.join(REPORT_FILE);
    std::fs::write(&path, html.html.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(ReportStats {
        bytes: html.html.len() as u64,
        path,
        episodes: html.episodes,
        recorded: html.recorded,
        elapsed: started.elapsed(),
        notes: html.notes,
    })
}

/// The page, built in memory.
pub(crate) struct BuiltReport {
    pub html: String,
    pub episodes: usize,
    pub recorded: usize,
    pub notes: Vec<String>,
}

pub(crate) fn build_report(dir: &Path) -> Result<BuiltReport> {
    let jsonl = dir.join("episodes.jsonl");
    if !jsonl.is_file() {
        bail!(
            "{} does not exist: run `arbornav bench --out {}` first (add --record for maps, trees and timelines)",
            jsonl.display(),
            dir.display()
        );
    }
    let (lines, torn) = read_lines(&jsonl)?;
    let mut notes = Vec::new();
    if let Some(n) = torn {
        notes.push(format!(
            "{}:{n}: a torn last line was ignored (the run was killed while writing it)",
            jsonl.display()
        ));
    }
    if lines.is_empty() {
        bail!("{} holds no episodes", jsonl.display());
    }
    let lines: Vec<EpisodeLine> = lines.into_values().collect();
    let recordings = read_recordings(dir, &lines);
    let episodes: Vec<EpisodeView> = lines
        .into_iter()
        .zip(recordings)
        .map(|(line, recording)| EpisodeView { line, recording })
        .collect();
    for e in &episodes {
        if let Some(Err(err)) = &e.recording {
            notes.push(format!("{}: recording not shown: {err}", e.line.key.stem()));
        }
    }
    let scenarios = scenarios_of(&episodes, &mut notes);
    let recorded = episodes
        .iter()
        .filter(|e| matches!(e.recording, Some(Ok(_))))
        .count();
    let caption = caption_of(dir, &episodes);
    let html = page::render_page(dir, &episodes, &scenarios, &caption, &notes)?;
    Ok(BuiltReport {
        html,
        episodes: episodes.len(),
        recorded,
        notes,
    })
}

/// `f` of every item (`None` where it gives `None`), on up to 8 cores, in item order: the report reads
/// and renders episodes independently, and the output must not depend on which thread finished first.
pub(crate) fn map_in_order<T: Sync, R: Send>(
    items: &[T],
    f: impl Fn(&T) -> Option<R> + Sync,
) -> Vec<Option<R>> {
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .clamp(1, 8);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut slots: Vec<Option<R>> = Vec::new();
    slots.resize_with(items.len(), || None);
    let slots = std::sync::Mutex::new(slots);
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(item) = items.get(i) else { break };
                    let Some(result) = f(item) else { continue };
                    if let Ok(mut s) = slots.lock()
                        && let Some(slot) = s.get_mut(i)
                    {
                        *slot = Some(result);
                    }
                }
            });
        }
    });
    slots.into_inner().unwrap_or_else(|p| p.into_inner())
}

/// Reads the recordings named by the lines, on every core, in line order.
fn read_recordings(
    dir: &Path,
    lines: &[EpisodeLine],
) -> Vec<Option<Result<RecordedEpisode, String>>> {
    map_in_order(lines, |line| {
        let rel = line.mcap.as_ref()?;
        let path = dir.join(rel);
        Some(if path.is_file() {
            read_episode(&path).map_err(|e| e.to_string())
        } else {
            Err(format!("{} is missing", path.display()))
        })
    })
}

/// What the page knows about each scenario: its definition (from a recording's attachment, else the
/// built-in of that name) and the optimal plan length.
pub(crate) struct ScenarioInfo {
    pub scenario: Option<Scenario>,
    pub optimal: Option<arbornav_sim::Reference>,
}

fn scenarios_of(
    episodes: &[EpisodeView],
    notes: &mut Vec<String>,
) -> BTreeMap<String, ScenarioInfo> {
    let names: std::collections::BTreeSet<&String> =
        episodes.iter().map(|e| &e.line.key.scenario).collect();
    let mut out = BTreeMap::new();
    for name in names {
        let scenario = episodes
            .iter()
            .filter(|e| &e.line.key.scenario == name)
            .find_map(|e| match &e.recording {
                Some(Ok(r)) => r.meta.scenario_text.as_ref().and_then(|text| {
                    Scenario::from_toml_str(text, &format!("recording of {}", e.line.key.stem()))
                        .ok()
                }),
                _ => None,
            })
            .or_else(|| Scenario::builtin(name).ok());
        let optimal = scenario.as_ref().map(crate::reference_label);
        if scenario.is_none() {
            notes.push(format!(
                "scenario {name}: neither a recording nor a built-in scenario defines it (no optimum shown)"
            ));
        }
        out.insert(name.clone(), ScenarioInfo { scenario, optimal });
    }
    out
}

/// The table's caption: the last line of `table.md` when the benchmark wrote one, else what the recordings
/// and lines say.
fn caption_of(dir: &Path, episodes: &[EpisodeView]) -> String {
    if let Ok(text) = std::fs::read_to_string(dir.join("table.md"))
        && let Some(last) = text.lines().rev().map(str::trim).find(|l| !l.is_empty())
        && !last.starts_with('|')
    {
        return last.to_string();
    }
    let executor = episodes
        .first()
        .map(|e| e.line.executor.to_string())
        .unwrap_or_default();
    match episodes.iter().find_map(|e| match &e.recording {
        Some(Ok(r)) => Some(&r.meta),
        _ => None,
    }) {
        Some(m) => format!(
            "Model: {} ({}); executor: {executor}. SR = successes/runs; plan length over successful runs; mean ± sample std.",
            m.model, m.backend
        ),
        None => format!(
            "Executor: {executor}. SR = successes/runs; plan length over successful runs; mean ± sample std."
        ),
    }
}

/// The scenario's map as a standalone SVG file (`arbornav scenario show FILE --svg OUT`).
pub fn scenario_svg(s: &Scenario) -> String {
    let scene = MapScene::from_scenario(s);
    let title = format!("{}: {}", s.name, s.instruction);
    standalone(render_map(
        &scene,
        &format!("map-{}", svg::id_safe(&s.name)),
        &title,
        60.0,
    ))
}

/// An episode's map and its last primitive tree, as standalone SVG files (for documentation).
pub fn episode_figures(recording: &Path) -> Result<(String, String)> {
    let ep =
        read_episode(recording).with_context(|| format!("cannot read {}", recording.display()))?;
    let scenario = ep
        .meta
        .scenario_text
        .as_ref()
        .and_then(|t| Scenario::from_toml_str(t, "recording").ok());
    let scene = MapScene::from_episode(&ep, scenario.as_ref())
        .with_context(|| format!("{} has no `started` event", recording.display()))?;
    let title = format!(
        "{} / {} / seed {}",
        ep.meta.scenario, ep.meta.method, ep.meta.seed
    );
    let map = standalone(render_map(&scene, "map", &title, 60.0));
    let tree = ep
        .events
        .iter()
        .rev()
        .find_map(|e| match &e.event {
            EpisodeEvent::Tree(t) => Some(t),
            _ => None,
        })
        .with_context(|| format!("{} has no tree snapshot", recording.display()))?;
    let caption = format!("{title}: the tree at the end ({})", tree.reason);
    let tree = standalone(render_tree(tree, "tree", &caption));
    Ok((map, tree))
}

/// An SVG fragment as a file: an XML declaration and a white background, so that viewers without a page
/// behind it show the same picture.
fn standalone(svg: String) -> String {
    let background = "<rect width=\"100%\" height=\"100%\" fill=\"#fff\"/>";
    let body = match svg.find('>') {
        Some(i) => format!("{}{background}{}", &svg[..=i], &svg[i + 1..]),
        None => svg,
    };
    format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{body}\n")
}

/// The recording of the episode `stem` in a results folder, or of the page's example episode.
pub fn figure_episode(dir: &Path, stem: Option<&str>) -> Result<(String, PathBuf)> {
    let (lines, _) = read_lines(&dir.join("episodes.jsonl"))?;
    let lines: Vec<EpisodeLine> = lines.into_values().collect();
    let chosen = match stem {
        Some(want) => lines
            .iter()
            .find(|l| l.key.stem() == want)
            .with_context(|| format!("no episode `{want}` in {}", dir.display()))?
            .clone(),
        None => {
            let recordings = read_recordings(dir, &lines);
            let views: Vec<EpisodeView> = lines
                .into_iter()
                .zip(recordings)
                .map(|(line, recording)| EpisodeView { line, recording })
                .collect();
            let i = page::pick_example(&views)
                .with_context(|| format!("no readable recording in {}", dir.display()))?;
            views
                .into_iter()
                .nth(i)
                .map(|v| v.line)
                .context("the example episode went missing")?
        }
    };
    let rel = chosen.mcap.as_ref().with_context(|| {
        format!(
            "episode {} was not recorded (run with --record)",
            chosen.key.stem()
        )
    })?;
    Ok((chosen.key.stem(), dir.join(rel)))
}
