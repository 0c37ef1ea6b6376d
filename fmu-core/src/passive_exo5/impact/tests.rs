//! Unit tests of the heel-strike map and the leg exchange (docs/WALKING.md §7): M_e against the
//! single-support M and finite differences, the contact conditions, the momentum balances, the
//! energy loss, and the relabelling's invariance of every point, velocity and the kinetic energy.

use super::*;
use crate::passive_exo5::reference::ReferenceMotion;

/// Small deterministic generator (xorshift), so the tests need no crate.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let s = &mut self.0;
        *s ^= *s << 13;
        *s ^= *s >> 7;
        *s ^= *s << 17;
        lo + (hi - lo) * ((*s >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// Parameters with every link and hinge value scaled by a factor in [0.8, 1.2], the rest angles
/// shifted, and the part inertias kept above their point-mass bound.
fn perturbed_params(rng: &mut Rng) -> Params {
    let mut p = Params::default();
    p.g *= rng.uniform(0.8, 1.2);
    p.mass_factor *= rng.uniform(0.8, 1.2);
    for i in 0..NL {
        p.m[i] *= rng.uniform(0.8, 1.2);
        p.l_part[i] *= rng.uniform(0.8, 1.2);
        p.xi_rest[i] *= rng.uniform(0.8, 1.2);
        p.k_link[i] *= rng.uniform(0.8, 1.2);
        p.c_hinge[i] *= rng.uniform(0.8, 1.2);
        p.phi_rest[i] += rng.uniform(-0.2, 0.2);
        let floor = 1.05 * (p.m[i] / 2.0) * (p.l_part[i] / 2.0).powi(2);
        p.i_part[i] = (p.i_part[i] * rng.uniform(0.8, 1.2)).max(floor);
    }
    p
}

/// A heel-strike posture: stance leg leaning forward, the hip angle chosen (by bisection) so that
/// the swing ankle is on the floor, torso near upright; random velocities with the swing ankle
/// moving down.
fn heel_strike_state(model: &PassiveExo5, rng: &mut Rng) -> (Coords, Coords) {
    let p = model.params();
    let mut q = Coords::zeros();
    let alpha = rng.uniform(0.2, 0.45);
    q[0] = PI / 2.0 - alpha;
    q[1] = rng.uniform(0.0, 0.15);
    q[3] = rng.uniform(-0.1, 0.05);
    for i in 0..NL {
        q[NL + i] = p.xi_rest[i] * rng.uniform(0.8, 1.1);
    }
    q[4] = PI / 2.0 + rng.uniform(-0.2, 0.2) - q[0] - q[1];
    let a5y = |q: &Coords| Kin::new(model, q).a5().y;
    let (mut lo, mut hi) = (alpha, 1.6);
    let mut qt = q;
    qt[2] = lo;
    let ylo = a5y(&qt);
    qt[2] = hi;
    // With the legs' lengths perturbed apart the swing ankle may not reach the floor: then the
    // legs are 2α apart and the ankle is off the floor (the map does not depend on its height).
    let iters = if ylo < 0.0 && a5y(&qt) > 0.0 { 80 } else { 0 };
    if iters == 0 {
        (lo, hi) = (2.0 * alpha, 2.0 * alpha);
    }
    for _ in 0..iters {
        let mid = 0.5 * (lo + hi);
        qt[2] = mid;
        if a5y(&qt) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    q[2] = 0.5 * (lo + hi);
    let mut qd = Coords::zeros();
    for i in 0..NL {
        qd[i] = rng.uniform(-3.0, 3.0);
        qd[NL + i] = rng.uniform(-0.3, 0.3);
    }
    let v = swing_ankle_jacobian(model, &q) * single_support_velocities(&qd);
    if v.y > 0.0 {
        qd = -qd;
    }
    (q, qd)
}

/// The test states: 40, the odd ones with perturbed parameters.
fn cases() -> Vec<(PassiveExo5, Coords, Coords)> {
    let mut rng = Rng::new(20261218);
    (0..40)
        .map(|k| {
            let p = if k % 2 == 0 {
                Params::default()
            } else {
                perturbed_params(&mut rng)
            };
            let model = PassiveExo5::new(p).unwrap();
            let (q, qd) = heel_strike_state(&model, &mut rng);
            (model, q, qd)
        })
        .collect()
}

fn max_abs<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> f64 {
    m.iter().fold(0.0, |a, &x| a.max(x.abs()))
}

#[test]
fn extended_mass_matrix_is_spd_and_its_q_block_is_the_single_support_mass_matrix() {
    let mut worst: f64 = 0.0;
    for (model, q, qd) in cases() {
        let me = extended_mass_matrix(&model, &q);
        assert_eq!(me, me.transpose());
        let eig = me.symmetric_eigenvalues();
        assert!(eig.min() > 0.0, "M_e not positive definite: {eig}");
        let m = model.terms(&q, &qd).mass;
        let block = me.fixed_view::<NQ, NQ>(0, 0).into_owned();
        worst = worst.max(max_abs(&(block - m)) / max_abs(&m));
        // The base block is the total mass times I₂.
        let mtot: f64 = model.part_mass().iter().sum::<f64>() * 2.0;
        assert!((me[(IX0, IX0)] - mtot).abs() <= 1e-14 * mtot);
        assert!((me[(IX0 + 1, IX0 + 1)] - mtot).abs() <= 1e-14 * mtot);
        assert_eq!(me[(IX0, IX0 + 1)], 0.0);
    }
    println!("q-block of M_e against M: {worst:e}");
    assert!(
        worst <= 1e-12,
        "q-block differs from M by {worst:e} relative"
    );
}

/// World positions of the ten part centres (link, part order) and the link angles, at q with the
/// stance ankle at `base`.
fn part_centres(
    model: &PassiveExo5,
    q: &Coords,
    base: &Vector2<f64>,
) -> ([Vector2<f64>; 10], [f64; NL]) {
    let kin = Kin::new(model, q);
    let c = std::array::from_fn(|k| base + kin.point(k / 2, kin.part_dist(k / 2, k % 2)));
    (c, PassiveExo5::link_angles(q))
}

#[test]
fn kinetic_energy_matches_finite_differences_of_the_part_positions() {
    let mut rng = Rng::new(7);
    let mut worst: f64 = 0.0;
    for (model, q, qd) in cases() {
        let mut qde = single_support_velocities(&qd);
        qde[IX0] = rng.uniform(-1.0, 1.0);
        qde[IX0 + 1] = rng.uniform(-1.0, 1.0);
        let v0 = Vector2::new(qde[IX0], qde[IX0 + 1]);
        // Fourth-order central differences along t ↦ (q + t q̇, t v0).
        let h = 1e-4;
        let at = |t: f64| {
            let qt = q + qd * t;
            part_centres(&model, &qt, &(v0 * t))
        };
        let (p2, a2) = at(2.0 * h);
        let (p1, a1) = at(h);
        let (m1, b1) = at(-h);
        let (m2, b2) = at(-2.0 * h);
        let mp = model.part_mass();
        let ic = model.part_inertia_c();
        let mut t_fd = 0.0;
        for k in 0..10 {
            let v = (m2[k] - p2[k] + (p1[k] - m1[k]) * 8.0) / (12.0 * h);
            t_fd += 0.5 * mp[k / 2] * v.norm_squared();
        }
        for i in 0..NL {
            let w = (b2[i] - a2[i] + 8.0 * (a1[i] - b1[i])) / (12.0 * h);
            t_fd += ic[i] * w * w; // two parts, ½ I_c ω² each
        }
        let t = kinetic_energy(&model, &q, &qde);
        worst = worst.max((t - t_fd).abs() / t);
    }
    println!("T against finite differences: {worst:e}");
    assert!(
        worst <= 1e-9,
        "T differs from finite differences by {worst:e}"
    );
}

#[test]
fn impacts_hold_the_contacts_balance_momentum_and_lose_energy() {
    let mut worst_e = 0.0f64;
    let mut worst_h = 0.0f64;
    let mut worst_p = 0.0f64;
    let mut worst_loss = 0.0f64;
    for (model, q, qd) in cases() {
        let qdm = single_support_velocities(&qd);
        let e2 = swing_ankle_jacobian(&model, &q);
        let e1 = stance_ankle_jacobian();
        let vscale = (e2 * qdm).norm();
        let a5 = swing_ankle_position(&model, &q, &Vector2::zeros());
        let a1 = Vector2::zeros();
        let (p_m, h_m) = momenta(&model, &q, &a1, &qdm, &a5);
        // Scale of the momenta: Σ |terms| is the size of what cancels.
        let pscale = model.part_mass().iter().sum::<f64>() * 2.0 * vscale;
        let t_m = kinetic_energy(&model, &q, &qdm);
        for case in [ImpactCase::RearFootLeaves, ImpactCase::BothFeetDown] {
            let s = solve_case(&model, &q, &qdm, case).unwrap();
            worst_e = worst_e.max((e2 * s.qd_plus).norm() / vscale);
            if case == ImpactCase::BothFeetDown {
                worst_e = worst_e.max((e1 * s.qd_plus).norm() / vscale);
            } else {
                assert_eq!(s.lambda1, Vector2::zeros());
            }
            let (p_p, h_p) = momenta(&model, &q, &a1, &s.qd_plus, &a5);
            // Linear impulse balance, and the moment of Λ1 about A5 (zero when the rear foot
            // leaves: H about the strike point is conserved).
            let dp = p_p - p_m - s.lambda1 - s.lambda2;
            worst_p = worst_p.max(dp.norm() / pscale);
            let r = a1 - a5;
            let dh = h_p - h_m - (r.x * s.lambda1.y - r.y * s.lambda1.x);
            worst_h = worst_h.max(dh.abs() / h_m.abs());
            // Energy loss: ½ Δᵀ M_e Δ = T⁻ − T⁺ ≥ 0.
            let t_p = kinetic_energy(&model, &q, &s.qd_plus);
            assert!(s.energy_loss >= 0.0);
            worst_loss = worst_loss.max((s.energy_loss - (t_m - t_p)).abs() / t_m);
        }
    }
    assert!(worst_e <= 1e-12, "contact velocity {worst_e:e} relative");
    assert!(
        worst_p <= 1e-12,
        "linear impulse balance {worst_p:e} relative"
    );
    assert!(
        worst_h <= 1e-12,
        "angular momentum about A5 {worst_h:e} relative"
    );
    assert!(worst_loss <= 1e-12, "energy loss {worst_loss:e} relative");
    println!("worst: contacts {worst_e:e}, Δp {worst_p:e}, ΔH {worst_h:e}, energy {worst_loss:e}");
}

#[test]
fn heel_strike_chooses_the_consistent_case() {
    let (mut leaves, mut stays, mut none, mut ambiguous) = (0, 0, 0, 0);
    for (model, q, qd) in cases() {
        let qdm = single_support_velocities(&qd);
        let a = solve_case(&model, &q, &qdm, ImpactCase::RearFootLeaves).unwrap();
        let b = solve_case(&model, &q, &qdm, ImpactCase::BothFeetDown).unwrap();
        match heel_strike(&model, &q, &qd) {
            Ok(hs) => {
                assert_eq!(hs.both_consistent, a.consistent && b.consistent);
                if a.consistent {
                    assert_eq!(hs.post, a);
                    leaves += 1;
                } else {
                    assert!(b.consistent);
                    assert_eq!(hs.post, b);
                    stays += 1;
                }
                ambiguous += hs.both_consistent as usize;
            }
            Err(ImpactError::NoConsistentCase {
                leave_lambda2_y,
                leave_ankle_vy,
                stay_lambda1_y,
                stay_lambda2_y,
            }) => {
                assert!(!a.consistent && !b.consistent);
                assert_eq!(
                    (
                        leave_lambda2_y,
                        leave_ankle_vy,
                        stay_lambda1_y,
                        stay_lambda2_y
                    ),
                    (a.lambda2.y, a.qd_plus[IX0 + 1], b.lambda1.y, b.lambda2.y)
                );
                none += 1;
            }
            Err(e) => panic!("{e}"),
        }
    }
    println!("random states: rear foot leaves {leaves}, both down {stays}, none {none}, both consistent {ambiguous}");
    assert_eq!(leaves + stays + none, 40);
}

/// The end of the reference motion (t = 0.36 s, docs/MODEL.md §1.6), the hip angle adjusted so
/// that the swing ankle is on the floor, the springs in static equilibrium, at the reference
/// velocities: the rear foot leaves.
fn reference_strike(model: &PassiveExo5) -> (Coords, Coords) {
    let (phi, dphi, _) = ReferenceMotion::new().at(0.36);
    let xi = model
        .static_equilibrium_xi(&phi, &model.params().xi_rest, &[0.0; NL])
        .unwrap();
    let mut q = Coords::zeros();
    let mut qd = Coords::zeros();
    for i in 0..NL {
        q[i] = phi[i];
        q[NL + i] = xi[i];
        qd[i] = dphi[i];
    }
    // Newton on φ3 for A5_y = 0 (∂A5_y/∂φ3 from E2).
    for _ in 0..20 {
        let y = Kin::new(model, &q).a5().y;
        let d = swing_ankle_jacobian(model, &q)[(1, 2)];
        q[2] -= y / d;
    }
    assert!(Kin::new(model, &q).a5().y.abs() < 1e-12);
    (q, qd)
}

#[test]
fn the_reference_heel_strike_lets_the_rear_foot_leave() {
    let model = PassiveExo5::default();
    let (q, qd) = reference_strike(&model);
    let hs = heel_strike(&model, &q, &qd).unwrap();
    assert_eq!(hs.post.case, ImpactCase::RearFootLeaves);
    assert!(!hs.both_consistent);
    let t = kinetic_energy(&model, &q, &single_support_velocities(&qd));
    // The figures docs/WALKING.md quotes, to the bounds stated there.
    let post = &hs.post;
    assert!(t > 54.6 && t < 54.8, "T⁻ = {t}");
    assert!(post.energy_loss > 2.3 && post.energy_loss < 2.45);
    assert!(post.lambda2.y > 0.85 && post.lambda2.y < 0.95);
    assert!(post.lambda2.x > -2.8 && post.lambda2.x < -2.7);
    assert!(post.qd_plus[IX0 + 1] > 0.0 && post.qd_plus[IX0 + 1] < 1e-3);
    // The strike compresses the swing shin's spring.
    println!(
        "reference strike: ξ̇⁺ = {:?}",
        &post.qd_plus.as_slice()[NL..NQ]
    );
    assert!(
        post.qd_plus[NL + 3] > -0.95 && post.qd_plus[NL + 3] < -0.88,
        "ξ̇4⁺ = {}",
        post.qd_plus[NL + 3]
    );
    println!(
        "reference strike: φ3 = {:.4} rad, T⁻ = {t:.4} J, lost {:.4} J, Λ2 = {:?}, ẏ0⁺ = {:.4}",
        q[2],
        hs.post.energy_loss,
        hs.post.lambda2,
        hs.post.qd_plus[IX0 + 1]
    );
}

#[test]
fn a_rising_swing_ankle_has_no_consistent_case() {
    let (model, q, qd) = cases().swap_remove(0);
    match heel_strike(&model, &q, &-qd) {
        Err(ImpactError::NoConsistentCase { .. }) => {}
        other => panic!("expected NoConsistentCase, got {other:?}"),
    }
}

#[test]
fn invalid_states_are_refused() {
    let (model, mut q, qd) = cases().swap_remove(0);
    let mut bad = qd;
    bad[3] = f64::NAN;
    assert!(matches!(
        heel_strike(&model, &q, &bad),
        Err(ImpactError::Model(ModelError::NonFinite { .. }))
    ));
    q[NL + 2] = -0.01;
    assert!(matches!(
        heel_strike(&model, &q, &qd),
        Err(ImpactError::Model(ModelError::NonPhysicalLength {
            link: 3,
            ..
        }))
    ));
}

#[test]
fn wrap_angle_maps_into_the_half_open_range_and_keeps_angles_inside_it() {
    for x in [0.0, 1.0, -1.0, PI, -PI + 1e-9, 3.0, -3.0] {
        assert_eq!(wrap_angle(x).to_bits(), x.to_bits());
    }
    assert_eq!(wrap_angle(-PI), PI);
    assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-15);
    assert!((wrap_angle(2.0 * PI + 0.5) - 0.5).abs() < 1e-15);
    assert!((wrap_angle(-2.0 * PI - 0.5) + 0.5).abs() < 1e-15);
}

/// Every hinge point, spring end and part centre in the world frame, with its label in the
/// other labelling: (new index of old A_k) and the part exchange of reversed links.
struct World {
    a: [Vector2<f64>; 6],
    b: [Vector2<f64>; NL],
    c: [Vector2<f64>; NL],
    centres: [Vector2<f64>; 10],
    centre_vel: [Vector2<f64>; 10],
    omega: [f64; NL],
}

fn world(model: &PassiveExo5, s: &ExtState) -> World {
    let q = s.coords();
    let base = s.base();
    let pts = model.points(&q);
    let kin = Kin::new(model, &q);
    let th_dot: [f64; NL] = std::array::from_fn(|i| (omega_row(i) * s.qd)[0]);
    World {
        a: pts.a.map(|p| p + base),
        b: pts.b.map(|p| p + base),
        c: pts.c.map(|p| p + base),
        centres: std::array::from_fn(|k| base + kin.point(k / 2, kin.part_dist(k / 2, k % 2))),
        centre_vel: std::array::from_fn(|k| {
            kin.jacobian(k / 2, kin.part_dist(k / 2, k % 2), k % 2 == 1) * s.qd
        }),
        omega: th_dot,
    }
}

#[test]
fn relabelling_keeps_every_point_velocity_and_the_kinetic_energy_and_is_an_involution() {
    let mut rng = Rng::new(99);
    let mut worst_x: f64 = 0.0;
    let mut worst_v: f64 = 0.0;
    for (model, q, qd) in cases() {
        // A post-impact state (the base moving), at a random world offset.
        let qdm = single_support_velocities(&qd);
        let post = solve_case(&model, &q, &qdm, ImpactCase::RearFootLeaves).unwrap();
        let mut qe = ExtCoords::zeros();
        qe.fixed_rows_mut::<NQ>(0).copy_from(&q);
        qe[IX0] = rng.uniform(-2.0, 2.0);
        qe[IX0 + 1] = rng.uniform(-0.1, 0.1);
        for (s, label) in [
            (
                ExtState {
                    q: qe,
                    qd: post.qd_plus,
                },
                "post-impact",
            ),
            (ExtState { q: qe, qd: qdm }, "pre-impact"),
        ] {
            let new_model = PassiveExo5::new(relabel_params(model.params())).unwrap();
            let n = relabel(&model, &s);
            for j in 0..NL {
                assert!(
                    n.q[j] > -PI && n.q[j] <= PI,
                    "{label}: φ{}' = {}",
                    j + 1,
                    n.q[j]
                );
            }
            let (w0, w1) = (world(&model, &s), world(&new_model, &n));
            // New A1..A5 = old A5..A1, A6 the same; reversed links swap B and C and their parts.
            for k in 0..5 {
                worst_x = worst_x.max((w1.a[k] - w0.a[4 - k]).norm());
            }
            worst_x = worst_x.max((w1.a[5] - w0.a[5]).norm());
            for j in 0..NL {
                let o = LINK_PERM[j];
                let (b0, c0) = if LINK_REVERSED[j] {
                    (w0.c[o], w0.b[o])
                } else {
                    (w0.b[o], w0.c[o])
                };
                worst_x = worst_x
                    .max((w1.b[j] - b0).norm())
                    .max((w1.c[j] - c0).norm());
                for part in 0..2 {
                    let op = if LINK_REVERSED[j] { 1 - part } else { part };
                    worst_x =
                        worst_x.max((w1.centres[2 * j + part] - w0.centres[2 * o + op]).norm());
                    worst_v = worst_v
                        .max((w1.centre_vel[2 * j + part] - w0.centre_vel[2 * o + op]).norm());
                }
                worst_v = worst_v.max((w1.omega[j] - w0.omega[o]).abs());
            }
            let t0 = kinetic_energy(&model, &s.coords(), &s.qd);
            let t1 = kinetic_energy(&new_model, &n.coords(), &n.qd);
            assert!((t1 - t0).abs() <= 1e-12 * t0, "{label}: T {t0} → {t1}");
            // Twice: the original labels (angles already in (−π, π]), to rounding.
            let back = relabel(&new_model, &n);
            let dq = (back.q - s.q).abs().max();
            let dqd = (back.qd - s.qd).abs().max();
            assert!(
                dq <= 1e-14 && dqd <= 1e-13 * s.qd.abs().max(),
                "{label}: {dq:e} {dqd:e}"
            );
            assert_eq!(relabel_params(new_model.params()), *model.params());
        }
        // After the strike the new stance ankle stands still.
        let n = relabel(
            &model,
            &ExtState {
                q: qe,
                qd: post.qd_plus,
            },
        );
        assert!(n.qd[IX0].abs() + n.qd[IX0 + 1].abs() <= 1e-12 * qd.abs().max());
    }
    println!("relabelling: positions {worst_x:e} m, velocities {worst_v:e}");
    assert!(worst_x <= 1e-14, "positions differ by {worst_x:e} m");
    assert!(worst_v <= 1e-13, "velocities differ by {worst_v:e}");
}

#[test]
fn leg_symmetric_parameters_are_unchanged_by_the_leg_exchange() {
    let p = leg_symmetric();
    assert_eq!(relabel_params(&p), p);
    // The default springs (the spring design of docs/ASSIST.md §1) differ between the stance
    // and the swing leg, so the exchange changes them.
    assert_ne!(relabel_params(&Params::default()), Params::default());
}

/// The default parameters with the first version's leg-symmetric hinge springs: equal knee
/// springs (60 N·m/rad) and every spring relaxed standing upright.
fn leg_symmetric() -> Params {
    Params {
        c_hinge: [50.0, 60.0, 30.0, 60.0, 30.0],
        phi_rest: [std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0, 0.0],
        ..Params::default()
    }
}

/// Walking-like velocities at the heel-strike postures: the stance leg rotating forward
/// (φ̇1 ∈ [−2, −0.5] rad/s), the swing thigh's absolute rate θ̇3 ∈ [−1, 1] rad/s, the knees
/// ±0.5 and ±1 rad/s, the torso's absolute rate within ±0.3 rad/s, ξ̇ within ±0.1 m/s.
fn walking_velocities(model: &PassiveExo5, q: &Coords, rng: &mut Rng) -> Option<Coords> {
    let mut qd = Coords::zeros();
    qd[0] = rng.uniform(-2.0, -0.5);
    qd[1] = rng.uniform(-0.5, 0.5);
    qd[2] = rng.uniform(-1.0, 1.0) - qd[0] - qd[1];
    qd[3] = rng.uniform(-1.0, 1.0);
    qd[4] = rng.uniform(-0.3, 0.3) - qd[0] - qd[1];
    for i in 0..NL {
        qd[NL + i] = rng.uniform(-0.1, 0.1);
    }
    let v = swing_ankle_jacobian(model, q) * single_support_velocities(&qd);
    (v.y < 0.0).then_some(qd)
}

#[test]
fn at_walking_velocities_the_rear_foot_mostly_leaves_and_its_ankle_moves_normal_to_the_shin() {
    let mut rng = Rng::new(4242);
    let model = PassiveExo5::default();
    let (mut leaves, mut stays, mut n) = (0, 0, 0);
    let mut worst_axial: f64 = 0.0;
    let mut loss_frac = (f64::INFINITY, 0.0f64);
    let mut max_rise: f64 = 0.0;
    while n < 100 {
        let (q, _) = heel_strike_state(&model, &mut rng);
        let Some(qd) = walking_velocities(&model, &q, &mut rng) else {
            continue;
        };
        n += 1;
        let hs = heel_strike(&model, &q, &qd).unwrap();
        assert!(!hs.both_consistent);
        match hs.post.case {
            ImpactCase::RearFootLeaves => {
                leaves += 1;
                max_rise = max_rise.max(hs.post.qd_plus[IX0 + 1]);
            }
            ImpactCase::BothFeetDown => stays += 1,
        }
        // The spring sections carry no impulse, so the stance shin's lower part gets no axial
        // impulse when the rear foot leaves: the old stance ankle moves normal to the shin.
        let a = solve_case(
            &model,
            &q,
            &single_support_velocities(&qd),
            ImpactCase::RearFootLeaves,
        )
        .unwrap();
        let e1 = Vector2::new(q[0].cos(), q[0].sin());
        let v1 = Vector2::new(a.qd_plus[IX0], a.qd_plus[IX0 + 1]);
        worst_axial = worst_axial.max(v1.dot(&e1).abs() / qd.abs().max());
        let f = hs.post.energy_loss / kinetic_energy(&model, &q, &single_support_velocities(&qd));
        loss_frac = (loss_frac.0.min(f), loss_frac.1.max(f));
    }
    println!(
        "walking velocities: rear foot leaves {leaves}, both down {stays}; energy lost {:.4}..{:.4} of T⁻",
        loss_frac.0, loss_frac.1
    );
    println!("old stance ankle: axial {worst_axial:e}, largest ẏ0⁺ {max_rise:e} m/s");
    assert!(worst_axial <= 1e-13, "axial velocity of A1 {worst_axial:e}");
    assert!(max_rise < 1e-3, "ẏ0⁺ = {max_rise}");
    assert!(loss_frac.0 > 1e-3 && loss_frac.1 < 0.1, "{loss_frac:?}");
    assert!(leaves >= 80, "rear foot leaves in only {leaves} of 100");
}

/// The potential energy across the leg exchange at the reference strike: gravity (y = 0 at the
/// stance ankle, both ankles on the floor), the link springs and the knee and thigh hinge springs
/// are unchanged; the ankle spring (hinge 1) and the torso spring (hinge 5) are not the same
/// physical joints in the new labels, and their energy jumps (docs/WALKING.md §5).
#[test]
fn the_leg_exchange_keeps_the_potential_energy_except_hinges_1_and_5() {
    let model = PassiveExo5::new(leg_symmetric()).unwrap();
    let (q, _) = reference_strike(&model);
    let mut qe = ExtCoords::zeros();
    qe.fixed_rows_mut::<NQ>(0).copy_from(&q);
    let n = relabel(
        &model,
        &ExtState {
            q: qe,
            qd: ExtCoords::zeros(),
        },
    );
    let new_model = PassiveExo5::new(relabel_params(model.params())).unwrap();
    let v0 = model.terms(&q, &Coords::zeros()).e_pot;
    let v1 = new_model.terms(&n.coords(), &Coords::zeros()).e_pot;
    let p = model.params();
    let hinge = |phi: f64, i: usize| 0.5 * p.c_hinge[i] * (phi - p.phi_rest[i]).powi(2);
    let jump = hinge(n.q[0], 0) - hinge(q[0], 0) + hinge(n.q[4], 4) - hinge(q[4], 4);
    assert!((v1 - v0 - jump).abs() <= 1e-12 * v0.abs());
    println!("hinge 1 and 5 spring energy jump at the reference strike: {jump:.4} J");
    assert!(jump > 2.5 && jump < 3.5, "{jump}");
}
