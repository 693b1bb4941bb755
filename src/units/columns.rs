//! Outputs in physical units beside the swimmer units, for scenes with units: the columns that
//! `summary.csv`, `msd.csv` and `drr.csv` gain (appended after every existing column, so the
//! swimmer-unit columns keep their places and their bytes), the console lines, and the MSD plot
//! drawn in µm² against s.
//!
//! Every conversion is [`Scale::to_base`]: `D` (swimmer units `a V`) times `a V` is µm²/s, an
//! MSD (`a²`) times `a²` is µm², a time (`a/V`) times `a/V` is s.

use std::io;

use super::{Kind, Scale};
use crate::estimate::drr::DrrResult;
use crate::measure::msd::MsdResult;
use crate::numfmt::{csv as num, sig};
use crate::output::MsdPlot;

/// `csv` (a header row and data rows) with the columns `names` appended; `cells(i)` gives the
/// appended cells of data row `i` (0-based).
pub fn append_columns(
    csv: &[u8],
    names: &[String],
    cells: impl Fn(usize) -> Vec<String>,
) -> io::Result<Vec<u8>> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(csv);
    let mut w = csv::Writer::from_writer(Vec::new());
    for (i, rec) in r.records().enumerate() {
        let rec = rec.map_err(io::Error::other)?;
        let mut row: Vec<String> = rec.iter().map(String::from).collect();
        if i == 0 {
            row.extend(names.iter().cloned());
        } else {
            row.extend(cells(i - 1));
        }
        w.write_record(&row)?;
    }
    w.into_inner().map_err(|e| e.into_error())
}

fn opt(x: Option<f64>) -> String {
    x.map_or(String::new(), num)
}

impl Scale {
    /// `summary.csv` of `r` with, appended: `d_um2_s, d_um2_s_stderr, d_bulk_um2_s,
    /// fit_t_min_s, fit_t_max_s`, each effect's `d_<e>_um2_s, d_<e>_um2_s_stderr`, and the
    /// units themselves, `a_um, v_um_s, a_over_v_s`.
    pub fn summary_csv(&self, r: &MsdResult, csv: &[u8]) -> io::Result<Vec<u8>> {
        let d = |x: f64| self.to_base(Kind::Diffusivity, x);
        let t = |x: f64| self.to_base(Kind::Time, x);
        let f = r.fit.as_ref();
        let mut cells: Vec<(String, String)> = vec![
            ("d_um2_s".into(), opt(f.map(|f| d(f.d)))),
            (
                "d_um2_s_stderr".into(),
                opt(f.and_then(|f| f.d_stderr.map(d))),
            ),
            ("d_bulk_um2_s".into(), num(d(r.meta.d_bulk))),
            ("fit_t_min_s".into(), opt(f.map(|f| t(f.t_min)))),
            ("fit_t_max_s".into(), opt(f.map(|f| t(f.t_max)))),
        ];
        for (name, ef) in &r.effect_fits {
            cells.push((format!("d_{name}_um2_s"), opt(ef.map(|f| d(f.d)))));
            cells.push((
                format!("d_{name}_um2_s_stderr"),
                opt(ef.and_then(|f| f.d_stderr.map(d))),
            ));
        }
        cells.extend(self.unit_cells());
        let (names, values): (Vec<String>, Vec<String>) = cells.into_iter().unzip();
        append_columns(csv, &names, |_| values.clone())
    }

    /// `msd.csv` of `r` with, appended: `t_s, msd_um2, msd_um2_stderr`.
    pub fn msd_csv(&self, r: &MsdResult, csv: &[u8]) -> io::Result<Vec<u8>> {
        let names = ["t_s", "msd_um2", "msd_um2_stderr"].map(String::from);
        append_columns(csv, &names, |i| {
            let p = &r.points[i];
            let has = p.samples > 0;
            vec![
                num(self.to_base(Kind::Time, p.t)),
                if has {
                    num(self.area_um2(p.msd))
                } else {
                    String::new()
                },
                if has {
                    opt(p.msd_stderr.map(|e| self.area_um2(e)))
                } else {
                    String::new()
                },
            ]
        })
    }

    /// `drr.csv` (one row per result, as written for `results`) with, appended: `d_um2_s,
    /// d_um2_s_stderr, d_bulk_um2_s` and the units.
    pub fn drr_csv(&self, results: &[&DrrResult], csv: &[u8]) -> io::Result<Vec<u8>> {
        let d = |x: f64| self.to_base(Kind::Diffusivity, x);
        let mut names: Vec<String> = ["d_um2_s", "d_um2_s_stderr", "d_bulk_um2_s"]
            .map(String::from)
            .to_vec();
        let units = self.unit_cells();
        names.extend(units.iter().map(|c| c.0.clone()));
        append_columns(csv, &names, |i| {
            let r = results[i];
            let se = r.d.stderr.is_finite().then_some(d(r.d.stderr));
            let mut row = vec![num(d(r.d.value)), opt(se), num(d(r.d_bulk))];
            row.extend(units.iter().map(|c| c.1.clone()));
            row
        })
    }

    /// The columns naming the units: `a_um, v_um_s, a_over_v_s`.
    fn unit_cells(&self) -> Vec<(String, String)> {
        vec![
            ("a_um".into(), num(self.radius_um)),
            ("v_um_s".into(), num(self.speed_um_s)),
            ("a_over_v_s".into(), num(self.time_unit_s())),
        ]
    }

