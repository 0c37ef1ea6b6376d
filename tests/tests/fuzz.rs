//! Drives the C ABI of the packaged PassiveExo5.fmu and PassiveExo5Walk.fmu with random sequences of fmi2* calls and
//! random arguments: null pointers, wrong states, unknown value references, NaN/Inf/huge values,
//! bad step sizes and communication points, random and mutated serialized states, stray FMU
//! state pointers, Model Exchange calls with wrong lengths and non-finite states and times. Half
//! the sequences run on a Co-Simulation instance, half on a Model Exchange one (each calls the
//! other interface's functions too, which must be refused). The process must never crash, every call must return a defined status, every
//! refusal must log a reason, and after fmi2Reset (or in a fresh instance) a normal simulation
//! must give results bit-identical to an untouched instance.
//!
//! The work of each sequence is bounded (a small maximum step count per communication step, set
//! again after every reset), so 10,000 sequences take seconds in a release build. The walking FMU
//! gets half as many, and its normal runs go through the first heel strike (in Model Exchange
//! the importer applies the strike when an event indicator changes sign), so that after every
//! sequence the discrete states, events and impact outputs are compared too. The number of
//! sequences can be raised with EXO_FUZZ_SEQUENCES (the walking FMU's is half of it).

use std::ptr;

use exo_tests::built_fmu;
use fmi::*;
use fmu_import::{Fmu, Instance};

/// xorshift64*: deterministic, so a failure is reproducible from its sequence number.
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
    fn chance(&mut self, p: f64) -> bool {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 <= p
    }
}

const REALS: [f64; 16] = [
    0.0,
    1.0,
    -1.0,
    0.5,
    1e-3,
    2.0,
    10.0,
    -50.0,
    1e3,
    1e300,
    -1e300,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e-300,
    f64::MIN_POSITIVE,
];
const STEPS: [f64; 11] = [
    1e-3,
    2e-3,
    5e-4,
    0.01,
    0.05,
    0.0,
    -1e-3,
    f64::NAN,
    f64::INFINITY,
    1e-300,
    1.0,
];
const INTS: [i32; 10] = [-5, 0, 1, 2, 3, 5, 6, 7, 50, 300];
const MAX_STEPS: i32 = 300;

fn status_ok(s: fmi2Status) -> bool {
    (fmi2OK..=fmi2Fatal).contains(&s)
}

struct Ctx<'a> {
    fmu: &'a Fmu,
    inst: Instance<'a>,
    /// The number of continuous states.
    nx: usize,
    n_vars: u32,
    states: Vec<fmi2FMUstate>,
    bytes: Vec<Vec<u8>>,
    time_guess: f64,
}

