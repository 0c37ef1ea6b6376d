//! The right-hand side in two parts: what depends on the time and the position alone
//! ([`PositionPart`]: the closure, the Jacobians, the mass matrix and its factorization, gravity
//! and the spring, the contact points' positions and Jacobians) and what depends on the
//! velocities and inputs ([`KneeExo4Bar::accelerations`]: the velocity-product terms, the contact
//! forces, the joint forces and the solve). [`RhsCache`] keeps the last position part, so that an
//! evaluation at the last (t, q) with new velocities or inputs costs the second part only: the
//! Kutta–Nyström pair's first stage sits at the position of the previous step's last stage.
//!
//! The same operations whether or not the position part comes from the cache, so the results are
//! the same bits. [`KneeExo4Bar::evaluate`] computes the same quantities in one pass (for the
//! outputs and the tests); the two agree to rounding.

use nalgebra::{Cholesky, Vector2, U5};

use super::{
    Accel, Angles, Coords, Jac, KneeExo4Bar, MassMatrix, Pt, Rot, NQ, QA, QB, QP, QT, QX, QY,
};
use crate::error::ModelError;
use crate::knee_exo4bar::fourbar::Closure;
use crate::model::Cache;

/// A link of a point's chain from the hip: `len·e(angle + off)` and `len·e⊥(angle + off)`, and
/// which angle (the index into [`PositionPart::ang_j`]). Its velocity-product acceleration is
/// len·e⊥·α″φ̇² − len·e·ω².
#[derive(Debug, Clone, Copy)]
struct Link {
    ang: usize,
    le: Vector2<f64>,
    ln: Vector2<f64>,
}

impl Link {
    const NONE: Link = Link {
        ang: 0,
        le: Vector2::new(0.0, 0.0),
        ln: Vector2::new(0.0, 0.0),
    };

    #[inline]
    fn acc(&self, w: &[f64; 5], dd: &[f64; 5], dphi2: f64) -> Vector2<f64> {
        let wa = w[self.ang];
        self.ln * (dd[self.ang] * dphi2) - self.le * (wa * wa)
    }
}

/// The angles in [`PositionPart::ang_j`]'s order.
const TORSO: usize = 0;
const THIGH: usize = 1;
const CRANK: usize = 2;
const COUPLER: usize = 3;
const SHANK: usize = 4;

/// Everything of an evaluation at (t, q) that does not depend on q̇ or the inputs.
#[derive(Debug, Clone, Copy)]
pub struct PositionPart {
    /// The bits of t and q it was computed for.
    key: (u64, [u64; NQ]),
    closure: Closure,
    /// Gradients of the torso, thigh, crank, coupler and shank angles, and their ∂²/∂φ².
    ang_j: [[f64; NQ]; 5],
    dd: [f64; 5],
    /// Each body's centre of mass (torso, thigh, crank, coupler, shank): Jacobian and chain.
    coms: [(Jac, [Link; 2]); 5],
    /// The contact points below the floor (heel, toe, contralateral sole): height, Jacobian and
    /// the velocity it has beyond J q̇ (the contralateral leg's extension).
    contacts: [Option<(f64, Jac, Vector2<f64>)>; 3],
    v_ext: Vector2<f64>,
    chol: Cholesky<f64, U5>,
    grad_v: Coords,
}

fn key(t: f64, q: &Coords) -> (u64, [u64; NQ]) {
    (t.to_bits(), std::array::from_fn(|i| q[i].to_bits()))
}

impl PositionPart {
    /// A part valid for no (t, q), to be filled by [`KneeExo4Bar::position_part_into`].
    pub fn empty() -> PositionPart {
        let z = Vector2::zeros();
        PositionPart {
            key: (f64::NAN.to_bits(), [f64::NAN.to_bits(); NQ]),
            closure: Closure {
                phi: 0.0,
                psi: 0.0,
                chi: 0.0,
                dpsi: 0.0,
                dchi: 0.0,
                ddpsi: 0.0,
                ddchi: 0.0,
                a: z,
                b: z,
                e_phi: z,
                e_chi: z,
                e_psi: z,
            },
            ang_j: [[0.0; NQ]; 5],
            dd: [0.0; 5],
            coms: [(Jac::zeros(), [Link::NONE; 2]); 5],
            contacts: [None; 3],
            v_ext: z,
            chol: Cholesky::pack_dirty(MassMatrix::identity()),
            grad_v: Coords::zeros(),
        }
    }
}

