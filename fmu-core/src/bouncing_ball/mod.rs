//! BouncingBall: a point mass m falling under gravity g onto the ground h = 0, with a vertical
//! force input F, bouncing with the coefficient of restitution e. A test-only model (cargo
//! feature `test-models`, not in the registry, so no FMU is built of it): it exercises event
//! location in co-simulation ([`Model::LOCATE_EVENTS`]) against closed-form impact times.
//!
//! In flight m v̇ = F − m g, ḣ = v, Ẇ_in = F v. The event indicator is the height h; at an
//! impact (h reaching 0 with v < 0) the event map sets v ← −e v and books the kinetic energy
//! lost, ½ m v² (1 − e²), into W_diss, so that E(t) − E(0) = W_in − W_diss with
//! E = ½ m v² + m g h holds across impacts.
//!
//! Discrete state, kept in x with a zero derivative (docs/ADDING_A_MODEL.md, "Events"): the
//! number of impacts and the time of the last one. Against chattering and Zeno sequences the
//! indicator is disarmed for `t_min` after an impact (it reads 1 m, no crossing), and the ball
//! comes to rest when its rebound speed would be below `v_rest`: the event map then returns
//! [`EventOutcome::Terminate`].
//!
//! x = (h, v, impacts, t_impact, W_in, W_diss).

use nalgebra::SVector;

use crate::declare::{self, Kind, Names, Param, Var};
use crate::driver::Driver;
use crate::error::ModelError;
use crate::model::{AutoSolver, EventOutcome, Layout, Model};
use crate::ode::BS32;
use crate::real;
use crate::sim::{Experiment, ModelInfo, StateLayout, TableBuilder};

/// Size of the integrated state (h, v, impacts, t_impact, W_in, W_diss).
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
pub const VARIABLES: [Var; 8] = [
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
        "impacts",
        Names::One,
        1,
        Kind::state(None),
        "1",
        "number of impacts so far (discrete state)",
    ),
    Var::real(
        "t_impact",
        Names::One,
        1,
        Kind::state(None),
        "s",
        "time of the last impact (discrete state)",
    )
    .start(-1e9),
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
    /// E_total (J).
    pub const E_TOTAL: u32 = var("E_total");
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
            integrals: &[vr::W_IN as usize, vr::W_DISS as usize],
        },
        inputs: [vr::F as usize],
        solver: vr::SOLVERS,
    };
    const NOMINALS: [f64; NX] =
        crate::declare::state_nominals(&PARAMETERS, &VARIABLES, Self::LAYOUT.states);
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
        // The discrete state does not move between events.
        dx[2] = 0.0;
        dx[3] = 0.0;
        dx[4] = u[0] * x[1];
        dx[5] = 0.0;
        Ok(())
    }

    fn outputs(
        &self,
        _cache: &mut (),
        _t: f64,
        x: &State,
        _u: &[f64; NU],
        values: &mut [f64],
    ) -> Result<(), ModelError> {
        let Params { g, m, .. } = self.p;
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
        z[0] = if t - x[3] < self.p.t_min { 1.0 } else { x[0] };
        Ok(())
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
        x[3] = t;
        if v >= 0.0 {
            return Ok(EventOutcome::Continue);
        }
        x[2] += 1.0;
        x[1] = -e * v;
        x[5] += 0.5 * m * v * v * (1.0 - e * e);
        if -e * v < v_rest {
            return Ok(EventOutcome::Terminate);
        }
        Ok(EventOutcome::Continue)
    }
}

#[cfg(test)]
mod tests;
