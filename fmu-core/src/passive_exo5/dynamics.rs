//! Equations of motion of PassiveExo5 (MODEL.md §1).
//!
//! # Conventions
//! - Planar (sagittal) frame: x forward, y up, gravity `g` along −y. The stance ankle A1 is a hinge
//!   fixed at the origin (single support, weightless foot flat on the ground, no slip).
//! - Links: 1 stance shin (A1→A2), 2 stance thigh (A2→A3), 3 swing thigh (A3→A4), 4 swing shin
//!   (A4→A5), 5 torso (A3→A6).
//! - Generalized coordinates `q = (φ1..φ5, ξ1..ξ5)`: relative hinge angles in rad, counter-clockwise
//!   positive, and spring-section lengths in m. Absolute link directions from the +x axis:
//!   θ1 = φ1, θ2 = θ1 + φ2, θ3 = θ2 + π + φ3, θ4 = θ3 + φ4, θ5 = θ2 + φ5.
//! - Link i is a rigid part of length `l_part[i]`, a weightless spring section `ξi`, and another
//!   rigid part of length `l_part[i]`, on one line: L_i = 2 l_part[i] + ξi. Each rigid part is a
//!   uniform rod of mass `mass_factor·m[i]/2` whose centre is at its midpoint; its inertia about its
//!   end is `mass_factor·I_part[i]`, converted to the centre by the parallel-axis theorem.
//!
//! # Method
//! Each of the ten part centres has a position p(q) whose Jacobian `J = ∂p/∂q` (2×10) and
//! velocity-product acceleration `a_b = J̇ q̇` are built recursively along the chain. Then
//! `M = Σ m JᵀJ + I_c wᵀw` (w = ∂θ/∂q), `h = Σ m Jᵀ a_b` (the rotational part has constant w and
//! adds no velocity terms), and the gravity gradient is `Σ m g ∂y/∂q`. The forward dynamics solve
//! `M q̈ = Q − h − ∂V/∂q` by Cholesky. An independent sympy derivation of the same Lagrangian
//! (tests/python/passive_exo5_sympy.py) checks M, h and ∂V/∂q to 1e-9 relative.

use std::f64::consts::PI;

use nalgebra::{Cholesky, SMatrix, SVector, Vector2};

use crate::error::ModelError;

/// Number of generalized coordinates.
pub const NQ: usize = 10;
/// Number of links.
pub const NL: usize = 5;
/// Generalized coordinates or velocities `(φ1..φ5 [rad], ξ1..ξ5 [m])`.
pub type Coords = SVector<f64, NQ>;
/// The 10×10 mass matrix.
pub type MassMatrix = SMatrix<f64, NQ, NQ>;

/// `THETA_OF_PHI[a][k]` = ∂θ_a/∂φ_k (constant 0/1 matrix of the relative-angle convention).
pub const THETA_OF_PHI: [[f64; NL]; NL] = [
    [1.0, 0.0, 0.0, 0.0, 0.0],
    [1.0, 1.0, 0.0, 0.0, 0.0],
    [1.0, 1.0, 1.0, 0.0, 0.0],
    [1.0, 1.0, 1.0, 1.0, 0.0],
    [1.0, 1.0, 0.0, 0.0, 1.0],
];
/// Constant offsets of θ: link 3 points down from the hip when the legs are together.
pub const THETA_OFFSET: [f64; NL] = [0.0, 0.0, PI, PI, 0.0];
/// Parent link of each link (the link whose end is its first hinge); link 5 starts at the hip A3,
/// the end of link 2.
pub const PARENT: [Option<usize>; NL] = [None, Some(0), Some(1), Some(2), Some(1)];

