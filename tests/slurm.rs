//! The SLURM recipe (`scripts/slurm/`) without a SLURM: the scripts run under bash with the
//! variables SLURM sets and stand-ins for `sbatch` and `scontrol` on `PATH` that log their
//! arguments. Which signal requeues a task (the time-limit warning, SIGUSR1) and which ends it
//! (SIGTERM, SIGINT: `scancel`), a job-wide SIGTERM that reaches stir and the script at once,
//! and what `submit.sh` passes to each job. The full array with a requeue and the merge is in
//! `tests/ops.rs`. bash must be there: a missing bash fails these tests.

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use stir::engine::RealizationSums;
use stir::ops::journal::{self, JOURNAL_FILE};

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A folder of stand-ins: `scontrol` and `sbatch` append their arguments, one call a line,
/// to `calls.log`; `sbatch` answers job ids 1000, 1001, … as `--parsable` does (`ID;cluster`).
struct Slurm {
    _tmp: tempfile::TempDir,
    root: PathBuf,
}

impl Slurm {
    fn new() -> Slurm {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().to_path_buf();
        let bin = root.join("bin");
        std::fs::create_dir(&bin).unwrap();
        let log = root.join("calls.log");
        for (name, body) in [
            ("scontrol", String::new()),
            (
                "sbatch",
                format!(
                    "n=$(grep -c '^sbatch' {log} 2>/dev/null)\necho \"$((1000 + n - 1));cluster\"\n",
                    log = log.display()
                ),
            ),
        ] {
            let path = bin.join(name);
            std::fs::write(
                &path,
                format!(
                    "#!/bin/sh\necho \"{name} $*\" >> {}\n{body}",
                    log.display()
                ),
            )
            .unwrap();
            let ok = Command::new("chmod").arg("+x").arg(&path).status().unwrap();
            assert!(ok.success());
        }
        Slurm { _tmp: tmp, root }
    }

    fn calls(&self) -> Vec<String> {
        std::fs::read_to_string(self.root.join("calls.log"))
            .unwrap_or_default()
            .lines()
            .map(str::to_string)
            .collect()
    }

    fn path(&self) -> String {
        format!(
            "{}:{}",
            self.root.join("bin").display(),
            std::env::var("PATH").unwrap()
        )
    }

    /// `stir-array.sbatch SCENE OUTDIR` as task 1 of an array of one, after `restarts`
    /// requeues, in a process group of its own (as SLURM runs a job step).
    fn task(&self, scene: &str, restarts: u32, env: &[(&str, &str)]) -> Child {
        self.task_of(&[scene, self.out().to_str().unwrap()], restarts, env)
    }

    /// `stir-array.sbatch ARGS…` as [`Slurm::task`] does.
    fn task_of(&self, args: &[&str], restarts: u32, env: &[(&str, &str)]) -> Child {
        let mut c = Command::new("bash");
        c.arg(repo("scripts/slurm/stir-array.sbatch"))
            .args(args)
            .env("STIR", env!("CARGO_BIN_EXE_stir"))
            .env("PATH", self.path())
            .env("SLURM_JOB_ID", "77")
            .env("SLURM_ARRAY_JOB_ID", "76")
            .env("SLURM_ARRAY_TASK_ID", "1")
            .env("SLURM_ARRAY_TASK_COUNT", "1")
            .env("SLURM_ARRAY_TASK_MIN", "1")
            .env("SLURM_ARRAY_TASK_MAX", "1")
            .env("SLURM_CPUS_PER_TASK", "1")
            .env("SLURM_RESTART_COUNT", restarts.to_string())
            .env_remove("STIR_PROGRESS_INTERVAL")
            .env_remove("STIR_MAX_REQUEUE")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .process_group(0);
        for (k, v) in env {
            c.env(k, v);
        }
        c.spawn().expect("bash runs (the SLURM scripts need it)")
    }

    fn out(&self) -> PathBuf {
        self.root.join("job")
    }

    fn shard(&self) -> PathBuf {
        self.out().join("shard-1-of-1")
    }
}

/// The scene of `tests/ops.rs`: 24 realizations of about 0.1 s on one thread.
fn scene() -> String {
    repo("tests/data/ops/engine.toml").display().to_string()
}

