//! The printed report of `fogcal compare` ([`CompareReport::to_text`]); `--json` prints the
//! report's serde form instead.

use std::fmt::Write;

use super::{CellResult, CompareReport, Difference, Mode, NotComparable};
use crate::store::tables::AXIS_PREFIX;

/// Longest list of differences or not-comparable cells printed in the text report (`--json`
/// has them all).
const TEXT_LIST_LIMIT: usize = 200;

impl CompareReport {
    /// The printed report.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "fogcal compare: baseline {} vs candidate {}",
            self.baseline, self.candidate
        );
        match self.mode {
            Mode::Exact => self.exact_section(&mut out),
            Mode::Statistical => self.statistical_section(&mut out),
        }
        let _ = writeln!(out, "not comparable: {} cells", self.not_comparable.len());
        limited_list(&mut out, &self.not_comparable, |n: &NotComparable| {
            format!("{}: {}", n.cell.label(), n.reason)
        });
        for n in &self.notes {
            let _ = writeln!(out, "note: {n}");
        }
        let _ = writeln!(out, "result: {}", self.verdict());
        out
    }

    fn exact_section(&self, out: &mut String) {
        let _ = writeln!(
            out,
            "mode: exact (same configuration, hash {}): {} estimates in {} cells, relative tolerance {:e}",
            short_hash(&self.baseline_config_hash),
            self.rows_compared,
            self.cells_compared,
            self.options.tolerance
        );
        let _ = writeln!(out, "differences: {}", self.differences.len());
        limited_list(out, &self.differences, |d: &Difference| {
            let f = |v: Option<f64>| v.map_or("missing".to_string(), |x| format!("{x:.17e}"));
            format!(
                "{} seed {}: baseline {}, candidate {}",
                d.cell.label(),
                d.seed,
                f(d.baseline),
                f(d.candidate)
            )
        });
    }

    fn statistical_section(&self, out: &mut String) {
        let _ = writeln!(
            out,
            "mode: statistical (configurations differ: baseline {}, candidate {}): {} cells; per cell Welch t-test (mean error) and F-test (spread), Benjamini-Hochberg FDR {} over {} tests; min effect {} % of the rms error",
            short_hash(&self.baseline_config_hash),
            short_hash(&self.candidate_config_hash),
            self.cells_compared,
            self.options.fdr,
            2 * self.cells_compared,
            100.0 * self.options.min_effect
        );
        for (what, cells) in [("regressed", &self.regressed), ("improved", &self.improved)] {
            let _ = writeln!(out, "{what}: {} cells", cells.len());
            if !cells.is_empty() {
                cell_table(out, cells);
            }
        }
        let _ = writeln!(
            out,
            "changed significantly by less than the min effect: {} cells",
            self.changed_below_min_effect
        );
    }

    fn verdict(&self) -> String {
        if !self.has_regression() {
            return "no regression".to_string();
        }
        match self.mode {
            Mode::Exact => format!(
                "REGRESSION: {} estimates differ from the baseline",
                self.differences.len()
            ),
            Mode::Statistical => format!("REGRESSION: {} cells regressed", self.regressed.len()),
        }
    }
}

/// The first 12 characters of a configuration hash.
fn short_hash(hash: &str) -> &str {
    &hash[..hash.len().min(12)]
}

/// One indented line per item, at most [`TEXT_LIST_LIMIT`], then how many more there are.
fn limited_list<T>(out: &mut String, items: &[T], line: impl Fn(&T) -> String) {
    for item in items.iter().take(TEXT_LIST_LIMIT) {
        let _ = writeln!(out, "  {}", line(item));
    }
    if items.len() > TEXT_LIST_LIMIT {
        let _ = writeln!(
            out,
            "  ... and {} more (--json lists them all)",
            items.len() - TEXT_LIST_LIMIT
        );
    }
}

/// A cell's rms error: relative to the truth in % where it is defined (what the summary tables
/// show), otherwise in the quantity's unit.
fn fmt_cell_stat(r: &CellResult, v: f64) -> String {
    if r.truth != 0.0 {
        format!("{:.3e} %", 100.0 * v / r.truth.abs())
    } else {
        format!("{v:.3e} {}", if r.unit.is_empty() { "-" } else { r.unit })
    }
}

fn fmt_change(v: f64) -> String {
    if v.is_finite() {
        format!("{:+.1} %", 100.0 * v)
    } else {
        "from 0".to_string()
    }
}

/// The axes column of the cell table (empty when no cell has axes).
fn axes_column(text: &str, shown: bool) -> String {
    if shown {
        format!("{text:<24} ")
    } else {
        String::new()
    }
}

/// The table of regressed or improved cells.
fn cell_table(out: &mut String, cells: &[CellResult]) {
    let axes = cells.iter().any(|r| !r.cell.axes.is_empty());
    let _ = writeln!(
        out,
        "  {:>11} {}{:>4} {:<11} {:<13} {:<8} {:>4} {:>4} {:>18} {:>18} {:>9} {:>9} {:>9}",
        "sigma rad/s",
        axes_column("axes", axes),
        "pass",
        "method",
        "solver",
        "quantity",
        "n_b",
        "n_c",
        "rms baseline",
        "rms candidate",
        "change",
        "q mean",
        "q spread"
    );
    for r in cells {
        let ax = r
            .cell
            .axes
            .iter()
            .map(|(k, v)| format!("{}={v}", k.trim_start_matches(AXIS_PREFIX)))
            .collect::<Vec<_>>()
            .join(",");
        let _ = writeln!(
            out,
            "  {:>11.3e} {}{:>4} {:<11} {:<13} {:<8} {:>4} {:>4} {:>18} {:>18} {:>9} {:>9.1e} {:>9.1e}",
            r.sigma_rad_s_candidate,
            axes_column(&ax, axes),
            r.cell.pass,
            r.cell.method.name(),
            r.cell.solver.name(),
            r.cell.quantity.name(),
            r.n_baseline,
            r.n_candidate,
            fmt_cell_stat(r, r.rms_baseline),
            fmt_cell_stat(r, r.rms_candidate),
            fmt_change(r.rms_change),
            r.q_mean,
            r.q_spread
        );
    }
}
