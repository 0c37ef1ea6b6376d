//! FMI 2.0 Model Exchange through the C API of the packaged FMUs: a fixed-step importer agrees
//! with the FMU's own co-simulation, the derivatives are the declared derivative variables, the
//! directional derivatives of the derivatives match central differences, the nominals are the
//! declared ones, the state machine and the arguments are checked, FMU states round-trip, the
//! knee's contact switches and time events are reported, and instances on threads give the
//! one-by-one results.

use exo_tests::built_fmu;
use fmi::*;
use fmu_import::{Fmu, Instance};

fn last_error(i: &Instance) -> String {
    let m = i.messages();
    let r = m.last().expect("a refusal is logged");
    assert_eq!(r.status, fmi2Error, "{r:?}");
    assert_eq!(r.category, "logStatusError", "{r:?}");
    r.message.clone()
}

/// A Model Exchange instance with the start values `start` (by name), initialized, after the
/// event iteration, in Continuous-Time Mode at t = 0.
fn me_instance<'a>(f: &'a Fmu, start: &[(&str, f64)]) -> Instance<'a> {
    let i = f.instantiate_model_exchange("me").unwrap();
    i.setup_experiment(None, 0.0, None).unwrap();
    set_start(f, &i, start);
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    let info = i.new_discrete_states().unwrap();
    assert_eq!(info.newDiscreteStatesNeeded, fmi2False);
    assert_eq!(info.terminateSimulation, fmi2False);
    i.enter_continuous_time_mode().unwrap();
    i
}

/// Sets start values by name, each through the setter of its base type.
fn set_start(f: &Fmu, i: &Instance, start: &[(&str, f64)]) {
    for (name, v) in start {
        let var =
            f.md.model_variables
                .iter()
                .find(|v| v.name == *name)
                .unwrap();
        let vr = [var.value_reference];
        match var.kind {
            model_description::VariableKind::Boolean { .. } => i.set_boolean(&vr, &[*v != 0.0]),
            model_description::VariableKind::Integer { .. } => i.set_integer(&vr, &[*v as i32]),
            _ => i.set_real(&vr, &[*v]),
        }
        .unwrap();
    }
}

/// ẋ at (t, x) through the C API.
fn f(i: &Instance, t: f64, x: &[f64]) -> Vec<f64> {
    let mut dx = vec![0.0; x.len()];
    i.set_time(t).unwrap();
    i.set_continuous_states(x).unwrap();
    i.get_derivatives(&mut dx).unwrap();
    dx
}

/// Classical Runge–Kutta 4 with step h from `t0` for `duration`, as a fixed-step importer does
/// it: the states after each step of 1 ms.
fn rk4(i: &Instance, nx: usize, h: f64, t0: f64, duration: f64) -> Vec<Vec<f64>> {
    let mut x = vec![0.0; nx];
    i.get_continuous_states(&mut x).unwrap();
    let n = (duration / h).round() as usize;
    let per_ms = (1e-3 / h).round() as usize;
    let mut out = Vec::new();
    let axpy = |x: &[f64], a: f64, k: &[f64]| -> Vec<f64> {
        x.iter().zip(k).map(|(x, k)| x + a * k).collect()
    };
    for s in 0..n {
        let t = t0 + s as f64 * h;
        let k1 = f(i, t, &x);
        let k2 = f(i, t + h / 2.0, &axpy(&x, h / 2.0, &k1));
        let k3 = f(i, t + h / 2.0, &axpy(&x, h / 2.0, &k2));
        let k4 = f(i, t + h, &axpy(&x, h, &k3));
        for j in 0..nx {
            x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        }
        i.set_time(t + h).unwrap();
        i.set_continuous_states(&x).unwrap();
        let (event, stop) = i.completed_integrator_step().unwrap();
        assert!(!event && !stop);
        if (s + 1) % per_ms == 0 {
            out.push(x.clone());
        }
    }
    out
}

