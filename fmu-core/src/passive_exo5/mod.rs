//! PassiveExo5: the planar passive exoskeleton of seed 000, five variable-length links (10 DOF),
//! torsion springs in the hinges and compression springs in the links (docs/MODEL.md §1).
//!
//! [`dynamics`] holds the equations of motion and the right-hand side of the integrated state;
//! this module declares the variables of the FMU interface ([`PARAMETERS`], [`VARIABLES`]) and
//! implements the model contract ([`Model`]), so that the generic driver ([`PassiveExo5Sim`])
//! integrates them.
//!
//! # Decisions where docs/MODEL.md is silent
//! - The integrated state is `x = (φ, ξ, φ̇, ξ̇, W_in, W_diss, W_human_pos, W_human_neg, J_tau2)`
//!   (25 values): the two works are integrated with the motion, so `E_total(t) − E_total(0) =
//!   W_in − W_diss` holds to the integrator's tolerance; the last three are the human's effort
//!   (docs/MODEL.md §1.5), quadratures outside the step-size control.
//! - Solver settings are parameters: `solver` (0 auto, 1 Dormand–Prince 5(4), 2 Bogacki–Shampine
//!   3(2), 3 fixed-step RK4 with step `solver_max_step`, 4 Runge–Kutta–Nyström 3(2), 5
//!   Kutta–Nyström 3(2)), `solver_rtol`, `solver_atol`, `solver_max_step`, `solver_max_steps`
//!   (per communication step). A tolerance given to fmi2SetupExperiment replaces `solver_rtol`.
//!   The absolute tolerance of each state is `solver_atol` times its nominal value (angles and
//!   their rates 1, ξ and ξ̇ 0.1, the works 10); `solver_atol` = 0, the default, takes the
//!   relative tolerance.
//!   "auto" picks, while it runs, whichever of the Kutta–Nyström 3(2) pair ([`KN32`]) and
//!   Dormand–Prince 5(4) costs fewer evaluations at new coordinates (the costly ones) per
//!   simulated second ([`AutoPolicy`](crate::ode::auto::AutoPolicy)): the 3(2) pair when the communication step, not the
//!   tolerance, limits the internal steps (two such evaluations per step against six), the 5(4)
//!   pair when the tolerance forces the 3(2) pair into several steps per communication step. That choice runs
//!   for rtol ≥ 1e-7, starting with the 3(2) pair; below, auto is the 5(4) pair throughout (a
//!   tight tolerance asks for accuracy, and at equal tolerance the 5(4) pair is the more accurate
//!   one).
//! - Why a Nyström pair and not Bogacki–Shampine 3(2): everything expensive in an evaluation
//!   (kinematics, M and its factorization, gravity and springs) depends on the position alone, and
//!   a Nyström pair can put stages at one position, where the next costs only the velocity terms
//!   and a solve ([`RhsCache`]). The third stage of [`KN32`] sits at the new position, so the next
//!   step's first stage (new velocities, and the importer's new inputs) is such a stage: a step
//!   costs two position evaluations, one velocity update and three solves. [`RKN32`](crate::ode::RKN32) (stages 2 and
//!   3 at one position, FSAL) costs the same within one call, and at each communication step
//!   (new inputs) a further update for them and a fourth solve; Bogacki–Shampine three position
//!   evaluations. On the
//!   reference phase at 1 ms steps [`KN32`] is also the most accurate of the three (at the
//!   default tolerance 6.0e-8 rad against 1.8e-7 and 3.2e-7 rad). Evaluations are still counted one each in the statistics;
//!   the auto policy counts only those at new coordinates, which leaves out the velocity and
//!   input updates (a fifth to two fifths of a full evaluation each) and the stepper's own work,
//!   so it leans a little towards Kutta–Nyström 3(2); where the tolerance forces the 3(2) pair
//!   into about three steps per communication step the two cost about the same, and auto runs
//!   either.
//! - `init_equilibrium` (off by default): when on, the link springs start in static equilibrium
//!   for the start angles; the ξ start values are then only the first guess of the solve.
//! - Input derivatives (fmi2SetRealInputDerivatives) extrapolate the inputs linearly over the next
//!   communication step only; the next step does not reuse them.
//! - E_pot takes gravity with y = 0 at the stance ankle and the springs at their rest values.

pub mod double_support;
pub mod dynamics;
#[cfg(test)]
mod effort_tests;
pub mod gait;
pub mod impact;
pub mod reference;
mod trig;
pub mod walk;

use std::f64::consts::PI;

use nalgebra::SVector;

pub use dynamics::{Coords, Params, PassiveExo5, Points, RhsCache, Terms, Workspace, NL, NQ};

use crate::declare::{self, Kind, Names, Param, Var};
use crate::driver::Driver;
use crate::error::ModelError;
use crate::model::{AutoSolver, Cache, Layout, Model};
#[cfg(doc)]
use crate::ode::KN32;
use crate::real;
#[cfg(doc)]
use crate::sim::Simulation;
use crate::sim::{Example, Experiment, ModelInfo, StateLayout, TableBuilder, VarType, Variable};

/// Duration of the single-support phase the model describes (seed 000: half the walking period),
/// in s: the default experiment's stop time. The dynamics do not depend on it.
pub const PHASE_DURATION: f64 = 0.36;