impl Ctx<'_> {
    fn random_vr(&self, rng: &mut Rng) -> u32 {
        if rng.chance(0.1) {
            rng.pick(&[self.n_vars, self.n_vars + 7, u32::MAX, 1_000_000])
        } else {
            rng.below(self.n_vars as u64) as u32
        }
    }

    fn bound_work(&self) {
        let vr = self.fmu.vr("solver_max_steps");
        unsafe { (self.fmu.api.set_integer)(self.inst.c, &vr, 1, &MAX_STEPS) };
    }

    /// One random call; returns its status.
    fn call(&mut self, rng: &mut Rng) -> fmi2Status {
        let api = &self.fmu.api;
        let c = self.inst.c;
        let n = rng.below(4) as usize + 1;
        let vrs: Vec<u32> = (0..n).map(|_| self.random_vr(rng)).collect();
        let null_arrays = rng.chance(0.05);
        unsafe {
            match rng.below(30) {
                0 => {
                    let tol = rng.pick(&REALS);
                    let stop = rng.pick(&[0.005, 0.02, 0.1, f64::NAN, -1.0, 1e300]);
                    let start = rng.pick(&[0.0, 0.0, 0.0, 1.0, f64::NAN]);
                    let s = (api.setup_experiment)(
                        c,
                        rng.below(2) as i32,
                        tol,
                        start,
                        rng.below(2) as i32,
                        stop,
                    );
                    if s == fmi2OK {
                        self.time_guess = start;
                    }
                    s
                }
                1 => (api.enter_initialization_mode)(c),
                2 => (api.exit_initialization_mode)(c),
                3 | 4 => {
                    let vals: Vec<f64> = (0..n).map(|_| rng.pick(&REALS)).collect();
                    if null_arrays {
                        (api.set_real)(c, ptr::null(), n, ptr::null())
                    } else {
                        (api.set_real)(c, vrs.as_ptr(), n, vals.as_ptr())
                    }
                }
                5 => {
                    let vals: Vec<i32> = (0..n).map(|_| rng.pick(&INTS)).collect();
                    (api.set_integer)(c, vrs.as_ptr(), n, vals.as_ptr())
                }
                6 => {
                    let vals: Vec<i32> = (0..n).map(|_| rng.pick(&[0, 1, 2, -1])).collect();
                    (api.set_boolean)(c, vrs.as_ptr(), n, vals.as_ptr())
                }
                7 => {
                    let mut out = vec![0.0; n];
                    if null_arrays {
                        (api.get_real)(c, vrs.as_ptr(), n, ptr::null_mut())
                    } else {
                        (api.get_real)(c, vrs.as_ptr(), n, out.as_mut_ptr())
                    }
                }
                8 => {
                    let mut out = vec![0; n];
                    (api.get_integer)(c, vrs.as_ptr(), n, out.as_mut_ptr())
                }
                9 => {
                    let mut out = vec![0; n];
                    (api.get_boolean)(c, vrs.as_ptr(), n, out.as_mut_ptr())
                }
                10 => {
                    let mut out = vec![ptr::null(); n];
                    (api.get_string)(c, vrs.as_ptr(), n, out.as_mut_ptr())
                }
                11..=14 => {
                    let h = rng.pick(&STEPS);
                    let t = if rng.chance(0.8) {
                        self.time_guess
                    } else {
                        rng.pick(&REALS)
                    };
                    let s = (api.do_step)(c, t, h, rng.below(2) as i32);
                    if s == fmi2OK {
                        self.time_guess = t + h;
                    }
                    s
                }
                15 => {
                    let mut st: fmi2FMUstate = if rng.chance(0.3) && !self.states.is_empty() {
                        self.states[0]
                    } else {
                        ptr::null_mut()
                    };
                    let s = (api.get_fmu_state)(c, &mut st);
                    if s == fmi2OK && !self.states.contains(&st) {
                        self.states.push(st);
                    }
                    s
                }
                16 => {
                    let mut bogus = 0u64;
                    let st = if !self.states.is_empty() && rng.chance(0.8) {
                        self.states[rng.below(self.states.len() as u64) as usize]
                    } else if rng.chance(0.5) {
                        ptr::null_mut()
                    } else {
                        &mut bogus as *mut u64 as fmi2FMUstate
                    };
                    let s = (api.set_fmu_state)(c, st);
                    if s == fmi2OK {
                        let mut t = 0.0;
                        (api.get_real_status)(c, fmi2LastSuccessfulTime, &mut t);
                        self.time_guess = t;
                    }
                    s
                }
                17 => {
                    if self.states.is_empty() || rng.chance(0.2) {
                        let mut st: fmi2FMUstate = ptr::null_mut();
                        (api.free_fmu_state)(c, &mut st)
                    } else {
                        let k = rng.below(self.states.len() as u64) as usize;
                        let mut st = self.states.swap_remove(k);
                        (api.free_fmu_state)(c, &mut st)
                    }
                }
                18 => {
                    let st = self.states.first().copied().unwrap_or(ptr::null_mut());
                    let mut size = 0usize;
                    let s = (api.serialized_fmu_state_size)(c, st, &mut size);
                    if s != fmi2OK {
                        return s;
                    }
                    let mut buf = vec![0u8; size];
                    let s =
                        (api.serialize_fmu_state)(c, st, buf.as_mut_ptr() as *mut fmi2Byte, size);
                    if s == fmi2OK {
                        self.bytes.push(buf);
                    }
                    s
                }
                19 => {
                    // Random bytes, or a valid buffer mutated: truncated, extended, bit-flipped.
                    let mut buf = match self.bytes.last() {
                        Some(b) if rng.chance(0.7) => b.clone(),
                        _ => (0..rng.below(300)).map(|_| rng.next() as u8).collect(),
                    };
                    match rng.below(4) {
                        0 if !buf.is_empty() => buf.truncate(rng.below(buf.len() as u64) as usize),
                        1 => buf.push(rng.next() as u8),
                        2 if !buf.is_empty() => {
                            let k = rng.below(buf.len() as u64) as usize;
                            buf[k] ^= 1 << rng.below(8);
                        }
                        _ => {}
                    }
                    let mut st: fmi2FMUstate = ptr::null_mut();
                    let s = (api.de_serialize_fmu_state)(
                        c,
                        buf.as_ptr() as *const fmi2Byte,
                        buf.len(),
                        &mut st,
                    );
                    if s == fmi2OK {
                        self.states.push(st);
                    }
                    s
                }
                20 => (api.terminate)(c),
                21 => {
                    let s = (api.reset)(c);
                    self.time_guess = 0.0;
                    self.bound_work();
                    s
                }
                22 => {
                    let orders: Vec<i32> = (0..n).map(|_| rng.pick(&[1, 1, 0, 2, -1])).collect();
                    let vals: Vec<f64> = (0..n).map(|_| rng.pick(&REALS)).collect();
                    (api.set_real_input_derivatives)(
                        c,
                        vrs.as_ptr(),
                        n,
                        orders.as_ptr(),
                        vals.as_ptr(),
                    )
                }
                23 => {
                    let orders: Vec<i32> = (0..n).map(|_| rng.pick(&[1, 1, 2])).collect();
                    let mut out = vec![0.0; n];
                    (api.get_real_output_derivatives)(
                        c,
                        vrs.as_ptr(),
                        n,
                        orders.as_ptr(),
                        out.as_mut_ptr(),
                    )
                }
                24 => {
                    let knowns: Vec<u32> = (0..n).map(|_| self.random_vr(rng)).collect();
                    let dv: Vec<f64> = (0..n).map(|_| rng.pick(&REALS)).collect();
                    let mut out = vec![0.0; n];
                    (api.get_directional_derivative)(
                        c,
                        vrs.as_ptr(),
                        n,
                        knowns.as_ptr(),
                        n,
                        dv.as_ptr(),
                        out.as_mut_ptr(),
                    )
                }
                26 => {
                    let t = if rng.chance(0.8) {
                        self.time_guess + rng.pick(&[0.0, 1e-4, 1e-3, -1e-4])
                    } else {
                        rng.pick(&REALS)
                    };
                    (api.set_time)(c, t)
                }
                27 => {
                    // The current states, perturbed, sometimes non-finite or of the wrong length.
                    let mut x = vec![0.0; self.nx];
                    (api.get_continuous_states)(c, x.as_mut_ptr(), self.nx);
                    for v in x.iter_mut() {
                        if rng.chance(0.2) {
                            *v += rng.pick(&REALS);
                        }
                    }
                    let n = rng.pick(&[self.nx, self.nx, self.nx, 0, 1, self.nx + 1]);
                    x.resize(self.nx + 1, 0.0);
                    if null_arrays {
                        (api.set_continuous_states)(c, ptr::null(), n)
                    } else {
                        (api.set_continuous_states)(c, x.as_ptr(), n)
                    }
                }
                28 => {
                    let n = rng.pick(&[self.nx, self.nx, 0, 6, 1, self.nx + 3]);
                    let mut out = vec![0.0; n.max(1)];
                    let p = if null_arrays {
                        ptr::null_mut()
                    } else {
                        out.as_mut_ptr()
                    };
                    match rng.below(4) {
                        0 => (api.get_derivatives)(c, p, n),
                        1 => (api.get_continuous_states)(c, p, n),
                        2 => (api.get_nominals_of_continuous_states)(c, p, n),
                        _ => (api.get_event_indicators)(c, p, n),
                    }
                }
                29 => match rng.below(4) {
                    0 => (api.enter_event_mode)(c),
                    1 => {
                        let mut info = fmi2EventInfo {
                            newDiscreteStatesNeeded: 0,
                            terminateSimulation: 0,
                            nominalsOfContinuousStatesChanged: 0,
                            valuesOfContinuousStatesChanged: 0,
                            nextEventTimeDefined: 0,
                            nextEventTime: 0.0,
                        };
                        let p = if null_arrays {
                            ptr::null_mut()
                        } else {
                            &mut info as *mut fmi2EventInfo
                        };
                        (api.new_discrete_states)(c, p)
                    }
                    2 => (api.enter_continuous_time_mode)(c),
                    _ => {
                        let (mut a, mut b) = (0, 0);
                        if null_arrays {
                            (api.completed_integrator_step)(c, 1, ptr::null_mut(), &mut b)
                        } else {
                            (api.completed_integrator_step)(c, 1, &mut a, &mut b)
                        }
                    }
                },
                _ => {
                    let kind = rng.pick(&[0, 1, 2, 3, 4, -1]);
                    match rng.below(6) {
                        0 => {
                            let mut v = 0;
                            (api.get_status)(c, kind, &mut v)
                        }
                        1 => {
                            let mut v = 0.0;
                            (api.get_real_status)(c, kind, &mut v)
                        }
                        2 => {
                            let mut v = 0;
                            (api.get_integer_status)(c, kind, &mut v)
                        }
                        3 => {
                            let mut v = 0;
                            (api.get_boolean_status)(c, kind, &mut v)
                        }
                        4 => (api.cancel_step)(c),
                        _ => {
                            let cats = [c"logCalls".as_ptr(), c"noSuchCategory".as_ptr()];
                            (api.set_debug_logging)(
                                c,
                                rng.below(2) as i32,
                                rng.below(3) as usize,
                                cats.as_ptr(),
                            )
                        }
                    }
                }
            }
        }
    }
}

