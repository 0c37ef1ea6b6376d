//! PassiveExo5Walk: PassiveExo5 walking step after step on a floor, with heel-strike impacts,
//! a double-support phase, lift-off and the leg exchange (docs/WALKING.md §10).
//!
//! The continuous phases are PassiveExo5's single support ([`PassiveExo5::state_derivative`])
//! and the double support of [`double_support`], always in the *current labels*: link 1 is the
//! current stance shin, and `phi`, `xi`, `tau`, `F` follow PassiveExo5's convention. The events
//! join them:
//!
//! | event (indicator) | condition | map |
//! |---|---|---|
//! | heel strike (0, armed) | the swing ankle A5 reaches the floor | [`impact::heel_strike`], [`impact::relabel`]; double support if both feet stay down or the rear foot would come straight back |
//! | touch-down (0, not armed) | A5 reaches [`CONTACT_TOL`] below the floor before it has cleared it | contact impulse at A5 (both ankles held), double support |
//! | clearance (1) | A5 rises above `clearance_arm` | the strike is armed |
//! | lift-off (2) | in double support, the floor's vertical force on the rear ankle reaches 0 | single support |
//! | fall (3) | the hip A3 comes down to `fall_height` | the simulation ends ([`EventOutcome::Terminate`]) |
//!
//! Discrete state, the last [`DISCRETE`] entries of x: W_impact, x_stance, stance_leg,
//! n_strikes, t_strike, double_support, x_rear, swing_armed, the floor's impulses on the two
//! feet at the last impact and t_lift_off.
//!
//! # The springs belong to physical joints
//! The parameters are PassiveExo5's, named as when leg 1 stands (link 1 leg 1's shin, link 4
//! leg 2's shin; hinge 1 leg 1's ankle, 2 leg 1's knee, 3 between the thighs, 4 leg 2's knee
//! as a swing knee, 5 torso to leg 1's thigh), plus leg 2's ankle and torso springs. When leg 2
//! stands the model in the current labels has [`impact::relabel_params`] of them, with hinge 1
//! leg 2's ankle spring and hinge 5 leg 2's torso spring. Two springs PassiveExo5's five hinges
//! do not hold are added as generalized forces: the torso spring of the swing thigh, on
//! ψ = φ5 − φ3, and, in double support, the rear foot's ankle spring, on ψ = φ1 + φ2 + φ3 + φ4
//! (the rear shin's angle to the floor). An ankle spring acts while its foot is flat on the
//! floor; a lifted foot is weightless, so what its ankle spring held is released at lift-off,
//! and a foot that lands takes up its spring's energy at the strike. Both are booked into
//! W_impact with the kinetic energy the impacts dissipate, so that
//! E_total − W_in + W_diss + W_impact stays constant.

use std::f64::consts::FRAC_PI_2;

use nalgebra::{SVector, Vector2};

use super::double_support::{self, Baumgarte};
use super::dynamics::{Coords, Params, PassiveExo5, RhsCache, Terms, NL, NQ, PARENT, THETA_OF_PHI};
use super::impact::{self, ExtCoords, ExtState, ImpactCase, ImpactError, IX0};
use crate::declare::{self, Kind, Names, Param, Var};
use crate::driver::Driver;
use crate::error::ModelError;
use crate::model::{AutoSolver, Cache, EventOutcome, Layout, Model};
use crate::ode::DOPRI5;
use crate::real;
use crate::sim::{Experiment, ModelInfo, StateLayout, TableBuilder, VarType, Variable};

/// Size of the integrated state: PassiveExo5's 25 and the 13 discrete states.
pub const NX: usize = 38;
/// Number of inputs (τ[1..5], F[1..5]).
pub const NU: usize = 2 * NL;
/// Number of discrete states at the end of x.
pub const DISCRETE: usize = 13;
/// The integrated state.
pub type State = SVector<f64, NX>;
type Body = super::State;

/// How far below the floor (m) a swing ankle that has not yet cleared it may go before it
/// touches down: the touch-down indicator is A5_y + CONTACT_TOL, so that a foot that starts on
/// the floor (after a lift-off or a strike, A5_y = 0 to the drift) is not at its event already.
pub const CONTACT_TOL: f64 = 1e-7;

/// The upward acceleration (m/s²) the rear foot must have, let go, for it to lift off: the
/// margin that keeps a foot grazing the floor (let go, it would barely rise and come straight
/// back) from chattering between double support and touch-down.
pub const A_LIFT: f64 = 1.0;

/// The rear foot leaves at a strike only if it rises at least this fast (m/s) and its
/// single-support acceleration points up; slower, and pulled back down, it would come back
/// within microseconds, rising less than a micrometre, and the strike lets both feet stay down
/// instead (docs/WALKING.md §10).
pub const V_LEAVE: f64 = 0.01;

const I_W_IMPACT: usize = 25;
const I_X_STANCE: usize = 26;
const I_LEG: usize = 27;
const I_STRIKES: usize = 28;
const I_T_STRIKE: usize = 29;
const I_DOUBLE: usize = 30;
const I_X_REAR: usize = 31;
const I_ARMED: usize = 32;
const I_IMPULSE: usize = 33;
const I_T_LIFT: usize = 37;

/// Indicator indices.
pub mod event {
    /// The swing ankle reaches the floor (a heel strike when armed, else a touch-down).
    pub const CONTACT: usize = 0;
    /// The swing ankle has cleared the floor: the strike is armed.
    pub const CLEARANCE: usize = 1;
    /// The rear foot's vertical force reaches zero in double support.
    pub const LIFT_OFF: usize = 2;
    /// The hip comes down to `fall_height`.
    pub const FALL: usize = 3;
}

/// The walking model's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkParams {
    /// PassiveExo5's parameters, named as when leg 1 stands.
    pub body: Params,
    /// Leg 2's ankle spring stiffness (N·m/rad), acting while leg 2's foot is on the floor.
    pub c_ankle2: f64,
    /// Leg 2's ankle spring rest angle (rad), as phi[1] when leg 2 stands.
    pub phi_rest_ankle2: f64,
    /// Stiffness of the spring between the torso and leg 2's thigh (N·m/rad).
    pub c_torso2: f64,
    /// Its rest angle (rad), as phi[5] when leg 2 stands.
    pub phi_rest_torso2: f64,
    /// Height (m) the swing ankle must rise above before a strike counts.
    pub clearance_arm: f64,
    /// Hip height (m) at which the walker has fallen.
    pub fall_height: f64,
    /// Baumgarte constant α = β of the double-support constraint (1/s).
    pub baumgarte: f64,
}

impl Default for WalkParams {
    fn default() -> Self {
        WalkParams {
            body: default_body(),
            c_ankle2: 0.0,
            phi_rest_ankle2: FRAC_PI_2,
            c_torso2: 0.0,
            phi_rest_torso2: 0.0,
            clearance_arm: 0.005,
            fall_height: 0.5,
            baumgarte: Baumgarte::DEFAULT.alpha,
        }
    }
}

/// PassiveExo5's parameters with leg-symmetric springs: knee springs of 60 N·m/rad and a
/// 30 N·m/rad spring between the thighs, relaxed standing upright; no ankle or torso springs;
/// the link springs damped by 2000 N·s/m (docs/WALKING.md §10 says why).
pub fn default_body() -> Params {
    Params {
        c_hinge: [0.0, 60.0, 30.0, 60.0, 0.0],
        phi_rest: [FRAC_PI_2, 0.0, 0.0, 0.0, 0.0],
        b_link: [LINK_DAMPING; NL],
        ..Params::default()
    }
}

/// The walking model's default link damping (N·s/m): a damping ratio of about 0.4 for the
/// loaded stance leg's springs. Undamped, the strike and the transfer of the weight leave them
/// ringing (compressed by up to 55 mm), the hip drops and the swing foot touches down early.
pub const LINK_DAMPING: f64 = 2000.0;