/// Size of the integrated state (φ, ξ, φ̇, ξ̇, W_in, W_diss, W_human_pos, W_human_neg, J_tau2).
pub const NX: usize = 25;
/// The integrated state.
pub type State = SVector<f64, NX>;

/// The physical parameters, declared once, in table order (value references 0..): every field
/// of [`Params`] with its FMU name, unit, lower bound and description. The solver settings
/// follow them in the table.
pub const PARAMETERS: [Param<Params>; 11] = [
    real!(
        "g",
        g,
        "m/s2",
        Some(0.0),
        "gravitational acceleration, along -y"
    ),
    real!(
        "mass_factor",
        mass_factor,
        "1",
        Some(0.0),
        "factor on the human link masses and inertias (1.5: the exoskeleton adds 50 %)"
    ),
    real!("m", [5] m, "kg", Some(0.0), "human link mass before mass_factor, split evenly over the two rigid parts, link {i} ({label})", &LINK_NAMES),
    real!("l_part", [5] l_part, "m", Some(0.0), "length of each of the two rigid parts (l_i1 = l_i2), link {i} ({label})", &LINK_NAMES),
    real!("I_part", [5] i_part, "kg.m2", Some(0.0), "inertia of one rigid part about its end, before mass_factor, link {i} ({label})", &LINK_NAMES),
    real!("xi_rest", [5] xi_rest, "m", Some(0.0), "free length of the link compression spring, link {i} ({label})", &LINK_NAMES),
    real!("k_link", [5] k_link, "N/m", Some(0.0), "link compression spring stiffness, link {i} ({label})", &LINK_NAMES),
    real!("b_link", [5] b_link, "N.s/m", Some(0.0), "link viscous damping, link {i} ({label})", &LINK_NAMES),
    real!("c_hinge", [5] c_hinge, "N.m/rad", Some(0.0), "torsion spring stiffness, hinge {i}: {label}", &HINGE_NAMES),
    real!("phi_rest", [5] phi_rest, "rad", None, "torsion spring rest angle, hinge {i}: {label}", &HINGE_NAMES),
    real!("d_hinge", [5] d_hinge, "N.m.s/rad", Some(0.0), "viscous damping, hinge {i}: {label}", &HINGE_NAMES),
];

/// Value references of the variable table (position in ModelVariables minus one).
pub mod vr {
    /// The value reference of the parameter `name` of [`super::PARAMETERS`].
    const fn at(name: &str) -> u32 {
        crate::declare::offset(&super::PARAMETERS, name) as u32
    }

    /// The value reference of the variable `name` of [`super::VARIABLES`].
    const fn var(name: &str) -> u32 {
        crate::declare::var_vr(&super::PARAMETERS, &super::VARIABLES, name)
    }

