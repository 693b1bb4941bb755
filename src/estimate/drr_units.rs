//! `D_rr` estimates in physical units beside the swimmer units, for scenes with units: the
//! columns `drr.csv` gains (see [`crate::units::columns`]) and the console line.

use std::io;

use super::drr::DrrResult;
use crate::numfmt::{csv as num, sig};
use crate::units::columns::{append_columns, opt};
use crate::units::{Kind, Scale};

impl Scale {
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
}
