//! Double support of PassiveExo5: both ankles on the floor (docs/WALKING.md §9).
//!
//! # Setting
//! After a heel strike where both feet stay down and the leg exchange, the new stance ankle A1 is
//! the hinge at the origin of the single-support coordinates q = (φ1..φ5, ξ1..ξ5) of
//! docs/MODEL.md §1.1, and the rear (old stance) ankle is the new A5, held on the floor at its
//! strike position, the *anchor* (x_r, 0) relative to A1, until its vertical ground force falls
//! to zero. The coordinates stay the ten of single support; the rear ankle adds two constraint
//! rows.
//!
//! # Equations
//! With A5(q) = Σ_{i=1..4} L_i e_i (L_i = 2 l_part[i] + ξ_i, e_i = (cos θ_i, sin θ_i), θ linear
//! in φ) and e_i⊥ = (−sin θ_i, cos θ_i):
//!
//! ```text
//! J5 = ∂A5/∂q (2×10):  ∂A5/∂φ_k = Σ_i THETA_OF_PHI[i][k] L_i e_i⊥,  ∂A5/∂ξ_i = e_i (i ≤ 4),
//!                      the φ5 and ξ5 columns zero;
//! J̇5 q̇ = Σ_{i=1..4} (2 ξ̇_i θ̇_i e_i⊥ − L_i θ̇_i² e_i);
//!
//! M q̈ + h + ∂V/∂q = Q + J5ᵀ λ,
//! J5 q̈ = −J̇5 q̇ − 2α (J5 q̇) − β² (A5(q) − anchor)          (Baumgarte)
//! ```
//! with Q = (τ − d φ̇, F − b ξ̇) and λ (N, x and y) the floor's force on the rear ankle.
//!
//! # Solution: a Schur complement
//! With the free accelerations a = M⁻¹ (Q − h − ∂V/∂q) and Y = M⁻¹ J5ᵀ (10×2):
//!
//! ```text
//! S = J5 Y (2×2),   S λ = c − J5 a   (c the right-hand side of the constraint row),   q̈ = a + Y λ.
//! ```
//! M is factorized once (three right-hand sides), S by a 2×2 Cholesky. M comes from
//! [`PassiveExo5::terms`] and is factorized by nalgebra's fixed-size dense Cholesky: the tree
//! LᵀDL factorization of `dynamics` is private to that module, and a 10×10 Cholesky costs little
//! next to the rest. A 12×12 KKT solve would give the same numbers; the Schur form keeps the
//! positive definiteness of M and S visible (both Cholesky factorizations fail loudly) and needs
//! no pivoting. Fixed-size nalgebra types throughout, no allocation.
//!
//! # Stabilization
//! The constraint is imposed on the acceleration level; the Baumgarte terms make the position
//! and velocity errors e = A5 − anchor decay as ë + 2α ė + β² e = 0. [`Baumgarte::DEFAULT`] is
//! α = β = 20 s⁻¹: critically damped, so a position error e0 at rest decays as
//! e(t) = e0 (1 + βt) e^(−βt) (time constant 50 ms; a unit test checks the decay to 1e-6 of
//! e0). [`Baumgarte::OFF`] is the plain index-1 form; the drift either leaves over 0.2 s is in
//! docs/WALKING.md §9. On a consistent state (A5 = anchor, J5 q̇ = 0) the terms vanish,
//! so the solution there does not depend on α, β.
//!
//! # Energy
//! dE/dt = q̇ᵀ(Q + J5ᵀ λ) = P_in − P_diss + λ·(J5 q̇): while the constraint holds (J5 q̇ = 0)
//! λ does no work ([`DoubleSupport::constraint_power`]), and E_total − E_0 = W_in − W_diss as in
//! single support.
//!
//! # Lift-off
//! The rear foot may leave when the floor would have to pull (λ_y ≤ 0) and the ankle moves up.
//! While the constraint holds the ankle's velocity is zero, so the event is λ_y crossing zero
//! from above ([`LiftOff`]).

