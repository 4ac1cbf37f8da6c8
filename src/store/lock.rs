//! The lock of an output folder: one run (or merge) writes into a folder at a time, also when the
//! folder is shared by the machines of a cluster.
//!
//! `fogcal.lock` holds its owner as JSON, `{"host": ..., "pid": ..., "acquired": <RFC 3339>}`.
//! It is created complete (written under a temporary name and hard-linked to `fogcal.lock`, which
//! fails when a lock exists, also on NFS), and its holder refreshes its modification time every
//! [`REFRESH_EVERY`] from a background thread for as long as it holds it.
//!
//! An existing lock is taken over only when its owner is provably gone:
//! - its host is this host and its process no longer exists (a killed run), or
//! - it has not been refreshed for [`STALE_AFTER`] (5 minutes, sixty refreshes missed: a crashed
//!   node, or a process that is frozen), whatever its host.
//!
//! A lock of another host that is refreshed is never taken over: this host cannot see that
//! host's processes. Locks of older fogcal versions hold only a pid; they are read as this
//! host's. The modification time is compared with this host's clock, so clocks of the hosts
//! sharing a folder must agree to well within [`STALE_AFTER`].

use std::fs::OpenOptions;
use std::io::{ErrorKind, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, SystemTime};

use serde::{Deserialize, Serialize};

use crate::store::error::StoreError;
use crate::store::run_dir::RunDir;

/// How often the holder of a lock refreshes its modification time.
pub const REFRESH_EVERY: Duration = Duration::from_secs(5);

/// A lock not refreshed for this long is abandoned (its holder crashed with its host, or is
/// frozen) and is taken over, whatever its host.
pub const STALE_AFTER: Duration = Duration::from_secs(300);

/// Who holds a lock.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LockOwner {
    /// The host name of the holder.
    pub host: String,
    /// Its process id on that host.
    pub pid: u32,
}

impl LockOwner {
    /// This process, on the host named `host` (resolved by the caller).
    pub fn this_process(host: impl Into<String>) -> Self {
        Self {
            host: host.into(),
            pid: std::process::id(),
        }
    }
}

/// The content of `fogcal.lock`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
struct LockFile {
    #[serde(flatten)]
    owner: LockOwner,
    acquired: String,
}

/// The timing rules of a lock: [`REFRESH_EVERY`] and [`STALE_AFTER`]; other values for tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LockTiming {
    /// How often the holder refreshes the lock.
    pub refresh_every: Duration,
    /// How long an unrefreshed lock is respected.
    pub stale_after: Duration,
}

impl Default for LockTiming {
    fn default() -> Self {
        Self {
            refresh_every: REFRESH_EVERY,
            stale_after: STALE_AFTER,
        }
    }
}

/// Why an existing lock was taken over, for the caller to tell the user.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Takeover {
    /// Its owner was a process of this host that no longer exists.
    DeadProcess {
        /// The lock file.
        path: PathBuf,
        /// Its owner.
        owner: LockOwner,
    },
    /// It had not been refreshed for `age` (at least [`LockTiming::stale_after`]).
    Unrefreshed {
        /// The lock file.
        path: PathBuf,
        /// Its owner, if the file could be read.
        owner: Option<LockOwner>,
        /// Time since its last refresh.
        age: Duration,
    },
}

impl std::fmt::Display for Takeover {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::DeadProcess { path, owner } => write!(
                f,
                "taking over the stale lock {} of a run that no longer exists (pid {} on this host {})",
                path.display(),
                owner.pid,
                owner.host
            ),
            Self::Unrefreshed { path, owner, age } => write!(
                f,
                "taking over the stale lock {} of {}: not refreshed for {} s (a holder refreshes it every {} s)",
                path.display(),
                owner
                    .as_ref()
                    .map_or("an unknown run".to_string(), |o| format!(
                        "pid {} on host {}",
                        o.pid, o.host
                    )),
                age.as_secs(),
                REFRESH_EVERY.as_secs()
            ),
        }
    }
}

/// What is to be done with an existing lock.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Verdict {
    /// Its owner may be writing: refuse.
    Held,
    /// Its owner is gone: take it over.
    Gone(Takeover),
}

