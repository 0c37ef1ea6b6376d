//! The one co-simulation driver: implements [`Simulation`] for every [`Model`].
//!
//! It reads the parameters and the solver settings, initializes, steps the integrator to each
//! communication point with the inputs the importer set (and their derivatives), keeps the first
//! stage of the next step when the inputs continue unchanged, runs the auto policy, computes
//! output derivatives, and saves and restores its state. A model supplies only its physics
//! ([`Model`]).

use nalgebra::SVector;

use crate::error::{IntegratorError, ModelError};
use crate::model::{AutoSolver, Cache, EventOutcome, Model};
use crate::ode::auto::AutoPolicy;
use crate::ode::{
    AdaptiveSettings, AdaptiveStepper, Integrator, OdeSystem, SolverChoice, Stats, Stepper, KN32,
};
use crate::sim::{DiscreteUpdate, InputSignal, Role, Simulation, VarType};

/// A simulation of the model `M` (state size `NX`, `NU` inputs) behind [`Simulation`].
#[derive(Debug, Clone)]
pub struct Driver<M: Model<NX, NU>, const NX: usize, const NU: usize> {
    model: M,
    cache: M::Cache,
    integrator: Option<Integrator<NX>>,
    /// Inputs the integrator's cached first stage was computed with (the last step's).
    fsal_inputs: Option<InputSignal<NU>>,
    /// The method choice of `solver = 0` for [`AutoSolver::CheaperOfKn32AndDopri5`].
    auto: Option<AutoPolicy>,
    /// Buffers of [`Simulation::output_derivatives`], made at its first call.
    differences: Scratch,
    /// The time of Model Exchange evaluations (fmi2SetTime); None for co-simulation, where the
    /// integrator keeps the time.
    me_time: Option<f64>,
}

/// [`Differences`] made on first use and not copied with the driver (an FMU state need not
/// carry scratch buffers).
#[derive(Debug, Default)]
struct Scratch(Option<Box<Differences>>);

impl Clone for Scratch {
    fn clone(&self) -> Self {
        Scratch(None)
    }
}

/// What output derivatives by central differences need: the calculated outputs, and two value
/// arrays for the outputs ahead and behind.
#[derive(Debug)]
struct Differences {
    outputs: Vec<usize>,
    plus: Vec<f64>,
    minus: Vec<f64>,
}

impl<M: Model<NX, NU>, const NX: usize, const NU: usize> Default for Driver<M, NX, NU> {
    fn default() -> Self {
        Self::new()
    }
}

/// The model and its inputs over one communication step, as the integrator's ODE system.
struct System<'a, M: Model<NX, NU>, const NX: usize, const NU: usize> {
    model: &'a M,
    inputs: &'a InputSignal<NU>,
    /// The inputs when they are constant over the step (no input derivatives), so that a stage
    /// need not evaluate them (the same bits as evaluating them).
    held: Option<[f64; NU]>,
    cache: &'a mut M::Cache,
}

impl<'a, M: Model<NX, NU>, const NX: usize, const NU: usize> System<'a, M, NX, NU> {
    fn new(model: &'a M, inputs: &'a InputSignal<NU>, cache: &'a mut M::Cache) -> Self {
        let held = inputs.is_constant().then(|| inputs.at(inputs.t0));
        System {
            model,
            inputs,
            held,
            cache,
        }
    }
}

impl<M: Model<NX, NU>, const NX: usize, const NU: usize> OdeSystem<NX> for System<'_, M, NX, NU> {
    const POSITIONS: usize = M::POSITIONS;

    #[inline(always)]
    fn rhs(
        &mut self,
        t: f64,
        x: &SVector<f64, NX>,
        dx: &mut SVector<f64, NX>,
    ) -> Result<(), ModelError> {
        match &self.held {
            Some(u) => self.model.rhs(self.cache, t, x, u, dx),
            None => {
                let u = self.inputs.at(t);
                self.model.rhs(self.cache, t, x, &u, dx)
            }
        }
    }
}

