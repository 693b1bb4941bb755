//! Output writers: atomic file writes, CSV tables and SVG plots.
//!
//! Every file is written whole or not at all ([`atomic_write`]): a run that is interrupted or
//! fails leaves either the previous file or none, never a truncated one. No NaN or infinity is
//! ever written: [`write_csv`] and [`write_csv_to`] refuse rows holding one, and the plots skip
//! such points.

pub mod lock;
mod plot;
pub mod set;

pub use plot::{
    msd_svg, panels_svg, pdf_svg, ratio_svg, Dash, DiffusionLine, HLine, Marker, MsdFit, MsdPlot,
    PanelPlot, PdfCurve, PdfPlot, Point, RatioPanel, RatioPlot, Series, Style, PALETTE,
};
pub use set::{OutputError, OutputSet};

use serde::Serialize;
use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Write `bytes` to `path` atomically: into a fresh temporary file in the same directory,
/// flushed to disk (`fsync`), then renamed over `path`. On any error the temporary file is
/// removed and an existing `path` is left untouched. The directory must exist.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let file_name = path.file_name().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{}: not a file path", path.display()),
        )
    })?;
    // Unique per process and call, so concurrent writers never share a temporary file.
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let (tmp, mut file) = loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let mut name = std::ffi::OsString::from(".");
        name.push(file_name);
        name.push(format!(".{}.{n}.tmp", std::process::id()));
        let tmp = dir.join(name);
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => break (tmp, f),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    };
    let result = file
        .write_all(bytes)
        .and_then(|()| file.sync_all())
        .and_then(|()| {
            drop(file);
            fs::rename(&tmp, path)
        });
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(e);
    }
    // Make the rename itself durable; not every platform can open a directory, so best effort.
    if let Ok(d) = File::open(&dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Write `rows` as CSV to `path` atomically, with a header row taken from the serde field
/// names of `T`. An empty `rows` writes an empty file. Refuses (with
/// `io::ErrorKind::InvalidData`, writing nothing) any row holding a NaN or infinite number.
pub fn write_csv<T: Serialize>(path: &Path, rows: &[T]) -> io::Result<()> {
    let bytes = csv_bytes(rows)?;
    atomic_write(path, &bytes)
}

/// `rows` as CSV bytes with a header from the serde field names of `T`, refusing (with
/// `io::ErrorKind::InvalidData`) any row holding a NaN or infinite number.
pub fn csv_of<T: Serialize>(rows: &[T]) -> io::Result<Vec<u8>> {
    csv_bytes(rows)
}

/// Write `rows` as CSV (header from serde field names) to any writer, e.g. standard output
/// for `stir drr --csv`. The table is built and checked first (no NaN or infinity), so on a
/// bad value nothing is written.
pub fn write_csv_to<W: Write, T: Serialize>(mut w: W, rows: &[T]) -> io::Result<()> {
    let bytes = csv_bytes(rows)?;
    w.write_all(&bytes)?;
    w.flush()
}

/// The CSV text of `rows`, checked for non-finite numbers.
fn csv_bytes<T: Serialize>(rows: &[T]) -> io::Result<Vec<u8>> {
    let mut wtr = csv::Writer::from_writer(Vec::new());
    for r in rows {
        wtr.serialize(r).map_err(io::Error::other)?;
    }
    let bytes = wtr
        .into_inner()
        .map_err(|e| io::Error::other(e.to_string()))?;
    check_finite(&bytes)?;
    Ok(bytes)
}

/// Reject CSV text whose fields include the csv crate's spellings of non-finite floats.
fn check_finite(bytes: &[u8]) -> io::Result<()> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(bytes);
    let header = rdr.headers().map_err(io::Error::other)?.clone();
    for (i, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(io::Error::other)?;
        for (j, f) in rec.iter().enumerate() {
            if matches!(f, "NaN" | "inf" | "-inf") {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!(
                        "refusing to write a non-finite number: row {}, column {:?} = {f}",
                        i + 1,
                        header.get(j).unwrap_or("?")
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The manifest of an output set: what ran (stir version, scene name, seed, the fingerprint of
/// the resolved scene text `scene_toml`, the vector path) as TOML; the set appends its files.
pub fn manifest(name: &str, seed: u64, scene_toml: &str) -> String {
    let mut t = toml::Table::new();
    t.insert("stir_version".into(), env!("CARGO_PKG_VERSION").into());
    t.insert("scene".into(), name.into());
    t.insert(
        "seed".into(),
        toml::Value::Integer(i64::try_from(seed).unwrap_or(i64::MAX)),
    );
    t.insert(
        "scene_hash".into(),
        format!("{:016x}", set::fnv1a64(scene_toml.as_bytes())).into(),
    );
    t.insert("simd".into(), crate::simd::SimdPath::detect().name().into());
    format!(
        "# What produced the files of this folder (written last, when the set is complete).\n{}",
        toml::to_string(&t).unwrap_or_default()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct Row {
        lambda: f64,
        d: f64,
        n: u64,
    }

    fn leftovers(dir: &Path) -> Vec<String> {
        fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".tmp"))
            .collect()
    }

    #[test]
    fn atomic_write_replaces_whole_file_and_leaves_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        atomic_write(&p, &vec![b'x'; 100_000]).unwrap();
        atomic_write(&p, b"short").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"short");
        assert!(leftovers(dir.path()).is_empty());
    }

    #[test]
    fn failed_atomic_write_keeps_old_target_and_removes_temp() {
        let dir = tempfile::tempdir().unwrap();
        // Renaming a file over a non-empty directory fails after the temp file is written.
        let target = dir.path().join("out");
        fs::create_dir(&target).unwrap();
        fs::write(target.join("keep"), b"old").unwrap();
        assert!(atomic_write(&target, b"new").is_err());
        assert_eq!(fs::read(target.join("keep")).unwrap(), b"old");
        assert!(
            leftovers(dir.path()).is_empty(),
            "{:?}",
            leftovers(dir.path())
        );
        // A missing directory is an error and creates nothing.
        let missing = dir.path().join("no/such/dir/f.csv");
        assert!(atomic_write(&missing, b"x").is_err());
        assert!(!dir.path().join("no").exists());
    }

    #[test]
    fn csv_has_serde_header_and_refuses_nan() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.csv");
        let rows = [
            Row {
                lambda: 1.5,
                d: 2e-7,
                n: 3,
            },
            Row {
                lambda: 10.0,
                d: 0.25,
                n: 4,
            },
        ];
        write_csv(&p, &rows).unwrap();
        let text = fs::read_to_string(&p).unwrap();
        assert_eq!(text, "lambda,d,n\n1.5,2e-7,3\n10.0,0.25,4\n");
        let mut out = Vec::new();
        write_csv_to(&mut out, &rows).unwrap();
        assert_eq!(out, text.as_bytes());

        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let r = [Row {
                lambda: 1.0,
                d: bad,
                n: 1,
            }];
            let e = write_csv(&p, &r).unwrap_err();
            assert_eq!(e.kind(), io::ErrorKind::InvalidData);
            assert!(e.to_string().contains("\"d\""), "{e}");
            let mut out = Vec::new();
            assert!(write_csv_to(&mut out, &r).is_err());
            assert!(out.is_empty());
        }
        // The good file is still there, unchanged.
        assert_eq!(fs::read_to_string(&p).unwrap(), text);
    }
}
