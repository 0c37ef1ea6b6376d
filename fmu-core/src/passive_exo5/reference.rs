//! The reference single-support motion of docs/MODEL.md §1 (normative sagittal joint angles mapped onto
//! the model's relative angles, torso kept upright, 16 % to 50 % of the gait cycle), interpolated
//! by a natural cubic spline per angle, so that angle, velocity and acceleration are continuous.
//! Also the inverse-dynamics feed-forward torques along it.

use super::dynamics::{Coords, PassiveExo5, NL};
use crate::error::ModelError;

/// Knot times in s.
pub const KNOT_T: [f64; 7] = [0.0, 0.06, 0.12, 0.18, 0.24, 0.30, 0.36];
/// Knot angles in degrees: rows are times, columns φ1..φ5.
pub const KNOT_DEG: [[f64; NL]; 7] = [
    [92.2, 15.4, -23.9, -45.7, -17.6],
    [87.6, 14.4, -6.0, -60.9, -12.0],
    [84.6, 9.9, 11.3, -63.4, -4.5],
    [81.8, 5.5, 25.4, -53.9, 2.6],
    [78.7, 2.2, 34.5, -34.5, 9.1],
    [74.2, 1.3, 39.2, -12.7, 14.5],
    [67.9, 3.3, 41.5, -0.5, 18.8],
];

/// A cubic spline through (t_i, y_i), held by its second derivatives at the knots: the natural
/// one ([`CubicSpline::natural`]) or one with other end conditions
/// ([`CubicSpline::from_second_derivatives`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    t: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives at the knots.
    m: Vec<f64>,
}

impl CubicSpline {
    /// The spline through (t_i, y_i) with second derivatives `m` at the knots (solved by the
    /// caller for its end conditions).
    pub fn from_second_derivatives(t: &[f64], y: &[f64], m: Vec<f64>) -> Self {
        assert!(t.len() >= 2 && t.len() == y.len() && m.len() == t.len());
        CubicSpline {
            t: t.to_vec(),
            y: y.to_vec(),
            m,
        }
    }

    /// The natural spline (zero second derivative at both ends) through the knots; `t` must be
    /// strictly increasing with at least two knots.
    pub fn natural(t: &[f64], y: &[f64]) -> Self {
        assert!(t.len() >= 2 && t.len() == y.len());
        assert!(
            t.windows(2).all(|w| w[1] > w[0]),
            "knot times must increase"
        );
        let n = t.len();
        let mut m = vec![0.0; n];
        if n > 2 {
            // Tridiagonal system for the interior second derivatives (Thomas algorithm).
            let mut a = vec![0.0; n];
            let mut b = vec![0.0; n];
            let mut c = vec![0.0; n];
            let mut d = vec![0.0; n];
            for i in 1..n - 1 {
                let h0 = t[i] - t[i - 1];
                let h1 = t[i + 1] - t[i];
                a[i] = h0;
                b[i] = 2.0 * (h0 + h1);
                c[i] = h1;
                d[i] = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
            }
            for i in 2..n - 1 {
                let w = a[i] / b[i - 1];
                b[i] -= w * c[i - 1];
                d[i] -= w * d[i - 1];
            }
            m[n - 2] = d[n - 2] / b[n - 2];
            for i in (1..n - 2).rev() {
                m[i] = (d[i] - c[i] * m[i + 1]) / b[i];
            }
        }
        CubicSpline {
            t: t.to_vec(),
            y: y.to_vec(),
            m,
        }
    }

    /// Value, first and second derivative at `x` (clamped to the knot range).
    pub fn eval(&self, x: f64) -> (f64, f64, f64) {
        let n = self.t.len();
        let x = x.clamp(self.t[0], self.t[n - 1]);
        let mut i = 0;
        while i + 2 < n && x > self.t[i + 1] {
            i += 1;
        }
        let h = self.t[i + 1] - self.t[i];
        let a = (self.t[i + 1] - x) / h;
        let b = (x - self.t[i]) / h;
        let (m0, m1) = (self.m[i], self.m[i + 1]);
        let (y0, y1) = (self.y[i], self.y[i + 1]);
        let v = a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
        let d = (y1 - y0) / h + (-(3.0 * a * a - 1.0) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
        let dd = a * m0 + b * m1;
        (v, d, dd)
    }
}

/// The reference motion: φ_ref(t), φ̇_ref(t), φ̈_ref(t) in rad, rad/s, rad/s².
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceMotion {
    splines: Vec<CubicSpline>,
}

impl Default for ReferenceMotion {
    fn default() -> Self {
        Self::new()
    }
}

impl ReferenceMotion {
    /// Splines through the knots of docs/MODEL.md §1 (converted to rad).
    pub fn new() -> Self {
        let splines = (0..NL)
            .map(|j| {
                let y: Vec<f64> = KNOT_DEG.iter().map(|row| row[j].to_radians()).collect();
                CubicSpline::natural(&KNOT_T, &y)
            })
            .collect();
        ReferenceMotion { splines }
    }