/// The same run through the FMU's co-simulation at rtol 1e-10: the values of `names` after each
/// 1 ms step.
fn co_simulation(f: &Fmu, start: &[(&str, f64)], names: &[String], t_end: f64) -> Vec<Vec<f64>> {
    let i = f.instantiate("cs").unwrap();
    i.setup_experiment(Some(1e-10), 0.0, None).unwrap();
    i.set_real(&[f.vr("solver_atol")], &[1e-12]).unwrap();
    set_start(f, &i, start);
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    let vrs = f.vrs(names);
    let n = (t_end / 1e-3).round() as usize;
    (0..n)
        .map(|k| {
            i.do_step(k as f64 * 1e-3, 1e-3).unwrap();
            let mut y = vec![0.0; vrs.len()];
            i.get_real(&vrs, &mut y).unwrap();
            y
        })
        .collect()
}

/// The names of the continuous states in Model Exchange order (the state each `<Derivatives>`
/// entry is the derivative of).
fn state_names(f: &Fmu) -> Vec<String> {
    f.md.model_structure
        .derivatives
        .iter()
        .map(|u| {
            let der = &f.md.model_variables[u.index as usize - 1];
            let state = match &der.kind {
                model_description::VariableKind::Real { derivative, .. } => {
                    derivative.expect("a derivative")
                }
                _ => panic!("{} is not Real", der.name),
            };
            f.md.model_variables[state as usize - 1].name.clone()
        })
        .collect()
}

fn rk4_agrees_with_co_simulation(model: &str, start: &[(&str, f64)], t_end: f64, bound: f64) {
    let fmu = Fmu::load(&built_fmu(model)).unwrap();
    let names = state_names(&fmu);
    let nx = fmu.continuous_state_count();
    assert_eq!(names.len(), nx);
    let me = me_instance(&fmu, start);
    let a = rk4(&me, nx, 1e-4, 0.0, t_end);
    let b = co_simulation(&fmu, start, &names, t_end);
    assert_eq!(a.len(), b.len());
    let mut worst = (0.0f64, String::new());
    let mut worst_effort = (0.0f64, String::new());
    let mut moved = 0.0f64;
    // The effort integrals' rates have kinks where a power changes sign (max(P, 0)), which both
    // integrators cross to second order only, and the co-simulation leaves them out of its
    // error control: they are compared to 1e-6 of the run's largest work integral (for the
    // works) or torque integral (for J_tau2, J_motor2).
    let effort =
        |n: &str| n.starts_with("W_human") || n.starts_with("W_motor") || n.starts_with("J_");
    let scale = |prefix: &str| {
        b.iter()
            .flat_map(|r| {
                names
                    .iter()
                    .zip(r)
                    .filter(|(n, _)| n.starts_with(prefix))
                    .map(|(_, v)| v.abs())
            })
            .fold(0.0f64, f64::max)
    };
    let (work_scale, sq_scale) = (scale("W_").max(1e-3), scale("J_").max(1e-3));
    for (ra, rb) in a.iter().zip(&b) {
        for (k, name) in names.iter().enumerate() {
            let d = (ra[k] - rb[k]).abs();
            if effort(name) {
                let rel = d / if name.starts_with('J') {
                    sq_scale
                } else {
                    work_scale
                };
                if rel > worst_effort.0 {
                    worst_effort = (rel, name.clone());
                }
                continue;
            }
            if d > worst.0 {
                worst = (d, name.clone());
            }
            if name.starts_with("phi") || name.starts_with("theta") {
                moved = moved.max((rb[k] - b[0][k]).abs());
            }
        }
    }
    eprintln!(
        "{model}: RK4 through Model Exchange vs co-simulation: worst {:.2e} in {}",
        worst.0, worst.1
    );
    assert!(
        worst.0 < bound,
        "{model}: {} differs by {:.3e}",
        worst.1,
        worst.0
    );
    assert!(moved > 1e-3, "{model}: the run should move ({moved})");
    eprintln!(
        "{model}: effort integrals: worst {:.2e} of their scale in {}",
        worst_effort.0, worst_effort.1
    );
    assert!(
        worst_effort.0 < 1e-6,
        "{model}: {} differs by {:.3e} of its scale",
        worst_effort.1,
        worst_effort.0
    );
}

