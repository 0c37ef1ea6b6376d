//! The smooth functions of MSC Adams that the seed's plant used, reproduced here: `STEP`, the
//! `IMPACT` normal force of a contact, and the contact friction law with stiction and friction
//! transition velocities.

/// Adams `STEP(x, x0, h0, x1, h1)`: h0 for x ≤ x0, h1 for x ≥ x1, and in between the cubic
/// h0 + (h1 − h0) D² (3 − 2 D) with D = (x − x0) / (x1 − x0). C¹: its slope is zero at both ends.
/// Requires x1 > x0.
#[inline]
pub fn step(x: f64, x0: f64, h0: f64, x1: f64, h1: f64) -> f64 {
    if x <= x0 {
        h0
    } else if x >= x1 {
        h1
    } else {
        let d = (x - x0) / (x1 - x0);
        h0 + (h1 - h0) * d * d * (3.0 - 2.0 * d)
    }
}

/// d STEP / dx: (h1 − h0) 6 D (1 − D) / (x1 − x0) inside [x0, x1], zero outside.
#[inline]
pub fn step_dx(x: f64, x0: f64, h0: f64, x1: f64, h1: f64) -> f64 {
    if x <= x0 || x >= x1 {
        0.0
    } else {
        let d = (x - x0) / (x1 - x0);
        (h1 - h0) * 6.0 * d * (1.0 - d) / (x1 - x0)
    }
}

/// Parameters of the foot–floor contact: Adams' `IMPACT` normal force and its Coulomb friction
/// with stiction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLaw {
    /// Secant stiffness in N/m at the penetration `depth`: the elastic force is
    /// `stiffness·depth·(δ/depth)^exponent`, i.e. Adams' stiffness k_A = stiffness·depth^(1−e)
    /// in N/m^e.
    pub stiffness: f64,
    /// Force exponent e (1); 1.5 is Hertz-like.
    pub exponent: f64,
    /// Largest damping coefficient in N·s/m, reached at the penetration `depth`.
    pub damping: f64,
    /// Penetration in m at which the damping is full (Adams' dmax).
    pub depth: f64,
    /// Static (stiction) friction coefficient (1).
    pub mu_static: f64,
    /// Dynamic (sliding) friction coefficient (1).
    pub mu_dynamic: f64,
    /// Stiction transition velocity in m/s: the friction coefficient reaches `mu_static` at
    /// this slip speed.
    pub v_stiction: f64,
    /// Friction transition velocity in m/s: above it the coefficient is `mu_dynamic`.
    pub v_friction: f64,
}

/// The contact force at one point, and its conservative part.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactForce {
    /// Normal force in N (≥ 0, acting upward on the body).
    pub normal: f64,
    /// Tangential (friction) force in N along +x on the body.
    pub tangential: f64,
    /// Elastic part of the normal force in N.
    pub elastic: f64,
    /// Elastic potential energy stored in J.
    pub energy: f64,
    /// Power dissipated by the contact (damping and friction) in W, ≥ 0.
    pub dissipation: f64,
}

impl ContactLaw {
    /// Signed friction coefficient for slip velocity `v` (m/s): the friction force is
    /// `friction_coefficient(v)·F_n`, opposing the slip. Adams' law: a STEP from +μs at −vs to
    /// −μs at +vs through zero, then a STEP from μs at vs to μd at vd, then μd.
    pub fn friction_coefficient(&self, v: f64) -> f64 {
        let (vs, vd) = (self.v_stiction, self.v_friction);
        let av = v.abs();
        if av < vs {
            step(v, -vs, self.mu_static, vs, -self.mu_static)
        } else if av <= vd {
            -v.signum() * step(av, vs, self.mu_static, vd, self.mu_dynamic)
        } else {
            -v.signum() * self.mu_dynamic
        }
    }

    /// The normal force before the clamp at zero, k δ^e + STEP(δ, 0, 0, depth, c_max)·δ̇ with
    /// δ = −y, for a point below the floor (`y` < 0) moving up at `vy`; None above it.
    pub fn unclamped_normal(&self, y: f64, vy: f64) -> Option<f64> {
        let pen = -y;
        if !(pen > 0.0) {
            return None;
        }
        let (elastic, c) = self.law(pen);
        Some(elastic + c * -vy)
    }

    /// At a penetration `pen` > 0: the elastic force k_A δ^e and the damping coefficient
    /// STEP(δ, 0, 0, depth, c_max), which [`ContactLaw::force`] and
    /// [`ContactLaw::unclamped_normal`] combine.
    #[inline]
    fn law(&self, pen: f64) -> (f64, f64) {
        let ratio = pen / self.depth;
        // The Hertz-like default exponent 1.5 without a general power.
        let power = if self.exponent == 1.5 {
            ratio * ratio.sqrt()
        } else {
            ratio.powf(self.exponent)
        };
        let elastic = self.stiffness * self.depth * power;
        (elastic, step(pen, 0.0, 0.0, self.depth, self.damping))
    }