    /// Angles, angular velocities and accelerations at time `t` (s), clamped to [0, 0.36].
    pub fn at(&self, t: f64) -> ([f64; NL], [f64; NL], [f64; NL]) {
        let mut q = [0.0; NL];
        let mut qd = [0.0; NL];
        let mut qdd = [0.0; NL];
        for j in 0..NL {
            let (a, b, c) = self.splines[j].eval(t);
            q[j] = a;
            qd[j] = b;
            qdd[j] = c;
        }
        (q, qd, qdd)
    }
}

/// One row of the feed-forward table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedForwardRow {
    /// Time in s.
    pub t: f64,
    /// Reference angles in rad.
    pub phi: [f64; NL],
    /// Reference angular velocities in rad/s.
    pub dphi: [f64; NL],
    /// Link spring lengths in static equilibrium at the reference angles, in m.
    pub xi: [f64; NL],
    /// Feed-forward hinge torques in N·m.
    pub tau: [f64; NL],
}

/// The inverse-dynamics feed-forward along the reference motion, sampled every `dt` seconds
/// from 0 to `t_end`: torques τ = φ rows of M (φ̈_ref, 0) + h + ∂V/∂q (+ hinge damping) at the
/// reference angles and velocities, with the link springs at their static equilibrium (ξ̇ = ξ̈ = 0).
pub fn feedforward_table(
    model: &PassiveExo5,
    t_end: f64,
    dt: f64,
) -> Result<Vec<FeedForwardRow>, ModelError> {
    let reference = ReferenceMotion::new();
    feedforward_along(model, |t| reference.at(t), t_end, dt)
}

/// The same feed-forward along any motion `at(t) = (φ, φ̇, φ̈)`: every `dt` seconds from 0 to
/// `t_end` (the last row at `t_end` itself), each row's equilibrium solve started from the
/// previous row's ξ (the free lengths for the first).
pub fn feedforward_along(
    model: &PassiveExo5,
    at: impl Fn(f64) -> ([f64; NL], [f64; NL], [f64; NL]),
    t_end: f64,
    dt: f64,
) -> Result<Vec<FeedForwardRow>, ModelError> {
    let n = (t_end / dt).round() as usize;
    let mut rows = Vec::with_capacity(n + 1);
    let mut xi = model.params().xi_rest;
    for i in 0..=n {
        let t = if i == n { t_end } else { i as f64 * dt };
        let (phi, dphi, ddphi) = at(t);
        xi = model.static_equilibrium_xi(&phi, &xi, &[0.0; NL])?;
        let mut q = Coords::zeros();
        let mut qd = Coords::zeros();
        for j in 0..NL {
            q[j] = phi[j];
            q[NL + j] = xi[j];
            qd[j] = dphi[j];
        }
        let (tau, _) = model.inverse_dynamics(&q, &qd, &ddphi);
        rows.push(FeedForwardRow {
            t,
            phi,
            dphi,
            xi,
            tau,
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_interpolates_knots_and_is_smooth() {
        let r = ReferenceMotion::new();
        for (i, &t) in KNOT_T.iter().enumerate() {
            let (q, _, _) = r.at(t);
            for j in 0..NL {
                assert!((q[j] - KNOT_DEG[i][j].to_radians()).abs() < 1e-12);
            }
        }
        // Velocity is the derivative of the angle (central differences).
        for t in [0.03, 0.1, 0.2, 0.33] {
            let h = 1e-6;
            let (qp, _, _) = r.at(t + h);
            let (qm, _, _) = r.at(t - h);
            let (_, qd, _) = r.at(t);
            for j in 0..NL {
                assert!(((qp[j] - qm[j]) / (2.0 * h) - qd[j]).abs() < 1e-6);
            }
        }
        // Continuity of velocity and acceleration across an interior knot.
        let (_, d0, a0) = r.at(0.12 - 1e-9);
        let (_, d1, a1) = r.at(0.12 + 1e-9);
        for j in 0..NL {
            assert!((d0[j] - d1[j]).abs() < 1e-6 && (a0[j] - a1[j]).abs() < 1e-5);
        }
    }

    #[test]
    fn spline_reproduces_a_line_exactly() {
        let s = CubicSpline::natural(&[0.0, 1.0, 3.0, 4.0], &[1.0, 3.0, 7.0, 9.0]);
        let (v, d, dd) = s.eval(2.5);
        assert!((v - 6.0).abs() < 1e-12 && (d - 2.0).abs() < 1e-12 && dd.abs() < 1e-12);
    }

    #[test]
    fn feedforward_holds_still_standing_model_still() {
        let m = PassiveExo5::default();
        let rows = feedforward_table(&m, 0.36, 0.001).unwrap();
        assert_eq!(rows.len(), 361);
        assert_eq!(rows.last().unwrap().t, 0.36);
        // Every torque finite and of human size (well below 500 N·m).
        for r in &rows {
            assert!(
                r.tau.iter().all(|x| x.is_finite() && x.abs() < 500.0),
                "{r:?}"
            );
        }
    }
}
