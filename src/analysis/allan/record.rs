//! A recorded gyro record's sampling and deterministic part, checked and measured in a first
//! pass over the file, and the second pass that feeds its noise to the Allan estimators.
//!
//! **Sampling.** The sample interval is `1 / --rate-hz`, or else the median of the first 1000
//! intervals of the time stamps `t_s`. Every interval `dt_k = t_k - t_{k-1}` is then checked:
//! it must be positive (the time stamps increase); within the jitter tolerance
//! (`|dt_k / dt - 1| <= max_jitter`, default [`DEFAULT_MAX_JITTER`] = 1 %) it is a sample interval;
//! from 1.5 intervals on it is a gap, which is refused ([`GapPolicy::Refuse`]) or starts a new
//! segment ([`GapPolicy::Split`]: each segment is analysed on its own and the Allan sums of the
//! segments add; no cluster spans a gap); anything else is jitter beyond the tolerance, refused.
//! The Allan analysis assumes uniform sampling, so the time stamps are only checked, never used
//! as weights. With time stamps and no `--rate-hz`, the interval used for `tau` is the mean
//! interval within the segments.
//!
//! **Deterministic part.** The mean rate of each axis, and with `detrend` the least-squares
//! line against time, are measured in the first pass (centred sums merged chunk by chunk, Chan
//! et al.) and subtracted from every sample in the second. The Allan variance ignores a constant,
//! so the mean is removed for the numerics of the cumulative sum; a linear trend in rate is a
//! rate ramp (`R^2 tau^2 / 2`), which `detrend` removes and reports.
//!
//! Units: the file's unit ([`Unit`]) is converted to rad/s, increments divided by the sample
//! interval.

use crate::store::gyro_record::{Chunk, RecordError, RecordReader, TIME_COLUMN, Unit};

use super::stream::Accumulator;

/// Default tolerance of the time-stamp jitter, as a fraction of the sample interval.
pub const DEFAULT_MAX_JITTER: f64 = 0.01;
/// Intervals from this many sample intervals on are gaps.
pub const GAP_INTERVALS: f64 = 1.5;
/// Intervals from the start whose median gives the sample interval.
const MEDIAN_OF: usize = 1000;
/// Fewest samples of a segment worth an Allan variance point (`m = 1` needs 3; the fit needs a
/// few points).
pub const MIN_SAMPLES: u64 = 5;

/// What to do with gaps in the time stamps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GapPolicy {
    /// Refuse the record, naming the first gap.
    Refuse,
    /// Analyse the pieces between gaps as independent segments.
    Split,
}

/// How a record is read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampling {
    /// The sample rate, Hz, when given (else from the time stamps).
    pub rate_hz: Option<f64>,
    /// The jitter tolerance, fraction of the interval.
    pub max_jitter: f64,
    /// Gaps refused or split.
    pub gaps: GapPolicy,
    /// Remove a linear trend (else the mean only).
    pub detrend: bool,
}

/// A run of uniformly sampled rows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// First row, counting from 1.
    pub first_row: u64,
    /// Samples.
    pub samples: u64,
    /// Time stamp of the first sample, s (row index times the interval without time stamps).
    pub start_s: f64,
    /// Time stamp of the last sample, s.
    pub end_s: f64,
}

/// The first pass's findings.
#[derive(Debug, Clone, PartialEq)]
pub struct Survey {
    /// Samples in the record.
    pub samples: u64,
    /// The sample interval used, s.
    pub dt_s: f64,
    /// Whether `dt_s` came from the time stamps (else from `--rate-hz`).
    pub dt_from_time_stamps: bool,
    /// The largest relative deviation of an interval from `dt_s` within segments (time stamps).
    pub max_jitter_seen: Option<f64>,
    /// The segments (one when there is no gap).
    pub segments: Vec<Segment>,
    /// Mean rate per axis, rad/s.
    pub mean_rad_s: [f64; 3],
    /// Slope of the linear trend per axis, rad/s^2 (when `detrend`).
    pub slope_rad_s2: Option<[f64; 3]>,
    /// Mean time of the samples, s (the trend's centre).
    pub mean_time_s: f64,
}

