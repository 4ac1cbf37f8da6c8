//! The statistics of the `summary` table, computed from estimate rows: one group per (grid
//! point, pass, method, solver, quantity), over seeds. Pure: rows in, [`SummaryRow`]s out (the
//! prediction columns are added by the writer).
//!
//! Per error column (`rel_error`, `abs_error`; nulls skipped, so `rel_error` has `n` values and
//! `abs_error` `n_total`): mean, sample std (ddof 1, two-pass about the mean), sem = std /
//! sqrt(count), rms = sqrt(mean(x²)), min, p05, median, p95, max, quantiles by linear
//! interpolation between order statistics (numpy's default: `x[lo] + (h - lo) (x[hi] - x[lo])`,
//! `h = q (count - 1)`). A statistic of no values, and std and sem of one value, are `None`.
//!
//! Every statistic is a function of the group's values as a multiset: the values are sorted
//! (`f64::total_cmp`) and every sum runs over them in that order, compensated (Neumaier). So
//! the summary of a run (from its rows in memory, [`crate::store::assemble`]) and that of its
//! merged shards (from the `estimates` file) are the same bits, whatever order or cutting the
//! rows came in. `truth` and the sweep-axis values are those of the group's first row (the
//! same for every row of a group in fogcal's tables). A NaN or infinity among the values is
//! carried into the statistics, for the writer's finiteness check to name it.

use std::collections::HashMap;

use super::{Head, Stats, SummaryRow};
use crate::config::AxisValue;
use crate::model::calibration::Solver;
use crate::model::coefficients::Quantity;
use crate::model::spec::Method;
use crate::store::tables::EstimateRow;

/// The key of a group: the grid point (its index and noise, whose bits identify it), the pass,
/// method, solver and quantity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) struct GroupKey {
    pub sigma_index: u32,
    pub sigma_rad_s: u64,
    pub arw_rad_sqrt_s: u64,
    pub pass: u32,
    pub method: Method,
    pub solver: Solver,
    pub quantity: Quantity,
}

impl GroupKey {
    /// The key of an estimate row.
    pub fn of(r: &EstimateRow) -> Self {
        Self {
            sigma_index: r.sigma_index,
            sigma_rad_s: r.sigma_rad_s.to_bits(),
            arw_rad_sqrt_s: r.arw_rad_sqrt_s.to_bits(),
            pass: r.pass,
            method: r.method,
            solver: r.solver,
            quantity: r.quantity,
        }
    }
}

/// The values of one estimate row that the summary uses (a file's nulls as `None`, a missing
/// truth as NaN).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Observation {
    pub truth: f64,
    pub rel_error: Option<f64>,
    pub abs_error: Option<f64>,
    pub filter_std: Option<f64>,
}

/// One group's values so far.
struct Group {
    key: GroupKey,
    truth: f64,
    rows: u32,
    rel: Vec<f64>,
    abs: Vec<f64>,
    filter_std: Vec<f64>,
    axes: Vec<(String, AxisValue)>,
}

/// The summary's statistics, accumulated row by row ([`Self::add`]) and computed at the end
/// ([`Self::finish`]). Memory: three floats per row at most.
#[derive(Default)]
pub(crate) struct Summariser {
    index: HashMap<GroupKey, usize, foldhash::fast::FixedState>,
    groups: Vec<Group>,
}

impl Summariser {
    /// Adds a row of group `key`; `axes` gives its sweep-axis values, asked for on the group's
    /// first row only.
    pub fn add(
        &mut self,
        key: GroupKey,
        o: Observation,
        axes: impl FnOnce() -> Vec<(String, AxisValue)>,
    ) {
        let groups = &mut self.groups;
        let i = *self.index.entry(key).or_insert_with(|| {
            groups.push(Group {
                key,
                truth: o.truth,
                rows: 0,
                rel: Vec::new(),
                abs: Vec::new(),
                filter_std: Vec::new(),
                axes: axes(),
            });
            groups.len() - 1
        });
        let g = &mut self.groups[i];
        g.rows += 1;
        g.rel.extend(o.rel_error);
        g.abs.extend(o.abs_error);
        g.filter_std.extend(o.filter_std);
    }

    /// Adds an estimate row.
    pub fn add_row(&mut self, r: &EstimateRow) {
        let o = Observation {
            truth: r.truth,
            rel_error: r.rel_error,
            abs_error: Some(r.abs_error),
            filter_std: r.filter_std,
        };
        self.add(GroupKey::of(r), o, || r.axes.clone());
    }

