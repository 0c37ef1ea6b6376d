//! KneeExo4Bar: the knee exoskeleton of seed 001 (docs/MODEL.md §2). A single actuator on the hip
//! belt drives the knee through a Grashof crank-rocker four-bar whose frame is the thigh and
//! whose rocker is fixed to the shank; a zero-free-length spring balances the thigh; the torso
//! is on a planar joint with a stability torque; the feet touch the floor through Adams' IMPACT
//! contact with stiction friction. docs/KNEE_EXO4BAR.md describes the design with a drawing.
//!
//! - [`fourbar`]: the linkage, its exact closure (circle–circle intersection), the closure
//!   Jacobian and its derivative, limit positions, Grübler's count;
//! - [`adams`]: Adams' STEP, IMPACT and contact friction;
//! - [`dynamics`]: the 5-DOF equations of motion (Lagrange with the closure substituted);
//! - this module: the FMU variables ([`PARAMETERS`], [`VARIABLES`]) and the model contract
//!   ([`Model`]) the generic driver ([`KneeExo4BarSim`]) integrates.
//!
//! # Decisions where docs/MODEL.md is silent
//! - Integrated state `x = (q, q̇, W_in, W_diss)`, 12 values; the works are integrated with the
//!   motion, so `E_total(t) − E_total(0) = W_in − W_diss` to the integrator's tolerance.
//! - `init_equilibrium` (on by default): at initialization the FMU keeps the start values of
//!   x_hip, theta_torso and phi_crank, solves y_hip and theta_thigh for static equilibrium, and
//!   reports the torques that hold it in `tau_crank_static` and `tau_stab_static` (a master
//!   presets its PI integrators with them for a bumpless start). The input start values are the
//!   holding torques of the default posture, so the DefaultExperiment is the user standing still.
//! - Solver settings are parameters as in PassiveExo5 (`solver` 0 auto, 1 Dormand–Prince 5(4),
//!   2 Bogacki–Shampine 3(2), 3 RK4, 4 Runge–Kutta–Nyström 3(2), 5 Kutta–Nyström 3(2);
//!   `solver_rtol`, `solver_atol`, `solver_max_step`, `solver_max_steps`); a tolerance given to
//!   fmi2SetupExperiment replaces `solver_rtol`, and the absolute tolerance of each state is
//!   `solver_atol` (0, the default: the relative tolerance) times its nominal value (1 for the
//!   positions and velocities, 10 for the works). Auto is Kutta–Nyström 3(2) for rtol ≥ 1e-7:
//!   under seed 001's loops every explicit pair here is held to the stability limit of the
//!   stiction mode (a real eigenvalue near −3·10⁴ s⁻¹ in stance), and there Kutta–Nyström takes
//!   about 10 % fewer evaluations than Bogacki–Shampine at every tolerance from 1e-3 to 1e-7 and
//!   is 2 to 5 times more accurate (bench/knee_work_precision.py); its first stage sits at the
//!   previous step's position, whose part of the evaluation [`RhsCache`] keeps.
//! - Input derivatives extrapolate the inputs linearly over the next communication step only.

pub mod adams;
pub mod dynamics;
pub mod fourbar;

use nalgebra::SVector;

pub use dynamics::{
    Coords, Eval, KneeExo4Bar, Params, Points, RhsCache, DEFAULT_KNEE_STANDING, NQ,
};
use dynamics::{QB, QP, QT};

use crate::declare::{self, Kind, Names, Param, Var};
use crate::driver::Driver;
use crate::error::ModelError;
use crate::model::{AutoSolver, Layout, Model};
use crate::ode::KN32;
use crate::real;
#[cfg(doc)]
use crate::sim::Simulation;
use crate::sim::{Experiment, ModelInfo, StateLayout, TableBuilder, VarType, Variable};

/// Size of the integrated state (q, q̇, W_in, W_diss, then the effort integrals W_human_pos,
/// W_human_neg, J_tau2, W_motor_pos, W_motor_neg, J_motor2).
pub const NX: usize = 2 * NQ + 8;
/// The integrated state.
pub type State = SVector<f64, NX>;
/// Number of inputs.
pub const NU: usize = 2;

/// Duration of seed 001's co-simulation in s: the default experiment's stop time. The dynamics do
/// not depend on it.
pub const SEED_DURATION: f64 = 1.5;