const LINK_NAMES: [&str; NL] = [
    "leg 1 shin",
    "leg 1 thigh",
    "leg 2 thigh",
    "leg 2 shin",
    "torso",
];
const HINGE_NAMES: [&str; NL] = [
    "leg 1 ankle (floor to leg 1 shin, while leg 1's foot is down)",
    "leg 1 knee (as phi[2] while leg 1 stands)",
    "hip between the thighs (as phi[3] while leg 1 stands)",
    "leg 2 knee (as phi[4] while leg 1 stands)",
    "torso to leg 1 thigh (as phi[5] while leg 1 stands)",
];
const CURRENT_HINGES: [&str; NL] = [
    "stance ankle (floor to stance shin)",
    "stance knee (stance shin to stance thigh)",
    "hip between the thighs (stance thigh to swing thigh)",
    "swing knee (swing thigh to swing shin)",
    "hip (stance thigh to torso)",
];
const CURRENT_LINKS: [&str; NL] = [
    "stance shin",
    "stance thigh",
    "swing thigh",
    "swing shin",
    "torso",
];
const POINT_NAMES: [&str; 6] = [
    "A1 stance ankle",
    "A2 stance knee",
    "A3 hip",
    "A4 swing knee",
    "A5 swing ankle",
    "A6 top of the torso",
];

/// The parameters, declared once (value references 0..).
pub const PARAMETERS: [Param<WalkParams>; 18] = [
    real!(
        "g",
        body.g,
        "m/s2",
        Some(0.0),
        "gravitational acceleration, along -y"
    ),
    real!(
        "mass_factor",
        body.mass_factor,
        "1",
        Some(0.0),
        "factor on the human link masses and inertias (1.5: the exoskeleton adds 50 %)"
    ),
    real!("m", [5] body.m, "kg", Some(0.0), "human link mass before mass_factor, link {i} ({label})", &LINK_NAMES),
    real!("l_part", [5] body.l_part, "m", Some(0.0), "length of each of the two rigid parts, link {i} ({label})", &LINK_NAMES),
    real!("I_part", [5] body.i_part, "kg.m2", Some(0.0), "inertia of one rigid part about its end, before mass_factor, link {i} ({label})", &LINK_NAMES),
    real!("xi_rest", [5] body.xi_rest, "m", Some(0.0), "free length of the link compression spring, link {i} ({label})", &LINK_NAMES),
    real!("k_link", [5] body.k_link, "N/m", Some(0.0), "link compression spring stiffness, link {i} ({label})", &LINK_NAMES),
    real!("b_link", [5] body.b_link, "N.s/m", Some(0.0), "link viscous damping, link {i} ({label})", &LINK_NAMES),
    real!("c_hinge", [5] body.c_hinge, "N.m/rad", Some(0.0), "torsion spring stiffness, {label}", &HINGE_NAMES),
    real!("phi_rest", [5] body.phi_rest, "rad", None, "torsion spring rest angle, {label}", &HINGE_NAMES),
    real!("d_hinge", [5] body.d_hinge, "N.m.s/rad", Some(0.0), "viscous damping of the current hinge {i} (1 stance ankle, 2 stance knee, 3 between the thighs, 4 swing knee, 5 stance hip), whichever leg stands"),
    real!(
        "c_ankle2",
        c_ankle2,
        "N.m/rad",
        Some(0.0),
        "leg 2 ankle spring stiffness (acts while leg 2's foot is down)"
    ),
    real!(
        "phi_rest_ankle2",
        phi_rest_ankle2,
        "rad",
        None,
        "leg 2 ankle spring rest angle, as phi[1] while leg 2 stands"
    ),
    real!(
        "c_torso2",
        c_torso2,
        "N.m/rad",
        Some(0.0),
        "stiffness of the torsion spring between the torso and leg 2's thigh"
    ),
    real!(
        "phi_rest_torso2",
        phi_rest_torso2,
        "rad",
        None,
        "its rest angle, as phi[5] while leg 2 stands"
    ),
    real!(
        "clearance_arm",
        clearance_arm,
        "m",
        Some(0.0),
        "height the swing ankle must rise above before its return to the floor is a heel strike"
    ),
    real!(
        "fall_height",
        fall_height,
        "m",
        Some(0.0),
        "hip height at which the walker has fallen and the simulation ends"
    ),
    real!(
        "baumgarte",
        baumgarte,
        "1/s",
        Some(0.0),
        "Baumgarte constant (alpha = beta) of the rear ankle's constraint in double support"
    ),
];

/// What xi[i] after initialization depends on with init_equilibrium on: the static equilibrium
/// of the link springs under gravity and F for the start angles (PassiveExo5's, in leg 1's
/// labels): the switch, g, mass_factor, the masses, link i's free length and stiffness, the
/// forces F and the angles.
fn equilibrium_knowns(i: usize) -> Vec<u32> {
    let mut k = vec![vr::INIT_EQUILIBRIUM, vr::G, vr::G + 1];
    k.extend((0..NL as u32).map(|j| vr::M + j));
    k.extend([vr::XI_REST + i as u32, vr::K_LINK + i as u32]);
    k.extend((0..NL as u32).map(|j| vr::F + j));
    k.extend((0..NL as u32).map(|j| vr::PHI + j));
    k.sort_unstable();
    k
}

const STATES_INPUTS: &[&str] = &["tau", "F", "phi", "xi", "dphi", "dxi"];
const STATES: &[&str] = &["phi", "xi", "dphi", "dxi"];
const POSITIONS: &[&str] = &["phi", "xi"];
const VELOCITIES: &[&str] = &["dphi", "dxi"];
const VELOCITIES_INPUTS: &[&str] = &["tau", "F", "dphi", "dxi"];
const HINGE_POWER: &[&str] = &["tau", "dphi"];
const NOTHING: &[&str] = &[];

const fn acceleration(of: &'static str) -> Kind {
    Kind::Output {
        derivative_of: Some(of),
        depends_on: STATES_INPUTS,
    }
}

