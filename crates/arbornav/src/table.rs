//! Aggregating episode results into the layout of the paper's Table 1, as text, Markdown and CSV.

use crate::paper::paper_row;
use arbornav_planner::{EpisodeSummary, Method};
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
    /// Optimal plan length from the full-information reference planner, per scenario.
    pub optimal: BTreeMap<String, Option<usize>>,
    /// Which model answered and how tokens were priced, for the caption.
    pub caption: String,
}

impl Table {
    pub(crate) fn cells(&self) -> Vec<[String; 10]> {
        self.rows
            .iter()
            .map(|r| {
                let paper = paper_row(&r.scenario, r.method.as_str());
                let opt = match self.optimal.get(&r.scenario) {
                    Some(Some(n)) => n.to_string(),
                    Some(None) => "none".to_string(),
                    None => "?".to_string(),
                };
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
        let cells = self.cells();
        let mut widths: Vec<usize> = Self::HEADER.iter().map(|h| h.chars().count()).collect();
        for row in &cells {
            for (w, c) in widths.iter_mut().zip(row.iter()) {
                *w = (*w).max(c.chars().count());
            }
        }
        let line = |cols: Vec<&str>| -> String {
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
        let mut out = String::new();
        let _ = writeln!(out, "{}", line(Self::HEADER.to_vec()));
        let _ = writeln!(
            out,
            "{}",
            "-".repeat(widths.iter().sum::<usize>() + 2 * (widths.len() - 1))
        );
        let mut last = String::new();
        for row in &cells {
            if !last.is_empty() && row[0] != last {
                let _ = writeln!(out);
            }
            last = row[0].clone();
            let _ = writeln!(out, "{}", line(row.iter().map(String::as_str).collect()));
        }
        let _ = writeln!(out, "{}", self.caption);
        out
    }

    /// A Markdown table.
    pub fn to_markdown(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "| {} |", Self::HEADER.join(" | "));
        let _ = writeln!(out, "|{}", "---|".repeat(Self::HEADER.len()));
        for row in self.cells() {
            let _ = writeln!(out, "| {} |", row.join(" | "));
        }
        let _ = writeln!(out, "\n{}", self.caption);
        out
    }

    /// CSV with plain numbers (mean and std in separate columns), ours and the paper's.
    pub fn to_csv(&self) -> String {
        let mut out = String::from(
            "scenario,method,optimal_plan_length,runs,successes,plan_length_mean,plan_length_std,replans_mean,replans_std,cost_centi_usd_mean,cost_centi_usd_std,invalid_answers,paper_successes,paper_plan_length_mean,paper_plan_length_std,paper_replans_mean,paper_replans_std,paper_cost_mean,paper_cost_std\n",
        );
        let f = |v: Option<(f64, f64)>| match v {
            Some((m, s)) => format!("{m:.4},{s:.4}"),
            None => ",".to_string(),
        };
        for r in &self.rows {
            let p = paper_row(&r.scenario, r.method.as_str());
            let opt = self
                .optimal
                .get(&r.scenario)
                .copied()
                .flatten()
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

#[cfg(test)]
mod tests {
    use super::*;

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
            end_reason: String::new(),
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
            optimal: BTreeMap::from([("S1".into(), Some(4))]),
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
}
