//! `stir merge DIR_1 … DIR_N --out DIR`: the shards of one run into the outputs of the run in
//! one piece (see `stir::ops::merge`): event-engine shards (`stir run --shard`) or the fast
//! estimator's (`stir drr --shard`).

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;

use stir::estimate::scan::DrrRow;
use stir::ops::journal::{Entry, Header, JournalWriter, JOURNAL_FILE};
use stir::ops::Merged;
use stir::output::{manifest, OutputSet};

/// `stir merge`.
#[derive(Args)]
pub struct MergeArgs {
    /// The output folders of `stir run SCENE --shard I/N` (or `stir drr … --shard I/N`), one
    /// per shard, in any order.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// Output directory of the merged run (not one of the shards' folders).
    #[arg(long)]
    out: PathBuf,
    /// Write into the output folder even when it holds files that no stir run wrote there
    /// (outputs replace files of the same name; nothing else is touched).
    #[arg(long)]
    overwrite: bool,
}

/// `--out` names one of the shards (bad input, exit code 2).
#[derive(Debug, thiserror::Error)]
#[error(
    "command line: --out {out}: is the shard folder {shard}, which the merge reads; the merged \
     outputs would replace that shard's: choose another --out (e.g. the shards' parent/merged)"
)]
pub struct OutIsAShard {
    /// `--out` as given.
    out: String,
    /// The shard as given.
    shard: String,
}

/// `path` made absolute with symbolic links and `..` resolved, also when it does not exist yet
/// (its deepest existing ancestor is resolved, the rest appended).
fn resolved(path: &Path) -> PathBuf {
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut rest = Vec::new();
    let mut base = abs.as_path();
    loop {
        if let Ok(c) = std::fs::canonicalize(base) {
            return rest.iter().rev().fold(c, |p: PathBuf, n| p.join(n));
        }
        match (base.parent(), base.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_os_string());
                base = parent;
            }
            _ => return abs,
        }
    }
}

/// Refuse an `out` that names one of `shards` (compared as resolved paths, so `a/../b`,
/// `./b` and links to `b` are `b`).
fn check_out(out: &Path, shards: &[PathBuf]) -> Result<(), OutIsAShard> {
    let o = resolved(out);
    match shards.iter().find(|s| resolved(s) == o) {
        Some(s) => Err(OutIsAShard {
            out: out.display().to_string(),
            shard: s.display().to_string(),
        }),
        None => Ok(()),
    }
}

/// The merged journal: the run in one piece, so `--resume --out DIR` finds it done and the
/// merged folder can itself be merged or checked.
fn write_journal<T: serde::Serialize>(
    out: &OutputSet,
    header: &Header,
    entries: &[Entry<T>],
) -> Result<()> {
    let path = out.dir().join(JOURNAL_FILE);
    let mut j = JournalWriter::create(&path, header)?;
    for e in entries {
        j.append(e)?;
    }
    j.sync()?;
    Ok(())
}

/// `stir merge`.
pub fn cmd_merge(a: MergeArgs) -> Result<()> {
    // Everything is checked before the output folder is touched.
    check_out(&a.out, &a.shards)?;
    let merged = stir::ops::merge(&a.shards, true)?;
    let mut out = OutputSet::open_with(&a.out, a.overwrite)?;
    let stdout = std::io::stdout();
    let scene = match &merged {
        Merged::Msd(m) => {
            stir::engine::stage_msd_outputs(&m.scene, &m.result, &mut out)?;
            write_journal(&out, &m.header, &m.entries)?;
            writeln!(stdout.lock(), "{}", m.result.summary_text())?;
            &m.scene
        }
        Merged::Drr(m) => {
            let mut csv = stir::output::csv_of(&[DrrRow::new(&m.cfg, &m.result)])?;
            if let Some(u) = m.scene.units {
                csv = u.drr_csv(&[&m.result], &csv)?;
            }
            out.write("drr.csv", &csv)?;
            let toml = stir::scene::to_toml(&m.scene, env!("CARGO_PKG_VERSION"));
            out.write("scene.toml", toml.as_bytes())?;
            write_journal(&out, &m.header, &m.entries)?;
            writeln!(
                stdout.lock(),
                "{}",
                super::drr::drr_summary(&m.cfg, &m.result)
            )?;
            &m.scene
        }
    };
    let toml = stir::scene::to_toml(scene, env!("CARGO_PKG_VERSION"));
    out.commit(&manifest(&scene.name, scene.settings.seed, &toml))?;
    writeln!(
        stdout.lock(),
        "merged {} shards into {}",
        a.shards.len(),
        a.out.display()
    )?;
    Ok(())
}
