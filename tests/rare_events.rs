//! The engine says when a few trapped rides carry its answer: the `rare_events` note of
//! `summary.csv` and the warning on standard output, checked against the counters and the
//! MSD the same run writes.

use std::path::Path;
use std::process::Command;

use stir::measure::msd::MsdPoint;
use stir::measure::msd::{RareEvents, RARE_RIDES, RARE_SHARE};
use stir::measure::observer::Counters;

fn data(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// `(header, the one data row)` of a one-row CSV.
fn one_row(path: &Path) -> (Vec<String>, Vec<String>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().iter().map(String::from).collect();
    let row = r.records().next().unwrap().unwrap();
    (h, row.iter().map(String::from).collect())
}

fn cell<'a>(h: &[String], row: &'a [String], name: &str) -> &'a str {
    let i = h
        .iter()
        .position(|x| x == name)
        .unwrap_or_else(|| panic!("no {name}"));
    &row[i]
}

fn run(scene: &Path, out: &Path) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_stir"))
        .args([
            "run",
            scene.to_str().unwrap(),
            "--quiet",
            "--threads",
            "2",
            "--out",
        ])
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

#[test]
fn a_ride_that_carries_the_msd_is_named_in_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let stdout = run(&data("rare_rides.toml"), &out);
    let (h, row) = one_row(&out.join("summary.csv"));
    let rides: u64 = cell(&h, &row, "rides").parse().unwrap();
    let sq: f64 = cell(&h, &row, "ride_sq_milli").parse::<f64>().unwrap() * 1e-3;
    assert!((1..RARE_RIDES).contains(&rides), "{rides} rides");
    // The share from the files: Σ|Δ_ride|² over MSD(t_last) × its samples.
    let mut msd = csv::Reader::from_path(out.join("msd.csv")).unwrap();
    let mh: Vec<String> = msd.headers().unwrap().iter().map(String::from).collect();
    let last: Vec<String> = msd
        .records()
        .last()
        .unwrap()
        .unwrap()
        .iter()
        .map(String::from)
        .collect();
    let m: f64 = cell(&mh, &last, "msd").parse().unwrap();
    let n: f64 = cell(&mh, &last, "samples").parse().unwrap();
    let share = sq / (m * n);
    assert!(share > RARE_SHARE, "share {share}");
    let note = cell(&h, &row, "rare_events");
    let want = format!(
        "rare events: {rides} trapped ride carries about {:.0}% of the last MSD",
        100.0 * share.min(1.0)
    );
    assert!(note.starts_with(&want), "{note:?} / {want:?}");
    assert!(note.contains("stir split"), "{note}");
    assert!(stdout.contains(&format!("warning: {note}")), "{stdout}");
}

#[test]
fn without_the_near_field_there_is_no_note() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(data("rare_rides.toml"))
        .unwrap()
        .replace("near_field = { radius = 5.0 }\n", "");
    let scene = dir.path().join("far.toml");
    std::fs::write(&scene, text).unwrap();
    let out = dir.path().join("o");
    let stdout = run(&scene, &out);
    let (h, row) = one_row(&out.join("summary.csv"));
    assert_eq!(cell(&h, &row, "rare_events"), "");
    assert!(!stdout.contains("rare events"), "{stdout}");
}

#[test]
fn the_note_needs_few_rides_and_a_large_share() {
    let counters = |rides: u64, sq: f64| {
        let mut c = Counters::default();
        c.0.insert("rides".into(), rides);
        c.0.insert("ride_sq_milli".into(), (sq * 1e3) as u64);
        c
    };
    let last = MsdPoint {
        t: 100.0,
        msd: 1.0,
        msd_stderr: Some(0.1),
        msd_x: 1.0 / 3.0,
        msd_y: 1.0 / 3.0,
        msd_z: 1.0 / 3.0,
        samples: 1000,
        cross: Vec::new(),
    };
    // Σ|Δ|² over all samples is 1000.
    let of = |rides, sq| RareEvents::of(&counters(rides, sq), Some(&last));
    assert_eq!(of(3, 300.0).map(|r| r.rides), Some(3));
    assert!((of(3, 300.0).unwrap().share - 0.3).abs() < 1e-12);
    assert_eq!(of(3, 150.0), None, "share below RARE_SHARE");
    assert_eq!(of(RARE_RIDES, 900.0), None, "enough rides to be sampled");
    assert_eq!(of(0, 0.0), None);
    assert_eq!(RareEvents::of(&counters(3, 300.0), None), None);
    let zero = MsdPoint { msd: 0.0, ..last };
    assert_eq!(RareEvents::of(&counters(3, 300.0), Some(&zero)), None);
}
