//! Event location in co-simulation, on the bouncing ball: impact times against closed form,
//! several impacts in one communication step, an impact on a communication point, chattering
//! and Zeno sequences bounded, FMU-state save and restore bit for bit, the energy balance.

use super::*;
use crate::driver::MAX_EVENTS_PER_STEP;
use crate::error::IntegratorError;
use crate::model::AutoSolver;
use crate::sim::Simulation;

/// Start values with the parameters and solver code `solver` edited by `edit`.
fn values(solver: f64, edit: impl Fn(&mut [f64])) -> Vec<f64> {
    let mut v = info().start_values();
    v[vr::SOLVERS.solver] = solver;
    edit(&mut v);
    v
}

/// The impact times and rebound speeds of a ball dropped from rest at height `h0`.
fn impacts(g: f64, e: f64, h0: f64, n: usize) -> Vec<(f64, f64)> {
    let mut t = (2.0 * h0 / g).sqrt();
    let mut v = e * g * t;
    let mut out = vec![(t, v)];
    for _ in 1..n {
        t += 2.0 * v / g;
        v *= e;
        out.push((t, v));
    }
    out
}

/// The solvers: auto (Bogacki–Shampine 3(2) at rtol 1e-6), Dormand–Prince 5(4), RK4 and TR-BDF2.
const SOLVERS: [f64; 4] = [0.0, 1.0, 3.0, 6.0];

#[test]
fn located_impacts_match_the_closed_form_to_1e_9_s_with_every_solver() {
    let p = Params::default();
    let exact = impacts(p.g, p.e, 1.0, 6);
    for solver in SOLVERS {
        let mut v = values(solver, |_| {});
        let mut sim = BouncingBallSim::new();
        sim.initialize(&mut v, 0.0, None).unwrap();
        let mut seen = 0;
        for k in 1..=300 {
            sim.do_step(&mut v, k as f64 / 100.0, &[]).unwrap();
            let n = v[vr::IMPACTS as usize] as usize;
            assert!(n <= seen + 1, "two impacts in one 10 ms step");
            if n > seen {
                let t = v[vr::T_IMPACT as usize];
                let (te, _) = exact[n - 1];
                assert!(
                    (t - te).abs() < 1e-9,
                    "solver {solver}: impact {n} at {t}, not {te}"
                );
                seen = n;
            }
        }
        assert_eq!(seen, 6, "solver {solver}: impacts by 3 s");
    }
}

#[test]
fn several_impacts_in_one_communication_step_are_each_located() {
    let p = Params::default();
    let exact = impacts(p.g, p.e, 1.0, 6);
    for solver in SOLVERS {
        let mut v = values(solver, |_| {});
        let mut sim = BouncingBallSim::new();
        sim.initialize(&mut v, 0.0, None).unwrap();
        // One step of 2 s: three impacts (at 0.45, 1.17 and 1.75 s), then three more (2.21, 2.58
        // and 2.88 s) in a step of 1 s.
        sim.do_step(&mut v, 2.0, &[]).unwrap();
        let n = v[vr::IMPACTS as usize] as usize;
        assert_eq!(n, 3, "solver {solver}");
        let (tn, vn) = exact[n - 1];
        assert!(
            (v[vr::T_IMPACT as usize] - tn).abs() < 1e-9,
            "solver {solver}"
        );
        // The state at the end of the step, from the last impact on.
        let s = 2.0 - tn;
        let h = vn * s - 0.5 * p.g * s * s;
        assert!(
            (v[vr::H as usize] - h).abs() < 1e-8,
            "solver {solver}: {} against {h}",
            v[vr::H as usize]
        );
        sim.do_step(&mut v, 3.0, &[]).unwrap();
        assert_eq!(v[vr::IMPACTS as usize], 6.0, "solver {solver}");
        assert!(
            (v[vr::T_IMPACT as usize] - exact[5].0).abs() < 1e-9,
            "solver {solver}"
        );
    }
}

