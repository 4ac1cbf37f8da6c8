//! The overlapping Allan variance of a record that streams past once, in bounded memory.
//!
//! Method (NIST SP 1065 eq. 11, the estimator of allantools' `oadev`): with the phase
//! `S_j = sum_{k<j} y_k` of the rates `y` (`S_0 = 0`, `j = 0..=n` for `n` samples), the Allan
//! variance at cluster size `m` is `sum_j (S_{j+2m} - 2 S_{j+m} + S_j)^2 / (2 m^2 M)` over the `M`
//! starts `j`. The averaging time `tau = m dt` never enters: `dt` cancels, so the sums are
//! exact in the rates' own unit.
//!
//! Memory: the estimator at `m` needs the phase `2m` samples back. Up to [`EXACT_MAX_M`] every
//! start is used (stride 1, the fully overlapping estimator), from a history of at most
//! `4 EXACT_MAX_M` phase values per axis (32 MiB). Beyond, the phase is decimated by a power of
//! two `stride` so that `m / stride <= STRIDED_MAX_K`, and the starts are `j = 0, stride,
//! 2 stride, ...`: the fully overlapping estimator of the decimated record, whose equivalent
//! degrees of freedom [`super::confidence`] computes as such. With `m / stride >= 2048` starts per
//! cluster length, the loss of efficiency against stride 1 is negligible, and the history of a
//! strided level is a few thousand values. So the memory is bounded whatever the record's length,
//! and records up to `2 EXACT_MAX_M + 1` samples (2.1 million) are computed exactly as allantools
//! does at every tau.
//!
//! Determinism: the phase values are processed in blocks of fixed length from the start of each
//! segment, so the sums do not depend on how the caller slices the record (CSV lines, Parquet
//! row groups or a simulation give bit-identical results). Segments (a record split at gaps)
//! restart the phase; their sums and starts add.

use super::estimator::{TauSpacing, cluster_sizes};

/// Largest cluster size, samples, computed with every start (stride 1).
pub const EXACT_MAX_M: usize = 1 << 20;
/// Beyond [`EXACT_MAX_M`], the largest cluster size in units of the stride.
pub const STRIDED_MAX_K: usize = 1 << 12;
/// Phase values processed at a time.
const BLOCK: usize = 1 << 16;

/// One averaging time of the plan: cluster size `m` and the stride of its starts, samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ClusterPlan {
    /// Cluster size, samples (a multiple of `stride`).
    pub m: usize,
    /// Samples between successive starts: 1 = fully overlapping.
    pub stride: usize,
}

impl ClusterPlan {
    /// The cluster size in strides.
    pub fn k(&self) -> usize {
        self.m / self.stride
    }

    /// Starts of this estimator in a segment of `n` samples (0 when the segment is too short).
    pub fn starts(&self, n: usize) -> u64 {
        let values = n / self.stride + 1;
        values.saturating_sub(2 * self.k()) as u64
    }
}

/// The cluster sizes for a record whose longest segment has `longest` samples, with their
/// strides: `cluster_sizes(longest, spacing)`, each `m` beyond [`EXACT_MAX_M`] rounded to a
/// multiple of its stride (ascending, distinct, every one with at least one start).
pub fn plan(longest: usize, spacing: TauSpacing) -> Vec<ClusterPlan> {
    let mut out: Vec<ClusterPlan> = Vec::new();
    for m in cluster_sizes(longest, spacing) {
        let stride = if m <= EXACT_MAX_M {
            1
        } else {
            m.div_ceil(STRIDED_MAX_K).next_power_of_two()
        };
        let m = ((m + stride / 2) / stride).max(1) * stride;
        let p = ClusterPlan { m, stride };
        if p.starts(longest) == 0 || out.last().is_some_and(|q| q.m >= m) {
            continue;
        }
        out.push(p);
    }
    out
}

