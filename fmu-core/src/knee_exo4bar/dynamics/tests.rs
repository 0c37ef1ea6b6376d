//! Unit tests of the KneeExo4Bar equations of motion: the mass matrix, velocity terms and
//! conservative forces against finite differences, energy conservation and balance over
//! integrated drops, the gravity compensation and the static equilibrium.

use super::*;
use crate::ode::{AdaptiveSettings, AdaptiveStepper, OdeSystem, Stepper, DOPRI5};

/// xorshift64*: deterministic pseudo-random numbers in [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(2685821657736338717) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

fn random_state(r: &mut Rng) -> (Coords, Coords) {
    let q = Coords::from([
        r.range(-0.5, 0.5),
        r.range(0.5, 1.2),
        r.range(-0.6, 0.6),
        r.range(-1.0, 1.0),
        r.range(-PI, PI),
    ]);
    let qd = Coords::from([
        r.range(-1.0, 1.0),
        r.range(-1.0, 1.0),
        r.range(-2.0, 2.0),
        r.range(-3.0, 3.0),
        r.range(-6.0, 6.0),
    ]);
    (q, qd)
}

/// Parameters with every mass, length and inertia perturbed, so that swapped terms show.
fn perturbed(r: &mut Rng) -> Params {
    let mut p = Params::default();
    let mut f = |v: &mut f64| *v *= r.range(0.8, 1.2);
    for v in [
        &mut p.m_thigh,
        &mut p.m_shank,
        &mut p.m_foot,
        &mut p.m_torso,
        &mut p.s_thigh,
        &mut p.s_shank,
        &mut p.s_torso,
        &mut p.i_thigh,
        &mut p.i_shank,
        &mut p.i_foot,
        &mut p.i_torso,
        &mut p.m_crank,
        &mut p.m_coupler,
        &mut p.m_rocker,
        &mut p.m_exo_thigh,
        &mut p.m_exo_shank,
        &mut p.foot_com_x,
        &mut p.foot_com_y,
        &mut p.spring_a,
        &mut p.spring_r,
    ] {
        f(v);
    }
    p.ankle_angle = r.range(-0.2, 0.2);
    p.knee_at_limit = r.range(-0.1, 0.1);
    p
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let mut r = Rng(0x9e3779b97f4a7c15);
    for case in 0..200 {
        let model = if case % 2 == 0 {
            KneeExo4Bar::default()
        } else {
            KneeExo4Bar::new(perturbed(&mut r)).unwrap()
        };
        let (q, _) = random_state(&mut r);
        let m = model.mass_matrix(&q);
        let asym = (m - m.transpose()).abs().max();
        assert!(asym <= 1e-14 * m.abs().max(), "asymmetry {asym}");
        let eig = m.symmetric_eigen().eigenvalues;
        assert!(eig.min() > 0.0, "eigenvalues {eig}");
        // The translational block is the total mass times the identity.
        let mt = model.total_mass();
        assert!((m[(QX, QX)] - mt).abs() < 1e-12 * mt && (m[(QY, QY)] - mt).abs() < 1e-12 * mt);
        assert!(m[(QX, QY)].abs() < 1e-12 * mt);
    }
}

#[test]
fn kinetic_energy_matches_finite_differences_of_the_body_positions() {
    // Independent of the Jacobians: velocities of the body centres and angles by central
    // differences of their positions along q̇.
    let mut r = Rng(7);
    for _ in 0..50 {
        let model = KneeExo4Bar::new(perturbed(&mut r)).unwrap();
        let (q, qd) = random_state(&mut r);
        let eps = 1e-6;
        let (pp, pm) = (
            model.body_positions(&(q + qd * eps)),
            model.body_positions(&(q - qd * eps)),
        );
        let bodies = model.bodies();
        let mut t_fd = 0.0;
        for i in 0..5 {
            let v = (pp[i].0 - pm[i].0) / (2.0 * eps);
            let w = super::super::fourbar::wrap(pp[i].1 - pm[i].1) / (2.0 * eps);
            t_fd += 0.5 * bodies[i].mass * v.norm_squared() + 0.5 * bodies[i].inertia * w * w;
        }
        // The motor rotor turns with the crank relative to the torso.
        let rel = |b: &[(Vector2<f64>, f64); 5]| b[2].1 - b[0].1;
        let w_rotor = super::super::fourbar::wrap(rel(&pp) - rel(&pm)) / (2.0 * eps);
        t_fd += 0.5 * model.params().i_motor * w_rotor * w_rotor;
        let t = model.terms(&q, &qd).e_kin;
        assert!((t - t_fd).abs() <= 1e-7 * t, "T {t} vs {t_fd}");
    }
}

