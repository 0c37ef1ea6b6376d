//! The FMI 3.0 C API of the packaged FMUs (`--fmi-version 3`): the same trajectories as FMI 2.0
//! bit for bit (one library, one solver), fmi3DoStep's outputs, the state machine and the
//! argument checks, the functions of features the models do not have, FMU states, Model
//! Exchange, instances on threads, and random call sequences that never crash and leave no trace.

use std::ptr;

use exo_tests::{built_fmu, built_fmu3};
use fmi::*;
use fmu_import::fmi3::{Fmu3, Instance3};
use fmu_import::Fmu;

fn last_error(i: &Instance3) -> String {
    let m = i.messages();
    let r = m.last().expect("a refusal is logged");
    assert_eq!(r.status, fmi3Error, "{r:?}");
    assert_eq!(r.category, "logStatusError", "{r:?}");
    r.message.clone()
}

/// Loads both versions of `model`: the FMI 3.0 FMU, and the FMI 2.0 one for the value
/// references (the same in both).
fn load(model: &str) -> (Fmu3, Fmu) {
    (
        Fmu3::load(&built_fmu3(model)).unwrap(),
        Fmu::load(&built_fmu(model)).unwrap(),
    )
}

/// 100 co-simulation steps of 1 ms with a hip torque through FMI 3.0: every Real output after
/// each step.
fn run3(f3: &Fmu3, f2: &Fmu, i: &Instance3) -> Vec<f64> {
    let tau = f2.vr("tau[3]");
    i.set_float64(&[tau], &[3.0]).unwrap();
    i.enter_initialization_mode(Some(1e-6), 0.0, Some(0.36))
        .unwrap();
    i.exit_initialization_mode().unwrap();
    let outs = outputs(f2);
    let mut y = vec![0.0; outs.len()];
    let mut all = Vec::new();
    for k in 0..100 {
        let s = i.do_step(k as f64 * 1e-3, 1e-3);
        assert_eq!(s.status, fmi3OK);
        assert!(!s.event_handling_needed && !s.terminate_simulation && !s.early_return);
        assert_eq!(s.last_successful_time, k as f64 * 1e-3 + 1e-3);
        i.get_float64(&outs, &mut y).unwrap();
        all.extend_from_slice(&y);
    }
    let _ = f3;
    all
}