    /// The console line of an MSD result in physical units.
    pub fn msd_summary(&self, r: &MsdResult) -> String {
        let d = |x: f64| self.to_base(Kind::Diffusivity, x);
        let t = |x: f64| self.to_base(Kind::Time, x);
        let value = match &r.fit {
            Some(f) => match f.d_stderr {
                Some(e) => format!("D = {} ± {} µm²/s", sig(d(f.d), 4), sig(d(e), 2)),
                None => format!("D = {} µm²/s (no error bar)", sig(d(f.d), 4)),
            },
            None => "D not estimated".to_string(),
        };
        let window = r.fit.as_ref().map_or(String::new(), |f| {
            format!(
                ", fit over t ∈ [{}, {}] s",
                sig(t(f.t_min), 4),
                sig(t(f.t_max), 4)
            )
        });
        format!(
            "  physical: {value}, D_bulk = {} µm²/s{window}; box L = {} µm ({self})",
            sig(d(r.meta.d_bulk), 4),
            sig(self.to_base(Kind::Length, r.meta.side), 6),
        )
    }

    /// The console line of a `D_rr` estimate in physical units.
    pub fn drr_summary(&self, r: &DrrResult) -> String {
        let d = |x: f64| self.to_base(Kind::Diffusivity, x);
        let se = if r.d.stderr.is_finite() {
            format!(" ± {}", sig(d(r.d.stderr), 2))
        } else {
            String::new()
        };
        format!(
            "  physical: D = {}{se} µm²/s, D_bulk = {} µm²/s ({self})",
            sig(d(r.d.value), 4),
            sig(d(r.d_bulk), 4)
        )
    }

    /// `plot` (drawn in swimmer units) redrawn in s and µm², with the swimmer units named in
    /// its caption.
    pub fn msd_plot(&self, mut plot: MsdPlot) -> MsdPlot {
        let t = |x: f64| self.to_base(Kind::Time, x);
        let m = |x: f64| self.area_um2(x);
        let d = |x: f64| self.to_base(Kind::Diffusivity, x);
        for s in &mut plot.series {
            for p in &mut s.points {
                *p = (t(p.0), m(p.1), m(p.2));
            }
        }
        for r in &mut plot.references {
            r.d = d(r.d);
        }
        let swimmer_d = plot.fit.map(|f| {
            let e = f
                .d_stderr
                .map_or(String::new(), |e| format!(" ± {}", sig(e, 2)));
            format!("; in swimmer units D = {}{e} a V", sig(f.d, 4))
        });
        if let Some(f) = plot.fit.as_mut() {
            f.d = d(f.d);
            f.d_stderr = f.d_stderr.map(d);
            f.intercept = m(f.intercept);
            f.t_min = t(f.t_min);
            f.t_max = t(f.t_max);
        }
        plot.x_label = "t (s)".into();
        plot.y_label = "MSD(t) = ⟨|Δ|²⟩ (µm²)".into();
        plot.d_unit = "µm²/s".into();
        plot.caption.push(format!(
            "Physical units: {self}; lengths in the scene are in units of a, times of a/V{}.",
            swimmer_d.unwrap_or_default()
        ));
        plot
    }
}

/// Swimmers per µm³ in 10⁶ cells/ml, the concentration unit of algal experiments.
pub const PER_1E6_PER_ML: f64 = 1e-6;

impl Scale {
    /// A diffusivity `c n V a⁴` of the dilute limit (`c` in units of `n V a⁴`, as `stir split`
    /// gives it) as the slopes experiments report: `dD/dΦ` (µm²/s per unit volume fraction,
    /// `c V a · 3/(4π)`) and `dD/dn` per 10⁶ cells/ml (µm²/s, `c V a⁴ · 10⁻⁶ µm⁻³`).
    pub fn slopes(&self, c: f64) -> (f64, f64) {
        let (a, v) = (self.radius_um, self.speed_um_s);
        let per_phi = c * v * a * 3.0 / (4.0 * std::f64::consts::PI);
        let per_n = c * v * a.powi(4) * PER_1E6_PER_ML;
        (per_phi, per_n)
    }

    /// The console line of a split's `D_total = c ± σ` (units of `n V a⁴`) as slopes.
    pub fn split_summary(&self, c: f64, stderr: f64) -> String {
        let (phi, n) = self.slopes(c);
        let (phi_e, n_e) = self.slopes(stderr);
        format!(
            "  physical: dD_total/dΦ = {} ± {} µm²/s; per 10⁶ cells/ml: {} ± {} µm²/s ({self})",
            sig(phi, 4),
            sig(phi_e, 2),
            sig(n, 4),
            sig(n_e, 2)
        )
    }

    /// `split.csv` with, appended, `D_total` as slopes (see [`Scale::slopes`]):
    /// `d_total_per_phi_um2_s`, its `_stderr`, `d_total_per_1e6_per_ml_um2_s`, its `_stderr`,
    /// and the units; `d_total[i]` is row `i`'s `(value, stderr)` in units of `n V a⁴`.
    pub fn split_csv(&self, d_total: &[(f64, f64)], csv: &[u8]) -> io::Result<Vec<u8>> {
        let mut names: Vec<String> = [
            "d_total_per_phi_um2_s",
            "d_total_per_phi_um2_s_stderr",
            "d_total_per_1e6_per_ml_um2_s",
            "d_total_per_1e6_per_ml_um2_s_stderr",
        ]
        .map(String::from)
        .to_vec();
        let units = self.unit_cells();
        names.extend(units.iter().map(|c| c.0.clone()));
        append_columns(csv, &names, |i| {
            let (c, e) = d_total[i];
            let ((phi, n), (phi_e, n_e)) = (self.slopes(c), self.slopes(e));
            let mut row = vec![num(phi), num(phi_e), num(n), num(n_e)];
            row.extend(units.iter().map(|c| c.1.clone()));
            row
        })
    }
}
