//! The HTML page: header, the table beside the paper's, the plots, and the episodes (each one's details
//! gzip-compressed into the page and unpacked in the browser when opened).
//!
//! It stays one file (about 770 lines): it is one HTML document written top to bottom, with its style and
//! script; the maps, trees and plots it embeds are drawn in their own modules.

use super::map::{MapScene, render_map};
use super::plots::{Bar, Chart, Cluster, Fill, Slot, render_chart};
use super::svg::{esc, id_safe};
use super::tree::render_tree;
use super::{EpisodeView, ScenarioInfo};
use crate::paper_row;
use crate::table::{Table, aggregate};
use anyhow::{Context, Result};
use arbornav_planner::{EpisodeEvent, EpisodeSummary, Method};
use arbornav_record::{RecordedEpisode, describe_event};
use arbornav_sim::Scenario;
use base64::Engine as _;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

const CSS: &str = include_str!("report.css");
const JS: &str = include_str!("report.js");

fn method_colour(m: Method) -> &'static str {
    match m {
        Method::WithoutReplan => "#8c8c8c",
        Method::StepBased => "#f28e2b",
        Method::FailureBased => "#e15759",
        Method::CognitionBased => "#59a14f",
        Method::Tree => "#4e79a7",
    }
}

const ROLE_COLOURS: [(&str, &str); 4] = [
    ("proposer", "#4e79a7"),
    ("evaluator", "#f28e2b"),
    ("advisor", "#59a14f"),
    ("arborist", "#b07aa1"),
];
const OTHER_COLOURS: [&str; 4] = ["#9c755f", "#76b7b2", "#edc948", "#ff9da7"];

fn role_colour(role: &str, others: &mut Vec<String>) -> &'static str {
    if let Some((_, c)) = ROLE_COLOURS.iter().find(|(r, _)| *r == role) {
        return c;
    }
    let i = match others.iter().position(|o| o == role) {
        Some(i) => i,
        None => {
            others.push(role.to_string());
            others.len() - 1
        }
    };
    OTHER_COLOURS[i % OTHER_COLOURS.len()]
}

/// The anchor of a (scenario, method) group of episodes.
fn group_id(scenario: &str, method: Method) -> String {
    format!("group-{}-{}", id_safe(scenario), method.as_str())
}

fn episode_id(stem: &str) -> String {
    format!("ep-{}", id_safe(stem))
}

pub(crate) fn render_page(
    dir: &Path,
    episodes: &[EpisodeView],
    scenarios: &BTreeMap<String, ScenarioInfo>,
    caption: &str,
    notes: &[String],
) -> Result<String> {
    let scenario_order: Vec<String> = scenarios.keys().cloned().collect();
    let summaries: Vec<EpisodeSummary> = episodes.iter().map(|e| e.line.summary.clone()).collect();
    let table = Table {
        rows: aggregate(&summaries, &scenario_order),
        optimal: scenarios
            .iter()
            .filter_map(|(k, v)| v.optimal.map(|o| (k.clone(), o)))
            .collect(),
        caption: caption.to_string(),
    };
    let recorded = episodes
        .iter()
        .filter(|e| matches!(e.recording, Some(Ok(_))))
        .count();
    let example = pick_example(episodes);
    let details = compress_details(episodes, scenarios)?;

    let mut h = String::with_capacity(1 << 20);
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">");
    h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">");
    let _ = write!(
        h,
        "<title>arbornav report: {}</title>",
        esc(&dir.display().to_string())
    );
    let _ = write!(h, "<style>{CSS}</style></head><body>");
    let executors: BTreeSet<String> = episodes
        .iter()
        .map(|e| e.line.executor.to_string())
        .collect();
    let _ = write!(
        h,
        "<header><h1>arbornav report</h1><p class=\"sub\">{} episode(s) from <code>{}</code>, {} recorded; executor: {}.</p>\
         <nav><a href=\"#results-table\">Table</a> · <a href=\"#plots\">Plots</a> · <a href=\"#episodes\">Episodes</a></nav></header>",
        episodes.len(),
        esc(&dir.display().to_string()),
        recorded,
        esc(&executors.into_iter().collect::<Vec<_>>().join(", "))
    );
    if recorded == 0 {
        h.push_str(
            "<p class=\"note\" id=\"no-recordings\">This folder has no recordings, so the page shows the table and the plots \
             only. Maps, primitive trees and timelines are drawn from the MCAP recordings: rerun with <code>--record</code> \
             (<code>cargo run --release -- --record</code>, or <code>arbornav bench --record --out DIR</code>), then \
             <code>arbornav report DIR</code>.</p>",
        );
    }
    if !notes.is_empty() {
        h.push_str("<details class=\"note\" id=\"notes\"><summary>");
        let _ = write!(h, "{} note(s) about this folder", notes.len());
        h.push_str("</summary><ul>");
        for n in notes {
            let _ = write!(h, "<li>{}</li>", esc(n));
        }
        h.push_str("</ul></details>");
    }
    if let Some(i) = example
        && let Some(e) = episodes.get(i)
    {
        let _ = write!(
            h,
            "<p class=\"sub\">Example episode (opened below): <a href=\"#{}\">{}</a>.</p>",
            episode_id(&e.line.key.stem()),
            esc(&e.line.key.stem())
        );
    }
    render_table(&mut h, &table);
    render_plots(&mut h, episodes, &table, scenarios);
    render_episodes(&mut h, episodes, &details, example);
    h.push_str("<footer>Made by <code>arbornav report</code>. Each episode's details are unpacked by the browser when opened.</footer>");
    let _ = writeln!(h, "<script>{JS}</script></body></html>");
    Ok(h)
}

