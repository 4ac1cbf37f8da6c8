//! The `allan` table of `fogcal allan`: one row per averaging time.
//!
//! | column | type | unit / meaning |
//! |---|---|---|
//! | `tau_s` | Float64 | averaging time, s |
//! | `m` | UInt32 | cluster size, samples |
//! | `stride` | UInt32 | samples between the starts of the overlapping clusters: 1 = fully overlapping (every `m` up to 2^20), a power of two beyond |
//! | `clusters` | UInt32 | independent clusters, sum over segments of floor(n / m) |
//! | `adev_{x,y,z}_rad_s` | Float64 | overlapping Allan deviation of each gyro axis, rad/s |
//! | `adev_lo_{x,y,z}_rad_s`, `adev_hi_{x,y,z}_rad_s` | Float64 | its 68.27 % confidence interval (chi-squared with `edf` degrees of freedom), rad/s |
//! | `edf_{x,y,z}` | Float64 | equivalent degrees of freedom (NIST SP 1065 table 5, for `noise`) |
//! | `noise_{x,y,z}` | String | noise type the EDF assume: `white_pm`, `white_fm`, `flicker_fm`, `random_walk_fm` (from the fitted model's slope) |
//! | `fit_{quantization,white,bias_instability,rrw,rate_ramp,total}_{x,y,z}_rad_s` | Float64 | Allan deviation of each fitted term (0 where not resolved) and of the fitted total, rad/s |
//! | `theory_{white,bias_instability,rrw,quantization,total}_{x,y,z}_rad_s` | nullable Float64 | theoretical Allan deviation of each configured model (0 where not configured) and of their sum, rad/s; null for a recorded record (no configuration) |

use std::path::Path;

use polars::prelude::*;

use super::TableError;
use super::frame::{ColumnSpec, Columns, Kind, frame, read_frame, write_frame};

/// The noise models of the theory columns, in column order.
pub const ALLAN_MODELS: [&str; 5] = ["white", "bias_instability", "rrw", "quantization", "total"];
/// The fitted terms of the fit columns, in column order.
pub const ALLAN_FIT_TERMS: [&str; 6] = [
    "quantization",
    "white",
    "bias_instability",
    "rrw",
    "rate_ramp",
    "total",
];
const AXES: [&str; 3] = ["x", "y", "z"];

/// One averaging time of an Allan analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct AllanRow {
    /// Averaging time, s.
    pub tau_s: f64,
    /// Cluster size, samples.
    pub m: u32,
    /// Samples between starts (1 = fully overlapping).
    pub stride: u32,
    /// Independent clusters.
    pub clusters: u32,
    /// Measured Allan deviation per axis, rad/s.
    pub adev_rad_s: [f64; 3],
    /// Lower end of its 68.27 % interval per axis, rad/s.
    pub adev_lo_rad_s: [f64; 3],
    /// Upper end of its 68.27 % interval per axis, rad/s.
    pub adev_hi_rad_s: [f64; 3],
    /// Equivalent degrees of freedom per axis.
    pub edf: [f64; 3],
    /// Noise type of the EDF per axis (`white_pm`, `white_fm`, `flicker_fm`, `random_walk_fm`).
    pub noise: [String; 3],
    /// Fitted Allan deviation per term of [`ALLAN_FIT_TERMS`] and axis, rad/s.
    pub fit_rad_s: [[f64; 3]; 6],
    /// Theoretical Allan deviation per model of [`ALLAN_MODELS`] and axis, rad/s (`None` for a
    /// recorded record).
    pub theory_rad_s: Option<[[f64; 3]; 5]>,
}

/// The schema (column order of the file), built once (the readers take static names).
static SPEC: std::sync::LazyLock<Vec<ColumnSpec>> = std::sync::LazyLock::new(|| {
    spec()
        .into_iter()
        .map(|(n, k)| (&*Box::leak(n.into_boxed_str()), k))
        .collect()
});

fn spec() -> Vec<(String, Kind)> {
    let mut s: Vec<(String, Kind)> = vec![
        ("tau_s".into(), Kind::F64),
        ("m".into(), Kind::U32),
        ("stride".into(), Kind::U32),
        ("clusters".into(), Kind::U32),
    ];
    let per_axis = |s: &mut Vec<(String, Kind)>, prefix: &str, suffix: &str, kind: Kind| {
        for a in AXES {
            s.push((format!("{prefix}_{a}{suffix}"), kind));
        }
    };
    per_axis(&mut s, "adev", "_rad_s", Kind::F64);
    per_axis(&mut s, "adev_lo", "_rad_s", Kind::F64);
    per_axis(&mut s, "adev_hi", "_rad_s", Kind::F64);
    per_axis(&mut s, "edf", "", Kind::F64);
    per_axis(&mut s, "noise", "", Kind::Str);
    for t in ALLAN_FIT_TERMS {
        per_axis(&mut s, &format!("fit_{t}"), "_rad_s", Kind::F64);
    }
    for m in ALLAN_MODELS {
        per_axis(&mut s, &format!("theory_{m}"), "_rad_s", Kind::OptF64);
    }
    s
}

