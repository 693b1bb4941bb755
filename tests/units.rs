//! Physical units: the unit table against reference conversions (`tests/data/units.toml`), the
//! conversion of scenes with units to swimmer units (the same scene written both ways is the
//! same `Scene`, and gives the same numbers through the binary), presets and their overrides,
//! the resolved scene's round trip, and unit errors on the command line.

use std::path::Path;
use std::process::Command;

use stir::scene::{self, presets, Scene};
use stir::swimmer::{RunLaw, TumbleLaw};
use stir::units::{parse_as, Kind, Scale};

fn kind(name: &str) -> Kind {
    match name {
        "length" => Kind::Length,
        "speed" => Kind::Speed,
        "time" => Kind::Time,
        "density" => Kind::Density,
        "diffusivity" => Kind::Diffusivity,
        "fraction" => Kind::Fraction,
        k => panic!("unknown kind {k} in tests/data/units.toml"),
    }
}

#[test]
fn unit_table_gives_the_reference_conversions() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/units.toml");
    let data: toml::Table = std::fs::read_to_string(&path).unwrap().parse().unwrap();
    let ok = data["ok"].as_array().unwrap();
    let err = data["err"].as_array().unwrap();
    assert!(ok.len() >= 20 && err.len() >= 10);
    for case in ok {
        let text = case["text"].as_str().unwrap();
        let want = case["base"].as_float().unwrap();
        let rel = case["rel"].as_float().unwrap();
        let got = parse_as(text, kind(case["kind"].as_str().unwrap()))
            .unwrap_or_else(|e| panic!("{text:?}: {e}"));
        assert!(
            (got - want).abs() <= rel * want.abs(),
            "{text:?}: {got:e}, expected {want:e} (rel {rel:e})"
        );
    }
    for case in err {
        let text = case["text"].as_str().unwrap();
        let message = case["message"].as_str().unwrap();
        match parse_as(text, kind(case["kind"].as_str().unwrap())) {
            Ok(x) => panic!("{text:?} read as {x}, expected an error"),
            Err(e) => assert!(e.to_string().contains(message), "{text:?}: {e}"),
        }
    }
}

/// A scene in physical units whose every conversion is exact (a = 1 µm, V = 16 µm/s: lengths
/// divide by 1, times multiply by 16, the diffusivity divides by 16, the density "1e9 /ml" is
/// 1e9/1e12, correctly rounded like the literal 1e-3), and the same scene in swimmer units.
const PHYSICAL: &str = r#"
version = 1
name = "units"
[swimmer]
radius = "1 um"
speed = "16 um/s"
beta = 1.5
run = { law = "exponential", length = "20 um" }
tumble = { law = "fixed_angle", angle_deg = 68 }
[domain]
bc = "periodic"
box = "20 um"
[suspension]
density = "1e9 /ml"
[tracers]
count = 20
[effects]
far_field = { exclusion = "1 um" }
thermal = { diffusivity = "0.16 um^2/s" }
[measure.drr]
samples = 16384
[measure.msd]
duration = "10 s"
realizations = 4
times = { log = ["0.25 s", "10 s", 12] }
fit = ["5 s", "10 s"]
"#;

const SWIMMER: &str = r#"
version = 1
name = "units"
[swimmer]
radius = 1.0
speed = 1.0
beta = 1.5
run = { law = "exponential", length = 20.0 }
tumble = { law = "fixed_angle", angle_deg = 68 }
[domain]
bc = "periodic"
box = 20.0
[suspension]
density = 1e-3
[tracers]
count = 20
[effects]
far_field = { exclusion = 1.0 }
thermal = { diffusivity = 0.01 }
[measure.drr]
samples = 16384
[measure.msd]
duration = 160.0
realizations = 4
times = { log = [4.0, 160.0, 12] }
fit = [80.0, 160.0]
"#;

#[test]
fn a_scene_with_units_is_the_same_scene_in_swimmer_units() {
    let physical = scene::parse_str(PHYSICAL, "physical").unwrap();
    let swimmer = scene::parse_str(SWIMMER, "swimmer").unwrap();
    assert_eq!(
        physical.units,
        Some(Scale {
            radius_um: 1.0,
            speed_um_s: 16.0
        })
    );
    assert_eq!(swimmer.units, None);
    assert_eq!(
        Scene {
            units: None,
            ..physical.clone()
        },
        swimmer
    );
    // The resolved scene writes the radius and speed with units and the rest in swimmer units;
    // it reads back to exactly the same scene, units included.
    let toml = scene::to_toml(&physical, "test");
    assert!(toml.contains("radius = \"1 um\"") && toml.contains("speed = \"16 um/s\""));
    assert_eq!(scene::parse_str(&toml, "resolved").unwrap(), physical);
}

