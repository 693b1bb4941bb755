//! `stir merge DIR_1 … DIR_N --out DIR`: the shards of one run into the outputs of the run in
//! one piece (see `stir::ops::merge`): event-engine shards (`stir run --shard`) or the fast
//! estimator's (`stir drr --shard`).

use std::io::Write;
use std::path::PathBuf;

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
    /// Output directory of the merged run.
    #[arg(long)]
    out: PathBuf,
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
    let merged = stir::ops::merge(&a.shards, true)?;
    let mut out = OutputSet::open(&a.out)?;
    let stdout = std::io::stdout();
    let scene = match &merged {
        Merged::Msd(m) => {
            let summaries = stir::measure::stage_outputs(&m.scene, &m.result, &mut out)?;
            write_journal(&out, &m.header, &m.entries)?;
            for summary in summaries {
                writeln!(stdout.lock(), "{summary}")?;
            }
            &m.scene
        }
        Merged::Drr(m) => {
            let csv = stir::output::csv_of(&[DrrRow::new(&m.cfg, &m.result)])?;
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