#[test]
fn an_impact_on_a_communication_point_is_handled_once() {
    // g = 8 m/s² and h0 = 1 m: the impact is at 0.5 s exactly, the end of the 50th step.
    for solver in SOLVERS {
        let mut v = values(solver, |v| v[vr::G as usize] = 8.0);
        let mut sim = BouncingBallSim::new();
        sim.initialize(&mut v, 0.0, None).unwrap();
        let mut when = None;
        for k in 1..=120 {
            sim.do_step(&mut v, k as f64 / 100.0, &[]).unwrap();
            if v[vr::IMPACTS as usize] == 1.0 && when.is_none() {
                when = Some(k);
            }
        }
        // The next impact is 2 · 0.8 · 4 / 8 = 0.8 s later, at 1.3 s.
        assert_eq!(v[vr::IMPACTS as usize], 1.0, "solver {solver}");
        assert!(matches!(when, Some(50 | 51)), "solver {solver}: {when:?}");
        let t = v[vr::T_IMPACT as usize];
        assert!((t - 0.5).abs() <= 1e-10, "solver {solver}: {t}");
        // The rebound speed, 0.8 · 4 m/s, minus what gravity took since.
        let rebound = v[vr::V as usize] + 8.0 * (1.2 - t);
        assert!((rebound - 3.2).abs() < 1e-9, "solver {solver}: {rebound}");
    }
}

#[test]
fn an_indicator_exactly_zero_at_the_start_does_not_trigger() {
    // Thrown up from the ground: h = 0 at the start is not an impact; the first one is after
    // the flight time 2 v0 / g.
    let mut v = values(1.0, |v| {
        v[vr::H as usize] = 0.0;
        v[vr::V as usize] = 2.0;
    });
    let mut sim = BouncingBallSim::new();
    sim.initialize(&mut v, 0.0, None).unwrap();
    for k in 1..=50 {
        sim.do_step(&mut v, k as f64 / 100.0, &[]).unwrap();
    }
    assert_eq!(v[vr::IMPACTS as usize], 1.0);
    let t = v[vr::T_IMPACT as usize];
    assert!((t - 4.0 / 9.81).abs() < 1e-9, "{t}");
}

/// Runs 10 ms steps to `stop`, returning the first error, with the largest number of impacts
/// in one step.
fn run(
    v: &mut [f64],
    sim: &mut BouncingBallSim,
    stop: usize,
) -> (Result<(), IntegratorError>, usize) {
    let mut most = 0;
    for k in 1..=stop {
        let before = v[vr::IMPACTS as usize];
        let r = sim.do_step(v, k as f64 / 100.0, &[]);
        most = most.max((v[vr::IMPACTS as usize] - before) as usize);
        if r.is_err() {
            return (r, most);
        }
    }
    (Ok(()), most)
}

#[test]
fn a_zeno_sequence_without_disarming_stalls_without_hanging() {
    // No disarming (t_min = 0) and a small restitution: impacts accumulate geometrically towards
    // t = 0.45 (1 + 2e/(1 − e)) s = 0.84 s. Each is located until a rebound is shorter than one
    // internal step: its crossing up and down within the step is not seen (the driver compares
    // the indicators at the ends of the internal steps only), and the ball sinks below the
    // ground. Each co-simulation step then starts with the impact condition holding (below the
    // ground, falling, armed), which the driver applies first (Model::pending_event): the ball
    // rattles just below the ground, one impact per communication step. Wrong physics, which
    // the model must prevent (t_min, v_rest), but a run that ends.
    for solver in SOLVERS {
        let mut v = values(solver, |v| {
            v[vr::E as usize] = 0.3;
            v[vr::T_MIN as usize] = 0.0;
        });
        let mut sim = BouncingBallSim::new();
        sim.initialize(&mut v, 0.0, None).unwrap();
        let (r, most) = run(&mut v, &mut sim, 200);
        r.unwrap();
        let t_zeno = (2.0 / 9.81f64).sqrt() * (1.0 + 2.0 * 0.3 / 0.7);
        let n = v[vr::IMPACTS as usize];
        assert!(
            n >= 4.0 && most <= MAX_EVENTS_PER_STEP,
            "solver {solver}: {n}"
        );
        // After the Zeno point about one impact per communication step (0.01 s) to t = 2 s.
        assert!(
            n > (2.0 - t_zeno) / 0.01 * 0.9,
            "solver {solver}: {n} impacts"
        );
        assert!(
            (-0.05..0.0).contains(&v[vr::H as usize]),
            "solver {solver}: h = {}",
            v[vr::H as usize]
        );
    }
}

