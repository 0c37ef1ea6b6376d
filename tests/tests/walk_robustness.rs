//! The robustness guarantees of docs/GUARANTEES.md on the walking FMU, PassiveExo5Walk, through
//! its C API: misuse refused with a logged reason and leaving no trace, the discrete outputs
//! refused as set targets, a fall ending the simulation (fmi2Discard, fmi2Terminated), a huge
//! input and an inconsistent strike refused with the instance recovering, FMU states that
//! round-trip bit for bit across a heel strike (FMI 2.0 Co-Simulation and Model Exchange, FMI 3.0
//! Co-Simulation, in memory and serialized into another instance), and instances on threads.
//!
//! From the default start with no inputs the first heel strike is at about 0.052 s: the runs
//! below save a state at 0.045 s and step to 0.080 s, through it.

use exo_tests::{built_fmu, built_fmu3};
use fmi::*;
use fmu_import::fmi3::{Fmu3, Instance3};
use fmu_import::{Fmu, Instance};

const MODEL: &str = "PassiveExo5Walk";
const H: f64 = 1e-3;
/// The step before which the states are saved (0.045 s) and the step the runs end at (0.080 s).
const SAVE: usize = 45;
const END: usize = 80;

fn fmu() -> Fmu {
    Fmu::load(&built_fmu(MODEL)).expect("the walking FMU loads")
}

fn last(i: &Instance, status: fmi2Status) -> String {
    let m = i.messages();
    let r = m.last().expect("a refusal is logged").clone();
    assert_eq!(r.status, status, "{r:?}");
    let category = if status == fmi2Error {
        "logStatusError"
    } else {
        "logStatusDiscard"
    };
    assert_eq!(r.category, category, "{r:?}");
    r.message
}

fn initialized(f: &Fmu) -> Instance<'_> {
    let i = f.instantiate("walk").unwrap();
    i.setup_experiment(Some(1e-6), 0.0, Some(1.0)).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    i
}

/// The names of the Real, Integer and Boolean outputs.
fn outputs(f: &Fmu) -> (Vec<u32>, Vec<u32>, Vec<u32>) {
    let mut out = (Vec::new(), Vec::new(), Vec::new());
    for v in &f.md.model_variables {
        if v.causality != model_description::Causality::Output {
            continue;
        }
        match v.kind {
            model_description::VariableKind::Real { .. } => out.0.push(v.value_reference),
            model_description::VariableKind::Integer { .. } => out.1.push(v.value_reference),
            model_description::VariableKind::Boolean { .. } => out.2.push(v.value_reference),
            _ => {}
        }
    }
    out
}

/// Every output (Real, Integer and Boolean), as bits.
fn snapshot(f: &Fmu, i: &Instance) -> Vec<u64> {
    let (r, n, b) = outputs(f);
    let mut y = vec![0.0; r.len()];
    i.get_real(&r, &mut y).unwrap();
    let mut ints = vec![0; n.len()];
    let mut bools = vec![0; b.len()];
    unsafe {
        assert_eq!(
            (f.api.get_integer)(i.c, n.as_ptr(), n.len(), ints.as_mut_ptr()),
            fmi2OK
        );
        assert_eq!(
            (f.api.get_boolean)(i.c, b.as_ptr(), b.len(), bools.as_mut_ptr()),
            fmi2OK
        );
    }
    let mut all: Vec<u64> = y.iter().map(|v| v.to_bits()).collect();
    all.extend(ints.iter().map(|&v| v as u64));
    all.extend(bools.iter().map(|&v| v as u64));
    all
}

fn integer(f: &Fmu, i: &Instance, name: &str) -> i32 {
    let (vr, mut v) = (f.vr(name), -1);
    assert_eq!(unsafe { (f.api.get_integer)(i.c, &vr, 1, &mut v) }, fmi2OK);
    v
}

/// Steps `from..to` of 1 ms, every output after each.
fn steps(f: &Fmu, i: &Instance, from: usize, to: usize) -> Vec<u64> {
    let mut all = Vec::new();
    for k in from..to {
        i.do_step(k as f64 * H, H).unwrap();
        all.extend(snapshot(f, i));
    }
    all
}

/// An untouched instance's run from the start to END.
fn untouched(f: &Fmu) -> Vec<u64> {
    steps(f, &initialized(f), 0, END)
}

