//! What the integration tests share: running the fogcal binary, temporary folders and sweep
//! files, and a run folder's tables read back with the library's readers and compared bit for
//! bit.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Output};

use fogcal::store::batch_file::BatchFile;
use fogcal::store::tables::{
    EstimateRow, RunRow, SummaryRow, read_estimates, read_runs, read_summary,
};

/// The repository's root.
pub const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// `sweeps/smoke.toml`: 3 noise levels x 4 seeds at 50 Hz, 120 s autonomous runs (under a
/// second in the dev build).
pub const SMOKE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/smoke.toml");

/// The smoke sweep's noise levels, as its file spells them.
pub const SMOKE_SIGMAS: &str = "sigma_rad_s = { from = 1e-8, to = 1e-6, points = 3 }";

// ---------------------------------------------------------------------------------------------
// Running the binary

/// The Slurm array variables that select a shard under `--shard slurm`.
pub const SLURM_ARRAY_VARS: [&str; 4] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
];

/// `cmd` without the Slurm array variables of the environment: the tests may themselves run in
/// a Slurm job, and a test that wants them sets them itself.
pub fn without_slurm_array(cmd: &mut Command) -> &mut Command {
    for var in SLURM_ARRAY_VARS {
        cmd.env_remove(var);
    }
    cmd
}

/// The fogcal binary of this build, as a command to complete (see [`without_slurm_array`]).
pub fn fogcal() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_fogcal"));
    without_slurm_array(&mut c);
    c
}

/// Runs `fogcal ARGS`, whatever its exit status.
pub fn fogcal_output<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    fogcal().args(args).output().expect("fogcal starts")
}

/// The words of a command line, for messages.
fn words<I, S>(args: I) -> (Vec<String>, String)
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let args: Vec<String> = args
        .into_iter()
        .map(|a| a.as_ref().to_string_lossy().into_owned())
        .collect();
    let line = args.join(" ");
    (args, line)
}

/// Runs `fogcal ARGS` and asserts that it succeeds.
pub fn fogcal_ok<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let (args, line) = words(args);
    assert_ok(fogcal_output(&args), &format!("fogcal {line}"))
}

/// Runs `fogcal ARGS`, asserts that it fails, and returns its status and stderr.
pub fn fogcal_fails<I, S>(args: I) -> (ExitStatus, String)
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let (args, line) = words(args);
    let out = fogcal_output(&args);
    assert!(
        !out.status.success(),
        "fogcal {line} should fail; stdout:\n{}",
        text(&out.stdout)
    );
    (out.status, text(&out.stderr))
}

/// Asserts that a finished process succeeded (`what` names it in the message, with its stderr).
pub fn assert_ok(out: Output, what: &str) -> Output {
    assert!(
        out.status.success(),
        "{what}: {}\nstderr:\n{}",
        out.status,
        text(&out.stderr)
    );
    out
}

/// `fogcal run SWEEP --out OUT --quiet EXTRA...`, which must succeed.
pub fn run_sweep(sweep: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args: Vec<&OsStr> = vec![
        OsStr::new("run"),
        sweep.as_os_str(),
        OsStr::new("--out"),
        out.as_os_str(),
        OsStr::new("--quiet"),
    ];
    args.extend(extra.iter().map(OsStr::new));
    fogcal_ok(args)
}

/// Runs the command line `line` (as fogcal prints it for pasting) with `bash -c`, this
/// build's fogcal first on `PATH`: what a user's paste would do.
pub fn bash_with_fogcal(line: &str) -> Output {
    let bin = Path::new(env!("CARGO_BIN_EXE_fogcal")).parent().unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let mut cmd = Command::new("bash");
    without_slurm_array(&mut cmd)
        .arg("-c")
        .arg(line)
        .env("PATH", path)
        .output()
        .expect("bash starts")
}

/// Text of a process's output.
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// A path as an argument among `&str`s.
pub fn p(path: &Path) -> &str {
    path.to_str().expect("utf-8 path")
}

// ---------------------------------------------------------------------------------------------
// Folders and sweep files

/// A temporary folder, removed when dropped.
pub fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("a temporary folder")
}

/// Writes `text` to `dir/name` and returns its path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    path
}

/// A copy of the sweep file `src`, written to `dir/file`, with each `(from, to)` of `edits`
/// replaced once (each `from` must occur, so that an edit cannot silently miss).
pub fn edited(src: &Path, dir: &Path, file: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut toml =
        std::fs::read_to_string(src).unwrap_or_else(|e| panic!("{}: {e}", src.display()));
    for (from, to) in edits {
        assert!(toml.contains(from), "{} has no {from:?}", src.display());
        toml = toml.replacen(from, to, 1);
    }
    write(dir, file, &toml)
}

/// The smoke sweep with `edits`, written to `dir/file` (see [`edited`]).
pub fn smoke_with(dir: &Path, file: &str, edits: &[(&str, &str)]) -> PathBuf {
    edited(Path::new(SMOKE), dir, file, edits)
}

/// The smoke sweep's text with its `[noise]` table replaced by `noise` (the table's body).
pub fn smoke_with_noise(noise: &str) -> String {
    let smoke = std::fs::read_to_string(SMOKE).unwrap();
    let head = smoke.split("[noise]").next().unwrap();
    format!("{head}[noise]\n{noise}")
}

