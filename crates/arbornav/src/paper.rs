//! The paper's Table 1, shipped in `assets/paper_table1.toml`, to print beside our numbers.

use serde::Deserialize;

const PAPER_TABLE1: &str = include_str!("../../../assets/paper_table1.toml");

/// One row of the paper's Table 1.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperRow {
    pub scenario: String,
    /// Method name as in [`arbornav_planner::Method::as_str`].
    pub method: String,
    /// Successes out of 10.
    pub successes: u32,
    /// Mean and standard deviation.
    pub plan_length: [f64; 2],
    /// Absent for "w/o replan".
    pub replans: Option<[f64; 2]>,
    /// 10⁻² USD.
    pub cost: [f64; 2],
}

#[derive(Deserialize)]
struct PaperFile {
    row: Vec<PaperRow>,
}

/// The paper's Table 1 (20 rows).
pub fn paper_table1() -> Vec<PaperRow> {
    // The file is compiled in and checked by a test; an error here is a build defect, not input.
    toml::from_str::<PaperFile>(PAPER_TABLE1)
        .map(|f| f.row)
        .unwrap_or_default()
}

/// The paper's row for a scenario and method, if the paper has one.
pub fn paper_row(scenario: &str, method: &str) -> Option<PaperRow> {
    paper_table1()
        .into_iter()
        .find(|r| r.scenario.eq_ignore_ascii_case(scenario) && r.method == method)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_table_is_complete() {
        let rows = paper_table1();
        assert_eq!(rows.len(), 20);
        let ours_s4 = paper_row("S4", "tree").unwrap();
        assert_eq!(ours_s4.successes, 7);
        assert_eq!(ours_s4.cost, [11.61, 0.77]);
        assert!(paper_row("S1", "without_replan").unwrap().replans.is_none());
    }
}
