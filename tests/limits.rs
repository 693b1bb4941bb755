//! Limits and failures through the real binary: each case runs `stir` in a temporary folder and
//! checks the exit code, the message, what is left in the folder afterwards (nothing for
//! refused work; no lock, staging or temporary file after a run), and the work a run did (its
//! counters) or, for a refusal, that it did none (one error line, no announcement of work).
//!
//! The cases: thread counts, output names, work and memory beyond the limits, locked and stale
//! output folders, interrupted runs, unusable `--out` paths, derived quantities out of the
//! floating-point range, flag names, huge or special scene files, extreme times in outputs,
//! and the progress report.

use std::collections::BTreeSet;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// What a run of the binary gave.
struct Out {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// `stir args…` in `cwd` with extra environment `env`.
fn stir_env(cwd: &Path, args: &[&str], env: &[(&str, &str)]) -> Out {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_stir"));
    cmd.args(args)
        .current_dir(cwd)
        .env_remove("STIR_PROGRESS_INTERVAL");
    for (k, v) in env {
        cmd.env(k, v);
    }
    let o = cmd.output().expect("the stir binary runs");
    Out {
        code: o.status.code(),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

fn stir(cwd: &Path, args: &[&str]) -> Out {
    stir_env(cwd, args, &[])
}

/// Every path under `dir`, relative, sorted (directories end in `/`).
fn listing(dir: &Path) -> BTreeSet<String> {
    fn walk(base: &Path, dir: &Path, out: &mut BTreeSet<String>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let p = e.path();
            let rel = p.strip_prefix(base).unwrap().to_string_lossy().into_owned();
            if p.is_dir() {
                out.insert(format!("{rel}/"));
                walk(base, &p, out);
            } else {
                out.insert(rel);
            }
        }
    }
    let mut out = BTreeSet::new();
    walk(dir, dir, &mut out);
    out
}

fn set(items: &[&str]) -> BTreeSet<String> {
    items.iter().map(|s| s.to_string()).collect()
}

/// A refused command: exit code `code`, one `error: ` line holding every fragment, nothing on
/// standard output, within `bound`.
/// A refusal: exit code `code`, one `error:` line holding every fragment, nothing on stdout.
/// The lone error line is the work count: work beyond the limits is long work, and long work
/// announces itself on stderr before it starts (`stir: estimated work ≈ …`), so a refusal with
/// no announcement started none (and the cases' listings show it wrote nothing).
fn assert_refused(o: &Out, code: i32, fragments: &[&str], what: &str) {
    assert_eq!(
        o.code,
        Some(code),
        "{what}: exit code; stderr: {}",
        o.stderr
    );
    assert!(
        o.stderr.starts_with("error: ") && o.stderr.lines().count() == 1,
        "{what}: not one error line: {:?}",
        o.stderr
    );
    assert!(!o.stderr.contains("panicked"), "{what}: {}", o.stderr);
    for f in fragments {
        assert!(o.stderr.contains(f), "{what}: no {f:?} in {:?}", o.stderr);
    }
    assert!(o.stdout.is_empty(), "{what}: stdout {:?}", o.stdout);
    assert!(
        !o.stderr.contains("stir: estimated work"),
        "{what}: work started: {}",
        o.stderr
    );
}

/// The files of a committed `stir run` of an MSD scene.
fn msd_set() -> BTreeSet<String> {
    set(&[
        "journal.stir",
        "manifest.toml",
        "msd.csv",
        "msd.svg",
        "scene.toml",
        "summary.csv",
    ])
}

/// The work counters in `dir/summary.csv` are exactly those of one complete run of
/// `tests/golden/scenes/straight_antipodal.toml` (2 realizations of 30 straight swimmers and 20
/// tracers, 8 output times): no run end, every run in progress split at every output time, and
/// every pair not excluded evaluated there.
fn assert_small_scene_work(dir: &Path, what: &str) {
    let text = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
    let mut lines = text.lines();
    let (head, row) = (lines.next().unwrap(), lines.next().unwrap());
    let cell = |name: &str| -> String {
        let j = head.split(',').position(|h| h == name).unwrap();
        row.split(',').nth(j).unwrap().to_string()
    };
    let count = |name: &str| -> u64 { cell(name).parse().unwrap() };
    let (r, n, t, k) = (2, 30, 20, 8);
    assert_eq!(cell("status"), "complete", "{what}");
    assert_eq!(count("realizations"), r, "{what}");
    assert_eq!(count("events"), 0, "{what}");
    assert_eq!(count("splits"), r * n * k, "{what}");
    let excluded = count("excluded_passes");
    assert_eq!(
        count("pair_evaluations"),
        k * (r * n * t - excluded),
        "{what}"
    );
}

/// No lock, staging folder or temporary file in `dir`.
fn assert_clean(dir: &Path, what: &str) {
    for f in listing(dir) {
        assert!(
            !f.starts_with(".stir.lock") && !f.starts_with(".staging-") && !f.ends_with(".tmp"),
            "{what}: {f} left in {}",
            dir.display()
        );
    }
}

#[test]
fn thread_counts_beyond_the_limit_name_the_flag() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = repo("scenarios/quickstart.toml");
    let o = stir(
        tmp.path(),
        &["run", scene.to_str().unwrap(), "--threads", "100000"],
    );
    assert_refused(
        &o,
        2,
        &["command line: --threads = 100000: must be an integer in [0, 1024]"],
        "run --threads",
    );
    let o = stir(tmp.path(), &["drr", "--threads", "1e5"]);
    assert_refused(&o, 2, &["--threads = 100000"], "drr --threads");
    assert!(listing(tmp.path()).is_empty(), "{:?}", listing(tmp.path()));
}

#[test]
fn names_that_leave_out_or_are_out_itself_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo("tests/golden/scenes/straight_antipodal.toml"))
        .unwrap()
        .replace("name = \"straight_antipodal\"", "name = NAME");
    for name in [".", "..", ".hidden", "./x"] {
        let scene = tmp.path().join("scene.toml");
        std::fs::write(&scene, text.replace("NAME", &format!("{name:?}"))).unwrap();
        let o = stir(tmp.path(), &["run", "scene.toml"]);
        let expect = if name.contains('/') {
            "path separators"
        } else {
            "must not start with '.'"
        };
        assert_refused(
            &o,
            2,
            &["scene.toml: name = ", expect],
            &format!("name {name:?}"),
        );
        assert_eq!(listing(tmp.path()), set(&["scene.toml"]), "name {name:?}");
    }
}

