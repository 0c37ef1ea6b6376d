//! BouncingBall: a point mass m falling under gravity g onto the ground h = 0, with a vertical
//! force input F, bouncing with the coefficient of restitution e. A test-only model (cargo
//! feature `test-models`; a test entry of the registry, so `--model BouncingBall` packages it):
//! it exercises event location in co-simulation ([`Model::LOCATE_EVENTS`]) and Model Exchange's
//! event mode ([`Model::pending_event`], discrete states) against closed-form impact times.
//!
//! In flight m v̇ = F − m g, ḣ = v, Ẇ_in = F v. The event indicator is the height h; at an
//! impact (h reaching 0 with v < 0) the event map sets v ← −e v and books the kinetic energy
//! lost, ½ m v² (1 − e²), into W_diss, so that E(t) − E(0) = W_in − W_diss with
//! E = ½ m v² + m g h holds across impacts.
//!
//! Discrete states, the last [`Model::DISCRETE`] = 2 entries of x with a zero derivative
//! (docs/ADDING_A_MODEL.md, "Events"): the number of impacts (an Integer output) and the time of
//! the last one (a Real output), which only the event map changes. In Model Exchange they are
//! not continuous states: the importer integrates (h, v, W_in, W_diss) and the FMU keeps the
//! discrete states in its value array, changed by fmi2NewDiscreteStates. Against chattering and
//! Zeno sequences the indicator is disarmed for `t_min` after an impact (it reads 1 m, no
//! crossing), and the ball comes to rest when its rebound speed would be below `v_rest`: the
//! event map then returns [`EventOutcome::Terminate`].
//!
//! x = (h, v, W_in, W_diss, impacts, t_impact).

use nalgebra::SVector;

use crate::declare::{self, Kind, Names, Param, Var};
use crate::driver::Driver;
use crate::error::ModelError;
use crate::model::{AutoSolver, EventOutcome, Layout, Model};
use crate::ode::BS32;
use crate::real;
use crate::sim::{Experiment, ModelInfo, StateLayout, TableBuilder, VarType};

/// Size of the integrated state (h, v, W_in, W_diss, impacts, t_impact).
pub const NX: usize = 6;
/// Number of inputs (F).
pub const NU: usize = 1;
/// The integrated state.
pub type State = SVector<f64, NX>;

/// The physical parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Gravitational acceleration in m/s², along −h.
    pub g: f64,
    /// Mass in kg.
    pub m: f64,
    /// Coefficient of restitution (1).
    pub e: f64,
    /// Time in s after an impact during which the indicator is disarmed.
    pub t_min: f64,
    /// Rebound speed in m/s below which the ball comes to rest (the simulation ends).
    pub v_rest: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            g: 9.81,
            m: 1.0,
            e: 0.8,
            t_min: 1e-3,
            v_rest: 0.0,
        }
    }
}

/// The physical parameters, declared once (value references 0..).
pub const PARAMETERS: [Param<Params>; 5] = [
    real!(
        "g",
        g,
        "m/s2",
        Some(0.0),
        "gravitational acceleration, downward"
    ),
    real!("m", m, "kg", Some(0.0), "mass of the ball"),
    real!("e", e, "1", Some(0.0), "coefficient of restitution"),
    real!(
        "t_min",
        t_min,
        "s",
        Some(0.0),
        "time after an impact during which the ground is not detected"
    ),
    real!(
        "v_rest",
        v_rest,
        "m/s",
        Some(0.0),
        "rebound speed below which the ball rests and the simulation ends"
    ),
];

