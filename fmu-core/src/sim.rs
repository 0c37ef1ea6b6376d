//! The neutral interface between a model and an exporter: each model declares one variable table
//! (the single source of truth for value references, names, roles, units and start values), and
//! the driver implements [`Simulation`] for it, working on a flat array of values indexed by
//! value reference.
//!
//! The exporter (the `fmu-runtime` library and the `fmu-registry` description code) maps [`Role`]
//! to FMI's causality, variability and initial, writes modelDescription.xml from the same table,
//! and dispatches get/set through it, so the library and the XML cannot drift apart. A model
//! implements [`crate::model::Model`]; [`crate::driver::Driver`] implements [`Simulation`] for it.

use crate::error::{IntegratorError, ModelError};
use crate::ode::Stats;

/// The base type of a variable. Integer and Boolean values are stored in the value array as
/// exact f64 (an i32 and 0.0/1.0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    /// A real number.
    Real,
    /// A 32-bit integer.
    Integer,
    /// A Boolean.
    Boolean,
}

/// What a variable is, in neutral terms.
#[derive(Debug, Clone, PartialEq)]
pub enum Role {
    /// A parameter fixed once the simulation is initialized.
    Parameter,
    /// An input, continuous in time (Real) with a start value.
    Input,
    /// A continuous state, exposed as an output whose start value is the initial condition.
    /// `derivative_of` is the value reference of the state this one is the derivative of.
    State {
        /// Value reference of the variable this is the time derivative of.
        derivative_of: Option<u32>,
        /// Whether initialization keeps the start value or may replace it.
        init: StateInit,
    },
    /// A computed output (a function of states, inputs and parameters, or an integral kept
    /// by the model such as a work).
    Output {
        /// Value reference of the state this output is the time derivative of.
        derivative_of: Option<u32>,
        /// Value references of the states and inputs this output depends on directly.
        depends_on: Vec<u32>,
    },
}

/// What initialization does with the start value of a state.
#[derive(Debug, Clone, PartialEq)]
pub enum StateInit {
    /// The state starts exactly at its start value (FMI initial="exact").
    Exact,
    /// Initialization may replace the start value, which is then a first guess (FMI
    /// initial="approx"), for example by solving a static equilibrium.
    Approx {
        /// Value references of the parameters, inputs and exact states the value after
        /// initialization depends on.
        depends_on: Vec<u32>,
    },
}

/// One row of the variable table.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Name as in the FMU interface, e.g. `phi[1]`.
    pub name: String,
    /// Value reference: its position in the table (0-based).
    pub vr: u32,
    /// Base type.
    pub ty: VarType,
    /// Role.
    pub role: Role,
    /// Unit string as in docs/MODEL.md (`""` for none).
    pub unit: &'static str,
    /// Start value (states, inputs, parameters).
    pub start: f64,
    /// Inclusive lower bound, if any.
    pub min: Option<f64>,
    /// Inclusive upper bound, if any.
    pub max: Option<f64>,
    /// The typical magnitude of a continuous state (FMI's `nominal`), which Model Exchange
    /// importers scale their absolute tolerance with; None for 1.
    pub nominal: Option<f64>,
    /// Human-readable description, with frame and sign conventions.
    pub description: String,
}

/// Default experiment of a model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Experiment {
    /// Start time in s.
    pub start: f64,
    /// Stop time in s.
    pub stop: f64,
    /// Communication step in s.
    pub step: f64,
    /// Relative tolerance.
    pub tolerance: f64,
}

/// Static description of a model.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelInfo {
    /// Model name, also the FMU's model identifier and file name.
    pub name: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Longer documentation (Markdown-ish plain text) for the FMU's documentation page.
    pub documentation: &'static str,
    /// The variable table; `variables[i].vr == i`.
    pub variables: Vec<Variable>,
    /// Default experiment.
    pub experiment: Experiment,
    /// A scenario for the documentation plot: start-value overrides (by name) and a caption.
    /// `None`: the plot shows the default experiment.
    pub example: Option<Example>,
    /// The number of event indicators ([`crate::model::Model::EVENT_INDICATORS`]).
    pub event_indicators: usize,
}

