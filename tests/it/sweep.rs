//! Issue 3: `fogcal run` and `fogcal summary` end to end, as a user runs them: the binary on
//! sweep files, its tables read back with the library's readers.
//!
//! The sweeps are `sweeps/smoke.toml` (3 noise levels x 4 seeds, under a second in the dev
//! build) and, for the kill tests, the same with more seeds.

use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Output, Stdio};
use std::time::{Duration, Instant, SystemTime};

use fogcal::config::Config;
use fogcal::model::calibration::Solver;
use fogcal::model::coefficients::Quantity;
use fogcal::model::experiment::Experiment;
use fogcal::model::spec::Method;
use fogcal::store::batch_file::BatchFile;
use fogcal::store::tables::{
    EstimateRow, SummaryRow, read_estimates, read_runs, read_summary, write_estimates, write_runs,
};

use crate::support::{
    SMOKE, SMOKE_SIGMAS, Tables, assert_same_tables, batch_rows, checkpointed_units, checkpoints,
    fogcal, fogcal_fails, fogcal_ok, manifest, run_sweep, smoke_with, table_bytes, tables, tempdir,
    text, without_slurm_array,
};

fn u64_field(m: &serde_json::Value, key: &str) -> u64 {
    m[key]
        .as_u64()
        .unwrap_or_else(|| panic!("manifest.json: {key} is not an unsigned integer: {m:#}"))
}

/// What a sweep file implies: units, passes, orientations, steps, table sizes.
struct Plan {
    units: u64,
    seeds: u64,
    levels: u64,
    passes: u64,
    orientations: u64,
    steps_per_run: u64,
    methods: u64,
    /// Estimates rows per (unit, pass, method): the quantities of every evaluated solver.
    quantities_per_method: u64,
}

fn plan(sweep: &Path) -> Plan {
    let cfg = Config::from_file(sweep).unwrap();
    let exp = Experiment::new(cfg.spec(0)).unwrap();
    Plan {
        units: cfg.points.len() as u64 * u64::from(cfg.seeds),
        seeds: u64::from(cfg.seeds),
        levels: cfg.points.len() as u64,
        passes: u64::from(exp.passes()),
        orientations: exp.orientation_count() as u64,
        steps_per_run: exp.steps_per_run() as u64,
        methods: cfg.spec(0).methods.len() as u64,
        quantities_per_method: exp
            .solvers()
            .iter()
            .map(|s| s.quantities().len() as u64)
            .sum(),
    }
}

/// Every file under `dir`, recursively.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

fn name_of(p: &Path) -> String {
    p.file_name().unwrap().to_string_lossy().into_owned()
}

/// Asserts that no file under `dir` is a partially written table: every `*.parquet` reads back
/// with the reader of its table, the JSON files parse, and the only other files are temporary
/// files `.<name>.tmp-<pid>-<n>` (left by a killed writer). Returns the number of tables and of
/// temporary files.
fn assert_no_partial_tables(dir: &Path) -> (usize, usize) {
    let (mut tables, mut tmp) = (0, 0);
    for p in files(dir) {
        let name = name_of(&p);
        if name.starts_with('.') {
            assert!(
                name.contains(".tmp-") && !name.ends_with(".parquet"),
                "unexpected hidden file {}",
                p.display()
            );
            tmp += 1;
        } else if name.ends_with(".parquet") {
            let rows = if name.ends_with("runs.parquet") {
                read_runs(&p).map(|r| r.len())
            } else if name.ends_with("estimates.parquet") {
                read_estimates(&p).map(|r| r.len())
            } else if name.ends_with("summary.parquet") {
                read_summary(&p).map(|r| r.len())
            } else {
                panic!("unknown table {}", p.display())
            };
            let rows = rows.unwrap_or_else(|e| panic!("a partial table: {e}"));
            assert!(rows > 0, "{} has no rows", p.display());
            tables += 1;
        } else if name.ends_with(".batch") {
            BatchFile::read(&p).unwrap_or_else(|e| panic!("a partial checkpoint: {e}"));
            tables += 1;
        } else if name == "fogcal.lock" {
            // A killed run leaves its lock, which names its host and (dead) pid; the next run
            // takes it over.
            let lock = std::fs::read_to_string(&p).unwrap();
            let owner: serde_json::Value = serde_json::from_str(&lock)
                .unwrap_or_else(|e| panic!("lock file holds {lock:?}: {e}"));
            assert!(
                owner["pid"].is_u64() && owner["host"].is_string(),
                "lock file holds {lock:?}"
            );
        } else if name.ends_with(".json") {
            let bytes = std::fs::read(&p).unwrap();
            serde_json::from_slice::<serde_json::Value>(&bytes)
                .unwrap_or_else(|e| panic!("{}: a partial JSON file: {e}", p.display()));
        } else {
            panic!("unexpected file {}", p.display());
        }
    }
    (tables, tmp)
}

// ---------------------------------------------------------------------------------------------
// Determinism

#[test]
fn issue_3_threads_do_not_change_tables() {
    let dir = tempdir();
    let smoke = Path::new(SMOKE);
    let (one, two, again) = (
        dir.path().join("threads-1"),
        dir.path().join("threads-2"),
        dir.path().join("rerun"),
    );
    run_sweep(smoke, &one, &["--threads", "1"]);
    run_sweep(smoke, &two, &["--threads", "2"]);
    run_sweep(smoke, &again, &["--threads", "2"]);
    assert_eq!(u64_field(&manifest(&one), "threads"), 1);
    assert_eq!(u64_field(&manifest(&two), "threads"), 2);

    let a = tables(&one);
    let p = plan(smoke);
    assert_eq!(
        a.runs.len() as u64,
        p.units * p.passes * p.orientations * p.methods
    );
    assert_eq!(
        a.estimates.len() as u64,
        p.units * p.passes * p.methods * p.quantities_per_method
    );
    assert_eq!(
        a.summary.len() as u64,
        p.levels * p.passes * p.methods * p.quantities_per_method
    );
    // The tables hold noise: seeds differ (else equal tables would prove little).
    let seed_values = |seed: u32| -> Vec<f64> {
        a.estimates
            .iter()
            .filter(|r| r.seed == seed)
            .map(|r| r.estimate)
            .collect()
    };
    assert_ne!(seed_values(0), seed_values(1));

    assert_same_tables(&a, &tables(&two), "--threads 1 vs --threads 2");
    assert_same_tables(&a, &tables(&again), "--threads 1 vs a rerun");
}

// ---------------------------------------------------------------------------------------------
// Interruption and resume

enum Stop {
    /// SIGINT (Ctrl-C): a clean stop.
    Interrupt,
    /// SIGKILL: no clean-up at all.
    Kill,
}

struct Interrupted {
    sweep: PathBuf,
    out: PathBuf,
    status: ExitStatus,
    stderr: String,
    /// Units with both checkpoint files after the stop.
    checkpointed: usize,
    units: u64,
    /// From the start of the process to the stop.
    stopped_after: Duration,
}