/// `st.advance_to(sys, t_end)`, compiled with AVX for a model with [`Model::VECTORIZE`] when the
/// CPU has it (the stage and error arithmetic on the state then takes four lanes; no FMA, so the
/// results are the same bits).
#[inline]
fn advance<M: Model<NX, NU>, const NX: usize, const NU: usize>(
    st: &mut AdaptiveStepper<NX>,
    sys: &mut System<'_, M, NX, NU>,
    t_end: f64,
) -> Result<(), IntegratorError> {
    #[cfg(target_arch = "x86_64")]
    if M::VECTORIZE && crate::cpu::use_avx() {
        // SAFETY: the CPU has AVX (checked by use_avx).
        return unsafe { advance_avx(st, sys, t_end) };
    }
    st.advance_to(sys, t_end)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn advance_avx<M: Model<NX, NU>, const NX: usize, const NU: usize>(
    st: &mut AdaptiveStepper<NX>,
    sys: &mut System<'_, M, NX, NU>,
    t_end: f64,
) -> Result<(), IntegratorError> {
    st.advance_to(sys, t_end)
}

/// The most events one communication step handles with [`Model::LOCATE_EVENTS`]: the next one
/// fails the step with [`IntegratorError::TooManyEvents`] (chattering or a Zeno sequence), the
/// state kept at the last accepted internal step before it.
pub const MAX_EVENTS_PER_STEP: usize = 100;

/// The located event time is within this many seconds after the crossing of the step's dense
/// output: the root finder's final bracket is at most half of it wide (at times beyond 1e5 s
/// the rounding of t, 4 ulp, when that is larger), and an event within the other half of the
/// end of an internal step is moved to that end (so that no sliver of a step below the
/// stepper's smallest is left before a communication point).
pub const EVENT_TIME_TOL: f64 = 1e-10;

/// The most event indicators a model with [`Model::LOCATE_EVENTS`] may declare (the driver
/// keeps their values in fixed arrays of this size).
pub const MAX_LOCATED_INDICATORS: usize = 16;

/// The cubic Hermite interpolant at `t` of the step from `(ta, xa)` with slope `fa` to
/// `(tb, xb)` with slope `fb`: third order (local error O(h⁴)), exact at both ends, C¹ across
/// steps, and it needs no stage of the method, so it serves every stepper alike.
fn hermite<const NX: usize>(
    (ta, xa, fa): (f64, &SVector<f64, NX>, &SVector<f64, NX>),
    (tb, xb, fb): (f64, &SVector<f64, NX>, &SVector<f64, NX>),
    t: f64,
) -> SVector<f64, NX> {
    let h = tb - ta;
    let s = (t - ta) / h;
    let (s2, s3) = (s * s, s * s * s);
    xa * (2.0 * s3 - 3.0 * s2 + 1.0)
        + fa * (h * (s3 - 2.0 * s2 + s))
        + xb * (3.0 * s2 - 2.0 * s3)
        + fb * (h * (s3 - s2))
}

/// Whether an indicator went from `za` to `zb` across zero: `za` not 0 (an indicator exactly 0
/// at the start never triggers) and `zb` 0 or of the other sign.
#[inline]
fn crossed(za: f64, zb: f64) -> bool {
    za != 0.0 && (zb == 0.0 || (za > 0.0) != (zb > 0.0))
}

/// The earliest time in (a, b] where `g` reaches zero or the sign opposite to `ga`, to half of
/// [`EVENT_TIME_TOL`]: the right end of the final bracket of the Illinois method (regula falsi
/// whose retained end has its value halved when it is retained twice), with a bisection whenever
/// two iterations did not halve the bracket. `g(a) = ga` ≠ 0, `g(b) = gb` is 0 or of the other
/// sign. Errors of `g` are passed on.
fn illinois(
    mut a: f64,
    mut ga: f64,
    mut b: f64,
    mut gb: f64,
    mut g: impl FnMut(f64) -> Result<f64, IntegratorError>,
) -> Result<f64, IntegratorError> {
    let tol = (0.5 * EVENT_TIME_TOL).max(4.0 * f64::EPSILON * b.abs());
    let mut retained = 0i32;
    let mut width = b - a;
    let mut iterations = 0u32;
    while gb != 0.0 && b - a > tol && iterations < 200 {
        iterations += 1;
        let secant = (a * gb - b * ga) / (gb - ga);
        let even = iterations & 1 == 0;
        let m = if even && b - a > 0.5 * width {
            0.5 * (a + b)
        } else if secant > a && secant < b {
            secant
        } else {
            0.5 * (a + b)
        };
        if even {
            width = b - a;
        }
        if !(m > a && m < b) {
            break;
        }
        let gm = g(m)?;
        if gm != 0.0 && (gm > 0.0) == (ga > 0.0) {
            a = m;
            ga = gm;
            if retained < 0 {
                gb *= 0.5;
            }
            retained = -1;
        } else {
            b = m;
            gb = gm;
            if retained > 0 {
                ga *= 0.5;
            }
            retained = 1;
        }
    }
    Ok(b)
}

/// A co-simulation step to `t_end` that locates the crossings of the event indicators
/// ([`Model::LOCATE_EVENTS`]): one accepted internal step at a time, the indicators checked at
/// its end; at a crossing the earliest root on the cubic Hermite interpolant of the step (slopes
/// f evaluated at both ends), the step redone by the stepper from its start to that time (the
/// state there has the accuracy of the method, not of the interpolant), the model's event map,
/// and a restart of the stepper (no FSAL stage, a fresh step-size estimate). An event found at
/// `t_end` is handled in this step: the next starts from the mapped state.
fn advance_locating_events<M: Model<NX, NU>, const NX: usize, const NU: usize>(
    integ: &mut Integrator<NX>,
    sys: &mut System<'_, M, NX, NU>,
    t_end: f64,
) -> Result<(), IntegratorError> {
    let n = M::EVENT_INDICATORS;
    if n > MAX_LOCATED_INDICATORS {
        return Err(IntegratorError::InvalidSettings {
            reason: "more event indicators than the driver locates (MAX_LOCATED_INDICATORS)",
        });
    }
    if !t_end.is_finite() || t_end < integ.t() {
        return Err(IntegratorError::InvalidTarget {
            t: integ.t(),
            t_end,
        });
    }
    let max_steps = match integ {
        Integrator::Adaptive(st) => st.settings().max_steps,
        Integrator::Implicit(st) => st.settings().max_steps,
        Integrator::Rk4(_) => u64::MAX,
    };
    let steps = |i: &Integrator<NX>| i.stats().accepted + i.stats().rejected;
    let first_step = steps(integ);
    let indicators = |sys: &mut System<'_, M, NX, NU>, t: f64, x: &SVector<f64, NX>| {
        let mut z = [0.0; MAX_LOCATED_INDICATORS];
        let u = sys.held.unwrap_or_else(|| sys.inputs.at(t));
        sys.model
            .event_indicators(t, x, &u, &mut z[..n])
            .map_err(|source| IntegratorError::Model { t, source })?;
        Ok::<_, IntegratorError>(z)
    };
    // The inputs change at a communication point, and an indicator that depends on them (a
    // contact force) can jump across zero there, where no step sees it cross: the events whose
    // condition holds at the step's start are applied first, as Model Exchange's event mode
    // would ([`Model::pending_event`]).
    let mut events = 0;
    loop {
        let t = integ.t();
        let u = sys.held.unwrap_or_else(|| sys.inputs.at(t));
        let pending = sys
            .model
            .pending_event(t, integ.x(), &u)
            .map_err(|source| IntegratorError::Model { t, source })?;
        let Some(index) = pending else { break };
        if events == MAX_EVENTS_PER_STEP {
            return Err(IntegratorError::TooManyEvents {
                t,
                max_events: MAX_EVENTS_PER_STEP,
            });
        }
        events += 1;
        let mut x = *integ.x();
        let outcome = sys
            .model
            .event_map(index, t, &mut x, &u)
            .map_err(|source| IntegratorError::Model { t, source })?;
        integ.restart(t, x);
        if outcome == EventOutcome::Terminate {
            return Err(IntegratorError::Terminated { t, index });
        }
    }
    let mut za = indicators(sys, integ.t(), integ.x())?;
    while integ.t() < t_end {
        if steps(integ) - first_step >= max_steps {
            return Err(IntegratorError::MaxStepsExceeded {
                t: integ.t(),
                max_steps,
            });
        }
        let before = integ.clone();
        let (ta, xa) = (integ.t(), *integ.x());
        integ.step_toward(sys, t_end)?;
        let (tb, xb) = (integ.t(), *integ.x());
        let zb = indicators(sys, tb, &xb)?;
        if !(0..n).any(|i| crossed(za[i], zb[i])) {
            za = zb;
            continue;
        }
        if events == MAX_EVENTS_PER_STEP {
            *integ = before;
            return Err(IntegratorError::TooManyEvents {
                t: ta,
                max_events: MAX_EVENTS_PER_STEP,
            });
        }
        // The dense output of the step: the slopes at both ends, evaluated here (an event step
        // pays two evaluations more).
        let (mut fa, mut fb) = (SVector::zeros(), SVector::zeros());
        sys.rhs(ta, &xa, &mut fa)
            .and_then(|()| sys.rhs(tb, &xb, &mut fb))
            .map_err(|source| IntegratorError::Model { t: ta, source })?;
        let mut first: Option<(f64, usize)> = None;
        for i in (0..n).filter(|&i| crossed(za[i], zb[i])) {
            // A later crossing cannot come first: search only up to the earliest so far.
            let (b, gb) = match first {
                Some((t, _)) => {
                    let g = indicators(sys, t, &hermite((ta, &xa, &fa), (tb, &xb, &fb), t))?[i];
                    if !crossed(za[i], g) {
                        continue;
                    }
                    (t, g)
                }
                None => (tb, zb[i]),
            };
            let t = illinois(ta, za[i], b, gb, |t| {
                Ok(indicators(sys, t, &hermite((ta, &xa, &fa), (tb, &xb, &fb), t))?[i])
            })?;
            match first {
                Some((t0, _)) if t >= t0 => {}
                _ => first = Some((t, i)),
            }
        }
        let (mut t_event, index) = first.expect("an indicator crossed");
        if tb - t_event <= 0.5 * EVENT_TIME_TOL {
            t_event = tb;
        }
        // The state at the event by the method itself: the step redone from its start.
        if t_event < tb {
            *integ = before;
            integ.advance_to(sys, t_event)?;
        }
        let mut x = *integ.x();
        events += 1;
        let outcome = sys
            .model
            .event_map(
                index,
                t_event,
                &mut x,
                &sys.held.unwrap_or_else(|| sys.inputs.at(t_event)),
            )
            .map_err(|source| IntegratorError::Model { t: t_event, source })?;
        integ.restart(t_event, x);
        if outcome == EventOutcome::Terminate {
            return Err(IntegratorError::Terminated { t: t_event, index });
        }
        za = indicators(sys, t_event, &x)?;
    }
    Ok(())
}