/// A documented scenario of a model (start values that show its behaviour).
#[derive(Debug, Clone, PartialEq)]
pub struct Example {
    /// What the scenario shows.
    pub caption: &'static str,
    /// Start values to override, by variable name.
    pub start_values: Vec<(String, f64)>,
}

impl ModelInfo {
    /// The start values of every variable, indexed by value reference.
    pub fn start_values(&self) -> Vec<f64> {
        self.variables.iter().map(|v| v.start).collect()
    }

    /// The continuous states and their derivatives as value references (state, derivative), in
    /// the order of ModelStructure's `<Derivatives>`, which is the order of the state vector of
    /// Model Exchange (fmi2GetContinuousStates): every variable that is the derivative of
    /// another, in table order.
    pub fn continuous_states(&self) -> Vec<(u32, u32)> {
        self.variables
            .iter()
            .filter_map(|v| match &v.role {
                Role::State { derivative_of, .. } | Role::Output { derivative_of, .. } => {
                    derivative_of.map(|s| (s, v.vr))
                }
                _ => None,
            })
            .collect()
    }

    /// Looks a variable up by name.
    pub fn by_name(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }
}

/// What [`Simulation::update_discrete_states`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DiscreteUpdate {
    /// The number of events applied.
    pub events: usize,
    /// Whether the simulation cannot continue (an event map returned
    /// [`crate::model::EventOutcome::Terminate`]).
    pub terminate: bool,
}

/// A simulation instance of a model, driven by an exporter.
///
/// `values` is always the exporter's array of all variable values, indexed by value reference.
/// Methods read parameters, inputs and state start values from it and write states and outputs
/// back into it.
pub trait Simulation: Send {
    /// Reads and validates the parameters (before or during initialization).
    fn load_parameters(&mut self, values: &[f64]) -> Result<(), ModelError>;
    /// Computes every calculated output from the parameters last loaded and the states and
    /// inputs in `values`; a pure function of those. Must not allocate.
    fn compute_outputs(&mut self, values: &mut [f64]) -> Result<(), ModelError>;
    /// Sets up the integration at `t0` from the states in `values` (which it may change, e.g. to
    /// solve a static equilibrium), with the importer's relative tolerance if it gave one.
    fn initialize(
        &mut self,
        values: &mut [f64],
        t0: f64,
        tolerance: Option<f64>,
    ) -> Result<(), ModelError>;
    /// Integrates from the current time to exactly `t_end`, with the inputs in `values` and their
    /// time derivatives `input_derivatives` (indexed by value reference, zero where not set),
    /// which apply from the current time. Writes the states into `values`, and the calculated
    /// outputs too unless the model has [`Simulation::lazy_outputs`]. Must not allocate. On error, `time()` is the last successful time and `values` holds that state.
    fn do_step(
        &mut self,
        values: &mut [f64],
        t_end: f64,
        input_derivatives: &[f64],
    ) -> Result<(), IntegratorError>;
    /// Whether `do_step` leaves the calculated outputs to [`Simulation::step_outputs`], so that
    /// they are computed only when an importer reads them (false: `do_step` writes them).
    fn lazy_outputs(&self) -> bool {
        false
    }
    /// Writes the calculated outputs that belong to the state after the last `do_step` (the
    /// inputs as that step had them at its end) into `values`. Only called for a model with
    /// [`Simulation::lazy_outputs`]; must not allocate.
    fn step_outputs(&mut self, values: &mut [f64]) -> Result<(), ModelError> {
        self.compute_outputs(values)
    }
    /// Current time of the integrator in s.
    fn time(&self) -> f64;
    /// First time derivative of every Real variable (indexed by value reference; 0 for
    /// parameters) at the current state, with the given input derivatives.
    fn output_derivatives(
        &mut self,
        values: &[f64],
        input_derivatives: &[f64],
        out: &mut [f64],
    ) -> Result<(), ModelError>;
    /// Model Exchange: what [`Simulation::initialize`] does, without an integrator (the importer
    /// integrates); evaluations are at `t0` until [`Simulation::set_time`].
    fn initialize_model_exchange(&mut self, values: &mut [f64], t0: f64) -> Result<(), ModelError>;
    /// Model Exchange: the time of the next evaluations (fmi2SetTime); `time()` returns it.
    fn set_time(&mut self, t: f64);
    /// Model Exchange: the state derivative ẋ = f(t, x, u) at the current time, the states and
    /// the inputs in `values`, written into `out` at the value references of the states (the
    /// derivative of the state at value reference k is `out[k]`). Must not allocate.
    fn derivatives(&mut self, values: &[f64], out: &mut [f64]) -> Result<(), ModelError>;
    /// The number of event indicators.
    fn event_indicator_count(&self) -> usize;
    /// The event indicators at the current time, the states and the inputs in `values`, into `z`
    /// (`event_indicator_count()` entries). Must not allocate.
    fn event_indicators(&mut self, values: &[f64], z: &mut [f64]) -> Result<(), ModelError>;
    /// The first time event after `t`, if any.
    fn next_time_event(&self, t: f64) -> Option<f64>;
    /// Model Exchange, event mode (fmi2NewDiscreteStates): applies the model's pending events
    /// at the current time to the states in `values` ([`crate::model::Model::pending_event`],
    /// [`crate::model::Model::event_map`]) until none is pending, and recomputes the outputs.
    /// On an error `values` are left as they were.
    fn update_discrete_states(&mut self, values: &mut [f64]) -> Result<DiscreteUpdate, ModelError>;
    /// Appends the model's internal state (integrator state included) to `out`.
    fn save_state(&self, out: &mut Vec<f64>);
    /// Restores a state written by `save_state`; refuses a slice of the wrong length or content.
    fn restore_state(&mut self, words: &[f64]) -> Result<(), ModelError>;
    /// A boxed copy (for fmi2GetFMUstate).
    fn clone_box(&self) -> Box<dyn Simulation>;
    /// Integrator statistics.
    fn stats(&self) -> Stats;
    /// A line that says which integrator and settings are in use, for the log.
    fn solver_summary(&self) -> String;
}

