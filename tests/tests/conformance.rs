//! FMI 2.0 conformance of both FMUs where the standard is easy to get wrong: what the
//! quantities read after a step with input derivatives describe, start values that
//! initialization keeps or replaces, status queries the slave cannot answer, which discarded
//! steps ask to terminate, bounds of every base type, derivatives of order 2, and one log line
//! per call.

use exo_tests::built_fmu;
use fmi::*;
use fmu_import::{Fmu, Instance};

fn load(model: &str) -> Fmu {
    Fmu::load(&built_fmu(model)).expect("the FMU loads")
}

fn initialized<'a>(f: &'a Fmu, name: &str) -> Instance<'a> {
    let i = f.instantiate(name).unwrap();
    i.setup_experiment(Some(1e-10), 0.0, None).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    i
}

fn get(i: &Instance, names: &[&str]) -> Vec<f64> {
    let vrs = i.fmu.vrs(names);
    let mut out = vec![0.0; vrs.len()];
    i.get_real(&vrs, &mut out).unwrap();
    out
}

fn output_derivatives(i: &Instance, names: &[&str]) -> Vec<f64> {
    let vrs = i.fmu.vrs(names);
    let orders = vec![1; vrs.len()];
    let mut out = vec![f64::NAN; vrs.len()];
    let s = unsafe {
        (i.fmu.api.get_real_output_derivatives)(
            i.c,
            vrs.as_ptr(),
            vrs.len(),
            orders.as_ptr(),
            out.as_mut_ptr(),
        )
    };
    assert_eq!(s, fmi2OK, "{:?}", i.messages().last());
    out
}

fn set_input_derivative(i: &Instance, name: &str, order: i32, value: f64) -> fmi2Status {
    let vr = [i.fmu.vr(name)];
    unsafe {
        (i.fmu.api.set_real_input_derivatives)(
            i.c,
            vr.as_ptr(),
            1,
            [order].as_ptr(),
            [value].as_ptr(),
        )
    }
}

fn directional(i: &Instance, unknowns: &[&str], known: &str) -> Vec<f64> {
    let u = i.fmu.vrs(unknowns);
    let k = [i.fmu.vr(known)];
    let mut out = vec![f64::NAN; u.len()];
    let s = unsafe {
        (i.fmu.api.get_directional_derivative)(
            i.c,
            u.as_ptr(),
            u.len(),
            k.as_ptr(),
            1,
            [1.0].as_ptr(),
            out.as_mut_ptr(),
        )
    };
    assert_eq!(s, fmi2OK);
    out
}

fn assert_close(a: &[f64], b: &[f64], rel: f64, what: &str) {
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for (x, y) in a.iter().zip(b) {
        assert!(
            (x - y).abs() <= rel * scale,
            "{what}: {a:?} against {b:?} (relative {rel})"
        );
    }
}