/// The rules of the module doc, for a lock of `holder` (None: unreadable) last refreshed `age`
/// ago; `process_gone` tells whether a pid of this host has exited.
fn judge(
    path: &Path,
    holder: Option<&LockOwner>,
    age: Duration,
    me: &LockOwner,
    timing: LockTiming,
    process_gone: impl Fn(u32) -> bool,
) -> Verdict {
    if age >= timing.stale_after {
        return Verdict::Gone(Takeover::Unrefreshed {
            path: path.to_path_buf(),
            owner: holder.cloned(),
            age,
        });
    }
    match holder {
        Some(o) if o.host == me.host && o.pid != me.pid && process_gone(o.pid) => {
            Verdict::Gone(Takeover::DeadProcess {
                path: path.to_path_buf(),
                owner: o.clone(),
            })
        }
        _ => Verdict::Held,
    }
}

/// Whether process `pid` of this host has provably exited: Linux's `/proc` has no entry for
/// it. Without `/proc` nothing is proven (such locks go only when unrefreshed).
fn process_gone(pid: u32) -> bool {
    Path::new("/proc/self").exists() && !Path::new(&format!("/proc/{pid}")).exists()
}

/// The owner named by a lock file's text: JSON, or a bare pid (older fogcal: this host's).
fn parse_owner(text: &str, me: &LockOwner) -> Option<LockOwner> {
    if let Ok(file) = serde_json::from_str::<LockFile>(text) {
        return Some(file.owner);
    }
    text.trim().parse::<u32>().ok().map(|pid| LockOwner {
        host: me.host.clone(),
        pid,
    })
}

/// An existing lock as found: its text and the time since its last refresh.
struct Found {
    text: Option<String>,
    age: Duration,
}

fn inspect(path: &Path) -> Option<Found> {
    let modified = std::fs::metadata(path).ok()?.modified().ok()?;
    let age = SystemTime::now()
        .duration_since(modified)
        .unwrap_or(Duration::ZERO);
    Some(Found {
        text: std::fs::read_to_string(path).ok(),
        age,
    })
}

/// Exclusive use of an output folder for the lifetime of a run or merge: refreshed while held,
/// released (removed, if still this holder's) on drop.
#[derive(Debug)]
pub struct RunLock {
    path: PathBuf,
    text: String,
    stop: Option<mpsc::Sender<()>>,
    refresher: Option<JoinHandle<()>>,
    taken_over: Option<Takeover>,
}

impl RunLock {
    /// Takes the lock of `dir` (created if needed) for `me`, with the documented timing.
    pub fn acquire(dir: &RunDir, me: &LockOwner) -> Result<Self, StoreError> {
        Self::acquire_with(dir, me, LockTiming::default())
    }

    /// [`RunLock::acquire`] with other timing rules.
    pub fn acquire_with(
        dir: &RunDir,
        me: &LockOwner,
        timing: LockTiming,
    ) -> Result<Self, StoreError> {
        std::fs::create_dir_all(dir.root()).map_err(StoreError::io("create", dir.root()))?;
        let path = dir.lock();
        let text = serde_json::to_string(&LockFile {
            owner: me.clone(),
            acquired: humantime::format_rfc3339_millis(SystemTime::now()).to_string(),
        })
        .expect("a lock serialises")
            + "\n";
        let mut taken_over = None;
        for _ in 0..3 {
            if create_complete(&path, &text)? {
                let mut lock = Self::held(path, text, timing);
                lock.taken_over = taken_over;
                return Ok(lock);
            }
            let Some(found) = inspect(&path) else {
                continue; // released meanwhile
            };
            let holder = found.text.as_deref().and_then(|t| parse_owner(t, me));
            match judge(&path, holder.as_ref(), found.age, me, timing, process_gone) {
                Verdict::Held => {
                    return Err(StoreError::Locked {
                        dir: dir.root().to_path_buf(),
                        owner: holder,
                        refreshed_s_ago: found.age.as_secs(),
                        stale_after_s: timing.stale_after.as_secs(),
                    });
                }
                Verdict::Gone(why) => {
                    // Only the lock that was judged: a run that took it over meanwhile keeps it.
                    if std::fs::read_to_string(&path).ok() == found.text {
                        let _ = std::fs::remove_file(&path);
                    }
                    taken_over = Some(why);
                }
            }
        }
        Err(StoreError::LockContended { path })
    }

    fn held(path: PathBuf, text: String, timing: LockTiming) -> Self {
        let (stop, stopped) = mpsc::channel::<()>();
        let refreshed = path.clone();
        let refresher = std::thread::Builder::new()
            .name("fogcal-lock".into())
            .spawn(move || {
                while let Err(mpsc::RecvTimeoutError::Timeout) =
                    stopped.recv_timeout(timing.refresh_every)
                {
                    refresh(&refreshed);
                }
            })
            .ok();
        Self {
            path,
            text,
            stop: Some(stop),
            refresher,
            taken_over: None,
        }
    }

