//! Heel strike and leg exchange of PassiveExo5: the maps the walking FMU (`walk`) applies at a
//! strike (docs/WALKING.md).
//!
//! # Extended coordinates
//! `q_e = (q, x0, y0)`, 12 DOF: the single-support coordinates of docs/MODEL.md §1.1 and the world
//! position of the stance ankle A1. Every point p of the model is at `(x0, y0) + p(q)`, so its
//! Jacobian is `[J_p(q) | I₂]` and the extended mass matrix, from the same ten parts as MODEL.md
//! §1.2, is
//!
//! ```text
//! M_e = Σ_parts m_p [J_c | I₂]ᵀ [J_c | I₂] + I_c w_eᵀ w_e = [ M(q)   Bᵀ     ]
//!                                                           [ B      m_tot I₂ ]
//! ```
//! with `B = Σ m_p J_c` (the Jacobian of the total first moment) and `w_e` the row of θ̇_i.
//!
//! # Impact
//! Perfectly inelastic, no slip, at the swing ankle A5; the springs are finite, so only the
//! contact impulses act. `E2 = ∂A5/∂q_e = [J_A5 | I₂]`, `E1 = ∂A1/∂q_e = [0 | I₂]`. For the
//! contacts `E` that close (E2, or E1 and E2 stacked):
//!
//! ```text
//! M_e (q̇e⁺ − q̇e⁻) = Eᵀ Λ,   E q̇e⁺ = 0   ⇒   (E M_e⁻¹ Eᵀ) Λ = −E q̇e⁻,   q̇e⁺ = q̇e⁻ + M_e⁻¹ Eᵀ Λ
//! ```
//! solved by Cholesky factorizations of M_e (12×12) and of the contact Schur complement
//! (2×2 or 4×4). The energy lost is `½ (q̇e⁻ − q̇e⁺)ᵀ M_e (q̇e⁻ − q̇e⁺)`.
//!
//! # Leg exchange
//! [`relabel`] renames the links so that link 1 is again the stance shin (new 1, 2, 3, 4 = old 4,
//! 3, 2, 1, each run the other way; the torso stays link 5), and [`relabel_params`] permutes the
//! parameters with them. Fixed-size nalgebra types throughout, no allocation.

use std::f64::consts::PI;

use nalgebra::{Cholesky, SMatrix, SVector, Vector2};
use thiserror::Error;

use super::dynamics::{Coords, Params, PassiveExo5, NL, NQ, PARENT, THETA_OF_PHI};
use crate::error::ModelError;

/// Number of extended coordinates `(φ1..φ5, ξ1..ξ5, x0, y0)`.
pub const NE: usize = NQ + 2;
/// Index of x0 (then y0) in the extended coordinates.
pub const IX0: usize = NQ;
/// Extended coordinates or velocities `(φ [rad], ξ [m], x0, y0 [m])`.
pub type ExtCoords = SVector<f64, NE>;
/// The 12×12 extended mass matrix.
pub type ExtMassMatrix = SMatrix<f64, NE, NE>;
/// The Jacobian of a point's world position with respect to the extended coordinates.
pub type PointJacobian = SMatrix<f64, 2, NE>;

/// The new label of each link's old label, and the old of each new: new link `j` is the physical
/// link of old label `LINK_PERM[j]` (an involution).
pub const LINK_PERM: [usize; NL] = [3, 2, 1, 0, 4];
/// Whether new link `j` runs the other way along the physical link (θ' = θ + π).
pub const LINK_REVERSED: [bool; NL] = [true, true, true, true, false];

/// Which contacts are closed right after the heel strike.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImpactCase {
    /// Only the swing ankle A5 is held; the old stance ankle A1 leaves the floor at once.
    RearFootLeaves,
    /// Both ankles are held: double support begins.
    BothFeetDown,
}