    /// g (m/s2).
    pub const G: u32 = at("g");
    /// mass_factor (1).
    pub const MASS_FACTOR: u32 = at("mass_factor");
    /// m[1..5] (kg).
    pub const M: u32 = at("m");
    /// l_part[1..5] (m).
    pub const L_PART: u32 = at("l_part");
    /// I_part[1..5] (kg.m2).
    pub const I_PART: u32 = at("I_part");
    /// xi_rest[1..5] (m).
    pub const XI_REST: u32 = at("xi_rest");
    /// k_link[1..5] (N/m).
    pub const K_LINK: u32 = at("k_link");
    /// b_link[1..5] (N.s/m).
    pub const B_LINK: u32 = at("b_link");
    /// c_hinge[1..5] (N.m/rad).
    pub const C_HINGE: u32 = at("c_hinge");
    /// phi_rest[1..5] (rad).
    pub const PHI_REST: u32 = at("phi_rest");
    /// d_hinge[1..5] (N.m.s/rad).
    pub const D_HINGE: u32 = at("d_hinge");
    /// Number of physical parameters (they come first).
    pub const N_PARAM: u32 = crate::declare::count(&super::PARAMETERS) as u32;
    /// solver_rtol (1).
    pub const SOLVER_RTOL: u32 = SOLVERS.rtol as u32;
    /// The solver parameters, after the physical ones.
    pub const SOLVERS: crate::model::SolverVrs = crate::declare::solver_vrs(&super::PARAMETERS);
    /// solver_atol.
    pub const SOLVER_ATOL: u32 = SOLVERS.atol as u32;
    /// solver_max_step (s).
    pub const SOLVER_MAX_STEP: u32 = SOLVERS.max_step as u32;
    /// solver (Integer).
    pub const SOLVER: u32 = SOLVERS.solver as u32;
    /// solver_max_steps (Integer).
    pub const SOLVER_MAX_STEPS: u32 = SOLVERS.max_steps as u32;
    /// init_equilibrium (Boolean).
    pub const INIT_EQUILIBRIUM: u32 = var("init_equilibrium");
    /// tau[1..5] (N.m), inputs.
    pub const TAU: u32 = var("tau");
    /// F[1..5] (N), inputs.
    pub const F: u32 = var("F");
    /// phi[1..5] (rad), states.
    pub const PHI: u32 = var("phi");
    /// xi[1..5] (m), states.
    pub const XI: u32 = var("xi");
    /// dphi[1..5] (rad/s), states.
    pub const DPHI: u32 = var("dphi");
    /// dxi[1..5] (m/s), states.
    pub const DXI: u32 = var("dxi");
    /// ddphi[1..5] (rad/s2), outputs.
    pub const DDPHI: u32 = var("ddphi");
    /// ddxi[1..5] (m/s2), outputs.
    pub const DDXI: u32 = var("ddxi");
    /// E_kin (J).
    pub const E_KIN: u32 = var("E_kin");
    /// E_pot (J).
    pub const E_POT: u32 = var("E_pot");
    /// E_total (J).
    pub const E_TOTAL: u32 = var("E_total");
    /// W_in (J).
    pub const W_IN: u32 = var("W_in");
    /// W_diss (J).
    pub const W_DISS: u32 = var("W_diss");
    /// A_x[1..6] (m).
    pub const A_X: u32 = var("A_x");
    /// A_y[1..6] (m).
    pub const A_Y: u32 = var("A_y");
    /// B_x[1..5] (m).
    pub const B_X: u32 = var("B_x");
    /// B_y[1..5] (m).
    pub const B_Y: u32 = var("B_y");
    /// C_x[1..5] (m).
    pub const C_X: u32 = var("C_x");
    /// C_y[1..5] (m).
    pub const C_Y: u32 = var("C_y");
    /// P_in (W).
    pub const P_IN: u32 = var("P_in");
    /// P_diss (W).
    pub const P_DISS: u32 = var("P_diss");
    /// P_human[1..5] (W).
    pub const P_HUMAN: u32 = var("P_human");
    /// tau_spring[1..5] (N.m).
    pub const TAU_SPRING: u32 = var("tau_spring");
    /// P_spring[1..5] (W).
    pub const P_SPRING: u32 = var("P_spring");
    /// W_human_pos (J), state.
    pub const W_HUMAN_POS: u32 = var("W_human_pos");
    /// W_human_neg (J), state.
    pub const W_HUMAN_NEG: u32 = var("W_human_neg");
    /// J_tau2 (N2.m2.s), state.
    pub const J_TAU2: u32 = var("J_tau2");
    /// P_human_pos (W).
    pub const P_HUMAN_POS: u32 = var("P_human_pos");
    /// P_human_neg (W).
    pub const P_HUMAN_NEG: u32 = var("P_human_neg");
    /// tau_sq (N2.m2).
    pub const TAU_SQ: u32 = var("tau_sq");
    /// Number of variables.
    pub const COUNT: u32 = crate::declare::table_len(&super::PARAMETERS, &super::VARIABLES);

    // The code reads and writes these as runs of consecutive value references: the inputs τ
    // then F, the integrated coordinates and velocities, and the accelerations.
    const N: u32 = super::NL as u32;
    const _: () = assert!(
        F == TAU + N && XI == PHI + N && DPHI == XI + N && DXI == DPHI + N && DDXI == DDPHI + N,
        "VARIABLES must keep tau/F, phi/xi/dphi/dxi and ddphi/ddxi adjacent"
    );
}

/// Solver choices of the `solver` parameter (shared by the models).
pub use crate::ode::SolverChoice;

const LINK_NAMES: [&str; NL] = [
    "stance shin",
    "stance thigh",
    "swing thigh",
    "swing shin",
    "torso",
];
const HINGE_NAMES: [&str; NL] = [
    "stance ankle (ground to stance shin)",
    "stance knee (stance shin to stance thigh)",
    "hip between the thighs (stance thigh to swing thigh)",
    "swing knee (swing thigh to swing shin)",
    "hip (stance thigh to torso)",
];
const POINT_NAMES: [&str; 6] = [
    "A1 stance ankle",
    "A2 stance knee",
    "A3 hip",
    "A4 swing knee",
    "A5 swing ankle",
    "A6 top of the torso",
];

/// What xi[i] in static equilibrium depends on: k_link[i] (xi[i] − xi_rest[i]) = F[i] plus the
/// weight beyond the spring section of link i along the link, which is g, mass_factor and the
/// masses of that link's outer part and of the links it carries, times the sine of the link's
/// direction (the angles from the ankle to it). The part lengths and the other springs do not
/// enter: moving the load along the link does not change its weight's component along the link.
/// With init_equilibrium off, xi[i] keeps its start value.
fn equilibrium_knowns(i: usize) -> Vec<u32> {
    // Whether link `a` is link `j` or one of the links between it and the ankle.
    let on_the_way_down = |a: usize, mut j: usize| loop {
        if j == a {
            return true;
        }
        match dynamics::PARENT[j] {
            Some(p) => j = p,
            None => return false,
        }
    };
    let mut k = vec![vr::INIT_EQUILIBRIUM, vr::G, vr::MASS_FACTOR];
    // The masses of the links link i carries (itself included).
    k.extend(
        (0..NL)
            .filter(|&j| on_the_way_down(i, j))
            .map(|j| vr::M + j as u32),
    );
    k.extend([
        vr::XI_REST + i as u32,
        vr::K_LINK + i as u32,
        vr::F + i as u32,
    ]);
    // The hinges that set link i's direction: those from the ankle up to it.
    k.extend(
        (0..NL)
            .filter(|&j| on_the_way_down(j, i))
            .map(|j| vr::PHI + j as u32),
    );
    k.sort_unstable();
    k
}

