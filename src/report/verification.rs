//! The report's section on the noiseless verification: the chain of
//! [`crate::analysis::verify`] run again without noise on the run's configuration, shown as
//! the largest |relative error| per method and pass, then the last pass in full.

use super::Block;
use crate::analysis::verify::{self, MethodReport, PAPER_TOLERANCE_PCT, VerifyReport};
use crate::config::Config;
use crate::model::experiment::RunError;

/// The noiseless verification of `cfg` as blocks: of its first grid point, and of the first
/// point of each other scheme (a sweep over `table.scheme` verifies both chains).
pub(super) fn blocks(cfg: &Config) -> Result<Vec<Block>, RunError> {
    let mut schemes = Vec::new();
    let mut blocks = Vec::new();
    for point in 0..cfg.points.len() {
        let scheme = cfg.spec(point).scheme();
        if !schemes.contains(&scheme) {
            schemes.push(scheme);
            blocks.extend(point_blocks(cfg, point)?);
        }
    }
    Ok(blocks)
}

fn point_blocks(cfg: &Config, point: usize) -> Result<Vec<Block>, RunError> {
    let report = verify::verify_with(cfg, point, verify::BuiltInAccelerometers::Skip)?;
    let which = if !report.axes.is_empty() {
        let axes: Vec<String> = report
            .axes
            .iter()
            .map(|(c, v)| format!("{c} = {v}"))
            .collect();
        format!(" at grid point {point} ({})", axes.join(", "))
    } else {
        String::new()
    };
    let solvers: Vec<String> = report
        .methods
        .iter()
        .map(|m| format!("{} {}", m.method, m.solver))
        .collect();
    let mut blocks = vec![
        Block::Paragraph(format!(
            "The whole chain run once more without noise on the configuration of this run{which} (method and solver: {}). \
             Largest |relative error| per pass, in %; the paper's bound for its own experiment is {PAPER_TOLERANCE_PCT:e} %.",
            solvers.join(", ")
        )),
        worst_per_pass(&report.methods),
    ];
    for m in &report.methods {
        blocks.extend(last_pass(m));
    }
    let acc = &report.accelerometer.methods;
    if !acc.is_empty() {
        blocks.push(Block::Paragraph(
            "The accelerometer coefficients of the same noiseless run (issue 16): largest |relative error| per pass, in %."
                .into(),
        ));
        blocks.push(worst_per_pass(acc));
        for m in acc {
            blocks.extend(last_pass(m));
        }
    }
    blocks.push(Block::Paragraph(verdict(&report)));
    Ok(blocks)
}

fn fmt_pct(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.3e}"))
}

/// The table of the largest |relative error| per method (rows) and pass (columns).
fn worst_per_pass(methods: &[MethodReport]) -> Block {
    let passes: Vec<u32> = methods
        .first()
        .map(|m| m.passes.iter().map(|p| p.pass).collect())
        .unwrap_or_default();
    let mut header = vec!["method".to_string()];
    header.extend(passes.iter().map(|p| format!("pass {p}")));
    let rows = methods
        .iter()
        .map(|m| {
            let mut row = vec![m.method.name().to_string()];
            row.extend(m.passes.iter().map(|p| {
                fmt_pct(
                    p.quantities
                        .iter()
                        .filter_map(|q| q.rel_error_pct)
                        .map(f64::abs)
                        .reduce(f64::max),
                )
            }));
            row
        })
        .collect();
    Block::Table(header, rows)
}

/// The last pass of one method in full: every quantity's truth, estimate and errors.
fn last_pass(m: &MethodReport) -> Vec<Block> {
    let Some(last) = m.passes.last() else {
        return Vec::new();
    };
    let rows = last
        .quantities
        .iter()
        .map(|q| {
            let unit = if q.unit.is_empty() { "-" } else { q.unit };
            vec![
                q.quantity.name().to_string(),
                unit.to_string(),
                format!("{:.10e}", q.truth),
                format!("{:.10e}", q.estimate),
                format!("{:+.3e}", q.abs_error),
                q.rel_error_pct.map_or("-".into(), |r| format!("{r:+.3e}")),
            ]
        })
        .collect();
    let header = [
        "quantity",
        "unit",
        "truth",
        "estimate",
        "abs error",
        "rel error, %",
    ];
    vec![
        Block::Paragraph(format!(
            "Method {}, pass {} (noiseless):",
            m.method.name(),
            last.pass
        )),
        Block::Table(header.map(String::from).to_vec(), rows),
    ]
}

/// Whether the last pass is within the paper's bound.
fn verdict(report: &VerifyReport) -> String {
    let failures = report.failures(PAPER_TOLERANCE_PCT);
    if failures.is_empty() {
        format!("Every quantity of the last pass is within {PAPER_TOLERANCE_PCT:e} %.")
    } else {
        format!(
            "{} quantities of the last pass exceed {PAPER_TOLERANCE_PCT:e} % (expected for a configuration coarser than the paper's: shorter runs, lower rate or fewer passes).",
            failures.len()
        )
    }
}