/// A name longer than a folder name can be (issue 23 D: 255 characters passed and `stir cost`
/// failed later on out/<name>-cost with "File name too long") is refused before anything is
/// written, in bytes (130 × "µ" is 260 bytes); the longest name allowed, 250 bytes, runs.
#[test]
fn names_too_long_for_a_folder_are_refused_and_the_longest_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo("tests/golden/scenes/straight_antipodal.toml"))
        .unwrap()
        .replace("name = \"straight_antipodal\"", "name = NAME");
    let scene = tmp.path().join("scene.toml");
    for (name, shown) in [
        ("a".repeat(255), "(255 characters, 255 bytes)"),
        ("µ".repeat(130), "(130 characters, 260 bytes)"),
    ] {
        std::fs::write(&scene, text.replace("NAME", &format!("{name:?}"))).unwrap();
        for cmd in ["run", "cost"] {
            let o = stir(tmp.path(), &[cmd, "scene.toml"]);
            assert_refused(
                &o,
                2,
                &[
                    "scene.toml: name = ",
                    shown,
                    "must be at most 250 bytes in UTF-8",
                ],
                &format!("{cmd} {shown}"),
            );
            assert_eq!(listing(tmp.path()), set(&["scene.toml"]), "{cmd} {shown}");
        }
    }
    let longest = "b".repeat(250);
    std::fs::write(&scene, text.replace("NAME", &format!("{longest:?}"))).unwrap();
    let o = stir(tmp.path(), &["run", "scene.toml", "--quiet"]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    assert!(tmp
        .path()
        .join("out")
        .join(&longest)
        .join("summary.csv")
        .is_file());
}

