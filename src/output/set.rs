//! An output folder written as a set: checked, created and locked before any work, its files
//! staged in a temporary folder inside it and moved into place together at the end, with a
//! manifest naming the run.
//!
//! # Guarantees
//! - **Before work.** [`OutputSet::open`] fails at once when the path exists and is not a
//!   directory, cannot be created, or cannot be written (the staging folder is created there),
//!   so no computation is lost to an unwritable `--out`. The filesystem root and the home
//!   folder are refused outright.
//! - **Only stir's folders.** A folder is written into only when it is empty, holds nothing
//!   but stir's own files (lock, journals, staging folders of stir's naming), or holds stir's
//!   `manifest.toml`; any other is refused, naming files that could be lost, unless
//!   [`OutputSet::open_with`] is asked to `overwrite`. In a folder with a manifest, files the
//!   manifest does not list are never touched, and a commit that would replace one by an
//!   output of the same name is refused.
//! - **One writer.** The folder's lock `.stir.lock` is taken atomically (an advisory file
//!   lock) and names its holder's pid and host (`super::lock`). A second run into the folder
//!   is refused with the holder's pid; a lock left by a run that is over is taken over.
//! - **A whole set or none.** Files are written into `.staging-<pid>/` (each flushed to disk).
//!   [`OutputSet::commit`] marks the staging folder complete, removes the files of the previous
//!   set that the new one does not have (those its manifest lists; nothing else is touched),
//!   renames each staged file into place, writes `manifest.toml` last and removes the staging
//!   folder. A run stopped before the mark leaves the previous set (its staging folder is
//!   removed by the next run); one stopped during the moves leaves a complete staging folder,
//!   which the next run finishes moving before it starts. Either way the folder ends up holding
//!   the previous complete set or the new complete set, and no temporary files. Only staging
//!   folders named `.staging-` and digits, holding plain files, are ever removed or moved.
//! - **Dropped without commit** (an error, an interruption): the staging folder is removed and
//!   the lock released; the previous set is untouched.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use super::lock::DirLock;

/// File name of the lock.
pub const LOCK_FILE: &str = ".stir.lock";
/// File name of the manifest.
pub const MANIFEST_FILE: &str = "manifest.toml";
/// Prefix of staging folders.
const STAGING_PREFIX: &str = ".staging-";
/// Written into a staging folder once all its files are there.
const COMPLETE_MARK: &str = ".complete";

/// Why an output folder cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The path exists and is not a directory.
    #[error("{path}: not a directory (--out names the folder the outputs go into)")]
    NotADirectory {
        /// The path.
        path: String,
    },
    /// The folder or a file in it could not be created or written.
    #[error("{path}: cannot {what}")]
    Io {
        /// The path.
        path: String,
        /// What was being done.
        what: &'static str,
        /// The cause.
        #[source]
        source: io::Error,
    },
    /// Another run holds the folder (or a record of one that this run cannot judge over).
    #[error("{path}: {why}")]
    Locked {
        /// The folder.
        path: String,
        /// Who holds it and what to do.
        why: String,
    },
    /// The lock's path holds something else than stir's lock file.
    #[error(
        "{path}: {what}, not stir's lock file; remove it if no stir run is writing into {dir}"
    )]
    BadLock {
        /// The lock's path.
        path: String,
        /// What is there.
        what: &'static str,
        /// The folder.
        dir: String,
    },
    /// The folder holds files that no stir run wrote there (and no `--overwrite`).
    #[error(
        "{path}: holds {files}, which no stir run wrote there: stir writes only into a folder \
         that is new, empty or its own (with stir's manifest.toml), since its outputs could \
         replace such files; choose another folder, or pass --overwrite to write into this one \
         anyway"
    )]
    NotStirs {
        /// The folder.
        path: String,
        /// Some of those files, by name.
        files: String,
    },
    /// An output would replace a file of the same name that the previous set does not list.
    #[error(
        "{path}: an output of this run has the name of a file that no stir run wrote there; \
         nothing was written: move the file, choose another folder, or pass --overwrite"
    )]
    WouldReplace {
        /// The file.
        path: String,
    },
    /// A folder that must never hold an output set (the filesystem root, the home folder).
    #[error("{path}: {what}, not a folder for one run's outputs; name a folder of its own")]
    Forbidden {
        /// The folder as given.
        path: String,
        /// What it is.
        what: &'static str,
    },
}