/// The record length of `snapshot`.
fn record(f: &Fmu) -> usize {
    let (r, n, b) = outputs(f);
    r.len() + n.len() + b.len()
}

#[test]
fn the_runs_go_through_the_first_heel_strike() {
    let f = fmu();
    let i = initialized(&f);
    steps(&f, &i, 0, SAVE);
    assert_eq!(integer(&f, &i, "n_strikes"), 0);
    assert_eq!(integer(&f, &i, "stance_leg"), 1);
    steps(&f, &i, SAVE, END);
    assert_eq!(integer(&f, &i, "n_strikes"), 1);
    assert_eq!(integer(&f, &i, "stance_leg"), 2);
    let mut t = [0.0];
    i.get_real(&[f.vr("t_strike")], &mut t).unwrap();
    assert!((0.050..0.054).contains(&t[0]), "first strike at {} s", t[0]);
}

#[test]
fn walking_fmu_misuse_is_refused_with_a_reason_and_changes_nothing() {
    let f = fmu();
    let reference = untouched(&f);
    // A wrong GUID or fmuType: no instance, and the reason.
    let e = f
        .instantiate_with(
            "x",
            "{00000000-0000-0000-0000-000000000000}",
            fmi2CoSimulation,
            None,
        )
        .err()
        .expect("refused");
    assert!(e.to_string().contains("GUID"), "{e}");
    let e = f
        .instantiate_with("x", &f.md.guid.clone(), 7, None)
        .err()
        .expect("refused");
    assert!(e.to_string().contains("fmuType 7"), "{e}");

    let i = f.instantiate("walk").unwrap();
    // Calls in the wrong state.
    assert_eq!(i.do_step_status(0.0, H), fmi2Error);
    assert!(last(&i, fmi2Error).contains("not allowed in state Instantiated"));
    assert!(i.exit_initialization_mode().is_err());
    assert!(last(&i, fmi2Error).contains("not allowed"));
    i.setup_experiment(Some(1e-6), 0.0, Some(1.0)).unwrap();
    i.enter_initialization_mode().unwrap();
    assert!(i.setup_experiment(None, 0.0, None).is_err());
    assert!(last(&i, fmi2Error).contains("not allowed"));
    // Invalid parameters, named.
    for (name, v) in [
        ("fall_height", f64::NAN),
        ("clearance_arm", f64::INFINITY),
        ("baumgarte", -1e300),
    ] {
        assert!(i.set_real(&[f.vr(name)], &[v]).is_err(), "{name} = {v}");
        assert!(last(&i, fmi2Error).contains(name));
    }
    i.exit_initialization_mode().unwrap();
    assert_eq!(unsafe { (f.api.cancel_step)(i.c) }, fmi2Error);
    last(&i, fmi2Error);
    // Unknown value references, wrong base types, NaN and Inf inputs, fixed parameters.
    let tau1 = f.vr("tau[1]");
    for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(i.set_real(&[tau1], &[v]).is_err());
        assert!(last(&i, fmi2Error).contains("tau[1]"));
        assert!(i.set_real(&[f.vr("F[5]")], &[v]).is_err());
        assert!(last(&i, fmi2Error).contains("F[5]"));
    }
    assert!(i.set_real(&[9999], &[1.0]).is_err());
    assert!(last(&i, fmi2Error).contains("unknown value reference 9999"));
    let mut out = [-1.0; 2];
    assert!(i.get_real(&[tau1, 9999], &mut out).is_err());
    assert_eq!(out, [-1.0; 2], "a refused get writes nothing");
    assert!(i.set_integer(&[tau1], &[1]).is_err());
    last(&i, fmi2Error);
    for name in ["fall_height", "clearance_arm", "c_ankle2", "k_link[1]"] {
        assert!(i.set_real(&[f.vr(name)], &[0.1]).is_err());
        let m = last(&i, fmi2Error);
        assert!(m.contains(name) && m.contains("fixed parameter"), "{m}");
    }
    // A batch with one NaN changes nothing.
    assert!(i.set_real(&[tau1, f.vr("F[2]")], &[5.0, f64::NAN]).is_err());
    // Bad step sizes, communication points and a step past stopTime.
    for h in [0.0, -H, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(i.do_step_status(0.0, h), fmi2Error, "h = {h}");
        assert!(last(&i, fmi2Error).contains("communicationStepSize"));
    }
    assert_eq!(i.do_step_status(0.5, H), fmi2Error);
    assert!(last(&i, fmi2Error).contains("currentCommunicationPoint"));
    assert_eq!(i.do_step_status(0.0, 1.5), fmi2Error);
    assert!(last(&i, fmi2Error).contains("stopTime"));
    // Status kinds a slave cannot answer are Discard.
    let mut pending = 0;
    assert_eq!(
        unsafe { (f.api.get_status)(i.c, fmi2PendingStatus, &mut pending) },
        fmi2Discard
    );
    last(&i, fmi2Discard);
    // After all that, the run through the strike is the untouched one, bit for bit.
    assert_eq!(steps(&f, &i, 0, END), reference);
}

