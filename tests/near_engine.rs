//! The near-field effect in the event engine: against the entrainment integral of straight
//! passes, combined with the far field, and on the hard cases.

use stir::engine::{run_msd, MsdResult};
use stir::kernel::near_field::drift_integrals;
use stir::kernel::squirmer::Squirmer;
use stir::scene::{self, Scene};
use stir::swimmer::SwimmerParams;

fn load(text: &str) -> Scene {
    scene::parse_str(text, "test").unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn assert_finite(r: &MsdResult, label: &str) {
    for p in &r.points {
        assert!(p.msd.is_finite() && p.msd >= 0.0, "{label}: {p:?}");
    }
    if let Some(f) = r.fit {
        assert!(f.d.is_finite(), "{label}: {f:?}");
    }
    for bytes in [r.msd_csv().unwrap(), r.summary_csv().unwrap()] {
        let t = String::from_utf8(bytes).unwrap();
        assert!(!t.contains("NaN") && !t.contains("inf"), "{label}: {t}");
    }
}

/// β = 0 (no stresslet), straight swimmers, near field only: every displacement comes from
/// close passes, so `D = nV · (1/6) ∫₀^R |Δ_pass(ρ)|² 2πρ dρ`, the entrainment integral of
/// `stir pass --drift` over the same `ρ ≤ R_near`, with the pass length of a box crossing.
///
/// Why this box: `L = 40 a` is ten near radii, so a pass is a straight path of length `≈ L ≫ ρ`
/// (the finite-path correction to `Δ` is of order `a³/L² ≈ 6e-4 a`, far below the `Δ ≈ 0.01–0.6 a`
/// that carry the integral at `ρ ≤ 2 a`), and one swimmer's successive passes by one tracer, a
/// box crossing apart, come at unrelated impact parameters for a generic direction.
#[test]
fn straight_passes_give_the_entrainment_integral() {
    let text = "version = 1\nname = \"entrainment\"\n[swimmer]\nbeta = 0.0\nrun = { law = \"infinite\" }\n\
        [domain]\nbc = \"periodic\"\nbox = 40.0\n[suspension]\nswimmers = 50\n[tracers]\ncount = 32\n\
        [effects]\nnear_field = { radius = 4.0 }\n\
        [measure.msd]\nduration = 4000.0\nrealizations = 16\ntimes = [500.0, 1000.0, 2000.0, 3000.0, 4000.0]\n\
        fit = [1000.0, 4000.0]\n[run]\nseed = 3\n";
    let s = load(text);
    let r = run_msd(&s, 3, 0, true).unwrap();
    let f = r.fit.unwrap();
    let nv = s.suspension.density * s.swimmer.speed;
    let sq = Squirmer::new(&SwimmerParams {
        radius: 1.0,
        speed: 1.0,
        beta: 0.0,
    });
    let ent = drift_integrals(&sq, 40.0, 4.0, 1e-10);
    assert!(ent.converged);
    let (d, se) = (f.d / nv, f.d_stderr.unwrap() / nv);
    assert!(
        (d - ent.entrainment).abs() < 4.0 * se,
        "engine D/(nV) = {d} ± {se}, entrainment integral {} ± {}",
        ent.entrainment,
        ent.entrainment_error
    );
    assert_eq!(
        r.counters.get("pair_evaluations"),
        0,
        "the far field is off"
    );
    assert!(r.counters.get("integrator_steps") > 0);
}

/// Both effects: the far field hands the near field its pairs within `R_near` (its exclusion is
/// `R_near`): the near pairs are at most the far-only run's exclusions at that radius (the near
/// field's moves change later pairs), the events are the same, and the near channel is
/// reported.
#[test]
fn the_far_field_hands_its_near_pairs_over() {
    let base = "version = 1\nname = \"both\"\n[swimmer]\nbeta = 0.5\nrun = { law = \"fixed\", length = 20.0 }\n\
        [domain]\nbc = \"periodic\"\nbox = 30.0\n[suspension]\nswimmers = 40\n[tracers]\ncount = 16\n\
        [measure.msd]\nduration = 200.0\nrealizations = 2\ntimes = { log = [1.0, 200.0, 6] }\n[run]\nseed = 2\n";
    let both = load(&format!(
        "{base}[effects]\nfar_field = {{}}\nnear_field = {{ radius = 3.0 }}\n"
    ));
    let far = load(&format!(
        "{base}[effects]\nfar_field = {{ exclusion = 3.0 }}\n"
    ));
    let (rb, rf) = (
        run_msd(&both, 2, 1, true).unwrap(),
        run_msd(&far, 2, 1, true).unwrap(),
    );
    // Without the near field's moves the far field's pairs are the same, so the far-only run's
    // excluded passes are the near pairs at run ends and at the last output time.
    assert!(rb.counters.get("near_pairs") > 0);
    assert_eq!(rb.counters.get("events"), rf.counters.get("events"));
    assert!(rb.counters.get("near_pairs") <= rf.counters.get("excluded_passes"));
    assert_finite(&rb, "both");
    let csv = String::from_utf8(rb.msd_csv().unwrap()).unwrap();
    assert!(csv.lines().next().unwrap().contains("msd_near_field"));
    // An explicit exclusion beside the near field is an error.
    let bad = format!("{base}[effects]\nfar_field = {{ exclusion = 1.0 }}\nnear_field = {{}}\n");
    let e = scene::parse_str(&bad, "bad.toml").unwrap_err().to_string();
    assert!(
        e.contains("effects.far_field.exclusion") && e.contains("near_field"),
        "{e}"
    );
}

/// The hard cases: finite output, no panic, for stagnation points and trapping (|β| = 10,
/// ±3/4 exactly), β = 0, run lengths from 0.01 a to 10⁶ a, `R_near` below the radius, a box
/// barely larger than `2 R_near`, and tracers that start inside bodies.
#[test]
fn near_field_hard_cases_give_finite_output() {
    let cases = [
        ("beta 10", 10.0, "fixed", "length = 20.0,", 30.0, 3.0, 20),
        ("beta -10", -10.0, "fixed", "length = 20.0,", 30.0, 3.0, 20),
        (
            "beta 3/4",
            0.75,
            "exponential",
            "length = 10.0,",
            30.0,
            3.0,
            20,
        ),
        ("beta -3/4", -0.75, "fixed", "length = 10.0,", 30.0, 3.0, 20),
        ("beta 0", 0.0, "fixed", "length = 10.0,", 30.0, 3.0, 20),
        ("lambda 0.01", 2.0, "fixed", "length = 0.01,", 30.0, 3.0, 20),
        ("lambda 1e6", 2.0, "fixed", "length = 1e6,", 30.0, 3.0, 20),
        ("straight", 2.0, "infinite", "", 30.0, 3.0, 20),
        (
            "R just above a",
            2.0,
            "fixed",
            "length = 10.0,",
            30.0,
            1.01,
            20,
        ),
        ("box 2R + 0.1", 2.0, "fixed", "length = 10.0,", 6.1, 3.0, 20),
        (
            "dense: tracers in bodies",
            2.0,
            "fixed",
            "length = 5.0,",
            8.0,
            3.0,
            60,
        ),
    ];
    for (label, beta, law, len, side, r_near, n) in cases {
        for bc in ["periodic", "antipodal"] {
            for far in ["far_field = {}\n", ""] {
                let text = format!(
                    "version = 1\nname = \"hard\"\n[swimmer]\nbeta = {beta:?}\nrun = {{ law = \"{law}\", {len} }}\n\
                     [domain]\nbc = \"{bc}\"\nbox = {side:?}\n[suspension]\nswimmers = {n}\n[tracers]\ncount = 12\n\
                     [effects]\n{far}near_field = {{ radius = {r_near:?} }}\n\
                     [measure.msd]\nduration = 40.0\nrealizations = 2\ntimes = [0.0, 1.0, 10.0, 40.0]\n[run]\nseed = 5\n"
                )
                .replace("{ law = \"infinite\",  }", "{ law = \"infinite\" }");
                let s = load(&text);
                let r = run_msd(&s, 5, 1, true).unwrap_or_else(|e| panic!("{label} {bc}: {e}"));
                assert_finite(&r, &format!("{label} {bc} {far}"));
            }
        }
    }
}

/// The near field's two searches (the k-d tree over the tracers and the pass over every pair)
/// find the same pairs, so they give the same bits.
#[test]
fn tree_and_pass_searches_give_the_same_output() {
    let scene = "version = 1\nname = \"search\"\n[swimmer]\nbeta = 2.0\nrun = { law = \"fixed\", length = 40.0 }\n\
        [domain]\nbc = \"periodic\"\nbox = 40.0\n[suspension]\nswimmers = 50\n[tracers]\ncount = 64\n\
        [effects]\nnear_field = { radius = 4.0 }\n\
        [measure.msd]\nduration = 1000.0\nrealizations = 2\ntimes = [250.0, 500.0, 1000.0]\n";
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("search.toml");
    std::fs::write(&file, scene).unwrap();
    let mut outs = Vec::new();
    for search in ["tree", "pass"] {
        let out = dir.path().join(search);
        let st = std::process::Command::new(env!("CARGO_BIN_EXE_stir"))
            .args(["run", file.to_str().unwrap(), "--quiet", "--out"])
            .arg(&out)
            .env("STIR_NEAR_SEARCH", search)
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
        outs.push(std::fs::read(out.join("msd.csv")).unwrap());
    }
    assert_eq!(outs[0], outs[1]);
    let summary = String::from_utf8(outs[0].clone()).unwrap();
    assert!(summary.lines().count() == 4);
}
