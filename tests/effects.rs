//! The engine as a loop of effects and observers: thermal noise on its own clock, MSD split
//! into effects and their cross terms, and per-realization sums that serialize and merge
//! exactly across realization ranges.

use stir::engine::{run_msd, run_realizations, MsdResult, RealizationSums, RunRange};
use stir::scene::{self, Scene};
use stir::study::paired_difference;

fn scene_text(times: &str, thermal: &str, far: bool) -> String {
    format!(
        "version = 1\nname = \"effects\"\n[swimmer]\nbeta = 2.0\nrun = {{ law = \"fixed\", length = 10.0 }}\n\
         [domain]\nbc = \"periodic\"\nbox = 40.0\n[suspension]\nswimmers = 80\n[tracers]\ncount = 32\n\
         [effects]\n{}{thermal}\n[measure.msd]\nduration = 200.0\nrealizations = 24\ntimes = {times}\nfit = [100.0, 200.0]\n",
        if far { "far_field = { exclusion = 1.0 }\n" } else { "" }
    )
}

fn load(text: &str) -> Scene {
    scene::parse_str(text, "test").unwrap()
}

fn d_and_se(r: &MsdResult) -> (f64, f64) {
    let f = r.fit.unwrap();
    (f.d, f.d_stderr.unwrap())
}

/// Two output grids, same seed: the swimmers, the far field and the thermal steps are the same
/// (the thermal clock does not see the output grid), so the counts of events and of thermal
/// steps agree exactly, the MSD at the common last time (a step of the clock) is the same
/// number, and D agrees within its errors.
#[test]
fn thermal_noise_does_not_depend_on_the_output_grid() {
    let thermal = "thermal = { diffusivity = 0.02, step = 2.0 }";
    let a = load(&scene_text("{ log = [0.5, 200.0, 30] }", thermal, true));
    let b = load(&scene_text(
        "[0.0, 37.5, 100.0, 133.3, 150.0, 175.0, 200.0]",
        thermal,
        true,
    ));
    let (ra, rb) = (
        run_msd(&a, 3, 0, true).unwrap(),
        run_msd(&b, 3, 0, true).unwrap(),
    );
    for c in ["events", "thermal_increments"] {
        assert_eq!(ra.counters.get(c), rb.counters.get(c), "{c}");
    }
    assert!(ra.counters.get("thermal_increments") > 0);
    assert_eq!(
        ra.points.last().unwrap().msd,
        rb.points.last().unwrap().msd,
        "MSD at t = 200"
    );
    // The two D come from the same trajectories: their difference is judged by its own
    // (paired, jackknife) error, which keeps the correlation.
    let diff = paired_difference(&ra, &rb).expect("same realizations");
    let ((da, sa), (db, _)) = (d_and_se(&ra), d_and_se(&rb));
    assert!(
        diff.value.abs() < 4.0 * diff.stderr,
        "D {da} vs {db}: difference {} ± {}",
        diff.value,
        diff.stderr
    );
    assert!(
        diff.stderr < sa,
        "the paired error {} is not below σ_D = {sa}",
        diff.stderr
    );
    // Thermal alone (no swimmers): both grids give D_T within errors.
    let d_t = 0.02;
    for times in ["{ log = [0.5, 200.0, 30] }", "[50.0, 100.0, 150.0, 200.0]"] {
        let r = run_msd(&load(&scene_text(times, thermal, false)), 9, 0, true).unwrap();
        let (d, se) = d_and_se(&r);
        assert!((d - d_t).abs() < 4.0 * se, "{times}: D = {d} ± {se}");
        assert_eq!(r.counters.get("events"), 0);
        assert_eq!(r.counters.get("pair_evaluations"), 0);
    }
}

/// With two effects the MSD splits as `MSD = MSD_far + MSD_thermal + 2 C`, at every output
/// time, and the thermal channel alone diffuses with `D_T`.
#[test]
fn msd_splits_into_effects_and_cross_terms() {
    let d_t = 0.05;
    let s = load(&scene_text(
        "{ log = [1.0, 200.0, 20] }",
        &format!("thermal = {{ diffusivity = {d_t} }}"),
        true,
    ));
    let r = run_msd(&s, 5, 0, true).unwrap();
    let pairs = r.channel_pairs();
    assert_eq!(
        pairs,
        vec![
            ("far_field".into(), "far_field".into()),
            ("far_field".into(), "thermal".into()),
            ("thermal".into(), "thermal".into())
        ]
    );
    for p in &r.points {
        let sum = p.cross[0].0 + p.cross[2].0 + 2.0 * p.cross[1].0;
        assert!(
            (p.msd - sum).abs() <= 1e-12 * p.msd.max(1e-300),
            "t = {}: {} vs {sum}",
            p.t,
            p.msd
        );
    }
    let th = r.effect_fits.iter().find(|(n, _)| n == "thermal").unwrap();
    let f = th.1.unwrap();
    assert!(
        (f.d - d_t).abs() < 4.0 * f.d_stderr.unwrap(),
        "D_thermal {} ± {:?}",
        f.d,
        f.d_stderr
    );
    let csv = String::from_utf8(r.msd_csv().unwrap()).unwrap();
    assert!(csv.lines().next().unwrap().ends_with(
        "msd_far_field,msd_far_field_stderr,cross_far_field_thermal,\
         cross_far_field_thermal_stderr,msd_thermal,msd_thermal_stderr"
    ));
    let sum = String::from_utf8(r.summary_csv().unwrap()).unwrap();
    assert!(sum.contains("d_far_field,d_far_field_stderr,d_thermal,d_thermal_stderr"));
}

/// Realizations run as two ranges, their sums written as JSON and read back, give exactly the
/// result of one run: the sums of every observer serialize and merge exactly.
#[test]
fn realization_ranges_serialize_and_merge_exactly() {
    let s = load(&scene_text(
        "{ log = [1.0, 200.0, 12] }",
        "thermal = { diffusivity = 0.01 }",
        true,
    ));
    let whole = run_msd(&s, 8, 2, true).unwrap();
    let mut parts: Vec<RealizationSums> = Vec::new();
    let mut meta = None;
    for range in [16..24, 0..16] {
        let spec = RunRange {
            seed: 8,
            threads: 1,
            quiet: true,
            range,
        };
        let (m, per) = run_realizations(&s, &spec).unwrap();
        let text = serde_json::to_string(&per).unwrap();
        parts.extend(serde_json::from_str::<Vec<RealizationSums>>(&text).unwrap());
        meta = Some(m);
    }
    let mut meta = meta.unwrap();
    meta.wall_s = whole.meta.wall_s;
    meta.threads = whole.meta.threads;
    meta.planned = whole.meta.planned;
    let merged = MsdResult::assemble(meta, parts);
    assert_eq!(merged.per_realization, whole.per_realization);
    assert_eq!(merged.msd_csv().unwrap(), whole.msd_csv().unwrap());
    assert_eq!(merged.summary_csv().unwrap(), whole.summary_csv().unwrap());
    let bad = RunRange {
        seed: 8,
        threads: 1,
        quiet: true,
        range: 20..30,
    };
    assert!(run_realizations(&s, &bad).is_err());
}