/// The physical parameters, declared once, in table order (value references 0..): every field
/// of [`Params`] with its FMU name, type, unit, bounds and description. The solver settings
/// follow them in the table.
pub const PARAMETERS: [Param<Params>; 55] = [
    real!("g", g, "m/s2", Some(0.0), "gravitational acceleration, along -y"),
    real!("l_thigh", l_thigh, "m", Some(0.0), "hip-knee length (seed Table 1); also the frame link of the four-bar"),
    real!("l_shank", l_shank, "m", Some(0.0), "knee-ankle length (seed Table 1)"),
    real!("m_thigh", m_thigh, "kg", Some(0.0), "human thigh mass (seed Table 2, 75 kg user)"),
    real!("m_shank", m_shank, "kg", Some(0.0), "human shank mass (seed Table 2)"),
    real!("m_foot", m_foot, "kg", Some(0.0), "human foot mass (seed Table 2); the ankle is locked, the foot moves with the shank"),
    real!("m_torso", m_torso, "kg", Some(0.0), "torso mass (seed Table 2: head, arms, trunk and the contralateral leg)"),
    real!("s_thigh", s_thigh, "m", Some(0.0), "thigh centre of mass from the hip (Winter: 0.433 l_thigh)"),
    real!("s_shank", s_shank, "m", Some(0.0), "shank centre of mass from the knee (Winter: 0.433 l_shank)"),
    real!("s_torso", s_torso, "m", None, "torso centre of mass above the hip along the torso axis (HAT and contralateral leg, Winter)"),
    real!("i_thigh", i_thigh, "kg.m2", Some(0.0), "thigh inertia about its centre of mass (Winter radius of gyration 0.323 l_thigh)"),
    real!("i_shank", i_shank, "kg.m2", Some(0.0), "shank inertia about its centre of mass (Winter radius of gyration 0.302 l_shank)"),
    real!("i_foot", i_foot, "kg.m2", Some(0.0), "foot inertia about its centre of mass (Winter radius of gyration 0.475 of ankle-metatarsal length)"),
    real!("i_torso", i_torso, "kg.m2", Some(0.0), "torso inertia about its centre of mass (HAT and contralateral leg, Winter)"),
    real!("l_torso", l_torso, "m", Some(0.0), "hip to shoulder along the torso axis (drawing only)"),
    real!("foot_height", foot_height, "m", Some(0.0), "ankle height above the sole"),
    real!("foot_heel", foot_heel, "m", Some(0.0), "heel contact point behind the ankle"),
    real!("foot_toe", foot_toe, "m", Some(0.0), "toe contact point (metatarsal heads) ahead of the ankle"),
    real!("foot_com_x", foot_com_x, "m", None, "foot centre of mass ahead of the ankle (foot frame)"),
    real!("foot_com_y", foot_com_y, "m", None, "foot centre of mass above the ankle (foot frame; negative below)"),
    real!("ankle_angle", ankle_angle, "rad", None, "dorsiflexion of the locked ankle (foot frame turned counter-clockwise from the shank frame)"),
    real!("l_contra", l_contra, "m", Some(0.0), "hip to the sole of the contralateral foot along the torso axis (a contact point of the torso body)"),
    real!("l_crank", l_crank, "m", Some(0.0), "crank length a (four-bar link 1, pivot on the hip axis)"),
    real!("l_coupler", l_coupler, "m", Some(0.0), "coupler length b (four-bar link 2)"),
    real!("l_rocker", l_rocker, "m", Some(0.0), "rocker length c (four-bar link 3, pivot on the knee axis, fixed to the shank)"),
    Param {
        name: "branch",
        len: 1,
        ty: VarType::Integer,
        unit: "",
        min: Some(-1.0),
        max: Some(1.0),
        description: "assembly branch of the four-bar: +1 or -1 (side of the ray crank tip -> knee on which the coupler-rocker joint lies)",
        get: |p, _| p.branch,
        set: |p, _, v| p.branch = v,
        labels: &[],
    },
    real!("knee_at_limit", knee_at_limit, "rad", None, "knee flexion at the extension limit of the linkage (largest rocker angle)"),
    real!("m_crank", m_crank, "kg", Some(0.0), "crank mass (uniform bar)"),
    real!("m_coupler", m_coupler, "kg", Some(0.0), "coupler mass (uniform bar)"),
    real!("m_rocker", m_rocker, "kg", Some(0.0), "rocker mass (uniform bar, part of the shank body)"),
    real!("m_exo_thigh", m_exo_thigh, "kg", Some(0.0), "exoskeleton thigh bar mass (uniform bar hip-knee, part of the thigh body)"),
    real!("m_exo_shank", m_exo_shank, "kg", Some(0.0), "exoskeleton shank bar mass (uniform bar knee-ankle, part of the shank body)"),
    real!("i_motor", i_motor, "kg.m2", Some(0.0), "motor rotor and gearbox inertia reflected to the crank axis (turns with the crank relative to the hip belt)"),
    real!("spring_a", spring_a, "m", Some(0.0), "balance spring anchor on the hip belt, above the hip along the torso axis (seed's a)"),
    real!("spring_r", spring_r, "m", Some(0.0), "balance spring anchor on the thigh, from the hip (seed's r)"),
    real!("spring_free_length", spring_free_length, "m", Some(0.0), "free length l0 of the balance spring (0: zero free length, the seed's eq. 8 spring)"),
    real!("spring_preload", spring_preload, "N", Some(0.0), "tension F0 of the balance spring at its free length: tension F0 + k (L - l0) at anchor distance L, 0 where that is negative (slack)"),
    real!("spring_anchor_angle", spring_anchor_angle, "rad", None, "turn of the hip-belt anchor about the hip from the torso axis, counter-clockwise (negative: forward of the torso); a nonzero turn biases the hip"),
    real!("spring_fraction", spring_fraction, "1", Some(0.0), "compensation fraction f: with spring_auto, k = f m g s / (a r) for the thigh body (seed eq. 8); 0 removes the spring"),
    Param {
        name: "spring_auto",
        len: 1,
        ty: VarType::Boolean,
        unit: "",
        min: None,
        max: None,
        description: "size the spring by seed eq. 8 with spring_fraction (true) or use k_spring as given (false)",
        get: |p, _| if p.spring_auto { 1.0 } else { 0.0 },
        set: |p, _, v| p.spring_auto = v != 0.0,
        labels: &[],
    },
    real!("k_spring", k_spring, "N/m", Some(0.0), "balance spring stiffness when spring_auto is false"),
    real!("d_hip", d_hip, "N.m.s/rad", Some(0.0), "viscous damping of the hip (torso-thigh)"),
    real!("d_knee", d_knee, "N.m.s/rad", Some(0.0), "viscous damping of the knee (thigh-shank)"),
    real!("contact_stiffness", contact.stiffness, "N/m", Some(0.0), "contact secant stiffness at contact_depth: elastic force = k depth (delta/depth)^e (Adams IMPACT stiffness k depth^(1-e))"),
    real!("contact_exponent", contact.exponent, "1", Some(0.0), "contact force exponent e (Adams IMPACT)"),
    real!("contact_damping", contact.damping, "N.s/m", Some(0.0), "largest contact damping, reached at contact_depth (Adams IMPACT cmax)"),
    real!("contact_depth", contact.depth, "m", Some(0.0), "penetration at full damping (Adams IMPACT dmax)"),
    real!("mu_static", contact.mu_static, "1", Some(0.0), "static friction coefficient foot-floor (seed: 0.6)"),
    real!("mu_dynamic", contact.mu_dynamic, "1", Some(0.0), "dynamic friction coefficient foot-floor (seed: 0.5)"),
    real!("v_stiction", contact.v_stiction, "m/s", Some(0.0), "stiction transition velocity (friction coefficient reaches mu_static)"),
    real!("v_friction", contact.v_friction, "m/s", Some(0.0), "friction transition velocity (above it the coefficient is mu_dynamic)"),
    real!("contra_extension", contra_extension, "m", Some(0.0), "extension of the contralateral leg during the weight shift: the healthy leg takes the weight so that the exoskeleton leg swings (0: no weight shift)"),
    real!("shift_time", shift_time, "s", None, "start of the weight shift onto the contralateral leg"),
    real!("return_time", return_time, "s", None, "start of the weight return onto the exoskeleton leg"),
    real!("shift_duration", shift_duration, "s", Some(0.0), "duration of each transfer (Adams STEP of the contralateral leg length)"),
];

/// Value references of the variable table.
pub mod vr {
    use crate::declare::offset;

    /// The value reference of the variable `name` of [`super::VARIABLES`].
    const fn var(name: &str) -> u32 {
        crate::declare::var_vr(&super::PARAMETERS, &super::VARIABLES, name)
    }