#[test]
fn work_beyond_the_limits_is_refused_before_anything_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let quick = std::fs::read_to_string(repo("scenarios/quickstart.toml")).unwrap();
    // duration = 1e300 with the default times and fit.
    let long: String = quick
        .lines()
        .filter(|l| !l.starts_with("times") && !l.starts_with("fit"))
        .map(|l| l.replace("duration = 2000.0", "duration = 1e300") + "\n")
        .collect();
    std::fs::write(tmp.path().join("long.toml"), long).unwrap();
    let o = stir(tmp.path(), &["run", "long.toml", "--out", "o"]);
    assert_refused(
        &o,
        2,
        &[
            "long.toml: measure.msd.duration = 1e300",
            "2.5e298 mean run times",
            "at most 1e12",
        ],
        "duration 1e300",
    );
    // 100 000 output times on the full-size MSD scene.
    let many = repo("tests/bad_scenes/cost_many_output_times.toml");
    let o = stir(tmp.path(), &["run", many.to_str().unwrap(), "--out", "o"]);
    assert_refused(
        &o,
        2,
        &[
            "estimated work 1e12 units",
            "100000 output times",
            "exceeds the limit 1e11",
            "--force",
        ],
        "100000 output times",
    );
    // Periodic runs far longer than the box: the fold's pieces (chains of 4 runs: the mixing
    // bound needs 2 lags this far past the box).
    let o = stir(
        tmp.path(),
        &["drr", "--bc", "periodic", "--box", "50", "--lambda", "1e6"],
    );
    assert_refused(
        &o,
        2,
        &["command line: estimated work", "folded pieces", "--force"],
        "drr λ/L = 2e4",
    );
    // λ = 1e20 in a box of 50: beyond the floating-point limits, whatever --force says.
    let o = stir(
        tmp.path(),
        &[
            "drr", "--bc", "periodic", "--box", "50", "--lambda", "1e20", "--force",
        ],
    );
    assert_refused(
        &o,
        2,
        &["--lambda = 1e20", "1e20 radii", "at most 1e12"],
        "drr λ = 1e20",
    );
    // A scan to λ/L = 1e308 (into the default out/scan).
    let o = stir(
        tmp.path(),
        &["scan", "--box", "50", "--bc", "periodic", "--to=1e308"],
    );
    assert_refused(
        &o,
        2,
        &["--to = 1e308", "λ = (λ/L)·L = inf"],
        "scan --to 1e308",
    );
    let o = stir(tmp.path(), &["scan", "--box", "50", "--to", "1e6"]);
    assert_refused(
        &o,
        2,
        &["estimated work", "exceeds the limit"],
        "scan --to 1e6",
    );
    // Memory: a million realizations of 100 000 output times.
    let mem = repo("tests/bad_scenes/cost_memory.toml");
    let o = stir(tmp.path(), &["run", mem.to_str().unwrap(), "--out", "o"]);
    assert_refused(
        &o,
        2,
        &["estimated memory", "exceeds the limit 8 GiB", "--force"],
        "memory",
    );
    assert_eq!(listing(tmp.path()), set(&["long.toml"]));
}

