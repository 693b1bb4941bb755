//! Good scenes: parsing to the expected `Scene` (defaults, suspension resolution, swimmer
//! count rounding, MSD time grids) and the `to_toml` round trip. Bad scenes are in
//! `tests/bad_input.rs`.

use proptest::prelude::*;
use stir::domain::{Boundary, Domain};
use stir::scene::raw::{RawRunLaw, RawScene, RawSuspension, RunLawName};
use stir::scene::*;
use stir::swimmer::{RunLaw, SwimmerParams, TumbleLaw};

fn parse(text: &str) -> Scene {
    parse_str(text, "test.toml").unwrap_or_else(|e| panic!("should parse: {e}\n{text}"))
}

/// A scene header plus the given tables.
fn with(body: &str) -> String {
    format!("version = 1\nname = \"t\"\n{body}")
}

const RUN: &str = "[swimmer]\nrun = { law = \"fixed\", length = 100.0 }\n";

#[test]
fn minimal_scene_fills_every_default() {
    let s = parse(&with(&format!("{RUN}[suspension]\ndensity = 0.001\n")));
    let expected = Scene {
        name: "t".into(),
        swimmer: SwimmerParams {
            radius: 1.0,
            speed: 1.0,
            beta: 2.0,
        },
        run_law: RunLaw::Fixed(100.0),
        tumble: TumbleLaw::Uniform,
        domain: Domain::unbounded(),
        suspension: Suspension {
            density: 0.001,
            swimmers: None,
            given: SuspensionKey::Density,
        },
        tracers: 1,
        motion: TracerMotion::Advected,
        effects: Effects::default(),
        measures: Measures::default(),
        settings: RunSettings {
            seed: 1,
            threads: 0,
        },
        units: None,
    };
    assert_eq!(s, expected);
}

#[test]
fn full_scene_parses_every_key() {
    let s = parse(&with(
        r#"
[swimmer]
radius = 0.5
speed = 20
beta = -1.5
run = { law = "exponential", length = 30 }
tumble = { law = "mean_cosine", mean_cosine = 0.33 }
[domain]
bc = "antipodal"
box = 40
[suspension]
swimmers = 64
[tracers]
count = 7
[effects]
far_field = {}
thermal = { diffusivity = 0.25 }
[measure.drr]
rel_error = 0.01
max_samples = 5000
chain = 3
[measure.msd]
duration = 50
realizations = 4
times = [50, 10, 0, 10]
fit = [10, 50]
[run]
seed = 99
threads = 2
"#,
    ));
    assert_eq!(
        s.swimmer,
        SwimmerParams {
            radius: 0.5,
            speed: 20.0,
            beta: -1.5
        }
    );
    assert_eq!(s.run_law, RunLaw::Exponential(30.0));
    assert_eq!(s.tumble, TumbleLaw::MeanCosine(0.33));
    assert_eq!(s.domain, Domain::new(Boundary::Antipodal, 40.0));
    assert_eq!(s.suspension.swimmers, Some(64));
    assert_eq!(s.suspension.density, 64.0 / 64000.0);
    assert_eq!(s.tracers, 7);
    // Exclusion defaults to the swimmer radius.
    assert_eq!(s.effects.far_field, Some(FarField { exclusion: 0.5 }));
    assert_eq!(
        s.effects.thermal,
        Some(Thermal {
            diffusivity: 0.25,
            step: None
        })
    );
    assert_eq!(
        s.measures.drr,
        Some(DrrMeasure {
            stop: DrrStop::RelError {
                target: 0.01,
                max_samples: 5000
            },
            chain: ChainLength::Lags(3),
        })
    );
    assert_eq!(
        s.measures.msd,
        Some(MsdMeasure {
            duration: 50.0,
            realizations: 4,
            times: vec![0.0, 10.0, 50.0],
            fit: Some((10.0, 50.0)),
            method: MsdMethod::Events,
        })
    );
    assert_eq!(
        s.settings,
        RunSettings {
            seed: 99,
            threads: 2
        }
    );
}

