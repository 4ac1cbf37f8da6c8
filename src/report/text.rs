//! `fogcal summary DIR`: a readable table of a finished run, from its `summary.parquet`.
//!
//! One block per (method, solver) of the chosen pass (default: the last): a row per grid point
//! (noise level and sweep axes), a column per quantity, each cell the mean and, in parentheses,
//! the standard deviation over seeds of the relative error in percent (the absolute error, in
//! the quantity's unit, where the truth is 0 and the relative error is undefined). Blocks and
//! columns are in the model's order (the paper method first, solvers by name, the quantities in
//! the paper's order); rows by grid index.

use std::collections::BTreeSet;
use std::fmt::Write;

use super::error::SummaryError;
use crate::model::calibration::Solver;
use crate::model::coefficients::Quantity;
use crate::model::names::Named;
use crate::model::spec::Method;
use crate::store::tables::SummaryRow;

/// Which part of the summary to show. Method and solver are spellings as the user gave them;
/// [`render`] checks them against the run.
#[derive(Debug, Clone, Default)]
pub struct Filter {
    /// Only this method.
    pub method: Option<String>,
    /// Only this solver.
    pub solver: Option<String>,
    /// This pass (default: the last).
    pub pass: Option<u32>,
}

/// The sweep-axis values of a grid point: `(axis_<name>, value)`.
type AxisValues = [(String, f64)];

/// Width of a quantity's column.
const CELL: usize = 19;

/// Renders the part of `rows` that `filter` selects as text; an error names an unknown filter
/// value and what the run has, rather than showing nothing.
pub fn render(rows: &[SummaryRow], filter: &Filter) -> Result<String, SummaryError> {
    let (pass, selected) = select(rows, filter)?;
    let blocks: BTreeSet<(Method, Solver)> =
        selected.iter().map(|r| (r.method, r.solver)).collect();
    let mut out = String::new();
    for (method, solver) in blocks {
        let block: Vec<&SummaryRow> = selected
            .iter()
            .copied()
            .filter(|r| r.method == method && r.solver == solver)
            .collect();
        write_block(&mut out, method, solver, pass, &block);
    }
    Ok(out)
}

/// The spellings of `values`, comma-separated, in the order of the spellings.
fn list<T: Named>(values: impl Iterator<Item = T>) -> String {
    let names: BTreeSet<&str> = values.map(T::spelling).collect();
    names.into_iter().collect::<Vec<_>>().join(", ")
}

/// The value of `T` spelled `given`, if the run has it; else an error from `unknown` with the
/// spellings the run has.
fn resolve<T: Named + Ord>(
    given: Option<&str>,
    present: &BTreeSet<T>,
    unknown: impl FnOnce(String, String) -> SummaryError,
) -> Result<Option<T>, SummaryError> {
    let Some(given) = given else {
        return Ok(None);
    };
    match T::from_name(given).filter(|v| present.contains(v)) {
        Some(v) => Ok(Some(v)),
        None => Err(unknown(given.to_string(), list(present.iter().copied()))),
    }
}

/// The pass and the rows of the filter.
fn select<'r>(
    rows: &'r [SummaryRow],
    filter: &Filter,
) -> Result<(u32, Vec<&'r SummaryRow>), SummaryError> {
    let last = rows
        .iter()
        .map(|r| r.pass)
        .max()
        .ok_or(SummaryError::Empty)?;
    let pass = filter.pass.unwrap_or(last);
    let methods: BTreeSet<Method> = rows.iter().map(|r| r.method).collect();
    let solvers: BTreeSet<Solver> = rows.iter().map(|r| r.solver).collect();
    let method = resolve(filter.method.as_deref(), &methods, |given, available| {
        SummaryError::UnknownMethod { given, available }
    })?;
    let solver = resolve(filter.solver.as_deref(), &solvers, |given, available| {
        SummaryError::UnknownSolver { given, available }
    })?;
    if pass > last {
        return Err(SummaryError::NoPass { pass, last });
    }
    let selected: Vec<&SummaryRow> = rows
        .iter()
        .filter(|r| {
            r.pass == pass
                && method.is_none_or(|m| r.method == m)
                && solver.is_none_or(|s| r.solver == s)
        })
        .collect();
    if selected.is_empty() {
        return Err(SummaryError::NothingMatches {
            last,
            methods: list(methods.into_iter()),
            solvers: list(solvers.into_iter()),
        });
    }
    Ok((pass, selected))
}