#[test]
fn a_fixed_step_model_exchange_importer_agrees_with_the_co_simulation() {
    // PassiveExo5 swinging from a bent knee under a hip torque; KneeExo4Bar dropped from 7 cm
    // above its standing height with the thigh and the crank swinging, for the 0.1 s before its
    // foot lands (RK4's fixed step does not resolve the contact). RK4 at h = 0.1 ms against
    // DOPRI5 at rtol 1e-10.
    rk4_agrees_with_co_simulation(
        "PassiveExo5",
        &[("phi[2]", 0.3), ("phi[4]", -0.2), ("tau[3]", 2.0)],
        0.1,
        1e-8,
    );
    rk4_agrees_with_co_simulation(
        "KneeExo4Bar",
        &[
            ("init_equilibrium", 0.0),
            ("y_hip", 0.93),
            ("w_thigh", 2.0),
            ("dphi_crank", -3.0),
        ],
        0.1,
        1e-8,
    );
}

#[test]
fn the_derivatives_are_the_declared_derivative_variables() {
    for model in ["PassiveExo5", "KneeExo4Bar", "PassiveExo5Walk"] {
        let fmu = Fmu::load(&built_fmu(model)).unwrap();
        let start: &[(&str, f64)] = if model != "KneeExo4Bar" {
            &[
                ("phi[2]", 0.3),
                ("dphi[4]", 1.5),
                ("tau[1]", 3.0),
                ("F[2]", 20.0),
            ]
        } else {
            &[("theta_torso", 0.05), ("w_thigh", 0.7), ("tau_stab", 5.0)]
        };
        let i = me_instance(&fmu, start);
        let nx = fmu.continuous_state_count();
        let mut dx = vec![0.0; nx];
        i.set_time(0.01).unwrap();
        i.get_derivatives(&mut dx).unwrap();
        let ders: Vec<u32> = fmu
            .md
            .model_structure
            .derivatives
            .iter()
            .map(|u| fmu.md.model_variables[u.index as usize - 1].value_reference)
            .collect();
        let mut y = vec![0.0; nx];
        i.get_real(&ders, &mut y).unwrap();
        for k in 0..nx {
            assert!(
                (dx[k] - y[k]).abs() <= 1e-12 * (1.0 + y[k].abs()),
                "{model}: derivative {k}: fmi2GetDerivatives {} vs fmi2GetReal {}",
                dx[k],
                y[k]
            );
        }
        assert!(dx.iter().any(|d| *d != 0.0));
    }
}

#[test]
fn directional_derivatives_of_the_derivatives_match_central_differences() {
    for model in ["PassiveExo5", "KneeExo4Bar", "PassiveExo5Walk"] {
        let fmu = Fmu::load(&built_fmu(model)).unwrap();
        let start: &[(&str, f64)] = if model == "PassiveExo5" {
            &[("phi[2]", 0.3), ("phi[4]", -0.2), ("dphi[3]", 0.8)]
        } else if model == "PassiveExo5Walk" {
            // The walker's default posture (its swing foot clear of the floor), moving.
            &[("dphi[3]", 0.8), ("dphi[2]", -0.5), ("tau[1]", 3.0)]
        } else {
            // Off the floor: the stiff contact and the steep stiction law are where no
            // difference quotient is accurate.
            &[
                ("init_equilibrium", 0.0),
                ("y_hip", 0.93),
                ("w_thigh", 2.0),
                ("dphi_crank", -3.0),
            ]
        };
        let i = me_instance(&fmu, start);
        let nx = fmu.continuous_state_count();
        let mut x = vec![0.0; nx];
        i.get_continuous_states(&mut x).unwrap();
        let states = fmu.vrs(&state_names(&fmu));
        let ders: Vec<u32> = fmu
            .md
            .model_structure
            .derivatives
            .iter()
            .map(|u| fmu.md.model_variables[u.index as usize - 1].value_reference)
            .collect();
        let mut nominal = vec![0.0; nx];
        i.get_nominals(&mut nominal).unwrap();
        // Each state direction, scaled by its nominal value.
        let mut worst = 0.0f64;
        for j in 0..nx {
            let mut out = vec![0.0; nx];
            i.get_directional_derivative(&ders, &[states[j]], &[1.0], &mut out)
                .unwrap();
            let eps = 1e-5 * nominal[j];
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[j] += eps;
            xm[j] -= eps;
            let fp = f(&i, 0.0, &xp);
            let fm = f(&i, 0.0, &xm);
            i.set_continuous_states(&x).unwrap();
            for k in 0..nx {
                let fd = (fp[k] - fm[k]) / (2.0 * eps);
                let scale = 1.0 + fd.abs().max(out[k].abs());
                worst = worst.max((out[k] - fd).abs() / scale);
            }
        }
        eprintln!("{model}: directional derivatives vs central differences: {worst:.2e}");
        assert!(worst < 1e-6, "{model}: {worst:.3e}");
    }
}