const STATES: &[&str] = &["phi", "xi", "dphi", "dxi"];
const POSITIONS: &[&str] = &["phi", "xi"];
const STATES_INPUTS: &[&str] = &["tau", "F", "phi", "xi", "dphi", "dxi"];
const VELOCITIES: &[&str] = &["dphi", "dxi"];
const VELOCITIES_INPUTS: &[&str] = &["tau", "F", "dphi", "dxi"];
const HINGE_POWER: &[&str] = &["tau", "dphi"];

const fn acceleration(of: &'static str) -> Kind {
    Kind::Output {
        derivative_of: Some(of),
        depends_on: STATES_INPUTS,
    }
}

/// Every variable after the parameters and the solver settings, declared once, in table order.
/// Start values: 0 unless given; `phi` starts upright and `xi` at the springs' free lengths
/// ([`variables`]). The nominal values of the states are their typical magnitudes in a step
/// (docs/MODEL.md, "Model Exchange").
pub const VARIABLES: [Var; 31] = [
    Var::real("init_equilibrium", Names::One, 1, Kind::Parameter, "", "start the link springs in static equilibrium for the start angles (the xi start values are then the first guess)").of_type(VarType::Boolean),
    Var::real("tau", Names::Indexed, NL, Kind::Input, "N.m", "hinge torque, hinge {i}: {label}; acts on the child link, counter-clockwise positive").labelled(&HINGE_NAMES),
    Var::real("F", Names::Indexed, NL, Kind::Input, "N", "axial force in link {i} ({label}), extending positive").labelled(&LINK_NAMES),
    Var::real("phi", Names::Indexed, NL, Kind::state(None), "rad", "relative angle, hinge {i}: {label}, counter-clockwise positive").labelled(&HINGE_NAMES).nominal(1.0),
    Var::real("xi", Names::Indexed, NL, Kind::State { derivative_of: None, approx: Some(equilibrium_knowns) }, "m", "spring section length, link {i} ({label}); with init_equilibrium the start value is the first guess of the static equilibrium that initialization solves").labelled(&LINK_NAMES).min(0.0).nominal(0.1),
    Var::real("dphi", Names::Indexed, NL, Kind::state(Some("phi")), "rad/s", "angular velocity of phi[{i}]").nominal(1.0),
    Var::real("dxi", Names::Indexed, NL, Kind::state(Some("xi")), "m/s", "rate of xi[{i}]").nominal(0.1),
    Var::real("ddphi", Names::Indexed, NL, acceleration("dphi"), "rad/s2", "angular acceleration of phi[{i}]"),
    Var::real("ddxi", Names::Indexed, NL, acceleration("dxi"), "m/s2", "acceleration of xi[{i}]"),
    Var::real("E_kin", Names::One, 1, Kind::output(STATES), "J", "kinetic energy"),
    Var::real("E_pot", Names::One, 1, Kind::output(POSITIONS), "J", "potential energy: gravity (y = 0 at the stance ankle) plus hinge and link springs"),
    Var::real("E_total", Names::One, 1, Kind::output(STATES), "J", "E_kin + E_pot"),
    // The works are integrated states, with P_in and P_diss (at the end) their derivatives.
    Var::real("W_in", Names::One, 1, Kind::state(None), "J", "work done by the inputs tau and F since the start").nominal(10.0),
    Var::real("W_diss", Names::One, 1, Kind::state(None), "J", "energy dissipated by the hinge and link damping since the start").nominal(10.0),
    Var::real("A_x", Names::Indexed, 6, Kind::output(POSITIONS), "m", "x of hinge point {label}").labelled(&POINT_NAMES),
    Var::real("A_y", Names::Indexed, 6, Kind::output(POSITIONS), "m", "y of hinge point {label}").labelled(&POINT_NAMES),
    Var::real("B_x", Names::Indexed, NL, Kind::output(POSITIONS), "m", "x of the bottom (B_i = first hinge + l_part e_i) of the spring section of link {i} ({label})").labelled(&LINK_NAMES),
    Var::real("B_y", Names::Indexed, NL, Kind::output(POSITIONS), "m", "y of the bottom (B_i = first hinge + l_part e_i) of the spring section of link {i} ({label})").labelled(&LINK_NAMES),
    Var::real("C_x", Names::Indexed, NL, Kind::output(POSITIONS), "m", "x of the top (C_i = B_i + xi e_i) of the spring section of link {i} ({label})").labelled(&LINK_NAMES),
    Var::real("C_y", Names::Indexed, NL, Kind::output(POSITIONS), "m", "y of the top (C_i = B_i + xi e_i) of the spring section of link {i} ({label})").labelled(&LINK_NAMES),
    Var::real("P_in", Names::One, 1, Kind::Output { derivative_of: Some("W_in"), depends_on: VELOCITIES_INPUTS }, "W", "power of the inputs: sum of tau[i] dphi[i] + F[i] dxi[i]; the derivative of W_in"),
    Var::real("P_diss", Names::One, 1, Kind::Output { derivative_of: Some("W_diss"), depends_on: VELOCITIES }, "W", "power dissipated by the hinge and link damping; the derivative of W_diss"),
    // The human's effort (docs/MODEL.md §1.5): the hinge torques are the human's, the torsion
    // springs the exoskeleton's. The three integrals are states, with P_human_pos, P_human_neg
    // and tau_sq their derivatives.
    Var::real("P_human", Names::Indexed, NL, Kind::output(HINGE_POWER), "W", "power of the human's hinge torque, hinge {i}: {label}: tau[{i}] dphi[{i}], positive when the human does work").labelled(&HINGE_NAMES),
    Var::real("tau_spring", Names::Indexed, NL, Kind::output(&["phi"]), "N.m", "torque of the exoskeleton's torsion spring, hinge {i}: {label}: -c_hinge[{i}] (phi[{i}] - phi_rest[{i}]), the sign convention of tau").labelled(&HINGE_NAMES),
    Var::real("P_spring", Names::Indexed, NL, Kind::output(&["phi", "dphi"]), "W", "power of the torsion spring of hinge {i}: tau_spring[{i}] dphi[{i}], positive while it returns energy"),
    Var::real("W_human_pos", Names::One, 1, Kind::state(None), "J", "positive work of the human's hinge torques since the start: the integral of the sum over the hinges of max(P_human[i], 0)").nominal(10.0),
    Var::real("W_human_neg", Names::One, 1, Kind::state(None), "J", "negative work of the human's hinge torques since the start, counted positive: the integral of the sum over the hinges of max(-P_human[i], 0); W_human_pos - W_human_neg is the work of tau").nominal(10.0),
    Var::real("J_tau2", Names::One, 1, Kind::state(None), "N2.m2.s", "integral of the sum over the hinges of tau[i]^2 since the start (the effort cost)").nominal(1000.0),
    Var::real("P_human_pos", Names::One, 1, Kind::Output { derivative_of: Some("W_human_pos"), depends_on: HINGE_POWER }, "W", "sum over the hinges of max(P_human[i], 0); the derivative of W_human_pos"),
    Var::real("P_human_neg", Names::One, 1, Kind::Output { derivative_of: Some("W_human_neg"), depends_on: HINGE_POWER }, "W", "sum over the hinges of max(-P_human[i], 0); the derivative of W_human_neg"),
    Var::real("tau_sq", Names::One, 1, Kind::Output { derivative_of: Some("J_tau2"), depends_on: &["tau"] }, "N2.m2", "sum over the hinges of tau[i]^2; the derivative of J_tau2"),
];

