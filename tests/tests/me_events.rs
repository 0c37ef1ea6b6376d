//! Model Exchange event handling through the C API of the test-only BouncingBall FMU (FMI 2.0
//! and FMI 3.0): a fixed-step importer that checks the event indicator after each step, locates
//! the crossing by bisection, and lets fmi2NewDiscreteStates / fmi3UpdateDiscreteStates apply
//! the impact. The impact times agree with the closed form to 1e-9 s, the velocity is reversed by e, the
//! discrete states (impacts, t_impact) and W_diss book each impact, the flags say when
//! continuous states changed, a model error in the update changes nothing, and an FMU state
//! carries the discrete states.

use exo_tests::built_test_fmu;
use fmi::*;
use fmu_import::fmi3::{Fmu3, Instance3};
use fmu_import::{Fmu, Instance};

/// The default parameters of BouncingBall: g (m/s²), m (kg), e, t_min (s); dropped from h = 1 m.
const G: f64 = 9.81;
const M: f64 = 1.0;
const E: f64 = 0.8;
const H0: f64 = 1.0;
/// The importer's step (s).
const STEP: f64 = 1e-3;
/// The width (s) to which the importer's bisection brackets a crossing.
const BRACKET: f64 = 1e-12;

/// The closed form: the impact times and the impact speeds of a ball dropped from rest at H0.
fn exact_impacts(n: usize) -> Vec<(f64, f64)> {
    let mut t = (2.0 * H0 / G).sqrt();
    let mut v = G * t;
    let mut out = vec![(t, v)];
    for _ in 1..n {
        v *= E;
        t += 2.0 * v / G;
        out.push((t, v));
    }
    out
}

/// What an importer needs of one version of the C API: states, derivatives, indicators and the
/// event mode.
trait MeApi {
    fn set_time(&self, t: f64);
    fn set_states(&self, x: &[f64]);
    fn states(&self, x: &mut [f64]);
    fn derivatives(&self, dx: &mut [f64]);
    fn indicator(&self) -> f64;
    fn completed_step(&self) -> (bool, bool);
    fn enter_event_mode(&self);
    /// The update: Err(status) for a refusal, else (valuesOfContinuousStatesChanged,
    /// terminateSimulation), after checking the other flags.
    fn update(&self) -> Result<(bool, bool), i32>;
    fn enter_continuous_time_mode(&self);
    fn real(&self, vr: u32) -> f64;
    fn integer(&self, vr: u32) -> i32;
}

impl MeApi for Instance<'_> {
    fn set_time(&self, t: f64) {
        Instance::set_time(self, t).unwrap();
    }
    fn set_states(&self, x: &[f64]) {
        self.set_continuous_states(x).unwrap();
    }
    fn states(&self, x: &mut [f64]) {
        self.get_continuous_states(x).unwrap();
    }
    fn derivatives(&self, dx: &mut [f64]) {
        self.get_derivatives(dx).unwrap();
    }
    fn indicator(&self) -> f64 {
        let mut z = [f64::NAN];
        self.get_event_indicators(&mut z).unwrap();
        z[0]
    }
    fn completed_step(&self) -> (bool, bool) {
        self.completed_integrator_step().unwrap()
    }
    fn enter_event_mode(&self) {
        Instance::enter_event_mode(self).unwrap();
    }
    fn update(&self) -> Result<(bool, bool), i32> {
        let info = self.new_discrete_states().map_err(|e| e.status)?;
        assert_eq!(info.newDiscreteStatesNeeded, fmi2False);
        assert_eq!(info.nominalsOfContinuousStatesChanged, fmi2False);
        assert_eq!(info.nextEventTimeDefined, fmi2False);
        Ok((
            info.valuesOfContinuousStatesChanged != fmi2False,
            info.terminateSimulation != fmi2False,
        ))
    }
    fn enter_continuous_time_mode(&self) {
        Instance::enter_continuous_time_mode(self).unwrap();
    }
    fn real(&self, vr: u32) -> f64 {
        let mut y = [f64::NAN];
        self.get_real(&[vr], &mut y).unwrap();
        y[0]
    }
    fn integer(&self, vr: u32) -> i32 {
        let mut y = [-1];
        let s = unsafe { (self.fmu.api.get_integer)(self.c, &vr, 1, y.as_mut_ptr()) };
        assert_eq!(s, fmi2OK);
        y[0]
    }
}