#[test]
fn velocity_terms_obey_lagrange_by_finite_differences_of_the_mass_matrix() {
    // h = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q, with Ṁ = Σ_k ∂M/∂q_k q̇_k, all by central differences of M(q).
    let mut r = Rng(11);
    for _ in 0..50 {
        let model = KneeExo4Bar::new(perturbed(&mut r)).unwrap();
        let (q, qd) = random_state(&mut r);
        let eps = 1e-6;
        let mdot =
            (model.mass_matrix(&(q + qd * eps)) - model.mass_matrix(&(q - qd * eps))) / (2.0 * eps);
        let mut h_fd = mdot * qd;
        for k in 0..NQ {
            let mut dq = Coords::zeros();
            dq[k] = eps;
            let dm = (model.mass_matrix(&(q + dq)) - model.mass_matrix(&(q - dq))) / (2.0 * eps);
            h_fd[k] -= 0.5 * qd.dot(&(dm * qd));
        }
        let h = model.terms(&q, &qd).h;
        let scale = h.abs().max().max(1.0);
        assert!((h - h_fd).abs().max() <= 1e-6 * scale, "h {h} vs {h_fd}");
    }
}

#[test]
fn conservative_forces_are_gradients_of_their_energies() {
    let mut r = Rng(23);
    for _ in 0..50 {
        let model = KneeExo4Bar::new(perturbed(&mut r)).unwrap();
        let (q, _) = random_state(&mut r);
        let t = model.terms(&q, &Coords::zeros());
        let (_, q_c) = {
            // Lower the model so that some contact points are below the floor.
            let mut qq = q;
            let pts = model.points(&q, 0.0);
            qq[QY] -= pts.heel.y.min(pts.toe.y).min(pts.contra.y) + 0.003;
            (qq, qq)
        };
        let (gc, _) = model.contact_at_rest(&q_c);
        for k in 0..NQ {
            let eps = 1e-7;
            let mut dq = Coords::zeros();
            dq[k] = eps;
            let v = |x: &Coords| {
                let t = model.terms(x, &Coords::zeros());
                t.e_grav + t.e_spring
            };
            let fd = (v(&(q + dq)) - v(&(q - dq))) / (2.0 * eps);
            assert!((fd - t.grad_v[k]).abs() <= 1e-6 * t.grad_v.abs().max().max(1.0));
            let vc = |x: &Coords| model.contact_at_rest(x).1;
            let fdc = (vc(&(q_c + dq)) - vc(&(q_c - dq))) / (2.0 * eps);
            assert!(
                (fdc + gc[k]).abs() <= 1e-5 * gc.abs().max().max(1.0),
                "contact {k}: {fdc} vs {}",
                -gc[k]
            );
        }
    }
}

struct Sys<'a> {
    model: &'a KneeExo4Bar,
    tau: (f64, f64),
}
impl OdeSystem<12> for Sys<'_> {
    fn rhs(
        &mut self,
        t: f64,
        x: &SVector<f64, 12>,
        dx: &mut SVector<f64, 12>,
    ) -> Result<(), ModelError> {
        let q: Coords = x.fixed_rows::<NQ>(0).into_owned();
        let qd: Coords = x.fixed_rows::<NQ>(NQ).into_owned();
        let ev = self.model.evaluate(&q, &qd, t, self.tau.0, self.tau.1)?;
        dx.fixed_rows_mut::<NQ>(0).copy_from(&qd);
        dx.fixed_rows_mut::<NQ>(NQ).copy_from(&ev.qdd);
        dx[10] = ev.p_in;
        dx[11] = ev.p_diss;
        Ok(())
    }
}