/// Wait until `path` holds `pid` (the lock of a starting run), at most `limit`.
fn wait_for_lock(path: &Path, pid: u32, limit: Duration) -> bool {
    let start = Instant::now();
    while start.elapsed() < limit {
        let holder = std::fs::read_to_string(path)
            .ok()
            .and_then(|t| stir::output::lock::Holder::parse(&t));
        if holder.is_some_and(|h| h.pid == pid) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

/// Two runs into one folder at once, a run stopped by SIGINT, and the run after it: the second
/// run is refused with the holder's pid (exit 1) and the previous set is untouched; the
/// interrupted run ends with exit code 3 and a partial set (a killed run's lock is taken over
/// in `a_stale_lock_of_a_dead_process_is_taken_over` and `tests/ops.rs`); the next run leaves a
/// clean, complete set. The interrupted run is a refused one started with `--force`,
/// which also shows that `--force` starts refused work.
#[test]
fn concurrent_interrupted_and_following_runs_into_one_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("out");
    let small = repo("tests/golden/scenes/straight_antipodal.toml");
    let small = small.to_str().unwrap();
    let d = dir.to_str().unwrap();

    let first = stir(tmp.path(), &["run", small, "--out", d, "--seed", "1"]);
    assert_eq!(first.code, Some(0), "{}", first.stderr);
    assert_eq!(listing(&dir), msd_set());
    let msd_before = std::fs::read(dir.join("msd.csv")).unwrap();
    let manifest_before = std::fs::read_to_string(dir.join("manifest.toml")).unwrap();
    assert!(manifest_before.contains("seed = 1"), "{manifest_before}");

    // A long run (refused without --force: 100 000 output times) holds the folder.
    let many = repo("tests/bad_scenes/cost_many_output_times.toml");
    let mut long = Command::new(env!("CARGO_BIN_EXE_stir"))
        .args(["run", many.to_str().unwrap(), "--force", "--out", d])
        .args(["--seed", "2", "--threads", "1"])
        .current_dir(tmp.path())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = long.id();
    // Its standard error, line by line, without blocking this thread.
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    let err = long.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let started = wait_for_lock(&dir.join(".stir.lock"), pid, Duration::from_secs(10));
    // The announcement comes once the folder is held, just before the work.
    let announced = rx.recv_timeout(Duration::from_secs(10)).unwrap_or_default();

    let second = stir(tmp.path(), &["run", small, "--out", d, "--seed", "3"]);
    let _ = Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .status();
    let status = long.wait().unwrap();
    assert!(started, "the long run did not take the lock");
    assert!(
        announced.starts_with("stir: estimated work ≈ 2.8 h"),
        "{announced:?}"
    );
    assert_refused(
        &second,
        1,
        &[&format!("locked by another stir run (pid {pid}, since ")],
        "second run",
    );
    // SIGINT stops the run (exit code 3) with a partial set of what it did, marked so in
    // summary.csv (tests/ops.rs resumes such runs), and no lock or staging folder.
    assert_eq!(status.code(), Some(3), "SIGINT ends the run: {status:?}");
    let summary = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
    assert!(summary.contains(",partial,300,"), "{summary}");
    assert_ne!(std::fs::read(dir.join("msd.csv")).unwrap(), msd_before);
    let manifest = std::fs::read_to_string(dir.join("manifest.toml")).unwrap();
    assert!(manifest.contains("seed = 2"), "{manifest}");
    assert_eq!(listing(&dir), msd_set());
    assert_clean(&dir, "after the interruption");

    // The next run replaces the partial set, doing its own scene's work and no more.
    let third = stir(tmp.path(), &["run", small, "--out", d, "--seed", "4"]);
    assert_eq!(third.code, Some(0), "{}", third.stderr);
    assert_small_scene_work(&dir, "after the partial set");
    assert_eq!(listing(&dir), msd_set());
    assert_clean(&dir, "after the partial set");
    let m = std::fs::read_to_string(dir.join("manifest.toml")).unwrap();
    assert!(m.contains("seed = 4"), "{m}");
}

#[test]
fn a_stale_lock_of_a_dead_process_is_taken_over() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("out");
    std::fs::create_dir(&dir).unwrap();
    // A process that has ended: its pid is free.
    let mut gone = Command::new("true").spawn().unwrap();
    let dead = gone.id();
    gone.wait().unwrap();
    std::fs::write(dir.join(".stir.lock"), format!("{dead}\n")).unwrap();
    let staging = dir.join(format!(".staging-{dead}"));
    std::fs::create_dir(&staging).unwrap();
    std::fs::write(staging.join("msd.csv"), "t,msd\n1,").unwrap();
    let small = repo("tests/golden/scenes/straight_antipodal.toml");
    let o = stir(
        tmp.path(),
        &["run", small.to_str().unwrap(), "--out", "out", "--quiet"],
    );
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    assert_small_scene_work(&dir, "stale lock");
    assert_eq!(listing(&dir), msd_set());
    assert_clean(&dir, "stale lock");
    let msd = std::fs::read_to_string(dir.join("msd.csv")).unwrap();
    assert!(msd.starts_with("t,msd,msd_stderr"), "{msd}");
}

