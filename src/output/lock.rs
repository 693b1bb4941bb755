//! The lock of an output folder, `.stir.lock`: one stir run writes into a folder at a time.
//!
//! # Taking it
//! The lock file is opened (created when missing) and locked with an exclusive advisory lock
//! ([`std::fs::File::try_lock`], `flock` on Unix). The kernel gives that lock to one process
//! at a time and drops it when its holder ends, however it ends, so of two runs that try at
//! once exactly one gets it, a stale file is never removed from under a live holder, and a
//! killed run needs no clean-up. Holding it, a run checks that the path still names the file
//! it locked (a holder that is letting go removes the file first, then unlocks), judges what
//! the file says about an earlier holder ([`Holder`]) and writes itself in.
//!
//! # An earlier holder
//! A live stir run holds the advisory lock, so a run that gets it while the file names another
//! holder has found the record of a run that did not release it: killed, crashed, or on a
//! filesystem whose locks do not reach across hosts. The record is judged conservatively:
//! - empty or unreadable (a run killed while writing it): taken over;
//! - an earlier run of the same SLURM job (`SLURM_JOB_ID` equal, `SLURM_RESTART_COUNT`
//!   smaller): taken over, on any host, since SLURM ends a job before it requeues it;
//! - this host: taken over when its pid is not running; a running pid counts as live even when
//!   it is not stir (pids are reused; the message says to remove the file);
//! - another host: live, since local pids say nothing of it; the message names the host and
//!   says to remove the file once that run is known to be over (its node failed).
//!
//! On a filesystem without advisory locks (`try_lock` fails with an error, not with
//! `WouldBlock`: some Lustre mounts), the record alone is judged, and two runs taking over the
//! same stale record at the same instant can both proceed.

use std::fs::{self, File};
use std::io::{self, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use super::set::{OutputError, LOCK_FILE};

/// Attempts to take the lock while it changes hands under us (each a few system calls).
const ATTEMPTS: usize = 50;

/// The record a holder writes into the lock file (TOML): who it is, where, since when.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Holder {
    /// Process id.
    pub pid: u32,
    /// Host name; `None` in a lock of an older stir, which wrote the pid alone (this host).
    pub host: Option<String>,
    /// When it took the lock (Unix time, s).
    pub started: Option<u64>,
    /// `SLURM_JOB_ID` of the holder's job, under SLURM.
    pub slurm_job: Option<String>,
    /// `SLURM_RESTART_COUNT` of the holder's job (0 for its first run).
    pub slurm_restart: Option<u64>,
}

impl Holder {
    /// This process.
    pub fn me() -> Holder {
        let slurm_job = std::env::var("SLURM_JOB_ID")
            .ok()
            .filter(|s| !s.trim().is_empty());
        let slurm_restart = slurm_job.as_ref().map(|_| {
            std::env::var("SLURM_RESTART_COUNT")
                .ok()
                .and_then(|s| s.trim().parse().ok())
                .unwrap_or(0)
        });
        Holder {
            pid: std::process::id(),
            host: Some(hostname()),
            started: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .ok()
                .map(|d| d.as_secs()),
            slurm_job,
            slurm_restart,
        }
    }

    /// The record as written into the lock file.
    pub fn to_text(&self) -> String {
        let mut t = toml::Table::new();
        t.insert("pid".into(), toml::Value::Integer(i64::from(self.pid)));
        if let Some(h) = &self.host {
            t.insert("host".into(), h.clone().into());
        }
        if let Some(s) = self.started {
            t.insert(
                "started".into(),
                toml::Value::Integer(i64::try_from(s).unwrap_or(i64::MAX)),
            );
        }
        if let Some(j) = &self.slurm_job {
            t.insert("slurm_job".into(), j.clone().into());
        }
        if let Some(r) = self.slurm_restart {
            t.insert(
                "slurm_restart".into(),
                toml::Value::Integer(i64::try_from(r).unwrap_or(i64::MAX)),
            );
        }
        format!(
            "# The stir run writing into this folder. Remove this file only when that run is over.\n{}",
            toml::to_string(&t).unwrap_or_default()
        )
    }

    /// The record in `text`: this module's TOML, or a bare pid (older stir); `None` when it is
    /// neither (empty, half written, not stir's).
    pub fn parse(text: &str) -> Option<Holder> {
        if let Ok(pid) = text.trim().parse::<u32>() {
            return Some(Holder {
                pid,
                host: None,
                started: None,
                slurm_job: None,
                slurm_restart: None,
            });
        }
        let t = text.parse::<toml::Table>().ok()?;
        let int = |k: &str| t.get(k).and_then(|v| v.as_integer());
        let string = |k: &str| t.get(k).and_then(|v| v.as_str()).map(str::to_string);
        Some(Holder {
            pid: u32::try_from(int("pid")?).ok()?,
            host: string("host"),
            started: int("started").and_then(|s| u64::try_from(s).ok()),
            slurm_job: string("slurm_job"),
            slurm_restart: int("slurm_restart").and_then(|s| u64::try_from(s).ok()),
        })
    }