/// Every variable after the parameters and the solver settings, declared once, in table order.
/// The derivative variables (v, a, P_in, P_diss) are in the order of x's continuous part, which
/// is Model Exchange's state vector (h, v, W_in, W_diss); the discrete states impacts and
/// t_impact are outputs of nothing, which only the event map changes.
pub const VARIABLES: [Var; 11] = [
    Var::real(
        "F",
        Names::One,
        1,
        Kind::Input,
        "N",
        "vertical force on the ball, upward positive",
    ),
    Var::real(
        "h",
        Names::One,
        1,
        Kind::state(None),
        "m",
        "height above the ground",
    )
    .start(1.0),
    Var::real(
        "v",
        Names::One,
        1,
        Kind::state(Some("h")),
        "m/s",
        "vertical velocity, upward positive",
    ),
    Var::real(
        "W_in",
        Names::One,
        1,
        Kind::state(None),
        "J",
        "work done by F since the start",
    ),
    Var::real(
        "W_diss",
        Names::One,
        1,
        Kind::state(None),
        "J",
        "energy lost in the impacts since the start",
    ),
    Var::real(
        "impacts",
        Names::One,
        1,
        Kind::output(&[]),
        "",
        "number of impacts so far (discrete state: changed only at events)",
    )
    .of_type(VarType::Integer),
    Var::real(
        "t_impact",
        Names::One,
        1,
        Kind::output(&[]),
        "s",
        "time of the last impact (discrete state: changed only at events)",
    )
    .start(-1e9),
    Var::real(
        "a",
        Names::One,
        1,
        Kind::Output {
            derivative_of: Some("v"),
            depends_on: &["F"],
        },
        "m/s2",
        "vertical acceleration between impacts, F/m - g; the derivative of v",
    ),
    Var::real(
        "P_in",
        Names::One,
        1,
        Kind::Output {
            derivative_of: Some("W_in"),
            depends_on: &["F", "v"],
        },
        "W",
        "power of F, F v; the derivative of W_in",
    ),
    Var::real(
        "P_diss",
        Names::One,
        1,
        Kind::Output {
            derivative_of: Some("W_diss"),
            depends_on: &[],
        },
        "W",
        "dissipated power between impacts (0: the impacts book their loss at once); the derivative of W_diss",
    ),
    Var::real(
        "E_total",
        Names::One,
        1,
        Kind::output(&["h", "v"]),
        "J",
        "kinetic plus potential energy",
    ),
];

/// Value references of the variable table, from the declarations.
pub mod vr {
    /// The solver parameters, after the physical ones.
    pub const SOLVERS: crate::model::SolverVrs = crate::declare::solver_vrs(&super::PARAMETERS);
    const fn var(name: &str) -> u32 {
        crate::declare::var_vr(&super::PARAMETERS, &super::VARIABLES, name)
    }
    /// g (m/s²).
    pub const G: u32 = 0;
    /// e (1).
    pub const E: u32 = 2;
    /// t_min (s).
    pub const T_MIN: u32 = 3;
    /// v_rest (m/s).
    pub const V_REST: u32 = 4;
    /// F (N), the input.
    pub const F: u32 = var("F");
    /// h (m), state.
    pub const H: u32 = var("h");
    /// v (m/s), state.
    pub const V: u32 = var("v");
    /// impacts (1), discrete state.
    pub const IMPACTS: u32 = var("impacts");
    /// t_impact (s), discrete state.
    pub const T_IMPACT: u32 = var("t_impact");
    /// W_in (J).
    pub const W_IN: u32 = var("W_in");
    /// W_diss (J).
    pub const W_DISS: u32 = var("W_diss");
    /// a (m/s²), the derivative of v.
    pub const A: u32 = var("a");
    /// P_in (W), the derivative of W_in.
    pub const P_IN: u32 = var("P_in");
    /// P_diss (W), the derivative of W_diss.
    pub const P_DISS: u32 = var("P_diss");
    /// E_total (J).
    pub const E_TOTAL: u32 = var("E_total");
    // h and v are one run of value references (q, q̇ of the layout).
    const _: () = assert!(V == H + 1);
}

/// The ball with its parameters.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BouncingBall {
    p: Params,
}

/// The variable table: [`PARAMETERS`], the solver settings and [`VARIABLES`].
pub fn variables() -> Vec<crate::sim::Variable> {
    TableBuilder::model_table(&PARAMETERS, &Params::default(), &VARIABLES, &|_, _| None)
}

/// The model's declaration.
pub fn info() -> ModelInfo {
    ModelInfo {
        name: <BouncingBall as Model<NX, NU>>::NAME,
        description:
            "Bouncing ball with a coefficient of restitution (test model of event location)",
        documentation: "m v' = F - m g, h' = v; at h = 0 with v < 0: v <- -e v.",
        variables: variables(),
        experiment: Experiment {
            start: 0.0,
            stop: 3.0,
            step: 1e-2,
            tolerance: 1e-6,
        },
        example: None,
        event_indicators: <BouncingBall as Model<NX, NU>>::EVENT_INDICATORS,
    }
}

/// A BouncingBall simulation: the generic driver.
pub type BouncingBallSim = Driver<BouncingBall, NX, NU>;

impl Model<NX, NU> for BouncingBall {
    type Cache = ();

    const NAME: &'static str = "BouncingBall";

    const LAYOUT: Layout<NU> = Layout {
        states: StateLayout {
            first: vr::H as usize,
            integrals: &[
                vr::W_IN as usize,
                vr::W_DISS as usize,
                vr::IMPACTS as usize,
                vr::T_IMPACT as usize,
            ],
        },
        inputs: [vr::F as usize],
        solver: vr::SOLVERS,
    };
    const NOMINALS: [f64; NX] =
        crate::declare::state_nominals(&PARAMETERS, &VARIABLES, Self::LAYOUT.states);
    const DISCRETE: usize = 2;
    const POSITIONS: usize = 1;
    const AUTO: AutoSolver = AutoSolver::Method(&BS32);
    const EVENT_INDICATORS: usize = 1;
    const LOCATE_EVENTS: bool = true;

