//! The `solver` parameter of the models ([`SolverChoice`]) and the stepper a model holds
//! ([`Integrator`]), built from the choice by [`Integrator::for_choice`].

use nalgebra::SVector;

use super::{
    AdaptiveSettings, AdaptiveStepper, ImplicitStepper, OdeSystem, Rk4Stepper, Stats, Stepper,
    Tableau,
};
use super::{BS32, DOPRI5, KN32, RKN32};
use crate::error::IntegratorError;

/// Either kind of stepper, as the models hold them, with its complete state as f64 words for
/// saved FMU states.
#[derive(Debug, Clone)]
pub enum Integrator<const N: usize> {
    /// An adaptive embedded pair.
    Adaptive(AdaptiveStepper<N>),
    /// Fixed-step RK4.
    Rk4(Rk4Stepper<N>),
    /// The implicit TR-BDF2 stepper.
    Implicit(ImplicitStepper<N>),
}

/// The `solver` parameter of the models: which stepper integrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolverChoice {
    /// A lower-order pair to start with for rtol ≥ [`SolverChoice::AUTO_BS32_MIN_RTOL`]
    /// (Bogacki–Shampine 3(2), or Kutta–Nyström 3(2) where the model says; a model may then
    /// switch by cost; its docs say), else Dormand–Prince 5(4).
    Auto = 0,
    /// Dormand–Prince 5(4).
    Dopri5 = 1,
    /// Bogacki–Shampine 3(2).
    Bs32 = 2,
    /// Fixed-step RK4 with step `solver_max_step`.
    Rk4 = 3,
    /// The Runge–Kutta–Nyström 3(2) pair [`RKN32`] (a mechanical system only).
    Rkn32 = 4,
    /// The Kutta–Nyström 3(2) pair [`KN32`] (a mechanical system only).
    Kn32 = 5,
    /// The L-stable implicit TR-BDF2 stepper [`ImplicitStepper`] (for stiff systems).
    TrBdf2 = 6,
}

impl SolverChoice {
    /// Below this relative tolerance `Auto` uses Dormand–Prince 5(4): a tight tolerance asks for
    /// accuracy, and at equal tolerance the 5(4) pair is the more accurate one. At and above it
    /// `Auto` starts on a lower-order pair: Bogacki–Shampine 3(2) (hence the name) in KneeExo4Bar,
    /// Kutta–Nyström 3(2) in PassiveExo5.
    pub const AUTO_BS32_MIN_RTOL: f64 = 1e-7;

    /// From the Integer parameter value; None for anything but 0, 1, 2, 3, 4, 5, 6.
    pub fn from_code(code: f64) -> Option<Self> {
        if code.fract() != 0.0 {
            return None;
        }
        match code as i64 {
            0 => Some(SolverChoice::Auto),
            1 => Some(SolverChoice::Dopri5),
            2 => Some(SolverChoice::Bs32),
            3 => Some(SolverChoice::Rk4),
            4 => Some(SolverChoice::Rkn32),
            5 => Some(SolverChoice::Kn32),
            6 => Some(SolverChoice::TrBdf2),
            _ => None,
        }
    }
}

impl<const N: usize> Integrator<N> {
    /// The stepper `choice` asks for, at `(t0, x0)`, with the absolute tolerance
    /// `settings.atol · nominal[i]` on component i: RK4 with the step `settings.max_step`;
    /// `Auto` starts with the lower-order pair `auto_low` ([`BS32`], or [`KN32`] for a model
    /// whose evaluations reuse their position part) for rtol ≥
    /// [`SolverChoice::AUTO_BS32_MIN_RTOL`] and Dormand–Prince 5(4) below.
    pub fn for_choice(
        choice: SolverChoice,
        auto_low: &'static Tableau,
        settings: AdaptiveSettings,
        nominal: &[f64; N],
        t0: f64,
        x0: SVector<f64, N>,
    ) -> Result<Self, IntegratorError> {
        Ok(match choice {
            SolverChoice::Rk4 => Integrator::Rk4(Rk4Stepper::new(settings.max_step, t0, x0)?),
            SolverChoice::Dopri5 => {
                Integrator::Adaptive(AdaptiveStepper::new(&DOPRI5, settings, nominal, t0, x0)?)
            }
            SolverChoice::Bs32 => {
                Integrator::Adaptive(AdaptiveStepper::new(&BS32, settings, nominal, t0, x0)?)
            }
            SolverChoice::Rkn32 => {
                Integrator::Adaptive(AdaptiveStepper::new(&RKN32, settings, nominal, t0, x0)?)
            }
            SolverChoice::Kn32 => {
                Integrator::Adaptive(AdaptiveStepper::new(&KN32, settings, nominal, t0, x0)?)
            }
            SolverChoice::TrBdf2 => {
                Integrator::Implicit(ImplicitStepper::new(settings, nominal, t0, x0)?)
            }
            SolverChoice::Auto => {
                let tab = if settings.rtol >= SolverChoice::AUTO_BS32_MIN_RTOL {
                    auto_low
                } else {
                    &DOPRI5
                };
                Integrator::Adaptive(AdaptiveStepper::new(tab, settings, nominal, t0, x0)?)
            }
        })
    }