#[test]
fn nominals_are_the_declared_ones_and_event_indicators_are_counted() {
    for (model, nx, nz) in [
        ("PassiveExo5", 25, 0),
        ("KneeExo4Bar", 18, 6),
        ("PassiveExo5Walk", 25, 4),
    ] {
        let fmu = Fmu::load(&built_fmu(model)).unwrap();
        assert_eq!(fmu.continuous_state_count(), nx);
        assert_eq!(fmu.md.number_of_event_indicators, nz);
        let me = fmu
            .md
            .model_exchange
            .as_ref()
            .expect("a ModelExchange element");
        assert_eq!(me.model_identifier, model);
        let i = fmu.instantiate_model_exchange("nominals").unwrap();
        // Allowed before initialization.
        let mut nominal = vec![0.0; nx];
        i.get_nominals(&mut nominal).unwrap();
        for (k, name) in state_names(&fmu).iter().enumerate() {
            let v = fmu
                .md
                .model_variables
                .iter()
                .find(|v| &v.name == name)
                .unwrap();
            let declared = match &v.kind {
                model_description::VariableKind::Real { nominal, .. } => nominal.unwrap_or(1.0),
                _ => unreachable!(),
            };
            assert_eq!(nominal[k], declared, "{model} {name}");
        }
        if model != "KneeExo4Bar" {
            // Lengths and angles differ by an order of magnitude.
            let names = state_names(&fmu);
            let at = |n: &str| nominal[names.iter().position(|m| m == n).unwrap()];
            assert_eq!((at("phi[1]"), at("xi[1]"), at("W_in")), (1.0, 0.1, 10.0));
        }
    }
}