/// Why no heel-strike map could be formed.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ImpactError {
    /// The state or the parameters are not physical (the model's own checks).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The contact Schur complement E M_e⁻¹ Eᵀ is not positive definite (the contact points'
    /// Jacobians are dependent).
    #[error("the contact Jacobians are singular: the impact has no unique solution")]
    SingularContacts,
    /// Neither case satisfies its consistency conditions (the walking FMU refuses the strike and
    /// logs these numbers).
    #[error(
        "no heel-strike case is consistent: with the rear foot leaving, the swing ankle's vertical \
         impulse is {leave_lambda2_y} N.s and the old stance ankle's vertical velocity {leave_ankle_vy} \
         m/s (both must be > 0); with both feet down, the vertical impulses are {stay_lambda1_y} N.s \
         at the old stance ankle (must be >= 0) and {stay_lambda2_y} N.s at the swing ankle (must be > 0)"
    )]
    NoConsistentCase {
        /// Λ2_y of the rear-foot-leaves solution (N·s).
        leave_lambda2_y: f64,
        /// ẏ0⁺ of the rear-foot-leaves solution (m/s).
        leave_ankle_vy: f64,
        /// Λ1_y of the both-feet-down solution (N·s).
        stay_lambda1_y: f64,
        /// Λ2_y of the both-feet-down solution (N·s).
        stay_lambda2_y: f64,
    },
}

/// The solution of one impact case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaseSolution {
    /// The case solved.
    pub case: ImpactCase,
    /// Post-impact extended velocities q̇e⁺ (φ̇, ξ̇, ẋ0, ẏ0).
    pub qd_plus: ExtCoords,
    /// Impulse of the floor on the old stance ankle A1 (N·s); zero when the rear foot leaves.
    pub lambda1: Vector2<f64>,
    /// Impulse of the floor on the swing ankle A5 (N·s).
    pub lambda2: Vector2<f64>,
    /// Kinetic energy lost, ½ Δq̇ᵀ M_e Δq̇ (J), ≥ 0.
    pub energy_loss: f64,
    /// Whether the case's consistency conditions hold: Λ2_y > 0 and ẏ0⁺ > 0 (rear foot leaves),
    /// Λ1_y ≥ 0 and Λ2_y > 0 (both feet down).
    pub consistent: bool,
}

/// The heel-strike map: the case chosen and its solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeelStrike {
    /// The chosen case's solution (`post.case` is the case).
    pub post: CaseSolution,
    /// Both cases were consistent; the rear-foot-leaves one was chosen (docs/WALKING.md §4).
    pub both_consistent: bool,
}

/// Kinematics of one configuration: link directions, first hinges, and the part centres.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Kin {
    /// e_i = (cos θ_i, sin θ_i).
    pub e: [Vector2<f64>; NL],
    /// First hinge of each link, relative to A1.
    pub start: [Vector2<f64>; NL],
    /// Link lengths L_i = 2 l_part[i] + ξ_i.
    pub len: [f64; NL],
    /// l_part (m).
    pub l: [f64; NL],
}

impl Kin {
    pub(crate) fn new(model: &PassiveExo5, q: &Coords) -> Kin {
        let th = PassiveExo5::link_angles(q);
        let l = model.params().l_part;
        let mut e = [Vector2::zeros(); NL];
        let mut start = [Vector2::zeros(); NL];
        let mut len = [0.0; NL];
        for i in 0..NL {
            e[i] = Vector2::new(th[i].cos(), th[i].sin());
            len[i] = 2.0 * l[i] + q[NL + i];
            if let Some(p) = PARENT[i] {
                start[i] = start[p] + e[p] * len[p];
            }
        }
        Kin { e, start, len, l }
    }

    /// Distance from its link's first hinge of part `part` (0 near the hinge, 1 beyond the
    /// spring) of link `i`.
    pub(crate) fn part_dist(&self, i: usize, part: usize) -> f64 {
        if part == 0 {
            0.5 * self.l[i]
        } else {
            self.len[i] - 0.5 * self.l[i]
        }
    }

    /// Position relative to A1 of the point at distance `dist` along link `i`.
    pub(crate) fn point(&self, i: usize, dist: f64) -> Vector2<f64> {
        self.start[i] + self.e[i] * dist
    }