/// After a step whose input ramped (fmi2SetRealInputDerivatives), the output derivatives, the
/// outputs and the directional derivatives all describe the end of the step, where the ramp has
/// brought the input: d(velocity)/dt from fmi2GetRealOutputDerivatives equals the acceleration
/// from fmi2GetReal, and both equal those of an instance whose input is set to the ramp's end
/// value directly.
fn ramped_step_is_seen_at_its_end(
    model: &str,
    input: &str,
    velocities: &[&str],
    accelerations: &[&str],
    rate: f64,
) {
    let f = load(model);
    let h = 0.01;
    let a = initialized(&f, "ramp");
    let u0 = get(&a, &[input])[0];
    assert_eq!(set_input_derivative(&a, input, 1, rate), fmi2OK);
    a.do_step(0.0, h).unwrap();
    let dv = output_derivatives(&a, velocities);
    let acc = get(&a, accelerations);
    assert_close(
        &dv,
        &acc,
        1e-9,
        "output derivatives against the accelerations",
    );
    // The importer's input value is not changed; the ramp's end value is what applies now.
    assert_eq!(get(&a, &[input])[0], u0);
    // An instance at the same state with the input set to the ramp's end value.
    let state = a.get_state().unwrap();
    let bytes = a.serialize(state).unwrap();
    let b = f.instantiate("set").unwrap();
    let sb = b.deserialize(&bytes).unwrap();
    b.set_state(sb).unwrap();
    assert_close(
        &output_derivatives(&b, velocities),
        &acc,
        1e-9,
        "restored in another instance",
    );
    b.set_real(&[f.vr(input)], &[u0 + rate * h]).unwrap();
    assert_close(
        &get(&b, accelerations),
        &acc,
        1e-9,
        "input set to the ramp's end",
    );
    assert_close(
        &output_derivatives(&b, velocities),
        &acc,
        1e-9,
        "output derivatives there",
    );
    // The directional derivatives are taken at the same point (the accelerations are linear in
    // the input, so compare the outputs they predict).
    let da = directional(&a, accelerations, input);
    let db = directional(&b, accelerations, input);
    assert_close(&da, &db, 1e-6, "directional derivatives");
    // Setting the input again ends the ramp: the values as set apply.
    a.set_real(&[f.vr(input)], &[u0]).unwrap();
    let acc_u0 = get(&a, accelerations);
    assert!(
        acc_u0
            .iter()
            .zip(&acc)
            .any(|(x, y)| (x - y).abs() > 1e-6 * y.abs().max(1.0)),
        "the ramp moved the accelerations: {acc_u0:?} vs {acc:?}"
    );
    assert_close(
        &output_derivatives(&a, velocities),
        &acc_u0,
        1e-9,
        "after a set",
    );
}

#[test]
fn passive_exo5_output_derivatives_after_a_ramped_step_see_the_ramp_end() {
    ramped_step_is_seen_at_its_end(
        "PassiveExo5",
        "tau[1]",
        &["dphi[1]", "dphi[2]", "dxi[1]"],
        &["ddphi[1]", "ddphi[2]", "ddxi[1]"],
        2000.0,
    );
}

#[test]
fn knee_exo4bar_output_derivatives_after_a_ramped_step_see_the_ramp_end() {
    ramped_step_is_seen_at_its_end(
        "KneeExo4Bar",
        "tau_crank",
        &["dphi_crank", "w_thigh", "w_torso"],
        &["ddphi_crank", "dw_thigh", "dw_torso"],
        200.0,
    );
}

/// Exact start values are kept bit for bit; the states initialization may replace are
/// initial="approx", and what replaced them is logged.
#[test]
fn exact_start_values_are_kept_and_replaced_ones_are_logged() {
    for model in ["PassiveExo5", "KneeExo4Bar", "PassiveExo5Walk"] {
        let f = load(model);
        let i = f.instantiate("init").unwrap();
        unsafe { (f.api.set_debug_logging)(i.c, fmi2True, 0, std::ptr::null()) };
        i.setup_experiment(None, 0.0, None).unwrap();
        if model != "KneeExo4Bar" {
            i.set_boolean(&[f.vr("init_equilibrium")], &[true]).unwrap();
        } else {
            // A start 2 mm above the equilibrium height (init_equilibrium is on by default).
            let v =
                f.md.model_variables
                    .iter()
                    .find(|v| v.name == "y_hip")
                    .unwrap();
            let model_description::VariableKind::Real { start: Some(y), .. } = v.kind else {
                panic!("y_hip has a start value")
            };
            i.set_real(&[f.vr("y_hip")], &[y + 2e-3]).unwrap();
        }
        i.enter_initialization_mode().unwrap();
        let exact: Vec<_> =
            f.md.model_variables
                .iter()
                .filter(|v| {
                    v.initial == Some(model_description::Initial::Exact)
                        && matches!(v.kind, model_description::VariableKind::Real { .. })
                })
                .collect();
        assert!(exact.len() > 20, "{model}: {}", exact.len());
        let before: Vec<f64> = exact
            .iter()
            .map(|v| {
                let mut x = [0.0];
                i.get_real(&[v.value_reference], &mut x).unwrap();
                x[0]
            })
            .collect();
        i.exit_initialization_mode().unwrap();
        for (v, b) in exact.iter().zip(&before) {
            let mut x = [0.0];
            i.get_real(&[v.value_reference], &mut x).unwrap();
            assert_eq!(x[0].to_bits(), b.to_bits(), "{model}: {} changed", v.name);
        }
        let approx: Vec<_> =
            f.md.model_variables
                .iter()
                .filter(|v| v.initial == Some(model_description::Initial::Approx))
                .map(|v| v.name.clone())
                .collect();
        assert!(
            !approx.is_empty(),
            "{model} has states initialization replaces"
        );
        let log: Vec<_> = i
            .messages()
            .into_iter()
            .filter(|m| m.category == "logInitialization")
            .collect();
        assert_eq!(log.len(), 1, "{model}: {log:?}");
        for name in &approx {
            assert!(
                log[0].message.contains(&format!("{name} ")),
                "{model}: {name} in {:?}",
                log[0].message
            );
        }
    }
}

