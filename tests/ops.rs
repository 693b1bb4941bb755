//! Long runs of the event engine through the real binary: interruption (SIGINT, a second
//! signal, `kill -9`) and `--resume`, damaged journals, a journal of another run, shards
//! through the SLURM array script's per-task body and `stir merge` (the fast estimator's:
//! `tests/ops_drr.rs`).
//!
//! "Identical" means: `msd.csv`, `msd.svg` and `scene.toml` byte for byte, and `summary.csv`
//! cell for cell except `wall_s` (the wall time of the invocation, different on every run).
//! The journal itself is not compared: its records are in completion order and carry each
//! realization's seconds.
//!
//! The scene (`tests/data/ops/engine.toml`) has 24 realizations of about 0.1 s on one thread.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use stir::engine::RealizationSums;
use stir::ops::journal::{self, JOURNAL_FILE};

const REALIZATIONS: usize = 24;
/// Files compared byte for byte.
const IDENTICAL: [&str; 3] = ["msd.csv", "msd.svg", "scene.toml"];

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn scene() -> String {
    repo("tests/data/ops/engine.toml").display().to_string()
}

fn stir_cmd() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_stir"));
    c.env_remove("STIR_PROGRESS_INTERVAL");
    c
}

fn run(args: &[&str]) -> Output {
    stir_cmd()
        .args(args)
        .output()
        .expect("the stir binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The uninterrupted run, once for all tests (kept for the life of the test process).
fn whole() -> &'static Path {
    static DIR: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &DIR.get_or_init(|| {
        let t = tempfile::tempdir().unwrap();
        let out = t.path().join("whole");
        let o = run(&["run", &scene(), "--quiet", "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", text(&o.stderr));
        (t, out)
    })
    .1
}

/// `summary.csv` as (header, cells) without `wall_s`.
fn summary_without_wall(dir: &Path) -> Vec<(String, String)> {
    let t = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
    let mut lines = t.lines();
    let h: Vec<&str> = lines.next().unwrap().split(',').collect();
    let v: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(h.len(), v.len());
    h.iter()
        .zip(&v)
        .filter(|(h, _)| **h != "wall_s")
        .map(|(h, v)| (h.to_string(), v.to_string()))
        .collect()
}

fn cell(dir: &Path, name: &str) -> String {
    summary_without_wall(dir)
        .into_iter()
        .find(|(h, _)| h == name)
        .map(|c| c.1)
        .unwrap_or_else(|| panic!("no {name} in {}", dir.display()))
}

/// `dir` holds the outputs of the uninterrupted run (see the module docs) and nothing that
/// an unfinished run leaves.
fn assert_identical(dir: &Path, what: &str) {
    let w = whole();
    for f in IDENTICAL {
        let (a, b) = (
            std::fs::read(w.join(f)).unwrap(),
            std::fs::read(dir.join(f)),
        );
        assert!(b.as_ref().is_ok_and(|b| *b == a), "{what}: {f} differs");
    }
    assert_eq!(
        summary_without_wall(dir),
        summary_without_wall(w),
        "{what}: summary.csv"
    );
    assert_eq!(cell(dir, "status"), "complete", "{what}");
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        assert!(!n.starts_with('.'), "{what}: {n} left in {}", dir.display());
    }
}

/// Valid records in the journal of `dir` (0 while there is none), and why a tail was dropped.
fn journaled(dir: &Path) -> (usize, Option<String>) {
    match journal::read::<RealizationSums>(&dir.join(JOURNAL_FILE)) {
        Ok(Some(l)) => (l.entries.len(), l.dropped),
        _ => (0, None),
    }
}

/// Start a run of the scene into `dir` (one thread).
fn spawn(dir: &Path, extra: &[&str]) -> Child {
    stir_cmd()
        .args(["run", &scene(), "--quiet", "--out", dir.to_str().unwrap()])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Wait until the journal of `dir` holds at least `n` records.
fn wait_for_records(dir: &Path, n: usize, child: &mut Child) {
    let start = Instant::now();
    while journaled(dir).0 < n {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before {n} records"
        );
        assert!(start.elapsed() < Duration::from_secs(60), "no {n} records");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

fn resume(dir: &Path, env: &[(&str, &str)]) -> Output {
    let mut c = stir_cmd();
    c.args(["run", &scene(), "--resume", "--out", dir.to_str().unwrap()]);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

/// SIGINT a third of the way through: exit code 3, a valid journal, partial outputs marked
/// so in `summary.csv`, no stray file; `--resume` finishes it (with progress lines that say how
/// much came from the journal) and gives the uninterrupted run's outputs.
#[test]
fn sigint_after_a_third_then_resume_is_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let mut child = spawn(&dir, &[]);
    wait_for_records(&dir, REALIZATIONS / 3, &mut child);
    signal(&child, "-INT");
    let out = child.wait_with_output().unwrap();
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("error: interrupted after "), "{err}");
    assert!(err.contains("--resume --out"), "{err}");
    let (done, dropped) = journaled(&dir);
    assert_eq!(dropped, None);
    assert!((REALIZATIONS / 3..REALIZATIONS).contains(&done), "{done}");
    assert_eq!(cell(&dir, "status"), "partial");
    assert_eq!(cell(&dir, "realizations"), done.to_string());
    assert_eq!(cell(&dir, "realizations_planned"), REALIZATIONS.to_string());
    for e in std::fs::read_dir(&dir).unwrap().flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        assert!(!n.starts_with('.'), "{n} left after the interruption");
    }

    let r = resume(&dir, &[("STIR_PROGRESS_INTERVAL", "0.02")]);
    let err = text(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert!(
        err.contains(&format!("resuming: {done} realizations from")),
        "{err}"
    );
    assert!(
        err.contains(&format!("/{} realizations after", REALIZATIONS - done))
            && err.contains(&format!(
                "{done} of {REALIZATIONS} realizations from the journal"
            )),
        "progress of the resumed run: {err}"
    );
    assert_eq!(journaled(&dir), (REALIZATIONS, None));
    assert_identical(&dir, "after SIGINT and --resume");
}

/// Two signals back to back (as when a scheduler signals a whole job and the job's script
/// passes its own on): the second, within a second of the first, is the same request, so the
/// run still ends with exit code 3, its partial set and no lock or staging folder; the journal
/// is valid and `--resume` gives the uninterrupted run's outputs.
#[test]
fn two_signals_end_the_run_with_exit_code_3_and_a_valid_journal() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let mut child = spawn(&dir, &[]);
    wait_for_records(&dir, 4, &mut child);
    signal(&child, "-TERM");
    signal(&child, "-TERM");
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", text(&out.stderr));
    let (done, dropped) = journaled(&dir);
    assert!(done >= 4 && dropped.is_none(), "{done} {dropped:?}");
    assert_eq!(cell(&dir, "status"), "partial", "{}", text(&out.stderr));
    for e in std::fs::read_dir(&dir).unwrap().flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        assert!(!n.starts_with('.'), "{n} left after two signals");
    }
    let r = resume(&dir, &[]);
    assert!(r.status.success(), "{}", text(&r.stderr));
    assert_identical(&dir, "after two signals and --resume");
}

