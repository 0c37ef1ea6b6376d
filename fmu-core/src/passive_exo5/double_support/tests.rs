//! Unit tests of the double-support dynamics (docs/WALKING.md §9): the rear-ankle Jacobian and
//! its derivative against finite differences, the solved equations, the power balance, an
//! independent 16×16 solve in the extended coordinates of `impact.rs`, integrations (drift,
//! energy), the static equilibrium of a standing posture, and the refusal of bad states.

use std::f64::consts::PI;

use nalgebra::{SMatrix, SVector, Vector2};

use super::*;
use crate::ode::{AdaptiveSettings, AdaptiveStepper, Stepper, DOPRI5};
use crate::passive_exo5::dynamics::Params;
use crate::passive_exo5::impact::{
    extended_mass_matrix, relabel, relabel_params, single_support_velocities, solve_case,
    stance_ankle_jacobian, swing_ankle_jacobian, ExtCoords, ExtState, ImpactCase, NE,
};

/// Small deterministic generator (xorshift).
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9E3779B97F4A7C15) | 1)
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let s = &mut self.0;
        *s ^= *s << 13;
        *s ^= *s >> 7;
        *s ^= *s << 17;
        lo + (hi - lo) * ((*s >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// Every parameter scaled by a factor in [0.8, 1.2], rest angles shifted by up to 0.2 rad,
/// damping on when `damped`.
fn perturbed(rng: &mut Rng, damped: bool) -> PassiveExo5 {
    let mut p = Params::default();
    p.g *= rng.uniform(0.8, 1.2);
    p.mass_factor *= rng.uniform(0.8, 1.2);
    for i in 0..NL {
        p.m[i] *= rng.uniform(0.8, 1.2);
        p.l_part[i] *= rng.uniform(0.8, 1.2);
        p.xi_rest[i] *= rng.uniform(0.8, 1.2);
        p.k_link[i] *= rng.uniform(0.8, 1.2);
        p.c_hinge[i] = (p.c_hinge[i] + 5.0) * rng.uniform(0.8, 1.2);
        p.phi_rest[i] += rng.uniform(-0.2, 0.2);
        if damped {
            p.b_link[i] = rng.uniform(50.0, 200.0);
            p.d_hinge[i] = rng.uniform(0.5, 2.0);
        }
        let min = 1.05 * (p.m[i] / 2.0) * (p.l_part[i] / 2.0).powi(2);
        p.i_part[i] = (p.i_part[i] * rng.uniform(0.8, 1.2)).max(min);
    }
    PassiveExo5::new(p).unwrap()
}

fn model_for(k: u64, rng: &mut Rng) -> PassiveExo5 {
    if k.is_multiple_of(2) {
        PassiveExo5::default()
    } else {
        perturbed(rng, true)
    }
}

/// A random state (not on the floor): angles within ±1 rad of upright, ξ 0.05–0.15 m.
fn random_state(rng: &mut Rng) -> (Coords, Coords) {
    let mut q = Coords::zeros();
    let mut qd = Coords::zeros();
    for i in 0..NL {
        q[i] = rng.uniform(-1.0, 1.0);
        q[NL + i] = rng.uniform(0.05, 0.15);
        qd[i] = rng.uniform(-3.0, 3.0);
        qd[NL + i] = rng.uniform(-0.5, 0.5);
    }
    q[0] += PI / 2.0;
    (q, qd)
}

fn random_inputs(rng: &mut Rng) -> ([f64; NL], [f64; NL]) {
    (
        std::array::from_fn(|_| rng.uniform(-20.0, 20.0)),
        std::array::from_fn(|_| rng.uniform(-200.0, 200.0)),
    )
}

/// A double-support posture after the leg exchange: the stance leg (links 1, 2) leaning back by
/// `lean` from A1 (more if the rear leg cannot reach the floor otherwise), the rear leg spread
/// from it by the φ3 that puts A5 on the floor (bisection, then Newton), the torso
/// upright, ξ at `xi`.
fn posture(model: &PassiveExo5, lean: f64, knee: f64, xi: &[f64; NL]) -> Coords {
    let a5y = |q: &Coords| ankle_kinematics(model, q, &Coords::zeros()).a5.y;
    let mut q = Coords::zeros();
    q[1] = knee;
    q[3] = -knee;
    for i in 0..NL {
        q[NL + i] = xi[i];
    }
    let mut lean = lean;
    let (mut lo, mut hi);
    loop {
        // The rear thigh from just below horizontal (backwards) to straight down.
        q[0] = PI / 2.0 + lean;
        (lo, hi) = (0.1 - PI / 2.0 - lean, -lean);
        let (mut ql, mut qh) = (q, q);
        ql[2] = lo;
        qh[2] = hi;
        if a5y(&ql) > 0.0 && a5y(&qh) < 0.0 {
            break;
        }
        lean += 0.05;
        assert!(lean < 1.0, "no double-support posture found");
    }
    q[4] = PI / 2.0 - q[0] - q[1];
    for _ in 0..60 {
        q[2] = 0.5 * (lo + hi);
        if a5y(&q) > 0.0 {
            lo = q[2];
        } else {
            hi = q[2];
        }
    }
    for _ in 0..5 {
        let k = ankle_kinematics(model, &q, &Coords::zeros());
        q[2] -= k.a5.y / k.jac[(1, 2)];
    }
    let k = ankle_kinematics(model, &q, &Coords::zeros());
    assert!(
        k.a5.y.abs() < 1e-14 && k.a5.x < 0.0,
        "posture {q}: A5 {}",
        k.a5
    );
    q
}

fn zero_anchor_y(model: &PassiveExo5, q: &Coords) -> Vector2<f64> {
    let a5 = ankle_kinematics(model, q, &Coords::zeros()).a5;
    Vector2::new(a5.x, 0.0)
}

#[test]
fn ankle_jacobian_matches_finite_differences_and_the_impact_module() {
    let mut rng = Rng::new(1);
    let mut worst: f64 = 0.0;
    for k in 0..40 {
        let model = model_for(k, &mut rng);
        let (q, qd) = random_state(&mut rng);
        let kin = ankle_kinematics(&model, &q, &qd);
        const H: f64 = 1e-6;
        for c in 0..NQ {
            let (mut qp, mut qm) = (q, q);
            qp[c] += H;
            qm[c] -= H;
            let fd = (ankle_kinematics(&model, &qp, &qd).a5
                - ankle_kinematics(&model, &qm, &qd).a5)
                / (2.0 * H);
            for r in 0..2 {
                worst = worst.max((fd[r] - kin.jac[(r, c)]).abs());
            }
        }
        // The impact module's E2 (built from the hinge points, ẑ × (A5 − A_k)) has J5 as its
        // first ten columns.
        let e2 = swing_ankle_jacobian(&model, &q);
        let d = (e2.fixed_view::<2, NQ>(0, 0) - kin.jac).abs().max();
        assert!(d < 1e-14, "case {k}: J5 vs E2 differ by {d}");
        assert_eq!(kin.v5, kin.jac * qd);
        assert!(kin.jac[(0, 4)] == 0.0 && kin.jac[(1, 9)] == 0.0);
    }
    println!("J5 vs central differences: worst {worst:.1e}");
    assert!(worst < 1e-7, "J5 vs finite differences: {worst}");
}

#[test]
fn jdot_qd_matches_finite_differences_of_the_jacobian_along_qd() {
    let mut rng = Rng::new(2);
    let mut worst: f64 = 0.0;
    for k in 0..40 {
        let model = model_for(k, &mut rng);
        let (q, qd) = random_state(&mut rng);
        let kin = ankle_kinematics(&model, &q, &qd);
        const H: f64 = 1e-6;
        let jp = ankle_kinematics(&model, &(q + qd * H), &qd).jac;
        let jm = ankle_kinematics(&model, &(q - qd * H), &qd).jac;
        let fd = (jp - jm) / (2.0 * H) * qd;
        let rel = (fd - kin.jdot_qd).abs().max() / kin.jdot_qd.abs().max().max(1.0);
        worst = worst.max(rel);
    }
    println!("J5dot qd vs central differences: worst {worst:.1e} relative");
    assert!(worst < 1e-6, "J5dot qd vs finite differences: {worst}");
}

#[test]
fn solution_satisfies_the_constraint_row_and_the_equations_of_motion() {
    let mut rng = Rng::new(3);
    let (mut worst_c, mut worst_f): (f64, f64) = (0.0, 0.0);
    for k in 0..40 {
        let model = model_for(k, &mut rng);
        let (q, qd) = random_state(&mut rng);
        let (tau, force) = random_inputs(&mut rng);
        // A5 off its anchor by up to 1 cm, so that the Baumgarte position term acts.
        let a5 = ankle_kinematics(&model, &q, &qd).a5;
        let anchor = a5 + Vector2::new(rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01));
        for stab in [Baumgarte::OFF, Baumgarte::DEFAULT] {
            let ds = solve(&model, &q, &qd, &tau, &force, &anchor, stab).unwrap();
            let kin = &ds.ankle;
            let c = -kin.jdot_qd
                - kin.v5 * (2.0 * stab.alpha)
                - (kin.a5 - anchor) * (stab.beta * stab.beta);
            let jq = kin.jac * ds.qdd;
            let scale = c.abs().max().max(jq.abs().max()).max(1.0);
            worst_c = worst_c.max((jq - c).abs().max() / scale);
            let t = &ds.terms;
            let gf = model.generalized_forces(&qd, &tau, &force);
            let jl = kin.jac.transpose() * ds.lambda;
            let res = t.mass * ds.qdd + t.h + t.grad_v - gf - jl;
            let fscale = t
                .grad_v
                .abs()
                .max()
                .max(gf.abs().max())
                .max(t.h.abs().max())
                .max(jl.abs().max());
            worst_f = worst_f.max(res.abs().max() / fscale);
            assert_eq!(ds.position_error, kin.a5 - anchor);
        }
    }
    println!("constraint row: worst {worst_c:.1e}; equations of motion: worst {worst_f:.1e}");
    assert!(worst_c < 1e-10, "J5 qdd vs its right-hand side: {worst_c}");
    assert!(worst_f < 1e-10, "equations of motion residual: {worst_f}");
}

#[test]
fn power_balance_is_the_rate_of_the_total_energy() {
    // dE/dt = P_in − P_diss + λ·v5 at any state (also off the constraint's velocity manifold),
    // against central differences of E along (q̇, q̈); λ·v5 vanishes at consistent velocities.
    let mut rng = Rng::new(4);
    for k in 0..20 {
        let model = model_for(k, &mut rng);
        let (q, qd) = random_state(&mut rng);
        let (tau, force) = random_inputs(&mut rng);
        let anchor = ankle_kinematics(&model, &q, &qd).a5;
        let ds = solve(&model, &q, &qd, &tau, &force, &anchor, Baumgarte::OFF).unwrap();
        let pb = power_balance(&model, &qd, &tau, &force, &ds);
        const H: f64 = 1e-6;
        let ep = total_energy(&model, &(q + qd * H), &(qd + ds.qdd * H));
        let em = total_energy(&model, &(q - qd * H), &(qd - ds.qdd * H));
        let rate = (ep - em) / (2.0 * H);
        let scale = pb
            .p_in
            .abs()
            .max(pb.p_diss)
            .max(pb.p_contact.abs())
            .max(1.0);
        assert!(
            (rate - pb.total()).abs() < 1e-6 * scale,
            "case {k}: dE/dt {rate} vs {pb:?}"
        );
        assert!(
            pb.p_contact.abs() > 1e-3,
            "case {k}: the test needs J5 q̇ ≠ 0"
        );
        // Projected onto the null space of J5: λ does no work.
        let qd0 = project_velocity(&model, &q, &qd).unwrap();
        let ds0 = solve(&model, &q, &qd0, &tau, &force, &anchor, Baumgarte::OFF).unwrap();
        assert!(ds0.ankle.v5.abs().max() < 1e-14 * qd.abs().max());
        assert!(ds0.constraint_power().abs() < 1e-12 * ds0.lambda.norm() * qd.abs().max());
    }
}

/// The same dynamics in the extended coordinates of impact.rs at rest (q̇ = 0, so every
/// velocity-product term vanishes): M_e q̈e + ∂V_e/∂q_e = Q_e + E1ᵀ λ1 + E2ᵀ λ5 with both ankles
/// held, E1 q̈e = 0 and E2 q̈e = 0 (A5 on its anchor), one 16×16 LU solve. Returns (q̈e, λ1, λ5).
fn extended_rest_solve(
    model: &PassiveExo5,
    q: &Coords,
    tau: &[f64; NL],
    force: &[f64; NL],
) -> (SVector<f64, NE>, Vector2<f64>, Vector2<f64>) {
    const N: usize = NE + 4;
    let zero = Coords::zeros();
    let me = extended_mass_matrix(model, q);
    let mut e = SMatrix::<f64, 4, NE>::zeros();
    e.fixed_rows_mut::<2>(0).copy_from(&stance_ankle_jacobian());
    e.fixed_rows_mut::<2>(2)
        .copy_from(&swing_ankle_jacobian(model, q));
    let grad_v = model.terms(q, &zero).grad_v;
    let m_tot = 2.0 * model.part_mass().iter().sum::<f64>();
    let mut rhs = SVector::<f64, N>::zeros();
    let gf = model.generalized_forces(&zero, tau, force);
    for c in 0..NQ {
        rhs[c] = gf[c] - grad_v[c];
    }
    rhs[NQ + 1] = -m_tot * model.params().g; // the y0 row: ∂V/∂y0 = m_tot g
    let mut kkt = SMatrix::<f64, N, N>::zeros();
    kkt.fixed_view_mut::<NE, NE>(0, 0).copy_from(&me);
    kkt.fixed_view_mut::<NE, 4>(0, NE)
        .copy_from(&(-e.transpose()));
    kkt.fixed_view_mut::<4, NE>(NE, 0).copy_from(&e);
    let sol = kkt.lu().solve(&rhs).unwrap();
    (
        sol.fixed_rows::<NE>(0).into_owned(),
        Vector2::new(sol[NE], sol[NE + 1]),
        Vector2::new(sol[NE + 2], sol[NE + 3]),
    )
}

#[test]
fn agrees_with_an_extended_coordinates_solve_at_rest() {
    let mut rng = Rng::new(5);
    let mut worst: f64 = 0.0;
    for k in 0..20 {
        let model = model_for(k, &mut rng);
        let xi = model.params().xi_rest;
        let q = posture(&model, rng.uniform(0.05, 0.3), rng.uniform(0.0, 0.2), &xi);
        let (tau, force) = random_inputs(&mut rng);
        let anchor = zero_anchor_y(&model, &q);
        let ds = solve(
            &model,
            &q,
            &Coords::zeros(),
            &tau,
            &force,
            &anchor,
            Baumgarte::DEFAULT,
        )
        .unwrap();
        let (qdde, _l1, l5) = extended_rest_solve(&model, &q, &tau, &force);
        let qs = ds.qdd.abs().max();
        let d_q = (qdde.fixed_rows::<NQ>(0) - ds.qdd).abs().max() / qs;
        let d_l = (l5 - ds.lambda).abs().max() / ds.lambda.abs().max().max(1.0);
        assert!(qdde[NQ].abs() < 1e-9 * qs && qdde[NQ + 1].abs() < 1e-9 * qs);
        worst = worst.max(d_q).max(d_l);
    }
    println!("extended 16x16 solve vs Schur solve at rest: worst {worst:.1e}");
    assert!(worst < 1e-9, "{worst}");
}

/// A consistent start: the posture of [`posture`], a random velocity projected onto the null
/// space of J5. The state vector in the layout of `State`.
fn consistent_start(model: &PassiveExo5, rng: &mut Rng, speed: f64) -> (State, Vector2<f64>) {
    let xi = model.params().xi_rest;
    let q = posture(model, 0.2, 0.1, &xi);
    let mut v = Coords::zeros();
    for i in 0..NL {
        v[i] = speed * rng.uniform(-1.0, 1.0);
        v[NL + i] = 0.05 * speed * rng.uniform(-1.0, 1.0);
    }
    let qd = project_velocity(model, &q, &v).unwrap();
    let mut x = State::zeros();
    x.fixed_rows_mut::<NQ>(0).copy_from(&q);
    x.fixed_rows_mut::<NQ>(NQ).copy_from(&qd);
    (x, zero_anchor_y(model, &q))
}

struct Run {
    /// Largest |A5 − anchor| (m) and |J5 q̇| (m/s) at the 1 ms samples.
    pos: f64,
    vel: f64,
    /// Largest |E − E0 − (W_in − W_diss)| and the energy scale (the largest of |E0|, T, |W_in|,
    /// W_diss along the run).
    energy: f64,
    scale: f64,
    w_diss: f64,
    /// Smallest λ_y (N) at the samples.
    min_lambda_y: f64,
}

fn integrate(sys: &mut DoubleSupportSystem, x0: State, t_end: f64, rtol: f64) -> Run {
    let settings = AdaptiveSettings {
        rtol,
        atol: 1e-2 * rtol,
        max_step: 1e-3,
        max_steps: 1_000_000,
    };
    let mut st = AdaptiveStepper::new(&DOPRI5, settings, &[1.0; NX], 0.0, x0).unwrap();
    let coords = |x: &State| -> (Coords, Coords) {
        (
            x.fixed_rows::<NQ>(0).into_owned(),
            x.fixed_rows::<NQ>(NQ).into_owned(),
        )
    };
    let (q0, qd0) = coords(&x0);
    let e0 = total_energy(&sys.model, &q0, &qd0);
    let mut run = Run {
        pos: 0.0,
        vel: 0.0,
        energy: 0.0,
        scale: e0.abs(),
        w_diss: 0.0,
        min_lambda_y: f64::INFINITY,
    };
    let n = (t_end / 1e-3).round() as usize;
    for k in 1..=n {
        st.advance_to(sys, k as f64 * 1e-3).unwrap();
        let x = *st.x();
        let (q, qd) = coords(&x);
        let ds = solve(
            &sys.model,
            &q,
            &qd,
            &sys.tau,
            &sys.force,
            &sys.anchor,
            sys.stab,
        )
        .unwrap();
        run.pos = run.pos.max(ds.position_error.norm());
        run.vel = run.vel.max(ds.ankle.v5.norm());
        let e = ds.terms.e_kin + ds.terms.e_pot;
        let (w_in, w_diss) = (x[2 * NQ], x[2 * NQ + 1]);
        run.energy = run.energy.max((e - e0 - (w_in - w_diss)).abs());
        run.scale = run.scale.max(ds.terms.e_kin).max(w_in.abs()).max(w_diss);
        run.w_diss = w_diss;
        run.min_lambda_y = run.min_lambda_y.min(ds.lambda.y);
    }
    run
}

#[test]
fn integration_holds_the_constraint_and_conserves_energy() {
    let model = PassiveExo5::default();
    let mut rng = Rng::new(6);
    let (x0, anchor) = consistent_start(&model, &mut rng, 1.0);
    let mut runs = [Baumgarte::OFF, Baumgarte::DEFAULT].map(|stab| {
        let mut sys = DoubleSupportSystem {
            model: model.clone(),
            tau: [0.0; NL],
            force: [0.0; NL],
            anchor,
            stab,
        };
        integrate(&mut sys, x0, 0.2, 1e-10)
    });
    for (name, r) in ["without Baumgarte", "with Baumgarte"].iter().zip(&runs) {
        println!(
            "{name}: max |A5 - anchor| {:.1e} m, max |J5 qd| {:.1e} m/s, energy {:.1e} of {:.1} J, \
             min lambda_y {:.1} N",
            r.pos,
            r.vel,
            r.energy / r.scale,
            r.scale,
            r.min_lambda_y
        );
    }
    for r in &mut runs {
        assert!(r.pos < 1e-11, "position drift {} m", r.pos);
        assert!(r.vel < 1e-10, "velocity drift {} m/s", r.vel);
        assert!(
            r.energy < 1e-8 * r.scale,
            "energy {} of {}",
            r.energy,
            r.scale
        );
        assert_eq!(r.w_diss, 0.0);
    }
    assert!(runs[1].pos <= runs[0].pos.max(1e-12));
    // At a loose tolerance the drift is the integrator's error, and the stabilization bounds it.
    let loose = [Baumgarte::OFF, Baumgarte::DEFAULT].map(|stab| {
        let mut sys = DoubleSupportSystem {
            model: model.clone(),
            tau: [0.0; NL],
            force: [0.0; NL],
            anchor,
            stab,
        };
        integrate(&mut sys, x0, 0.2, 1e-6)
    });
    for (name, r) in ["without Baumgarte", "with Baumgarte"].iter().zip(&loose) {
        println!(
            "rtol 1e-6, {name}: max |A5 - anchor| {:.1e} m, max |J5 qd| {:.1e} m/s",
            r.pos, r.vel
        );
        assert!(
            r.pos < 1e-6 && r.vel < 1e-5,
            "{name}: {} m, {} m/s",
            r.pos,
            r.vel
        );
    }
}

#[test]
fn baumgarte_errors_decay_as_the_critically_damped_oscillator() {
    // J5 q̈ + J̇5 q̇ is the ankle's acceleration exactly, so the error e = A5 − anchor obeys
    // ë + 2α ė + β² e = 0: from e0 with ė0 = 0 and α = β, e(t) = e0 (1 + βt) e^(−βt). Without
    // stabilization the error stays e0.
    let model = PassiveExo5::default();
    let mut rng = Rng::new(9);
    let (x0, anchor) = consistent_start(&model, &mut rng, 1.0);
    let e0 = Vector2::new(-1e-3, 5e-4);
    for stab in [Baumgarte::DEFAULT, Baumgarte::OFF] {
        let mut sys = DoubleSupportSystem {
            model: model.clone(),
            tau: [0.0; NL],
            force: [0.0; NL],
            anchor: anchor - e0,
            stab,
        };
        let settings = AdaptiveSettings {
            rtol: 1e-10,
            atol: 1e-12,
            max_step: 1e-3,
            max_steps: 1_000_000,
        };
        let mut st = AdaptiveStepper::new(&DOPRI5, settings, &[1.0; NX], 0.0, x0).unwrap();
        let mut worst: f64 = 0.0;
        for k in 1..=20 {
            let t = k as f64 * 0.01;
            st.advance_to(&mut sys, t).unwrap();
            let q: Coords = st.x().fixed_rows::<NQ>(0).into_owned();
            let e = ankle_kinematics(&model, &q, &Coords::zeros()).a5 - sys.anchor;
            let b = stab.beta;
            let want = e0 * ((1.0 + b * t) * (-b * t).exp());
            worst = worst.max((e - want).norm() / e0.norm());
        }
        println!("Baumgarte {stab:?}: error vs (1 + bt) exp(-bt) e0: worst {worst:.1e} of |e0|");
        assert!(worst < 1e-6, "{stab:?}: {worst}");
    }
}

#[test]
fn with_damping_and_inputs_the_energy_change_is_the_net_work() {
    let mut rng = Rng::new(7);
    let model = perturbed(&mut rng, true);
    let (x0, anchor) = consistent_start(&model, &mut rng, 1.0);
    let mut sys = DoubleSupportSystem {
        model,
        tau: [5.0, -3.0, 2.0, 1.0, -4.0],
        force: [50.0, -30.0, 20.0, 10.0, -40.0],
        anchor,
        stab: Baumgarte::DEFAULT,
    };
    let r = integrate(&mut sys, x0, 0.2, 1e-10);
    println!(
        "damped, with inputs: |E - E0 - (W_in - W_diss)| {:.1e} of {:.1} J, W_diss {:.3} J, \
         drift {:.1e} m",
        r.energy / r.scale,
        r.scale,
        r.w_diss,
        r.pos
    );
    assert!(r.w_diss > 0.1, "the test needs dissipation: {}", r.w_diss);
    assert!(r.energy < 1e-8 * r.scale, "{} of {}", r.energy, r.scale);
    assert!(r.pos < 1e-11);
}

#[test]
fn standing_with_both_feet_down_the_floor_carries_the_weight() {
    // Hold torques for the posture with 40 % of the weight on the rear foot at the guessed ξ;
    // the equilibrium then moves ξ (and φ) until the springs balance. Both ground forces must be
    // upward and add up to the weight (the stance ankle's from the extended-coordinates solve).
    let mut rng = Rng::new(8);
    for k in 0..6u64 {
        let model = if k == 0 {
            PassiveExo5::default()
        } else {
            perturbed(&mut rng, k.is_multiple_of(2))
        };
        let weight = 2.0 * model.part_mass().iter().sum::<f64>() * model.params().g;
        let xi = model.params().xi_rest;
        let guess = posture(&model, 0.15, 0.05, &xi);
        let anchor = zero_anchor_y(&model, &guess);
        let zero = Coords::zeros();
        let split = Vector2::new(0.0, 0.4 * weight);
        let need = model.terms(&guess, &zero).grad_v
            - ankle_kinematics(&model, &guess, &zero).jac.transpose() * split;
        let tau: [f64; NL] = std::array::from_fn(|i| need[i]);
        let force = [0.0; NL];
        let (q, lambda) = static_equilibrium(&model, &guess, &anchor, &tau, &force).unwrap();
        let moved = (q - guess).abs().max();
        assert!(
            moved > 1e-6,
            "case {k}: the equilibrium should differ from the guess"
        );
        // At rest in the equilibrium the dynamics give q̈ = 0 and the same force.
        let ds = solve(&model, &q, &zero, &tau, &force, &anchor, Baumgarte::DEFAULT).unwrap();
        assert!(ds.qdd.abs().max() < 1e-6, "case {k}: qdd {}", ds.qdd);
        assert!((ds.lambda - lambda).norm() < 1e-6 * weight);
        assert!(ds.position_error.norm() < 1e-13);
        let (qdde, l1, l5) = extended_rest_solve(&model, &q, &tau, &force);
        assert!(qdde.abs().max() < 1e-6);
        assert!((l5 - lambda).norm() < 1e-6 * weight);
        println!(
            "case {k}: weight {weight:.2} N, rear foot {:.2?} N, stance foot {:.2?} N, sum_y - weight \
             {:.1e} N",
            lambda.as_slice(),
            l1.as_slice(),
            l1.y + l5.y - weight
        );
        assert!(lambda.y > 0.0 && l1.y > 0.0, "case {k}: {lambda} {l1}");
        assert!((l1.y + l5.y - weight).abs() < 1e-9 * weight);
        assert!((l1.x + l5.x).abs() < 1e-9 * weight);
        let lo = ds.lift_off();
        assert_eq!(lo.indicator(), ds.lambda.y);
        assert!(!lo.strict() && !lo.floor_stops_pushing());
    }
}

#[test]
fn lift_off_indicator_and_strict_test() {
    let lo = LiftOff {
        lambda_y: -1.0,
        ankle_vy: 0.0,
    };
    assert!(lo.floor_stops_pushing() && !lo.strict());
    let up = LiftOff {
        lambda_y: -1.0,
        ankle_vy: 1e-3,
    };
    assert!(up.strict());
    let held = LiftOff {
        lambda_y: 10.0,
        ankle_vy: 1e-3,
    };
    assert!(!held.strict() && !held.floor_stops_pushing() && held.indicator() == 10.0);
}

#[test]
fn refuses_non_physical_states() {
    let model = PassiveExo5::default();
    let xi = model.params().xi_rest;
    let q = posture(&model, 0.2, 0.0, &xi);
    let anchor = zero_anchor_y(&model, &q);
    let z = [0.0; NL];
    let mut bad = q;
    bad[NL + 2] = -0.01;
    assert!(matches!(
        solve(
            &model,
            &bad,
            &Coords::zeros(),
            &z,
            &z,
            &anchor,
            Baumgarte::DEFAULT
        ),
        Err(ModelError::NonPhysicalLength { link: 3, .. })
    ));
    let mut qd = Coords::zeros();
    qd[1] = f64::NAN;
    assert!(matches!(
        solve(&model, &q, &qd, &z, &z, &anchor, Baumgarte::DEFAULT),
        Err(ModelError::NonFinite { .. })
    ));
    let mut tau = z;
    tau[0] = f64::INFINITY;
    assert!(matches!(
        solve(
            &model,
            &q,
            &Coords::zeros(),
            &tau,
            &z,
            &anchor,
            Baumgarte::DEFAULT
        ),
        Err(ModelError::NonFinite { .. })
    ));
}

#[test]
fn a_both_feet_down_strike_and_the_exchange_give_a_consistent_double_support_start() {
    // The default link parameters, a double-support posture
    // in the new labels, the same configuration in the old labels by the involution `relabel`
    // (the old stance ankle at the anchor, the old swing ankle at the origin), random pre-impact
    // velocities with the swing ankle moving down, the both-feet-down impact, the exchange back.
    let model = PassiveExo5::default();
    // The link parameters are symmetric (links 1/4, 2/3), so one model serves both labels for
    // the kinematics and the impact (the hinge springs differ, and enter neither).
    let (p, r) = (model.params(), relabel_params(model.params()));
    assert!(p.l_part == r.l_part && p.m == r.m && p.i_part == r.i_part);
    let mut rng = Rng::new(10);
    for _ in 0..10 {
        let xi = model.params().xi_rest;
        let q_new = posture(&model, rng.uniform(0.1, 0.3), 0.05, &xi);
        let mut qe = ExtCoords::zeros();
        qe.fixed_rows_mut::<NQ>(0).copy_from(&q_new);
        let old = relabel(
            &model,
            &ExtState {
                q: qe,
                qd: ExtCoords::zeros(),
            },
        );
        let (q_old, base_old) = (old.coords(), old.base());
        let mut qd_old = Coords::zeros();
        for i in 0..NL {
            qd_old[i] = rng.uniform(-2.0, 2.0);
            qd_old[NL + i] = rng.uniform(-0.2, 0.2);
        }
        if (swing_ankle_jacobian(&model, &q_old) * single_support_velocities(&qd_old))[1] > 0.0 {
            qd_old = -qd_old;
        }
        let qdm = single_support_velocities(&qd_old);
        let strike = solve_case(&model, &q_old, &qdm, ImpactCase::BothFeetDown).unwrap();
        let mut qe_old = ExtCoords::zeros();
        qe_old.fixed_rows_mut::<NQ>(0).copy_from(&q_old);
        qe_old[NQ] = base_old.x;
        qe_old[NQ + 1] = base_old.y;
        let new = relabel(
            &model,
            &ExtState {
                q: qe_old,
                qd: strike.qd_plus,
            },
        );
        let speed = qd_old.abs().max();
        assert!(new.base().norm() < 1e-14, "new base {}", new.base());
        assert!(new.qd.fixed_rows::<2>(NQ).norm() < 1e-12 * speed);
        // The anchor: the old stance ankle's world position relative to the new A1.
        let anchor = base_old - new.base();
        assert!(anchor.y.abs() < 1e-14 && anchor.x < 0.0);
        let (q, qd) = (new.coords(), new.velocities());
        let kin = ankle_kinematics(&model, &q, &qd);
        assert!((kin.a5 - anchor).norm() < 1e-14, "{} vs {anchor}", kin.a5);
        assert!(kin.v5.norm() < 1e-12 * speed, "v5 {}", kin.v5);
        let ds = solve(
            &model,
            &q,
            &qd,
            &[0.0; NL],
            &[0.0; NL],
            &anchor,
            Baumgarte::DEFAULT,
        );
        assert!(ds.is_ok());
    }
}