/// Wait until the shard's journal holds two realizations (the run is under way).
fn wait_for_work(s: &Slurm, child: &mut Child) {
    let start = Instant::now();
    let path = s.shard().join(JOURNAL_FILE);
    loop {
        let n = journal::read::<RealizationSums>(&path)
            .ok()
            .flatten()
            .map_or(0, |l| l.entries.len());
        if n >= 2 {
            return;
        }
        assert!(child.try_wait().unwrap().is_none(), "the task ended early");
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no work after 60 s"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// `kill SIG TARGET` (a pid, or `-PGID` for a whole group).
fn kill(sig: &str, target: &str) {
    let ok = Command::new("kill")
        .args([sig, "--", target])
        .status()
        .unwrap();
    assert!(ok.success(), "kill {sig} {target}");
}

/// The shard's `summary.csv` says `partial`, and it holds no lock or staging folder.
fn assert_partial_and_clean(s: &Slurm, what: &str) {
    let summary = std::fs::read_to_string(s.shard().join("summary.csv"))
        .unwrap_or_else(|e| panic!("{what}: no summary.csv: {e}"));
    assert!(summary.contains(",partial,24,1/1"), "{what}: {summary}");
    for e in std::fs::read_dir(s.shard()).unwrap().flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        assert!(!n.starts_with('.'), "{what}: {n} left in the shard");
    }
}

fn finish(child: Child) -> (Option<i32>, String) {
    let o: Output = child.wait_with_output().unwrap();
    (o.status.code(), text(&o.stderr))
}

/// SIGTERM to the script (`scancel`): stir stops with its partial set (exit code 3), the task
/// is not requeued, and ends with code 3. The merge job, which runs after any end of the
/// array, names the unfinished shard and the command that finishes it (exit code 2).
#[test]
fn term_cancels_the_task_without_requeueing_and_the_merge_names_the_shard() {
    let s = Slurm::new();
    let mut t = s.task(&scene(), 0, &[]);
    wait_for_work(&s, &mut t);
    kill("-TERM", &t.id().to_string());
    let (code, err) = finish(t);
    assert_eq!(code, Some(3), "{err}");
    let again = format!(
        "not requeued: continue with `sbatch --array=1 stir-array.sbatch {} {} 1`",
        scene(),
        s.out().display()
    );
    assert!(
        err.contains("shard 1/1 interrupted (cancel); ") && err.contains(&again),
        "{err}"
    );
    assert_eq!(s.calls(), Vec::<String>::new(), "{err}");
    assert_partial_and_clean(&s, "TERM");

    let o = Command::new("bash")
        .arg(repo("scripts/slurm/stir-merge.sbatch"))
        .args([s.out().to_str().unwrap(), "1"])
        .env("STIR", env!("CARGO_BIN_EXE_stir"))
        .output()
        .expect("bash runs");
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("shard 1/1 holds") && err.contains("--shard 1/1 --resume"),
        "{err}"
    );
    assert!(!s.out().join("merged").exists());
}

/// A SIGTERM to the whole job (requeue, preemption, `scancel --full`) reaches stir directly and
/// again through the script, within milliseconds: stir still writes its partial set and leaves
/// no lock or staging folder (exit code 3), and the task is not requeued. SIGINT likewise.
#[test]
fn a_job_wide_term_reaching_stir_twice_still_gives_the_partial_set() {
    for sig in ["-TERM", "-INT"] {
        let s = Slurm::new();
        let mut t = s.task(&scene(), 0, &[]);
        wait_for_work(&s, &mut t);
        kill(sig, &format!("-{}", t.id()));
        let (code, err) = finish(t);
        assert_eq!(code, Some(3), "{sig}: {err}");
        assert!(err.contains("not requeued"), "{sig}: {err}");
        assert!(err.contains("error: interrupted after"), "{sig}: {err}");
        assert_eq!(s.calls(), Vec::<String>::new(), "{sig}");
        assert_partial_and_clean(&s, sig);
    }
}

/// The state letter of process `pid` in `/proc/<pid>/stat` (`T` stopped, `Z` ended).
fn proc_state(pid: u32) -> Option<char> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    stat.rsplit_once(") ")?.1.chars().next()
}

