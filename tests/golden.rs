//! Golden scenes: small scenes under `tests/golden/scenes/` whose outputs were recorded in
//! `tests/golden/expected/<scene>/` (wall times and the vector path's name removed), and
//! golden commands (`tests/golden/commands.toml`: the estimators run from flags) whose CSV on
//! standard output was recorded in `tests/golden/expected/<name>/stdout.csv`. Every output cell
//! must come back bit for bit, on the vector path this CPU picks and on the portable one, so
//! that refactors and the run-time choice of SIMD code cannot change a result unnoticed.
//!
//! The scenes cover the fast estimator (`drr.csv`, `scan.csv`), the split (`split.csv`), the
//! event engine with the far field in both boxes, thermal noise, the near field (handed the far
//! field's exclusions, on its own in an antipodal box, and with the k-d tree search), time
//! stepping (the far field alone, and with the near field and thermal noise) and the
//! displacement histograms (`pdf.csv`, `exceedance.csv`, `tails.csv`). The expected files of
//! the far-field scenes were written before the engine became a loop of effects,
//! `thermal_periodic` by the first build with the thermal clock, and the near-field,
//! time-stepping and histogram scenes, `split_sweep` and the commands (`split_*`, `pdfpred_*`)
//! by the build before the engine's world, effects and observers were split into their own
//! modules and the estimators ran on one driver; `pdfpred_open` was re-recorded when the default
//! grid of `stir pdf` came to stop at the inversion's floor (issue 22 item 4: 24 rows with P
//! below 1e-6, 7 of them negative, gone, a `note` column added; every value left is the same
//! bit for bit). The fast estimator's box rows (`drr.csv` of `antipodal_exp_vmf`, `periodic_far`
//! and `periodic_long_runs`, and `scan_small/scan.csv`) were re-recorded for issue 25: box
//! chains with uniform tumbles became antithetic pairs, the mixing bound stopped `periodic_far`'s
//! automatic chain at 15 lags, and the proposal's uniform weight became a function of `λ/L`.
//! Of the 18 recorded ratios, 17 moved by less than 1σ and one by 2.1σ (`periodic_long_runs`,
//! which a 400000-chain run of both builds, seed 5, puts 1.5σ apart). A column of the expected file that the binary
//! no longer writes must be a counter that is 0 there. To record a new scene (never to silence
//! a difference), run the binary on it and strip the `wall_s` and `simd` columns.

use std::path::{Path, PathBuf};
use std::process::Command;

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

fn read_csv(path: &Path) -> Vec<Vec<String>> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_path(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    r.records()
        .map(|rec| rec.unwrap().iter().map(String::from).collect())
        .collect()
}

/// Every column of `expected` (except `wall_s`) equals the same column of `got`, row by row.
fn compare(expected: &Path, got: &Path) -> Result<(), String> {
    let (e, g) = (read_csv(expected), read_csv(got));
    if e.len() != g.len() {
        return Err(format!("{} rows, expected {}", g.len(), e.len()));
    }
    let (Some(eh), Some(gh)) = (e.first(), g.first()) else {
        return Ok(());
    };
    for (j, h) in eh.iter().enumerate() {
        // Wall times and the vector path's name depend on the machine.
        if h == "wall_s" || h == "simd" {
            continue;
        }
        let Some(k) = gh.iter().position(|x| x == h) else {
            if e[1..].iter().all(|row| row[j] == "0") {
                continue;
            }
            return Err(format!("column {h} is missing"));
        };
        for (r, (er, gr)) in e.iter().zip(&g).enumerate().skip(1) {
            if er[j] != gr[k] {
                return Err(format!(
                    "column {h}, row {r}: {} instead of {}",
                    gr[k], er[j]
                ));
            }
        }
    }
    Ok(())
}

#[test]
fn golden_scenes_give_the_recorded_outputs_on_every_vector_path() {
    let dir = golden_dir();
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(dir.join("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 13, "golden scenes: {scenes:?}");
    let out = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    let mut compared = 0;
    for scene in &scenes {
        let name = scene.file_stem().unwrap().to_string_lossy().to_string();
        let expected = dir.join("expected").join(&name);
        for path in ["detect", "portable"] {
            let o = out.path().join(format!("{name}-{path}"));
            let mut cmd = Command::new(env!("CARGO_BIN_EXE_stir"));
            cmd.args([
                "run",
                scene.to_str().unwrap(),
                "--quiet",
                "--threads",
                "2",
                "--out",
            ])
            .arg(&o);
            if path == "portable" {
                cmd.env("STIR_SIMD", "portable");
            } else {
                cmd.env_remove("STIR_SIMD");
            }
            let st = cmd.output().unwrap();
            assert!(
                st.status.success(),
                "{name} ({path}): {}",
                String::from_utf8_lossy(&st.stderr)
            );
            for file in [
                "msd.csv",
                "drr.csv",
                "scan.csv",
                "split.csv",
                "summary.csv",
                "pdf.csv",
                "exceedance.csv",
                "tails.csv",
            ] {
                let e = expected.join(file);
                if !e.exists() {
                    continue;
                }
                compared += 1;
                if let Err(why) = compare(&e, &o.join(file)) {
                    failures.push(format!("{name}/{file} ({path}): {why}"));
                }
            }
            if path == "portable" {
                let summary = std::fs::read_to_string(o.join("summary.csv")).unwrap_or_default();
                if !summary.is_empty() {
                    assert!(summary.contains("portable"), "{name}: {summary}");
                }
            }
        }
    }
    assert!(compared >= 60, "only {compared} files compared");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn golden_commands_give_the_recorded_csv_on_every_vector_path() {
    let dir = golden_dir();
    let text = std::fs::read_to_string(dir.join("commands.toml")).unwrap();
    let commands: toml::Table = toml::from_str(&text).unwrap();
    assert!(commands.len() >= 5, "golden commands: {commands:?}");
    let out = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for (name, c) in &commands {
        let args: Vec<&str> = c["args"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a.as_str().unwrap())
            .collect();
        let expected = dir.join("expected").join(name).join("stdout.csv");
        for path in ["detect", "portable"] {
            let mut cmd = Command::new(env!("CARGO_BIN_EXE_stir"));
            cmd.args(&args).args(["--threads", "2"]);
            if path == "portable" {
                cmd.env("STIR_SIMD", "portable");
            } else {
                cmd.env_remove("STIR_SIMD");
            }
            let st = cmd.output().unwrap();
            assert!(
                st.status.success(),
                "{name} ({path}): {}",
                String::from_utf8_lossy(&st.stderr)
            );
            let got = out.path().join(format!("{name}-{path}.csv"));
            std::fs::write(&got, &st.stdout).unwrap();
            if let Err(why) = compare(&expected, &got) {
                failures.push(format!("{name} ({path}): {why}"));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