    /// Extended Jacobian `[J_p | I₂]` of the point at distance `dist` along link `i`, beyond
    /// link i's spring section if `beyond_spring`: ∂p/∂φ_k = ẑ × (p − start_k) for every hinge k
    /// at or below link i, ∂p/∂ξ_k = e_k for every spring below link i (and link i's own if beyond).
    pub(crate) fn jacobian(&self, i: usize, dist: f64, beyond_spring: bool) -> PointJacobian {
        let p = self.point(i, dist);
        let mut jac = PointJacobian::zeros();
        for k in 0..NL {
            if THETA_OF_PHI[i][k] == 0.0 {
                continue;
            }
            let r = p - self.start[k];
            jac[(0, k)] = -r.y;
            jac[(1, k)] = r.x;
            if k != i || beyond_spring {
                jac[(0, NL + k)] = self.e[k].x;
                jac[(1, NL + k)] = self.e[k].y;
            }
        }
        jac[(0, IX0)] = 1.0;
        jac[(1, IX0 + 1)] = 1.0;
        jac
    }

    /// Position of the swing ankle A5 relative to A1.
    pub(crate) fn a5(&self) -> Vector2<f64> {
        self.point(3, self.len[3])
    }
}

/// The row w_e of link i's angular velocity θ̇_i = w_e q̇e.
fn omega_row(i: usize) -> SMatrix<f64, 1, NE> {
    let mut w = SMatrix::<f64, 1, NE>::zeros();
    for k in 0..NL {
        w[k] = THETA_OF_PHI[i][k];
    }
    w
}

/// The extended mass matrix M_e(q): ½ q̇eᵀ M_e q̇e is the kinetic energy with the stance ankle free
/// to translate at (ẋ0, ẏ0). It does not depend on (x0, y0).
pub fn extended_mass_matrix(model: &PassiveExo5, q: &Coords) -> ExtMassMatrix {
    let kin = Kin::new(model, q);
    let mp = model.part_mass();
    let ic = model.part_inertia_c();
    let mut me = ExtMassMatrix::zeros();
    for i in 0..NL {
        for part in 0..2 {
            let jac = kin.jacobian(i, kin.part_dist(i, part), part == 1);
            me += jac.transpose() * jac * mp[i];
        }
        let w = omega_row(i);
        me += w.transpose() * w * (2.0 * ic[i]);
    }
    // Exactly symmetric (the sums above are, up to the order of the products).
    for r in 0..NE {
        for c in 0..r {
            let v = 0.5 * (me[(r, c)] + me[(c, r)]);
            me[(r, c)] = v;
            me[(c, r)] = v;
        }
    }
    me
}

/// E2 = ∂A5/∂q_e (2×12): the Jacobian of the swing ankle's world position.
pub fn swing_ankle_jacobian(model: &PassiveExo5, q: &Coords) -> PointJacobian {
    let kin = Kin::new(model, q);
    kin.jacobian(3, kin.len[3], true)
}

/// E1 = ∂A1/∂q_e (2×12) = [0 | I₂]: the Jacobian of the stance ankle's world position.
pub fn stance_ankle_jacobian() -> PointJacobian {
    let mut jac = PointJacobian::zeros();
    jac[(0, IX0)] = 1.0;
    jac[(1, IX0 + 1)] = 1.0;
    jac
}

/// The pre-impact extended velocities of a single-support state: (q̇, 0, 0).
pub fn single_support_velocities(qd: &Coords) -> ExtCoords {
    let mut v = ExtCoords::zeros();
    v.fixed_rows_mut::<NQ>(0).copy_from(qd);
    v
}

fn check_state(q: &Coords, qd_minus: &ExtCoords) -> Result<(), ImpactError> {
    PassiveExo5::check_coords(q)?;
    if qd_minus.iter().any(|v| !v.is_finite()) {
        return Err(ModelError::NonFinite {
            what: "pre-impact velocities",
        }
        .into());
    }
    Ok(())
}

