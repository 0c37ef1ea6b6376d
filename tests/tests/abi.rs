//! The packaged FMU loaded through libloading: the state machine, bad inputs and state round
//! trips, as an importer sees them.

use exo_tests::built_fmu;
use fmi::*;
use fmu_import::{Fmu, Instance};

fn fmu() -> Fmu {
    Fmu::load(&built_fmu("PassiveExo5")).expect("the FMU loads")
}

fn last_error(i: &Instance) -> String {
    let m = i.messages();
    let r = m.last().expect("a refusal is logged");
    assert_eq!(r.category, "logStatusError", "{r:?}");
    assert_eq!(r.status, fmi2Error);
    r.message.clone()
}

fn initialized(f: &Fmu) -> Instance<'_> {
    let i = f.instantiate("abi").unwrap();
    i.setup_experiment(Some(1e-6), 0.0, Some(0.36)).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    i
}

#[test]
fn version_and_platform() {
    let f = fmu();
    unsafe {
        assert_eq!(
            std::ffi::CStr::from_ptr((f.api.get_version)())
                .to_str()
                .unwrap(),
            "2.0"
        );
        assert_eq!(
            std::ffi::CStr::from_ptr((f.api.get_types_platform)())
                .to_str()
                .unwrap(),
            "default"
        );
    }
}

#[test]
fn wrong_guid_and_type_are_refused_with_a_reason() {
    let f = fmu();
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
    // The library serves Model Exchange too.
    assert!(f
        .instantiate_with("x", &f.md.guid.clone(), fmi2ModelExchange, None)
        .is_ok());
    // A null or odd resource location is fine.
    assert!(f
        .instantiate_with("x", &f.md.guid.clone(), fmi2CoSimulation, None)
        .is_ok());
    assert!(f
        .instantiate_with(
            "x",
            &f.md.guid.clone(),
            fmi2CoSimulation,
            Some("file:///tmp/a%20b/")
        )
        .is_ok());
    assert!(f
        .instantiate_with("x", &f.md.guid.clone(), fmi2CoSimulation, Some("not a uri"))
        .is_ok());
}

#[test]
fn null_component_and_null_arrays_are_refused() {
    let f = fmu();
    unsafe {
        assert_eq!(
            (f.api.do_step)(std::ptr::null_mut(), 0.0, 1e-3, 1),
            fmi2Error
        );
        (f.api.free_instance)(std::ptr::null_mut());
    }
    let i = initialized(&f);
    let s = unsafe { (f.api.get_real)(i.c, std::ptr::null(), 3, std::ptr::null_mut()) };
    assert_eq!(s, fmi2Error);
    assert!(last_error(&i).contains("null"));
    // Zero-length calls with null pointers are fine.
    assert_eq!(
        unsafe { (f.api.get_real)(i.c, std::ptr::null(), 0, std::ptr::null_mut()) },
        fmi2OK
    );
}

#[test]
fn calls_in_the_wrong_state_are_refused_and_change_nothing() {
    let f = fmu();
    let i = f.instantiate("abi").unwrap();
    assert_eq!(i.do_step_status(0.0, 1e-3), fmi2Error);
    assert!(last_error(&i).contains("not allowed in state Instantiated"));
    assert!(i.exit_initialization_mode().is_err());
    i.setup_experiment(None, 0.0, None).unwrap();
    i.enter_initialization_mode().unwrap();
    assert!(i.setup_experiment(None, 0.0, None).is_err());
    i.exit_initialization_mode().unwrap();
    assert_eq!(unsafe { (f.api.cancel_step)(i.c) }, fmi2Error);
    i.do_step(0.0, 1e-3).unwrap();
}

