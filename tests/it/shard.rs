//! Issue 5: `fogcal run --shard`, `fogcal merge` and `fogcal slurm`'s scripts end to end, without
//! Slurm (the `slurm` module runs them on a real cluster).
//!
//! The sweep is `sweeps/smoke.toml` (3 noise levels x 4 seeds = 12 units) with a shorter
//! autonomous run, so each shard takes a fraction of a second in the dev build.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use fogcal::store::tables::read_runs;

use crate::support::{
    SMOKE_SIGMAS, assert_ok, assert_same_tables, checkpointed_units, checkpoints, fogcal,
    fogcal_output, manifest, run_sweep, smoke_with, tables, tempdir, text,
};

/// The smoke sweep at a 60 s autonomous run (and other `edits`), written to `dir/file`.
fn sweep(dir: &Path, file: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut all = vec![("autonomous_s = 120.0", "autonomous_s = 60.0")];
    all.extend_from_slice(edits);
    smoke_with(dir, file, &all)
}

/// `fogcal run SWEEP --shard SHARD --out OUT --quiet`, which must succeed.
fn run_shard(sweep: &Path, out: &Path, shard: &str) -> Output {
    run_sweep(sweep, out, &["--shard", shard])
}

/// Runs shards 0..n of `sweep` into `out` as concurrent processes.
fn run_shards_concurrently(sweep: &Path, out: &Path, n: usize) {
    let children: Vec<_> = (0..n)
        .map(|i| {
            fogcal()
                .arg("run")
                .arg(sweep)
                .args(["--shard", &format!("{i}/{n}"), "--quiet", "--threads", "1"])
                .arg("--out")
                .arg(out)
                .stderr(std::process::Stdio::piped())
                .spawn()
                .expect("fogcal starts")
        })
        .collect();
    for (i, c) in children.into_iter().enumerate() {
        assert_ok(
            c.wait_with_output().unwrap(),
            &format!("concurrent shard {i}/{n}"),
        );
    }
}

fn merge(dir: &Path) -> Output {
    fogcal_output([OsStr::new("merge"), dir.as_os_str()])
}

const OUTPUTS: [&str; 4] = [
    "runs.parquet",
    "estimates.parquet",
    "summary.parquet",
    "manifest.json",
];

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let target = to.join(e.file_name());
        if e.path().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}