#[test]
fn unusable_out_paths_fail_before_any_work() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("some_file.txt");
    std::fs::write(&file, "keep").unwrap();
    // collapse.toml computes for 15–60 s: a failure after the work would show in the time.
    let collapse = repo("scenarios/collapse.toml");
    let collapse = collapse.to_str().unwrap();
    let o = stir(tmp.path(), &["run", collapse, "--out", "some_file.txt"]);
    assert_refused(&o, 1, &["some_file.txt: not a directory"], "--out a file");
    let o = stir(
        tmp.path(),
        &["scan", "--box", "250", "--out", "some_file.txt"],
    );
    assert_refused(&o, 1, &["some_file.txt: not a directory"], "scan");
    // Paths that cannot be created even as root: under a regular file, and in /proc.
    let proc_path = format!("/proc/stir-test-{}", std::process::id());
    for bad in ["some_file.txt/sub", proc_path.as_str()] {
        let o = stir(tmp.path(), &["run", collapse, "--out", bad]);
        assert_refused(
            &o,
            1,
            &[&format!("{bad}: cannot create the output folder")],
            bad,
        );
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep");
    assert_eq!(listing(tmp.path()), set(&["some_file.txt"]));
}

#[test]
fn derived_quantities_out_of_range_name_their_flag() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: &[(&[&str], &[&str])] = &[
        (&["--lambda", "1e80"], &["--lambda = 1e80: too large"]),
        (&["--lambda", "1e13"], &["--lambda = 1e13", "at most 1e12"]),
        (&["--radius", "1e308"], &["--radius = 1e308: too large"]),
        (&["--radius", "1e-40"], &["--radius = 1e-40: too small"]),
        (
            &["--density", "1e308"],
            &["--density = 1e308: gives D_bulk", "[1e-200, 1e200]"],
        ),
        (
            &[
                "--beta",
                "1e-6",
                "--radius",
                "1e-29",
                "--density",
                "1e-80",
                "--lambda",
                "1e-28",
            ],
            &["--radius = 1e-29: gives D_bulk", "≈ 4.2e-208"],
        ),
        (&["--speed", "1e-308"], &["--speed = 1e-308: too small"]),
        (
            &["--beta", "1e-300"],
            &["--beta = 1e-300: gives D_bulk", "≈ 4.2e-606"],
        ),
        (
            &["--exclusion", "1e31"],
            &["--exclusion = 1e31: must be at most 1e30"],
        ),
        (
            &["--bc", "antipodal", "--box", "1e13", "--swimmers", "10"],
            &["--box = 1e13", "at most 1e12"],
        ),
        (
            &["--bc", "antipodal", "--box", "1e6"],
            &["--density (default) = 1e-6: gives round(n·box³) = 1e12 swimmers"],
        ),
    ];
    for (args, fragments) in cases {
        let mut a = vec!["drr"];
        a.extend_from_slice(args);
        let o = stir(tmp.path(), &a);
        assert_refused(&o, 2, fragments, &format!("{args:?}"));
    }
    assert!(listing(tmp.path()).is_empty());
}

#[test]
fn flag_errors_name_the_flag_the_user_gave() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: &[(&[&str], &[&str], &[&str])] = &[
        (
            &["scan", "--box", "50", "--from", "-1"],
            &["--from = -1: must be a finite number > 0"],
            &["--to"],
        ),
        (
            &["scan", "--box", "50", "--from", "2", "--to", "1"],
            &["--to = 1: must be a finite number ≥ --from = 2"],
            &[],
        ),
        (
            &["scan", "--box", "50", "--to", "inf"],
            &["--to = inf"],
            &[],
        ),
        (
            &["scan", "--box", "50", "--points", "0"],
            &["--points = 0: must be an integer in [2, 10000]"],
            &["--from"],
        ),
        (
            &["scan", "--from", "1e-40"],
            &["--from = 1e-40: too small"],
            &["--to"],
        ),
        (
            &["scan", "--box", "50", "--from", "1e-34"],
            &["--from = 1e-34: gives the run length λ = (λ/L)·L = 5e-33"],
            &[],
        ),
        (&["drr", "--chain", "abc"], &["--chain", "abc"], &[]),
        (
            &["drr", "--run-law", "infinite"],
            &["--run-law = infinite: straight swimmers never reorient"],
            &["--lambda"],
        ),
        (
            &["scan", "--box", "50", "--run-law", "infinite"],
            &["--run-law = infinite"],
            &["--lambda"],
        ),
        (&["drr", "--max-samples", "5"], &["--max-samples = 5"], &[]),
        (
            &["scan", "--box", "50", "--bc", "periodic", "--samples", "0"],
            &["--samples = 0"],
            &[],
        ),
    ];
    for (args, fragments, absent) in cases {
        let o = stir(tmp.path(), args);
        let what = format!("{args:?}");
        assert_eq!(o.code, Some(2), "{what}: {}", o.stderr);
        assert!(o.stderr.starts_with("error: "), "{what}: {}", o.stderr);
        assert!(o.stdout.is_empty(), "{what}: {}", o.stdout);
        assert!(
            !o.stderr.contains("stir: estimated work"),
            "{what}: {}",
            o.stderr
        );
        for f in *fragments {
            assert!(o.stderr.contains(f), "{what}: no {f:?} in {}", o.stderr);
        }
        for f in *absent {
            assert!(!o.stderr.contains(f), "{what}: {f:?} in {}", o.stderr);
        }
    }
    assert!(listing(tmp.path()).is_empty(), "{:?}", listing(tmp.path()));
}