/// Every variable after the parameters and the solver settings, in table order.
pub const VARIABLES: [Var; 50] = [
    Var::real("init_equilibrium", Names::One, 1, Kind::Parameter, "", "start the link springs in static equilibrium for the start angles (the xi start values are then the first guess)").of_type(VarType::Boolean).start(1.0),
    Var::real("tau", Names::Indexed, NL, Kind::Input, "N.m", "hinge torque, hinge {i} in the current labels: {label}; acts on the child link, counter-clockwise positive").labelled(&CURRENT_HINGES),
    Var::real("F", Names::Indexed, NL, Kind::Input, "N", "axial force in link {i} in the current labels ({label}), extending positive").labelled(&CURRENT_LINKS),
    Var::real("phi", Names::Indexed, NL, Kind::state(None), "rad", "relative angle, hinge {i} in the current labels: {label}, counter-clockwise positive").labelled(&CURRENT_HINGES).nominal(1.0),
    Var::real("xi", Names::Indexed, NL, Kind::State { derivative_of: None, approx: Some(equilibrium_knowns) }, "m", "spring section length, link {i} in the current labels ({label}); with init_equilibrium the start value is the first guess of the static equilibrium that initialization solves").labelled(&CURRENT_LINKS).min(0.0).nominal(0.1),
    Var::real("dphi", Names::Indexed, NL, Kind::state(Some("phi")), "rad/s", "angular velocity of phi[{i}]").nominal(1.0),
    Var::real("dxi", Names::Indexed, NL, Kind::state(Some("xi")), "m/s", "rate of xi[{i}]").nominal(0.1),
    Var::real("ddphi", Names::Indexed, NL, acceleration("dphi"), "rad/s2", "angular acceleration of phi[{i}]"),
    Var::real("ddxi", Names::Indexed, NL, acceleration("dxi"), "m/s2", "acceleration of xi[{i}]"),
    Var::real("E_kin", Names::One, 1, Kind::output(STATES), "J", "kinetic energy"),
    Var::real("E_pot", Names::One, 1, Kind::output(POSITIONS), "J", "potential energy: gravity (y = 0 at the floor) plus the hinge, link and ankle springs that act"),
    Var::real("E_total", Names::One, 1, Kind::output(STATES), "J", "E_kin + E_pot; E_total - W_in + W_diss + W_impact is constant"),
    Var::real("W_in", Names::One, 1, Kind::state(None), "J", "work done by the inputs tau and F since the start").nominal(10.0),
    Var::real("W_diss", Names::One, 1, Kind::state(None), "J", "energy dissipated by the hinge and link damping since the start").nominal(10.0),
    Var::real("A_x", Names::Indexed, 6, Kind::output(POSITIONS), "m", "x of hinge point {label} in the world frame (x_stance included)").labelled(&POINT_NAMES),
    Var::real("A_y", Names::Indexed, 6, Kind::output(POSITIONS), "m", "y of hinge point {label} above the floor").labelled(&POINT_NAMES),
    Var::real("swing_y", Names::One, 1, Kind::output(POSITIONS), "m", "height of the swing ankle A5 above the floor (in double support the rear ankle, on the floor)"),
    Var::real("y_rear", Names::One, 1, Kind::output(POSITIONS), "m", "height of the rear ankle, the one further back: A5 while it is behind the stance ankle, else the stance ankle (0)"),
    Var::real("p_x", Names::One, 1, Kind::output(STATES), "kg.m/s", "linear momentum, x"),
    Var::real("p_y", Names::One, 1, Kind::output(STATES), "kg.m/s", "linear momentum, y"),
    Var::real("H_A1", Names::One, 1, Kind::output(STATES), "kg.m2/s", "angular momentum about the stance ankle, counter-clockwise positive: sum over the rigid parts of (r - A1) x m v + I omega"),
    Var::real("grf_x", Names::One, 1, Kind::output(STATES_INPUTS), "N", "the floor's force on the stance foot, x"),
    Var::real("grf_y", Names::One, 1, Kind::output(STATES_INPUTS), "N", "the floor's force on the stance foot, y (up)"),
    Var::real("lambda_x", Names::One, 1, Kind::output(STATES_INPUTS), "N", "the floor's force on the rear foot in double support, x (0 in single support)"),
    Var::real("lambda_y", Names::One, 1, Kind::output(STATES_INPUTS), "N", "the floor's force on the rear foot in double support, y (0 in single support); lift-off when it reaches 0"),
    Var::real("cop_x", Names::One, 1, Kind::output(STATES_INPUTS), "m", "centre of pressure a stance foot on the floor would need, in the world frame: x_stance + (stance ankle torque on the shin) / grf_y (x_stance where grf_y < 1 N)"),
    Var::real("P_in", Names::One, 1, Kind::Output { derivative_of: Some("W_in"), depends_on: VELOCITIES_INPUTS }, "W", "power of the inputs: sum of tau[i] dphi[i] + F[i] dxi[i]; the derivative of W_in"),
    Var::real("P_diss", Names::One, 1, Kind::Output { derivative_of: Some("W_diss"), depends_on: VELOCITIES }, "W", "power dissipated by the hinge and link damping; the derivative of W_diss"),
    Var::real("W_human_pos", Names::One, 1, Kind::state(None), "J", "positive work of the human's hinge torques tau since the start").nominal(10.0),
    Var::real("W_human_neg", Names::One, 1, Kind::state(None), "J", "negative work of the human's hinge torques tau since the start, counted positive").nominal(10.0),
    Var::real("J_tau2", Names::One, 1, Kind::state(None), "N2.m2.s", "integral of the sum over the hinges of tau[i]^2 since the start").nominal(1000.0),
    Var::real("P_human_pos", Names::One, 1, Kind::Output { derivative_of: Some("W_human_pos"), depends_on: HINGE_POWER }, "W", "sum over the hinges of max(tau[i] dphi[i], 0); the derivative of W_human_pos"),
    Var::real("P_human_neg", Names::One, 1, Kind::Output { derivative_of: Some("W_human_neg"), depends_on: HINGE_POWER }, "W", "sum over the hinges of max(-tau[i] dphi[i], 0); the derivative of W_human_neg"),
    Var::real("tau_sq", Names::One, 1, Kind::Output { derivative_of: Some("J_tau2"), depends_on: &["tau"] }, "N2.m2", "sum over the hinges of tau[i]^2; the derivative of J_tau2"),
    // The discrete states: outputs that only the events change.
    Var::real("W_impact", Names::One, 1, Kind::output(NOTHING), "J", "energy that left at the impacts and leg exchanges since the start: kinetic energy the impacts dissipate, plus ankle-spring energy released at lift-off, minus that taken up at touch-down"),
    Var::real("x_stance", Names::One, 1, Kind::output(NOTHING), "m", "x of the stance ankle on the floor (world frame)"),
    Var::real("stance_leg", Names::One, 1, Kind::output(NOTHING), "", "which physical leg stands: 1 or 2").of_type(VarType::Integer).start(1.0),
    Var::real("n_strikes", Names::One, 1, Kind::output(NOTHING), "", "number of heel strikes since the start").of_type(VarType::Integer),
    Var::real("t_strike", Names::One, 1, Kind::output(NOTHING), "s", "time of the last heel strike (the start time before the first)"),
    Var::real("double_support", Names::One, 1, Kind::output(NOTHING), "", "both feet on the floor (the rear ankle pinned at x_rear)").of_type(VarType::Boolean),
    Var::real("x_rear", Names::One, 1, Kind::output(NOTHING), "m", "x of the rear ankle's contact point in double support (world frame; the last one otherwise)"),
    Var::real("swing_armed", Names::One, 1, Kind::output(NOTHING), "", "the swing ankle has risen above clearance_arm since it left the floor: its return is a heel strike").of_type(VarType::Boolean),
    Var::real("Lambda_stance_x", Names::List(&["Lambda_stance_x", "Lambda_stance_y"]), 2, Kind::output(NOTHING), "N.s", "impulse of the floor on the stance foot at the last impact (heel strike or touch-down), x and y"),
    Var::real("Lambda_rear_x", Names::List(&["Lambda_rear_x", "Lambda_rear_y"]), 2, Kind::output(NOTHING), "N.s", "impulse of the floor on the rear foot at the last impact (0 where it left the floor), x and y"),
    Var::real("t_lift_off", Names::One, 1, Kind::output(NOTHING), "s", "time the rear foot last left the floor: the lift-off ending a double support, or the strike it left at (the start time before the first)"),
    Var::real("B_x", Names::Indexed, NL, Kind::output(POSITIONS), "m", "x of the bottom of the spring section of link {i} ({label}), world frame").labelled(&CURRENT_LINKS),
    Var::real("B_y", Names::Indexed, NL, Kind::output(POSITIONS), "m", "y of the bottom of the spring section of link {i} ({label})").labelled(&CURRENT_LINKS),
    Var::real("C_x", Names::Indexed, NL, Kind::output(POSITIONS), "m", "x of the top of the spring section of link {i} ({label}), world frame").labelled(&CURRENT_LINKS),
    Var::real("C_y", Names::Indexed, NL, Kind::output(POSITIONS), "m", "y of the top of the spring section of link {i} ({label})").labelled(&CURRENT_LINKS),
    Var::real("E_spring", Names::One, 1, Kind::output(POSITIONS), "J", "energy stored in the hinge, ankle and link springs (part of E_pot)"),
];