#[test]
fn discrete_and_calculated_outputs_cannot_be_set() {
    let f = fmu();
    let reference = untouched(&f);
    let i = f.instantiate("walk").unwrap();
    let try_all = |i: &Instance, when: &str| {
        let before = (i.messages().len(), snapshot_if_stepping(&f, i));
        for name in ["stance_leg", "n_strikes"] {
            let vr = f.vr(name);
            let s = unsafe { (f.api.set_integer)(i.c, &vr, 1, &2) };
            assert_eq!(s, fmi2Error, "{when}: fmi2SetInteger({name})");
            let m = last(i, fmi2Error);
            assert!(
                m.contains(name) && m.contains("calculated output"),
                "{when}: {m}"
            );
            // Through the wrong type too.
            assert!(i.set_real(&[vr], &[2.0]).is_err(), "{when}: {name}");
            last(i, fmi2Error);
        }
        for name in ["double_support", "swing_armed"] {
            assert!(i.set_boolean(&[f.vr(name)], &[true]).is_err(), "{when}");
            let m = last(i, fmi2Error);
            assert!(
                m.contains(name) && m.contains("calculated output"),
                "{when}: {m}"
            );
        }
        for name in [
            "W_impact",
            "x_stance",
            "t_strike",
            "x_rear",
            "Lambda_stance_x",
            "Lambda_stance_y",
            "Lambda_rear_x",
            "Lambda_rear_y",
            "swing_y",
            "E_total",
        ] {
            assert!(
                i.set_real(&[f.vr(name)], &[0.25]).is_err(),
                "{when}: {name}"
            );
            let m = last(i, fmi2Error);
            assert!(m.contains(name), "{when}: {m}");
        }
        assert!(i.messages().len() >= before.0 + 16);
        assert_eq!(snapshot_if_stepping(&f, i), before.1, "{when}: changed");
    };
    try_all(&i, "instantiated");
    i.setup_experiment(Some(1e-6), 0.0, Some(1.0)).unwrap();
    i.enter_initialization_mode().unwrap();
    try_all(&i, "initialization mode");
    i.exit_initialization_mode().unwrap();
    try_all(&i, "step mode at the start");
    let first = steps(&f, &i, 0, 60);
    try_all(&i, "step mode after the strike");
    let rest = steps(&f, &i, 60, END);
    assert_eq!([first, rest].concat(), reference);
    // In Model Exchange's Event Mode as well.
    let me = f.instantiate_model_exchange("walk-me").unwrap();
    me.setup_experiment(None, 0.0, None).unwrap();
    me.enter_initialization_mode().unwrap();
    me.exit_initialization_mode().unwrap();
    try_all(&me, "event mode");
    me.new_discrete_states().unwrap();
    me.enter_continuous_time_mode().unwrap();
    try_all(&me, "continuous-time mode");
}

/// The outputs where they can be read (after initialization), else nothing.
fn snapshot_if_stepping(f: &Fmu, i: &Instance) -> Vec<u64> {
    let mut v = [0.0];
    // Reading before initialization is allowed but the outputs are not computed yet: compare
    // only what a getter returns, and an error as nothing.
    if i.get_real(&[f.vr("E_total")], &mut v).is_err() {
        return Vec::new();
    }
    snapshot(f, i)
}