use nalgebra::{Cholesky, Matrix2, SMatrix, SVector, Vector2};

use super::dynamics::{Coords, PassiveExo5, Terms, NL, NQ, THETA_OF_PHI};
use super::{State, NX};
use crate::error::ModelError;
use crate::ode::OdeSystem;

/// The Jacobian of the rear ankle A5 with respect to q (2×10).
pub type AnkleJacobian = SMatrix<f64, 2, NQ>;

/// Baumgarte stabilization constants of the constraint row
/// J5 q̈ = −J̇5 q̇ − 2α (J5 q̇) − β² (A5 − anchor).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Baumgarte {
    /// Velocity gain α (1/s).
    pub alpha: f64,
    /// Position gain β (1/s); the term is β² times the position error.
    pub beta: f64,
}

impl Baumgarte {
    /// α = β = 20 s⁻¹: the constraint errors decay critically damped with time constant 50 ms.
    pub const DEFAULT: Baumgarte = Baumgarte {
        alpha: 20.0,
        beta: 20.0,
    };
    /// No stabilization: the plain index-1 form J5 q̈ = −J̇5 q̇.
    pub const OFF: Baumgarte = Baumgarte {
        alpha: 0.0,
        beta: 0.0,
    };
}

impl Default for Baumgarte {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Position, Jacobian and velocity-product acceleration of the rear ankle A5.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnkleKinematics {
    /// A5(q) relative to A1 (m).
    pub a5: Vector2<f64>,
    /// J5 = ∂A5/∂q.
    pub jac: AnkleJacobian,
    /// J5 q̇ (m/s), the ankle's velocity.
    pub v5: Vector2<f64>,
    /// J̇5 q̇ (m/s²), the ankle's acceleration at q̈ = 0.
    pub jdot_qd: Vector2<f64>,
}

/// A5(q), J5(q), J5 q̇ and J̇5 q̇ in closed form (module docs).
pub fn ankle_kinematics(model: &PassiveExo5, q: &Coords, qd: &Coords) -> AnkleKinematics {
    let th = PassiveExo5::link_angles(q);
    let l = &model.params().l_part;
    let mut a5 = Vector2::zeros();
    let mut jac = AnkleJacobian::zeros();
    let mut jdot_qd = Vector2::zeros();
    for i in 0..4 {
        let (s, c) = th[i].sin_cos();
        let e = Vector2::new(c, s);
        let n = Vector2::new(-s, c);
        let len = 2.0 * l[i] + q[NL + i];
        let mut om = 0.0;
        for k in 0..NL {
            if THETA_OF_PHI[i][k] != 0.0 {
                jac[(0, k)] += len * n.x;
                jac[(1, k)] += len * n.y;
                om += qd[k];
            }
        }
        jac[(0, NL + i)] = e.x;
        jac[(1, NL + i)] = e.y;
        a5 += e * len;
        jdot_qd += n * (2.0 * qd[NL + i] * om) - e * (len * om * om);
    }
    AnkleKinematics {
        a5,
        jac,
        v5: jac * qd,
        jdot_qd,
    }
}

/// The solution of the double-support equations at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DoubleSupport {
    /// q̈ (rad/s², m/s²).
    pub qdd: Coords,
    /// The floor's force on the rear ankle (N): λ_x forward, λ_y up.
    pub lambda: Vector2<f64>,
    /// The rear ankle's kinematics at the state.
    pub ankle: AnkleKinematics,
    /// A5 − anchor (m): zero while the constraint holds.
    pub position_error: Vector2<f64>,
    /// M, h, ∂V/∂q and the energies at the state.
    pub terms: Terms,
}

impl DoubleSupport {
    /// λ·(J5 q̇) (W): the power of the ground force on the rear ankle, zero while J5 q̇ = 0.
    pub fn constraint_power(&self) -> f64 {
        self.lambda.dot(&self.ankle.v5)
    }

    /// The lift-off indicator of the rear foot.
    pub fn lift_off(&self) -> LiftOff {
        LiftOff {
            lambda_y: self.lambda.y,
            ankle_vy: self.ankle.v5.y,
        }
    }
}

