//! The state-dependent part of an evaluation of PassiveExo5 ([`Workspace`]) and the
//! tree-structured LᵀDL factorization and solve of its mass matrix (Featherstone, *Rigid Body
//! Dynamics Algorithms*, §6.5), with the dof tables of the kinematic tree it runs on.

use nalgebra::Vector2;

use super::{all_finite, arr, simd, store_pairs, PassiveExo5, PARENT};
use super::{Coords, MassMatrix, Points, Terms, NL, NQ};
use crate::error::ModelError;

/// Parent of each degree of freedom in the kinematic tree, in dof order (φ_i at 2i, ξ_i at
/// 2i + 1): the slide ξ_i rides on hinge φ_i, hinge φ_c on the slide of its parent link. M_ab is
/// zero unless one of a, b is an ancestor of the other.
const DOF_PARENT: [Option<usize>; NQ] = [
    None,
    Some(0),
    Some(1),
    Some(2),
    Some(3),
    Some(4),
    Some(5),
    Some(6),
    Some(3),
    Some(8),
];

/// Whether a dof has no descendants (the slides of the leaf links).
pub(super) const DOF_IS_LEAF: [bool; NQ] = {
    let mut leaf = [true; NQ];
    let mut k = 0;
    while k < NQ {
        if let Some(p) = DOF_PARENT[k] {
            leaf[p] = false;
        }
        k += 1;
    }
    leaf
};

/// The ancestors of each dof, nearest first (the chain of [`DOF_PARENT`]), and their number.
const DOF_ANC: [[usize; NQ - 1]; NQ] = {
    let mut anc = [[0; NQ - 1]; NQ];
    let mut k = 0;
    while k < NQ {
        let mut n = 0;
        let mut p = DOF_PARENT[k];
        while let Some(i) = p {
            anc[k][n] = i;
            n += 1;
            p = DOF_PARENT[i];
        }
        k += 1;
    }
    anc
};
const DOF_DEPTH: [usize; NQ] = {
    let mut depth = [0; NQ];
    let mut k = 0;
    while k < NQ {
        let mut p = DOF_PARENT[k];
        while let Some(i) = p {
            depth[k] += 1;
            p = DOF_PARENT[i];
        }
        k += 1;
    }
    depth
};

/// One step of the LTDL factorization: eliminates dof K (all its descendants done) by a
/// symmetric rank-1 update of its ancestors' rows. K is a constant so that the loops over the
/// ancestors unroll. False if the pivot is not positive (an infinite pivot, impossible for a
/// finite state, would surface as non-finite accelerations).
#[inline(always)]
fn eliminate<const K: usize>(f: &mut [[f64; NQ]; NQ], inv_d: &mut [f64; NQ]) -> bool {
    let anc = &DOF_ANC[K];
    let n = DOF_DEPTH[K];
    let d = f[K][K];
    // A leaf's pivot is its entry of M, μ of its link, whose reciprocal the kernel wrote
    // (the same division, done once per model instead of at the head of the pivot chain).
    let inv = if DOF_IS_LEAF[K] { inv_d[K] } else { 1.0 / d };
    inv_d[K] = inv;
    let mut r = [0.0; NQ - 1];
    for p in 0..n {
        r[p] = f[K][anc[p]];
    }
    for p in 0..n {
        let a = r[p] * inv;
        for q in p..n {
            f[anc[p]][anc[q]] = (-a).mul_add(r[q], f[anc[p]][anc[q]]);
        }
        f[K][anc[p]] = a;
    }
    d > 0.0
}

/// y = L⁻ᵀ b, the part of dof K: its value is final, take it out of its ancestors.
#[inline(always)]
fn back<const K: usize>(f: &[[f64; NQ]; NQ], b: &mut [f64; NQ]) {
    let bk = b[K];
    for p in 0..DOF_DEPTH[K] {
        let i = DOF_ANC[K][p];
        b[i] = (-f[K][i]).mul_add(bk, b[i]);
    }
}

/// x = L⁻¹ z, the part of dof K (its ancestors done).
#[inline(always)]
fn forward<const K: usize>(f: &[[f64; NQ]; NQ], b: &mut [f64; NQ]) {
    // Farthest ancestor first: those values were final long ago, so the sum is ready but for
    // the parent's term, the one just computed (nearest first would chain all of them after it).
    let mut s = b[K];
    for p in (0..DOF_DEPTH[K]).rev() {
        let i = DOF_ANC[K][p];
        s = (-f[K][i]).mul_add(b[i], s);
    }
    b[K] = s;
}

