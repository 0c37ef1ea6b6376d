//! Equations of motion of PassiveExo5 (docs/MODEL.md §1).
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
//!   rigid part of length `l_part[i]`, on one line: `L_i = 2 l_part[i] + ξi`. Each rigid part is a
//!   uniform rod of mass `mass_factor·m[i]/2` whose centre is at its midpoint; its inertia about its
//!   end is `mass_factor·I_part[i]`, converted to the centre by the parallel-axis theorem.
//!
//! # Method
//! One pass down and one pass up the kinematic tree, in closed form for the planar chain
//! ([`PassiveExo5::evaluate`], what the integrator calls):
//! - down (ankle to the tips): link directions e_i = (cos θ_i, sin θ_i), hinge points A_i, and the
//!   velocity-product acceleration `J̇ q̇` of every hinge and part centre;
//! - up (tips to the ankle): for the subtree of each hinge its mass, first moment G about A_i and
//!   polar moment J about A_i (rotational inertias included), and the resultant and moment of
//!   the velocity-product forces.
//!
//! The Jacobian columns are ∂p/∂φ_k = ẑ × (p − A_k) for every point p beyond hinge k and
//! ∂p/∂ξ_k = e_k for every point beyond spring k, so every entry of `M = Σ m JᵀJ + I_c wᵀw`, of
//! `h = Σ m Jᵀ (J̇ q̇)` and of the gravity gradient `Σ m g ∂y/∂q` is a dot or cross product of
//! those subtree sums: for example M_φkφl = J_l + (A_l − A_k)·G_l when link l lies beyond hinge k,
//! and 0 when neither lies beyond the other (the swing leg and the torso). No 2×10 Jacobian is
//! formed. `M q̈ = Q − h − ∂V/∂q` is then solved by the tree-structured LᵀDL factorization
//! (Featherstone, *Rigid Body Dynamics Algorithms*, §6.5), which keeps M's branch-induced
//! zeros: no fill-in, no square roots. An independent sympy derivation of the same Lagrangian
//! (tests/python/passive_exo5_sympy.py) checks M, h and ∂V/∂q to 1e-9 relative, and the unit tests
//! check them against a direct Jacobian implementation (`terms_reference`) to 1e-12.
//!
//! # Speed (measured in bench/results/callgrind.md)
//! - The five sines and cosines are computed together, branch-free (fdlibm's polynomials), so
//!   that they vectorize; within 2 ulp of libm's (a test checks it).
//! - The kinematics loops are unrolled per link (`unroll!`), the LᵀDL steps per dof (const
//!   generics), so the tree's tables fold away; fixed-size arrays throughout, no allocation.
//! - The hot path is compiled twice, for the x86-64 baseline and with AVX (three-operand
//!   instructions), chosen at run time; FMA stays off, so both give the same bits (a test checks
//!   it). `EXO_FMU_NO_AVX` in the environment forces the baseline.
//! - [`Workspace`] holds everything that depends on the state alone, so that the caller can solve
//!   again for other inputs without re-evaluating (the simulation's `RhsCache`).
//!
//! # Files
//! This file holds the parameters, the model and its closed-form kernel; `dynamics/workspace.rs`
//! the [`Workspace`] with the LᵀDL factorization and solve, `dynamics/simd.rs` the baseline and
//! AVX versions of the hot path and the choice between them, `dynamics/tests.rs` the unit tests.

use std::f64::consts::PI;

#[cfg(test)]
use nalgebra::Cholesky;
use nalgebra::{SMatrix, SVector, Vector2};

use crate::error::ModelError;

mod rhs;
pub(crate) mod simd;
mod workspace;

#[cfg(test)]
mod tests;

pub use rhs::RhsCache;
pub use workspace::Workspace;
use workspace::DOF_IS_LEAF;

/// Number of generalized coordinates.
pub const NQ: usize = 10;
/// Number of links.
pub const NL: usize = 5;
/// Generalized coordinates or velocities `(φ1..φ5 [rad], ξ1..ξ5 [m])`.
pub type Coords = SVector<f64, NQ>;

/// The entries of a coordinate vector as an array, without a copy.
#[inline(always)]
pub(crate) fn arr(v: &Coords) -> &[f64; NQ] {
    &v.data.0[0]
}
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