impl MeApi for Instance3<'_> {
    fn set_time(&self, t: f64) {
        Instance3::set_time(self, t).unwrap();
    }
    fn set_states(&self, x: &[f64]) {
        self.set_continuous_states(x).unwrap();
    }
    fn states(&self, x: &mut [f64]) {
        self.get_continuous_states(x).unwrap();
    }
    fn derivatives(&self, dx: &mut [f64]) {
        self.get_derivatives(dx).unwrap();
    }
    fn indicator(&self) -> f64 {
        let mut z = [f64::NAN];
        let s = unsafe { (self.fmu.api.get_event_indicators)(self.c, z.as_mut_ptr(), 1) };
        assert_eq!(s, fmi3OK);
        z[0]
    }
    fn completed_step(&self) -> (bool, bool) {
        self.completed_integrator_step().unwrap()
    }
    fn enter_event_mode(&self) {
        let s = unsafe { (self.fmu.api.enter_event_mode)(self.c) };
        assert_eq!(s, fmi3OK);
    }
    fn update(&self) -> Result<(bool, bool), i32> {
        let (mut need, mut stop, mut nominals, mut values, mut defined, mut next) =
            (true, true, true, true, true, f64::NAN);
        let s = unsafe {
            (self.fmu.api.update_discrete_states)(
                self.c,
                &mut need,
                &mut stop,
                &mut nominals,
                &mut values,
                &mut defined,
                &mut next,
            )
        };
        if s != fmi3OK {
            return Err(s as i32);
        }
        assert!(!need && !nominals && !defined);
        Ok((values, stop))
    }
    fn enter_continuous_time_mode(&self) {
        Instance3::enter_continuous_time_mode(self).unwrap();
    }
    fn real(&self, vr: u32) -> f64 {
        let mut y = [f64::NAN];
        self.get_float64(&[vr], &mut y).unwrap();
        y[0]
    }
    fn integer(&self, vr: u32) -> i32 {
        let mut y = [-1];
        let s = unsafe { (self.fmu.api.get_int32)(self.c, &vr, 1, y.as_mut_ptr(), 1) };
        assert_eq!(s, fmi3OK);
        y[0]
    }
}

/// The value references of BouncingBall, from the FMI 2.0 description (FMI 3.0 has the same).
struct Vrs {
    v: u32,
    impacts: u32,
    t_impact: u32,
    w_diss: u32,
    e_total: u32,
}

fn vrs(f: &Fmu) -> Vrs {
    Vrs {
        v: f.vr("v"),
        impacts: f.vr("impacts"),
        t_impact: f.vr("t_impact"),
        w_diss: f.vr("W_diss"),
        e_total: f.vr("E_total"),
    }
}

/// The continuous states: (h, v, W_in, W_diss).
const NX: usize = 4;

/// One classical Runge–Kutta 4 step of size `h` from (t, x) through the C API (exact for the
/// ball's motion, quadratic in t, up to rounding).
fn rk4_step(i: &dyn MeApi, t: f64, x: &[f64; NX], h: f64) -> [f64; NX] {
    let f = |t: f64, x: &[f64; NX]| {
        let mut dx = [0.0; NX];
        i.set_time(t);
        i.set_states(x);
        i.derivatives(&mut dx);
        dx
    };
    let add = |a: f64, k: &[f64; NX]| std::array::from_fn::<f64, NX, _>(|j| x[j] + a * k[j]);
    let k1 = f(t, x);
    let k2 = f(t + h / 2.0, &add(h / 2.0, &k1));
    let k3 = f(t + h / 2.0, &add(h / 2.0, &k2));
    let k4 = f(t + h, &add(h, &k3));
    std::array::from_fn(|j| x[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]))
}

/// The event indicator at (t, x).
fn indicator_at(i: &dyn MeApi, t: f64, x: &[f64; NX]) -> f64 {
    i.set_time(t);
    i.set_states(x);
    i.indicator()
}

/// What the importer saw at one applied event.
#[derive(Debug, Clone, Copy)]
struct Seen {
    t: f64,
    v_before: f64,
    v_after: f64,
    impacts: i32,
    t_impact: f64,
    w_diss: f64,
    e_total: f64,
    h: f64,
    /// terminateSimulation of the update.
    terminate: bool,
}