    /// First physical parameter (g); the others follow in the order of
    /// [`super::PARAMETERS`].
    pub const G: u32 = offset(&super::PARAMETERS, "g") as u32;
    /// Number of physical parameters.
    pub const N_PARAM: u32 = crate::declare::count(&super::PARAMETERS) as u32;
    /// branch (Integer).
    pub const BRANCH: u32 = offset(&super::PARAMETERS, "branch") as u32;
    /// spring_auto (Boolean).
    pub const SPRING_AUTO: u32 = offset(&super::PARAMETERS, "spring_auto") as u32;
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
    /// tau_crank (N.m), input.
    pub const TAU_CRANK: u32 = var("tau_crank");
    /// tau_stab (N.m), input.
    pub const TAU_STAB: u32 = var("tau_stab");
    /// x_hip (m), first of the five position states (x_hip, y_hip, theta_torso, theta_thigh,
    /// phi_crank).
    pub const Q: u32 = var("x_hip");
    /// vx_hip (m/s), first of the five velocity states.
    pub const QD: u32 = var("vx_hip");
    /// ax_hip (m/s2), first of the five accelerations.
    pub const QDD: u32 = var("ax_hip");
    /// w_crank (rad/s).
    pub const W_CRANK: u32 = var("w_crank");
    /// w_shank (rad/s).
    pub const W_SHANK: u32 = var("w_shank");
    /// knee_angle (rad).
    pub const KNEE: u32 = var("knee_angle");
    /// hip_angle (rad).
    pub const HIP: u32 = var("hip_angle");
    /// theta_crank (rad).
    pub const THETA_CRANK: u32 = var("theta_crank");
    /// transmission_angle (rad).
    pub const TRANSMISSION: u32 = var("transmission_angle");
    /// velocity_ratio (1).
    pub const RATIO: u32 = var("velocity_ratio");
    /// tau_crank_reaction (N.m).
    pub const TAU_CRANK_REACTION: u32 = var("tau_crank_reaction");
    /// tau_hip_reaction (N.m).
    pub const TAU_HIP_REACTION: u32 = var("tau_hip_reaction");
    /// Fn_heel (N); then Ft_heel, Fn_toe, Ft_toe, Fn_contra, Ft_contra, Fn_foot, Ft_foot.
    pub const FN_HEEL: u32 = var("Fn_heel");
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
    /// k_spring_used (N/m).
    pub const K_SPRING_USED: u32 = var("k_spring_used");
    /// tau_crank_static (N.m).
    pub const TAU_CRANK_STATIC: u32 = var("tau_crank_static");
    /// tau_stab_static (N.m).
    pub const TAU_STAB_STATIC: u32 = var("tau_stab_static");
    /// knee_x (m): first of the drawing points, x and y interleaved (the last rows of
    /// [`super::VARIABLES`]).
    pub const POINTS: u32 = var("knee_x");
    /// P_in (W), the derivative of W_in; P_diss follows.
    pub const P_IN: u32 = var("P_in");
    /// P_diss (W), the derivative of W_diss.
    pub const P_DISS: u32 = var("P_diss");
    /// P_human (W): first of P_human, P_motor, tau_spring, P_spring.
    pub const P_HUMAN: u32 = var("P_human");
    /// W_human_pos (J): first of the six effort integrals (states).
    pub const EFFORT: u32 = var("W_human_pos");
    /// P_human_pos (W): first of the six effort rates, the derivatives of the integrals.
    pub const EFFORT_RATES: u32 = var("P_human_pos");
    /// Number of variables.
    pub const COUNT: u32 = crate::declare::table_len(&super::PARAMETERS, &super::VARIABLES);

    // The code reads and writes these as runs of consecutive value references: the positions,
    // velocities and accelerations, the eight contact forces and the interleaved points.
    const _: () = assert!(
        var("phi_crank") == Q + 4
            && QD == Q + 5
            && var("dphi_crank") == QD + 4
            && var("ddphi_crank") == QDD + 4
            && var("Ft_foot") == FN_HEEL + 7
            && var("spring_thigh_y") == POINTS + 19
            && P_IN == POINTS + 20
            && P_HUMAN == P_IN + 2
            && EFFORT == P_HUMAN + 4
            && EFFORT_RATES == EFFORT + 6
            && COUNT == EFFORT_RATES + 6,
        "VARIABLES must keep these blocks in their order"
    );
}

/// Solver choices of the `solver` parameter (shared by the models).
pub use crate::ode::SolverChoice;

/// The parameter values of `p` in table order.
pub fn param_values(p: &Params) -> [f64; PARAMETERS.len()] {
    let mut v = [0.0; PARAMETERS.len()];
    declare::write(&PARAMETERS, p, &mut v, 0);
    v
}

/// Reads [`Params`] from a value array laid out as [`variables`] (the order of
/// [`PARAMETERS`], which [`param_values`] writes).
pub fn params_from_values(values: &[f64]) -> Params {
    declare::read(&PARAMETERS, values, vr::G as usize)
}

/// The default standing posture: the user stands on the exoskeleton leg with the knee flexed
/// [`DEFAULT_KNEE_STANDING`], the torso upright and the hip at x = 0, in static equilibrium
/// (the contralateral foot hovers just above the floor). Returns (q, τ_crank, τ_stab).
pub fn default_standing(model: &KneeExo4Bar) -> Result<(Coords, f64, f64), ModelError> {
    let phi =
        model
            .crank_for_knee(DEFAULT_KNEE_STANDING, 1.0)
            .ok_or(ModelError::InvalidParameter {
                name: "knee_at_limit",
                value: model.params().knee_at_limit,
                reason: "the default standing knee flexion is outside the rocker's swing",
            })?;
    let p = model.params();
    let shank_tilt = DEFAULT_KNEE_STANDING - p.ankle_angle;
    let height = p.foot_height + (p.l_thigh + p.l_shank) * (DEFAULT_KNEE_STANDING / 2.0).cos();
    let q0 = Coords::from([0.0, height, 0.0, shank_tilt, phi]);
    model.static_equilibrium(&q0, 0.0)
}

