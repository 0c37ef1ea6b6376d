//! `solver = 0` (auto) picks, while it runs, the cheaper of Kutta–Nyström 3(2) and
//! Dormand–Prince 5(4) (fmu_core::passive_exo5::AutoPolicy), by their evaluations at new
//! coordinates: checked on the reference PI phase at two tolerances where the cheaper method
//! differs, and a saved and restored simulation continues bit for bit.

use fmu_core::passive_exo5::reference::feedforward_table;
use fmu_core::passive_exo5::{info, vr, PassiveExo5, PassiveExo5Sim, NL};
use fmu_core::sim::Simulation;

const KP: [f64; 5] = [120.0, 75.0, 20.0, 6.0, 35.0];

/// The 0.36 s phase under the PI + feed-forward controller; returns the simulation (after
/// `steps` steps), the values and the controller's integral state.
fn run(solver: f64, atol: Option<f64>, steps: usize) -> (PassiveExo5Sim, Vec<f64>, u64) {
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
    let derivs = vec![0.0; values.len()];
    let mut sim = PassiveExo5Sim::new();
    sim.initialize(&mut values, 0.0, Some(1e-6)).unwrap();
    let mut integral = [0.0; 5];
    for (k, row) in ff.iter().enumerate().take(steps) {
        for i in 0..NL {
            let e = row.dphi[i] - values[vr::DPHI as usize + i];
            integral[i] += e * 1e-3;
            values[vr::TAU as usize + i] = row.tau[i] + KP[i] * e + 10.0 * KP[i] * integral[i];
        }
        sim.do_step(&mut values, (k + 1) as f64 * 1e-3, &derivs)
            .unwrap();
    }
    let evals = sim.position_evaluations();
    (sim, values, evals)
}

#[test]
fn auto_costs_about_what_the_cheaper_pair_costs() {
    for atol in [1e-6, 1e-11] {
        let (auto_sim, _, auto) = run(0.0, Some(atol), 360);
        let (_, _, dopri) = run(1.0, Some(atol), 360);
        let (_, _, kn) = run(5.0, Some(atol), 360);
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
fn a_restored_auto_simulation_continues_bit_for_bit() {
    let (mut a, mut va, _) = run(0.0, None, 100);
    let mut saved = Vec::new();
    a.save_state(&mut saved);
    let vb0 = va.clone();
    let derivs = vec![0.0; va.len()];
    let tau: Vec<f64> = (0..NL).map(|i| -50.0 + 10.0 * i as f64).collect();
    let step_all = |sim: &mut PassiveExo5Sim, v: &mut Vec<f64>| {
        for k in 100..300 {
            for i in 0..NL {
                v[vr::TAU as usize + i] = tau[i] * (1.0 + 0.01 * (k % 7) as f64);
            }
            sim.do_step(v, (k + 1) as f64 * 1e-3, &derivs).unwrap();
        }
    };
    step_all(&mut a, &mut va);
    let mut b = PassiveExo5Sim::new();
    let mut vb = vb0;
    b.load_parameters(&vb).unwrap();
    b.restore_state(&saved).unwrap();
    step_all(&mut b, &mut vb);
    for k in 0..va.len() {
        assert_eq!(va[k].to_bits(), vb[k].to_bits(), "value {k}");
    }
    assert_eq!(a.stats(), b.stats());
}