    /// The stale lock this lock replaced, if any.
    pub fn taken_over(&self) -> Option<&Takeover> {
        self.taken_over.as_ref()
    }
}

/// Sets the lock's modification time to now (not recreating a lock that is gone).
fn refresh(path: &Path) {
    if let Ok(file) = OpenOptions::new().write(true).open(path) {
        let _ = file.set_modified(SystemTime::now());
    }
}

/// Creates `path` holding `text`, complete, unless it exists: `Ok(false)` then.
fn create_complete(path: &Path, text: &str) -> Result<bool, StoreError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    // A temporary file's name as `write_atomic` makes them, so that a killed run's is removed.
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let tmp = dir.join(format!(
        ".{}.tmp-{}-lock{}",
        crate::store::run_dir::LOCK,
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::write(&tmp, text).map_err(StoreError::io("write", &tmp))?;
    let linked = std::fs::hard_link(&tmp, path);
    let _ = std::fs::remove_file(&tmp);
    match linked {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == ErrorKind::AlreadyExists => Ok(false),
        // A file system without hard links: create it in place (a crash can leave it empty).
        Err(_) => match OpenOptions::new().write(true).create_new(true).open(path) {
            Ok(mut f) => {
                f.write_all(text.as_bytes())
                    .map_err(StoreError::io("write", path))?;
                Ok(true)
            }
            Err(e) if e.kind() == ErrorKind::AlreadyExists => Ok(false),
            Err(e) => Err(StoreError::io("create", path)(e)),
        },
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(t) = self.refresher.take() {
            let _ = t.join();
        }
        // A lock that was taken over (this run froze past STALE_AFTER) is the new holder's.
        if std::fs::read_to_string(&self.path).ok().as_deref() == Some(self.text.as_str()) {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn me() -> LockOwner {
        LockOwner::this_process("here")
    }

    fn write_lock(dir: &RunDir, owner: &LockOwner, age: Duration) {
        std::fs::create_dir_all(dir.root()).unwrap();
        let text = serde_json::to_string(&LockFile {
            owner: owner.clone(),
            acquired: "2025-01-01T00:00:00.000Z".into(),
        })
        .unwrap();
        std::fs::write(dir.lock(), text).unwrap();
        set_age(&dir.lock(), age);
    }

    fn set_age(path: &Path, age: Duration) {
        let f = OpenOptions::new().write(true).open(path).unwrap();
        f.set_modified(SystemTime::now() - age).unwrap();
    }

    fn other_host() -> LockOwner {
        // A pid that exists here (this process): it must not matter for another host.
        LockOwner {
            host: "node-17".into(),
            pid: std::process::id(),
        }
    }

    /// A pid of this host that no longer exists: a child that has exited and been reaped.
    fn dead_pid() -> u32 {
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        pid
    }

    #[test]
    fn a_fresh_lock_of_another_host_is_refused_naming_host_and_pid() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::new(tmp.path().join("out"));
        // Another host's pid is never checked here, dead or alive.
        for pid in [std::process::id(), dead_pid()] {
            let owner = LockOwner {
                pid,
                ..other_host()
            };
            write_lock(&dir, &owner, Duration::from_secs(60));
            let err = RunLock::acquire(&dir, &me()).unwrap_err();
            let text = err.to_string();
            assert!(
                text.contains(&format!("pid {pid} on host node-17")),
                "{text}"
            );
            assert!(text.contains("wait for it to finish"), "{text}");
            // Untouched.
            let still: LockFile =
                serde_json::from_str(&std::fs::read_to_string(dir.lock()).unwrap()).unwrap();
            assert_eq!(still.owner, owner);
        }
    }

    #[test]
    fn a_dead_pid_of_this_host_is_taken_over_and_the_lock_released_on_drop() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::new(tmp.path());
        let dead = LockOwner {
            host: "here".into(),
            pid: dead_pid(),
        };
        write_lock(&dir, &dead, Duration::ZERO);
        let lock = RunLock::acquire(&dir, &me()).unwrap();
        assert_eq!(
            lock.taken_over(),
            Some(&Takeover::DeadProcess {
                path: dir.lock(),
                owner: dead
            })
        );
        let held: LockFile =
            serde_json::from_str(&std::fs::read_to_string(dir.lock()).unwrap()).unwrap();
        assert_eq!(held.owner, me());
        drop(lock);
        assert!(!dir.lock().exists());
        // Nothing else is left in the folder (the temporary of the hard link).
        assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 0);
    }

    #[test]
    fn a_live_pid_of_this_host_is_refused_also_in_the_old_format() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::new(tmp.path());
        let parent = LockOwner {
            host: "here".into(),
            pid: std::os::unix::process::parent_id(),
        };
        write_lock(&dir, &parent, Duration::ZERO);
        let err = RunLock::acquire(&dir, &me()).unwrap_err().to_string();
        assert!(err.contains(&format!("pid {}", parent.pid)), "{err}");
        // A bare pid (fogcal before the host was recorded): this host's.
        std::fs::write(dir.lock(), format!("{}\n", parent.pid)).unwrap();
        assert!(RunLock::acquire(&dir, &me()).is_err());
        std::fs::write(dir.lock(), format!("{}\n", dead_pid())).unwrap();
        let lock = RunLock::acquire(&dir, &me()).unwrap();
        assert!(matches!(
            lock.taken_over(),
            Some(Takeover::DeadProcess { .. })
        ));
    }

    #[test]
    fn an_unrefreshed_lock_of_another_host_is_taken_over_after_the_documented_time() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::new(tmp.path());
        let owner = other_host();
        // Just under the documented time: still held.
        write_lock(&dir, &owner, STALE_AFTER - Duration::from_secs(10));
        assert!(RunLock::acquire(&dir, &me()).is_err());
        // Past it: taken over, whatever the pid.
        write_lock(&dir, &owner, STALE_AFTER + Duration::from_secs(1));
        let lock = RunLock::acquire(&dir, &me()).unwrap();
        match lock.taken_over() {
            Some(Takeover::Unrefreshed {
                owner: Some(o),
                age,
                ..
            }) => {
                assert_eq!(o, &owner);
                assert!(*age >= STALE_AFTER, "{age:?}");
            }
            other => panic!("{other:?}"),
        }
        let message = lock.taken_over().unwrap().to_string();
        assert!(
            message.contains("stale lock") && message.contains("node-17"),
            "{message}"
        );
        // An unreadable lock is judged by its age alone.
        drop(lock);
        std::fs::write(dir.lock(), "").unwrap();
        assert!(RunLock::acquire(&dir, &me()).is_err());
        set_age(&dir.lock(), STALE_AFTER);
        assert!(RunLock::acquire(&dir, &me()).is_ok());
    }

    #[test]
    fn the_holder_refreshes_its_lock() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::new(tmp.path());
        let timing = LockTiming {
            refresh_every: Duration::from_millis(20),
            stale_after: Duration::from_secs(2),
        };
        let lock = RunLock::acquire_with(&dir, &me(), timing).unwrap();
        set_age(&dir.lock(), Duration::from_secs(3600));
        std::thread::sleep(Duration::from_millis(300));
        let age = inspect(&dir.lock()).unwrap().age;
        assert!(age < Duration::from_secs(1), "not refreshed: {age:?}");
        // So another process of another host still finds it held.
        let other = LockOwner {
            host: "node-17".into(),
            pid: 1,
        };
        assert!(RunLock::acquire_with(&dir, &other, timing).is_err());
        drop(lock);
    }

    #[test]
    fn a_holder_whose_lock_was_taken_over_leaves_the_new_lock_alone() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::new(tmp.path());
        let first = RunLock::acquire(&dir, &me()).unwrap();
        // Another host took it over (the first holder froze past STALE_AFTER).
        write_lock(&dir, &other_host(), Duration::ZERO);
        drop(first);
        assert!(dir.lock().exists(), "the new holder's lock was removed");
    }

    #[test]
    fn the_rules() {
        let path = Path::new("/x/fogcal.lock");
        let t = LockTiming::default();
        let here = |pid| LockOwner {
            host: "here".into(),
            pid,
        };
        let gone = |pid: u32| pid == 7;
        let fresh = Duration::from_secs(1);
        assert_eq!(
            judge(path, Some(&here(8)), fresh, &me(), t, gone),
            Verdict::Held
        );
        assert!(matches!(
            judge(path, Some(&here(7)), fresh, &me(), t, gone),
            Verdict::Gone(Takeover::DeadProcess { .. })
        ));
        let there = LockOwner {
            host: "there".into(),
            pid: 7,
        };
        assert_eq!(
            judge(path, Some(&there), fresh, &me(), t, gone),
            Verdict::Held
        );
        assert!(matches!(
            judge(path, Some(&there), STALE_AFTER, &me(), t, gone),
            Verdict::Gone(Takeover::Unrefreshed { .. })
        ));
        assert_eq!(judge(path, None, fresh, &me(), t, gone), Verdict::Held);
    }
}