/// The episode opened when the page loads: the recorded tree-method episode whose tree changed most
/// (ties: the first in key order), else the first recorded one.
pub(crate) fn pick_example(episodes: &[EpisodeView]) -> Option<usize> {
    let changes = |e: &EpisodeView| match &e.recording {
        Some(Ok(r)) => Some(
            r.events
                .iter()
                .filter(|e| matches!(e.event, EpisodeEvent::Tree(_)))
                .count(),
        ),
        _ => None,
    };
    let mut best: Option<(usize, usize)> = None;
    for (i, e) in episodes.iter().enumerate() {
        if e.line.key.method != Method::Tree {
            continue;
        }
        if let Some(n) = changes(e)
            && best.is_none_or(|(_, b)| n > b)
        {
            best = Some((i, n));
        }
    }
    best.map(|(i, _)| i)
        .or_else(|| episodes.iter().position(|e| changes(e).is_some()))
}

fn render_table(h: &mut String, table: &Table) {
    h.push_str("<section><h2>Results beside the paper's Table 1</h2><table id=\"results-table\" class=\"results\"><thead><tr>");
    for c in Table::HEADER {
        let _ = write!(h, "<th>{}</th>", esc(c));
    }
    h.push_str("</tr></thead><tbody>");
    let mut last = String::new();
    for (row, cells) in table.rows.iter().zip(table.cells()) {
        let href = format!("#{}", group_id(&row.scenario, row.method));
        let first = row.scenario != last;
        last = row.scenario.clone();
        let _ = write!(h, "<tr{}>", if first { " class=\"first\"" } else { "" });
        for (i, c) in cells.iter().enumerate() {
            // Ours and the labels link to the episodes; the paper's columns (3, 5, 7, 9) are plain.
            let paper = matches!(i, 3 | 5 | 7 | 9);
            if paper {
                let _ = write!(h, "<td class=\"paper\">{}</td>", esc(c));
            } else {
                let _ = write!(
                    h,
                    "<td><a href=\"{href}\" title=\"the {} episode(s) of this row\">{}</a></td>",
                    row.runs,
                    esc(c)
                );
            }
        }
        h.push_str("</tr>");
    }
    let _ = write!(
        h,
        "</tbody></table><p class=\"caption\">{}</p></section>",
        esc(&table.caption)
    );
}