/// The variable table of PassiveExo5, from [`PARAMETERS`], the solver settings and
/// [`VARIABLES`]. `variables[i].vr == i`; the value references equal the constants of [`vr`].
pub fn variables() -> Vec<Variable> {
    let p = Params::default();
    let phi_start = [PI / 2.0, 0.0, 0.0, 0.0, 0.0];
    TableBuilder::model_table(&PARAMETERS, &p, &VARIABLES, &|name, i| match name {
        "phi" => Some(phi_start[i]),
        "xi" => Some(p.xi_rest[i]),
        _ => None,
    })
}

/// Static description of PassiveExo5.
pub fn info() -> ModelInfo {
    ModelInfo {
        name: <PassiveExo5 as Model<NX, { 2 * NL }>>::NAME,
        description: "Planar passive exoskeleton with five variable-length links (10 DOF), torsion springs in the hinges and compression springs in the links",
        documentation: DOC,
        variables: variables(),
        experiment: Experiment { start: 0.0, stop: PHASE_DURATION, step: 1e-3, tolerance: 1e-6 },
        example: Some(example()),
        event_indicators: <PassiveExo5 as Model<NX, { 2 * NL }>>::EVENT_INDICATORS,
    }
}

/// The documentation scenario: free motion from the reference start posture.
fn example() -> Example {
    let (phi, dphi, _) = reference::ReferenceMotion::new().at(0.0);
    let mut start_values = vec![("init_equilibrium".to_string(), 1.0)];
    for i in 0..NL {
        start_values.push((format!("phi[{}]", i + 1), phi[i]));
        start_values.push((format!("dphi[{}]", i + 1), dphi[i]));
    }
    Example {
        caption: "Free motion (tau = F = 0) from the first posture and velocities of the reference single-support motion, link springs in static equilibrium: the swing leg swings forward while the stance leg falls forward and its knee buckles; a controller must supply the torques of the reference motion.",
        start_values,
    }
}

const DOC: &str = "Single-support phase of a person in a passive exoskeleton (seed 000): the stance ankle A1 \
is a hinge at the origin; links 1 stance shin, 2 stance thigh, 3 swing thigh, 4 swing shin, 5 torso. \
Each link is a rigid part, a weightless compression spring of length xi, and a rigid part. phi are relative \
hinge angles (counter-clockwise positive; upright: phi = (pi/2, 0, 0, 0, 0)). x forward, y up, gravity along -y.";

/// A PassiveExo5 simulation behind the neutral [`Simulation`] interface: the generic driver.
pub type PassiveExo5Sim = Driver<PassiveExo5, NX, { 2 * NL }>;

impl Cache for RhsCache {
    fn invalidate(&mut self) {
        RhsCache::invalidate(self)
    }
}