/// Solves `M_e Δ = Eᵀ Λ, E (q̇⁻ + Δ) = 0` for `N` contact rows `E`.
fn solve_contacts<const N: usize>(
    me: &ExtMassMatrix,
    chol: &Cholesky<f64, nalgebra::Const<NE>>,
    e: &SMatrix<f64, N, NE>,
    qd_minus: &ExtCoords,
) -> Result<(ExtCoords, SVector<f64, N>, f64), ImpactError> {
    let y = chol.solve(&e.transpose()); // M_e⁻¹ Eᵀ, 12×N
    let s = e * y; // E M_e⁻¹ Eᵀ
    let s = 0.5 * (s + s.transpose());
    let sc = Cholesky::new(s).ok_or(ImpactError::SingularContacts)?;
    let lambda = sc.solve(&(-(e * qd_minus)));
    let delta = y * lambda;
    let qd_plus = qd_minus + delta;
    let energy_loss = 0.5 * delta.dot(&(me * delta));
    Ok((qd_plus, lambda, energy_loss))
}

/// Solves one impact case at configuration `q` for pre-impact extended velocities `qd_minus`
/// (single support: [`single_support_velocities`]), whether or not it is consistent.
pub fn solve_case(
    model: &PassiveExo5,
    q: &Coords,
    qd_minus: &ExtCoords,
    case: ImpactCase,
) -> Result<CaseSolution, ImpactError> {
    check_state(q, qd_minus)?;
    let me = extended_mass_matrix(model, q);
    let chol = Cholesky::new(me).ok_or(ModelError::MassMatrixNotPositiveDefinite)?;
    let e2 = swing_ankle_jacobian(model, q);
    solve_with(&me, &chol, &e2, qd_minus, case)
}

fn solve_with(
    me: &ExtMassMatrix,
    chol: &Cholesky<f64, nalgebra::Const<NE>>,
    e2: &PointJacobian,
    qd_minus: &ExtCoords,
    case: ImpactCase,
) -> Result<CaseSolution, ImpactError> {
    match case {
        ImpactCase::RearFootLeaves => {
            let (qd_plus, l2, energy_loss) = solve_contacts::<2>(me, chol, e2, qd_minus)?;
            let lambda2 = Vector2::new(l2[0], l2[1]);
            Ok(CaseSolution {
                case,
                qd_plus,
                lambda1: Vector2::zeros(),
                lambda2,
                energy_loss,
                consistent: lambda2.y > 0.0 && qd_plus[IX0 + 1] > 0.0,
            })
        }
        ImpactCase::BothFeetDown => {
            let mut e = SMatrix::<f64, 4, NE>::zeros();
            e.fixed_rows_mut::<2>(0).copy_from(&stance_ankle_jacobian());
            e.fixed_rows_mut::<2>(2).copy_from(e2);
            let (qd_plus, l, energy_loss) = solve_contacts::<4>(me, chol, &e, qd_minus)?;
            let lambda1 = Vector2::new(l[0], l[1]);
            let lambda2 = Vector2::new(l[2], l[3]);
            Ok(CaseSolution {
                case,
                qd_plus,
                lambda1,
                lambda2,
                energy_loss,
                consistent: lambda1.y >= 0.0 && lambda2.y > 0.0,
            })
        }
    }
}