    /// The summary rows of the groups, sorted by [`SummaryRow::key_cmp`]; their prediction
    /// columns are not part of a [`SummaryRow`].
    pub fn finish(self) -> Vec<SummaryRow> {
        use rayon::prelude::*;
        // Each group's values are sorted on their own: on every core (the end of a run waits
        // for it); the rows come out in the groups' order whatever the threads.
        let mut rows: Vec<SummaryRow> = self.groups.into_par_iter().map(summary_row).collect();
        rows.sort_by(SummaryRow::key_cmp);
        rows
    }
}

fn summary_row(mut g: Group) -> SummaryRow {
    let k = g.key;
    let head = Head {
        sigma_index: k.sigma_index,
        sigma_rad_s: f64::from_bits(k.sigma_rad_s),
        arw_rad_sqrt_s: f64::from_bits(k.arw_rad_sqrt_s),
        pass: k.pass,
        method: k.method,
        solver: k.solver,
        quantity: k.quantity,
        truth: g.truth,
        n: count(&g.rel),
        n_total: g.rows,
    };
    let stats = (column_stats(&mut g.rel), column_stats(&mut g.abs));
    g.filter_std.sort_by(f64::total_cmp);
    SummaryRow::new(head, stats, mean(&g.filter_std), g.axes)
}

fn count(values: &[f64]) -> u32 {
    u32::try_from(values.len()).unwrap_or(u32::MAX)
}

/// The nine statistics of one column's values (sorted here), in the order of the summary's
/// columns: mean, std, sem, rms, min, p05, median, p95, max.
fn column_stats(values: &mut [f64]) -> Stats {
    values.sort_by(f64::total_cmp);
    let x: &[f64] = values;
    let Some(mean) = mean(x) else {
        return [None; 9];
    };
    let n = x.len() as f64;
    let std =
        (x.len() >= 2).then(|| (sum(x.iter().map(|v| (v - mean) * (v - mean))) / (n - 1.0)).sqrt());
    let sem = std.map(|s| s / n.sqrt());
    let rms = (sum(x.iter().map(|v| v * v)) / n).sqrt();
    let q = |p| quantile(x, p);
    [
        Some(mean),
        std,
        sem,
        Some(rms),
        x.first().copied(),
        q(0.05),
        q(0.5),
        q(0.95),
        x.last().copied(),
    ]
}

/// The mean of sorted `x`, `None` if empty.
fn mean(x: &[f64]) -> Option<f64> {
    (!x.is_empty()).then(|| sum(x.iter().copied()) / x.len() as f64)
}

/// Neumaier's compensated sum, in the order given.
fn sum(values: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut c) = (0.0f64, 0.0f64);
    for v in values {
        let t = s + v;
        c += if s.abs() >= v.abs() {
            (s - t) + v
        } else {
            (v - t) + s
        };
        s = t;
    }
    s + c
}