/// The value references of the Real outputs of the FMI 2.0 description.
fn outputs(f2: &Fmu) -> Vec<u32> {
    f2.md
        .model_variables
        .iter()
        .filter(|v| {
            v.causality == model_description::Causality::Output
                && matches!(v.kind, model_description::VariableKind::Real { .. })
        })
        .map(|v| v.value_reference)
        .collect()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn fmi3_co_simulation_gives_the_fmi2_trajectory_bit_for_bit() {
    for model in ["PassiveExo5", "KneeExo4Bar", "PassiveExo5Walk"] {
        let (f3, f2) = load(model);
        let i3 = f3.instantiate_co_simulation("v3").unwrap();
        let a = if model != "KneeExo4Bar" {
            run3(&f3, &f2, &i3)
        } else {
            // The knee's inputs: its holding torques, as the FMI 2.0 run keeps them.
            i3.enter_initialization_mode(Some(1e-6), 0.0, None).unwrap();
            i3.exit_initialization_mode().unwrap();
            let outs = outputs(&f2);
            let mut y = vec![0.0; outs.len()];
            let mut all = Vec::new();
            for k in 0..100 {
                assert_eq!(i3.do_step(k as f64 * 1e-3, 1e-3).status, fmi3OK);
                i3.get_float64(&outs, &mut y).unwrap();
                all.extend_from_slice(&y);
            }
            all
        };
        let i2 = f2.instantiate("v2").unwrap();
        if model != "KneeExo4Bar" {
            i2.set_real(&[f2.vr("tau[3]")], &[3.0]).unwrap();
        }
        i2.setup_experiment(
            Some(1e-6),
            0.0,
            if model != "KneeExo4Bar" {
                Some(0.36)
            } else {
                None
            },
        )
        .unwrap();
        i2.enter_initialization_mode().unwrap();
        i2.exit_initialization_mode().unwrap();
        let outs = outputs(&f2);
        let mut y = vec![0.0; outs.len()];
        let mut b = Vec::new();
        for k in 0..100 {
            i2.do_step(k as f64 * 1e-3, 1e-3).unwrap();
            i2.get_real(&outs, &mut y).unwrap();
            b.extend_from_slice(&y);
        }
        assert_eq!(bits(&a), bits(&b), "{model}");
    }
}

#[test]
fn time_and_the_event_indicators_are_variables() {
    let (f3, f2) = load("KneeExo4Bar");
    let i = f3.instantiate_model_exchange("vars").unwrap();
    i.enter_initialization_mode(None, 0.25, None).unwrap();
    i.exit_initialization_mode().unwrap();
    let n = f2.md.model_variables.len() as u32;
    let mut v = [0.0; 7];
    i.get_float64(&[n, n + 1, n + 2, n + 3, n + 4, n + 5, n + 6], &mut v)
        .unwrap();
    assert_eq!(v[0], 0.25, "time");
    let mut z = [0.0; 6];
    assert_eq!(
        unsafe { (f3.api.get_event_indicators)(i.c, z.as_mut_ptr(), 6) },
        fmi3OK
    );
    assert_eq!(&v[1..], &z[..]);
    let mut y = [0.0; 3];
    i.get_float64(&f2.vrs(&["heel_y", "toe_y", "contra_y"]), &mut y)
        .unwrap();
    assert_eq!(&z[..3], &y[..]);
    assert!(i.get_float64(&[n + 7], &mut [0.0]).is_err());
    assert!(last_error(&i).contains("unknown value reference"));
    assert_eq!(i.number_of_event_indicators().unwrap(), 6);
    assert_eq!(i.number_of_continuous_states().unwrap(), 18);
}

#[test]
fn fmi3_misuse_is_refused_with_a_reason_and_changes_nothing() {
    let (f3, f2) = load("PassiveExo5");
    let api = &f3.api;
    // A wrong token: null, with the reason.
    let e = f3
        .instantiate_with("x", "{00000000-0000-0000-0000-000000000000}", false)
        .err()
        .expect("refused");
    assert!(e.to_string().contains("instantiationToken"), "{e}");
    let i = f3.instantiate_co_simulation("misuse").unwrap();
    // FMI 3.0 allows reading right after instantiation.
    let phi2 = f2.vr("phi[2]");
    let mut v = [f64::NAN];
    i.get_float64(&[phi2], &mut v).unwrap();
    assert_eq!(v[0], 0.0);
    // Wrong state, with FMI 3.0's names.
    let s = i.do_step(0.0, 1e-3);
    assert_eq!(s.status, fmi3Error);
    assert!(last_error(&i).contains("fmi3DoStep: not allowed in state Instantiated"));
    // Values: NaN refused and nothing set; one value per reference.
    assert!(i
        .set_float64(&[phi2, f2.vr("phi[3]")], &[0.2, f64::NAN])
        .is_err());
    assert!(last_error(&i).contains("fmi3SetFloat64"));
    i.get_float64(&[phi2], &mut v).unwrap();
    assert_eq!(v[0], 0.0);
    let st = unsafe { (api.get_float64)(i.c, &phi2, 1, v.as_mut_ptr(), 2) };
    assert_eq!(st, fmi3Error);
    assert!(last_error(&i).contains("every variable of this FMU is a scalar"));
    // Types the models have no variables of.
    let mut f = [0.0f32];
    let st = unsafe { (api.get_float32)(i.c, &phi2, 1, f.as_mut_ptr(), 1) };
    assert_eq!(st, fmi3Error);
    assert!(last_error(&i).contains("no Float32 variables"));
    assert_eq!(
        unsafe { (api.get_float32)(i.c, ptr::null(), 0, ptr::null_mut(), 0) },
        fmi3OK
    );
    // Features the FMU does not have.
    let st = unsafe { (api.get_interval_decimal)(i.c, &phi2, 1, ptr::null_mut(), ptr::null_mut()) };
    assert_eq!(st, fmi3Error);
    assert!(last_error(&i).contains("no clocks"));
    // An FMI 2.0 function of the same library on an FMI 3.0 instance.
    let st = unsafe { (api.fmi2_enter_initialization_mode)(i.c) };
    assert_eq!(st, fmi2Error);
    assert!(last_error(&i).contains("instantiated through FMI 3.0"));
    // Initialize and step; a step past stopTime is refused with the FMI 3.0 name.
    i.enter_initialization_mode(None, 0.0, Some(0.002)).unwrap();
    i.exit_initialization_mode().unwrap();
    assert_eq!(i.do_step(0.0, 1e-3).status, fmi3OK);
    let s = i.do_step(1e-3, 0.01);
    assert_eq!(s.status, fmi3Error);
    assert!(last_error(&i).contains("fmi3DoStep"));
    assert_eq!(i.do_step(1e-3, 1e-3).status, fmi3OK);
    // Variable dependencies: the accelerations depend on the torques.
    let ddphi2 = f2.vr("ddphi[2]");
    let mut n = 0usize;
    assert_eq!(
        unsafe { (api.get_number_of_variable_dependencies)(i.c, ddphi2, &mut n) },
        fmi3OK
    );
    let (mut e1, mut ind, mut e2, mut kinds) =
        (vec![9usize; n], vec![0u32; n], vec![9usize; n], vec![0; n]);
    let st = unsafe {
        (api.get_variable_dependencies)(
            i.c,
            ddphi2,
            e1.as_mut_ptr(),
            ind.as_mut_ptr(),
            e2.as_mut_ptr(),
            kinds.as_mut_ptr(),
            n,
        )
    };
    assert_eq!(st, fmi3OK);
    assert!(ind.contains(&f2.vr("tau[3]")) && ind.contains(&phi2));
    assert!(kinds.iter().all(|k| *k == fmi3Dependent) && e1.iter().all(|e| *e == 0));
    i.terminate().unwrap();
}

#[test]
fn fmi3_states_round_trip_bit_for_bit() {
    let (f3, f2) = load("PassiveExo5");
    let i = f3.instantiate_co_simulation("states").unwrap();
    i.set_float64(&[f2.vr("tau[3]")], &[3.0]).unwrap();
    i.enter_initialization_mode(Some(1e-6), 0.0, None).unwrap();
    i.exit_initialization_mode().unwrap();
    for k in 0..20 {
        assert_eq!(i.do_step(k as f64 * 1e-3, 1e-3).status, fmi3OK);
    }
    let s = i.get_state().unwrap();
    let bytes = i.serialize(s).unwrap();
    let outs = outputs(&f2);
    let cont = |i: &Instance3| {
        let mut y = vec![0.0; outs.len()];
        let mut all = Vec::new();
        for k in 20..40 {
            assert_eq!(i.do_step(k as f64 * 1e-3, 1e-3).status, fmi3OK);
            i.get_float64(&outs, &mut y).unwrap();
            all.extend_from_slice(&y);
        }
        bits(&all)
    };
    let straight = cont(&i);
    i.set_state(s).unwrap();
    assert_eq!(cont(&i), straight);
    let other = f3.instantiate_co_simulation("other").unwrap();
    let s2 = other.deserialize(&bytes).unwrap();
    other.set_state(s2).unwrap();
    assert_eq!(cont(&other), straight);
    i.free_state(s).unwrap();
}

#[test]
fn fmi3_model_exchange_steps_like_fmi2() {
    let (f3, f2) = load("PassiveExo5");
    let i3 = f3.instantiate_model_exchange("me3").unwrap();
    let i2 = f2.instantiate_model_exchange("me2").unwrap();
    i3.set_float64(&[f2.vr("phi[2]")], &[0.3]).unwrap();
    i2.set_real(&[f2.vr("phi[2]")], &[0.3]).unwrap();
    i3.enter_initialization_mode(None, 0.0, None).unwrap();
    i3.exit_initialization_mode().unwrap();
    i2.setup_experiment(None, 0.0, None).unwrap();
    i2.enter_initialization_mode().unwrap();
    i2.exit_initialization_mode().unwrap();
    assert_eq!(i3.update_discrete_states().unwrap(), (false, false, None));
    i2.new_discrete_states().unwrap();
    i3.enter_continuous_time_mode().unwrap();
    i2.enter_continuous_time_mode().unwrap();
    let nx = f2.continuous_state_count();
    let (mut x, mut d3, mut d2) = (vec![0.0; nx], vec![0.0; nx], vec![0.0; nx]);
    i3.get_continuous_states(&mut x).unwrap();
    for k in 0..50 {
        let t = k as f64 * 1e-4;
        i3.set_time(t).unwrap();
        i2.set_time(t).unwrap();
        i3.set_continuous_states(&x).unwrap();
        i2.set_continuous_states(&x).unwrap();
        i3.get_derivatives(&mut d3).unwrap();
        i2.get_derivatives(&mut d2).unwrap();
        assert_eq!(bits(&d3), bits(&d2), "step {k}");
        for (x, d) in x.iter_mut().zip(&d3) {
            *x += 1e-4 * d;
        }
        assert_eq!(i3.completed_integrator_step().unwrap(), (false, false));
    }
    // A Model Exchange function on a Co-Simulation instance; event mode, which FMI 3.0 also
    // has in Co-Simulation, is not offered there.
    let cs = f3.instantiate_co_simulation("cs").unwrap();
    assert!(cs.set_time(0.0).is_err());
    assert!(last_error(&cs).contains("Model Exchange function"));
    assert_eq!(unsafe { (f3.api.enter_event_mode)(cs.c) }, fmi3Error);
    assert!(last_error(&cs).contains("hasEventMode"));
}

#[test]
fn fmi3_instances_on_threads_match_one_by_one() {
    let (f3, f2) = load("PassiveExo5");
    let run = |_k: usize| {
        let i = f3.instantiate_co_simulation("thread").unwrap();
        bits(&run3(&f3, &f2, &i))
    };
    let alone: Vec<_> = (0..4).map(run).collect();
    let together: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..4).map(|k| s.spawn(move || run(k))).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(alone, together);
}

