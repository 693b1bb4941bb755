//! The studies of `docs/timestep.md`, printed as markdown tables (single thread):
//!
//! - `cargo run --release --example timestep_study -- convergence SCENE R DT,DT,...`: D and
//!   MSD(t) of time stepping against the step, each step paired with the finest one (the same
//!   realizations, so the same swimmers), and the event engine on the same realizations;
//! - `cargo run --release --example timestep_study -- agreement R DT`: fixed tracers (event
//!   engine) against moving tracers (time stepping) over β and the swimmer count, far field
//!   only, paired by realization.

use stir::engine::{run_msd, MsdResult};
use stir::scene::{parse_str, MsdMethod, Scene};
use stir::study::compare::{paired_difference, paired_msd_difference};

fn with(scene: &Scene, method: MsdMethod, r: u64) -> MsdResult {
    let mut s = scene.clone();
    let m = s.measures.msd.as_mut().expect("[measure.msd]");
    m.method = method;
    m.realizations = r;
    run_msd(&s, s.settings.seed, 1, true).expect("runs")
}

fn d_of(r: &MsdResult) -> (f64, f64) {
    let f = r.fit.expect("a fit window");
    (f.d, f.d_stderr.unwrap_or(f64::NAN))
}

fn convergence(path: &str, r: u64, dts: &[f64]) {
    let scene = stir::scene::load(std::path::Path::new(path)).expect("scene");
    let finest = dts.iter().copied().fold(f64::INFINITY, f64::min);
    let runs: Vec<(f64, MsdResult)> = dts
        .iter()
        .map(|&dt| (dt, with(&scene, MsdMethod::Timestep { dt }, r)))
        .collect();
    let ev = with(&scene, MsdMethod::Events, r);
    let fine = &runs.iter().find(|(dt, _)| *dt == finest).unwrap().1;
    let times = &fine.meta.times;
    let marks: Vec<usize> = [0.01, 0.1, 1.0]
        .iter()
        .map(|f| {
            let t = f * times.last().unwrap();
            (0..times.len())
                .min_by(|&a, &b| (times[a] - t).abs().total_cmp(&(times[b] - t).abs()))
                .unwrap()
        })
        .collect();
    println!("scene {}, {r} realizations, 1 thread\n", scene.name);
    print!("| dt | D ± σ | D(dt) − D(dt_min), paired | wall (s) |");
    for &m in &marks {
        print!(" ΔMSD(t = {}) paired |", times[m]);
    }
    println!();
    println!("|{}", "---|".repeat(4 + marks.len()));
    for (dt, res) in &runs {
        let (d, s) = d_of(res);
        let diff = paired_difference(res, fine).map_or("—".to_string(), |e| {
            format!("{:.3e} ± {:.2e}", e.value, e.stderr)
        });
        print!(
            "| {dt} | {d:.5e} ± {s:.2e} | {diff} | {:.2} |",
            res.meta.wall_s
        );
        for &m in &marks {
            let e = paired_msd_difference(res, fine, m).unwrap();
            print!(" {:.2e} ± {:.1e} |", e.value, e.stderr);
        }
        println!();
    }
    let (d, s) = d_of(&ev);
    let diff = paired_difference(&ev, fine).unwrap();
    print!(
        "| events | {d:.5e} ± {s:.2e} | {:.3e} ± {:.2e} | {:.2} |",
        diff.value, diff.stderr, ev.meta.wall_s
    );
    for &m in &marks {
        let e = paired_msd_difference(&ev, fine, m).unwrap();
        print!(" {:.2e} ± {:.1e} |", e.value, e.stderr);
    }
    println!();
}

fn agreement(r: u64, dt: f64) {
    println!(
        "periodic L = 100, λ = 20 (fixed), uniform tumbles, 100 tracers, ε = a, duration 400, \
         fit [100, 400], {r} realizations, dt = {dt}, 1 thread\n"
    );
    println!("| β | N (n = N/L³) | D events ± σ | D timestep ± σ | (D_ev − D_ts)/D_ts, paired | wall ev / ts (s) |");
    println!("|---|---|---|---|---|---|");
    for beta in [0.25, 1.0, 2.0, 4.0] {
        for n in [25, 100, 400] {
            let text = format!(
                "version = 1\nname = \"agree\"\n[swimmer]\nbeta = {beta}\n\
                 run = {{ law = \"fixed\", length = 20.0 }}\n[domain]\nbc = \"periodic\"\n\
                 box = 100.0\n[suspension]\nswimmers = {n}\n[tracers]\ncount = 100\n\
                 [effects]\nfar_field = {{ exclusion = 1.0 }}\n[measure.msd]\nduration = 400.0\n\
                 times = {{ log = [1.0, 400.0, 20] }}\nfit = [100.0, 400.0]\n"
            );
            let scene = parse_str(&text, "agree.toml").unwrap();
            let ev = with(&scene, MsdMethod::Events, r);
            let ts = with(&scene, MsdMethod::Timestep { dt }, r);
            let ((de, se), (dts, sts)) = (d_of(&ev), d_of(&ts));
            let diff = paired_difference(&ev, &ts).unwrap();
            println!(
                "| {beta} | {n} ({:.1e}) | {de:.4e} ± {se:.1e} | {dts:.4e} ± {sts:.1e} | {:+.2}% ± {:.2}% | {:.2} / {:.2} |",
                n as f64 / 1e6,
                100.0 * diff.value / dts,
                100.0 * diff.stderr / dts,
                ev.meta.wall_s,
                ts.meta.wall_s
            );
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    match args.get(1).map(String::as_str) {
        Some("convergence") if args.len() == 5 => {
            let dts: Vec<f64> = args[4].split(',').map(|x| x.parse().unwrap()).collect();
            convergence(&args[2], args[3].parse().unwrap(), &dts);
        }
        Some("agreement") if args.len() == 4 => {
            agreement(args[2].parse().unwrap(), args[3].parse().unwrap())
        }
        _ => eprintln!("usage: timestep_study convergence SCENE R DT,DT,... | agreement R DT"),
    }
}