#[test]
fn drr_defaults_and_angles() {
    let s = parse(&with(
        "[swimmer]\nrun = { law = \"infinite\" }\ntumble = { law = \"fixed_angle\", angle_deg = 90 }\n\
         [suspension]\nvolume_fraction = 0\n[effects]\nfar_field = { exclusion = 0 }\n[measure.drr]\n",
    ));
    assert_eq!(s.run_law, RunLaw::Infinite);
    assert_eq!(s.tumble, TumbleLaw::FixedAngle(std::f64::consts::FRAC_PI_2));
    assert_eq!(s.effects.far_field, Some(FarField { exclusion: 0.0 }));
    assert_eq!(
        s.measures.drr,
        Some(DrrMeasure {
            stop: DrrStop::Samples(1_000_000),
            chain: ChainLength::Auto
        })
    );
    assert_eq!(s.suspension.density, 0.0);
}

#[test]
fn suspension_resolves_from_each_key() {
    let boxed = |susp: &str, radius: f64| {
        parse(&with(&format!(
            "[swimmer]\nradius = {radius}\nrun = {{ law = \"fixed\", length = 1.0 }}\n\
             [domain]\nbc = \"periodic\"\nbox = 10.0\n[suspension]\n{susp}\n"
        )))
        .suspension
    };
    // swimmers = N → n = N / L³.
    let s = boxed("swimmers = 400", 1.0);
    assert_eq!(s.swimmers, Some(400));
    assert_eq!(s.density, 0.4);
    assert_eq!(s.given, SuspensionKey::Swimmers);
    // density = n → N = round(n L³).
    let s = boxed("density = 0.0123", 1.0);
    assert_eq!(s.density, 0.0123);
    assert_eq!(s.swimmers, Some(12));
    assert_eq!(s.given, SuspensionKey::Density);
    // volume_fraction = Φ → n = Φ / ((4π/3) a³); with a = 2, (4π/3) a³ = 32π/3.
    let s = boxed("volume_fraction = 0.05", 2.0);
    let n = 0.05 / (32.0 * std::f64::consts::PI / 3.0);
    assert!((s.density - n).abs() <= 1e-15 * n, "{} vs {n}", s.density);
    assert_eq!(s.swimmers, Some((n * 1000.0).round() as u64)); // 1.49 → 1
    assert_eq!(s.swimmers, Some(1));
    assert_eq!(s.given, SuspensionKey::VolumeFraction);
    // Unbounded space: no count.
    let s = parse(&with(&format!(
        "{RUN}[suspension]\nvolume_fraction = 0.01\n"
    )))
    .suspension;
    assert_eq!(s.swimmers, None);
    assert!((s.density - 0.01 / (4.0 * std::f64::consts::PI / 3.0)).abs() < 1e-17);
}

#[test]
fn swimmer_count_rounds_to_nearest() {
    for (n, count) in [(2.4e-3, 2), (2.5e-3, 3), (2.6e-3, 3), (0.4e-3, 0), (0.0, 0)] {
        let s = parse(&with(&format!(
            "{RUN}[domain]\nbc = \"periodic\"\nbox = 10\n[suspension]\ndensity = {n:e}\n"
        )));
        assert_eq!(s.suspension.swimmers, Some(count), "n = {n}");
        assert_eq!(s.suspension.density, n);
    }
}

fn msd(body: &str) -> MsdMeasure {
    parse(&with(&format!(
        "{RUN}[domain]\nbc = \"periodic\"\nbox = 10\n[suspension]\nswimmers = 1\n[measure.msd]\n{body}\n"
    )))
    .measures
    .msd
    .expect("msd measure")
}

#[test]
fn default_time_grid_is_log_spaced_to_duration() {
    let t = msd("duration = 1000").times;
    assert_eq!(t.len(), 30);
    assert_eq!(t[0], 1.0);
    assert_eq!(*t.last().unwrap(), 1000.0);
    // Constant ratio 1000^(1/29) between neighbours.
    let r = 1000f64.powf(1.0 / 29.0);
    for w in t.windows(2) {
        assert!((w[1] / w[0] - r).abs() < 1e-12, "{w:?}");
    }
    // Shorter than 1: the grid starts and ends at the duration.
    assert_eq!(msd("duration = 0.5").times, vec![0.5]);
    assert_eq!(msd("duration = 0").times, vec![0.0]);
    assert_eq!(msd("duration = 0").realizations, 1);
}

#[test]
fn explicit_time_grids() {
    let t = msd("duration = 100\ntimes = { log = [1, 100, 3] }").times;
    assert_eq!(t.len(), 3);
    assert_eq!(t[0], 1.0);
    assert!((t[1] - 10.0).abs() < 1e-12);
    assert_eq!(t[2], 100.0);
    assert_eq!(
        msd("duration = 5\ntimes = { log = [5, 5, 1] }").times,
        vec![5.0]
    );
    assert_eq!(
        msd("duration = 100\ntimes = [100, 3, 0, 3.0, 50]").times,
        vec![0.0, 3.0, 50.0, 100.0]
    );
}