    /// The force on a body point at height `y` (m, the floor is y = 0) moving with velocity
    /// (`vx`, `vy`) in m/s. Zero above the floor. The normal force is Adams' IMPACT,
    /// F_n = k_A δ^e + STEP(δ, 0, 0, depth, damping)·δ̇ with δ = −y, clamped at zero so that the
    /// floor never pulls.
    pub fn force(&self, y: f64, vx: f64, vy: f64) -> ContactForce {
        let pen = -y;
        if !(pen > 0.0) {
            return ContactForce::default();
        }
        let pen_rate = -vy;
        let (elastic, c) = self.law(pen);
        // ∫ k_A δ^e dδ = k_A δ^(e+1)/(e+1) = elastic·δ/(e+1).
        let energy = elastic * pen / (self.exponent + 1.0);
        let normal = (elastic + c * pen_rate).max(0.0);
        let tangential = self.friction_coefficient(vx) * normal;
        // Power of the contact force on the body minus the rate of the stored energy.
        let dissipation = (normal - elastic) * pen_rate - tangential * vx;
        ContactForce {
            normal,
            tangential,
            elastic,
            energy,
            dissipation,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_passes_the_adams_example() {
        // Adams' own example: STEP(x, 3, 0, 4, 1) at x = 2, 3, 3.5, 4, 5 gives 0, 0, 0.5, 1, 1.
        let got: Vec<f64> = [2.0, 3.0, 3.5, 4.0, 5.0]
            .iter()
            .map(|&x| step(x, 3.0, 0.0, 4.0, 1.0))
            .collect();
        assert_eq!(got, vec![0.0, 0.0, 0.5, 1.0, 1.0]);
        // The cubic inside, and a decreasing step.
        assert!((step(3.25, 3.0, 0.0, 4.0, 1.0) - 0.15625).abs() < 1e-15);
        assert_eq!(step(10.0, 0.0, 5.0, 10.0, -2.0), -2.0);
    }

    #[test]
    fn step_derivative_matches_finite_differences_and_vanishes_at_the_ends() {
        for k in 1..40 {
            let x = 3.0 + k as f64 / 40.0;
            let h = 1e-6;
            let fd =
                (step(x + h, 3.0, 0.0, 4.0, 2.0) - step(x - h, 3.0, 0.0, 4.0, 2.0)) / (2.0 * h);
            assert!((fd - step_dx(x, 3.0, 0.0, 4.0, 2.0)).abs() < 1e-8);
        }
        assert_eq!(step_dx(3.0, 3.0, 0.0, 4.0, 2.0), 0.0);
        assert_eq!(step_dx(4.0, 3.0, 0.0, 4.0, 2.0), 0.0);
    }

    fn law() -> ContactLaw {
        ContactLaw {
            stiffness: 1e5,
            exponent: 1.5,
            damping: 2000.0,
            depth: 0.002,
            mu_static: 0.6,
            mu_dynamic: 0.5,
            v_stiction: 0.01,
            v_friction: 0.1,
        }
    }

    #[test]
    fn friction_law_is_continuous_odd_and_peaks_at_static() {
        let l = law();
        assert_eq!(l.friction_coefficient(0.0), 0.0);
        assert!((l.friction_coefficient(0.01) + 0.6).abs() < 1e-15);
        assert!((l.friction_coefficient(-0.01) - 0.6).abs() < 1e-15);
        assert!((l.friction_coefficient(0.1) + 0.5).abs() < 1e-15);
        assert!((l.friction_coefficient(3.0) + 0.5).abs() < 1e-15);
        let mut prev = l.friction_coefficient(-0.3);
        for k in 1..6000 {
            let v = -0.3 + k as f64 * 1e-4;
            let m = l.friction_coefficient(v);
            assert!((m - prev).abs() < 2e-2, "jump at {v}");
            assert!((m + l.friction_coefficient(-v)).abs() < 1e-15);
            assert!(m.abs() <= 0.6 + 1e-15);
            prev = m;
        }
    }

    #[test]
    fn impact_force_is_zero_above_the_floor_and_never_pulls() {
        let l = law();
        assert_eq!(l.force(0.001, 0.3, -1.0), ContactForce::default());
        let f = l.force(-0.002, 0.0, 0.0);
        assert!((f.normal - 1e5 * 0.002).abs() < 1e-9 && f.tangential == 0.0);
        // Fast separation: damping would pull; the force is clamped to zero.
        let f = l.force(-0.0001, 0.0, 10.0);
        assert_eq!(f.normal, 0.0);
        assert!(f.dissipation >= 0.0);
        // The stored energy is the integral of the elastic force.
        let (a, b) = (l.force(-0.003, 0.0, 0.0), l.force(-0.003 - 1e-7, 0.0, 0.0));
        let fd = (b.energy - a.energy) / 1e-7;
        assert!((fd - a.elastic).abs() < 1e-3 * a.elastic);
    }
}
