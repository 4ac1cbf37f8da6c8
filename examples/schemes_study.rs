//! The table of the schemes study (issue 17, `sweeps/schemes.toml`): per coefficient, the rms
//! error of every scheme, method and solver at the last pass, and for the Kalman filter its
//! own standard deviation (the mean over seeds of `filter_std`) against the Monte Carlo spread
//! (the std over seeds of the estimate).
//!
//! Usage: `schemes_study RUN_DIR [BI]` (BI: the value of `axis_bi_deg_per_h`, default 0).
//! Reads `estimates.parquet` and prints Markdown tables, in the quantities' units: the gyro
//! quantities of the vector solver (and the scalar ones), then the accelerometers; a `-` where
//! a scheme's method does not determine the quantity.
use std::collections::BTreeMap;
use std::path::Path;

use fogcal::config::AxisValue;
use fogcal::model::calibration::Solver;
use fogcal::model::coefficients::Quantity;
use fogcal::model::names::Named;
use fogcal::model::spec::Method;
use fogcal::store::tables::{EstimateRow, read_estimates};

/// Statistics over seeds of one (scheme, method, solver, quantity).
#[derive(Default)]
struct Cell {
    errors: Vec<f64>,
    filter_std: Vec<f64>,
}

impl Cell {
    fn rms(&self) -> f64 {
        (self.errors.iter().map(|e| e * e).sum::<f64>() / self.errors.len() as f64).sqrt()
    }