impl crate::error::Classify for OutputError {
    /// A folder that may never hold outputs (`--out /`, the home folder) is bad input; the
    /// rest fail while running (a folder in use, files in the way, the disk).
    fn class(&self) -> crate::error::ErrorClass {
        match self {
            OutputError::Forbidden { .. } => crate::error::ErrorClass::BadInput,
            _ => crate::error::ErrorClass::Runtime,
        }
    }
}

fn io_err(path: &Path, what: &'static str) -> impl FnOnce(io::Error) -> OutputError {
    let path = path.display().to_string();
    move |source| OutputError::Io { path, what, source }
}

/// An output folder being written (see the module docs).
#[derive(Debug)]
pub struct OutputSet {
    dir: PathBuf,
    staging: PathBuf,
    files: Vec<String>,
    committed: bool,
    overwrite: bool,
    // Declared last: dropped (released) after `Drop::drop` has removed the staging folder.
    _lock: DirLock,
}

/// The pid a staging folder's name carries, when the name is stir's: [`STAGING_PREFIX`] and
/// decimal digits only (no sign, no other text).
fn staging_pid(name: &str) -> Option<u32> {
    let digits = name.strip_prefix(STAGING_PREFIX)?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// The first bytes of a stir journal (`crate::driver::journal` writes them): journals live in
/// an output folder beside its set.
pub const JOURNAL_MAGIC: &[u8; 8] = b"STIRJRN1";

/// Whether `path` is a file that starts like a stir journal ([`JOURNAL_MAGIC`]): journals live
/// in the folder, outside the set.
fn is_journal(path: &Path) -> bool {
    let mut head = [0u8; 8];
    fs::File::open(path)
        .and_then(|mut f| io::Read::read_exact(&mut f, &mut head))
        .is_ok_and(|()| &head == JOURNAL_MAGIC)
}

/// Whether `dir` is one of the folders that never hold an output set, and which.
fn forbidden(dir: &Path) -> Option<&'static str> {
    let c = fs::canonicalize(dir).ok()?;
    if c.parent().is_none() {
        return Some("the filesystem root");
    }
    let home = std::env::var_os("HOME").and_then(|h| fs::canonicalize(h).ok());
    if home.is_some_and(|h| h == c) {
        return Some("the home folder");
    }
    None
}

impl OutputSet {
    /// [`OutputSet::open_with`] without `overwrite`: a folder that holds files no stir run
    /// wrote is refused.
    pub fn open(dir: &Path) -> Result<OutputSet, OutputError> {
        OutputSet::open_with(dir, false)
    }

