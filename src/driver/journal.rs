//! The journal: an append-only file of completed units of work (the event engine's
//! realizations, the estimators' blocks; see [`super::Journal`]), kept in the output folder so
//! that an interrupted or killed run can continue and shards of one run can be merged.
//!
//! # Format (`journal.stir`, format 2)
//! ```text
//! "STIRJRN1"                          8 bytes, the magic
//! frame: header                       what the records belong to (JSON, [`Header`])
//! frame: record, record, …            one per completed unit (JSON, `[index, seconds, sums]`)
//!
//! frame = length: u32 LE | check: u64 LE | payload: `length` bytes
//!         check = FNV-1a 64 of the payload (`crate::output::set::fnv1a64`)
//! ```
//! The sums are the whole per-unit struct (every observer's fields) serialized generically
//! with serde, numbers in shortest round-trip form, so they are read back bit for bit.
//!
//! # Atomic appends, checked reads
//! A record is built in memory and written with one `write` call on a file opened for
//! appending. A run killed during that call leaves at most one torn frame at the end: a
//! length that runs past the end of the file, a check that does not match, or a payload that
//! does not parse. [`read`] stops at the first such frame, reports why, and gives the length of
//! the valid prefix; the writer truncates the file there before appending, so the dropped unit
//! is simply redone. The file is flushed to disk ([`JournalWriter::sync`]) at most every
//! [`SYNC_INTERVAL`] and when the writer is done: a process that is killed loses nothing the
//! kernel has (its page cache survives the process); a node that crashes loses at most the
//! last interval's records, and whatever it leaves half-written fails the check.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::output::set::fnv1a64;

/// File name of the journal in an output folder.
pub const JOURNAL_FILE: &str = "journal.stir";
/// The first bytes of a journal.
pub const MAGIC: &[u8; 8] = crate::output::set::JOURNAL_MAGIC;
/// The format number in [`Header::format`].
pub const FORMAT: u32 = 2;
/// Longest frame accepted on reading (a corrupt length must not allocate gigabytes).
pub const MAX_FRAME: u32 = 1 << 30;
/// Records are flushed to disk at most this often (and at the end).
pub const SYNC_INTERVAL: Duration = Duration::from_secs(10);

/// Bytes before a frame's payload: its length (u32) and check (u64).
pub(super) const FRAME_HEAD: usize = 12;

/// What a journal's records belong to. Two runs may share records only when their headers
/// agree on everything but `threads` ([`Header::compatible`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Header {
    /// [`FORMAT`].
    pub format: u32,
    /// The stir version that wrote it (`CARGO_PKG_VERSION`).
    pub stir_version: String,
    /// What a unit is: `"realization"` (the event engine, `[measure.msd]`), `"block"` (the
    /// fast estimator), … (see `crate::ops`).
    pub kind: String,
    /// The scene's name.
    pub scene: String,
    /// FNV-1a 64 (hex) of the resolved scene text with `threads = 0` (see
    /// `crate::ops::scene_hash`): the seed and every setting that changes a result.
    pub scene_hash: String,
    /// Master seed.
    pub seed: u64,
    /// Units in the whole run (realizations `R`).
    pub total: u64,
    /// `(I, N)`: the run is shard `I` of `N` (1-based); `None` for a run in one piece.
    pub shard: Option<(u64, u64)>,
    /// The unit indices this run covers, `start..end`.
    pub range: (u64, u64),
    /// The resolved scene as run (with its thread count), so that `stir merge` needs nothing
    /// but the journals.
    pub scene_toml: String,
    /// The settings of the run that the scene does not hold (JSON; `stir pdf`'s times and
    /// thresholds), empty for the kinds whose scene says everything.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub params: String,
}

impl Header {
    /// Whether records written under `self` belong to a run described by `other`: the same
    /// format, version, kind, scene, parameters, seed, total, shard and range (the thread
    /// count may differ; it changes no bit of a result).
    pub fn compatible(&self, other: &Header) -> bool {
        self.format == other.format
            && self.stir_version == other.stir_version
            && self.kind == other.kind
            && self.scene_hash == other.scene_hash
            && self.params == other.params
            && self.seed == other.seed
            && self.total == other.total
            && self.shard == other.shard
            && self.range == other.range
    }