/// Starts `fogcal run` on the smoke sweep with more seeds, waits until an eighth of the units
/// (at least one) are checkpointed, and stops the process. If the run was already over, tries
/// again with four times the seeds.
fn start_and_stop(work: &Path, stop: Stop) -> Interrupted {
    for seeds in [40, 160] {
        let sweep = smoke_with(
            work,
            &format!("big-{seeds}.toml"),
            &[("seeds = 4", &format!("seeds = {seeds}"))],
        );
        let out = work.join(format!("out-{seeds}"));
        let units = plan(&sweep).units;
        let wait_for = (units as usize / 8).max(1);
        let start = Instant::now();
        // Two threads, so that units finish one after another on any machine; batches of 4
        // units, so that the stop comes after several.
        let mut child = fogcal()
            .env("FOGCAL_CHECKPOINT_UNITS", "4")
            .arg("run")
            .arg(&sweep)
            .arg("--out")
            .arg(&out)
            .args(["--threads", "2", "--quiet"])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let stopped_after = loop {
            if child.try_wait().unwrap().is_some() {
                break None;
            }
            if checkpointed_units(&out) >= wait_for {
                break Some(start.elapsed());
            }
            assert!(
                start.elapsed() < Duration::from_secs(300),
                "no checkpoint in 5 minutes"
            );
            std::thread::sleep(Duration::from_millis(5));
        };
        let Some(stopped_after) = stopped_after else {
            let o = child.wait_with_output().unwrap();
            assert!(o.status.success(), "{}", text(&o.stderr));
            eprintln!("the sweep of {seeds} seeds finished before {wait_for} units were seen");
            continue;
        };
        match stop {
            Stop::Interrupt => {
                let status = Command::new("kill")
                    .args(["-INT", &child.id().to_string()])
                    .status()
                    .unwrap();
                assert!(status.success(), "kill -INT failed");
            }
            Stop::Kill => child.kill().unwrap(),
        }
        let o = child.wait_with_output().unwrap();
        if out.join("manifest.json").exists() {
            eprintln!("the sweep of {seeds} seeds finished before the signal arrived");
            continue;
        }
        return Interrupted {
            units,
            sweep,
            checkpointed: checkpointed_units(&out),
            out,
            status: o.status,
            stderr: text(&o.stderr),
            stopped_after,
        };
    }
    panic!("the sweep finished before it could be stopped, even with 160 seeds");
}

/// Checks the folder after the resume against an uninterrupted run of the same sweep.
fn assert_resumed_equals_uninterrupted(work: &Path, stopped: &Interrupted, resume_time: Duration) {
    let m = manifest(&stopped.out);
    let p = plan(&stopped.sweep);
    let per_unit_steps = p.passes * p.orientations * p.steps_per_run;
    assert_eq!(u64_field(&m, "units_total"), stopped.units);
    assert_eq!(
        u64_field(&m, "units_resumed"),
        stopped.checkpointed as u64,
        "every checkpointed unit is resumed, not recomputed"
    );
    assert_eq!(
        u64_field(&m, "units_run"),
        stopped.units - stopped.checkpointed as u64
    );
    assert_eq!(
        u64_field(&m, "steps_simulated"),
        u64_field(&m, "units_run") * per_unit_steps,
        "a resumed run simulates only the missing units"
    );

    let reference = work.join("uninterrupted");
    let t = Instant::now();
    run_sweep(&stopped.sweep, &reference, &["--threads", "2"]);
    let full_time = t.elapsed();
    eprintln!(
        "{} units: stopped after {:.2} s with {} units checkpointed; resume {:.2} s, uninterrupted run {:.2} s",
        stopped.units,
        stopped.stopped_after.as_secs_f64(),
        stopped.checkpointed,
        resume_time.as_secs_f64(),
        full_time.as_secs_f64()
    );
    let resumed = tables(&stopped.out);
    assert_eq!(
        resumed.runs.len() as u64,
        p.units * p.passes * p.orientations * p.methods
    );
    assert_same_tables(&resumed, &tables(&reference), "resumed vs uninterrupted");
    let (n_tables, _) = assert_no_partial_tables(&stopped.out);
    assert_eq!(n_tables, checkpoints(&stopped.out).len() + 3);
    assert_eq!(checkpointed_units(&stopped.out) as u64, stopped.units);
}

#[test]
fn issue_3_sigint_then_resume_equals_an_uninterrupted_run() {
    let work = tempdir();
    let stopped = start_and_stop(work.path(), Stop::Interrupt);
    assert_eq!(
        stopped.status.code(),
        Some(130),
        "exit status after SIGINT: {}; stderr:\n{}",
        stopped.status,
        stopped.stderr
    );
    assert!(stopped.checkpointed >= 1);
    assert!((stopped.checkpointed as u64) < stopped.units);
    // A clean stop: checkpoints only, no final table, no temporary file left.
    let (n_tables, tmp) = assert_no_partial_tables(&stopped.out);
    assert_eq!(tmp, 0, "temporary files left after SIGINT");
    assert_eq!(
        n_tables,
        checkpoints(&stopped.out).len(),
        "only complete checkpoint batches"
    );
    assert!(
        checkpoints(&stopped.out).len() >= 2,
        "batches of 4 units: {} units in {} batches",
        stopped.checkpointed,
        checkpoints(&stopped.out).len()
    );
    for table in ["runs", "estimates", "summary"] {
        assert!(!stopped.out.join(format!("{table}.parquet")).exists());
    }

    // The message tells how to resume, with every flag given; run exactly that command.
    let expected = format!(
        "fogcal run {} --out {} --threads 2 --quiet --resume",
        stopped.sweep.display(),
        stopped.out.display()
    );
    let line = stopped
        .stderr
        .lines()
        .skip_while(|l| !l.contains("Resume with:"))
        .nth(1)
        .unwrap_or_else(|| panic!("no resume command in:\n{}", stopped.stderr));
    assert_eq!(line.trim(), expected, "stderr:\n{}", stopped.stderr);
    let words: Vec<&str> = line.split_whitespace().collect();
    let t = Instant::now();
    fogcal_ok(&words[1..]);
    assert_resumed_equals_uninterrupted(work.path(), &stopped, t.elapsed());
}

#[test]
fn issue_3_sigkill_then_resume_equals_an_uninterrupted_run() {
    let work = tempdir();
    let mut stopped = start_and_stop(work.path(), Stop::Kill);
    assert_eq!(stopped.status.signal(), Some(9), "{}", stopped.status);
    assert!(stopped.checkpointed >= 2);
    assert!((stopped.checkpointed as u64) < stopped.units);
    // Whatever the kill interrupted, no table is half written (temporary files may remain).
    let (n_tables, tmp) = assert_no_partial_tables(&stopped.out);
    eprintln!(
        "after SIGKILL: {n_tables} checkpoint files, {tmp} temporary files, {} complete units",
        stopped.checkpointed
    );
    assert!(!stopped.out.join("manifest.json").exists());

    // What a kill at an unlucky moment leaves, made sure of: a batch killed while being
    // written (a truncated temporary file); and what a failing disk may leave, a truncated
    // batch.
    let ckpt = stopped.out.join("checkpoints");
    let complete = checkpoints(&stopped.out);
    let bytes = std::fs::read(&complete[0].file).unwrap();
    std::fs::write(&complete[0].file, &bytes[..bytes.len() - 1]).unwrap();
    stopped.checkpointed -= complete[0].units.len();
    let bytes = std::fs::read(&complete[1].file).unwrap();
    let tmp_name = format!(".{}.tmp-999999-0", name_of(&complete[1].file));
    std::fs::write(ckpt.join(&tmp_name), &bytes[..bytes.len() / 2]).unwrap();
    assert_eq!(checkpointed_units(&stopped.out), stopped.checkpointed);

    let t = Instant::now();
    let resumed = fogcal_ok([
        OsStr::new("run"),
        stopped.sweep.as_os_str(),
        OsStr::new("--out"),
        stopped.out.as_os_str(),
        OsStr::new("--resume"),
        OsStr::new("--quiet"),
    ]);
    // The truncated batch is named, removed and its units recomputed.
    let err = text(&resumed.stderr);
    let stem = name_of(&complete[0].file).replace(".batch", "");
    assert!(
        err.contains(&format!("checkpoint {stem} is damaged (")) && err.contains("truncated"),
        "{err}"
    );
    assert!(!complete[0].file.exists());
    // The killed writer's temporary file (its pid 999999 is not running) is cleaned up.
    assert!(
        !ckpt.join(&tmp_name).exists(),
        "stale {tmp_name} left behind"
    );
    assert_resumed_equals_uninterrupted(work.path(), &stopped, t.elapsed());
}

