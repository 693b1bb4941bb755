//! The journal of a driven run: the units already in a compatible journal are resumed, and
//! every unit completed is appended as it completes ([`Journal::record`]), whatever its sums'
//! type and whatever a unit is called (the header's `kind`).

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Mutex;

use serde::de::DeserializeOwned;
use serde::Serialize;

use super::journal::{self, Entry, Header, JournalError, JournalWriter};

/// The journal at `path` for a run with header `head`: with `resume`, its valid records and a
/// writer after them (refusing another run's journal); otherwise a new journal.
#[allow(clippy::type_complexity)]
pub fn open_journal<T: DeserializeOwned>(
    path: &Path,
    head: &Header,
    resume: bool,
) -> Result<(Vec<Entry<T>>, JournalWriter, Option<String>), JournalError> {
    if resume {
        match journal::read::<T>(path)? {
            Some(l) if !l.header.compatible(head) => Err(JournalError::Mismatch {
                path: path.display().to_string(),
                found: l.header.describe(),
                wanted: head.describe(),
            }),
            Some(l) => Ok((
                l.entries,
                JournalWriter::append_to(path, l.valid_len)?,
                l.dropped,
            )),
            None => Ok((Vec::new(), JournalWriter::create(path, head)?, None)),
        }
    } else {
        Ok((Vec::new(), JournalWriter::create(path, head)?, None))
    }
}

/// An open journal of completed units with sums `S`.
#[derive(Debug)]
pub struct Journal<S> {
    writer: Mutex<JournalWriter>,
    failure: Mutex<Option<JournalError>>,
    _sums: std::marker::PhantomData<fn(&S)>,
}

/// What [`Journal::open`] found.
#[derive(Debug)]
pub struct Opened<S> {
    /// The journal, for the units to come.
    pub journal: Journal<S>,
    /// The units of the header's range already journaled, by index (for
    /// `super::Driver::resume`).
    pub done: BTreeMap<u64, S>,
    /// Why the journal's tail was dropped (a torn or corrupt last record), if it was.
    pub dropped: Option<String>,
}

impl<S: Serialize + DeserializeOwned> Journal<S> {
    /// Open the journal at `path` for `head`'s run: continue a compatible one when `resume`
    /// (another run's is refused), else start a new one.
    pub fn open(path: &Path, head: &Header, resume: bool) -> Result<Opened<S>, JournalError> {
        let (entries, writer, dropped) = open_journal::<S>(path, head, resume)?;
        let range = head.range.0..head.range.1;
        let done = entries
            .into_iter()
            .filter(|e| range.contains(&e.index))
            .map(|e| (e.index, e.sums))
            .collect();
        Ok(Opened {
            journal: Journal {
                writer: Mutex::new(writer),
                failure: Mutex::new(None),
                _sums: std::marker::PhantomData,
            },
            done,
            dropped,
        })
    }

    /// Append unit `index`'s sums and the seconds it took; `false` (the first error kept for
    /// [`Journal::finish`]) when the journal cannot be written.
    pub fn record(&self, index: u64, sums: &S, seconds: f64) -> bool {
        let entry = Entry {
            index,
            seconds,
            sums,
        };
        let result = match self.writer.lock() {
            Ok(mut w) => w.append(&entry),
            // A worker panicked while appending: the process is going down anyway.
            Err(_) => Ok(()),
        };
        match result {
            Ok(()) => true,
            Err(e) => {
                if let Ok(mut f) = self.failure.lock() {
                    f.get_or_insert(e);
                }
                false
            }
        }
    }

    /// Flush the journal to disk; the first error of a [`Journal::record`], if any.
    pub fn finish(self) -> Result<(), JournalError> {
        if let Some(e) = self.failure.into_inner().ok().flatten() {
            return Err(e);
        }
        match self.writer.into_inner() {
            Ok(mut w) => w.sync(),
            Err(_) => Ok(()),
        }
    }
}