/// xorshift64*, as in fuzz.rs.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[self.below(xs.len() as u64) as usize]
    }
}

#[test]
fn random_fmi3_call_sequences_never_crash_always_log_and_leave_no_trace() {
    fmi3_fuzz("PassiveExo5", 5);
}

/// The same on the walking FMU (1,000 sequences); its normal run (100 steps of 1 ms with a hip
/// torque) goes through the first heel strike.
#[test]
fn random_fmi3_call_sequences_on_the_walking_fmu_never_crash_always_log_and_leave_no_trace() {
    fmi3_fuzz("PassiveExo5Walk", 10);
    let (f3, f2) = load("PassiveExo5Walk");
    let i = f3.instantiate_co_simulation("strikes").unwrap();
    run3(&f3, &f2, &i);
    let (vr, mut n) = (f2.vr("n_strikes"), -1);
    assert_eq!(
        unsafe { (f3.api.get_int32)(i.c, &vr, 1, &mut n, 1) },
        fmi3OK
    );
    assert_eq!(n, 1, "the normal run goes through the first strike");
}

/// EXO_FUZZ_SEQUENCES (default 10,000) / `divisor` random FMI 3.0 call sequences on `model`.
fn fmi3_fuzz(model: &str, divisor: u64) {
    let sequences: u64 = std::env::var("EXO_FUZZ_SEQUENCES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000)
        / divisor;
    let (f3, f2) = load(model);
    let api = &f3.api;
    let reference = bits(&run3(
        &f3,
        &f2,
        &f3.instantiate_co_simulation("ref").unwrap(),
    ));
    let n_vars = f2.md.model_variables.len() as u64;
    let reals = [0.0, 1.0, -1.0, 1e-3, 1e300, f64::NAN, f64::INFINITY, -50.0];
    let nx = f2.continuous_state_count();
    let (mut calls, mut refusals) = (0u64, 0u64);
    for seq in 0..sequences {
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ (seq.wrapping_mul(0xD134_2543_DE82_EF95) | 1));
        let me = seq % 2 == 1;
        let i = if me {
            f3.instantiate_model_exchange("fuzz").unwrap()
        } else {
            f3.instantiate_co_simulation("fuzz").unwrap()
        };
        let c = i.c;
        let mut states: Vec<fmi3FMUState> = Vec::new();
        let mut time = 0.0;
        for k in 0..(5 + rng.below(30)) {
            let logged = i.messages().len();
            let n = rng.below(3) as usize + 1;
            let vrs: Vec<u32> = (0..n).map(|_| rng.below(n_vars + 10) as u32).collect();
            let vals: Vec<f64> = (0..n).map(|_| rng.pick(&reals)).collect();
            let mut out = vec![0.0; nx + 2];
            let s = unsafe {
                match rng.below(16) {
                    0 => (api.enter_initialization_mode)(
                        c,
                        rng.below(2) == 0,
                        rng.pick(&reals),
                        0.0,
                        rng.below(2) == 0,
                        rng.pick(&[0.01, 0.36, -1.0, f64::NAN]),
                    ),
                    1 => (api.exit_initialization_mode)(c),
                    2 | 3 => (api.set_float64)(
                        c,
                        vrs.as_ptr(),
                        n,
                        vals.as_ptr(),
                        rng.pick(&[n, n, n + 1]),
                    ),
                    4 => (api.get_float64)(c, vrs.as_ptr(), n, out.as_mut_ptr(), n),
                    5 | 6 => {
                        let h = rng.pick(&[1e-3, 5e-4, 0.0, -1e-3, f64::NAN, 1.0]);
                        let (mut a, mut b, mut e, mut l) = (false, false, false, 0.0);
                        let s = (api.do_step)(c, time, h, true, &mut a, &mut b, &mut e, &mut l);
                        if s == fmi3OK {
                            time += h;
                        }
                        s
                    }
                    7 => (api.set_time)(c, rng.pick(&[time, time + 1e-3, f64::NAN])),
                    8 => (api.set_continuous_states)(c, out.as_ptr(), rng.pick(&[nx, nx, 3])),
                    9 => (api.get_continuous_state_derivatives)(
                        c,
                        out.as_mut_ptr(),
                        rng.pick(&[nx, nx, 1]),
                    ),
                    10 => {
                        let (mut a, mut b, mut d, mut e, mut f, mut g) =
                            (false, false, false, false, false, 0.0);
                        match rng.below(3) {
                            0 => (api.update_discrete_states)(
                                c, &mut a, &mut b, &mut d, &mut e, &mut f, &mut g,
                            ),
                            1 => (api.enter_continuous_time_mode)(c),
                            _ => (api.enter_event_mode)(c),
                        }
                    }
                    11 => {
                        let mut st = ptr::null_mut();
                        let s = (api.get_fmu_state)(c, &mut st);
                        if s == fmi3OK {
                            states.push(st);
                        }
                        s
                    }
                    12 => match states.last() {
                        Some(&st) => (api.set_fmu_state)(c, st),
                        None => (api.set_fmu_state)(c, 8 as fmi3FMUState),
                    },
                    13 => {
                        // A random or truncated serialized state.
                        let buf: Vec<u8> = (0..rng.below(200)).map(|_| rng.next() as u8).collect();
                        let mut st = ptr::null_mut();
                        (api.deserialize_fmu_state)(c, buf.as_ptr(), buf.len(), &mut st)
                    }
                    14 => (api.terminate)(c),
                    _ => {
                        let s = (api.reset)(c);
                        time = 0.0;
                        s
                    }
                }
            };
            calls += 1;
            assert!(
                (fmi3OK..=fmi3Fatal).contains(&s),
                "sequence {seq} call {k}: status {s}"
            );
            if s != fmi3OK {
                refusals += 1;
                let m = i.messages();
                assert!(
                    m.len() > logged,
                    "sequence {seq} call {k}: status {s} without a reason"
                );
                assert_eq!(m.last().unwrap().status, s);
            }
        }
        if !me {
            i.reset().unwrap();
            assert_eq!(bits(&run3(&f3, &f2, &i)), reference, "sequence {seq}");
        }
    }
    eprintln!("fmi3 fuzz {model}: {sequences} sequences, {calls} calls, {refusals} refused");
    assert!(refusals > calls / 10);
}