fn by_group(episodes: &[EpisodeView]) -> BTreeMap<(String, Method), Vec<&EpisodeView>> {
    let mut g: BTreeMap<(String, Method), Vec<&EpisodeView>> = BTreeMap::new();
    for e in episodes {
        g.entry((e.line.key.scenario.clone(), e.line.key.method))
            .or_default()
            .push(e);
    }
    g
}

fn render_plots(
    h: &mut String,
    episodes: &[EpisodeView],
    table: &Table,
    scenarios: &BTreeMap<String, ScenarioInfo>,
) {
    h.push_str("<section id=\"plots\"><h2>Plots</h2><p class=\"sub\">Solid: this run; striped: the paper (GPT-4o). Bars link to their episodes; hover for numbers.</p><div class=\"plots\">");
    let groups = by_group(episodes);
    let methods: Vec<Method> = Method::ALL
        .into_iter()
        .filter(|m| table.rows.iter().any(|r| r.method == *m))
        .collect();
    let method_legend = || -> Vec<(String, Fill)> {
        let mut l: Vec<(String, Fill)> = methods
            .iter()
            .map(|m| (m.paper_label().to_string(), Fill::Solid(method_colour(*m))))
            .collect();
        l.push(("paper".to_string(), Fill::Hatched("#555555")));
        l
    };
    let row_of = |s: &str, m: Method| table.rows.iter().find(|r| r.scenario == s && r.method == m);
    let cluster = |scenario: &str,
                   reference: Option<(f64, String)>,
                   bar: &dyn Fn(Method) -> Vec<Option<Bar>>|
     -> Cluster {
        Cluster {
            label: scenario.to_string(),
            slots: methods
                .iter()
                .map(|m| Slot {
                    label: m.paper_label().to_string(),
                    bars: bar(*m),
                })
                .collect(),
            reference,
        }
    };
    let scenario_names: Vec<&String> = scenarios.keys().collect();

    // Success rate.
    let success = Chart {
        id: "plot-success".into(),
        title: "Success rate per method and scenario".into(),
        y_label: "success rate".into(),
        clusters: scenario_names
            .iter()
            .map(|s| {
                cluster(s, None, &|m| {
                    let ours = row_of(s, m).map(|r| Bar {
                        segments: vec![(
                            f64::from(r.successes) / f64::from(r.runs.max(1)),
                            Fill::Solid(method_colour(m)),
                        )],
                        err: None,
                        tip: format!(
                            "{s} {}: {}/{} succeeded",
                            m.paper_label(),
                            r.successes,
                            r.runs
                        ),
                        href: Some(format!("#{}", group_id(s, m))),
                    });
                    let paper = paper_row(s, m.as_str()).map(|p| Bar {
                        segments: vec![(
                            f64::from(p.successes) / 10.0,
                            Fill::Hatched(method_colour(m)),
                        )],
                        err: None,
                        tip: format!("paper: {s} {}: {}/10", m.paper_label(), p.successes),
                        href: None,
                    });
                    vec![ours, paper]
                })
            })
            .collect(),
        legend: method_legend(),
        y_max: Some(1.0),
        percent: true,
    };
    // Plan length against the optimum.
    let plan = Chart {
        id: "plot-plan-length".into(),
        title: "Plan length (successful runs) against the optimum".into(),
        y_label: "primitives".into(),
        clusters: scenario_names
            .iter()
            .map(|s| {
                let reference = scenarios
                    .get(*s)
                    .and_then(|i| i.optimal.and_then(|o| o.optimum()))
                    .map(|n| (n as f64, format!("optimum {n}")));
                cluster(s, reference, &|m| {
                    let ours = row_of(s, m)
                        .and_then(|r| r.plan_length)
                        .map(|(mean, sd)| Bar {
                            segments: vec![(mean, Fill::Solid(method_colour(m)))],
                            err: Some(sd),
                            tip: format!("{s} {}: {mean:.2} ± {sd:.2} primitives", m.paper_label()),
                            href: Some(format!("#{}", group_id(s, m))),
                        });
                    let paper = paper_row(s, m.as_str()).map(|p| Bar {
                        segments: vec![(p.plan_length[0], Fill::Hatched(method_colour(m)))],
                        err: Some(p.plan_length[1]),
                        tip: format!(
                            "paper: {s} {}: {:.1} ± {:.1}",
                            m.paper_label(),
                            p.plan_length[0],
                            p.plan_length[1]
                        ),
                        href: None,
                    });
                    vec![ours, paper]
                })
            })
            .collect(),
        legend: method_legend(),
        y_max: None,
        percent: false,
    };
    let replans = Chart {
        id: "plot-replans".into(),
        title: "Replans per episode".into(),
        y_label: "replans".into(),
        clusters: scenario_names
            .iter()
            .map(|s| {
                cluster(s, None, &|m| {
                    let ours = row_of(s, m).and_then(|r| r.replans).map(|(mean, sd)| Bar {
                        segments: vec![(mean, Fill::Solid(method_colour(m)))],
                        err: Some(sd),
                        tip: format!("{s} {}: {mean:.2} ± {sd:.2} replans", m.paper_label()),
                        href: Some(format!("#{}", group_id(s, m))),
                    });
                    let paper =
                        paper_row(s, m.as_str())
                            .and_then(|p| p.replans)
                            .map(|[mean, sd]| Bar {
                                segments: vec![(mean, Fill::Hatched(method_colour(m)))],
                                err: Some(sd),
                                tip: format!("paper: {s} {}: {mean:.1} ± {sd:.1}", m.paper_label()),
                                href: None,
                            });
                    vec![ours, paper]
                })
            })
            .collect(),
        legend: method_legend(),
        y_max: None,
        percent: false,
    };
    // Cost per episode split by role.
    let roles: BTreeSet<String> = episodes
        .iter()
        .flat_map(|e| e.line.summary.roles.keys().cloned())
        .collect();
    let mut role_order: Vec<String> = ROLE_COLOURS
        .iter()
        .map(|(r, _)| r.to_string())
        .filter(|r| roles.contains(r))
        .collect();
    role_order.extend(
        roles
            .iter()
            .filter(|r| !role_order.contains(r))
            .cloned()
            .collect::<Vec<_>>(),
    );
    let mut others = Vec::new();
    let role_fill: Vec<(String, &'static str)> = role_order
        .iter()
        .map(|r| (r.clone(), role_colour(r, &mut others)))
        .collect();
    let cost = Chart {
        id: "plot-cost-roles".into(),
        title: "Cost per episode by role (1e-2 USD)".into(),
        y_label: "1e-2 USD per episode".into(),
        clusters: scenario_names
            .iter()
            .map(|s| {
                cluster(s, None, &|m| {
                    let eps = groups.get(&((*s).clone(), m));
                    let ours = eps.filter(|e| !e.is_empty()).map(|eps| {
                        let n = eps.len() as f64;
                        let segments: Vec<(f64, Fill)> = role_fill
                            .iter()
                            .map(|(r, c)| {
                                let total: f64 = eps
                                    .iter()
                                    .filter_map(|e| e.line.summary.roles.get(r))
                                    .map(|st| st.cost_usd)
                                    .sum();
                                (total * 100.0 / n, Fill::Solid(c))
                            })
                            .collect();
                        let tip = role_fill
                            .iter()
                            .zip(&segments)
                            .map(|((r, _), (v, _))| format!("{r} {v:.2}"))
                            .collect::<Vec<_>>()
                            .join(", ");
                        Bar {
                            segments,
                            err: None,
                            tip: format!("{s} {}: {tip} (1e-2 USD per episode)", m.paper_label()),
                            href: Some(format!("#{}", group_id(s, m))),
                        }
                    });
                    let paper = paper_row(s, m.as_str()).map(|p| Bar {
                        segments: vec![(p.cost[0], Fill::Hatched("#555555"))],
                        err: Some(p.cost[1]),
                        tip: format!(
                            "paper: {s} {}: {:.2} ± {:.2} (all roles)",
                            m.paper_label(),
                            p.cost[0],
                            p.cost[1]
                        ),
                        href: None,
                    });
                    vec![ours, paper]
                })
            })
            .collect(),
        legend: {
            let mut l: Vec<(String, Fill)> = role_fill
                .iter()
                .map(|(r, c)| (r.clone(), Fill::Solid(c)))
                .collect();
            l.push(("paper (all roles)".into(), Fill::Hatched("#555555")));
            l
        },
        y_max: None,
        percent: false,
    };
    // Tokens per call by role: prompt (solid) and answer (striped), per method.
    let tokens = Chart {
        id: "plot-tokens-roles".into(),
        title: "Tokens per call by role".into(),
        y_label: "tokens per call".into(),
        clusters: role_order
            .iter()
            .map(|role| Cluster {
                label: role.clone(),
                reference: None,
                slots: methods
                    .iter()
                    .map(|m| {
                        let (mut calls, mut prompt, mut answer) = (0u64, 0u64, 0u64);
                        for e in episodes.iter().filter(|e| e.line.key.method == *m) {
                            if let Some(st) = e.line.summary.roles.get(role) {
                                calls += u64::from(st.calls);
                                prompt += st.prompt_tokens;
                                answer += st.completion_tokens;
                            }
                        }
                        let bar = (calls > 0).then(|| {
                            let (p, a) = (prompt as f64 / calls as f64, answer as f64 / calls as f64);
                            Bar {
                                segments: vec![
                                    (p, Fill::Solid(method_colour(*m))),
                                    (a, Fill::Hatched(method_colour(*m))),
                                ],
                                err: None,
                                tip: format!(
                                    "{role}, {}: {p:.0} prompt + {a:.0} answer tokens per call over {calls} call(s)",
                                    m.paper_label()
                                ),
                                href: None,
                            }
                        });
                        Slot {
                            label: m.paper_label().to_string(),
                            bars: vec![bar],
                        }
                    })
                    .collect(),
            })
            .collect(),
        legend: {
            let mut l: Vec<(String, Fill)> = methods
                .iter()
                .map(|m| (m.paper_label().to_string(), Fill::Solid(method_colour(*m))))
                .collect();
            l.push(("answer tokens (striped)".into(), Fill::Hatched("#555555")));
            l
        },
        y_max: None,
        percent: false,
    };
    for chart in [success, plan, replans, cost, tokens] {
        let _ = write!(h, "<figure>{}</figure>", render_chart(&chart));
    }
    h.push_str("</div></section>");
}

fn render_episodes(
    h: &mut String,
    episodes: &[EpisodeView],
    details: &[Option<String>],
    example: Option<usize>,
) {
    h.push_str("<section id=\"episodes\"><h2>Episodes</h2><p class=\"sub\">Open an episode for its map, its primitive tree at every change and its timeline.</p>");
    let mut index = 0usize;
    for ((scenario, method), eps) in by_group(episodes) {
        let _ = write!(
            h,
            "<h3 id=\"{}\">{} · {}</h3><div class=\"group\">",
            group_id(&scenario, method),
            esc(&scenario),
            esc(method.paper_label())
        );
        for e in eps {
            let i = episodes
                .iter()
                .position(|x| std::ptr::eq(x, e))
                .unwrap_or(index);
            index += 1;
            let s = &e.line.summary;
            let stem = e.line.key.stem();
            let status = if s.success { "ok" } else { "fail" };
            let _ = write!(
                h,
                "<details class=\"episode {status}\" id=\"{}\"{}><summary><b>{}</b> run {} · {} · {} primitive(s), {} replan(s), {:.2}e-2 USD, {:.1} s simulated · {}</summary>",
                episode_id(&stem),
                if Some(i) == example {
                    " data-example=\"1\""
                } else {
                    ""
                },
                esc(&stem),
                e.line.key.run,
                if s.success { "success" } else { "failure" },
                s.plan_length,
                s.replans,
                s.cost_usd * 100.0,
                s.sim_time_s,
                esc(&s.end_reason.to_string())
            );
            match (details.get(i).and_then(|d| d.as_ref()), &e.recording) {
                (Some(z), _) => {
                    let _ = write!(
                        h,
                        "<div class=\"ep-body\">unpacking…</div><script type=\"application/gzip-base64\" class=\"z\">{z}</script>"
                    );
                }
                (None, Some(Err(err))) => {
                    let _ = write!(h, "<p class=\"note\">The recording could not be read: {}</p>", esc(err));
                }
                (None, _) => h.push_str(
                    "<p class=\"note\">Not recorded: rerun with <code>--record</code> for the map, tree and timeline.</p>",
                ),
            }
            h.push_str("</details>");
        }
        h.push_str("</div>");
    }
    h.push_str("</section>");
}

/// Every recorded episode's details, rendered and compressed on every core, in episode order.
fn compress_details(
    episodes: &[EpisodeView],
    scenarios: &BTreeMap<String, ScenarioInfo>,
) -> Result<Vec<Option<String>>> {
    let slots = super::map_in_order(episodes, |e| {
        let Some(Ok(rec)) = &e.recording else {
            return None;
        };
        let scenario = scenarios
            .get(&e.line.key.scenario)
            .and_then(|s| s.scenario.as_ref());
        let html = episode_detail(&e.line.key.stem(), rec, scenario);
        Some(gzip_base64(html.as_bytes()).map_err(|e| e.to_string()))
    });
    slots
        .into_iter()
        .map(|s| s.transpose().map_err(anyhow::Error::msg))
        .collect::<Result<Vec<_>>>()
        .context("cannot compress an episode's details")
}

fn gzip_base64(bytes: &[u8]) -> std::io::Result<String> {
    // flate2's gzip header carries no time stamp unless asked: the same input gives the same bytes.
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::new(6));
    enc.write_all(bytes)?;
    let gz = enc.finish()?;
    Ok(base64::engine::general_purpose::STANDARD.encode(gz))
}