/// A variable table in the making: each [`TableBuilder::push`] appends a variable whose value
/// reference is its position, as the exporter requires (`variables[i].vr == i`).
#[derive(Debug, Default)]
pub struct TableBuilder {
    vars: Vec<Variable>,
}

impl TableBuilder {
    /// An empty table with room for `n` variables.
    pub fn with_capacity(n: usize) -> Self {
        TableBuilder {
            vars: Vec::with_capacity(n),
        }
    }

    /// Appends a variable (no maximum) with the next value reference.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        name: String,
        ty: VarType,
        role: Role,
        unit: &'static str,
        start: f64,
        min: Option<f64>,
        description: String,
    ) {
        let vr = self.vars.len() as u32;
        self.vars.push(Variable {
            name,
            vr,
            ty,
            role,
            unit,
            start,
            min,
            max: None,
            nominal: None,
            description,
        });
    }

    /// Sets the inclusive maximum of the variable pushed last.
    pub fn set_max(&mut self, max: f64) {
        if let Some(v) = self.vars.last_mut() {
            v.max = Some(max);
        }
    }

    /// Sets the nominal value of the variable pushed last.
    pub fn set_nominal(&mut self, nominal: f64) {
        if let Some(v) = self.vars.last_mut() {
            v.nominal = Some(nominal);
        }
    }

    /// A model's whole variable table: the physical parameters `params` (start values from `p`),
    /// the solver settings, and the other variables `vars` (start values from `start` where it
    /// gives one), the layout [`crate::declare::solver_vrs`] and [`crate::declare::var_vr`]
    /// assume.
    pub fn model_table<P>(
        params: &[crate::declare::Param<P>],
        p: &P,
        vars: &[crate::declare::Var],
        start: &dyn Fn(&str, usize) -> Option<f64>,
    ) -> Vec<Variable> {
        let mut table =
            TableBuilder::with_capacity(crate::declare::table_len(params, vars) as usize);
        table.parameters(params, p);
        table.solver_parameters();
        table.variables(vars, start);
        table.finish()
    }

    /// Appends the parameters `table` declares, with the values of `p` as start values, and
    /// returns the value reference of the first.
    pub fn parameters<P>(&mut self, table: &[crate::declare::Param<P>], p: &P) -> u32 {
        let first = self.vars.len() as u32;
        for row in table {
            for i in 0..row.len {
                self.push(
                    crate::declare::element_name(row, i),
                    row.ty,
                    Role::Parameter,
                    row.unit,
                    (row.get)(p, i),
                    row.min,
                    crate::declare::element_description(row, i),
                );
                if let Some(max) = row.max {
                    self.set_max(max);
                }
            }
        }
        first
    }

    /// Appends the variables `vars` declares, the first at the next value reference; a variable
    /// whose start value the model computes gets `start(name, i)` when that is Some.
    pub fn variables(
        &mut self,
        vars: &[crate::declare::Var],
        start: &dyn Fn(&str, usize) -> Option<f64>,
    ) {
        use crate::declare::{fill, Kind, Names};
        let base = self.vars.len() as u32;
        // Each row's first value reference, and a lookup by row name (or element name of a
        // list), once: fmi2Instantiate builds the table.
        let mut first = Vec::with_capacity(vars.len());
        let mut next = base;
        for v in vars {
            first.push(next);
            next += v.len as u32;
        }
        // A listed name is one element (the first one too); another row's name is all of it.
        let find = |name: &str| -> (u32, usize) {
            for (k, v) in vars.iter().enumerate() {
                match v.names {
                    Names::List(list) => {
                        if let Some(j) = list.iter().position(|n| *n == name) {
                            return (first[k] + j as u32, 1);
                        }
                    }
                    _ if v.name == name => return (first[k], v.len),
                    _ => {}
                }
            }
            panic!("no variable {name} in the table")
        };
        for v in vars {
            let derivative = |d: Option<&str>, i: usize| {
                d.map(|d| {
                    let (at, len) = find(d);
                    assert_eq!(
                        len, v.len,
                        "{} is the derivative of {d}, of another length",
                        v.name
                    );
                    at + i as u32
                })
            };
            let deps: Vec<u32> = match v.kind {
                Kind::Output { depends_on, .. } => depends_on
                    .iter()
                    .flat_map(|g| {
                        let (at, len) = find(g);
                        at..at + len as u32
                    })
                    .collect(),
                _ => Vec::new(),
            };
            for i in 0..v.len {
                let role = match v.kind {
                    Kind::Parameter => Role::Parameter,
                    Kind::Input => Role::Input,
                    Kind::State {
                        derivative_of,
                        approx,
                    } => Role::State {
                        derivative_of: derivative(derivative_of, i),
                        init: match approx {
                            Some(f) => StateInit::Approx { depends_on: f(i) },
                            None => StateInit::Exact,
                        },
                    },
                    Kind::Output { derivative_of, .. } => Role::Output {
                        derivative_of: derivative(derivative_of, i),
                        depends_on: deps.clone(),
                    },
                };
                self.push(
                    v.element_name(i),
                    v.ty,
                    role,
                    v.unit,
                    start(v.name, i).unwrap_or(v.start),
                    v.min,
                    fill(v.description, v.labels, i),
                );
                if let Some(max) = v.max {
                    self.set_max(max);
                }
                if let Some(nominal) = v.nominal {
                    self.set_nominal(nominal);
                }
            }
        }
    }

    /// Appends the solver parameters every model has (`solver_rtol`, `solver_atol`,
    /// `solver_max_step`, `solver`, `solver_max_steps`) with their defaults, and returns their
    /// value references.
    pub fn solver_parameters(&mut self) -> crate::model::SolverVrs {
        let next = |b: &mut Self, name: &str, ty, unit, start, min, what: &str| {
            b.push(
                name.into(),
                ty,
                Role::Parameter,
                unit,
                start,
                min,
                what.into(),
            );
            b.vars.len() - 1
        };
        let rtol = next(self, "solver_rtol", VarType::Real, "1", 1e-6, Some(0.0), "relative tolerance of the adaptive integrator (replaced by the fmi2SetupExperiment tolerance when the importer gives one)");
        let atol = next(
            self,
            "solver_atol",
            VarType::Real,
            "1",
            0.0,
            Some(0.0),
            "absolute tolerance of the adaptive integrator per unit of each state's nominal value (state i gets solver_atol times its nominal); 0, the default, takes the relative tolerance in use",
        );
        let max_step = next(
            self,
            "solver_max_step",
            VarType::Real,
            "s",
            0.01,
            Some(0.0),
            "largest internal step; the fixed step of RK4",
        );
        let solver = next(self, "solver", VarType::Integer, "", 0.0, Some(0.0), "integrator: 0 auto, 1 Dormand-Prince 5(4), 2 Bogacki-Shampine 3(2), 3 fixed-step RK4, 4 Runge-Kutta-Nystrom 3(2), 5 Kutta-Nystrom 3(2), 6 TR-BDF2 (implicit, for stiff dynamics)");
        self.set_max(6.0);
        let max_steps = next(
            self,
            "solver_max_steps",
            VarType::Integer,
            "",
            10000.0,
            Some(1.0),
            "largest number of internal steps in one communication step",
        );
        crate::model::SolverVrs {
            rtol,
            atol,
            max_step,
            solver,
            max_steps,
        }
    }

    /// The table.
    pub fn finish(self) -> Vec<Variable> {
        self.vars
    }
}