/// The heel-strike map of a single-support state (q, q̇) (so x0 = y0 = 0, ẋ0 = ẏ0 = 0): solves
/// both cases and chooses the consistent one; when both are, the rear foot leaves
/// ([`HeelStrike::both_consistent`] says so). Does not check that A5 is on the floor: locating the
/// strike is the caller's event.
pub fn heel_strike(
    model: &PassiveExo5,
    q: &Coords,
    qd: &Coords,
) -> Result<HeelStrike, ImpactError> {
    let qd_minus = single_support_velocities(qd);
    check_state(q, &qd_minus)?;
    let me = extended_mass_matrix(model, q);
    let chol = Cholesky::new(me).ok_or(ModelError::MassMatrixNotPositiveDefinite)?;
    let e2 = swing_ankle_jacobian(model, q);
    let leave = solve_with(&me, &chol, &e2, &qd_minus, ImpactCase::RearFootLeaves)?;
    let stay = solve_with(&me, &chol, &e2, &qd_minus, ImpactCase::BothFeetDown)?;
    match (leave.consistent, stay.consistent) {
        (true, both) => Ok(HeelStrike {
            post: leave,
            both_consistent: both,
        }),
        (false, true) => Ok(HeelStrike {
            post: stay,
            both_consistent: false,
        }),
        (false, false) => Err(ImpactError::NoConsistentCase {
            leave_lambda2_y: leave.lambda2.y,
            leave_ankle_vy: leave.qd_plus[IX0 + 1],
            stay_lambda1_y: stay.lambda1.y,
            stay_lambda2_y: stay.lambda2.y,
        }),
    }
}

/// Kinetic energy ½ q̇eᵀ M_e q̇e (J).
pub fn kinetic_energy(model: &PassiveExo5, q: &Coords, qd_e: &ExtCoords) -> f64 {
    0.5 * qd_e.dot(&(extended_mass_matrix(model, q) * qd_e))
}

/// Linear momentum Σ m_p v_c (kg·m/s) and angular momentum about the world point `about`
/// (kg·m²/s, counter-clockwise positive), H = Σ (c − about) × m_p v_c + I_c θ̇_i, over the ten
/// parts, with the stance ankle at the world position `base` and velocities `qd_e`.
pub fn momenta(
    model: &PassiveExo5,
    q: &Coords,
    base: &Vector2<f64>,
    qd_e: &ExtCoords,
    about: &Vector2<f64>,
) -> (Vector2<f64>, f64) {
    let kin = Kin::new(model, q);
    let mp = model.part_mass();
    let ic = model.part_inertia_c();
    let mut p = Vector2::zeros();
    let mut h = 0.0;
    for i in 0..NL {
        for part in 0..2 {
            let d = kin.part_dist(i, part);
            let v = kin.jacobian(i, d, part == 1) * qd_e;
            let r = base + kin.point(i, d) - about;
            p += v * mp[i];
            h += mp[i] * (r.x * v.y - r.y * v.x);
        }
        h += 2.0 * ic[i] * (omega_row(i) * qd_e)[0];
    }
    (p, h)
}

/// World position (m) of the swing ankle A5 for the stance ankle at `base`.
pub fn swing_ankle_position(model: &PassiveExo5, q: &Coords, base: &Vector2<f64>) -> Vector2<f64> {
    base + Kin::new(model, q).a5()
}

/// Wraps an angle into (−π, π]; an angle already in the range is returned unchanged, bit for bit.
pub fn wrap_angle(x: f64) -> f64 {
    let k = ((x - PI) / (2.0 * PI)).ceil();
    if k == 0.0 {
        x
    } else {
        x - 2.0 * PI * k
    }
}

/// An extended state in one labelling: coordinates q, the stance ankle's world position and
/// velocity (the last two entries of q_e and q̇e).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExtState {
    /// Extended coordinates (φ, ξ, x0, y0).
    pub q: ExtCoords,
    /// Extended velocities (φ̇, ξ̇, ẋ0, ẏ0).
    pub qd: ExtCoords,
}

impl ExtState {
    /// The single-support coordinates q.
    pub fn coords(&self) -> Coords {
        self.q.fixed_rows::<NQ>(0).into_owned()
    }
    /// The single-support velocities q̇.
    pub fn velocities(&self) -> Coords {
        self.qd.fixed_rows::<NQ>(0).into_owned()
    }
    /// The stance ankle's world position (x0, y0).
    pub fn base(&self) -> Vector2<f64> {
        Vector2::new(self.q[IX0], self.q[IX0 + 1])
    }
}