/// Why a record cannot be analysed.
#[derive(Debug, thiserror::Error)]
pub enum RecordCheckError {
    /// The file is unreadable or holds a bad value.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// Neither time stamps nor a rate.
    #[error("`{path}` has no column `{TIME_COLUMN}`: give the sample rate with --rate-hz")]
    NoTime {
        /// The file.
        path: String,
    },
    /// A time stamp not after the previous one.
    #[error(
        "`{path}`: row {row}, column `{TIME_COLUMN}`: {t} s is not after the previous time stamp {previous} s; the time stamps must increase"
    )]
    NotIncreasing {
        /// The file.
        path: String,
        /// Row, from 1.
        row: u64,
        /// Its time stamp.
        t: f64,
        /// The previous one.
        previous: f64,
    },
    /// An interval off the sample interval, short of a gap.
    #[error("`{path}`: row {row}, column `{TIME_COLUMN}`: the interval {interval:.6e} s is {dev:+.2} % off the sample interval {dt:.6e} s, beyond the jitter tolerance of {tol} % (--max-jitter)", dev = 100.0 * (.interval / .dt - 1.0), tol = 100.0 * .tolerance)]
    Jitter {
        /// The file.
        path: String,
        /// Row, from 1.
        row: u64,
        /// The interval, s.
        interval: f64,
        /// The sample interval, s.
        dt: f64,
        /// The tolerance, fraction.
        tolerance: f64,
    },
    /// A gap, when gaps are refused.
    #[error(
        "`{path}`: row {row}, column `{TIME_COLUMN}`: a gap of {interval:.6e} s ({intervals:.1} sample intervals of {dt:.6e} s) after {previous} s; use --gaps split to analyse the segments between gaps"
    )]
    Gap {
        /// The file.
        path: String,
        /// Row, from 1.
        row: u64,
        /// Time stamp before the gap.
        previous: f64,
        /// The interval, s.
        interval: f64,
        /// It in sample intervals.
        intervals: f64,
        /// The sample interval, s.
        dt: f64,
    },
    /// Too short for an Allan variance.
    #[error(
        "`{path}`: {what}; an Allan analysis needs at least {MIN_SAMPLES} samples in a segment"
    )]
    TooFew {
        /// The file.
        path: String,
        /// What is too short.
        what: String,
    },
    /// `--rate-hz` out of range.
    #[error("--rate-hz {0}: must be a positive, finite rate")]
    Rate(f64),
    /// More samples than the tables count.
    #[error("`{path}`: {samples} samples; at most {max} are supported")]
    TooMany {
        /// The file.
        path: String,
        /// Samples.
        samples: u64,
        /// The limit.
        max: u64,
    },
}

/// Running centred sums of (time, value) pairs, merged chunk by chunk.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Moments {
    n: f64,
    mean_x: f64,
    mean_y: f64,
    sxx: f64,
    sxy: f64,
}

impl Moments {
    fn of(x: &[f64], y: &[f64]) -> Self {
        let n = x.len() as f64;
        let mean_x = x.iter().sum::<f64>() / n;
        let mean_y = y.iter().sum::<f64>() / n;
        let (mut sxx, mut sxy) = (0.0, 0.0);
        for (a, b) in x.iter().zip(y) {
            let dx = a - mean_x;
            sxx += dx * dx;
            sxy += dx * (b - mean_y);
        }
        Self {
            n,
            mean_x,
            mean_y,
            sxx,
            sxy,
        }
    }

    fn merge(self, o: Self) -> Self {
        if self.n == 0.0 {
            return o;
        }
        let n = self.n + o.n;
        let (dx, dy) = (o.mean_x - self.mean_x, o.mean_y - self.mean_y);
        let f = self.n * o.n / n;
        Self {
            n,
            mean_x: self.mean_x + dx * o.n / n,
            mean_y: self.mean_y + dy * o.n / n,
            sxx: self.sxx + o.sxx + dx * dx * f,
            sxy: self.sxy + o.sxy + dx * dy * f,
        }
    }
}

/// The first pass, in progress.
struct Surveyor<'a> {
    path: String,
    sampling: &'a Sampling,
    dt: Option<f64>,
    last_time: Option<f64>,
    segments: Vec<Segment>,
    jitter: f64,
    moments: [Moments; 3],
    samples: u64,
}