const SOLVER_CODES: &str = "must be 0 (auto), 1 (Dormand-Prince 5(4)), 2 (Bogacki-Shampine 3(2)), 3 (RK4), 4 (Runge-Kutta-Nystrom 3(2)), 5 (Kutta-Nystrom 3(2)) or 6 (TR-BDF2)";

impl<M: Model<NX, NU>, const NX: usize, const NU: usize> Driver<M, NX, NU> {
    /// Words in a saved state: the integrator's ([`Integrator::WORDS`]), the inputs of its first
    /// stage ([`InputSignal::WORDS`]) and, for a model with the switching auto policy, the
    /// policy's ([`AutoPolicy::WORDS`]).
    pub const SAVE_WORDS: usize = Integrator::<NX>::WORDS
        + InputSignal::<NU>::WORDS
        + match M::AUTO {
            AutoSolver::CheaperOfKn32AndDopri5 => AutoPolicy::WORDS,
            AutoSolver::Method(_) => 0,
        };

    /// A simulation with default parameters; call `load_parameters` and `initialize` before
    /// stepping.
    pub fn new() -> Self {
        Driver {
            model: M::default(),
            cache: M::Cache::default(),
            integrator: None,
            fsal_inputs: None,
            auto: None,
            differences: Scratch::default(),
            me_time: None,
        }
    }