/// Value references.
pub mod vr {
    const fn at(name: &str) -> u32 {
        crate::declare::offset(&super::PARAMETERS, name) as u32
    }
    const fn var(name: &str) -> u32 {
        crate::declare::var_vr(&super::PARAMETERS, &super::VARIABLES, name)
    }
    /// The solver parameters.
    pub const SOLVERS: crate::model::SolverVrs = crate::declare::solver_vrs(&super::PARAMETERS);
    /// g.
    pub const G: u32 = at("g");
    /// m[1..5].
    pub const M: u32 = at("m");
    /// xi_rest[1..5].
    pub const XI_REST: u32 = at("xi_rest");
    /// k_link[1..5].
    pub const K_LINK: u32 = at("k_link");
    /// c_hinge[1..5].
    pub const C_HINGE: u32 = at("c_hinge");
    /// phi_rest[1..5].
    pub const PHI_REST: u32 = at("phi_rest");
    /// d_hinge[1..5].
    pub const D_HINGE: u32 = at("d_hinge");
    /// b_link[1..5].
    pub const B_LINK: u32 = at("b_link");
    /// c_ankle2.
    pub const C_ANKLE2: u32 = at("c_ankle2");
    /// phi_rest_ankle2.
    pub const PHI_REST_ANKLE2: u32 = at("phi_rest_ankle2");
    /// c_torso2.
    pub const C_TORSO2: u32 = at("c_torso2");
    /// phi_rest_torso2.
    pub const PHI_REST_TORSO2: u32 = at("phi_rest_torso2");
    /// clearance_arm.
    pub const CLEARANCE_ARM: u32 = at("clearance_arm");
    /// fall_height.
    pub const FALL_HEIGHT: u32 = at("fall_height");
    /// solver_rtol.
    pub const SOLVER_RTOL: u32 = SOLVERS.rtol as u32;
    /// solver_atol.
    pub const SOLVER_ATOL: u32 = SOLVERS.atol as u32;
    /// solver.
    pub const SOLVER: u32 = SOLVERS.solver as u32;
    /// solver_max_step.
    pub const SOLVER_MAX_STEP: u32 = SOLVERS.max_step as u32;
    /// init_equilibrium.
    pub const INIT_EQUILIBRIUM: u32 = var("init_equilibrium");
    /// tau[1..5].
    pub const TAU: u32 = var("tau");
    /// F[1..5].
    pub const F: u32 = var("F");
    /// phi[1..5].
    pub const PHI: u32 = var("phi");
    /// xi[1..5].
    pub const XI: u32 = var("xi");
    /// dphi[1..5].
    pub const DPHI: u32 = var("dphi");
    /// dxi[1..5].
    pub const DXI: u32 = var("dxi");
    /// ddphi[1..5].
    pub const DDPHI: u32 = var("ddphi");
    /// E_kin.
    pub const E_KIN: u32 = var("E_kin");
    /// E_pot.
    pub const E_POT: u32 = var("E_pot");
    /// E_total.
    pub const E_TOTAL: u32 = var("E_total");
    /// W_in.
    pub const W_IN: u32 = var("W_in");
    /// W_diss.
    pub const W_DISS: u32 = var("W_diss");
    /// A_x[1..6].
    pub const A_X: u32 = var("A_x");
    /// A_y[1..6].
    pub const A_Y: u32 = var("A_y");
    /// swing_y.
    pub const SWING_Y: u32 = var("swing_y");
    /// y_rear.
    pub const Y_REAR: u32 = var("y_rear");
    /// p_x.
    pub const P_X: u32 = var("p_x");
    /// p_y.
    pub const P_Y: u32 = var("p_y");
    /// H_A1.
    pub const H_A1: u32 = var("H_A1");
    /// grf_x.
    pub const GRF_X: u32 = var("grf_x");
    /// grf_y.
    pub const GRF_Y: u32 = var("grf_y");
    /// lambda_x.
    pub const LAMBDA_X: u32 = var("lambda_x");
    /// lambda_y.
    pub const LAMBDA_Y: u32 = var("lambda_y");
    /// cop_x.
    pub const COP_X: u32 = var("cop_x");
    /// P_in.
    pub const P_IN: u32 = var("P_in");
    /// P_diss.
    pub const P_DISS: u32 = var("P_diss");
    /// W_human_pos.
    pub const W_HUMAN_POS: u32 = var("W_human_pos");
    /// W_human_neg.
    pub const W_HUMAN_NEG: u32 = var("W_human_neg");
    /// J_tau2.
    pub const J_TAU2: u32 = var("J_tau2");
    /// P_human_pos.
    pub const P_HUMAN_POS: u32 = var("P_human_pos");
    /// P_human_neg.
    pub const P_HUMAN_NEG: u32 = var("P_human_neg");
    /// tau_sq.
    pub const TAU_SQ: u32 = var("tau_sq");
    /// W_impact.
    pub const W_IMPACT: u32 = var("W_impact");
    /// x_stance.
    pub const X_STANCE: u32 = var("x_stance");
    /// stance_leg.
    pub const STANCE_LEG: u32 = var("stance_leg");
    /// n_strikes.
    pub const N_STRIKES: u32 = var("n_strikes");
    /// t_strike.
    pub const T_STRIKE: u32 = var("t_strike");
    /// double_support.
    pub const DOUBLE_SUPPORT: u32 = var("double_support");
    /// x_rear.
    pub const X_REAR: u32 = var("x_rear");
    /// swing_armed.
    pub const SWING_ARMED: u32 = var("swing_armed");
    /// Lambda_stance_x, Lambda_stance_y.
    pub const LAMBDA_STANCE: u32 = var("Lambda_stance_x");
    /// Lambda_rear_x, Lambda_rear_y.
    pub const LAMBDA_REAR: u32 = var("Lambda_rear_x");
    /// t_lift_off.
    pub const T_LIFT_OFF: u32 = var("t_lift_off");
    /// B_x[1..5].
    pub const B_X: u32 = var("B_x");
    /// B_y[1..5].
    pub const B_Y: u32 = var("B_y");
    /// C_x[1..5].
    pub const C_X: u32 = var("C_x");
    /// C_y[1..5].
    pub const C_Y: u32 = var("C_y");
    /// E_spring.
    pub const E_SPRING: u32 = var("E_spring");
    /// Number of variables.
    pub const COUNT: u32 = crate::declare::table_len(&super::PARAMETERS, &super::VARIABLES);

    const N: u32 = super::NL as u32;
    const _: () = assert!(
        F == TAU + N && XI == PHI + N && DPHI == XI + N && DXI == DPHI + N,
        "VARIABLES must keep tau/F and phi/xi/dphi/dxi adjacent"
    );
}

const LAYOUT: StateLayout = StateLayout {
    first: vr::PHI as usize,
    integrals: &[
        vr::W_IN as usize,
        vr::W_DISS as usize,
        vr::W_HUMAN_POS as usize,
        vr::W_HUMAN_NEG as usize,
        vr::J_TAU2 as usize,
        vr::W_IMPACT as usize,
        vr::X_STANCE as usize,
        vr::STANCE_LEG as usize,
        vr::N_STRIKES as usize,
        vr::T_STRIKE as usize,
        vr::DOUBLE_SUPPORT as usize,
        vr::X_REAR as usize,
        vr::SWING_ARMED as usize,
        vr::LAMBDA_STANCE as usize,
        vr::LAMBDA_STANCE as usize + 1,
        vr::LAMBDA_REAR as usize,
        vr::LAMBDA_REAR as usize + 1,
        vr::T_LIFT_OFF as usize,
    ],
};

const INPUT_VRS: [usize; NU] = {
    let mut v = [0; NU];
    let mut i = 0;
    while i < NU {
        v[i] = vr::TAU as usize + i;
        i += 1;
    }
    v
};

/// The start posture of the default experiment: the first knot of the seed's reference motion
/// (docs/MODEL.md §1.6), the swing foot behind and lifted.
const PHI_START_DEG: [f64; NL] = [92.2, 15.4, -23.9, -45.7, -17.6];