fn f64_column(name: &str, values: impl Iterator<Item = f64>) -> Column {
    Column::new(name.into(), values.collect::<Vec<_>>())
}

/// Writes `rows` to `path` (atomically, zstd Parquet). Errors if a float is NaN or infinite.
pub fn write_allan(path: &Path, rows: &[AllanRow]) -> Result<(), TableError> {
    let mut columns = vec![
        f64_column("tau_s", rows.iter().map(|r| r.tau_s)),
        Column::new("m".into(), rows.iter().map(|r| r.m).collect::<Vec<_>>()),
        Column::new(
            "stride".into(),
            rows.iter().map(|r| r.stride).collect::<Vec<_>>(),
        ),
        Column::new(
            "clusters".into(),
            rows.iter().map(|r| r.clusters).collect::<Vec<_>>(),
        ),
    ];
    type Get = fn(&AllanRow) -> &[f64; 3];
    let sets: [(&str, Get); 4] = [
        ("adev", |r| &r.adev_rad_s),
        ("adev_lo", |r| &r.adev_lo_rad_s),
        ("adev_hi", |r| &r.adev_hi_rad_s),
        ("edf", |r| &r.edf),
    ];
    for (prefix, get) in sets {
        let suffix = if prefix == "edf" { "" } else { "_rad_s" };
        for (i, a) in AXES.iter().enumerate() {
            columns.push(f64_column(
                &format!("{prefix}_{a}{suffix}"),
                rows.iter().map(|r| get(r)[i]),
            ));
        }
    }
    for (i, a) in AXES.iter().enumerate() {
        columns.push(Column::new(
            format!("noise_{a}").into(),
            rows.iter().map(|r| r.noise[i].clone()).collect::<Vec<_>>(),
        ));
    }
    for (k, t) in ALLAN_FIT_TERMS.iter().enumerate() {
        for (i, a) in AXES.iter().enumerate() {
            columns.push(f64_column(
                &format!("fit_{t}_{a}_rad_s"),
                rows.iter().map(|r| r.fit_rad_s[k][i]),
            ));
        }
    }
    for (k, model) in ALLAN_MODELS.iter().enumerate() {
        for (i, a) in AXES.iter().enumerate() {
            columns.push(Column::new(
                format!("theory_{model}_{a}_rad_s").into(),
                rows.iter()
                    .map(|r| r.theory_rad_s.map(|t| t[k][i]))
                    .collect::<Vec<Option<f64>>>(),
            ));
        }
    }
    let mut df = frame(path, rows.len(), columns)?;
    write_frame(path, &mut df)
}

/// Reads an `allan` file, checking its schema.
pub fn read_allan(path: &Path) -> Result<Vec<AllanRow>, TableError> {
    let df = read_frame(path, "allan", &SPEC)?;
    let c = Columns { path, df: &df };
    let axis3 = |prefix: &str, suffix: &str| -> Result<Vec<Vec<f64>>, TableError> {
        AXES.iter()
            .map(|a| c.f64(&format!("{prefix}_{a}{suffix}")))
            .collect()
    };
    let tau = c.f64("tau_s")?;
    let (m, stride, clusters) = (c.u32("m")?, c.u32("stride")?, c.u32("clusters")?);
    let (adev, lo, hi, edf) = (
        axis3("adev", "_rad_s")?,
        axis3("adev_lo", "_rad_s")?,
        axis3("adev_hi", "_rad_s")?,
        axis3("edf", "")?,
    );
    let noise: Vec<Vec<String>> = AXES
        .iter()
        .map(|a| c.str(&format!("noise_{a}")))
        .collect::<Result<_, _>>()?;
    let fit: Vec<Vec<Vec<f64>>> = ALLAN_FIT_TERMS
        .iter()
        .map(|t| axis3(&format!("fit_{t}"), "_rad_s"))
        .collect::<Result<_, _>>()?;
    let theory: Vec<Vec<Vec<Option<f64>>>> = ALLAN_MODELS
        .iter()
        .map(|m| {
            AXES.iter()
                .map(|a| c.opt_f64(&format!("theory_{m}_{a}_rad_s")))
                .collect::<Result<Vec<_>, _>>()
        })
        .collect::<Result<_, _>>()?;
    let three = |v: &[Vec<f64>], r: usize| [v[0][r], v[1][r], v[2][r]];
    Ok((0..tau.len())
        .map(|r| AllanRow {
            tau_s: tau[r],
            m: m[r],
            stride: stride[r],
            clusters: clusters[r],
            adev_rad_s: three(&adev, r),
            adev_lo_rad_s: three(&lo, r),
            adev_hi_rad_s: three(&hi, r),
            edf: three(&edf, r),
            noise: std::array::from_fn(|i| noise[i][r].clone()),
            fit_rad_s: std::array::from_fn(|k| three(&fit[k], r)),
            theory_rad_s: (0..5)
                .all(|k| (0..3).all(|i| theory[k][i][r].is_some()))
                .then(|| {
                    std::array::from_fn(|k| std::array::from_fn(|i| theory[k][i][r].unwrap_or(0.0)))
                }),
        })
        .collect())
}