/// fmi2Get*Status for a kind the slave cannot answer is fmi2Discard with a logged reason and
/// leaves the instance as it was (FMI 2.0.4, section 4.2.3).
#[test]
fn status_queries_the_slave_cannot_answer_are_discard() {
    let f = load("PassiveExo5");
    let i = initialized(&f, "status");
    i.do_step(0.0, 1e-3).unwrap();
    let mut st = fmi2OK;
    let mut r = 0.0;
    let mut n = 0;
    let mut b = fmi2False;
    let mut s: fmi2String = std::ptr::null();
    unsafe {
        assert_eq!(
            (f.api.get_status)(i.c, fmi2PendingStatus, &mut st),
            fmi2Discard
        );
        assert_eq!(
            (f.api.get_real_status)(i.c, fmi2Terminated, &mut r),
            fmi2Discard
        );
        assert_eq!(
            (f.api.get_integer_status)(i.c, fmi2DoStepStatus, &mut n),
            fmi2Discard
        );
        assert_eq!(
            (f.api.get_boolean_status)(i.c, fmi2LastSuccessfulTime, &mut b),
            fmi2Discard
        );
        assert_eq!(
            (f.api.get_string_status)(i.c, fmi2DoStepStatus, &mut s),
            fmi2Discard
        );
        // The kinds it answers.
        assert_eq!((f.api.get_status)(i.c, fmi2DoStepStatus, &mut st), fmi2OK);
        assert_eq!(
            (f.api.get_real_status)(i.c, fmi2LastSuccessfulTime, &mut r),
            fmi2OK
        );
        assert_eq!(r, 1e-3);
        assert_eq!(
            (f.api.get_boolean_status)(i.c, fmi2Terminated, &mut b),
            fmi2OK
        );
        assert_eq!(b, fmi2False);
    }
    let m = i.messages();
    let discards: Vec<_> = m.iter().filter(|r| r.status == fmi2Discard).collect();
    assert_eq!(discards.len(), 5, "{m:?}");
    assert!(discards
        .iter()
        .all(|r| r.category == "logStatusDiscard" && r.message.contains("cannot be answered")));
    // The instance goes on.
    i.do_step(1e-3, 1e-3).unwrap();
}

/// Integer bounds are checked when the value is set, as Real ones are: a refused set names the
/// variable and its bound and changes nothing.
#[test]
fn integer_bounds_are_checked_at_set_time() {
    for model in ["PassiveExo5", "KneeExo4Bar", "PassiveExo5Walk"] {
        let f = load(model);
        let i = f.instantiate("bounds").unwrap();
        let steps = f.vr("solver_max_steps");
        let solver = f.vr("solver");
        let e = i.set_integer(&[steps], &[0]).unwrap_err();
        assert_eq!(e.status, fmi2Error);
        let msg = i.messages().last().unwrap().message.clone();
        assert!(
            msg.contains("solver_max_steps") && msg.contains("minimum 1"),
            "{msg}"
        );
        assert_eq!(
            i.set_integer(&[solver], &[7]).unwrap_err().status,
            fmi2Error
        );
        let msg = i.messages().last().unwrap().message.clone();
        assert!(msg.contains("solver") && msg.contains("maximum 6"), "{msg}");
        assert_eq!(
            i.set_integer(&[solver], &[-1]).unwrap_err().status,
            fmi2Error
        );
        // All or nothing: a valid value before the refused one is not written.
        assert!(i.set_integer(&[solver, steps], &[2, 0]).is_err());
        let mut v = [7];
        i.enter_initialization_mode().unwrap();
        unsafe { (f.api.get_integer)(i.c, [solver].as_ptr(), 1, v.as_mut_ptr()) };
        assert_eq!(v[0], 0, "{model}: the refused batch changed solver");
        i.exit_initialization_mode().unwrap();
        i.set_integer(&[], &[]).unwrap();
    }
    // The knee's four-bar branch is -1 or +1.
    let f = load("KneeExo4Bar");
    let i = f.instantiate("branch").unwrap();
    assert!(i.set_integer(&[f.vr("branch")], &[2]).is_err());
    i.set_integer(&[f.vr("branch")], &[-1]).unwrap();
}