    /// The model with the parameters last loaded.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The model's cache.
    pub fn cache(&self) -> &M::Cache {
        &self.cache
    }

    /// The stepper of co-simulation (None before initialization and in Model Exchange), for
    /// counters beyond [`Simulation::stats`] such as the implicit stepper's Jacobians.
    pub fn integrator(&self) -> Option<&Integrator<NX>> {
        self.integrator.as_ref()
    }

    /// The solver choice and settings the parameters in `values` ask for, with the importer's
    /// tolerance in place of `solver_rtol` when it gave one.
    pub fn settings(values: &[f64], tolerance: Option<f64>) -> (SolverChoice, AdaptiveSettings) {
        let vr = M::LAYOUT.solver;
        let rtol = tolerance.unwrap_or(values[vr.rtol]);
        let choice = SolverChoice::from_code(values[vr.solver]).unwrap_or(SolverChoice::Auto);
        let settings = AdaptiveSettings::from_parameters(
            rtol,
            values[vr.atol],
            values[vr.max_step],
            values[vr.max_steps],
        );
        (choice, settings)
    }

    fn inputs_from_values(values: &[f64], derivs: &[f64], t0: f64) -> InputSignal<NU> {
        InputSignal::from_values(values, derivs, M::LAYOUT.inputs, t0)
    }

    /// The checks and the model's initialization that co-simulation and Model Exchange share:
    /// the parameters, the start values the model may replace, and states that are finite.
    fn prepare(&mut self, values: &mut [f64], t0: f64) -> Result<(), ModelError> {
        self.load_parameters(values)?;
        self.model.start(values, t0)?;
        let x = M::LAYOUT.states.read::<NX>(values);
        if x.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::NonFinite {
                what: "start values of the states",
            });
        }
        Ok(())
    }

    /// The inputs in `values` as the model receives them.
    fn held_inputs(values: &[f64]) -> [f64; NU] {
        std::array::from_fn(|i| values[M::LAYOUT.inputs[i]])
    }

    /// Writes the calculated outputs at the state in `values` and the inputs `u` at `t`.
    fn outputs_at(&mut self, values: &mut [f64], t: f64, u: &[f64; NU]) -> Result<(), ModelError> {
        let x = M::LAYOUT.states.read::<NX>(values);
        self.model.outputs(&mut self.cache, t, &x, u, values)
    }
}

impl<M: Model<NX, NU>, const NX: usize, const NU: usize> Simulation for Driver<M, NX, NU> {
    fn load_parameters(&mut self, values: &[f64]) -> Result<(), ModelError> {
        let code = values[M::LAYOUT.solver.solver];
        if SolverChoice::from_code(code).is_none() {
            return Err(ModelError::InvalidParameter {
                name: "solver",
                value: code,
                reason: SOLVER_CODES,
            });
        }
        let (_, s) = Self::settings(values, None);
        s.validate().map_err(|_| ModelError::InvalidParameter {
            name: "solver_rtol/solver_atol/solver_max_step/solver_max_steps",
            value: f64::NAN,
            reason: "tolerances and max_step must be positive and finite, max_steps at least 1",
        })?;
        if !s.max_step.is_finite() {
            return Err(ModelError::InvalidParameter {
                name: "solver_max_step",
                value: s.max_step,
                reason: "must be positive and finite",
            });
        }
        self.cache.invalidate();
        self.model = M::from_parameters(values)?;
        Ok(())
    }

    fn compute_outputs(&mut self, values: &mut [f64]) -> Result<(), ModelError> {
        let t = self.time();
        let u = Self::inputs_from_values(values, &[], t).at(t);
        self.outputs_at(values, t, &u)
    }

    fn lazy_outputs(&self) -> bool {
        M::LAZY_OUTPUTS
    }

    fn step_outputs(&mut self, values: &mut [f64]) -> Result<(), ModelError> {
        let Some(inputs) = self.fsal_inputs else {
            return self.compute_outputs(values);
        };
        let t = self.time();
        self.outputs_at(values, t, &inputs.at(t))
    }

