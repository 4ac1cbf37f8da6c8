//! The `fogcal allan` command: arguments, the output folder, the files, the text and JSON on
//! stdout, exit status. The analysis is [`crate::analysis::allan::analyse`]; the figure
//! [`crate::plot::allan`]; the files go through [`crate::store`].
//!
//! Output folder (the rules of `run` and `plot`): a folder that does not exist or is empty is
//! used; one that holds only files of an earlier `fogcal allan` ([`OUTPUTS`]) is refused unless
//! `--force`, which then removes all of them (the other figure format included) before writing;
//! one that holds anything else is refused, `--force` or not. The folder is checked before the
//! analysis and written only after it has succeeded, each file atomically, so a bad input leaves
//! nothing behind. `--record FILE` is refused where FILE exists, unless `--force`.

use crate::app::output::{errln, out, outln};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use serde_json::json;

use crate::analysis::allan::analyse::AllanError;
use crate::analysis::allan::analyse::{Analysis, Origin, analyse_recorded, analyse_simulated};
use crate::analysis::allan::noise_block::{AxisNoise, Param, axes, noise_toml};
use crate::analysis::allan::record::{DEFAULT_MAX_JITTER, GapPolicy, Sampling};
use crate::app::memory::rss_and_peak_mib;
use crate::config::{Config, ConfigError};
use crate::model::units::rad_per_s_to_deg_per_h;
use crate::plot::Format;
use crate::store::gyro_record::{Layout, RecordError, RecordReader, Unit, write_record};
use crate::store::tables::{TableError, write_allan, write_bytes_atomic};

/// The files `fogcal allan` writes into its folder; `--force` removes exactly these.
pub const OUTPUTS: [&str; 4] = ["allan.parquet", "allan.svg", "allan.png", "noise.toml"];

/// What to do with gaps in the time stamps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Gaps {
    /// Refuse the record, naming the first gap.
    Refuse,
    /// Analyse the pieces between gaps as segments of one record.
    Split,
}

/// The arguments of `fogcal allan`.
// The field docs are clap's --help text, where `<sweep name>` is plain text, not HTML.
#[allow(rustdoc::invalid_html_tags)]
#[derive(Debug, clap::Args)]
pub struct AllanArgs {
    /// Sweep/configuration file whose gyro noise is simulated (or give --input).
    #[arg(required_unless_present = "input", conflicts_with = "input")]
    pub config: Option<PathBuf>,
    /// A recorded gyro record to analyse: Parquet or CSV with columns gx_rad_s, gy_rad_s,
    /// gz_rad_s (see --units, --columns) and t_s (or --rate-hz).
    #[arg(long, value_name = "FILE")]
    pub input: Option<PathBuf>,
    /// Sample rate, Hz: required without a t_s column; with one, the time stamps are checked
    /// against it.
    #[arg(long, requires = "input")]
    pub rate_hz: Option<f64>,
    /// Unit of the gyro columns: rad/s, deg/s, deg/h (rates) or rad, deg, arcsec (angle
    /// increments per sample).
    #[arg(long, default_value = "rad/s", value_parser = parse_unit, requires = "input")]
    pub units: Unit,
    /// The x, y and z gyro columns (default: gx_<unit>, gy_<unit>, gz_<unit>, e.g. gx_deg_h).
    #[arg(long, value_name = "X,Y,Z", requires = "input")]
    pub columns: Option<String>,
    /// Remove a least-squares linear trend of each axis besides its mean (the rate ramp is
    /// then not fitted).
    #[arg(long, requires = "input")]
    pub detrend: bool,
    /// Gaps in the time stamps (intervals of 1.5 samples or more): refuse the record, or split
    /// it into segments analysed together.
    #[arg(long, value_enum, default_value_t = Gaps::Refuse, requires = "input")]
    pub gaps: Gaps,
    /// Largest accepted deviation of a time-stamp interval from the sample interval, as a
    /// fraction of it.
    #[arg(long, default_value_t = DEFAULT_MAX_JITTER, requires = "input")]
    pub max_jitter: f64,
    /// Output folder (default: results/<sweep name>-allan/ or results/<record file stem>-allan/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite an earlier output of fogcal allan in the output folder (and the --record file).
    #[arg(long)]
    pub force: bool,
    /// Figure format.
    #[arg(long, value_enum, default_value_t = Format::Svg)]
    pub format: Format,
    /// Print the fitted noise as JSON instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Length of the simulated record, s.
    #[arg(long, default_value_t = 3600.0, conflicts_with = "input")]
    pub duration_s: f64,
    /// Index of the noise-grid point whose noise is simulated.
    #[arg(
        long,
        default_value_t = 0,
        conflicts_with = "input",
        allow_hyphen_values = true,
        value_parser = super::whole_number::<usize>
    )]
    pub point: usize,
    /// Also write the simulated record to FILE (Parquet or CSV by its extension), in the format
    /// that --input reads.
    #[arg(long, value_name = "FILE", conflicts_with = "input")]
    pub record: Option<PathBuf>,
}