/// The variable table.
pub fn variables() -> Vec<Variable> {
    let p = WalkParams::default();
    TableBuilder::model_table(&PARAMETERS, &p, &VARIABLES, &|name, i| match name {
        "phi" => Some(PHI_START_DEG[i].to_radians()),
        "xi" => Some(p.body.xi_rest[i]),
        _ => None,
    })
}

const DOC: &str = "PassiveExo5 walking on a floor: single-support phases joined by heel strikes (perfectly inelastic, \
no slip), a double-support phase while the rear foot stays down, lift-off, and the exchange of the legs' labels. \
phi, xi, tau and F always follow PassiveExo5's convention in the current labels (link 1 the current stance shin); \
stance_leg says which physical leg stands, x_stance where. E_total - W_in + W_diss + W_impact is constant.";

/// The model's declaration.
pub fn info() -> ModelInfo {
    ModelInfo {
        name: <PassiveExo5Walk as Model<NX, NU>>::NAME,
        description: "Planar passive exoskeleton (PassiveExo5) walking: heel-strike impacts, double support, lift-off and leg exchange",
        documentation: DOC,
        variables: variables(),
        experiment: Experiment {
            start: 0.0,
            stop: 1.0,
            step: 1e-3,
            tolerance: 1e-6,
        },
        example: None,
        event_indicators: <PassiveExo5Walk as Model<NX, NU>>::EVENT_INDICATORS,
    }
}

/// A PassiveExo5Walk simulation: the generic driver.
pub type PassiveExo5WalkSim = Driver<PassiveExo5Walk, NX, NU>;

/// The two springs the current labels' PassiveExo5 does not hold, as (stiffness N·m/rad, rest
/// angle rad): the torso spring of the swing thigh and the rear foot's ankle spring.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ExtraSprings {
    /// On ψ = φ5 − φ3 (torso to the swing thigh).
    pub torso_swing: (f64, f64),
    /// On ψ = φ1 + φ2 + φ3 + φ4 (the rear shin to the floor), in double support only.
    pub rear_ankle: (f64, f64),
}

impl ExtraSprings {
    fn deflections(q: &Coords) -> (f64, f64) {
        (q[4] - q[2], q[0] + q[1] + q[2] + q[3])
    }

    /// The generalized forces on φ1..φ5 (N·m).
    pub fn torques(&self, q: &Coords, double: bool) -> [f64; NL] {
        let (psi_t, psi_r) = Self::deflections(q);
        let mut t = [0.0; NL];
        let tt = -self.torso_swing.0 * (psi_t - self.torso_swing.1);
        t[4] += tt;
        t[2] -= tt;
        if double {
            let tr = -self.rear_ankle.0 * impact::wrap_angle(psi_r - self.rear_ankle.1);
            for v in t.iter_mut().take(4) {
                *v += tr;
            }
        }
        t
    }

    /// Their energy (J).
    pub fn energy(&self, q: &Coords, double: bool) -> f64 {
        let (psi_t, psi_r) = Self::deflections(q);
        let d = psi_t - self.torso_swing.1;
        let mut e = 0.5 * self.torso_swing.0 * d * d;
        if double {
            let d = impact::wrap_angle(psi_r - self.rear_ankle.1);
            e += 0.5 * self.rear_ankle.0 * d * d;
        }
        e
    }
}

/// The walking model: the current labels' PassiveExo5 for each stance leg.
#[derive(Debug, Clone, PartialEq)]
pub struct PassiveExo5Walk {
    p: WalkParams,
    legs: [PassiveExo5; 2],
    extra: [ExtraSprings; 2],
    stab: Baumgarte,
}

impl Default for PassiveExo5Walk {
    fn default() -> Self {
        PassiveExo5Walk::new(WalkParams::default()).expect("the defaults are valid")
    }
}

/// The single-support caches of the two stance legs' models.
#[derive(Debug, Clone, Default)]
pub struct WalkCache([RhsCache; 2]);

impl Cache for WalkCache {
    fn invalidate(&mut self) {
        self.0[0].invalidate();
        self.0[1].invalidate();
    }
}

/// The discrete state of x.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hybrid {
    /// 0 when leg 1 stands, 1 when leg 2 does.
    pub leg: usize,
    /// Both feet down.
    pub double: bool,
    /// The strike is armed.
    pub armed: bool,
    /// x of the stance ankle (m).
    pub x_stance: f64,
    /// x of the rear ankle's contact point (m).
    pub x_rear: f64,
}

impl Hybrid {
    /// Reads and checks the discrete state of x. The codes are read to the nearest valid value
    /// within 0.25: an implicit stepper's finite-difference Jacobian perturbs every entry of x,
    /// the discrete ones too, and must see the same mode (so their columns come out 0).
    pub fn of(x: &State) -> Result<Self, ModelError> {
        let code = |v: f64, valid: [f64; 2], name: &'static str, reason: &'static str| {
            valid
                .iter()
                .position(|c| (v - c).abs() < 0.25)
                .ok_or(ModelError::InvalidParameter {
                    name,
                    value: v,
                    reason,
                })
        };
        const FLAG: &str = "a discrete state of the walking model must be 0 or 1";
        let leg = code(x[I_LEG], [1.0, 2.0], "stance_leg", "must be 1 or 2")?;
        let flag = |v: f64, name: &'static str| code(v, [0.0, 1.0], name, FLAG).map(|k| k == 1);
        let h = Hybrid {
            leg,
            double: flag(x[I_DOUBLE], "double_support")?,
            armed: flag(x[I_ARMED], "swing_armed")?,
            x_stance: x[I_X_STANCE],
            x_rear: x[I_X_REAR],
        };
        if !(h.x_stance.is_finite() && h.x_rear.is_finite()) {
            return Err(ModelError::NonFinite {
                what: "x_stance or x_rear",
            });
        }
        Ok(h)
    }

    /// The rear ankle's anchor relative to the stance ankle (m).
    pub fn anchor(&self) -> Vector2<f64> {
        Vector2::new(self.x_rear - self.x_stance, 0.0)
    }
}

fn coords(x: &State) -> (Coords, Coords) {
    (
        x.fixed_rows::<NQ>(0).into_owned(),
        x.fixed_rows::<NQ>(NQ).into_owned(),
    )
}

fn split(u: &[f64; NU]) -> ([f64; NL], [f64; NL]) {
    (
        std::array::from_fn(|i| u[i]),
        std::array::from_fn(|i| u[NL + i]),
    )
}

fn add(a: &[f64; NL], b: &[f64; NL]) -> [f64; NL] {
    std::array::from_fn(|i| a[i] + b[i])
}

fn set_impulses(x: &mut State, stance: &Vector2<f64>, rear: &Vector2<f64>) {
    x[I_IMPULSE] = stance.x;
    x[I_IMPULSE + 1] = stance.y;
    x[I_IMPULSE + 2] = rear.x;
    x[I_IMPULSE + 3] = rear.y;
}

fn impact_error(e: ImpactError) -> ModelError {
    match e {
        ImpactError::Model(m) => m,
        ImpactError::SingularContacts => ModelError::Inconsistent {
            what: "heel strike: the contact Jacobians are singular",
            values: [f64::NAN; 4],
        },
        ImpactError::NoConsistentCase {
            leave_lambda2_y,
            leave_ankle_vy,
            stay_lambda1_y,
            stay_lambda2_y,
        } => ModelError::Inconsistent {
            what: "heel strike: no consistent case (rear foot leaves: swing-ankle impulse Lambda2_y N.s and rear-ankle velocity m/s, both must be > 0; both feet down: impulses Lambda1_y >= 0 and Lambda2_y > 0 N.s)",
            values: [leave_lambda2_y, leave_ankle_vy, stay_lambda1_y, stay_lambda2_y],
        },
    }
}

/// What the walker does at one state: the accelerations and the floor's forces.
#[derive(Debug, Clone, Copy)]
pub struct Motion {
    /// q̈.
    pub qdd: Coords,
    /// The floor's force on the rear ankle (N), zero in single support.
    pub lambda: Vector2<f64>,
    /// M, h, ∂V/∂q and the energies at the state (PassiveExo5's, without the extra springs).
    pub terms: Terms,
}

