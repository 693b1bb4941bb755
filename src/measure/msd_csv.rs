//! The MSD result as text and CSV: `msd.csv`, `summary.csv`, the terminal summary, and the
//! plotted series.

use std::io;

use super::msd::MsdResult;
use crate::numfmt::sig;

/// Counters in `summary.csv` in their historical places (between `swimmers` and `wall_s`, then
/// `splits`), so that scripts reading the older columns keep working; every other counter
/// follows, by name.
const LEGACY_COUNTERS: [&str; 4] = [
    "events",
    "pair_evaluations",
    "excluded_passes",
    "thermal_increments",
];

impl MsdResult {
    /// A readable summary: D ± σ, the ratio to bulk, the fit window, counters, wall time and
    /// throughput, then any warnings.
    pub fn summary_text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let pm = |v: f64, e: Option<f64>| match e {
            Some(e) => format!("{v:.6e} ± {e:.2e}"),
            None => format!("{v:.6e} (no error bar)"),
        };
        let _ = writeln!(
            s,
            "stir run: {} — {} box L = {}, {} swimmers, {} {} tracers, {} realizations (seed {})",
            self.meta.name,
            self.meta.boundary.name(),
            sig(self.meta.side, 6),
            self.meta.swimmers,
            self.meta.tracers,
            self.meta.motion,
            self.realizations,
            self.meta.seed
        );
        match &self.fit {
            Some(f) => {
                let _ = writeln!(s, "  D         = {}", pm(f.d, f.d_stderr));
                let _ = writeln!(
                    s,
                    "  fit       : MSD = c + 6 D t over t ∈ [{}, {}] ({} output times)",
                    sig(f.t_min, 6),
                    sig(f.t_max, 6),
                    f.points
                );
            }
            None => {
                let _ = writeln!(s, "  D         : not estimated");
            }
        }
        let _ = writeln!(s, "  D_bulk    = {:.6e}", self.meta.d_bulk);
        match self.ratio() {
            Some(r) => {
                let _ = writeln!(s, "  D/D_bulk  = {}", pm(r, self.ratio_stderr()));
            }
            None => {
                let _ = writeln!(s, "  D/D_bulk  : not available");
            }
        }
        let counts: Vec<String> = self
            .counters
            .0
            .iter()
            .map(|(k, v)| format!("{} {v}", k.replace('_', " ")))
            .collect();
        let _ = writeln!(s, "  {}", counts.join(", "));
        for (name, f) in &self.effect_fits {
            match f {
                Some(f) => {
                    let _ = writeln!(s, "  D[{name}] = {}", pm(f.d, f.d_stderr));
                }
                None => {
                    let _ = writeln!(s, "  D[{name}] : not estimated");
                }
            }
        }
        let _ = writeln!(s, "  {}", self.wall_text());
        if let Some((i, n)) = self.meta.shard {
            let _ = writeln!(s, "  shard {i}/{n}: merge the shards with `stir merge`");
        }
        if !self.complete() {
            let _ = writeln!(
                s,
                "  partial: {} of {} realizations (interrupted; continue with --resume)",
                self.realizations, self.meta.planned
            );
        }
        for w in &self.warnings {
            let _ = writeln!(s, "  warning: {w}");
        }
        s
    }

    /// The wall time and the throughput of the work this invocation did: after `--resume`,
    /// the realizations from the journal are not counted (their work was done before).
    fn wall_text(&self) -> String {
        let wall = format!("wall {:.3} s", self.meta.wall_s);
        let simd = format!("({} vector path)", self.meta.simd);
        let rate = format!("{:.3e} pair evaluations/s", self.throughput());
        match self.meta.resumed {
            0 => format!("{wall}, {rate} {simd}"),
            k if k >= self.realizations => {
                format!("{wall}: all {k} realizations from the journal, none run now {simd}")
            }
            k => format!(
                "{wall} for the {} realizations run now ({k} from the journal), {rate} {simd}",
                self.realizations - k
            ),
        }
    }

    /// `msd.csv` as bytes: `t, msd, msd_stderr, msd_x, msd_y, msd_z, samples`, then, with two
    /// or more effects, `msd_<e>, msd_<e>_stderr` per effect and `cross_<e>_<f>,
    /// cross_<e>_<f>_stderr` per pair (`⟨u_e·u_f⟩`; `msd = Σ msd_e + 2 Σ cross`). Cells that
    /// have no value (an error bar from one realization, any value with no samples) are empty.
    pub fn msd_csv(&self) -> io::Result<Vec<u8>> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut header: Vec<String> = [
            "t",
            "msd",
            "msd_stderr",
            "msd_x",
            "msd_y",
            "msd_z",
            "samples",
        ]
        .map(String::from)
        .to_vec();
        for (e, f) in self.channel_pairs() {
            let name = if e == f {
                format!("msd_{e}")
            } else {
                format!("cross_{e}_{f}")
            };
            header.push(format!("{name}_stderr"));
            header.insert(header.len() - 1, name);
        }
        w.write_record(&header)?;
        for p in &self.points {
            let has = p.samples > 0;
            let v = |x: f64| if has { num(x) } else { String::new() };
            let e = |x: Option<f64>| if has { opt(x) } else { String::new() };
            let mut row = vec![
                num(p.t),
                v(p.msd),
                e(p.msd_stderr),
                v(p.msd_x),
                v(p.msd_y),
                v(p.msd_z),
                p.samples.to_string(),
            ];
            for &(c, se) in &p.cross {
                row.push(v(c));
                row.push(e(se));
            }
            w.write_record(&row)?;
        }
        w.into_inner().map_err(|e| e.into_error())
    }

    /// `summary.csv` as bytes: header and one row. The statistics, the counts, the work
    /// counters (the historical ones in their places, then the others by name), the wall time,
    /// the vector path, with two or more effects each effect's `d_<e>, d_<e>_stderr`, and last
    /// `status` (`complete`, or `partial` for an interrupted run), `realizations_planned` and
    /// `shard` (`I/N` for `stir run --shard`, else empty), `rare_events` (the note of
    /// [`super::msd::RareEvents`], else empty) and `motion` (the tracer model,
    /// [`super::msd::ResultMeta::motion`]).
    pub fn summary_csv(&self) -> io::Result<Vec<u8>> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let f = self.fit.as_ref();
        let mut cells: Vec<(String, String)> = vec![
            ("d".into(), opt(f.map(|f| f.d))),
            ("d_stderr".into(), opt(f.and_then(|f| f.d_stderr))),
            ("d_bulk".into(), num(self.meta.d_bulk)),
            ("ratio".into(), opt(self.ratio())),
            ("ratio_stderr".into(), opt(self.ratio_stderr())),
            ("fit_t_min".into(), opt(f.map(|f| f.t_min))),
            ("fit_t_max".into(), opt(f.map(|f| f.t_max))),
            ("realizations".into(), self.realizations.to_string()),
            ("tracers".into(), self.meta.tracers.to_string()),
            ("swimmers".into(), self.meta.swimmers.to_string()),
        ];
        let c = &self.counters;
        for k in LEGACY_COUNTERS {
            cells.push((k.into(), c.get(k).to_string()));
        }
        cells.push(("wall_s".into(), num(self.meta.wall_s)));
        cells.push(("splits".into(), c.get("splits").to_string()));
        for (k, v) in &c.0 {
            if !LEGACY_COUNTERS.contains(&k.as_str()) && k != "splits" {
                cells.push((k.clone(), v.to_string()));
            }
        }
        cells.push(("simd".into(), self.meta.simd.to_string()));
        for (name, ef) in &self.effect_fits {
            cells.push((format!("d_{name}"), opt(ef.map(|f| f.d))));
            cells.push((format!("d_{name}_stderr"), opt(ef.and_then(|f| f.d_stderr))));
        }
        // Last, so that the columns before keep their places.
        let status = if self.complete() {
            "complete"
        } else {
            "partial"
        };
        cells.push(("status".into(), status.into()));
        cells.push(("realizations_planned".into(), self.meta.planned.to_string()));
        let shard = self
            .meta
            .shard
            .map_or(String::new(), |(i, n)| format!("{i}/{n}"));
        cells.push(("shard".into(), shard));
        let rare = self
            .rare_events
            .as_ref()
            .map_or(String::new(), |r| r.text());
        cells.push(("rare_events".into(), rare));
        cells.push(("motion".into(), self.meta.motion.into()));
        w.write_record(cells.iter().map(|c| c.0.as_str()))?;
        w.write_record(cells.iter().map(|c| c.1.as_str()))?;
        w.into_inner().map_err(|e| e.into_error())
    }

    /// The plotted series: `(t, msd, stderr)` at the output times where both are positive
    /// (log–log axes).
    pub fn plot_series(&self) -> Vec<(f64, f64, f64)> {
        self.points
            .iter()
            .filter(|p| p.t > 0.0 && p.msd > 0.0 && p.samples > 0)
            .map(|p| (p.t, p.msd, p.msd_stderr.unwrap_or(0.0)))
            .collect()
    }
}

/// A finite number in shortest round-trip form, in exponent form far from 1
/// ([`crate::numfmt::csv`]); non-finite values (which the engine never produces) become an
/// empty cell rather than `NaN`/`inf`.
fn num(x: f64) -> String {
    crate::numfmt::csv(x)
}

fn opt(x: Option<f64>) -> String {
    x.map_or(String::new(), num)
}