// ---------------------------------------------------------------------------------------------
// The output folder

#[test]
fn issue_3_existing_output_folder_needs_resume_or_force() {
    let dir = tempdir();
    let smoke = Path::new(SMOKE);
    let out = dir.path().join("out");
    run_sweep(smoke, &out, &[]);
    let first = tables(&out);
    let first_manifest = std::fs::read(out.join("manifest.json")).unwrap();

    // Again, without --resume or --force: refused, and nothing is touched.
    let (status, stderr) = fogcal_fails([
        OsStr::new("run"),
        smoke.as_os_str(),
        OsStr::new("--out"),
        out.as_os_str(),
        OsStr::new("--quiet"),
    ]);
    assert_eq!(status.code(), Some(2), "{stderr}");
    for word in ["--resume", "--force", &out.display().to_string()] {
        assert!(stderr.contains(word), "no {word:?} in: {stderr}");
    }
    assert_eq!(
        std::fs::read(out.join("manifest.json")).unwrap(),
        first_manifest
    );
    assert_same_tables(&first, &tables(&out), "after a refused run");

    // --force overwrites the run's own files (a damaged table included), and only those.
    std::fs::write(out.join("runs.parquet"), b"not a parquet file").unwrap();
    std::fs::write(out.join("notes.txt"), b"mine").unwrap();
    assert!(read_runs(&out.join("runs.parquet")).is_err());
    run_sweep(smoke, &out, &["--force"]);
    assert_same_tables(&first, &tables(&out), "after --force");
    assert_eq!(std::fs::read(out.join("notes.txt")).unwrap(), b"mine");
    assert_ne!(
        std::fs::read(out.join("manifest.json")).unwrap(),
        first_manifest,
        "--force writes a new manifest"
    );

    // --resume with another configuration: refused, and nothing is touched.
    let other = smoke_with(
        dir.path(),
        "other.toml",
        &[("master_seed = 7", "master_seed = 8")],
    );
    let before = std::fs::read(out.join("manifest.json")).unwrap();
    let (_, stderr) = fogcal_fails([
        OsStr::new("run"),
        other.as_os_str(),
        OsStr::new("--out"),
        out.as_os_str(),
        OsStr::new("--resume"),
        OsStr::new("--quiet"),
    ]);
    assert!(
        stderr.contains("another configuration"),
        "no 'another configuration' in: {stderr}"
    );
    assert_eq!(std::fs::read(out.join("manifest.json")).unwrap(), before);
    assert_same_tables(&first, &tables(&out), "after a refused --resume");

    // --resume in a folder that holds no run: refused.
    let foreign = dir.path().join("foreign");
    std::fs::create_dir(&foreign).unwrap();
    std::fs::write(foreign.join("data.csv"), b"1,2\n").unwrap();
    let (_, stderr) = fogcal_fails([
        OsStr::new("run"),
        smoke.as_os_str(),
        OsStr::new("--out"),
        foreign.as_os_str(),
        OsStr::new("--resume"),
        OsStr::new("--quiet"),
    ]);
    assert!(stderr.contains("sweep.json"), "{stderr}");
    assert!(!foreign.join("checkpoints").exists());

    // --resume and --force together make no sense.
    let (status, _) = fogcal_fails([
        OsStr::new("run"),
        smoke.as_os_str(),
        OsStr::new("--out"),
        out.as_os_str(),
        OsStr::new("--resume"),
        OsStr::new("--force"),
    ]);
    assert_eq!(status.code(), Some(2));
}

// ---------------------------------------------------------------------------------------------
// Statistics