/// Runs the importer from the current time `t0` (in Continuous-Time Mode) to `t_end`: RK4 steps
/// of [`STEP`], the indicator after each; a step in which it reached 0 or below from above is
/// bisected to [`BRACKET`] (one RK4 step from its start to each trial time), the right end taken
/// (the indicator there ≤ 0), and the event mode entered there. Returns the applied events.
fn run(i: &dyn MeApi, r: &Vrs, t0: f64, t_end: f64) -> Vec<Seen> {
    let mut x = [0.0; NX];
    i.states(&mut x);
    let mut t = t0;
    let mut z = indicator_at(i, t, &x);
    let mut seen = Vec::new();
    while t < t_end - 1e-12 {
        let h = STEP.min(t_end - t);
        let xb = rk4_step(i, t, &x, h);
        let zb = indicator_at(i, t + h, &xb);
        assert_eq!(i.completed_step(), (false, false));
        if !(z > 0.0 && zb <= 0.0) {
            (t, x, z) = (t + h, xb, zb);
            continue;
        }
        // Bisection on the step's own time: z(t + lo) > 0, z(t + hi) ≤ 0.
        let (mut lo, mut hi) = (0.0, h);
        while hi - lo > BRACKET {
            let mid = 0.5 * (lo + hi);
            if indicator_at(i, t + mid, &rk4_step(i, t, &x, mid)) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let te = t + hi;
        let xe = rk4_step(i, t, &x, hi);
        assert!(indicator_at(i, te, &xe) <= 0.0);
        i.enter_event_mode();
        let (changed, stop) = i.update().expect("the update succeeds");
        let mut after = [0.0; NX];
        i.states(&mut after);
        assert!(changed, "an impact at {te} changes the velocity");
        seen.push(Seen {
            t: te,
            v_before: xe[1],
            v_after: after[1],
            impacts: i.integer(r.impacts),
            t_impact: i.real(r.t_impact),
            w_diss: i.real(r.w_diss),
            e_total: i.real(r.e_total),
            h: after[0],
            terminate: stop,
        });
        if stop {
            return seen;
        }
        assert_eq!(after[1], i.real(r.v));
        // A second update at the same instant finds nothing pending.
        assert_eq!(i.update(), Ok((false, false)));
        i.enter_continuous_time_mode();
        (t, x) = (te, after);
        z = indicator_at(i, t, &x);
        assert_eq!(z, 1.0, "disarmed after the impact");
    }
    i.set_time(t);
    i.set_states(&x);
    seen
}

/// The checks of a run from the drop at t = 0 through six impacts by 3 s.
fn check_impacts(seen: &[Seen]) -> f64 {
    let exact = exact_impacts(6);
    assert_eq!(seen.len(), 6, "{seen:?}");
    let mut w_diss = 0.0;
    let mut worst: f64 = 0.0;
    for (k, (s, (te, ve))) in seen.iter().zip(&exact).enumerate() {
        worst = worst.max((s.t - te).abs());
        // The bracket is 1e-12 s and RK4 is exact for the motion: the closed form to 1e-9 s.
        assert!((s.t - te).abs() < 1e-9, "impact {k}: {} against {te}", s.t);
        assert!((s.v_before + ve).abs() < 1e-6, "impact {k}: {}", s.v_before);
        assert!(
            (s.v_after + E * s.v_before).abs() <= 1e-12 * ve,
            "impact {k}: reversed by e"
        );
        assert_eq!(s.impacts, k as i32 + 1);
        assert!(!s.terminate);
        assert_eq!(s.t_impact, s.t);
        w_diss += 0.5 * M * s.v_before * s.v_before * (1.0 - E * E);
        assert!((s.w_diss - w_diss).abs() < 1e-9, "impact {k}: W_diss");
        // The outputs read after the update are those of the new state.
        let e = 0.5 * M * s.v_after * s.v_after + M * G * s.h;
        assert!((s.e_total - e).abs() < 1e-12, "impact {k}: E_total");
    }
    worst
}

fn me2(f: &Fmu) -> Instance<'_> {
    let i = f.instantiate_model_exchange("me").unwrap();
    i.setup_experiment(None, 0.0, None).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    // The initial event iteration: nothing pending, nothing changed.
    assert_eq!(MeApi::update(&i), Ok((false, false)));
    MeApi::enter_continuous_time_mode(&i);
    i
}

