//! `stir merge DIR_1 … DIR_N --out DIR`: the shards of one run into the outputs of the run in
//! one piece (see `stir::ops::merge`): `stir run --shard` (its realizations and its estimates'
//! blocks), `stir drr`, `stir split`, `stir scan` and `stir pdf` with `--shard`.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;

use stir::ops::journal::{Entry, Header, JournalWriter};
use stir::ops::Merged;
use stir::output::{manifest, OutputSet};

/// `stir merge`.
#[derive(Args)]
pub struct MergeArgs {
    /// The output folders of `stir run SCENE --shard I/N` (or `stir drr`, `split`, `scan`,
    /// `pdf … --shard I/N`), one per shard, in any order.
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

impl stir::Classify for OutIsAShard {
    fn class(&self) -> stir::ErrorClass {
        stir::ErrorClass::BadInput
    }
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

/// The merged journal `file`: the run in one piece, so `--resume --out DIR` finds it done and
/// the merged folder can itself be merged or checked.
fn write_journal<T: serde::Serialize>(
    out: &OutputSet,
    file: &str,
    header: &Header,
    entries: &[Entry<T>],
) -> Result<()> {
    let path = out.dir().join(file);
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
    let mut scene = None;
    let mut msd = false;
    for (file, m) in &merged {
        scene.get_or_insert_with(|| scene_of(m).clone());
        msd |= matches!(m, Merged::Msd(_));
        stage(&mut out, file, m)?;
    }
    let Some(scene) = scene else {
        anyhow::bail!("stir merge: nothing merged");
    };
    let toml = stir::scene::to_toml(&scene, env!("CARGO_PKG_VERSION"));
    if !msd {
        // The event engine's outputs hold it already (with the seed and threads run).
        out.write("scene.toml", toml.as_bytes())?;
    }
    out.commit(&manifest(&scene.name, scene.settings.seed, &toml))?;
    writeln!(
        std::io::stdout().lock(),
        "merged {} shards into {}",
        a.shards.len(),
        a.out.display()
    )?;
    Ok(())
}

/// The scene a merge ran.
fn scene_of(m: &Merged) -> &stir::scene::Scene {
    match m {
        Merged::Msd(m) => &m.scene,
        Merged::Drr(m) => &m.scene,
        Merged::Split(m) => &m.scene,
        Merged::Scan(m) => &m.scene,
        Merged::Pdf(m) => &m.scene,
    }
}

/// Stage what the journal `file` merged into, as the run in one piece stages it, with the
/// merged journal; its summary on standard output.
fn stage(out: &mut OutputSet, file: &str, m: &Merged) -> Result<()> {
    let stdout = std::io::stdout();
    match m {
        Merged::Msd(m) => {
            let summaries = stir::measure::stage_outputs(&m.scene, &m.result, out)?;
            write_journal(out, file, &m.header, &m.entries)?;
            for summary in summaries {
                writeln!(stdout.lock(), "{summary}")?;
            }
        }
        Merged::Drr(m) => {
            let lines = stir::measure::drr_out::stage_drr(&m.scene, &m.cfg, &m.result, out)?;
            write_journal(out, file, &m.header, &m.entries)?;
            for line in lines {
                writeln!(stdout.lock(), "{line}")?;
            }
        }
        Merged::Split(m) => {
            stir::measure::split_out::stage_splits(&m.scene, &m.configs, &m.results, out)?;
            write_journal(out, file, &m.header, &m.entries)?;
            match (&m.configs[..], &m.results[..]) {
                ([c], [r]) if m.scene.measures.split.is_none() => {
                    writeln!(
                        stdout.lock(),
                        "{}",
                        stir::measure::split_out::split_summary(c, r)
                    )?;
                }
                _ => {
                    let lines = stir::measure::split_out::sweep_lines(
                        &m.configs,
                        &m.results,
                        m.scene.units,
                    );
                    for line in lines {
                        writeln!(stdout.lock(), "{line}")?;
                    }
                }
            }
        }
        Merged::Scan(m) => {
            stir::measure::drr_out::stage_scan(out, &m.sweep, &m.results)?;
            write_journal(out, file, &m.header, &m.entries)?;
            for line in stir::measure::drr_out::sweep_lines(&m.results) {
                writeln!(stdout.lock(), "{line}")?;
            }
        }
        Merged::Pdf(m) => {
            let near = m.prediction.times.iter().any(|t| t.near_field());
            super::pdf::stage_prediction(out, &m.prediction, near)?;
            write_journal(out, file, &m.header, &m.entries)?;
            writeln!(
                stdout.lock(),
                "merged the prediction at {} times",
                m.prediction.times.len()
            )?;
        }
    }
    Ok(())
}
