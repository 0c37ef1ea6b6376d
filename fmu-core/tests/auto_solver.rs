//! `solver = 0` (auto) picks, while it runs, the cheaper of Kutta–Nyström 3(2) and
//! Dormand–Prince 5(4) (fmu_core::passive_exo5::AutoPolicy), by their evaluations at new
//! coordinates: checked on the reference PI phase at two tolerances where the cheaper method
//! differs; and its choices depend on nothing outside the saved state: a simulation restored at
//! any step continues bit for bit, and reading output derivatives between steps changes nothing.

use fmu_core::passive_exo5::reference::{feedforward_table, FeedForwardRow as Row};
use fmu_core::passive_exo5::{info, vr, PassiveExo5, PassiveExo5Sim, NL};
use fmu_core::sim::Simulation;

const KP: [f64; 5] = [120.0, 75.0, 20.0, 6.0, 35.0];
const STEPS: usize = 360;

/// The PI + feed-forward loop around one simulation: its values and the controller's integral.
#[derive(Clone)]
struct Loop {
    values: Vec<f64>,
    integral: [f64; 5],
}

/// A simulation at the start of the 0.36 s phase with `solver` and `atol` (None: the default).
fn start(solver: f64, atol: Option<f64>) -> (PassiveExo5Sim, Loop, Vec<Row>) {
    let ff = feedforward_table(&PassiveExo5::default(), 0.36, 1e-3).unwrap();
    let mut values = info().start_values();
    for i in 0..NL {
        values[vr::PHI as usize + i] = ff[0].phi[i];
        values[vr::DPHI as usize + i] = ff[0].dphi[i];
        values[vr::XI as usize + i] = ff[0].xi[i];
    }
    values[vr::INIT_EQUILIBRIUM as usize] = 1.0;
    values[vr::SOLVER as usize] = solver;
    if let Some(a) = atol {
        values[vr::SOLVER_ATOL as usize] = a;
    }
    let mut sim = PassiveExo5Sim::new();
    sim.initialize(&mut values, 0.0, Some(1e-6)).unwrap();
    let lp = Loop {
        values,
        integral: [0.0; 5],
    };
    (sim, lp, ff)
}

/// Communication step `k` (from t = k ms): the controller sets τ, then the simulation steps.
fn step(sim: &mut PassiveExo5Sim, lp: &mut Loop, ff: &[Row], k: usize) {
    let row = &ff[k];
    for i in 0..NL {
        let e = row.dphi[i] - lp.values[vr::DPHI as usize + i];
        lp.integral[i] += e * 1e-3;
        lp.values[vr::TAU as usize + i] = row.tau[i] + KP[i] * e + 10.0 * KP[i] * lp.integral[i];
    }
    let derivs = vec![0.0; lp.values.len()];
    sim.do_step(&mut lp.values, (k + 1) as f64 * 1e-3, &derivs)
        .unwrap();
}

/// The whole phase; returns the simulation, the values at its end and the evaluations at new
/// coordinates it made.
fn run(solver: f64, atol: Option<f64>) -> (PassiveExo5Sim, Vec<f64>, u64) {
    let (mut sim, mut lp, ff) = start(solver, atol);
    for k in 0..STEPS {
        step(&mut sim, &mut lp, &ff, k);
    }
    let evals = sim.position_evaluations();
    (sim, lp.values, evals)
}

fn assert_same_bits(a: &[f64], b: &[f64], what: &str) {
    for k in 0..a.len() {
        assert_eq!(a[k].to_bits(), b[k].to_bits(), "{what}: value {k}");
    }
}

#[test]
fn auto_costs_about_what_the_cheaper_pair_costs() {
    for atol in [1e-6, 1e-11] {
        let (auto_sim, _, auto) = run(0.0, Some(atol));
        let (_, _, dopri) = run(1.0, Some(atol));
        let (_, _, kn) = run(5.0, Some(atol));
        let best = dopri.min(kn);
        eprintln!("atol {atol:e}: auto {auto}, Dormand-Prince {dopri}, Kutta-Nystrom {kn}");
        // Probing the other pair every 64 steps costs a few per cent at most.
        assert!(
            (auto as f64) < 1.05 * best as f64,
            "atol {atol:e}: auto {auto}, Dormand-Prince {dopri}, Kutta-Nystrom {kn}"
        );
        // The pairs auto chooses between are these two (Bogacki-Shampine is not one of them).
        let summary = auto_sim.solver_summary();
        assert!(
            summary.contains("auto (Kutta-Nystrom 3(2) or Dormand-Prince 5(4)"),
            "{summary}"
        );
        // And the two settings do pick different pairs: the test is not trivial.
        if atol < 1e-6 {
            assert!(dopri < kn, "atol {atol:e}: {dopri} vs {kn}");
        } else {
            assert!(kn < dopri, "atol {atol:e}: {kn} vs {dopri}");
        }
    }
}

#[test]
fn a_simulation_restored_at_any_step_continues_bit_for_bit() {
    // At both tolerances auto switches (probes, and at atol 1e-6 the start-up), so a decision
    // that depended on anything not saved would show at some restore point.
    for atol in [None, Some(1e-6)] {
        let (mut a, mut la, ff) = start(0.0, atol);
        let mut saves = Vec::new();
        for k in 0..STEPS {
            let mut words = Vec::new();
            a.save_state(&mut words);
            saves.push((k, words, la.clone()));
            step(&mut a, &mut la, &ff, k);
        }
        for (k, words, mut lb) in saves {
            let mut b = PassiveExo5Sim::new();
            b.load_parameters(&lb.values).unwrap();
            b.restore_state(&words).unwrap();
            for j in k..STEPS {
                step(&mut b, &mut lb, &ff, j);
            }
            assert_same_bits(
                &la.values,
                &lb.values,
                &format!("atol {atol:?}, restored at {k}"),
            );
            assert_eq!(a.stats(), b.stats(), "atol {atol:?}, restored at {k}");
        }
    }
}

#[test]
fn reading_output_derivatives_between_steps_changes_nothing() {
    // fmi2GetRealOutputDerivatives evaluates at other states than the integrator's, which leaves
    // the evaluation cache elsewhere: neither the results nor auto's choices may notice.
    for atol in [None, Some(1e-6)] {
        let (_, straight, _) = run(0.0, atol);
        let (mut sim, mut lp, ff) = start(0.0, atol);
        let derivs = vec![0.0; lp.values.len()];
        let mut out = vec![0.0; lp.values.len()];
        for k in 0..STEPS {
            sim.output_derivatives(&lp.values, &derivs, &mut out)
                .unwrap();
            step(&mut sim, &mut lp, &ff, k);
        }
        assert_same_bits(&straight, &lp.values, &format!("atol {atol:?}"));
    }
}