/// What init_equilibrium's y_hip and theta_thigh depend on (the same for both).
fn equilibrium_knowns(_: usize) -> Vec<u32> {
    // init_equilibrium solves y_hip and theta_thigh at rest, with the holding torques as the
    // other unknowns, on the exoskeleton leg's foot: they depend on the parameters of the
    // statics (geometry, masses, the spring, the contact's elastic law) and on theta_torso and
    // phi_crank, which it keeps. Not on inertias, dampings and friction (nothing moves),
    // s_torso and l_torso (the stability torque holds the torso whatever its centre of mass;
    // l_torso is for drawing), the contralateral leg, or x_hip (the floor is level).
    const NOT_IN_STATICS: [&str; 19] = [
        "l_contra",
        "contra_extension",
        "shift_time",
        "return_time",
        "shift_duration",
        "s_torso",
        "i_thigh",
        "i_shank",
        "i_foot",
        "i_torso",
        "l_torso",
        "i_motor",
        "d_hip",
        "d_knee",
        "contact_damping",
        "mu_static",
        "mu_dynamic",
        "v_stiction",
        "v_friction",
    ];
    let mut knowns: Vec<u32> = PARAMETERS
        .iter()
        .enumerate()
        .filter(|(_, row)| !NOT_IN_STATICS.contains(&row.name))
        .map(|(k, _)| vr::G + k as u32)
        .collect();
    knowns.extend([vr::INIT_EQUILIBRIUM, vr::Q + QT as u32, vr::Q + QP as u32]);
    knowns
}

const POSITIONS: &[&str] = &["x_hip", "y_hip", "theta_torso", "theta_thigh", "phi_crank"];
const STATES: &[&str] = &[
    "x_hip",
    "y_hip",
    "theta_torso",
    "theta_thigh",
    "phi_crank",
    "vx_hip",
    "vy_hip",
    "w_torso",
    "w_thigh",
    "dphi_crank",
];
const MOTOR_POWER: &[&str] = &["tau_crank", "w_torso", "w_thigh", "dphi_crank"];
const STATES_INPUTS: &[&str] = &[
    "tau_crank",
    "tau_stab",
    "x_hip",
    "y_hip",
    "theta_torso",
    "theta_thigh",
    "phi_crank",
    "vx_hip",
    "vy_hip",
    "w_torso",
    "w_thigh",
    "dphi_crank",
];
const HIP_DEPS: &[&str] = &[
    "tau_crank",
    "x_hip",
    "y_hip",
    "theta_torso",
    "theta_thigh",
    "phi_crank",
];

/// y_hip and theta_thigh: solved by init_equilibrium.
const fn approx_state() -> Kind {
    Kind::State {
        derivative_of: None,
        approx: Some(equilibrium_knowns),
    }
}

const fn acceleration(of: &'static str) -> Kind {
    Kind::Output {
        derivative_of: Some(of),
        depends_on: STATES_INPUTS,
    }
}