#[test]
fn fmi2_impacts_are_located_by_the_importer_and_applied_by_new_discrete_states() {
    let f = Fmu::load(&built_test_fmu("BouncingBall", 2)).unwrap();
    assert_eq!(f.continuous_state_count(), NX);
    let r = vrs(&f);
    let i = me2(&f);
    let seen = run(&i, &r, 0.0, 3.0);
    let worst = check_impacts(&seen);
    println!("FMI 2.0: largest impact time error {worst:e} s over 6 impacts");
    // Each applied update is logged (logging off: nothing but refusals is sent; on: the time
    // and the number of events).
    let i = f.instantiate_model_exchange("logged").unwrap();
    let on = unsafe { (f.api.set_debug_logging)(i.c, fmi2True, 0, std::ptr::null()) };
    assert_eq!(on, fmi2OK);
    i.setup_experiment(None, 0.0, None).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    MeApi::update(&i).unwrap();
    MeApi::enter_continuous_time_mode(&i);
    run(&i, &r, 0.0, 0.5);
    let m = i.messages();
    let log = m
        .iter()
        .find(|l| l.message.contains("event applied"))
        .expect("the impact is logged");
    assert_eq!(log.category, "logSolver");
    assert_eq!(log.status, fmi2OK);
    assert!(
        log.message
            .starts_with("fmi2NewDiscreteStates: 1 event applied at t = 0.4515"),
        "{}",
        log.message
    );
}

#[test]
fn fmi2_a_resting_ball_sets_terminate_simulation() {
    // v_rest = 3.6 m/s: the first rebound, 0.8 · 4.43 = 3.54 m/s, is slower; the update applies
    // the impact and asks to terminate.
    let f = Fmu::load(&built_test_fmu("BouncingBall", 2)).unwrap();
    let r = vrs(&f);
    let i = f.instantiate_model_exchange("me").unwrap();
    i.setup_experiment(None, 0.0, None).unwrap();
    i.set_real(&[f.vr("v_rest")], &[3.6]).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    assert_eq!(MeApi::update(&i), Ok((false, false)));
    MeApi::enter_continuous_time_mode(&i);
    let seen = run(&i, &r, 0.0, 3.0);
    assert_eq!(seen.len(), 1);
    assert!(seen[0].terminate);
    assert_eq!(seen[0].impacts, 1);
    assert!((seen[0].t - exact_impacts(1)[0].0).abs() < 1e-9);
    assert!((seen[0].v_after - E * exact_impacts(1)[0].1).abs() < 1e-9);
    let m = i.messages();
    assert!(
        m.iter().all(|l| l.status == fmi2OK),
        "a requested termination is no refusal: {m:?}"
    );
}

#[test]
fn fmi2_event_mode_without_a_pending_impact_changes_nothing() {
    let f = Fmu::load(&built_test_fmu("BouncingBall", 2)).unwrap();
    let r = vrs(&f);
    let i = me2(&f);
    run(&i, &r, 0.0, 0.3);
    let before = all_values(&f, &i);
    MeApi::enter_event_mode(&i);
    assert_eq!(MeApi::update(&i), Ok((false, false)));
    assert!(all_values(&f, &i) == before);
    // On the ground but rising (a throw from h = 0): no impact.
    MeApi::enter_continuous_time_mode(&i);
    i.set_continuous_states(&[0.0, 2.0, 0.0, 0.0]).unwrap();
    MeApi::enter_event_mode(&i);
    assert_eq!(MeApi::update(&i), Ok((false, false)));
    assert_eq!(MeApi::integer(&i, r.impacts), 0);
}

/// Every Real value (bits) and the Integer `impacts`.
fn all_values(f: &Fmu, i: &Instance) -> Vec<u64> {
    let reals: Vec<u32> =
        f.md.model_variables
            .iter()
            .filter(|v| matches!(v.kind, model_description::VariableKind::Real { .. }))
            .map(|v| v.value_reference)
            .collect();
    let mut y = vec![0.0; reals.len()];
    i.get_real(&reals, &mut y).unwrap();
    let mut out: Vec<u64> = y.iter().map(|x| x.to_bits()).collect();
    out.push(MeApi::integer(i, f.vr("impacts")) as u64);
    out
}