/// The sums of one averaging time: `sum_sq = sum (S_{j+2m} - 2 S_{j+m} + S_j)^2` over `starts`
/// starts, in the rates' unit squared times samples squared.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AvarSum {
    /// The averaging time's plan.
    pub plan: ClusterPlan,
    /// Sum of the squared second differences of the phase.
    pub sum_sq: f64,
    /// Number of starts summed (over every segment).
    pub starts: u64,
}

impl AvarSum {
    /// The overlapping Allan variance, in the rates' unit squared (NaN without starts).
    pub fn avar(&self) -> f64 {
        let m = self.plan.m as f64;
        self.sum_sq / (2.0 * m * m * self.starts as f64)
    }
}

/// The phase history of one stride.
#[derive(Debug, Clone)]
struct Level {
    stride: usize,
    /// (index into the plan, cluster size in strides).
    points: Vec<(usize, usize)>,
    kmax: usize,
    /// Decimated phase values; `buf[0]` has decimated index `base`.
    buf: Vec<f64>,
    base: usize,
    /// Decimated index up to which the ends `j + 2k` have been summed.
    done: usize,
}

impl Level {
    fn clear(&mut self) {
        self.buf.clear();
        self.base = 0;
        self.done = 0;
    }

    /// Sums the second differences of every end that arrived since the last call.
    fn sum_new_ends(&mut self, sums: &mut [f64], starts: &mut [u64]) {
        let total = self.base + self.buf.len();
        for &(i, k) in &self.points {
            let from = self.done.max(2 * k);
            if from >= total {
                continue;
            }
            sums[i] += second_difference_sum(&self.buf, k, from - self.base, total - self.base);
            starts[i] += (total - from) as u64;
        }
        self.done = total;
        // Keep the last 2 kmax values; drop the rest once they are as many (amortised copy).
        let keep = 2 * self.kmax;
        if self.buf.len() > 2 * keep + BLOCK {
            let drop = self.buf.len() - keep;
            self.buf.drain(..drop);
            self.base += drop;
        }
    }
}