    /// Leaves the components from `first` on out of the step-size control: quadratures,
    /// integrals of the motion that do not feed back into it (as CVODE treats its quadratures by
    /// default). They are integrated by the same steps, so their error follows from the
    /// controlled states', and adding them changes no step and no other component's value. RK4
    /// has no error control.
    pub fn exclude_from_error_control(&mut self, first: usize) {
        match self {
            Integrator::Adaptive(st) => st.exclude_from_error_control(first),
            Integrator::Rk4(_) => {}
            Integrator::Implicit(st) => st.exclude_from_error_control(first),
        }
    }

    /// Current time in s.
    pub fn t(&self) -> f64 {
        match self {
            Integrator::Adaptive(st) => st.t(),
            Integrator::Rk4(st) => st.t(),
            Integrator::Implicit(st) => st.t(),
        }
    }

    /// Current state.
    pub fn x(&self) -> &SVector<f64, N> {
        match self {
            Integrator::Adaptive(st) => st.x(),
            Integrator::Rk4(st) => st.x(),
            Integrator::Implicit(st) => st.x(),
        }
    }

    /// Integrates to exactly `t_end` ([`Stepper::advance_to`]).
    pub fn advance_to<S: OdeSystem<N>>(
        &mut self,
        sys: &mut S,
        t_end: f64,
    ) -> Result<(), IntegratorError> {
        match self {
            Integrator::Adaptive(st) => st.advance_to(sys, t_end),
            Integrator::Rk4(st) => st.advance_to(sys, t_end),
            Integrator::Implicit(st) => st.advance_to(sys, t_end),
        }
    }

    /// One accepted internal step towards `t_end`, landing on it as [`Stepper::advance_to`]
    /// does ([`AdaptiveStepper::step_toward`], [`ImplicitStepper::step_toward`]; RK4 takes the
    /// first of the `ceil((t_end − t)/h)` equal steps its `advance_to` would divide the rest
    /// into).
    pub fn step_toward<S: OdeSystem<N>>(
        &mut self,
        sys: &mut S,
        t_end: f64,
    ) -> Result<(), IntegratorError> {
        match self {
            Integrator::Adaptive(st) => st.step_toward(sys, t_end),
            Integrator::Rk4(st) => {
                let span = t_end - st.t();
                let n = ((span / st.h()) * (1.0 - 1e-12)).ceil().max(1.0);
                let to = if n <= 1.0 { t_end } else { st.t() + span / n };
                st.advance_to(sys, to)
            }
            Integrator::Implicit(st) => st.step_toward(sys, t_end),
        }
    }

    /// Restarts at `(t, x)` after a discontinuity of the state (an event map): no FSAL stage, a
    /// fresh initial step-size estimate ([`AdaptiveStepper::restart`],
    /// [`ImplicitStepper::restart`]); RK4 starts its grid anew at `t`.
    pub fn restart(&mut self, t: f64, x: SVector<f64, N>) {
        match self {
            Integrator::Adaptive(st) => st.restart(t, x),
            Integrator::Rk4(st) => st.reset_to(t, x),
            Integrator::Implicit(st) => st.restart(t, x),
        }
    }

    /// Step statistics.
    pub fn stats(&self) -> Stats {
        match self {
            Integrator::Adaptive(st) => *st.stats(),
            Integrator::Rk4(st) => *st.stats(),
            Integrator::Implicit(st) => *st.stats(),
        }
    }
}