#[test]
fn a_refused_fmi3_enter_initialization_mode_leaves_the_experiment_as_it_was() {
    let (f3, f2) = load("PassiveExo5");
    let i = f3.instantiate_co_simulation("enter").unwrap();
    let time = f2.md.model_variables.len() as u32;
    // A zero part length passes its bound (min 0) but not the model's check at entry.
    let l1 = f2.vr("l_part[1]");
    i.set_float64(&[l1], &[0.0]).unwrap();
    assert!(i
        .enter_initialization_mode(Some(1e-3), 5.0, Some(6.0))
        .is_err());
    assert!(last_error(&i).contains("fmi3EnterInitializationMode"));
    let mut t = [f64::NAN];
    i.get_float64(&[time], &mut t).unwrap();
    assert_eq!(t[0], 0.0, "the start time of the refused call was kept");
    // Fixed, it enters from the experiment it is given now.
    i.set_float64(&[l1], &[0.15]).unwrap();
    i.enter_initialization_mode(None, 0.0, Some(0.01)).unwrap();
    i.exit_initialization_mode().unwrap();
    assert_eq!(i.do_step(0.0, 1e-3).status, fmi3OK);
    assert_eq!(
        i.do_step(1e-3, 0.02).status,
        fmi3Error,
        "the stop time is 0.01"
    );
}

