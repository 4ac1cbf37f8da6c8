//! The statistical comparison of two runs of different configurations: per cell, Welch's
//! t-test on the mean error and the F-test on the spread, all p-values corrected together by
//! Benjamini-Hochberg, and a significant cell classified by the change of its rms error.

use std::collections::{BTreeMap, BTreeSet};

use super::cells::{CellKey, Incomparable, Side};
use super::exact::agrees;
use super::{CellResult, CompareOptions, CompareReport, NotComparable, Run, stats};

/// Tests every cell that both runs hold and that can be compared; the others go to
/// `report.not_comparable`, a noise level whose value differs between the runs to its notes.
/// The q-values of the results are not set yet (see [`classify`]).
pub(super) fn test_cells(b: &Run, c: &Run, report: &mut CompareReport) -> Vec<CellResult> {
    let keys: BTreeSet<&CellKey> = b.cells.keys().chain(c.cells.keys()).collect();
    let mut results = Vec::new();
    let mut sigma_differs = BTreeMap::new();
    for key in keys {
        match comparable(b.cells.get(key), c.cells.get(key)) {
            Ok((bs, cs)) => {
                if bs.sigma_rad_s != cs.sigma_rad_s {
                    sigma_differs.insert(key.sigma_index, (bs.sigma_rad_s, cs.sigma_rad_s));
                }
                results.push(test_cell(key, bs, cs));
            }
            Err(reason) => report.not_comparable.push(NotComparable {
                cell: key.clone(),
                reason: reason.to_string(),
            }),
        }
    }
    for (i, (sb, sc)) in sigma_differs {
        report.notes.push(format!(
            "noise level {i} differs: baseline sigma {sb:e} rad/s, candidate {sc:e} rad/s (cells are matched by grid index)"
        ));
    }
    results
}

/// Both sides of a cell, or why they cannot be compared.
fn comparable<'a>(
    bs: Option<&'a Side>,
    cs: Option<&'a Side>,
) -> Result<(&'a Side, &'a Side), Incomparable> {
    let (bs, cs) = match (bs, cs) {
        (Some(x), Some(y)) => (x, y),
        (Some(_), None) => return Err(Incomparable::OnlyIn("baseline")),
        (None, _) => return Err(Incomparable::OnlyIn("candidate")),
    };
    if bs.truth_varies || cs.truth_varies {
        return Err(Incomparable::TruthVaries);
    }
    if !agrees(bs.truth, cs.truth, 1e-12) {
        return Err(Incomparable::DifferentTruth {
            baseline: bs.truth,
            candidate: cs.truth,
        });
    }
    if bs.seeds.len() < 2 || cs.seeds.len() < 2 {
        return Err(Incomparable::TooFewSeeds {
            baseline: bs.seeds.len(),
            candidate: cs.seeds.len(),
        });
    }
    Ok((bs, cs))
}

/// The relative change of the rms error, `rc / rb - 1`; infinite from an rms of 0.
fn rms_change(rb: f64, rc: f64) -> f64 {
    if rb > 0.0 {
        rc / rb - 1.0
    } else if rc > 0.0 {
        f64::INFINITY
    } else {
        0.0
    }
}

/// The statistics and both tests of one cell (q-values 1 until [`classify`]).
fn test_cell(key: &CellKey, bs: &Side, cs: &Side) -> CellResult {
    let (xb, xc) = (bs.errors(), cs.errors());
    let (mb, vb) = stats::mean_var(&xb);
    let (mc, vc) = stats::mean_var(&xc);
    let (rb, rc) = (stats::rms(&xb), stats::rms(&xc));
    CellResult {
        cell: key.clone(),
        sigma_rad_s_baseline: bs.sigma_rad_s,
        sigma_rad_s_candidate: cs.sigma_rad_s,
        unit: key.quantity.unit().symbol(),
        truth: bs.truth,
        n_baseline: xb.len(),
        n_candidate: xc.len(),
        mean_baseline: mb,
        mean_candidate: mc,
        std_baseline: vb.sqrt(),
        std_candidate: vc.sqrt(),
        rms_baseline: rb,
        rms_candidate: rc,
        rms_change: rms_change(rb, rc),
        p_mean: stats::welch(&xb, &xc).p,
        p_spread: stats::f_test(&xb, &xc).p,
        q_mean: 1.0,
        q_spread: 1.0,
    }
}

/// Corrects the p-values of both tests of every cell as one family (Benjamini-Hochberg), then
/// sorts the significant cells into regressed, improved and changed below the minimum effect.
pub(super) fn classify(
    mut results: Vec<CellResult>,
    opts: &CompareOptions,
    report: &mut CompareReport,
) {
    let p: Vec<f64> = results
        .iter()
        .flat_map(|r| [r.p_mean, r.p_spread])
        .collect();
    let q = stats::benjamini_hochberg(&p);
    for (r, q) in results.iter_mut().zip(q.chunks(2)) {
        r.q_mean = q[0];
        r.q_spread = q[1];
    }
    report.cells_compared = results.len();
    for r in results.iter().filter(|r| r.significant(opts.fdr)) {
        if r.rms_change >= opts.min_effect {
            report.regressed.push(r.clone());
        } else if r.rms_change <= -opts.min_effect {
            report.improved.push(r.clone());
        } else {
            report.changed_below_min_effect += 1;
        }
    }
    report.cells = results;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn side(truth: f64, seeds: usize) -> Side {
        Side {
            sigma_rad_s: 1e-7,
            truth,
            truth_varies: false,
            seeds: (0..seeds as u32)
                .map(|s| (s, (truth, f64::from(s))))
                .collect(),
        }
    }

    #[test]
    fn a_cell_is_comparable_only_with_both_sides_one_truth_and_two_seeds() {
        fn reason(b: Option<&Side>, c: Option<&Side>) -> String {
            comparable(b, c).unwrap_err().to_string()
        }
        let (two, one) = (side(1.0, 2), side(1.0, 1));
        assert!(comparable(Some(&two), Some(&two)).is_ok());
        assert_eq!(reason(Some(&two), None), "only in the baseline");
        assert_eq!(reason(None, Some(&two)), "only in the candidate");
        assert!(reason(Some(&two), Some(&side(2.0, 2))).starts_with("different truth"));
        assert!(reason(Some(&two), Some(&one)).starts_with("too few seeds"));
        let mut varies = side(1.0, 2);
        varies.truth_varies = true;
        assert!(reason(Some(&varies), Some(&two)).contains("damaged"));
    }

    #[test]
    fn the_rms_change_is_relative_and_infinite_from_zero() {
        assert_eq!(rms_change(2.0, 3.0), 0.5);
        assert_eq!(rms_change(0.0, 1.0), f64::INFINITY);
        assert_eq!(rms_change(0.0, 0.0), 0.0);
    }
}