/// The ball with a chattering switch instead of the ground: the acceleration is −g or +g by the
/// parity of the counter x[4], the indicator is the velocity, and each event flips the parity,
/// so that the velocity turns back across zero at once after every event.
#[derive(Debug, Clone, Copy, Default)]
struct Chatter;

impl Model<NX, NU> for Chatter {
    type Cache = ();
    const NAME: &'static str = "Chatter";
    const LAYOUT: Layout<NU> = BouncingBall::LAYOUT;
    const NOMINALS: [f64; NX] = BouncingBall::NOMINALS;
    const POSITIONS: usize = 1;
    const AUTO: AutoSolver = AutoSolver::Method(&BS32);
    const EVENT_INDICATORS: usize = 1;
    const LOCATE_EVENTS: bool = true;
    fn info() -> ModelInfo {
        info()
    }
    fn from_parameters(values: &[f64]) -> Result<Self, ModelError> {
        BouncingBall::from_parameters(values).map(|_| Chatter)
    }
    fn start(&self, _: &mut [f64], _: f64) -> Result<(), ModelError> {
        Ok(())
    }
    fn rhs(
        &self,
        _: &mut (),
        _: f64,
        x: &State,
        _: &[f64; NU],
        dx: &mut State,
    ) -> Result<(), ModelError> {
        *dx = State::zeros();
        dx[0] = x[1];
        dx[1] = if x[4] % 2.0 == 0.0 { -9.81 } else { 9.81 };
        Ok(())
    }
    fn outputs(
        &self,
        _: &mut (),
        _: f64,
        _: &State,
        _: &[f64; NU],
        _: &mut [f64],
    ) -> Result<(), ModelError> {
        Ok(())
    }
    fn event_indicators(
        &self,
        _: f64,
        x: &State,
        _: &[f64; NU],
        z: &mut [f64],
    ) -> Result<(), ModelError> {
        z[0] = x[1];
        Ok(())
    }
    /// At zero velocity an event is always pending (the map does not change the velocity): in
    /// Model Exchange, from a state at rest, the update never reaches a fixed point. A
    /// co-simulation step starts at zero velocity only by chance.
    fn pending_event(&self, _: f64, x: &State, _: &[f64; NU]) -> Result<Option<usize>, ModelError> {
        Ok((x[1] == 0.0).then_some(0))
    }
    fn event_map(
        &self,
        _: usize,
        _: f64,
        x: &mut State,
        _: &[f64; NU],
    ) -> Result<EventOutcome, ModelError> {
        x[4] += 1.0;
        Ok(EventOutcome::Continue)
    }
}

#[test]
fn chattering_fails_the_step_after_max_events_per_step_events() {
    for solver in SOLVERS {
        let mut v = values(solver, |v| v[vr::V as usize] = 1.0);
        let mut sim = Driver::<Chatter, NX, NU>::new();
        sim.initialize(&mut v, 0.0, None).unwrap();
        let mut r = Ok(());
        for k in 1..=20 {
            r = sim.do_step(&mut v, k as f64 / 100.0, &[]);
            if r.is_err() {
                break;
            }
        }
        // The velocity reaches 0 at 1/9.81 s; the step there handles MAX_EVENTS_PER_STEP
        // events and fails at the next, the state kept before it.
        let Err(IntegratorError::TooManyEvents { t, max_events }) = r else {
            panic!("solver {solver}: {r:?}")
        };
        assert_eq!(max_events, MAX_EVENTS_PER_STEP);
        assert!((t - 1.0 / 9.81).abs() < 1e-6, "solver {solver}: {t}");
        assert_eq!(
            v[vr::IMPACTS as usize],
            MAX_EVENTS_PER_STEP as f64,
            "solver {solver}"
        );
        assert_eq!(sim.time(), t);
        assert!(!IntegratorError::TooManyEvents { t, max_events }.is_recoverable());
    }
}

