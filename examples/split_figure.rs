//! `docs/split.svg` from the sweep's table in `docs/split.md` (the values of
//! `stir run scenarios/split.toml`, as printed there), drawn by the plot `stir run` writes for
//! a `[measure.split]` sweep ([`stir::measure::split_out::split_plot`]):
//!
//! ```sh
//! cargo run --release --example split_figure            # reads docs/split.md, writes docs/split.svg
//! cargo run --release --example split_figure -- IN.md OUT.svg
//! ```
//!
//! The sweep itself takes about 6 minutes on 2 threads (each point to 2% of `D_total`);
//! the table holds every number the figure shows: β, λ/a, `D_total`, `D_entr` and the residual
//! with their standard errors.

use std::path::Path;

use stir::measure::split_out::{split_plot, SplitRow};

/// `"11.1 ± 0.0"` → `(11.1, 0.0)`; `"1.9316"` → `(1.9316, 0.0)`.
fn value(cell: &str) -> Result<(f64, f64), String> {
    let num = |s: &str| s.trim().parse::<f64>().map_err(|e| format!("{s:?}: {e}"));
    match cell.split_once('±') {
        Some((v, e)) => Ok((num(v)?, num(e)?)),
        None => Ok((num(cell)?, 0.0)),
    }
}

/// The rows of the table under `## The sweep` (columns β, λ/a, D_total, D_rr, D_entr,
/// residual, …).
fn sweep_rows(md: &str) -> Result<Vec<SplitRow>, String> {
    let start = md
        .find("## The sweep")
        .ok_or("no \"## The sweep\" section")?;
    let mut rows = Vec::new();
    for line in md[start..].lines().skip_while(|l| !l.starts_with('|')) {
        if !line.starts_with('|') {
            break;
        }
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        if cells.len() < 6 || cells[0] == "β" || cells[0].starts_with("---") {
            continue;
        }
        let (beta, _) = value(cells[0])?;
        let (lambda, _) = value(cells[1])?;
        let (d_total, d_total_stderr) = value(cells[2])?;
        let (d_rr, d_rr_stderr) = value(cells[3])?;
        let (d_entr, d_entr_stderr) = value(cells[4])?;
        let (residual, residual_stderr) = value(cells[5])?;
        rows.push(SplitRow {
            beta,
            lambda,
            d_total,
            d_total_stderr,
            d_rr,
            d_rr_stderr,
            d_entr,
            d_entr_stderr,
            residual,
            residual_stderr,
            ..SplitRow::default()
        });
    }
    Ok(rows)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let input = args.first().map_or("docs/split.md", |s| s.as_str());
    let output = args.get(1).map_or("docs/split.svg", |s| s.as_str());
    let run = || -> Result<usize, String> {
        let md = std::fs::read_to_string(input).map_err(|e| format!("{input}: {e}"))?;
        let rows = sweep_rows(&md).map_err(|e| format!("{input}: {e}"))?;
        if rows.is_empty() {
            return Err(format!("{input}: the sweep's table has no rows"));
        }
        let mut betas: Vec<f64> = rows.iter().map(|r| r.beta).collect();
        betas.sort_by(f64::total_cmp);
        betas.dedup();
        // scenarios/split.toml: a = 1, R_near = 5 a.
        let mut plot = split_plot(&rows, &betas, 1.0, 5.0);
        plot.caption.push(format!(
            "Values: the table of docs/split.md (stir run scenarios/split.toml, each point to 2% \
             of D_total), {} points as printed there; D_entr is a quadrature (no error bar).",
            rows.len()
        ));
        let svg = stir::output::panels_svg(&plot).map_err(|e| format!("{output}: {e}"))?;
        stir::output::atomic_write(Path::new(output), svg.as_bytes())
            .map_err(|e| format!("{output}: {e}"))?;
        Ok(rows.len())
    };
    match run() {
        Ok(n) => println!("wrote {output} ({n} points of {input})"),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    }
}