#[test]
fn a_raised_fall_height_ends_the_simulation_at_once() {
    let f = fmu();
    let reference = untouched(&f);
    let i = f.instantiate("walk").unwrap();
    i.setup_experiment(Some(1e-6), 0.0, Some(1.0)).unwrap();
    i.enter_initialization_mode().unwrap();
    // Above the hip: the walker has fallen before the first step.
    i.set_real(&[f.vr("fall_height")], &[5.0]).unwrap();
    i.exit_initialization_mode().unwrap();
    let mut hip = [0.0];
    i.get_real(&[f.vr("A_y[3]")], &mut hip).unwrap();
    assert!(hip[0] < 5.0, "the hip at {} m", hip[0]);
    assert_eq!(i.do_step_status(0.0, H), fmi2Discard);
    let m = last(&i, fmi2Discard);
    assert!(
        m.contains("indicator 3") && m.contains("fmi2Terminated is true"),
        "{m}"
    );
    assert!(i.terminated().unwrap());
    assert_eq!(i.last_successful_time().unwrap(), 0.0);
    // The slave cannot go on: a further step is refused, fmi2Terminate is accepted.
    assert_eq!(i.do_step_status(0.0, H), fmi2Error);
    assert!(last(&i, fmi2Error).contains("not allowed in state"));
    i.terminate().unwrap();
    // Reset gives the untouched walker back.
    i.reset().unwrap();
    i.setup_experiment(Some(1e-6), 0.0, Some(1.0)).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    assert_eq!(steps(&f, &i, 0, END), reference);

    // Model Exchange: the event iteration at the start reports terminateSimulation.
    let me = f.instantiate_model_exchange("walk-me").unwrap();
    me.setup_experiment(None, 0.0, None).unwrap();
    me.enter_initialization_mode().unwrap();
    me.set_real(&[f.vr("fall_height")], &[5.0]).unwrap();
    me.exit_initialization_mode().unwrap();
    let info = me.new_discrete_states().unwrap();
    assert_eq!(info.terminateSimulation, fmi2True);

    // FMI 3.0 co-simulation: fmi3Discard, terminateSimulation, at t = 0.
    let f3 = Fmu3::load(&built_fmu3(MODEL)).unwrap();
    let i3 = f3.instantiate_co_simulation("walk3").unwrap();
    i3.enter_initialization_mode(Some(1e-6), 0.0, Some(1.0))
        .unwrap();
    i3.set_float64(&[f.vr("fall_height")], &[5.0]).unwrap();
    i3.exit_initialization_mode().unwrap();
    let s = i3.do_step(0.0, H);
    assert_eq!(s.status, fmi3Discard, "{s:?}");
    assert!(s.terminate_simulation);
    assert_eq!(s.last_successful_time, 0.0);
    let r = i3.messages().last().unwrap().clone();
    assert_eq!(r.status, fmi3Discard);
    assert!(r.message.contains("indicator 3"), "{r:?}");
}

#[test]
fn a_huge_input_before_the_strike_is_a_discard_the_instance_recovers_from() {
    let f = fmu();
    let reference = untouched(&f);
    let n = record(&f);
    let i = initialized(&f);
    let head = steps(&f, &i, 0, SAVE);
    let saved = i.get_state().unwrap();
    let t = SAVE as f64 * H;
    let (tau1, f5) = (f.vr("tau[1]"), f.vr("F[5]"));
    // Each of these inputs makes the walker's state non-physical before the strike: fmi2Discard
    // with the reason, fmi2Terminated true, the state kept at the last successful time.
    for (v, reason) in [
        (1e300, "non-finite value"),
        (1e12, "link spring has collapsed"),
        (1e8, "link spring has collapsed"),
    ] {
        i.set_real(&[tau1, f5], &[v, v]).unwrap();
        assert_eq!(i.do_step_status(t, H), fmi2Discard, "input {v}");
        let m = last(&i, fmi2Discard);
        assert!(
            m.contains(reason) && m.contains("fmi2Terminated is true"),
            "input {v}: {m}"
        );
        assert!(i.terminated().unwrap());
        let lst = i.last_successful_time().unwrap();
        assert!((t..t + H).contains(&lst), "last successful time {lst}");
        // The restored state (inputs included) goes through the strike as the untouched run.
        i.set_state(saved).unwrap();
        assert_eq!(steps(&f, &i, SAVE, END), reference[SAVE * n..], "input {v}");
        i.set_state(saved).unwrap();
    }
    // A NaN input is refused when set and changes nothing.
    assert!(i.set_real(&[tau1, f5], &[0.0, f64::NAN]).is_err());
    assert!(last(&i, fmi2Error).contains("F[5]"));
    assert_eq!(steps(&f, &i, SAVE, END), reference[SAVE * n..]);
    // And after a Discard, fmi2Reset gives the untouched instance back too.
    i.set_state(saved).unwrap();
    i.set_real(&[tau1], &[1e300]).unwrap();
    assert_eq!(i.do_step_status(t, H), fmi2Discard);
    i.reset().unwrap();
    i.setup_experiment(Some(1e-6), 0.0, Some(1.0)).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    assert_eq!(steps(&f, &i, 0, SAVE), head);
    i.free_state(saved).unwrap();
}