    fn initialize(
        &mut self,
        values: &mut [f64],
        t0: f64,
        tolerance: Option<f64>,
    ) -> Result<(), ModelError> {
        if let Some(tol) = tolerance {
            if !(tol.is_finite() && tol > 0.0) {
                return Err(ModelError::InvalidParameter {
                    name: "tolerance",
                    value: tol,
                    reason: "must be positive and finite",
                });
            }
        }
        self.prepare(values, t0)?;
        let x = M::LAYOUT.states.read::<NX>(values);
        let (choice, settings) = Self::settings(values, tolerance);
        let auto_low = match M::AUTO {
            AutoSolver::Method(tab) => tab,
            AutoSolver::CheaperOfKn32AndDopri5 => &KN32,
        };
        let bad = |_| ModelError::InvalidParameter {
            name: "solver settings",
            value: f64::NAN,
            reason: "invalid",
        };
        let mut integrator =
            Integrator::for_choice(choice, auto_low, settings, &M::NOMINALS, t0, x).map_err(bad)?;
        integrator.exclude_from_error_control(NX - M::QUADRATURES - M::DISCRETE);
        self.integrator = Some(integrator);
        // Below rtol 1e-7 auto stays with Dormand-Prince 5(4): a tight tolerance asks for
        // accuracy, and at equal tolerance the 5(4) pair is the more accurate one.
        self.auto = (matches!(M::AUTO, AutoSolver::CheaperOfKn32AndDopri5)
            && choice == SolverChoice::Auto
            && settings.rtol >= SolverChoice::AUTO_BS32_MIN_RTOL)
            .then(AutoPolicy::new);
        self.fsal_inputs = None;
        self.me_time = None;
        self.compute_outputs(values)
    }

    fn initialize_model_exchange(&mut self, values: &mut [f64], t0: f64) -> Result<(), ModelError> {
        self.prepare(values, t0)?;
        self.integrator = None;
        self.fsal_inputs = None;
        self.auto = None;
        self.me_time = Some(t0);
        self.compute_outputs(values)
    }

    fn set_time(&mut self, t: f64) {
        self.me_time = Some(t);
    }

