//! DampedPendulum: a point mass m on a massless rod of length l, hinged at the origin, with
//! viscous damping d in the hinge and a torque input τ. A test-only model (cargo feature
//! `test-models`): it proves the steps of docs/ADDING_A_MODEL.md, and its FMU is checked
//! against closed-form solutions.
//!
//! θ is the angle of the rod from the downward vertical, counter-clockwise positive; x forward,
//! y up, gravity along −y. The equation of motion is
//!
//! m l² θ̈ = τ − d θ̇ − m g l sin θ,
//!
//! and the integrated state is x = (θ, θ̇, W_in, W_diss) with Ẇ_in = τ θ̇ and Ẇ_diss = d θ̇², so
//! that E_total(t) − E_total(0) = W_in − W_diss.

use nalgebra::SVector;

use crate::declare::{self, Kind, Names, Param, Var};
use crate::driver::Driver;
use crate::error::ModelError;
use crate::model::{AutoSolver, Layout, Model};
use crate::ode::BS32;
use crate::real;
use crate::sim::{Experiment, ModelInfo, StateLayout, TableBuilder};

/// Size of the integrated state (θ, θ̇, W_in, W_diss).
pub const NX: usize = 4;
/// Number of inputs (τ).
pub const NU: usize = 1;
/// The integrated state.
pub type State = SVector<f64, NX>;

/// The physical parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Gravitational acceleration in m/s², along −y.
    pub g: f64,
    /// Mass of the bob in kg.
    pub m: f64,
    /// Rod length in m.
    pub l: f64,
    /// Hinge damping in N·m·s/rad.
    pub d: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            g: 9.81,
            m: 1.0,
            l: 1.0,
            d: 0.1,
        }
    }
}

/// The physical parameters, declared once (value references 0..).
pub const PARAMETERS: [Param<Params>; 4] = [
    real!(
        "g",
        g,
        "m/s2",
        Some(0.0),
        "gravitational acceleration, along -y"
    ),
    real!("m", m, "kg", Some(0.0), "mass of the bob"),
    real!("l", l, "m", Some(0.0), "length of the massless rod"),
    real!(
        "d",
        d,
        "N.m.s/rad",
        Some(0.0),
        "viscous damping of the hinge"
    ),
];

/// Every variable after the parameters and the solver settings, declared once, in table order.
pub const VARIABLES: [Var; 12] = [
    Var::real(
        "tau",
        Names::One,
        1,
        Kind::Input,
        "N.m",
        "torque on the rod at the hinge, counter-clockwise positive",
    ),
    Var::real(
        "theta",
        Names::One,
        1,
        Kind::state(None),
        "rad",
        "angle of the rod from the downward vertical, counter-clockwise positive",
    )
    .start(0.5),
    Var::real(
        "omega",
        Names::One,
        1,
        Kind::state(Some("theta")),
        "rad/s",
        "angular velocity",
    ),
    Var::real(
        "alpha",
        Names::One,
        1,
        Kind::Output {
            derivative_of: Some("omega"),
            depends_on: &["tau", "theta", "omega"],
        },
        "rad/s2",
        "angular acceleration",
    ),
    Var::real(
        "E_kin",
        Names::One,
        1,
        Kind::output(&["omega"]),
        "J",
        "kinetic energy",
    ),
    Var::real(
        "E_pot",
        Names::One,
        1,
        Kind::output(&["theta"]),
        "J",
        "potential energy of gravity, zero with the rod hanging down",
    ),
    Var::real(
        "E_total",
        Names::One,
        1,
        Kind::output(&["theta", "omega"]),
        "J",
        "E_kin + E_pot",
    ),
    // The works are integrated states, with P_in and P_diss (at the end) their derivatives.
    Var::real(
        "W_in",
        Names::One,
        1,
        Kind::state(None),
        "J",
        "work done by tau since the start",
    ),
    Var::real(
        "W_diss",
        Names::One,
        1,
        Kind::state(None),
        "J",
        "energy dissipated by the hinge damping since the start",
    ),
    Var::real(
        "x",
        Names::List(&["x", "y"]),
        2,
        Kind::output(&["theta"]),
        "m",
        "bob position, {label}",
    )
    .labelled(&["forward", "up"]),
    Var::real(
        "P_in",
        Names::One,
        1,
        Kind::Output {
            derivative_of: Some("W_in"),
            depends_on: &["tau", "omega"],
        },
        "W",
        "power of tau, tau omega: the derivative of W_in",
    ),
    Var::real(
        "P_diss",
        Names::One,
        1,
        Kind::Output {
            derivative_of: Some("W_diss"),
            depends_on: &["omega"],
        },
        "W",
        "power dissipated by the hinge damping, d omega^2: the derivative of W_diss",
    ),
];