/// A Model Exchange instance initialized from the default start, in Continuous-Time Mode.
fn me_initialized(f: &Fmu) -> Instance<'_> {
    let i = f.instantiate_model_exchange("walk-me").unwrap();
    i.setup_experiment(None, 0.0, None).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    i.new_discrete_states().unwrap();
    i.enter_continuous_time_mode().unwrap();
    i
}

/// Forward Euler at 10 µs until the swing ankle is below the floor; returns the time.
fn euler_to_contact(f: &Fmu, i: &Instance) -> f64 {
    let nx = f.continuous_state_count();
    let (mut x, mut dx) = (vec![0.0; nx], vec![0.0; nx]);
    let sy = f.vr("swing_y");
    let mut y = [0.0];
    let mut k = 0;
    loop {
        i.get_continuous_states(&mut x).unwrap();
        i.get_derivatives(&mut dx).unwrap();
        for (x, d) in x.iter_mut().zip(&dx) {
            *x += 1e-5 * d;
        }
        k += 1;
        i.set_time(k as f64 * 1e-5).unwrap();
        i.set_continuous_states(&x).unwrap();
        i.completed_integrator_step().unwrap();
        i.get_real(&[sy], &mut y).unwrap();
        if y[0] < 0.0 {
            return k as f64 * 1e-5;
        }
        assert!(k < 10_000, "no contact within 0.1 s");
    }
}

fn me_snapshot(f: &Fmu, i: &Instance) -> Vec<u64> {
    let nx = f.continuous_state_count();
    let mut x = vec![0.0; nx];
    i.get_continuous_states(&mut x).unwrap();
    let mut all = snapshot(f, i);
    all.extend(x.iter().map(|v| v.to_bits()));
    all
}