#[test]
fn bad_values_and_references_are_refused_with_the_variable_named() {
    let f = fmu();
    let i = initialized(&f);
    let tau1 = f.vr("tau[1]");
    assert!(i.set_real(&[tau1], &[f64::NAN]).is_err());
    assert!(last_error(&i).contains("tau[1]"));
    assert!(i.set_real(&[tau1], &[f64::INFINITY]).is_err());
    assert!(i.set_real(&[9999], &[1.0]).is_err());
    assert!(last_error(&i).contains("unknown value reference 9999"));
    // A fixed parameter and an exact state cannot be set after initialization.
    assert!(i.set_real(&[f.vr("k_link[1]")], &[1.0]).is_err());
    assert!(last_error(&i).contains("fixed parameter"));
    assert!(i.set_real(&[f.vr("phi[1]")], &[1.0]).is_err());
    assert!(i.set_real(&[f.vr("E_total")], &[1.0]).is_err());
    // Wrong base type.
    assert!(i.set_integer(&[tau1], &[1]).is_err());
    // All-or-nothing: a batch with one bad value changes nothing.
    let mut before = [0.0; 2];
    i.get_real(&[tau1, f.vr("tau[2]")], &mut before).unwrap();
    assert!(i
        .set_real(&[tau1, f.vr("tau[2]")], &[5.0, f64::NAN])
        .is_err());
    let mut after = [0.0; 2];
    i.get_real(&[tau1, f.vr("tau[2]")], &mut after).unwrap();
    assert_eq!(before, after);
    // Also when the refused value comes after a reference set twice (the accepted values are
    // put back in reverse order), and for a batch longer than the one-pass path takes.
    assert!(i
        .set_real(&[tau1, tau1, f.vr("tau[2]")], &[5.0, 6.0, f64::NAN])
        .is_err());
    let mut long_vrs = vec![tau1; 20];
    long_vrs.push(f.vr("tau[2]"));
    let mut long_vals = vec![7.0; 20];
    long_vals.push(f64::INFINITY);
    assert!(i.set_real(&long_vrs, &long_vals).is_err());
    i.get_real(&[tau1, f.vr("tau[2]")], &mut after).unwrap();
    assert_eq!(before, after);
    // The accepted batch of either length is written.
    i.set_real(&[tau1, tau1, f.vr("tau[2]")], &[5.0, 6.0, 7.0])
        .unwrap();
    i.get_real(&[tau1, f.vr("tau[2]")], &mut after).unwrap();
    assert_eq!(after, [6.0, 7.0]);
    long_vals[20] = 8.0;
    i.set_real(&long_vrs, &long_vals).unwrap();
    i.get_real(&[tau1, f.vr("tau[2]")], &mut after).unwrap();
    assert_eq!(after, [7.0, 8.0]);
    // A refused get writes nothing into the caller's array, also when the bad reference (or
    // the wrong type) comes after good ones.
    let mut out = [-123.0; 3];
    assert!(i.get_real(&[tau1, f.vr("tau[2]"), 9999], &mut out).is_err());
    assert_eq!(out, [-123.0; 3]);
    let mut ints = [-7; 2];
    let vrs = [f.vr("solver"), tau1];
    let status = unsafe { (f.api.get_integer)(i.c, vrs.as_ptr(), 2, ints.as_mut_ptr()) };
    assert_eq!(status, fmi2Error);
    assert_eq!(ints, [-7; 2]);
}

#[test]
fn do_step_checks_step_size_communication_point_and_stop_time() {
    let f = fmu();
    let i = initialized(&f);
    for h in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert_eq!(i.do_step_status(0.0, h), fmi2Error, "h = {h}");
    }
    assert_eq!(i.do_step_status(0.5, 1e-3), fmi2Error);
    assert!(last_error(&i).contains("currentCommunicationPoint"));
    assert_eq!(i.do_step_status(0.0, 0.5), fmi2Error);
    assert!(last_error(&i).contains("stopTime"));
    // Accumulated time with rounding: 360 steps of 1 ms land on the stop time.
    let mut t = 0.0;
    for _ in 0..360 {
        i.do_step(t, 1e-3).unwrap();
        t += 1e-3;
    }
    assert!((i.last_successful_time().unwrap() - 0.36).abs() < 1e-12);
    assert!(!i.terminated().unwrap());
}