#[test]
fn huge_and_special_scene_files_are_refused_unread() {
    let tmp = tempfile::tempdir().unwrap();
    // A valid scene with a ten-million-entry time list (50 MB).
    let mut text = String::from(
        "version = 1\nname = \"big\"\n[swimmer]\nrun = { law = \"fixed\", length = 10.0 }\n\
         [domain]\nbc = \"periodic\"\nbox = 50.0\n[suspension]\nswimmers = 10\n\
         [effects]\nfar_field = {}\n[measure.msd]\nduration = 10.0\ntimes = [",
    );
    text.reserve(50_000_000);
    for _ in 0..10_000_000 {
        text.push_str("1.0, ");
    }
    text.push_str("]\n");
    std::fs::write(tmp.path().join("big.toml"), &text).unwrap();
    drop(text);
    let o = stir(tmp.path(), &["run", "big.toml"]);
    assert_refused(
        &o,
        2,
        &[
            "big.toml: 50000",
            "bytes, more than the 1048576 a scene file may have",
        ],
        "1e7 times",
    );
    let o = stir(tmp.path(), &["run", "/dev/zero"]);
    assert_refused(&o, 2, &["/dev/zero: not a regular file"], "/dev/zero");
    assert_eq!(listing(tmp.path()), set(&["big.toml"]));
}

#[test]
fn tiny_times_are_written_in_exponent_form() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo("tests/golden/scenes/straight_antipodal.toml"))
        .unwrap()
        .replace("duration = 200.0", "duration = 1e-300")
        .replace("times = { log = [1.0, 200.0, 8] }", "");
    std::fs::write(tmp.path().join("tiny.toml"), text).unwrap();
    let o = stir(tmp.path(), &["run", "tiny.toml", "--out", "o", "--quiet"]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let msd = std::fs::read_to_string(tmp.path().join("o/msd.csv")).unwrap();
    let rows: Vec<&str> = msd.lines().collect();
    assert_eq!(rows.len(), 2, "{msd}");
    assert!(rows[1].starts_with("1e-300,"), "{msd}");
    for file in ["msd.csv", "summary.csv"] {
        let text = std::fs::read_to_string(tmp.path().join("o").join(file)).unwrap();
        for cell in text.lines().flat_map(|l| l.split(',')) {
            assert!(cell.len() <= 24, "{file}: {cell}");
        }
    }
    for word in o
        .stdout
        .split(|c: char| c.is_whitespace() || c == ',' || c == '[')
    {
        assert!(word.len() <= 24, "stdout: {word} in\n{}", o.stdout);
    }
    assert!(o.stdout.contains("[5e-301, 1e-300]"), "{}", o.stdout);
    assert_clean(&tmp.path().join("o"), "tiny");
}

