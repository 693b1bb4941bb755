//! Outputs in physical units beside the swimmer units, for scenes with units: the columns that
//! `summary.csv`, `msd.csv`, `drr.csv` and `split.csv` gain (appended after every existing
//! column, so the swimmer-unit columns keep their places and their bytes) and the console
//! lines. The methods for the engine's results live with them (`crate::measure`'s
//! `msd_units.rs`, with the MSD plot in µm² against s), those for `D_rr` in
//! `crate::estimate`'s `drr_units.rs`: this module sits below both.
//!
//! Every conversion is [`Scale::to_base`]: `D` (swimmer units `a V`) times `a V` is µm²/s, an
//! MSD (`a²`) times `a²` is µm², a time (`a/V`) times `a/V` is s.

use std::io;

use super::Scale;
use crate::numfmt::{csv as num, sig};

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

/// `x` as a CSV cell, empty for `None`.
pub(crate) fn opt(x: Option<f64>) -> String {
    x.map_or(String::new(), num)
}

impl Scale {
    /// The columns naming the units: `a_um, v_um_s, a_over_v_s`.
    pub(crate) fn unit_cells(&self) -> Vec<(String, String)> {
        vec![
            ("a_um".into(), num(self.radius_um)),
            ("v_um_s".into(), num(self.speed_um_s)),
            ("a_over_v_s".into(), num(self.time_unit_s())),
        ]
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