/// Drops the model from 2 cm above its standing posture, with a knee swinging and the torso
/// tilting, and returns (max |E − E0 − (W_in − W_diss)|, energy scale (the largest of E_kin,
/// |W_in|, W_diss, |E − E0|), W_diss).
fn drop_test(p: Params, tau: (f64, f64)) -> (f64, f64, f64) {
    let model = KneeExo4Bar::new(p).unwrap();
    let (mut q, _, _) = crate::knee_exo4bar::default_standing(&model).unwrap();
    q[QY] += 0.02;
    let qd = Coords::from([0.1, 0.0, 0.3, -0.5, 2.0]);
    let mut x = SVector::<f64, 12>::zeros();
    x.fixed_rows_mut::<NQ>(0).copy_from(&q);
    x.fixed_rows_mut::<NQ>(NQ).copy_from(&qd);
    let energy = |x: &SVector<f64, 12>, t: f64| {
        let q: Coords = x.fixed_rows::<NQ>(0).into_owned();
        let qd: Coords = x.fixed_rows::<NQ>(NQ).into_owned();
        let ev = model.evaluate(&q, &qd, t, 0.0, 0.0).unwrap();
        ev.e_kin + ev.e_pot
    };
    let e0 = energy(&x, 0.0);
    let settings = AdaptiveSettings {
        rtol: 1e-10,
        atol: 1e-12,
        max_step: 1e-3,
        max_steps: 1_000_000,
    };
    let mut st = AdaptiveStepper::new(&DOPRI5, settings, &[1.0; _], 0.0, x).unwrap();
    let mut sys = Sys { model: &model, tau };
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for k in 1..=40 {
        let t = k as f64 * 0.01;
        st.advance_to(&mut sys, t).unwrap();
        let x = st.x();
        let e = energy(x, t);
        worst = worst.max((e - e0 - (x[10] - x[11])).abs());
        let q: Coords = x.fixed_rows::<NQ>(0).into_owned();
        let qd: Coords = x.fixed_rows::<NQ>(NQ).into_owned();
        let e_kin = model.terms(&q, &qd).e_kin;
        scale = scale
            .max(x[10].abs())
            .max((e - e0).abs())
            .max(x[11])
            .max(e_kin);
    }
    (worst, scale.max(1.0), st.x()[11])
}

/// With friction and every damping off, the drop test of `p` conserves energy to 1e-6 of the
/// energy exchanged and dissipates nothing.
fn assert_conserves_energy(mut p: Params) {
    p.d_hip = 0.0;
    p.d_knee = 0.0;
    p.contact.damping = 0.0;
    p.contact.mu_static = 0.0;
    p.contact.mu_dynamic = 0.0;
    p.contra_extension = 0.0;
    let (worst, scale, w_diss) = drop_test(p, (0.0, 0.0));
    assert!(w_diss.abs() < 1e-9, "nothing dissipates, W_diss = {w_diss}");
    // The drop converts gravity into motion and contact energy (tens of J).
    assert!(scale > 5.0, "scale {scale}");
    assert!(
        worst < 1e-6 * scale,
        "energy drift {worst} J (scale {scale} J)"
    );
}

/// With hip and knee damping, friction, inputs and the contralateral leg extending during the
/// run (0.1 to 0.3 s, doing work too), the drop test of `p` keeps E − E0 = W_in − W_diss to
/// 1e-6 of the energy scale.
fn assert_energy_balance(mut p: Params) {
    p.d_hip = 2.0;
    p.d_knee = 1.0;
    p.shift_time = 0.1;
    p.contra_extension = 0.035;
    let (worst, scale, w_diss) = drop_test(p, (3.0, -5.0));
    assert!(
        w_diss > 1.0,
        "damping and friction dissipate, W_diss = {w_diss}"
    );
    assert!(
        worst < 1e-6 * scale,
        "balance off by {worst} J (scale {scale} J)"
    );
}

#[test]
fn energy_is_conserved_without_friction_and_damping() {
    assert_conserves_energy(Params::default());
}

#[test]
fn energy_balance_holds_with_damping_friction_and_inputs() {
    assert_energy_balance(Params::default());
}

