//! The report's summary tables: the last pass, one table per (solver, method), a row per
//! quantity and a column per noise level; each cell the rms over seeds of the relative error in
//! %, then the mean and ± the std (the absolute error, in the quantity's unit, where the truth
//! is 0), and for the Kalman filter its own std (the summary's `filter_std_mean`, in the same
//! unit). Solvers, methods and quantities are in the model's order.

use std::collections::BTreeSet;

use super::Block;
use crate::model::calibration::Solver;
use crate::model::coefficients::Quantity;
use crate::model::names::counted;
use crate::model::spec::Method;
use crate::store::tables::SummaryRow;

/// The summary tables of the last pass of `rows`, with the paragraph that explains them.
pub(super) fn blocks(rows: &[SummaryRow]) -> Vec<Block> {
    let Some(pass) = rows.iter().map(|r| r.pass).max() else {
        return vec![Block::Paragraph("The summary table is empty.".into())];
    };
    let rows: Vec<&SummaryRow> = rows.iter().filter(|r| r.pass == pass).collect();
    let solvers: BTreeSet<Solver> = rows.iter().map(|r| r.solver).collect();
    let methods: BTreeSet<Method> = rows.iter().map(|r| r.method).collect();
    let mut blocks = vec![Block::Paragraph(format!(
        "Pass {pass} (the last). Each cell: the rms over seeds of the relative error in %, then the mean and ± the std (below it, or in parentheses). \
         Where the truth is 0 (unit marked abs) the absolute error in the quantity's unit. \
         For the Kalman filter a fourth line, filter ±: the filter's own std of the estimate (the mean over seeds of what it reports), to set beside the ± std over seeds. \
         Extra sweep axes, if any, are not separated here: see the tables."
    ))];
    for &solver in &solvers {
        for &method in &methods {
            let sel: Vec<&SummaryRow> = rows
                .iter()
                .copied()
                .filter(|r| r.solver == solver && r.method == method)
                .collect();
            if !sel.is_empty() {
                blocks.extend(table(method, solver, &sel));
            }
        }
    }
    blocks
}

/// The heading and table of one (solver, method).
fn table(method: Method, solver: Solver, sel: &[&SummaryRow]) -> [Block; 2] {
    let quantities: BTreeSet<Quantity> = sel.iter().map(|r| r.quantity).collect();
    let mut sigmas: Vec<(u32, f64)> = sel.iter().map(|r| (r.sigma_index, r.sigma_rad_s)).collect();
    sigmas.sort_by_key(|a| a.0);
    sigmas.dedup_by(|a, b| a.0 == b.0);
    let mut header = vec!["quantity".to_string(), "unit".to_string()];
    header.extend(sigmas.iter().map(|(_, s)| format!("sigma, rad/s\n{s:.2e}")));
    let body = quantities
        .iter()
        .map(|&q| quantity_row(q, sel, &sigmas))
        .collect();
    let n = sel.iter().map(|r| r.n_total).max().unwrap_or(0);
    [
        Block::Heading(
            3,
            format!(
                "method {method}, solver {solver} ({})",
                counted(u64::from(n), "seed")
            ),
        ),
        Block::Table(header, body),
    ]
}

/// The row of one quantity: its name, its unit, a cell per noise level.
fn quantity_row(q: Quantity, sel: &[&SummaryRow], sigmas: &[(u32, f64)]) -> Vec<String> {
    let relative = sel
        .iter()
        .any(|r| r.quantity == q && r.rel_error_rms.is_some());
    let unit = if relative {
        "%".to_string()
    } else {
        let u = q.unit().symbol();
        format!("abs, {}", if u.is_empty() { "-" } else { u })
    };
    let mut row = vec![q.name().to_string(), unit];
    for &(i, _) in sigmas {
        let cell = sel
            .iter()
            .find(|r| r.sigma_index == i && r.quantity == q)
            .map_or("-".to_string(), |r| cell_text(r, relative));
        row.push(cell);
    }
    row
}

/// A cell: rms, mean and ± std, of the relative error in % or of the absolute error; for the
/// Kalman filter's rows its own std as a fourth line, in the same unit (relative: over |truth|,
/// as the relative error's std is the absolute one's).
fn cell_text(r: &SummaryRow, relative: bool) -> String {
    let (rms, mean, std, scale) = if relative {
        (r.rel_error_rms, r.rel_error_mean, r.rel_error_std, 100.0)
    } else {
        (r.abs_error_rms, r.abs_error_mean, r.abs_error_std, 1.0)
    };
    let mut text = format!(
        "{}\n{}\n± {}",
        rms.map_or("-".into(), |v| format!("{:.2e}", scale * v)),
        mean.map_or("-".into(), |v| format!("{:+.1e}", scale * v)),
        std.map_or("-".into(), |v| format!("{:.1e}", scale * v)),
    );
    if let Some(f) = r.filter_std_in(relative) {
        text.push_str(&format!("\nfilter ± {:.1e}", scale * f));
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::text::tests::{kalman_dk_x, row};

    #[test]
    fn the_kalman_filters_own_std_is_a_fourth_line_in_the_unit_of_the_std() {
        let kalman = kalman_dk_x();
        assert_eq!(
            cell_text(&kalman, true).lines().collect::<Vec<_>>()[2..],
            ["± 5.0e0", "filter ± 6.0e0"]
        );
        assert!(cell_text(&kalman, false).ends_with("± 1.0e-6\nfilter ± 1.2e-6"));
        let paper = row(Method::Paper, Solver::Vector, Quantity::DkX, 0);
        assert!(!cell_text(&paper, true).contains("filter"));
    }
}