#[test]
fn an_inconsistent_strike_in_model_exchange_is_refused_and_the_instance_recovers() {
    let f = fmu();
    let i = me_initialized(&f);
    let t = euler_to_contact(&f, &i);
    assert!((0.050..0.054).contains(&t), "contact at {t} s");
    let mut swing_armed = [0];
    let vr = f.vr("swing_armed");
    unsafe { (f.api.get_boolean)(i.c, &vr, 1, swing_armed.as_mut_ptr()) };
    assert_eq!(swing_armed, [fmi2True], "the strike is armed");
    let saved = i.get_state().unwrap();
    let bytes = i.serialize(saved).unwrap();
    let nx = f.continuous_state_count();
    let mut x0 = vec![0.0; nx];
    i.get_continuous_states(&mut x0).unwrap();
    // The strike the untouched instance applies.
    i.enter_event_mode().unwrap();
    let info = i.new_discrete_states().unwrap();
    assert_eq!(info.valuesOfContinuousStatesChanged, fmi2True);
    assert_eq!(integer(&f, &i, "n_strikes"), 1);
    let struck = me_snapshot(&f, &i);
    // Random joint velocities with the contact positions: some strikes have no consistent case
    // (docs/WALKING.md §10), and are refused with the deciding numbers logged.
    let mut seed: u64 = 12345;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut refused, mut applied) = (0, 0);
    for _ in 0..200 {
        i.set_state(saved).unwrap();
        let mut x = x0.clone();
        for v in &mut x[10..15] {
            *v = 4.0 * rnd() - 2.0;
        }
        for v in &mut x[15..20] {
            *v = 0.4 * rnd() - 0.2;
        }
        i.set_continuous_states(&x).unwrap();
        i.enter_event_mode().unwrap();
        let before = me_snapshot(&f, &i);
        match i.new_discrete_states() {
            Ok(_) => applied += 1,
            Err(e) => {
                assert_eq!(e.status, fmi2Error);
                let m = last(&i, fmi2Error);
                assert!(
                    m.contains("fmi2NewDiscreteStates") && m.contains("no consistent case"),
                    "{m}"
                );
                assert_eq!(
                    me_snapshot(&f, &i),
                    before,
                    "a refused strike changes nothing"
                );
                assert_eq!(integer(&f, &i, "n_strikes"), 0);
                refused += 1;
            }
        }
    }
    assert!(
        refused >= 3 && applied >= 150,
        "{refused} refused, {applied} applied"
    );
    // After the refusals, the restored state strikes as the untouched instance did.
    i.set_state(saved).unwrap();
    i.enter_event_mode().unwrap();
    i.new_discrete_states().unwrap();
    assert_eq!(me_snapshot(&f, &i), struck);
    // So does its serialized copy in another instance. A huge input at the strike (set in
    // Event Mode) does not enter the impact map: the strike is applied. The derivatives then
    // overflow (tau_sq = Σ τ² is infinite for |τ| = 1e300): fmi2GetDerivatives is fmi2Discard
    // with the reason, not an infinity handed over with fmi2OK, and the restore undoes it all.
    let j = me_initialized(&f);
    let s = j.deserialize(&bytes).unwrap();
    j.set_state(s).unwrap();
    j.enter_event_mode().unwrap();
    j.set_real(&[f.vr("F[5]"), f.vr("tau[1]")], &[1e300, -1e300])
        .unwrap();
    let info = j.new_discrete_states().unwrap();
    assert_eq!(info.valuesOfContinuousStatesChanged, fmi2True);
    assert_eq!(integer(&f, &j, "n_strikes"), 1);
    j.enter_continuous_time_mode().unwrap();
    let mut d = vec![-1.0; nx];
    let e = j.get_derivatives(&mut d).unwrap_err();
    assert_eq!(e.status, fmi2Discard);
    let m = last(&j, fmi2Discard);
    assert!(m.contains("non-finite value in derivatives"), "{m}");
    assert_eq!(d, vec![-1.0; nx], "a refused get writes nothing");
    j.set_state(s).unwrap();
    j.enter_event_mode().unwrap();
    j.new_discrete_states().unwrap();
    assert_eq!(me_snapshot(&f, &j), struck);
    // The instance is usable after a refusal: fmi2Reset and a fresh run strike again.
    i.reset().unwrap();
    i.setup_experiment(None, 0.0, None).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    i.new_discrete_states().unwrap();
    i.enter_continuous_time_mode().unwrap();
    assert_eq!(euler_to_contact(&f, &i), t);
    i.enter_event_mode().unwrap();
    i.new_discrete_states().unwrap();
    assert_eq!(me_snapshot(&f, &i), struck);
}

