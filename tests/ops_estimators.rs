//! The estimators' journals through the real binary: `stir split`, `stir pdf`, `stir scan` and
//! a `[measure.split]` scene run as shards and merged by `stir merge`, and `stir split` and
//! `stir scan` interrupted by SIGINT then continued with `--resume`. The fast estimator's:
//! `tests/ops_drr.rs`; the event engine's: `tests/ops.rs`.
//!
//! "Identical" means every CSV cell except `wall_s` (the invocation's wall time), and every
//! other output (`scene.toml`, the SVG plots, the prediction's CSV files, which hold no wall
//! time) byte for byte.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use stir::ops::journal::{self, JOURNAL_FILE};

fn stir_cmd() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_stir"));
    c.env_remove("STIR_PROGRESS_INTERVAL");
    c
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", text(&o.stderr));
}

/// A CSV file's cells without the `wall_s` column.
fn cells_without_wall(path: &Path) -> Vec<Vec<String>> {
    let t = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = t.lines();
    let h: Vec<&str> = lines.next().unwrap().split(',').collect();
    let keep: Vec<usize> = (0..h.len()).filter(|&i| h[i] != "wall_s").collect();
    std::iter::once(h)
        .chain(lines.map(|l| l.split(',').collect()))
        .map(|r| keep.iter().map(|&i| r[i].to_string()).collect())
        .collect()
}

fn bytes(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Run `args` with `--shard i/n --out <tmp>/s<i>` for each shard, then `stir merge` them into
/// `<tmp>/merged`; the shard folders.
fn shards_and_merge(tmp: &Path, args: &[&str], n: u64) -> Vec<PathBuf> {
    let dirs: Vec<PathBuf> = (1..=n).map(|i| tmp.join(format!("s{i}"))).collect();
    // In reverse order: a shard needs nothing from another.
    for (i, d) in dirs.iter().enumerate().rev() {
        let o = stir_cmd()
            .args(args)
            .args(["--shard", &format!("{}/{n}", i + 1), "--out"])
            .arg(d)
            .output()
            .unwrap();
        ok(&o);
    }
    let mut c = stir_cmd();
    c.arg("merge");
    for d in dirs.iter().rev() {
        c.arg(d);
    }
    let o = c.arg("--out").arg(tmp.join("merged")).output().unwrap();
    ok(&o);
    dirs
}

/// The split's flags for these tests: β = 1, λ = 10, on one thread.
const SPLIT: [&str; 9] = [
    "split",
    "--beta",
    "1",
    "--lambda",
    "10",
    "--threads",
    "1",
    "--quiet",
    "--csv",
];

/// `stir split --samples` as 3 shards of blocks, merged: `split.csv` cell for cell (except
/// `wall_s`) and `scene.toml` byte for byte as the split in one piece, whose `split.csv` is
/// the row it prints; a shard alone holds fewer samples; 2 of 3 shards name the missing one.
#[test]
fn split_three_shards_merge_into_the_split_in_one_piece() {
    let tmp = tempfile::tempdir().unwrap();
    let p = |n: &str| tmp.path().join(n);
    let args = [&SPLIT[..], &["--samples", "6e4"]].concat();
    let whole = stir_cmd()
        .args(&args)
        .arg("--out")
        .arg(p("whole"))
        .output()
        .unwrap();
    ok(&whole);
    std::fs::write(p("printed.csv"), &whole.stdout).unwrap();
    assert_eq!(
        cells_without_wall(&p("printed.csv")),
        cells_without_wall(&p("whole").join("split.csv"))
    );
    let dirs = shards_and_merge(tmp.path(), &args, 3);
    let csv = |d: &Path| cells_without_wall(&d.join("split.csv"));
    assert_eq!(csv(&p("merged")), csv(&p("whole")));
    assert_ne!(csv(&dirs[0]), csv(&p("whole")));
    assert_eq!(
        bytes(&p("merged").join("scene.toml")),
        bytes(&p("whole").join("scene.toml"))
    );
    let o = stir_cmd()
        .arg("merge")
        .args([&dirs[0], &dirs[2]])
        .arg("--out")
        .arg(p("two"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("shard 2/3 is missing"),
        "{}",
        text(&o.stderr)
    );
    assert!(!p("two").exists());
}

/// `stir pdf` at two times as 3 shards of its groups of blocks (a shard ends inside a time),
/// merged: `prediction.csv` and `log_phi.csv` byte for byte as the prediction in one piece,
/// whose CSV is what `stir pdf --csv` prints; a shard writes no prediction.
#[test]
fn pdf_three_shards_merge_into_the_prediction_in_one_piece() {
    let tmp = tempfile::tempdir().unwrap();
    let p = |n: &str| tmp.path().join(n);
    let args = [
        "pdf",
        "--t",
        "30,300",
        "--box",
        "400",
        "--samples",
        "12000",
        "--threads",
        "1",
        "--quiet",
        "--csv",
    ];
    let whole = stir_cmd()
        .args(args)
        .arg("--out")
        .arg(p("whole"))
        .output()
        .unwrap();
    ok(&whole);
    assert_eq!(whole.stdout, bytes(&p("whole").join("prediction.csv")));
    let dirs = shards_and_merge(tmp.path(), &args, 3);
    for f in ["prediction.csv", "log_phi.csv", "scene.toml"] {
        assert_eq!(
            bytes(&p("merged").join(f)),
            bytes(&p("whole").join(f)),
            "{f}"
        );
    }
    assert!(!dirs[1].join("prediction.csv").exists());
    // Six groups per time, twelve units: shard 2/3 holds the last two of time 0 and the first
    // two of time 1.
    let l = journal::read::<serde_json::Value>(&dirs[1].join(JOURNAL_FILE))
        .unwrap()
        .unwrap();
    assert_eq!((l.header.total, l.header.range), (12, (4, 8)));
}

/// Run `cmd` until its journal in `dir` holds `n` records, then SIGINT it: exit code 3 and
/// nothing written but the journal and the lock's absence; the records journaled.
fn interrupt_after(mut cmd: Command, dir: &Path, n: usize) -> usize {
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let file = dir.join(JOURNAL_FILE);
    let start = Instant::now();
    let records = || {
        journal::read::<serde_json::Value>(&file)
            .ok()
            .flatten()
            .map_or(0, |l| l.entries.len())
    };
    while records() < n {
        assert!(
            child.try_wait().unwrap().is_none(),
            "ended before {n} units"
        );
        assert!(start.elapsed() < Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(5));
    }
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("--resume"), "{}", text(&o.stderr));
    let left: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, [JOURNAL_FILE]);
    records()
}

