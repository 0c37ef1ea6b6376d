//! The human-effort outputs of PassiveExo5 (docs/MODEL.md §1.5) against hand calculations: the
//! rates at one state, a static hold (J_tau2 = Σ τ² t, no work), a hinge turning at constant
//! velocity against its damper (W_human_pos = τ ω t), and the integrals of a run with torques
//! held over each step.

use super::*;
use crate::sim::Simulation;

fn started(edit: impl FnOnce(&mut Vec<f64>)) -> (PassiveExo5Sim, Vec<f64>) {
    let mut values = info().start_values();
    edit(&mut values);
    let mut sim = PassiveExo5Sim::new();
    sim.initialize(&mut values, 0.0, None).unwrap();
    (sim, values)
}

fn run(sim: &mut PassiveExo5Sim, values: &mut [f64], steps: usize, h: f64) {
    let derivs = vec![0.0; values.len()];
    let t0 = sim.time();
    for k in 1..=steps {
        sim.do_step(values, t0 + k as f64 * h, &derivs).unwrap();
    }
    sim.step_outputs(values).unwrap();
}

const TAU: [f64; NL] = [2.0, -3.0, 0.0, 1.0, 0.5];
const DPHI: [f64; NL] = [1.0, 1.0, 5.0, -2.0, 0.0];

#[test]
fn the_effort_outputs_at_a_state_are_the_hand_values() {
    let (mut sim, mut values) = started(|v| {
        for i in 0..NL {
            v[vr::TAU as usize + i] = TAU[i];
            v[vr::DPHI as usize + i] = DPHI[i];
            v[vr::PHI as usize + i] += 0.1 * (i as f64 + 1.0);
        }
    });
    sim.compute_outputs(&mut values).unwrap();
    let c = Params::default().c_hinge;
    let rest = Params::default().phi_rest;
    for i in 0..NL {
        let p = TAU[i] * DPHI[i];
        assert_eq!(values[vr::P_HUMAN as usize + i], p, "P_human[{}]", i + 1);
        let spring = -c[i] * (values[vr::PHI as usize + i] - rest[i]);
        assert_eq!(values[vr::TAU_SPRING as usize + i], spring);
        assert_eq!(values[vr::P_SPRING as usize + i], spring * DPHI[i]);
    }
    // P = (2, -3, 0, -2, 0): positive part 2, negative part 3 + 2, Σ τ² = 4 + 9 + 1 + 0.25.
    assert_eq!(values[vr::P_HUMAN_POS as usize], 2.0);
    assert_eq!(values[vr::P_HUMAN_NEG as usize], 5.0);
    assert_eq!(values[vr::TAU_SQ as usize], 14.25);
    // The Model Exchange derivatives of the three integrals are the same rates.
    let mut dx = vec![f64::NAN; values.len()];
    sim.derivatives(&values, &mut dx).unwrap();
    assert_eq!(dx[vr::W_HUMAN_POS as usize], 2.0);
    assert_eq!(dx[vr::W_HUMAN_NEG as usize], 5.0);
    assert_eq!(dx[vr::J_TAU2 as usize], 14.25);
}

#[test]
fn a_static_hold_costs_tau_squared_times_time_and_no_work() {
    // The reference's first posture, link springs in equilibrium, held by the inverse-dynamics
    // torques at rest.
    let model = PassiveExo5::default();
    let (phi, _, _) = reference::ReferenceMotion::new().at(0.0);
    let xi = model
        .static_equilibrium_xi(&phi, &model.params().xi_rest, &[0.0; NL])
        .unwrap();
    let mut q = Coords::zeros();
    for i in 0..NL {
        q[i] = phi[i];
        q[NL + i] = xi[i];
    }
    let (tau, _) = model.inverse_dynamics(&q, &Coords::zeros(), &[0.0; NL]);
    let (mut sim, mut values) = started(|v| {
        v[vr::SOLVER_RTOL as usize] = 1e-10;
        for i in 0..NL {
            v[vr::PHI as usize + i] = phi[i];
            v[vr::XI as usize + i] = xi[i];
            v[vr::TAU as usize + i] = tau[i];
        }
    });
    let t = 0.2;
    run(&mut sim, &mut values, 200, 1e-3);
    let sum_sq: f64 = tau.iter().map(|x| x * x).sum();
    assert!(sum_sq > 100.0, "the hold needs torque: {tau:?}");
    let j = values[vr::J_TAU2 as usize];
    assert!(
        (j - sum_sq * t).abs() <= 1e-12 * sum_sq * t,
        "J_tau2 {j} against {}",
        sum_sq * t
    );
    for k in [vr::W_HUMAN_POS, vr::W_HUMAN_NEG] {
        assert!(values[k as usize].abs() < 1e-9, "{}", values[k as usize]);
    }
    let moved = (0..NL)
        .map(|i| (values[vr::PHI as usize + i] - phi[i]).abs())
        .fold(0.0, f64::max);
    assert!(moved < 1e-8, "the posture is held: moved {moved}");
}

