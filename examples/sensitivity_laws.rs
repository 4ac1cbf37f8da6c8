//! The power laws of a sensitivity sweep (issue 14, `sweeps/sensitivity-*.toml`): for every
//! method, solver, quantity and value of the other axes, the least-squares fit of
//! `log rms|error| = c + a log x` over the grid points, `x` the numeric axis named.
//!
//! Usage: `sensitivity_laws RUN_DIR AXIS_COLUMN [QUANTITY ...]` (default quantities: the three
//! biases, the three scale factors and D_xz). Reads `summary.parquet` (last pass, `abs_error_rms`
//! in the quantity's unit) and prints a Markdown table: the exponent `a` with its 95 % interval
//! (ordinary least squares, Student t with n - 2 degrees of freedom), the rms at the smallest
//! and the largest `x`. Points with a zero rms are left out of the fit.
use std::collections::BTreeMap;
use std::path::Path;

use fogcal::config::AxisValue;
use fogcal::model::coefficients::Quantity;
use fogcal::model::names::Named;
use fogcal::store::tables::read_summary;

/// Two-sided 97.5 % quantiles of Student's t for 1..=10 degrees of freedom (then 1.96).
const T975: [f64; 10] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
];

/// Slope and its 95 % half-width of the OLS fit of `y` on `x`.
fn fit(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let n = points.len() as f64;
    if points.len() < 3 {
        return None;
    }
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let sxx: f64 = points.iter().map(|(x, _)| (x - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let slope = sxy / sxx;
    let resid: f64 = points
        .iter()
        .map(|(x, y)| (y - my - slope * (x - mx)).powi(2))
        .sum();
    let dof = points.len() - 2;
    let se = (resid / dof as f64 / sxx).sqrt();
    let t = T975.get(dof - 1).copied().unwrap_or(1.96);
    Some((slope, t * se))
}

fn main() {
    let mut args = std::env::args().skip(1);
    let usage = "usage: sensitivity_laws RUN_DIR AXIS_COLUMN [QUANTITY ...]";
    let dir = args.next().expect(usage);
    let axis = args.next().expect(usage);
    let mut wanted: Vec<Quantity> = args
        .map(|q| Quantity::parse_name(&q).unwrap_or_else(|e| panic!("{e}")))
        .collect();
    if wanted.is_empty() {
        use Quantity::*;
        wanted = vec![WnX, WnY, WnZ, DkX, DkY, DkZ, DXz];
    }
    let rows = read_summary(&Path::new(&dir).join("summary.parquet")).expect("summary");
    let last = rows.iter().map(|r| r.pass).max().expect("rows");
    // (method, solver, other axes, quantity) -> [(x, rms)]
    type Key = (String, String, String, usize);
    let mut series: BTreeMap<Key, Vec<(f64, f64)>> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.pass == last) {
        let Some(q) = wanted.iter().position(|&q| q == r.quantity) else {
            continue;
        };
        let x = match r.axes.iter().find(|(n, _)| *n == axis) {
            Some((_, AxisValue::Number(x))) => *x,
            _ => panic!("{axis} is not a numeric axis column of {dir}"),
        };
        let others = r
            .axes
            .iter()
            .filter(|(n, _)| *n != axis)
            .map(|(n, v)| format!("{}={v}", n.trim_start_matches("axis_")))
            .collect::<Vec<_>>()
            .join(" ");
        let key = (
            r.method.name().to_string(),
            r.solver.name().to_string(),
            others,
            q,
        );
        if let Some(rms) = r.abs_error_rms.filter(|&v| v > 0.0) {
            series.entry(key).or_default().push((x, rms));
        }
    }
    println!(
        "| method | solver | other axes | quantity | exponent a [95 % CI] | rms at min x | rms at max x |"
    );
    println!("|---|---|---|---|---|---|---|");
    for ((method, solver, others, q), mut pts) in series {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let logs: Vec<(f64, f64)> = pts.iter().map(|(x, y)| (x.ln(), y.ln())).collect();
        let law = fit(&logs).map_or("-".to_string(), |(a, h)| {
            format!("{a:+.3} [{:+.3}, {:+.3}]", a - h, a + h)
        });
        let (first, last) = (pts.first().unwrap(), pts.last().unwrap());
        println!(
            "| {method} | {solver} | {others} | {} | {law} | {:.3e} (x={}) | {:.3e} (x={}) |",
            wanted[q].name(),
            first.1,
            first.0,
            last.1,
            last.0
        );
    }
}
