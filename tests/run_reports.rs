//! What a run reports about its own work, through the binary: a resumed run's throughput is
//! that of the realizations it ran (none when all came from the journal), the work estimate
//! names the thread count the run uses, and a merged wall time prints to the nanosecond like a
//! run's own.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use stir::engine::RealizationSums;
use stir::estimate::drr::BlockTally;
use stir::ops::journal::{self, JOURNAL_FILE};

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// The scene of `tests/ops.rs`: 24 realizations of about 0.1 s on one thread.
fn scene() -> String {
    repo("tests/data/ops/engine.toml").display().to_string()
}

fn stir(args: &[&str]) -> Output {
    let o = Command::new(env!("CARGO_BIN_EXE_stir"))
        .args(args)
        .env_remove("STIR_PROGRESS_INTERVAL")
        .output()
        .expect("the stir binary runs");
    assert!(
        o.status.code().is_some_and(|c| c == 0 || c == 3),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A cell of the one-row CSV `file`, as written.
fn cell(file: &Path, name: &str) -> String {
    let t = std::fs::read_to_string(file).unwrap();
    let mut lines = t.lines();
    let h: Vec<&str> = lines.next().unwrap().split(',').collect();
    let v: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = h.iter().position(|c| *c == name).unwrap();
    v[i].to_string()
}

/// The summary's `wall …` line.
fn wall_line(stdout: &[u8]) -> String {
    text(stdout)
        .lines()
        .find(|l| l.trim_start().starts_with("wall "))
        .unwrap_or_else(|| panic!("no wall line: {}", text(stdout)))
        .trim()
        .to_string()
}

fn pairs(sums: &RealizationSums) -> u64 {
    sums.counters.get("pair_evaluations")
}

/// A run interrupted after some realizations and resumed reports the throughput of the
/// realizations it ran (pair evaluations of those, over its wall time), and says how many came
/// from the journal; resumed once more, with all of them journaled, it reports no throughput.
#[test]
fn a_resumed_run_reports_the_throughput_of_the_work_it_did() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let d = dir.to_str().unwrap();
    // Interrupted by SIGINT once 8 realizations are journaled.
    let mut child = Command::new(env!("CARGO_BIN_EXE_stir"))
        .args(["run", &scene(), "--quiet", "--threads", "1", "--out", d])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let path = dir.join(JOURNAL_FILE);
    let start = Instant::now();
    let journaled = |p: &Path| {
        journal::read::<RealizationSums>(p)
            .ok()
            .flatten()
            .map_or(Vec::new(), |l| l.entries)
    };
    while journaled(&path).len() < 8 {
        assert!(child.try_wait().unwrap().is_none(), "ended before 8");
        assert!(start.elapsed() < Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(5));
    }
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    assert_eq!(child.wait().unwrap().code(), Some(3));
    let before: Vec<_> = journaled(&path);
    let k = before.len();
    let pairs_before: u64 = before.iter().map(|e| pairs(&e.sums)).sum();

    let o = stir(&["run", &scene(), "--resume", "--quiet", "--out", d]);
    let line = wall_line(&o.stdout);
    let wanted = format!(
        "for the {} realizations run now ({k} from the journal)",
        24 - k
    );
    assert!(line.contains(&wanted), "{line}");
    let summary = dir.join("summary.csv");
    let total: u64 = cell(&summary, "pair_evaluations").parse().unwrap();
    let wall: f64 = cell(&summary, "wall_s").parse().unwrap();
    let rate: f64 = line
        .split(", ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|r| r.parse().ok())
        .unwrap_or_else(|| panic!("no rate in {line}"));
    let done = (total - pairs_before) as f64 / wall;
    // Printed with four significant digits.
    assert!(
        (rate / done - 1.0).abs() < 1e-3,
        "{rate} against {done}: {line}"
    );

    let o = stir(&["run", &scene(), "--resume", "--quiet", "--out", d]);
    let line = wall_line(&o.stdout);
    assert!(
        line.contains("all 24 realizations from the journal, none run now")
            && !line.contains("evaluations/s"),
        "{line}"
    );
}

/// The first line of standard error of `stir drr` with `args` (a long estimate, killed once it
/// has said what is coming).
fn announcement(args: &[&str]) -> String {
    let mut child = Command::new(env!("CARGO_BIN_EXE_stir"))
        .arg("drr")
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stderr.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let _ = child.kill();
    let _ = child.wait();
    line
}

/// The work estimate is for the reference machine's 2 cores, and says how many threads this
/// run uses: 1 under `--threads 1`, 3 under `--threads 3`.
#[test]
fn the_work_estimate_names_the_threads_the_run_uses() {
    for (threads, wanted) in [
        ("1", "this run uses 1 thread ("),
        ("3", "this run uses 3 threads ("),
    ] {
        let line = announcement(&["--samples", "1e9", "--threads", threads]);
        assert!(
            line.starts_with("stir: estimated work ≈ ")
                && line.contains("on the reference machine's 2 cores; ")
                && line.contains(wanted),
            "--threads {threads}: {line}"
        );
    }
}

/// The nanosecond sum of `seconds`, as the merge forms it.
fn ns_sum(seconds: impl Iterator<Item = f64>) -> f64 {
    let ns: u128 = seconds.map(|s| (s * 1e9).round() as u128).sum();
    ns as f64 / 1e9
}

/// The merged `wall_s` (`summary.csv` of the event engine's shards, `drr.csv` of the
/// estimator's) is the shards' seconds summed to the nanosecond, printed with at most nine
/// decimals as a run's own, not with the float noise of a plain sum.
#[test]
fn a_merged_wall_time_prints_to_the_nanosecond() {
    let tmp = tempfile::tempdir().unwrap();
    let shards: Vec<PathBuf> = (1..=3).map(|i| tmp.path().join(format!("s{i}"))).collect();
    for (i, s) in shards.iter().enumerate() {
        let sh = format!("{}/3", i + 1);
        stir(&[
            "run",
            &scene(),
            "--quiet",
            "--shard",
            &sh,
            "--out",
            s.to_str().unwrap(),
        ]);
    }
    let merged = tmp.path().join("merged");
    let mut args = vec!["merge".to_string()];
    args.extend(shards.iter().map(|s| s.display().to_string()));
    args.extend(["--out".into(), merged.display().to_string()]);
    stir(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let seconds = shards.iter().flat_map(|s| {
        journal::read::<RealizationSums>(&s.join(JOURNAL_FILE))
            .unwrap()
            .unwrap()
            .entries
            .into_iter()
            .map(|e| e.seconds)
    });
    let wall = cell(&merged.join("summary.csv"), "wall_s");
    assert_eq!(wall, ns_sum(seconds).to_string());
    let decimals = wall.split('.').nth(1).map_or(0, str::len);
    assert!(decimals <= 9 && !wall.contains('e'), "{wall}");

    let dshards: Vec<PathBuf> = (1..=2).map(|i| tmp.path().join(format!("d{i}"))).collect();
    for (i, s) in dshards.iter().enumerate() {
        let sh = format!("{}/2", i + 1);
        let out = s.to_str().unwrap();
        stir(&[
            "drr",
            "--samples",
            "65536",
            "--quiet",
            "--shard",
            &sh,
            "--out",
            out,
        ]);
    }
    let dmerged = tmp.path().join("dmerged");
    stir(&[
        "merge",
        dshards[0].to_str().unwrap(),
        dshards[1].to_str().unwrap(),
        "--out",
        dmerged.to_str().unwrap(),
    ]);
    let seconds = dshards.iter().flat_map(|s| {
        journal::read::<BlockTally>(&s.join(JOURNAL_FILE))
            .unwrap()
            .unwrap()
            .entries
            .into_iter()
            .map(|e| e.seconds)
    });
    let wall = cell(&dmerged.join("drr.csv"), "wall_s");
    assert_eq!(wall, ns_sum(seconds).to_string());
}