/// One block: its heading, the column heads, one line per grid point.
fn write_block(out: &mut String, method: Method, solver: Solver, pass: u32, block: &[&SummaryRow]) {
    let quantities: BTreeSet<Quantity> = block.iter().map(|r| r.quantity).collect();
    // One line per grid point (sigma and the sweep axes, if any).
    let mut points: Vec<(u32, f64, &AxisValues)> = block
        .iter()
        .map(|r| (r.sigma_index, r.sigma_rad_s, r.axes.as_slice()))
        .collect();
    points.sort_by_key(|s| s.0);
    points.dedup_by_key(|s| s.0);
    let n = block.iter().map(|r| r.n_total).max().unwrap_or(0);
    let _ = writeln!(
        out,
        "\nmethod {method}, solver {solver}, pass {pass}: relative error, % -- mean (std) over {n} seeds"
    );
    let _ = write!(out, "{:>11}", "sigma rad/s");
    for (a, _) in points.first().map_or(&[][..], |p| p.2) {
        let _ = write!(out, " {a:>12}");
    }
    for q in &quantities {
        let _ = write!(out, " {q:>CELL$}");
    }
    let _ = writeln!(out);
    for (si, sigma, axes) in points {
        let _ = write!(out, "{sigma:>11.3e}");
        for (_, v) in axes {
            let _ = write!(out, " {v:>12.4e}");
        }
        for &q in &quantities {
            let r = block
                .iter()
                .find(|r| r.sigma_index == si && r.quantity == q);
            let _ = write!(out, " {:>CELL$}", cell_text(r.copied()));
        }
        let _ = writeln!(out);
    }
}

/// A cell: the relative error's mean (std) in %, or the absolute error where the truth is 0.
fn cell_text(r: Option<&SummaryRow>) -> String {
    match r {
        Some(r) if r.n > 0 => mean_std(r.rel_error_mean, r.rel_error_std, 100.0),
        Some(r) => format!("abs {}", mean_std(r.abs_error_mean, None, 1.0)),
        None => "-".to_string(),
    }
}

fn mean_std(mean: Option<f64>, std: Option<f64>, scale: f64) -> String {
    match (mean, std) {
        (Some(m), Some(s)) => format!("{:+.2e} ({:.1e})", m * scale, s * scale),
        (Some(m), None) => format!("{:+.2e}", m * scale),
        _ => "-".to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(method: Method, solver: Solver, quantity: Quantity, sigma_index: u32) -> SummaryRow {
        let some = Some(1e-3);
        SummaryRow {
            sigma_index,
            sigma_rad_s: 1e-7 * f64::from(sigma_index + 1),
            arw_rad_sqrt_s: 1e-8,
            pass: 0,
            method,
            solver,
            quantity,
            truth: 1.0,
            n: 2,
            n_total: 2,
            rel_error_mean: some,
            rel_error_std: some,
            rel_error_sem: some,
            rel_error_rms: some,
            rel_error_min: some,
            rel_error_p05: some,
            rel_error_median: some,
            rel_error_p95: some,
            rel_error_max: some,
            abs_error_mean: some,
            abs_error_std: some,
            abs_error_sem: some,
            abs_error_rms: some,
            abs_error_min: some,
            abs_error_p05: some,
            abs_error_median: some,
            abs_error_p95: some,
            abs_error_max: some,
            axes: Vec::new(),
        }
    }

    #[test]
    fn a_method_or_solver_the_run_lacks_is_named_with_what_it_has() {
        let rows = vec![row(Method::Paper, Solver::Vector, Quantity::DkX, 0)];
        let filter = |method: &str, solver: &str| Filter {
            method: (!method.is_empty()).then(|| method.to_string()),
            solver: (!solver.is_empty()).then(|| solver.to_string()),
            pass: None,
        };
        // A known spelling that this run does not have is as unknown as a misspelling.
        assert_eq!(
            render(&rows, &filter("traditional", "")).unwrap_err(),
            SummaryError::UnknownMethod {
                given: "traditional".into(),
                available: "paper".into()
            }
        );
        let e = render(&rows, &filter("", "closed-form")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown solver \"closed-form\": this run has solvers vector"
        );
        assert_eq!(render(&[], &Filter::default()), Err(SummaryError::Empty));
    }

    #[test]
    fn columns_follow_the_papers_order_and_rows_the_grid() {
        let rows = vec![
            row(Method::Paper, Solver::ClosedForm, Quantity::WnX, 1),
            row(Method::Paper, Solver::ClosedForm, Quantity::DXy, 0),
            row(Method::Paper, Solver::ClosedForm, Quantity::DkX, 1),
            row(Method::Paper, Solver::ClosedForm, Quantity::DkX, 0),
        ];
        let text = render(&rows, &Filter::default()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let head: Vec<&str> = lines[2].split_whitespace().collect();
        assert_eq!(head, ["sigma", "rad/s", "dk_x", "w_nx", "D_xy"], "{text}");
        assert!(lines[3].starts_with("   1.000e-7"), "{text}");
        assert!(lines[4].starts_with("   2.000e-7"), "{text}");
        // A cell the run does not have is a dash.
        assert_eq!(lines[4].split_whitespace().last(), Some("-"), "{text}");
    }
}