#[test]
fn issue5_shards_for_1_2_3_7_merge_to_exactly_the_unsharded_tables() {
    let work = tempdir();
    let sweep = sweep(work.path(), "smoke.toml", &[]);
    let single = work.path().join("single");
    run_sweep(&sweep, &single, &[]);
    let expected = tables(&single);
    let single_manifest = manifest(&single);
    for n in [1usize, 2, 3, 7] {
        let out = work.path().join(format!("n{n}"));
        // All shards at once into one --out folder: the locks are per shard.
        run_shards_concurrently(&sweep, &out, n);
        for name in OUTPUTS {
            assert!(
                !out.join(name).exists(),
                "N = {n}: {name} exists before the merge"
            );
        }
        let o = assert_ok(merge(&out), &format!("merge of {n} shards"));
        assert!(text(&o.stderr).contains(&format!("{n} shards, 12 units")));
        assert_same_tables(&tables(&out), &expected, &format!("N = {n}"));

        // The merged manifest has every field of a single run's, and the shards.
        let m = manifest(&out);
        for key in single_manifest.as_object().unwrap().keys() {
            assert!(m.get(key).is_some(), "N = {n}: manifest lacks {key}");
        }
        for key in [
            "units_total",
            "tasks_total",
            "tasks_run",
            "steps_simulated",
            "units_run",
        ] {
            assert_eq!(m[key], single_manifest[key], "N = {n}: {key}");
        }
        assert_eq!(m["config_hash"], single_manifest["config_hash"]);
        assert_eq!(m["shards"]["count"], n);
        let records = m["shards"]["shards"].as_array().unwrap();
        let mut next = 0;
        for (i, r) in records.iter().enumerate() {
            assert_eq!(r["index"], i);
            assert_eq!(
                r["unit_start"], next,
                "N = {n}: shard {i} is not contiguous"
            );
            next = r["unit_end"].as_u64().unwrap();
            let size = next - r["unit_start"].as_u64().unwrap();
            assert!(
                size == 12 / n as u64 || size == 12 / n as u64 + 1,
                "size {size}"
            );
        }
        assert_eq!(next, 12);
    }

    // A complete shard is skipped, with a message, and left as it was.
    let out = work.path().join("n3");
    let shard_json = out.join("shards/1-of-3/shard.json");
    let before = std::fs::read(&shard_json).unwrap();
    let o = run_shard(&sweep, &out, "1/3");
    assert!(
        text(&o.stderr).contains("shard 1/3 of sweep \"smoke\" is already complete"),
        "{}",
        text(&o.stderr)
    );
    assert_eq!(std::fs::read(&shard_json).unwrap(), before);
    // An interrupted shard (here: a checkpoint batch damaged, shard.json gone) resumes.
    std::fs::remove_file(&shard_json).unwrap();
    let shard_dir = out.join("shards/1-of-3");
    let batches = checkpoints(&shard_dir);
    let kept = checkpointed_units(&shard_dir) - batches[0].units.len();
    let bytes = std::fs::read(&batches[0].file).unwrap();
    std::fs::write(&batches[0].file, &bytes[..bytes.len() / 3]).unwrap();
    let o = assert_ok(
        fogcal_output([
            OsStr::new("run"),
            sweep.as_os_str(),
            OsStr::new("--shard"),
            OsStr::new("1/3"),
            OsStr::new("--out"),
            out.as_os_str(),
            OsStr::new("--resume"),
        ]),
        "resumed shard",
    );
    let resumed = match kept {
        0 => "resumed from checkpoints".to_string(),
        1 => "1 unit resumed from checkpoints".to_string(),
        n => format!("{n} units resumed from checkpoints"),
    };
    assert_eq!(
        text(&o.stderr).contains(&resumed),
        kept > 0,
        "{}",
        text(&o.stderr)
    );
    assert!(
        text(&o.stderr).contains("is damaged ("),
        "{}",
        text(&o.stderr)
    );
    assert_ok(merge(&out), "merge after the resumed shard");
    assert_same_tables(&tables(&out), &expected, "resumed shard");
}

/// Asserts that `fogcal merge dir` fails naming every `needle`, and leaves no table or
/// manifest in `dir`.
fn assert_refused(dir: &Path, needles: &[&str], what: &str) -> String {
    let o = merge(dir);
    let err = text(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{what}: merge should fail:\n{err}"
    );
    assert!(err.contains("nothing written"), "{what}: {err}");
    for n in needles {
        assert!(
            err.contains(n),
            "{what}: the error does not name {n:?}:\n{err}"
        );
    }
    for name in OUTPUTS {
        assert!(!dir.join(name).exists(), "{what}: {name} was written");
    }
    let left: Vec<_> = std::fs::read_dir(dir.join("shards"))
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(left.is_empty(), "{what}: staging files left: {left:?}");
    err
}