/// What a normal run does for one model: its number of 1 ms steps and the Real outputs it reads.
#[derive(Clone, Copy)]
struct Normal {
    steps: usize,
    outs: &'static [&'static str],
    /// Integer outputs read after each step too (the walker's discrete states).
    ints: &'static [&'static str],
}

const PASSIVE_EXO5: Normal = Normal {
    steps: 20,
    outs: &[
        "phi[1]", "phi[3]", "xi[2]", "dphi[4]", "E_total", "W_in", "A_x[5]",
    ],
    ints: &[],
};

/// The walker's first heel strike is at 0.052 s: 60 steps go through it.
const WALK: Normal = Normal {
    steps: 60,
    outs: &[
        "phi[1]", "phi[3]", "xi[2]", "dphi[4]", "E_total", "W_in", "A_x[5]", "W_impact",
        "x_stance", "t_strike",
    ],
    ints: &["stance_leg", "n_strikes"],
};

fn read_ints(fmu: &Fmu, inst: &Instance, names: &[&str], all: &mut Vec<f64>) {
    for n in names {
        let (vr, mut v) = (fmu.vr(n), 0);
        let s = unsafe { (fmu.api.get_integer)(inst.c, &vr, 1, &mut v) };
        assert_eq!(s, fmi2OK, "fmi2GetInteger({n})");
        all.push(v as f64);
    }
}