/// `sum_{e in from..to} (v[e] - 2 v[e-k] + v[e-2k])^2`, in four interleaved partial sums (for
/// instruction-level parallelism; the order is fixed, so the result is too).
fn second_difference_sum(v: &[f64], k: usize, from: usize, to: usize) -> f64 {
    let a = &v[from..to];
    let b = &v[from - k..to - k];
    let c = &v[from - 2 * k..to - 2 * k];
    let mut acc = [0.0f64; 4];
    let whole = a.len() / 4 * 4;
    for j in (0..whole).step_by(4) {
        for l in 0..4 {
            let d = a[j + l] - 2.0 * b[j + l] + c[j + l];
            acc[l] += d * d;
        }
    }
    let mut rest = 0.0;
    for j in whole..a.len() {
        let d = a[j] - 2.0 * b[j] + c[j];
        rest += d * d;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + rest
}

/// The streaming estimator of one axis.
#[derive(Debug, Clone)]
pub struct Accumulator {
    plan: Vec<ClusterPlan>,
    levels: Vec<Level>,
    /// Running phase of the segment.
    phase: f64,
    /// Phase values of the current block; the first has index `pending_start`.
    pending: Vec<f64>,
    pending_start: usize,
    sums: Vec<f64>,
    starts: Vec<u64>,
    in_segment: bool,
}

impl Accumulator {
    /// An estimator for the averaging times of `plan` (from [`plan`]).
    pub fn new(plan: &[ClusterPlan]) -> Self {
        let mut levels: Vec<Level> = Vec::new();
        for (i, p) in plan.iter().enumerate() {
            let level = match levels.iter_mut().find(|l| l.stride == p.stride) {
                Some(l) => l,
                None => {
                    levels.push(Level {
                        stride: p.stride,
                        points: Vec::new(),
                        kmax: 0,
                        buf: Vec::new(),
                        base: 0,
                        done: 0,
                    });
                    levels.last_mut().expect("just pushed")
                }
            };
            level.points.push((i, p.k()));
            level.kmax = level.kmax.max(p.k());
        }
        Self {
            plan: plan.to_vec(),
            levels,
            phase: 0.0,
            pending: Vec::with_capacity(BLOCK),
            pending_start: 0,
            sums: vec![0.0; plan.len()],
            starts: vec![0; plan.len()],
            in_segment: false,
        }
    }

    /// Starts a new segment: the phase restarts at 0 and no difference spans the boundary.
    pub fn begin_segment(&mut self) {
        self.flush();
        for l in &mut self.levels {
            l.clear();
        }
        self.phase = 0.0;
        self.pending_start = 0;
        self.pending.push(0.0);
        self.in_segment = true;
    }

    /// Adds rate samples to the current segment (a first segment begins by itself).
    pub fn push(&mut self, rates: &[f64]) {
        if !self.in_segment {
            self.begin_segment();
        }
        for &y in rates {
            self.phase += y;
            self.pending.push(self.phase);
            if self.pending.len() == BLOCK {
                self.flush();
            }
        }
    }

    /// Processes the pending block.
    fn flush(&mut self) {
        if self.pending.is_empty() {
            return;
        }
        let start = self.pending_start;
        for level in &mut self.levels {
            let s = level.stride;
            let first = start.div_ceil(s) * s;
            level
                .buf
                .extend(self.pending[first - start..].iter().step_by(s).copied());
            level.sum_new_ends(&mut self.sums, &mut self.starts);
        }
        self.pending_start += self.pending.len();
        self.pending.clear();
    }

    /// The sums of every averaging time of the plan.
    pub fn finish(mut self) -> Vec<AvarSum> {
        self.flush();
        self.plan
            .iter()
            .zip(self.sums.iter().zip(&self.starts))
            .map(|(&plan, (&sum_sq, &starts))| AvarSum {
                plan,
                sum_sq,
                starts,
            })
            .collect()
    }

    /// Phase values held at most (the memory of this estimator is about 8 bytes each).
    pub fn capacity_values(plan: &[ClusterPlan]) -> usize {
        let mut by_stride: Vec<(usize, usize)> = Vec::new();
        for p in plan {
            match by_stride.iter_mut().find(|(s, _)| *s == p.stride) {
                Some((_, k)) => *k = (*k).max(p.k()),
                None => by_stride.push((p.stride, p.k())),
            }
        }
        BLOCK + by_stride.iter().map(|(_, k)| 4 * k + BLOCK).sum::<usize>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::allan::estimator::overlapping_adev;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn record(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        // White noise on a random walk and an offset: every noise type's phase grows.
        let mut walk = 0.0;
        (0..n)
            .map(|_| {
                let step: f64 = StandardNormal.sample(&mut rng);
                walk += 0.01 * step;
                let w: f64 = StandardNormal.sample(&mut rng);
                3.0 + w + walk
            })
            .collect()
    }

    /// The strided estimator written out directly: phase, then every `stride`-th start.
    fn reference(y: &[f64], p: ClusterPlan) -> (f64, u64) {
        let mut phase = vec![0.0];
        for &v in y {
            let last = *phase.last().unwrap();
            phase.push(last + v);
        }
        let (mut sum, mut starts) = (0.0, 0);
        let mut j = 0;
        while j + 2 * p.m < phase.len() {
            let d = phase[j + 2 * p.m] - 2.0 * phase[j + p.m] + phase[j];
            sum += d * d;
            starts += 1;
            j += p.stride;
        }
        (sum, starts)
    }

    #[test]
    fn equals_the_in_memory_estimator_whatever_the_slicing() {
        let y = record(300_001, 1);
        let mean = y.iter().sum::<f64>() / y.len() as f64;
        let centred: Vec<f64> = y.iter().map(|v| v - mean).collect();
        let plan = plan(y.len(), TauSpacing::PerDecade(10));
        assert!(plan.iter().all(|p| p.stride == 1));
        let memory = overlapping_adev(&y, 1.0, &plan.iter().map(|p| p.m).collect::<Vec<_>>());
        let by = |slice: usize| {
            let mut acc = Accumulator::new(&plan);
            for chunk in centred.chunks(slice) {
                acc.push(chunk);
            }
            acc.finish()
        };
        let one = by(centred.len());
        for (s, r) in one.iter().zip(&memory) {
            assert_eq!(s.plan.m, r.m);
            assert_eq!(s.starts as usize, y.len() + 1 - 2 * r.m);
            let rel = s.avar().sqrt() / r.adev - 1.0;
            assert!(rel.abs() < 1e-12, "m {}: {rel:e}", r.m);
        }
        // Bit-identical whatever the slices the samples come in.
        for slice in [1, 7, 4096, 65_536, 100_000] {
            assert_eq!(by(slice), one, "slices of {slice}");
        }
    }

    #[test]
    fn long_clusters_are_strided_and_sum_the_strided_starts() {
        // A plan beyond EXACT_MAX_M, checked against the direct strided sum on a record small
        // enough to hold: the plan of a long record applied to a shorter one.
        let n = 2 * EXACT_MAX_M + 40_000;
        let y = record(n, 2);
        let plan = plan(n, TauSpacing::Octave);
        let last = *plan.last().unwrap();
        assert_eq!(last.m, EXACT_MAX_M);
        let strided = ClusterPlan {
            m: EXACT_MAX_M + 4096,
            stride: 512,
        };
        assert_eq!(
            super::plan(2 * (EXACT_MAX_M + 4096) + 1, TauSpacing::PerDecade(1000))
                .last()
                .map(|p| p.stride),
            Some(512)
        );
        let picks = [plan[3], last, strided];
        let mut acc = Accumulator::new(&picks);
        for chunk in y.chunks(123_457) {
            acc.push(chunk);
        }
        for s in acc.finish() {
            let (sum, starts) = reference(&y, s.plan);
            assert_eq!(s.starts, starts, "{:?}", s.plan);
            assert_eq!(s.starts, s.plan.starts(n));
            assert!((s.sum_sq / sum - 1.0).abs() < 1e-9, "{:?}", s.plan);
        }
        // The strided level holds a few thousand values, not the record.
        let cap = Accumulator::capacity_values(&[strided]);
        assert!(cap < 4 * STRIDED_MAX_K + 3 * BLOCK, "{cap}");
    }

    #[test]
    fn segments_add_their_sums_and_never_span_a_gap() {
        let a = record(50_000, 3);
        let b = record(20_001, 4);
        let plan = plan(a.len(), TauSpacing::Octave);
        let mut acc = Accumulator::new(&plan);
        acc.push(&a);
        acc.begin_segment();
        acc.push(&b);
        for s in acc.finish() {
            let (sa, na) = reference(&a, s.plan);
            let (sb, nb) = reference(&b, s.plan);
            assert_eq!(s.starts, na + nb);
            assert!((s.sum_sq / (sa + sb) - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn plan_is_ascending_with_a_start_each() {
        for n in [5, 6, 100, 12_345] {
            let p = plan(n, TauSpacing::PerDecade(10));
            assert!(!p.is_empty());
            assert!(p.windows(2).all(|w| w[0].m < w[1].m));
            assert!(p.iter().all(|q| q.starts(n) >= 1 && q.stride == 1));
        }
        assert!(plan(2, TauSpacing::Octave).is_empty());
        // 1e8 samples: strides from 2^20 on, all powers of two dividing m.
        let p = plan(100_000_000, TauSpacing::PerDecade(10));
        assert!(
            p.iter()
                .all(|q| q.m % q.stride == 0 && q.stride.is_power_of_two())
        );
        assert!(p.iter().all(|q| (q.stride == 1) == (q.m <= EXACT_MAX_M)));
        assert!(p.iter().all(|q| q.k() <= STRIDED_MAX_K || q.stride == 1));
    }
}