/// `kill -9` mid-run leaves the lock, a staging folder and the journal; `--resume` takes the
/// folder over and gives the uninterrupted run's outputs.
#[test]
fn kill_9_mid_run_then_resume_is_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let mut child = spawn(&dir, &[]);
    wait_for_records(&dir, REALIZATIONS / 2, &mut child);
    signal(&child, "-KILL");
    let st = child.wait().unwrap();
    assert_eq!(st.code(), None, "killed: {st:?}");
    assert!(dir.join(".stir.lock").exists());
    let (done, _) = journaled(&dir);
    assert!(done >= REALIZATIONS / 2, "{done}");
    let r = resume(&dir, &[]);
    assert!(r.status.success(), "{}", text(&r.stderr));
    assert_eq!(journaled(&dir), (REALIZATIONS, None));
    assert_identical(&dir, "after kill -9 and --resume");
}

/// A journal whose last record is cut short, or has a flipped byte: the record is dropped
/// (and said so), redone, and the outputs are the uninterrupted run's.
#[test]
fn a_truncated_or_corrupt_last_record_is_dropped_and_redone() {
    let full = std::fs::read(whole().join(JOURNAL_FILE)).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    for (what, bytes, word) in [
        ("truncated", full[..full.len() - 100].to_vec(), "torn"),
        (
            "corrupt",
            {
                let mut b = full.clone();
                let n = b.len();
                b[n - 40] ^= 0x01;
                b
            },
            "corrupt",
        ),
    ] {
        let dir = tmp.path().join(what);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(JOURNAL_FILE), &bytes).unwrap();
        let (n, dropped) = journaled(&dir);
        assert_eq!(n, REALIZATIONS - 1, "{what}");
        assert!(dropped.unwrap().contains(word), "{what}");
        let r = resume(&dir, &[]);
        let err = text(&r.stderr);
        assert!(r.status.success(), "{what}: {err}");
        assert!(
            err.contains(&format!("{}: ", dir.join(JOURNAL_FILE).display()))
                && err.contains("that last record (")
                && err.contains("bytes) was dropped and is redone")
                && err.contains(word),
            "{what}: {err}"
        );
        assert!(
            err.contains(&format!("resuming: {} realizations", REALIZATIONS - 1)),
            "{err}"
        );
        assert_eq!(journaled(&dir), (REALIZATIONS, None), "{what}");
        assert_identical(&dir, what);
    }
}