    fn std(&self) -> f64 {
        let n = self.errors.len() as f64;
        let m = self.errors.iter().sum::<f64>() / n;
        (self.errors.iter().map(|e| (e - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    }

    fn mean_filter_std(&self) -> Option<f64> {
        (!self.filter_std.is_empty())
            .then(|| self.filter_std.iter().sum::<f64>() / self.filter_std.len() as f64)
    }
}

fn text_axis(r: &EstimateRow, name: &str) -> Option<String> {
    r.axes
        .iter()
        .find(|(c, _)| c == name)
        .map(|(_, v)| match v {
            AxisValue::Text(s) => s.clone(),
            other => other.to_string(),
        })
}

fn number_axis(r: &EstimateRow, name: &str) -> Option<f64> {
    r.axes
        .iter()
        .find(|(c, _)| c == name)
        .and_then(|(_, v)| match v {
            AxisValue::Number(x) => Some(*x),
            _ => None,
        })
}

fn main() {
    let mut args = std::env::args().skip(1);
    let dir = args.next().expect("usage: schemes_study RUN_DIR [BI]");
    let bi: f64 = args
        .next()
        .map_or(0.0, |s| s.parse().expect("BI is a number"));
    let rows = read_estimates(&Path::new(&dir).join("estimates.parquet"))
        .unwrap_or_else(|e| panic!("{e}"));
    let last = rows.iter().map(|r| r.pass).max().expect("rows");
    type Column = (String, Method, Solver);
    let mut cells: BTreeMap<(Quantity, Column), Cell> = BTreeMap::new();
    let mut columns: Vec<Column> = Vec::new();
    for r in rows.iter().filter(|r| r.pass == last) {
        if number_axis(r, "axis_bi_deg_per_h").is_some_and(|x| x != bi) {
            continue;
        }
        let scheme = text_axis(r, "axis_scheme").unwrap_or_else(|| "-".into());
        let column = (scheme, r.method, r.solver);
        if !columns.contains(&column) {
            columns.push(column.clone());
        }
        let cell = cells.entry((r.quantity, column)).or_default();
        cell.errors.push(r.abs_error);
        if let Some(s) = r.filter_std {
            cell.filter_std.push(s);
        }
    }
    columns.sort_by(|a, b| {
        (&a.0, a.1.spelling(), a.2.spelling()).cmp(&(&b.0, b.1.spelling(), b.2.spelling()))
    });
    println!("pass {last}, bias instability {bi} deg/h; rms error over seeds, quantity's unit\n");
    let head: Vec<String> = columns
        .iter()
        .map(|(s, m, v)| format!("{s} {} {}", m.spelling(), v.spelling()))
        .collect();
    println!(
        "| quantity | unit | truth | {} | kalman: filter std / MC std |",
        head.join(" | ")
    );
    println!("|---|---|---|{}---|", "---|".repeat(columns.len()));
    for q in Quantity::ALL {
        let any = columns.iter().any(|c| cells.contains_key(&(q, c.clone())));
        if !any {
            continue;
        }
        let truth = rows
            .iter()
            .find(|r| r.quantity == q)
            .map_or(f64::NAN, |r| r.truth);
        let values: Vec<String> = columns
            .iter()
            .map(|c| {
                cells
                    .get(&(q, c.clone()))
                    .map_or("-".into(), |cell| format!("{:.3e}", cell.rms()))
            })
            .collect();
        let consistency = columns
            .iter()
            .filter_map(|c| cells.get(&(q, c.clone())))
            .find_map(|cell| cell.mean_filter_std().map(|f| (f, cell.std())))
            .map_or("-".into(), |(f, s)| {
                format!("{:.3e} / {:.3e} = {:.2}", f, s, f / s)
            });
        println!(
            "| {} | {} | {:.4e} | {} | {consistency} |",
            q.spelling(),
            q.unit().symbol(),
            truth,
            values.join(" | ")
        );
    }
    common_rotation(&rows, last, bi);
}

/// The one direction a zero-velocity filter hardly sees from a start of known attitude: a
/// common rotation of both triads about the body axis vertical at the start (`x` for the
/// 19-position sequence), a constant azimuth error of the navigation frame that gravity cannot
/// see and only the Earth rate reveals. It moves `v_yz` and `v_zy` of both triads alike, so per
/// seed the table shows the rms error of `(v_yz + v_zy) / 2` of the gyros, of the
/// accelerometers, and of their difference (the triads' relative misalignment), in arcsec.
fn common_rotation(rows: &[EstimateRow], last: u32, bi: f64) {
    use Quantity::{AccVYz, AccVZy, VYz, VZy};
    type Key = (String, Method, Solver, u32, u32);
    let mut parts: BTreeMap<Key, [Option<f64>; 4]> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.pass == last) {
        if number_axis(r, "axis_bi_deg_per_h").is_some_and(|x| x != bi) {
            continue;
        }
        let Some(slot) = [VYz, VZy, AccVYz, AccVZy]
            .iter()
            .position(|&q| q == r.quantity)
        else {
            continue;
        };
        // Gyro misalignments are in deg in the tables, the accelerometers' in arcsec.
        let arcsec = if slot < 2 { 3600.0 } else { 1.0 };
        let scheme = text_axis(r, "axis_scheme").unwrap_or_else(|| "-".into());
        parts
            .entry((scheme, r.method, r.solver, r.sigma_index, r.seed))
            .or_default()[slot] = Some(r.abs_error * arcsec);
    }
    type Column = (String, Method, Solver);
    let mut sums: BTreeMap<Column, ([f64; 3], usize)> = BTreeMap::new();
    for ((scheme, method, solver, _, _), v) in parts {
        let [Some(g1), Some(g2), Some(a1), Some(a2)] = v else {
            continue;
        };
        let (g, a) = (0.5 * (g1 + g2), 0.5 * (a1 + a2));
        let e = sums.entry((scheme, method, solver)).or_default();
        for (k, x) in [g, a, g - a].into_iter().enumerate() {
            e.0[k] += x * x;
        }
        e.1 += 1;
    }
    println!(
        "\nthe common rotation about body x: rms error over seeds, arcsec\n\n\
         | scheme, method, solver | gyros (v_yz + v_zy) / 2 | accelerometers (acc_v_yz + acc_v_zy) / 2 | gyros - accelerometers |\n|---|---|---|---|"
    );
    for ((scheme, method, solver), (sq, n)) in sums {
        let rms = sq.map(|x| format!("{:.3e}", (x / n as f64).sqrt()));
        println!(
            "| {scheme} {} {} | {} |",
            method.spelling(),
            solver.spelling(),
            rms.join(" | ")
        );
    }
}