impl Surveyor<'_> {
    /// Checks the intervals of a chunk's time stamps, splitting segments at gaps.
    fn check_times(&mut self, first_row: u64, t: &[f64]) -> Result<(), RecordCheckError> {
        if self.dt.is_none() {
            // The median of the first intervals (the one from the previous chunk included).
            let times: Vec<f64> = self
                .last_time
                .into_iter()
                .chain(t.iter().copied())
                .take(MEDIAN_OF + 1)
                .collect();
            let mut iv: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
            iv.sort_by(f64::total_cmp);
            self.dt = iv.get(iv.len() / 2).copied();
        }
        // Unknown only while no interval has been seen (the first row alone).
        let dt = self.dt.unwrap_or(f64::NAN);
        for (i, &ti) in t.iter().enumerate() {
            let row = first_row + i as u64;
            let Some(prev) = self.last_time.replace(ti) else {
                self.segments.push(Segment {
                    first_row: row,
                    samples: 0,
                    start_s: ti,
                    end_s: ti,
                });
                continue;
            };
            let interval = ti - prev;
            if interval.is_nan() || interval <= 0.0 {
                return Err(RecordCheckError::NotIncreasing {
                    path: self.path.clone(),
                    row,
                    t: ti,
                    previous: prev,
                });
            }
            let r = interval / dt;
            if (r - 1.0).abs() <= self.sampling.max_jitter {
                self.jitter = self.jitter.max((r - 1.0).abs());
            } else if r >= GAP_INTERVALS && self.sampling.gaps == GapPolicy::Split {
                self.segments.push(Segment {
                    first_row: row,
                    samples: 0,
                    start_s: ti,
                    end_s: ti,
                });
            } else if r >= GAP_INTERVALS {
                return Err(RecordCheckError::Gap {
                    path: self.path.clone(),
                    row,
                    previous: prev,
                    interval,
                    intervals: r,
                    dt,
                });
            } else {
                return Err(RecordCheckError::Jitter {
                    path: self.path.clone(),
                    row,
                    interval,
                    dt,
                    tolerance: self.sampling.max_jitter,
                });
            }
            self.segments.last_mut().expect("a segment").end_s = ti;
        }
        Ok(())
    }

    fn add(&mut self, c: &Chunk) -> Result<(), RecordCheckError> {
        let times: Vec<f64> = match &c.time {
            Some(t) => {
                self.check_times(c.first_row, t)?;
                t.clone()
            }
            None => {
                let dt = self.dt.expect("the rate is given");
                if self.segments.is_empty() {
                    self.segments.push(Segment {
                        first_row: 1,
                        samples: 0,
                        start_s: 0.0,
                        end_s: 0.0,
                    });
                }
                let t: Vec<f64> = (0..c.len())
                    .map(|i| (c.first_row - 1 + i as u64) as f64 * dt)
                    .collect();
                self.segments[0].end_s = *t.last().unwrap_or(&0.0);
                t
            }
        };
        for a in 0..3 {
            self.moments[a] = self.moments[a].merge(Moments::of(&times, &c.gyro[a]));
        }
        self.samples += c.len() as u64;
        Ok(())
    }
}

/// The first pass: checks the sampling and measures the deterministic part.
pub fn survey(reader: &RecordReader, sampling: &Sampling) -> Result<Survey, RecordCheckError> {
    let path = reader.path().display().to_string();
    if let Some(r) = sampling.rate_hz
        && !(r > 0.0 && r.is_finite())
    {
        return Err(RecordCheckError::Rate(r));
    }
    if !reader.has_time() && sampling.rate_hz.is_none() {
        return Err(RecordCheckError::NoTime { path });
    }
    let mut s = Surveyor {
        path: path.clone(),
        sampling,
        dt: sampling.rate_hz.map(|r| 1.0 / r),
        last_time: None,
        segments: Vec::new(),
        jitter: 0.0,
        moments: [Moments::default(); 3],
        samples: 0,
    };
    reader.for_each_chunk(|c| s.add(c))?;
    finish_survey(reader, sampling, s, path)
}