#[test]
fn full_compensation_holds_the_thigh_at_every_angle_and_a_fraction_scales_the_torque() {
    for f in [1.0, 0.5, 0.0, 0.3] {
        let mut p = Params::default();
        p.spring_fraction = f;
        let model = KneeExo4Bar::new(p).unwrap();
        let mut p0 = Params::default();
        p0.spring_fraction = 0.0;
        let bare = KneeExo4Bar::new(p0).unwrap();
        for k in 0..=180 {
            let th = (-90.0 + k as f64).to_radians();
            let tau = model.thigh_holding_torque(th, 0.0);
            let tau0 = bare.thigh_holding_torque(th, 0.0);
            assert!(
                (tau - (1.0 - f) * tau0).abs() <= 1e-12 * tau0.abs().max(1.0),
                "f {f} at {k} deg: {tau} vs {}",
                (1.0 - f) * tau0
            );
        }
    }
}

#[test]
fn static_equilibrium_is_at_rest_and_keeps_the_given_coordinates() {
    let model = KneeExo4Bar::default();
    let (q, tc, ts) = crate::knee_exo4bar::default_standing(&model).unwrap();
    let ev = model.evaluate(&q, &Coords::zeros(), 0.0, tc, ts).unwrap();
    assert!(ev.qdd.abs().max() < 1e-9, "qdd {}", ev.qdd);
    // The exoskeleton foot carries the whole weight; the contralateral foot is in the air.
    let w = model.total_mass() * model.params().g;
    assert!(((ev.heel.normal + ev.toe.normal) - w).abs() < 1e-6 * w);
    assert_eq!(ev.contra.normal, 0.0);
    assert!((ev.knee - DEFAULT_KNEE_STANDING).abs() < 1e-12);
    assert_eq!(q[QX], 0.0);
    assert_eq!(q[QT], 0.0);
}

#[test]
fn the_right_hand_side_evaluation_gives_the_full_evaluation_s_accelerations_and_powers() {
    // evaluate_rhs (position part, then velocity part) against evaluate (one pass): the same
    // quantities to rounding, in and out of contact (the random states put the feet above and
    // below the floor); and from a cached position part the same bits as from a fresh one.
    let mut r = Rng(11);
    for k in 0..200 {
        let model = KneeExo4Bar::new(perturbed(&mut r)).unwrap();
        let (mut q, qd) = random_state(&mut r);
        if k % 2 == 0 {
            // Lower the hip so that some contact points are below the floor.
            q[QY] = r.range(0.7, 0.95);
        }
        let (t, tc, ts) = (
            r.range(0.0, 1.5),
            r.range(-20.0, 20.0),
            r.range(-50.0, 50.0),
        );
        let full = model.evaluate(&q, &qd, t, tc, ts);
        let lean = model.evaluate_rhs(&q, &qd, t, tc, ts);
        match (full, lean) {
            (Ok(f), Ok(l)) => {
                let close = |a: f64, b: f64, scale: f64| (a - b).abs() <= 1e-9 * (1.0 + scale);
                let scale = f.qdd.amax();
                for i in 0..NQ {
                    assert!(close(f.qdd[i], l.qdd[i], scale), "{} vs {}", f.qdd, l.qdd);
                }
                assert!(
                    close(f.p_in, l.p_in, f.p_in.abs()),
                    "{} vs {}",
                    f.p_in,
                    l.p_in
                );
                assert!(close(f.p_diss, l.p_diss, f.p_diss.abs()));
                // A warm cache at this (t, q), then other velocities and torques.
                let mut cache = RhsCache::default();
                model
                    .accelerations_cached(&mut cache, &q, &qd, t, tc, ts)
                    .unwrap();
                let qd2 = qd * 0.5;
                let warm = model.accelerations_cached(&mut cache, &q, &qd2, t, ts, tc);
                let cold = model.evaluate_rhs(&q, &qd2, t, ts, tc);
                assert_eq!(warm, cold);
            }
            (Err(a), Err(b)) => assert_eq!(a, b),
            (f, l) => panic!("{f:?} against {l:?}"),
        }
    }
}

/// A balance spring with a free length, a preload and a forward anchor: the parameters of the
/// tests below.
fn biased_spring(p: &mut Params) {
    p.spring_fraction = 1.0;
    p.spring_free_length = 0.1;
    p.spring_preload = 40.0;
    p.spring_anchor_angle = -0.5;
}