    fn derivatives(&mut self, values: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        let layout = M::LAYOUT.states;
        let x = layout.read::<NX>(values);
        let mut dx = SVector::<f64, NX>::zeros();
        let t = self.time();
        self.model
            .rhs(&mut self.cache, t, &x, &Self::held_inputs(values), &mut dx)?;
        // Finite inputs can still overflow a derivative (tau_sq = Σ τ² for |τ| above 1e154):
        // an importer's integrator must not be handed an infinity as a valid derivative.
        if dx.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::NonFinite {
                what: "derivatives",
            });
        }
        layout.write(out, &dx);
        Ok(())
    }

    fn event_indicator_count(&self) -> usize {
        M::EVENT_INDICATORS
    }

    fn event_indicators(&mut self, values: &[f64], z: &mut [f64]) -> Result<(), ModelError> {
        let x = M::LAYOUT.states.read::<NX>(values);
        self.model
            .event_indicators(self.time(), &x, &Self::held_inputs(values), z)
    }

    fn next_time_event(&self, t: f64) -> Option<f64> {
        self.model.next_time_event(t)
    }

    fn update_discrete_states(&mut self, values: &mut [f64]) -> Result<DiscreteUpdate, ModelError> {
        let layout = M::LAYOUT.states;
        let mut x = layout.read::<NX>(values);
        let u = Self::held_inputs(values);
        let t = self.time();
        let mut update = DiscreteUpdate::default();
        while let Some(index) = self.model.pending_event(t, &x, &u)? {
            if update.events == MAX_EVENTS_PER_STEP {
                return Err(ModelError::Inconsistent {
                    what: "events still pending after MAX_EVENTS_PER_STEP at one instant (chattering); time, events",
                    values: [t, update.events as f64, index as f64, 0.0],
                });
            }
            update.events += 1;
            if self.model.event_map(index, t, &mut x, &u)? == EventOutcome::Terminate {
                update.terminate = true;
                break;
            }
        }
        if update.events > 0 {
            // An error leaves `values` as they were: the states are written only once every map
            // succeeded, and taken back with the outputs if the outputs at the new state fail.
            let before = values.to_vec();
            self.cache.invalidate();
            layout.write(values, &x);
            if let Err(e) = self.compute_outputs(values) {
                values.copy_from_slice(&before);
                self.cache.invalidate();
                return Err(e);
            }
        }
        Ok(update)
    }

    fn do_step(
        &mut self,
        values: &mut [f64],
        t_end: f64,
        input_derivatives: &[f64],
    ) -> Result<(), IntegratorError> {
        let t0 = self.time();
        // The cached first stage is f(t0, x) with the old inputs: still valid only if the input
        // function over the new step is the same one. The new inputs are the first stage's from
        // here on (whatever the step's outcome), read into its inputs in place; the system reads
        // them there rather than from a copy of its own.
        let (same_inputs, inputs): (bool, &InputSignal<NU>) = match &mut self.fsal_inputs {
            Some(old) => (
                old.refresh_from_values(values, input_derivatives, M::LAYOUT.inputs, t0),
                old,
            ),
            slot @ None => (
                false,
                slot.insert(Self::inputs_from_values(values, input_derivatives, t0)),
            ),
        };
        let mut sys = System::new(&self.model, inputs, &mut self.cache);
        let integ = self
            .integrator
            .as_mut()
            .ok_or(IntegratorError::InvalidSettings {
                reason: "not initialized",
            })?;
        let layout = M::LAYOUT.states;
        let result = match integ {
            _ if M::LOCATE_EVENTS => {
                if let Integrator::Adaptive(st) = integ {
                    if !same_inputs {
                        st.invalidate_rhs_cache();
                    }
                }
                let steps = |i: &Integrator<NX>| i.stats().accepted + i.stats().rejected;
                let before = steps(integ);
                let r = advance_locating_events(integ, &mut sys, t_end);
                layout.write(values, integ.x());
                if let (Ok(()), Some(policy), Integrator::Adaptive(st)) =
                    (&r, self.auto.as_mut(), &mut *integ)
                {
                    let taken = st.stats().accepted + st.stats().rejected - before;
                    policy.after_step(st, taken, t_end - t0);
                }
                r
            }
            Integrator::Adaptive(st) => {
                if !same_inputs {
                    st.invalidate_rhs_cache();
                }
                let steps = |st: &AdaptiveStepper<NX>| st.stats().accepted + st.stats().rejected;
                let before = steps(st);
                let r = advance(st, &mut sys, t_end);
                layout.write(values, st.x());
                if let (Ok(()), Some(policy)) = (&r, self.auto.as_mut()) {
                    let taken = steps(st) - before;
                    policy.after_step(st, taken, t_end - t0);
                }
                r
            }
            Integrator::Rk4(st) => {
                let r = st.advance_to(&mut sys, t_end);
                layout.write(values, st.x());
                r
            }
            Integrator::Implicit(st) => {
                // It evaluates f(t, x) at the start of each call itself (no stage is kept across calls).
                let r = st.advance_to(&mut sys, t_end);
                layout.write(values, st.x());
                r
            }
        };
        if M::LAZY_OUTPUTS {
            // Left to step_outputs: computed when an importer reads one, for the state in
            // `values` (the new one, or after a failure the last successful one).
            return result;
        }
        result?;
        let t = integ.t();
        let u = inputs.at(t);
        let x = layout.read::<NX>(values);
        self.model
            .outputs(&mut self.cache, t, &x, &u, values)
            .map_err(|source| IntegratorError::Model { t, source })
    }

    fn time(&self) -> f64 {
        match &self.integrator {
            Some(i) => i.t(),
            None => self.me_time.unwrap_or(0.0),
        }
    }

    fn output_derivatives(
        &mut self,
        values: &[f64],
        input_derivatives: &[f64],
        out: &mut [f64],
    ) -> Result<(), ModelError> {
        out.fill(0.0);
        let t = self.time();
        let inputs = Self::inputs_from_values(values, input_derivatives, t);
        let layout = M::LAYOUT.states;
        let x = layout.read::<NX>(values);
        let mut dx = SVector::<f64, NX>::zeros();
        System::new(&self.model, &inputs, &mut self.cache).rhs(t, &x, &mut dx)?;
        layout.write(out, &dx);
        for (k, du) in M::LAYOUT.inputs.iter().zip(inputs.du) {
            out[*k] = du;
        }
        // The calculated outputs by central differences along the trajectory:
        // y(x ± ε ẋ, u ± ε u̇).
        let d = self.differences.0.get_or_insert_with(|| {
            let info = M::info();
            let n = info.variables.len();
            Box::new(Differences {
                outputs: info
                    .variables
                    .iter()
                    .filter(|v| v.ty == VarType::Real && matches!(v.role, Role::Output { .. }))
                    .map(|v| v.vr as usize)
                    // The integrals are states: their derivatives are the powers above.
                    .filter(|k| !layout.integrals.contains(k))
                    .collect(),
                plus: vec![0.0; n],
                minus: vec![0.0; n],
            })
        });
        d.plus.fill(0.0);
        d.minus.fill(0.0);
        let eps = 1e-6;
        let (up, um) = (inputs.at(t + eps), inputs.at(t - eps));
        self.model
            .outputs(&mut self.cache, t + eps, &(x + dx * eps), &up, &mut d.plus)?;
        self.model
            .outputs(&mut self.cache, t - eps, &(x - dx * eps), &um, &mut d.minus)?;
        for &k in &d.outputs {
            out[k] = (d.plus[k] - d.minus[k]) / (2.0 * eps);
        }
        Ok(())
    }

    fn save_state(&self, out: &mut Vec<f64>) {
        let start = out.len();
        match &self.integrator {
            None => {
                out.push(0.0);
                out.resize(start + Self::SAVE_WORDS, 0.0);
                return;
            }
            Some(i) => i.save_words(out),
        }
        InputSignal::save(self.fsal_inputs.as_ref(), out);
        if matches!(M::AUTO, AutoSolver::CheaperOfKn32AndDopri5) {
            match &self.auto {
                Some(p) => p.save(out),
                None => out.extend([0.0; AutoPolicy::WORDS]),
            }
        }
        debug_assert_eq!(out.len() - start, Self::SAVE_WORDS);
    }

    fn restore_state(&mut self, w: &[f64]) -> Result<(), ModelError> {
        self.cache.invalidate();
        let bad = ModelError::NonFinite {
            what: "saved integrator state",
        };
        if w.len() != Self::SAVE_WORDS || w.iter().any(|v| !v.is_finite()) {
            return Err(bad);
        }
        if w[0] == 0.0 {
            self.integrator = None;
            self.fsal_inputs = None;
            self.auto = None;
            return Ok(());
        }
        let words = Integrator::<NX>::WORDS;
        let mut integrator = Integrator::restore_words(&w[..words], &M::NOMINALS).ok_or(bad)?;
        integrator.exclude_from_error_control(NX - M::QUADRATURES - M::DISCRETE);
        self.integrator = Some(integrator);
        let rest = &w[words..];
        self.fsal_inputs = InputSignal::restore(rest);
        self.auto = match M::AUTO {
            AutoSolver::CheaperOfKn32AndDopri5 => {
                AutoPolicy::restore(&rest[InputSignal::<NU>::WORDS..])
            }
            AutoSolver::Method(_) => None,
        };
        Ok(())
    }

    fn clone_box(&self) -> Box<dyn Simulation> {
        Box::new(self.clone())
    }

    fn stats(&self) -> Stats {
        self.integrator
            .as_ref()
            .map(Integrator::stats)
            .unwrap_or_default()
    }

    fn solver_summary(&self) -> String {
        match &self.integrator {
            Some(Integrator::Adaptive(st)) => {
                let s = st.settings();
                let method = if self.auto.is_some() {
                    format!("auto (Kutta-Nystrom 3(2) or Dormand-Prince 5(4), whichever needs fewer evaluations at new coordinates; starting with {})", st.method().name)
                } else {
                    st.method().name.to_string()
                };
                format!("{method} with rtol {}, atol {}, max step {} s, at most {} steps per communication step", s.rtol, s.atol, s.max_step, s.max_steps)
            }
            Some(Integrator::Rk4(st)) => format!("fixed-step RK4 with h = {} s", st.h()),
            Some(Integrator::Implicit(st)) => {
                let s = st.settings();
                format!("TR-BDF2 (implicit, L-stable; finite-difference Jacobian) with rtol {}, atol {}, max step {} s, at most {} steps per communication step", s.rtol, s.atol, s.max_step, s.max_steps)
            }
            None => "not initialized".into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::knee_exo4bar::KneeExo4BarSim;
    use crate::passive_exo5::{vr, PassiveExo5Sim};

    /// Output derivatives: states from the right-hand side, inputs from their derivatives, the
    /// works from the powers, and calculated outputs by central differences (checked against
    /// the model's own outputs ahead and behind along (ẋ, u̇)).
    fn check<M: Model<NX, NU>, const NX: usize, const NU: usize>(
        edit: impl Fn(&mut [f64]),
        output: usize,
    ) {
        let mut values = M::info().start_values();
        edit(&mut values);
        let mut sim = Driver::<M, NX, NU>::new();
        sim.initialize(&mut values, 0.0, None).unwrap();
        let mut du = vec![0.0; values.len()];
        du[M::LAYOUT.inputs[0]] = 3.0;
        let mut out = vec![f64::NAN; values.len()];
        sim.output_derivatives(&values, &du, &mut out).unwrap();
        let x = M::LAYOUT.states.read::<NX>(&values);
        let u: [f64; NU] = std::array::from_fn(|i| values[M::LAYOUT.inputs[i]]);
        let mut dx = SVector::<f64, NX>::zeros();
        let mut cache = M::Cache::default();
        sim.model().rhs(&mut cache, 0.0, &x, &u, &mut dx).unwrap();
        let mut expect = vec![f64::NAN; values.len()];
        M::LAYOUT.states.write(&mut expect, &dx);
        let layout = M::LAYOUT.states;
        for k in layout.vrs(NX) {
            assert_eq!(out[k], expect[k], "state {k}");
        }
        assert!(
            dx.iter().skip(M::POSITIONS).any(|a| *a != 0.0),
            "accelerations all zero"
        );
        assert!(
            layout.integrals.iter().take(2).all(|k| expect[*k] != 0.0),
            "W_in, W_diss"
        );
        assert_eq!(out[M::LAYOUT.inputs[0]], 3.0);
        // The output ahead and behind along (ẋ, u̇), from the model directly.
        let eps = 1e-6;
        let (mut plus, mut minus) = (values.clone(), values.clone());
        let mut up = u;
        up[0] += 3.0 * eps;
        let mut um = u;
        um[0] -= 3.0 * eps;
        let m = sim.model().clone();
        m.outputs(&mut cache, eps, &(x + dx * eps), &up, &mut plus)
            .unwrap();
        m.outputs(&mut cache, -eps, &(x - dx * eps), &um, &mut minus)
            .unwrap();
        let fd = (plus[output] - minus[output]) / (2.0 * eps);
        assert!(
            fd != 0.0 && (out[output] - fd).abs() <= 1e-9 * fd.abs(),
            "{} {fd}",
            out[output]
        );
    }

    /// The nominal values the integrator scales its absolute tolerance by are the ones the
    /// variable table (hence modelDescription.xml) declares, state by state (1 where it declares
    /// none).
    fn nominals_are_declared<M: Model<NX, NU>, const NX: usize, const NU: usize>() {
        let info = M::info();
        let layout = M::LAYOUT.states;
        for (i, vr) in layout.vrs(NX).enumerate() {
            let v = &info.variables[vr];
            assert_eq!(v.vr as usize, vr);
            let declared = v.nominal.unwrap_or(1.0);
            assert_eq!(M::NOMINALS[i], declared, "{} {}", M::NAME, v.name);
        }
    }

    #[test]
    fn the_absolute_tolerance_scales_by_the_declared_nominals() {
        nominals_are_declared::<crate::passive_exo5::PassiveExo5, 25, 10>();
        nominals_are_declared::<crate::knee_exo4bar::KneeExo4Bar, 18, 2>();
        assert_eq!(
            crate::passive_exo5::PassiveExo5::NOMINALS[21],
            10.0,
            "W_diss"
        );
        #[cfg(feature = "test-models")]
        nominals_are_declared::<crate::damped_pendulum::DampedPendulum, 4, 1>();
        let mut values = crate::passive_exo5::info().start_values();
        let mut sim = PassiveExo5Sim::new();
        sim.initialize(&mut values, 0.0, Some(1e-5)).unwrap();
        let Some(Integrator::Adaptive(st)) = &sim.integrator else {
            panic!("adaptive by default")
        };
        // The effort integrals (the last three states) are quadratures, outside the error
        // control.
        let expect: [f64; 25] = std::array::from_fn(|i| match i {
            22.. => f64::INFINITY,
            _ => 1e-5 * crate::passive_exo5::PassiveExo5::NOMINALS[i],
        });
        assert_eq!(st.atol().as_slice(), &expect);
        assert_eq!(expect[crate::passive_exo5::NL], 1e-5 * 0.1, "xi[1]");
    }

    #[test]
    fn output_derivatives_take_states_inputs_and_works_exactly_and_outputs_by_differences() {
        check::<crate::passive_exo5::PassiveExo5, 25, 10>(
            |v| {
                v[vr::TAU as usize] = 2.0;
                v[vr::DPHI as usize] = 0.5;
                v[vr::D_HINGE as usize] = 1.0;
            },
            vr::E_KIN as usize,
        );
        let knee = crate::knee_exo4bar::vr::KNEE as usize;
        check::<crate::knee_exo4bar::KneeExo4Bar, 18, 2>(
            |v| v[crate::knee_exo4bar::vr::QD as usize + 4] = 1.0,
            knee,
        );
        // The aliases are the driver.
        let _: (PassiveExo5Sim, KneeExo4BarSim) = (Driver::new(), Driver::new());
    }

    /// Steps `sim` for `n` communication steps of 10 ms with a ramped first input.
    fn run<M: Model<NX, NU>, const NX: usize, const NU: usize>(
        sim: &mut Driver<M, NX, NU>,
        values: &mut [f64],
        from: usize,
        n: usize,
    ) {
        let mut du = vec![0.0; values.len()];
        for k in from..from + n {
            du[M::LAYOUT.inputs[0]] = if k % 2 == 0 { 0.5 } else { 0.0 };
            sim.do_step(values, 0.01 * (k + 1) as f64, &du).unwrap();
            // The importer's next input is where the ramp ended.
            values[M::LAYOUT.inputs[0]] += 0.01 * du[M::LAYOUT.inputs[0]];
        }
        sim.step_outputs(values).unwrap();
    }

    /// A restored driver with the solver `code` continues bit for bit as the original, and its
    /// saved words are SAVE_WORDS long (for a model without the switching auto policy too).
    fn restore_continues_bit_identically<M: Model<NX, NU>, const NX: usize, const NU: usize>(
        code: f64,
    ) {
        let mut values = M::info().start_values();
        values[M::LAYOUT.solver.solver] = code;
        let mut a = Driver::<M, NX, NU>::new();
        a.initialize(&mut values, 0.0, None).unwrap();
        run(&mut a, &mut values, 0, 5);
        let mut words = Vec::new();
        a.save_state(&mut words);
        assert_eq!(words.len(), Driver::<M, NX, NU>::SAVE_WORDS);
        let saved = values.clone();
        run(&mut a, &mut values, 5, 5);
        let mut b = Driver::<M, NX, NU>::new();
        let mut again = saved.clone();
        b.load_parameters(&again).unwrap();
        b.restore_state(&words).unwrap();
        run(&mut b, &mut again, 5, 5);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&values), bits(&again));
        assert_eq!(a.stats(), b.stats());
        assert!(values != saved, "the steps moved nothing");
        assert!(
            b.restore_state(&words[1..]).is_err(),
            "a short state is refused"
        );
    }

    #[test]
    fn a_restored_driver_continues_bit_for_bit_for_every_model() {
        // Auto, and the implicit stepper (whose words carry its Jacobian).
        for code in [0.0, 6.0] {
            restore_continues_bit_identically::<crate::passive_exo5::PassiveExo5, 25, 10>(code);
            restore_continues_bit_identically::<crate::knee_exo4bar::KneeExo4Bar, 18, 2>(code);
            #[cfg(feature = "test-models")]
            restore_continues_bit_identically::<crate::damped_pendulum::DampedPendulum, 4, 1>(code);
        }
    }
}