/// Everything one evaluation of PassiveExo5 computes from the state (q, q̇) alone: kinematics,
/// M (lower triangle, dof order φ_i at 2i, ξ_i at 2i + 1), its LᵀDL factorization, h and ∂V/∂q.
/// Filled by [`PassiveExo5::evaluate`]; lives in the caller (no allocation), so that a caller that
/// evaluates the same state again with other inputs pays only a solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace {
    /// Link directions e_i (unit vectors, ground frame).
    pub(super) e: [[f64; 2]; NL],
    /// The mass matrix (lower triangle) as the kernel writes it, then in place its factorization
    /// M = Lᵀ D L: L strictly below the diagonal, D on it.
    pub(super) fac: [[f64; NQ]; NQ],
    /// 1 / D.
    pub(super) inv_d: [f64; NQ],
    /// h(q, q̇) (N·m, N).
    pub(super) h: [f64; NQ],
    /// ∂V/∂q (N·m, N).
    pub(super) grad_v: [f64; NQ],
    /// Gravitational potential energy Σ m g y (J).
    pub(super) e_grav: f64,
}

impl Default for Workspace {
    fn default() -> Self {
        Workspace {
            e: [[0.0; 2]; NL],
            fac: [[0.0; NQ]; NQ],
            inv_d: [0.0; NQ],
            h: [0.0; NQ],
            grad_v: [0.0; NQ],
            e_grav: 0.0,
        }
    }
}

/// Public coordinate index (φ1..φ5, ξ1..ξ5) → dof index of the kernel.
#[inline]
const fn dof(k: usize) -> usize {
    if k < NL {
        2 * k
    } else {
        2 * (k - NL) + 1
    }
}

impl Workspace {
    /// M = Lᵀ D L by Featherstone's LTDL: eliminating the tips first keeps the zeros of M.
    #[inline(always)]
    pub(super) fn factor(&mut self) -> Result<(), ModelError> {
        let (f, inv) = (&mut self.fac, &mut self.inv_d);
        let ok = eliminate::<9>(f, inv)
            & eliminate::<8>(f, inv)
            & eliminate::<7>(f, inv)
            & eliminate::<6>(f, inv)
            & eliminate::<5>(f, inv)
            & eliminate::<4>(f, inv)
            & eliminate::<3>(f, inv)
            & eliminate::<2>(f, inv)
            & eliminate::<1>(f, inv)
            & eliminate::<0>(f, inv);
        if ok {
            Ok(())
        } else {
            Err(ModelError::MassMatrixNotPositiveDefinite)
        }
    }

    /// Solves M x = b in place (dof order).
    #[inline(always)]
    pub(super) fn solve(&self, b: &mut [f64; NQ]) {
        let f = &self.fac;
        back::<9>(f, b);
        back::<8>(f, b);
        back::<7>(f, b);
        back::<6>(f, b);
        back::<5>(f, b);
        back::<4>(f, b);
        back::<3>(f, b);
        back::<2>(f, b);
        back::<1>(f, b);
        for k in 0..NQ {
            b[k] *= self.inv_d[k];
        }
        // The forward pass reads L again through an opaque copy of the reference: otherwise
        // the compiler keeps the entries the backward pass loaded, and with too few registers
        // copies them to the stack, a store per entry where a second load from the workspace
        // costs none.
        let f = std::hint::black_box(f);
        forward::<1>(f, b);
        forward::<2>(f, b);
        forward::<3>(f, b);
        forward::<4>(f, b);
        forward::<5>(f, b);
        forward::<6>(f, b);
        forward::<7>(f, b);
        forward::<8>(f, b);
        forward::<9>(f, b);
    }

    /// q̈ (public order) for the state last evaluated and the inputs τ (N·m), F (N): solves
    /// M q̈ = Q − h − ∂V/∂q with Q = (τ − d φ̇, F − b ξ̇). `qd` must be the velocities of that
    /// state.
    #[inline(always)]
    pub fn accelerations(
        &self,
        model: &PassiveExo5,
        qd: &Coords,
        tau: &[f64; NL],
        force: &[f64; NL],
    ) -> Result<Coords, ModelError> {
        let mut qdd = [0.0; NQ];
        self.accelerations_into(model, arr(qd), tau, force, &mut qdd)?;
        Ok(Coords::from(qdd))
    }

    /// [`Self::accelerations`] written into `qdd` (what the integrator's derivative vector
    /// holds, without a copy); `qdd` is unspecified on an error.
    #[inline(always)]
    pub fn accelerations_into(
        &self,
        model: &PassiveExo5,
        qd: &[f64; NQ],
        tau: &[f64; NL],
        force: &[f64; NL],
        qdd: &mut [f64; NQ],
    ) -> Result<(), ModelError> {
        simd::accelerations(self, model, qd, tau, force, qdd);
        if !all_finite(qdd) {
            return Err(ModelError::NonFinite {
                what: "accelerations",
            });
        }
        Ok(())
    }

