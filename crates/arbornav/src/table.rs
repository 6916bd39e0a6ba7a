//! Aggregating episode results into the layout of the paper's Table 1, as text, Markdown and CSV.

use crate::paper::paper_row;
use arbornav_planner::{EpisodeSummary, Method};
use arbornav_sim::Reference;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Mean and sample standard deviation (n − 1; 0 for a single value). `None` for no values.
pub fn mean_std(values: &[f64]) -> Option<(f64, f64)> {
    if values.is_empty() {
        return None;
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = if values.len() > 1 {
        values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    Some((mean, var.sqrt()))
}

/// One row of our table.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub scenario: String,
    pub method: Method,
    pub runs: u32,
    pub successes: u32,
    /// Over successful runs.
    pub plan_length: Option<(f64, f64)>,
    /// Over all runs; `None` for the method that never replans.
    pub replans: Option<(f64, f64)>,
    /// 10⁻² USD, over all runs.
    pub cost_centi_usd: Option<(f64, f64)>,
    pub invalid_answers: u32,
}

/// Groups episodes by (scenario, method) and aggregates them. `scenario_order` fixes the row order; methods
/// follow the paper's order.
pub fn aggregate(episodes: &[EpisodeSummary], scenario_order: &[String]) -> Vec<Row> {
    let mut groups: BTreeMap<(usize, Method), Vec<&EpisodeSummary>> = BTreeMap::new();
    for e in episodes {
        let si = scenario_order
            .iter()
            .position(|s| s == &e.scenario)
            .unwrap_or(usize::MAX);
        groups.entry((si, e.method)).or_default().push(e);
    }
    groups
        .into_values()
        .filter_map(|eps| {
            let first = eps.first()?;
            let ok: Vec<f64> = eps
                .iter()
                .filter(|e| e.success)
                .map(|e| f64::from(e.plan_length))
                .collect();
            let replans: Vec<f64> = eps.iter().map(|e| f64::from(e.replans)).collect();
            let cost: Vec<f64> = eps.iter().map(|e| e.cost_usd * 100.0).collect();
            Some(Row {
                scenario: first.scenario.clone(),
                method: first.method,
                runs: eps.len() as u32,
                successes: ok.len() as u32,
                plan_length: mean_std(&ok),
                replans: if first.method == Method::WithoutReplan {
                    None
                } else {
                    mean_std(&replans)
                },
                cost_centi_usd: mean_std(&cost),
                invalid_answers: eps
                    .iter()
                    .map(|e| e.roles.values().map(|r| r.invalid_answers).sum::<u32>())
                    .sum(),
            })
        })
        .collect()
}

fn pm(v: Option<(f64, f64)>, digits: usize) -> String {
    match v {
        Some((m, s)) => format!("{m:.digits$} ± {s:.digits$}"),
        None => "—".to_string(),
    }
}

fn pm_arr(v: Option<[f64; 2]>, digits: usize) -> String {
    pm(v.map(|[m, s]| (m, s)), digits)
}

/// Everything a rendered table shows.
#[derive(Clone, Debug)]
pub struct Table {
    pub rows: Vec<Row>,
    /// What the full-information reference planner established per scenario: a proven optimal plan
    /// length, proven infeasibility, or (out of budget) a lower bound.
    pub optimal: BTreeMap<String, Reference>,
    /// Which model answered and how tokens were priced, for the caption.
    pub caption: String,
}

impl Table {
    pub(crate) fn cells(&self) -> Vec<[String; 10]> {
        self.rows
            .iter()
            .map(|r| {
                let paper = paper_row(&r.scenario, r.method.as_str());
                let opt = self
                    .optimal
                    .get(&r.scenario)
                    .map_or_else(|| "?".to_string(), Reference::short);
                [
                    format!("{} (opt {opt})", r.scenario),
                    r.method.paper_label().to_string(),
                    format!("{}/{}", r.successes, r.runs),
                    paper
                        .as_ref()
                        .map(|p| format!("{}/10", p.successes))
                        .unwrap_or_else(|| "—".into()),
                    pm(r.plan_length, 1),
                    paper
                        .as_ref()
                        .map(|p| pm_arr(Some(p.plan_length), 1))
                        .unwrap_or_else(|| "—".into()),
                    pm(r.replans, 1),
                    paper
                        .as_ref()
                        .map(|p| pm_arr(p.replans, 1))
                        .unwrap_or_else(|| "—".into()),
                    pm(r.cost_centi_usd, 2),
                    paper
                        .as_ref()
                        .map(|p| pm_arr(Some(p.cost), 2))
                        .unwrap_or_else(|| "—".into()),
                ]
            })
            .collect()
    }

    pub(crate) const HEADER: [&'static str; 10] = [
        "Scenario",
        "Method",
        "SR",
        "SR (paper)",
        "Plan length",
        "(paper)",
        "Replans",
        "(paper)",
        "Cost (1e-2 USD)",
        "(paper)",
    ];

    /// A fixed-width text table for the terminal.
    pub fn to_text(&self) -> String {
        fixed_width(
            String::new(),
            &Self::HEADER,
            &self.cells(),
            0,
            &self.caption,
        )
    }

    /// A Markdown table.
    pub fn to_markdown(&self) -> String {
        markdown(String::new(), &Self::HEADER, &self.cells(), &self.caption)
    }

    /// CSV with plain numbers (mean and std in separate columns), ours and the paper's.
    pub fn to_csv(&self) -> String {
        let mut out = String::from(
            "scenario,method,optimal_plan_length,runs,successes,plan_length_mean,plan_length_std,replans_mean,replans_std,cost_centi_usd_mean,cost_centi_usd_std,invalid_answers,paper_successes,paper_plan_length_mean,paper_plan_length_std,paper_replans_mean,paper_replans_std,paper_cost_mean,paper_cost_std\n",
        );
        let f = csv_pm;
        for r in &self.rows {
            let p = paper_row(&r.scenario, r.method.as_str());
            let opt = self
                .optimal
                .get(&r.scenario)
                .and_then(Reference::optimum)
                .map(|n| n.to_string())
                .unwrap_or_default();
            let _ = writeln!(
                out,
                "{},{},{},{},{},{},{},{},{},{},{},{},{}",
                r.scenario,
                r.method.as_str(),
                opt,
                r.runs,
                r.successes,
                f(r.plan_length),
                f(r.replans),
                f(r.cost_centi_usd),
                r.invalid_answers,
                p.as_ref()
                    .map(|p| p.successes.to_string())
                    .unwrap_or_default(),
                f(p.as_ref().map(|p| (p.plan_length[0], p.plan_length[1]))),
                f(p.as_ref().and_then(|p| p.replans.map(|[m, s]| (m, s)))),
                f(p.as_ref().map(|p| (p.cost[0], p.cost[1]))),
            );
        }
        out
    }
}

/// `title`, then a fixed-width table of `header` and `cells` with a rule under the header and a blank line
/// wherever column `group` changes, then `caption`.
fn fixed_width<R: AsRef<[String]>>(
    title: String,
    header: &[&str],
    cells: &[R],
    group: usize,
    caption: &str,
) -> String {
    let mut widths: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for row in cells {
        for (w, c) in widths.iter_mut().zip(row.as_ref()) {
            *w = (*w).max(c.chars().count());
        }
    }
    let line = |cols: &[&str]| -> String {
        let mut s = String::new();
        for (i, (c, w)) in cols.iter().zip(widths.iter()).enumerate() {
            if i > 0 {
                s.push_str("  ");
            }
            let pad = w.saturating_sub(c.chars().count());
            s.push_str(c);
            s.push_str(&" ".repeat(pad));
        }
        s.trim_end().to_string()
    };
    let mut out = title;
    let _ = writeln!(out, "{}", line(header));
    let _ = writeln!(
        out,
        "{}",
        "-".repeat(widths.iter().sum::<usize>() + 2 * (widths.len() - 1))
    );
    let mut last: Option<&str> = None;
    for row in cells {
        let row = row.as_ref();
        let key = row.get(group).map_or("", String::as_str);
        if last.is_some_and(|l| l != key) {
            let _ = writeln!(out);
        }
        last = Some(key);
        let cols: Vec<&str> = row.iter().map(String::as_str).collect();
        let _ = writeln!(out, "{}", line(&cols));
    }
    let _ = writeln!(out, "{caption}");
    out
}

/// `title`, then a Markdown table of `header` and `cells`, then a blank line and `caption`.
fn markdown<R: AsRef<[String]>>(
    title: String,
    header: &[&str],
    cells: &[R],
    caption: &str,
) -> String {
    let mut out = title;
    let _ = writeln!(out, "| {} |", header.join(" | "));
    let _ = writeln!(out, "|{}", "---|".repeat(header.len()));
    for row in cells {
        let _ = writeln!(out, "| {} |", row.as_ref().join(" | "));
    }
    let _ = writeln!(out, "\n{caption}");
    out
}

/// Mean and std as two CSV fields (two empty ones for none).
fn csv_pm(v: Option<(f64, f64)>) -> String {
    match v {
        Some((m, s)) => format!("{m:.4},{s:.4}"),
        None => ",".to_string(),
    }
}

/// One row of a suite's table: one level (or every level) and one method.
#[derive(Clone, Debug, PartialEq)]
pub struct SuiteRow {
    /// `None`: every level together.
    pub level: Option<u32>,
    pub method: Method,
    /// Scenes with a known plan (proven optimum, or a plan found within the budget), proven infeasible,
    /// and unproven without a plan.
    pub scenes: [u32; 3],
    /// Episodes and successes on solvable scenes.
    pub solvable: (u32, u32),
    /// Episodes on infeasible scenes, and those that ended as failures (all of them, unless a bug).
    pub infeasible: (u32, u32),
    /// Episodes and successes on unproven scenes.
    pub unproven: (u32, u32),
    /// Over successful episodes.
    pub plan_length: Option<(f64, f64)>,
    /// Plan length minus the proven optimum, over successful episodes of scenes with one.
    pub excess: Option<(f64, f64)>,
    pub replans: Option<(f64, f64)>,
    /// 10⁻² USD, over all episodes.
    pub cost_centi_usd: Option<(f64, f64)>,
}

/// The table of `bench --suite`: success rates by level and overall, plan length against the optimum,
/// replans and cost.
#[derive(Clone, Debug)]
pub struct SuiteTable {
    pub suite: String,
    pub rows: Vec<SuiteRow>,
    pub caption: String,
}

fn rate(ok: u32, n: u32) -> String {
    if n == 0 {
        "—".to_string()
    } else {
        format!("{:.1} % ({ok}/{n})", 100.0 * f64::from(ok) / f64::from(n))
    }
}

impl SuiteTable {
    /// Aggregates episodes by level and method; `levels` and `references` are keyed by scenario name
    /// (episodes of other scenarios are ignored).
    pub fn new(
        suite: &str,
        episodes: &[EpisodeSummary],
        levels: &BTreeMap<String, u32>,
        references: &BTreeMap<String, Reference>,
        caption: String,
    ) -> SuiteTable {
        let mut methods: Vec<Method> = episodes.iter().map(|e| e.method).collect();
        methods.sort();
        methods.dedup();
        let mut level_list: Vec<u32> = levels.values().copied().collect();
        level_list.sort_unstable();
        level_list.dedup();
        let mut rows = Vec::new();
        for &method in &methods {
            for level in level_list
                .iter()
                .map(|l| Some(*l))
                .chain(std::iter::once(None))
            {
                let in_row = |name: &str| {
                    levels
                        .get(name)
                        .is_some_and(|l| level.is_none_or(|want| *l == want))
                };
                let mut row = SuiteRow {
                    level,
                    method,
                    scenes: [0; 3],
                    solvable: (0, 0),
                    infeasible: (0, 0),
                    unproven: (0, 0),
                    plan_length: None,
                    excess: None,
                    replans: None,
                    cost_centi_usd: None,
                };
                for (_, r) in references.iter().filter(|(n, _)| in_row(n)) {
                    match r.solvable() {
                        Some(true) => row.scenes[0] += 1,
                        Some(false) => row.scenes[1] += 1,
                        None => row.scenes[2] += 1,
                    }
                }
                let eps: Vec<&EpisodeSummary> = episodes
                    .iter()
                    .filter(|e| e.method == method && in_row(&e.scenario))
                    .collect();
                let (mut lengths, mut excess, mut replans, mut cost) =
                    (Vec::new(), Vec::new(), Vec::new(), Vec::new());
                for e in &eps {
                    let reference = references.get(&e.scenario);
                    let ok = u32::from(e.success);
                    let bucket = match reference.and_then(Reference::solvable) {
                        Some(true) => &mut row.solvable,
                        Some(false) => &mut row.infeasible,
                        None => &mut row.unproven,
                    };
                    bucket.0 += 1;
                    bucket.1 += if reference.and_then(Reference::solvable) == Some(false) {
                        1 - ok
                    } else {
                        ok
                    };
                    if e.success {
                        lengths.push(f64::from(e.plan_length));
                        if let Some(opt) = reference.and_then(Reference::optimum) {
                            excess.push(f64::from(e.plan_length) - opt as f64);
                        }
                    }
                    replans.push(f64::from(e.replans));
                    cost.push(e.cost_usd * 100.0);
                }
                row.plan_length = mean_std(&lengths);
                row.excess = mean_std(&excess);
                row.replans = if method == Method::WithoutReplan {
                    None
                } else {
                    mean_std(&replans)
                };
                row.cost_centi_usd = mean_std(&cost);
                rows.push(row);
            }
        }
        SuiteTable {
            suite: suite.to_string(),
            rows,
            caption,
        }
    }

    const HEADER: [&'static str; 9] = [
        "Level",
        "Method",
        "Scenes (solvable/infeasible/unproven)",
        "SR solvable",
        "Infeasible ended as failure",
        "SR unproven",
        "Plan length",
        "Above optimum",
        "Replans",
    ];

    fn cells(&self) -> Vec<Vec<String>> {
        self.rows
            .iter()
            .map(|r| {
                vec![
                    r.level
                        .map_or_else(|| "all".to_string(), |l| format!("L{l}")),
                    r.method.paper_label().to_string(),
                    format!("{}/{}/{}", r.scenes[0], r.scenes[1], r.scenes[2]),
                    rate(r.solvable.1, r.solvable.0),
                    rate(r.infeasible.1, r.infeasible.0),
                    rate(r.unproven.1, r.unproven.0),
                    pm(r.plan_length, 1),
                    r.excess
                        .map_or_else(|| "—".to_string(), |(m, s)| format!("+{m:.2} ± {s:.2}")),
                    pm(r.replans, 1),
                    pm(r.cost_centi_usd, 2),
                ]
            })
            .collect()
    }

    fn header() -> Vec<&'static str> {
        let mut h = Self::HEADER.to_vec();
        h.push("Cost (1e-2 USD)");
        h
    }

    /// A fixed-width text table, a blank line between methods.
    pub fn to_text(&self) -> String {
        let title = format!("Suite {}\n", self.suite);
        fixed_width(title, &Self::header(), &self.cells(), 1, &self.caption)
    }

    /// A Markdown table.
    pub fn to_markdown(&self) -> String {
        let title = format!("Suite `{}`\n\n", self.suite);
        markdown(title, &Self::header(), &self.cells(), &self.caption)
    }

    /// CSV with plain numbers.
    pub fn to_csv(&self) -> String {
        let mut out = String::from(
            "level,method,scenes_solvable,scenes_infeasible,scenes_unproven,episodes_solvable,successes_solvable,episodes_infeasible,failures_infeasible,episodes_unproven,successes_unproven,plan_length_mean,plan_length_std,above_optimum_mean,above_optimum_std,replans_mean,replans_std,cost_centi_usd_mean,cost_centi_usd_std\n",
        );
        let f = csv_pm;
        for r in &self.rows {
            let _ = writeln!(
                out,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                r.level.map_or_else(|| "all".to_string(), |l| l.to_string()),
                r.method.as_str(),
                r.scenes[0],
                r.scenes[1],
                r.scenes[2],
                r.solvable.0,
                r.solvable.1,
                r.infeasible.0,
                r.infeasible.1,
                r.unproven.0,
                r.unproven.1,
                f(r.plan_length),
                f(r.excess),
                f(r.replans),
                f(r.cost_centi_usd),
            );
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arbornav_planner::EndReason;

    fn ep(
        scenario: &str,
        method: Method,
        success: bool,
        len: u32,
        replans: u32,
        cost: f64,
    ) -> EpisodeSummary {
        EpisodeSummary {
            scenario: scenario.into(),
            method,
            seed: 0,
            success,
            plan_length: len,
            replans,
            roles: BTreeMap::new(),
            cost_usd: cost,
            sim_time_s: 0.0,
            wall_time_s: 0.0,
            end_reason: if success {
                EndReason::GoalReached
            } else {
                EndReason::BudgetExhausted
            },
        }
    }

    #[test]
    fn mean_and_sample_std() {
        assert_eq!(mean_std(&[]), None);
        assert_eq!(mean_std(&[3.0]), Some((3.0, 0.0)));
        let (m, s) = mean_std(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]).unwrap();
        assert!((m - 5.0).abs() < 1e-12);
        assert!((s - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn aggregation_follows_the_paper_definitions() {
        let eps = vec![
            ep("S1", Method::Tree, true, 4, 1, 0.02),
            ep("S1", Method::Tree, true, 6, 0, 0.04),
            ep("S1", Method::Tree, false, 10, 3, 0.06),
            ep("S1", Method::WithoutReplan, false, 2, 0, 0.01),
        ];
        let rows = aggregate(&eps, &["S1".to_string()]);
        assert_eq!(rows.len(), 2);
        // paper order: w/o replan first
        assert_eq!(rows[0].method, Method::WithoutReplan);
        assert_eq!(rows[0].replans, None);
        assert_eq!(rows[0].plan_length, None);
        let t = &rows[1];
        assert_eq!((t.successes, t.runs), (2, 3));
        // plan length over successful runs only
        assert_eq!(t.plan_length.unwrap().0, 5.0);
        // replans and cost over all runs
        assert_eq!(t.replans.unwrap().0, 4.0 / 3.0);
        assert!((t.cost_centi_usd.unwrap().0 - 4.0).abs() < 1e-9);
        let table = Table {
            rows,
            optimal: BTreeMap::from([("S1".into(), Reference::Optimum { length: 4 })]),
            caption: "c".into(),
        };
        let text = table.to_text();
        assert!(
            text.contains("2/3") && text.contains("10/10") && text.contains("S1 (opt 4)"),
            "{text}"
        );
        assert!(table.to_markdown().starts_with("| Scenario |"));
        assert_eq!(table.to_csv().lines().count(), 3);
    }

    #[test]
    fn the_suite_table_splits_episodes_by_level_and_label() {
        let eps = vec![
            ep("A", Method::Tree, true, 4, 1, 0.01),
            ep("A", Method::Tree, false, 10, 2, 0.01),
            ep("B", Method::Tree, false, 10, 5, 0.02),
            ep("C", Method::Tree, true, 6, 0, 0.03),
        ];
        let levels = BTreeMap::from([("A".into(), 1), ("B".into(), 1), ("C".into(), 2)]);
        let references = BTreeMap::from([
            ("A".into(), Reference::Optimum { length: 3 }),
            ("B".into(), Reference::Infeasible),
            (
                "C".into(),
                Reference::Unproven {
                    lower_bound: 5,
                    found: None,
                    stopped: arbornav_rules::SearchStop::Evaluations,
                },
            ),
        ]);
        let t = SuiteTable::new("x", &eps, &levels, &references, "c".into());
        // L1, L2, all
        assert_eq!(t.rows.len(), 3);
        let l1 = &t.rows[0];
        assert_eq!((l1.level, l1.scenes), (Some(1), [1, 1, 0]));
        assert_eq!(
            (l1.solvable, l1.infeasible, l1.unproven),
            ((2, 1), (1, 1), (0, 0))
        );
        assert_eq!(l1.excess, Some((1.0, 0.0)));
        let all = &t.rows[2];
        assert_eq!(
            (all.level, all.scenes, all.unproven),
            (None, [1, 1, 1], (1, 1))
        );
        let text = t.to_text();
        assert!(
            text.contains("50.0 % (1/2)") && text.contains("all"),
            "{text}"
        );
        assert_eq!(t.to_csv().lines().count(), 4);
        assert!(t.to_markdown().starts_with("Suite `x`"));
    }
}