/// One episode's details: map, tree viewer, timeline.
pub(crate) fn episode_detail(
    stem: &str,
    ep: &RecordedEpisode,
    scenario: Option<&Scenario>,
) -> String {
    let sid = id_safe(stem);
    let m = &ep.meta;
    let mut h = String::new();
    let _ = write!(
        h,
        "<p class=\"meta\">{} · {} · seed {} · {} / {} · {} executor{}</p>",
        esc(&m.scenario),
        esc(m.method.paper_label()),
        m.seed,
        esc(&m.backend),
        esc(&m.model),
        esc(&m.executor),
        if ep.truncated {
            " · <b>recording truncated</b> (the episode's end is missing)"
        } else {
            ""
        }
    );
    h.push_str("<div class=\"ep-grid\"><div class=\"ep-map\"><h4>Map</h4>");
    match MapScene::from_episode(ep, scenario) {
        Some(scene) => {
            let title = format!("{stem}: top-down map");
            h.push_str(&render_map(&scene, &format!("map-{sid}"), &title, 44.0));
            h.push_str("<p class=\"small\">Solid: where things ended; faded, dashed: where moved boxes started; dotted outlines: the robot's last beliefs; yellow wedges: the field of view before each primitive.</p>");
        }
        None => h.push_str(
            "<p class=\"note\">The recording has no <code>started</code> event: no map.</p>",
        ),
    }
    h.push_str("</div><div class=\"ep-tree\"><h4>Primitive tree</h4>");
    let trees: Vec<(f64, &arbornav_planner::TreeSnapshot)> = ep
        .events
        .iter()
        .filter_map(|e| match &e.event {
            EpisodeEvent::Tree(t) => Some((e.time_s, t)),
            _ => None,
        })
        .collect();
    if trees.is_empty() {
        h.push_str("<p class=\"note\">No tree snapshots in this recording.</p>");
    } else {
        let last = trees.len() - 1;
        let _ = write!(
            h,
            "<div class=\"treeview\" id=\"tree-{sid}\"><div class=\"tv-ctl\"><input type=\"range\" min=\"0\" max=\"{last}\" value=\"{last}\" aria-label=\"tree change\"> <span class=\"tv-lbl\"></span></div>"
        );
        for (i, (t, tree)) in trees.iter().enumerate() {
            let cap = format!(
                "{:.2} s · {} · {} node(s)",
                t,
                tree.reason,
                tree.nodes.len()
            );
            let _ = write!(
                h,
                "<div class=\"tv-frame\" data-cap=\"{}\"{}>{}</div>",
                esc(&cap),
                if i == last { "" } else { " hidden" },
                render_tree(
                    tree,
                    &format!("tree-{sid}-{i}"),
                    &format!("change {} of {}: {cap}", i + 1, trees.len())
                )
            );
        }
        h.push_str("</div><p class=\"small\">Green: executed; red: failed; grey, dashed: pruned; white: pending; blue border and edges: the selected skeleton; black border: where the robot is.</p>");
    }
    h.push_str("</div></div>");
    timeline(&mut h, &sid, ep);
    h
}

