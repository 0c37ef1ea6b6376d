//! Equations of motion of KneeExo4Bar (docs/MODEL.md §2; the design is in docs/KNEE_EXO4BAR.md).
//!
//! # Conventions
//! - Planar (sagittal) frame: x forward, y up, gravity `g` along −y, the floor is y = 0. All
//!   angles counter-clockwise positive (seen from the model's right side, walking towards +x).
//! - Generalized coordinates `q = (x_hip, y_hip, θ_torso, θ_thigh, φ)`, 5 DOF:
//!   - `x_hip`, `y_hip` (m): the hip axis, where torso, thigh and crank meet;
//!   - `θ_torso` (rad): torso pitch from the upward vertical (0 upright; positive leans back),
//!     together with the hip position the planar joint of the torso;
//!   - `θ_thigh` (rad): thigh direction (hip → knee) from the downward vertical (positive swings
//!     the thigh forward); the hip flexion angle is θ_thigh − θ_torso;
//!   - `φ` (rad): crank angle relative to the thigh (the four-bar's frame link), measured from
//!     the hip → knee direction. The rocker angle ψ(φ) and coupler angle χ(φ) follow from the
//!     exact closure ([`super::fourbar`]); the shank is fixed to the rocker, so the knee flexion
//!     is κ = ψ_max − ψ(φ) + knee_at_limit.
//! - Bodies: torso (HAT and the lumped contralateral leg), thigh (human thigh + the exoskeleton's
//!   thigh bar, the four-bar's frame), crank, coupler, shank (human shank + locked foot +
//!   exoskeleton shank bar + rocker). Each body's centre of mass is the hip plus a sum of
//!   `length·e(angle)` terms whose angles are affine in (θ_torso, θ_thigh) plus ψ(φ), χ(φ) or φ.
//!
//! # Method (Lagrange with the closure substituted)
//! For each body centre, `J = ∂p/∂q` (2×5) and the velocity-product acceleration `a_b = J̇ q̇`
//! follow term by term from the closure's ψ′, χ′, ψ″, χ″; each body's angular velocity is
//! `w·q̇` with `ẇ q̇ = α″ φ̇²`. Then `M = Σ m JᵀJ + I wᵀw`, `h = Σ m Jᵀ a_b + I wᵀ α″ φ̇²`, the
//! potential gradient is gravity plus the balance spring, and the forward dynamics solve
//! `M q̈ = Q − h − ∂V/∂q` by Cholesky, where Q holds the two input torques, joint damping and
//! the contact forces mapped through the contact points' Jacobians.
//!
//! # Files
//! This file holds the model, its kinematics and the forward dynamics; `dynamics/params.rs` the
//! [`Params`] and their defaults, `dynamics/statics.rs` the holding torque and the static
//! equilibrium, `dynamics/tests.rs` the unit tests.

use std::f64::consts::PI;

use nalgebra::{Cholesky, SMatrix, SVector, Vector2};

use super::adams::{step, step_dx, ContactForce, ContactLaw};
use super::fourbar::{e, Closure, FourBar, GrashofClass};
use crate::error::ModelError;

mod params;
mod split;
mod statics;

#[cfg(test)]
mod tests;

pub use params::{winter, Params, DEFAULT_KNEE_STANDING};
pub use split::{PositionPart, RhsCache};

/// Number of generalized coordinates.
pub const NQ: usize = 5;
/// Generalized coordinates or velocities.
pub type Coords = SVector<f64, NQ>;
/// The 5×5 mass matrix.
pub type MassMatrix = SMatrix<f64, NQ, NQ>;
type Jac = SMatrix<f64, 2, NQ>;

/// Index of x_hip in q.
pub const QX: usize = 0;
/// Index of y_hip in q.
pub const QY: usize = 1;
/// Index of θ_torso in q.
pub const QT: usize = 2;
/// Index of θ_thigh in q.
pub const QB: usize = 3;
/// Index of the crank angle φ in q.
pub const QP: usize = 4;
/// The angles are q[QA..]: every body angle depends on them alone, and every point moves with
/// the hip, so each point's Jacobian has the identity in the columns x_hip, y_hip.
const QA: usize = QT;

/// A rigid body of the model, lumped and expressed in its own frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// Mass in kg.
    pub mass: f64,
    /// Distance of the centre of mass from the body's reference point (hip or knee), m.
    pub com_len: f64,
    /// Direction of the centre of mass relative to the body's axis, rad.
    pub com_off: f64,
    /// Inertia about the centre of mass, kg·m².
    pub inertia: f64,
}

/// A point fixed in a body: `len·e(axis + off)` from the body's reference point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyPoint {
    /// Distance in m.
    pub len: f64,
    /// Direction relative to the body axis, rad.
    pub off: f64,
}

/// Points of the model in the ground frame, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Points {
    /// Hip axis (crank pivot O2).
    pub hip: Vector2<f64>,
    /// Knee axis (rocker pivot O4).
    pub knee: Vector2<f64>,
    /// Ankle.
    pub ankle: Vector2<f64>,
    /// Heel contact point.
    pub heel: Vector2<f64>,
    /// Toe contact point.
    pub toe: Vector2<f64>,
    /// Crank tip A (crank–coupler joint).
    pub crank: Vector2<f64>,
    /// Rocker tip B (coupler–rocker joint).
    pub rocker: Vector2<f64>,
    /// Shoulder (top of the torso).
    pub shoulder: Vector2<f64>,
    /// Contralateral foot contact point.
    pub contra: Vector2<f64>,
    /// Balance spring anchor on the torso.
    pub spring_torso: Vector2<f64>,
    /// Balance spring anchor on the thigh.
    pub spring_thigh: Vector2<f64>,
}