    /// Check, create and lock `dir`, check that it is empty or stir's (unless `overwrite`),
    /// finish or remove what an interrupted run left there, and create the staging folder.
    pub fn open_with(dir: &Path, overwrite: bool) -> Result<OutputSet, OutputError> {
        if let Some(what) = forbidden(dir) {
            return Err(OutputError::Forbidden {
                path: dir.display().to_string(),
                what,
            });
        }
        if dir.exists() && !dir.is_dir() {
            return Err(OutputError::NotADirectory {
                path: dir.display().to_string(),
            });
        }
        fs::create_dir_all(dir).map_err(io_err(dir, "create the output folder"))?;
        let lock = DirLock::take(dir)?;
        // Judged under the lock: no other stir run is moving files in meanwhile.
        if !overwrite {
            check_ownership(dir)?;
        }
        let set = OutputSet {
            dir: dir.to_path_buf(),
            staging: dir.join(format!("{STAGING_PREFIX}{}", std::process::id())),
            files: Vec::new(),
            committed: false,
            overwrite,
            _lock: lock,
        };
        // From here on, dropping `set` releases the lock.
        set.recover()?;
        fs::create_dir(&set.staging).map_err(io_err(&set.staging, "create the staging folder"))?;
        Ok(set)
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Stage file `name` with `bytes`.
    pub fn write(&mut self, name: &str, bytes: &[u8]) -> Result<(), OutputError> {
        let path = self.staging.join(name);
        write_synced(&path, bytes).map_err(io_err(&path, "write"))?;
        if !self.files.iter().any(|f| f == name) {
            self.files.push(name.to_string());
        }
        Ok(())
    }

    /// The staging path of file `name`, for writers that take a path (it must be written
    /// before [`OutputSet::commit`]).
    pub fn path(&mut self, name: &str) -> PathBuf {
        if !self.files.iter().any(|f| f == name) {
            self.files.push(name.to_string());
        }
        self.staging.join(name)
    }

    /// Move the staged files into place, with `manifest` (TOML text, written last as
    /// `manifest.toml` with the list of files appended).
    pub fn commit(mut self, manifest: &str) -> Result<(), OutputError> {
        let mut text = manifest.to_string();
        text.push_str("\n[files]\n");
        for f in &self.files {
            let len = fs::metadata(self.staging.join(f))
                .map(|m| m.len())
                .unwrap_or(0);
            text.push_str(&format!("{:?} = {len}\n", f));
        }
        let m = self.staging.join(MANIFEST_FILE);
        write_synced(&m, text.as_bytes()).map_err(io_err(&m, "write"))?;
        let mark = self.staging.join(COMPLETE_MARK);
        write_synced(&mark, b"").map_err(io_err(&mark, "write"))?;
        sync_dir(&self.staging);
        if !self.overwrite {
            // A file that appeared after `open` checked the folder, with an output's name.
            let previous = listed(&self.dir);
            for f in &self.files {
                let target = self.dir.join(f);
                if !previous.contains(f) && fs::symlink_metadata(&target).is_ok() {
                    return Err(OutputError::WouldReplace {
                        path: target.display().to_string(),
                    });
                }
            }
        }
        finish(&self.dir, &self.staging)?;
        self.committed = true;
        Ok(())
    }

    /// Deal with what earlier runs left: complete staging folders are moved into place,
    /// partial ones removed. Only folders of stir's naming (`.staging-` and digits) holding
    /// plain files are touched; their runs are over, since every run that writes one holds the
    /// lock, which this run now holds.
    fn recover(&self) -> Result<(), OutputError> {
        for path in stagings(&self.dir)? {
            if path == self.staging {
                continue;
            }
            if path.join(COMPLETE_MARK).exists() {
                finish(&self.dir, &path)?;
            } else {
                fs::remove_dir_all(&path).map_err(io_err(&path, "remove an old staging folder"))?;
            }
        }
        Ok(())
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_dir_all(&self.staging);
        }
        // The lock is released when `_lock` drops, after this.
    }
}

/// The staging folders in `dir` that stir's naming made: `.staging-<digits>`, directories
/// holding plain files only (a folder with anything else in it is not stir's, and is left).
fn stagings(dir: &Path) -> Result<Vec<PathBuf>, OutputError> {
    let entries = fs::read_dir(dir).map_err(io_err(dir, "read the output folder"))?;
    let mut out = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if staging_pid(&name).is_none() || !e.file_type().is_ok_and(|t| t.is_dir()) {
            continue;
        }
        let plain = fs::read_dir(e.path()).is_ok_and(|r| {
            r.flatten()
                .all(|f| f.file_type().is_ok_and(|t| t.is_file()))
        });
        if plain {
            out.push(e.path());
        }
    }
    Ok(out)
}

/// Refuse `dir` unless everything in it is stir's, or it holds a manifest of stir's (then
/// other files stay untouched, as long as none has the name of a journal, `*.stir`, which runs
/// write in place). Stir's: the lock, its manifest and the files it lists, journals
/// (by their magic), staging folders of stir's naming and the files a complete one moves in.
fn check_ownership(dir: &Path) -> Result<(), OutputError> {
    let manifest = stir_manifest(dir);
    let mut ours: Vec<String> = vec![LOCK_FILE.to_string()];
    if let Some(files) = &manifest {
        ours.push(MANIFEST_FILE.to_string());
        ours.extend(files.iter().cloned());
    }
    for s in stagings(dir)? {
        if s.join(COMPLETE_MARK).exists() {
            if let Ok(r) = fs::read_dir(&s) {
                ours.extend(
                    r.flatten()
                        .map(|e| e.file_name().to_string_lossy().into_owned()),
                );
            }
        }
    }
    let entries = fs::read_dir(dir).map_err(io_err(dir, "read the output folder"))?;
    let mut foreign: Vec<String> = entries
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let path = e.path();
            let mine = ours.contains(&name)
                || (staging_pid(&name).is_some() && path.is_dir())
                || (path.is_file() && is_journal(&path));
            (!mine).then_some(name)
        })
        .collect();
    if manifest.is_some() {
        foreign.retain(|n| n.ends_with(".stir"));
    }
    if foreign.is_empty() {
        return Ok(());
    }
    // Visible names first: they are the ones the user knows.
    foreign.sort_by(|a, b| (a.starts_with('.'), a).cmp(&(b.starts_with('.'), b)));
    let named: Vec<String> = foreign.iter().take(3).map(|n| format!("{n:?}")).collect();
    let files = match (named.split_last(), foreign.len()) {
        (Some((last, rest)), n) if n <= 3 && !rest.is_empty() => {
            format!("{} and {last}", rest.join(", "))
        }
        (_, n) if n > 3 => format!("{} and {} more", named.join(", "), n - 3),
        _ => named.join(""),
    };
    Err(OutputError::NotStirs {
        path: dir.display().to_string(),
        files,
    })
}