#[test]
fn issue5_merge_refuses_missing_foreign_duplicated_and_corrupt_shards_and_writes_nothing() {
    let work = tempdir();
    let sweep_a = sweep(work.path(), "a.toml", &[]);
    let sweep_b = sweep(
        work.path(),
        "b.toml",
        &[("master_seed = 7", "master_seed = 8")],
    );
    let base = work.path().join("base");
    for i in 0..3 {
        run_shard(&sweep_a, &base, &format!("{i}/3"));
    }
    let other_n = work.path().join("other-n");
    run_shard(&sweep_a, &other_n, "0/2");
    let other_cfg = work.path().join("other-cfg");
    run_shard(&sweep_b, &other_cfg, "2/3");
    let case = |name: &str| {
        let dir = work.path().join(name);
        copy_dir(&base, &dir);
        dir
    };
    let mut messages = Vec::new();

    let dir = case("missing");
    std::fs::remove_dir_all(dir.join("shards/1-of-3")).unwrap();
    messages.push(assert_refused(
        &dir,
        &["shards/1-of-3: missing"],
        "missing shard",
    ));

    let dir = case("extra-n");
    copy_dir(&other_n.join("shards/0-of-2"), &dir.join("shards/0-of-2"));
    messages.push(assert_refused(
        &dir,
        &["shards/0-of-2: foreign: the same sweep split into 2 shards, not 3"],
        "extra shard of another N",
    ));

    let dir = case("foreign");
    std::fs::remove_dir_all(dir.join("shards/2-of-3")).unwrap();
    copy_dir(&other_cfg.join("shards/2-of-3"), &dir.join("shards/2-of-3"));
    messages.push(assert_refused(
        &dir,
        &[
            "shards/2-of-3: foreign: a run of another configuration",
            "shards/2-of-3: missing",
        ],
        "foreign shard",
    ));

    let dir = case("duplicated");
    copy_dir(&dir.join("shards/1-of-3"), &dir.join("shards/1-of-3.bak"));
    messages.push(assert_refused(
        &dir,
        &["shards/1-of-3.bak: duplicated: its shard.json is that of shard 1-of-3"],
        "duplicated shard",
    ));

    let dir = case("corrupt-table");
    let est = dir.join("shards/2-of-3/estimates.parquet");
    let mut bytes = std::fs::read(&est).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x40;
    std::fs::write(&est, bytes).unwrap();
    messages.push(assert_refused(
        &dir,
        &["shards/2-of-3: corrupt: estimates.parquet has changed since the shard finished"],
        "corrupt table",
    ));

    let dir = case("corrupt-manifest");
    let sj = dir.join("shards/0-of-3/shard.json");
    let bytes = std::fs::read(&sj).unwrap();
    std::fs::write(&sj, &bytes[..bytes.len() / 2]).unwrap();
    messages.push(assert_refused(
        &dir,
        &["shards/0-of-3: corrupt: ", "shard.json is not valid"],
        "truncated shard.json",
    ));

    let dir = case("incomplete");
    std::fs::remove_file(dir.join("shards/1-of-3/shard.json")).unwrap();
    messages.push(assert_refused(
        &dir,
        &["shards/1-of-3: incomplete (no shard.json)"],
        "incomplete shard",
    ));

    // Several problems at once: every one is named.
    let dir = case("several");
    std::fs::remove_dir_all(dir.join("shards/2-of-3")).unwrap();
    copy_dir(&dir.join("shards/1-of-3"), &dir.join("shards/1-of-3.bak"));
    copy_dir(&other_n.join("shards/0-of-2"), &dir.join("shards/0-of-2"));
    messages.push(assert_refused(
        &dir,
        &[
            "3 problems",
            "shards/2-of-3: missing",
            "shards/1-of-3.bak: duplicated",
            "shards/0-of-2: foreign",
        ],
        "several problems",
    ));

    // As many complete shards of one sharding as of another: neither is chosen.
    let dir = case("mixed");
    std::fs::remove_dir_all(dir.join("shards/0-of-3")).unwrap();
    std::fs::remove_dir_all(dir.join("shards/2-of-3")).unwrap();
    copy_dir(&other_n.join("shards/0-of-2"), &dir.join("shards/0-of-2"));
    messages.push(assert_refused(
        &dir,
        &[
            "mixed: complete shards of 2 different sweeps or shardings",
            "in 2 shards: 0-of-2",
            "in 3 shards: 1-of-3",
        ],
        "mixed shardings",
    ));

    // The untouched set merges.
    assert_ok(merge(&base), "merge of the complete set");
    for m in messages {
        eprintln!("{m}");
    }
}

