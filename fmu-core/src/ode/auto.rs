//! The run-time choice of `solver = 0` (auto) for models with [`AutoSolver::CheaperOfKn32AndDopri5`]:
//! after every communication step, whichever of Kutta–Nyström 3(2) and Dormand–Prince 5(4) cost
//! fewer evaluations at new coordinates per simulated second.
//!
//! [`AutoSolver::CheaperOfKn32AndDopri5`]: crate::model::AutoSolver::CheaperOfKn32AndDopri5

use crate::ode::{AdaptiveStepper, DOPRI5, KN32};

/// The run-time choice of `solver = 0` (auto) between Kutta–Nyström 3(2) and
/// Dormand–Prince 5(4) for rtol ≥ 1e-7, made after every communication step from what the step
/// cost.
///
/// The cost of a method is the evaluations at new coordinates (kinematics, M and its
/// factorization in PassiveExo5: the costly part of an evaluation, which its cache reuses) per simulated second of its last
/// communication step, counted as the internal steps it took (accepted and rejected) times the
/// stages per step that move the coordinates: two for Kutta–Nyström 3(2) (its first stage reuses
/// the coordinates of the last), six for Dormand–Prince 5(4). Evaluations that reuse the
/// coordinates (new inputs, new velocities) cost a fifth to two fifths of one and are not
/// counted; counting every evaluation alike would make Dormand–Prince look cheaper than it runs.
/// The count comes from the stepper's statistics, which are part of the saved state, not from the
/// cache, which is not: a restored instance, or one whose importer reads output derivatives
/// between steps (which evaluates elsewhere), decides exactly as an uninterrupted one.
///
/// The policy switches when the other method's last known cost is more than 10 % lower (the cost
/// of the method in use is always fresh, so a rise of it is seen at once), tries the other method
/// once two steps after a switch if its cost is still unknown, and probes it again after
/// [`AutoPolicy::PROBE_EVERY`] steps, since the dynamics change. A probe that finds the other
/// method dearer (the first one included) doubles the interval to the next, up to
/// [`AutoPolicy::PROBE_MAX`]; any switch that sticks brings it back to 64. So a choice that
/// became wrong while the other method was not in use is found within 512 steps, and probing a
/// settled choice costs one step in 512 (on the 360 steps of the reference phase: steps 3 and
/// 132). Switching keeps the
/// state and the FSAL stage; each method keeps its own proposed step size. Deterministic, and
/// part of the saved FMU state, so a restored instance continues bit-identically.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutoPolicy {
    /// Proposed step of the method not in use (0: unknown).
    other_h: f64,
    /// Last measured cost, evaluations at new coordinates per simulated second (steps times
    /// [`AutoPolicy::MOVING_STAGES`]): [KN32, DOPRI5] (0: unknown).
    rate: [f64; 2],
    /// Communication steps since the last switch.
    since_switch: u32,
    /// Steps from a switch to the next probe of the other method.
    probe_every: u32,
    /// The last switch was a probe, and this method has not been measured since.
    probing: bool,
}

impl AutoPolicy {
    /// Steps from a switch to the first probe of the method not in use.
    pub const PROBE_EVERY: u32 = 64;
    /// The longest interval between probes.
    pub const PROBE_MAX: u32 = 512;

    /// The policy at the start of a run: nothing measured, the base probe interval.
    pub fn new() -> Self {
        AutoPolicy {
            other_h: 0.0,
            rate: [0.0; 2],
            since_switch: 0,
            probe_every: Self::PROBE_EVERY,
            probing: false,
        }
    }

    /// Stages per step at new coordinates of the two methods, [KN32, DOPRI5].
    const MOVING_STAGES: [u64; 2] = [2, 6];

