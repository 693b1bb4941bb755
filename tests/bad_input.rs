//! Golden bad-input suite: every `tests/bad_scenes/*.toml` is a scene with one mistake, carrying
//! the message fragments the error must contain in leading `# expect: ...` comment lines. One
//! test runs them all through the real binary (`stir run FILE`) and checks: exit code 2, no
//! panic, an `error: ` line naming the file, and every expected fragment.
//!
//! To add a case, drop a file into `tests/bad_scenes/` with its `# expect:` lines.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Minimum number of cases: guards against the folder going missing or being emptied.
const MIN_CASES: usize = 40;

fn run_stir(file: &Path) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_stir"))
        .arg("run")
        .arg(file)
        // No outputs may be written for a bad scene; run where a stray one would be noticed.
        .current_dir(env!("CARGO_TARGET_TMPDIR"))
        .output()
        .expect("the stir binary runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Check one bad input; returns a description of every failed expectation.
fn check(file: &Path, expects: &[String]) -> Vec<String> {
    let (code, stdout, stderr) = run_stir(file);
    let name = file.file_name().unwrap().to_string_lossy().into_owned();
    let mut fails = Vec::new();
    let mut fail = |what: String| fails.push(format!("{name}: {what}\n  stderr: {stderr:?}"));
    if code != Some(2) {
        fail(format!(
            "exit code {code:?}, expected 2 (stdout: {stdout:?})"
        ));
    }
    if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
        fail("panicked".into());
    }
    if !stderr.starts_with("error: ") {
        fail("stderr does not start with `error: `".into());
    }
    if stderr.lines().count() > 2 {
        fail("message longer than two lines".into());
    }
    if !stderr.contains(&name) {
        fail("stderr does not name the file".into());
    }
    for e in expects {
        if !stderr.contains(e.as_str()) {
            fail(format!("missing expected fragment {e:?}"));
        }
    }
    fails
}

#[test]
fn every_bad_scene_fails_with_its_expected_message() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/bad_scenes");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(
        files.len() >= MIN_CASES,
        "only {} bad scenes in {}",
        files.len(),
        dir.display()
    );

    let mut fails = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let expects: Vec<String> = text
            .lines()
            .filter_map(|l| l.strip_prefix("# expect:"))
            .map(|e| e.trim().to_string())
            .filter(|e| !e.is_empty())
            .collect();
        if expects.is_empty() {
            fails.push(format!("{}: no `# expect:` line", f.display()));
            continue;
        }
        fails.extend(check(f, &expects));
    }

    // A file that does not exist: named, with the operating system's reason.
    let missing = dir.join("no_such_scene.toml");
    fails.extend(check(&missing, &["cannot read".into(), "os error".into()]));

    assert!(
        fails.is_empty(),
        "{} of {} bad inputs misbehaved:\n{}",
        fails.len(),
        files.len() + 1,
        fails.join("\n")
    );
}

/// Bad `stir drr` flags: exit code 2, no panic, one `error: ` line that names the flag (in the
/// form the user typed it) and the allowed values or range.
#[test]
fn bad_drr_flags_fail_with_the_flag_named() {
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["--tumble", "bogus"],
            &["--tumble", "\"bogus\"", "uniform, angle:DEG or cos:G"],
        ),
        (
            &["--tumble", "angle:abc"],
            &["--tumble angle:DEG", "\"abc\"", "not a number"],
        ),
        (&["--tumble", "cos:2"], &["--tumble cos:G", "(-1, 1)"]),
        (&["--lambda", "-1"], &["--lambda", "-1", "> 0"]),
        (
            &["--bc", "periodic", "--box", "1.5"],
            &["--box", "1.5", "diameter"],
        ),
        (&["--samples", "0"], &["--samples", "≥ 1"]),
        (
            &["--bc", "nowhere"],
            &["--bc", "nowhere", "unbounded, periodic, antipodal"],
        ),
    ];
    assert_flag_refusals(&["drr"], cases);
}

/// Bad `stir split` capture flags: exit code 2 before any work, one `error: ` line naming the
/// flag, the value and the allowed range.
#[test]
fn bad_split_capture_flags_fail_with_the_flag_named() {
    let cases: &[(&[&str], &[&str])] = &[
        (&["--capture", "1.5"], &["--capture", "1.5", "[0, 0.9]"]),
        (&["--capture", "-0.1"], &["--capture", "-0.1", "[0, 0.9]"]),
        (&["--capture", "nan"], &["--capture", "NaN", "[0, 0.9]"]),
        (&["--shell", "0.95"], &["--shell", "0.95", "[0, 0.9]"]),
        (
            &["--capture", "0.5", "--shell", "0.5"],
            &["--shell", "0.5", "0.9 minus --capture"],
        ),
        (&["--shell-width", "1"], &["--shell-width", "1", "(0, 1)"]),
    ];
    assert_flag_refusals(&["split", "--beta", "2", "--samples", "10"], cases);
}

/// The folder and journal flags, declared once for every command, need `--out` where the
/// folder is optional (`drr`, `split`, `pdf` only print without one): each is refused by name.
#[test]
fn folder_flags_without_out_are_refused() {
    for prefix in [&["drr"][..], &["split"], &["pdf", "--t", "10"]] {
        let cases: &[(&[&str], &[&str])] = &[
            (&["--resume"], &["--resume needs --out"]),
            (&["--shard", "1/2"], &["--shard needs --out"]),
            (&["--overwrite"], &["--overwrite needs --out"]),
        ];
        assert_flag_refusals(prefix, cases);
    }
}

/// Each case (`prefix` then its flags) exits with code 2 before any work: one clean
/// `error: ` line holding every expected fragment, nothing on stdout. All failures are
/// reported together.
fn assert_flag_refusals(prefix: &[&str], cases: &[(&[&str], &[&str])]) {
    let mut fails = Vec::new();
    for (args, expects) in cases {
        let out = Command::new(env!("CARGO_BIN_EXE_stir"))
            .args(prefix)
            .args(*args)
            .output()
            .expect("the stir binary runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        let mut fail = |what: &str| fails.push(format!("{args:?}: {what}\n  stderr: {stderr:?}"));
        if out.status.code() != Some(2) {
            fail(&format!("exit code {:?}, expected 2", out.status.code()));
        }
        if stderr.contains("panicked") || !stderr.starts_with("error: ") {
            fail("no clean `error: ` line");
        }
        if !out.stdout.is_empty() {
            fail("wrote to stdout");
        }
        for e in *expects {
            if !stderr.contains(e) {
                fail(&format!("missing expected fragment {e:?}"));
            }
        }
    }
    assert!(fails.is_empty(), "{}", fails.join("\n"));
}
