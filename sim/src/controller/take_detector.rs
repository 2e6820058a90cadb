//! Notices that the person has taken the food, from the spoon's F/T alone: the lips
//! press on the spoon (a change of 0.3–1.2 N from the free spoon, held while the lips are
//! closed) and let go. The spoonful's own weight (0.04–0.12 N) is at or below one count of
//! the sensor's Fz, so its leaving is not what the robot watches for; and the spoon's
//! arrival at the lips is a spike of several newtons lasting 0.1–0.2 s, which a median
//! and a shortest press tell apart from a take. Measured with
//! `cargo run --release --example take_forces -p feedlab-sim` (docs/src/realism.md).

use std::collections::VecDeque;

/// Change from the tare that counts as the lips pressing, N.
pub const PRESS_N: f64 = 0.3;
/// Shortest press that counts as a take, s (the spoon's arrival at the lips is shorter).
pub const PRESS_S: f64 = 0.25;
/// Change from the tare under which the press has ended, N (the free spoon reads
/// 0.06–0.13 N from its tare once its food is gone, F/T quantisation included).
pub const RELEASE_N: f64 = 0.2;
/// Share of the press's peak under which the press has ended, where the face rests on
/// the spoon with more than [`RELEASE_N`].
pub const RELEASE_SHARE: f64 = 0.0;
/// The detector's rate, Hz: the robot's logger rate, twice the F/T's.
const SAMPLE_HZ: f64 = 20.0;
/// Readings the median is taken over (0.25 s).
const MEDIAN_OF: usize = 5;

/// What the detector has concluded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Take {
    /// Nothing yet, or the lips are still pressing.
    Waiting,
    /// A press came and went: the food is taken.
    Taken,
}

/// A take detector tared on one reading of the F/T.
#[derive(Debug, Clone)]
pub struct TakeDetector {
    tare_n: [f64; 3],
    next_sample_s: f64,
    recent_n: VecDeque<f64>,
    pressing_since_s: Option<f64>,
    pressed: bool,
    peak_n: f64,
}

impl TakeDetector {
    /// A detector whose zero is the reading `tare_n`, N (the spoon free, with its food).
    pub fn tared(tare_n: [f64; 3]) -> Self {
        TakeDetector {
            tare_n,
            next_sample_s: f64::NEG_INFINITY,
            recent_n: VecDeque::new(),
            pressing_since_s: None,
            pressed: false,
            peak_n: 0.0,
        }
    }

    /// Takes in the reading `ft_n` at `t_s` (called as often as the caller likes; it
    /// samples at its own rate).
    pub fn update(&mut self, t_s: f64, ft_n: [f64; 3]) -> Take {
        if t_s < self.next_sample_s {
            return Take::Waiting;
        }
        self.next_sample_s = t_s + 1.0 / SAMPLE_HZ;
        let change_n = ft_n.iter().zip(self.tare_n).map(|(f, z)| (f - z).powi(2)).sum::<f64>().sqrt();
        self.recent_n.push_back(change_n);
        if self.recent_n.len() > MEDIAN_OF {
            self.recent_n.pop_front();
        }
        let mut sorted: Vec<f64> = self.recent_n.iter().copied().collect();
        sorted.sort_by(f64::total_cmp);
        let median_n = sorted[sorted.len() / 2];
        if median_n >= PRESS_N {
            let since = *self.pressing_since_s.get_or_insert(t_s);
            self.pressed |= t_s - since >= PRESS_S;
            self.peak_n = self.peak_n.max(median_n);
        } else {
            self.pressing_since_s = None;
        }
        // Let go: back near the tare, or (the face still resting on the spoon) well below
        // the press.
        let released = median_n < RELEASE_N.max(RELEASE_SHARE * self.peak_n);
        if self.pressed && released { Take::Taken } else { Take::Waiting }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(readings: impl Fn(f64) -> [f64; 3]) -> Option<f64> {
        let mut d = TakeDetector::tared(readings(0.0));
        (0..4000).map(|k| k as f64 * 0.002).find(|&t| d.update(t, readings(t)) == Take::Taken)
    }

    #[test]
    fn a_press_that_ends_is_a_take_and_a_spike_a_weight_or_a_lasting_press_is_not() {
        // A 1 N press from 1 s to 2 s: taken a few readings after it ends.
        let press = |t: f64| {
            if (1.0..2.0).contains(&t) { [0.2, 0.0, -1.0] } else { [0.2, 0.0, 0.0] }
        };
        let at = run(press).expect("a take");
        assert!((2.0..2.2).contains(&at), "taken at {at}");
        // The spoon's arrival: 7 N for 0.2 s, then nothing.
        assert_eq!(run(|t| if (1.0..1.2).contains(&t) { [7.0, 1.0, 0.0] } else { [0.0; 3] }), None);
        // Only the weight of a spoonful leaving (0.1 N): no take.
        assert_eq!(run(|t| if t > 1.0 { [0.0, 0.0, 0.1] } else { [0.0; 3] }), None);
        // A press that never ends: no take.
        assert_eq!(run(|t| if t > 1.0 { [0.0, 0.0, -1.0] } else { [0.0; 3] }), None);
        // A dead sensor: no take.
        assert_eq!(run(|_| [0.0; 3]), None);
    }
}
