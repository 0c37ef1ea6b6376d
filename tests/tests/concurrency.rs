//! Concurrency and determinism: instances share nothing, results are bit-identical across runs,
//! threads and serialization; an integrator fault is a Discard the instance recovers from.

use std::sync::Arc;

use exo_tests::built_fmu;
use fmi::*;
use fmu_import::{Fmu, Instance};

const OUTS: [&str; 8] = [
    "phi[1]", "phi[3]", "phi[5]", "xi[1]", "dphi[2]", "dxi[4]", "E_total", "W_in",
];

fn start(fmu: &Fmu, i: &Instance, k: usize) {
    i.setup_experiment(Some(1e-6), 0.0, Some(0.36)).unwrap();
    i.set_real(
        &[fmu.vr("tau[3]"), fmu.vr("F[1]"), fmu.vr("phi[2]")],
        &[k as f64, -10.0 * k as f64, 0.01 * k as f64],
    )
    .unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
}

fn steps(fmu: &Fmu, i: &Instance, from: usize, n: usize, k: usize) -> Vec<u64> {
    let vrs: Vec<u32> = fmu.vrs(&OUTS);
    let mut y = vec![0.0; vrs.len()];
    let mut out = Vec::new();
    for s in from..from + n {
        // A time-varying input, different per instance.
        i.set_real(&[fmu.vr("tau[4]")], &[(s as f64 * 0.01 + k as f64).sin()])
            .unwrap();
        i.do_step(s as f64 * 1e-3, 1e-3).unwrap();
        i.get_real(&vrs, &mut y).unwrap();
        out.extend(y.iter().map(|v| v.to_bits()));
    }
    out
}

fn run_alone(fmu: &Fmu, k: usize) -> Vec<u64> {
    let i = fmu.instantiate(&format!("inst{k}")).unwrap();
    start(fmu, &i, k);
    steps(fmu, &i, 0, 150, k)
}

#[test]
fn eight_instances_on_four_threads_match_one_by_one() {
    let fmu = Arc::new(Fmu::load(&built_fmu("PassiveExo5")).unwrap());
    let sequential: Vec<Vec<u64>> = (0..8).map(|k| run_alone(&fmu, k)).collect();
    // Instances are interleaved step by step on each thread, and threads run at once.
    let parallel: Vec<Vec<u64>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..4)
            .map(|t| {
                let fmu = Arc::clone(&fmu);
                s.spawn(move || {
                    let (a, b) = (2 * t, 2 * t + 1);
                    let ia = fmu.instantiate("a").unwrap();
                    let ib = fmu.instantiate("b").unwrap();
                    start(&fmu, &ia, a);
                    start(&fmu, &ib, b);
                    let mut ra = Vec::new();
                    let mut rb = Vec::new();
                    for chunk in 0..15 {
                        ra.extend(steps(&fmu, &ia, chunk * 10, 10, a));
                        rb.extend(steps(&fmu, &ib, chunk * 10, 10, b));
                    }
                    vec![(a, ra), (b, rb)]
                })
            })
            .collect();
        let mut all = vec![Vec::new(); 8];
        for h in handles {
            for (k, r) in h.join().unwrap() {
                all[k] = r;
            }
        }
        all
    });
    for k in 0..8 {
        assert_eq!(
            parallel[k], sequential[k],
            "instance {k} differs when run concurrently"
        );
    }
    assert_ne!(
        sequential[0], sequential[1],
        "instances with different inputs must differ"
    );
}

#[test]
fn the_same_inputs_give_bit_identical_outputs_across_runs_and_processes() {
    let fmu = Fmu::load(&built_fmu("PassiveExo5")).unwrap();
    assert_eq!(run_alone(&fmu, 3), run_alone(&fmu, 3));
    // Across processes: the trajectory binary prints the bits of a run.
    let run = || {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_trajectory"))
            .arg(built_fmu("PassiveExo5"))
            .output()
            .unwrap();
        assert!(out.status.success());
        String::from_utf8(out.stdout).unwrap()
    };
    let (a, b) = (run(), run());
    assert!(a.len() > 1000);
    assert_eq!(a, b);
}

#[test]
fn serialize_deserialize_and_continue_equals_running_straight_through() {
    let fmu = Fmu::load(&built_fmu("PassiveExo5")).unwrap();
    // Constant inputs, so the integrator's FSAL stage and step size carry across steps.
    let straight = {
        let i = fmu.instantiate("straight").unwrap();
        start(&fmu, &i, 2);
        let mut r = const_steps(&fmu, &i, 0, 100);
        r.extend(const_steps(&fmu, &i, 100, 100));
        r
    };
    let i = fmu.instantiate("first").unwrap();
    start(&fmu, &i, 2);
    let mut r = const_steps(&fmu, &i, 0, 100);
    let s = i.get_state().unwrap();
    let bytes = i.serialize(s).unwrap();
    drop(i);
    let j = fmu.instantiate("second").unwrap();
    let s2 = j.deserialize(&bytes).unwrap();
    j.set_state(s2).unwrap();
    r.extend(const_steps(&fmu, &j, 100, 100));
    assert_eq!(r, straight);
}

fn const_steps(fmu: &Fmu, i: &Instance, from: usize, n: usize) -> Vec<u64> {
    let vrs: Vec<u32> = fmu.vrs(&OUTS);
    let mut y = vec![0.0; vrs.len()];
    let mut out = Vec::new();
    for s in from..from + n {
        i.do_step(s as f64 * 1e-3, 1e-3).unwrap();
        i.get_real(&vrs, &mut y).unwrap();
        out.extend(y.iter().map(|v| v.to_bits()));
    }
    out
}

#[test]
fn a_tolerance_too_tight_for_the_step_budget_is_a_discard_the_instance_recovers_from() {
    let fmu = Fmu::load(&built_fmu("PassiveExo5")).unwrap();
    let i = fmu.instantiate("fault").unwrap();
    i.setup_experiment(Some(1e-12), 0.0, Some(0.36)).unwrap();
    i.set_integer(&[fmu.vr("solver_max_steps")], &[4]).unwrap();
    i.set_real(&[fmu.vr("tau[3]")], &[20.0]).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    // Small steps fit the budget.
    let mut t = 0.0;
    for _ in 0..10 {
        i.do_step(t, 1e-5).unwrap();
        t += 1e-5;
    }
    let saved = i.get_state().unwrap();
    // A 10 ms step at rtol 1e-12 needs far more than 4 internal steps.
    assert_eq!(i.do_step_status(t, 1e-2), fmi2Discard);
    let last = i.last_successful_time().unwrap();
    assert!(last >= t && last < t + 1e-2, "{last}");
    // A spent step budget leaves a sound state that shorter steps get past: the slave does not
    // ask to terminate.
    assert!(!i.terminated().unwrap());
    let msg = i.messages().last().unwrap().clone();
    assert_eq!(msg.status, fmi2Discard);
    assert!(
        msg.message.contains("maximum number of steps"),
        "{}",
        msg.message
    );
    // Restore and go on with steps the budget allows.
    i.set_state(saved).unwrap();
    for _ in 0..10 {
        i.do_step(t, 1e-5).unwrap();
        t += 1e-5;
    }
}
