//! The exact comparison of two runs of the same configuration: every estimate must agree, seed
//! by seed, within the relative tolerance; every one that does not, or exists on one side
//! only, is a [`Difference`].

use std::collections::BTreeSet;

use super::cells::{CellKey, Incomparable, Side};
use super::{CompareOptions, CompareReport, Difference, NotComparable, Run};

/// Do `b` and `c` agree within the relative `tolerance` (`|c - b| <= tolerance * max(|b|, |c|)`)?
pub(super) fn agrees(b: f64, c: f64, tolerance: f64) -> bool {
    b == c || (c - b).abs() <= tolerance * b.abs().max(c.abs())
}

/// Compares every cell of `b` and `c` row by row into `report`.
pub(super) fn compare(b: &Run, c: &Run, opts: &CompareOptions, report: &mut CompareReport) {
    let keys: BTreeSet<&CellKey> = b.cells.keys().chain(c.cells.keys()).collect();
    for key in keys {
        match (b.cells.get(key), c.cells.get(key)) {
            (Some(bs), Some(cs)) => compare_seeds(key, bs, cs, opts.tolerance, report),
            (bs, cs) => only_on_one_side(key, bs, cs, report),
        }
    }
    if b.rows != c.rows {
        report.notes.push(format!(
            "the baseline has {} estimates, the candidate {}",
            b.rows, c.rows
        ));
    }
}

/// A cell on both sides: each seed's estimate must agree (and the truths be equal).
fn compare_seeds(key: &CellKey, bs: &Side, cs: &Side, tolerance: f64, report: &mut CompareReport) {
    report.cells_compared += 1;
    let seeds: BTreeSet<u32> = bs.seeds.keys().chain(cs.seeds.keys()).copied().collect();
    for seed in seeds {
        let (be, ce) = (bs.seeds.get(&seed), cs.seeds.get(&seed));
        let same = match (be, ce) {
            (Some(x), Some(y)) => {
                report.rows_compared += 1;
                agrees(x.0, y.0, tolerance) && bs.truth == cs.truth
            }
            _ => false,
        };
        if !same {
            report.differences.push(Difference {
                cell: key.clone(),
                seed,
                baseline: be.map(|x| x.0),
                candidate: ce.map(|x| x.0),
            });
        }
    }
}

/// A cell on one side only: every one of its estimates is a difference.
fn only_on_one_side(
    key: &CellKey,
    bs: Option<&Side>,
    cs: Option<&Side>,
    report: &mut CompareReport,
) {
    let side = if bs.is_some() {
        "baseline"
    } else {
        "candidate"
    };
    let present = bs.or(cs).expect("key from one side");
    for &seed in present.seeds.keys() {
        report.differences.push(Difference {
            cell: key.clone(),
            seed,
            baseline: bs.and_then(|s| s.seeds.get(&seed)).map(|x| x.0),
            candidate: cs.and_then(|s| s.seeds.get(&seed)).map(|x| x.0),
        });
    }
    report.not_comparable.push(NotComparable {
        cell: key.clone(),
        reason: Incomparable::OnlyIn(side).to_string(),
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tolerance_is_relative() {
        assert!(agrees(1.0, 1.0, 0.0));
        assert!(!agrees(1.0, 1.0 + 1e-15, 0.0));
        assert!(agrees(1.0, 1.0 + 1e-15, 1e-14));
        assert!(!agrees(1.0, 1.1, 1e-3));
    }
}