#[test]
fn issue5_shard_slurm_without_a_valid_array_environment_is_an_error() {
    let work = tempdir();
    let sweep = sweep(work.path(), "smoke.toml", &[]);
    let out = work.path().join("out");
    type Case<'a> = (&'a str, &'a [(&'a str, &'a str)], &'a str);
    let cases: [Case; 6] = [
        ("slurm", &[], "SLURM_ARRAY_TASK_ID is not set"),
        (
            "slurm",
            &[("SLURM_ARRAY_TASK_ID", "1")],
            "SLURM_ARRAY_TASK_COUNT is not",
        ),
        (
            "slurm",
            &[
                ("SLURM_ARRAY_TASK_ID", "one"),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
            ],
            "SLURM_ARRAY_TASK_ID = \"one\" is not a whole number",
        ),
        (
            "slurm",
            &[
                ("SLURM_ARRAY_TASK_ID", "4"),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_MAX", "6"),
            ],
            "not one contiguous range",
        ),
        (
            "slurm/3",
            &[("SLURM_ARRAY_TASK_ID", "3")],
            "is not a shard index (0 to 2)",
        ),
        ("13/13", &[], "shard index 13 is out of range for 13 shards"),
    ];
    for (spec, vars, expected) in cases {
        let o = fogcal()
            .arg("run")
            .arg(&sweep)
            .args(["--shard", spec, "--quiet", "--out"])
            .arg(&out)
            .envs(vars.iter().copied())
            .output()
            .unwrap();
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{spec} {vars:?}: {err}");
        assert!(err.contains(expected), "{spec} {vars:?}: {err}");
        assert!(
            !out.exists(),
            "{spec} {vars:?}: the output folder was created"
        );
    }
    // More shards than units.
    let o = fogcal_output([
        OsStr::new("run"),
        sweep.as_os_str(),
        OsStr::new("--shard"),
        OsStr::new("0/13"),
        OsStr::new("--out"),
        out.as_os_str(),
    ]);
    assert!(
        text(&o.stderr).contains("has 12 units, fewer than 13 shards"),
        "{}",
        text(&o.stderr)
    );
    assert!(!out.exists());
    // A valid array task (an array from 1, as `--array=1-3` numbers it) runs its shard.
    let o = fogcal()
        .arg("run")
        .arg(&sweep)
        .args(["--shard", "slurm", "--quiet", "--out"])
        .arg(&out)
        .envs([
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "3"),
        ])
        .output()
        .unwrap();
    assert_ok(o, "--shard slurm in an array from 1");
    assert!(out.join("shards/2-of-3/shard.json").exists());
}