    /// `scene "x" (hash …, seed …, stir …, realizations a..b of R, shard I/N)`, for messages.
    pub fn describe(&self) -> String {
        let shard = self
            .shard
            .map_or(String::new(), |(i, n)| format!(", shard {i}/{n}"));
        format!(
            "scene {:?} (hash {}, seed {}, stir {}, {}s {}..{} of {}{shard})",
            self.scene,
            self.scene_hash,
            self.seed,
            self.stir_version,
            self.kind,
            self.range.0,
            self.range.1,
            self.total
        )
    }
}

/// One completed unit: its index, the seconds it took and its sums.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry<T> {
    /// Unit index (realization `r`).
    pub index: u64,
    /// Wall-clock seconds the unit took on its worker thread.
    pub seconds: f64,
    /// Its sums.
    pub sums: T,
}

/// A journal as read: the header, the valid records in file order, and what was dropped.
#[derive(Debug, Clone)]
pub struct Loaded<T> {
    /// The header.
    pub header: Header,
    /// The valid records, in the order they were written (duplicates of an index, which a
    /// correct writer never produces, are kept out: the first one counts).
    pub entries: Vec<Entry<T>>,
    /// Length of the valid prefix of the file (bytes).
    pub valid_len: u64,
    /// Why the tail after `valid_len` was dropped (a torn or corrupt record), and how many
    /// records it held, if it was: "the frame at offset 30739 fails its check (corrupt); 13
    /// records from offset 30739 to the end (34938 bytes) were dropped and are redone".
    pub dropped: Option<String>,
}

/// Why a journal cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    /// The file could not be read or written.
    #[error("{path}: cannot {what}")]
    Io {
        /// The file.
        path: String,
        /// What was being done.
        what: &'static str,
        /// The cause.
        #[source]
        source: io::Error,
    },
    /// Not a journal, or its header is unreadable.
    #[error("{path}: not a stir journal ({why}); remove it, or choose another --out")]
    NotAJournal {
        /// The file.
        path: String,
        /// What is wrong.
        why: String,
    },
    /// The journal belongs to another run.
    #[error(
        "{path}: the journal was written for {found}, not for this run, {wanted}; use another \
         --out, or run without --resume to start over"
    )]
    Mismatch {
        /// The file.
        path: String,
        /// Its header.
        found: String,
        /// This run's.
        wanted: String,
    },
}

impl crate::error::Classify for JournalError {
    /// Another run's journal or a damaged one is bad input; a file that cannot be read or
    /// written is a failure while running.
    fn class(&self) -> crate::error::ErrorClass {
        match self {
            JournalError::Io { .. } => crate::error::ErrorClass::Runtime,
            JournalError::NotAJournal { .. } | JournalError::Mismatch { .. } => {
                crate::error::ErrorClass::BadInput
            }
        }
    }
}

fn io_err(path: &Path, what: &'static str) -> impl FnOnce(io::Error) -> JournalError {
    let path = path.display().to_string();
    move |source| JournalError::Io { path, what, source }
}

/// A frame: length, check, payload.
fn frame(payload: &[u8]) -> Vec<u8> {
    let mut v = Vec::with_capacity(FRAME_HEAD + payload.len());
    v.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    v.extend_from_slice(&fnv1a64(payload).to_le_bytes());
    v.extend_from_slice(payload);
    v
}

/// The next frame's payload in `bytes[at..]`: `Ok(Some((payload, next)))`, `Ok(None)` at the
/// end, `Err(why)` for a torn or corrupt frame.
pub(super) fn next_frame(bytes: &[u8], at: usize) -> Result<Option<(&[u8], usize)>, String> {
    let rest = &bytes[at..];
    if rest.is_empty() {
        return Ok(None);
    }
    if rest.len() < FRAME_HEAD {
        return Err(format!(
            "a frame head of {} bytes at offset {at} (torn)",
            rest.len()
        ));
    }
    let len = u32::from_le_bytes(rest[0..4].try_into().unwrap_or_default());
    let check = u64::from_le_bytes(rest[4..12].try_into().unwrap_or_default());
    if len > MAX_FRAME || (len as usize) > rest.len() - FRAME_HEAD {
        return Err(format!(
            "a frame at offset {at} claims {len} bytes, {} are there (torn)",
            rest.len() - FRAME_HEAD
        ));
    }
    let payload = &rest[FRAME_HEAD..FRAME_HEAD + len as usize];
    if fnv1a64(payload) != check {
        return Err(format!(
            "the frame at offset {at} fails its check (corrupt)"
        ));
    }
    Ok(Some((payload, at + FRAME_HEAD + len as usize)))
}

