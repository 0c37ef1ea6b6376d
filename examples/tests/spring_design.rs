//! The spring design (exo_examples::spring_design): the optimizer against the closed-form
//! least squares, the affine structure it rests on, and the shipped table re-evaluated.

use exo_examples::spring_design::{
    closed_form, evaluate, human_torque, optimize, Design, C_MAX, REST_MAX_DEG, REST_MIN_DEG,
};
use fmu_core::passive_exo5::{Params, NL};

#[test]
fn the_optimizer_finds_the_closed_form_optimum() {
    let base = Params::default();
    let opt = optimize(&base).unwrap();
    let exact = closed_form(&base).unwrap();
    assert!(opt.design.within_bounds(1e-9), "{:?}", opt.design);
    assert!(exact.within_bounds(1e-9), "{exact:?}");
    for i in 0..NL {
        assert!(
            (opt.design.c_hinge[i] - exact.c_hinge[i]).abs() < 1e-4,
            "hinge {}: c {} vs {}",
            i + 1,
            opt.design.c_hinge[i],
            exact.c_hinge[i]
        );
        if exact.c_hinge[i] > 0.0 {
            assert!(
                (opt.design.phi_rest[i] - exact.phi_rest[i]).abs() < 1e-5,
                "hinge {}: rest {} vs {} rad",
                i + 1,
                opt.design.phi_rest[i],
                exact.phi_rest[i]
            );
        }
    }
    let j_exact = evaluate(&base, &exact).unwrap().j_tau2_total();
    assert!(
        (opt.j_tau2 - j_exact).abs() <= 1e-9 * j_exact,
        "J_tau2 {} vs {j_exact}",
        opt.j_tau2
    );
    // The optimum is not trivial: some spring at each bound, one interior.
    assert!(exact.c_hinge.contains(&C_MAX) && exact.c_hinge.contains(&0.0));
    assert!(exact.c_hinge.iter().any(|&c| c > 0.0 && c < C_MAX));
}

#[test]
fn the_human_torque_is_affine_in_the_hinge_springs() {
    // τ_i(t) = τ0_i(t) + c_i (φ_i(t) − φ_rest,i): the structure closed_form relies on.
    let base = Params::default();
    let tau0 = human_torque(&Design::none().apply(&base)).unwrap();
    let d = Design {
        c_hinge: [80.0, 35.0, 12.0, 70.0, 5.0],
        phi_rest: [1.9, 0.4, -0.6, -0.9, 0.2],
    };
    let tau = human_torque(&d.apply(&base)).unwrap();
    for (a, b) in tau.iter().zip(&tau0) {
        for i in 0..NL {
            let want = b.tau[i] + d.c_hinge[i] * (b.phi[i] - d.phi_rest[i]);
            assert!(
                (a.tau[i] - want).abs() <= 1e-9 * want.abs().max(1.0),
                "t {} hinge {}: {} vs {want}",
                a.t,
                i + 1,
                a.tau[i]
            );
        }
    }
}

#[test]
fn the_closed_form_beats_every_design_on_a_grid() {
    // No design on a coarse grid of the bounds does better per hinge than the closed form.
    let base = Params::default();
    let exact = evaluate(&base, &closed_form(&base).unwrap()).unwrap();
    for i in 0..NL {
        for kc in 0..=4 {
            for kr in 0..=8 {
                let mut d = Design::none();
                d.c_hinge[i] = C_MAX * kc as f64 / 4.0;
                d.phi_rest[i] = (REST_MIN_DEG[i]
                    + (REST_MAX_DEG[i] - REST_MIN_DEG[i]) * kr as f64 / 8.0)
                    .to_radians();
                let j = evaluate(&base, &d).unwrap().j_tau2[i];
                assert!(
                    j >= exact.j_tau2[i] * (1.0 - 1e-12),
                    "hinge {}: {d:?} gives {j} < {}",
                    i + 1,
                    exact.j_tau2[i]
                );
            }
        }
    }
}
