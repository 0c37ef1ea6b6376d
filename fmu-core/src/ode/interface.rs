//! The interface every stepper shares: the system it integrates ([`OdeSystem`]), the stepper
//! itself ([`Stepper`]) and the counters it keeps ([`Stats`]).

use nalgebra::SVector;

use crate::error::{IntegratorError, ModelError};

/// A first-order system `x' = f(t, x)` of fixed dimension `N`.
pub trait OdeSystem<const N: usize> {
    /// Writes `f(t, x)` into every component of `dx` (whose old content is arbitrary). Must not
    /// allocate. Returns a [`ModelError`] for a state that
    /// is not physical (for example a collapsed spring), never a silent continuation.
    fn rhs(
        &mut self,
        t: f64,
        x: &SVector<f64, N>,
        dx: &mut SVector<f64, N>,
    ) -> Result<(), ModelError>;

    /// For a mechanical system: the number P of positions, when the first P states are
    /// positions and the next P their time derivatives (velocities), so that the first P entries
    /// of `dx` are always the velocities `x[P..2P]`. 0 (the default) for a general system. A
    /// Runge–Kutta–Nyström pair ([`Tableau::nystrom`]) needs P > 0.
    ///
    /// [`Tableau::nystrom`]: super::Tableau::nystrom
    const POSITIONS: usize = 0;
}

/// Counters a caller can read after (or between) calls of [`Stepper::advance_to`]. They are
/// cumulative over the life of the stepper until [`Stats::reset`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted internal steps.
    pub accepted: u64,
    /// Rejected internal steps (error estimate above tolerance, or a stage state that was not
    /// physical).
    pub rejected: u64,
    /// Right-hand-side evaluations.
    pub rhs_evals: u64,
}

impl Stats {
    /// Sets every counter to zero.
    pub fn reset(&mut self) {
        *self = Stats::default();
    }
}

/// The common interface of all steppers.
pub trait Stepper<const N: usize> {
    /// Current time in s.
    fn t(&self) -> f64;
    /// Current state.
    fn x(&self) -> &SVector<f64, N>;
    /// Replaces time and state, and forgets everything derived from the old state (the FSAL
    /// stage). Call it when the state or the right-hand side changes discontinuously, for
    /// example when an input changes.
    fn reset_to(&mut self, t: f64, x: SVector<f64, N>);
    /// Forgets the cached FSAL stage (the right-hand side changed, e.g. new inputs) but keeps the
    /// step-size history.
    fn invalidate_rhs_cache(&mut self);
    /// Integrates from `t()` to exactly `t_end`. On error the stepper is left at the last accepted
    /// state (`t()` is the last successful time).
    fn advance_to<S: OdeSystem<N>>(
        &mut self,
        sys: &mut S,
        t_end: f64,
    ) -> Result<(), IntegratorError>;
    /// Step statistics.
    fn stats(&self) -> &Stats;
}