    #[inline(always)]
    pub(super) fn accelerations_impl(
        &self,
        model: &PassiveExo5,
        qd: &[f64; NQ],
        tau: &[f64; NL],
        force: &[f64; NL],
        qdd: &mut [f64; NQ],
    ) {
        let p = &model.params;
        let mut b = [0.0; NQ];
        if model.undamped {
            // Q = (τ, F): the same values, 0·q̇ is zero for the finite velocities evaluated.
            for i in 0..NL {
                b[2 * i] = tau[i] - self.h[2 * i] - self.grad_v[2 * i];
                b[2 * i + 1] = force[i] - self.h[2 * i + 1] - self.grad_v[2 * i + 1];
            }
        } else {
            for i in 0..NL {
                b[2 * i] = (tau[i] - p.d_hinge[i] * qd[i]) - self.h[2 * i] - self.grad_v[2 * i];
                b[2 * i + 1] = (force[i] - p.b_link[i] * qd[NL + i])
                    - self.h[2 * i + 1]
                    - self.grad_v[2 * i + 1];
            }
        }
        self.solve(&mut b);
        let mut out = [0.0; NQ];
        for i in 0..NL {
            out[i] = b[2 * i];
            out[NL + i] = b[2 * i + 1];
        }
        store_pairs(qdd, &out);
    }

    /// Kinetic energy ½ q̇ᵀ M q̇ = ½ (L q̇)ᵀ D (L q̇) (J) of the state last evaluated.
    pub fn kinetic_energy(&self, qd: &Coords) -> f64 {
        let mut v = [0.0; NQ];
        for k in 0..NQ {
            v[dof(k)] = qd[k];
        }
        let f = &self.fac;
        let mut s = 0.0;
        for k in 0..NQ {
            let mut w = v[k];
            for p in 0..DOF_DEPTH[k] {
                let i = DOF_ANC[k][p];
                w += f[k][i] * v[i];
            }
            s += f[k][k] * w * w;
        }
        0.5 * s
    }

    /// Potential energy (J) of the state last evaluated, whose coordinates are `q`: gravity
    /// (y = 0 at the ankle) plus the hinge and link springs.
    pub fn potential_energy(&self, model: &PassiveExo5, q: &Coords) -> f64 {
        let p = &model.params;
        let mut e = self.e_grav;
        for i in 0..NL {
            let dphi = q[i] - p.phi_rest[i];
            let dxi = q[NL + i] - p.xi_rest[i];
            e += 0.5 * p.c_hinge[i] * dphi * dphi + 0.5 * p.k_link[i] * dxi * dxi;
        }
        e
    }

    /// The drawing points of the state last evaluated, whose coordinates are `q`: the hinge
    /// points down the tree from the link directions (not kept by the kernel, which would cost
    /// every evaluation twenty stores for what only the outputs use).
    pub fn points(&self, model: &PassiveExo5, q: &Coords) -> Points {
        let v = |p: [f64; 2]| Vector2::new(p[0], p[1]);
        let mut start = [Vector2::zeros(); NL];
        let mut end = [Vector2::zeros(); NL];
        let mut b = [Vector2::zeros(); NL];
        let mut c = [Vector2::zeros(); NL];
        for i in 0..NL {
            let e = v(self.e[i]);
            start[i] = match PARENT[i] {
                None => Vector2::zeros(),
                Some(par) => end[par],
            };
            end[i] = start[i] + e * (model.twice_l[i] + q[NL + i]);
            b[i] = start[i] + e * model.params.l_part[i];
            c[i] = b[i] + e * q[NL + i];
        }
        Points {
            a: [start[0], start[1], start[2], start[3], end[3], end[4]],
            b,
            c,
        }
    }

    /// M, h and ∂V/∂q in the public order (φ1..φ5, ξ1..ξ5), with the energies, from a
    /// workspace the kernel has filled but not yet factored.
    pub(super) fn unfactored_terms(&self, model: &PassiveExo5, q: &Coords, qd: &Coords) -> Terms {
        let mut mass = MassMatrix::zeros();
        let mut h = Coords::zeros();
        let mut grad_v = Coords::zeros();
        for a in 0..NQ {
            h[a] = self.h[dof(a)];
            grad_v[a] = self.grad_v[dof(a)];
            for b in 0..NQ {
                let (x, y) = (dof(a), dof(b));
                mass[(a, b)] = if x >= y {
                    self.fac[x][y]
                } else {
                    self.fac[y][x]
                };
            }
        }
        Terms {
            mass,
            h,
            grad_v,
            e_kin: 0.5 * qd.dot(&(mass * qd)),
            e_pot: self.potential_energy(model, q),
        }
    }
}
