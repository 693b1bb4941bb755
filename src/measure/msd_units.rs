//! `[measure.msd]` outputs in physical units beside the swimmer units, for scenes with units:
//! the columns `summary.csv` and `msd.csv` gain (see [`crate::units::columns`]), the console
//! line and the MSD plot drawn in µm² against s.

use std::io;

use super::msd::MsdResult;
use crate::numfmt::{csv as num, sig};
use crate::output::MsdPlot;
use crate::units::columns::{append_columns, opt};
use crate::units::{Kind, Scale};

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