/// Where the integrated states of a mechanical model sit in the exporter's value array: the
/// 2·NQ generalized coordinates and velocities contiguous from `first`, then the integrals of
/// the motion, each at its own value reference, in the order of x. Every model of this crate
/// integrates x = (q, q̇, W_in, W_diss, …): the works done by the inputs and dissipated by
/// damping first, then any further integrals (the effort measures), which the model declares as
/// its [`crate::model::Model::QUADRATURES`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateLayout {
    /// Value reference of `q[0]`; q̇ follows q.
    pub first: usize,
    /// Value references of the integrals after q̇ (W_in, W_diss, …), in the order of x.
    pub integrals: &'static [usize],
}

impl StateLayout {
    /// The value reference of state `s` of an NX-state vector laid out so.
    pub const fn vr(&self, nx: usize, s: usize) -> usize {
        let n = nx - self.integrals.len();
        if s < n {
            self.first + s
        } else {
            self.integrals[s - n]
        }
    }

    /// The value references of the NX states, in the order of x.
    pub fn vrs(&self, nx: usize) -> impl Iterator<Item = usize> + '_ {
        let n = nx - self.integrals.len();
        (self.first..self.first + n).chain(self.integrals.iter().copied())
    }

    /// x from `values`.
    pub fn read<const NX: usize>(&self, values: &[f64]) -> nalgebra::SVector<f64, NX> {
        let mut x = nalgebra::SVector::<f64, NX>::zeros();
        let n = NX - self.integrals.len();
        x.as_mut_slice()[..n].copy_from_slice(&values[self.first..self.first + n]);
        for (s, &k) in self.integrals.iter().enumerate() {
            x[n + s] = values[k];
        }
        x
    }

    /// Writes x into `values`.
    pub fn write<const NX: usize>(&self, values: &mut [f64], x: &nalgebra::SVector<f64, NX>) {
        let n = NX - self.integrals.len();
        values[self.first..self.first + n].copy_from_slice(&x.as_slice()[..n]);
        for (s, &k) in self.integrals.iter().enumerate() {
            values[k] = x[n + s];
        }
    }
}