    /// Whether `self`, found in a lock, names a run that is over, as judged by `me` (see the
    /// module docs).
    fn is_over(&self, me: &Holder) -> bool {
        if let (Some(job), Some(mine), Some(r), Some(my_r)) = (
            &self.slurm_job,
            &me.slurm_job,
            self.slurm_restart,
            me.slurm_restart,
        ) {
            if job == mine && r < my_r {
                return true;
            }
        }
        if self.on_another_host(me) {
            return false;
        }
        // Our own pid in a lock we could take is a record of an earlier process.
        self.pid == me.pid || !alive(self.pid)
    }

    fn on_another_host(&self, me: &Holder) -> bool {
        matches!((&self.host, &me.host), (Some(h), Some(m)) if h != m)
    }

    /// `pid P` (with `on host H` when not `me`'s host) and the age of the lock.
    fn describe(&self, me: &Holder) -> String {
        let mut s = format!("pid {}", self.pid);
        if self.on_another_host(me) {
            s.push_str(&format!(" on host {}", self.host.as_deref().unwrap_or("?")));
        }
        if let (Some(then), Some(now)) = (self.started, me.started) {
            s.push_str(&format!(
                ", since {} ago",
                crate::numfmt::duration(now.saturating_sub(then) as f64)
            ));
        }
        s
    }
}

/// The name of this host (`/proc/sys/kernel/hostname`, else `$HOSTNAME`, else `unknown`).
fn hostname() -> String {
    fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .or_else(|| std::env::var("COMPUTERNAME").ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

/// Whether a process with id `pid` is running on this host (Linux: `/proc/<pid>` exists;
/// elsewhere every pid is taken to be running, so a stale lock is removed by hand).
fn alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        pid != 0 && Path::new(&format!("/proc/{pid}")).exists()
    } else {
        true
    }
}

/// A held lock: the file stays open (and locked) until drop, which removes it first.
#[derive(Debug)]
pub struct DirLock {
    path: PathBuf,
    _file: File,
}

impl Drop for DirLock {
    fn drop(&mut self) {
        // Remove, then unlock (when `_file` closes): a run that opened the file meanwhile sees
        // that the path no longer names it, and starts over.
        let _ = fs::remove_file(&self.path);
    }
}

/// How one attempt ended.
enum Attempt {
    Taken(File),
    /// The file changed under us: try again.
    Again,
}

impl DirLock {
    /// Take the lock of `dir` (which exists), or say who holds it.
    pub fn take(dir: &Path) -> Result<DirLock, OutputError> {
        let path = dir.join(LOCK_FILE);
        let me = Holder::me();
        for _ in 0..ATTEMPTS {
            if let Attempt::Taken(file) = attempt(dir, &path, &me)? {
                return Ok(DirLock { path, _file: file });
            }
        }
        Err(OutputError::Locked {
            path: dir.display().to_string(),
            why: format!(
                "its lock {} changed hands {ATTEMPTS} times while this run tried to take it; \
                 try again",
                path.display()
            ),
        })
    }
}

fn attempt(dir: &Path, path: &Path, me: &Holder) -> Result<Attempt, OutputError> {
    let io_err = |what: &'static str| {
        let p = path.display().to_string();
        move |source| OutputError::Io {
            path: p,
            what,
            source,
        }
    };
    if let Ok(m) = fs::symlink_metadata(path) {
        if !m.is_file() {
            return Err(OutputError::BadLock {
                path: path.display().to_string(),
                what: if m.is_dir() {
                    "a directory"
                } else {
                    "not a regular file"
                },
                dir: dir.display().to_string(),
            });
        }
    }
    let mut file = match fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
    {
        Ok(f) => f,
        // A directory made between the check and the open.
        Err(e) if e.kind() == io::ErrorKind::IsADirectory => return Ok(Attempt::Again),
        Err(e) => return Err(io_err("open the lock")(e)),
    };
    match file.try_lock() {
        Ok(()) => {}
        Err(fs::TryLockError::WouldBlock) => {
            // Named unless the record is a stale one the holder is replacing right now.
            let held = fs::read_to_string(path)
                .ok()
                .and_then(|t| Holder::parse(&t));
            let who = held
                .filter(|h| !h.is_over(me))
                .map_or(String::new(), |h| format!(" ({})", h.describe(me)));
            return Err(OutputError::Locked {
                path: dir.display().to_string(),
                why: format!(
                    "locked by another stir run{who}; wait for it, or choose another --out"
                ),
            });
        }
        // No advisory locks on this filesystem: the record alone is judged (module docs).
        Err(fs::TryLockError::Error(_)) => {}
    }
    if !same_file(&file, path) {
        return Ok(Attempt::Again);
    }
    let mut text = String::new();
    file.read_to_string(&mut text)
        .map_err(io_err("read the lock"))?;
    if let Some(h) = Holder::parse(&text) {
        if !h.is_over(me) {
            let lock = path.display();
            let advice = if h.on_another_host(me) {
                format!(
                    "this host ({}) cannot tell whether it still runs: if it is over (its node \
                     failed, or it was killed), remove {lock}",
                    me.host.as_deref().unwrap_or("?")
                )
            } else {
                format!(
                    "a process with pid {} is running: wait for it, or, if it is not a stir run \
                     writing into {}, remove {lock}",
                    h.pid,
                    dir.display()
                )
            };
            return Err(OutputError::Locked {
                path: dir.display().to_string(),
                why: format!("locked by another stir run ({}); {advice}", h.describe(me)),
            });
        }
    }
    file.set_len(0)
        .and_then(|()| file.seek(SeekFrom::Start(0)).map(drop))
        .and_then(|()| file.write_all(me.to_text().as_bytes()))
        // Pushed to the server of a shared filesystem, where other hosts read it.
        .and_then(|()| file.sync_all())
        .map_err(io_err("write the lock"))?;
    Ok(Attempt::Taken(file))
}