/// Read the journal at `path`. `Ok(None)` when there is none.
pub fn read<T: DeserializeOwned>(path: &Path) -> Result<Option<Loaded<T>>, JournalError> {
    let mut bytes = Vec::new();
    match File::open(path) {
        Ok(mut f) => f
            .read_to_end(&mut bytes)
            .map_err(io_err(path, "read the journal"))?,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io_err(path, "open the journal")(e)),
    };
    let not = |why: String| JournalError::NotAJournal {
        path: path.display().to_string(),
        why,
    };
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(not("it does not start with STIRJRN1".into()));
    }
    let (payload, mut at) = match next_frame(&bytes, MAGIC.len()) {
        Ok(Some(f)) => f,
        Ok(None) => return Err(not("no header".into())),
        Err(why) => return Err(not(format!("its header is damaged: {why}"))),
    };
    let header: Header = serde_json::from_slice(payload)
        .map_err(|e| not(format!("its header does not parse: {e}")))?;
    if header.format != FORMAT {
        return Err(not(format!(
            "format {} (this stir reads format {FORMAT})",
            header.format
        )));
    }
    let mut entries: Vec<Entry<T>> = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    let mut dropped = None;
    // The longest record frame read so far, and where the next one starts: to judge whether a
    // torn tail can be one record.
    let mut largest = 0usize;
    let mut frame_start = at;
    loop {
        match next_frame(&bytes, at) {
            Ok(None) => break,
            Ok(Some((payload, next))) => match serde_json::from_slice::<Entry<T>>(payload) {
                Ok(e) => {
                    if seen.insert(e.index) {
                        entries.push(e);
                    }
                    at = next;
                }
                Err(e) => {
                    let why = format!("the record at offset {at} does not parse ({e}) (corrupt)");
                    dropped = Some(super::journal_tail::describe_tail(
                        &bytes, at, &why, largest,
                    ));
                    break;
                }
            },
            Err(why) => {
                dropped = Some(super::journal_tail::describe_tail(
                    &bytes, at, &why, largest,
                ));
                break;
            }
        }
        largest = largest.max(at - frame_start);
        frame_start = at;
    }
    Ok(Some(Loaded {
        header,
        entries,
        valid_len: at as u64,
        dropped,
    }))
}

/// Appends records to a journal (see the module docs). Not shared between processes: the
/// output folder's lock (`crate::output::OutputSet`) keeps a second run out.
#[derive(Debug)]
pub struct JournalWriter {
    file: File,
    path: PathBuf,
    last_sync: Instant,
    /// Bytes in the file.
    len: u64,
    /// Written since the last flush to disk.
    dirty: bool,
}

impl JournalWriter {
    /// Start a new journal at `path` with `header` (replacing any file there: written to a
    /// temporary name and renamed, so an old journal stays whole until the new one exists).
    /// Not flushed to disk here (that costs more than a quickstart run's records): the first
    /// [`JournalWriter::sync`] does it; a journal whose header a crash tore is refused on
    /// `--resume` and replaced by a run without it.
    pub fn create(path: &Path, header: &Header) -> Result<JournalWriter, JournalError> {
        let json = serde_json::to_vec(header).map_err(|e| io_err(path, "write")(e.into()))?;
        let mut bytes = MAGIC.to_vec();
        bytes.extend(frame(&json));
        let mut name = std::ffi::OsString::from(".");
        name.push(path.file_name().unwrap_or_default());
        name.push(format!(".{}.tmp", std::process::id()));
        let tmp = path.with_file_name(name);
        let written = File::create(&tmp)
            .and_then(|mut f| f.write_all(&bytes))
            .and_then(|()| fs::rename(&tmp, path));
        if let Err(e) = written {
            let _ = fs::remove_file(&tmp);
            return Err(io_err(path, "write the journal")(e));
        }
        JournalWriter::append_to(path, bytes.len() as u64)
    }

