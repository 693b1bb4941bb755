//! The fast estimator's variance levers against the plain estimator: antithetic pairs
//! (`stir::estimate::drr::antithetic`) and the chain length the mixing bound allows
//! (`stir::estimate::mixing`). Each must leave the estimate where it was and keep its error
//! bars honest. Sizes and tolerances: tests/data/drr_variance.toml.

use serde::Deserialize;
use stir::domain::Domain;
use stir::driver::Exec;
use stir::estimate::drr::{estimate_drr, lags, DrrConfig, MIXING_TAIL};
use stir::estimate::mixing::{second_eigenvalue, tail_bound};
use stir::model::Model;
use stir::scene::{ChainLength, DrrStop};
use stir::stats::student_t_quantile;
use stir::swimmer::{RunLaw, SwimmerParams, TumbleLaw};

#[derive(Deserialize)]
struct Reference {
    z_max: f64,
    pair_samples: u64,
    coverage_seeds: u64,
    coverage_samples: u64,
    coverage_lo: f64,
    coverage_hi: f64,
    auto_lags: Vec<(f64, u32, u32)>,
}

fn reference() -> Reference {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/drr_variance.toml");
    let text = std::fs::read_to_string(path).expect("tests/data/drr_variance.toml");
    toml::from_str(&text).expect("valid reference file")
}

fn model(domain: Domain, run_law: RunLaw) -> Model {
    Model {
        swimmer: SwimmerParams {
            radius: 1.0,
            speed: 1.0,
            beta: 2.0,
        },
        run_law,
        tumble: TumbleLaw::Uniform,
        domain,
        density: 1e-6,
        exclusion: 1.0,
    }
}

fn config(domain: Domain, lambda: f64, chain: ChainLength, samples: u64, seed: u64) -> DrrConfig {
    let exec = Exec { seed, threads: 0 };
    DrrConfig::new(
        model(domain, RunLaw::Fixed(lambda)),
        DrrStop::Samples(samples),
        chain,
        exec,
    )
}

#[test]
fn antithetic_pairs_agree_with_plain_chains_and_cut_the_lag_variance() {
    let re = reference();
    let cases = [
        (Domain::periodic(100.0), ChainLength::Auto),
        (Domain::antipodal(100.0), ChainLength::Auto),
        (Domain::periodic(100.0), ChainLength::Lags(2)),
    ];
    for (i, (domain, chain)) in cases.into_iter().enumerate() {
        let on = config(domain, 100.0, chain, re.pair_samples, 300 + i as u64);
        assert!(on.antithetic);
        let mut off = on.clone();
        off.antithetic = false;
        off.exec.seed += 100;
        let (a, b) = (estimate_drr(&on).unwrap(), estimate_drr(&off).unwrap());
        for (x, y, what) in [
            (a.ratio, b.ratio, "long-time"),
            (a.single_run_ratio, b.single_run_ratio, "single run"),
            (a.correlation_ratio, b.correlation_ratio, "correlation"),
        ] {
            let se = (x.stderr.powi(2) + y.stderr.powi(2)).sqrt();
            assert!(
                (x.value - y.value).abs() < re.z_max * se,
                "{domain:?} {what}: antithetic {x:?} vs plain {y:?}"
            );
        }
        // The reason for the pairs: the lag-1 product's fluctuations, which change sign with
        // one run's direction, mostly cancel within a pair (its variance falls by more than
        // the 1.25× the partner evaluations cost).
        let (va, vb) = (a.lag_ratios[0].stderr, b.lag_ratios[0].stderr);
        assert!(va * va * 1.25 < vb * vb, "{domain:?}: lag 1 ±{va} vs ±{vb}");
    }
}