#[test]
fn the_spring_with_free_length_preload_and_anchor_angle_is_the_gradient_of_its_energy() {
    let mut r = Rng(31);
    for case in 0..100 {
        let mut p = perturbed(&mut r);
        p.spring_fraction = r.range(0.0, 2.0);
        // Half the cases with zero free length (the tension F0 + k L), half with a free length
        // short enough that the spring stays taut at every angle (L ≥ |a − r|).
        p.spring_free_length = if case % 2 == 0 {
            0.0
        } else {
            r.range(0.0, 0.08)
        };
        p.spring_preload = r.range(0.0, 200.0);
        p.spring_anchor_angle = r.range(-PI, PI);
        let model = KneeExo4Bar::new(p).unwrap();
        let (q, _) = random_state(&mut r);
        let t = model.terms(&q, &Coords::zeros());
        let v = |x: &Coords| {
            let t = model.terms(x, &Coords::zeros());
            t.e_grav + t.e_spring
        };
        for k in 0..NQ {
            let eps = 1e-7;
            let mut dq = Coords::zeros();
            dq[k] = eps;
            let fd = (v(&(q + dq)) - v(&(q - dq))) / (2.0 * eps);
            assert!(
                (fd - t.grad_v[k]).abs() <= 1e-6 * t.grad_v.abs().max().max(1.0),
                "case {case}, q[{k}]: {fd} vs {}",
                t.grad_v[k]
            );
        }
        // The torque on the thigh is −∂V_spring/∂θ_thigh.
        let mut dq = Coords::zeros();
        dq[QB] = 1e-7;
        let e = |x: &Coords| model.terms(x, &Coords::zeros()).e_spring;
        let fd = (e(&(q + dq)) - e(&(q - dq))) / 2e-7;
        assert!(
            (fd + t.spring_torque).abs() <= 1e-6 * t.spring_torque.abs().max(1.0),
            "case {case}: torque {} vs {}",
            t.spring_torque,
            -fd
        );
    }
}

#[test]
fn the_spring_goes_slack_below_its_zero_tension_length_and_its_energy_is_continuous() {
    let model = |l0: f64, f0: f64| {
        let mut p = Params::default();
        p.spring_free_length = l0;
        p.spring_preload = f0;
        KneeExo4Bar::new(p).unwrap()
    };
    let (q, _, _) = crate::knee_exo4bar::default_standing(&KneeExo4Bar::default()).unwrap();
    let pts = KneeExo4Bar::default().points(&q, 0.0);
    let len = (pts.spring_torso - pts.spring_thigh).norm();
    // Longer than the anchor distance with no preload: slack, no energy, no torque.
    let slack = model(len + 0.01, 0.0).terms(&q, &Coords::zeros());
    assert_eq!((slack.e_spring, slack.spring_torque), (0.0, 0.0));
    // With a preload the tension reaches zero at l0 − F0/k: the energy there is −F0²/(2k) on
    // both sides (the slack branch and the taut one), so V is continuous.
    let k = KneeExo4Bar::default().k_spring();
    for (l0, taut) in [
        (len + 20.0 / k - 1e-9, true),
        (len + 20.0 / k + 1e-9, false),
    ] {
        let t = model(l0, 20.0).terms(&q, &Coords::zeros());
        assert!(
            (t.e_spring + 0.5 * 20.0 * 20.0 / k).abs() < 1e-6,
            "l0 {l0}: {}",
            t.e_spring
        );
        assert_eq!(t.spring_torque != 0.0, taut);
    }
    // Tension F0 + k (L − l0) at the standing anchor distance, along the line of the anchors:
    // the torque is T a r sin β / L.
    let (l0, f0) = (0.1, 30.0);
    let t = model(l0, f0).terms(&q, &Coords::zeros());
    let tension = f0 + k * (len - l0);
    let p = Params::default();
    let beta = q[QB] - q[QT];
    let want = tension * p.spring_a * p.spring_r * beta.sin() / len;
    assert!(
        (t.spring_torque - want).abs() < 1e-9 * want.abs(),
        "{} vs {want}",
        t.spring_torque
    );
}

#[test]
fn energy_is_conserved_with_a_preloaded_offset_spring() {
    let mut p = Params::default();
    biased_spring(&mut p);
    assert_conserves_energy(p);
}

#[test]
fn energy_balance_holds_with_a_preloaded_offset_spring_damping_friction_and_inputs() {
    let mut p = Params::default();
    biased_spring(&mut p);
    assert_energy_balance(p);
}