/// The physical parameters of MODEL.md §1, with its defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Gravitational acceleration in m/s², acting along −y.
    pub g: f64,
    /// Factor on the human link masses and inertias (1): 1.5 means the exoskeleton adds 50 %.
    pub mass_factor: f64,
    /// Human link masses in kg (links 1..5), before `mass_factor`.
    pub m: [f64; NL],
    /// Length in m of each of the two rigid parts of a link (l_i1 = l_i2).
    pub l_part: [f64; NL],
    /// Inertia in kg·m² of one rigid part about its end, before `mass_factor`.
    pub i_part: [f64; NL],
    /// Free length in m of each link's compression spring (ξ_i*).
    pub xi_rest: [f64; NL],
    /// Link spring stiffness in N/m.
    pub k_link: [f64; NL],
    /// Link viscous damping in N·s/m.
    pub b_link: [f64; NL],
    /// Hinge torsion-spring stiffness in N·m/rad.
    pub c_hinge: [f64; NL],
    /// Hinge spring rest angle in rad.
    pub phi_rest: [f64; NL],
    /// Hinge viscous damping in N·m·s/rad.
    pub d_hinge: [f64; NL],
    /// Duration of the single-support phase in s (the seed's t_k). It sets the default stop time;
    /// the dynamics do not depend on it.
    pub t_step: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            g: 9.81,
            mass_factor: 1.5,
            m: [2.91, 8.93, 8.93, 2.91, 28.93],
            l_part: [0.15, 0.20, 0.20, 0.15, 0.30],
            i_part: [0.011, 0.060, 0.060, 0.011, 0.434],
            xi_rest: [0.085, 0.077, 0.077, 0.085, 0.171],
            k_link: [40000.0; NL],
            b_link: [0.0; NL],
            c_hinge: [50.0, 60.0, 30.0, 60.0, 30.0],
            phi_rest: [PI / 2.0, 0.0, 0.0, 0.0, 0.0],
            d_hinge: [0.0; NL],
            t_step: 0.36,
        }
    }
}

/// Hinge points A1..A6 and spring-section ends B_i, C_i, in m, in the ground frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Points {
    /// A1 (stance ankle, origin) .. A6 (top of the torso).
    pub a: [Vector2<f64>; 6],
    /// B_i = first hinge of link i + l_part[i]·e_i (bottom of the spring section).
    pub b: [Vector2<f64>; NL],
    /// C_i = B_i + ξ_i·e_i (top of the spring section).
    pub c: [Vector2<f64>; NL],
}

/// M(q), h(q, q̇) and ∂V/∂q at one state, plus the energies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Terms {
    /// Mass matrix in the generalized coordinates (kg·m², kg·m, kg blocks).
    pub mass: MassMatrix,
    /// Velocity-product terms h(q, q̇) (N·m and N rows).
    pub h: Coords,
    /// Gradient of the potential energy ∂V/∂q (gravity + hinge and link springs).
    pub grad_v: Coords,
    /// Kinetic energy in J.
    pub e_kin: f64,
    /// Potential energy in J (gravity, with y = 0 at the ankle, plus the springs).
    pub e_pot: f64,
}

/// PassiveExo5 with validated parameters and the derived part masses and centroidal inertias.
#[derive(Debug, Clone, PartialEq)]
pub struct PassiveExo5 {
    params: Params,
    /// Mass in kg of each rigid part of link i.
    part_mass: [f64; NL],
    /// Centroidal inertia in kg·m² of each rigid part of link i.
    part_inertia_c: [f64; NL],
}

impl Default for PassiveExo5 {
    fn default() -> Self {
        Self::new(Params::default()).expect("default parameters are valid")
    }
}