#[test]
fn after_fmi3_discard_the_instance_stays_in_step_mode_at_last_successful_time() {
    // FMI 3.0 has no state of a failed step: the importer may go on from lastSuccessfulTime.
    let (f3, f2) = load("PassiveExo5");
    let i = f3.instantiate_co_simulation("discard").unwrap();
    let budget = f2.vr("solver_max_steps");
    assert_eq!(
        unsafe { (f3.api.set_int32)(i.c, &budget, 1, &4, 1) },
        fmi3OK
    );
    i.set_float64(&[f2.vr("tau[3]")], &[20.0]).unwrap();
    i.enter_initialization_mode(Some(1e-12), 0.0, Some(0.36))
        .unwrap();
    i.exit_initialization_mode().unwrap();
    let mut t = 0.0;
    for _ in 0..10 {
        assert_eq!(i.do_step(t, 1e-5).status, fmi3OK);
        t += 1e-5;
    }
    // A 10 ms step at rtol 1e-12 needs far more than 4 internal steps.
    let s = i.do_step(t, 1e-2);
    assert_eq!(s.status, fmi3Discard);
    assert!(
        !s.terminate_simulation,
        "a spent step budget leaves a sound state"
    );
    let last = s.last_successful_time;
    assert!(last >= t && last < t + 1e-2, "{last}");
    assert!(i.messages().last().unwrap().message.contains("fmi3DoStep"));
    // Still in Step Mode: inputs can be set and the next step starts where the last one ended.
    i.set_float64(&[f2.vr("tau[3]")], &[19.0]).unwrap();
    let s = i.do_step(last, 1e-5);
    assert_eq!(s.status, fmi3OK, "{:?}", i.messages().last());
    assert_eq!(s.last_successful_time, last + 1e-5);
}

#[test]
fn fmi3_derivatives_in_initialization_mode_see_the_parameters_set_there() {
    let (f3, f2) = load("PassiveExo5");
    let i = f3.instantiate_model_exchange("init").unwrap();
    i.set_float64(&[f2.vr("phi[2]")], &[0.3]).unwrap();
    i.enter_initialization_mode(None, 0.0, None).unwrap();
    i.set_float64(&[f2.vr("g")], &[4.0]).unwrap();
    let nx = f2.continuous_state_count();
    let (mut during, mut after) = (vec![0.0; nx], vec![0.0; nx]);
    i.get_derivatives(&mut during).unwrap();
    i.exit_initialization_mode().unwrap();
    i.get_derivatives(&mut after).unwrap();
    assert_eq!(
        during, after,
        "the derivatives in Initialization Mode use g = 4"
    );
    assert!(after.iter().any(|d| *d != 0.0));
}