/// Everything the model computes at one state (q, q̇) with given inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eval {
    /// Generalized accelerations q̈.
    pub qdd: Coords,
    /// The four-bar closure at the current crank angle.
    pub closure: Closure,
    /// Mass matrix M(q).
    pub mass: MassMatrix,
    /// Contact force at the heel.
    pub heel: ContactForce,
    /// Contact force at the toe.
    pub toe: ContactForce,
    /// Contact force at the contralateral foot.
    pub contra: ContactForce,
    /// Kinetic energy, J.
    pub e_kin: f64,
    /// Potential energy (gravity with y = 0 at the floor, balance spring, contact springs), J.
    pub e_pot: f64,
    /// Power of the inputs and of the prescribed contralateral leg extension, W.
    pub p_in: f64,
    /// Power dissipated by joint damping and the contacts, W (≥ 0).
    pub p_diss: f64,
    /// Knee flexion κ, rad.
    pub knee: f64,
    /// Hip flexion θ_thigh − θ_torso, rad.
    pub hip: f64,
    /// Absolute crank angular velocity, rad/s.
    pub w_crank: f64,
    /// Absolute shank angular velocity, rad/s.
    pub w_shank: f64,
    /// Balance spring torque on the thigh about the hip, N·m (counter-clockwise positive).
    pub spring_torque: f64,
    /// Generalized force balance Q − h − ∂V/∂q = M q̈ (zero at a static equilibrium).
    pub residual: Coords,
}

/// The accelerations and powers at one state ([`KneeExo4Bar::evaluate_rhs`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accel {
    /// Generalized accelerations q̈.
    pub qdd: Coords,
    /// Power of the inputs and of the prescribed contralateral leg extension, W.
    pub p_in: f64,
    /// Power dissipated by joint damping and the contacts, W.
    pub p_diss: f64,
}

/// M(q), h(q, q̇) and the conservative forces of gravity and the balance spring at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Terms {
    /// Mass matrix.
    pub mass: MassMatrix,
    /// Velocity-product terms h(q, q̇) (N and N·m rows).
    pub h: Coords,
    /// ∂V/∂q of gravity and the balance spring.
    pub grad_v: Coords,
    /// Kinetic energy ½ q̇ᵀ M q̇, J.
    pub e_kin: f64,
    /// Gravitational potential energy (y = 0 at the floor), J.
    pub e_grav: f64,
    /// Balance spring energy, J.
    pub e_spring: f64,
    /// Balance spring torque on the thigh about the hip, N·m.
    pub spring_torque: f64,
}

/// A turn by a fixed angle, as its cosine and sine (computed once, with the model).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rot {
    c: f64,
    s: f64,
}

impl Rot {
    /// No turn.
    const ID: Rot = Rot { c: 1.0, s: 0.0 };
    /// A half turn (π).
    const HALF: Rot = Rot { c: -1.0, s: 0.0 };

    fn of(a: f64) -> Rot {
        let (s, c) = a.sin_cos();
        Rot { c, s }
    }

    /// The turn whose cosine and sine are the components of the unit vector `u`.
    fn from_unit(u: Vector2<f64>) -> Rot {
        Rot { c: u.x, s: u.y }
    }

    /// `u` turned by this angle.
    #[inline]
    fn apply(&self, u: Vector2<f64>) -> Vector2<f64> {
        Vector2::new(self.c * u.x - self.s * u.y, self.s * u.x + self.c * u.y)
    }
}

/// The fixed turns of the body-frame offsets: each body's centre of mass, the foot points, and
/// the shank relative to the rocker (γ).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rots {
    torso: Rot,
    thigh: Rot,
    crank: Rot,
    coupler: Rot,
    shank: Rot,
    heel: Rot,
    toe: Rot,
    ankle: Rot,
    gamma: Rot,
}

/// An angle of the model as a function of q: value, its unit vector e(a), gradient and ∂²/∂φ².
/// The unit vectors come from two sines and cosines (torso, thigh) and the closure's link
/// directions, turned: one evaluation needs no other trigonometry.
#[derive(Debug, Clone, Copy)]
struct Ang {
    a: f64,
    u: Vector2<f64>,
    j: [f64; NQ],
    dd: f64,
}

impl Ang {
    fn rate(&self, qd: &Coords) -> f64 {
        let mut w = 0.0;
        for k in QA..NQ {
            w += self.j[k] * qd[k];
        }
        w
    }
}

/// The model's angles at one configuration.
#[derive(Debug, Clone, Copy)]
struct Angles {
    torso: Ang,
    thigh: Ang,
    crank: Ang,
    coupler: Ang,
    rocker: Ang,
    shank: Ang,
}

/// Position, Jacobian and velocity-product acceleration of a point, accumulated term by term.
#[derive(Debug, Clone, Copy)]
struct Pt {
    p: Vector2<f64>,
    j: Jac,
    acc: Vector2<f64>,
}

impl Pt {
    fn hip(q: &Coords) -> Pt {
        let mut j = Jac::zeros();
        j[(0, QX)] = 1.0;
        j[(1, QY)] = 1.0;
        Pt {
            p: Vector2::new(q[QX], q[QY]),
            j,
            acc: Vector2::zeros(),
        }
    }

    /// The point `len·e(angle + off)` further along, with `off` as its turn.
    fn add(mut self, len: f64, ang: &Ang, off: &Rot, qd: &Coords) -> Pt {
        let eu = off.apply(ang.u);
        let en = Vector2::new(-eu.y, eu.x);
        self.p += eu * len;
        for k in QA..NQ {
            let c = en * (len * ang.j[k]);
            self.j[(0, k)] += c.x;
            self.j[(1, k)] += c.y;
        }
        let w = ang.rate(qd);
        let dphi = qd[QP];
        self.acc += en * (len * ang.dd * dphi * dphi) - eu * (len * w * w);
        self
    }

    /// The height of the point `len·e(angle + off)` further along, as [`Pt::add`] computes it.
    fn height_of(&self, len: f64, ang: &Ang, off: &Rot) -> f64 {
        self.p.y + off.apply(ang.u).y * len
    }

    fn velocity(&self, qd: &Coords) -> Vector2<f64> {
        self.j * qd
    }
}