#[test]
fn fmi2_a_model_error_in_the_update_is_fmi2error_and_leaves_the_values() {
    let f = Fmu::load(&built_test_fmu("BouncingBall", 2)).unwrap();
    let r = vrs(&f);
    let i = me2(&f);
    let seen = run(&i, &r, 0.0, 0.6);
    assert_eq!(seen.len(), 1);
    // Back before the impact without restoring the FMU state, on the ground and falling: the
    // model finds the last impact later than now.
    i.set_time(seen[0].t - 0.01).unwrap();
    i.set_continuous_states(&[-1e-3, -4.0, 0.0, 0.0]).unwrap();
    let before = all_values(&f, &i);
    MeApi::enter_event_mode(&i);
    assert_eq!(MeApi::update(&i), Err(fmi2Error));
    let m = i.messages();
    let last = m.last().unwrap();
    assert_eq!(
        (last.status, last.category.as_str()),
        (fmi2Error, "logStatusError")
    );
    assert!(
        last.message.starts_with("fmi2NewDiscreteStates at t = ")
            && last
                .message
                .contains("the last impact is later than the current time"),
        "{}",
        last.message
    );
    assert!(all_values(&f, &i) == before);
    assert_eq!(MeApi::integer(&i, r.impacts), 1);
}

#[test]
fn fmi2_an_fmu_state_carries_the_discrete_states_across_an_impact() {
    let f = Fmu::load(&built_test_fmu("BouncingBall", 2)).unwrap();
    let r = vrs(&f);
    let i = me2(&f);
    run(&i, &r, 0.0, 0.3);
    let s = i.get_state().unwrap();
    let bytes = i.serialize(s).unwrap();
    let at_save = all_values(&f, &i);
    let first = run(&i, &r, 0.3, 1.5);
    assert_eq!(first.len(), 2);
    let after = all_values(&f, &i);
    assert_eq!(MeApi::integer(&i, r.impacts), 2);
    // Restored: the counter and the time of the last impact are back, and the same run gives
    // the same values bit for bit.
    for restored in [s, i.deserialize(&bytes).unwrap()] {
        i.set_state(restored).unwrap();
        assert!(all_values(&f, &i) == at_save);
        assert_eq!(MeApi::integer(&i, r.impacts), 0);
        let again = run(&i, &r, 0.3, 1.5);
        assert_eq!(again.len(), 2);
        assert_eq!(again[1].t.to_bits(), first[1].t.to_bits());
        assert!(all_values(&f, &i) == after);
        i.free_state(restored).unwrap();
    }
}

#[test]
fn fmi3_impacts_are_located_by_the_importer_and_applied_by_update_discrete_states() {
    let f2 = Fmu::load(&built_test_fmu("BouncingBall", 2)).unwrap();
    let f = Fmu3::load(&built_test_fmu("BouncingBall", 3)).unwrap();
    let r = vrs(&f2);
    let i = f.instantiate_model_exchange("me3").unwrap();
    assert_eq!(i.number_of_continuous_states().unwrap(), NX);
    assert_eq!(i.number_of_event_indicators().unwrap(), 1);
    i.enter_initialization_mode(None, 0.0, None).unwrap();
    i.exit_initialization_mode().unwrap();
    assert_eq!(MeApi::update(&i), Ok((false, false)));
    MeApi::enter_continuous_time_mode(&i);
    let seen = run(&i, &r, 0.0, 3.0);
    let worst = check_impacts(&seen);
    println!("FMI 3.0: largest impact time error {worst:e} s over 6 impacts");
    // A model error: fmi3Error, nothing changed.
    i.set_time(seen[5].t - 0.01).unwrap();
    i.set_continuous_states(&[-1e-3, -4.0, 0.0, 0.0]).unwrap();
    let x_before = {
        let mut x = [0.0; NX];
        i.get_continuous_states(&mut x).unwrap();
        x
    };
    MeApi::enter_event_mode(&i);
    assert_eq!(MeApi::update(&i), Err(fmi3Error as i32));
    let m = i.messages();
    assert!(
        m.last()
            .unwrap()
            .message
            .starts_with("fmi3UpdateDiscreteStates at t = "),
        "{:?}",
        m.last()
    );
    let mut x = [0.0; NX];
    i.get_continuous_states(&mut x).unwrap();
    assert_eq!(x, x_before);
    assert_eq!(MeApi::integer(&i, r.impacts), 6);
    assert_eq!(MeApi::real(&i, r.t_impact), seen[5].t);
}