/// The CLI path: a `RawScene` built in code validates with the same rules, and errors can be
/// renamed to flag names.
#[test]
fn raw_scene_from_code_and_key_renaming() {
    let mut raw = RawScene {
        version: Some(1),
        name: Some("cli".into()),
        suspension: RawSuspension {
            density: Some(1e-3.into()),
            ..Default::default()
        },
        ..Default::default()
    };
    raw.swimmer.run = Some(RawRunLaw {
        law: RunLawName::Fixed,
        length: Some((-2.0).into()),
    });
    let err = validate(raw.clone(), "command line").unwrap_err();
    assert_eq!(err.key(), Some("swimmer.run.length"));
    assert_eq!(
        err.to_string(),
        "command line: swimmer.run.length = -2: must be a finite number > 0"
    );
    let err = err.rename_key(|k| (k == "swimmer.run.length").then(|| "--lambda".to_string()));
    assert_eq!(
        err.to_string(),
        "command line: --lambda = -2: must be a finite number > 0"
    );
    raw.swimmer.run.as_mut().unwrap().length = Some(2.0.into());
    assert_eq!(
        validate(raw, "command line").unwrap().run_law,
        RunLaw::Fixed(2.0)
    );
}

#[test]
fn load_reads_a_file_and_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.toml");
    std::fs::write(&path, with(&format!("{RUN}[suspension]\ndensity = 0.01\n"))).unwrap();
    assert_eq!(load(&path).unwrap().suspension.density, 0.01);
    let missing = dir.path().join("nope.toml");
    let e = load(&missing).unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with(&missing.display().to_string()), "{msg}");
    // The operating system's words are the cause, said once (the CLI prints the chain).
    let cause = std::error::Error::source(&e)
        .expect("the os error")
        .to_string();
    assert!(
        cause.contains("os error") && !msg.contains("os error"),
        "{msg}: {cause}"
    );
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_stir"))
        .arg("run")
        .arg(&missing)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.matches("os error").count(), 1, "{err}");
}

fn assert_round_trip(s: &Scene) {
    let text = to_toml(s, "9.9.9");
    assert!(text.starts_with("# "), "comment header:\n{text}");
    assert!(text.contains("9.9.9"));
    let back = parse_str(&text, "written.toml").unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(&back, s, "\n{text}");
    // Written again, the text is identical.
    assert_eq!(to_toml(&back, "9.9.9"), text);
}