fn arr5(values: &[f64], start: u32) -> [f64; NL] {
    let s = start as usize;
    [
        values[s],
        values[s + 1],
        values[s + 2],
        values[s + 3],
        values[s + 4],
    ]
}

/// Reads [`Params`] from a value array laid out as [`variables`].
pub fn params_from_values(values: &[f64]) -> Params {
    declare::read(&PARAMETERS, values, vr::G as usize)
}

/// Where the integrated states are in the value array.
const LAYOUT: StateLayout = StateLayout {
    first: vr::PHI as usize,
    integrals: &[
        vr::W_IN as usize,
        vr::W_DISS as usize,
        vr::W_HUMAN_POS as usize,
        vr::W_HUMAN_NEG as usize,
        vr::J_TAU2 as usize,
    ],
};

/// The state vector from a value array.
pub fn state_from_values(values: &[f64]) -> State {
    LAYOUT.read(values)
}

/// The value references of the inputs, τ then F (consecutive).
const INPUT_VRS: [usize; 2 * NL] = {
    let mut v = [0; 2 * NL];
    let mut i = 0;
    while i < 2 * NL {
        v[i] = vr::TAU as usize + i;
        i += 1;
    }
    v
};

impl PassiveExo5Sim {
    /// Right-hand-side evaluations at new coordinates so far (those that compute the kinematics
    /// and factor M; the others reuse them), over the life of the instance.
    pub fn position_evaluations(&self) -> u64 {
        self.cache().position_evaluations()
    }
}

/// (τ, F) of the ten inputs, without a copy.
#[inline(always)]
fn split_inputs(u: &[f64; 2 * NL]) -> (&[f64; NL], &[f64; NL]) {
    let (tau, f) = u.split_first_chunk::<NL>().expect("2 NL > NL");
    (tau, f.try_into().expect("NL forces"))
}

impl Model<NX, { 2 * NL }> for PassiveExo5 {
    type Cache = RhsCache;

    const NAME: &'static str = "PassiveExo5";

    const LAYOUT: Layout<{ 2 * NL }> = Layout {
        states: LAYOUT,
        inputs: INPUT_VRS,
        solver: vr::SOLVERS,
    };
    const NOMINALS: [f64; NX] = crate::declare::state_nominals(&PARAMETERS, &VARIABLES, LAYOUT);
    const QUADRATURES: usize = 3;
    const POSITIONS: usize = NQ;
    const AUTO: AutoSolver = AutoSolver::CheaperOfKn32AndDopri5;
    const LAZY_OUTPUTS: bool = true;
    const VECTORIZE: bool = true;

    fn info() -> ModelInfo {
        info()
    }

    fn from_parameters(values: &[f64]) -> Result<Self, ModelError> {
        PassiveExo5::new(params_from_values(values))
    }

    fn start(&self, values: &mut [f64], _t0: f64) -> Result<(), ModelError> {
        if values[vr::INIT_EQUILIBRIUM as usize] != 0.0 {
            let phi = arr5(values, vr::PHI);
            let guess = arr5(values, vr::XI);
            let f = arr5(values, vr::F);
            let xi = self.static_equilibrium_xi(&phi, &guess, &f)?;
            for i in 0..NL {
                values[vr::XI as usize + i] = xi[i];
            }
        }
        PassiveExo5::check_coords(&state_from_values(values).fixed_rows::<NQ>(0).into_owned())
    }

    #[inline(always)]
    fn rhs(
        &self,
        cache: &mut RhsCache,
        _t: f64,
        x: &State,
        u: &[f64; 2 * NL],
        dx: &mut State,
    ) -> Result<(), ModelError> {
        let (tau, f) = split_inputs(u);
        self.state_derivative(cache, x, tau, f, dx)
    }

