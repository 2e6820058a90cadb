//! `feedlab folds`: the folds of a study as a Parquet file, for detectors that live
//! outside feedlab (see [`feedlab_dataset::folds_file`]); the data stays in the dataset.

use super::experiment::Prepared;
use crate::experiment::config::Experiment;
use crate::experiment::folds;
use anyhow::{Context, Result};
use feedlab_dataset::folds_file::Role;
use feedlab_dataset::store::Kind;
use std::path::Path;

pub fn run(file: &Path, out: &Path, jobs: usize) -> Result<()> {
    let exp = Experiment::load(file)?;
    if exp.transfer.is_some() {
        anyhow::bail!("{}: a cross-robot study's folds span two datasets, which a folds file does not describe yet", file.display());
    }
    let (rows, scored) = match exp.kind {
        Kind::Feeding => {
            let prepared = Prepared::read(&exp, jobs, true)?;
            (folds::fold_rows(&prepared.study(&exp))?, "the feeding window (phases approach and retreat) of every test execution")
        }
        Kind::Series => {
            let dataset =
                feedlab_dataset::series_store::read(&exp.dataset).with_context(|| format!("reading {}", exp.dataset.display()))?;
            (
                crate::experiment::series_study::fold_rows(&dataset),
                "every step of every test series; a step alarms where its margin (less its own threshold) is above 0",
            )
        }
    };
    feedlab_dataset::folds_file::write(out, &rows).with_context(|| format!("writing {}", out.display()))?;
    let folds = rows.iter().map(|r| r.fold + 1).max().unwrap_or(0);
    let cross_fits = rows.iter().filter(|r| r.calibrates.is_some()).map(|r| r.fold).collect::<std::collections::BTreeSet<_>>().len();
    let count = |role: Role| rows.iter().filter(|r| r.role == role).count();
    let kinds = if cross_fits > 0 {
        format!(": {} of the study and {cross_fits} cross-fits, whose test scores choose each study fold's c", folds as usize - cross_fits)
    } else {
        String::new()
    };
    println!(
        "folds: {} ({folds} folds{kinds}; {} train, {} pretrain and {} test rows); the data: {}; in every fold, fit on its `train` rows and score {scored}",
        out.display(),
        count(Role::Train),
        count(Role::Pretrain),
        count(Role::Test),
        exp.dataset.display()
    );
    Ok(())
}
