//! Issue 5 on a real Slurm: `fogcal slurm --submit` runs the smoke sweep as a job array and a
//! merge job that depends on it, and the merged tables equal a local unsharded run.
//!
//! Ignored by the ordinary test command, since it needs a running cluster. To run it:
//!
//! ```sh
//! scripts/slurm-local.sh start && source /tmp/fogcal-slurm/env
//! cargo nextest run --run-ignored only -E 'test(/^slurm::/)'
//! scripts/slurm-local.sh stop
//! ```
//!
//! (`.ci/run` does exactly this.) Jobs are awaited with `squeue` and their states read with
//! `scontrol -o show job` (sacct needs slurmdbd, which the local cluster does not run).

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use crate::support::{SMOKE, assert_same_tables, fogcal, manifest, tables, tempdir};

const TASKS: usize = 4;

fn output(cmd: &mut Command) -> String {
    let o = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    assert!(
        o.status.success(),
        "{cmd:?}: {}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn logs(out: &Path) -> String {
    let mut text = String::new();
    if let Ok(entries) = std::fs::read_dir(out.join("slurm/logs")) {
        for e in entries.flatten() {
            text += &format!(
                "--- {}\n{}\n",
                e.path().display(),
                std::fs::read_to_string(e.path()).unwrap_or_default()
            );
        }
    }
    text
}

/// `(ArrayTaskId or "-", JobState, ExitCode)` of every job line of `scontrol -o show job ID`.
fn job_states(id: &str) -> Vec<(String, String, String)> {
    output(Command::new("scontrol").args(["-o", "show", "job", id]))
        .lines()
        .map(|line| {
            let field = |key: &str| {
                line.split_whitespace()
                    .find_map(|w| w.strip_prefix(key))
                    .unwrap_or("-")
                    .to_string()
            };
            (
                field("ArrayTaskId="),
                field("JobState="),
                field("ExitCode="),
            )
        })
        .collect()
}

#[test]
#[ignore = "needs a running Slurm cluster: scripts/slurm-local.sh start, source /tmp/fogcal-slurm/env, then cargo nextest run --run-ignored only -E 'test(/^slurm::/)'"]
fn issue5_slurm_job_array_and_merge_job_equal_a_local_run() {
    let started = Instant::now();
    assert!(
        std::env::var_os("SLURM_CONF").is_some(),
        "SLURM_CONF is not set: start a cluster with scripts/slurm-local.sh start and `source /tmp/fogcal-slurm/env` (or point SLURM_CONF at your cluster's slurm.conf)"
    );
    let work = tempdir();
    let local = work.path().join("local");
    output(
        fogcal()
            .args(["run", SMOKE, "--quiet", "--out"])
            .arg(&local),
    );

    let out = work.path().join("cluster");
    let submitted = output(
        fogcal()
            .args(["slurm", SMOKE, "--array", &TASKS.to_string()])
            .args(["--cpus-per-task", "1", "--time", "00:10:00", "--submit"])
            .arg("--out")
            .arg(&out),
    );
    let id = |key: &str| {
        submitted
            .lines()
            .find_map(|l| l.strip_prefix(key))
            .unwrap_or_else(|| panic!("no {key} in fogcal slurm's output:\n{submitted}"))
            .to_string()
    };
    let (array, merge) = (id("array_job_id="), id("merge_job_id="));

    // Wait until neither job is queued or running.
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        let queued = output(
            Command::new("squeue")
                .args(["-h", "-o", "%i %T", "-j"])
                .arg(format!("{array},{merge}")),
        );
        if queued.trim().is_empty() {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "jobs still queued after 300 s:\n{queued}\n{}",
            logs(&out)
        );
        std::thread::sleep(Duration::from_millis(500));
    }
    let tasks = job_states(&array);
    assert_eq!(tasks.len(), TASKS, "array tasks: {tasks:?}");
    for (task, state, code) in &tasks {
        assert_eq!(
            (state.as_str(), code.as_str()),
            ("COMPLETED", "0:0"),
            "array task {task}\n{}",
            logs(&out)
        );
    }
    let merged = job_states(&merge);
    assert_eq!(
        merged
            .iter()
            .map(|(_, s, c)| (s.as_str(), c.as_str()))
            .collect::<Vec<_>>(),
        [("COMPLETED", "0:0")],
        "merge job\n{}",
        logs(&out)
    );

    assert_same_tables(
        &tables(&out),
        &tables(&local),
        "the Slurm run vs the local run",
    );
    // The merged manifest records the array's tasks.
    let m = manifest(&out);
    assert_eq!(m["shards"]["count"], TASKS);
    let mut task_ids: Vec<String> = m["shards"]["shards"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            assert_eq!(s["slurm_array_job_id"], array.as_str());
            s["slurm_array_task_id"].as_str().unwrap().to_string()
        })
        .collect();
    task_ids.sort();
    assert_eq!(task_ids, ["0", "1", "2", "3"]);
    eprintln!(
        "issue5 slurm: job array {array} ({TASKS} tasks) and merge job {merge} done; the test took {:.1} s",
        started.elapsed().as_secs_f64()
    );
}