/// Every variable after the parameters and the solver settings, declared once, in table order.
/// The inputs and the positions start at the default standing posture and its holding torques
/// ([`variables`]); the rest at the start values given here.
pub const VARIABLES: [Var; 81] = [
    Var::real("init_equilibrium", Names::One, 1, Kind::Parameter, "", "at initialization keep x_hip, theta_torso, phi_crank, solve y_hip and theta_thigh for static equilibrium and report the holding torques in tau_crank_static and tau_stab_static").of_type(VarType::Boolean).start(1.0),
    Var::real("tau_crank", Names::One, 1, Kind::Input, "N.m", "crank torque of the motor on the hip belt, acting on the crank (the reaction acts on the torso), counter-clockwise positive; start value: the holding torque of the default posture"),
    Var::real("tau_stab", Names::One, 1, Kind::Input, "N.m", "stability torque on the torso about its planar joint (from the ground), counter-clockwise positive; start value: the holding torque of the default posture"),
    Var::real("x_hip", Names::One, 1, Kind::state(None), "m", "hip axis x (forward), m; with y_hip and theta_torso the planar joint of the torso (state)").nominal(1.0),
    Var::real("y_hip", Names::One, 1, approx_state(), "m", "hip axis height above the floor (state)").nominal(1.0),
    Var::real("theta_torso", Names::One, 1, Kind::state(None), "rad", "torso pitch from the upward vertical, counter-clockwise positive (positive leans back) (state)").nominal(1.0),
    Var::real("theta_thigh", Names::One, 1, approx_state(), "rad", "thigh direction (hip to knee) from the downward vertical, counter-clockwise positive (positive swings the thigh forward) (state)").nominal(1.0),
    Var::real("phi_crank", Names::One, 1, Kind::state(None), "rad", "crank angle relative to the thigh (four-bar input), counter-clockwise from the hip-to-knee direction (state)").nominal(1.0),
    Var::real("vx_hip", Names::One, 1, Kind::state(Some("x_hip")), "m/s", "time derivative of x_hip (state)").nominal(1.0),
    Var::real("vy_hip", Names::One, 1, Kind::state(Some("y_hip")), "m/s", "time derivative of y_hip (state)").nominal(1.0),
    Var::real("w_torso", Names::One, 1, Kind::state(Some("theta_torso")), "rad/s", "time derivative of theta_torso (state)").nominal(1.0),
    Var::real("w_thigh", Names::One, 1, Kind::state(Some("theta_thigh")), "rad/s", "time derivative of theta_thigh (state)").nominal(1.0),
    Var::real("dphi_crank", Names::One, 1, Kind::state(Some("phi_crank")), "rad/s", "time derivative of phi_crank (state)").nominal(1.0),
    Var::real("ax_hip", Names::One, 1, acceleration("vx_hip"), "m/s2", "time derivative of vx_hip"),
    Var::real("ay_hip", Names::One, 1, acceleration("vy_hip"), "m/s2", "time derivative of vy_hip"),
    Var::real("dw_torso", Names::One, 1, acceleration("w_torso"), "rad/s2", "time derivative of w_torso"),
    Var::real("dw_thigh", Names::One, 1, acceleration("w_thigh"), "rad/s2", "time derivative of w_thigh"),
    Var::real("ddphi_crank", Names::One, 1, acceleration("dphi_crank"), "rad/s2", "time derivative of dphi_crank"),
    Var::real("w_crank", Names::One, 1, Kind::output(STATES), "rad/s", "absolute angular velocity of the crank, counter-clockwise positive (the seed's measure 1, fed to the crank PI)"),
    Var::real("w_shank", Names::One, 1, Kind::output(STATES), "rad/s", "absolute angular velocity of the shank (the seed's measure 2)"),
    Var::real("knee_angle", Names::One, 1, Kind::output(POSITIONS), "rad", "knee flexion (0 straight, positive flexed)"),
    Var::real("hip_angle", Names::One, 1, Kind::output(POSITIONS), "rad", "hip flexion theta_thigh - theta_torso (positive: thigh forward of the torso)"),
    Var::real("theta_crank", Names::One, 1, Kind::output(POSITIONS), "rad", "absolute crank direction from the downward vertical, counter-clockwise positive (theta_thigh + phi_crank)"),
    Var::real("transmission_angle", Names::One, 1, Kind::output(POSITIONS), "rad", "angle between coupler and rocker (toggle at 0 and 180 deg)"),
    Var::real("velocity_ratio", Names::One, 1, Kind::output(POSITIONS), "1", "closure Jacobian d psi / d phi: rocker angular velocity over crank angular velocity, both relative to the thigh"),
    Var::real("tau_crank_reaction", Names::One, 1, Kind::output(&["tau_crank"]), "N.m", "reaction torque of the crank motor on the hip belt (torso): -tau_crank"),
    Var::real("tau_hip_reaction", Names::One, 1, Kind::output(HIP_DEPS), "N.m", "torque the exoskeleton exerts on the torso about the hip axis: crank motor reaction plus balance spring moment"),
    Var::real("Fn_heel", Names::One, 1, Kind::output(STATES), "N", "normal contact force at the heel, upward"),
    Var::real("Ft_heel", Names::One, 1, Kind::output(STATES), "N", "friction force at the heel, along +x"),
    Var::real("Fn_toe", Names::One, 1, Kind::output(STATES), "N", "normal contact force at the toe, upward"),
    Var::real("Ft_toe", Names::One, 1, Kind::output(STATES), "N", "friction force at the toe, along +x"),
    Var::real("Fn_contra", Names::One, 1, Kind::output(STATES), "N", "normal contact force at the contralateral foot, upward"),
    Var::real("Ft_contra", Names::One, 1, Kind::output(STATES), "N", "friction force at the contralateral foot, along +x"),
    Var::real("Fn_foot", Names::One, 1, Kind::output(STATES), "N", "total normal force on the exoskeleton foot (heel + toe)"),
    Var::real("Ft_foot", Names::One, 1, Kind::output(STATES), "N", "total friction force on the exoskeleton foot (heel + toe)"),
    Var::real("E_kin", Names::One, 1, Kind::output(STATES), "J", "kinetic energy"),
    Var::real("E_pot", Names::One, 1, Kind::output(POSITIONS), "J", "potential energy: gravity (y = 0 at the floor), balance spring, contact springs"),
    Var::real("E_total", Names::One, 1, Kind::output(STATES), "J", "E_kin + E_pot"),
    // The works are integrated states, with P_in and P_diss (at the end) their derivatives.
    Var::real("W_in", Names::One, 1, Kind::state(None), "J", "work done by tau_crank and tau_stab since the start").nominal(10.0),
    Var::real("W_diss", Names::One, 1, Kind::state(None), "J", "energy dissipated by joint damping, contact damping and friction since the start").nominal(10.0),
    Var::real("k_spring_used", Names::One, 1, Kind::output(&[]), "N/m", "balance spring stiffness in use"),
    Var::real("tau_crank_static", Names::One, 1, Kind::output(&[]), "N.m", "crank torque holding the start posture (init_equilibrium; 0 otherwise)"),
    Var::real("tau_stab_static", Names::One, 1, Kind::output(&[]), "N.m", "stability torque holding the start posture (init_equilibrium; 0 otherwise)"),
    Var::real("knee_x", Names::One, 1, Kind::output(POSITIONS), "m", "x of the knee axis (rocker pivot O4)"),
    Var::real("knee_y", Names::One, 1, Kind::output(POSITIONS), "m", "y of the knee axis (rocker pivot O4)"),
    Var::real("ankle_x", Names::One, 1, Kind::output(POSITIONS), "m", "x of the ankle"),
    Var::real("ankle_y", Names::One, 1, Kind::output(POSITIONS), "m", "y of the ankle"),
    Var::real("heel_x", Names::One, 1, Kind::output(POSITIONS), "m", "x of the heel contact point"),
    Var::real("heel_y", Names::One, 1, Kind::output(POSITIONS), "m", "y of the heel contact point"),
    Var::real("toe_x", Names::One, 1, Kind::output(POSITIONS), "m", "x of the toe contact point"),
    Var::real("toe_y", Names::One, 1, Kind::output(POSITIONS), "m", "y of the toe contact point"),
    Var::real("crank_x", Names::One, 1, Kind::output(POSITIONS), "m", "x of the crank tip A (crank-coupler joint)"),
    Var::real("crank_y", Names::One, 1, Kind::output(POSITIONS), "m", "y of the crank tip A (crank-coupler joint)"),
    Var::real("rocker_x", Names::One, 1, Kind::output(POSITIONS), "m", "x of the rocker tip B (coupler-rocker joint)"),
    Var::real("rocker_y", Names::One, 1, Kind::output(POSITIONS), "m", "y of the rocker tip B (coupler-rocker joint)"),
    Var::real("shoulder_x", Names::One, 1, Kind::output(POSITIONS), "m", "x of the shoulder (top of the torso)"),
    Var::real("shoulder_y", Names::One, 1, Kind::output(POSITIONS), "m", "y of the shoulder (top of the torso)"),
    Var::real("contra_x", Names::One, 1, Kind::output(POSITIONS), "m", "x of the contralateral foot contact point"),
    Var::real("contra_y", Names::One, 1, Kind::output(POSITIONS), "m", "y of the contralateral foot contact point"),
    Var::real("spring_torso_x", Names::One, 1, Kind::output(POSITIONS), "m", "x of the balance spring anchor on the hip belt"),
    Var::real("spring_torso_y", Names::One, 1, Kind::output(POSITIONS), "m", "y of the balance spring anchor on the hip belt"),
    Var::real("spring_thigh_x", Names::One, 1, Kind::output(POSITIONS), "m", "x of the balance spring anchor on the thigh"),
    Var::real("spring_thigh_y", Names::One, 1, Kind::output(POSITIONS), "m", "y of the balance spring anchor on the thigh"),
    Var::real("P_in", Names::One, 1, Kind::Output { derivative_of: Some("W_in"), depends_on: STATES_INPUTS }, "W", "power of tau_crank and tau_stab and of the prescribed extension of the contralateral leg; the derivative of W_in"),
    Var::real("P_diss", Names::One, 1, Kind::Output { derivative_of: Some("W_diss"), depends_on: STATES }, "W", "power dissipated by joint damping, contact damping and friction; the derivative of W_diss"),
    // The effort (docs/MODEL.md §2): the human's torque is tau_stab (the person holding the torso
    // upright over the healthy leg), the exoskeleton's motor torque tau_crank. The six integrals
    // are states, the six rates after them their derivatives.
    Var::real("P_human", Names::One, 1, Kind::output(&["tau_stab", "w_torso"]), "W", "power of the human's torque: tau_stab w_torso"),
    Var::real("P_motor", Names::One, 1, Kind::output(MOTOR_POWER), "W", "power of the crank motor: tau_crank (crank angular velocity - torso angular velocity)"),
    Var::real("tau_spring", Names::One, 1, Kind::output(&["theta_torso", "theta_thigh"]), "N.m", "moment of the balance spring on the thigh about the hip, counter-clockwise positive (its reaction acts on the torso)"),
    Var::real("P_spring", Names::One, 1, Kind::output(&["theta_torso", "theta_thigh", "w_torso", "w_thigh"]), "W", "power of the balance spring: tau_spring (w_thigh - w_torso), positive while it returns energy"),
    Var::real("W_human_pos", Names::One, 1, Kind::state(None), "J", "positive work of tau_stab since the start: the integral of max(P_human, 0)").nominal(10.0),
    Var::real("W_human_neg", Names::One, 1, Kind::state(None), "J", "negative work of tau_stab since the start, counted positive: the integral of max(-P_human, 0)").nominal(10.0),
    Var::real("J_tau2", Names::One, 1, Kind::state(None), "N2.m2.s", "integral of tau_stab^2 since the start").nominal(1000.0),
    Var::real("W_motor_pos", Names::One, 1, Kind::state(None), "J", "positive work of the crank motor since the start: the integral of max(P_motor, 0)").nominal(10.0),
    Var::real("W_motor_neg", Names::One, 1, Kind::state(None), "J", "negative work of the crank motor since the start, counted positive: the integral of max(-P_motor, 0)").nominal(10.0),
    Var::real("J_motor2", Names::One, 1, Kind::state(None), "N2.m2.s", "integral of tau_crank^2 since the start").nominal(1000.0),
    Var::real("P_human_pos", Names::One, 1, Kind::Output { derivative_of: Some("W_human_pos"), depends_on: &["tau_stab", "w_torso"] }, "W", "max(P_human, 0); the derivative of W_human_pos"),
    Var::real("P_human_neg", Names::One, 1, Kind::Output { derivative_of: Some("W_human_neg"), depends_on: &["tau_stab", "w_torso"] }, "W", "max(-P_human, 0); the derivative of W_human_neg"),
    Var::real("tau_sq", Names::One, 1, Kind::Output { derivative_of: Some("J_tau2"), depends_on: &["tau_stab"] }, "N2.m2", "tau_stab^2; the derivative of J_tau2"),
    Var::real("P_motor_pos", Names::One, 1, Kind::Output { derivative_of: Some("W_motor_pos"), depends_on: MOTOR_POWER }, "W", "max(P_motor, 0); the derivative of W_motor_pos"),
    Var::real("P_motor_neg", Names::One, 1, Kind::Output { derivative_of: Some("W_motor_neg"), depends_on: MOTOR_POWER }, "W", "max(-P_motor, 0); the derivative of W_motor_neg"),
    Var::real("tau_motor_sq", Names::One, 1, Kind::Output { derivative_of: Some("J_motor2"), depends_on: &["tau_crank"] }, "N2.m2", "tau_crank^2; the derivative of J_motor2"),
];

