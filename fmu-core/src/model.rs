//! The contract a model implements to be exported: what it declares, where its states, inputs
//! and solver settings sit in the value array, its right-hand side and its outputs. The generic
//! [`Driver`](crate::driver::Driver) does everything else once for every model: the
//! co-simulation step, input signals and their derivatives, the solver choice and the auto
//! policy, FMU-state save and restore, output derivatives and statistics.
//!
//! A model is physics only: no FMI type appears here. `NX` is the size of its integrated state,
//! `NU` the number of its inputs; both are compile-time constants, so the driver's hot path is
//! monomorphized per model and works on fixed-size vectors.
//!
//! docs/ADDING_A_MODEL.md walks through implementing this trait for a new model.

use std::fmt::Debug;

use nalgebra::SVector;

use crate::error::ModelError;
use crate::ode::Tableau;
use crate::sim::{ModelInfo, StateLayout};

/// Where the driver finds what it reads and writes in the value array (indexed by value
/// reference). Every entry is derived from the model's variable declaration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout<const NU: usize> {
    /// The integrated states x = (q, q̇, W_in, W_diss, …).
    pub states: StateLayout,
    /// The inputs, in the order the model's [`Model::rhs`] receives them.
    pub inputs: [usize; NU],
    /// The solver parameters every model declares.
    pub solver: SolverVrs,
}

/// Value references of the solver parameters (`solver_rtol`, `solver_atol`, `solver_max_step`,
/// `solver`, `solver_max_steps`), which [`crate::sim::TableBuilder::solver_parameters`] declares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SolverVrs {
    /// solver_rtol.
    pub rtol: usize,
    /// solver_atol.
    pub atol: usize,
    /// solver_max_step.
    pub max_step: usize,
    /// solver (0 auto, 1 DOPRI5, 2 BS32, 3 RK4, 4 RKN32, 5 KN32).
    pub solver: usize,
    /// solver_max_steps.
    pub max_steps: usize,
}

impl SolverVrs {
    /// The number of solver parameters.
    pub const COUNT: usize = 5;

    /// The five in the order [`crate::sim::TableBuilder::solver_parameters`] declares them,
    /// from `rtol` on.
    pub const fn from_first(rtol: usize) -> Self {
        SolverVrs {
            rtol,
            atol: rtol + 1,
            max_step: rtol + 2,
            solver: rtol + 3,
            max_steps: rtol + 4,
        }
    }
}

/// What `solver = 0` (auto) runs for rtol ≥ [`crate::ode::SolverChoice::AUTO_BS32_MIN_RTOL`]
/// (below it, auto is Dormand–Prince 5(4) for every model).
#[derive(Debug, Clone, Copy)]
pub enum AutoSolver {
    /// This pair throughout.
    Method(&'static Tableau),
    /// Kutta–Nyström 3(2) or Dormand–Prince 5(4), whichever cost fewer evaluations at new
    /// coordinates per simulated second, decided after every communication step
    /// ([`crate::ode::auto::AutoPolicy`]). For models whose [`Model::Cache`] reuses the
    /// position part of an evaluation.
    CheaperOfKn32AndDopri5,
}

/// State derived from the last evaluations that a model may keep between right-hand-side calls
/// (for example the factorized mass matrix of the last position). It is never saved: a restored
/// or re-parametrized instance calls [`Cache::invalidate`], and an evaluation must compute the
/// same bits with and without it.
pub trait Cache: Clone + Debug + Default + Send {
    /// Forgets what is cached.
    fn invalidate(&mut self) {}
}

/// No cache.
impl Cache for () {}

/// What happens at an event a model's [`Model::event_map`] handles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventOutcome {
    /// The state was mapped; integration continues from it.
    Continue,
    /// The simulation cannot continue (for example the walker fell).
    Terminate,
}