/// Value references of the variable table, from the declarations.
pub mod vr {
    /// Number of physical parameters (they come first).
    pub const N_PARAM: u32 = crate::declare::count(&super::PARAMETERS) as u32;
    /// solver_rtol; the other four solver parameters follow.
    pub const SOLVER_RTOL: u32 = SOLVERS.rtol as u32;
    /// The solver parameters, after the physical ones.
    pub const SOLVERS: crate::model::SolverVrs = crate::declare::solver_vrs(&super::PARAMETERS);
    const fn var(name: &str) -> u32 {
        crate::declare::var_vr(&super::PARAMETERS, &super::VARIABLES, name)
    }
    /// tau (N.m), the input.
    pub const TAU: u32 = var("tau");
    /// theta (rad), state.
    pub const THETA: u32 = var("theta");
    /// omega (rad/s), state.
    pub const OMEGA: u32 = var("omega");
    /// alpha (rad/s2), output.
    pub const ALPHA: u32 = var("alpha");
    /// E_kin (J).
    pub const E_KIN: u32 = var("E_kin");
    /// E_pot (J).
    pub const E_POT: u32 = var("E_pot");
    /// E_total (J).
    pub const E_TOTAL: u32 = var("E_total");
    /// W_in (J), integrated.
    pub const W_IN: u32 = var("W_in");
    /// W_diss (J), integrated.
    pub const W_DISS: u32 = var("W_diss");
    /// x of the bob (m).
    pub const X: u32 = var("x");
    /// y of the bob (m).
    pub const Y: u32 = var("y");
    /// P_in (W), the derivative of W_in.
    pub const P_IN: u32 = var("P_in");
    /// P_diss (W), the derivative of W_diss.
    pub const P_DISS: u32 = var("P_diss");
    /// Number of variables.
    pub const COUNT: u32 = crate::declare::table_len(&super::PARAMETERS, &super::VARIABLES);
}

/// The pendulum with its parameters.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DampedPendulum {
    p: Params,
}

impl DampedPendulum {
    /// A pendulum with the parameters `p`, or why they are invalid.
    pub fn new(p: Params) -> Result<Self, ModelError> {
        for (name, value) in [("g", p.g), ("m", p.m), ("l", p.l), ("d", p.d)] {
            if !value.is_finite() || value < 0.0 {
                return Err(ModelError::InvalidParameter {
                    name,
                    value,
                    reason: "must be finite and not negative",
                });
            }
        }
        if !(p.m > 0.0 && p.l > 0.0) {
            return Err(ModelError::InvalidParameter {
                name: "m/l",
                value: p.m * p.l,
                reason: "the mass and the length must be positive",
            });
        }
        Ok(DampedPendulum { p })
    }

    /// θ̈ at (θ, θ̇) with the torque τ.
    #[inline]
    pub fn acceleration(&self, theta: f64, omega: f64, tau: f64) -> f64 {
        let Params { g, m, l, d } = self.p;
        (tau - d * omega - m * g * l * theta.sin()) / (m * l * l)
    }
}

/// The variable table: [`PARAMETERS`], the solver settings and [`VARIABLES`].
pub fn variables() -> Vec<crate::sim::Variable> {
    TableBuilder::model_table(&PARAMETERS, &Params::default(), &VARIABLES, &|_, _| None)
}

/// The model's declaration.
pub fn info() -> ModelInfo {
    ModelInfo {
        name: <DampedPendulum as Model<NX, NU>>::NAME,
        description: "Point-mass pendulum with viscous hinge damping and a torque input (test model)",
        documentation: "A point mass m on a massless rod of length l hinged at the origin: \
m l^2 theta'' = tau - d theta' - m g l sin(theta). theta from the downward vertical, counter-clockwise positive.",
        variables: variables(),
        experiment: Experiment {
            start: 0.0,
            stop: 10.0,
            step: 1e-2,
            tolerance: 1e-6,
        },
        example: None,
        event_indicators: <DampedPendulum as Model<NX, NU>>::EVENT_INDICATORS,
    }
}

/// A DampedPendulum simulation: the generic driver.
pub type DampedPendulumSim = Driver<DampedPendulum, NX, NU>;