fn run(i: &Instance, from: f64, steps: usize, names: &[u32]) -> Vec<f64> {
    let mut out = Vec::new();
    let mut buf = vec![0.0; names.len()];
    for k in 0..steps {
        i.do_step(from + k as f64 * 1e-3, 1e-3).unwrap();
        i.get_real(names, &mut buf).unwrap();
        out.extend_from_slice(&buf);
    }
    out
}

#[test]
fn states_round_trip_bit_identically_in_memory_and_serialized() {
    let f = fmu();
    let i = initialized(&f);
    let names: Vec<u32> = f.vrs(&["phi[1]", "phi[3]", "xi[1]", "dphi[4]", "E_total", "W_in"]);
    i.set_real(&[f.vr("tau[3]")], &[2.0]).unwrap();
    run(&i, 0.0, 50, &names);
    let s = i.get_state().unwrap();
    let bytes = i.serialize(s).unwrap();
    let a = run(&i, 0.05, 50, &names);
    i.set_state(s).unwrap();
    let b = run(&i, 0.05, 50, &names);
    assert_eq!(a, b);
    let s2 = i.deserialize(&bytes).unwrap();
    i.set_state(s2).unwrap();
    let c = run(&i, 0.05, 50, &names);
    assert_eq!(a, c);
    // In a second instance too.
    let j = initialized(&f);
    let s3 = j.deserialize(&bytes).unwrap();
    j.set_state(s3).unwrap();
    assert_eq!(run(&j, 0.05, 50, &names), a);
    // Truncated, corrupted and foreign buffers are refused.
    assert!(i.deserialize(&bytes[..bytes.len() - 1]).is_err());
    let mut flipped = bytes.clone();
    flipped[40] ^= 1;
    assert!(i.deserialize(&flipped).is_err());
    assert!(i.deserialize(b"not a state at all").is_err());
    assert!(i.deserialize(&[]).is_err());
    // A pointer that is not one of this instance's states is refused, not dereferenced.
    let mut bogus = 0u64;
    assert!(i.set_state(&mut bogus as *mut u64 as fmi2FMUstate).is_err());
    i.free_state(s).unwrap();
    assert!(i.set_state(s).is_err(), "a freed state is refused");
    i.free_state(s2).unwrap();
}

#[test]
fn reset_returns_to_the_instantiated_state_time_included() {
    let f = fmu();
    let i = initialized(&f);
    let names: Vec<u32> = f.vrs(&["phi[2]", "xi[5]", "E_total"]);
    i.set_real(&[f.vr("tau[2]")], &[3.0]).unwrap();
    let first = run(&i, 0.0, 100, &names);
    i.reset().unwrap();
    i.setup_experiment(Some(1e-6), 0.0, Some(0.36)).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    i.set_real(&[f.vr("tau[2]")], &[3.0]).unwrap();
    assert_eq!(run(&i, 0.0, 100, &names), first);
}

#[test]
fn a_collapsing_spring_is_a_discard_with_last_successful_time_and_recovery() {
    let f = fmu();
    let i = initialized(&f);
    let names = [f.vr("xi[1]")];
    run(&i, 0.0, 10, &names);
    let saved = i.get_state().unwrap();
    // A huge compressive force drives the stance-shin spring to zero length within a step.
    i.set_real(&[f.vr("F[1]")], &[-1e7]).unwrap();
    let mut t = 0.01;
    let mut status = fmi2OK;
    for _ in 0..100 {
        status = i.do_step_status(t, 1e-3);
        if status != fmi2OK {
            break;
        }
        t += 1e-3;
    }
    assert_eq!(status, fmi2Discard);
    let last = i.last_successful_time().unwrap();
    assert!(last >= t - 1e-12 && last < t + 1e-3, "{last} vs {t}");
    assert!(i.terminated().unwrap());
    let m = i.messages();
    let r = m.last().unwrap();
    assert_eq!(r.status, fmi2Discard);
    assert!(r.message.contains("xi[1]"), "{}", r.message);
    // The instance is not corrupt: restore and continue.
    assert_eq!(
        i.do_step_status(last, 1e-3),
        fmi2Error,
        "no stepping from a failed state"
    );
    i.set_state(saved).unwrap();
    assert!(!i.terminated().unwrap());
    i.set_real(&[f.vr("F[1]")], &[0.0]).unwrap();
    run(&i, 0.01, 10, &names);
}