#[test]
fn a_hinge_turning_at_constant_velocity_against_its_damper_does_tau_omega_t() {
    // No gravity, no hinge springs, the chain straight along one line (standing, legs
    // together), turning rigidly about the ankle at ω: the ankle damper takes d ω, which the
    // ankle torque supplies. Stiff link springs keep the links' lengths, so the rotation stays
    // rigid to about 1e-6 relative.
    let (omega, d) = (0.5, 4.0);
    let (mut sim, mut values) = started(|v| {
        v[vr::G as usize] = 0.0;
        v[vr::SOLVER_RTOL as usize] = 1e-10;
        for i in 0..NL {
            v[vr::C_HINGE as usize + i] = 0.0;
            v[vr::K_LINK as usize + i] = 1e7;
        }
        v[vr::D_HINGE as usize] = d;
        v[vr::DPHI as usize] = omega;
        v[vr::TAU as usize] = d * omega;
    });
    let t = 0.1;
    run(&mut sim, &mut values, 100, 1e-3);
    let w = values[vr::DPHI as usize];
    assert!((w - omega).abs() < 1e-5 * omega, "ω {w}");
    let expect = d * omega * omega * t;
    let pos = values[vr::W_HUMAN_POS as usize];
    assert!(
        (pos - expect).abs() < 1e-5 * expect,
        "W_human_pos {pos} against {expect}"
    );
    assert!(values[vr::W_HUMAN_NEG as usize] < 1e-9 * expect);
    let j = values[vr::J_TAU2 as usize];
    assert!(
        (j - (d * omega).powi(2) * t).abs() <= 1e-12 * j,
        "J_tau2 {j}"
    );
}

#[test]
fn the_integrals_follow_the_held_torques_and_close_with_the_input_work() {
    // Torques changed at every communication step and held over it (no input derivatives):
    // J_tau2 is Σ_steps Σ_i τ_i² h exactly, and with F = 0 the positive minus the negative work
    // is W_in.
    let (mut sim, mut values) = started(|v| {
        let (phi, dphi, _) = reference::ReferenceMotion::new().at(0.0);
        for i in 0..NL {
            v[vr::PHI as usize + i] = phi[i];
            v[vr::DPHI as usize + i] = dphi[i];
        }
        v[vr::INIT_EQUILIBRIUM as usize] = 1.0;
    });
    let derivs = vec![0.0; values.len()];
    let h = 1e-3;
    let mut expect_j = 0.0;
    let (mut last_pos, mut last_neg) = (0.0, 0.0);
    for k in 0..200 {
        let t = k as f64 * h;
        let mut step_sq = 0.0;
        for i in 0..NL {
            let tau = 30.0 * (25.0 * t + i as f64).sin();
            values[vr::TAU as usize + i] = tau;
            step_sq += tau * tau;
        }
        expect_j += step_sq * h;
        sim.do_step(&mut values, t + h, &derivs).unwrap();
        let (pos, neg) = (
            values[vr::W_HUMAN_POS as usize],
            values[vr::W_HUMAN_NEG as usize],
        );
        assert!(pos >= last_pos && neg >= last_neg, "the parts only grow");
        (last_pos, last_neg) = (pos, neg);
    }
    let j = values[vr::J_TAU2 as usize];
    assert!(
        (j - expect_j).abs() <= 1e-12 * expect_j,
        "J_tau2 {j} against {expect_j}"
    );
    let (pos, neg, w_in) = (last_pos, last_neg, values[vr::W_IN as usize]);
    assert!(pos > 1.0 && neg > 1.0, "both signs of work: {pos} {neg}");
    assert!(
        ((pos - neg) - w_in).abs() < 1e-6 * (pos + neg),
        "W_human_pos - W_human_neg = {} against W_in = {w_in}",
        pos - neg
    );
}