/// A flipped byte in a record in the middle of the journal: that record and every one after it
/// are dropped (the writer appends after the valid prefix), the message counts them (the issue
/// found "the last record was dropped" for 79 of 156), they are redone, and the outputs are
/// the uninterrupted run's.
#[test]
fn a_corrupt_record_mid_journal_is_counted_with_those_after_it_and_redone() {
    let full = std::fs::read(whole().join(JOURNAL_FILE)).unwrap();
    // The frames' starts, walked by their length fields (8 bytes of magic, then the header).
    let mut starts = Vec::new();
    let mut at = 8;
    while at < full.len() {
        starts.push(at);
        at += 12 + u32::from_le_bytes(full[at..at + 4].try_into().unwrap()) as usize;
    }
    assert_eq!(
        starts.len(),
        1 + REALIZATIONS,
        "header and one frame a realization"
    );
    let bad = 1 + REALIZATIONS / 3;
    let mut bytes = full.clone();
    bytes[starts[bad] + 40] ^= 0x02;
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("mid");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(JOURNAL_FILE), &bytes).unwrap();
    let kept = bad - 1;
    let lost = REALIZATIONS - kept;
    let r = resume(&dir, &[]);
    let err = text(&r.stderr);
    assert!(r.status.success(), "{err}");
    let wanted = format!(
        "{}: the frame at offset {} fails its check (corrupt); {lost} records from offset {} to \
         the end ({} bytes) were dropped and are redone",
        dir.join(JOURNAL_FILE).display(),
        starts[bad],
        starts[bad],
        full.len() - starts[bad]
    );
    assert!(err.contains(&wanted), "{wanted}\nnot in\n{err}");
    assert!(
        err.contains(&format!("resuming: {kept} realizations")),
        "{err}"
    );
    assert_eq!(journaled(&dir), (REALIZATIONS, None));
    assert_identical(&dir, "a corrupt record mid-journal");
}

/// `--resume` with the journal of another scene, or of the same scene with another seed, is
/// refused with exit code 2 and a message naming both runs; the journal is left as it was.
#[test]
fn a_journal_of_another_run_is_refused_with_exit_code_2() {
    let full = std::fs::read(whole().join(JOURNAL_FILE)).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("other");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(JOURNAL_FILE), &full).unwrap();
    let d = dir.to_str().unwrap();
    let other = repo("tests/golden/scenes/straight_antipodal.toml");
    for (args, wanted) in [
        (
            vec!["run", other.to_str().unwrap(), "--resume", "--out", d],
            "scene \"straight_antipodal\"",
        ),
        (
            vec!["run", &scene(), "--seed", "8", "--resume", "--out", d],
            "seed 8",
        ),
        (
            vec!["run", &scene(), "--shard", "1/2", "--resume", "--out", d],
            "shard 1/2",
        ),
    ] {
        let o = run(&args);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(
            err.starts_with("error: ")
                && err.contains("journal was written for scene \"ops_engine\"")
                && err.contains(wanted)
                && err.contains("run without --resume to start over"),
            "{args:?}: {err}"
        );
        assert_eq!(std::fs::read(dir.join(JOURNAL_FILE)).unwrap(), full);
    }
}