/// The inputs of a model over one communication step, as the importer set them: the values u0 at
/// the step's start t0 and their first time derivatives du (fmi2SetRealInputDerivatives), so
/// u(t) = u0 + du·(t − t0). The driver keeps the last step's signal and saves it with the FMU
/// state (the FSAL stage of the integrator was computed with it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputSignal<const N: usize> {
    /// Values at `t0`.
    pub u0: [f64; N],
    /// First time derivatives (units of the input per s).
    pub du: [f64; N],
    /// Start of the step (s).
    pub t0: f64,
}

impl<const N: usize> InputSignal<N> {
    /// Words [`InputSignal::save`] writes: a presence flag, u0, du, t0.
    pub const WORDS: usize = 2 * N + 2;

    /// The first of `vrs` when they are the usual layout, N consecutive value references with
    /// derivatives for all of them, which are read as two blocks.
    fn block(vrs: &[usize; N], derivs: &[f64]) -> Option<usize> {
        let first = *vrs.first()?;
        (vrs.iter().enumerate().all(|(i, k)| *k == first + i) && first + N <= derivs.len())
            .then_some(first)
    }

    /// The inputs at the value references `vrs` of `values`, with their derivatives from
    /// `derivs` (indexed by value reference; zero where it is shorter), from `t0` on.
    pub fn from_values(values: &[f64], derivs: &[f64], vrs: [usize; N], t0: f64) -> Self {
        if let Some(first) = Self::block(&vrs, derivs) {
            let (mut u0, mut du) = ([0.0; N], [0.0; N]);
            u0.copy_from_slice(&values[first..first + N]);
            du.copy_from_slice(&derivs[first..first + N]);
            return InputSignal { u0, du, t0 };
        }
        InputSignal {
            u0: vrs.map(|k| values[k]),
            du: vrs.map(|k| derivs.get(k).copied().unwrap_or(0.0)),
            t0,
        }
    }