/// Ancestor links of each link, nearest first, and their number.
const LINK_ANC: [[usize; 3]; NL] = [[0, 0, 0], [0, 0, 0], [1, 0, 0], [2, 1, 0], [1, 0, 0]];
const LINK_DEPTH: [usize; NL] = [0, 1, 2, 3, 2];
/// Links without children (their subtree sums are their own terms: no zeros to add).
const LEAF: [bool; NL] = [false, false, false, true, true];

/// Repeats a block for each listed link with `$i` a constant, so that the tree's tables fold
/// away and the per-link values can live in registers.
macro_rules! unroll {
    ($i:ident in [$($n:literal),*] $body:block) => {
        $( { const $i: usize = $n; $body } )*
    };
}

/// The physical parameters of docs/MODEL.md §1, with its defaults.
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
            // The spring design of docs/ASSIST.md §1 (examples/src/spring_design.rs), rounded
            // to 5 N·m/rad and whole degrees; the torso spring does not help, so there is none.
            c_hinge: [100.0, 100.0, 15.0, 10.0, 0.0],
            phi_rest: [
                122f64.to_radians(),
                17f64.to_radians(),
                (-25f64).to_radians(),
                (-68f64).to_radians(),
                0.0,
            ],
            d_hinge: [0.0; NL],
        }
    }
}