#[test]
fn disarming_bounds_the_events_per_step_and_resting_terminates() {
    // With t_min = 1 ms the indicator is disarmed between events: at most 10 ms / 1 ms = 10
    // events in a 10 ms step (11 with one at the step's start), and the run goes on.
    let mut v = values(1.0, |v| v[vr::E as usize] = 0.01);
    let mut sim = BouncingBallSim::new();
    sim.initialize(&mut v, 0.0, None).unwrap();
    let (r, most) = run(&mut v, &mut sim, 100);
    r.unwrap();
    assert!((1..=11).contains(&most), "{most}");
    // A rest speed ends the simulation at the impact whose rebound is slower: with e = 0.5 and
    // v_rest = 1 m/s the third (rebound 4.43 · 0.125 m/s).
    let p = Params::default();
    let exact = impacts(p.g, 0.5, 1.0, 3);
    for solver in SOLVERS {
        let mut v = values(solver, |v| {
            v[vr::E as usize] = 0.5;
            v[vr::V_REST as usize] = 1.0;
        });
        let mut sim = BouncingBallSim::new();
        sim.initialize(&mut v, 0.0, None).unwrap();
        let (r, _) = run(&mut v, &mut sim, 300);
        let Err(IntegratorError::Terminated { t, index: 0 }) = r else {
            panic!("solver {solver}: {r:?}")
        };
        assert!((t - exact[2].0).abs() < 1e-9, "solver {solver}: {t}");
        assert_eq!(r.unwrap_err().last_successful_time(), Some(t));
        // The state is the mapped one at the event.
        assert_eq!(v[vr::IMPACTS as usize], 3.0);
        assert!(
            (v[vr::V as usize] - exact[2].1).abs() < 1e-8,
            "solver {solver}"
        );
        assert_eq!(sim.time(), t);
    }
}

#[test]
fn a_state_saved_before_an_impact_restores_bit_for_bit() {
    for solver in SOLVERS {
        let mut v = values(solver, |_| {});
        let mut a = BouncingBallSim::new();
        a.initialize(&mut v, 0.0, None).unwrap();
        for k in 1..=40 {
            a.do_step(&mut v, k as f64 / 100.0, &[]).unwrap();
        }
        let mut words = Vec::new();
        a.save_state(&mut words);
        let saved = v.clone();
        let mut trail = Vec::new();
        for k in 41..=150 {
            a.do_step(&mut v, k as f64 / 100.0, &[]).unwrap();
            trail.extend(v.iter().map(|x| x.to_bits()));
        }
        assert_eq!(v[vr::IMPACTS as usize], 2.0, "solver {solver}");
        let mut b = BouncingBallSim::new();
        let mut w = saved;
        b.load_parameters(&w).unwrap();
        b.restore_state(&words).unwrap();
        let mut again = Vec::new();
        for k in 41..=150 {
            b.do_step(&mut w, k as f64 / 100.0, &[]).unwrap();
            again.extend(w.iter().map(|x| x.to_bits()));
        }
        assert!(trail == again, "solver {solver}");
        assert_eq!(a.stats(), b.stats());
    }
}

#[test]
fn the_energy_balance_closes_across_impacts() {
    // With a constant upward force of 2 N: E(t) − E(0) = W_in − W_diss.
    for solver in SOLVERS {
        let mut v = values(solver, |v| v[vr::F as usize] = 2.0);
        let mut sim = BouncingBallSim::new();
        sim.initialize(&mut v, 0.0, None).unwrap();
        let e0 = v[vr::E_TOTAL as usize];
        let (r, _) = run(&mut v, &mut sim, 300);
        r.unwrap();
        let (w_in, w_diss) = (v[vr::W_IN as usize], v[vr::W_DISS as usize]);
        assert!(
            v[vr::IMPACTS as usize] >= 4.0 && w_diss > 3.0,
            "solver {solver}: {w_diss}"
        );
        let balance = v[vr::E_TOTAL as usize] - e0 - (w_in - w_diss);
        assert!(balance.abs() < 1e-9, "solver {solver}: {balance}");
    }
}