#[test]
fn automatic_chain_stops_where_the_mixing_bound_allows() {
    let re = reference();
    for &(x, fixed, exponential) in &re.auto_lags {
        for (law, want) in [
            (RunLaw::Fixed(100.0 * x), fixed),
            (RunLaw::Exponential(100.0 * x), exponential),
        ] {
            let m = model(Domain::periodic(100.0), law);
            let got = lags(&m, ChainLength::Auto);
            assert_eq!(got, want, "λ/L = {x}, {law:?}");
            if got < 16 {
                let mu = second_eigenvalue(&law, 100.0);
                assert!(tail_bound(mu, got) <= MIXING_TAIL);
                assert!(tail_bound(mu, got - 1) > MIXING_TAIL);
            }
            // The bound needs uniform tumbles and translations: the antipodal box and a
            // tumble law with memory keep the measured rule.
            let mut anti = m;
            anti.domain = Domain::antipodal(100.0);
            assert_eq!(lags(&anti, ChainLength::Auto), 16);
            let mut memory = m;
            memory.tumble = TumbleLaw::MeanCosine(0.33);
            assert!(lags(&memory, ChainLength::Auto) >= 16);
            // A chain the user gives is never shortened.
            assert_eq!(lags(&m, ChainLength::Lags(12)), 12);
        }
    }
}

#[test]
fn lags_past_the_mixing_bound_are_within_it() {
    // λ = L: the automatic chain has 6 lags. With 16, the estimate moves by less than the
    // errors, and the 10 extra lags sum to less than their errors plus the bound's tail.
    let re = reference();
    let auto = config(
        Domain::periodic(100.0),
        100.0,
        ChainLength::Auto,
        400_000,
        310,
    );
    let long = config(
        Domain::periodic(100.0),
        100.0,
        ChainLength::Lags(16),
        400_000,
        311,
    );
    let (a, l) = (estimate_drr(&auto).unwrap(), estimate_drr(&long).unwrap());
    assert_eq!(a.chain, 6);
    let se = (a.ratio.stderr.powi(2) + l.ratio.stderr.powi(2)).sqrt();
    assert!(
        (a.ratio.value - l.ratio.value).abs() < re.z_max * se,
        "auto {:?} vs 16 lags {:?}",
        a.ratio,
        l.ratio
    );
    let tail: f64 = l.lag_ratios[6..].iter().map(|e| e.value).sum();
    let tail_se = l.lag_ratios[6..]
        .iter()
        .map(|e| e.stderr * e.stderr)
        .sum::<f64>()
        .sqrt();
    let mu = second_eigenvalue(&RunLaw::Fixed(100.0), 100.0);
    let bound = tail_bound(mu, 6) * l.single_run_ratio.value;
    assert!(
        tail.abs() < re.z_max * tail_se + bound,
        "lags 7–16 sum to {tail} ± {tail_se} (bound {bound})"
    );
}

#[test]
fn box_error_bars_cover_the_pooled_mean_95_percent_of_the_time() {
    // No exact value is known in a box; the pooled mean of all seeds is known to far better
    // than any one seed (σ/√1000), so each seed's 95% interval must cover it 95% of the time.
    let re = reference();
    let t = student_t_quantile(0.05, (re.coverage_samples - 1) as f64);
    for (domain, base) in [
        (Domain::periodic(100.0), 10_000),
        (Domain::antipodal(100.0), 20_000),
    ] {
        let results: Vec<_> = (0..re.coverage_seeds)
            .map(|s| {
                let c = config(
                    domain,
                    100.0,
                    ChainLength::Auto,
                    re.coverage_samples,
                    base + s,
                );
                estimate_drr(&c).unwrap().ratio
            })
            .collect();
        let pooled = results.iter().map(|e| e.value).sum::<f64>() / results.len() as f64;
        let covered = results
            .iter()
            .filter(|e| (e.value - pooled).abs() <= t * e.stderr)
            .count();
        let frac = covered as f64 / results.len() as f64;
        assert!(
            (re.coverage_lo..=re.coverage_hi).contains(&frac),
            "{domain:?}: coverage {frac} over {} seeds (pooled {pooled})",
            results.len()
        );
    }
}