    /// Replaces `self` with what [`InputSignal::from_values`] reads, in place, and returns whether
    /// the old signal [`continues_as`](InputSignal::continues_as) the new one (without building
    /// the new one beside it and copying it over).
    pub fn refresh_from_values(
        &mut self,
        values: &[f64],
        derivs: &[f64],
        vrs: [usize; N],
        t0: f64,
    ) -> bool {
        if let Some(first) = Self::block(&vrs, derivs) {
            let (u, d) = (&values[first..first + N], &derivs[first..first + N]);
            let continues = self.is_constant() && d.iter().all(|x| *x == 0.0) && self.u0 == *u;
            self.u0.copy_from_slice(u);
            self.du.copy_from_slice(d);
            self.t0 = t0;
            return continues;
        }
        let next = Self::from_values(values, derivs, vrs, t0);
        let continues = self.continues_as(&next);
        *self = next;
        continues
    }

    /// u(t).
    #[inline]
    pub fn at(&self, t: f64) -> [f64; N] {
        let dt = t - self.t0;
        std::array::from_fn(|i| self.u0[i] + self.du[i] * dt)
    }

    /// Whether the signal is constant over the step (no derivatives set).
    #[inline]
    pub fn is_constant(&self) -> bool {
        self.du.iter().all(|d| *d == 0.0)
    }

    /// Whether a right-hand side evaluated with this signal (the last step's) at the end of its
    /// step is also the one of `next` from there on: both constant and equal. Then the
    /// integrator's FSAL stage stays valid. (A constant signal is its u0 everywhere: u0 + 0·dt
    /// = u0 for the finite values an instance accepts.)
    pub fn continues_as(&self, next: &Self) -> bool {
        self.is_constant() && next.is_constant() && self.u0 == next.u0
    }

    /// Appends [`InputSignal::WORDS`] words for `signal` (zeros for none).
    pub fn save(signal: Option<&Self>, out: &mut Vec<f64>) {
        match signal {
            Some(s) => {
                out.push(1.0);
                out.extend(s.u0);
                out.extend(s.du);
                out.push(s.t0);
            }
            None => out.extend(std::iter::repeat(0.0).take(Self::WORDS)),
        }
    }