#[test]
fn the_shipped_models_do_not_locate_events() {
    // Their steps integrate straight through, bit for bit as before the event location existed
    // (docs/DESIGN.md, "Events in co-simulation": the demo's CSVs compared with cmp).
    let locate = [
        <crate::knee_exo4bar::KneeExo4Bar as Model<18, 2>>::LOCATE_EVENTS,
        <crate::passive_exo5::PassiveExo5 as Model<25, 10>>::LOCATE_EVENTS,
        <crate::damped_pendulum::DampedPendulum as Model<4, 1>>::LOCATE_EVENTS,
    ];
    assert_eq!(locate, [false; 3]);
}

/// A Model Exchange instance at `t` with the state (h, v) and the parameters edited by `edit`,
/// after initialization.
fn me_at(t: f64, h: f64, v_: f64, edit: impl Fn(&mut [f64])) -> (BouncingBallSim, Vec<f64>) {
    let mut v = values(0.0, |v| {
        v[vr::H as usize] = h;
        v[vr::V as usize] = v_;
        edit(v);
    });
    let mut sim = BouncingBallSim::new();
    sim.load_parameters(&v).unwrap();
    sim.initialize_model_exchange(&mut v, 0.0).unwrap();
    sim.set_time(t);
    (sim, v)
}

#[test]
fn update_discrete_states_applies_the_pending_impact_once_and_recomputes_the_outputs() {
    // On the ground at 4 m/s downward: one impact, v ← 3.2 m/s, ½ · 16 · (1 − 0.64) = 2.88 J
    // dissipated, the counter and the time of the impact set, E_total of the new state.
    let (mut sim, mut v) = me_at(0.5, -1e-9, -4.0, |_| {});
    let update = sim.update_discrete_states(&mut v).unwrap();
    assert_eq!(update.events, 1);
    assert!(!update.terminate);
    assert_eq!(v[vr::V as usize], 0.8 * 4.0);
    assert_eq!(v[vr::IMPACTS as usize], 1.0);
    assert_eq!(v[vr::T_IMPACT as usize], 0.5);
    assert!((v[vr::W_DISS as usize] - 2.88).abs() < 1e-12);
    let e = 0.5 * 3.2 * 3.2 + 9.81 * -1e-9;
    assert!((v[vr::E_TOTAL as usize] - e).abs() < 1e-12);
    // The fixed point: nothing pending after the map (rising, and disarmed for t_min).
    let again = v.clone();
    assert_eq!(sim.update_discrete_states(&mut v).unwrap().events, 0);
    assert!(v == again);
    // Not an impact: above the ground, or rising.
    for (h, vel) in [(1e-9, -4.0), (-1e-9, 1.0)] {
        let (mut sim, mut v) = me_at(0.5, h, vel, |_| {});
        assert_eq!(sim.update_discrete_states(&mut v).unwrap().events, 0);
        assert_eq!(v[vr::IMPACTS as usize], 0.0);
    }
    // Resting: the map's Terminate is reported, with the mapped state.
    let (mut sim, mut v) = me_at(0.5, -1e-9, -4.0, |v| v[vr::V_REST as usize] = 5.0);
    let update = sim.update_discrete_states(&mut v).unwrap();
    assert_eq!((update.events, update.terminate), (1, true));
    assert_eq!(v[vr::IMPACTS as usize], 1.0);
}

