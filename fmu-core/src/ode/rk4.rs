//! The classical fixed-step fourth-order Runge–Kutta stepper [`Rk4Stepper`].

use nalgebra::SVector;

use super::{OdeSystem, Stats, Stepper};
use crate::error::{IntegratorError, ModelError};

/// The classical fourth-order Runge–Kutta method with a fixed step `h`. A call of
/// [`Stepper::advance_to`] divides `[t, t_end]` into `ceil((t_end − t)/h)` equal steps, so it lands
/// exactly.
#[derive(Debug, Clone)]
pub struct Rk4Stepper<const N: usize> {
    h: f64,
    t: f64,
    x: SVector<f64, N>,
    stats: Stats,
}

impl<const N: usize> Rk4Stepper<N> {
    /// A fixed-step RK4 stepper with step `h` (s) starting at `(t0, x0)`.
    pub fn new(h: f64, t0: f64, x0: SVector<f64, N>) -> Result<Self, IntegratorError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(IntegratorError::InvalidSettings {
                reason: "RK4 step must be positive and finite",
            });
        }
        Ok(Rk4Stepper {
            h,
            t: t0,
            x: x0,
            stats: Stats::default(),
        })
    }

    /// The nominal step in s.
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Mutable statistics.
    pub fn stats_mut(&mut self) -> &mut Stats {
        &mut self.stats
    }

    /// One RK4 step of size `h` from `(t, x)`.
    pub fn single_step<S: OdeSystem<N>>(
        sys: &mut S,
        stats: &mut Stats,
        t: f64,
        x: &SVector<f64, N>,
        h: f64,
    ) -> Result<SVector<f64, N>, ModelError> {
        let mut k1 = SVector::zeros();
        let mut k2 = SVector::zeros();
        let mut k3 = SVector::zeros();
        let mut k4 = SVector::zeros();
        sys.rhs(t, x, &mut k1)?;
        sys.rhs(t + 0.5 * h, &(x + k1 * (0.5 * h)), &mut k2)?;
        sys.rhs(t + 0.5 * h, &(x + k2 * (0.5 * h)), &mut k3)?;
        sys.rhs(t + h, &(x + k3 * h), &mut k4)?;
        stats.rhs_evals += 4;
        stats.accepted += 1;
        Ok(x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0))
    }
}

impl<const N: usize> Stepper<N> for Rk4Stepper<N> {
    fn t(&self) -> f64 {
        self.t
    }

    fn x(&self) -> &SVector<f64, N> {
        &self.x
    }

    fn reset_to(&mut self, t: f64, x: SVector<f64, N>) {
        self.t = t;
        self.x = x;
    }

    fn invalidate_rhs_cache(&mut self) {}

    fn stats(&self) -> &Stats {
        &self.stats
    }

    fn advance_to<S: OdeSystem<N>>(
        &mut self,
        sys: &mut S,
        t_end: f64,
    ) -> Result<(), IntegratorError> {
        if !t_end.is_finite() || t_end < self.t {
            return Err(IntegratorError::InvalidTarget { t: self.t, t_end });
        }
        let t0 = self.t;
        let span = t_end - t0;
        if span == 0.0 {
            return Ok(());
        }
        let n = ((span / self.h) * (1.0 - 1e-12)).ceil().max(1.0) as u64;
        let h = span / n as f64;
        for i in 0..n {
            let t = if i == 0 {
                t0
            } else {
                t0 + span * (i as f64 / n as f64)
            };
            let x = Self::single_step(sys, &mut self.stats, t, &self.x, h)
                .map_err(|source| IntegratorError::Model { t, source })?;
            self.x = x;
            self.t = if i + 1 == n {
                t_end
            } else {
                t0 + span * ((i + 1) as f64 / n as f64)
            };
        }
        Ok(())
    }
}