/// The files listed by the manifest in `dir` when it is stir's (a TOML table with a
/// `stir_version`); `None` without one.
fn stir_manifest(dir: &Path) -> Option<Vec<String>> {
    let text = fs::read_to_string(dir.join(MANIFEST_FILE)).ok()?;
    let doc = text.parse::<toml::Table>().ok()?;
    doc.get("stir_version")?.as_str()?;
    Some(
        doc.get("files")
            .and_then(|f| f.as_table())
            .map(|t| t.keys().cloned().collect())
            .unwrap_or_default(),
    )
}

/// The files the manifest in `dir` lists (none without a manifest of stir's).
fn listed(dir: &Path) -> Vec<String> {
    stir_manifest(dir).unwrap_or_default()
}

/// Move a complete staging folder's files into `dir`: the previous set's files that the new
/// one lacks go first, the manifest last.
fn finish(dir: &Path, staging: &Path) -> Result<(), OutputError> {
    let new: Vec<String> = fs::read_dir(staging)
        .map_err(io_err(staging, "read the staging folder"))?
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != COMPLETE_MARK && n != MANIFEST_FILE)
        .collect();
    for old in listed(dir) {
        // Only plain names: a manifest cannot make this remove anything outside the folder.
        if !new.contains(&old) && !old.contains(['/', '\\']) && old != ".." {
            let _ = fs::remove_file(dir.join(&old));
        }
    }
    for f in new.iter().map(String::as_str).chain([MANIFEST_FILE]) {
        let from = staging.join(f);
        if from.exists() {
            fs::rename(&from, dir.join(f)).map_err(io_err(&from, "move into place"))?;
        }
    }
    sync_dir(dir);
    fs::remove_dir_all(staging).map_err(io_err(staging, "remove the staging folder"))
}

fn write_synced(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut f = fs::File::create(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}

/// Make renames in `dir` durable; not every platform can open a directory, so best effort.
fn sync_dir(dir: &Path) {
    if let Ok(d) = fs::File::open(dir) {
        let _ = d.sync_all();
    }
}

/// The 64-bit FNV-1a hash of `bytes`: a stable fingerprint (scene hashes in manifests and
/// journals), the same on every platform and release.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn staging_names_are_stirs_only_with_digits() {
        assert_eq!(staging_pid(".staging-123"), Some(123));
        for other in [
            ".staging-",
            ".staging-notes",
            ".staging-+12",
            ".staging-1x",
            "staging-1",
        ] {
            assert_eq!(staging_pid(other), None, "{other}");
        }
    }

    #[test]
    fn a_file_that_appears_under_an_outputs_name_is_not_replaced() {
        let d = tempfile::tempdir().unwrap();
        let mut set = OutputSet::open(d.path()).unwrap();
        set.write("msd.csv", b"stir's").unwrap();
        fs::write(d.path().join("msd.csv"), b"mine").unwrap();
        let e = set.commit("stir_version = \"0\"\n").unwrap_err();
        assert!(matches!(e, OutputError::WouldReplace { .. }), "{e}");
        assert_eq!(fs::read(d.path().join("msd.csv")).unwrap(), b"mine");
        let left: Vec<_> = fs::read_dir(d.path()).unwrap().flatten().collect();
        assert_eq!(left.len(), 1, "only the user's file is left: {left:?}");
        // With overwrite it is replaced, and the folder is stir's from then on.
        let mut set = OutputSet::open_with(d.path(), true).unwrap();
        set.write("msd.csv", b"stir's").unwrap();
        set.commit("stir_version = \"0\"\n").unwrap();
        assert_eq!(fs::read(d.path().join("msd.csv")).unwrap(), b"stir's");
        let mut set = OutputSet::open(d.path()).unwrap();
        set.write("msd.csv", b"again").unwrap();
        set.commit("stir_version = \"0\"\n").unwrap();
        assert_eq!(fs::read(d.path().join("msd.csv")).unwrap(), b"again");
    }
}