impl PassiveExo5Walk {
    /// The model for `p`, or why the parameters are invalid.
    pub fn new(p: WalkParams) -> Result<Self, ModelError> {
        for (name, v, nonneg) in [
            ("c_ankle2", p.c_ankle2, true),
            ("phi_rest_ankle2", p.phi_rest_ankle2, false),
            ("c_torso2", p.c_torso2, true),
            ("phi_rest_torso2", p.phi_rest_torso2, false),
            ("clearance_arm", p.clearance_arm, true),
            ("fall_height", p.fall_height, true),
            ("baumgarte", p.baumgarte, true),
        ] {
            if !v.is_finite() || (nonneg && v < 0.0) {
                return Err(ModelError::InvalidParameter {
                    name,
                    value: v,
                    reason: if nonneg {
                        "must be finite and not negative"
                    } else {
                        "must be finite"
                    },
                });
            }
        }
        if p.clearance_arm <= CONTACT_TOL {
            return Err(ModelError::InvalidParameter {
                name: "clearance_arm",
                value: p.clearance_arm,
                reason: "must be larger than the contact tolerance 1e-7 m",
            });
        }
        let leg1 = p.body;
        let mut leg2 = impact::relabel_params(&p.body);
        leg2.c_hinge[0] = p.c_ankle2;
        leg2.phi_rest[0] = p.phi_rest_ankle2;
        leg2.c_hinge[4] = p.c_torso2;
        leg2.phi_rest[4] = p.phi_rest_torso2;
        let extra = [
            ExtraSprings {
                torso_swing: (p.c_torso2, p.phi_rest_torso2),
                rear_ankle: (p.c_ankle2, p.phi_rest_ankle2),
            },
            ExtraSprings {
                torso_swing: (p.body.c_hinge[4], p.body.phi_rest[4]),
                rear_ankle: (p.body.c_hinge[0], p.body.phi_rest[0]),
            },
        ];
        Ok(PassiveExo5Walk {
            p,
            legs: [PassiveExo5::new(leg1)?, PassiveExo5::new(leg2)?],
            extra,
            stab: Baumgarte {
                alpha: p.baumgarte,
                beta: p.baumgarte,
            },
        })
    }

    /// The parameters.
    pub fn params(&self) -> &WalkParams {
        &self.p
    }

    /// The current labels' PassiveExo5 when leg `leg + 1` stands.
    pub fn leg_model(&self, leg: usize) -> &PassiveExo5 {
        &self.legs[leg]
    }

    /// The springs it does not hold, when leg `leg + 1` stands.
    pub fn extra_springs(&self, leg: usize) -> &ExtraSprings {
        &self.extra[leg]
    }

    /// The accelerations and the rear foot's force at (x, u), without a cache.
    pub fn motion(&self, x: &State, u: &[f64; NU]) -> Result<Motion, ModelError> {
        let h = Hybrid::of(x)?;
        let (q, qd) = coords(x);
        let (tau, f) = split(u);
        let model = &self.legs[h.leg];
        let tau_eff = add(&tau, &self.extra[h.leg].torques(&q, h.double));
        if h.double {
            let ds = double_support::solve(model, &q, &qd, &tau_eff, &f, &h.anchor(), self.stab)?;
            Ok(Motion {
                qdd: ds.qdd,
                lambda: ds.lambda,
                terms: ds.terms,
            })
        } else {
            let (qdd, terms) = model.accelerations(&q, &qd, &tau_eff, &f)?;
            Ok(Motion {
                qdd,
                lambda: Vector2::zeros(),
                terms,
            })
        }
    }

    /// E_total (J) of a state: kinetic, gravity, and the springs that act in its mode.
    pub fn total_energy(&self, x: &State) -> Result<f64, ModelError> {
        let h = Hybrid::of(x)?;
        let (q, qd) = coords(x);
        PassiveExo5::check_coords(&q)?;
        let t = self.legs[h.leg].terms(&q, &qd);
        Ok(t.e_kin + t.e_pot + self.extra[h.leg].energy(&q, h.double))
    }

    /// The swing ankle A5 relative to the stance ankle (m) and its velocity (m/s).
    pub fn swing_ankle(&self, x: &State) -> Result<(Vector2<f64>, Vector2<f64>), ModelError> {
        let h = Hybrid::of(x)?;
        let (q, qd) = coords(x);
        PassiveExo5::check_coords(&q)?;
        let k = double_support::ankle_kinematics(&self.legs[h.leg], &q, &qd);
        Ok((k.a5, k.v5))
    }

    /// Σ m a over the rigid parts (N): the rate of the linear momentum at (q, q̇, q̈).
    pub fn momentum_rate(&self, leg: usize, q: &Coords, qd: &Coords, qdd: &Coords) -> Vector2<f64> {
        let model = &self.legs[leg];
        let l = &model.params().l_part;
        let mp = model.part_mass();
        let th = PassiveExo5::link_angles(q);
        let mut end_acc = [Vector2::zeros(); NL];
        let mut sum = Vector2::zeros();
        for i in 0..NL {
            let start = match PARENT[i] {
                None => Vector2::zeros(),
                Some(j) => end_acc[j],
            };
            let (s, c) = th[i].sin_cos();
            let e = Vector2::new(c, s);
            let n = Vector2::new(-s, c);
            let (mut w, mut wd) = (0.0, 0.0);
            for k in 0..NL {
                w += THETA_OF_PHI[i][k] * qd[k];
                wd += THETA_OF_PHI[i][k] * qdd[k];
            }
            let xi = q[NL + i];
            let (xid, xidd) = (qd[NL + i], qdd[NL + i]);
            // A point at distance d(t) from the link's first hinge along e.
            let at = |d: f64, dd: f64, ddd: f64| {
                start + e * (ddd - d * w * w) + n * (2.0 * dd * w + d * wd)
            };
            let c1 = at(0.5 * l[i], 0.0, 0.0);
            let c2 = at(1.5 * l[i] + xi, xid, xidd);
            sum += (c1 + c2) * mp[i];
            end_acc[i] = at(2.0 * l[i] + xi, xid, xidd);
        }
        sum
    }

    /// The vertical acceleration (m/s²) the swing ankle A5 would have in single support at x:
    /// the rear foot's, were the floor to let it go.
    pub fn free_swing_ankle_acceleration(
        &self,
        x: &State,
        u: &[f64; NU],
    ) -> Result<f64, ModelError> {
        let mut free = *x;
        free[I_DOUBLE] = 0.0;
        let h = Hybrid::of(&free)?;
        let m = self.motion(&free, u)?;
        let (q, qd) = coords(&free);
        let k = double_support::ankle_kinematics(&self.legs[h.leg], &q, &qd);
        Ok((k.jac * m.qdd + k.jdot_qd).y)
    }

    /// The lift-off indicator in double support: max(λ_y, A_LIFT − a_y) with λ_y the floor's
    /// vertical force on the rear foot (N) and a_y the vertical acceleration it would have if
    /// let go (m/s²). The rear foot lifts when both λ_y ≤ 0 (the floor no longer pushes) and
    /// a_y ≥ [`A_LIFT`] (let go, it rises).
    pub fn lift_off_indicator(&self, x: &State, u: &[f64; NU]) -> Result<f64, ModelError> {
        let lambda_y = self.motion(x, u)?.lambda.y;
        Ok(lambda_y.max(A_LIFT - self.free_swing_ankle_acceleration(x, u)?))
    }