fn parse_unit(s: &str) -> Result<Unit, String> {
    s.parse()
}

/// Why `fogcal allan` stops (exit status 2); every message names the file, row, column, flag or
/// folder, and what to do.
#[derive(Debug, thiserror::Error)]
pub enum AllanCommandError {
    /// The output folder cannot be used.
    #[error(transparent)]
    Folder(#[from] crate::store::command_folder::FolderRefusal),
    /// The sweep file is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The analysis refused the record or the flags.
    #[error(transparent)]
    Analysis(#[from] AllanError),
    /// The record file cannot be opened or read.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// A table cannot be written.
    #[error(transparent)]
    Table(#[from] TableError),
    /// A flag's value is out of range.
    #[error("{flag} {value}: {reason}")]
    Flag {
        /// The flag.
        flag: &'static str,
        /// Its value, as given.
        value: String,
        /// What it must be.
        reason: String,
    },
    /// The output folder or the record file is not ours to write.
    #[error("{0}")]
    Refused(String),
    /// The figure cannot be drawn.
    #[error("figure: {0}")]
    Figure(#[source] crate::plot::RenderError),
    /// The results cannot be written to stdout.
    #[error(transparent)]
    Stdout(#[from] crate::app::output::StdoutError),
    /// A file-system operation on the output folder failed.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        /// What was tried.
        action: &'static str,
        /// The path.
        path: PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
}

fn io(action: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> AllanCommandError {
    let path = path.to_path_buf();
    move |source| AllanCommandError::Io {
        action,
        path,
        source,
    }
}

/// Runs the command: exit 0, or an error (exit 2) that names the file, row, column or flag.
pub fn run(args: &AllanArgs) -> Result<ExitCode, AllanCommandError> {
    let start = Instant::now();
    let (analysis, out, origin_name) = match (&args.input, &args.config) {
        (Some(input), _) => {
            let out = out_dir(args, input.file_stem());
            check_folder(&out, args.force)?;
            (recorded(args, input)?, out, input.display().to_string())
        }
        (None, Some(config)) => {
            let cfg = Config::from_file(config)?;
            let out = args
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from("results").join(format!("{}-allan", cfg.name)));
            check_folder(&out, args.force)?;
            (
                simulated(args, &cfg)?,
                out,
                format!("{}'s simulated gyro record", config.display()),
            )
        }
        (None, None) => unreachable!("clap requires CONFIG or --input"),
    };
    let figure = crate::plot::allan::figure(&analysis);
    let image =
        crate::plot::allan::render(&figure, args.format).map_err(AllanCommandError::Figure)?;
    let noise = axes(&analysis.fits);
    let block = noise_toml(&noise, &origin_name);
    let files = write_outputs(&out, args.format, &analysis, &image, &block)?;
    if args.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&json_report(&analysis, &noise, &block, &files))
                .expect("serialises")
        )?;
    } else {
        out!("{}", text_report(&analysis, &noise, &files))?;
    }
    let memory = rss_and_peak_mib().map_or(String::new(), |(_, peak)| {
        format!(", peak resident memory {peak:.0} MiB")
    });
    errln!(
        "fogcal allan: {} samples per axis in {:.1} s{memory}",
        analysis.samples,
        start.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}

fn out_dir(args: &AllanArgs, stem: Option<&std::ffi::OsStr>) -> PathBuf {
    args.out.clone().unwrap_or_else(|| {
        let stem = stem.map_or("record".into(), |s| s.to_string_lossy().into_owned());
        PathBuf::from("results").join(format!("{stem}-allan"))
    })
}

/// The folder rules: missing or empty, or (with `--force`) holding only allan's own outputs.
fn check_folder(out: &Path, force: bool) -> Result<(), AllanCommandError> {
    Ok(crate::store::command_folder::check(
        out, "allan", &OUTPUTS, force,
    )?)
}

fn recorded(args: &AllanArgs, input: &Path) -> Result<Analysis, AllanCommandError> {
    if !(args.max_jitter > 0.0 && args.max_jitter < 0.5) {
        return Err(AllanCommandError::Flag {
            flag: "--max-jitter",
            value: args.max_jitter.to_string(),
            reason: "give a fraction of the sample interval above 0 and below 0.5".to_string(),
        });
    }
    let layout = match &args.columns {
        None => Layout::for_unit(args.units),
        Some(list) => {
            let names: Vec<String> = list.split(',').map(|s| s.trim().to_string()).collect();
            let [x, y, z]: [String; 3] =
                names
                    .try_into()
                    .map_err(|n: Vec<String>| AllanCommandError::Flag {
                        flag: "--columns",
                        value: format!("{list:?}"),
                        reason: format!("give three column names X,Y,Z, not {}", n.len()),
                    })?;
            Layout::with_columns([x, y, z], args.units)
        }
    };
    let reader = RecordReader::open(input, &layout)?;
    let sampling = Sampling {
        rate_hz: args.rate_hz,
        max_jitter: args.max_jitter,
        gaps: match args.gaps {
            Gaps::Refuse => GapPolicy::Refuse,
            Gaps::Split => GapPolicy::Split,
        },
        detrend: args.detrend,
    };
    Ok(analyse_recorded(&reader, &sampling)?)
}

fn simulated(args: &AllanArgs, cfg: &Config) -> Result<Analysis, AllanCommandError> {
    let Some(path) = &args.record else {
        return Ok(analyse_simulated(cfg, args.point, args.duration_s, None)?);
    };
    if path.exists() && !args.force {
        return Err(AllanCommandError::Refused(format!(
            "--record {}: the file exists; use --force to overwrite it",
            path.display()
        )));
    }
    let mut result = None;
    write_record(path, |sink| -> Result<(), AllanError> {
        let mut tee = |t: &[f64], g: [&[f64]; 3]| sink.write(t, g);
        result = Some(analyse_simulated(
            cfg,
            args.point,
            args.duration_s,
            Some(&mut tee),
        )?);
        Ok(())
    })?;
    Ok(result.expect("the analysis ran"))
}

/// Removes allan's earlier outputs and writes the new ones; returns their paths.
fn write_outputs(
    out: &Path,
    format: Format,
    an: &Analysis,
    image: &[u8],
    block: &str,
) -> Result<Vec<PathBuf>, AllanCommandError> {
    if out.exists() {
        for name in OUTPUTS {
            let p = out.join(name);
            if p.exists() {
                std::fs::remove_file(&p).map_err(io("remove", &p))?;
            }
        }
    }
    std::fs::create_dir_all(out).map_err(io("create", out))?;
    let table = out.join("allan.parquet");
    write_allan(&table, &an.rows)?;
    let figure = out.join(format!("allan.{}", format.extension()));
    write_bytes_atomic(&figure, image)?;
    let noise = out.join("noise.toml");
    write_bytes_atomic(&noise, block.as_bytes())?;
    Ok(vec![table, figure, noise])
}

fn describe_origin(an: &Analysis) -> String {
    let rate = 1.0 / an.dt_s;
    match &an.origin {
        Origin::Simulated { sweep, point, .. } => format!(
            "{sweep}, grid point {point} ({} samples at {rate} Hz); removed: the systematic error C_d + N_d omega (known), leaving mean {}",
            an.samples,
            deg_h3(&an.mean_rad_s)
        ),
        Origin::Recorded { path, unit, survey } => {
            let mut s = format!(
                "{path} ({} samples of {}, sample interval {:.6e} s from {}",
                an.samples,
                unit.name(),
                an.dt_s,
                if survey.dt_from_time_stamps {
                    "the time stamps"
                } else {
                    "--rate-hz"
                }
            );
            if let Some(j) = survey.max_jitter_seen {
                s += &format!(", time-stamp jitter at most {:.3} %", 100.0 * j);
            }
            if survey.segments.len() > 1 {
                let rows: Vec<String> = survey
                    .segments
                    .iter()
                    .skip(1)
                    .map(|g| g.first_row.to_string())
                    .collect();
                s += &format!(
                    ", {} segments split at the gaps before rows {}",
                    survey.segments.len(),
                    rows.join(", ")
                );
            }
            s += &format!("); removed: the mean {}", deg_h3(&an.mean_rad_s));
            if let Some(slope) = an.slope_rad_s2 {
                s += &format!(
                    " and the linear trend {} per h",
                    deg_h3(&slope.map(|v| v * 3600.0))
                );
            }
            s
        }
    }
}

fn deg_h3(v: &[f64; 3]) -> String {
    format!(
        "x {:.4e}, y {:.4e}, z {:.4e} deg/h",
        rad_per_s_to_deg_per_h(v[0]),
        rad_per_s_to_deg_per_h(v[1]),
        rad_per_s_to_deg_per_h(v[2])
    )
}

fn param_text(name: &str, unit: &str, p: &Param) -> String {
    match p.lo {
        Some(lo) if p.resolved => {
            format!("{name} = {:.4e} {unit} [{lo:.3e}, {:.3e}]", p.value, p.hi)
        }
        _ => format!("{name} not resolved (68 % upper bound {:.2e} {unit})", p.hi),
    }
}

fn text_report(an: &Analysis, noise: &[AxisNoise], files: &[PathBuf]) -> String {
    let d = rad_per_s_to_deg_per_h;
    let mut t = format!(
        "fogcal allan: {}\nAllan deviation, deg/h [68 % interval]\n{:>10} {:>10} {:>32} {:>32} {:>32}\n",
        describe_origin(an),
        "tau s",
        "clusters",
        "x",
        "y",
        "z"
    );
    for r in &an.rows {
        t += &format!("{:>10.3e} {:>10}", r.tau_s, r.clusters);
        for a in 0..3 {
            let cell = format!(
                "{:.3e} [{:.3e}, {:.3e}]",
                d(r.adev_rad_s[a]),
                d(r.adev_lo_rad_s[a]),
                d(r.adev_hi_rad_s[a])
            );
            t += &format!(" {cell:>32}");
        }
        t += "\n";
    }
    t += "fitted noise (weighted least squares of the Allan variance, 68 % intervals):\n";
    for a in noise {
        let gm = if a.gm_sigma_deg_per_h.resolved {
            format!(
                "{} (Gauss-Markov sigma {:.4e} deg/h, {})",
                param_text("B", "deg/h", &a.bias_instability_deg_per_h),
                a.gm_sigma_deg_per_h.value,
                param_text("Tc", "s", &a.gm_tau_s)
            )
        } else {
            param_text("B", "deg/h", &a.bias_instability_deg_per_h)
        };
        t += &format!(
            "  {}: {}; {gm}; {}; {}; {}\n",
            a.axis,
            param_text("N", "deg/sqrt(h)", &a.arw_deg_sqrt_h),
            param_text("K", "deg/h/sqrt(h)", &a.rrw_deg_per_h_sqrt_h),
            param_text("Q", "arcsec", &a.quantization_arcsec),
            param_text("R", "deg/h^2", &a.rate_ramp_deg_per_h2),
        );
    }
    let names: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
    t += &format!("written: {}\n", names.join(", "));
    t
}

fn json_report(
    an: &Analysis,
    noise: &[AxisNoise],
    block: &str,
    files: &[PathBuf],
) -> serde_json::Value {
    let (origin, extra) = match &an.origin {
        Origin::Recorded { path, unit, survey } => (
            json!({ "kind": "recorded", "path": path, "unit": unit.name() }),
            json!({
                "dt_from_time_stamps": survey.dt_from_time_stamps,
                "max_jitter_seen": survey.max_jitter_seen,
                "segments": survey.segments.iter().map(|g| json!({"first_row": g.first_row, "samples": g.samples, "start_s": g.start_s, "end_s": g.end_s})).collect::<Vec<_>>(),
            }),
        ),
        Origin::Simulated {
            sweep,
            point,
            rate_hz,
            duration_s,
        } => (
            json!({ "kind": "simulated", "sweep": sweep, "point": point, "rate_hz": rate_hz, "duration_s": duration_s }),
            json!({ "segments": [{"first_row": 1, "samples": an.samples}] }),
        ),
    };
    json!({
        "origin": origin,
        "samples": an.samples,
        "dt_s": an.dt_s,
        "sampling": extra,
        "removed": { "mean_rad_s": an.mean_rad_s, "trend_rad_s2": an.slope_rad_s2 },
        "axes": noise,
        "noise_toml": block,
        "files": files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
    })
}