/// What decides whether the rear foot leaves the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiftOff {
    /// The floor's vertical force on the rear ankle (N): the event function, positive while the
    /// floor pushes; lift-off is its crossing of zero from above.
    pub lambda_y: f64,
    /// The rear ankle's vertical velocity (m/s): zero (to the drift) while the constraint holds.
    pub ankle_vy: f64,
}

impl LiftOff {
    /// The event function: λ_y (N).
    pub fn indicator(&self) -> f64 {
        self.lambda_y
    }

    /// The strict test λ_y ≤ 0 and the ankle moving up. With the constraint held the velocity
    /// is zero, so this is false throughout double support; it is the consistency test of a
    /// single-support state right after lift-off, not the event.
    pub fn strict(&self) -> bool {
        self.lambda_y <= 0.0 && self.ankle_vy > 0.0
    }

    /// Whether the floor no longer pushes (λ_y ≤ 0): the event has occurred.
    pub fn floor_stops_pushing(&self) -> bool {
        self.lambda_y <= 0.0
    }
}

/// Power balance of a double-support state: dE/dt = p_in − p_diss + p_contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerBalance {
    /// Σ τ φ̇ + F ξ̇ (W).
    pub p_in: f64,
    /// Σ d φ̇² + b ξ̇² (W).
    pub p_diss: f64,
    /// λ·(J5 q̇) (W), zero while the constraint holds.
    pub p_contact: f64,
}

impl PowerBalance {
    /// q̇ᵀ (Q + J5ᵀ λ) (W): what dE/dt is.
    pub fn total(&self) -> f64 {
        self.p_in - self.p_diss + self.p_contact
    }
}

fn check_finite(v: &[f64], what: &'static str) -> Result<(), ModelError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ModelError::NonFinite { what })
    }
}

/// The double-support dynamics at (q, q̇) for hinge torques τ (N·m), axial forces F (N), the rear
/// ankle's anchor (m, relative to A1) and the stabilization `stab`: q̈ and λ together
/// (module docs). J5 has rank 2 at every valid state (its ξ columns are the link directions
/// e_1..e_4, the φ columns normal to them), so S = J5 M⁻¹ J5ᵀ is positive definite; should its
/// Cholesky factorization fail in floating point, the result is `ModelError::NonFinite` for the
/// rear-ankle force. No allocation.
pub fn solve(
    model: &PassiveExo5,
    q: &Coords,
    qd: &Coords,
    tau: &[f64; NL],
    force: &[f64; NL],
    anchor: &Vector2<f64>,
    stab: Baumgarte,
) -> Result<DoubleSupport, ModelError> {
    PassiveExo5::check_coords(q)?;
    check_finite(qd.as_slice(), "velocities")?;
    check_finite(tau, "hinge torques")?;
    check_finite(force, "link forces")?;
    check_finite(anchor.as_slice(), "rear-ankle anchor")?;
    let terms = model.terms(q, qd);
    let chol = Cholesky::new(terms.mass).ok_or(ModelError::MassMatrixNotPositiveDefinite)?;
    let ankle = ankle_kinematics(model, q, qd);
    let b = model.generalized_forces(qd, tau, force) - terms.h - terms.grad_v;
    let a = chol.solve(&b);
    let y = chol.solve(&ankle.jac.transpose());
    let s: Matrix2<f64> = ankle.jac * y;
    let s = 0.5 * (s + s.transpose());
    let position_error = ankle.a5 - anchor;
    let c =
        -ankle.jdot_qd - ankle.v5 * (2.0 * stab.alpha) - position_error * (stab.beta * stab.beta);
    let sc = Cholesky::new(s).ok_or(ModelError::NonFinite {
        what: "rear-ankle force (J5 M^-1 J5^T is singular)",
    })?;
    let lambda = sc.solve(&(c - ankle.jac * a));
    let qdd = a + y * lambda;
    check_finite(qdd.as_slice(), "accelerations")?;
    Ok(DoubleSupport {
        qdd,
        lambda,
        ankle,
        position_error,
        terms,
    })
}