/// The variable table of KneeExo4Bar, from [`PARAMETERS`], the solver settings and
/// [`VARIABLES`]. `variables[i].vr == i`; the value references equal the constants of [`vr`].
pub fn variables() -> Vec<Variable> {
    let p = Params::default();
    let model = KneeExo4Bar::new(p).expect("default parameters are valid");
    let (q_stand, tau_c, tau_s) = default_standing(&model).expect("default posture solves");
    let position = |name: &str| POSITIONS.iter().position(|n| *n == name);
    TableBuilder::model_table(&PARAMETERS, &p, &VARIABLES, &|name, _| match name {
        "tau_crank" => Some(tau_c),
        "tau_stab" => Some(tau_s),
        _ => position(name).map(|k| q_stand[k]),
    })
}

/// Static description of KneeExo4Bar.
pub fn info() -> ModelInfo {
    ModelInfo {
        name: <KneeExo4Bar as Model<NX, NU>>::NAME,
        description: "Planar knee exoskeleton of seed 001: a hip-belt motor drives the knee through a Grashof crank-rocker four-bar (exact closure), thigh gravity-balance spring, torso on a planar joint with a stability torque, foot-floor contact with stiction friction (5 DOF)",
        documentation: DOC,
        variables: variables(),
        experiment: Experiment {
            start: 0.0,
            stop: SEED_DURATION,
            step: 1e-3,
            tolerance: 1e-6,
        },
        example: None,
        event_indicators: <KneeExo4Bar as Model<NX, NU>>::EVENT_INDICATORS,
    }
}

const DOC: &str = "The knee exoskeleton of seed 001 (ADAMS-Simulink co-simulation) for a 75 kg user. Planar, \
x forward, y up, gravity along -y, floor at y = 0, angles counter-clockwise positive. Generalized coordinates: \
the hip position (x_hip, y_hip) and the torso pitch theta_torso (the torso's planar joint), the thigh angle \
theta_thigh from the downward vertical, and the crank angle phi_crank relative to the thigh. The crank turns \
about the hip axis, driven by tau_crank from a motor on the hip belt; the coupler drives the rocker, which is \
fixed to the shank at the knee, so the knee flexion follows from the exact four-bar closure. A zero-free-length \
spring from the hip belt to the thigh balances the thigh (k = f m g s / (a r)). The locked foot (heel and toe) \
and the contralateral foot (a point of the torso body, the other leg being lumped into the torso as in the \
seed's Table 2) touch the floor with Adams' IMPACT force and stiction friction (0.6 / 0.5). The start values \
are the user standing on the exoskeleton leg with the knee flexed 5 degrees, the inputs at the torques that \
hold this posture. See docs/KNEE_EXO4BAR.md.";

/// A KneeExo4Bar simulation behind the neutral [`Simulation`] interface: the generic driver.
pub type KneeExo4BarSim = Driver<KneeExo4Bar, NX, NU>;

/// Where the integrated states are in the value array.
const LAYOUT: StateLayout = StateLayout {
    first: vr::Q as usize,
    integrals: &[
        vr::W_IN as usize,
        vr::W_DISS as usize,
        vr::EFFORT as usize,
        vr::EFFORT as usize + 1,
        vr::EFFORT as usize + 2,
        vr::EFFORT as usize + 3,
        vr::EFFORT as usize + 4,
        vr::EFFORT as usize + 5,
    ],
};

/// The state vector from a value array.
pub fn state_from_values(values: &[f64]) -> State {
    LAYOUT.read(values)
}

