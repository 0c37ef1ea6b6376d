//! Unit tests of the PassiveExo5 equations of motion: the closed-form kernel against the direct
//! Jacobian implementation and finite differences, the baseline and AVX versions, statics,
//! inverse dynamics, and the refusal of invalid parameters and states.

use super::*;

#[test]
fn store_pairs_copies_every_entry_of_even_and_odd_lengths() {
    let src: [f64; 7] = std::array::from_fn(|i| i as f64 + 0.5);
    let mut dst = [f64::NAN; 7];
    store_pairs(&mut dst, &src);
    assert_eq!(dst, src);
    let mut even = [0.0; 10];
    let src10: [f64; 10] = std::array::from_fn(|i| -(i as f64));
    store_pairs(&mut even, &src10);
    assert_eq!(even, src10);
}

fn upright() -> Coords {
    let p = Params::default();
    let mut q = Coords::zeros();
    q[0] = PI / 2.0;
    for i in 0..NL {
        q[NL + i] = p.xi_rest[i];
    }
    q
}

fn sample_state(seed: u64) -> (Coords, Coords) {
    // Small deterministic generator (xorshift), so the test needs no crate.
    let mut s = seed.wrapping_mul(0x9E3779B97F4A7C15) | 1;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut q = Coords::zeros();
    let mut qd = Coords::zeros();
    for i in 0..NL {
        q[i] = (next() - 0.5) * 2.0;
        q[NL + i] = 0.05 + 0.1 * next();
        qd[i] = (next() - 0.5) * 6.0;
        qd[NL + i] = next() - 0.5;
    }
    q[0] += PI / 2.0;
    (q, qd)
}

fn perturbed(seed: u64) -> PassiveExo5 {
    let mut s = seed.wrapping_mul(0x2545F4914F6CDD1D) | 1;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        0.7 + 0.6 * ((s >> 11) as f64 / (1u64 << 53) as f64)
    };
    let mut p = Params::default();
    p.g *= next();
    p.mass_factor *= next();
    for i in 0..NL {
        p.m[i] *= next();
        p.l_part[i] *= next();
        p.xi_rest[i] *= next();
        p.k_link[i] *= next();
        p.c_hinge[i] *= next();
        p.phi_rest[i] += next() - 1.0;
        p.b_link[i] = 100.0 * next();
        p.d_hinge[i] = next();
        let min = 1.05 * (p.m[i] / 2.0) * (p.l_part[i] / 2.0).powi(2);
        p.i_part[i] = (p.i_part[i] * next()).max(min);
    }
    PassiveExo5::new(p).unwrap()
}

#[test]
fn closed_form_kernel_matches_the_jacobian_reference() {
    for seed in 1..40 {
        let m = if seed % 2 == 0 {
            PassiveExo5::default()
        } else {
            perturbed(seed)
        };
        let (q, qd) = sample_state(seed);
        let fast = m.terms(&q, &qd);
        let slow = m.terms_reference(&q, &qd);
        let rel = |a: f64, b: f64, scale: f64| (a - b).abs() / scale.max(1e-300);
        let ms = slow.mass.abs().max();
        assert!(
            rel(0.0, (fast.mass - slow.mass).abs().max(), ms) < 1e-12,
            "seed {seed}: M {} vs {}",
            fast.mass,
            slow.mass
        );
        let hs = slow.h.abs().max();
        assert!(
            rel(0.0, (fast.h - slow.h).abs().max(), hs) < 1e-12,
            "seed {seed}: h"
        );
        let gs = slow.grad_v.abs().max();
        assert!(
            rel(0.0, (fast.grad_v - slow.grad_v).abs().max(), gs) < 1e-12,
            "seed {seed}: grad V"
        );
        assert!(rel(fast.e_kin, slow.e_kin, slow.e_kin.abs()) < 1e-12);
        assert!(rel(fast.e_pot, slow.e_pot, slow.e_pot.abs()) < 1e-12);
        // The LᵀDL solve against a dense Cholesky solve of the reference terms.
        let tau = [3.0, -1.0, 2.0, 0.5, -4.0];
        let force = [10.0, -20.0, 5.0, 0.0, 30.0];
        let (qdd, _) = m.accelerations(&q, &qd, &tau, &force).unwrap();
        let rhs = m.generalized_forces(&qd, &tau, &force) - slow.h - slow.grad_v;
        let want = Cholesky::new(slow.mass).unwrap().solve(&rhs);
        assert!(
            (qdd - want).abs().max() <= 1e-10 * want.abs().max(),
            "seed {seed}: {qdd} vs {want}"
        );
        // The points of the kernel and of the drawing function agree.
        let mut ws = Workspace::default();
        m.evaluate(&q, &qd, &mut ws).unwrap();
        let (a, b) = (ws.points(&m, &q), m.points(&q));
        for k in 0..6 {
            assert!((a.a[k] - b.a[k]).norm() < 1e-13);
        }
        for k in 0..NL {
            assert!((a.b[k] - b.b[k]).norm() < 1e-13 && (a.c[k] - b.c[k]).norm() < 1e-13);
        }
    }
}