/// The power balance of the state solved in `ds` for the inputs τ, F and velocities q̇.
pub fn power_balance(
    model: &PassiveExo5,
    qd: &Coords,
    tau: &[f64; NL],
    force: &[f64; NL],
    ds: &DoubleSupport,
) -> PowerBalance {
    let mut v = [0.0; NQ];
    v.copy_from_slice(qd.as_slice());
    let (p_in, p_diss) = model.powers(&v, tau, force);
    PowerBalance {
        p_in,
        p_diss,
        p_contact: ds.constraint_power(),
    }
}

/// The right-hand side of the integrated state in double support, in the layout of
/// [`PassiveExo5::state_derivative`]: x = (φ, ξ, φ̇, ξ̇, W_in, W_diss, W_human_pos, W_human_neg,
/// J_tau2), dx = (φ̇, ξ̇, φ̈, ξ̈, P_in, P_diss, the effort rates of
/// [`PassiveExo5::effort_rates`]), with q̈ the constrained accelerations of [`solve`]. A walking
/// model switches between this and the single-support right-hand side by a discrete mode. Returns
/// the solution (λ for the lift-off event). No allocation.
pub fn state_derivative(
    model: &PassiveExo5,
    x: &State,
    tau: &[f64; NL],
    force: &[f64; NL],
    anchor: &Vector2<f64>,
    stab: Baumgarte,
    dx: &mut State,
) -> Result<DoubleSupport, ModelError> {
    let q: Coords = x.fixed_rows::<NQ>(0).into_owned();
    let qd: Coords = x.fixed_rows::<NQ>(NQ).into_owned();
    let ds = solve(model, &q, &qd, tau, force, anchor, stab)?;
    let mut v = [0.0; NQ];
    v.copy_from_slice(qd.as_slice());
    let (p_in, p_diss) = model.powers(&v, tau, force);
    let effort = PassiveExo5::effort_rates(&v, tau);
    dx.fixed_rows_mut::<NQ>(0).copy_from(&qd);
    dx.fixed_rows_mut::<NQ>(NQ).copy_from(&ds.qdd);
    dx[2 * NQ] = p_in;
    dx[2 * NQ + 1] = p_diss;
    dx[2 * NQ + 2] = effort[0];
    dx[2 * NQ + 3] = effort[1];
    dx[2 * NQ + 4] = effort[2];
    Ok(ds)
}

/// The total energy T + V (J) of a state (V with y = 0 at the stance ankle A1, as in single
/// support: the rear ankle is fixed, so the same V holds).
pub fn total_energy(model: &PassiveExo5, q: &Coords, qd: &Coords) -> f64 {
    let t = model.terms(q, qd);
    t.e_kin + t.e_pot
}

/// A velocity in the null space of J5 at q: q̇ − J5ᵀ (J5 J5ᵀ)⁻¹ J5 q̇, the Euclidean projection
/// (a consistent initial velocity for a double-support phase). None if J5 has rank < 2.
pub fn project_velocity(model: &PassiveExo5, q: &Coords, qd: &Coords) -> Option<Coords> {
    let k = ankle_kinematics(model, q, qd);
    let jjt: Matrix2<f64> = k.jac * k.jac.transpose();
    let w = Cholesky::new(jjt)?.solve(&k.v5);
    Some(qd - k.jac.transpose() * w)
}