impl Model<NX, NU> for DampedPendulum {
    type Cache = ();

    const NAME: &'static str = "DampedPendulum";

    const LAYOUT: Layout<NU> = Layout {
        states: StateLayout {
            first: vr::THETA as usize,
            integrals: &[vr::W_IN as usize, vr::W_DISS as usize],
        },
        inputs: [vr::TAU as usize],
        solver: vr::SOLVERS,
    };
    const NOMINALS: [f64; NX] =
        crate::declare::state_nominals(&PARAMETERS, &VARIABLES, Self::LAYOUT.states);
    const POSITIONS: usize = 1;
    const AUTO: AutoSolver = AutoSolver::Method(&BS32);

    fn info() -> ModelInfo {
        info()
    }

    fn from_parameters(values: &[f64]) -> Result<Self, ModelError> {
        DampedPendulum::new(declare::read(&PARAMETERS, values, 0))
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
        let (theta, omega, tau) = (x[0], x[1], u[0]);
        dx[0] = omega;
        dx[1] = self.acceleration(theta, omega, tau);
        dx[2] = tau * omega;
        dx[3] = self.p.d * omega * omega;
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
        let Params { g, m, l, .. } = self.p;
        let (theta, omega) = (x[0], x[1]);
        let e_kin = 0.5 * m * l * l * omega * omega;
        let e_pot = m * g * l * (1.0 - theta.cos());
        values[vr::ALPHA as usize] = self.acceleration(theta, omega, u[0]);
        values[vr::E_KIN as usize] = e_kin;
        values[vr::E_POT as usize] = e_pot;
        values[vr::E_TOTAL as usize] = e_kin + e_pot;
        values[vr::X as usize] = l * theta.sin();
        values[vr::Y as usize] = -l * theta.cos();
        values[vr::P_IN as usize] = u[0] * omega;
        values[vr::P_DISS as usize] = self.p.d * omega * omega;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Simulation;

    #[test]
    fn value_references_match_the_table() {
        let vars = variables();
        assert_eq!(vars.len(), vr::COUNT as usize);
        let by = |n: &str| vars.iter().find(|v| v.name == n).unwrap().vr;
        assert_eq!(by("solver_rtol"), vr::SOLVER_RTOL);
        assert_eq!(by("solver_max_steps"), vr::SOLVER_RTOL + 4);
        for (name, k) in [("tau", vr::TAU), ("theta", vr::THETA), ("alpha", vr::ALPHA)] {
            assert_eq!(by(name), k, "{name}");
        }
        assert_eq!((by("W_in"), by("y")), (vr::W_IN, vr::Y));
    }

    #[test]
    fn small_swings_follow_the_damped_linear_oscillator_and_energy_balances() {
        let mut values = info().start_values();
        values[vr::THETA as usize] = 1e-4;
        values[vr::SOLVER_RTOL as usize] = 1e-10;
        values[vr::SOLVER_RTOL as usize + 1] = 1e-14;
        let mut sim = DampedPendulumSim::new();
        sim.initialize(&mut values, 0.0, None).unwrap();
        let e0 = values[vr::E_TOTAL as usize];
        let p = Params::default();
        let w0 = (p.g / p.l).sqrt();
        let zeta = p.d / (2.0 * p.m * p.l * p.l * w0);
        let wd = w0 * (1.0 - zeta * zeta).sqrt();
        for k in 1..=300 {
            let t = 0.01 * k as f64;
            sim.do_step(&mut values, t, &[]).unwrap();
            let exact =
                1e-4 * (-zeta * w0 * t).exp() * ((wd * t).cos() + zeta * w0 / wd * (wd * t).sin());
            // sin θ = θ to 1.7e-9 relative at 1e-4 rad.
            assert!(
                (values[vr::THETA as usize] - exact).abs() < 1e-11,
                "t = {t}: {} against {exact}",
                values[vr::THETA as usize]
            );
        }
        // E_total(t) − E_total(0) = W_in − W_diss, with W_in = 0: to the tolerance, a small
        // fraction of the energy dissipated (about a quarter of e0 by t = 3 s).
        let balance = values[vr::E_TOTAL as usize] - e0 + values[vr::W_DISS as usize];
        assert!(values[vr::W_DISS as usize] > 0.2 * e0, "{values:?}");
        assert!(balance.abs() < 1e-8 * e0, "{balance} of {e0}");
    }
}