    fn outputs(
        &self,
        cache: &mut RhsCache,
        _t: f64,
        x: &State,
        u: &[f64; 2 * NL],
        values: &mut [f64],
    ) -> Result<(), ModelError> {
        let (tau, f) = split_inputs(u);
        let q: Coords = x.fixed_rows::<NQ>(0).into_owned();
        let qd: Coords = x.fixed_rows::<NQ>(NQ).into_owned();
        // After a step this is the state of the integrator's last stage: a cache hit, and the
        // accelerations cost one solve (the same operations as that stage's, so the same bits).
        let ws = cache.workspace(self, x)?;
        let qdd = ws.accelerations(self, &qd, tau, f)?;
        for i in 0..NQ {
            values[vr::DDPHI as usize + i] = qdd[i];
        }
        let qd_arr: [f64; NQ] = qd.into();
        let (p_in, p_diss) = self.powers(&qd_arr, tau, f);
        values[vr::P_IN as usize] = p_in;
        values[vr::P_DISS as usize] = p_diss;
        let phi: [f64; NL] = std::array::from_fn(|i| q[i]);
        let springs = self.hinge_spring_torques(&phi);
        for i in 0..NL {
            values[vr::P_HUMAN as usize + i] = tau[i] * qd[i];
            values[vr::TAU_SPRING as usize + i] = springs[i];
            values[vr::P_SPRING as usize + i] = springs[i] * qd[i];
        }
        let [pos, neg, sq] = Self::effort_rates(&qd_arr, tau);
        values[vr::P_HUMAN_POS as usize] = pos;
        values[vr::P_HUMAN_NEG as usize] = neg;
        values[vr::TAU_SQ as usize] = sq;
        let (e_kin, e_pot) = (ws.kinetic_energy(&qd), ws.potential_energy(self, &q));
        values[vr::E_KIN as usize] = e_kin;
        values[vr::E_POT as usize] = e_pot;
        values[vr::E_TOTAL as usize] = e_kin + e_pot;
        let pts = ws.points(self, &q);
        for i in 0..6 {
            values[(vr::A_X as usize) + i] = pts.a[i].x;
            values[(vr::A_Y as usize) + i] = pts.a[i].y;
        }
        for i in 0..NL {
            values[(vr::B_X as usize) + i] = pts.b[i].x;
            values[(vr::B_Y as usize) + i] = pts.b[i].y;
            values[(vr::C_X as usize) + i] = pts.c[i].x;
            values[(vr::C_Y as usize) + i] = pts.c[i].y;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Simulation;

    fn sim_with(edit: impl FnOnce(&mut Vec<f64>)) -> (PassiveExo5Sim, Vec<f64>) {
        let info = info();
        let mut values = info.start_values();
        // A moving start: the reference posture of t = 0 with some velocity everywhere.
        let (phi, dphi, _) = reference::ReferenceMotion::new().at(0.0);
        for i in 0..NL {
            values[(vr::PHI as usize) + i] = phi[i];
            values[(vr::DPHI as usize) + i] = dphi[i];
            values[(vr::DXI as usize) + i] = 0.05 * (i as f64 - 2.0);
        }
        edit(&mut values);
        let mut sim = PassiveExo5Sim::new();
        sim.initialize(&mut values, 0.0, None).unwrap();
        (sim, values)
    }

    fn energy_residual(values: &[f64], e0: f64) -> f64 {
        values[vr::E_TOTAL as usize]
            - e0
            - (values[vr::W_IN as usize] - values[vr::W_DISS as usize])
    }

    #[test]
    fn without_inputs_or_damping_total_energy_is_conserved() {
        let (mut sim, mut values) = sim_with(|v| {
            v[vr::SOLVER_RTOL as usize] = 1e-12;
            v[vr::SOLVER_ATOL as usize] = 1e-12;
            v[vr::SOLVER as usize] = 1.0;
        });
        let e0 = values[vr::E_TOTAL as usize];
        let derivs = vec![0.0; values.len()];
        let mut worst: f64 = 0.0;
        for k in 1..=360 {
            sim.do_step(&mut values, k as f64 * 1e-3, &derivs).unwrap();
            sim.step_outputs(&mut values).unwrap();
            worst = worst.max((values[vr::E_TOTAL as usize] - e0).abs());
        }
        assert!(
            values[vr::E_KIN as usize] > 1.0,
            "the test must move the model"
        );
        assert!(
            worst / e0.abs() < 1e-9,
            "relative energy drift {}",
            worst / e0.abs()
        );
        assert_eq!(values[vr::W_IN as usize], 0.0);
    }

    #[test]
    fn with_damping_and_time_varying_inputs_the_energy_balance_holds() {
        let (mut sim, mut values) = sim_with(|v| {
            v[vr::SOLVER_RTOL as usize] = 1e-12;
            v[vr::SOLVER_ATOL as usize] = 1e-12;
            v[vr::SOLVER as usize] = 1.0;
            for i in 0..NL {
                v[(vr::D_HINGE as usize) + i] = 0.5 + i as f64;
                v[(vr::B_LINK as usize) + i] = 200.0;
            }
        });
        let e0 = values[vr::E_TOTAL as usize];
        let mut derivs = vec![0.0; values.len()];
        let mut worst: f64 = 0.0;
        // The largest |W_in| along the way: the input work can return near zero at the end.
        let mut w_in_max: f64 = 0.0;
        for k in 0..360 {
            let t = k as f64 * 1e-3;
            for i in 0..NL {
                values[(vr::TAU as usize) + i] = 10.0 * (20.0 * t + i as f64).sin();
                values[(vr::F as usize) + i] = 50.0 * (15.0 * t).cos();
                // Inputs ramp within the step too (linear extrapolation).
                derivs[(vr::TAU as usize) + i] = 200.0 * (20.0 * t + i as f64).cos();
            }
            sim.do_step(&mut values, (k + 1) as f64 * 1e-3, &derivs)
                .unwrap();
            sim.step_outputs(&mut values).unwrap();
            worst = worst.max(energy_residual(&values, e0).abs());
            w_in_max = w_in_max.max(values[vr::W_IN as usize].abs());
        }
        let scale = e0.abs().max(w_in_max).max(values[vr::W_DISS as usize]);
        assert!(
            values[vr::W_DISS as usize] > 0.1 && w_in_max > 0.1,
            "inputs and damping must do work"
        );
        assert!(
            worst / scale < 1e-9,
            "relative energy-balance error {}",
            worst / scale
        );
    }

    #[test]
    fn the_energy_balance_test_would_catch_a_wrong_power() {
        // Remove the damping power from W_diss by hand: the residual must become visible.
        let (mut sim, mut values) = sim_with(|v| {
            for i in 0..NL {
                v[(vr::D_HINGE as usize) + i] = 2.0;
            }
        });
        let e0 = values[vr::E_TOTAL as usize];
        let derivs = vec![0.0; values.len()];
        for k in 1..=100 {
            sim.do_step(&mut values, k as f64 * 1e-3, &derivs).unwrap();
        }
        sim.step_outputs(&mut values).unwrap();
        let honest = energy_residual(&values, e0).abs();
        values[vr::W_DISS as usize] = 0.0;
        let broken = energy_residual(&values, e0).abs();
        assert!(broken > 1e3 * honest.max(1e-12), "{honest} vs {broken}");
    }

    #[test]
    fn value_references_match_the_table() {
        let v = variables();
        assert_eq!(v.len(), vr::COUNT as usize);
        for (i, x) in v.iter().enumerate() {
            assert_eq!(x.vr as usize, i);
        }
        let at = |k: u32| v[k as usize].name.as_str();
        assert_eq!(at(vr::G), "g");
        assert_eq!(at(vr::D_HINGE + 4), "d_hinge[5]");
        assert_eq!(at(vr::SOLVER), "solver");
        assert_eq!(at(vr::INIT_EQUILIBRIUM), "init_equilibrium");
        assert_eq!(at(vr::TAU), "tau[1]");
        assert_eq!(at(vr::PHI), "phi[1]");
        assert_eq!(at(vr::DXI + 4), "dxi[5]");
        assert_eq!(at(vr::E_TOTAL), "E_total");
        assert_eq!(at(vr::A_Y + 5), "A_y[6]");
        assert_eq!(at(vr::C_Y + 4), "C_y[5]");
    }

    #[test]
    fn new_velocities_at_cached_coordinates_give_the_bits_of_a_full_evaluation() {
        let model = PassiveExo5::default();
        let (phi, dphi, _) = reference::ReferenceMotion::new().at(0.1);
        let mut x = State::zeros();
        for i in 0..NL {
            x[i] = phi[i];
            x[NL + i] = 0.08 + 0.001 * i as f64;
            x[NQ + i] = dphi[i];
            x[NQ + NL + i] = 0.03 * (i as f64 - 2.0);
        }
        let mut x2 = x;
        for i in 0..NQ {
            x2[NQ + i] += 0.1 * (i as f64 + 1.0).sin();
        }
        let (tau, f) = ([1.0, -2.0, 0.5, 3.0, -1.0], [10.0, 0.0, -5.0, 2.0, 1.0]);
        let (mut warm, mut cold) = (RhsCache::default(), RhsCache::default());
        let (mut d_warm, mut d_cold) = (State::zeros(), State::zeros());
        model
            .state_derivative(&mut warm, &x, &tau, &f, &mut d_warm)
            .unwrap();
        // Same coordinates, other velocities: only h(q, q̇) is recomputed.
        model
            .state_derivative(&mut warm, &x2, &tau, &f, &mut d_warm)
            .unwrap();
        model
            .state_derivative(&mut cold, &x2, &tau, &f, &mut d_cold)
            .unwrap();
        assert_eq!(d_warm, d_cold);
        assert_eq!(warm.ws, cold.ws);
        assert_ne!(d_warm.fixed_rows::<NQ>(NQ), {
            let mut d = State::zeros();
            model
                .state_derivative(&mut RhsCache::default(), &x, &tau, &f, &mut d)
                .unwrap();
            d.fixed_rows::<NQ>(NQ).into_owned()
        });
        // A non-finite velocity is refused on that path too, and the cache forgets the state.
        let mut bad = x2;
        bad[NQ + 3] = f64::NAN;
        assert!(matches!(
            model.state_derivative(&mut warm, &bad, &tau, &f, &mut d_warm),
            Err(ModelError::NonFinite { what: "velocities" })
        ));
        model
            .state_derivative(&mut warm, &x2, &tau, &f, &mut d_warm)
            .unwrap();
        assert_eq!(d_warm, d_cold);
    }

    #[test]
    fn init_equilibrium_starts_the_link_springs_at_rest() {
        let (mut sim, mut values) = sim_with(|v| {
            v[vr::INIT_EQUILIBRIUM as usize] = 1.0;
            for i in 0..NL {
                v[(vr::DPHI as usize) + i] = 0.0;
                v[(vr::DXI as usize) + i] = 0.0;
            }
        });
        // Equilibrium of the springs for the start angles: dV/dxi = 0 (the springs carry the
        // weight above them; the angles themselves are free to accelerate).
        let x = state_from_values(&values);
        let q: Coords = x.fixed_rows::<NQ>(0).into_owned();
        let g = sim.model().terms(&q, &Coords::zeros()).grad_v;
        for i in 0..NL {
            assert!(g[NL + i].abs() < 1e-9, "dV/dxi[{}] = {}", i + 1, g[NL + i]);
        }
        assert!(
            values[vr::XI as usize] < 0.085 - 0.015,
            "the stance shin spring is compressed"
        );
        let derivs = vec![0.0; values.len()];
        sim.do_step(&mut values, 1e-3, &derivs).unwrap();
    }
}