/// Static equilibrium in double support: the configuration q (10) and the rear-ankle force λ (N)
/// with ∂V/∂q(q) = (τ, F) + J5(q)ᵀ λ and A5(q) = anchor, at rest (q̇ = 0, so h = 0 and the
/// damping is idle), by Newton's method from `q_guess` (a posture with both ankles near the
/// floor) and λ = 0.
///
/// Twelve equations in twelve unknowns: the closed chain of the two legs and the floor has
/// eight coordinates, and given τ, F its equilibrium is isolated where the Jacobian below is
/// regular. The Jacobian is [H(q, λ), −J5ᵀ; J5, 0], with H = ∂(∂V/∂q − J5ᵀ λ)/∂q by central
/// differences (step 1e-6 in every coordinate; its error is about 1e-10 relative, so Newton
/// still converges to the residual bound). Converged when the force residual is below 1e-10
/// of the body's weight and the position residual below 1e-13 m; 30 iterations at most.
pub fn static_equilibrium(
    model: &PassiveExo5,
    q_guess: &Coords,
    anchor: &Vector2<f64>,
    tau: &[f64; NL],
    force: &[f64; NL],
) -> Result<(Coords, Vector2<f64>), ModelError> {
    const N: usize = NQ + 2;
    const ITER: u32 = 30;
    let zero = Coords::zeros();
    let weight = 2.0 * model.part_mass().iter().sum::<f64>() * model.params().g;
    let q_in = model.generalized_forces(&zero, tau, force);
    let force_res = |q: &Coords, lambda: &Vector2<f64>| -> Coords {
        let t = model.terms(q, &zero);
        let k = ankle_kinematics(model, q, &zero);
        t.grad_v - q_in - k.jac.transpose() * lambda
    };
    let mut q = *q_guess;
    let mut lambda = Vector2::zeros();
    let mut residual = f64::INFINITY;
    for _ in 0..ITER {
        PassiveExo5::check_coords(&q)?;
        let k = ankle_kinematics(model, &q, &zero);
        let rf = force_res(&q, &lambda);
        let rp = k.a5 - anchor;
        residual = rf.abs().max();
        if residual <= 1e-10 * weight.max(1.0) && rp.abs().max() <= 1e-13 {
            return Ok((q, lambda));
        }
        let mut jac = SMatrix::<f64, N, N>::zeros();
        const H: f64 = 1e-6;
        for c in 0..NQ {
            let mut qp = q;
            let mut qm = q;
            qp[c] += H;
            qm[c] -= H;
            let col = (force_res(&qp, &lambda) - force_res(&qm, &lambda)) / (2.0 * H);
            jac.fixed_view_mut::<NQ, 1>(0, c).copy_from(&col);
        }
        jac.fixed_view_mut::<NQ, 2>(0, NQ)
            .copy_from(&(-k.jac.transpose()));
        jac.fixed_view_mut::<2, NQ>(NQ, 0).copy_from(&k.jac);
        let mut r = SVector::<f64, N>::zeros();
        r.fixed_rows_mut::<NQ>(0).copy_from(&rf);
        r.fixed_rows_mut::<2>(NQ).copy_from(&rp);
        let step = jac.lu().solve(&r).ok_or(ModelError::NoConvergence {
            what: "double-support static equilibrium (singular Jacobian)",
            iterations: ITER,
            residual,
        })?;
        for c in 0..NQ {
            q[c] -= step[c];
        }
        lambda -= step.fixed_rows::<2>(NQ);
    }
    Err(ModelError::NoConvergence {
        what: "double-support static equilibrium",
        iterations: ITER,
        residual,
    })
}

/// The double-support system for an integrator: constant inputs, anchor and stabilization.
#[derive(Debug, Clone)]
pub struct DoubleSupportSystem {
    /// The model (the relabelled one after a strike).
    pub model: PassiveExo5,
    /// Hinge torques τ (N·m).
    pub tau: [f64; NL],
    /// Axial link forces F (N).
    pub force: [f64; NL],
    /// The rear ankle's anchor relative to A1 (m).
    pub anchor: Vector2<f64>,
    /// The stabilization.
    pub stab: Baumgarte,
}

impl OdeSystem<NX> for DoubleSupportSystem {
    fn rhs(
        &mut self,
        _t: f64,
        x: &SVector<f64, NX>,
        dx: &mut SVector<f64, NX>,
    ) -> Result<(), ModelError> {
        state_derivative(
            &self.model,
            x,
            &self.tau,
            &self.force,
            &self.anchor,
            self.stab,
            dx,
        )
        .map(|_| ())
    }

    const POSITIONS: usize = NQ;
}

#[cfg(test)]
mod tests;