/// Steps `steps` times from `from` with τ3 varying per step and ramping within it; reads `names` after every step when
/// `read` (otherwise only the states φ), and returns the last values read of `names`.
fn step_with_inputs(
    f: &Fmu,
    i: &Instance,
    from: usize,
    steps: usize,
    names: &[u32],
    read: bool,
) -> Vec<f64> {
    let tau3 = [f.vr("tau[3]")];
    let phi = [f.vr("phi[1]"), f.vr("dphi[1]")];
    let mut buf = vec![0.0; names.len()];
    let mut states = [0.0; 2];
    for k in from..from + steps {
        i.set_real(&tau3, &[2.0 + (0.3 * k as f64).sin()]).unwrap();
        // The input ramps within the step: the outputs after it see the ramped value.
        let rate = [300.0 * (0.3 * k as f64).cos()];
        let status = unsafe {
            (f.api.set_real_input_derivatives)(i.c, tau3.as_ptr(), 1, [1].as_ptr(), rate.as_ptr())
        };
        assert_eq!(status, fmi2OK);
        i.do_step(k as f64 * 1e-3, 1e-3).unwrap();
        if read {
            i.get_real(names, &mut buf).unwrap();
        } else {
            i.get_real(&phi, &mut states).unwrap();
        }
    }
    buf
}

#[test]
fn outputs_computed_when_read_belong_to_the_step_they_follow() {
    let f = fmu();
    let names: Vec<u32> = f.vrs(&[
        "E_total", "E_kin", "W_in", "ddphi[3]", "ddxi[1]", "A_x[5]", "C_y[4]",
    ]);
    let mut got = vec![0.0; names.len()];
    // Reference: the outputs read after every one of 30 steps.
    let r = initialized(&f);
    let reference = step_with_inputs(&f, &r, 0, 30, &names, true);
    // Read once, after 30 steps that read only states: the same values, bit for bit.
    let i = initialized(&f);
    step_with_inputs(&f, &i, 0, 30, &names, false);
    let s = i.get_state().unwrap();
    let bytes = i.serialize(s).unwrap();
    i.get_real(&names, &mut got).unwrap();
    assert_eq!(got, reference);
    // A state taken before the outputs were read carries them: restored after more steps.
    step_with_inputs(&f, &i, 30, 10, &names, false);
    i.set_state(s).unwrap();
    i.get_real(&names, &mut got).unwrap();
    assert_eq!(got, reference, "restored in memory");
    // The same state serialized and restored in a fresh instance.
    let j = initialized(&f);
    let s2 = j.deserialize(&bytes).unwrap();
    j.set_state(s2).unwrap();
    j.get_real(&names, &mut got).unwrap();
    assert_eq!(got, reference, "deserialized in another instance");
    // A new input after the step: the accelerations follow it (direct feedthrough), the
    // energies and points, which do not depend on it, stay.
    j.set_real(&[f.vr("tau[3]")], &[50.0]).unwrap();
    j.get_real(&names, &mut got).unwrap();
    assert_ne!(got[3], reference[3], "ddphi[3] follows the new tau[3]");
    for k in [0, 1, 2, 5, 6] {
        assert_eq!(got[k], reference[k], "{} does not depend on the input", k);
    }
    i.free_state(s).unwrap();
    j.free_state(s2).unwrap();
}