/// Run stir on the scene, send `sig` once it has journaled two realizations, hold its
/// shutdown open with SIGSTOP (the kernel delivers the pending `sig`, the lower number, before
/// it stops the process), send `sig` again 1.5 s later while it is stopped, and let both go on
/// with SIGCONT. Returns the folder, the exit code and stderr, or `None` when the outputs were
/// committed before the stop took hold (the attempt then proves nothing).
fn signal_twice_during_the_shutdown(
    sig: &str,
) -> Option<(tempfile::TempDir, PathBuf, Option<i32>, String)> {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let mut child = Command::new(env!("CARGO_BIN_EXE_stir"))
        .args([
            "run",
            &scene(),
            "--threads",
            "1",
            "--out",
            dir.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let path = dir.join(JOURNAL_FILE);
    while journal::read::<RealizationSums>(&path)
        .ok()
        .flatten()
        .map_or(0, |l| l.entries.len())
        < 2
    {
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no work after 60 s"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let pid = child.id().to_string();
    kill(sig, &pid);
    kill("-STOP", &pid);
    let t = Instant::now();
    while matches!(proc_state(child.id()), Some('R' | 'S' | 'D')) {
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "SIGSTOP did not stop it"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
    // Stopped (not ended) and not yet committed: the shutdown is under way.
    let under_way = proc_state(child.id()) == Some('T') && !dir.join("summary.csv").exists();
    std::thread::sleep(Duration::from_millis(1500));
    kill(sig, &pid);
    kill("-CONT", &pid);
    let (code, err) = finish(child);
    under_way.then_some((tmp, dir, code, err))
}

/// A second SIGTERM while stir is writing its partial set, more than a second after the first
/// (a scheduler's TERM to the job and the script's, `scancel` twice), does not abort the
/// shutdown: stir still writes its partial set, leaves no lock or staging folder and exits
/// with code 3. A second SIGINT after a second (Ctrl-C twice at a terminal) still ends it at
/// once: exit code 3, no outputs, the journal valid, and the next run cleans up after it.
#[test]
fn a_second_term_during_the_shutdown_does_not_abort_it_and_a_second_ctrl_c_does() {
    for (sig, partial) in [("-TERM", true), ("-INT", false)] {
        let mut done = false;
        for attempt in 0..5 {
            let Some((_tmp, dir, code, err)) = signal_twice_during_the_shutdown(sig) else {
                eprintln!("{sig} attempt {attempt}: the outputs were written before the stop");
                continue;
            };
            assert_eq!(code, Some(3), "{sig}: {err}");
            let journaled = journal::read::<RealizationSums>(&dir.join(JOURNAL_FILE))
                .unwrap()
                .unwrap();
            assert!(journaled.entries.len() >= 2 && journaled.dropped.is_none());
            if partial {
                assert!(err.contains("error: interrupted after"), "{sig}: {err}");
                let summary = std::fs::read_to_string(dir.join("summary.csv"))
                    .unwrap_or_else(|e| panic!("{sig}: no summary.csv: {e}; {err}"));
                assert!(summary.contains(",partial,24,"), "{summary}");
                for e in std::fs::read_dir(&dir).unwrap().flatten() {
                    let n = e.file_name().to_string_lossy().into_owned();
                    assert!(!n.starts_with('.'), "{sig}: {n} left in the folder; {err}");
                }
            } else {
                assert!(!err.contains("error: interrupted after"), "{sig}: {err}");
                assert!(!dir.join("summary.csv").exists(), "{sig}: {err}");
                // The lock's holder is gone: the next run takes the folder over.
                let o = Command::new(env!("CARGO_BIN_EXE_stir"))
                    .args(["run", &scene(), "--threads", "2", "--resume", "--quiet"])
                    .args(["--out", dir.to_str().unwrap()])
                    .output()
                    .unwrap();
                assert!(o.status.success(), "{}", text(&o.stderr));
                for e in std::fs::read_dir(&dir).unwrap().flatten() {
                    let n = e.file_name().to_string_lossy().into_owned();
                    assert!(!n.starts_with('.'), "{sig}: {n} left after the resume");
                }
            }
            done = true;
            break;
        }
        assert!(
            done,
            "{sig}: in 5 attempts the stop never came before the outputs"
        );
    }
}

/// SIGUSR1 (the time-limit warning) requeues the task through `scontrol requeue`, unless it
/// was requeued `STIR_MAX_REQUEUE` times already, or a SIGTERM (a cancel) follows it.
#[test]
fn only_the_time_limit_signal_requeues() {
    let s = Slurm::new();
    let mut t = s.task(&scene(), 0, &[]);
    wait_for_work(&s, &mut t);
    kill("-USR1", &t.id().to_string());
    let (code, err) = finish(t);
    assert_eq!(code, Some(3), "{err}");
    assert!(
        err.contains("stopped before the time limit; requeueing (restart 1)"),
        "{err}"
    );
    assert_eq!(s.calls(), ["scontrol requeue 76_1"]);
    assert_partial_and_clean(&s, "USR1");

    // The requeued task resumes and completes; it has nothing to requeue.
    let t = s.task(&scene(), 1, &[]);
    let (code, err) = finish(t);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("(restart 1)") && err.contains("resuming: "),
        "{err}"
    );
    assert_eq!(s.calls().len(), 1);

    for (what, restarts, then_term) in [("the limit", 2, false), ("a cancel", 0, true)] {
        let s = Slurm::new();
        let mut t = s.task(&scene(), restarts, &[("STIR_MAX_REQUEUE", "2")]);
        wait_for_work(&s, &mut t);
        kill("-USR1", &t.id().to_string());
        if then_term {
            kill("-TERM", &t.id().to_string());
        }
        let (code, err) = finish(t);
        assert_eq!(code, Some(3), "{what}: {err}");
        assert_eq!(s.calls(), Vec::<String>::new(), "{what}: {err}");
        let wanted = if then_term {
            "interrupted (cancel); not requeued"
        } else {
            "stopped at the time limit 2 times; giving up"
        };
        assert!(err.contains(wanted), "{what}: {err}");
        assert_partial_and_clean(&s, what);
    }
}

/// stir's own failure ends the task with its code and no requeue (a scene that does not exist:
/// exit code 2).
#[test]
fn a_failing_run_ends_the_task_with_its_code() {
    let s = Slurm::new();
    let missing = s.root.join("no-such-scene.toml");
    let (code, err) = finish(s.task(missing.to_str().unwrap(), 0, &[]));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("no-such-scene.toml"), "{err}");
    assert_eq!(s.calls(), Vec::<String>::new());
}

/// `submit.sh`: the options before `--` go to the array and to the merge job (`--account`,
/// `--partition`), those after it to the array alone; the logs go to OUTDIR/logs; the merge
/// depends on any end of the array (`afterany`, so a cancelled task cannot leave it pending
/// for ever), with the array's job id as `--parsable` gave it.
#[test]
fn submit_passes_shared_options_to_both_jobs_and_the_merge_follows_any_end() {
    let s = Slurm::new();
    let out = s.out();
    let o = Command::new("bash")
        .arg(repo("scripts/slurm/submit.sh"))
        .args([&scene(), out.to_str().unwrap(), "4"])
        .args(["--account=proj", "--partition", "cpu", "--"])
        .args(["--cpus-per-task=8", "--time=02:00:00"])
        .env("PATH", s.path())
        .output()
        .expect("bash runs");
    let err = text(&o.stderr);
    assert!(o.status.success(), "{err}");
    let calls = s.calls();
    assert_eq!(calls.len(), 2, "{calls:?}");
    let logs = out.join("logs");
    let (array, merge) = (&calls[0], &calls[1]);
    for (call, wanted) in [
        (
            array,
            vec![
                "sbatch --parsable --array=1-4".to_string(),
                format!("--output={}/stir-shard-%A_%a.log", logs.display()),
                "--account=proj --partition cpu --cpus-per-task=8 --time=02:00:00".into(),
                format!("stir-array.sbatch {} {} 4", scene(), out.display()),
            ],
        ),
        (
            merge,
            vec![
                "sbatch --parsable --dependency=afterany:1000".to_string(),
                format!("--output={}/stir-merge-%j.log", logs.display()),
                "--account=proj --partition cpu".into(),
                format!("stir-merge.sbatch {} 4", out.display()),
            ],
        ),
    ] {
        for w in wanted {
            assert!(call.contains(&w), "{w:?} not in {call:?}");
        }
    }
    assert!(
        !merge.contains("--cpus-per-task") && !merge.contains("--time"),
        "{merge}"
    );
    assert!(logs.is_dir());
    let said = text(&o.stdout);
    assert!(
        said.contains("array job 1000 (4 shards), merge job 1001")
            && said.contains(&format!("logs in {}", logs.display())),
        "{said}"
    );

    // Without `--`, every option goes to both jobs.
    let s = Slurm::new();
    let o = Command::new("bash")
        .arg(repo("scripts/slurm/submit.sh"))
        .args([&scene(), s.out().to_str().unwrap(), "2", "--qos=long"])
        .env("PATH", s.path())
        .output()
        .expect("bash runs");
    assert!(o.status.success(), "{}", text(&o.stderr));
    let calls = s.calls();
    assert!(calls.iter().all(|c| c.contains("--qos=long")), "{calls:?}");
}

/// With N given, the array task id is the shard number: shard 2 of 2 runs alone as an array of
/// one task (id 2), as a cancelled shard is run again; an id outside 1..N is refused (exit
/// code 2) before stir starts.
#[test]
fn with_n_given_the_task_id_is_the_shard() {
    let s = Slurm::new();
    let out = s.out();
    let o = s.out().display().to_string();
    let sc = scene();
    let only_2 = [
        ("SLURM_ARRAY_TASK_ID", "2"),
        ("SLURM_ARRAY_TASK_MIN", "2"),
        ("SLURM_ARRAY_TASK_MAX", "2"),
    ];
    let (code, err) = finish(s.task_of(&[&sc, &o, "2"], 0, &only_2));
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("shard 2/2 into"), "{err}");
    let summary = std::fs::read_to_string(out.join("shard-2-of-2/summary.csv")).unwrap();
    assert!(summary.contains(",complete,12,2/2"), "{summary}");
    assert!(!out.join("shard-1-of-1").exists());

    let (code, err) = finish(s.task_of(&[&sc, &o, "1"], 0, &only_2));
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("array task id 2 is not a shard of 1..1"),
        "{err}"
    );
}