    /// The signal saved by [`InputSignal::save`] at the start of `w` (at least
    /// [`InputSignal::WORDS`] words), or None if none was saved.
    pub fn restore(w: &[f64]) -> Option<Self> {
        (w[0] != 0.0).then(|| InputSignal {
            u0: std::array::from_fn(|i| w[1 + i]),
            du: std::array::from_fn(|i| w[1 + N + i]),
            t0: w[1 + 2 * N],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::InputSignal;

    #[test]
    fn declared_variables_expand_into_rows_with_their_roles() {
        use super::{Role, StateInit, VarType};
        use crate::declare::{var_count, var_offset, Kind, Names, Var};
        fn knowns(i: usize) -> Vec<u32> {
            vec![7, i as u32]
        }
        const VARS: [Var; 6] = [
            Var::real("on", Names::One, 1, Kind::Parameter, "", "a switch")
                .of_type(VarType::Boolean),
            Var::real("u", Names::One, 1, Kind::Input, "N", "input"),
            Var::real(
                "q",
                Names::Indexed,
                2,
                Kind::State {
                    derivative_of: None,
                    approx: Some(knowns),
                },
                "m",
                "q {i} of {label}",
            )
            .labelled(&["a", "b"])
            .start(3.0),
            Var::real("v", Names::Indexed, 2, Kind::state(Some("q")), "m/s", "v"),
            Var::real(
                "px",
                Names::List(&["px", "py"]),
                2,
                Kind::output(&["u", "q"]),
                "m",
                "{label}",
            )
            .labelled(&["x", "y"]),
            Var::real("e", Names::One, 1, Kind::output(&["py", "v"]), "J", "e"),
        ];
        assert_eq!((var_offset(&VARS, "v"), var_offset(&VARS, "py")), (4, 7));
        assert_eq!(var_count(&VARS), 9);
        let mut t = super::TableBuilder::default();
        t.push(
            "p".into(),
            VarType::Real,
            Role::Parameter,
            "",
            0.0,
            None,
            "".into(),
        );
        t.variables(&VARS, &|name, i| match (name, i) {
            ("q", 1) => Some(9.0),
            ("px", 1) => Some(-1.0),
            _ => None,
        });
        let v = t.finish();
        let names: Vec<&str> = v.iter().map(|x| x.name.as_str()).collect();
        assert_eq!(
            names,
            ["p", "on", "u", "q[1]", "q[2]", "v[1]", "v[2]", "px", "py", "e"]
        );
        assert_eq!(
            (v[1].ty, v[1].role.clone()),
            (VarType::Boolean, Role::Parameter)
        );
        assert_eq!((v[2].ty, v[2].role.clone()), (VarType::Real, Role::Input));
        assert_eq!(
            (v[3].start, v[4].start, v[7].start, v[8].start),
            (3.0, 9.0, 0.0, -1.0)
        );
        assert_eq!(v[4].description, "q 2 of b");
        assert_eq!(
            v[3].role,
            Role::State {
                derivative_of: None,
                init: StateInit::Approx {
                    depends_on: vec![7, 0]
                }
            }
        );
        assert_eq!(
            v[6].role,
            Role::State {
                derivative_of: Some(4),
                init: StateInit::Exact
            }
        );
        assert_eq!(
            v[8].role,
            Role::Output {
                derivative_of: None,
                depends_on: vec![2, 3, 4]
            }
        );
        assert_eq!(v[8].description, "y");
        // A listed name is that element alone, the first one included.
        assert_eq!(
            v[9].role,
            Role::Output {
                derivative_of: None,
                depends_on: vec![8, 5, 6]
            }
        );
    }

    #[test]
    fn a_model_table_is_laid_out_as_the_compile_time_value_references_say() {
        use crate::declare::{solver_vrs, table_len, var_vr, Kind, Names, Param, Var};
        use crate::real;
        #[derive(Default)]
        struct P {
            a: f64,
            b: [f64; 2],
        }
        const PARAMS: [Param<P>; 2] = [
            real!("a", a, "", None, "a"),
            real!("b", [2] b, "", None, "b {i}"),
        ];
        const VARS: [Var; 2] = [
            Var::real("u", Names::One, 1, Kind::Input, "", "u"),
            Var::real("q", Names::Indexed, 2, Kind::state(None), "", "q"),
        ];
        let t = super::TableBuilder::model_table(&PARAMS, &P::default(), &VARS, &|_, _| None);
        assert_eq!(t.len(), table_len(&PARAMS, &VARS) as usize);
        let s = solver_vrs(&PARAMS);
        assert_eq!(
            (t[s.rtol].name.as_str(), t[s.max_steps].name.as_str()),
            ("solver_rtol", "solver_max_steps")
        );
        assert_eq!(t[var_vr(&PARAMS, &VARS, "u") as usize].name, "u");
        assert_eq!(t[var_vr(&PARAMS, &VARS, "q") as usize + 1].name, "q[2]");
    }

    #[test]
    fn solver_parameters_sit_where_solver_vrs_from_first_says() {
        let mut t = super::TableBuilder::default();
        t.push(
            "p".into(),
            super::VarType::Real,
            super::Role::Parameter,
            "",
            0.0,
            None,
            "".into(),
        );
        let vrs = t.solver_parameters();
        assert_eq!(vrs, crate::model::SolverVrs::from_first(1));
        let names: Vec<String> = t.finish().into_iter().map(|v| v.name).collect();
        assert_eq!(
            names[1..],
            [
                "solver_rtol",
                "solver_atol",
                "solver_max_step",
                "solver",
                "solver_max_steps"
            ]
        );
    }

    #[test]
    fn a_state_layout_reads_and_writes_the_states_where_they_are() {
        let layout = super::StateLayout {
            first: 2,
            integrals: &[9, 1],
        };
        let values: Vec<f64> = (0..10).map(|i| i as f64).collect();
        let x = layout.read::<6>(&values);
        assert_eq!(x.as_slice(), &[2.0, 3.0, 4.0, 5.0, 9.0, 1.0]);
        let mut back = vec![-1.0; 10];
        layout.write(&mut back, &x);
        assert_eq!(back, [-1.0, 1.0, 2.0, 3.0, 4.0, 5.0, -1.0, -1.0, -1.0, 9.0]);
        assert_eq!(layout.vrs(6).collect::<Vec<_>>(), [2, 3, 4, 5, 9, 1]);
        assert_eq!(layout.vr(6, 4), 9);
    }

    #[test]
    fn an_input_signal_ramps_saves_and_knows_when_a_stage_stays_valid() {
        let values = [9.0, 1.0, 2.0, 3.0];
        let derivs = [0.0, 0.0, 10.0];
        let u = InputSignal::<2>::from_values(&values, &derivs, [1, 2], 0.5);
        assert_eq!(u.u0, [1.0, 2.0]);
        assert_eq!(u.du, [0.0, 10.0]);
        assert_eq!(u.at(0.6), [1.0, 2.0 + 10.0 * (0.6 - 0.5)]);
        // Derivatives beyond the end of `derivs` are zero.
        let held = InputSignal::<2>::from_values(&values, &derivs[..1], [1, 3], 0.5);
        assert!(held.is_constant() && !u.is_constant());
        // Consecutive references but too few derivatives: the missing one is zero as well.
        let short = InputSignal::<2>::from_values(&values, &derivs[..2], [1, 2], 0.5);
        assert_eq!((short.u0, short.du), ([1.0, 2.0], [0.0, 0.0]));
        let mut same = held;
        same.t0 = 0.7;
        assert!(held.continues_as(&same));
        let mut other = same;
        other.u0[1] += 1e-12;
        assert!(!held.continues_as(&other));
        assert!(
            !u.continues_as(&u),
            "a ramp never continues: its stage is at t0 only"
        );
        let mut w = Vec::new();
        InputSignal::save(Some(&u), &mut w);
        InputSignal::<2>::save(None, &mut w);
        assert_eq!(w.len(), 2 * InputSignal::<2>::WORDS);
        assert_eq!(InputSignal::<2>::restore(&w), Some(u));
        assert_eq!(
            InputSignal::<2>::restore(&w[InputSignal::<2>::WORDS..]),
            None
        );
    }

    #[test]
    fn refreshing_in_place_reads_what_from_values_reads_and_tells_continues_as() {
        let values = [9.0, 1.0, 2.0, 3.0];
        let zero = [0.0; 4];
        let ramp = [0.0, 0.0, 10.0, 0.0];
        // (old signal, values, derivatives, references): consecutive and scattered references,
        // held and ramped inputs, equal and other values.
        let held = InputSignal::<2>::from_values(&values, &zero, [1, 2], 0.0);
        let other = InputSignal::<2>::from_values(&values, &zero, [2, 3], 0.0);
        let ramped = InputSignal::<2>::from_values(&values, &ramp, [1, 2], 0.0);
        for old in [held, other, ramped] {
            for derivs in [&zero[..], &ramp[..], &ramp[..1]] {
                for vrs in [[1, 2], [2, 3], [3, 1]] {
                    let next = InputSignal::<2>::from_values(&values, derivs, vrs, 0.25);
                    let mut refreshed = old;
                    let continues = refreshed.refresh_from_values(&values, derivs, vrs, 0.25);
                    assert_eq!(refreshed, next, "{old:?} {derivs:?} {vrs:?}");
                    assert_eq!(
                        continues,
                        old.continues_as(&next),
                        "{old:?} {derivs:?} {vrs:?}"
                    );
                }
            }
        }
        // Both answers occur above: a held signal continues as itself, a ramp never does.
        let mut again = held;
        assert!(again.refresh_from_values(&values, &zero, [1, 2], 0.5));
        let mut again = ramped;
        assert!(!again.refresh_from_values(&values, &ramp, [1, 2], 0.5));
    }
}