/// The leg exchange: the state in the new labels (link 1 the old swing shin, the stance ankle the
/// old swing ankle A5), describing the same physical configuration and motion. With θ the
/// absolute angles of docs/MODEL.md §1.1 (new links 1..4 are old 4..1 run the other way:
/// θ'_j = θ_{LINK_PERM[j]} + π; the torso θ'_5 = θ_5):
///
/// ```text
/// φ1' = φ1 + φ2 + φ3 + φ4,  φ2' = −φ4,  φ3' = −φ3,  φ4' = −φ2,  φ5' = φ5 − φ3   (angles into (−π, π])
/// ξ'  = (ξ4, ξ3, ξ2, ξ1, ξ5)
/// (x0', y0') = (x0, y0) + A5(q),  (ẋ0', ẏ0') = (ẋ0, ẏ0) + J_A5(q) q̇
/// ```
/// and the velocities by the same linear map (without wrapping). `model` holds the old labels'
/// parameters (it gives l_part for A5); the new labels' model is built from
/// [`relabel_params`]. Applying the map twice (with the new model) returns the original state,
/// angles wrapped.
pub fn relabel(model: &PassiveExo5, s: &ExtState) -> ExtState {
    let q = s.coords();
    let kin = Kin::new(model, &q);
    let e2 = kin.jacobian(3, kin.len[3], true);
    let base = s.base() + kin.a5();
    let vbase = e2 * s.qd;
    let ang = |v: &ExtCoords| [v[0] + v[1] + v[2] + v[3], -v[3], -v[2], -v[1], v[4] - v[2]];
    let mut nq = ExtCoords::zeros();
    let mut nqd = ExtCoords::zeros();
    let (a, ad) = (ang(&s.q), ang(&s.qd));
    for j in 0..NL {
        nq[j] = wrap_angle(a[j]);
        nqd[j] = ad[j];
        nq[NL + j] = s.q[NL + LINK_PERM[j]];
        nqd[NL + j] = s.qd[NL + LINK_PERM[j]];
    }
    nq[IX0] = base.x;
    nq[IX0 + 1] = base.y;
    nqd[IX0] = vbase.x;
    nqd[IX0 + 1] = vbase.y;
    ExtState { q: nq, qd: nqd }
}

/// The parameters in the new labels. The link parameters (m, l_part, I_part, xi_rest, k_link,
/// b_link) go with the physical links: new link j has those of old link `LINK_PERM[j]`. The
/// hinge parameters (c_hinge, phi_rest, d_hinge) go with the hinges' labels where the hinge is
/// the same physical joint: the knees exchange (new 2 = old 4, new 4 = old 2) and, since
/// φ2' = −φ4, φ4' = −φ2 and φ3' = −φ3, their rest angles and hinge 3's change sign, so that each
/// knee's and the thighs' spring torque is unchanged. Hinges 1 (the stance ankle) and 5 (torso to
/// the *stance* thigh) are not the same physical joints after the exchange: they keep their
/// labels' parameters (docs/WALKING.md §5 says what that implies). With leg-symmetric
/// parameters (links 1/4 and 2/3 equal, equal knee springs, the knee and thigh rest angles 0)
/// the result equals the input; the default springs are not leg-symmetric.
pub fn relabel_params(p: &Params) -> Params {
    let perm = |a: &[f64; NL]| -> [f64; NL] { std::array::from_fn(|j| a[LINK_PERM[j]]) };
    let hinge = |a: &[f64; NL]| -> [f64; NL] { [a[0], a[3], a[2], a[1], a[4]] };
    let r = p.phi_rest;
    Params {
        g: p.g,
        mass_factor: p.mass_factor,
        m: perm(&p.m),
        l_part: perm(&p.l_part),
        i_part: perm(&p.i_part),
        xi_rest: perm(&p.xi_rest),
        k_link: perm(&p.k_link),
        b_link: perm(&p.b_link),
        c_hinge: hinge(&p.c_hinge),
        phi_rest: [r[0], 0.0 - r[3], 0.0 - r[2], 0.0 - r[1], r[4]],
        d_hinge: hinge(&p.d_hinge),
    }
}

#[cfg(test)]
mod tests;
