//! Estimates that would be silently wrong say so: an automatic chain cut before the tumble
//! correlation has decayed warns (in the summary, and on standard error with `--csv`), a
//! tumble law that never decorrelates is refused with an automatic chain, and an estimate in
//! which every run was excluded says that its `0 ± 0` is no measurement.

use std::process::{Command, Output};

fn stir(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_stir"))
        .args(args)
        .output()
        .expect("the stir binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn a_cut_automatic_chain_warns_with_the_lags_it_needs() {
    let o = stir(&[
        "drr",
        "--tumble",
        "cos:-0.99",
        "--samples",
        "4096",
        "--quiet",
    ]);
    let out = text(&o.stdout);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(out.contains("(64 lags)"), "{out}");
    assert!(
        out.contains("warning: the automatic chain stops at 64 lags")
            && out.contains("needs about 917 lags"),
        "{out}"
    );
    // With --csv the table stays a table and the warning goes to standard error.
    let o = stir(&[
        "drr",
        "--tumble",
        "cos:-0.99",
        "--samples",
        "4096",
        "--quiet",
        "--csv",
    ]);
    assert!(o.status.success());
    assert_eq!(text(&o.stdout).lines().count(), 2, "{}", text(&o.stdout));
    assert!(text(&o.stderr).starts_with("stir: warning: the automatic chain stops at 64 lags"));
    // In a box the box's lags are added to the advice.
    let o = stir(&[
        "drr",
        "--tumble",
        "cos:0.9",
        "--bc",
        "periodic",
        "--box",
        "200",
        "--samples",
        "4096",
        "--quiet",
    ]);
    assert!(
        text(&o.stdout).contains("needs about 104 lags"),
        "{}",
        text(&o.stdout)
    );
}

#[test]
fn converged_chains_and_given_chains_do_not_warn() {
    for args in [
        &["drr", "--tumble", "cos:0.5", "--samples", "4096", "--quiet"][..],
        &[
            "drr",
            "--samples",
            "4096",
            "--quiet",
            "--bc",
            "antipodal",
            "--box",
            "300",
        ][..],
        &[
            "drr",
            "--tumble",
            "cos:-0.99",
            "--chain",
            "8",
            "--samples",
            "4096",
            "--quiet",
        ][..],
    ] {
        let o = stir(args);
        assert!(o.status.success(), "{args:?}");
        assert!(
            !text(&o.stdout).contains("warning"),
            "{args:?}: {}",
            text(&o.stdout)
        );
        assert!(o.stderr.is_empty(), "{args:?}: {}", text(&o.stderr));
    }
}

#[test]
fn a_tumble_law_that_never_decorrelates_is_refused_with_an_automatic_chain() {
    // (`cos:±1` is refused by the validator already: G must lie in (-1, 1).)
    for tumble in ["angle:180", "angle:0"] {
        let o = stir(&["drr", "--tumble", tumble, "--samples", "4096"]);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{tumble}: {err}");
        assert!(
            err.starts_with("error: ") && err.contains("the runs never decorrelate"),
            "{tumble}: {err}"
        );
        assert!(o.stdout.is_empty());
    }
    // A given chain is the D of runs correlated over that many lags: it runs.
    let o = stir(&[
        "drr",
        "--tumble",
        "angle:180",
        "--chain",
        "4",
        "--samples",
        "4096",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
}

#[test]
fn every_run_excluded_says_that_zero_is_no_measurement() {
    // In a box smaller than the exclusion radius every run passes within ε of its tracer
    // (4096 chains of 30 runs: the mixing bound stops the chain at 15 lags at λ/L = 1/3).
    let o = stir(&[
        "drr",
        "--bc",
        "periodic",
        "--box",
        "3",
        "--exclusion",
        "10",
        "--lambda",
        "1",
        "--samples",
        "4096",
        "--quiet",
    ]);
    let out = text(&o.stdout);
    assert!(o.status.success());
    assert!(out.contains("= 0.000000 ± 0.000e0"), "{out}");
    assert!(
        out.contains("warning: every one of the 122880 runs passed within"),
        "{out}"
    );
    // Runs far shorter than ε in open space: the radial draws reach past ε (their scale is ε,
    // not λ), so the estimate is a measurement, not a warning.
    let o = stir(&["drr", "--lambda", "1e-8", "--samples", "4096", "--quiet"]);
    assert!(!text(&o.stdout).contains("warning"), "{}", text(&o.stdout));
    // Most runs excluded but some contributing: an estimate, no warning.
    let o = stir(&["drr", "--lambda", "0.1", "--samples", "4096", "--quiet"]);
    assert!(!text(&o.stdout).contains("warning"), "{}", text(&o.stdout));
}