/// The last position part of a [`KneeExo4Bar`] evaluation, filled in place: it is about 1.8 kB,
/// and moving a new one in at every miss cost 12,000 of the 15,000 instructions per
/// communication step that the cache saves (callgrind, seed loops at rtol = atol = 1e-6).
#[derive(Debug, Clone)]
pub struct RhsCache {
    part: PositionPart,
    valid: bool,
}

impl Default for RhsCache {
    fn default() -> Self {
        RhsCache {
            part: PositionPart::empty(),
            valid: false,
        }
    }
}

impl Cache for RhsCache {
    fn invalidate(&mut self) {
        self.valid = false;
    }
}

impl KneeExo4Bar {
    /// The position part at (t, q).
    pub fn position_part(&self, q: &Coords, t: f64) -> Result<PositionPart, ModelError> {
        let mut part = PositionPart::empty();
        self.position_part_into(q, t, &mut part)?;
        Ok(part)
    }

    /// The position part at (t, q) into `out`; an error (and `out` partly overwritten) for a
    /// non-finite q, a closure at a toggle or a mass matrix that is not positive definite.
    pub fn position_part_into(
        &self,
        q: &Coords,
        t: f64,
        out: &mut PositionPart,
    ) -> Result<(), ModelError> {
        Self::check_coords(q)?;
        let cl = self.fourbar.solve_with(q[QP], false);
        if !(cl.dpsi.is_finite() && cl.ddpsi.is_finite() && cl.ddchi.is_finite()) {
            return Err(ModelError::NonFinite {
                what: "four-bar closure",
            });
        }
        let an: Angles = self.angles(q, &cl);
        let p = &self.params;
        let r = &self.rots;
        let z = Coords::zeros();
        let link = |ang: usize, a: &super::Ang, len: f64, off: &Rot| {
            let eu = off.apply(a.u);
            Link {
                ang,
                le: eu * len,
                ln: Vector2::new(-eu.y, eu.x) * len,
            }
        };
        let hip = Pt::hip(q);
        let knee = hip.add(p.l_thigh, &an.thigh, &Rot::ID, &z);
        let tip = hip.add(p.l_crank, &an.crank, &Rot::ID, &z);
        let l_knee = link(THIGH, &an.thigh, p.l_thigh, &Rot::ID);
        let l_tip = link(CRANK, &an.crank, p.l_crank, &Rot::ID);
        let bodies = [
            (&self.torso, &hip, Link::NONE, TORSO, &an.torso, &r.torso),
            (&self.thigh, &hip, Link::NONE, THIGH, &an.thigh, &r.thigh),
            (&self.crank, &hip, Link::NONE, CRANK, &an.crank, &r.crank),
            (&self.coupler, &tip, l_tip, COUPLER, &an.coupler, &r.coupler),
            (&self.shank, &knee, l_knee, SHANK, &an.shank, &r.shank),
        ];
        let mut mass = MassMatrix::zeros();
        let mut grad_v = Coords::zeros();
        let mut j_rotor = [0.0; NQ];
        j_rotor[QT] = -1.0;
        j_rotor[QB] = 1.0;
        j_rotor[QP] = 1.0;
        for k in QA..NQ {
            for l in QA..NQ {
                mass[(k, l)] += p.i_motor * j_rotor[k] * j_rotor[l];
            }
        }
        let mut m_sum = 0.0;
        for (i, (b, base, l_base, ai, ang, rot)) in bodies.iter().enumerate() {
            let c = base.add(b.com_len, ang, rot, &z);
            let mg = b.mass * p.g;
            for k in QA..NQ {
                let (jx, jy) = (c.j[(0, k)], c.j[(1, k)]);
                let (mjx, mjy, iw) = (b.mass * jx, b.mass * jy, b.inertia * ang.j[k]);
                mass[(QX, k)] += mjx;
                mass[(QY, k)] += mjy;
                for l in k..NQ {
                    mass[(k, l)] += mjx * c.j[(0, l)] + mjy * c.j[(1, l)] + iw * ang.j[l];
                }
                grad_v[k] += mg * jy;
            }
            m_sum += b.mass;
            grad_v[QY] += mg;
            out.coms[i] = (c.j, [*l_base, link(*ai, ang, b.com_len, rot)]);
        }
        mass[(QX, QX)] = m_sum;
        mass[(QY, QY)] = m_sum;
        for k in 0..NQ {
            for l in 0..k {
                mass[(k, l)] = mass[(l, k)];
            }
        }
        // The balance spring's torque, as in terms_at.
        let (_, spring_torque) = self.spring_at(an.torso.u, an.thigh.u);
        grad_v[QB] -= spring_torque;
        grad_v[QT] += spring_torque;
        out.chol = Cholesky::new(mass).ok_or(ModelError::MassMatrixNotPositiveDefinite)?;
        // The contact points, as in contact_forces.
        let (l_contra, dl_contra) = self.contra_length(t);
        let v_ext = Rot::HALF.apply(an.torso.u) * dl_contra;
        let zv = Vector2::zeros();
        let points = [
            (&knee, self.heel.len, &an.shank, &r.heel, zv),
            (&knee, self.toe.len, &an.shank, &r.toe, zv),
            (&hip, l_contra, &an.torso, &Rot::HALF, v_ext),
        ];
        for (slot, (base, len, ang, off, v_extra)) in out.contacts.iter_mut().zip(points) {
            *slot = if base.height_of(len, ang, off) < 0.0 {
                let pt = base.add(len, ang, off, &z);
                Some((pt.p.y, pt.j, v_extra))
            } else {
                None
            };
        }
        let a = [an.torso, an.thigh, an.crank, an.coupler, an.shank];
        out.key = key(t, q);
        out.closure = cl;
        out.ang_j = a.map(|x| x.j);
        out.dd = a.map(|x| x.dd);
        out.v_ext = v_ext;
        out.grad_v = grad_v;
        Ok(())
    }

