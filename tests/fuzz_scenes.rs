//! Fuzz-style property test of scene validation and the cost estimate: thousands of random
//! mutations of the shipped scenarios and the golden scenes (keys dropped or duplicated, values
//! replaced by extremes, wrong types, arrays where tables go). For every mutated text:
//! - validation never panics, and a refusal is one line naming the file;
//! - an accepted scene's cost estimate never panics and is finite; the gate the binary applies
//!   without `--force` (`cost::check`) never accepts work beyond the limits, nor work whose
//!   obvious part (counted here independently of `stir::cost`) is beyond them;
//! - an accepted scene written back (`to_toml`) validates to the same scene.

use proptest::prelude::*;
use stir::cost::{self, MAX_MEMORY_BYTES, MAX_WORK_UNITS};
use stir::estimate::drr::{chain_runs, DrrConfig};
use stir::scene::{parse_str, to_toml, DrrStop, Scene};
use stir::swimmer::RunLaw;
use toml::{Table, Value};

/// The base scenes: every shipped scenario and every golden scene, as TOML tables.
fn bases() -> Vec<(String, Table)> {
    let root = env!("CARGO_MANIFEST_DIR");
    let mut v = Vec::new();
    for dir in ["scenarios", "tests/golden/scenes"] {
        let mut files: Vec<_> = std::fs::read_dir(format!("{root}/{dir}"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            let t: Table = text
                .parse()
                .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            v.push((f.display().to_string(), t));
        }
    }
    assert!(v.len() >= 20, "only {} base scenes", v.len());
    v
}

/// One step into a TOML value.
#[derive(Debug, Clone)]
enum Step {
    Key(String),
    Index(usize),
}

/// Every path to a value in `t` (tables, arrays and leaves).
fn paths(t: &Table) -> Vec<Vec<Step>> {
    fn walk(v: &Value, at: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
        out.push(at.clone());
        match v {
            Value::Table(t) => {
                for (k, x) in t {
                    at.push(Step::Key(k.clone()));
                    walk(x, at, out);
                    at.pop();
                }
            }
            Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    at.push(Step::Index(i));
                    walk(x, at, out);
                    at.pop();
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    for (k, x) in t {
        walk(x, &mut vec![Step::Key(k.clone())], &mut out);
    }
    out
}

/// The value at `path` in `t`, mutably.
fn at<'a>(t: &'a mut Table, path: &[Step]) -> Option<&'a mut Value> {
    let (first, rest) = path.split_first()?;
    let Step::Key(k) = first else { return None };
    let mut v = t.get_mut(k)?;
    for s in rest {
        v = match (s, v) {
            (Step::Key(k), Value::Table(t)) => t.get_mut(k)?,
            (Step::Index(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(v)
}

/// Remove the value at `path`.
fn drop_at(t: &mut Table, path: &[Step]) {
    let Some((last, parent)) = path.split_last() else {
        return;
    };
    match (parent.is_empty(), last) {
        (true, Step::Key(k)) => {
            t.remove(k);
        }
        (false, _) => match (at(t, parent), last) {
            (Some(Value::Table(p)), Step::Key(k)) => {
                p.remove(k);
            }
            (Some(Value::Array(a)), Step::Index(i)) if *i < a.len() => {
                a.remove(*i);
            }
            _ => {}
        },
        _ => {}
    }
}

/// The extreme or ill-typed values a mutation puts in; `old` is the value replaced.
fn replacement(choice: u8, old: &Value, x: f64, n: i64) -> Value {
    let scaled = |f: f64| match old {
        Value::Float(v) => Value::Float(v * f),
        Value::Integer(v) => Value::Integer(v.saturating_mul(f.max(1.0) as i64)),
        other => other.clone(),
    };
    match choice % 30 {
        0 => Value::Float(0.0),
        1 => Value::Integer(0),
        2 => Value::Float(-1.0),
        3 => Value::Integer(-1),
        4 => Value::Float(1e308),
        5 => Value::Float(-1e308),
        6 => Value::Float(1e-308),
        7 => Value::Float(f64::NAN),
        8 => Value::Float(f64::INFINITY),
        9 => Value::Float(f64::NEG_INFINITY),
        10 => Value::Integer(i64::MAX),
        11 => Value::Integer(i64::MIN),
        12 => Value::String(String::new()),
        13 => Value::String("abc".into()),
        14 => Value::Array(Vec::new()),
        15 => Value::Array(vec![Value::Float(1.0), Value::Float(2.0)]),
        16 => Value::Table(Table::new()),
        17 => Value::Boolean(true),
        18 => scaled(1e6),
        19 => scaled(1e-6),
        20 => Value::Float(x),
        21 => Value::Integer(n),
        22 => Value::Integer(1_000_000_000),
        23 => Value::Float(1e13),
        // Values that often stay valid, so that the gate sees many accepted scenes, some of
        // them large.
        24 => scaled(2.0),
        25 => scaled(0.5),
        26 => scaled(10.0),
        27 => scaled(1e3),
        28 => scaled(0.1),
        _ => scaled(100.0),
    }
}

/// A mutation: what to do, where (an index into the scene's paths, taken modulo their
/// number) and with what.
#[derive(Debug, Clone)]
struct Mutation {
    op: u8,
    target: usize,
    choice: u8,
    x: f64,
    n: i64,
}

fn mutation() -> impl Strategy<Value = Mutation> {
    (
        0u8..8,
        any::<usize>(),
        any::<u8>(),
        any::<f64>(),
        any::<i64>(),
    )
        .prop_map(|(op, target, choice, x, n)| Mutation {
            op,
            target,
            choice,
            x,
            n,
        })
}

/// Apply the table mutations to `t`; returns the line mutations (duplications) to apply to
/// the text.
fn apply(t: &mut Table, muts: &[Mutation]) -> Vec<usize> {
    let mut lines = Vec::new();
    for m in muts {
        let ps = paths(t);
        if ps.is_empty() {
            break;
        }
        let path = &ps[m.target % ps.len()];
        match m.op {
            // Drop a key (or a list entry).
            0 | 1 => drop_at(t, path),
            // Duplicate a line of the written text (a key or a table header twice).
            2 => lines.push(m.target),
            // An array where a table goes: replace the nearest enclosing table.
            3 => {
                let table_path: Vec<Step> = (1..=path.len())
                    .rev()
                    .map(|k| path[..k].to_vec())
                    .find(|p| matches!(at(t, p), Some(Value::Table(_))))
                    .unwrap_or_else(|| path.clone());
                if let Some(v) = at(t, &table_path) {
                    *v = Value::Array(vec![Value::Integer(1), Value::Float(m.x)]);
                }
            }
            // Replace a value by an extreme or an ill-typed one.
            _ => {
                if let Some(v) = at(t, path) {
                    *v = replacement(m.choice, v, m.x, m.n);
                }
            }
        }
    }
    lines
}

/// Work counted from the scene alone, independently of `stir::cost`: the pair evaluations at
/// run ends and at output times, and the fast estimator's runs with a fixed sample count. The
/// estimate must cover at least this.
fn obvious_work(s: &Scene) -> f64 {
    let mut w = 0.0;
    if let (Some(m), Some(n)) = (&s.measures.msd, s.suspension.swimmers) {
        let (r, n, t, k) = (
            m.realizations as f64,
            n as f64,
            s.tracers as f64,
            m.times.len() as f64,
        );
        let t_last = m.times.last().copied().unwrap_or(0.0);
        let runs = match s.run_law {
            RunLaw::Infinite => 0.0,
            law => r * n * t_last / (law.mean() / s.swimmer.speed),
        };
        // Swimmers are simulated only for an effect that acts through their runs.
        let swimmer_effect = s.effects.far_field.is_some() || s.effects.near_field.is_some();
        if t > 0.0 && swimmer_effect {
            w += runs * t + r * n * t * k;
        }
    }
    if let Ok(cfg) = DrrConfig::from_scene(s) {
        if let (DrrStop::Samples(n), None) = (cfg.stop, &s.measures.scan) {
            w += n as f64 * chain_runs(cfg.lags()) as f64;
        }
    }
    w
}

/// Check one scene text; returns 0 (refused by validation), 1 (refused by its cost) or 2
/// (accepted).
fn check_text(text: &str) -> Result<usize, TestCaseError> {
    let label = "fuzz.toml";
    let scene = match parse_str(text, label) {
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(msg.starts_with(label), "{}", msg);
            prop_assert!(!msg.contains('\n'), "{}", msg);
            return Ok(0);
        }
        Ok(s) => s,
    };
    let w = cost::estimate_scene(&scene);
    for (what, v) in [
        ("units", w.units()),
        ("memory", w.memory_bytes),
        ("events", w.events),
        ("pieces", w.folded_pieces),
    ] {
        prop_assert!(v.is_finite() && v >= 0.0, "{} = {} for\n{}", what, v, text);
    }
    let outcome = match cost::check(&w, false, label) {
        Ok(()) => {
            prop_assert!(w.units() <= MAX_WORK_UNITS, "{:?}", w);
            prop_assert!(w.memory_bytes <= MAX_MEMORY_BYTES, "{:?}", w);
            let floor = obvious_work(&scene);
            prop_assert!(
                floor <= MAX_WORK_UNITS,
                "accepted with {} units of obvious work (estimate {}):\n{}",
                floor,
                w.units(),
                text
            );
            2
        }
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(msg.starts_with("fuzz.toml: estimated "), "{}", msg);
            prop_assert!(msg.contains("--force"), "{}", msg);
            1
        }
    };
    let written = to_toml(&scene, "fuzz");
    let back = parse_str(&written, "back.toml");
    prop_assert!(back.is_ok(), "{:?}\n{}", back.err(), written);
    prop_assert_eq!(back.unwrap(), scene, "{}", written);
    Ok(outcome)
}

/// What became of the mutated scenes: (validation refused, cost refused, accepted).
static OUTCOMES: [std::sync::atomic::AtomicU64; 3] = [
    std::sync::atomic::AtomicU64::new(0),
    std::sync::atomic::AtomicU64::new(0),
    std::sync::atomic::AtomicU64::new(0),
];

/// Number of mutated scenes.
const CASES: u32 = 10_000;

#[test]
fn mutated_scenes_are_refused_cleanly_or_cost_what_the_gate_allows() {
    use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
    // A fixed stream: the same scenes on every run, so that a failure reproduces and the
    // outcome counts below are stable.
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases: CASES,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    );
    let strategy = (any::<usize>(), proptest::collection::vec(mutation(), 1..5));
    let result = runner.run(&strategy, |(base, muts)| {
        let all = bases_cached();
        let (_, table) = &all[base % all.len()];
        let mut t = table.clone();
        let dups = apply(&mut t, &muts);
        let mut text = toml::to_string(&t).unwrap_or_default();
        if !dups.is_empty() {
            let mut lines: Vec<String> = text.lines().map(String::from).collect();
            for d in dups {
                if !lines.is_empty() {
                    let i = d % lines.len();
                    let l = lines[i].clone();
                    lines.insert(i, l);
                }
            }
            text = lines.join("\n");
        }
        let outcome = check_text(&text)?;
        OUTCOMES[outcome].fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    // The mutations must exercise every branch: a fuzz test whose scenes were all refused
    // by the TOML parser would check nothing.
    let [refused, costly, accepted] = OUTCOMES
        .each_ref()
        .map(|a| a.load(std::sync::atomic::Ordering::Relaxed));
    eprintln!(
        "{CASES} mutated scenes: {refused} refused by validation, {costly} by their cost, \
         {accepted} accepted"
    );
    assert_eq!(refused + costly + accepted, u64::from(CASES));
    assert!(
        accepted >= u64::from(CASES) / 12,
        "{accepted} accepted of {CASES}"
    );
    assert!(
        refused >= u64::from(CASES) / 10,
        "{refused} refused of {CASES}"
    );
    assert!(costly >= 5, "{costly} refused by their cost of {CASES}");
}

/// [`bases`], read once.
fn bases_cached() -> &'static [(String, Table)] {
    static B: std::sync::OnceLock<Vec<(String, Table)>> = std::sync::OnceLock::new();
    B.get_or_init(bases)
}

#[test]
fn every_base_scene_is_accepted_by_the_gate() {
    for (name, t) in bases_cached() {
        let text = toml::to_string(t).unwrap();
        let s = parse_str(&text, name).unwrap_or_else(|e| panic!("{e}"));
        let w = cost::estimate_scene(&s);
        cost::check(&w, false, name).unwrap_or_else(|e| panic!("{e}"));
        check_text(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}