// ---------------------------------------------------------------------------------------------
// Tables

/// The three tables of a finished run.
#[derive(Debug, PartialEq)]
pub struct Tables {
    pub runs: Vec<RunRow>,
    pub estimates: Vec<EstimateRow>,
    pub summary: Vec<SummaryRow>,
}

/// Reads `dir`'s `runs`, `estimates` and `summary` tables (panics, naming the file, if one
/// does not read).
pub fn tables(dir: &Path) -> Tables {
    let p = |name: &str| dir.join(format!("{name}.parquet"));
    Tables {
        runs: read_runs(&p("runs")).unwrap_or_else(|e| panic!("{e}")),
        estimates: read_estimates(&p("estimates")).unwrap_or_else(|e| panic!("{e}")),
        summary: read_summary(&p("summary")).unwrap_or_else(|e| panic!("{e}")),
    }
}

/// Asserts equal, non-empty tables, bit for bit, naming the first row that differs: `{:?}`
/// prints every f64 with all its digits (and the sign of zero), so equal texts are equal bits.
pub fn assert_same_tables(a: &Tables, b: &Tables, what: &str) {
    fn same<T: std::fmt::Debug>(a: &[T], b: &[T], table: &str, what: &str) {
        assert_eq!(a.len(), b.len(), "{what}: {table} row counts differ");
        assert!(!a.is_empty(), "{what}: {table} is empty");
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert_eq!(
                format!("{x:?}"),
                format!("{y:?}"),
                "{what}: {table} row {i} differs"
            );
        }
    }
    same(&a.runs, &b.runs, "runs", what);
    same(&a.estimates, &b.estimates, "estimates", what);
    same(&a.summary, &b.summary, "summary", what);
}

/// The bytes of `dir`'s `runs`, `estimates` and `summary` tables, for a comparison of the
/// files themselves.
pub fn table_bytes(dir: &Path) -> Vec<Vec<u8>> {
    ["runs", "estimates", "summary"]
        .iter()
        .map(|t| {
            let path = dir.join(format!("{t}.parquet"));
            std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        })
        .collect()
}

/// A complete checkpoint batch in `out/checkpoints/` (`b-NNNNNN.batch`): its file and its
/// units (grid point, seed) in plan order.
#[derive(Debug, Clone)]
pub struct Checkpoint {
    pub file: PathBuf,
    pub units: Vec<(u32, u32)>,
}

/// The complete checkpoint batches of `out`, by file name (a file that does not read is left
/// out).
pub fn checkpoints(out: &Path) -> Vec<Checkpoint> {
    let dir = out.join("checkpoints");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Vec::new();
    };
    let mut names: Vec<String> = entries
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("b-") && n.ends_with(".batch"))
        .collect();
    names.sort();
    names
        .into_iter()
        .filter_map(|name| {
            let file = dir.join(name);
            let units = BatchFile::read(&file).ok()?.units().collect();
            Some(Checkpoint { file, units })
        })
        .collect()
}

/// A unit's rows in a checkpoint batch: (grid point, seed), its runs, its estimates.
pub type UnitRows = ((u32, u32), Vec<RunRow>, Vec<EstimateRow>);

/// The rows of checkpoint batch `file`, unit by unit.
pub fn batch_rows(file: &Path) -> Vec<UnitRows> {
    let batch = BatchFile::read(file).unwrap();
    let units: Vec<(u32, u32)> = batch.units().collect();
    units
        .into_iter()
        .enumerate()
        .map(|(i, id)| {
            let (runs, estimates) = batch.unit(i).unwrap();
            (id, runs, estimates)
        })
        .collect()
}

/// Units with a complete checkpoint.
pub fn checkpointed_units(out: &Path) -> usize {
    checkpoints(out).iter().map(|c| c.units.len()).sum()
}

/// `dir/manifest.json`, parsed.
pub fn manifest(dir: &Path) -> serde_json::Value {
    let bytes = std::fs::read(dir.join("manifest.json")).expect("manifest.json exists");
    serde_json::from_slice(&bytes).expect("manifest.json is JSON")
}

/// Starts `fogcal run SWEEP --out OUT --quiet --threads 1` with checkpoint batches of
/// `units_per_batch` units, SIGKILLs it once 2 units are checkpointed, and says whether the kill
/// cut the run short (no manifest; then its exit was the signal). A run that finished first is
/// reported on stderr: a resume then reruns nothing.
pub fn kill_after_two_checkpointed_units(sweep: &Path, out: &Path, units_per_batch: u32) -> bool {
    use std::os::unix::process::ExitStatusExt;
    let mut child = fogcal()
        .env("FOGCAL_CHECKPOINT_UNITS", units_per_batch.to_string())
        .arg("run")
        .arg(sweep)
        .arg("--out")
        .arg(out)
        .args(["--quiet", "--threads", "1"])
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while checkpointed_units(out) < 2 && child.try_wait().unwrap().is_none() {
        assert!(
            start.elapsed() < std::time::Duration::from_secs(300),
            "no checkpoint"
        );
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().unwrap();
    let status = child.wait().unwrap();
    let cut_short = !out.join("manifest.json").exists();
    if cut_short {
        assert_eq!(status.signal(), Some(9));
    } else {
        eprintln!("the run finished before the kill; the resume reruns nothing");
    }
    cut_short
}
