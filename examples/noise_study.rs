//! The analysis of `sweeps/noise-study.toml` (issue 7): for every grid point and solver, the
//! error spread of the paper method against the traditional method on the same samples.
//!
//! Usage: `noise_study RUN_DIR [QUANTITY ...]` (default quantities: the three biases, the
//! scale factors and D_xz). For each grid point, solver and quantity of the last pass it prints
//! the rms over seeds of the absolute error of both methods, their ratio paper/traditional and a
//! 95 % paired bootstrap interval of that ratio (seeds resampled jointly for both methods, 4000
//! resamples, a fixed seed), and the paired difference of the squared errors with its normal
//! 95 % interval. Markdown output.
use std::collections::BTreeMap;
use std::path::Path;

use fogcal::model::coefficients::Quantity;
use fogcal::model::names::Named;
use fogcal::model::spec::Method;
use fogcal::store::tables::read_estimates;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Grid point, solver, quantity: the solver and quantity by their spellings (the tables' order).
type Key = (u32, &'static str, &'static str);

fn main() {
    let mut args = std::env::args().skip(1);
    let dir = args
        .next()
        .expect("usage: noise_study RUN_DIR [QUANTITY ...]");
    let mut wanted: Vec<Quantity> = args
        .map(|q| Quantity::parse_name(&q).unwrap_or_else(|e| panic!("{e}")))
        .collect();
    if wanted.is_empty() {
        use Quantity::*;
        wanted = vec![WnX, WnY, WnZ, DkX, DkY, DkZ, DXz];
    }
    let rows = read_estimates(&Path::new(&dir).join("estimates.parquet")).expect("estimates");
    let last = rows.iter().map(|r| r.pass).max().expect("rows");
    // (point, solver, quantity) -> seed -> [paper, traditional] abs error.
    let mut errors: BTreeMap<Key, BTreeMap<u32, [Option<f64>; 2]>> = BTreeMap::new();
    let mut labels: BTreeMap<u32, String> = BTreeMap::new();
    for r in rows
        .iter()
        .filter(|r| r.pass == last && wanted.contains(&r.quantity))
    {
        let m = usize::from(r.method == Method::Traditional);
        let slot = errors
            .entry((r.sigma_index, r.solver.name(), r.quantity.name()))
            .or_default()
            .entry(r.seed)
            .or_default();
        slot[m] = Some(r.abs_error);
        labels.entry(r.sigma_index).or_insert_with(|| {
            r.axes
                .iter()
                .filter(|(_, v)| *v != 0.0)
                .map(|(n, v)| format!("{}={v}", n.trim_start_matches("axis_")))
                .collect::<Vec<_>>()
                .join(" ")
        });
    }
    println!(
        "pass {last}; abs errors (unit of the quantity); ratio = rms paper / rms traditional, 95 % paired bootstrap CI; d = mean(e_paper^2 - e_trad^2) / mean(e_trad^2), 95 % normal CI\n"
    );
    println!(
        "| point | noise beyond white | solver | quantity | rms paper | rms trad | ratio [95 % CI] | d [95 % CI] |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    for ((point, solver, quantity), seeds) in &errors {
        let pairs: Vec<(f64, f64)> = seeds
            .values()
            .filter_map(|[p, t]| Some(((*p)?, (*t)?)))
            .collect();
        let n = pairs.len();
        if n < 3 {
            continue;
        }
        let rms = |xs: &[(f64, f64)], i: usize| {
            (xs.iter()
                .map(|p| if i == 0 { p.0 * p.0 } else { p.1 * p.1 })
                .sum::<f64>()
                / xs.len() as f64)
                .sqrt()
        };
        let (rp, rt) = (rms(&pairs, 0), rms(&pairs, 1));
        let mut ratios: Vec<f64> = (0..4000)
            .map(|_| {
                let sample: Vec<(f64, f64)> =
                    (0..n).map(|_| pairs[rng.random_range(0..n)]).collect();
                rms(&sample, 0) / rms(&sample, 1)
            })
            .collect();
        ratios.sort_by(f64::total_cmp);
        let (lo, hi) = (ratios[100], ratios[3899]);
        // Paired difference of squared errors, relative to the traditional mean square.
        let d: Vec<f64> = pairs.iter().map(|p| p.0 * p.0 - p.1 * p.1).collect();
        let mean = d.iter().sum::<f64>() / n as f64;
        let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0);
        let sem = (var / n as f64).sqrt();
        let ms_t = rt * rt;
        println!(
            "| {point} | {} | {solver} | {quantity} | {rp:.3e} | {rt:.3e} | {:.3} [{lo:.3}, {hi:.3}] | {:+.3} [{:+.3}, {:+.3}] |",
            if labels[point].is_empty() {
                "none (white only)"
            } else {
                &labels[point]
            },
            rp / rt,
            mean / ms_t,
            (mean - 1.96 * sem) / ms_t,
            (mean + 1.96 * sem) / ms_t,
        );
    }
}
