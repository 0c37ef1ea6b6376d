//! Statics of KneeExo4Bar: the hip torque that holds the thigh alone, and the static
//! equilibrium of the whole model solved by Newton's method on the generalized-force residual.

use std::f64::consts::PI;

use nalgebra::{SMatrix, SVector};

use super::{e, Coords, KneeExo4Bar, QB, QP, QT, QY};
use crate::error::ModelError;

impl KneeExo4Bar {
    /// The static hip torque (N·m, counter-clockwise on the thigh) needed to hold the thigh
    /// body alone (human thigh + exoskeleton thigh bar, nothing below the knee) at thigh angle
    /// `theta_thigh` with the torso at `theta_torso`: gravity moment plus balance spring. With
    /// full compensation (f = 1) of the zero-free-length spring with its anchor on the torso
    /// axis it vanishes at every angle; with fraction f it is (1 − f) times the gravity moment.
    pub fn thigh_holding_torque(&self, theta_thigh: f64, theta_torso: f64) -> f64 {
        let gravity = self.thigh.mass * self.params.g * self.thigh.com_len * theta_thigh.sin();
        let (ut, ub) = (e(PI / 2.0 + theta_torso), e(-PI / 2.0 + theta_thigh));
        gravity - self.spring_at(ut, ub).1
    }

    /// Static equilibrium: from a start configuration `q0`, keeps x_hip, θ_torso and the crank
    /// angle φ and solves y_hip, θ_thigh and the two input torques (crank, stability) that hold
    /// the model at rest at time `t` (s; the contralateral leg's length depends on it). Newton's method on the generalized-force residual with a
    /// finite-difference Jacobian and a backtracking line search, from `q0` (lowered or raised
    /// so that a contact point touches the floor if none does). Returns (q, τ_crank, τ_stab).
    pub fn static_equilibrium(
        &self,
        q0: &Coords,
        t: f64,
    ) -> Result<(Coords, f64, f64), ModelError> {
        Self::check_coords(q0)?;
        let mut q = *q0;
        // Keep a start that already touches the floor (Newton then converges to the equilibrium
        // nearest to it: with one foot, several exist, e.g. on the heel and on the toe); otherwise
        // start with the lowest contact point 1 mm below the floor.
        let pts = self.points(&q, t);
        let lowest = pts.heel.y.min(pts.toe.y).min(pts.contra.y);
        if !(lowest < 0.0 && lowest > -5.0 * self.params.contact.depth) {
            q[QY] += -lowest - 1e-3;
        }
        let unknown = [QY, QB];
        let residual = |z: &[f64; 4]| -> Result<SVector<f64, 4>, ModelError> {
            let mut qq = q;
            qq[unknown[0]] = z[0];
            qq[unknown[1]] = z[1];
            let ev = self.evaluate(&qq, &Coords::zeros(), t, z[2], z[3])?;
            // At rest the accelerations vanish iff the generalized-force balance does.
            let f = ev.residual;
            Ok(SVector::<f64, 4>::new(f[QY], f[QT], f[QB], f[QP]))
        };
        let mut z = [q[QY], q[QB], 0.0, 0.0];
        let mut r = residual(&z)?;
        let scale = self.total_mass() * self.params.g.max(1.0);
        let tol = 1e-10 * scale;
        let max_iter = 100;
        for _ in 0..max_iter {
            if r.norm() <= tol {
                break;
            }
            let mut jac = SMatrix::<f64, 4, 4>::zeros();
            for k in 0..4 {
                let step = if k < 2 { 1e-7 } else { 1e-4 };
                let mut zp = z;
                zp[k] += step;
                let mut zm = z;
                zm[k] -= step;
                let col = (residual(&zp)? - residual(&zm)?) / (2.0 * step);
                jac.set_column(k, &col);
            }
            let dz = jac.lu().solve(&(-r)).ok_or(ModelError::NoConvergence {
                what: "static equilibrium (singular Jacobian)",
                iterations: 0,
                residual: r.norm(),
            })?;
            let mut lambda = 1.0;
            loop {
                let mut zn = z;
                for k in 0..4 {
                    zn[k] += lambda * dz[k];
                }
                let rn = residual(&zn)?;
                if rn.norm() < r.norm() || lambda < 1e-6 {
                    z = zn;
                    r = rn;
                    break;
                }
                lambda *= 0.5;
            }
        }
        if !(r.norm() <= tol) {
            return Err(ModelError::NoConvergence {
                what: "static equilibrium near the start posture (there may be none: the leg may need its centre of pressure outside the foot; adjust the start angles or ankle_angle, or set init_equilibrium false)",
                iterations: max_iter,
                residual: r.norm(),
            });
        }
        q[QY] = z[0];
        q[QB] = z[1];
        Ok((q, z[2], z[3]))
    }
}
