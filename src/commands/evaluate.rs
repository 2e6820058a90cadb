//! `feedlab evaluate`: an external detector's per-step margins (of a feeding study's
//! test executions, or of an imported dataset's test series) (`SCORES.parquet`, see
//! [`feedlab_dataset::external_scores`]) go through the study's protocol beside our
//! methods — the same alarm rule, threshold sweep, intervals and report, and a
//! results.json that `feedlab regress` gates.

use crate::experiment::config::Experiment;
use crate::experiment::folds::{self, Pooled};
use crate::experiment::results::MethodId;
use crate::recording::RecordArgs;
use anyhow::{Context, Result};
use feedlab_dataset::store::Kind;
use feedlab_detector::evaluation::CalibratedC;
use feedlab_detector::method::{Method, StepMargins};
use feedlab_detector::threshold::alarm_statistic;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// `NAME=SCORES.parquet` as given on the command line.
#[derive(Debug, Clone, PartialEq)]
pub struct ScoresArg {
    /// The method's name in the report.
    pub name: String,
    /// Its scores file.
    pub path: PathBuf,
}

impl std::str::FromStr for ScoresArg {
    type Err = String;

    fn from_str(text: &str) -> Result<ScoresArg, String> {
        let (name, path) = text.split_once('=').ok_or_else(|| format!("`{text}`: expected NAME=SCORES.parquet"))?;
        let name = name.trim();
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.')) {
            return Err(format!("`{name}`: a method name is letters, digits, `_`, `-` and `.`"));
        }
        if name.parse::<Method>().is_ok() {
            return Err(format!("`{name}` is the name of one of feedlab's methods: give the external one another name"));
        }
        if path.is_empty() {
            return Err(format!("`{text}`: no scores file after `=`"));
        }
        Ok(ScoresArg { name: name.to_string(), path: PathBuf::from(path) })
    }
}

/// An external method of a study: its name, scores file and the input whose table it
/// joins.
#[derive(Debug, Clone, PartialEq)]
pub struct External {
    /// Its name in the report.
    pub name: String,
    /// Its scores file.
    pub path: PathBuf,
    /// The input label it is reported under.
    pub input: String,
}

/// The outcomes of every external method, pooled as the study pools ours: test
/// executions fold by fold. Each fold's c is chosen as for our methods, across people:
/// on the pooled statistics of the fold's cross-fit folds (the scores of the training
/// people's normal executions by the detector fitted without them). A detector that gave
/// its own threshold is reported at it too, beside (as the LSTM-VAE's within-people c).
pub fn pooled(external: &[External], study: &folds::Study) -> Result<Pooled> {
    let mut pooled = Pooled::new();
    if external.is_empty() {
        return Ok(pooled);
    }
    let expected = folds::expected_steps(study)?;
    let order = folds::test_order(study.set)?;
    let participants = folds::participants(study.set)?;
    let calibrating = study.calibrating;
    for x in external {
        let scores = feedlab_dataset::external_scores::read(&x.path, &expected).with_context(|| format!("the scores of `{}`", x.name))?;
        let mut pools: BTreeMap<u32, Vec<f64>> = BTreeMap::new();
        for ((fold, _), margin) in &scores.margins {
            if let Some(of) = expected.calibrates.get(fold) {
                pools.entry(*of).or_default().push(alarm_statistic(margin, calibrating.min_alarm_steps));
            }
        }
        let cross_fitted: BTreeMap<u32, CalibratedC> =
            pools.iter().map(|(fold, pool)| (*fold, CalibratedC::from_pool(pool, calibrating.target_false_alarm_rate))).collect();
        let own = scores.own_threshold.then_some(CalibratedC::given(0.0, calibrating.target_false_alarm_rate));
        let mut margins = Vec::with_capacity(order.len());
        let mut calibrated = Vec::with_capacity(order.len());
        for e in &order {
            let id = e.info.execution_id;
            let fold = u32::try_from(
                participants
                    .binary_search(&e.info.participant_id)
                    .map_err(|_| anyhow::anyhow!("participant {} has no fold", e.info.participant_id))?,
            )?;
            let (Some(times), Some(margin)) = (expected.executions.get(&(fold, id)), scores.margins.get(&(fold, id))) else {
                anyhow::bail!("execution {id} lost its scores (a bug: the reader checked every execution)");
            };
            margins.push(StepMargins { execution_id: id, time_s: times.clone(), margin: margin.clone() });
            calibrated.push(cross_fitted.get(&fold).copied());
        }
        let mut outcomes = folds::outcomes(order.iter().copied(), margins);
        outcomes.iter_mut().zip(calibrated).for_each(|(o, c)| (o.calibrated, o.within) = (c, own));
        pooled.insert((x.input.clone(), MethodId::External(x.name.clone())), (outcomes, 0.0));
    }
    Ok(pooled)
}

/// The external methods of `scores`, checked: distinct names, under `input` (default
/// the study's first input).
fn externals(exp: &Experiment, scores: &[ScoresArg], input: Option<&str>) -> Result<Vec<External>> {
    let labels: Vec<&str> = match exp.kind {
        Kind::Feeding => exp.inputs.iter().map(|i| i.label.as_str()).collect(),
        Kind::Series => exp.file.inputs.iter().map(String::as_str).collect(),
    };
    let input = match input {
        Some(label) if labels.contains(&label) => label.to_string(),
        Some(label) => anyhow::bail!("--input {label}: the study's inputs are {}", labels.join(", ")),
        None => labels.first().map(|l| l.to_string()).context("the study has no inputs")?,
    };
    let mut out: Vec<External> = Vec::new();
    for s in scores {
        if out.iter().any(|x| x.name == s.name) {
            anyhow::bail!("--scores names `{}` twice", s.name);
        }
        out.push(External { name: s.name.clone(), path: s.path.clone(), input: input.clone() });
    }
    Ok(out)
}

pub fn run(file: &Path, scores: &[ScoresArg], input: Option<&str>, out: Option<&Path>, jobs: usize, record: &RecordArgs) -> Result<()> {
    let exp = Experiment::load(file)?;
    let external = externals(&exp, scores, input)?;
    let out = exp.out_dir(out);
    if exp.kind == Kind::Series {
        return super::experiment::run_series(&exp, &out, jobs, record, &external);
    }
    let (results, out) = super::experiment::run_feeding(&exp, &out, jobs, record, &external)?;
    print!("{}", crate::experiment::report::markdown(&results));
    println!("\nresults: {} (table.md, results.csv, results.json, roc_*.png, thresholds_*.png)", out.display());
    Ok(())
}