/// A normal simulation: `normal.steps` steps of 1 ms with a torque at the hip.
fn normal_run(fmu: &Fmu, inst: &Instance, normal: Normal) -> Vec<f64> {
    inst.setup_experiment(Some(1e-6), 0.0, Some(0.36)).unwrap();
    inst.set_real(&[fmu.vr("tau[3]"), fmu.vr("F[2]")], &[4.0, -30.0])
        .unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    let outs: Vec<u32> = fmu.vrs(normal.outs);
    let mut all = Vec::new();
    let mut y = vec![0.0; outs.len()];
    for k in 0..normal.steps {
        inst.do_step(k as f64 * 1e-3, 1e-3).unwrap();
        inst.get_real(&outs, &mut y).unwrap();
        all.extend_from_slice(&y);
        read_ints(fmu, inst, normal.ints, &mut all);
    }
    all
}

/// A normal Model Exchange run: `normal.steps` forward-Euler steps of 1 ms with a torque at the
/// hip, through the event iteration and Continuous-Time Mode; where an event indicator changes
/// sign over a step, Event Mode and fmi2NewDiscreteStates apply the event at the step's end.
fn normal_run_me(fmu: &Fmu, inst: &Instance, normal: Normal) -> Vec<f64> {
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.set_real(&[fmu.vr("tau[3]"), fmu.vr("F[2]")], &[4.0, -30.0])
        .unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    inst.new_discrete_states().unwrap();
    inst.enter_continuous_time_mode().unwrap();
    let nx = fmu.continuous_state_count();
    let nz = fmu.md.number_of_event_indicators as usize;
    let outs: Vec<u32> = fmu.vrs(normal.outs);
    let (mut x, mut dx, mut y) = (vec![0.0; nx], vec![0.0; nx], vec![0.0; outs.len()]);
    let (mut z0, mut z) = (vec![0.0; nz], vec![0.0; nz]);
    inst.get_event_indicators(&mut z0).unwrap();
    let mut all = Vec::new();
    for k in 0..normal.steps {
        inst.get_continuous_states(&mut x).unwrap();
        inst.get_derivatives(&mut dx).unwrap();
        for (x, d) in x.iter_mut().zip(&dx) {
            *x += 1e-3 * d;
        }
        inst.set_time((k + 1) as f64 * 1e-3).unwrap();
        inst.set_continuous_states(&x).unwrap();
        inst.completed_integrator_step().unwrap();
        inst.get_event_indicators(&mut z).unwrap();
        if z.iter().zip(&z0).any(|(a, b)| (*a > 0.0) != (*b > 0.0)) {
            inst.enter_event_mode().unwrap();
            inst.new_discrete_states().unwrap();
            inst.enter_continuous_time_mode().unwrap();
            inst.get_event_indicators(&mut z).unwrap();
        }
        z0.copy_from_slice(&z);
        inst.get_real(&outs, &mut y).unwrap();
        all.extend_from_slice(&y);
        all.extend_from_slice(&dx);
        read_ints(fmu, inst, normal.ints, &mut all);
    }
    all
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// The number of sequences: EXO_FUZZ_SEQUENCES (default 10,000) divided by `divisor`.
fn sequences(divisor: u64) -> u64 {
    std::env::var("EXO_FUZZ_SEQUENCES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000)
        / divisor
}

#[test]
fn random_call_sequences_never_crash_always_log_and_leave_no_trace() {
    fuzz("PassiveExo5", PASSIVE_EXO5, sequences(1));
}

#[test]
fn random_call_sequences_on_the_walking_fmu_never_crash_always_log_and_leave_no_trace() {
    let reference = fuzz("PassiveExo5Walk", WALK, sequences(2));
    // The normal runs the sequences are compared with go through the first heel strike, in
    // both interfaces: n_strikes (the last entry of a step's record) is 1 at their end, 0 at
    // their start, and leg 2 stands.
    for (run, record) in [(&reference.0, 12), (&reference.1, 12 + 25)] {
        let last = &run[run.len() - record..];
        let first = &run[..record];
        assert_eq!(
            (first[record - 2], first[record - 1]),
            (1.0, 0.0),
            "{record}"
        );
        assert_eq!((last[record - 2], last[record - 1]), (2.0, 1.0), "{record}");
    }
}

/// Runs `sequences` random call sequences on `model`; returns the normal runs (Co-Simulation,
/// Model Exchange) every instance was compared with.
fn fuzz(model: &str, normal_kind: Normal, sequences: u64) -> (Vec<f64>, Vec<f64>) {
    let fmu = Fmu::load(&built_fmu(model)).unwrap();
    let reference_values = (
        normal_run(&fmu, &fmu.instantiate("reference").unwrap(), normal_kind),
        normal_run_me(
            &fmu,
            &fmu.instantiate_model_exchange("reference").unwrap(),
            normal_kind,
        ),
    );
    let reference = bits(&reference_values.0);
    let reference_me = bits(&reference_values.1);
    // The run each interface's instances are compared with after a reset.
    let normal = |me: bool, inst: &Instance| {
        if me {
            bits(&normal_run_me(&fmu, inst, normal_kind))
        } else {
            bits(&normal_run(&fmu, inst, normal_kind))
        }
    };
    let new_instance = |me: bool, name: &str| {
        if me {
            fmu.instantiate_model_exchange(name).unwrap()
        } else {
            fmu.instantiate(name).unwrap()
        }
    };
    let n_vars = fmu.md.model_variables.len() as u32;
    let mut calls = 0u64;
    let mut refusals = 0u64;
    let mut discards = 0u64;
    for seq in 0..sequences {
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ (seq.wrapping_mul(0xD134_2543_DE82_EF95) | 1));
        let me = seq % 2 == 1;
        let inst = new_instance(me, "fuzz");
        let mut ctx = Ctx {
            fmu: &fmu,
            inst,
            nx: fmu.continuous_state_count(),
            n_vars,
            states: Vec::new(),
            bytes: Vec::new(),
            time_guess: 0.0,
        };
        ctx.bound_work();
        if rng.chance(0.6) {
            // Start most sequences from an initialized slave, so that they reach deeper states.
            let stop = rng.pick(&[0.02, 0.05, 0.36]);
            ctx.inst
                .setup_experiment(Some(1e-6), 0.0, Some(stop))
                .unwrap();
            ctx.inst.enter_initialization_mode().unwrap();
            ctx.inst.exit_initialization_mode().unwrap();
            if me && rng.chance(0.7) {
                ctx.inst.new_discrete_states().unwrap();
                ctx.inst.enter_continuous_time_mode().unwrap();
            }
        }
        let len = 5 + rng.below(40);
        for k in 0..len {
            let logged_before = ctx.inst.messages().len();
            let s = ctx.call(&mut rng);
            calls += 1;
            assert!(
                status_ok(s),
                "sequence {seq}, call {k}: undefined status {s}"
            );
            if s != fmi2OK {
                refusals += 1;
                discards += (s == fmi2Discard) as u64;
                let m = ctx.inst.messages();
                assert!(
                    m.len() > logged_before,
                    "sequence {seq}, call {k}: status {s} without a logged reason"
                );
                let r = m.last().unwrap();
                assert_eq!(r.status, s, "sequence {seq}, call {k}: logged {r:?}");
                assert!(
                    !r.message.is_empty() && r.category.starts_with("logStatus"),
                    "{r:?}"
                );
            }
        }
        // Whatever happened, a reset gives the untouched behaviour back, bit for bit.
        ctx.inst.reset().unwrap();
        let expected = if me { &reference_me } else { &reference };
        assert_eq!(
            &normal(me, &ctx.inst),
            expected,
            "sequence {seq}: reset did not restore the instance"
        );
        if seq % 1000 < 2 {
            // And so does a fresh instance created after all that.
            let fresh = new_instance(me, "fresh");
            assert_eq!(
                &normal(me, &fresh),
                expected,
                "sequence {seq}: a fresh instance differs"
            );
        }
        // Unfreed FMU states are freed with the instance.
    }
    eprintln!("fuzz {model}: {sequences} sequences, {calls} calls, {refusals} refused or discarded ({discards} discards)");
    assert!(
        refusals > calls / 10,
        "the fuzz should exercise refusals: {refusals} of {calls}"
    );
    assert!(
        discards > 0,
        "the fuzz should reach at least one discarded step"
    );
    reference_values
}