fn timeline(h: &mut String, sid: &str, ep: &RecordedEpisode) {
    let _ = write!(
        h,
        "<h4>Timeline</h4><table class=\"timeline\" id=\"timeline-{sid}\"><thead><tr><th>t (s)</th><th>what</th><th>details</th></tr></thead><tbody>"
    );
    let mut tree_index = 0usize;
    for e in &ep.events {
        let (kind, class) = match &e.event {
            EpisodeEvent::Started { .. } => ("start", "k-start"),
            EpisodeEvent::Observed { .. } => ("observed", "k-obs"),
            EpisodeEvent::LlmCall(_) => ("LLM call", "k-llm"),
            EpisodeEvent::Tree(_) => ("tree", "k-tree"),
            EpisodeEvent::Advice(_) => ("advisor", "k-adv"),
            EpisodeEvent::Arborist(_) => ("arborist", "k-arb"),
            EpisodeEvent::Replanned { .. } => ("replan", "k-replan"),
            EpisodeEvent::Motion { .. } => ("motion", "k-obs"),
            EpisodeEvent::Executed { outcome, .. } if outcome.is_success() => {
                ("primitive", "k-prim")
            }
            EpisodeEvent::Executed { .. } => ("primitive failed", "k-fail"),
            EpisodeEvent::Log { .. } => ("log", "k-log"),
            EpisodeEvent::Finished(_) => ("finished", "k-end"),
        };
        let _ = write!(
            h,
            "<tr class=\"{class}\"><td>{:.2}</td><td>{kind}</td><td>",
            e.time_s
        );
        match &e.event {
            EpisodeEvent::LlmCall(c) => {
                let (tokens, latency) = match &c.response {
                    Some(r) => (
                        format!(
                            "{} + {} tokens",
                            r.usage.prompt_tokens, r.usage.completion_tokens
                        ),
                        format!("{:.2} s", r.latency.as_secs_f64()),
                    ),
                    None => ("no answer".to_string(), "—".to_string()),
                };
                let _ = write!(
                    h,
                    "<b>{}</b> · {tokens} · ${:.4} · {latency}{}",
                    esc(c.role.as_str()),
                    c.cost_usd,
                    c.error
                        .as_ref()
                        .map(|e| format!(" · <span class=\"err\">{}</span>", esc(e)))
                        .unwrap_or_default()
                );
                h.push_str("<details><summary>prompt and answer</summary>");
                for msg in &c.request.messages {
                    let role = serde_json::to_value(msg.role)
                        .ok()
                        .and_then(|v| v.as_str().map(str::to_string))
                        .unwrap_or_default();
                    let _ = write!(
                        h,
                        "<div class=\"msg\"><b>{}</b><pre>{}</pre></div>",
                        esc(&role),
                        esc(&msg.content)
                    );
                }
                if let Some(r) = &c.response {
                    let _ = write!(
                        h,
                        "<div class=\"msg answer\"><b>answer ({})</b><pre>{}</pre></div>",
                        esc(&r.model),
                        esc(&r.text)
                    );
                }
                h.push_str("</details>");
            }
            EpisodeEvent::Tree(_) => {
                let _ = write!(
                    h,
                    "{} <a href=\"#\" data-frame=\"{tree_index}\">show</a>",
                    esc(&describe_event(&e.event))
                );
                tree_index += 1;
            }
            other => h.push_str(&esc(&describe_event(other))),
        }
        h.push_str("</td></tr>");
    }
    h.push_str("</tbody></table>");
}