#[test]
fn model_exchange_misuse_is_refused_with_a_reason_and_changes_nothing() {
    let fmu = Fmu::load(&built_fmu("PassiveExo5")).unwrap();
    let api = &fmu.api;
    let nx = fmu.continuous_state_count();
    let i = fmu.instantiate_model_exchange("misuse").unwrap();
    let mut dx = vec![0.0; nx];
    // Before initialization.
    assert!(i.get_derivatives(&mut dx).is_err());
    assert!(last_error(&i).contains("not allowed in state Instantiated"));
    assert!(i.set_time(0.1).is_err());
    // A Co-Simulation function on a Model Exchange instance, and the other way round.
    assert_eq!(i.do_step_status(0.0, 1e-3), fmi2Error);
    assert!(last_error(&i).contains("Co-Simulation function"));
    let cs = fmu.instantiate("cs").unwrap();
    assert!(cs.set_time(0.0).is_err());
    assert!(last_error(&cs).contains("Model Exchange function"));
    i.setup_experiment(None, 0.0, None).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    // Event Mode: no states to set, no integrator step to complete.
    let x0 = vec![0.0; nx];
    assert!(i.set_continuous_states(&x0).is_err());
    assert!(last_error(&i).contains("not allowed in state EventMode"));
    assert!(i.completed_integrator_step().is_err());
    i.new_discrete_states().unwrap();
    i.enter_continuous_time_mode().unwrap();
    let mut x = vec![0.0; nx];
    i.get_continuous_states(&mut x).unwrap();
    // Wrong lengths name the count.
    assert!(i.set_continuous_states(&x[..nx - 1]).is_err());
    assert!(last_error(&i).contains(&format!("has {nx}")));
    assert!(i.get_derivatives(&mut dx[..3]).is_err());
    let mut z = [0.0; 2];
    assert!(i.get_event_indicators(&mut z).is_err());
    assert!(last_error(&i).contains("numberOfEventIndicators"));
    // A NaN state, a NaN time, null arrays: refused, nothing changed.
    let mut bad = x.clone();
    bad[3] = f64::NAN;
    assert!(i.set_continuous_states(&bad).is_err());
    assert!(last_error(&i).contains("phi[4]"));
    assert!(i.set_time(f64::NAN).is_err());
    let s = unsafe { (api.set_continuous_states)(i.c, std::ptr::null(), nx) };
    assert_eq!(s, fmi2Error);
    let s = unsafe { (api.new_discrete_states)(i.c, std::ptr::null_mut()) };
    assert_eq!(s, fmi2Error);
    let mut after = vec![f64::NAN; nx];
    i.get_continuous_states(&mut after).unwrap();
    assert_eq!(after, x);
    // States are set with fmi2SetContinuousStates, not fmi2SetReal, once initialized.
    assert!(i.set_real(&[fmu.vr("phi[2]")], &[0.1]).is_err());
    assert!(last_error(&i).contains("state"));
    // Inputs may change in Continuous-Time Mode.
    i.set_real(&[fmu.vr("tau[2]")], &[1.0]).unwrap();
    i.get_derivatives(&mut dx).unwrap();
    i.terminate().unwrap();
    assert!(i.set_time(1.0).is_err());
}

#[test]
fn model_exchange_states_round_trip_and_stay_with_their_interface() {
    let fmu = Fmu::load(&built_fmu("PassiveExo5")).unwrap();
    let nx = fmu.continuous_state_count();
    let start = [("phi[2]", 0.3), ("tau[3]", 2.0)];
    let i = me_instance(&fmu, &start);
    rk4(&i, nx, 1e-4, 0.0, 0.01);
    let saved = i.get_state().unwrap();
    let bytes = i.serialize(saved).unwrap();
    let after = |i: &Instance| {
        let mut dx = vec![0.0; nx];
        i.get_derivatives(&mut dx).unwrap();
        let mut x = vec![0.0; nx];
        i.get_continuous_states(&mut x).unwrap();
        (x, dx)
    };
    let reference = after(&i);
    let continued = rk4(&i, nx, 1e-4, 0.01, 0.01);
    assert_ne!(after(&i).0, reference.0, "the run should move");
    // In memory: back to the saved time and states, and the same run again.
    i.set_state(saved).unwrap();
    assert_eq!(after(&i), reference);
    assert_eq!(rk4(&i, nx, 1e-4, 0.01, 0.01), continued);
    // Serialized, into another Model Exchange instance: the same run once more.
    let other = me_instance(&fmu, &[]);
    let s = other.deserialize(&bytes).unwrap();
    other.set_state(s).unwrap();
    assert_eq!(after(&other), reference);
    assert_eq!(rk4(&other, nx, 1e-4, 0.01, 0.01), continued);
    // A Model Exchange state is refused by a Co-Simulation instance, and vice versa.
    let cs = fmu.instantiate("cs").unwrap();
    cs.setup_experiment(None, 0.0, None).unwrap();
    cs.enter_initialization_mode().unwrap();
    cs.exit_initialization_mode().unwrap();
    assert!(cs.deserialize(&bytes).is_err());
    assert!(last_error(&cs).contains("Model Exchange instance"));
    let cs_state = cs.get_state().unwrap();
    let cs_bytes = cs.serialize(cs_state).unwrap();
    assert!(other.deserialize(&cs_bytes).is_err());
    assert!(last_error(&other).contains("Co-Simulation instance"));
}

