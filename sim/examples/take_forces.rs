//! Measures what the planning robot's take detector sees: for the normal executions of a
//! scenario, the F/T change from its reading at the start of the approach (what the
//! detector tares on) while the spoon waits at the mouth with the lips open, while the
//! lips press, and after they let go; and how many holds end by the timeout.
//!
//! `cargo run --release --example take_forces -p feedlab-sim -- scenarios/quick-realistic.toml 60`

use feedlab_dataset::Phase;
use feedlab_sim::execution::{self, Observer, SampleView, TaskTiming};
use feedlab_sim::{Scenario, Scene, population};

/// Per execution: the largest change while waiting open, while pressing, after; whether
/// the robot backed out while the lips were closed (the upper lip's actuator pulls then).
#[derive(Default)]
struct Changes {
    tare: Option<[f64; 3]>,
    waiting_n: f64,
    pressing_n: f64,
    after_n: f64,
    pressed: bool,
    /// The lips were still closed on the spoon when it backed out.
    early: bool,
}

impl Observer for Changes {
    fn sample(&mut self, view: &SampleView<'_, '_>) {
        let s = view.sample;
        let ft = [s.signals[1], s.signals[2], s.signals[3]];
        let closed = view.data.ctrl()[view.ids.lip_actuators[0]] < 0.0;
        if s.phase != Phase::Approach {
            self.early |= s.phase == Phase::Retreat && closed;
            return;
        }
        let tare = *self.tare.get_or_insert(ft);
        let change = ft.iter().zip(tare).map(|(f, z)| (f - z).powi(2)).sum::<f64>().sqrt();
        self.pressed |= closed;
        let slot = match (closed, self.pressed) {
            (true, _) => &mut self.pressing_n,
            (false, false) => &mut self.waiting_n,
            (false, true) => &mut self.after_n,
        };
        *slot = slot.max(change);
        if std::env::var_os("TAKE_FORCES_TRACE").is_some() {
            let tip_mouth =
                (nalgebra::Vector3::from(view.data.site_xpos()[view.ids.spoon_tip]) - nalgebra::Vector3::from(view.true_mouth_m)).norm();
            println!(
                "{:.2} {:?} closed={closed} change={change:.3} ft=[{:.3} {:.3} {:.3}] tip_mouth={tip_mouth:.4}",
                s.time_s, s.phase, ft[0], ft[1], ft[2]
            );
        }
    }
}

fn quantiles(mut v: Vec<f64>) -> String {
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    format!("min {:.3}  p10 {:.3}  median {:.3}  p90 {:.3}  max {:.3}", q(0.0), q(0.1), q(0.5), q(0.9), q(1.0))
}

fn pearson(pairs: &[(f64, f64)]) -> f64 {
    let n = pairs.len() as f64;
    let (mx, my) = (pairs.iter().map(|p| p.0).sum::<f64>() / n, pairs.iter().map(|p| p.1).sum::<f64>() / n);
    let cov: f64 = pairs.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let (vx, vy): (f64, f64) = (pairs.iter().map(|p| (p.0 - mx).powi(2)).sum(), pairs.iter().map(|p| (p.1 - my).powi(2)).sum());
    cov / (vx * vy).sqrt()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let scenario = Scenario::load(args.get(1).map_or("scenarios/quick-realistic.toml", String::as_str).as_ref())?;
    let n: usize = args.get(2).map_or(Ok(60), |s| s.parse())?;
    let scene = Scene::for_scenario(&scenario)?;
    let timeout_s = scenario.file.realism.planning.dwell_timeout_s;
    let (mut waiting, mut pressing, mut after, mut holds, mut early, mut pairs) = (vec![], vec![], vec![], vec![], 0, vec![]);
    for spec in population::executions(&scenario).into_iter().filter(|s| s.anomaly.is_none()).take(n) {
        let mut changes = Changes::default();
        let e = execution::simulate_with(&scene, &spec, &TaskTiming::default(), Some(&mut changes))?;
        waiting.push(changes.waiting_n);
        if changes.pressed {
            pressing.push(changes.pressing_n);
            after.push(changes.after_n);
        }
        let b = &e.info.behaviour;
        if let (Some(h), Some(a), Some(k)) = (b.get("hold_s"), b.get("acceptance_s"), b.get("take_s")) {
            pairs.push((a + k, *h));
        }
        holds.extend(b.get("hold_s").copied());
        early += usize::from(changes.early);
    }
    println!("{} normal executions; F/T change from the approach's tare, N:", waiting.len());
    println!("  waiting, lips open: {}", quantiles(waiting));
    println!("  lips pressing ({}): {}", pressing.len(), quantiles(pressing));
    println!("  after the lips let go: {}", quantiles(after));
    let timed_out = holds.iter().filter(|&&h| h >= timeout_s).count();
    println!("holds: {}; ended by the {timeout_s} s timeout: {timed_out}", quantiles(holds));
    println!("backed out with the lips still closed on the spoon: {early}");
    println!("correlation of the hold with the take (acceptance + lips closed): {:.2}", pearson(&pairs));
    let in_time: Vec<(f64, f64)> = pairs.iter().copied().filter(|p| p.1 < timeout_s).collect();
    println!("  among the {} holds that did not time out: {:.2}", in_time.len(), pearson(&in_time));
    if std::env::var_os("TAKE_FORCES_PAIRS").is_some() {
        for (take, hold) in &pairs {
            println!("  take {take:.2} hold {hold:.2}");
        }
    }
    Ok(())
}