    /// After a successful communication step of length `dt` that took `steps` internal steps
    /// (accepted and rejected).
    /// Measures the method in use and may switch `st` to the other.
    pub fn after_step<const N: usize>(&mut self, st: &mut AdaptiveStepper<N>, steps: u64, dt: f64) {
        if !(dt > 0.0) {
            return;
        }
        let cur = if std::ptr::eq(st.method(), &KN32) {
            0
        } else {
            1
        };
        let other = 1 - cur;
        self.rate[cur] = (steps * Self::MOVING_STAGES[cur]) as f64 / dt;
        self.since_switch += 1;
        let probed = std::mem::take(&mut self.probing);
        let cheaper = self.rate[other] > 0.0 && self.rate[other] < 0.9 * self.rate[cur];
        let untried = self.rate[other] == 0.0 && self.since_switch >= 2;
        let probe = untried || self.since_switch >= self.probe_every;
        if cheaper {
            // Straight back from a probe: the other method is still the cheaper one, probe it
            // less often. Otherwise the dynamics changed: probe at the base rate again.
            self.probe_every = if probed {
                (2 * self.probe_every).min(Self::PROBE_MAX)
            } else {
                Self::PROBE_EVERY
            };
        } else if probed {
            // The probed method is no dearer than the one it replaced: it stays.
            self.probe_every = Self::PROBE_EVERY;
        }
        if cheaper || probe {
            self.probing = !cheaper;
            let tab = if other == 0 { &KN32 } else { &DOPRI5 };
            self.other_h = st.switch_method(tab, self.other_h);
            self.since_switch = 0;
        }
    }

    /// Words [`AutoPolicy::save`] writes: a presence flag and six.
    pub const WORDS: usize = 7;

    /// Appends [`AutoPolicy::WORDS`] words.
    pub fn save(&self, out: &mut Vec<f64>) {
        out.extend([
            1.0,
            self.other_h,
            self.rate[0],
            self.rate[1],
            self.since_switch as f64,
            self.probe_every as f64,
            if self.probing { 1.0 } else { 0.0 },
        ]);
    }

    /// The policy saved by [`AutoPolicy::save`], or None for a flag of 0.
    pub fn restore(w: &[f64]) -> Option<Self> {
        (w[0] != 0.0).then_some(AutoPolicy {
            other_h: w[1],
            rate: [w[2], w[3]],
            since_switch: w[4] as u32,
            probe_every: (w[5] as u32).clamp(1, Self::PROBE_MAX),
            probing: w[6] != 0.0,
        })
    }
}

impl Default for AutoPolicy {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::AdaptiveSettings;

    /// Which method auto runs at each of `n` communication steps of 1 ms when a step of
    /// Kutta–Nyström costs `kn` internal steps and one of Dormand–Prince `dopri` (true: KN32).
    fn auto_choices(n: usize, kn: impl Fn(usize) -> u64, dopri: u64) -> Vec<bool> {
        let mut st = AdaptiveStepper::new(
            &KN32,
            AdaptiveSettings::default(),
            &[1.0; _],
            0.0,
            nalgebra::SVector::<f64, 22>::zeros(),
        )
        .unwrap();
        let mut policy = AutoPolicy::new();
        (0..n)
            .map(|k| {
                let on_kn = std::ptr::eq(st.method(), &KN32);
                policy.after_step(&mut st, if on_kn { kn(k) } else { dopri }, 1e-3);
                on_kn
            })
            .collect()
    }

    #[test]
    fn auto_probes_a_dearer_method_less_and_less_often_and_follows_a_change_at_once() {
        // KN32 one step per communication step (2 costly stages), Dormand-Prince one (6).
        let runs = auto_choices(3000, |_| 1, 1);
        let probes: Vec<usize> = (0..runs.len()).filter(|&k| !runs[k]).collect();
        // The untried method after two steps; each probe finds it dearer, so the next comes
        // after 128, 256, then 512 steps (plus the probe step itself), and every 512 from then on.
        let gaps: Vec<usize> = probes.windows(2).map(|w| w[1] - w[0]).collect();
        assert_eq!(probes[0], 2, "{probes:?}");
        assert_eq!(&gaps[..5], &[129, 257, 513, 513, 513], "{probes:?}");
        // Once KN32 needs four steps per communication step (8 costly stages against 6), auto
        // leaves it at the next step and stays on Dormand-Prince, probing KN32 again after 64
        // steps, then 128, 256.
        let runs = auto_choices(1500, |k| if k < 1000 { 1 } else { 4 }, 1);
        assert!(runs[1000] && !runs[1001], "switches right after the change");
        let back: Vec<usize> = (1001..1500).filter(|&k| runs[k]).collect();
        assert_eq!(back, [1001 + 64, 1001 + 64 + 129, 1001 + 64 + 129 + 257]);
    }
}