    fn apply_strike(&self, t: f64, x: &mut State, u: &[f64; NU]) -> Result<(), ModelError> {
        let h = Hybrid::of(x)?;
        let e_before = self.total_energy(x)?;
        let (q, qd) = coords(x);
        let old = &self.legs[h.leg];
        let strike = impact::heel_strike(old, &q, &qd).map_err(impact_error)?;
        let mut ext_q = ExtCoords::zeros();
        ext_q.fixed_rows_mut::<NQ>(0).copy_from(&q);
        let new = impact::relabel(
            old,
            &ExtState {
                q: ext_q,
                qd: strike.post.qd_plus,
            },
        );
        let leg = 1 - h.leg;
        let x_old = h.x_stance;
        let x_new = x_old + new.q[IX0];
        for i in 0..NQ {
            x[i] = new.q[i];
            x[NQ + i] = new.qd[i];
        }
        x[I_LEG] = (leg + 1) as f64;
        x[I_X_STANCE] = x_new;
        x[I_STRIKES] += 1.0;
        x[I_T_STRIKE] = t;
        x[I_ARMED] = 0.0;
        x[I_X_REAR] = x_old;
        x[I_DOUBLE] = 0.0;
        let mut stance_impulse = strike.post.lambda2;
        let mut rear_impulse = strike.post.lambda1;
        let stays = match strike.post.case {
            ImpactCase::BothFeetDown => true,
            ImpactCase::RearFootLeaves => {
                // The rear foot leaves slowly: does the single-support motion pull it back?
                let (_, v5) = self.swing_ankle(x)?;
                v5.y < V_LEAVE && self.free_swing_ankle_acceleration(x, u)? <= 0.0
            }
        };
        if stays {
            if strike.post.case == ImpactCase::RearFootLeaves {
                // The rear foot's small rise and return in one instant: the contact impulse that
                // stops it, both ankles held.
                let catch = self.hold_swing_ankle(x)?;
                stance_impulse += catch.lambda1;
                rear_impulse += catch.lambda2;
            }
            self.settle_contact(t, x, u)?;
        } else {
            // The rear foot left at the strike.
            x[I_T_LIFT] = t;
        }
        set_impulses(x, &stance_impulse, &rear_impulse);
        self.book(x, e_before)
    }

    /// The contact impulse that stops the swing ankle A5 with the stance ankle held (the
    /// both-feet-down case of the impact map, in the current labels).
    fn hold_swing_ankle(&self, x: &mut State) -> Result<impact::CaseSolution, ModelError> {
        let h = Hybrid::of(x)?;
        let (q, qd) = coords(x);
        let sol = impact::solve_case(
            &self.legs[h.leg],
            &q,
            &impact::single_support_velocities(&qd),
            ImpactCase::BothFeetDown,
        )
        .map_err(impact_error)?;
        for i in 0..NQ {
            x[NQ + i] = sol.qd_plus[i];
        }
        Ok(sol)
    }

    /// After an impulse that stopped the rear foot on the floor: double support, unless the
    /// lift-off condition holds already (the floor would have to pull and the foot, let go,
    /// rises), in which case the foot leaves at once with zero velocity.
    fn settle_contact(&self, t: f64, x: &mut State, u: &[f64; NU]) -> Result<(), ModelError> {
        x[I_DOUBLE] = 1.0;
        if self.lift_off_indicator(x, u)? <= 0.0 {
            x[I_DOUBLE] = 0.0;
            x[I_ARMED] = 0.0;
            x[I_T_LIFT] = t;
        }
        Ok(())
    }

    fn book(&self, x: &mut State, e_before: f64) -> Result<(), ModelError> {
        let e_after = self.total_energy(x)?;
        x[I_W_IMPACT] += e_before - e_after;
        Ok(())
    }

    fn apply_touch_down(&self, t: f64, x: &mut State, u: &[f64; NU]) -> Result<(), ModelError> {
        let e_before = self.total_energy(x)?;
        let (a5, _) = self.swing_ankle(x)?;
        x[I_X_REAR] = x[I_X_STANCE] + a5.x;
        let sol = self.hold_swing_ankle(x)?;
        set_impulses(x, &sol.lambda1, &sol.lambda2);
        self.settle_contact(t, x, u)?;
        self.book(x, e_before)
    }

    fn apply_lift_off(&self, t: f64, x: &mut State) -> Result<(), ModelError> {
        let e_before = self.total_energy(x)?;
        x[I_DOUBLE] = 0.0;
        x[I_ARMED] = 0.0;
        x[I_T_LIFT] = t;
        self.book(x, e_before)
    }

    fn hip_height(&self, x: &State) -> Result<f64, ModelError> {
        let h = Hybrid::of(x)?;
        let (q, _) = coords(x);
        PassiveExo5::check_coords(&q)?;
        Ok(self.legs[h.leg].points(&q).a[2].y)
    }
}

impl Model<NX, NU> for PassiveExo5Walk {
    type Cache = WalkCache;

    const NAME: &'static str = "PassiveExo5Walk";

    const LAYOUT: Layout<NU> = Layout {
        states: LAYOUT,
        inputs: INPUT_VRS,
        solver: vr::SOLVERS,
    };
    const NOMINALS: [f64; NX] = crate::declare::state_nominals(&PARAMETERS, &VARIABLES, LAYOUT);
    const QUADRATURES: usize = 3;
    const DISCRETE: usize = DISCRETE;
    const POSITIONS: usize = NQ;
    const AUTO: AutoSolver = AutoSolver::Method(&DOPRI5);
    const EVENT_INDICATORS: usize = 4;
    const LOCATE_EVENTS: bool = true;
    // The outputs cost a full evaluation without the cache (and the momenta and the points): a
    // step leaves them to the importer's reads.
    const LAZY_OUTPUTS: bool = true;

    fn info() -> ModelInfo {
        info()
    }

    fn from_parameters(values: &[f64]) -> Result<Self, ModelError> {
        PassiveExo5Walk::new(declare::read(&PARAMETERS, values, 0))
    }

    fn start(&self, values: &mut [f64], t0: f64) -> Result<(), ModelError> {
        let model = &self.legs[0];
        if values[vr::INIT_EQUILIBRIUM as usize] != 0.0 {
            let at = |k: u32| -> [f64; NL] { std::array::from_fn(|i| values[k as usize + i]) };
            let xi = model.static_equilibrium_xi(&at(vr::PHI), &at(vr::XI), &at(vr::F))?;
            for (i, v) in xi.iter().enumerate() {
                values[vr::XI as usize + i] = *v;
            }
        }
        values[vr::W_IMPACT as usize] = 0.0;
        values[vr::X_STANCE as usize] = 0.0;
        values[vr::STANCE_LEG as usize] = 1.0;
        values[vr::N_STRIKES as usize] = 0.0;
        values[vr::T_STRIKE as usize] = t0;
        values[vr::T_LIFT_OFF as usize] = t0;
        values[vr::DOUBLE_SUPPORT as usize] = 0.0;
        values[vr::X_REAR as usize] = 0.0;
        values[vr::SWING_ARMED as usize] = 0.0;
        for k in 0..2 {
            values[vr::LAMBDA_STANCE as usize + k] = 0.0;
            values[vr::LAMBDA_REAR as usize + k] = 0.0;
        }
        let x: State = LAYOUT.read(values);
        let (a5, _) = self.swing_ankle(&x)?;
        if a5.y < 0.0 {
            return Err(ModelError::InvalidParameter {
                name: "phi (start)",
                value: a5.y,
                reason: "the swing ankle starts below the floor (its height in m is given)",
            });
        }
        // A swing foot that starts clear of the floor may strike at once.
        values[vr::SWING_ARMED as usize] = if a5.y >= self.p.clearance_arm {
            1.0
        } else {
            0.0
        };
        Ok(())
    }