#[test]
fn the_knee_reports_its_contact_switches_and_time_events() {
    let fmu = Fmu::load(&built_fmu("KneeExo4Bar")).unwrap();
    let i = fmu.instantiate_model_exchange("knee").unwrap();
    i.setup_experiment(None, 0.0, None).unwrap();
    i.set_real(&[fmu.vr("contra_extension")], &[0.035]).unwrap();
    i.enter_initialization_mode().unwrap();
    // Event indicators are available in Initialization Mode.
    let mut z = [0.0; 6];
    i.get_event_indicators(&mut z).unwrap();
    i.exit_initialization_mode().unwrap();
    let info = i.new_discrete_states().unwrap();
    let shift_time = {
        let mut v = [0.0];
        i.get_real(&[fmu.vr("shift_time")], &mut v).unwrap();
        v[0]
    };
    assert_eq!(info.nextEventTimeDefined, fmi2True);
    assert_eq!(info.nextEventTime, shift_time);
    i.enter_continuous_time_mode().unwrap();
    i.get_event_indicators(&mut z).unwrap();
    let mut y = [0.0; 3];
    i.get_real(&fmu.vrs(&["heel_y", "toe_y", "contra_y"]), &mut y)
        .unwrap();
    // The first three are the heights of the contact points; standing, heel and toe are in
    // the floor, so their unclamped normal forces (the last three) are positive.
    assert_eq!(&z[..3], &y[..]);
    assert!(z[0] < 0.0 && z[1] < 0.0 && z[2] > 0.0, "{z:?}");
    assert!(z[3] > 0.0 && z[4] > 0.0 && z[5] == z[2], "{z:?}");
    // Past the last corner of the extension there is no time event left.
    i.enter_event_mode().unwrap();
    i.set_time(10.0).unwrap();
    let info = i.new_discrete_states().unwrap();
    assert_eq!(info.nextEventTimeDefined, fmi2False);
}

#[test]
fn model_exchange_instances_on_threads_match_one_by_one() {
    let fmu = Fmu::load(&built_fmu("PassiveExo5")).unwrap();
    let nx = fmu.continuous_state_count();
    let run = |k: usize| {
        let i = me_instance(&fmu, &[("phi[2]", 0.1 * k as f64), ("tau[3]", 1.0)]);
        rk4(&i, nx, 1e-4, 0.0, 0.005)
    };
    let alone: Vec<_> = (0..8).map(run).collect();
    let together: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..8).map(|k| s.spawn(move || run(k))).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let bits =
        |v: &Vec<Vec<f64>>| -> Vec<u64> { v.iter().flatten().map(|x| x.to_bits()).collect() };
    for k in 0..8 {
        assert_eq!(bits(&alone[k]), bits(&together[k]), "instance {k}");
    }
}

#[test]
fn evaluations_in_initialization_mode_are_at_the_start_time() {
    let fmu = Fmu::load(&built_fmu("KneeExo4Bar")).unwrap();
    let i = fmu.instantiate_model_exchange("init").unwrap();
    // The contralateral leg extends from shift_time on: at a start time past it its sole is
    // lower, so the event indicators see the start time.
    i.setup_experiment(None, 0.6, None).unwrap();
    i.set_real(&[fmu.vr("contra_extension")], &[0.05]).unwrap();
    // Without the static equilibrium, so that the states before and after initialization agree.
    i.set_boolean(&[fmu.vr("init_equilibrium")], &[false])
        .unwrap();
    i.enter_initialization_mode().unwrap();
    let mut z_init = [0.0; 6];
    i.get_event_indicators(&mut z_init).unwrap();
    i.exit_initialization_mode().unwrap();
    let mut z_event = [0.0; 6];
    i.get_event_indicators(&mut z_event).unwrap();
    assert_eq!(
        z_init, z_event,
        "the indicators at the start time, before and after exit"
    );
    assert!(
        z_init[2] < -0.04,
        "the extended sole is in the floor: {z_init:?}"
    );
}