/// Derivatives of order 2 and more are accepted with fmi2Warning and a logged reason, and
/// ignored: the step equals one without them. Order 1 in the same call still applies.
#[test]
fn input_derivatives_of_order_two_are_ignored_with_a_warning() {
    let f = load("PassiveExo5");
    let a = initialized(&f, "order2");
    let b = initialized(&f, "order1");
    let tau = [f.vr("tau[1]"), f.vr("tau[2]")];
    let s = unsafe {
        (f.api.set_real_input_derivatives)(
            a.c,
            tau.as_ptr(),
            2,
            [1, 2].as_ptr(),
            [300.0, 5e4].as_ptr(),
        )
    };
    assert_eq!(s, fmi2Warning);
    let w = a.messages().last().unwrap().clone();
    assert_eq!(
        (w.status, w.category.as_str()),
        (fmi2Warning, "logStatusWarning")
    );
    assert!(w.message.contains("order 2 of tau[2]"), "{}", w.message);
    assert_eq!(set_input_derivative(&b, "tau[1]", 1, 300.0), fmi2OK);
    a.do_step(0.0, 0.01).unwrap();
    b.do_step(0.0, 0.01).unwrap();
    let names = ["phi[1]", "phi[2]", "dphi[1]", "dphi[2]"];
    let (xa, xb) = (get(&a, &names), get(&b, &names));
    assert_eq!(xa, xb);
    // Order 0 is not a derivative.
    assert_eq!(set_input_derivative(&a, "tau[1]", 0, 1.0), fmi2Error);
}

/// With logging on, each call logs exactly one line in category logCalls.
#[test]
fn each_call_logs_one_line() {
    let f = load("PassiveExo5");
    let i = f.instantiate("calls").unwrap();
    unsafe { (f.api.set_debug_logging)(i.c, fmi2True, 0, std::ptr::null()) };
    let calls = |i: &Instance| {
        i.messages()
            .iter()
            .filter(|m| m.category == "logCalls")
            .count()
    };
    let mut n = calls(&i);
    let mut once = |what: &str, i: &Instance| {
        let now = calls(i);
        assert_eq!(
            now,
            n + 1,
            "{what} logged {} lines: {:?}",
            now - n,
            &i.messages()[n..]
        );
        n = now;
    };
    i.setup_experiment(Some(1e-6), 0.0, Some(1.0)).unwrap();
    once("fmi2SetupExperiment", &i);
    let setup = i
        .messages()
        .into_iter()
        .rev()
        .find(|m| m.category == "logCalls")
        .unwrap();
    assert!(
        setup.message.contains("tolerance=0.000001") && setup.message.contains("stopTime=1"),
        "{}",
        setup.message
    );
    i.set_real(&[f.vr("tau[1]")], &[1.0]).unwrap();
    once("fmi2SetReal", &i);
    i.enter_initialization_mode().unwrap();
    once("fmi2EnterInitializationMode", &i);
    i.exit_initialization_mode().unwrap();
    once("fmi2ExitInitializationMode", &i);
    i.do_step(0.0, 1e-3).unwrap();
    once("fmi2DoStep", &i);
    get(&i, &["phi[1]"]);
    once("fmi2GetReal", &i);
    i.terminate().unwrap();
    once("fmi2Terminate", &i);
}
