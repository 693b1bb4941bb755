//! `stir pdf` never prints a negative probability (issue 22 item 4): values below the
//! inversion's floor (`stir::estimate::pdf::P_FLOOR`) are reported as below it, and the default
//! grid of thresholds stops at the first of them. Checked through the binary on the README's
//! own `stir pdf` example (read from README.md, so the test follows the README) and on the
//! default grid of the default swimmer.

use std::path::PathBuf;
use std::process::Command;

use stir::estimate::pdf::P_FLOOR;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The words of the README's `stir pdf` example (the first line that starts with it), the
/// trailing comment removed.
fn readme_pdf_example() -> Vec<String> {
    let text = std::fs::read_to_string(repo().join("README.md")).expect("README.md");
    let line = text
        .lines()
        .find(|l| l.starts_with("stir pdf "))
        .expect("the README has a `stir pdf` example");
    let cmd = line.split('#').next().unwrap_or(line);
    cmd.split_whitespace().skip(1).map(str::to_string).collect()
}

fn run(args: &[String], cwd: &std::path::Path) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_stir"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("stir runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{args:?}: {err}");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Checks one `prediction.csv` / `--csv` text: every `p_x` is either a number ≥ the floor or an
/// empty cell with a note, every density present is ≥ 0 with `x·density` ≥ the floor, and on
/// the default grid only the last row of each time is below the floor. Returns the rows below
/// the floor.
fn check_csv(text: &str, default_grid: bool) -> usize {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    assert_eq!(
        header,
        [
            "t",
            "x",
            "p_x",
            "p_x_stderr",
            "density",
            "density_stderr",
            "note"
        ]
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    assert!(!rows.is_empty());
    let mut below = 0;
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), 7, "{r:?}");
        let x: f64 = r[1].parse().expect("x");
        let num = |c: &str| -> Option<f64> { (!c.is_empty()).then(|| c.parse().expect(c)) };
        match num(&r[2]) {
            Some(p) => {
                assert!((P_FLOOR..=1.0 + 1e-3).contains(&p), "row {i}: p_x {p}");
                assert!(num(&r[3]).is_some_and(|s| s >= 0.0), "row {i}: {r:?}");
            }
            None => {
                below += 1;
                assert!(
                    r[3].is_empty() && r[4].is_empty() && r[5].is_empty(),
                    "{r:?}"
                );
                assert!(r[6].contains("below the floor"), "{r:?}");
                if default_grid {
                    // The grid stops here: the next row (if any) is another time's first.
                    if let Some(next) = rows.get(i + 1) {
                        assert_ne!(next[0], r[0], "row {i}: the default grid goes on: {next:?}");
                    }
                }
            }
        }
        if let Some(d) = num(&r[4]) {
            assert!(
                d >= 0.0 && x * d >= P_FLOOR,
                "row {i}: density {d} at x {x}"
            );
        } else {
            assert!(r[6].contains("density"), "{r:?}");
        }
    }
    below
}

/// The console table: no negative number in the P(|Δx|>x) or density columns, and the phrase
/// that names the floor wherever a `<floor` marker is printed.
fn check_table(text: &str) {
    let marker = format!("<{P_FLOOR:e}");
    let mut saw_marker = false;
    for line in text
        .lines()
        .filter(|l| l.starts_with("  ") && !l.contains("P(|Δx|>x)"))
    {
        let cells: Vec<&str> = line.split_whitespace().collect();
        if cells[0].starts_with('<') {
            continue; // the explanation line
        }
        saw_marker |= line.contains(&marker);
        for c in &cells[1..] {
            if let Ok(v) = c.parse::<f64>() {
                assert!(v >= 0.0, "a negative value in {line:?}");
            }
        }
    }
    if saw_marker {
        assert!(text.contains("below the inversion's floor"), "{text}");
    }
}

#[test]
fn the_readme_example_prints_no_negative_probability() {
    let dir = tempfile::tempdir().expect("temp dir");
    let words = readme_pdf_example();
    assert!(words.iter().any(|w| w == "--out"), "{words:?}");
    let table = run(&words, dir.path());
    check_table(&table);
    let out = words
        .iter()
        .skip_while(|w| *w != "--out")
        .nth(1)
        .expect("--out DIR");
    let csv = std::fs::read_to_string(dir.path().join(out).join("prediction.csv"))
        .expect("prediction.csv");
    // Before issue 22's fix this example printed P down to −1e-7 at x = 2.5 … 34 a: the far
    // tail is below the floor, so each time ends with one row below it.
    assert_eq!(check_csv(&csv, true), 2);
    // The same flags with --csv print the same rows.
    let mut csv_words: Vec<String> = words
        .iter()
        .take_while(|w| *w != "--out")
        .cloned()
        .collect();
    csv_words.extend(["--csv".into(), "--quiet".into()]);
    assert_eq!(run(&csv_words, dir.path()), csv);
}

#[test]
fn the_default_grid_stops_at_the_floor() {
    let dir = tempfile::tempdir().expect("temp dir");
    let args: Vec<String> = ["pdf", "--t", "50,500", "--samples", "8000", "--seed", "3"]
        .map(String::from)
        .to_vec();
    check_table(&run(&args, dir.path()));
    let mut csv = args.clone();
    csv.push("--csv".into());
    check_csv(&run(&csv, dir.path()), true);
    // Given thresholds are all printed, those below the floor as below it.
    let mut given = args;
    given.extend([
        "--x".into(),
        "1e-3,1e-2,0.1,1,10,100".into(),
        "--csv".into(),
    ]);
    let text = run(&given, dir.path());
    assert_eq!(text.lines().count(), 1 + 2 * 6);
    assert!(check_csv(&text, false) >= 2);
}