/// KneeExo4Bar with validated parameters and the lumped bodies.
#[derive(Debug, Clone, PartialEq)]
pub struct KneeExo4Bar {
    params: Params,
    fourbar: FourBar,
    /// Rocker mount γ: shank angle = rocker angle + γ, rad.
    gamma: f64,
    /// Largest rocker angle ψ_max, rad.
    psi_max: f64,
    torso: Body,
    thigh: Body,
    crank: Body,
    coupler: Body,
    shank: Body,
    heel: BodyPoint,
    toe: BodyPoint,
    ankle: BodyPoint,
    /// Spring stiffness in use, N/m.
    k_spring: f64,
    /// The balance spring's law, from the parameters and `k_spring`.
    spring: Spring,
    /// The offsets' turns.
    rots: Rots,
}

/// The balance spring between the hip-belt anchor, `a` from the hip along the torso axis turned
/// by the anchor angle α, and the thigh anchor, `r` from the hip along the thigh. With the
/// anchor distance L and x = L − l0 the tension is T = max(0, F0 + k x) and the energy
/// V = F0 x + ½ k x² while T > 0, constant below (docs/KNEE_EXO4BAR.md §5).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Spring {
    /// k a r, N·m.
    kar: f64,
    /// ½ k (a² + r²), J: the zero-free-length energy's constant part.
    half_k_a2_r2: f64,
    /// The turn α of the hip-belt anchor, when it is not zero.
    anchor: Option<Rot>,
    /// Zero free length and no preload: V = ½ k L², the seed's eq. 8 spring, whose energy and
    /// torque need no square root (and the default parameters evaluate exactly as this
    /// formula always did).
    zero_free_length: bool,
}

impl Spring {
    fn new(p: &Params, k: f64) -> Spring {
        Spring {
            kar: k * p.spring_a * p.spring_r,
            half_k_a2_r2: 0.5 * k * (p.spring_a.powi(2) + p.spring_r.powi(2)),
            anchor: (p.spring_anchor_angle != 0.0).then(|| Rot::of(p.spring_anchor_angle)),
            zero_free_length: p.spring_free_length == 0.0 && p.spring_preload == 0.0,
        }
    }
}

impl Default for KneeExo4Bar {
    fn default() -> Self {
        Self::new(Params::default()).expect("default parameters are valid")
    }
}

fn positive(name: &'static str, v: f64) -> Result<(), ModelError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ModelError::InvalidParameter {
            name,
            value: v,
            reason: "must be positive and finite",
        })
    }
}

fn non_negative(name: &'static str, v: f64) -> Result<(), ModelError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ModelError::InvalidParameter {
            name,
            value: v,
            reason: "must be finite and not negative",
        })
    }
}

fn finite(name: &'static str, v: f64) -> Result<(), ModelError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ModelError::InvalidParameter {
            name,
            value: v,
            reason: "must be finite",
        })
    }
}

/// Lumps point-like parts (mass, position (u, v) in a body frame, own centroidal inertia) into
/// one body.
fn lump(parts: &[(f64, f64, f64, f64)]) -> Body {
    let m: f64 = parts.iter().map(|p| p.0).sum();
    let (mut cu, mut cv) = (0.0, 0.0);
    for p in parts {
        cu += p.0 * p.1;
        cv += p.0 * p.2;
    }
    cu /= m;
    cv /= m;
    let i: f64 = parts
        .iter()
        .map(|p| p.3 + p.0 * ((p.1 - cu).powi(2) + (p.2 - cv).powi(2)))
        .sum();
    Body {
        mass: m,
        com_len: (cu * cu + cv * cv).sqrt(),
        com_off: cv.atan2(cu),
        inertia: i,
    }
}

fn body_point(u: f64, v: f64) -> BodyPoint {
    BodyPoint {
        len: (u * u + v * v).sqrt(),
        off: v.atan2(u),
    }
}

