//! The output folder through the binary: what stir writes into (only empty folders and its
//! own), which staging folders it removes (only its own), what it refuses (the filesystem
//! root, the home folder, a merge into one of its shards), and its lock (taken atomically: two
//! runs racing for a stale lock never both proceed; a running pid, a directory and another
//! host's lock are reported).

use std::fs;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use stir::output::lock::Holder;

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// The scene of `tests/ops.rs`: 24 realizations of about 0.1 s on one thread.
fn scene() -> String {
    repo("tests/data/ops/engine.toml").display().to_string()
}

fn stir(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_stir"));
    c.args(args).env_remove("STIR_PROGRESS_INTERVAL");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("the stir binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// A pid that no process has: one that has just ended.
fn dead_pid() -> u32 {
    let mut gone = Command::new("true").spawn().unwrap();
    let pid = gone.id();
    gone.wait().unwrap();
    pid
}

/// `stir run` of the small scene into `dir` must be refused with `code` and a message holding
/// every one of `wanted`, before any work (a second at most).
fn assert_refused(o: &Output, took: Duration, code: i32, wanted: &[&str], what: &str) {
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(code), "{what}: {err}");
    assert_eq!(err.lines().count(), 1, "{what}: one line: {err}");
    for w in wanted {
        assert!(err.contains(w), "{what}: {w:?} not in {err}");
    }
    assert!(!err.contains("pid 0"), "{what}: {err}");
    assert!(
        took < Duration::from_secs(5),
        "{what}: refused after {took:?}"
    );
}

fn timed(args: &[&str], env: &[(&str, &str)]) -> (Output, Duration) {
    let t = Instant::now();
    let o = stir(args, env);
    (o, t.elapsed())
}

/// A folder holding the user's files is refused (exit 1, naming them), and nothing in it is
/// touched, a `.staging-notes` folder included; `--overwrite` writes into it, replacing only
/// files of the outputs' names; from then on the folder is stir's (it has the manifest), files
/// added to it are kept, and only staging folders of stir's naming whose run is over are
/// removed. A file with a journal's name that is not a journal is refused even then.
#[test]
fn only_empty_folders_and_stirs_own_are_written_into() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("d");
    fs::create_dir_all(d.join(".staging-notes")).unwrap();
    fs::write(d.join(".staging-notes/draft.txt"), "x").unwrap();
    fs::write(d.join("summary.csv"), "mine").unwrap();
    let ds = d.to_str().unwrap();
    let before = names(&d);
    for args in [
        vec!["run", &scene(), "--quiet", "--out", ds],
        vec!["drr", "--samples", "16384", "--quiet", "--out", ds],
        vec![
            "scan", "--box", "250", "--points", "2", "--quiet", "--out", ds,
        ],
    ] {
        let (o, took) = timed(&args, &[]);
        assert_refused(
            &o,
            took,
            1,
            &[
                &format!("{ds}: holds \"summary.csv\" and \".staging-notes\""),
                "which no stir run wrote",
                "--overwrite",
            ],
            args[0],
        );
        assert_eq!(names(&d), before, "{}: the folder was touched", args[0]);
        assert_eq!(fs::read_to_string(d.join("summary.csv")).unwrap(), "mine");
        assert_eq!(
            fs::read_to_string(d.join(".staging-notes/draft.txt")).unwrap(),
            "x"
        );
    }

    let o = stir(
        &["run", &scene(), "--quiet", "--out", ds, "--overwrite"],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(fs::read_to_string(d.join("summary.csv"))
        .unwrap()
        .starts_with("d,d_stderr"));
    assert_eq!(
        fs::read_to_string(d.join(".staging-notes/draft.txt")).unwrap(),
        "x"
    );

    // Stir's folder now: a note of the user's is kept; of the staging folders, only the dead
    // run's with stir's naming (digits) is removed.
    fs::write(d.join("notes.txt"), "keep").unwrap();
    let dead = d.join(format!(".staging-{}", dead_pid()));
    fs::create_dir(&dead).unwrap();
    fs::write(dead.join("msd.csv"), "t,msd\n1,").unwrap();
    let others = [".staging-", ".staging-+5", ".staging-12x", ".staging-7 "];
    for o in others {
        fs::create_dir(d.join(o)).unwrap();
        fs::write(d.join(o).join("keep.txt"), "keep").unwrap();
    }
    let o = stir(&["run", &scene(), "--quiet", "--out", ds], &[]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(!dead.exists(), "the dead run's staging folder is removed");
    for keep in others.iter().map(|o| format!("{o}/keep.txt")).chain([
        ".staging-notes/draft.txt".to_string(),
        "notes.txt".to_string(),
    ]) {
        assert!(d.join(&keep).is_file(), "{keep} was removed");
    }

    fs::write(d.join("journal-x.stir"), "not a journal").unwrap();
    let (o, took) = timed(&["run", &scene(), "--quiet", "--out", ds], &[]);
    assert_refused(&o, took, 1, &["\"journal-x.stir\""], "a journal's name");
}

/// `--out /` and the home folder are refused (exit code 2), also spelled otherwise and with
/// `--overwrite`, and nothing is written there.
#[test]
fn the_filesystem_root_and_the_home_folder_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let home = tmp.path().join("home");
    fs::create_dir(&home).unwrap();
    fs::write(home.join(".bashrc"), "x").unwrap();
    let h = home.to_str().unwrap();
    let env = [("HOME", h)];
    let root_before = names(Path::new("/"));
    let dotted = format!("{h}/../home/");
    for (out, what) in [
        ("/", "the filesystem root"),
        ("/tmp/..", "the filesystem root"),
        (h, "the home folder"),
        (dotted.as_str(), "the home folder"),
    ] {
        for extra in [&[][..], &["--overwrite"][..]] {
            let sc = scene();
            let mut args = vec!["run", &sc, "--quiet", "--out", out];
            args.extend(extra);
            let (o, took) = timed(&args, &env);
            assert_refused(
                &o,
                took,
                2,
                &[&format!(
                    "{out}: {what}, not a folder for one run's outputs"
                )],
                out,
            );
        }
    }
    let (o, took) = timed(&["drr", "--samples", "16384", "--out", "/"], &env);
    assert_refused(&o, took, 2, &["the filesystem root"], "drr --out /");
    assert_eq!(names(Path::new("/")), root_before);
    assert_eq!(names(&home), [".bashrc"]);
}

/// Run the small scene into `dir` on one thread, its standard error piped.
fn spawn_run(dir: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_stir"))
        .args(["run", &scene(), "--quiet", "--threads", "1", "--out"])
        .arg(dir)
        .env_remove("STIR_PROGRESS_INTERVAL")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Two runs started together into a folder with a stale lock: the one that does not get the
/// lock is refused at once (exit 1); the other holds the lock (its own pid and host in it) and
/// is working. Returns whether the first run won.
fn race(dir: &Path, stale: u32) -> bool {
    fs::create_dir_all(dir).unwrap();
    fs::write(dir.join(".stir.lock"), format!("{stale}\n")).unwrap();
    let mut runs = [spawn_run(dir), spawn_run(dir)];
    let start = Instant::now();
    let (loser, status) = loop {
        if let Some(i) = (0..2).find(|&i| runs[i].try_wait().unwrap().is_some()) {
            break (i, runs[i].wait().unwrap());
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "neither run was refused: both took the lock"
        );
        std::thread::sleep(Duration::from_millis(2));
    };
    let mut err = String::new();
    runs[loser]
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let winner = 1 - loser;
    let still = runs[winner].try_wait().unwrap();
    // The winner may be writing its record this instant.
    let t = Instant::now();
    let lock = loop {
        let l = fs::read_to_string(dir.join(".stir.lock")).unwrap_or_default();
        if Holder::parse(&l).is_some_and(|h| h.pid != stale) || t.elapsed().as_secs() > 5 {
            break l;
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    let _ = runs[winner].kill();
    let _ = runs[winner].wait();
    assert!(
        status.code() == Some(1)
            && err.contains(&format!("{}: locked by another stir run", dir.display())),
        "the first run to end must be the refused one, with exit code 1: {status:?} {err}"
    );
    assert!(still.is_none(), "the winner ended already: {still:?}");
    // Named, the holder is the winner (not the stale record).
    if err.contains("(pid ") {
        assert!(
            err.contains(&format!("(pid {},", runs[winner].id())),
            "{err}"
        );
    }
    let h = Holder::parse(&lock).unwrap_or_else(|| panic!("the lock: {lock:?}"));
    assert_eq!(h.pid, runs[winner].id(), "{lock}");
    assert_eq!(h.host, Holder::me().host, "{lock}");
    loser == 1
}

/// A stale lock (its pid is gone), two runs into the folder at once, many times: exactly one
/// takes the lock every time, and the other is refused (exit 1), never both proceeding with
/// one's results lost.
#[test]
fn two_runs_racing_for_a_stale_lock_never_both_proceed() {
    let tmp = tempfile::tempdir().unwrap();
    let stale = dead_pid();
    let trials = 100;
    let first_won: usize = (0..trials)
        .map(|i| usize::from(race(&tmp.path().join(format!("r{i}")), stale)))
        .sum();
    // Either run may win; all that matters is that one did each time.
    assert!(first_won <= trials);
}

/// A lock naming a running process (pid 1, not stir) counts as live: refused (exit 1) with
/// the pid and how to clear it, the lock left as it was; in the old format (a bare pid) and
/// the new. A directory in the lock's place is named so. Another host's lock is live whatever
/// its pid (refused, naming the host and how to clear it), unless it is an earlier run of the
/// same SLURM job (a requeued task), which takes it over.
#[test]
fn locks_of_running_pids_directories_and_other_hosts() {
    let tmp = tempfile::tempdir().unwrap();
    let me = Holder::me();
    let live = Holder {
        pid: 1,
        ..me.clone()
    };
    for (i, record) in [String::from("1\n"), live.to_text()].iter().enumerate() {
        let d = tmp.path().join(format!("pid1-{i}"));
        fs::create_dir(&d).unwrap();
        fs::write(d.join(".stir.lock"), record).unwrap();
        let ds = d.to_str().unwrap();
        let (o, took) = timed(&["run", &scene(), "--quiet", "--out", ds], &[]);
        assert_refused(
            &o,
            took,
            1,
            &[
                "locked by another stir run (pid 1",
                "a process with pid 1 is running",
                &format!("remove {ds}/.stir.lock"),
            ],
            "pid 1",
        );
        assert_eq!(&fs::read_to_string(d.join(".stir.lock")).unwrap(), record);
        assert_eq!(names(&d), [".stir.lock"]);
    }

    let d = tmp.path().join("dir");
    fs::create_dir_all(d.join(".stir.lock")).unwrap();
    let ds = d.to_str().unwrap();
    let (o, took) = timed(&["run", &scene(), "--quiet", "--out", ds], &[]);
    assert_refused(
        &o,
        took,
        1,
        &[&format!(
            "{ds}/.stir.lock: a directory, not stir's lock file"
        )],
        "a directory",
    );

    let other = Holder {
        pid: dead_pid(),
        host: Some("some-other-node".into()),
        slurm_job: Some("4711".into()),
        slurm_restart: Some(0),
        ..me.clone()
    };
    let d = tmp.path().join("other-host");
    fs::create_dir(&d).unwrap();
    fs::write(d.join(".stir.lock"), other.to_text()).unwrap();
    let ds = d.to_str().unwrap();
    for env in [
        &[][..],
        &[("SLURM_JOB_ID", "4712"), ("SLURM_RESTART_COUNT", "1")][..],
        &[("SLURM_JOB_ID", "4711"), ("SLURM_RESTART_COUNT", "0")][..],
    ] {
        let (o, took) = timed(&["run", &scene(), "--quiet", "--out", ds], env);
        assert_refused(
            &o,
            took,
            1,
            &[
                &format!(
                    "locked by another stir run (pid {} on host some-other-node",
                    other.pid
                ),
                "cannot tell whether it still runs",
                &format!("remove {ds}/.stir.lock"),
            ],
            &format!("another host {env:?}"),
        );
    }
    // The same job's next run (SLURM requeued it) takes the lock over.
    let o = stir(
        &["run", &scene(), "--quiet", "--out", ds],
        &[("SLURM_JOB_ID", "4711"), ("SLURM_RESTART_COUNT", "1")],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(!d.join(".stir.lock").exists());
}

/// Every file in `dir` with its bytes.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    names(dir)
        .into_iter()
        .map(|n| {
            let b = fs::read(dir.join(&n)).unwrap();
            (n, b)
        })
        .collect()
}

/// `stir merge … --out` naming one of its shards, however spelled (trailing slash, `..`, a
/// symbolic link), is refused with exit code 2 and the shard is left as it was; another
/// `--out` merges.
#[test]
fn merge_into_one_of_its_shards_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let shard = |i: u32| tmp.path().join(format!("s{i}"));
    for i in 1..=2 {
        let (s, out) = (format!("{i}/2"), shard(i));
        let args = [
            "drr",
            "--samples",
            "32768",
            "--shard",
            &s,
            "--quiet",
            "--out",
        ];
        let o = stir(&[&args[..], &[out.to_str().unwrap()]].concat(), &[]);
        assert!(o.status.success(), "{}", text(&o.stderr));
    }
    let link = tmp.path().join("link");
    std::os::unix::fs::symlink(shard(1), &link).unwrap();
    let before = snapshot(&shard(1));
    let (s1, s2) = (shard(1), shard(2));
    let dotted = format!("{}/../s1/", s2.display());
    for out in [
        s1.display().to_string(),
        format!("{}/", s1.display()),
        dotted,
        link.display().to_string(),
    ] {
        let args = [
            "merge",
            s1.to_str().unwrap(),
            s2.to_str().unwrap(),
            "--out",
            &out,
        ];
        let (o, took) = timed(&args, &[]);
        assert_refused(
            &o,
            took,
            2,
            &[&format!(
                "--out {out}: is the shard folder {}",
                s1.display()
            )],
            &out,
        );
        assert_eq!(snapshot(&s1), before, "{out}");
    }
    let merged = tmp.path().join("merged");
    let o = stir(
        &[
            "merge",
            s1.to_str().unwrap(),
            s2.to_str().unwrap(),
            "--out",
            merged.to_str().unwrap(),
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(merged.join("drr.csv").is_file());
}
