//! Typed errors of the models and the integrators. The FMU layer maps each of them to an FMI
//! status in one place (`fmu-runtime`'s instance).

use thiserror::Error;

/// A model refused to evaluate: the state or the parameters are not physical.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ModelError {
    /// A spring section length xi (m) is zero or negative: the link has collapsed.
    #[error("spring section xi[{link}] = {value} m is not positive: the link spring has collapsed (non-physical state)")]
    NonPhysicalLength {
        /// 1-based link number.
        link: usize,
        /// The offending length in m.
        value: f64,
    },
    /// The mass matrix lost positive definiteness (non-physical parameters or state).
    #[error("the mass matrix is not positive definite")]
    MassMatrixNotPositiveDefinite,
    /// A state, input or result is NaN or infinite.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// What was not finite.
        what: &'static str,
    },
    /// A parameter is out of its physical range.
    #[error("parameter {name} = {value} is invalid: {reason}")]
    InvalidParameter {
        /// Parameter name as in the FMU interface.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
    /// An event has no physically consistent outcome (a heel strike whose every contact case
    /// would need the floor to pull, say); `values` are the numbers that decided it, as `what`
    /// names them.
    #[error("{what}: {values:?}")]
    Inconsistent {
        /// What has no consistent outcome, and what the four numbers are.
        what: &'static str,
        /// The deciding numbers.
        values: [f64; 4],
    },
    /// An iterative solve (static equilibrium) did not converge.
    #[error("{what} did not converge in {iterations} iterations (residual {residual})")]
    NoConvergence {
        /// What was being solved.
        what: &'static str,
        /// Iterations taken.
        iterations: u32,
        /// Final residual norm.
        residual: f64,
    },
}

/// An integrator could not reach the requested time.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum IntegratorError {
    /// The step size fell below what double precision resolves at time t.
    #[error("step size {h} s underflowed at t = {t} s: the problem is too stiff or the tolerance too tight")]
    StepSizeTooSmall {
        /// Time in s of the last accepted state.
        t: f64,
        /// The step size that was too small, in s.
        h: f64,
    },
    /// The maximum number of internal steps of one call was reached.
    #[error("maximum number of steps ({max_steps}) reached at t = {t} s: raise max_steps or loosen the tolerance")]
    MaxStepsExceeded {
        /// Time in s of the last accepted state.
        t: f64,
        /// The limit.
        max_steps: u64,
    },
    /// The model refused a state even at the smallest step.
    #[error("at t = {t} s: {source}")]
    Model {
        /// Time in s of the last accepted state.
        t: f64,
        /// The model's reason.
        source: ModelError,
    },
    /// Settings that cannot be used.
    #[error("invalid integrator settings: {reason}")]
    InvalidSettings {
        /// What is wrong.
        reason: &'static str,
    },
    /// The target time is behind the current time or not finite.
    #[error("cannot integrate from t = {t} s to t_end = {t_end} s")]
    InvalidTarget {
        /// Current time in s.
        t: f64,
        /// Requested time in s.
        t_end: f64,
    },
    /// The model's event map ended the simulation ([`crate::model::EventOutcome::Terminate`])
    /// at the event of indicator `index` located at `t`; the state is the mapped one at `t`.
    #[error("the model ended the simulation at the event of indicator {index} at t = {t} s")]
    Terminated {
        /// Time in s of the event (the last successful time).
        t: f64,
        /// The event indicator that crossed zero.
        index: usize,
    },
    /// One communication step located more events than [`crate::driver::MAX_EVENTS_PER_STEP`]
    /// (chattering, or a Zeno sequence of events the model does not stop): the state is kept at
    /// the last event handled.
    #[error("more than {max_events} events in one communication step, the last at t = {t} s: the model chatters (see docs/ADDING_A_MODEL.md on re-arming an event indicator)")]
    TooManyEvents {
        /// Time in s of the last event handled (the last successful time).
        t: f64,
        /// The limit.
        max_events: usize,
    },
}

impl IntegratorError {
    /// Whether the simulation can go on after this failure. Only a spent step budget
    /// ([`IntegratorError::MaxStepsExceeded`]) leaves a sound state from which the same settings
    /// get further: a shorter communication step from a restored state spends less of the budget
    /// per call. A collapsed or non-physical state, a non-finite value and a step size that
    /// underflowed mean the model cannot be integrated on from where it stopped; so do a model
    /// that ended the simulation at an event and one that chatters.
    pub fn is_recoverable(&self) -> bool {
        matches!(self, IntegratorError::MaxStepsExceeded { .. })
    }

    /// Time of the last accepted state, where the error carries one.
    pub fn last_successful_time(&self) -> Option<f64> {
        match *self {
            IntegratorError::StepSizeTooSmall { t, .. }
            | IntegratorError::MaxStepsExceeded { t, .. }
            | IntegratorError::Model { t, .. }
            | IntegratorError::InvalidTarget { t, .. }
            | IntegratorError::Terminated { t, .. }
            | IntegratorError::TooManyEvents { t, .. } => Some(t),
            IntegratorError::InvalidSettings { .. } => None,
        }
    }
}