#[test]
fn fmu_states_round_trip_bit_for_bit_across_a_heel_strike() {
    let f = fmu();
    let n = record(&f);
    let i = initialized(&f);
    i.set_real(&[f.vr("tau[3]"), f.vr("F[1]")], &[1.5, -20.0])
        .unwrap();
    steps(&f, &i, 0, SAVE);
    let saved = i.get_state().unwrap();
    let bytes = i.serialize(saved).unwrap();
    let straight = steps(&f, &i, SAVE, END);
    // The window holds the strike: n_strikes (the first Integer output's neighbour) went 0 -> 1.
    assert_eq!(integer(&f, &i, "n_strikes"), 1);
    let strikes_at_start = {
        i.set_state(saved).unwrap();
        integer(&f, &i, "n_strikes")
    };
    assert_eq!(strikes_at_start, 0);
    // Restored in memory, with the same inputs (the state carries them): bit-identical.
    assert_eq!(steps(&f, &i, SAVE, END), straight);
    // Serialized, into this instance and into another one.
    let s2 = i.deserialize(&bytes).unwrap();
    i.set_state(s2).unwrap();
    assert_eq!(steps(&f, &i, SAVE, END), straight);
    let j = initialized(&f);
    let s3 = j.deserialize(&bytes).unwrap();
    j.set_state(s3).unwrap();
    assert_eq!(steps(&f, &j, SAVE, END), straight);
    // A state saved after the strike, in double support, round-trips too.
    i.set_state(saved).unwrap();
    steps(&f, &i, SAVE, 55);
    let after = i.get_state().unwrap();
    let tail = steps(&f, &i, 55, END);
    assert_eq!(tail, straight[(55 - SAVE) * n..]);
    i.set_state(after).unwrap();
    assert_eq!(steps(&f, &i, 55, END), tail);
    i.free_state(saved).unwrap();
    i.free_state(s2).unwrap();
    i.free_state(after).unwrap();

    // Model Exchange: a state saved at the contact, before fmi2NewDiscreteStates applies the
    // strike, in memory and serialized into another instance.
    let me = me_initialized(&f);
    euler_to_contact(&f, &me);
    let saved = me.get_state().unwrap();
    let bytes = me.serialize(saved).unwrap();
    let strike = |i: &Instance| {
        i.enter_event_mode().unwrap();
        i.new_discrete_states().unwrap();
        i.enter_continuous_time_mode().unwrap();
        let mut all = me_snapshot(&f, i);
        let nx = f.continuous_state_count();
        let (mut x, mut dx) = (vec![0.0; nx], vec![0.0; nx]);
        for _ in 0..10 {
            i.get_continuous_states(&mut x).unwrap();
            i.get_derivatives(&mut dx).unwrap();
            all.extend(dx.iter().map(|v| v.to_bits()));
            for (x, d) in x.iter_mut().zip(&dx) {
                *x += 1e-4 * d;
            }
            i.set_continuous_states(&x).unwrap();
            i.completed_integrator_step().unwrap();
        }
        all.extend(me_snapshot(&f, i));
        all
    };
    let straight = strike(&me);
    assert_eq!(integer(&f, &me, "n_strikes"), 1);
    me.set_state(saved).unwrap();
    assert_eq!(integer(&f, &me, "n_strikes"), 0);
    assert_eq!(strike(&me), straight);
    let other = me_initialized(&f);
    let s = other.deserialize(&bytes).unwrap();
    other.set_state(s).unwrap();
    assert_eq!(strike(&other), straight);
    // A Model Exchange state is refused by a Co-Simulation instance.
    assert!(j.deserialize(&bytes).is_err());
    last(&j, fmi2Error);
}

fn int32_3(f3: &Fmu3, i: &Instance3, vr: u32) -> i32 {
    let mut v = -1;
    let s = unsafe { (f3.api.get_int32)(i.c, &vr, 1, &mut v, 1) };
    assert_eq!(s, fmi3OK);
    v
}

#[test]
fn fmi3_states_round_trip_bit_for_bit_across_a_heel_strike() {
    let f = fmu();
    let f3 = Fmu3::load(&built_fmu3(MODEL)).unwrap();
    let (reals, _, _) = outputs(&f);
    let strikes = f.vr("n_strikes");
    let leg = f.vr("stance_leg");
    let run = |i: &Instance3, from: usize, to: usize| {
        let mut y = vec![0.0; reals.len()];
        let mut all = Vec::new();
        for k in from..to {
            let s = i.do_step(k as f64 * H, H);
            assert_eq!(s.status, fmi3OK, "step {k}");
            assert!(!s.terminate_simulation && !s.early_return);
            i.get_float64(&reals, &mut y).unwrap();
            all.extend(y.iter().map(|v| v.to_bits()));
            all.push(int32_3(&f3, i, strikes) as u64);
            all.push(int32_3(&f3, i, leg) as u64);
        }
        all
    };
    let start = |name: &str| {
        let i = f3.instantiate_co_simulation(name).unwrap();
        i.set_float64(&[f.vr("tau[3]")], &[1.5]).unwrap();
        i.enter_initialization_mode(Some(1e-6), 0.0, Some(1.0))
            .unwrap();
        i.exit_initialization_mode().unwrap();
        i
    };
    let i = start("walk3");
    let head = run(&i, 0, SAVE);
    let saved = i.get_state().unwrap();
    let bytes = i.serialize(saved).unwrap();
    let straight = run(&i, SAVE, END);
    assert_eq!(int32_3(&f3, &i, strikes), 1, "the window holds the strike");
    i.set_state(saved).unwrap();
    assert_eq!(int32_3(&f3, &i, strikes), 0);
    assert_eq!(run(&i, SAVE, END), straight);
    let other = start("other");
    let s = other.deserialize(&bytes).unwrap();
    other.set_state(s).unwrap();
    assert_eq!(run(&other, SAVE, END), straight);
    i.free_state(saved).unwrap();

    // And the FMI 3.0 run is the FMI 2.0 one, bit for bit.
    let i2 = initialized(&f);
    i2.set_real(&[f.vr("tau[3]")], &[1.5]).unwrap();
    let mut y = vec![0.0; reals.len()];
    let mut all2 = Vec::new();
    for k in 0..END {
        i2.do_step(k as f64 * H, H).unwrap();
        i2.get_real(&reals, &mut y).unwrap();
        all2.extend(y.iter().map(|v| v.to_bits()));
        all2.push(integer(&f, &i2, "n_strikes") as u64);
        all2.push(integer(&f, &i2, "stance_leg") as u64);
    }
    assert_eq!([head, straight].concat(), all2);
}