/// Progress lines off a terminal, on standard error only; none with `--quiet`.
#[test]
fn progress_is_reported_on_stderr_off_a_terminal() {
    let tmp = tempfile::tempdir().unwrap();
    let fast = [("STIR_PROGRESS_INTERVAL", "0.05")];
    let scene = repo("scenarios/msd_small_25.toml");
    let o = stir_env(
        tmp.path(),
        &[
            "run",
            scene.to_str().unwrap(),
            "--out",
            "o",
            "--threads",
            "1",
        ],
        &fast,
    );
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let lines: Vec<&str> = o
        .stderr
        .lines()
        .filter(|l| l.starts_with("stir: msd_small_25: "))
        .collect();
    assert!(lines.len() >= 2, "{}", o.stderr);
    assert!(
        lines.iter().any(|l| l.contains("/8 realizations after ")
            && l.contains("/s, about ")
            && l.ends_with(" left")),
        "{lines:?}"
    );
    assert!(
        lines.last().unwrap().contains("8/8 realizations in "),
        "{lines:?}"
    );
    assert!(!o.stdout.contains("stir: msd_small_25:"), "{}", o.stdout);
    let q = stir_env(
        tmp.path(),
        &["run", scene.to_str().unwrap(), "--out", "q", "--quiet"],
        &fast,
    );
    assert_eq!(q.code, Some(0), "{}", q.stderr);
    assert!(q.stderr.is_empty(), "{}", q.stderr);

    // The fast estimator: rounds of blocks; stdout stays a two-line CSV.
    let args = [
        "drr",
        "--csv",
        "--lambda",
        "20",
        "--tumble",
        "cos:0.33",
        "--rel-error",
        "1e-3",
        "--threads",
        "1",
    ];
    let o = stir_env(tmp.path(), &args, &fast);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    assert!(
        o.stderr
            .lines()
            .any(|l| l.starts_with("stir: drr: ") && l.contains(" blocks after ")),
        "{}",
        o.stderr
    );
    assert!(o.stderr.contains("rel. error "), "{}", o.stderr);
    let csv: Vec<&str> = o.stdout.lines().collect();
    assert_eq!(csv.len(), 2, "{}", o.stdout);
    assert!(csv[0].starts_with("lambda,box,bc"), "{}", o.stdout);
    let mut q_args = args.to_vec();
    q_args.push("--quiet");
    let q = stir_env(tmp.path(), &q_args, &fast);
    assert_eq!(q.code, Some(0));
    assert!(q.stderr.is_empty(), "{}", q.stderr);
    assert_eq!(q.stdout, o.stdout.replace(wall(&o.stdout), wall(&q.stdout)));
}

/// The `wall_s` cell of a one-row `stir drr --csv` output.
fn wall(csv: &str) -> &str {
    csv.lines()
        .nth(1)
        .and_then(|r| r.rsplit(',').next())
        .unwrap_or("")
}

/// Nonsense that used to be accepted: flags a command does not use, a near field inside the
/// body, a density beyond dilute, a one-point grid between two ends, a negative chain.
#[test]
fn nonsense_is_refused_with_the_flag_named() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["split", "--exclusion", "nan"],
            &["--exclusion = nan: stir split does not use it"],
        ),
        (
            &["split", "--exclusion", "-1"],
            &["--exclusion = -1: stir split does not use it"],
        ),
        (
            &["split", "--density", "0.001"],
            &["--density = 0.001: stir split does not use it"],
        ),
        (
            &["split", "--near-radius", "0.5"],
            &["--near-radius = 0.5: must exceed the swimmer radius a = 1"],
        ),
        (
            &["split", "--near-radius", "1e-300"],
            &["--near-radius = 1e-300: must exceed the swimmer radius"],
        ),
        (
            &["drr", "--density", "1e30"],
            &["--density = 1e30: gives a volume fraction", "dilute"],
        ),
        (
            &["scan", "--points", "1", "--out", "s"],
            &["--points = 1: must be an integer in [2, "],
        ),
        (&["drr", "--chain", "-1"], &["--chain"]),
    ];
    for (args, fragments) in cases {
        let o = stir(tmp.path(), args);
        assert_refused(&o, 2, fragments, &format!("{args:?}"));
        assert!(
            !o.stderr.contains("unexpected argument"),
            "{args:?}: {}",
            o.stderr
        );
    }
    assert!(listing(tmp.path()).is_empty());
    // One point is a grid when its ends coincide.
    let o = stir(
        tmp.path(),
        &[
            "scan",
            "--from",
            "10",
            "--to",
            "10",
            "--points",
            "1",
            "--samples",
            "1000",
            "--out",
            "s",
            "--quiet",
        ],
    );
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    assert_eq!(
        o.stdout.lines().filter(|l| l.contains("D/D_bulk")).count(),
        1,
        "{}",
        o.stdout
    );
}