/// A model the driver can export.
///
/// The driver calls, in this order: [`Model::from_parameters`] whenever the parameters may have
/// changed, [`Model::start`] once at the end of initialization, then [`Model::rhs`] for every
/// integrator stage and [`Model::outputs`] whenever the calculated outputs are needed.
pub trait Model<const NX: usize, const NU: usize>:
    Clone + Debug + Default + Send + 'static
{
    /// What the model keeps between evaluations ([`Cache`]); `()` for none.
    type Cache: Cache;

    /// The model's name: its FMU's model identifier and file name, and [`ModelInfo::name`] of
    /// [`Model::info`].
    const NAME: &'static str;

    /// The value references the driver uses.
    const LAYOUT: Layout<NU>;

    /// The nominal value of each state of x, in the order of x: the absolute tolerance of the
    /// adaptive integrator is `atol · nominal[i]` for state i. Declare it with
    /// [`crate::declare::state_nominals`] from the variable table, so that it is the `nominal`
    /// modelDescription.xml gives.
    const NOMINALS: [f64; NX];

    /// The number of quadratures: the last states of x, integrals of the motion that do not
    /// feed back into it (the effort measures, such as ∫τ² dt). The co-simulation steppers leave
    /// them out of their error control ([`crate::ode::Integrator::exclude_from_error_control`]),
    /// so declaring one changes no step and no other state; Model Exchange importers integrate
    /// them like any state.
    const QUADRATURES: usize = 0;

    /// The number of discrete states: the last states of x, after the quadratures, which only
    /// [`Model::event_map`] changes (the right-hand side sets their derivatives to 0). A walking
    /// model keeps its stance leg, counters and contact mode there. They are saved and restored
    /// with x, left out of the co-simulation steppers' error control like the quadratures, and
    /// they are not continuous states of Model Exchange: their variables are outputs (Integer,
    /// Boolean or piecewise-constant Real) whose values Model Exchange keeps in the value array,
    /// where [`crate::sim::Simulation::update_discrete_states`] changes them at events.
    const DISCRETE: usize = 0;

    /// The number P of positions: the first P states are positions, the next P their velocities
    /// (so the Nyström pairs apply).
    const POSITIONS: usize;

    /// The method of `solver = 0`.
    const AUTO: AutoSolver;

    /// Whether a step leaves the calculated outputs to be computed when an importer reads one
    /// (true), or computes them at the end of every step (false). Lazy outputs save the work when
    /// the importer reads few of them between steps.
    const LAZY_OUTPUTS: bool = false;

    /// Whether the integrator's own arithmetic on the state vector is compiled with AVX when the
    /// CPU has it ([`crate::cpu::use_avx`]). Pays for wide states; the results are the same bits.
    const VECTORIZE: bool = false;

    /// The number of event indicators: functions of (t, x, u), continuous along a continuous
    /// phase, whose zero crossings mark where the right-hand side switches (a contact onset) or
    /// a continuous phase ends (a heel strike). Model Exchange importers locate their crossings;
    /// the co-simulation driver does when the model opts in with [`Model::LOCATE_EVENTS`].
    const EVENT_INDICATORS: usize = 0;

    /// Whether the co-simulation step locates the crossings of the event indicators and applies
    /// [`Model::event_map`] there (docs/DESIGN.md, "Events in co-simulation"). False (the
    /// default): the indicators serve Model Exchange importers only and a step integrates
    /// straight through, as it always did (bit for bit).
    ///
    /// When true, after each accepted internal step from t_a to t_b the driver evaluates the
    /// indicators at t_b; indicator i has crossed when z_i(t_a) ≠ 0 and z_i(t_b) is 0 or of the
    /// other sign (either direction: a model that wants one direction only, or needs its
    /// indicator re-armed after an event, says so in its indicator; see the contract of
    /// [`Model::event_map`]). An indicator exactly 0 at a step's start does not trigger. The
    /// earliest crossing is located on the step's cubic Hermite interpolant to 1e-10 s
    /// ([`crate::driver::EVENT_TIME_TOL`]), the step is redone by the stepper up to the event
    /// time, `event_map` maps the state there and the stepper restarts from it. At most
    /// [`crate::driver::MAX_EVENTS_PER_STEP`] events per communication step; at most
    /// [`crate::driver::MAX_LOCATED_INDICATORS`] indicators.
    const LOCATE_EVENTS: bool = false;

    /// The declaration: name, documentation, every variable and the default experiment.
    fn info() -> ModelInfo;

    /// The model for the parameters in `values` (indexed by value reference), or why they are
    /// invalid. The solver parameters are checked by the driver.
    fn from_parameters(values: &[f64]) -> Result<Self, ModelError>;

    /// Model-specific initialization at `t0`: checks the start values of the states and may
    /// replace those declared `initial = "approx"` (for example by a static equilibrium), and
    /// sets outputs that are fixed from initialization on. The works W_in and W_diss start at
    /// their start values (0 unless the importer set others).
    fn start(&self, values: &mut [f64], t0: f64) -> Result<(), ModelError>;

    /// dx = f(t, x, u) for the inputs `u` (in the order of [`Layout::inputs`]). Must not allocate;
    /// returns an error for a state that is not physical.
    fn rhs(
        &self,
        cache: &mut Self::Cache,
        t: f64,
        x: &SVector<f64, NX>,
        u: &[f64; NU],
        dx: &mut SVector<f64, NX>,
    ) -> Result<(), ModelError>;

    /// Writes every calculated output at (t, x, u) into `values`. Must not allocate.
    fn outputs(
        &self,
        cache: &mut Self::Cache,
        t: f64,
        x: &SVector<f64, NX>,
        u: &[f64; NU],
        values: &mut [f64],
    ) -> Result<(), ModelError>;

    /// The event indicators at (t, x, u) into `z` ([`Model::EVENT_INDICATORS`] entries); a
    /// model without events writes nothing.
    fn event_indicators(
        &self,
        _t: f64,
        _x: &SVector<f64, NX>,
        _u: &[f64; NU],
        _z: &mut [f64],
    ) -> Result<(), ModelError> {
        Ok(())
    }

    /// The first instant after `t` at which the right-hand side switches as a function of time
    /// alone (a time event), if there is one. Model Exchange importers stop their integration
    /// there; a model whose right-hand side is smooth in t has none.
    fn next_time_event(&self, _t: f64) -> Option<f64> {
        None
    }

    /// Model Exchange: the event [`Model::event_map`] has to apply at (t, x, u) now, if any: the
    /// index of an indicator whose condition holds (a foot at or below the floor while the
    /// strike is armed, say). The importer enters event mode when it saw an indicator change
    /// sign; fmi2NewDiscreteStates then asks this until it answers None (at most
    /// [`crate::driver::MAX_EVENTS_PER_STEP`] times). Must agree with the indicators: after
    /// `event_map(i)` the condition of `i` no longer holds. A model without events has none.
    fn pending_event(
        &self,
        _t: f64,
        _x: &SVector<f64, NX>,
        _u: &[f64; NU],
    ) -> Result<Option<usize>, ModelError> {
        Ok(None)
    }

    /// Maps the state across the event whose indicator `index` crossed zero at `t`, with the
    /// inputs `u` there (for example an impact and the relabelling of the legs, where what
    /// follows the impact depends on the accelerations the inputs give). A model without events has no index to map.
    ///
    /// With [`Model::LOCATE_EVENTS`], `t` is within 1e-10 s after the crossing (the indicator
    /// there is 0 or already of the new sign), and the driver compares the indicators after the
    /// map with their values at the end of the next internal step. So the map must leave every
    /// indicator where the continuing motion does not cross zero again at once: an indicator
    /// that would (a foot height that is 0 or slightly negative after the impact, rising) is
    /// disarmed by the model itself, with discrete state kept in x and changed here (an armed
    /// flag, or the time of the last event with a minimum time before the indicator counts
    /// again). Discrete state lives in entries of x whose derivative the right-hand side sets to
    /// 0: it is then saved and restored with the FMU state like every state, and the steppers'
    /// error estimates of it are exactly 0 (it still counts in the mean of their RMS norm).
    fn event_map(
        &self,
        _index: usize,
        _t: f64,
        _x: &mut SVector<f64, NX>,
        _u: &[f64; NU],
    ) -> Result<EventOutcome, ModelError> {
        Err(ModelError::InvalidParameter {
            name: "event indicator",
            value: f64::NAN,
            reason: "this model declares no events",
        })
    }
}