fn check_positive(name: &'static str, v: f64) -> Result<(), ModelError> {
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

fn check_non_negative(name: &'static str, v: f64) -> Result<(), ModelError> {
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

impl PassiveExo5 {
    /// Validates the parameters and derives the part masses and centroidal inertias.
    ///
    /// Refuses non-finite values, non-positive masses, lengths, free lengths and inertias,
    /// negative stiffness or damping, and an inertia about the part end smaller than that of a
    /// point mass at the part centre (which would make the centroidal inertia negative).
    pub fn new(params: Params) -> Result<Self, ModelError> {
        const M: [&str; NL] = ["m[1]", "m[2]", "m[3]", "m[4]", "m[5]"];
        const L: [&str; NL] = [
            "l_part[1]",
            "l_part[2]",
            "l_part[3]",
            "l_part[4]",
            "l_part[5]",
        ];
        const I: [&str; NL] = [
            "I_part[1]",
            "I_part[2]",
            "I_part[3]",
            "I_part[4]",
            "I_part[5]",
        ];
        const X: [&str; NL] = [
            "xi_rest[1]",
            "xi_rest[2]",
            "xi_rest[3]",
            "xi_rest[4]",
            "xi_rest[5]",
        ];
        const K: [&str; NL] = [
            "k_link[1]",
            "k_link[2]",
            "k_link[3]",
            "k_link[4]",
            "k_link[5]",
        ];
        const B: [&str; NL] = [
            "b_link[1]",
            "b_link[2]",
            "b_link[3]",
            "b_link[4]",
            "b_link[5]",
        ];
        const C: [&str; NL] = [
            "c_hinge[1]",
            "c_hinge[2]",
            "c_hinge[3]",
            "c_hinge[4]",
            "c_hinge[5]",
        ];
        const D: [&str; NL] = [
            "d_hinge[1]",
            "d_hinge[2]",
            "d_hinge[3]",
            "d_hinge[4]",
            "d_hinge[5]",
        ];
        const R: [&str; NL] = [
            "phi_rest[1]",
            "phi_rest[2]",
            "phi_rest[3]",
            "phi_rest[4]",
            "phi_rest[5]",
        ];
        let p = &params;
        check_non_negative("g", p.g)?;
        check_positive("mass_factor", p.mass_factor)?;
        check_positive("t_step", p.t_step)?;
        let mut part_mass = [0.0; NL];
        let mut part_inertia_c = [0.0; NL];
        for i in 0..NL {
            check_positive(M[i], p.m[i])?;
            check_positive(L[i], p.l_part[i])?;
            check_positive(I[i], p.i_part[i])?;
            check_positive(X[i], p.xi_rest[i])?;
            check_non_negative(K[i], p.k_link[i])?;
            check_non_negative(B[i], p.b_link[i])?;
            check_non_negative(C[i], p.c_hinge[i])?;
            check_non_negative(D[i], p.d_hinge[i])?;
            if !p.phi_rest[i].is_finite() {
                return Err(ModelError::InvalidParameter {
                    name: R[i],
                    value: p.phi_rest[i],
                    reason: "must be finite",
                });
            }
            part_mass[i] = p.mass_factor * p.m[i] / 2.0;
            let half = p.l_part[i] / 2.0;
            part_inertia_c[i] = p.mass_factor * p.i_part[i] - part_mass[i] * half * half;
            if !(part_inertia_c[i] > 0.0) {
                return Err(ModelError::InvalidParameter {
                    name: I[i],
                    value: p.i_part[i],
                    reason: "inertia about the part end must exceed (m/2)(l_part/2)^2, or the centroidal inertia is negative",
                });
            }
        }
        Ok(PassiveExo5 {
            params,
            part_mass,
            part_inertia_c,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Mass in kg of each of the two rigid parts of each link.
    pub fn part_mass(&self) -> &[f64; NL] {
        &self.part_mass
    }

    /// Centroidal inertia in kg·m² of each rigid part.
    pub fn part_inertia_c(&self) -> &[f64; NL] {
        &self.part_inertia_c
    }

    /// Absolute link directions θ in rad.
    pub fn link_angles(q: &Coords) -> [f64; NL] {
        let mut th = [0.0; NL];
        for (a, row) in THETA_OF_PHI.iter().enumerate() {
            let mut s = THETA_OFFSET[a];
            for k in 0..NL {
                s += row[k] * q[k];
            }
            th[a] = s;
        }
        th
    }

    /// Checks that every spring-section length is positive and every coordinate finite.
    pub fn check_coords(q: &Coords) -> Result<(), ModelError> {
        for i in 0..NQ {
            if !q[i].is_finite() {
                return Err(ModelError::NonFinite {
                    what: "generalized coordinates",
                });
            }
        }
        for i in 0..NL {
            if !(q[NL + i] > 0.0) {
                return Err(ModelError::NonPhysicalLength {
                    link: i + 1,
                    value: q[NL + i],
                });
            }
        }
        Ok(())
    }

    /// Hinge points and spring-section ends for drawing.
    pub fn points(&self, q: &Coords) -> Points {
        let th = Self::link_angles(q);
        let mut start = [Vector2::zeros(); NL];
        let mut end = [Vector2::zeros(); NL];
        let mut b = [Vector2::zeros(); NL];
        let mut c = [Vector2::zeros(); NL];
        for i in 0..NL {
            let s = match PARENT[i] {
                None => Vector2::zeros(),
                Some(p) => end[p],
            };
            let e = Vector2::new(th[i].cos(), th[i].sin());
            let l = self.params.l_part[i];
            start[i] = s;
            b[i] = s + e * l;
            c[i] = b[i] + e * q[NL + i];
            end[i] = c[i] + e * l;
        }
        Points {
            a: [start[0], start[1], start[2], start[3], end[3], end[4]],
            b,
            c,
        }
    }

    /// M(q), h(q, q̇), ∂V/∂q and the energies. No heap allocation.
    pub fn terms(&self, q: &Coords, qd: &Coords) -> Terms {
        let p = &self.params;
        let th = Self::link_angles(q);
        let mut omega = [0.0; NL];
        for a in 0..NL {
            let mut s = 0.0;
            for k in 0..NL {
                s += THETA_OF_PHI[a][k] * qd[k];
            }
            omega[a] = s;
        }
        let mut e = [Vector2::zeros(); NL];
        let mut n = [Vector2::zeros(); NL];
        for i in 0..NL {
            let (s, c) = th[i].sin_cos();
            e[i] = Vector2::new(c, s);
            n[i] = Vector2::new(-s, c);
        }
        // Position, Jacobian (2×10) and velocity-product acceleration of each link's first hinge.
        let mut s_pos = [Vector2::<f64>::zeros(); NL];
        let mut s_jac = [SMatrix::<f64, 2, NQ>::zeros(); NL];
        let mut s_acc = [Vector2::<f64>::zeros(); NL];
        let mut mass = MassMatrix::zeros();
        let mut h = Coords::zeros();
        let mut grad_v = Coords::zeros();
        let mut e_grav = 0.0;
        for i in 0..NL {
            if let Some(par) = PARENT[i] {
                let len = 2.0 * p.l_part[par] + q[NL + par];
                let mut jac = s_jac[par];
                add_link_columns(&mut jac, par, len, &e[par], &n[par], true);
                s_jac[i] = jac;
                s_pos[i] = s_pos[par] + e[par] * len;
                s_acc[i] = s_acc[par] + n[par] * (2.0 * qd[NL + par] * omega[par])
                    - e[par] * (len * omega[par] * omega[par]);
            }
            let l = p.l_part[i];
            let m = self.part_mass[i];
            for part in 0..2 {
                let beyond_spring = part == 1;
                let dist = if beyond_spring {
                    1.5 * l + q[NL + i]
                } else {
                    0.5 * l
                };
                let mut jac = s_jac[i];
                add_link_columns(&mut jac, i, dist, &e[i], &n[i], beyond_spring);
                let mut acc = s_acc[i] - e[i] * (dist * omega[i] * omega[i]);
                if beyond_spring {
                    acc += n[i] * (2.0 * qd[NL + i] * omega[i]);
                }
                let jt = jac.transpose();
                mass += jt * jac * m;
                h += jt * acc * m;
                for k in 0..NQ {
                    grad_v[k] += m * p.g * jac[(1, k)];
                }
                e_grav += m * p.g * (s_pos[i] + e[i] * dist).y;
            }
            // Rotational inertia of the two parts: ω_i = Σ_k THETA_OF_PHI[i][k] φ̇_k.
            let ic2 = 2.0 * self.part_inertia_c[i];
            for a in 0..NL {
                for b in 0..NL {
                    mass[(a, b)] += ic2 * THETA_OF_PHI[i][a] * THETA_OF_PHI[i][b];
                }
            }
        }
        let mut e_spring = 0.0;
        for i in 0..NL {
            let dphi = q[i] - p.phi_rest[i];
            let dxi = q[NL + i] - p.xi_rest[i];
            grad_v[i] += p.c_hinge[i] * dphi;
            grad_v[NL + i] += p.k_link[i] * dxi;
            e_spring += 0.5 * p.c_hinge[i] * dphi * dphi + 0.5 * p.k_link[i] * dxi * dxi;
        }
        let e_kin = 0.5 * qd.dot(&(mass * qd));
        Terms {
            mass,
            h,
            grad_v,
            e_kin,
            e_pot: e_grav + e_spring,
        }
    }

    /// Generalized forces Q = (τ − d φ̇, F − b ξ̇) for hinge torques τ (N·m) and axial link forces
    /// F (N, extending positive).
    pub fn generalized_forces(&self, qd: &Coords, tau: &[f64; NL], force: &[f64; NL]) -> Coords {
        let p = &self.params;
        let mut gf = Coords::zeros();
        for i in 0..NL {
            gf[i] = tau[i] - p.d_hinge[i] * qd[i];
            gf[NL + i] = force[i] - p.b_link[i] * qd[NL + i];
        }
        gf
    }

    /// Forward dynamics: q̈ = M⁻¹ (Q − h − ∂V/∂q), by Cholesky. Also returns the terms it used.
    pub fn accelerations(
        &self,
        q: &Coords,
        qd: &Coords,
        tau: &[f64; NL],
        force: &[f64; NL],
    ) -> Result<(Coords, Terms), ModelError> {
        Self::check_coords(q)?;
        let t = self.terms(q, qd);
        let rhs = self.generalized_forces(qd, tau, force) - t.h - t.grad_v;
        let chol = Cholesky::new(t.mass).ok_or(ModelError::MassMatrixNotPositiveDefinite)?;
        let qdd = chol.solve(&rhs);
        if qdd.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::NonFinite {
                what: "accelerations",
            });
        }
        Ok((qdd, t))
    }

    /// Input power Σ τ φ̇ + F ξ̇ and damping power Σ d φ̇² + b ξ̇², both in W.
    pub fn powers(&self, qd: &Coords, tau: &[f64; NL], force: &[f64; NL]) -> (f64, f64) {
        let p = &self.params;
        let mut p_in = 0.0;
        let mut p_diss = 0.0;
        for i in 0..NL {
            p_in += tau[i] * qd[i] + force[i] * qd[NL + i];
            p_diss += p.d_hinge[i] * qd[i] * qd[i] + p.b_link[i] * qd[NL + i] * qd[NL + i];
        }
        (p_in, p_diss)
    }

    /// Inverse dynamics: the hinge torques τ (N·m) that produce the angular accelerations `phi_dd`
    /// (rad/s²) at (q, q̇) with ξ̈ = 0, and the axial forces F (N) that would hold ξ̈ = 0. Where the
    /// link springs are passive (F = 0), ξ̈ = 0 is the quasi-static assumption of a feed-forward:
    /// the torques are the φ rows of M (φ̈, 0) + h + ∂V/∂q, plus the hinge damping d φ̇.
    pub fn inverse_dynamics(
        &self,
        q: &Coords,
        qd: &Coords,
        phi_dd: &[f64; NL],
    ) -> ([f64; NL], [f64; NL]) {
        let t = self.terms(q, qd);
        let mut qdd = Coords::zeros();
        for i in 0..NL {
            qdd[i] = phi_dd[i];
        }
        let need = t.mass * qdd + t.h + t.grad_v;
        let mut tau = [0.0; NL];
        let mut force = [0.0; NL];
        for i in 0..NL {
            tau[i] = need[i] + self.params.d_hinge[i] * qd[i];
            force[i] = need[NL + i] + self.params.b_link[i] * qd[NL + i];
        }
        (tau, force)
    }

    /// Static equilibrium of the link springs for given hinge angles φ (rad) and axial forces
    /// F (N): the ξ (m) with ∂V/∂ξ = F, by Newton's method from `xi_guess`.
    ///
    /// The Hessian ∂²V/∂ξ² is diag(k_link) exactly (the gravity gradient along a link does not
    /// depend on any ξ), so Newton converges in one iteration; the loop checks the residual anyway.
    /// Fails if a link spring has zero stiffness (no equilibrium) or the solution has ξ ≤ 0.
    pub fn static_equilibrium_xi(
        &self,
        phi: &[f64; NL],
        xi_guess: &[f64; NL],
        force: &[f64; NL],
    ) -> Result<[f64; NL], ModelError> {
        let mut q = Coords::zeros();
        for i in 0..NL {
            q[i] = phi[i];
            q[NL + i] = xi_guess[i];
            if !(self.params.k_link[i] > 0.0) {
                return Err(ModelError::InvalidParameter {
                    name: "k_link",
                    value: self.params.k_link[i],
                    reason: "a link spring without stiffness has no static equilibrium",
                });
            }
        }
        let zero = Coords::zeros();
        let mut residual = f64::INFINITY;
        for it in 0..20 {
            let g = self.terms(&q, &zero).grad_v;
            residual = 0.0;
            let mut scale: f64 = 0.0;
            for i in 0..NL {
                let r = g[NL + i] - force[i];
                residual = residual.max(r.abs());
                scale = scale
                    .max((self.params.k_link[i] * q[NL + i]).abs())
                    .max(force[i].abs());
                q[NL + i] -= r / self.params.k_link[i];
            }
            if residual <= 1e-12 * scale.max(1.0) && it > 0 {
                let mut xi = [0.0; NL];
                for i in 0..NL {
                    xi[i] = q[NL + i];
                }
                Self::check_coords(&q)?;
                return Ok(xi);
            }
        }
        Err(ModelError::NoConvergence {
            what: "static equilibrium of the link springs",
            iterations: 20,
            residual,
        })
    }
}

/// Adds to `jac` the columns of a point at distance `dist` along link `link`: ∂/∂φ_k =
/// THETA_OF_PHI[link][k]·dist·n and, if the point lies beyond the spring section, ∂/∂ξ_link = e.
fn add_link_columns(
    jac: &mut SMatrix<f64, 2, NQ>,
    link: usize,
    dist: f64,
    e: &Vector2<f64>,
    n: &Vector2<f64>,
    beyond_spring: bool,
) {
    for k in 0..NL {
        if THETA_OF_PHI[link][k] != 0.0 {
            jac[(0, k)] += dist * n.x;
            jac[(1, k)] += dist * n.y;
        }
    }
    if beyond_spring {
        jac[(0, NL + link)] += e.x;
        jac[(1, NL + link)] += e.y;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let m = PassiveExo5::default();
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
        // The stance shin compresses by about 19 mm (MODEL.md).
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
}
