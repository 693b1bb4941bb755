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
                l.dropped.map(|d| format!("{}: {d}", path.display())),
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
    /// The journal's path, why its tail was dropped (a torn or corrupt record) and how many
    /// records it held, if it was (`journal::Loaded::dropped`).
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::journal::{FORMAT, JOURNAL_FILE};

    fn header(range: (u64, u64)) -> Header {
        Header {
            format: FORMAT,
            stir_version: "0.0.0".into(),
            kind: "block".into(),
            scene: "t".into(),
            scene_hash: "00".into(),
            seed: 1,
            total: 6,
            shard: None,
            range,
            scene_toml: String::new(),
            params: String::new(),
        }
    }

    #[test]
    fn recorded_units_are_resumed_within_the_range_and_another_run_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join(JOURNAL_FILE);
        let head = header((0, 6));
        let o = Journal::<Vec<f64>>::open(&p, &head, true).unwrap();
        assert!(o.done.is_empty() && o.dropped.is_none());
        for i in [4u64, 1, 5] {
            assert!(o.journal.record(i, &vec![i as f64 / 3.0], 0.25));
        }
        o.journal.finish().unwrap();
        let o = Journal::<Vec<f64>>::open(&p, &head, true).unwrap();
        let done: Vec<(u64, f64)> = o.done.iter().map(|(i, s)| (*i, s[0])).collect();
        assert_eq!(done, [(1, 1.0 / 3.0), (4, 4.0 / 3.0), (5, 5.0 / 3.0)]);
        drop(o);
        let mut other = head.clone();
        other.params = "{\"times\":[1.0]}".into();
        let e = Journal::<Vec<f64>>::open(&p, &other, true).unwrap_err();
        assert!(matches!(e, JournalError::Mismatch { .. }), "{e}");
        // Without resume a new journal replaces the old one.
        let o = Journal::<Vec<f64>>::open(&p, &other, false).unwrap();
        assert!(o.done.is_empty());
    }
}