/// Hinge points A1..A6 and spring-section ends B_i, C_i, in m, in the ground frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Points {
    /// A1 (stance ankle, origin) .. A6 (top of the torso).
    pub a: [Vector2<f64>; 6],
    /// B_i = first hinge of link i + `l_part[i]`·e_i (bottom of the spring section).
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
    /// l_part/2, 3 l_part/2 and 2 l_part (m): the part centres and the rigid length of a link.
    half_l: [f64; NL],
    three_half_l: [f64; NL],
    twice_l: [f64; NL],
    /// 2 I_c (kg·m²): both parts of a link turn with it.
    twice_ic: [f64; NL],
    /// Constant products of the parameters, so that the kernel does not form them per call:
    /// m_p (l/2)² + 2 I_c (kg·m²), m_p l/2 (kg·m), the mass of the subtree of hinge i (kg), the
    /// mass beyond spring i (kg), and g times it (N).
    j_const: [f64; NL],
    m_half_l: [f64; NL],
    sub_tot: [f64; NL],
    mu: [f64; NL],
    g_mu: [f64; NL],
    /// 1/μ_i: the pivot of a leaf link's slide is μ_i itself (nothing below it to eliminate).
    inv_mu: [f64; NL],
    /// Every hinge and link damping coefficient is zero (the default): the solves skip them.
    undamped: bool,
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
        let l = p.l_part;
        let mut sub_tot = [0.0; NL];
        for i in (0..NL).rev() {
            sub_tot[i] += 2.0 * part_mass[i];
            if let Some(par) = PARENT[i] {
                sub_tot[par] += sub_tot[i];
            }
        }
        let mu: [f64; NL] = std::array::from_fn(|i| sub_tot[i] - part_mass[i]);
        Ok(PassiveExo5 {
            j_const: std::array::from_fn(|i| {
                let sa = 0.5 * l[i];
                part_mass[i] * (sa * sa) + 2.0 * part_inertia_c[i]
            }),
            m_half_l: std::array::from_fn(|i| part_mass[i] * (0.5 * l[i])),
            sub_tot,
            mu,
            g_mu: mu.map(|m| p.g * m),
            inv_mu: mu.map(|m| 1.0 / m),
            undamped: p.d_hinge.iter().chain(&p.b_link).all(|&c| c == 0.0),
            params,
            part_mass,
            part_inertia_c,
            half_l: l.map(|l| 0.5 * l),
            three_half_l: l.map(|l| 1.5 * l),
            twice_l: l.map(|l| 2.0 * l),
            twice_ic: part_inertia_c.map(|i| 2.0 * i),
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

    /// M(q), h(q, q̇), ∂V/∂q and the energies from the 2×10 Jacobians of the ten part centres,
    /// built recursively along the chain: the direct (slow) implementation that the tests hold
    /// the closed-form kernel [`PassiveExo5::evaluate`] against.
    #[cfg(test)]
    pub(crate) fn terms_reference(&self, q: &Coords, qd: &Coords) -> Terms {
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

    /// M(q), h(q, q̇), ∂V/∂q and the energies, in the public order (φ1..φ5, ξ1..ξ5), from the
    /// closed-form kernel [`PassiveExo5::evaluate`]. No heap allocation.
    pub fn terms(&self, q: &Coords, qd: &Coords) -> Terms {
        let mut ws = Workspace::default();
        self.kernel(arr(q), arr(qd), &mut ws);
        ws.unfactored_terms(self, q, qd)
    }

    /// Forward dynamics: q̈ = M⁻¹ (Q − h − ∂V/∂q), by the LᵀDL factorization of M. Also returns
    /// the terms it used.
    pub fn accelerations(
        &self,
        q: &Coords,
        qd: &Coords,
        tau: &[f64; NL],
        force: &[f64; NL],
    ) -> Result<(Coords, Terms), ModelError> {
        Self::check_coords(q)?;
        let mut ws = Workspace::default();
        self.kernel(arr(q), arr(qd), &mut ws);
        let terms = ws.unfactored_terms(self, q, qd);
        ws.factor()?;
        let qdd = ws.accelerations(self, qd, tau, force)?;
        Ok((qdd, terms))
    }

    /// Evaluates everything that depends on the state (q, q̇) alone into `ws`: kinematics, M,
    /// h, ∂V/∂q and M's factorization. [`Workspace::accelerations`] then gives q̈ for any
    /// inputs at a cost of one solve. Checks the coordinates first ([`Self::check_coords`]).
    /// No heap allocation.
    pub fn evaluate(&self, q: &Coords, qd: &Coords, ws: &mut Workspace) -> Result<(), ModelError> {
        self.evaluate_arrays(arr(q), arr(qd), ws)
    }

    /// [`Self::evaluate`] on plain arrays (what the integrator's state vector holds, without a
    /// copy).
    #[inline]
    pub fn evaluate_arrays(
        &self,
        q: &[f64; NQ],
        qd: &[f64; NQ],
        ws: &mut Workspace,
    ) -> Result<(), ModelError> {
        // One test for the common case: every coordinate finite and every spring length
        // positive; the detailed checks only to name what is wrong.
        let mut xi_ok = true;
        for i in 0..NL {
            xi_ok &= q[NL + i] > 0.0;
        }
        if !(all_finite(q) & all_finite(qd) & xi_ok) {
            Self::check_coords(&Coords::from_column_slice(q))?;
            if qd.iter().any(|v| !v.is_finite()) {
                return Err(ModelError::NonFinite { what: "velocities" });
            }
        }
        simd::evaluate(self, q, qd, ws)
    }

    /// Updates `ws`, evaluated by [`Self::evaluate_arrays`] at the coordinates `q`, to the
    /// velocities `qd`: recomputes h(q, q̇) only, since M, its factorization and ∂V/∂q depend on
    /// q alone. Gives bit for bit what a full evaluation at (q, qd) would. `q` must be the
    /// coordinates `ws` was evaluated at (the caller's cache checks it).
    #[inline]
    pub(crate) fn update_velocities(
        &self,
        q: &[f64; NQ],
        qd: &[f64; NQ],
        ws: &mut Workspace,
    ) -> Result<(), ModelError> {
        if !all_finite(qd) {
            return Err(ModelError::NonFinite { what: "velocities" });
        }
        simd::velocities(self, q, qd, ws);
        Ok(())
    }

    /// The closed-form kinematics and dynamics terms of the module docs, in dof order
    /// (φ_i at 2i, ξ_i at 2i + 1).
    #[inline(always)]
    #[allow(non_upper_case_globals, unused_assignments)]
    fn kernel(&self, q: &[f64; NQ], qd: &[f64; NQ], ws: &mut Workspace) {
        let p = &self.params;
        let g = p.g;
        // Absolute directions. θ3 = θ2 + π + φ3: the π is a sign flip of e, exactly.
        let psi = [
            q[0],
            q[0] + q[1],
            q[0] + q[1] + q[2],
            q[0] + q[1] + q[2] + q[3],
            q[0] + q[1] + q[4],
        ];
        const FLIP: [f64; NL] = [1.0, 1.0, -1.0, -1.0, 1.0];
        // Down the tree: directions and hinge points.
        let mut e = [[0.0; 2]; NL];
        let mut start = [[0.0; 2]; NL];
        let mut end = [[0.0; 2]; NL];
        // Four lanes and one: with AVX the four take one 256-bit pass.
        let (s4, c4) = super::trig::sin_cos(&[psi[0], psi[1], psi[2], psi[3]]);
        let (s1, c1) = super::trig::sin_cos(&[psi[4]]);
        let sin = [s4[0], s4[1], s4[2], s4[3], s1[0]];
        let cos = [c4[0], c4[1], c4[2], c4[3], c1[0]];
        unroll!(i in [0, 1, 2, 3, 4] {
            let (sn, cs) = (sin[i], cos[i]);
            let ei = [FLIP[i] * cs, FLIP[i] * sn];
            let a0 = match PARENT[i] {
                None => [0.0; 2],
                Some(par) => end[par],
            };
            let len = self.twice_l[i] + q[NL + i];
            e[i] = ei;
            start[i] = a0;
            end[i] = [a0[0] + len * ei[0], a0[1] + len * ei[1]];
        });
        // Up the tree: subtree sums of each hinge, accumulated into the parent.
        let mut sub_g = [[0.0; 2]; NL]; // Σ_children (G_c + M_c L_i e_i)
        let mut sub_j = [0.0; NL]; // Σ_children (J_c + 2 L_i e_i·G_c + M_c L_i²)
        let mut gm = [[0.0; 2]; NL]; // G_i: first moment of the subtree about A_i
        let mut jm = [0.0; NL]; // J_i: polar moment of the subtree about A_i, with inertias
        let mu = &self.mu; // mass beyond spring i
        let mut gv = [0.0; NQ];
        unroll!(i in [4, 3, 2, 1, 0] {
            let m = self.part_mass[i];
            let ei = e[i];
            let sa = self.half_l[i];
            let sb = self.three_half_l[i] + q[NL + i];
            let tot = self.sub_tot[i];
            let mlen = m * (sa + sb);
            let gi = [mlen * ei[0] + sub_g[i][0], mlen * ei[1] + sub_g[i][1]];
            let ji = self.j_const[i] + m * (sb * sb) + sub_j[i];
            gm[i] = gi;
            jm[i] = ji;
            gv[2 * i] = g * gi[0];
            gv[2 * i + 1] = self.g_mu[i] * ei[1];
            if let Some(par) = PARENT[i] {
                let len = self.twice_l[par] + q[NL + par];
                let r = [len * e[par][0], len * e[par][1]];
                sub_g[par][0] += gi[0] + tot * r[0];
                sub_g[par][1] += gi[1] + tot * r[1];
                sub_j[par] += ji + 2.0 * (r[0] * gi[0] + r[1] * gi[1]) + tot * len * len;
            }
        });
        // The mass matrix, lower triangle in dof order.
        let m = &mut ws.fac;
        unroll!(l in [0, 1, 2, 3, 4] {
            let el = e[l];
            let hl = [
                gm[l][0] - self.m_half_l[l] * el[0],
                gm[l][1] - self.m_half_l[l] * el[1],
            ];
            m[2 * l][2 * l] = jm[l];
            m[2 * l + 1][2 * l + 1] = mu[l];
            m[2 * l + 1][2 * l] = hl[0] * el[1] - hl[1] * el[0];
            for &k in &LINK_ANC[l][..LINK_DEPTH[l]] {
                let d = [start[l][0] - start[k][0], start[l][1] - start[k][1]];
                let ek = e[k];
                m[2 * l][2 * k] = jm[l] + d[0] * gm[l][0] + d[1] * gm[l][1];
                m[2 * l + 1][2 * k] =
                    (hl[0] + mu[l] * d[0]) * el[1] - (hl[1] + mu[l] * d[1]) * el[0];
                m[2 * l][2 * k + 1] = gm[l][0] * ek[1] - gm[l][1] * ek[0];
                m[2 * l + 1][2 * k + 1] = mu[l] * (ek[0] * el[0] + ek[1] * el[1]);
            }
        });
        // Springs.
        for i in 0..NL {
            gv[2 * i] += p.c_hinge[i] * (q[i] - p.phi_rest[i]);
            gv[2 * i + 1] += p.k_link[i] * (q[NL + i] - p.xi_rest[i]);
        }
        for l in 0..NL {
            if DOF_IS_LEAF[2 * l + 1] {
                ws.inv_d[2 * l + 1] = self.inv_mu[l];
            }
        }
        ws.e = e;
        ws.grad_v = gv;
        ws.e_grav = g * gm[0][1];
        self.velocity_terms(q, qd, &e, &mut ws.h);
    }

    /// h(q, q̇), the velocity-product (Coriolis and centrifugal) forces, from the link directions
    /// `e` of q: the part of an evaluation that depends on the velocities. One pass down the tree
    /// for the velocity-product accelerations of the hinges, one up for the resultants and
    /// moments of the parts' forces.
    #[inline(always)]
    #[allow(non_upper_case_globals, unused_assignments)]
    fn velocity_terms(&self, q: &[f64; NQ], qd: &[f64; NQ], e: &[[f64; 2]; NL], h: &mut [f64; NQ]) {
        let om = [
            qd[0],
            qd[0] + qd[1],
            qd[0] + qd[1] + qd[2],
            qd[0] + qd[1] + qd[2] + qd[3],
            qd[0] + qd[1] + qd[4],
        ];
        // Down the tree: the velocity-product acceleration of each link's end.
        let mut acc_end = [[0.0; 2]; NL];
        unroll!(i in [0, 1, 2, 3, 4] {
            let ei = e[i];
            let ni = [-ei[1], ei[0]];
            let acc0 = match PARENT[i] {
                None => [0.0; 2],
                Some(par) => acc_end[par],
            };
            let len = self.twice_l[i] + q[NL + i];
            let w2 = om[i] * om[i];
            let cor = 2.0 * qd[NL + i] * om[i];
            acc_end[i] = [
                acc0[0] + cor * ni[0] - len * w2 * ei[0],
                acc0[1] + cor * ni[1] - len * w2 * ei[1],
            ];
        });
        // Up the tree: the subtree resultants F and moments N, accumulated into the parent.
        let mut sub_f = [[0.0; 2]; NL]; // Σ_children F_c
        let mut sub_n = [0.0; NL]; // Σ_children (N_c + L_i e_i × F_c)
        unroll!(i in [4, 3, 2, 1, 0] {
            let m = self.part_mass[i];
            let ei = e[i];
            let sa = self.half_l[i];
            let sb = self.three_half_l[i] + q[NL + i];
            // The velocity-product accelerations of the part centres, with a0 that of the hinge
            // and a_end that of the link's end: a_a = a0 − sa ω² e, a_b = a0 + cor n − sb ω² e,
            // so a_a + a_b = a0 + a_end, e × a_a = e × a0, e × a_b = e × a0 + cor (e × e = 0,
            // e × n = 1), and e · a_b = e · a0 − sb ω² (e · n = 0).
            let a0 = match PARENT[i] {
                None => [0.0; 2],
                Some(par) => acc_end[par],
            };
            let ae = acc_end[i];
            let fi = if PARENT[i].is_none() {
                [m * ae[0] + sub_f[i][0], m * ae[1] + sub_f[i][1]]
            } else {
                [
                    m * (a0[0] + ae[0]) + sub_f[i][0],
                    m * (a0[1] + ae[1]) + sub_f[i][1],
                ]
            };
            let cor = 2.0 * qd[NL + i] * om[i];
            let ni = if PARENT[i].is_none() {
                m * (sb * cor) + sub_n[i]
            } else {
                let c0 = ei[0] * a0[1] - ei[1] * a0[0];
                m * ((sa + sb) * c0 + sb * cor) + sub_n[i]
            };
            let d0 = if PARENT[i].is_none() {
                0.0
            } else {
                ei[0] * a0[0] + ei[1] * a0[1]
            };
            let w2 = om[i] * om[i];
            let hx = m * (d0 - sb * w2);
            h[2 * i] = ni;
            h[2 * i + 1] = if LEAF[i] {
                hx
            } else {
                hx + (ei[0] * sub_f[i][0] + ei[1] * sub_f[i][1])
            };
            if let Some(par) = PARENT[i] {
                let len = self.twice_l[par] + q[NL + par];
                let r = [len * e[par][0], len * e[par][1]];
                sub_f[par][0] += fi[0];
                sub_f[par][1] += fi[1];
                sub_n[par] += ni + (r[0] * fi[1] - r[1] * fi[0]);
            }
        });
    }

    /// Input power Σ τ φ̇ + F ξ̇ and damping power Σ d φ̇² + b ξ̇², both in W.
    #[inline]
    pub fn powers(&self, qd: &[f64; NQ], tau: &[f64; NL], force: &[f64; NL]) -> (f64, f64) {
        let p = &self.params;
        let v = qd;
        let mut p_in = 0.0;
        let mut p_diss = 0.0;
        for i in 0..NL {
            let (w, u) = (v[i], v[NL + i]);
            p_in += tau[i] * w + force[i] * u;
        }
        if !self.undamped {
            for i in 0..NL {
                let (w, u) = (v[i], v[NL + i]);
                p_diss += p.d_hinge[i] * w * w + p.b_link[i] * u * u;
            }
        }
        (p_in, p_diss)
    }

    /// The effort rates of the hinge torques τ (the human's, docs/MODEL.md §1.5) at the hinge
    /// velocities φ̇ = `qd[..5]`: (Σ max(τᵢφ̇ᵢ, 0), Σ max(−τᵢφ̇ᵢ, 0), Σ τᵢ²), the derivatives of
    /// W_human_pos, W_human_neg and J_tau2. The axial forces F are not counted: they act in the
    /// links, not at a human joint.
    #[inline(always)]
    pub fn effort_rates(qd: &[f64; NQ], tau: &[f64; NL]) -> [f64; 3] {
        let (mut pos, mut neg, mut sq) = (0.0, 0.0, 0.0);
        for i in 0..NL {
            let p = tau[i] * qd[i];
            pos += p.max(0.0);
            neg += (-p).max(0.0);
            sq += tau[i] * tau[i];
        }
        [pos, neg, sq]
    }

    /// The torque of each hinge's torsion spring on its child link, −c_hinge (φ − phi_rest)
    /// (N·m, counter-clockwise positive, the sign convention of τ).
    pub fn hinge_spring_torques(&self, phi: &[f64; NL]) -> [f64; NL] {
        let p = &self.params;
        std::array::from_fn(|i| -p.c_hinge[i] * (phi[i] - p.phi_rest[i]))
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

/// `*dst = *src`, written as 16-byte stores of the pairs (0, 1), (2, 3), …: a later load of
/// such a pair, or of two consecutive pairs, is then forwarded from the store buffer. (Written
/// entry by entry, a wide load of entries the solve has just produced waits until the stores
/// reach the cache.)
#[inline(always)]
pub(crate) fn store_pairs<const N: usize>(dst: &mut [f64; N], src: &[f64; N]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_set_pd, _mm_storeu_pd};
        let mut i = 0;
        while i + 1 < N {
            // SAFETY: SSE2 is part of x86-64; i + 1 < N keeps both lanes inside `dst`.
            unsafe { _mm_storeu_pd(dst.as_mut_ptr().add(i), _mm_set_pd(src[i + 1], src[i])) };
            i += 2;
        }
        if i < N {
            dst[i] = src[i];
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        *dst = *src;
    }
}

/// Whether every entry of `v` is finite (its exponent bits are not all ones), by integer masks
/// and compares that vectorize without a branch per entry: a few cycles after the last entry is
/// known, where a sum of x·0 would wait on a chain of additions.
#[inline(always)]
fn all_finite<const N: usize>(v: &[f64; N]) -> bool {
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    let mut bad = 0u64;
    for x in v {
        bad |= ((x.to_bits() & EXP) == EXP) as u64;
    }
    bad == 0
}

/// (Test reference.) Adds to `jac` the columns of a point at distance `dist` along link `link`: ∂/∂φ_k =
/// THETA_OF_PHI[link][k]·dist·n and, if the point lies beyond the spring section, ∂/∂ξ_link = e.
#[cfg(test)]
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