/// `column` of a one-row CSV file.
fn cell(path: &Path, column: &str) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let row: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header
        .iter()
        .position(|h| *h == column)
        .unwrap_or_else(|| panic!("{}: no column {column}", path.display()));
    row[i].to_string()
}

fn num(path: &Path, column: &str) -> f64 {
    cell(path, column).parse().unwrap()
}

fn stir(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_stir"))
        .args(args)
        .output()
        .expect("the stir binary runs")
}

#[test]
fn the_binary_gives_the_same_numbers_for_both_writings() {
    let dir = tempfile::tempdir().unwrap();
    let mut outs = Vec::new();
    for (name, text) in [("physical", PHYSICAL), ("swimmer", SWIMMER)] {
        let scene = dir.path().join(format!("{name}.toml"));
        std::fs::write(&scene, text).unwrap();
        let out = dir.path().join(name);
        let st = stir(&[
            "run",
            scene.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
        let stdout = String::from_utf8_lossy(&st.stdout).into_owned();
        assert_eq!(stdout.contains("µm²/s"), name == "physical", "{stdout}");
        outs.push(out);
    }
    let (p, s) = (&outs[0], &outs[1]);
    // Every swimmer-unit column of the swimmer scene's files is in the physical scene's, bit
    // for bit; the physical scene's files have more columns after them.
    for file in ["summary.csv", "msd.csv", "drr.csv"] {
        let (pt, st) = (
            std::fs::read_to_string(p.join(file)).unwrap(),
            std::fs::read_to_string(s.join(file)).unwrap(),
        );
        for (pl, sl) in pt.lines().zip(st.lines()) {
            let strip =
                |l: &str| -> Vec<String> { l.split(',').map(String::from).collect::<Vec<_>>() };
            let (pc, sc) = (strip(pl), strip(sl));
            assert!(pc.len() > sc.len(), "{file}: no columns added");
            let header = strip(st.lines().next().unwrap());
            for (j, h) in header.iter().enumerate() {
                if h != "wall_s" {
                    assert_eq!(pc[j], sc[j], "{file}, column {h}");
                }
            }
        }
    }
    // The added columns are the swimmer-unit values times a V = 16 µm²/s, a² = 1 µm² and
    // a/V = 1/16 s.
    let sum = |dir: &Path, c: &str| num(&dir.join("summary.csv"), c);
    assert_eq!(sum(p, "d_um2_s"), sum(s, "d") * 16.0);
    assert_eq!(sum(p, "d_um2_s_stderr"), sum(s, "d_stderr") * 16.0);
    assert_eq!(sum(p, "d_bulk_um2_s"), sum(s, "d_bulk") * 16.0);
    assert_eq!(sum(p, "fit_t_max_s"), 10.0);
    assert_eq!(sum(p, "a_um"), 1.0);
    assert_eq!(sum(p, "v_um_s"), 16.0);
    let drr = |dir: &Path, c: &str| num(&dir.join("drr.csv"), c);
    assert_eq!(drr(p, "d_um2_s"), drr(s, "d") * 16.0);
}

#[test]
fn inexact_conversions_agree_to_rounding() {
    // a = 0.75 µm: the density 2e9/ml is 2e-3 µm⁻³ × 0.421875 a³ = 8.4375e-4 a⁻³, a product
    // rounded once; the fast estimator's D must agree with the swimmer scene to 1e-12.
    let run = |flags: &[&str]| -> (f64, f64) {
        let mut args = vec![
            "drr",
            "--samples",
            "16384",
            "--csv",
            "--quiet",
            "--beta",
            "1",
        ];
        args.extend_from_slice(flags);
        let st = stir(&args);
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("drr.csv");
        std::fs::write(&f, &st.stdout).unwrap();
        let um = cell(&f, "d");
        let phys = if std::fs::read_to_string(&f).unwrap().contains("d_um2_s") {
            num(&f, "d_um2_s")
        } else {
            f64::NAN
        };
        (um.parse().unwrap(), phys)
    };
    let (d_p, d_um) = run(&[
        "--radius",
        "0.75um",
        "--speed",
        "22um/s",
        "--lambda",
        "15um",
        "--density",
        "2e9/ml",
    ]);
    let (d_s, _) = run(&["--lambda", "20", "--density", "8.4375e-4"]);
    assert!((d_p - d_s).abs() <= 1e-12 * d_s.abs(), "{d_p} vs {d_s}");
    let want = d_s * 0.75 * 22.0;
    assert!((d_um - want).abs() <= 1e-12 * want, "{d_um} vs {want}");
}

#[test]
fn presets_fill_every_key_and_explicit_keys_override_them() {
    // 1e7/ml: dilute for every preset (Φ = 0.005 for the largest, C. reinhardtii).
    let base = "version = 1\nname = \"p\"\n[suspension]\ndensity = \"1e7 /ml\"\n";
    for p in presets::PRESETS {
        let s = scene::parse_str(
            &format!("{base}[swimmer]\npreset = \"{}\"\n", p.name),
            "preset",
        )
        .unwrap_or_else(|e| panic!("{}: {e}", p.name));
        let u = s.units.expect("a preset has units");
        assert_eq!(
            u.radius_um,
            parse_as(p.radius, Kind::Length).unwrap(),
            "{}",
            p.name
        );
        assert_eq!(u.speed_um_s, parse_as(p.speed, Kind::Speed).unwrap());
        assert_eq!((s.swimmer.radius, s.swimmer.speed), (1.0, 1.0));
        assert_eq!(s.swimmer.beta, p.beta);
        let lambda = parse_as(p.run_length, Kind::Length).unwrap() / u.radius_um;
        assert_eq!(s.run_law.mean(), lambda, "{}", p.name);
        assert!(matches!(s.run_law, RunLaw::Exponential(_)));
        // n = 1e7/ml in swimmer units: 1e-5 µm⁻³ × a³.
        let n = 1e-5 * u.radius_um.powi(3);
        assert!((s.suspension.density - n).abs() <= 1e-15 * n);
    }
    let e = scene::parse_str(
        &format!(
            "{base}[swimmer]\npreset = \"e_coli\"\nbeta = 0.5\nspeed = \"30 um/s\"\n\
             run = {{ law = \"fixed\", length = \"40 um\" }}\n"
        ),
        "override",
    )
    .unwrap();
    assert_eq!(e.swimmer.beta, 0.5);
    assert_eq!(e.units.unwrap().speed_um_s, 30.0);
    assert_eq!(e.run_law, RunLaw::Fixed(40.0));
    // The tumble law was not overridden: the preset's 68°.
    assert!(matches!(e.tumble, TumbleLaw::FixedAngle(t) if (t.to_degrees() - 68.0).abs() < 1e-12));
}

#[test]
fn cli_presets_match_the_scene_presets() {
    // `stir drr --preset e_coli` is the scene preset: same D as the flags written out.
    let d = |args: &[&str]| {
        let mut a = vec!["drr", "--samples", "16384", "--csv", "--quiet"];
        a.extend_from_slice(args);
        let st = stir(&a);
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
        let text = String::from_utf8(st.stdout).unwrap();
        text.lines()
            .nth(1)
            .unwrap()
            .split(',')
            .nth(8)
            .unwrap()
            .to_string()
    };
    let preset = d(&["--preset", "e_coli", "--density", "1e9/ml"]);
    let flags = d(&[
        "--radius",
        "1um",
        "--speed",
        "22um/s",
        "--beta",
        "1.44",
        "--run-law",
        "exponential",
        "--lambda",
        "18.92um",
        "--tumble",
        "angle:68",
        "--density",
        "1e9/ml",
    ]);
    assert_eq!(preset, flags);
}

#[test]
fn unit_errors_on_the_command_line_name_the_flag() {
    for (args, fragment) in [
        (
            vec!["drr", "--radius", "3s", "--speed", "20um/s"],
            "command line: --radius = \"3s\": \"s\" is a time, and this key takes a length",
        ),
        (
            vec!["drr", "--box", "100um", "--bc", "periodic"],
            "command line: --box = \"100um\": a value with a physical unit needs",
        ),
        (
            vec!["drr", "--preset", "e_coli", "--density", "1e9/s"],
            "command line: --density = \"1e9/s\": \"/s\" is not a number density",
        ),
        (
            vec!["drr", "--preset", "volvox"],
            "command line: --preset = \"volvox\": unknown preset",
        ),
        (
            vec!["pdf", "--preset", "e_coli", "--t", "1um"],
            "command line: --t = \"1um\": \"um\" is a length, and this key takes a time",
        ),
    ] {
        let st = stir(&args);
        let err = String::from_utf8_lossy(&st.stderr);
        assert_eq!(st.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(fragment), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}