/// Linear-interpolation quantile `p` of sorted `x` (numpy's default), `None` if empty.
fn quantile(x: &[f64], p: f64) -> Option<f64> {
    let last = x.len().checked_sub(1)?;
    let h = p * last as f64;
    let lo = (h.floor() as usize).min(last);
    let hi = (lo + 1).min(last);
    Some(x[lo] + (h - lo as f64) * (x[hi] - x[lo]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(pass: u32, quantity: Quantity) -> GroupKey {
        GroupKey {
            sigma_index: 0,
            sigma_rad_s: 1e-7f64.to_bits(),
            arw_rad_sqrt_s: 1e-8f64.to_bits(),
            pass,
            method: Method::Paper,
            solver: Solver::ClosedForm,
            quantity,
        }
    }

    fn observation(abs: f64, rel: Option<f64>) -> Observation {
        Observation {
            truth: 2.0,
            rel_error: rel,
            abs_error: Some(abs),
            filter_std: None,
        }
    }

    fn summary_of(values: &[(f64, Option<f64>)]) -> SummaryRow {
        let mut s = Summariser::default();
        for &(a, r) in values {
            s.add(key(0, Quantity::DkX), observation(a, r), Vec::new);
        }
        let mut rows = s.finish();
        assert_eq!(rows.len(), 1);
        rows.remove(0)
    }

    #[test]
    fn statistics_of_known_values() {
        // numpy: [2, 4, 4, 4, 5, 5, 7, 9] has mean 5, std (ddof 1) sqrt(32/7),
        // quantile(.05) 2.7, median 4.5, quantile(.95) 8.3, rms sqrt(232/8).
        let x = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
        let s = summary_of(&x.map(|v| (v, Some(v))));
        let close = |a: Option<f64>, b: f64| (a.unwrap() - b).abs() <= 1e-14 * b.abs();
        for stats in [s.stats(0), s.stats(1)] {
            assert_eq!(stats[0], Some(5.0));
            assert!(close(stats[1], (32.0f64 / 7.0).sqrt()));
            assert!(close(stats[2], (32.0f64 / 7.0).sqrt() / 8f64.sqrt()));
            assert!(close(stats[3], (232.0f64 / 8.0).sqrt()));
            assert_eq!((stats[4], stats[8]), (Some(2.0), Some(9.0)));
            assert!(close(stats[5], 2.7));
            assert_eq!(stats[6], Some(4.5));
            assert!(close(stats[7], 8.3));
        }
        assert_eq!((s.n, s.n_total, s.truth), (8, 8, 2.0));
    }

    #[test]
    fn undefined_statistics_are_none() {
        // One value: no std, no sem; no relative error at all: every statistic of it None.
        let s = summary_of(&[(0.5, None)]);
        assert_eq!((s.n, s.n_total), (0, 1));
        assert!(s.stats(0).iter().all(Option::is_none));
        let a = s.stats(1);
        assert_eq!((a[1], a[2]), (None, None));
        assert_eq!([a[0], a[3], a[4], a[5], a[6], a[7], a[8]], [Some(0.5); 7]);
        assert_eq!(s.filter_std_mean, None);
    }

    #[test]
    fn the_sums_are_compensated() {
        // Naively summed in sorted order, 1e16 + 1 loses the 1: the mean would be 0.
        let s = summary_of(&[(1e16, None), (1.0, None), (-1e16, None)]);
        assert_eq!(s.abs_error_mean, Some(1.0 / 3.0));
    }

    #[test]
    fn statistics_are_the_same_bits_whatever_the_order_of_the_rows() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut rows = Vec::new();
        for i in 0..500u32 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = (x >> 11) as f64 / (1u64 << 53) as f64 - 0.3;
            let quantity = if i % 3 == 0 {
                Quantity::DkX
            } else {
                Quantity::DkY
            };
            rows.push((key(i % 2, quantity), v * 1e-3, (i % 7 != 0).then_some(v)));
        }
        let summary = |rows: &[(GroupKey, f64, Option<f64>)]| {
            let mut s = Summariser::default();
            for &(k, a, r) in rows {
                s.add(k, observation(a, r), Vec::new);
            }
            s.finish()
        };
        let forward = summary(&rows);
        rows.reverse();
        let backward = summary(&rows);
        rows.sort_by(|a, b| a.1.total_cmp(&b.1));
        let sorted = summary(&rows);
        assert_eq!(forward.len(), 4);
        for (f, (b, s)) in forward.iter().zip(backward.iter().zip(&sorted)) {
            for c in 0..2 {
                let bits = |r: &SummaryRow| r.stats(c).map(|v| v.map(f64::to_bits));
                assert_eq!(bits(f), bits(b));
                assert_eq!(bits(f), bits(s));
            }
        }
        // Sorted by key: pass, then the quantities in the model's order.
        let keys: Vec<_> = forward.iter().map(|r| (r.pass, r.quantity)).collect();
        assert_eq!(
            keys,
            [
                (0, Quantity::DkX),
                (0, Quantity::DkY),
                (1, Quantity::DkX),
                (1, Quantity::DkY)
            ]
        );
    }

    #[test]
    fn a_non_finite_value_is_carried_into_the_statistics() {
        let s = summary_of(&[(1.0, None), (f64::INFINITY, None)]);
        assert!(!s.abs_error_mean.unwrap().is_finite());
        let s = summary_of(&[(1.0, None), (f64::NAN, None)]);
        assert!(s.abs_error_mean.unwrap().is_nan());
    }

    #[test]
    fn the_mean_filter_std_is_over_the_rows_that_have_one() {
        let mut s = Summariser::default();
        for f in [Some(1.0), None, Some(2.0)] {
            let o = Observation {
                filter_std: f,
                ..observation(0.1, Some(0.05))
            };
            s.add(key(0, Quantity::DkX), o, Vec::new);
        }
        assert_eq!(s.finish()[0].filter_std_mean, Some(1.5));
    }
}