/// Output times over 300 decades (from 1e-307): the run ends, its csv keeps every time, and
/// its plot's log axis keeps the top decades (`stir::output::plot::MAX_DECADES`) instead of
/// searching ticks among subnormal numbers for ever.
#[test]
fn times_over_hundreds_of_decades_are_plotted_in_bounded_time() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo("tests/golden/scenes/straight_antipodal.toml"))
        .unwrap()
        .replace(
            "times = { log = [1.0, 200.0, 8] }",
            "times = { log = [1e-307, 200.0, 10] }",
        );
    assert!(text.contains("1e-307"));
    std::fs::write(tmp.path().join("wide.toml"), text).unwrap();
    let o = stir(tmp.path(), &["run", "wide.toml", "--out", "o", "--quiet"]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let msd = std::fs::read_to_string(tmp.path().join("o/msd.csv")).unwrap();
    assert_eq!(msd.lines().count(), 11, "{msd}");
    assert!(msd.lines().nth(1).unwrap().starts_with("1e-307,"), "{msd}");
    let svg = std::fs::read_to_string(tmp.path().join("o/msd.svg")).unwrap();
    assert!(
        svg.contains("<svg") && svg.len() < 2_000_000,
        "{} bytes",
        svg.len()
    );
    assert!(svg.contains("beyond the axes (a log axis spans at most 40 decades) not drawn"));
    assert_clean(&tmp.path().join("o"), "wide");
}

/// `stir cost` gates every method's first budget before any work: a time step far too small
/// for the time-stepping rung is refused at once, with no estimator row printed and no folder.
#[test]
fn cost_refuses_a_study_beyond_the_limits_before_any_work() {
    let tmp = tempfile::tempdir().unwrap();
    let quickstart = repo("scenarios/quickstart.toml");
    let o = stir(
        tmp.path(),
        &[
            "cost",
            quickstart.to_str().unwrap(),
            "--dt",
            "1e-300",
            "--out",
            "c",
        ],
    );
    assert_refused(
        &o,
        2,
        &["time-step pair evaluations", "--force"],
        "cost --dt 1e-300",
    );
    assert!(listing(tmp.path()).is_empty());
}

/// `stir cost` and `stir scan` stopped by SIGTERM once their folder is held: exit code 3, no
/// lock and no staging folder left (scan keeps its journal of blocks for `--resume`).
#[test]
fn cost_and_scan_end_cleanly_on_sigterm() {
    let tmp = tempfile::tempdir().unwrap();
    let quickstart = repo("scenarios/quickstart.toml");
    let cases: [(&str, Vec<&str>); 2] = [
        (
            "cost",
            vec![
                "cost",
                quickstart.to_str().unwrap(),
                "--seconds",
                "60",
                "--out",
                "c",
            ],
        ),
        (
            "scan",
            vec![
                "scan",
                "--box",
                "300",
                "--samples",
                "1e8",
                "--force",
                "--out",
                "s",
            ],
        ),
    ];
    for (what, args) in cases {
        let dir = tmp.path().join(if what == "cost" { "c" } else { "s" });
        let child = Command::new(env!("CARGO_BIN_EXE_stir"))
            .args(&args)
            .args(["--quiet"])
            .current_dir(tmp.path())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let pid = child.id();
        assert!(
            wait_for_lock(&dir.join(".stir.lock"), pid, Duration::from_secs(20)),
            "{what}: never held its folder"
        );
        // The handler is installed once the folder is held; give the work a moment to start.
        std::thread::sleep(Duration::from_millis(300));
        let _ = Command::new("kill")
            .args(["-TERM", &pid.to_string()])
            .status();
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(3), "{what}: {err}");
        assert!(err.starts_with("error: interrupted"), "{what}: {err}");
        assert_clean(&dir, what);
    }
}