/// The power of the human's torque, tau_stab · θ̇_torso (W).
fn human_power(qd: &Coords, u: &[f64; NU]) -> f64 {
    u[1] * qd[QT]
}

/// The power of the crank motor, tau_crank · (ω_crank − ω_torso) with ω_crank = θ̇_thigh + φ̇_crank
/// (W): its generalized force is tau_crank (0, 0, −1, 1, 1).
fn motor_power(qd: &Coords, u: &[f64; NU]) -> f64 {
    u[0] * (qd[QB] + qd[QP] - qd[QT])
}

/// The effort rates, the derivatives of (W_human_pos, W_human_neg, J_tau2, W_motor_pos,
/// W_motor_neg, J_motor2): the positive and negative parts of each power and each torque squared.
fn effort_rates(qd: &Coords, u: &[f64; NU]) -> [f64; 6] {
    let (h, m) = (human_power(qd, u), motor_power(qd, u));
    [
        h.max(0.0),
        (-h).max(0.0),
        u[1] * u[1],
        m.max(0.0),
        (-m).max(0.0),
        u[0] * u[0],
    ]
}

fn split(x: &State) -> (Coords, Coords) {
    (
        x.fixed_rows::<NQ>(0).into_owned(),
        x.fixed_rows::<NQ>(NQ).into_owned(),
    )
}

impl Model<NX, NU> for KneeExo4Bar {
    /// The position part of the last evaluation: the Kutta–Nyström pair's first stage is at the
    /// position of the previous step's last one.
    type Cache = RhsCache;

    const NAME: &'static str = "KneeExo4Bar";

    const LAYOUT: Layout<NU> = Layout {
        states: LAYOUT,
        inputs: [vr::TAU_CRANK as usize, vr::TAU_STAB as usize],
        solver: vr::SOLVERS,
    };
    const NOMINALS: [f64; NX] = crate::declare::state_nominals(&PARAMETERS, &VARIABLES, LAYOUT);
    const QUADRATURES: usize = 6;
    const POSITIONS: usize = NQ;
    const AUTO: AutoSolver = AutoSolver::Method(&KN32);
    const EVENT_INDICATORS: usize = 6;

    fn info() -> ModelInfo {
        info()
    }

    /// The switches of the contact law ([`KneeExo4Bar::contact_switches`]).
    fn event_indicators(
        &self,
        t: f64,
        x: &State,
        _u: &[f64; NU],
        z: &mut [f64],
    ) -> Result<(), ModelError> {
        let (q, qd) = split(x);
        z.copy_from_slice(&self.contact_switches(&q, &qd, t)?);
        Ok(())
    }

    /// The corners of the contralateral leg's extension (its STEP functions start and end, where
    /// the rate of the extension has a kink): shift_time, shift_time + shift_duration,
    /// return_time and return_time + shift_duration, when the leg extends at all.
    fn next_time_event(&self, t: f64) -> Option<f64> {
        let p = self.params();
        if p.contra_extension == 0.0 {
            return None;
        }
        let d = p.shift_duration;
        [
            p.shift_time,
            p.shift_time + d,
            p.return_time,
            p.return_time + d,
        ]
        .into_iter()
        .filter(|&c| c > t)
        .reduce(f64::min)
    }

    fn from_parameters(values: &[f64]) -> Result<Self, ModelError> {
        KneeExo4Bar::new(params_from_values(values))
    }

    fn start(&self, values: &mut [f64], t0: f64) -> Result<(), ModelError> {
        let x0 = state_from_values(values);
        if x0.iter().take(2 * NQ).any(|v| !v.is_finite()) {
            return Err(ModelError::NonFinite {
                what: "start values of the states",
            });
        }
        values[vr::TAU_CRANK_STATIC as usize] = 0.0;
        values[vr::TAU_STAB_STATIC as usize] = 0.0;
        if values[vr::INIT_EQUILIBRIUM as usize] != 0.0 {
            let (q, _) = split(&x0);
            let (qe, tc, ts) = self.static_equilibrium(&q, t0)?;
            for i in 0..NQ {
                values[vr::Q as usize + i] = qe[i];
            }
            values[vr::TAU_CRANK_STATIC as usize] = tc;
            values[vr::TAU_STAB_STATIC as usize] = ts;
        }
        Ok(())
    }

    fn rhs(
        &self,
        cache: &mut RhsCache,
        t: f64,
        x: &State,
        u: &[f64; NU],
        dx: &mut State,
    ) -> Result<(), ModelError> {
        let (q, qd) = split(x);
        let ev = self.accelerations_cached(cache, &q, &qd, t, u[0], u[1])?;
        dx.fixed_rows_mut::<NQ>(0).copy_from(&qd);
        dx.fixed_rows_mut::<NQ>(NQ).copy_from(&ev.qdd);
        dx[2 * NQ] = ev.p_in;
        dx[2 * NQ + 1] = ev.p_diss;
        let rates = effort_rates(&qd, u);
        dx.fixed_rows_mut::<6>(2 * NQ + 2).copy_from_slice(&rates);
        Ok(())
    }

