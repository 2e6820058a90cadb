//! An experiment's results in Rerun: the table as a document, each method's ROC curve
//! as a series of true-positive rate over a false-positive-rate timeline, and an entity
//! per execution that failed at the operating point (a missed anomaly or a false alarm)
//! with its margins and its signals, to jump to.

use super::execution::{self as rec_execution, TIMELINE};
use crate::experiment::folds::Pooled;
use crate::experiment::report::markdown;
use crate::experiment::results::Results;
use anyhow::Result;
use feedlab_dataset::Execution;
use feedlab_detector::evaluation::failure;
use rerun::RecordingStream;
use std::collections::{BTreeMap, BTreeSet};

/// The timeline ROC curves are drawn along: false-positive rate in permille.
pub const FPR_TIMELINE: &str = "false_positive_rate_permille";

/// Logs `results`, and the failures among `pooled` outcomes of `executions`.
pub fn log(stream: &RecordingStream, results: &Results, pooled: &Pooled, executions: &[Execution]) -> Result<()> {
    stream.log_static("results/table", &rerun::TextDocument::from_markdown(markdown(results)))?;
    let min_steps = results.config.evaluation.min_alarm_steps;
    let by_id: BTreeMap<u32, &Execution> = executions.iter().map(|e| (e.info.execution_id, e)).collect();
    let mut failed: BTreeSet<u32> = BTreeSet::new();
    for row in &results.rows {
        let base = format!("results/{}/roc/{}", row.input, row.method.name());
        stream.log_static(
            base.as_str(),
            &rerun::SeriesLines::new().with_names([format!("{} (AUC {:.3})", row.method.title(), row.summary.auc)]),
        )?;
        for p in &row.summary.roc {
            stream.set_time_sequence(FPR_TIMELINE, (p.fpr * 1000.0).round() as i64);
            stream.log(base.as_str(), &rerun::Scalars::new([p.tpr]))?;
        }
        stream.reset_time();
        let (Some(c), Some((outcomes, _))) = (row.summary.operating_c, pooled.get(&(row.input.clone(), row.method.clone()))) else {
            continue;
        };
        for o in outcomes {
            let Some(kind) = failure(o, c, min_steps) else { continue };
            let id = o.margins.execution_id;
            failed.insert(id);
            let entity = format!("failures/{}/{}/{id:04}", row.input, row.method.name());
            let label = o.anomaly_type.as_deref().unwrap_or("normal");
            stream.log_static(
                format!("{entity}/summary"),
                &rerun::TextDocument::from_markdown(format!(
                    "**{kind}**: execution {id} ({label}, participant {}), {} on {} at c = {c:.3} (the {:.0}% false-positive operating point). \
                     Its signals are under `executions/{id:04}`; `feedlab view DATASET --execution {id}` re-simulates its 3D scene.",
                    o.participant_id,
                    row.method.title(),
                    row.input,
                    results.config.evaluation.delay_at_fpr * 100.0
                )),
            )?;
            for (t, m) in o.margins.time_s.iter().zip(&o.margins.margin) {
                stream.set_duration_secs(TIMELINE, *t);
                stream.log(format!("{entity}/margin"), &rerun::Scalars::new([*m]))?;
                stream.log(format!("{entity}/c"), &rerun::Scalars::new([c]))?;
            }
            stream.reset_time();
        }
    }
    for id in failed {
        if let Some(e) = by_id.get(&id) {
            rec_execution::log(stream, e)?;
        }
    }
    Ok(())
}

/// The layout: the table beside one ROC plot per input, on the ROC's timeline (the
/// viewer would otherwise open on the failures' time, where the ROC plots are empty).
pub fn blueprint(inputs: &[String]) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{Blueprint, Horizontal, Tabs, TextDocumentView, TimePanel, TimeSeriesView};
    let rocs: Vec<rerun::blueprint::ContainerLike> =
        inputs.iter().map(|i| TimeSeriesView::new(format!("ROC {i}")).with_origin(format!("results/{i}/roc")).into()).collect();
    Blueprint::new(Horizontal::new([TextDocumentView::new("results").with_origin("results/table").into(), Tabs::new(rocs).into()]))
        .with_time_panel(TimePanel::new().with_timeline(FPR_TIMELINE))
}