/// `stir split --out` interrupted by SIGINT after 3 of its 10 blocks (exit code 3, only the
/// journal written), then `--resume`: `split.csv` is the uninterrupted split's, cell for cell
/// except `wall_s`, and the journal was continued, not replaced.
#[test]
fn split_sigint_then_resume_gives_the_same_bits() {
    let tmp = tempfile::tempdir().unwrap();
    let args = [&SPLIT[..], &["--samples", "1.6e5"]].concat();
    let run = |out: &Path, extra: &[&str]| {
        let mut c = stir_cmd();
        c.args(&args).args(extra).arg("--out").arg(out);
        c
    };
    let whole = tmp.path().join("whole");
    ok(&run(&whole, &[]).output().unwrap());
    let dir = tmp.path().join("run");
    let before = interrupt_after(run(&dir, &[]), &dir, 3);
    assert!((3..10).contains(&before), "{before} blocks journaled");
    let first = journal::read::<serde_json::Value>(&dir.join(JOURNAL_FILE))
        .unwrap()
        .unwrap()
        .entries;
    let o = run(&dir, &["--resume"]).output().unwrap();
    ok(&o);
    assert_eq!(
        cells_without_wall(&dir.join("split.csv")),
        cells_without_wall(&whole.join("split.csv"))
    );
    let after = journal::read::<serde_json::Value>(&dir.join(JOURNAL_FILE))
        .unwrap()
        .unwrap()
        .entries;
    assert_eq!(after.len(), 10);
    assert_eq!(after[..first.len()], first[..]);
}

/// The scan's flags for these tests: periodic boxes (16 lags, so a block takes a while), six
/// points, on one thread.
const SCAN: [&str; 15] = [
    "scan",
    "--box",
    "200",
    "--bc",
    "periodic",
    "--points",
    "6",
    "--from",
    "0.1",
    "--to",
    "1",
    "--samples",
    "1.3e5",
    "--threads",
    "1",
];

/// `stir scan` (always journaled in its --out) interrupted by SIGINT after 10 of its 48 blocks,
/// then `--resume`: `scan.csv` cell for cell (except `wall_s`) and `scan.svg` byte for byte as
/// the scan in one piece; and the scan as 3 shards, merged, is the scan in one piece too.
#[test]
fn scan_sigint_then_resume_and_shards_give_the_same_bits() {
    let tmp = tempfile::tempdir().unwrap();
    let p = |n: &str| tmp.path().join(n);
    let run = |out: &Path, extra: &[&str]| {
        let mut c = stir_cmd();
        c.args(SCAN)
            .arg("--quiet")
            .args(extra)
            .arg("--out")
            .arg(out);
        c
    };
    ok(&run(&p("whole"), &[]).output().unwrap());
    let before = interrupt_after(run(&p("run"), &[]), &p("run"), 10);
    assert!((10..48).contains(&before), "{before} blocks journaled");
    ok(&run(&p("run"), &["--resume"]).output().unwrap());
    let same = |d: &Path| {
        assert_eq!(
            cells_without_wall(&d.join("scan.csv")),
            cells_without_wall(&p("whole").join("scan.csv")),
            "{}",
            d.display()
        );
        assert_eq!(
            bytes(&d.join("scan.svg")),
            bytes(&p("whole").join("scan.svg"))
        );
    };
    same(&p("run"));
    let shards = tmp.path().join("shards");
    std::fs::create_dir(&shards).unwrap();
    let args = [&SCAN[..], &["--quiet"]].concat();
    let dirs = shards_and_merge(&shards, &args, 3);
    same(&shards.join("merged"));
    assert!(!dirs[0].join("scan.csv").exists());
}

/// A `[measure.split]` scene (the golden `split_sweep`) through `stir run --shard` in 2
/// shards, merged: `split.csv` (except `wall_s`), `split.svg` and `scene.toml` as the run in
/// one piece; its journal is `journal-split.stir`.
#[test]
fn a_split_sweep_scene_in_two_shards_merges_into_the_whole_run() {
    let tmp = tempfile::tempdir().unwrap();
    let p = |n: &str| tmp.path().join(n);
    let scene = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/golden/scenes/split_sweep.toml"
    );
    let args = ["run", scene, "--threads", "1", "--quiet"];
    let o = stir_cmd()
        .args(args)
        .arg("--out")
        .arg(p("whole"))
        .output()
        .unwrap();
    ok(&o);
    assert!(p("whole").join(stir::ops::SPLIT_JOURNAL_FILE).exists());
    shards_and_merge(tmp.path(), &args, 2);
    assert_eq!(
        cells_without_wall(&p("merged").join("split.csv")),
        cells_without_wall(&p("whole").join("split.csv"))
    );
    for f in ["split.svg", "scene.toml"] {
        assert_eq!(
            bytes(&p("merged").join(f)),
            bytes(&p("whole").join(f)),
            "{f}"
        );
    }
}