    /// Continue the journal at `path` after its valid prefix of `valid_len` bytes (a torn or
    /// corrupt tail is cut off first).
    pub fn append_to(path: &Path, valid_len: u64) -> Result<JournalWriter, JournalError> {
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(path)
            .map_err(io_err(path, "open the journal"))?;
        let len = file
            .metadata()
            .map_err(io_err(path, "read the journal"))?
            .len();
        if len != valid_len {
            file.set_len(valid_len)
                .map_err(io_err(path, "cut the journal's damaged tail"))?;
        }
        let mut file = file;
        file.seek(SeekFrom::End(0))
            .map_err(io_err(path, "open the journal"))?;
        Ok(JournalWriter {
            file,
            path: path.to_path_buf(),
            last_sync: Instant::now(),
            len: valid_len,
            dirty: true,
        })
    }

    /// Append one record in a single write, and flush it to disk if the last flush is older
    /// than [`SYNC_INTERVAL`].
    pub fn append<T: Serialize>(&mut self, entry: &Entry<T>) -> Result<(), JournalError> {
        let json = serde_json::to_vec(entry).map_err(|e| io_err(&self.path, "write")(e.into()))?;
        let bytes = frame(&json);
        self.file
            .write_all(&bytes)
            .map_err(io_err(&self.path, "append to the journal"))?;
        self.len += bytes.len() as u64;
        self.dirty = true;
        if self.last_sync.elapsed() >= SYNC_INTERVAL {
            self.sync()?;
        }
        Ok(())
    }

    /// Flush the journal to disk (if anything was written since the last flush).
    pub fn sync(&mut self) -> Result<(), JournalError> {
        self.last_sync = Instant::now();
        if !self.dirty {
            return Ok(());
        }
        self.dirty = false;
        self.file
            .sync_data()
            .map_err(io_err(&self.path, "flush the journal"))
    }

    /// Bytes in the journal.
    pub fn len(&self) -> u64 {
        self.len
    }

