//! A 13th anomaly type without editing `sim/src`: the spoon slips in the robot's grip and
//! its bowl sags (a downward push on the utensil's head, ramped in and out), which the F/T
//! shows. Registered, then named by a scenario (`sim/examples/custom_anomaly.toml`).
//!
//! `cargo run --release --example custom_anomaly -p feedlab-sim`

use feedlab_sim::anomaly::{self, Anomaly, AnomalyRanges, AnomalyType, DrawContext, Moment, WorldEdit};
use feedlab_sim::population::{self, ExecutionSpec};
use feedlab_sim::{Scenario, Scene, execution};
use rand_chacha::ChaCha8Rng;

/// The type: its name, ranges and draw.
struct SpoonSlip;

/// One drawn slip.
struct Slip {
    sag_n: f64,
}

impl AnomalyType for SpoonSlip {
    fn name(&self) -> &'static str {
        "spoon_slip"
    }
    fn magnitude_meaning(&self) -> &'static str {
        "sag_n"
    }
    fn gross_ranges(&self) -> AnomalyRanges {
        // Onset 0.5–4 s into the approach, 0.5–2 s long, a sag of 0.3–1 N.
        AnomalyRanges::of([0.5, 4.0], [0.5, 2.0], [0.3, 1.0])
    }
    fn graded_magnitude_lo(&self) -> f64 {
        0.05
    }
    fn draw(&self, magnitude: f64, _at: &DrawContext, _rng: &mut ChaCha8Rng) -> Box<dyn Anomaly> {
        Box::new(Slip { sag_n: magnitude })
    }
}

impl Anomaly for Slip {
    /// Pushes the bowl down, on top of the food's own forces.
    fn forces(&mut self, now: Moment, world: &mut WorldEdit<'_, '_>) {
        let e = now.envelope(0.2);
        world.data.xfrc_applied_mut()[world.ids.utensil_head_body][2] -= self.sag_n * e;
    }
}

static SPOON_SLIP: SpoonSlip = SpoonSlip;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    anomaly::register(&SPOON_SLIP)?;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/custom_anomaly.toml");
    let scenario = Scenario::load(&path)?;
    let scene = Scene::for_scenario(&scenario)?;
    for spec in population::executions(&scenario).into_iter().filter(|s| s.anomaly.is_some()) {
        let with = execution::simulate(&scene, &spec)?;
        let without = execution::simulate(&scene, &ExecutionSpec { anomaly: None, ..spec.clone() })?;
        let onset_s = with.label.onset_s.unwrap_or(0.0);
        // The largest F/T difference the anomaly makes, before its onset (none) and after.
        let diff = |after: bool| {
            let pairs = with.samples.iter().zip(&without.samples).filter(|(a, _)| (a.time_s >= onset_s) == after);
            pairs.flat_map(|(a, b)| (1..4).map(move |c| (a.signals[c] - b.signals[c]).abs())).fold(0.0, f64::max)
        };
        let kind = with.label.anomaly_type.as_deref().unwrap_or("");
        println!(
            "execution {}: {kind} at {onset_s:.2} s {:?}; F/T differs by {:.3} N before, {:.3} N after",
            spec.execution_id,
            with.label.params,
            diff(false),
            diff(true)
        );
    }
    Ok(())
}