    /// The accelerations and powers at the position part's (t, q) with velocities `qd` and the
    /// two input torques (N·m).
    pub fn accelerations(
        &self,
        part: &PositionPart,
        qd: &Coords,
        tau_crank: f64,
        tau_stab: f64,
    ) -> Result<Accel, ModelError> {
        if qd.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::NonFinite { what: "velocities" });
        }
        let p = &self.params;
        let dphi2 = qd[QP] * qd[QP];
        let mut w = [0.0; 5];
        let mut dd = [0.0; 5];
        for i in 0..5 {
            for k in QA..NQ {
                w[i] += part.ang_j[i][k] * qd[k];
            }
            dd[i] = part.dd[i];
        }
        let bodies = [
            &self.torso,
            &self.thigh,
            &self.crank,
            &self.coupler,
            &self.shank,
        ];
        let mut h = Coords::zeros();
        for (i, b) in bodies.iter().enumerate() {
            let (j, links) = &part.coms[i];
            let acc = links[0].acc(&w, &dd, dphi2) + links[1].acc(&w, &dd, dphi2);
            let idd = b.inertia * dd[i] * dphi2;
            for k in QA..NQ {
                h[k] += b.mass * (j[(0, k)] * acc.x + j[(1, k)] * acc.y) + part.ang_j[i][k] * idd;
            }
            h[QX] += b.mass * acc.x;
            h[QY] += b.mass * acc.y;
        }
        let (gj, p_in, p_damp) = self.joint_forces(qd, &part.closure, tau_crank, tau_stab);
        let mut gc = Coords::zeros();
        let mut p_contact = 0.0;
        let mut contra = (0.0, 0.0);
        for (i, c) in part.contacts.iter().enumerate() {
            if let Some((y, j, v_extra)) = c {
                let v = j * qd + v_extra;
                let f = p.contact.force(*y, v.x, v.y);
                if f.normal != 0.0 || f.tangential != 0.0 {
                    gc += j.transpose() * Vector2::new(f.tangential, f.normal);
                }
                p_contact += f.dissipation;
                if i == 2 {
                    contra = (f.tangential, f.normal);
                }
            }
        }
        let p_ext = -(contra.0 * part.v_ext.x + contra.1 * part.v_ext.y);
        let rhs = gj + gc - h - part.grad_v;
        let qdd = part.chol.solve(&rhs);
        if qdd.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::NonFinite {
                what: "accelerations",
            });
        }
        Ok(Accel {
            qdd,
            p_in: p_in + p_ext,
            p_diss: p_damp + p_contact,
        })
    }

    /// [`KneeExo4Bar::accelerations`] at (t, q), with the position part from `cache` when it
    /// holds the one of (t, q), computed (and kept there) otherwise.
    pub fn accelerations_cached(
        &self,
        cache: &mut RhsCache,
        q: &Coords,
        qd: &Coords,
        t: f64,
        tau_crank: f64,
        tau_stab: f64,
    ) -> Result<Accel, ModelError> {
        if !(cache.valid && cache.part.key == key(t, q)) {
            cache.valid = false;
            self.position_part_into(q, t, &mut cache.part)?;
            cache.valid = true;
        }
        self.accelerations(&cache.part, qd, tau_crank, tau_stab)
    }
}
