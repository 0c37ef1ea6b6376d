//! ODE steppers that land exactly on a requested stop time.
//!
//! Two kinds of stepper share one interface, [`Stepper::advance_to`]:
//! - [`AdaptiveStepper`]: an embedded explicit Runge–Kutta pair with error control
//!   (Dormand–Prince 5(4) and Bogacki–Shampine 3(2), FSAL, or for a mechanical system the
//!   Runge–Kutta–Nyström 3(2) pair [`RKN32`], FSAL, and the Kutta–Nyström 3(2) pair [`KN32`]),
//!   relative and absolute tolerance, a maximum step, a maximum step count per call, and a typed
//!   error when the step size underflows;
//! - [`ImplicitStepper`]: the adaptive L-stable implicit one-step method TR-BDF2 for stiff
//!   systems, with simplified Newton on a finite-difference Jacobian it reuses across steps;
//! - [`Rk4Stepper`]: the classical fixed-step fourth-order Runge–Kutta method.
//!
//! A stepper owns the state `x(t)` and moves it to `t_end` exactly: the last internal step is
//! shortened so that `t == t_end` bit for bit afterwards (`t` is assigned, never accumulated).
//! No method allocates: states are fixed-size nalgebra vectors and the stage buffers live in
//! the stepper.
//!
//! The parts, one file each:
//! - the interface every stepper shares: [`OdeSystem`], [`Stepper`] and [`Stats`];
//! - the coefficients of the embedded pairs: [`Tableau`], [`Nystrom`], [`DOPRI5`], [`BS32`],
//!   [`RKN32`], [`KN32`];
//! - the adaptive stepper and its step-size control: [`AdaptiveStepper`], [`AdaptiveSettings`],
//!   [`AdaptiveSnapshot`];
//! - the implicit stepper [`ImplicitStepper`], its counters [`ImplicitCounts`] and its complete
//!   state [`ImplicitSnapshot`];
//! - the step-size control both adaptive steppers share (`control`: the step factors, landing
//!   on the end of a call, the weighted RMS norm, the initial step estimate);
//! - the fixed-step stepper [`Rk4Stepper`];
//! - the `solver` parameter and the stepper a model holds: [`SolverChoice`], [`Integrator`];
//! - the saved format of an [`Integrator`] as f64 words ([`Integrator::save_words`],
//!   [`Integrator::restore_words`]).

mod adaptive;
pub mod auto;
mod choice;
mod control;
mod implicit;
mod interface;
mod rk4;
mod saved;
mod tableau;

pub use adaptive::{AdaptiveSettings, AdaptiveSnapshot, AdaptiveStepper};
pub use choice::{Integrator, SolverChoice};
pub use implicit::{ImplicitCounts, ImplicitSnapshot, ImplicitStepper};
pub use interface::{OdeSystem, Stats, Stepper};
pub use rk4::Rk4Stepper;
pub use tableau::{Nystrom, Tableau, BS32, DOPRI5, KN32, RKN32};

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_implicit;
