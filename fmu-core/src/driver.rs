//! The one co-simulation driver: implements [`Simulation`] for every [`Model`].
//!
//! It reads the parameters and the solver settings, initializes, steps the integrator to each
//! communication point with the inputs the importer set (and their derivatives), keeps the first
//! stage of the next step when the inputs continue unchanged, runs the auto policy, computes
//! output derivatives, and saves and restores its state. A model supplies only its physics
//! ([`Model`]).

use nalgebra::SVector;

use crate::error::{IntegratorError, ModelError};
use crate::model::{AutoSolver, Cache, Model};
use crate::ode::auto::AutoPolicy;
use crate::ode::{
    AdaptiveSettings, AdaptiveStepper, Integrator, OdeSystem, SolverChoice, Stats, Stepper, KN32,
};
use crate::sim::{InputSignal, Role, Simulation, VarType};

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
        integrator.exclude_from_error_control(NX - M::QUADRATURES);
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
        integrator.exclude_from_error_control(NX - M::QUADRATURES);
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