    fn rhs(
        &self,
        cache: &mut WalkCache,
        _t: f64,
        x: &State,
        u: &[f64; NU],
        dx: &mut State,
    ) -> Result<(), ModelError> {
        let h = Hybrid::of(x)?;
        let (q, qd) = coords(x);
        let (tau, f) = split(u);
        let model = &self.legs[h.leg];
        let tau_eff = add(&tau, &self.extra[h.leg].torques(&q, h.double));
        let body: Body = x.fixed_rows::<25>(0).into_owned();
        let mut d = Body::zeros();
        if h.double {
            double_support::state_derivative(
                model,
                &body,
                &tau_eff,
                &f,
                &h.anchor(),
                self.stab,
                &mut d,
            )?;
        } else {
            model.state_derivative(&mut cache.0[h.leg], &body, &tau_eff, &f, &mut d)?;
        }
        // The works count the inputs only: the extra springs are part of the potential.
        let v: [f64; NQ] = qd.into();
        let (p_in, p_diss) = model.powers(&v, &tau, &f);
        let effort = PassiveExo5::effort_rates(&v, &tau);
        d[2 * NQ] = p_in;
        d[2 * NQ + 1] = p_diss;
        d[2 * NQ + 2] = effort[0];
        d[2 * NQ + 3] = effort[1];
        d[2 * NQ + 4] = effort[2];
        dx.fixed_rows_mut::<25>(0).copy_from(&d);
        dx.fixed_rows_mut::<DISCRETE>(25).fill(0.0);
        Ok(())
    }

    fn outputs(
        &self,
        _cache: &mut WalkCache,
        _t: f64,
        x: &State,
        u: &[f64; NU],
        values: &mut [f64],
    ) -> Result<(), ModelError> {
        let h = Hybrid::of(x)?;
        let (q, qd) = coords(x);
        let (tau, f) = split(u);
        let model = &self.legs[h.leg];
        let m = self.motion(x, u)?;
        for i in 0..NQ {
            values[vr::DDPHI as usize + i] = m.qdd[i];
        }
        let v: [f64; NQ] = qd.into();
        let (p_in, p_diss) = model.powers(&v, &tau, &f);
        values[vr::P_IN as usize] = p_in;
        values[vr::P_DISS as usize] = p_diss;
        let [pos, neg, sq] = PassiveExo5::effort_rates(&v, &tau);
        values[vr::P_HUMAN_POS as usize] = pos;
        values[vr::P_HUMAN_NEG as usize] = neg;
        values[vr::TAU_SQ as usize] = sq;
        let terms = &m.terms;
        let extra = self.extra[h.leg].energy(&q, h.double);
        values[vr::E_KIN as usize] = terms.e_kin;
        values[vr::E_POT as usize] = terms.e_pot + extra;
        values[vr::E_TOTAL as usize] = terms.e_kin + terms.e_pot + extra;
        let (p, h_a1) = impact::momenta(
            model,
            &q,
            &Vector2::zeros(),
            &impact::single_support_velocities(&qd),
            &Vector2::zeros(),
        );
        let pts = model.points(&q);
        let mp = model.part_mass();
        let g = model.params().g;
        // Gravity's part of V: the weight of each rigid part times the height of its centre.
        let kin = impact::Kin::new(model, &q);
        let mut gravity = 0.0;
        for (i, m) in mp.iter().enumerate() {
            for part in 0..2 {
                gravity += m * g * kin.point(i, kin.part_dist(i, part)).y;
            }
        }
        values[vr::E_SPRING as usize] = terms.e_pot - gravity + extra;
        values[vr::P_X as usize] = p.x;
        values[vr::P_Y as usize] = p.y;
        values[vr::H_A1 as usize] = h_a1;
        let m_tot = 2.0 * mp.iter().sum::<f64>();
        let grf_total = self.momentum_rate(h.leg, &q, &qd, &m.qdd) + Vector2::new(0.0, m_tot * g);
        let grf = grf_total - m.lambda;
        values[vr::GRF_X as usize] = grf.x;
        values[vr::GRF_Y as usize] = grf.y;
        values[vr::LAMBDA_X as usize] = m.lambda.x;
        values[vr::LAMBDA_Y as usize] = m.lambda.y;
        let pr = model.params();
        let ankle_torque = tau[0] - pr.c_hinge[0] * (q[0] - pr.phi_rest[0]) - pr.d_hinge[0] * qd[0];
        values[vr::COP_X as usize] = h.x_stance
            + if grf.y >= 1.0 {
                ankle_torque / grf.y
            } else {
                0.0
            };
        for i in 0..6 {
            values[vr::A_X as usize + i] = h.x_stance + pts.a[i].x;
            values[vr::A_Y as usize + i] = pts.a[i].y;
        }
        for i in 0..NL {
            values[vr::B_X as usize + i] = h.x_stance + pts.b[i].x;
            values[vr::B_Y as usize + i] = pts.b[i].y;
            values[vr::C_X as usize + i] = h.x_stance + pts.c[i].x;
            values[vr::C_Y as usize + i] = pts.c[i].y;
        }
        let a5 = pts.a[4];
        values[vr::SWING_Y as usize] = a5.y;
        values[vr::Y_REAR as usize] = if a5.x < 0.0 { a5.y } else { 0.0 };
        Ok(())
    }

    fn event_indicators(
        &self,
        _t: f64,
        x: &State,
        u: &[f64; NU],
        z: &mut [f64],
    ) -> Result<(), ModelError> {
        let h = Hybrid::of(x)?;
        let (a5, _) = self.swing_ankle(x)?;
        z[event::CONTACT] = match (h.double, h.armed) {
            (true, _) => 1.0,
            (false, true) => a5.y,
            (false, false) => a5.y + CONTACT_TOL,
        };
        z[event::CLEARANCE] = if !h.double && !h.armed {
            a5.y - self.p.clearance_arm
        } else {
            1.0
        };
        z[event::LIFT_OFF] = if h.double {
            self.lift_off_indicator(x, u)?
        } else {
            1.0
        };
        z[event::FALL] = self.hip_height(x)? - self.p.fall_height;
        Ok(())
    }

    fn pending_event(&self, t: f64, x: &State, u: &[f64; NU]) -> Result<Option<usize>, ModelError> {
        let h = Hybrid::of(x)?;
        let mut z = [0.0; 4];
        self.event_indicators(t, x, u, &mut z)?;
        Ok(if z[event::FALL] <= 0.0 {
            Some(event::FALL)
        } else if h.double && z[event::LIFT_OFF] <= 0.0 {
            Some(event::LIFT_OFF)
        } else if !h.double && z[event::CONTACT] <= 0.0 && self.swing_ankle(x)?.1.y < 0.0 {
            Some(event::CONTACT)
        } else if !h.double && !h.armed && z[event::CLEARANCE] >= 0.0 {
            Some(event::CLEARANCE)
        } else {
            None
        })
    }

    fn event_map(
        &self,
        index: usize,
        t: f64,
        x: &mut State,
        u: &[f64; NU],
    ) -> Result<EventOutcome, ModelError> {
        let h = Hybrid::of(x)?;
        let mut y = *x;
        match index {
            event::FALL => return Ok(EventOutcome::Terminate),
            // A foot that crosses the contact level moving up (after a lift-off just below
            // it) is not landing.
            event::CONTACT if !h.double && self.swing_ankle(x)?.1.y >= 0.0 => {}
            event::CONTACT if !h.double && h.armed => self.apply_strike(t, &mut y, u)?,
            event::CONTACT if !h.double => self.apply_touch_down(t, &mut y, u)?,
            event::CLEARANCE if !h.double && !h.armed => y[I_ARMED] = 1.0,
            event::LIFT_OFF if h.double => self.apply_lift_off(t, &mut y)?,
            // An indicator that reads a constant in this mode cannot cross: nothing to do.
            0..=3 => {}
            _ => {
                return Err(ModelError::InvalidParameter {
                    name: "event indicator",
                    value: index as f64,
                    reason:
                        "the walking model has four (0 contact, 1 clearance, 2 lift-off, 3 fall)",
                })
            }
        }
        *x = y;
        Ok(EventOutcome::Continue)
    }
}

#[cfg(test)]
mod tests;