#[test]
fn baseline_and_avx_versions_agree_bit_for_bit() {
    for seed in 1..40 {
        let m = if seed % 2 == 0 {
            PassiveExo5::default()
        } else {
            perturbed(seed)
        };
        let (q, qd) = sample_state(seed);
        let tau = [3.0, -1.0, 2.0, 0.5, -4.0];
        let force = [10.0, -20.0, 5.0, 0.0, 30.0];
        match simd::both(&m, &q, &qd, &tau, &force) {
            Some((a, b)) => {
                for k in 0..NQ {
                    assert_eq!(a[k].to_bits(), b[k].to_bits(), "seed {seed}");
                }
            }
            None => {
                // Either no AVX on this CPU, or the two workspaces differed.
                #[cfg(target_arch = "x86_64")]
                assert!(
                    !std::is_x86_feature_detected!("avx"),
                    "seed {seed}: the AVX workspace differs from the baseline one"
                );
            }
        }
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let m = PassiveExo5::default();
    for seed in 1..50 {
        let (q, qd) = sample_state(seed);
        let t = m.terms(&q, &qd);
        let asym = (t.mass - t.mass.transpose()).abs().max();
        assert!(asym <= 1e-12 * t.mass.abs().max(), "asymmetry {asym}");
        assert!(Cholesky::new(t.mass).is_some());
        let eig = t.mass.symmetric_eigen().eigenvalues;
        assert!(eig.min() > 0.0, "eigenvalues {eig}");
    }
}

#[test]
fn gravity_gradient_matches_finite_differences_of_potential() {
    let m = PassiveExo5::default();
    let (q, _) = sample_state(7);
    let g = m.terms(&q, &Coords::zeros()).grad_v;
    for k in 0..NQ {
        let hstep = 1e-6;
        let mut qp = q;
        qp[k] += hstep;
        let mut qm = q;
        qm[k] -= hstep;
        let fd = (m.terms(&qp, &Coords::zeros()).e_pot - m.terms(&qm, &Coords::zeros()).e_pot)
            / (2.0 * hstep);
        assert!(
            (fd - g[k]).abs() <= 1e-5 * g.abs().max().max(1.0),
            "k={k}: fd {fd} vs {}",
            g[k]
        );
    }
}

#[test]
fn velocity_terms_match_lagrange_by_finite_differences() {
    // h = Ṁ q̇ − ∂T/∂q, with Ṁ = Σ_k ∂M/∂q_k q̇_k, both by central differences.
    let m = PassiveExo5::default();
    for seed in [3, 11, 29] {
        let (q, qd) = sample_state(seed);
        let t0 = m.terms(&q, &qd);
        let step = 1e-6;
        let mut mdot = MassMatrix::zeros();
        let mut dtdq = Coords::zeros();
        for k in 0..NQ {
            let mut qp = q;
            qp[k] += step;
            let mut qm = q;
            qm[k] -= step;
            let tp = m.terms(&qp, &qd);
            let tm = m.terms(&qm, &qd);
            mdot += (tp.mass - tm.mass) * (qd[k] / (2.0 * step));
            dtdq[k] = (tp.e_kin - tm.e_kin) / (2.0 * step);
        }
        let h_fd = mdot * qd - dtdq;
        let err = (h_fd - t0.h).abs().max();
        assert!(
            err <= 1e-5 * t0.h.abs().max().max(1.0),
            "seed {seed}: {err}"
        );
    }
}

#[test]
fn standing_upright_link_springs_carry_the_weight_above_them() {
    // Hand calculation with the defaults: part masses mp_i = 1.5 m_i / 2.
    // Link 1 (stance shin, up): carries its upper part + links 2..5.
    // Link 2 (stance thigh, up): its upper part + links 3, 4, 5.
    // Link 3 (swing thigh, hanging down): its lower part + link 4 → extension.
    // Link 4 (swing shin, down): its lower part → extension. Link 5 (torso, up): its upper part.
    // The hinge springs relaxed upright, so that standing still there is an equilibrium (the
    // default springs are preloaded upright, and the link springs' equilibrium does not depend on
    // them).
    let m = PassiveExo5::new(Params {
        phi_rest: [PI / 2.0, 0.0, 0.0, 0.0, 0.0],
        ..Params::default()
    })
    .unwrap();
    let p = *m.params();
    let mp: Vec<f64> = p.m.iter().map(|mi| 1.5 * mi / 2.0).collect();
    let g = 9.81;
    let k = 40000.0;
    let expected_change = [
        -g * (mp[0] + 2.0 * (mp[1] + mp[2] + mp[3] + mp[4])) / k,
        -g * (mp[1] + 2.0 * (mp[2] + mp[3] + mp[4])) / k,
        g * (mp[2] + 2.0 * mp[3]) / k,
        g * mp[3] / k,
        -g * mp[4] / k,
    ];
    // The stance shin compresses by about 19 mm (docs/MODEL.md §1).
    assert!(
        (expected_change[0] + 0.0188).abs() < 0.0005,
        "{}",
        expected_change[0]
    );
    let phi = [PI / 2.0, 0.0, 0.0, 0.0, 0.0];
    let xi = m
        .static_equilibrium_xi(&phi, &p.xi_rest, &[0.0; NL])
        .unwrap();
    for i in 0..NL {
        let change = xi[i] - p.xi_rest[i];
        assert!(
            (change - expected_change[i]).abs() < 1e-12,
            "link {}: {change} vs {}",
            i + 1,
            expected_change[i]
        );
    }
    // And it is an equilibrium: no acceleration at all when standing still there.
    let mut q = upright();
    for i in 0..NL {
        q[NL + i] = xi[i];
    }
    let (qdd, _) = m
        .accelerations(&q, &Coords::zeros(), &[0.0; NL], &[0.0; NL])
        .unwrap();
    assert!(qdd.abs().max() < 1e-9, "{qdd}");
}

#[test]
fn inverse_dynamics_inverts_forward_dynamics() {
    let m = PassiveExo5::default();
    let (q, qd) = sample_state(5);
    let phi_dd = [1.0, -2.0, 0.5, 3.0, -1.5];
    let (tau, force) = m.inverse_dynamics(&q, &qd, &phi_dd);
    let (qdd, _) = m.accelerations(&q, &qd, &tau, &force).unwrap();
    for i in 0..NL {
        assert!((qdd[i] - phi_dd[i]).abs() < 1e-8, "{qdd}");
        assert!(qdd[NL + i].abs() < 1e-8, "{qdd}");
    }
}

#[test]
fn points_follow_the_chain() {
    let m = PassiveExo5::default();
    let q = upright();
    let pts = m.points(&q);
    let p = m.params();
    let l1 = 2.0 * p.l_part[0] + p.xi_rest[0];
    let l2 = 2.0 * p.l_part[1] + p.xi_rest[1];
    assert!((pts.a[1] - Vector2::new(0.0, l1)).norm() < 1e-12);
    assert!((pts.a[2] - Vector2::new(0.0, l1 + l2)).norm() < 1e-12);
    // Legs together: the swing ankle is on the ground level below the hip by L3 + L4.
    let l3 = 2.0 * p.l_part[2] + p.xi_rest[2];
    let l4 = 2.0 * p.l_part[3] + p.xi_rest[3];
    assert!((pts.a[4].y - (l1 + l2 - l3 - l4)).abs() < 1e-12);
    assert!((pts.b[0] - Vector2::new(0.0, p.l_part[0])).norm() < 1e-12);
    assert!((pts.c[0] - Vector2::new(0.0, p.l_part[0] + p.xi_rest[0])).norm() < 1e-12);
    assert!(pts.a[5].y > pts.a[2].y);
}

#[test]
fn invalid_parameters_and_states_are_refused() {
    let mut p = Params::default();
    p.m[3] = -1.0;
    assert!(matches!(
        PassiveExo5::new(p),
        Err(ModelError::InvalidParameter { name: "m[4]", .. })
    ));
    let mut p = Params::default();
    p.i_part[0] = 0.001;
    assert!(PassiveExo5::new(p).is_err());
    let mut p = Params::default();
    p.g = f64::NAN;
    assert!(PassiveExo5::new(p).is_err());
    let m = PassiveExo5::default();
    let mut q = upright();
    q[NL + 2] = 0.0;
    assert!(matches!(
        m.accelerations(&q, &Coords::zeros(), &[0.0; NL], &[0.0; NL]),
        Err(ModelError::NonPhysicalLength { link: 3, .. })
    ));
}

#[test]
fn the_evaluation_names_a_non_finite_coordinate_velocity_or_acceleration() {
    let m = PassiveExo5::default();
    let mut ws = Workspace::default();
    let (q, qd) = sample_state(3);
    assert!(m.evaluate(&q, &qd, &mut ws).is_ok());
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for k in 0..NQ {
            let mut qb = q;
            qb[k] = bad;
            let e = m.evaluate(&qb, &qd, &mut ws).unwrap_err();
            assert!(
                matches!(
                    e,
                    ModelError::NonFinite {
                        what: "generalized coordinates"
                    } | ModelError::NonPhysicalLength { .. }
                ),
                "q[{k}] = {bad}: {e:?}"
            );
            let mut qdb = qd;
            qdb[k] = bad;
            assert!(
                matches!(
                    m.evaluate(&q, &qdb, &mut ws),
                    Err(ModelError::NonFinite { what: "velocities" })
                ),
                "qd[{k}] = {bad}"
            );
        }
    }
    // A finite state with an infinite input: the accelerations are refused.
    m.evaluate(&q, &qd, &mut ws).unwrap();
    let mut tau = [0.0; NL];
    tau[2] = f64::INFINITY;
    assert!(matches!(
        ws.accelerations(&m, &qd, &tau, &[0.0; NL]),
        Err(ModelError::NonFinite {
            what: "accelerations"
        })
    ));
    assert!(ws.accelerations(&m, &qd, &[0.0; NL], &[0.0; NL]).is_ok());
}