#[test]
fn to_toml_round_trips_hand_written_scenes() {
    let scenes = [
        with(&format!("{RUN}[suspension]\ndensity = 3.2e-6\n")),
        with(
            "[swimmer]\nradius = 0.7\nrun = { law = \"exponential\", length = 12.5 }\n\
             tumble = { law = \"fixed_angle\", angle_deg = 68 }\n\
             [domain]\nbc = \"periodic\"\nbox = 500\n[suspension]\nvolume_fraction = 1e-5\n\
             [effects]\nfar_field = { exclusion = 2 }\nthermal = { diffusivity = 0.01 }\n\
             [measure.drr]\nsamples = 1000\nchain = 0\n\
             [measure.msd]\nduration = 1000\nrealizations = 8\nfit = [200, 1000]\n\
             [run]\nseed = 12345678901234\nthreads = 3\n",
        ),
        with(
            "[swimmer]\nrun = { law = \"infinite\" }\ntumble = { law = \"mean_cosine\", mean_cosine = -0.4 }\n\
             [domain]\nbc = \"antipodal\"\nbox = 3\n[suspension]\nswimmers = 0\n\
             [effects]\nfar_field = {}\n[measure.drr]\nrel_error = 0.5\n[tracers]\ncount = 0\n",
        ),
        // Time stepping: the method and its step are written back.
        with(
            "[swimmer]\nrun = { law = \"fixed\", length = 10.0 }\n\
             [domain]\nbc = \"periodic\"\nbox = 50\n[suspension]\nswimmers = 10\n\
             [effects]\nfar_field = {}\nthermal = { diffusivity = 0.1 }\n\
             [measure.msd]\nduration = 100\nmethod = \"timestep\"\ntimestep = { dt = 0.037 }\n",
        ),
    ];
    for text in scenes {
        assert_round_trip(&parse(&text));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    /// Random valid scenes, including awkward floats (degrees and volume fractions are stored
    /// converted), survive `to_toml` → `parse_str` exactly.
    #[test]
    fn to_toml_round_trips_random_scenes(
        radius in 1e-3f64..10.0,
        speed in 1e-3f64..1e3,
        beta in -1e3f64..1e3,
        length in 1e-3f64..1e4,
        law in 0u8..3,
        angle in 0f64..=180.0,
        tumble in 0u8..3,
        box_factor in 2.001f64..1e3,
        bc in 0u8..3,
        susp in 0u8..3,
        amount in 0f64..0.1,
        name in "[a-z][a-z0-9 _\"é-]{0,12}",
        seed in 0i64..i64::MAX,
        duration in 0f64..1e4,
        times in proptest::collection::vec(0f64..1.0, 0..5),
    ) {
        let run = match law {
            0 => format!("{{ law = \"fixed\", length = {length:?} }}"),
            1 => format!("{{ law = \"exponential\", length = {length:?} }}"),
            _ => "{ law = \"infinite\" }".to_string(),
        };
        let tumble = match tumble {
            0 => "{ law = \"uniform\" }".to_string(),
            1 => format!("{{ law = \"fixed_angle\", angle_deg = {angle:?} }}"),
            _ => format!("{{ law = \"mean_cosine\", mean_cosine = {:?} }}", angle / 180.1 * 1.9 - 0.95),
        };
        let side = box_factor * 2.0 * radius;
        let domain = match bc {
            0 => String::new(),
            1 => format!("[domain]\nbc = \"periodic\"\nbox = {side:?}\n"),
            _ => format!("[domain]\nbc = \"antipodal\"\nbox = {side:?}\n"),
        };
        let boxed = bc != 0;
        let suspension = match susp {
            0 if boxed => format!("swimmers = {}", (amount * 1e4) as u64),
            // At most 100 swimmers in the box, and dilute (Φ < 0.1, as the validator asks).
            0 | 1 => format!(
                "density = {:?}",
                (amount / side.powi(3) * 1e3)
                    .min(0.09 / (4.0 * std::f64::consts::PI / 3.0 * radius.powi(3)))
            ),
            // In a box, at most 1e6 swimmers: the event engine's pairs with the tracer stay
            // within the validator's limit (1e7).
            _ if boxed => format!(
                "volume_fraction = {:?}",
                amount.min(1e6 * 4.0 * std::f64::consts::PI / 3.0 * (radius / side).powi(3))
            ),
            _ => format!("volume_fraction = {amount:?}"),
        };
        let msd = if boxed {
            // A list ends at the duration (a realization is simulated up to its last time);
            // none gives the default grid.
            let last = (!times.is_empty()).then_some(duration);
            let list: Vec<String> = times.iter().map(|t| t * duration).chain(last).map(|t| format!("{t:?}")).collect();
            let times = if list.is_empty() { String::new() } else { format!("times = [{}]\n", list.join(", ")) };
            format!("[measure.msd]\nduration = {duration:?}\n{times}")
        } else {
            String::new()
        };
        let name = toml::Value::String(name).to_string();
        let text = format!(
            "version = 1\nname = {name}\n[swimmer]\nradius = {radius:?}\nspeed = {speed:?}\nbeta = {beta:?}\n\
             run = {run}\ntumble = {tumble}\n{domain}[suspension]\n{suspension}\n\
             [effects]\nfar_field = {{}}\n[measure.drr]\n{msd}[run]\nseed = {seed}\n"
        );
        let s = parse_str(&text, "gen.toml").map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        let written = to_toml(&s, "prop");
        let back = parse_str(&written, "written.toml").map_err(|e| TestCaseError::fail(format!("{e}\n{written}")))?;
        prop_assert_eq!(back, s, "{}", written);
    }
}

/// A scene with every key present, for the no-panic property below.
const FULL: &str = r#"version = 1
name = "full"
[swimmer]
radius = 1.0
speed = 1.0
beta = 2.0
run = { law = "fixed", length = 100.0 }
tumble = { law = "fixed_angle", angle_deg = 68.0 }
[domain]
bc = "periodic"
box = 500.0
[suspension]
density = 1e-6
[tracers]
count = 10
[effects]
far_field = { exclusion = 1.0 }
thermal = { diffusivity = 0.01 }
[measure.drr]
rel_error = 0.01
max_samples = 1000
chain = "auto"
[measure.msd]
duration = 1000.0
realizations = 2
times = { log = [1.0, 1000.0, 30] }
fit = [200.0, 1000.0]
[run]
seed = 1
threads = 0
"#;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    /// Any value of any key replaced by something odd gives an `Ok` or an `Err` naming the
    /// file, never a panic, and an `Ok` scene holds no NaN.
    #[test]
    fn odd_values_never_panic(
        line in 0usize..30,
        value in prop_oneof![
            Just("nan".to_string()), Just("-inf".to_string()), Just("inf".to_string()),
            Just("0".to_string()), Just("-0.0".to_string()), Just("-1".to_string()),
            Just("1e308".to_string()), Just("5e-324".to_string()),
            Just("9223372036854775807".to_string()), Just("-9223372036854775808".to_string()),
            Just("\"\"".to_string()), Just("\"auto\"".to_string()), Just("[]".to_string()),
            Just("{}".to_string()), Just("[1, 2, 3]".to_string()), Just("{ log = [] }".to_string()),
            Just("true".to_string()), Just("1979-05-27".to_string()), Just("= =".to_string()),
            any::<f64>().prop_map(|x| format!("{x:?}")),
            any::<i64>().prop_map(|x| x.to_string()),
        ],
    ) {
        let mut lines: Vec<String> = FULL.lines().map(String::from).collect();
        prop_assert_eq!(lines.len(), 30);
        if let Some((k, _)) = lines[line].split_once(" = ") {
            lines[line] = format!("{k} = {value}");
        }
        let text = lines.join("\n");
        match parse_str(&text, "odd.toml") {
            Ok(s) => {
                let written = to_toml(&s, "odd");
                prop_assert!(!written.contains("nan") && !written.contains("inf"), "{}", written);
                let back = parse_str(&written, "odd-written.toml");
                prop_assert!(back.is_ok(), "{:?}\n{}", back, written);
            }
            Err(e) => prop_assert!(e.to_string().starts_with("odd.toml"), "{}", e),
        }
    }
}

