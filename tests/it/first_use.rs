//! Issue 13: rough edges a new user met, end to end on the binary: the commands fogcal prints
//! for pasting (quoted, with every flag kept), a closed stdout, errors that name the fix,
//! `--force` and stale documents, bad numbers, and a folder that is not a run.
//!
//! The sweeps are `sweeps/smoke.toml` (12 units, under a second in the dev build) and edits of
//! it; the compare items are in `compare.rs`.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};

use crate::support::{
    ROOT, SMOKE, SMOKE_SIGMAS, bash_with_fogcal, fogcal, fogcal_ok, fogcal_output, manifest, p,
    run_sweep, smoke_with, tempdir, text,
};

/// A folder whose name holds what a shell would expand or split: spaces, quotes, `é`, `$`.
fn awkward_dir(root: &Path) -> PathBuf {
    let dir = root.join("my runs 'q' \"dq\"/é $HOME ${x}");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The line after the one that ends with `marker` in `stderr`, trimmed (a printed command).
fn command_after(stderr: &str, marker: &str) -> String {
    stderr
        .lines()
        .skip_while(|l| !l.trim_end().ends_with(marker))
        .nth(1)
        .unwrap_or_else(|| panic!("no command after {marker:?} in:\n{stderr}"))
        .trim()
        .to_string()
}

/// `fogcal ARGS` with its stdout closed before it writes anything (`| head -0`).
fn with_closed_stdout(args: &[&str]) -> Output {
    let mut child = fogcal()
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Close the read end: every write of the child to stdout now fails with EPIPE.
    drop(child.stdout.take());
    child.wait_with_output().unwrap()
}

// ---------------------------------------------------------------------------------------------
// Item 2: the printed commands are quoted and keep every flag

#[test]
fn issue_13_the_finish_hint_is_quoted_keeps_the_flags_and_runs_when_pasted() {
    let work = tempdir();
    let dir = awkward_dir(work.path());
    let sweep = smoke_with(&dir, "mid é.toml", &[]);
    let out = dir.join("mid out");
    let o = fogcal_output([
        OsStr::new("run"),
        sweep.as_os_str(),
        OsStr::new("--out"),
        out.as_os_str(),
        OsStr::new("--threads"),
        OsStr::new("1"),
        OsStr::new("--max-minutes=5"),
        OsStr::new("--yes"),
        OsStr::new("--quiet"),
        OsStr::new("--only"),
        OsStr::new("sigma=1e-7,seed=2"),
    ]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let line = command_after(&err, "Finish with:");
    for flag in [
        "--threads 1",
        "--max-minutes 5",
        "--yes",
        "--quiet",
        "--resume",
    ] {
        assert!(line.contains(flag), "{flag} dropped: {line}");
    }
    assert!(
        !line.contains("--only"),
        "finishing runs every unit: {line}"
    );
    // Pasted into bash, it finishes the run in that very folder.
    let pasted = bash_with_fogcal(&line);
    assert!(pasted.status.success(), "{line}\n{}", text(&pasted.stderr));
    assert_eq!(manifest(&out)["units_total"], 12);
    assert_eq!(manifest(&out)["threads"], 1, "--threads 1 was kept");
}

#[test]
fn issue_13_the_rerun_hint_of_a_failed_unit_is_quoted_and_keeps_the_flags() {
    let work = tempdir();
    let dir = awkward_dir(work.path());
    // sigma = 1e300 rad/s overflows the navigator: those units fail.
    let sweep = smoke_with(
        &dir,
        "overflow's.toml",
        &[(SMOKE_SIGMAS, "sigma_rad_s = [1e-8, 1e300]")],
    );
    let out = dir.join("out");
    let o = fogcal_output([
        OsStr::new("run"),
        sweep.as_os_str(),
        OsStr::new("--out"),
        out.as_os_str(),
        OsStr::new("--quiet"),
        OsStr::new("--threads"),
        OsStr::new("1"),
    ]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let line = err
        .lines()
        .find_map(|l| l.trim().strip_prefix("rerun alone: "))
        .unwrap_or_else(|| panic!("no rerun hint in:\n{err}"))
        .to_string();
    assert!(
        line.contains("--threads 1") && line.contains("--resume --only sigma=1e300,seed=0"),
        "{line}"
    );
    // Pasted, it parses and reruns that unit (which fails again: exit 1, not 2).
    let pasted = bash_with_fogcal(&line);
    let perr = text(&pasted.stderr);
    assert_eq!(pasted.status.code(), Some(1), "{line}\n{perr}");
    assert!(perr.contains("units failed"), "{perr}");
}

// ---------------------------------------------------------------------------------------------
// Item 3: a closed stdout ends the output quietly

#[test]
fn issue_13_a_closed_stdout_is_not_a_panic() {
    let baseline = Path::new(ROOT).join("results/baseline");
    for args in [
        vec!["compare", p(&baseline), p(&baseline), "--json"],
        vec!["compare", p(&baseline), p(&baseline)],
        vec!["summary", p(&baseline)],
    ] {
        let o = with_closed_stdout(&args);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?} prints nothing more: {err}");
    }
}

#[test]
fn issue_13_all_printing_goes_through_the_output_module() {
    // A `println!` would panic on a closed stdout again: only app/output.rs writes. Unit-test
    // files (`tests.rs`) may report numbers: the test harness captures their stdout.
    let mut offenders = Vec::new();
    let mut stack = vec![Path::new(ROOT).join("src")];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap().flatten() {
            let path = e.path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension() == Some(OsStr::new("rs"))
                && !path.ends_with("app/output.rs")
                && !path.ends_with("tests.rs")
            {
                let src = std::fs::read_to_string(&path).unwrap();
                for (i, l) in src.lines().enumerate() {
                    let code = l.split("//").next().unwrap();
                    if ["println!(", "print!(", "eprintln!(", "eprint!("]
                        .iter()
                        .any(|m| code.contains(m))
                    {
                        offenders.push(format!("{}:{}: {l}", path.display(), i + 1));
                    }
                }
            }
        }
    }
    assert!(offenders.is_empty(), "{}", offenders.join("\n"));
}

// ---------------------------------------------------------------------------------------------
// Item 6: errors name the command that fixes them

#[test]
fn issue_13_a_deleted_table_names_the_command_that_rebuilds_it() {
    let work = tempdir();
    let out = work.path().join("run");
    run_sweep(Path::new(SMOKE), &out, &[]);
    std::fs::remove_file(out.join("estimates.parquet")).unwrap();
    let o = fogcal_output(["plot", p(&out), "--quiet"]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let want = format!("`fogcal run SWEEP --out {} --resume`", p(&out));
    assert!(err.contains(&want) && err.contains("rebuilds"), "{err}");
    assert!(!err.contains("give the output folder"), "{err}");
    // And it does.
    run_sweep(Path::new(SMOKE), &out, &["--resume"]);
    let o = fogcal_output(["plot", p(&out), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    // A damaged table names the step too.
    std::fs::write(out.join("summary.parquet"), b"not parquet").unwrap();
    let o = fogcal_output(["summary", p(&out)]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(&want), "{err}");
    assert!(!err.contains("rerun the step"), "{err}");
}

#[test]
fn issue_13_summary_of_an_unfinished_run_gives_the_resume_command() {
    let work = tempdir();
    let out = work.path().join("unfinished");
    // One unit only: checkpoints, no tables, no manifest (as after an interrupt).
    run_sweep(Path::new(SMOKE), &out, &["--only", "sigma=1e-7,seed=2"]);
    let o = fogcal_output(["summary", p(&out)]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("has not finished"), "{err}");
    assert!(
        err.contains(&format!("fogcal run SWEEP --out {} --resume", p(&out))),
        "{err}"
    );
    assert!(err.contains("\"smoke\""), "the sweep is named: {err}");
}

// ---------------------------------------------------------------------------------------------
// Item 7: --force leaves nothing stale

#[test]
fn issue_13_force_removes_the_documents_of_the_previous_run() {
    let work = tempdir();
    let out = work.path().join("run");
    run_sweep(Path::new(SMOKE), &out, &[]);
    for args in [
        vec!["plot", p(&out), "--quiet"],
        vec!["report", p(&out), "--quiet"],
    ] {
        let o = fogcal_output(&args);
        assert!(o.status.success(), "{args:?}: {}", text(&o.stderr));
    }
    let o = fogcal_output(["report", p(&out), "--quiet", "--format", "markdown"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    for doc in ["figures", "report.html", "report.md"] {
        assert!(out.join(doc).exists(), "{doc} was written");
    }
    std::fs::write(out.join("my notes.txt"), "mine").unwrap();
    let reseeded = smoke_with(
        work.path(),
        "reseeded.toml",
        &[("master_seed = 7", "master_seed = 8")],
    );
    run_sweep(&reseeded, &out, &["--force"]);
    for doc in ["figures", "report.html", "report.md"] {
        assert!(!out.join(doc).exists(), "{doc} of the old run is left");
    }
    assert_eq!(manifest(&out)["master_seed"], 8);
    assert_eq!(
        std::fs::read_to_string(out.join("my notes.txt")).unwrap(),
        "mine",
        "a file fogcal did not write stays"
    );
}

// ---------------------------------------------------------------------------------------------
// Item 8: bad numbers

#[test]
fn issue_13_a_non_positive_tolerance_is_refused() {
    for value in ["-1", "0", "nan", "inf"] {
        let o = fogcal_output(["verify", &format!("--tolerance-pct={value}")]);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{value}: {err}");
        assert!(
            err.contains("--tolerance-pct") && err.contains("> 0"),
            "{value}: {err}"
        );
    }
}

#[test]
fn issue_13_more_threads_than_cores_warn() {
    let cores = std::thread::available_parallelism().unwrap().get();
    let work = tempdir();
    let many = (cores + 1).to_string();
    let o = run_sweep(
        Path::new(SMOKE),
        &work.path().join("many"),
        &["--threads", &many],
    );
    let err = text(&o.stderr);
    assert!(
        err.contains(&format!(
            "warning: --threads {many} is more than the {cores} cores"
        )),
        "{err}"
    );
    let o = run_sweep(
        Path::new(SMOKE),
        &work.path().join("fits"),
        &["--threads", &cores.to_string()],
    );
    assert!(!text(&o.stderr).contains("warning"), "{}", text(&o.stderr));
}

// ---------------------------------------------------------------------------------------------
// Item 14: a folder that is not a run

#[test]
fn issue_13_a_non_empty_folder_that_is_not_a_run_is_named_as_such() {
    let work = tempdir();
    let out = work.path().join("notrun");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("thesis.tex"), "mine").unwrap();
    let o = fogcal_output(["run", SMOKE, "--out", p(&out), "--quiet"]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("is not empty") && err.contains("not the folder of a fogcal run"),
        "{err}"
    );
    assert!(
        !err.contains("--resume"),
        "there is no run to resume: {err}"
    );
    let names: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["thesis.tex"], "nothing was written");
}

/// Issue 18's notes: the rerun of a finished folder says that it only rewrote the tables, not
/// "0 IMU steps"; a fresh run says what it simulated.
#[test]
fn issue_18_a_rerun_of_a_finished_folder_says_the_tables_were_rewritten() {
    let work = tempdir();
    let out = work.path().join("run");
    let last_line = |extra: &[&str]| {
        let mut args = vec!["run", SMOKE, "--out", p(&out)];
        args.extend(extra);
        let o = fogcal_ok(args);
        text(&o.stderr)
            .lines()
            .last()
            .unwrap_or_default()
            .to_string()
    };
    let fresh = last_line(&[]);
    assert!(
        fresh.contains("IMU steps in") && !fresh.contains("resumed"),
        "{fresh}"
    );
    let rerun = last_line(&["--resume"]);
    assert!(
        rerun.contains("all resumed from checkpoints: tables rewritten in"),
        "{rerun}"
    );
    assert!(!rerun.contains("IMU steps"), "{rerun}");
}