/// Whether `path` still names the open `file` (the same inode).
#[cfg(unix)]
fn same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), fs::symlink_metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_file: &File, path: &Path) -> bool {
    path.is_file()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn holder(pid: u32, host: &str) -> Holder {
        Holder {
            pid,
            host: Some(host.into()),
            started: Some(1_000),
            slurm_job: None,
            slurm_restart: None,
        }
    }

    #[test]
    fn records_read_back_and_old_ones_are_a_bare_pid() {
        let mut h = holder(1234, "node \"7\"");
        h.slurm_job = Some("99".into());
        h.slurm_restart = Some(2);
        assert_eq!(Holder::parse(&h.to_text()), Some(h));
        let old = Holder::parse("4321\n").unwrap();
        assert_eq!((old.pid, old.host), (4321, None));
        for bad in ["", "pid = -1", "pid = \"x\"", "x = 1", "[pid"] {
            assert_eq!(Holder::parse(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn judged_by_host_pid_and_slurm_restart() {
        let me = Holder {
            pid: std::process::id(),
            host: Some("here".into()),
            started: Some(2_000),
            slurm_job: Some("7".into()),
            slurm_restart: Some(1),
        };
        // This host: pid 1 runs (live, though not stir); a pid past the kernel's limit does not.
        assert!(!holder(1, "here").is_over(&me));
        assert!(holder(u32::MAX, "here").is_over(&me));
        assert!(holder(me.pid, "here").is_over(&me));
        // An older stir's record is of this host.
        let mut old = holder(u32::MAX, "here");
        old.host = None;
        assert!(old.is_over(&me));
        // Another host: live whatever its pid, unless an earlier run of this SLURM job.
        assert!(!holder(u32::MAX, "there").is_over(&me));
        let mut earlier = holder(1, "there");
        earlier.slurm_job = Some("7".into());
        earlier.slurm_restart = Some(0);
        assert!(earlier.is_over(&me));
        earlier.slurm_restart = Some(1);
        assert!(!earlier.is_over(&me), "the same run of the job");
        earlier.slurm_restart = Some(0);
        earlier.slurm_job = Some("8".into());
        assert!(!earlier.is_over(&me), "another job");
        assert!(holder(5, "there").describe(&me).contains("on host there"));
        assert!(!holder(5, "here").describe(&me).contains("host"));
    }

    #[test]
    fn one_holder_at_a_time_and_released_on_drop() {
        let d = tempfile::tempdir().unwrap();
        let a = DirLock::take(d.path()).unwrap();
        let text = fs::read_to_string(d.path().join(LOCK_FILE)).unwrap();
        assert_eq!(Holder::parse(&text).unwrap().pid, std::process::id());
        // The advisory lock is per open file: a second take in this process is refused.
        let e = DirLock::take(d.path()).unwrap_err().to_string();
        assert!(e.contains("locked by another stir run"), "{e}");
        drop(a);
        assert!(!d.path().join(LOCK_FILE).exists());
        let _b = DirLock::take(d.path()).unwrap();
    }

    #[test]
    fn a_directory_in_place_of_the_lock_is_named() {
        let d = tempfile::tempdir().unwrap();
        fs::create_dir(d.path().join(LOCK_FILE)).unwrap();
        let e = DirLock::take(d.path()).unwrap_err().to_string();
        assert!(
            e.contains(".stir.lock: a directory, not stir's lock file"),
            "{e}"
        );
    }
}