#[test]
fn issue5_slurm_scripts_run_the_shards_and_the_merge_without_slurm() {
    let work = tempdir();
    let sweep = sweep(work.path(), "smoke.toml", &[]);
    let single = work.path().join("single");
    run_sweep(&sweep, &single, &[]);
    let out = work.path().join("cluster");
    let o = assert_ok(
        fogcal_output([
            OsStr::new("slurm"),
            sweep.as_os_str(),
            OsStr::new("--array"),
            OsStr::new("3"),
            OsStr::new("--cpus-per-task"),
            OsStr::new("1"),
            OsStr::new("--time"),
            OsStr::new("00:05:00"),
            OsStr::new("--out"),
            out.as_os_str(),
        ]),
        "fogcal slurm",
    );
    assert!(text(&o.stderr).contains("sbatch --parsable"));
    let array = out.join("slurm/array.sbatch");
    let merge_script = out.join("slurm/merge.sbatch");
    let script = std::fs::read_to_string(&array).unwrap();
    assert!(script.contains("#SBATCH --array=0-2\n"), "{script}");
    assert!(script.contains("#SBATCH --time=00:05:00\n"), "{script}");
    assert!(script.contains(env!("CARGO_BIN_EXE_fogcal")), "{script}");
    // Run the array's tasks and then the merge job as Slurm would, with its variables.
    let task = |id: &str, count: &str, min: &str, max: &str| {
        let o = Command::new("bash")
            .arg(&array)
            .envs([
                ("SLURM_ARRAY_TASK_ID", id),
                ("SLURM_ARRAY_TASK_COUNT", count),
                ("SLURM_ARRAY_TASK_MIN", min),
                ("SLURM_ARRAY_TASK_MAX", max),
                ("SLURM_CPUS_PER_TASK", "1"),
            ])
            .output()
            .unwrap();
        assert_ok(o, &format!("array task {id}"))
    };
    for id in ["0", "1", "2"] {
        task(id, "3", "0", "2");
    }
    assert_ok(
        Command::new("bash").arg(&merge_script).output().unwrap(),
        "merge job",
    );
    assert_same_tables(&tables(&out), &tables(&single), "slurm scripts");
    // A rerun of task 1 alone (sbatch --array=1): the same shard, complete, so skipped.
    let o = task("1", "1", "1", "1");
    assert!(
        text(&o.stderr).contains("shard 1/3 of sweep \"smoke\" is already complete"),
        "{}",
        text(&o.stderr)
    );
    // --array beyond the number of units is refused.
    let o = fogcal_output([
        OsStr::new("slurm"),
        sweep.as_os_str(),
        OsStr::new("--array"),
        OsStr::new("13"),
        OsStr::new("--out"),
        work.path().join("x").as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("has 12 units, so use 1 to 12 array tasks"));
}

#[test]
fn issue5_failed_units_of_shards_are_left_out_of_the_merge_as_in_an_unsharded_run() {
    // sigma = 1e300 rad/s overflows the navigator: its 4 units fail, in both shards of 2.
    let work = tempdir();
    let sweep = sweep(
        work.path(),
        "overflow.toml",
        &[(SMOKE_SIGMAS, "sigma_rad_s = [1e-8, 1e300, 1e-7]")],
    );
    let single = work.path().join("single");
    let o = fogcal_output([
        OsStr::new("run"),
        sweep.as_os_str(),
        OsStr::new("--out"),
        single.as_os_str(),
        OsStr::new("--quiet"),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    // In 3 shards, shard 1 holds only failing units: its tables have no rows, and it merges.
    let out3 = work.path().join("sharded-3");
    for i in 0..3 {
        let o = fogcal_output([
            OsStr::new("run"),
            sweep.as_os_str(),
            OsStr::new("--shard"),
            OsStr::new(&format!("{i}/3")),
            OsStr::new("--out"),
            out3.as_os_str(),
            OsStr::new("--quiet"),
        ]);
        let expected = if i == 1 { 1 } else { 0 };
        assert_eq!(
            o.status.code(),
            Some(expected),
            "shard {i}/3: {}",
            text(&o.stderr)
        );
    }
    assert!(
        read_runs(&out3.join("shards/1-of-3/runs.parquet"))
            .unwrap()
            .is_empty()
    );
    assert_eq!(merge(&out3).status.code(), Some(1));
    assert_same_tables(
        &tables(&out3),
        &tables(&single),
        "a shard of failed units only",
    );

    let out = work.path().join("sharded");
    for i in 0..2 {
        let o = fogcal_output([
            OsStr::new("run"),
            sweep.as_os_str(),
            OsStr::new("--shard"),
            OsStr::new(&format!("{i}/2")),
            OsStr::new("--out"),
            out.as_os_str(),
            OsStr::new("--quiet"),
        ]);
        assert_eq!(o.status.code(), Some(1), "shard {i}: {}", text(&o.stderr));
    }
    let o = merge(&out);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("4 units failed") && err.contains("sigma=1e300,seed=0"),
        "{err}"
    );
    assert_same_tables(&tables(&out), &tables(&single), "failed units");
    let (m, s) = (manifest(&out), manifest(&single));
    assert_eq!(m["units_failed"], 4);
    // The same units (the manifest's order and error texts follow the scheduling; merge sorts).
    let keys = |m: &serde_json::Value| -> Vec<String> {
        m["failed_units"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["only"].as_str().unwrap().to_string())
            .collect()
    };
    let mut expected = keys(&s);
    expected.sort_by_key(|k| k.rsplit('=').next().unwrap().parse::<u32>().unwrap());
    assert_eq!(keys(&m), expected);
    // A shard with failed units is not skipped: a rerun retries them (and they fail again).
    let o = fogcal_output([
        OsStr::new("run"),
        sweep.as_os_str(),
        OsStr::new("--shard"),
        OsStr::new("1/2"),
        OsStr::new("--out"),
        out.as_os_str(),
        OsStr::new("--resume"),
        OsStr::new("--quiet"),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    assert!(!text(&o.stderr).contains("already complete"));
}