    fn info() -> ModelInfo {
        info()
    }

    fn from_parameters(values: &[f64]) -> Result<Self, ModelError> {
        let p: Params = declare::read(&PARAMETERS, values, 0);
        for (name, value) in [
            ("g", p.g),
            ("m", p.m),
            ("e", p.e),
            ("t_min", p.t_min),
            ("v_rest", p.v_rest),
        ] {
            if !value.is_finite() || value < 0.0 {
                return Err(ModelError::InvalidParameter {
                    name,
                    value,
                    reason: "must be finite and not negative",
                });
            }
        }
        if !(p.m > 0.0 && p.e <= 1.0) {
            return Err(ModelError::InvalidParameter {
                name: "m/e",
                value: p.e,
                reason: "the mass must be positive and e at most 1",
            });
        }
        Ok(BouncingBall { p })
    }

    fn start(&self, _values: &mut [f64], _t0: f64) -> Result<(), ModelError> {
        Ok(())
    }

    fn rhs(
        &self,
        _cache: &mut (),
        _t: f64,
        x: &State,
        u: &[f64; NU],
        dx: &mut State,
    ) -> Result<(), ModelError> {
        let Params { g, m, .. } = self.p;
        dx[0] = x[1];
        dx[1] = u[0] / m - g;
        dx[2] = u[0] * x[1];
        dx[3] = 0.0;
        // The discrete states do not move between events.
        dx[4] = 0.0;
        dx[5] = 0.0;
        Ok(())
    }

    fn outputs(
        &self,
        _cache: &mut (),
        _t: f64,
        x: &State,
        u: &[f64; NU],
        values: &mut [f64],
    ) -> Result<(), ModelError> {
        let Params { g, m, .. } = self.p;
        // The derivative variables as rhs computes them.
        values[vr::A as usize] = u[0] / m - g;
        values[vr::P_IN as usize] = u[0] * x[1];
        values[vr::P_DISS as usize] = 0.0;
        values[vr::E_TOTAL as usize] = 0.5 * m * x[1] * x[1] + m * g * x[0];
        Ok(())
    }

    fn event_indicators(
        &self,
        t: f64,
        x: &State,
        _u: &[f64; NU],
        z: &mut [f64],
    ) -> Result<(), ModelError> {
        // Disarmed for t_min after an impact: a positive constant, so the rebound from a height
        // at or just below 0 is not a crossing.
        z[0] = if t - x[5] < self.p.t_min { 1.0 } else { x[0] };
        Ok(())
    }

    fn pending_event(
        &self,
        t: f64,
        x: &State,
        _u: &[f64; NU],
    ) -> Result<Option<usize>, ModelError> {
        // The last impact after the current time: the importer went back past an event without
        // restoring the FMU state from before it, so the discrete states are not those of t.
        if t < x[5] {
            return Err(ModelError::Inconsistent {
                what: "the last impact is later than the current time (went back past an event without restoring the FMU state); t, t_impact",
                values: [t, x[5], 0.0, 0.0],
            });
        }
        // An impact: on or below the ground, falling, and armed (as the indicator says).
        let armed = t - x[5] >= self.p.t_min;
        Ok((armed && x[0] <= 0.0 && x[1] < 0.0).then_some(0))
    }

    fn event_map(
        &self,
        index: usize,
        t: f64,
        x: &mut State,
        _u: &[f64; NU],
    ) -> Result<EventOutcome, ModelError> {
        let Params { m, e, v_rest, .. } = self.p;
        if index != 0 {
            return Err(ModelError::InvalidParameter {
                name: "event indicator",
                value: index as f64,
                reason: "the ball has one",
            });
        }
        let v = x[1];
        // Arming at a height below 0 (a rebound shorter than t_min) counts as an impact too; a
        // crossing upwards (v ≥ 0) changes nothing but re-arms.
        x[5] = t;
        if v >= 0.0 {
            return Ok(EventOutcome::Continue);
        }
        x[4] += 1.0;
        x[1] = -e * v;
        x[3] += 0.5 * m * v * v * (1.0 - e * e);
        if -e * v < v_rest {
            return Ok(EventOutcome::Terminate);
        }
        Ok(EventOutcome::Continue)
    }
}

#[cfg(test)]
mod tests;
