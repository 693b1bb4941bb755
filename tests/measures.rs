//! The library's measure API (`stir::ops::measures_of`) without the binary: a scene's
//! measures run and staged by the library alone give the outputs `stir run` writes, and their
//! headers are checked before anything runs.

use std::path::Path;
use std::process::Command;

use stir::driver::Silent;
use stir::ops::{measures_of, work_of, JournalOptions, Shard};
use stir::output::OutputSet;
use stir::scene::Scene;

fn repo(p: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// The quickstart scene with fewer realizations and samples (same kinds of measure).
fn small_quickstart() -> Scene {
    let text = std::fs::read_to_string(repo("scenarios/quickstart.toml")).unwrap();
    assert!(text.contains("realizations = 16") && text.contains("rel_error = 2e-3"));
    let text = text
        .replace("realizations = 16", "realizations = 4")
        .replace("rel_error = 2e-3", "samples = 65536");
    stir::scene::parse_str(&text, "quickstart.toml").expect("the quickstart scene is valid")
}

fn opts(scene: &Scene, shard: Option<Shard>) -> JournalOptions {
    JournalOptions {
        seed: scene.settings.seed,
        threads: 1,
        quiet: true,
        resume: false,
        shard,
    }
}

/// The rows of a csv file without its `wall_s` column (wall times differ between runs).
fn csv_without_wall(path: &Path) -> Vec<Vec<String>> {
    let t = std::fs::read_to_string(path).unwrap();
    let rows: Vec<Vec<String>> = t
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let wall = rows[0].iter().position(|h| h == "wall_s");
    rows.into_iter()
        .map(|r| {
            r.into_iter()
                .enumerate()
                .filter(|(i, _)| Some(*i) != wall)
                .map(|(_, c)| c)
                .collect()
        })
        .collect()
}

#[test]
fn library_measures_write_what_stir_run_writes() {
    let scene = small_quickstart();
    let o = opts(&scene, None);
    let mut measures = measures_of(&scene, &o).unwrap();
    let tables: Vec<&str> = measures.iter().map(|m| m.table()).collect();
    assert_eq!(tables, ["[measure.drr]", "[measure.msd]"]);
    assert_eq!(measures[1].units(), ("realizations", 4));
    let work = work_of(&scene, &measures, None);
    assert!(work.seconds() > 0.0 && work.samples == 65536.0, "{work:?}");

    let tmp = tempfile::tempdir().unwrap();
    let lib_dir = tmp.path().join("lib");
    let mut out = OutputSet::open(&lib_dir).unwrap();
    let mut lines = Vec::new();
    for m in measures.iter_mut() {
        let outcome = m.run(&scene, out.dir(), &o, &Silent).unwrap();
        assert!(!outcome.interrupted && outcome.resumed == 0);
        lines.extend(m.stage(&scene, &o, &mut out).unwrap());
    }
    out.commit("manifest").unwrap();
    assert!(lines[0].starts_with("D_rr: periodic box L = 200"), "{lines:?}");

    // The same scene through the binary.
    let scene_file = tmp.path().join("quickstart.toml");
    std::fs::write(&scene_file, stir::scene::to_toml(&scene, "test")).unwrap();
    let cli_dir = tmp.path().join("cli");
    let run = Command::new(env!("CARGO_BIN_EXE_stir"))
        .args(["run", "--quiet", "--threads", "1", "--out"])
        .arg(&cli_dir)
        .arg(&scene_file)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.starts_with(&lines[0][..40]), "{stdout}");
    for f in ["drr.csv", "msd.csv"] {
        assert_eq!(
            csv_without_wall(&lib_dir.join(f)),
            csv_without_wall(&cli_dir.join(f)),
            "{f}"
        );
    }
}

#[test]
fn headers_are_checked_before_anything_runs() {
    let scene = small_quickstart();
    // 4 realizations cannot make 5 shards: refused when the measures are built.
    let e = measures_of(&scene, &opts(&scene, Some(Shard { i: 1, n: 5 })))
        .err()
        .expect("more shards than realizations");
    assert!(e.to_string().contains("fewer than 5 shards"), "{e}");
    assert_eq!(stir::class_of(&e), Some(stir::ErrorClass::BadInput));
    // A scene without measures has none.
    let mut bare = scene.clone();
    bare.measures = Default::default();
    assert!(measures_of(&bare, &opts(&bare, None)).unwrap().is_empty());
}