    fn outputs(
        &self,
        _cache: &mut RhsCache,
        t: f64,
        x: &State,
        u: &[f64; NU],
        values: &mut [f64],
    ) -> Result<(), ModelError> {
        let (q, qd) = split(x);
        let ev = self.evaluate(&q, &qd, t, u[0], u[1])?;
        let set = |values: &mut [f64], k: u32, val: f64| values[k as usize] = val;
        for i in 0..NQ {
            set(values, vr::QDD + i as u32, ev.qdd[i]);
        }
        set(values, vr::W_CRANK, ev.w_crank);
        set(values, vr::W_SHANK, ev.w_shank);
        set(values, vr::KNEE, ev.knee);
        set(values, vr::HIP, ev.hip);
        set(values, vr::THETA_CRANK, q[dynamics::QB] + q[dynamics::QP]);
        set(values, vr::TRANSMISSION, ev.closure.transmission_angle());
        set(values, vr::RATIO, ev.closure.dpsi);
        set(values, vr::TAU_CRANK_REACTION, -u[0]);
        // On the torso: the motor's reaction and the spring's moment (−∂V/∂θ_torso).
        set(values, vr::TAU_HIP_REACTION, -u[0] - ev.spring_torque);
        let f = [
            ev.heel.normal,
            ev.heel.tangential,
            ev.toe.normal,
            ev.toe.tangential,
            ev.contra.normal,
            ev.contra.tangential,
            ev.heel.normal + ev.toe.normal,
            ev.heel.tangential + ev.toe.tangential,
        ];
        for (i, fi) in f.iter().enumerate() {
            set(values, vr::FN_HEEL + i as u32, *fi);
        }
        set(values, vr::E_KIN, ev.e_kin);
        set(values, vr::E_POT, ev.e_pot);
        set(values, vr::E_TOTAL, ev.e_kin + ev.e_pot);
        set(values, vr::P_IN, ev.p_in);
        set(values, vr::P_DISS, ev.p_diss);
        let (p_human, p_motor) = (human_power(&qd, u), motor_power(&qd, u));
        set(values, vr::P_HUMAN, p_human);
        set(values, vr::P_HUMAN + 1, p_motor);
        set(values, vr::P_HUMAN + 2, ev.spring_torque);
        set(
            values,
            vr::P_HUMAN + 3,
            ev.spring_torque * (qd[QB] - qd[QT]),
        );
        for (i, r) in effort_rates(&qd, u).iter().enumerate() {
            set(values, vr::EFFORT_RATES + i as u32, *r);
        }
        set(values, vr::K_SPRING_USED, self.k_spring());
        let pts = self.points(&q, t);
        let list = [
            pts.knee,
            pts.ankle,
            pts.heel,
            pts.toe,
            pts.crank,
            pts.rocker,
            pts.shoulder,
            pts.contra,
            pts.spring_torso,
            pts.spring_thigh,
        ];
        for (i, pt) in list.iter().enumerate() {
            set(values, vr::POINTS + 2 * i as u32, pt.x);
            set(values, vr::POINTS + 2 * i as u32 + 1, pt.y);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_absolute_tolerance_follows_the_importer_tolerance() {
        let values = ModelInfo::start_values(&info());
        let (_, default) = KneeExo4BarSim::settings(&values, None);
        assert_eq!((default.rtol, default.atol), (1e-6, 1e-6));
        let (_, tight) = KneeExo4BarSim::settings(&values, Some(1e-10));
        assert_eq!((tight.rtol, tight.atol), (1e-10, 1e-10));
    }

    #[test]
    fn the_effort_outputs_are_the_hand_values_and_standing_still_costs_tau_squared_times_time() {
        use crate::sim::Simulation;
        let mut values = ModelInfo::start_values(&info());
        let mut sim = KneeExo4BarSim::new();
        sim.initialize(&mut values, 0.0, None).unwrap();
        let (tc, ts) = (
            values[vr::TAU_CRANK as usize],
            values[vr::TAU_STAB as usize],
        );
        assert!(
            tc.abs() > 0.1 && ts.abs() > 0.1,
            "standing needs both torques"
        );
        // At a moving state, by hand.
        let mut moving = values.clone();
        let (wt, wb, wp) = (0.3, -1.2, 2.5);
        moving[vr::QD as usize + QT] = wt;
        moving[vr::QD as usize + QB] = wb;
        moving[vr::QD as usize + QP] = wp;
        sim.compute_outputs(&mut moving).unwrap();
        let (ph, pm) = (ts * wt, tc * (wb + wp - wt));
        assert_eq!(moving[vr::P_HUMAN as usize], ph);
        assert_eq!(moving[vr::P_HUMAN as usize + 1], pm);
        let spring = moving[vr::P_HUMAN as usize + 2];
        assert!(spring.abs() > 0.1, "the balancer holds a moment");
        assert_eq!(moving[vr::P_HUMAN as usize + 3], spring * (wb - wt));
        let rates = [
            ph.max(0.0),
            (-ph).max(0.0),
            ts * ts,
            pm.max(0.0),
            (-pm).max(0.0),
            tc * tc,
        ];
        let mut dx = vec![f64::NAN; values.len()];
        sim.derivatives(&moving, &mut dx).unwrap();
        for i in 0..6 {
            assert_eq!(moving[vr::EFFORT_RATES as usize + i], rates[i], "rate {i}");
            assert_eq!(dx[vr::EFFORT as usize + i], rates[i], "derivative {i}");
        }
        // Standing still under the holding torques for 0.2 s.
        let derivs = vec![0.0; values.len()];
        for k in 1..=200 {
            sim.do_step(&mut values, k as f64 * 1e-3, &derivs).unwrap();
        }
        let e = |i: usize| values[vr::EFFORT as usize + i];
        assert!(
            (e(2) - ts * ts * 0.2).abs() <= 1e-12 * ts * ts,
            "J_tau2 {}",
            e(2)
        );
        assert!(
            (e(5) - tc * tc * 0.2).abs() <= 1e-12 * tc * tc,
            "J_motor2 {}",
            e(5)
        );
        // Standing settles by micrometres (the start is an equilibrium to the solver's
        // tolerance, the contacts are stiff): a few µJ, against the 0.1 J the torques would do
        // turning their joints by 10 mrad.
        for i in [0, 1, 3, 4] {
            assert!(e(i) < 1e-5, "no work standing still: {} {}", i, e(i));
        }
    }

    #[test]
    fn parameter_table_round_trips_and_names_match_the_constants() {
        let p = Params::default();
        let v = param_values(&p);
        assert_eq!(params_from_values(&v), p);
        assert_eq!(PARAMETERS[vr::BRANCH as usize].name, "branch");
        assert_eq!(PARAMETERS[vr::SPRING_AUTO as usize].name, "spring_auto");
        let vars = variables();
        assert_eq!(vars.len(), vr::COUNT as usize);
        for (i, var) in vars.iter().enumerate() {
            assert_eq!(var.vr as usize, i);
        }
        let by = |n: &str| vars.iter().find(|x| x.name == n).unwrap().vr;
        assert_eq!(by("solver_rtol"), vr::SOLVER_RTOL);
        assert_eq!(by("tau_crank"), vr::TAU_CRANK);
        assert_eq!(by("x_hip"), vr::Q);
        assert_eq!(by("vx_hip"), vr::QD);
        assert_eq!(by("ax_hip"), vr::QDD);
        assert_eq!(by("w_crank"), vr::W_CRANK);
        assert_eq!(by("Fn_heel"), vr::FN_HEEL);
        assert_eq!(by("E_kin"), vr::E_KIN);
        assert_eq!(by("W_diss"), vr::W_DISS);
        assert_eq!(by("tau_stab_static"), vr::TAU_STAB_STATIC);
        assert_eq!(by("knee_x"), vr::POINTS);
        // Perturbing one value changes exactly the field it names.
        for k in 0..PARAMETERS.len() {
            let mut w = v;
            if k == vr::SPRING_AUTO as usize {
                w[k] = 0.0;
            } else {
                w[k] += 0.125;
            }
            assert_ne!(params_from_values(&w), p, "{}", PARAMETERS[k].name);
        }
    }
}