impl KneeExo4Bar {
    /// Validates the parameters and lumps the bodies.
    ///
    /// Refuses non-finite values, non-positive masses, lengths and inertias, negative damping,
    /// friction or stiffness, μ_dynamic > μ_static, a contact exponent below 1, transition
    /// velocities out of order, and a four-bar that is not a Grashof crank-rocker (its crank
    /// would not turn fully, or the closure could lose its branch).
    pub fn new(params: Params) -> Result<Self, ModelError> {
        let p = &params;
        non_negative("g", p.g)?;
        for (n, v) in [
            ("l_thigh", p.l_thigh),
            ("l_shank", p.l_shank),
            ("m_thigh", p.m_thigh),
            ("m_shank", p.m_shank),
            ("m_foot", p.m_foot),
            ("m_torso", p.m_torso),
            ("i_thigh", p.i_thigh),
            ("i_shank", p.i_shank),
            ("i_foot", p.i_foot),
            ("i_torso", p.i_torso),
            ("l_torso", p.l_torso),
            ("foot_height", p.foot_height),
            ("l_crank", p.l_crank),
            ("l_coupler", p.l_coupler),
            ("l_rocker", p.l_rocker),
            ("spring_a", p.spring_a),
            ("spring_r", p.spring_r),
            ("contact_stiffness", p.contact.stiffness),
            ("contact_depth", p.contact.depth),
            ("v_stiction", p.contact.v_stiction),
            ("shift_duration", p.shift_duration),
        ] {
            positive(n, v)?;
        }
        for (n, v) in [
            ("s_thigh", p.s_thigh),
            ("s_shank", p.s_shank),
            ("foot_heel", p.foot_heel),
            ("foot_toe", p.foot_toe),
            ("l_contra", p.l_contra),
            ("m_crank", p.m_crank),
            ("m_coupler", p.m_coupler),
            ("m_rocker", p.m_rocker),
            ("m_exo_thigh", p.m_exo_thigh),
            ("m_exo_shank", p.m_exo_shank),
            ("i_motor", p.i_motor),
            ("spring_fraction", p.spring_fraction),
            ("k_spring", p.k_spring),
            ("spring_free_length", p.spring_free_length),
            ("spring_preload", p.spring_preload),
            ("d_hip", p.d_hip),
            ("d_knee", p.d_knee),
            ("contact_damping", p.contact.damping),
            ("contra_extension", p.contra_extension),
            ("mu_static", p.contact.mu_static),
            ("mu_dynamic", p.contact.mu_dynamic),
        ] {
            non_negative(n, v)?;
        }
        for (n, v) in [
            ("s_torso", p.s_torso),
            ("foot_com_x", p.foot_com_x),
            ("foot_com_y", p.foot_com_y),
            ("ankle_angle", p.ankle_angle),
            ("knee_at_limit", p.knee_at_limit),
            ("spring_anchor_angle", p.spring_anchor_angle),
            ("shift_time", p.shift_time),
            ("return_time", p.return_time),
        ] {
            finite(n, v)?;
        }
        if !(p.contact.exponent >= 1.0 && p.contact.exponent.is_finite()) {
            return Err(ModelError::InvalidParameter {
                name: "contact_exponent",
                value: p.contact.exponent,
                reason: "must be at least 1 (finite)",
            });
        }
        if p.contact.mu_dynamic > p.contact.mu_static {
            return Err(ModelError::InvalidParameter {
                name: "mu_dynamic",
                value: p.contact.mu_dynamic,
                reason: "must not exceed mu_static",
            });
        }
        if !(p.contact.v_friction > p.contact.v_stiction && p.contact.v_friction.is_finite()) {
            return Err(ModelError::InvalidParameter {
                name: "v_friction",
                value: p.contact.v_friction,
                reason: "must be finite and larger than v_stiction",
            });
        }
        if !(p.branch == 1.0 || p.branch == -1.0) {
            return Err(ModelError::InvalidParameter {
                name: "branch",
                value: p.branch,
                reason: "must be +1 or -1",
            });
        }
        let fourbar = FourBar {
            crank: p.l_crank,
            coupler: p.l_coupler,
            rocker: p.l_rocker,
            frame: p.l_thigh,
            branch: p.branch,
        };
        if fourbar.grashof() != GrashofClass::CrankRocker
            || fourbar.grashof_margin() < 1e-6 * p.l_thigh
        {
            return Err(ModelError::InvalidParameter {
                name: "l_crank",
                value: p.l_crank,
                reason: "the four-bar (l_crank, l_coupler, l_rocker, frame l_thigh) must be a Grashof crank-rocker with the crank the shortest link",
            });
        }
        let lim = fourbar.limit_positions();
        let gamma = -lim.psi_max - p.knee_at_limit;
        let (sd, cd) = p.ankle_angle.sin_cos();
        // Foot-frame (forward, up) offsets from the ankle in shank-frame (u, v) coordinates.
        let foot_uv = |fx: f64, fy: f64| (p.l_shank - fx * sd - fy * cd, fx * cd - fy * sd);
        let bar = |m: f64, l: f64| m * l * l / 12.0;
        let (fu, fv) = foot_uv(p.foot_com_x, p.foot_com_y);
        let shank = lump(&[
            (p.m_shank, p.s_shank, 0.0, p.i_shank),
            (
                p.m_exo_shank,
                p.l_shank / 2.0,
                0.0,
                bar(p.m_exo_shank, p.l_shank),
            ),
            (
                p.m_rocker,
                0.5 * p.l_rocker * gamma.cos(),
                -0.5 * p.l_rocker * gamma.sin(),
                bar(p.m_rocker, p.l_rocker),
            ),
            (p.m_foot, fu, fv, p.i_foot),
        ]);
        let thigh = lump(&[
            (p.m_thigh, p.s_thigh, 0.0, p.i_thigh),
            (
                p.m_exo_thigh,
                p.l_thigh / 2.0,
                0.0,
                bar(p.m_exo_thigh, p.l_thigh),
            ),
        ]);
        let crank = Body {
            mass: p.m_crank,
            com_len: p.l_crank / 2.0,
            com_off: 0.0,
            inertia: bar(p.m_crank, p.l_crank),
        };
        let coupler = Body {
            mass: p.m_coupler,
            com_len: p.l_coupler / 2.0,
            com_off: 0.0,
            inertia: bar(p.m_coupler, p.l_coupler),
        };
        let torso = Body {
            mass: p.m_torso,
            com_len: p.s_torso.abs(),
            com_off: if p.s_torso >= 0.0 { 0.0 } else { PI },
            inertia: p.i_torso,
        };
        // Contact points: the sole is `foot_height` below the ankle.
        let (hu, hv) = foot_uv(-p.foot_heel, -p.foot_height);
        let (tu, tv) = foot_uv(p.foot_toe, -p.foot_height);
        let k_spring = if p.spring_auto {
            p.spring_fraction * thigh.mass * p.g * thigh.com_len / (p.spring_a * p.spring_r)
        } else {
            p.k_spring
        };
        let (heel, toe, ankle) = (
            body_point(hu, hv),
            body_point(tu, tv),
            body_point(p.l_shank, 0.0),
        );
        let rots = Rots {
            torso: Rot::of(torso.com_off),
            thigh: Rot::of(thigh.com_off),
            crank: Rot::of(crank.com_off),
            coupler: Rot::of(coupler.com_off),
            shank: Rot::of(shank.com_off),
            heel: Rot::of(heel.off),
            toe: Rot::of(toe.off),
            ankle: Rot::of(ankle.off),
            gamma: Rot::of(gamma),
        };
        Ok(KneeExo4Bar {
            params,
            fourbar,
            gamma,
            psi_max: lim.psi_max,
            torso,
            thigh,
            crank,
            coupler,
            shank,
            heel,
            toe,
            ankle,
            k_spring,
            spring: Spring::new(&params, k_spring),
            rots,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Length (m) of the contralateral leg, hip to sole, at time `t` (s), and its rate (m/s):
    /// `l_contra + contra_extension·[STEP(t, t_s, 0, t_s + T, 1) − STEP(t, t_r, 0, t_r + T, 1)]`
    /// with t_s the shift time, t_r the return time and T the shift duration.
    pub fn contra_length(&self, t: f64) -> (f64, f64) {
        let p = &self.params;
        let (ts, tr, d, e) = (
            p.shift_time,
            p.return_time,
            p.shift_duration,
            p.contra_extension,
        );
        let s = step(t, ts, 0.0, ts + d, 1.0) - step(t, tr, 0.0, tr + d, 1.0);
        let ds = step_dx(t, ts, 0.0, ts + d, 1.0) - step_dx(t, tr, 0.0, tr + d, 1.0);
        (p.l_contra + e * s, e * ds)
    }

    /// The four-bar linkage (frame = thigh).
    pub fn fourbar(&self) -> &FourBar {
        &self.fourbar
    }

    /// The lumped thigh body (human thigh + exoskeleton thigh bar): the mass the balance spring
    /// compensates.
    pub fn thigh_body(&self) -> &Body {
        &self.thigh
    }

    /// The lumped shank body (human shank, foot, exoskeleton shank bar, rocker).
    pub fn shank_body(&self) -> &Body {
        &self.shank
    }

    /// Total mass in kg.
    pub fn total_mass(&self) -> f64 {
        self.torso.mass + self.thigh.mass + self.crank.mass + self.coupler.mass + self.shank.mass
    }

    /// Balance spring stiffness in use, N/m.
    pub fn k_spring(&self) -> f64 {
        self.k_spring
    }

    /// Spring stiffness for full compensation of the thigh body by the seed's eq. 8,
    /// k = m g s / (a r), N/m.
    pub fn k_spring_full(&self) -> f64 {
        self.thigh.mass * self.params.g * self.thigh.com_len
            / (self.params.spring_a * self.params.spring_r)
    }

    /// Rocker mount γ in rad (shank direction = rocker direction + γ).
    pub fn rocker_mount(&self) -> f64 {
        self.gamma
    }

    /// Knee flexion (rad) for a rocker angle ψ (rad, frame coordinates).
    pub fn knee_of_psi(&self, psi: f64) -> f64 {
        self.psi_max - psi + self.params.knee_at_limit
    }

    /// Knee flexion (rad) at crank angle φ relative to the thigh.
    pub fn knee_of_crank(&self, phi: f64) -> f64 {
        self.knee_of_psi(self.fourbar.solve(phi).psi)
    }

    /// The crank angle relative to the thigh (rad) giving knee flexion `knee` (rad), on the
    /// stroke where dψ/dφ has the sign of `stroke` (+1: the crank turns the same way as the
    /// shank relative to the thigh, the default design).
    pub fn crank_for_knee(&self, knee: f64, stroke: f64) -> Option<f64> {
        let psi = self.psi_max + self.params.knee_at_limit - knee;
        self.fourbar.crank_angle_for_rocker(psi, stroke)
    }

    fn angles(&self, q: &Coords, cl: &Closure) -> Angles {
        let mut jt = [0.0; NQ];
        jt[QT] = 1.0;
        let a_torso = PI / 2.0 + q[QT];
        let torso = Ang {
            a: a_torso,
            u: e(a_torso),
            j: jt,
            dd: 0.0,
        };
        let mut jb = [0.0; NQ];
        jb[QB] = 1.0;
        let a_thigh = -PI / 2.0 + q[QB];
        let thigh = Ang {
            a: a_thigh,
            u: e(a_thigh),
            j: jb,
            dd: 0.0,
        };
        // A link of the four-bar: its angle relative to the thigh, that angle's unit vector in
        // frame coordinates, and its derivatives by φ.
        let with = |rel: f64, u_rel: Vector2<f64>, d: f64, dd: f64| {
            let mut j = jb;
            j[QP] = d;
            Ang {
                a: thigh.a + rel,
                u: Rot::from_unit(u_rel).apply(thigh.u),
                j,
                dd,
            }
        };
        let crank = with(q[QP], cl.e_phi, 1.0, 0.0);
        let coupler = with(cl.chi, cl.e_chi, cl.dchi, cl.ddchi);
        let rocker = with(cl.psi, cl.e_psi, cl.dpsi, cl.ddpsi);
        let shank = Ang {
            a: thigh.a + (cl.psi + self.gamma),
            u: self.rots.gamma.apply(rocker.u),
            ..rocker
        };
        Angles {
            torso,
            thigh,
            crank,
            coupler,
            rocker,
            shank,
        }
    }

    /// Checks that every coordinate is finite.
    pub fn check_coords(q: &Coords) -> Result<(), ModelError> {
        if q.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(ModelError::NonFinite {
                what: "generalized coordinates",
            })
        }
    }

    /// The model's points for drawing and for the contact outputs, at time `t` (s; the
    /// contralateral leg's length depends on it).
    pub fn points(&self, q: &Coords, t: f64) -> Points {
        let cl = self.fourbar.solve(q[QP]);
        let an = self.angles(q, &cl);
        let z = Coords::zeros();
        let hip = Pt::hip(q);
        let id = &Rot::ID;
        let knee = hip.add(self.params.l_thigh, &an.thigh, id, &z);
        let on_shank = |bp: &BodyPoint, r: &Rot| knee.add(bp.len, &an.shank, r, &z).p;
        let r = &self.rots;
        Points {
            hip: hip.p,
            knee: knee.p,
            ankle: on_shank(&self.ankle, &r.ankle),
            heel: on_shank(&self.heel, &r.heel),
            toe: on_shank(&self.toe, &r.toe),
            crank: hip.add(self.params.l_crank, &an.crank, id, &z).p,
            rocker: knee.add(self.params.l_rocker, &an.rocker, id, &z).p,
            shoulder: hip.add(self.params.l_torso, &an.torso, id, &z).p,
            contra: hip
                .add(self.contra_length(t).0, &an.torso, &Rot::HALF, &z)
                .p,
            spring_torso: hip
                .add(
                    self.params.spring_a,
                    &an.torso,
                    self.spring.anchor.as_ref().unwrap_or(id),
                    &z,
                )
                .p,
            spring_thigh: hip.add(self.params.spring_r, &an.thigh, id, &z).p,
        }
    }

    /// M(q), h(q, q̇) and the gradient of gravity + balance spring, and those energies, from the
    /// bodies' Jacobians. No heap allocation.
    pub fn terms(&self, q: &Coords, qd: &Coords) -> Terms {
        let cl = self.fourbar.solve(q[QP]);
        self.terms_at(q, qd, &self.angles(q, &cl))
    }

    /// [`KneeExo4Bar::terms`] at the angles `an`.
    fn terms_at(&self, q: &Coords, qd: &Coords, an: &Angles) -> Terms {
        let p = &self.params;
        let r = &self.rots;
        let hip = Pt::hip(q);
        let knee = hip.add(p.l_thigh, &an.thigh, &Rot::ID, qd);
        let crank_tip = hip.add(p.l_crank, &an.crank, &Rot::ID, qd);
        let bodies = [
            (&self.torso, hip, &an.torso, &r.torso),
            (&self.thigh, hip, &an.thigh, &r.thigh),
            (&self.crank, hip, &an.crank, &r.crank),
            (&self.coupler, crank_tip, &an.coupler, &r.coupler),
            (&self.shank, knee, &an.shank, &r.shank),
        ];
        let mut mass = MassMatrix::zeros();
        let mut h = Coords::zeros();
        let mut grad_v = Coords::zeros();
        let mut e_grav = 0.0;
        let dphi2 = qd[QP] * qd[QP];
        // The motor rotor turns with the crank relative to the torso: a constant-coefficient term.
        let mut j_rotor = [0.0; NQ];
        j_rotor[QT] = -1.0;
        j_rotor[QB] = 1.0;
        j_rotor[QP] = 1.0;
        for k in QA..NQ {
            for l in QA..NQ {
                mass[(k, l)] += p.i_motor * j_rotor[k] * j_rotor[l];
            }
        }
        // m JᵀJ + I wᵀw on and above the diagonal (mirrored below), m Jᵀ a_b + I wᵀ α″ φ̇², with
        // the identity columns of x_hip and y_hip written out: M_xx = M_yy = Σm, M_xy = 0,
        // M_xk = Σ m J_xk and M_yk = Σ m J_yk for the angles k.
        let mut m_sum = 0.0;
        for (b, base, ang, rot) in bodies.iter() {
            let c = base.add(b.com_len, ang, rot, qd);
            let mg = b.mass * p.g;
            let dd = b.inertia * ang.dd * dphi2;
            for k in QA..NQ {
                let (jx, jy) = (c.j[(0, k)], c.j[(1, k)]);
                let (mjx, mjy, iw) = (b.mass * jx, b.mass * jy, b.inertia * ang.j[k]);
                mass[(QX, k)] += mjx;
                mass[(QY, k)] += mjy;
                for l in k..NQ {
                    mass[(k, l)] += mjx * c.j[(0, l)] + mjy * c.j[(1, l)] + iw * ang.j[l];
                }
                h[k] += mjx * c.acc.x + mjy * c.acc.y + ang.j[k] * dd;
                grad_v[k] += mg * jy;
            }
            m_sum += b.mass;
            h[QX] += b.mass * c.acc.x;
            h[QY] += b.mass * c.acc.y;
            grad_v[QY] += mg;
            e_grav += mg * c.p.y;
        }
        mass[(QX, QX)] = m_sum;
        mass[(QY, QY)] = m_sum;
        for k in 0..NQ {
            for l in 0..k {
                mass[(k, l)] = mass[(l, k)];
            }
        }
        let (e_spring, spring_torque) = self.spring_at(an.torso.u, an.thigh.u);
        grad_v[QB] -= spring_torque;
        grad_v[QT] += spring_torque;
        Terms {
            mass,
            h,
            grad_v,
            e_kin: 0.5 * qd.dot(&(mass * qd)),
            e_grav,
            e_spring,
            spring_torque,
        }
    }

    /// The balance spring's energy (J) and its torque on the thigh about the hip (N·m,
    /// counter-clockwise, −∂V/∂θ_thigh = +∂V/∂θ_torso), from the unit vectors of the torso axis
    /// `ut` and of the thigh `ub`.
    ///
    /// With the belt anchor's direction u_a (`ut` turned by α), the relative angle β =
    /// hip_angle − α satisfies sin β = u_b × u_a and cos β = −u_a·u_b, and the anchor distance is
    /// L = |a u_a − r u_b|, L² = a² + r² + 2 a r cos β. Then V(L) gives the torque
    /// −∂V/∂θ_thigh = −T ∂L/∂β = T a r sin β / L.
    #[inline(always)]
    fn spring_at(&self, ut: Vector2<f64>, ub: Vector2<f64>) -> (f64, f64) {
        let sp = &self.spring;
        let ua = match &sp.anchor {
            Some(rot) => rot.apply(ut),
            None => ut,
        };
        let (sin_b, cos_b) = (ub.x * ua.y - ub.y * ua.x, -(ua.x * ub.x + ua.y * ub.y));
        if sp.zero_free_length {
            // V = ½ k L² = ½ k (a² + r²) + k a r cos β: T / L = k.
            return (sp.half_k_a2_r2 + sp.kar * cos_b, sp.kar * sin_b);
        }
        let p = &self.params;
        let d = ua * p.spring_a - ub * p.spring_r;
        let len = d.norm();
        let x = len - p.spring_free_length;
        let (k, f0) = (self.k_spring, p.spring_preload);
        let tension = f0 + k * x;
        if tension > 0.0 && len > 0.0 {
            let torque = tension * p.spring_a * p.spring_r * sin_b / len;
            (f0 * x + 0.5 * k * x * x, torque)
        } else if tension > 0.0 {
            // The anchors coincide (only with a = r and the thigh along the anchor's ray): the
            // force has no direction, and the torque's limit is zero.
            (f0 * x + 0.5 * k * x * x, 0.0)
        } else {
            // Slack: the energy where the tension reached zero, x = −F0/k (k > 0 here, or
            // F0 = k = 0 and V = 0 throughout).
            (if k > 0.0 { -0.5 * f0 * f0 / k } else { 0.0 }, 0.0)
        }
    }

    /// The generalized forces of the inputs (crank torque `tau_crank` between hip belt and
    /// crank, stability torque `tau_stab` from the ground on the torso, N·m) and of the joint
    /// damping, with their powers (input, dissipated) in W.
    fn joint_forces(
        &self,
        qd: &Coords,
        cl: &Closure,
        tau_crank: f64,
        tau_stab: f64,
    ) -> (Coords, f64, f64) {
        let p = &self.params;
        let mut gf = Coords::zeros();
        gf[QT] += tau_stab - tau_crank;
        gf[QB] += tau_crank;
        gf[QP] += tau_crank;
        let w_hip = qd[QB] - qd[QT];
        let knee_rate = -cl.dpsi * qd[QP];
        gf[QB] -= p.d_hip * w_hip;
        gf[QT] += p.d_hip * w_hip;
        // Q = −d κ̇ ∂κ/∂q with ∂κ/∂φ = −ψ′.
        gf[QP] += p.d_knee * knee_rate * cl.dpsi;
        let w_crank_rel_torso = qd[QB] + qd[QP] - qd[QT];
        let p_in = tau_crank * w_crank_rel_torso + tau_stab * qd[QT];
        let p_diss = p.d_hip * w_hip * w_hip + p.d_knee * knee_rate * knee_rate;
        (gf, p_in, p_diss)
    }

    /// The heel, toe and contralateral sole at time `t`, each with its velocity (the
    /// contralateral sole's includes its prescribed extension), and that extension's velocity.
    fn contact_points(
        &self,
        q: &Coords,
        qd: &Coords,
        t: f64,
        an: &Angles,
    ) -> ([(Pt, Vector2<f64>); 3], Vector2<f64>) {
        let hip = Pt::hip(q);
        let knee = hip.add(self.params.l_thigh, &an.thigh, &Rot::ID, qd);
        let (l_contra, dl_contra) = self.contra_length(t);
        // Velocity of the contralateral sole from its prescribed extension, along −torso axis.
        let v_ext = Rot::HALF.apply(an.torso.u) * dl_contra;
        let r = &self.rots;
        let with_velocity = |pt: Pt, v_extra: Vector2<f64>| {
            let v = pt.velocity(qd) + v_extra;
            (pt, v)
        };
        let z = Vector2::zeros();
        let points = [
            with_velocity(knee.add(self.heel.len, &an.shank, &r.heel, qd), z),
            with_velocity(knee.add(self.toe.len, &an.shank, &r.toe, qd), z),
            with_velocity(hip.add(l_contra, &an.torso, &Rot::HALF, qd), v_ext),
        ];
        (points, v_ext)
    }

    /// The contact forces at the heel, toe and contralateral foot at time `t`, their
    /// generalized force, and the power (W) the prescribed extension of the contralateral leg
    /// puts in through its contact force.
    fn contact_forces(
        &self,
        q: &Coords,
        qd: &Coords,
        t: f64,
        an: &Angles,
    ) -> ([ContactForce; 3], Coords, f64) {
        let p = &self.params;
        let r = &self.rots;
        let mut gf = Coords::zeros();
        // The points of contact_points, each built (Jacobian, velocity) only when it is below
        // the floor: above it the force is zero.
        let hip = Pt::hip(q);
        let knee = hip.add(p.l_thigh, &an.thigh, &Rot::ID, qd);
        let (l_contra, dl_contra) = self.contra_length(t);
        let v_ext = Rot::HALF.apply(an.torso.u) * dl_contra;
        let z = Vector2::zeros();
        let points = [
            (&knee, self.heel.len, &an.shank, &r.heel, z),
            (&knee, self.toe.len, &an.shank, &r.toe, z),
            (&hip, l_contra, &an.torso, &Rot::HALF, v_ext),
        ];
        let forces = points.map(|(base, len, ang, off, v_extra)| {
            if !(base.height_of(len, ang, off) < 0.0) {
                return ContactForce::default();
            }
            let pt = base.add(len, ang, off, qd);
            let v = pt.velocity(qd) + v_extra;
            let f = p.contact.force(pt.p.y, v.x, v.y);
            if f.normal != 0.0 || f.tangential != 0.0 {
                gf += pt.j.transpose() * Vector2::new(f.tangential, f.normal);
            }
            f
        });
        let contra = &forces[2];
        // The leg pushes its sole into the floor with −F while extending at v_ext: it does the
        // work −F·v_ext on the model (the contact's dissipation uses the sole's total velocity).
        let p_ext = -(contra.tangential * v_ext.x + contra.normal * v_ext.y);
        (forces, gf, p_ext)
    }

    /// The event indicators of the contact law at (q, q̇) and time `t`, where its force switches
    /// from one formula to another, for the heel, toe and contralateral sole in this order:
    /// - `[0..3]`: the height y of each point, whose zero crossing is a contact onset or a
    ///   lift-off (the force is zero above the floor and the IMPACT law below it);
    /// - `[3..6]`: the unclamped normal force k δ^e + STEP(δ, 0, 0, depth, c_max)·δ̇ while the
    ///   point is below the floor, and its height y above it (so the function is continuous at
    ///   the onset, where both are zero): it crosses zero where the clamp at zero takes over
    ///   (the floor would pull) or lets go.
    ///
    /// The friction law is smooth (STEP functions through zero slip), so stick and slip are no
    /// switches.
    pub fn contact_switches(
        &self,
        q: &Coords,
        qd: &Coords,
        t: f64,
    ) -> Result<[f64; 6], ModelError> {
        Self::check_coords(q)?;
        let cl = self.fourbar.solve(q[QP]);
        let an = self.angles(q, &cl);
        let (points, _) = self.contact_points(q, qd, t, &an);
        let mut z = [0.0; 6];
        for (k, (pt, v)) in points.iter().enumerate() {
            let y = pt.p.y;
            z[k] = y;
            z[3 + k] = self.params.contact.unclamped_normal(y, v.y).unwrap_or(y);
        }
        Ok(z)
    }

    /// Everything at (q, q̇) and time `t` (s) with crank torque `tau_crank` and stability torque
    /// `tau_stab` (N·m): the forward dynamics by Cholesky, the contact forces, energies and
    /// powers. No heap allocation.
    pub fn evaluate(
        &self,
        q: &Coords,
        qd: &Coords,
        t: f64,
        tau_crank: f64,
        tau_stab: f64,
    ) -> Result<Eval, ModelError> {
        self.evaluate_with(q, qd, t, tau_crank, tau_stab)
    }

    /// What the right-hand side needs of [`KneeExo4Bar::evaluate`], the accelerations and
    /// powers, from its position part and its velocity part (dynamics/split.rs): the same
    /// quantities to rounding, without the energies and outputs.
    pub fn evaluate_rhs(
        &self,
        q: &Coords,
        qd: &Coords,
        t: f64,
        tau_crank: f64,
        tau_stab: f64,
    ) -> Result<Accel, ModelError> {
        self.accelerations(&self.position_part(q, t)?, qd, tau_crank, tau_stab)
    }

    #[inline(always)]
    fn evaluate_with(
        &self,
        q: &Coords,
        qd: &Coords,
        t: f64,
        tau_crank: f64,
        tau_stab: f64,
    ) -> Result<Eval, ModelError> {
        Self::check_coords(q)?;
        if qd.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::NonFinite { what: "velocities" });
        }
        let cl = self.fourbar.solve(q[QP]);
        if !(cl.dpsi.is_finite() && cl.ddpsi.is_finite() && cl.ddchi.is_finite()) {
            return Err(ModelError::NonFinite {
                what: "four-bar closure",
            });
        }
        let an = self.angles(q, &cl);
        let terms = self.terms_at(q, qd, &an);
        let (gj, p_in, p_damp) = self.joint_forces(qd, &cl, tau_crank, tau_stab);
        let ([heel, toe, contra], gc, p_ext) = self.contact_forces(q, qd, t, &an);
        let rhs = gj + gc - terms.h - terms.grad_v;
        let chol = Cholesky::new(terms.mass).ok_or(ModelError::MassMatrixNotPositiveDefinite)?;
        let qdd = chol.solve(&rhs);
        if qdd.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::NonFinite {
                what: "accelerations",
            });
        }
        Ok(Eval {
            qdd,
            closure: cl,
            mass: terms.mass,
            heel,
            toe,
            contra,
            e_kin: terms.e_kin,
            e_pot: terms.e_grav + terms.e_spring + heel.energy + toe.energy + contra.energy,
            p_in: p_in + p_ext,
            p_diss: p_damp + heel.dissipation + toe.dissipation + contra.dissipation,
            knee: self.knee_of_psi(cl.psi),
            hip: q[QB] - q[QT],
            w_crank: an.crank.rate(qd),
            w_shank: an.shank.rate(qd),
            spring_torque: terms.spring_torque,
            residual: rhs,
        })
    }

    /// Generalized contact force at rest (q̇ = 0, t = 0) and the contact energy, for tests: the
    /// force must be −∂V_contact/∂q.
    pub fn contact_at_rest(&self, q: &Coords) -> (Coords, f64) {
        let cl = self.fourbar.solve(q[QP]);
        let an = self.angles(q, &cl);
        let (f, gf, _) = self.contact_forces(q, &Coords::zeros(), 0.0, &an);
        (gf, f.iter().map(|c| c.energy).sum())
    }

    /// The mass matrix alone (for tests and tools).
    pub fn mass_matrix(&self, q: &Coords) -> MassMatrix {
        self.evaluate(q, &Coords::zeros(), 0.0, 0.0, 0.0)
            .map(|e| e.mass)
            .unwrap_or_else(|_| MassMatrix::from_element(f64::NAN))
    }

    /// Centre of mass (m) and absolute angle (rad) of each body (torso, thigh, crank, coupler,
    /// shank), from the positions alone: tests differentiate them numerically to check the
    /// mass matrix independently of the Jacobians.
    pub fn body_positions(&self, q: &Coords) -> [(Vector2<f64>, f64); 5] {
        let cl = self.fourbar.solve(q[QP]);
        let an = self.angles(q, &cl);
        let z = Coords::zeros();
        let hip = Pt::hip(q);
        let knee = hip.add(self.params.l_thigh, &an.thigh, &Rot::ID, &z);
        let tip = hip.add(self.params.l_crank, &an.crank, &Rot::ID, &z);
        let r = &self.rots;
        let c = |b: &Body, base: Pt, a: &Ang, rot: &Rot| (base.add(b.com_len, a, rot, &z).p, a.a);
        [
            c(&self.torso, hip, &an.torso, &r.torso),
            c(&self.thigh, hip, &an.thigh, &r.thigh),
            c(&self.crank, hip, &an.crank, &r.crank),
            c(&self.coupler, tip, &an.coupler, &r.coupler),
            c(&self.shank, knee, &an.shank, &r.shank),
        ]
    }

    /// Masses and inertias of the five bodies (torso, thigh, crank, coupler, shank).
    pub fn bodies(&self) -> [Body; 5] {
        [self.torso, self.thigh, self.crank, self.coupler, self.shank]
    }
}