#[test]
fn a_failed_update_leaves_the_values_as_they_were() {
    // Back before the last impact without restoring the state: the model refuses, nothing is
    // written.
    let (mut sim, mut v) = me_at(0.5, -1e-9, -4.0, |_| {});
    sim.update_discrete_states(&mut v).unwrap();
    sim.set_time(0.4);
    v[vr::H as usize] = -1e-3;
    v[vr::V as usize] = -4.0;
    let before: Vec<u64> = v.iter().map(|x| x.to_bits()).collect();
    let r = sim.update_discrete_states(&mut v);
    assert!(matches!(r, Err(ModelError::Inconsistent { .. })), "{r:?}");
    assert!(before == v.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
    // A map that succeeds and outputs that then fail: the states written are taken back.
    let mut v = values(0.0, |v| {
        v[vr::H as usize] = -1e-9;
        v[vr::V as usize] = -4.0;
    });
    let mut sim = Driver::<FailingOutputs, NX, NU>::new();
    sim.load_parameters(&v).unwrap();
    sim.initialize_model_exchange(&mut v, 0.5).unwrap();
    let before: Vec<u64> = v.iter().map(|x| x.to_bits()).collect();
    let r = sim.update_discrete_states(&mut v);
    assert!(matches!(r, Err(ModelError::Inconsistent { .. })), "{r:?}");
    assert!(before == v.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
}

/// The ball whose outputs fail after an impact (and write part of them first).
#[derive(Debug, Clone, Copy, Default)]
struct FailingOutputs(BouncingBall);

impl Model<NX, NU> for FailingOutputs {
    type Cache = ();
    const NAME: &'static str = "FailingOutputs";
    const LAYOUT: Layout<NU> = BouncingBall::LAYOUT;
    const NOMINALS: [f64; NX] = BouncingBall::NOMINALS;
    const DISCRETE: usize = 2;
    const POSITIONS: usize = 1;
    const AUTO: AutoSolver = AutoSolver::Method(&BS32);
    const EVENT_INDICATORS: usize = 1;
    fn info() -> ModelInfo {
        info()
    }
    fn from_parameters(values: &[f64]) -> Result<Self, ModelError> {
        BouncingBall::from_parameters(values).map(FailingOutputs)
    }
    fn start(&self, _: &mut [f64], _: f64) -> Result<(), ModelError> {
        Ok(())
    }
    fn rhs(
        &self,
        c: &mut (),
        t: f64,
        x: &State,
        u: &[f64; NU],
        dx: &mut State,
    ) -> Result<(), ModelError> {
        self.0.rhs(c, t, x, u, dx)
    }
    fn outputs(
        &self,
        c: &mut (),
        t: f64,
        x: &State,
        u: &[f64; NU],
        values: &mut [f64],
    ) -> Result<(), ModelError> {
        self.0.outputs(c, t, x, u, values)?;
        if x[4] > 0.0 {
            return Err(ModelError::Inconsistent {
                what: "test: outputs after an impact",
                values: [t, 0.0, 0.0, 0.0],
            });
        }
        Ok(())
    }
    fn pending_event(&self, t: f64, x: &State, u: &[f64; NU]) -> Result<Option<usize>, ModelError> {
        self.0.pending_event(t, x, u)
    }
    fn event_map(
        &self,
        i: usize,
        t: f64,
        x: &mut State,
        u: &[f64; NU],
    ) -> Result<EventOutcome, ModelError> {
        self.0.event_map(i, t, x, u)
    }
}

#[test]
fn an_update_that_never_reaches_a_fixed_point_fails_after_max_events_per_step() {
    let mut v = values(0.0, |_| {});
    let mut sim = Driver::<Chatter, NX, NU>::new();
    sim.load_parameters(&v).unwrap();
    sim.initialize_model_exchange(&mut v, 0.0).unwrap();
    let before = v.clone();
    let r = sim.update_discrete_states(&mut v);
    let Err(ModelError::Inconsistent { values, .. }) = r else {
        panic!("{r:?}")
    };
    assert_eq!(values[1], MAX_EVENTS_PER_STEP as f64);
    assert_eq!(MAX_EVENTS_PER_STEP, 100);
    assert!(v == before);
}