/// numpy's default quantile (linear interpolation between order statistics).
fn quantile(sorted: &[f64], p: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// mean, std (ddof 1), sem, rms, min, p05, median, p95, max; None where undefined.
fn statistics(xs: &[f64]) -> [Option<f64>; 9] {
    if xs.is_empty() {
        return [None; 9];
    }
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let std = (xs.len() >= 2)
        .then(|| (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt());
    let rms = (xs.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
    let mut s = xs.to_vec();
    s.sort_by(f64::total_cmp);
    [
        Some(mean),
        std,
        std.map(|s| s / n.sqrt()),
        Some(rms),
        Some(s[0]),
        Some(quantile(&s, 0.05)),
        Some(quantile(&s, 0.5)),
        Some(quantile(&s, 0.95)),
        Some(s[s.len() - 1]),
    ]
}

fn stats_of(row: &SummaryRow) -> [[Option<f64>; 9]; 2] {
    [
        [
            row.rel_error_mean,
            row.rel_error_std,
            row.rel_error_sem,
            row.rel_error_rms,
            row.rel_error_min,
            row.rel_error_p05,
            row.rel_error_median,
            row.rel_error_p95,
            row.rel_error_max,
        ],
        [
            row.abs_error_mean,
            row.abs_error_std,
            row.abs_error_sem,
            row.abs_error_rms,
            row.abs_error_min,
            row.abs_error_p05,
            row.abs_error_median,
            row.abs_error_p95,
            row.abs_error_max,
        ],
    ]
}

#[test]
fn issue_3_summary_equals_a_plain_rust_recomputation_from_estimates() {
    let dir = tempdir();
    let out = dir.path().join("out");
    run_sweep(Path::new(SMOKE), &out, &[]);
    let t = tables(&out);

    // The method and solver by their spellings, the quantities in the model's order, as the
    // files sort them (issue 13).
    type Key = (u32, u32, &'static str, &'static str, Quantity);
    let mut groups: BTreeMap<Key, Vec<&EstimateRow>> = BTreeMap::new();
    for r in &t.estimates {
        let key = (
            r.sigma_index,
            r.pass,
            r.method.name(),
            r.solver.name(),
            r.quantity,
        );
        groups.entry(key).or_default().push(r);
    }
    // BTreeMap order is the documented row order of the summary.
    let keys: Vec<Key> = t
        .summary
        .iter()
        .map(|s| {
            (
                s.sigma_index,
                s.pass,
                s.method.name(),
                s.solver.name(),
                s.quantity,
            )
        })
        .collect();
    assert_eq!(keys, groups.keys().cloned().collect::<Vec<_>>());

    const NAMES: [&str; 9] = [
        "mean", "std", "sem", "rms", "min", "p05", "median", "p95", "max",
    ];
    let mut worst = 0.0_f64;
    let mut null_rel_groups = 0;
    for (s, (key, rows)) in t.summary.iter().zip(&groups) {
        assert_eq!(s.sigma_rad_s, rows[0].sigma_rad_s, "{key:?}");
        assert_eq!(s.arw_rad_sqrt_s, rows[0].arw_rad_sqrt_s, "{key:?}");
        assert_eq!(s.truth, rows[0].truth, "{key:?}");
        let rel: Vec<f64> = rows.iter().filter_map(|r| r.rel_error).collect();
        let abs: Vec<f64> = rows.iter().map(|r| r.abs_error).collect();
        assert_eq!(s.n_total as usize, rows.len(), "{key:?}");
        assert_eq!(s.n as usize, rel.len(), "{key:?}");
        if rel.is_empty() {
            null_rel_groups += 1;
        }
        for (ci, (column, xs)) in [("rel_error", &rel), ("abs_error", &abs)]
            .into_iter()
            .enumerate()
        {
            let expected = statistics(xs);
            let got = stats_of(s)[ci];
            for k in 0..9 {
                match (expected[k], got[k]) {
                    (None, None) => {}
                    (Some(e), Some(g)) => {
                        let d = (e - g).abs() / e.abs().max(g.abs()).max(f64::MIN_POSITIVE);
                        worst = worst.max(d);
                        assert!(
                            d <= 1e-12,
                            "{key:?} {column}_{}: summary {g:e}, recomputed {e:e} (rel. diff {d:e})",
                            NAMES[k]
                        );
                    }
                    (e, g) => panic!(
                        "{key:?} {column}_{}: summary {g:?}, recomputed {e:?}",
                        NAMES[k]
                    ),
                }
            }
        }
    }
    // The smoke sweep has quantities whose truth is 0 (D_yz, ...): rel_error nulls are skipped.
    assert!(null_rel_groups > 0);
    eprintln!(
        "{} summary groups, {null_rel_groups} with no rel_error; largest relative difference {worst:e}",
        t.summary.len()
    );
}

// ---------------------------------------------------------------------------------------------
// Noise scaling

/// abs_error of the last pass per (method, solver, quantity) -> per sigma index -> per seed.
type Errors = BTreeMap<(Method, Solver, Quantity), BTreeMap<u32, BTreeMap<u32, f64>>>;

fn last_pass_errors(t: &Tables) -> (Errors, Vec<f64>) {
    let last = t.estimates.iter().map(|r| r.pass).max().unwrap();
    let mut sigmas = BTreeMap::new();
    let mut e: Errors = BTreeMap::new();
    for r in t.estimates.iter().filter(|r| r.pass == last) {
        sigmas.insert(r.sigma_index, r.sigma_rad_s);
        e.entry((r.method, r.solver, r.quantity))
            .or_default()
            .entry(r.sigma_index)
            .or_default()
            .insert(r.seed, r.abs_error);
    }
    (e, sigmas.into_values().collect())
}

fn sample_std(xs: &[f64]) -> f64 {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

#[test]
fn issue_3_error_spread_grows_in_proportion_to_white_noise_sigma() {
    let dir = tempdir();
    let out = dir.path().join("out");
    run_sweep(Path::new(SMOKE), &out, &[]);
    let (errors, sigmas) = last_pass_errors(&tables(&out));
    assert_eq!(sigmas.len(), 3);
    for (s, want) in sigmas.iter().zip([1e-8, 1e-7, 1e-6]) {
        assert!((s / want - 1.0).abs() < 1e-12, "sigmas {sigmas:?}");
    }
    let methods: std::collections::BTreeSet<&str> =
        errors.keys().map(|(m, _, _)| m.name()).collect();
    assert_eq!(
        methods.into_iter().collect::<Vec<_>>(),
        ["paper", "traditional"]
    );

    let mut worst = (0.0_f64, String::new());
    let mut count = 0;
    for ((method, solver, quantity), by_sigma) in &errors {
        let stds: Vec<f64> = by_sigma
            .values()
            .map(|by_seed| sample_std(&by_seed.values().copied().collect::<Vec<_>>()))
            .collect();
        assert_eq!(stds.len(), sigmas.len());
        for i in 0..stds.len() - 1 {
            assert!(stds[i] > 0.0, "{method} {solver} {quantity}: no spread");
            let ratio = (stds[i + 1] / stds[i]) / (sigmas[i + 1] / sigmas[i]);
            let dev = (ratio - 1.0).abs();
            if dev > worst.0 {
                worst = (
                    dev,
                    format!("{method} {solver} {quantity} sigma {i}->{}", i + 1),
                );
            }
            assert!(
                dev <= 0.05,
                "{method} {solver} {quantity}: std ratio sigma {i}->{} is {:.4} x sigma ratio",
                i + 1,
                ratio
            );
            count += 1;
        }
    }
    eprintln!(
        "{count} std ratios (last pass) / sigma ratio: largest deviation from 1 is {:e} ({})",
        worst.0, worst.1
    );
}

/// Per-seed ratio of the errors at consecutive noise levels over the ratio of the sigmas, minus
/// 1: 0 for an exact rescaling of shared draws.
fn rescaling_deviations(errors: &Errors, sigmas: &[f64]) -> Vec<f64> {
    let mut devs = Vec::new();
    for by_sigma in errors.values() {
        let levels: Vec<&BTreeMap<u32, f64>> = by_sigma.values().collect();
        for i in 0..levels.len() - 1 {
            for (seed, e0) in levels[i] {
                let e1 = levels[i + 1][seed];
                devs.push(((e1 / e0) / (sigmas[i + 1] / sigmas[i]) - 1.0).abs());
            }
        }
    }
    devs.sort_by(f64::total_cmp);
    devs
}

#[test]
fn issue_3_independent_noise_streams_are_not_a_rescaling() {
    let dir = tempdir();
    let crn = dir.path().join("crn");
    run_sweep(Path::new(SMOKE), &crn, &[]);
    let independent = smoke_with(
        dir.path(),
        "independent.toml",
        &[(
            "master_seed = 7",
            "master_seed = 7\ncommon_random_numbers = false",
        )],
    );
    let ind = dir.path().join("independent");
    run_sweep(&independent, &ind, &[]);
    assert_eq!(
        manifest(&ind)["config"]["noise"]["common_random_numbers"],
        false
    );
    assert_eq!(
        manifest(&crn)["config"]["noise"]["common_random_numbers"],
        true
    );

    let (crn_errors, sigmas) = last_pass_errors(&tables(&crn));
    let (ind_errors, ind_sigmas) = last_pass_errors(&tables(&ind));
    assert_eq!(sigmas, ind_sigmas);
    let shared = rescaling_deviations(&crn_errors, &sigmas);
    let own = rescaling_deviations(&ind_errors, &sigmas);
    let median = |d: &[f64]| d[d.len() / 2];
    eprintln!(
        "per-seed error ratio / sigma ratio - 1, {} values: common random numbers median {:e}, max {:e}; independent streams median {:e}, max {:e}",
        shared.len(),
        median(&shared),
        shared[shared.len() - 1],
        median(&own),
        own[own.len() - 1]
    );
    // Shared draws: each seed's error is the same draw rescaled.
    assert!(
        shared[shared.len() - 1] < 0.05,
        "max {:e}",
        shared[shared.len() - 1]
    );
    // Independent draws: the errors of one seed at two levels are unrelated.
    assert!(median(&own) > 0.3, "median {:e}", median(&own));
    let rescaled = own.iter().filter(|&&d| d < 0.05).count();
    assert!(
        rescaled * 10 < own.len(),
        "{rescaled} of {} per-seed ratios look like a rescaling",
        own.len()
    );
}

// ---------------------------------------------------------------------------------------------
// fogcal summary

/// The cell `fogcal summary` shows for a row: mean (std) of the relative error in %, or the
/// mean absolute error where the truth is 0.
fn expected_cell(r: &SummaryRow) -> String {
    if r.n > 0 {
        let m = r.rel_error_mean.unwrap() * 100.0;
        match r.rel_error_std {
            Some(s) => format!("{m:+.2e} ({:.1e})", s * 100.0),
            None => format!("{m:+.2e}"),
        }
    } else {
        format!("abs {:+.2e}", r.abs_error_mean.unwrap())
    }
}

/// One block of `fogcal summary` output: its quantity columns, and per sigma (as printed) the
/// cells of the row.
struct Block {
    quantities: Vec<String>,
    cells: BTreeMap<String, Vec<String>>,
}

/// Parses the blocks of `fogcal summary` output, by header line: each block is one table per
/// quantity group, whose cells are merged into one row per sigma.
fn parse_summary(stdout: &str) -> BTreeMap<String, Block> {
    let mut blocks = BTreeMap::new();
    let mut lines = stdout.lines().filter(|l| !l.trim().is_empty()).peekable();
    while let Some(header) = lines.next() {
        assert!(
            header.starts_with("method "),
            "not a block header: {header:?}"
        );
        let mut quantities = Vec::new();
        let mut cells: BTreeMap<String, Vec<String>> = BTreeMap::new();
        while let Some(columns) = lines.next_if(|l| !l.starts_with("method ")) {
            assert!(columns.starts_with("sigma rad/s"), "{columns:?}");
            assert!(columns.len() <= 100, "wider than 100 columns: {columns:?}");
            // Fixed widths: sigma in 11 characters, then " " + 19 per quantity; each head
            // names its unit: `dk_x, %` or `D_yz abs, deg`.
            let heads: Vec<String> = columns.as_bytes()[11..]
                .chunks(20)
                .map(|c| {
                    let head = std::str::from_utf8(c).unwrap().trim();
                    let (name, unit) = head.split_once(", ").unwrap_or_else(|| panic!("{head:?}"));
                    assert!(!unit.is_empty(), "no unit in {head:?}");
                    name.trim_end_matches(" abs").to_string()
                })
                .collect();
            while let Some(l) =
                lines.next_if(|l| !l.starts_with("method ") && !l.starts_with("sigma rad/s"))
            {
                assert!(l.len() <= 100, "wider than 100 columns: {l:?}");
                let sigma = l[..11].trim().to_string();
                let row = cells.entry(sigma).or_default();
                row.extend((0..heads.len()).map(|j| {
                    l[12 + 20 * j..(31 + 20 * j).min(l.len())]
                        .trim()
                        .to_string()
                }));
            }
            quantities.extend(heads);
        }
        blocks.insert(header.to_string(), Block { quantities, cells });
    }
    blocks
}

fn assert_block_matches(block: &Block, rows: &[&SummaryRow], what: &str) {
    let Block { quantities, cells } = block;
    let mut want_q: Vec<&str> = rows.iter().map(|r| r.quantity.name()).collect();
    want_q.sort();
    want_q.dedup();
    let mut got_q: Vec<&str> = quantities.iter().map(String::as_str).collect();
    got_q.sort();
    assert_eq!(got_q, want_q, "{what}: quantities");
    let sigmas: std::collections::BTreeSet<String> = rows
        .iter()
        .map(|r| format!("{:.3e}", r.sigma_rad_s))
        .collect();
    assert_eq!(
        cells
            .keys()
            .cloned()
            .collect::<std::collections::BTreeSet<_>>(),
        sigmas,
        "{what}: noise levels"
    );
    for r in rows {
        let j = quantities
            .iter()
            .position(|q| q == r.quantity.name())
            .unwrap();
        let line = &cells[&format!("{:.3e}", r.sigma_rad_s)];
        assert_eq!(
            line[j],
            expected_cell(r),
            "{what}: sigma {:e}, {}",
            r.sigma_rad_s,
            r.quantity.name()
        );
    }
}

#[test]
fn issue_3_summary_command_shows_every_sigma_and_quantity_and_filters() {
    let dir = tempdir();
    let out = dir.path().join("out");
    run_sweep(Path::new(SMOKE), &out, &[]);
    let rows = read_summary(&out.join("summary.parquet")).unwrap();
    let last = rows.iter().map(|r| r.pass).max().unwrap();

    // Everything of the last pass: one block per (method, solver).
    let stdout = text(&fogcal_ok([OsStr::new("summary"), out.as_os_str()]).stdout);
    let blocks = parse_summary(&stdout);
    let combos: std::collections::BTreeSet<(&str, &str)> = rows
        .iter()
        .map(|r| (r.method.name(), r.solver.name()))
        .collect();
    assert_eq!(blocks.len(), combos.len(), "{stdout}");
    assert_eq!(combos.len(), 6, "2 methods x 3 solvers");
    for (method, solver) in &combos {
        let header = blocks
            .keys()
            .find(|h| h.starts_with(&format!("method {method}, solver {solver}, pass {last}:")))
            .unwrap_or_else(|| panic!("no block {method} {solver} in:\n{stdout}"));
        let selected: Vec<&SummaryRow> = rows
            .iter()
            .filter(|r| r.pass == last && r.method.name() == *method && r.solver.name() == *solver)
            .collect();
        assert_block_matches(&blocks[header], &selected, header);
    }
    for sigma in ["1.000e-8", "1.000e-7", "1.000e-6"] {
        assert!(stdout.contains(sigma), "no sigma {sigma}");
    }
    for q in ["dk_x", "w_ny", "D_yz", "v_zy"] {
        assert!(stdout.contains(q), "no quantity {q}");
    }

    // A filter: one block, the first pass.
    let stdout = text(
        &fogcal_ok([
            OsStr::new("summary"),
            out.as_os_str(),
            OsStr::new("--method"),
            OsStr::new("traditional"),
            OsStr::new("--solver"),
            OsStr::new("least-squares"),
            OsStr::new("--pass"),
            OsStr::new("0"),
        ])
        .stdout,
    );
    let blocks = parse_summary(&stdout);
    assert_eq!(blocks.len(), 1, "{stdout}");
    let (header, block) = blocks.iter().next().unwrap();
    assert!(
        header.starts_with("method traditional, solver least-squares, pass 0:"),
        "{header}"
    );
    let selected: Vec<&SummaryRow> = rows
        .iter()
        .filter(|r| {
            r.pass == 0 && r.method == Method::Traditional && r.solver == Solver::LeastSquares
        })
        .collect();
    assert_eq!(selected.len(), 3 * 9);
    assert_block_matches(block, &selected, header);

    // Unknown values: a clear error naming the value and what the run has, exit status 2.
    let bad = |flag: &str, value: &str| {
        fogcal_fails([
            OsStr::new("summary"),
            out.as_os_str(),
            OsStr::new(flag),
            OsStr::new(value),
        ])
    };
    let (status, stderr) = bad("--method", "kalman");
    assert_eq!(status.code(), Some(2));
    assert!(
        stderr.contains("unknown method \"kalman\"")
            && stderr.contains("paper")
            && stderr.contains("traditional"),
        "{stderr}"
    );
    let (status, stderr) = bad("--solver", "newton");
    assert_eq!(status.code(), Some(2));
    assert!(
        stderr.contains("unknown solver \"newton\"") && stderr.contains("least-squares"),
        "{stderr}"
    );
    let (status, stderr) = bad("--pass", "9");
    assert_eq!(status.code(), Some(2));
    assert!(
        stderr.contains("no pass 9") && stderr.contains("0..=2"),
        "{stderr}"
    );
    // No run there: the message names the file.
    let (status, stderr) = fogcal_fails([OsStr::new("summary"), dir.path().as_os_str()]);
    assert_eq!(status.code(), Some(2));
    assert!(stderr.contains("summary.parquet"), "{stderr}");
}

// ---------------------------------------------------------------------------------------------
// manifest.json

#[test]
fn issue_3_manifest_records_the_run() {
    let dir = tempdir();
    let out = dir.path().join("out");
    let smoke = Path::new(SMOKE);
    let before = SystemTime::now();
    let t = Instant::now();
    run_sweep(smoke, &out, &["--threads", "2"]);
    let elapsed = t.elapsed().as_secs_f64();
    let after = SystemTime::now();
    let m = manifest(&out);
    let p = plan(smoke);

    let hash = m["config_hash"].as_str().expect("config_hash");
    assert_eq!(hash.len(), 64, "{hash}");
    assert!(hash.bytes().all(|b| b.is_ascii_hexdigit()));
    let stamp: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(
        stamp["config_hash"], hash,
        "sweep.json and manifest.json agree"
    );
    assert_eq!(m["fogcal_version"], env!("CARGO_PKG_VERSION"));
    let commit = m["git_commit"].as_str().expect("git_commit");
    assert!(!commit.is_empty());
    assert_eq!(u64_field(&m, "master_seed"), 7);
    assert_eq!(u64_field(&m, "threads"), 2);
    assert_eq!(u64_field(&m, "units_total"), p.units);
    assert_eq!(p.units, 12);
    assert_eq!(u64_field(&m, "units_run"), p.units);
    assert_eq!(u64_field(&m, "units_resumed"), 0);
    assert_eq!(u64_field(&m, "units_failed"), 0);
    assert_eq!(
        u64_field(&m, "tasks_total"),
        p.units * p.passes * p.orientations
    );
    assert_eq!(u64_field(&m, "orientations"), 12);
    assert_eq!(u64_field(&m, "passes"), p.passes);
    let steps = u64_field(&m, "steps_per_orientation_run");
    // smoke: 120 s at 50 Hz, reference alignment (no alignment steps).
    assert_eq!(steps, 6000);
    assert_eq!(steps, p.steps_per_run);
    assert_eq!(
        u64_field(&m, "steps_simulated"),
        p.units * p.passes * 12 * steps
    );
    assert_eq!(p.seeds * p.levels, p.units);

    let time = |key: &str| {
        let s = m[key].as_str().unwrap_or_else(|| panic!("{key}"));
        humantime::parse_rfc3339(s).unwrap_or_else(|e| panic!("{key} = {s:?}: {e}"))
    };
    let (start, end) = (time("start_time"), time("end_time"));
    // RFC 3339 with milliseconds: allow the truncation.
    let ms = Duration::from_millis(1);
    assert!(before <= start + ms && start <= end && end <= after + ms);
    let wall = m["wall_time_s"].as_f64().expect("wall_time_s");
    assert!(
        wall > 0.0 && wall <= elapsed,
        "wall_time_s {wall}, process {elapsed}"
    );
    let span = end.duration_since(start).unwrap().as_secs_f64();
    assert!(
        (wall - span).abs() < 0.05,
        "wall_time_s {wall}, end - start {span}"
    );
    eprintln!("smoke sweep: wall_time_s {wall:.3}, process {elapsed:.3} s");
}

// ---------------------------------------------------------------------------------------------
// Issue 6 (first items): one run per output folder

#[test]
fn issue_6_a_second_run_into_a_locked_folder_is_refused_and_a_stale_lock_is_taken_over() {
    let dir = tempdir();
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    // A live owner: this test process.
    std::fs::write(out.join("fogcal.lock"), format!("{}\n", std::process::id())).unwrap();
    let (status, err) = fogcal_fails([
        OsStr::new("run"),
        OsStr::new(SMOKE),
        OsStr::new("--out"),
        out.as_os_str(),
        OsStr::new("--quiet"),
    ]);
    assert_eq!(status.code(), Some(2));
    assert!(
        err.contains(&format!("pid {}", std::process::id())),
        "{err}"
    );
    assert!(
        !out.join("sweep.json").exists(),
        "a refused run wrote into the folder"
    );
    // A dead owner (a killed run): the lock is stale, the run goes ahead and releases it.
    std::fs::write(out.join("fogcal.lock"), "999999\n").unwrap();
    let done = run_sweep(Path::new(SMOKE), &out, &[]);
    assert!(
        text(&done.stderr).contains("stale lock"),
        "{}",
        text(&done.stderr)
    );
    assert!(out.join("manifest.json").exists());
    assert!(
        !out.join("fogcal.lock").exists(),
        "the lock outlived its run"
    );
}

#[test]
fn issue_6_a_run_estimated_above_the_limit_needs_yes() {
    let dir = tempdir();
    let out = dir.path().join("out");
    let (status, err) = fogcal_fails([
        OsStr::new("run"),
        OsStr::new(SMOKE),
        OsStr::new("--out"),
        out.as_os_str(),
        OsStr::new("--max-minutes"),
        OsStr::new("0.00001"),
    ]);
    assert_eq!(status.code(), Some(2));
    assert!(
        err.contains("IMU steps") && err.contains("--yes") && err.contains("min"),
        "{err}"
    );
    assert!(!out.exists(), "a refused run created its folder");
    run_sweep(
        Path::new(SMOKE),
        &out,
        &["--max-minutes", "0.00001", "--yes"],
    );
    assert!(out.join("manifest.json").exists());
}

#[test]
fn issue_6_a_unit_whose_numbers_become_non_finite_fails_alone() {
    // sigma = 1e300 rad/s overflows the navigator; the units at 1e-8 must finish and be written.
    let dir = tempdir();
    let sweep = smoke_with(
        dir.path(),
        "overflow.toml",
        &[(SMOKE_SIGMAS, "sigma_rad_s = [1e-8, 1e300]")],
    );
    let out = dir.path().join("out");
    let (status, err) = fogcal_fails([
        OsStr::new("run"),
        sweep.as_os_str(),
        OsStr::new("--out"),
        out.as_os_str(),
        OsStr::new("--quiet"),
    ]);
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(
        err.contains("4 units failed") && err.contains("sigma=1e300,seed=0"),
        "{err}"
    );
    let manifest = manifest(&out);
    assert_eq!(manifest["units_failed"], 4);
    let failed = manifest["failed_units"].as_array().unwrap();
    assert!(
        failed
            .iter()
            .all(|f| f["sigma_index"] == 1 && f["error"].as_str().unwrap().contains("non-finite"))
    );
    // The tables hold the good units only, and no statistic includes a failed one.
    let estimates = read_estimates(&out.join("estimates.parquet")).unwrap();
    assert!(!estimates.is_empty() && estimates.iter().all(|r| r.sigma_index == 0));
    let summary = read_summary(&out.join("summary.parquet")).unwrap();
    assert!(summary.iter().all(|r| r.sigma_index == 0 && r.n_total == 4));
}

/// The smoke sweep's noise levels, rad/s, as the unit keys print them.
const SMOKE_SIGMA_VALUES: [f64; 3] = [1e-8, 1e-7, 1e-6];

/// `fogcal run SWEEP --out OUT --quiet EXTRA` with checkpoint batches of at most `units` units
/// (`FOGCAL_CHECKPOINT_UNITS`), asserting success.
fn run_with_batches(sweep: &Path, out: &Path, units: usize, extra: &[&str]) -> Output {
    let o = fogcal()
        .env("FOGCAL_CHECKPOINT_UNITS", units.to_string())
        .arg("run")
        .arg(sweep)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    o
}

#[test]
fn issue_6_corrupted_checkpoints_are_detected_on_resume_and_recomputed() {
    let dir = tempdir();
    let out = dir.path().join("out");
    // Batches of at most 2 units: at least 6 for the smoke sweep's 12 units.
    run_with_batches(Path::new(SMOKE), &out, 2, &[]);
    let before = tables(&out);
    let batches = checkpoints(&out);
    assert!(batches.len() >= 6, "{batches:?}");
    assert_eq!(checkpointed_units(&out), 12);
    // A truncated batch; bytes flipped in the middle of one (both still look like files); a
    // batch replaced by another (a valid file of other units).
    let bytes = std::fs::read(&batches[0].file).unwrap();
    std::fs::write(&batches[0].file, &bytes[..bytes.len() / 2]).unwrap();
    let mut bytes = std::fs::read(&batches[1].file).unwrap();
    let mid = bytes.len() / 2;
    for b in &mut bytes[mid..mid + 8] {
        *b ^= 0x5a;
    }
    std::fs::write(&batches[1].file, &bytes).unwrap();
    std::fs::copy(&batches[3].file, &batches[2].file).unwrap();
    let damaged: usize = batches[..3].iter().map(|b| b.units.len()).sum();
    let resumed = fogcal_ok([
        OsStr::new("run"),
        OsStr::new(SMOKE),
        OsStr::new("--out"),
        out.as_os_str(),
        OsStr::new("--resume"),
    ]);
    let err = text(&resumed.stderr);
    assert!(
        err.contains("it is the file of batch b-000003"),
        "the copied batch: {err}"
    );
    let key = |(point, seed): (u32, u32)| {
        format!("sigma={:e},seed={seed}", SMOKE_SIGMA_VALUES[point as usize])
    };
    for (i, b) in batches[..3].iter().enumerate() {
        let stem = name_of(&b.file).replace(".batch", "");
        let line = err
            .lines()
            .find(|l| l.contains(&format!("checkpoint {stem} is damaged")))
            .unwrap_or_else(|| panic!("batch {i} ({stem}) is not reported:\n{err}"));
        assert!(line.contains("recomputing"), "{line}");
        // No unit of them can be read (the file holds nothing or another batch's units): the
        // units recomputed are unknown; those of batch 3 are resumed, not named.
        assert!(line.contains("unknown"), "{line}");
        for u in &batches[3].units {
            assert!(!line.contains(&key(*u)), "{line}");
        }
    }
    assert!(
        err.contains(&format!("{} units resumed", 12 - damaged)),
        "{err}"
    );
    assert_eq!(
        u64_field(&manifest(&out), "units_run"),
        damaged as u64,
        "only the damaged batches' units are recomputed"
    );
    assert_same_tables(
        &before,
        &tables(&out),
        "after recomputing the corrupted units",
    );
}

#[test]
fn issue_18_many_short_units_share_few_checkpoint_files_and_the_tables_do_not_change() {
    let work = tempdir();
    let sweep = smoke_with(work.path(), "many.toml", &[("seeds = 4", "seeds = 80")]);
    let units = plan(&sweep).units as usize;
    let batched = work.path().join("batched");
    let t = Instant::now();
    run_sweep(&sweep, &batched, &["--threads", "2"]);
    let wall = t.elapsed().as_secs_f64();
    let batches = checkpoints(&batched);
    eprintln!(
        "{units} units in {wall:.1} s: {} checkpoint batches",
        batches.len()
    );
    // About one batch per second of the run (the first unit of a batch starts its clock).
    assert!(
        batches.len() as f64 <= wall + 2.0 && batches.len() * 10 <= units,
        "{} batches for {units} units in {wall:.1} s",
        batches.len()
    );
    // Every unit once, in plan order within each batch.
    let mut all: Vec<(u32, u32)> = batches.iter().flat_map(|b| b.units.clone()).collect();
    assert!(batches.iter().all(|b| b.units.is_sorted()));
    all.sort();
    all.dedup();
    assert_eq!(all.len(), units);
    // The same tables, every value bit for bit and every file byte for byte, with one unit per
    // batch (the old layout's files) and on one thread (other finishing orders, so other batches
    // and overlaps).
    let single = work.path().join("single");
    run_with_batches(&sweep, &single, 1, &["--threads", "2"]);
    assert_eq!(checkpoints(&single).len(), units);
    let expected = tables(&batched);
    assert_same_tables(&tables(&single), &expected, "1 unit per batch");
    assert_eq!(
        table_bytes(&single),
        table_bytes(&batched),
        "1 unit per batch"
    );
    let one_thread = work.path().join("one-thread");
    run_with_batches(&sweep, &one_thread, 7, &["--threads", "1"]);
    assert_same_tables(&tables(&one_thread), &expected, "1 vs 2 threads");
    assert_eq!(
        table_bytes(&one_thread),
        table_bytes(&batched),
        "1 vs 2 threads"
    );
}

#[test]
fn issue_18_a_folder_of_parquet_checkpoints_resumes() {
    // fogcal before the batch files wrote a batch as a Parquet pair, b-NNNNNN, and before the
    // batches one pair per unit, u-SSSS-EEEEEE (the same files as a batch of one unit, under
    // the unit's name): a folder of both, as the writer of those tables leaves them.
    let work = tempdir();
    let out = work.path().join("old");
    run_with_batches(Path::new(SMOKE), &out, 1, &[]);
    let expected = tables(&out);
    let ckpt = out.join("checkpoints");
    let mut batches = checkpoints(&out);
    assert_eq!(batches.len(), 12);
    // The first nine units (in plan order) as per-unit pairs, the last three as batch pairs.
    batches.sort_by_key(|b| b.units.clone());
    for (i, b) in batches.iter().enumerate() {
        let [(id, runs, estimates)] = &batch_rows(&b.file)[..] else {
            panic!("one unit per batch")
        };
        let stem = if i < 9 {
            format!("u-{:04}-{:06}", id.0, id.1)
        } else {
            format!("b-{i:06}")
        };
        write_runs(&ckpt.join(format!("{stem}.runs.parquet")), runs).unwrap();
        write_estimates(&ckpt.join(format!("{stem}.estimates.parquet")), estimates).unwrap();
        std::fs::remove_file(&b.file).unwrap();
    }
    for t in ["runs", "estimates", "summary"] {
        std::fs::remove_file(out.join(format!("{t}.parquet"))).unwrap();
    }
    std::fs::remove_file(out.join("manifest.json")).unwrap();
    // Two old checkpoints lost: those units are recomputed into a new batch.
    std::fs::remove_file(ckpt.join("u-0000-000001.estimates.parquet")).unwrap();
    std::fs::remove_file(ckpt.join("u-0001-000003.runs.parquet")).unwrap();
    let resumed = run_sweep(Path::new(SMOKE), &out, &["--resume"]);
    let err = text(&resumed.stderr);
    assert!(err.contains("checkpoint u-0000-000001 is damaged"), "{err}");
    assert_eq!(u64_field(&manifest(&out), "units_resumed"), 10);
    assert_eq!(u64_field(&manifest(&out), "units_run"), 2);
    // The recomputed units in a batch file numbered after the old batches.
    assert_eq!(checkpoints(&out).len(), 1);
    assert!(ckpt.join("b-000012.batch").exists());
    assert!(ckpt.join("b-000011.estimates.parquet").exists());
    assert_same_tables(
        &expected,
        &tables(&out),
        "resumed from per-unit checkpoints",
    );
}

#[test]
fn issue_6_only_reruns_one_unit_and_the_tables_wait_for_the_rest() {
    let dir = tempdir();
    let out = dir.path().join("out");
    run_sweep(Path::new(SMOKE), &out, &["--only", "sigma=1e-7,seed=2"]);
    let ckpt: Vec<_> = std::fs::read_dir(out.join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(ckpt, ["b-000000.batch"]);
    assert_eq!(checkpoints(&out)[0].units, [(1, 2)]);
    assert!(!out.join("runs.parquet").exists() && !out.join("manifest.json").exists());
    // An unknown unit is named.
    let (status, err) = fogcal_fails([
        OsStr::new("run"),
        OsStr::new(SMOKE),
        OsStr::new("--out"),
        out.as_os_str(),
        OsStr::new("--resume"),
        OsStr::new("--only"),
        OsStr::new("sigma=3e-7,seed=0"),
    ]);
    assert_eq!(status.code(), Some(2));
    assert!(
        err.contains("sigma=3e-7,seed=0") && err.contains("no such unit"),
        "{err}"
    );
    // Finishing the rest gives the tables of an uninterrupted run.
    run_sweep(Path::new(SMOKE), &out, &["--resume"]);
    let whole = dir.path().join("whole");
    run_sweep(Path::new(SMOKE), &whole, &[]);
    assert_same_tables(&tables(&whole), &tables(&out), "--only then --resume");
}

/// `fogcal ARGS` under a file-size limit of `limit_kib` KiB (RLIMIT_FSIZE, with SIGXFSZ ignored,
/// so that a write past the limit fails with EFBIG as on a full disk instead of killing).
fn fogcal_with_file_size_limit(limit_kib: u64, args: &[&OsStr]) -> Output {
    let mut cmd = Command::new("bash");
    without_slurm_array(&mut cmd)
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f {limit_kib}; exec \"$0\" \"$@\""
        ))
        // One unit per checkpoint batch: each checkpoint stays smaller than the tables.
        .env("FOGCAL_CHECKPOINT_UNITS", "1")
        .arg(env!("CARGO_BIN_EXE_fogcal"))
        .args(args);
    cmd.output().expect("bash starts")
}

#[test]
fn issue_6_a_full_disk_keeps_the_checkpoints_and_resume_finishes_the_run() {
    let work = tempdir();
    let reference = work.path().join("reference");
    run_with_batches(Path::new(SMOKE), &reference, 1, &[]);
    let expected = tables(&reference);
    let size = |p: &Path| std::fs::metadata(p).unwrap().len();
    let largest_checkpoint = files(&reference.join("checkpoints"))
        .iter()
        .map(|p| size(p))
        .max()
        .unwrap();
    let smallest_table = ["runs", "estimates", "summary"]
        .iter()
        .map(|t| size(&reference.join(format!("{t}.parquet"))))
        .min()
        .unwrap();
    // Room for every checkpoint but not for the final tables.
    let roomy_kib = largest_checkpoint.div_ceil(1024) + 1;
    assert!(
        roomy_kib * 1024 < smallest_table,
        "the smoke sweep's tables ({smallest_table} B) must outgrow its checkpoints ({largest_checkpoint} B)"
    );
    let plan = plan(Path::new(SMOKE));

    // The disk fills while the final tables are written, then while the first checkpoint is.
    for (limit_kib, checkpoints_fit) in [(roomy_kib, true), (2, false)] {
        let out = work.path().join(format!("limit-{limit_kib}"));
        let args = [
            OsStr::new("run"),
            OsStr::new(SMOKE),
            OsStr::new("--out"),
            out.as_os_str(),
            OsStr::new("--quiet"),
        ];
        let failed = fogcal_with_file_size_limit(limit_kib, &args);
        let stderr = text(&failed.stderr);
        assert_eq!(
            failed.status.code(),
            Some(2),
            "limit {limit_kib} KiB: {stderr}"
        );
        assert!(
            stderr.contains("File too large") && stderr.contains("--resume"),
            "limit {limit_kib} KiB: the error names the cause and the way on:\n{stderr}"
        );
        let kept = checkpointed_units(&out);
        if checkpoints_fit {
            assert_eq!(
                kept as u64, plan.units,
                "every finished unit kept its checkpoint"
            );
            assert!(
                stderr.contains(&format!("checkpoints of {kept} finished units are intact")),
                "{stderr}"
            );
        }
        assert!(
            !out.join("manifest.json").exists(),
            "no manifest of a failed run"
        );
        let (complete_tables, _) = assert_no_partial_tables(&out);
        assert_eq!(
            complete_tables,
            checkpoints(&out).len(),
            "only the checkpoints are tables"
        );

        // Space is back: the run finishes to the tables of an uninterrupted run.
        let resumed = run_sweep(Path::new(SMOKE), &out, &["--resume"]);
        assert!(resumed.status.success());
        assert_same_tables(
            &tables(&out),
            &expected,
            &format!("limit {limit_kib} KiB, resumed"),
        );
        if checkpoints_fit {
            assert_eq!(u64_field(&manifest(&out), "units_resumed"), plan.units);
        }
    }
}

#[test]
fn issue_3_bare_fogcal_runs_the_default_sweep_then_reuses_it() {
    // `cargo run --release` with no arguments, README's first set-up command: the embedded
    // default sweep into results/default/ of the working folder, with `fogcal run`'s defaults.
    let cwd = tempdir();
    let bare = || {
        fogcal()
            .current_dir(cwd.path())
            .output()
            .expect("fogcal starts")
    };
    let first = bare();
    assert!(first.status.success(), "fogcal: {}", text(&first.stderr));
    let out = cwd.path().join("results/default");
    let m = manifest(&out);
    assert_eq!(m["sweep"], "default");
    assert_eq!(m["units_failed"], 0);
    assert!(
        text(&first.stdout).contains("sigma rad/s"),
        "prints the summary"
    );
    let expected = tables(&out);
    // Run again, it reuses its own run instead of refusing the folder.
    let second = bare();
    assert!(
        second.status.success(),
        "fogcal again: {}",
        text(&second.stderr)
    );
    assert_eq!(
        u64_field(&manifest(&out), "units_resumed"),
        u64_field(&m, "units_total")
    );
    assert_same_tables(&tables(&out), &expected, "bare fogcal, run again");
}