fn finish_survey(
    reader: &RecordReader,
    sampling: &Sampling,
    mut s: Surveyor,
    path: String,
) -> Result<Survey, RecordCheckError> {
    // Segment lengths: from each start row to the next.
    let starts: Vec<u64> = s.segments.iter().map(|g| g.first_row).collect();
    for (i, g) in s.segments.iter_mut().enumerate() {
        let next = starts.get(i + 1).copied().unwrap_or(s.samples + 1);
        g.samples = next - g.first_row;
    }
    const MAX: u64 = u32::MAX as u64;
    if s.samples > MAX {
        return Err(RecordCheckError::TooMany {
            path,
            samples: s.samples,
            max: MAX,
        });
    }
    let longest = s.segments.iter().map(|g| g.samples).max().unwrap_or(0);
    if longest < MIN_SAMPLES {
        let what = if s.segments.len() > 1 {
            format!("its longest segment between gaps has {longest} samples")
        } else {
            format!("{} samples", s.samples)
        };
        return Err(RecordCheckError::TooFew { path, what });
    }
    let from_stamps = sampling.rate_hz.is_none();
    let dt = if from_stamps {
        let (span, intervals) = s.segments.iter().fold((0.0, 0u64), |(a, b), g| {
            (a + (g.end_s - g.start_s), b + g.samples - 1)
        });
        span / intervals as f64
    } else {
        s.dt.expect("given")
    };
    let unit = reader.layout().unit;
    let to_si = unit.to_si() / if unit.is_increment() { dt } else { 1.0 };
    let m = s.moments;
    Ok(Survey {
        samples: s.samples,
        dt_s: dt,
        dt_from_time_stamps: from_stamps,
        max_jitter_seen: reader.has_time().then_some(s.jitter),
        segments: s.segments,
        mean_rad_s: std::array::from_fn(|a| m[a].mean_y * to_si),
        slope_rad_s2: sampling.detrend.then(|| {
            std::array::from_fn(|a| {
                if m[a].sxx > 0.0 {
                    m[a].sxy / m[a].sxx * to_si
                } else {
                    0.0
                }
            })
        }),
        mean_time_s: m[0].mean_x,
    })
}

/// The factor from the file's unit to rad/s, for a record sampled every `dt_s`.
pub fn to_rad_s(unit: Unit, dt_s: f64) -> f64 {
    unit.to_si() / if unit.is_increment() { dt_s } else { 1.0 }
}

/// The second pass: every sample in rad/s, its deterministic part removed, into the three axes'
/// estimators, a new segment begun at each gap.
pub fn stream_noise(
    reader: &RecordReader,
    survey: &Survey,
    axes: &mut [Accumulator; 3],
) -> Result<(), RecordCheckError> {
    let c = to_rad_s(reader.layout().unit, survey.dt_s);
    let mut starts = survey.segments.iter().map(|g| g.first_row).peekable();
    let mut y: [Vec<f64>; 3] = Default::default();
    reader.for_each_chunk(|chunk: &Chunk| -> Result<(), RecordCheckError> {
        let n = chunk.len();
        let mut from = 0;
        while from < n {
            let row = chunk.first_row + from as u64;
            if starts.peek() == Some(&row) {
                starts.next();
                axes.iter_mut().for_each(Accumulator::begin_segment);
            }
            // Up to the next segment start inside this chunk.
            let to = starts
                .peek()
                .map_or(n, |&s| ((s - chunk.first_row) as usize).min(n));
            for a in 0..3 {
                y[a].clear();
                y[a].extend((from..to).map(|i| {
                    let t = match &chunk.time {
                        Some(t) => t[i],
                        None => (chunk.first_row - 1 + i as u64) as f64 * survey.dt_s,
                    };
                    let trend = survey
                        .slope_rad_s2
                        .map_or(0.0, |s| s[a] * (t - survey.mean_time_s));
                    chunk.gyro[a][i] * c - survey.mean_rad_s[a] - trend
                }));
            }
            let [ax, ay, az] = &mut *axes;
            let [yx, yy, yz] = &y;
            rayon::join(
                || ax.push(yx),
                || rayon::join(|| ay.push(yy), || az.push(yz)),
            );
            from = to;
        }
        Ok(())
    })
}