/// The per-task body of `scripts/slurm/stir-array.sbatch` with the variables SLURM sets:
/// `bash script SCENE OUTDIR` as array task `task` of 1..4.
fn array_task(outdir: &Path, task: u32, restarts: u32, bin: &Path) -> Child {
    Command::new("bash")
        .arg(repo("scripts/slurm/stir-array.sbatch"))
        .args([&scene(), outdir.to_str().unwrap()])
        .env("STIR", env!("CARGO_BIN_EXE_stir"))
        .env(
            "PATH",
            format!("{}:{}", bin.display(), std::env::var("PATH").unwrap()),
        )
        .env("SLURM_JOB_ID", format!("{}", 100 + task))
        .env("SLURM_ARRAY_JOB_ID", "99")
        .env("SLURM_ARRAY_TASK_ID", task.to_string())
        .env("SLURM_ARRAY_TASK_COUNT", "4")
        .env("SLURM_ARRAY_TASK_MIN", "1")
        .env("SLURM_ARRAY_TASK_MAX", "4")
        .env("SLURM_CPUS_PER_TASK", "1")
        .env("SLURM_RESTART_COUNT", restarts.to_string())
        .env_remove("STIR_PROGRESS_INTERVAL")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Four shards through the SLURM array script (task 2 is sent the time-limit signal SIGUSR1,
/// requeues itself through `scontrol`, and its requeued run resumes), then `stir merge` through the merge
/// script: the uninterrupted run's outputs. Merging three of the four names the missing one;
/// a shard given twice, or one that is not finished, is refused too (exit code 2).
#[test]
fn four_shards_through_the_slurm_script_merge_into_the_whole_run() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("job");
    // A stand-in for scontrol that logs its arguments.
    let bin = tmp.path().join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let log = tmp.path().join("scontrol.log");
    let fake = bin.join("scontrol");
    std::fs::write(
        &fake,
        format!("#!/bin/sh\necho \"$@\" >> {}\n", log.display()),
    )
    .unwrap();
    Command::new("chmod").arg("+x").arg(&fake).status().unwrap();

    let shard = |i: u32| out.join(format!("shard-{i}-of-4"));
    for task in [1, 3, 4] {
        let o = array_task(&out, task, 0, &bin).wait_with_output().unwrap();
        assert!(o.status.success(), "task {task}: {}", text(&o.stderr));
    }
    // Task 2, stopped by the time-limit signal (SIGUSR1, 5 minutes before) after two records.
    let mut t2 = array_task(&out, 2, 0, &bin);
    wait_for_records(&shard(2), 2, &mut t2);
    signal(&t2, "-USR1");
    let o = t2.wait_with_output().unwrap();
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.contains("shard 2/4 stopped before the time limit; requeueing"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&log).unwrap(), "requeue 99_2\n");
    assert_eq!(cell(&shard(2), "status"), "partial");
    assert_eq!(cell(&shard(2), "shard"), "2/4");

    let m = |dirs: &[PathBuf], to: &Path| {
        let mut c = stir_cmd();
        c.arg("merge").args(dirs).arg("--out").arg(to);
        c.output().unwrap()
    };
    let merged = out.join("merged");
    // An unfinished shard is refused, with the command that finishes it.
    let o = m(&[shard(1), shard(2), shard(3), shard(4)], &merged);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("shard 2/4 holds")
            && err.contains("realizations (interrupted?); ")
            && err.contains("--shard 2/4 --resume"),
        "{err}"
    );
    assert!(!merged.exists());

    // The requeued task 2 resumes.
    let o = array_task(&out, 2, 1, &bin).wait_with_output().unwrap();
    let err = text(&o.stderr);
    assert!(o.status.success(), "task 2 requeued: {err}");
    assert!(
        err.contains("(restart 1)") && err.contains("resuming: "),
        "{err}"
    );
    assert_eq!(cell(&shard(2), "status"), "complete");
    let sizes: Vec<String> = (1..=4).map(|i| cell(&shard(i), "realizations")).collect();
    assert_eq!(sizes, ["6", "6", "6", "6"]);

    // Three of four: the missing one is named.
    let o = m(&[shard(1), shard(2), shard(4)], &merged);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("shard 3/4 is missing"), "{err}");
    let o = m(&[shard(1), shard(2), shard(3), shard(3)], &merged);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("shard 3/4 is given twice"));
    assert!(!merged.exists());
    // A copy of shard 3 whose journal has a flipped byte in its third record of six: the
    // merge says that the journal is damaged and what --resume will redo, not "interrupted?".
    let damaged = tmp.path().join("shard-3-damaged");
    std::fs::create_dir_all(&damaged).unwrap();
    for e in std::fs::read_dir(shard(3)).unwrap().flatten() {
        std::fs::copy(e.path(), damaged.join(e.file_name())).unwrap();
    }
    let mut bytes = std::fs::read(damaged.join(JOURNAL_FILE)).unwrap();
    let mut at = 8;
    let mut starts = Vec::new();
    while at < bytes.len() {
        starts.push(at);
        at += 12 + u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
    }
    assert_eq!(starts.len(), 7, "header and 6 records");
    bytes[starts[3] + 30] ^= 0x01;
    std::fs::write(damaged.join(JOURNAL_FILE), &bytes).unwrap();
    let o = m(&[shard(1), shard(2), damaged.clone(), shard(4)], &merged);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let wanted = format!(
        "shard 3/4 holds 2 of its 6 realizations (its journal is damaged; with --resume: the \
         frame at offset {} fails its check (corrupt); 4 records from offset {} to the end",
        starts[3], starts[3]
    );
    assert!(err.contains(&wanted), "{wanted}\nnot in\n{err}");
    assert!(!merged.exists());

    let o = Command::new("bash")
        .arg(repo("scripts/slurm/stir-merge.sbatch"))
        .args([out.to_str().unwrap(), "4"])
        .env("STIR", env!("CARGO_BIN_EXE_stir"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert_identical(&merged, "four shards merged");
    // The merged folder holds the journal of the whole run: --resume finds it done.
    assert_eq!(journaled(&merged), (REALIZATIONS, None));
    let r = resume(&merged, &[]);
    assert!(r.status.success(), "{}", text(&r.stderr));
    assert!(text(&r.stderr).contains(&format!("resuming: {REALIZATIONS} realizations")));
    assert_identical(&merged, "merged, then --resume");
}

/// `--shard` that cannot be run is refused with exit code 2 before the output folder is
/// created: more shards than realizations, a shard out of range, a scene whose
/// `[measure.drr]` stops on a relative error (its blocks cannot be split), `--resume` or
/// `--shard` on `stir drr` without `--out`.
#[test]
fn impossible_shards_are_refused_before_the_folder_is_touched() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("never");
    let o = out.to_str().unwrap();
    let quickstart = repo("scenarios/quickstart.toml");
    for (args, wanted) in [
        (
            vec!["run", &scene(), "--shard", "3/25", "--out", o],
            "fewer than 25 shards",
        ),
        (
            vec!["run", &scene(), "--shard", "5/4", "--out", o],
            "must be I/N with integers 1 ≤ I ≤ N",
        ),
        (
            vec!["run", &scene(), "--shard", "0/4", "--out", o],
            "must be I/N",
        ),
        (
            vec![
                "run",
                quickstart.to_str().unwrap(),
                "--shard",
                "1/2",
                "--out",
                o,
            ],
            "its blocks cannot be split",
        ),
        (vec!["drr", "--shard", "1/2"], "--out"),
        (vec!["drr", "--resume"], "--out"),
    ] {
        let r = run(&args);
        let err = text(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(wanted), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} created the folder");
    }
}