    /// Whether the journal holds nothing (never: it has at least its magic and header).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

impl Drop for JournalWriter {
    fn drop(&mut self) {
        let _ = self.sync();
    }
}

/// Remove the journal in `dir`, if any (a run that starts over).
pub fn remove(dir: &Path) -> io::Result<()> {
    match fs::remove_file(dir.join(JOURNAL_FILE)) {
        Err(e) if e.kind() != io::ErrorKind::NotFound => Err(e),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> Header {
        Header {
            format: FORMAT,
            stir_version: "0.0.0".into(),
            kind: "realization".into(),
            scene: "t".into(),
            scene_hash: "00".into(),
            seed: 1,
            total: 4,
            shard: None,
            range: (0, 4),
            scene_toml: String::new(),
            params: String::new(),
        }
    }

    fn entry(i: u64) -> Entry<Vec<f64>> {
        Entry {
            index: i,
            seconds: 0.5,
            sums: vec![i as f64 * 0.1, -0.0, 1e-300, f64::MAX],
        }
    }

    #[test]
    fn records_read_back_bit_for_bit_and_a_torn_tail_is_dropped() {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join(JOURNAL_FILE);
        let mut w = JournalWriter::create(&p, &header()).unwrap();
        for i in [2, 0, 1] {
            w.append(&entry(i)).unwrap();
        }
        let full = w.len();
        drop(w);
        let l = read::<Vec<f64>>(&p).unwrap().unwrap();
        assert_eq!(l.header, header());
        assert_eq!(l.entries, vec![entry(2), entry(0), entry(1)]);
        for (a, b) in l.entries[1].sums.iter().zip(&entry(0).sums) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        assert_eq!((l.valid_len, l.dropped.clone()), (full, None));
        // Every cut inside the last record drops exactly that record.
        let bytes = fs::read(&p).unwrap();
        let last_start = {
            let mut w = JournalWriter::create(&p, &header()).unwrap();
            w.append(&entry(2)).unwrap();
            w.append(&entry(0)).unwrap();
            w.len()
        };
        for cut in last_start + 1..full {
            fs::write(&p, &bytes[..cut as usize]).unwrap();
            let l = read::<Vec<f64>>(&p).unwrap().unwrap();
            assert_eq!(l.entries.len(), 2, "cut at {cut}");
            assert_eq!(l.valid_len, last_start);
            assert!(l.dropped.unwrap().contains("torn"));
        }
        // A flipped byte in the last payload fails the check; appending cuts it off.
        let mut bad = bytes.clone();
        let n = bad.len();
        bad[n - 3] ^= 0x20;
        fs::write(&p, &bad).unwrap();
        let l = read::<Vec<f64>>(&p).unwrap().unwrap();
        assert!(l.dropped.as_deref().unwrap().contains("corrupt"), "{l:?}");
        let mut w = JournalWriter::append_to(&p, l.valid_len).unwrap();
        w.append(&entry(3)).unwrap();
        drop(w);
        let l = read::<Vec<f64>>(&p).unwrap().unwrap();
        let idx: Vec<u64> = l.entries.iter().map(|e| e.index).collect();
        assert_eq!((idx, l.dropped), (vec![2, 0, 3], None));
    }

    /// A damaged record before the last: it and every record after it are dropped, and the
    /// message counts them; a damaged length, which hides where the records are, is said so.
    #[test]
    fn a_damaged_record_inside_says_how_many_records_are_dropped() {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join(JOURNAL_FILE);
        let mut w = JournalWriter::create(&p, &header()).unwrap();
        let mut starts = Vec::new();
        for i in 0..10 {
            starts.push(w.len() as usize);
            w.append(&entry(i)).unwrap();
        }
        drop(w);
        let bytes = fs::read(&p).unwrap();
        let read_with = |b: &[u8]| {
            fs::write(&p, b).unwrap();
            read::<Vec<f64>>(&p).unwrap().unwrap()
        };
        // A flipped payload byte in record 3 of 10: 7 records from its offset on.
        let mut b = bytes.clone();
        b[starts[3] + FRAME_HEAD + 5] ^= 0x08;
        let l = read_with(&b);
        assert_eq!(l.entries.len(), 3);
        let d = l.dropped.unwrap();
        let tail = bytes.len() - starts[3];
        let wanted = format!(
            "fails its check (corrupt); 7 records from offset {} to the end ({tail} bytes)",
            starts[3]
        );
        assert!(d.contains(&wanted), "{d}");
        // …and with the last record torn as well: still 7.
        let l = read_with(&b[..b.len() - 9]);
        let d = l.dropped.unwrap();
        assert!(d.contains("; 7 records from offset"), "{d}");
        // A length byte of record 3 made huge: the records after it cannot be found.
        let mut b = bytes.clone();
        b[starts[3] + 3] ^= 0x10;
        let d = read_with(&b).dropped.unwrap();
        assert!(
            d.contains("(torn, or its length is damaged)")
                && d.contains(&format!("the {tail} bytes from offset {}", starts[3]))
                && d.contains("cannot be counted"),
            "{d}"
        );
        // A length made shorter lands inside the record: not counted either.
        let mut b = bytes.clone();
        b[starts[3]] ^= 0x04;
        let d = read_with(&b).dropped.unwrap();
        assert!(d.contains("cannot be counted"), "{d}");
        // The last record alone.
        let mut b = bytes.clone();
        let n = b.len();
        b[n - 2] ^= 0x01;
        let d = read_with(&b).dropped.unwrap();
        assert!(
            d.contains(&format!(
                "that last record ({} bytes) was dropped",
                n - starts[9]
            )),
            "{d}"
        );
    }

    #[test]
    fn a_file_that_is_not_a_journal_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join(JOURNAL_FILE);
        assert!(read::<u64>(&p).unwrap().is_none());
        fs::write(&p, b"hello").unwrap();
        let e = read::<u64>(&p).unwrap_err().to_string();
        assert!(e.contains("not a stir journal"), "{e}");
        fs::write(&p, [MAGIC.as_slice(), &[1, 2, 3]].concat()).unwrap();
        let e = read::<u64>(&p).unwrap_err().to_string();
        assert!(e.contains("header is damaged"), "{e}");
    }
}