#[test]
fn walking_instances_on_threads_match_one_by_one() {
    let f = std::sync::Arc::new(fmu());
    let inputs = |k: usize| [(k as f64 - 3.5) * 0.5, (k as f64) * -4.0];
    let alone = |f: &Fmu, k: usize| {
        let i = initialized(f);
        i.set_real(&[f.vr("tau[2]"), f.vr("F[1]")], &inputs(k))
            .unwrap();
        steps(f, &i, 0, END)
    };
    let expected: Vec<Vec<u64>> = (0..8).map(|k| alone(&f, k)).collect();
    let got: Vec<Vec<u64>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..4)
            .map(|t| {
                let f = &f;
                s.spawn(move || {
                    // Two instances per thread, stepped in turn.
                    let (a, b) = (initialized(f), initialized(f));
                    a.set_real(&[f.vr("tau[2]"), f.vr("F[1]")], &inputs(2 * t))
                        .unwrap();
                    b.set_real(&[f.vr("tau[2]"), f.vr("F[1]")], &inputs(2 * t + 1))
                        .unwrap();
                    let (mut ya, mut yb) = (Vec::new(), Vec::new());
                    for k in 0..END {
                        ya.extend(steps(f, &a, k, k + 1));
                        yb.extend(steps(f, &b, k, k + 1));
                    }
                    [ya, yb]
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    assert_eq!(got, expected);
    // Every run went through a strike.
    let n = record(&f);
    let (r, _, _) = outputs(&f);
    for run in &expected {
        let last = &run[run.len() - n..];
        assert_eq!(last[r.len() + 1], 1, "n_strikes at the end");
    }
}

/// FMI 2.0 allows fmi2GetReal, fmi2GetInteger and fmi2GetBoolean in Initialization Mode (and
/// Model Exchange's fmi2GetEventIndicators), and importers use them there
/// (libcosim's observers read every observed variable, and abort the process on a refusal). The
/// walker's discrete states hold valid values from instantiation on (stance_leg 1).
#[test]
fn calculated_outputs_can_be_read_in_initialization_mode() {
    let f = fmu();
    let i = f.instantiate("walk").unwrap();
    i.setup_experiment(Some(1e-6), 0.0, Some(1.0)).unwrap();
    i.enter_initialization_mode().unwrap();
    let mut e = [0.0];
    let r = i.get_real(&[f.vr("E_total")], &mut e);
    assert!(r.is_ok(), "fmi2GetReal(E_total): {:?}", i.messages().last());
    assert_eq!(integer(&f, &i, "stance_leg"), 1);
    assert_eq!(integer(&f, &i, "n_strikes"), 0);
    i.exit_initialization_mode().unwrap();

    let me = f.instantiate_model_exchange("walk-me").unwrap();
    me.setup_experiment(None, 0.0, None).unwrap();
    me.enter_initialization_mode().unwrap();
    // fmi2GetDerivatives is not among the calls FMI 2.0 allows in Initialization Mode (FMI 3.0
    // allows its counterpart); the event indicators are.
    let mut z = [0.0; 4];
    let r = me.get_event_indicators(&mut z);
    assert!(
        r.is_ok(),
        "fmi2GetEventIndicators: {:?}",
        me.messages().last()
    );
}