#[test]
fn full_scene_is_valid_and_round_trips() {
    assert_round_trip(&parse(FULL));
}

#[test]
fn every_shipped_scenario_is_valid_and_round_trips() {
    // The scenario files are part of the interface: each parses, validates and survives
    // `to_toml` (including the `[measure.scan]` sweeps).
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).expect("scenarios/") {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let s = stir::scene::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_round_trip(&s);
        n += 1;
    }
    assert!(n >= 17, "found only {n} scenarios");
}

#[test]
fn scan_tables_are_validated() {
    let base = "version = 1\nname = \"s\"\n[swimmer]\nrun = { law = \"fixed\", length = 10.0 }\n[suspension]\ndensity = 1e-6\n[effects]\nfar_field = {}\n";
    let ok = format!(
        "{base}[measure.drr]\nsamples = 10\n[measure.scan]\nlambda_over_box = {{ log = [0.1, 1.0, 3] }}\nboxes = [100.0]\n"
    );
    let s = parse(&ok);
    match s.measures.scan {
        Some(stir::scene::Sweep::Boxes {
            ref lambda_over_box,
            ref boxes,
            ref bcs,
        }) => {
            assert_eq!(lambda_over_box.len(), 3);
            assert_eq!(boxes, &vec![100.0]);
            assert_eq!(bcs.len(), 2);
        }
        ref other => panic!("{other:?}"),
    }
    assert_round_trip(&s);
    for (body, fragment) in [
        (
            "[measure.scan]\nlambda = [1.0]\n".to_string(),
            "measure.scan: needs [measure.drr]",
        ),
        (
            "[measure.drr]\n[measure.scan]\nlambda = [1.0]\nlambda_over_box = [1.0]\nboxes = [10.0]\n".into(),
            "exactly one of lambda_over_box, lambda",
        ),
        (
            "[measure.drr]\n[measure.scan]\nlambda_over_box = [1.0]\nboxes = [1.5]\n".into(),
            "measure.scan.boxes = 1.5",
        ),
        (
            "[measure.drr]\n[measure.scan]\nlambda = [-1.0]\n".into(),
            "measure.scan.lambda = -1",
        ),
    ] {
        let text = format!("{base}{body}");
        let e = stir::scene::parse_str(&text, "scan.toml").unwrap_err().to_string();
        assert!(e.contains(fragment), "{e}");
    }
}
