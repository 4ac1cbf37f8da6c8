//! Issue 13: rough edges a new user met, end to end on the binary: `--force` and stale
//! documents, and a folder that is not a run.
//!
//! The sweeps are `sweeps/smoke.toml` (12 units, under a second in the dev build) and edits of
//! it; the compare items are in `compare.rs`.

use std::path::Path;

use crate::support::{SMOKE, fogcal_output, manifest, p, run_sweep, smoke_with, tempdir, text};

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
