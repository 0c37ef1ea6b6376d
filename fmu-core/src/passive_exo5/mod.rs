//! PassiveExo5: the planar passive exoskeleton of seed 000, five variable-length links (10 DOF),
//! torsion springs in the hinges and compression springs in the links (docs/MODEL.md §1).
//!
//! [`dynamics`] holds the equations of motion; this module adds the variable table of the FMU
//! interface and the [`Simulation`] that integrates them.
//!
//! # Decisions where docs/MODEL.md is silent
//! - The integrated state is `x = (φ, ξ, φ̇, ξ̇, W_in, W_diss)` (22 values): the two works are
//!   integrated with the motion, so `E_total(t) − E_total(0) = W_in − W_diss` holds to the
//!   integrator's tolerance.
//! - Solver settings are parameters: `solver` (0 auto, 1 Dormand–Prince 5(4), 2 Bogacki–Shampine
//!   3(2), 3 fixed-step RK4 with step `solver_max_step`, 4 Runge–Kutta–Nyström 3(2), 5
//!   Kutta–Nyström 3(2)), `solver_rtol`, `solver_atol`, `solver_max_step`, `solver_max_steps`
//!   (per communication step). A tolerance given to fmi2SetupExperiment replaces `solver_rtol`.
//!   "auto" picks, while it runs, whichever of the Kutta–Nyström 3(2) pair ([`KN32`]) and
//!   Dormand–Prince 5(4) costs fewer evaluations at new coordinates (the costly ones) per
//!   simulated second ([`AutoPolicy`]): the 3(2) pair when the communication step, not the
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
//!   costs two position evaluations, one velocity update and three solves. [`RKN32`] (stages 2 and
//!   3 at one position, FSAL) costs the same within one call, and at each communication step
//!   (new inputs) a further update for them and a fourth solve; Bogacki–Shampine three position
//!   evaluations. On the
//!   reference phase at 1 ms steps [`KN32`] is also the most accurate of the three (1.2e-7 rad
//!   against 4.0e-7 and 5.7e-7 rad). Evaluations are still counted one each in the statistics;
//!   the auto policy counts only those at new coordinates, which leaves out the velocity and
//!   input updates (a fifth to two fifths of a full evaluation each) and the stepper's own work,
//!   so it leans a little towards Kutta–Nyström 3(2); at the FMU's default atol (1e-8) the two
//!   cost about the same (within 3 % in wall time), and auto runs either.
//! - `init_equilibrium` (off by default): when on, the link springs start in static equilibrium
//!   for the start angles; the ξ start values are then only the first guess of the solve.
//! - Input derivatives (fmi2SetRealInputDerivatives) extrapolate the inputs linearly over the next
//!   communication step only; the next step does not reuse them.
//! - E_pot takes gravity with y = 0 at the stance ankle and the springs at their rest values.

pub mod dynamics;
pub mod reference;
mod trig;

use std::f64::consts::PI;

use nalgebra::SVector;

pub use dynamics::{Coords, Params, PassiveExo5, Points, Terms, Workspace, NL, NQ};

use crate::error::{IntegratorError, ModelError};
use crate::ode::{
    AdaptiveSettings, AdaptiveStepper, Integrator, OdeSystem, Stats, Stepper, DOPRI5, KN32,
};
use crate::sim::{
    Example, Experiment, InputSignal, ModelInfo, Role, Simulation, StateInit, StateLayout,
    TableBuilder, VarType, Variable,
};

/// Duration of the single-support phase the model describes (seed 000: half the walking period),
/// in s: the default experiment's stop time. The dynamics do not depend on it.
pub const PHASE_DURATION: f64 = 0.36;

/// Size of the integrated state (φ, ξ, φ̇, ξ̇, W_in, W_diss).
pub const NX: usize = 22;
/// The integrated state.
pub type State = SVector<f64, NX>;

/// Value references of the variable table (position in ModelVariables minus one).
pub mod vr {
    /// g (m/s2).
    pub const G: u32 = 0;
    /// mass_factor (1).
    pub const MASS_FACTOR: u32 = 1;
    /// m[1..5] (kg).
    pub const M: u32 = 2;
    /// l_part[1..5] (m).
    pub const L_PART: u32 = M + 5;
    /// I_part[1..5] (kg.m2).
    pub const I_PART: u32 = L_PART + 5;
    /// xi_rest[1..5] (m).
    pub const XI_REST: u32 = I_PART + 5;
    /// k_link[1..5] (N/m).
    pub const K_LINK: u32 = XI_REST + 5;
    /// b_link[1..5] (N.s/m).
    pub const B_LINK: u32 = K_LINK + 5;
    /// c_hinge[1..5] (N.m/rad).
    pub const C_HINGE: u32 = B_LINK + 5;
    /// phi_rest[1..5] (rad).
    pub const PHI_REST: u32 = C_HINGE + 5;
    /// d_hinge[1..5] (N.m.s/rad).
    pub const D_HINGE: u32 = PHI_REST + 5;
    /// solver_rtol (1).
    pub const SOLVER_RTOL: u32 = D_HINGE + 5;
    /// solver_atol.
    pub const SOLVER_ATOL: u32 = SOLVER_RTOL + 1;
    /// solver_max_step (s).
    pub const SOLVER_MAX_STEP: u32 = SOLVER_ATOL + 1;
    /// solver (Integer).
    pub const SOLVER: u32 = SOLVER_MAX_STEP + 1;
    /// solver_max_steps (Integer).
    pub const SOLVER_MAX_STEPS: u32 = SOLVER + 1;
    /// init_equilibrium (Boolean).
    pub const INIT_EQUILIBRIUM: u32 = SOLVER_MAX_STEPS + 1;
    /// tau[1..5] (N.m), inputs.
    pub const TAU: u32 = INIT_EQUILIBRIUM + 1;
    /// F[1..5] (N), inputs.
    pub const F: u32 = TAU + 5;
    /// phi[1..5] (rad), states.
    pub const PHI: u32 = F + 5;
    /// xi[1..5] (m), states.
    pub const XI: u32 = PHI + 5;
    /// dphi[1..5] (rad/s), states.
    pub const DPHI: u32 = XI + 5;
    /// dxi[1..5] (m/s), states.
    pub const DXI: u32 = DPHI + 5;
    /// ddphi[1..5] (rad/s2), outputs.
    pub const DDPHI: u32 = DXI + 5;
    /// ddxi[1..5] (m/s2), outputs.
    pub const DDXI: u32 = DDPHI + 5;
    /// E_kin (J).
    pub const E_KIN: u32 = DDXI + 5;
    /// E_pot (J).
    pub const E_POT: u32 = E_KIN + 1;
    /// E_total (J).
    pub const E_TOTAL: u32 = E_POT + 1;
    /// W_in (J).
    pub const W_IN: u32 = E_TOTAL + 1;
    /// W_diss (J).
    pub const W_DISS: u32 = W_IN + 1;
    /// A_x[1..6] (m).
    pub const A_X: u32 = W_DISS + 1;
    /// A_y[1..6] (m).
    pub const A_Y: u32 = A_X + 6;
    /// B_x[1..5] (m).
    pub const B_X: u32 = A_Y + 6;
    /// B_y[1..5] (m).
    pub const B_Y: u32 = B_X + 5;
    /// C_x[1..5] (m).
    pub const C_X: u32 = B_Y + 5;
    /// C_y[1..5] (m).
    pub const C_Y: u32 = C_X + 5;
    /// Number of variables.
    pub const COUNT: u32 = C_Y + 5;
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

/// The variable table of PassiveExo5. `variables[i].vr == i`; the value references equal the
/// constants of [`vr`].
pub fn variables() -> Vec<Variable> {
    let p = Params::default();
    let mut table = TableBuilder::with_capacity(vr::COUNT as usize);
    let param = |p: &mut TableBuilder,
                 name: &str,
                 unit: &'static str,
                 vals: &[f64; NL],
                 min: Option<f64>,
                 what: &str| {
        for i in 0..NL {
            p.push(
                format!("{name}[{}]", i + 1),
                VarType::Real,
                Role::Parameter,
                unit,
                vals[i],
                min,
                format!("{what}, link {} ({})", i + 1, LINK_NAMES[i]),
            );
        }
    };
    table.push(
        "g".into(),
        VarType::Real,
        Role::Parameter,
        "m/s2",
        p.g,
        Some(0.0),
        "gravitational acceleration, along -y".into(),
    );
    table.push(
        "mass_factor".into(),
        VarType::Real,
        Role::Parameter,
        "1",
        p.mass_factor,
        Some(0.0),
        "factor on the human link masses and inertias (1.5: the exoskeleton adds 50 %)".into(),
    );
    param(
        &mut table,
        "m",
        "kg",
        &p.m,
        Some(0.0),
        "human link mass before mass_factor, split evenly over the two rigid parts",
    );
    param(
        &mut table,
        "l_part",
        "m",
        &p.l_part,
        Some(0.0),
        "length of each of the two rigid parts (l_i1 = l_i2)",
    );
    param(
        &mut table,
        "I_part",
        "kg.m2",
        &p.i_part,
        Some(0.0),
        "inertia of one rigid part about its end, before mass_factor",
    );
    param(
        &mut table,
        "xi_rest",
        "m",
        &p.xi_rest,
        Some(0.0),
        "free length of the link compression spring",
    );
    param(
        &mut table,
        "k_link",
        "N/m",
        &p.k_link,
        Some(0.0),
        "link compression spring stiffness",
    );
    param(
        &mut table,
        "b_link",
        "N.s/m",
        &p.b_link,
        Some(0.0),
        "link viscous damping",
    );
    for i in 0..NL {
        table.push(
            format!("c_hinge[{}]", i + 1),
            VarType::Real,
            Role::Parameter,
            "N.m/rad",
            p.c_hinge[i],
            Some(0.0),
            format!(
                "torsion spring stiffness, hinge {}: {}",
                i + 1,
                HINGE_NAMES[i]
            ),
        );
    }
    for i in 0..NL {
        table.push(
            format!("phi_rest[{}]", i + 1),
            VarType::Real,
            Role::Parameter,
            "rad",
            p.phi_rest[i],
            None,
            format!(
                "torsion spring rest angle, hinge {}: {}",
                i + 1,
                HINGE_NAMES[i]
            ),
        );
    }
    for i in 0..NL {
        table.push(
            format!("d_hinge[{}]", i + 1),
            VarType::Real,
            Role::Parameter,
            "N.m.s/rad",
            p.d_hinge[i],
            Some(0.0),
            format!("viscous damping, hinge {}: {}", i + 1, HINGE_NAMES[i]),
        );
    }
    table.push("solver_rtol".into(), VarType::Real, Role::Parameter, "1", 1e-6, Some(0.0), "relative tolerance of the adaptive integrator (replaced by the fmi2SetupExperiment tolerance when the importer gives one)".into());
    table.push(
        "solver_atol".into(),
        VarType::Real,
        Role::Parameter,
        "1",
        1e-8,
        Some(0.0),
        "absolute tolerance of the adaptive integrator, in the units of each state".into(),
    );
    table.push(
        "solver_max_step".into(),
        VarType::Real,
        Role::Parameter,
        "s",
        0.01,
        Some(0.0),
        "largest internal step; the fixed step of RK4".into(),
    );
    table.push(
        "solver".into(),
        VarType::Integer,
        Role::Parameter,
        "",
        0.0,
        Some(0.0),
        "integrator: 0 auto, 1 Dormand-Prince 5(4), 2 Bogacki-Shampine 3(2), 3 fixed-step RK4, 4 Runge-Kutta-Nystrom 3(2), 5 Kutta-Nystrom 3(2)"
            .into(),
    );
    table.set_max(5.0);
    table.push(
        "solver_max_steps".into(),
        VarType::Integer,
        Role::Parameter,
        "",
        10000.0,
        Some(1.0),
        "largest number of internal steps in one communication step".into(),
    );
    table.push("init_equilibrium".into(), VarType::Boolean, Role::Parameter, "", 0.0, None, "start the link springs in static equilibrium for the start angles (the xi start values are then the first guess)".into());
    for i in 0..NL {
        table.push(
            format!("tau[{}]", i + 1),
            VarType::Real,
            Role::Input,
            "N.m",
            0.0,
            None,
            format!(
                "hinge torque, hinge {}: {}; acts on the child link, counter-clockwise positive",
                i + 1,
                HINGE_NAMES[i]
            ),
        );
    }
    for i in 0..NL {
        table.push(
            format!("F[{}]", i + 1),
            VarType::Real,
            Role::Input,
            "N",
            0.0,
            None,
            format!(
                "axial force in link {} ({}), extending positive",
                i + 1,
                LINK_NAMES[i]
            ),
        );
    }
    let phi_start = [PI / 2.0, 0.0, 0.0, 0.0, 0.0];
    // What xi[i] in static equilibrium depends on: k_link[i] (xi[i] − xi_rest[i]) = F[i] plus
    // the weight beyond the spring section of link i along the link, which is g, mass_factor
    // and the masses of that link's outer part and of the links it carries, times the sine of
    // the link's direction (the angles from the ankle to it). The part lengths and the other
    // springs do not enter: moving the load along the link does not change its weight's
    // component along the link. With init_equilibrium off, xi[i] keeps its start value.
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
    let equilibrium_knowns = |i: usize| -> Vec<u32> {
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
    };
    for i in 0..NL {
        table.push(
            format!("phi[{}]", i + 1),
            VarType::Real,
            Role::State {
                derivative_of: None,
                init: StateInit::Exact,
            },
            "rad",
            phi_start[i],
            None,
            format!(
                "relative angle, hinge {}: {}, counter-clockwise positive",
                i + 1,
                HINGE_NAMES[i]
            ),
        );
    }
    for i in 0..NL {
        table.push(
            format!("xi[{}]", i + 1),
            VarType::Real,
            Role::State {
                derivative_of: None,
                init: StateInit::Approx {
                    depends_on: equilibrium_knowns(i),
                },
            },
            "m",
            p.xi_rest[i],
            Some(0.0),
            format!("spring section length, link {} ({}); with init_equilibrium the start value is the first guess of the static equilibrium that initialization solves", i + 1, LINK_NAMES[i]),
        );
    }
    for i in 0..NL {
        table.push(
            format!("dphi[{}]", i + 1),
            VarType::Real,
            Role::State {
                derivative_of: Some(vr::PHI + i as u32),
                init: StateInit::Exact,
            },
            "rad/s",
            0.0,
            None,
            format!("angular velocity of phi[{}]", i + 1),
        );
    }
    for i in 0..NL {
        table.push(
            format!("dxi[{}]", i + 1),
            VarType::Real,
            Role::State {
                derivative_of: Some(vr::XI + i as u32),
                init: StateInit::Exact,
            },
            "m/s",
            0.0,
            None,
            format!("rate of xi[{}]", i + 1),
        );
    }
    let states: Vec<u32> = (vr::PHI..vr::DXI + 5).collect();
    let positions: Vec<u32> = (vr::PHI..vr::XI + 5).collect();
    let mut states_inputs: Vec<u32> = (vr::TAU..vr::F + 5).collect();
    states_inputs.extend(&states);
    for i in 0..NL {
        table.push(
            format!("ddphi[{}]", i + 1),
            VarType::Real,
            Role::Output {
                derivative_of: Some(vr::DPHI + i as u32),
                depends_on: states_inputs.clone(),
            },
            "rad/s2",
            0.0,
            None,
            format!("angular acceleration of phi[{}]", i + 1),
        );
    }
    for i in 0..NL {
        table.push(
            format!("ddxi[{}]", i + 1),
            VarType::Real,
            Role::Output {
                derivative_of: Some(vr::DXI + i as u32),
                depends_on: states_inputs.clone(),
            },
            "m/s2",
            0.0,
            None,
            format!("acceleration of xi[{}]", i + 1),
        );
    }
    let out = |deps: &Vec<u32>| Role::Output {
        derivative_of: None,
        depends_on: deps.clone(),
    };
    table.push(
        "E_kin".into(),
        VarType::Real,
        out(&states),
        "J",
        0.0,
        None,
        "kinetic energy".into(),
    );
    table.push(
        "E_pot".into(),
        VarType::Real,
        out(&positions),
        "J",
        0.0,
        None,
        "potential energy: gravity (y = 0 at the stance ankle) plus hinge and link springs".into(),
    );
    table.push(
        "E_total".into(),
        VarType::Real,
        out(&states),
        "J",
        0.0,
        None,
        "E_kin + E_pot".into(),
    );
    // The works are integrals: they depend on no state or input at the same instant.
    table.push(
        "W_in".into(),
        VarType::Real,
        out(&Vec::new()),
        "J",
        0.0,
        None,
        "work done by the inputs tau and F since the start".into(),
    );
    table.push(
        "W_diss".into(),
        VarType::Real,
        out(&Vec::new()),
        "J",
        0.0,
        None,
        "energy dissipated by the hinge and link damping since the start".into(),
    );
    for axis in ["x", "y"] {
        for i in 0..6 {
            table.push(
                format!("A_{axis}[{}]", i + 1),
                VarType::Real,
                out(&positions),
                "m",
                0.0,
                None,
                format!("{axis} of hinge point {}", POINT_NAMES[i]),
            );
        }
    }
    for (pt, what) in [
        ("B", "bottom (B_i = first hinge + l_part e_i)"),
        ("C", "top (C_i = B_i + xi e_i)"),
    ] {
        for axis in ["x", "y"] {
            for i in 0..NL {
                table.push(
                    format!("{pt}_{axis}[{}]", i + 1),
                    VarType::Real,
                    out(&positions),
                    "m",
                    0.0,
                    None,
                    format!(
                        "{axis} of the {what} of the spring section of link {} ({})",
                        i + 1,
                        LINK_NAMES[i]
                    ),
                );
            }
        }
    }
    table.finish()
}

/// Static description of PassiveExo5.
pub fn info() -> ModelInfo {
    ModelInfo {
        name: "PassiveExo5",
        description: "Planar passive exoskeleton with five variable-length links (10 DOF), torsion springs in the hinges and compression springs in the links",
        documentation: DOC,
        variables: variables(),
        experiment: Experiment { start: 0.0, stop: PHASE_DURATION, step: 1e-3, tolerance: 1e-6 },
        example: Some(example()),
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

/// The ten inputs (τ1..τ5, F1..F5) over one communication step.
type Inputs = InputSignal<{ 2 * NL }>;

/// (τ, F) from the ten inputs.
#[inline]
fn split(u: [f64; 2 * NL]) -> ([f64; NL], [f64; NL]) {
    (
        std::array::from_fn(|i| u[i]),
        std::array::from_fn(|i| u[NL + i]),
    )
}

/// The state-dependent part of the last right-hand-side evaluation ([`Workspace`]) and the state
/// it belongs to.
///
/// The integrator's first stage of a communication step is f(t, x) at exactly the state of the
/// last stage of the step before, but with the importer's new inputs: with this cache it costs
/// one solve instead of a full evaluation (the outputs after a step likewise). A hit computes
/// bit for bit what a full evaluation would, so the cache changes no result; it is keyed by the
/// bits of (q, q̇) and must be cleared when the parameters change.
#[derive(Debug, Clone, Default)]
pub struct RhsCache {
    /// Bits of (q, q̇) of `ws`, meaningful when `valid`.
    key: [u64; 2 * NQ],
    valid: bool,
    ws: Workspace,
    /// Evaluations at new coordinates so far (the costly ones), for
    /// [`PassiveExo5Sim::position_evaluations`]. Not part of any decision: the cache is not saved.
    position_evals: u64,
}

impl RhsCache {
    /// Forgets the cached state (call it when the model's parameters change).
    pub fn invalidate(&mut self) {
        self.valid = false;
    }

    /// The workspace of the state (q, q̇) = the first 20 entries of `x`, evaluated unless it is
    /// the cached one.
    #[inline(always)]
    pub fn workspace(&mut self, model: &PassiveExo5, x: &State) -> Result<&Workspace, ModelError> {
        let (q, qd) = coords_of(x);
        // Misses differ in the first few entries: the early exit keeps them cheap.
        let q_hit = self.valid && self.key[..NQ].iter().zip(q).all(|(k, v)| *k == v.to_bits());
        if !q_hit {
            self.valid = false;
            self.position_evals += 1;
            model.evaluate_arrays(q, qd, &mut self.ws)?;
            // In two halves of 80 bytes, which the compiler copies inline rather than by a call
            // of memcpy.
            let (lo, hi) = self.key.split_at_mut(NQ);
            for (k, v) in lo.iter_mut().zip(q) {
                *k = v.to_bits();
            }
            for (k, v) in hi.iter_mut().zip(qd) {
                *k = v.to_bits();
            }
            self.valid = true;
        } else if !self.key[NQ..]
            .iter()
            .zip(qd)
            .all(|(k, v)| *k == v.to_bits())
        {
            // Same coordinates, other velocities (the second and third stage of a
            // Runge–Kutta–Nyström step): only h(q, q̇) changes.
            self.valid = false;
            model.update_velocities(q, qd, &mut self.ws)?;
            for (k, v) in self.key[NQ..].iter_mut().zip(qd) {
                *k = v.to_bits();
            }
            self.valid = true;
        }
        Ok(&self.ws)
    }
}

/// (q, q̇) of a state vector, without a copy.
#[inline(always)]
fn coords_of(x: &State) -> (&[f64; NQ], &[f64; NQ]) {
    let xs: &[f64; NX] = &x.data.0[0];
    let (q, rest) = xs.split_first_chunk::<NQ>().expect("NX > NQ");
    let (qd, _) = rest.split_first_chunk::<NQ>().expect("NX > 2 NQ");
    (q, qd)
}

impl PassiveExo5 {
    /// The right-hand side of the 22 integrated states x = (φ, ξ, φ̇, ξ̇, W_in, W_diss) for hinge
    /// torques τ (N·m) and axial forces F (N): dx = (φ̇, ξ̇, φ̈, ξ̈, P_in, P_diss). Reuses `cache`
    /// when x's (q, q̇) is the state it holds. No heap allocation.
    #[inline]
    pub fn state_derivative(
        &self,
        cache: &mut RhsCache,
        x: &State,
        tau: &[f64; NL],
        f: &[f64; NL],
        dx: &mut State,
    ) -> Result<(), ModelError> {
        let (_, qd) = coords_of(x);
        let d: &mut [f64; NX] = &mut dx.data.0[0];
        let (dq, rest) = d.split_first_chunk_mut::<NQ>().expect("NX > NQ");
        let (dqd, rest) = rest.split_first_chunk_mut::<NQ>().expect("NX > 2 NQ");
        cache
            .workspace(self, x)?
            .accelerations_into(self, qd, tau, f, dqd)?;
        let (p_in, p_diss) = self.powers(qd, tau, f);
        *dq = *qd;
        let (pw, _) = rest.split_first_chunk_mut::<2>().expect("NX = 2 NQ + 2");
        dynamics::store_pairs(pw, &[p_in, p_diss]);
        Ok(())
    }
}

/// `st.advance_to(sys, t_end)`, compiled with AVX when the CPU has it (the stage and error
/// arithmetic on the 22 states then takes four lanes; no FMA, so the results are the same bits).
#[inline]
fn advance(
    st: &mut AdaptiveStepper<NX>,
    sys: &mut System<'_>,
    t_end: f64,
) -> Result<(), IntegratorError> {
    #[cfg(target_arch = "x86_64")]
    if dynamics::simd::use_avx() {
        // SAFETY: the CPU has AVX (checked by use_avx).
        return unsafe { advance_avx(st, sys, t_end) };
    }
    st.advance_to(sys, t_end)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn advance_avx(
    st: &mut AdaptiveStepper<NX>,
    sys: &mut System<'_>,
    t_end: f64,
) -> Result<(), IntegratorError> {
    st.advance_to(sys, t_end)
}

/// PassiveExo5 with its inputs, as an ODE system of the 22 integrated states.
struct System<'a> {
    model: &'a PassiveExo5,
    inputs: &'a Inputs,
    /// The inputs split into (τ, F) when they are constant over the step (no input
    /// derivatives), so that a stage need not evaluate them.
    held: Option<([f64; NL], [f64; NL])>,
    cache: &'a mut RhsCache,
}

impl<'a> System<'a> {
    fn new(model: &'a PassiveExo5, inputs: &'a Inputs, cache: &'a mut RhsCache) -> Self {
        let held = inputs
            .du
            .iter()
            .all(|d| *d == 0.0)
            .then(|| split(inputs.at(inputs.t0)));
        System {
            model,
            inputs,
            held,
            cache,
        }
    }
}

impl OdeSystem<NX> for System<'_> {
    const POSITIONS: usize = NQ;

    #[inline]
    fn rhs(&mut self, t: f64, x: &State, dx: &mut State) -> Result<(), ModelError> {
        match &self.held {
            Some((tau, f)) => self.model.state_derivative(self.cache, x, tau, f, dx),
            None => {
                let (tau, f) = split(self.inputs.at(t));
                self.model.state_derivative(self.cache, x, &tau, &f, dx)
            }
        }
    }
}

/// The run-time choice of `solver = 0` (auto) between Kutta–Nyström 3(2) and
/// Dormand–Prince 5(4) for rtol ≥ 1e-7, made after every communication step from what the step
/// cost.
///
/// The cost of a method is the evaluations at new coordinates (kinematics, M and its
/// factorization: the costly part of an evaluation, [`RhsCache`]) per simulated second of its last
/// communication step, counted as the internal steps it took (accepted and rejected) times the
/// stages per step that move the coordinates: two for Kutta–Nyström 3(2) (its first stage reuses
/// the coordinates of the last), six for Dormand–Prince 5(4). Evaluations that reuse the
/// coordinates (new inputs, new velocities) cost a fifth to two fifths of one and are not
/// counted; counting every evaluation alike would make Dormand–Prince look cheaper than it runs.
/// The count comes from the stepper's statistics, which are part of the saved state, not from the
/// cache, which is not: a restored instance, or one whose importer reads output derivatives
/// between steps (which evaluates elsewhere), decides exactly as an uninterrupted one.
///
/// The policy switches when the other method's last known cost is more than 10 % lower (the cost
/// of the method in use is always fresh, so a rise of it is seen at once), tries the other method
/// once two steps after a switch if its cost is still unknown, and probes it again after
/// [`AutoPolicy::PROBE_EVERY`] steps, since the dynamics change. A probe that finds the other
/// method dearer (the first one included) doubles the interval to the next, up to
/// [`AutoPolicy::PROBE_MAX`]; any switch that sticks brings it back to 64. So a choice that
/// became wrong while the other method was not in use is found within 512 steps, and probing a
/// settled choice costs one step in 512 (on the 360 steps of the reference phase: steps 3 and
/// 132). Switching keeps the
/// state and the FSAL stage; each method keeps its own proposed step size. Deterministic, and
/// part of the saved FMU state, so a restored instance continues bit-identically.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutoPolicy {
    /// Proposed step of the method not in use (0: unknown).
    other_h: f64,
    /// Last measured cost, evaluations at new coordinates per simulated second (steps times
    /// [`AutoPolicy::MOVING_STAGES`]): [KN32, DOPRI5] (0: unknown).
    rate: [f64; 2],
    /// Communication steps since the last switch.
    since_switch: u32,
    /// Steps from a switch to the next probe of the other method.
    probe_every: u32,
    /// The last switch was a probe, and this method has not been measured since.
    probing: bool,
}

impl AutoPolicy {
    /// Steps from a switch to the first probe of the method not in use.
    pub const PROBE_EVERY: u32 = 64;
    /// The longest interval between probes.
    pub const PROBE_MAX: u32 = 512;

    fn new() -> Self {
        AutoPolicy {
            other_h: 0.0,
            rate: [0.0; 2],
            since_switch: 0,
            probe_every: Self::PROBE_EVERY,
            probing: false,
        }
    }

    /// Stages per step at new coordinates of the two methods, [KN32, DOPRI5].
    const MOVING_STAGES: [u64; 2] = [2, 6];

    /// After a successful communication step of length `dt` that took `steps` internal steps
    /// (accepted and rejected).
    fn after_step(&mut self, st: &mut AdaptiveStepper<NX>, steps: u64, dt: f64) {
        if !(dt > 0.0) {
            return;
        }
        let cur = if std::ptr::eq(st.method(), &KN32) {
            0
        } else {
            1
        };
        let other = 1 - cur;
        self.rate[cur] = (steps * Self::MOVING_STAGES[cur]) as f64 / dt;
        self.since_switch += 1;
        let probed = std::mem::take(&mut self.probing);
        let cheaper = self.rate[other] > 0.0 && self.rate[other] < 0.9 * self.rate[cur];
        let untried = self.rate[other] == 0.0 && self.since_switch >= 2;
        let probe = untried || self.since_switch >= self.probe_every;
        if cheaper {
            // Straight back from a probe: the other method is still the cheaper one, probe it
            // less often. Otherwise the dynamics changed: probe at the base rate again.
            self.probe_every = if probed {
                (2 * self.probe_every).min(Self::PROBE_MAX)
            } else {
                Self::PROBE_EVERY
            };
        } else if probed {
            // The probed method is no dearer than the one it replaced: it stays.
            self.probe_every = Self::PROBE_EVERY;
        }
        if cheaper || probe {
            self.probing = !cheaper;
            let tab = if other == 0 { &KN32 } else { &DOPRI5 };
            self.other_h = st.switch_method(tab, self.other_h);
            self.since_switch = 0;
        }
    }

    /// Words [`AutoPolicy::save`] writes.
    const WORDS: usize = 7;

    fn save(&self, out: &mut Vec<f64>) {
        out.extend([
            1.0,
            self.other_h,
            self.rate[0],
            self.rate[1],
            self.since_switch as f64,
            self.probe_every as f64,
            if self.probing { 1.0 } else { 0.0 },
        ]);
    }

    fn restore(w: &[f64]) -> Option<Self> {
        (w[0] != 0.0).then_some(AutoPolicy {
            other_h: w[1],
            rate: [w[2], w[3]],
            since_switch: w[4] as u32,
            probe_every: (w[5] as u32).clamp(1, Self::PROBE_MAX),
            probing: w[6] != 0.0,
        })
    }
}

/// A PassiveExo5 simulation behind the neutral [`Simulation`] interface.
#[derive(Debug, Clone)]
pub struct PassiveExo5Sim {
    model: PassiveExo5,
    integrator: Option<Integrator<NX>>,
    /// Inputs the cached FSAL stage was computed with.
    fsal_inputs: Option<Inputs>,
    /// The last right-hand-side evaluation (derived from the state alone, so not saved).
    cache: RhsCache,
    /// The method choice of `solver = 0` (auto); None for the other solvers.
    auto: Option<AutoPolicy>,
}

impl Default for PassiveExo5Sim {
    fn default() -> Self {
        Self::new()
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
    Params {
        g: values[vr::G as usize],
        mass_factor: values[vr::MASS_FACTOR as usize],
        m: arr5(values, vr::M),
        l_part: arr5(values, vr::L_PART),
        i_part: arr5(values, vr::I_PART),
        xi_rest: arr5(values, vr::XI_REST),
        k_link: arr5(values, vr::K_LINK),
        b_link: arr5(values, vr::B_LINK),
        c_hinge: arr5(values, vr::C_HINGE),
        phi_rest: arr5(values, vr::PHI_REST),
        d_hinge: arr5(values, vr::D_HINGE),
    }
}

/// Where the integrated states are in the value array.
const LAYOUT: StateLayout = StateLayout {
    first: vr::PHI as usize,
    w_in: vr::W_IN as usize,
    w_diss: vr::W_DISS as usize,
};

/// The state vector from a value array.
pub fn state_from_values(values: &[f64]) -> State {
    LAYOUT.read(values)
}

fn write_state(values: &mut [f64], x: &State) {
    LAYOUT.write(values, x)
}

fn inputs_from_values(values: &[f64], derivs: &[f64], t0: f64) -> Inputs {
    Inputs::from_values(values, derivs, INPUT_VRS, t0)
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

/// Words in a saved state: the integrator's ([`Integrator::WORDS`]), the inputs of its FSAL stage
/// ([`InputSignal::WORDS`]) and the auto policy (a flag and 6).
const SAVE_WORDS: usize = Integrator::<NX>::WORDS + Inputs::WORDS + AutoPolicy::WORDS;

impl PassiveExo5Sim {
    /// A simulation with default parameters; call `load_parameters` and `initialize` before
    /// stepping.
    pub fn new() -> Self {
        PassiveExo5Sim {
            model: PassiveExo5::default(),
            integrator: None,
            fsal_inputs: None,
            cache: RhsCache::default(),
            auto: None,
        }
    }

    /// The model with the parameters last loaded.
    pub fn model(&self) -> &PassiveExo5 {
        &self.model
    }

    /// Right-hand-side evaluations at new coordinates so far (those that compute the kinematics
    /// and factor M; the others reuse them), over the life of the instance.
    pub fn position_evaluations(&self) -> u64 {
        self.cache.position_evals
    }

    /// Writes the calculated outputs at the state `x` with inputs (τ, F).
    fn outputs_at(
        &mut self,
        values: &mut [f64],
        x: &State,
        tau: &[f64; NL],
        f: &[f64; NL],
    ) -> Result<(), ModelError> {
        let q: Coords = x.fixed_rows::<NQ>(0).into_owned();
        let qd: Coords = x.fixed_rows::<NQ>(NQ).into_owned();
        // After a step this is the state of the integrator's last stage: a cache hit, and the
        // accelerations cost one solve (the same operations as that stage's, so the same bits).
        let ws = self.cache.workspace(&self.model, x)?;
        let qdd = ws.accelerations(&self.model, &qd, tau, f)?;
        for i in 0..NQ {
            values[vr::DDPHI as usize + i] = qdd[i];
        }
        let (e_kin, e_pot) = (ws.kinetic_energy(&qd), ws.potential_energy(&self.model, &q));
        values[vr::E_KIN as usize] = e_kin;
        values[vr::E_POT as usize] = e_pot;
        values[vr::E_TOTAL as usize] = e_kin + e_pot;
        let pts = ws.points(&self.model, &q);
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

    fn settings(&self, values: &[f64], tolerance: Option<f64>) -> (SolverChoice, AdaptiveSettings) {
        let rtol = tolerance.unwrap_or(values[vr::SOLVER_RTOL as usize]);
        let choice =
            SolverChoice::from_code(values[vr::SOLVER as usize]).unwrap_or(SolverChoice::Auto);
        let settings = AdaptiveSettings::from_parameters(
            rtol,
            values[vr::SOLVER_ATOL as usize],
            values[vr::SOLVER_MAX_STEP as usize],
            values[vr::SOLVER_MAX_STEPS as usize],
        );
        (choice, settings)
    }
}

impl Simulation for PassiveExo5Sim {
    fn load_parameters(&mut self, values: &[f64]) -> Result<(), ModelError> {
        self.cache.invalidate();
        self.model = PassiveExo5::new(params_from_values(values))?;
        let code = values[vr::SOLVER as usize];
        if SolverChoice::from_code(code).is_none() {
            return Err(ModelError::InvalidParameter {
                name: "solver",
                value: code,
                reason: "must be 0 (auto), 1 (Dormand-Prince 5(4)), 2 (Bogacki-Shampine 3(2)), 3 (RK4), 4 (Runge-Kutta-Nystrom 3(2)) or 5 (Kutta-Nystrom 3(2))",
            });
        }
        let (_, s) = self.settings(values, None);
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
        Ok(())
    }

    fn compute_outputs(&mut self, values: &mut [f64]) -> Result<(), ModelError> {
        let x = state_from_values(values);
        let inp = inputs_from_values(values, &[], 0.0);
        let (tau, f) = split(inp.at(0.0));
        self.outputs_at(values, &x, &tau, &f)
    }

    fn lazy_outputs(&self) -> bool {
        true
    }

    fn step_outputs(&mut self, values: &mut [f64]) -> Result<(), ModelError> {
        let Some(inputs) = self.fsal_inputs else {
            return self.compute_outputs(values);
        };
        let x = state_from_values(values);
        let (tau, f) = split(inputs.at(self.time()));
        self.outputs_at(values, &x, &tau, &f)
    }

    fn initialize(
        &mut self,
        values: &mut [f64],
        t0: f64,
        tolerance: Option<f64>,
    ) -> Result<(), ModelError> {
        self.load_parameters(values)?;
        if values[vr::INIT_EQUILIBRIUM as usize] != 0.0 {
            let phi = arr5(values, vr::PHI);
            let guess = arr5(values, vr::XI);
            let f = arr5(values, vr::F);
            let xi = self.model.static_equilibrium_xi(&phi, &guess, &f)?;
            for i in 0..NL {
                values[vr::XI as usize + i] = xi[i];
            }
        }
        values[vr::W_IN as usize] = 0.0;
        values[vr::W_DISS as usize] = 0.0;
        let x = state_from_values(values);
        PassiveExo5::check_coords(&x.fixed_rows::<NQ>(0).into_owned())?;
        if x.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::NonFinite {
                what: "start values of the states",
            });
        }
        let (choice, settings) = self.settings(values, tolerance);
        if let Some(tol) = tolerance {
            if !(tol.is_finite() && tol > 0.0) {
                return Err(ModelError::InvalidParameter {
                    name: "tolerance",
                    value: tol,
                    reason: "must be positive and finite",
                });
            }
        }
        let bad = |_| ModelError::InvalidParameter {
            name: "solver settings",
            value: f64::NAN,
            reason: "invalid",
        };
        self.integrator =
            Some(Integrator::for_choice(choice, &KN32, settings, t0, x).map_err(bad)?);
        // Below rtol 1e-7 auto stays with Dormand-Prince 5(4): a tight tolerance asks for accuracy,
        // and at equal tolerance the 5(4) pair is the more accurate one.
        self.auto = (choice == SolverChoice::Auto
            && settings.rtol >= SolverChoice::AUTO_BS32_MIN_RTOL)
            .then(AutoPolicy::new);
        self.fsal_inputs = None;
        self.compute_outputs(values)
    }

    fn do_step(
        &mut self,
        values: &mut [f64],
        t_end: f64,
        input_derivatives: &[f64],
    ) -> Result<(), IntegratorError> {
        let t0 = self.time();
        // The cached FSAL stage is f(t0, x) with the old inputs: still valid only if the input
        // function over the new step is the same one. The new inputs are the FSAL stage's from
        // here on (whatever the step's outcome), read into its inputs in place; the system reads
        // them there rather than from a copy of its own.
        let (same_inputs, inputs): (bool, &Inputs) = match &mut self.fsal_inputs {
            Some(old) => (
                old.refresh_from_values(values, input_derivatives, INPUT_VRS, t0),
                old,
            ),
            slot @ None => (
                false,
                slot.insert(inputs_from_values(values, input_derivatives, t0)),
            ),
        };
        let mut sys = System::new(&self.model, inputs, &mut self.cache);
        let integ = self
            .integrator
            .as_mut()
            .ok_or(IntegratorError::InvalidSettings {
                reason: "not initialized",
            })?;
        let result = match integ {
            Integrator::Adaptive(st) => {
                if !same_inputs {
                    st.invalidate_rhs_cache();
                }
                let steps = |st: &AdaptiveStepper<NX>| st.stats().accepted + st.stats().rejected;
                let before = steps(st);
                let r = advance(st, &mut sys, t_end);
                write_state(values, st.x());
                if let (Ok(()), Some(policy)) = (&r, self.auto.as_mut()) {
                    let taken = steps(st) - before;
                    policy.after_step(st, taken, t_end - t0);
                }
                r
            }
            Integrator::Rk4(st) => {
                let r = st.advance_to(&mut sys, t_end);
                write_state(values, st.x());
                r
            }
        };
        // The outputs are left to step_outputs: computed when an importer reads one, for the
        // state in `values` (the new one, or after a failure the last successful one).
        result
    }

    fn time(&self) -> f64 {
        self.integrator.as_ref().map_or(0.0, Integrator::t)
    }

    fn output_derivatives(
        &mut self,
        values: &[f64],
        input_derivatives: &[f64],
        out: &mut [f64],
    ) -> Result<(), ModelError> {
        for o in out.iter_mut() {
            *o = 0.0;
        }
        let t = self.time();
        let inputs = inputs_from_values(values, input_derivatives, t);
        let x = state_from_values(values);
        let mut sys = System::new(&self.model, &inputs, &mut self.cache);
        let mut dx = State::zeros();
        sys.rhs(t, &x, &mut dx)?;
        for i in 0..2 * NQ {
            out[vr::PHI as usize + i] = dx[i];
        }
        out[vr::W_IN as usize] = dx[2 * NQ];
        out[vr::W_DISS as usize] = dx[2 * NQ + 1];
        for i in 0..2 * NL {
            out[vr::TAU as usize + i] = inputs.du[i];
        }
        // The remaining outputs by central differences along the trajectory: y(x ± ε ẋ, u ± ε u̇).
        let eps = 1e-6;
        let mut plus = [0.0; vr::COUNT as usize];
        let mut minus = [0.0; vr::COUNT as usize];
        let (tp, fp) = split(inputs.at(t + eps));
        let (tm, fm) = split(inputs.at(t - eps));
        self.outputs_at(&mut plus, &(x + dx * eps), &tp, &fp)?;
        self.outputs_at(&mut minus, &(x - dx * eps), &tm, &fm)?;
        for k in vr::DDPHI as usize..vr::COUNT as usize {
            if k == vr::W_IN as usize || k == vr::W_DISS as usize {
                continue;
            }
            out[k] = (plus[k] - minus[k]) / (2.0 * eps);
        }
        Ok(())
    }

    fn save_state(&self, out: &mut Vec<f64>) {
        let start = out.len();
        match &self.integrator {
            None => {
                out.push(0.0);
                out.resize(start + SAVE_WORDS, 0.0);
                return;
            }
            Some(i) => i.save_words(out),
        }
        Inputs::save(self.fsal_inputs.as_ref(), out);
        match &self.auto {
            Some(p) => p.save(out),
            None => out.extend([0.0; AutoPolicy::WORDS]),
        }
        debug_assert_eq!(out.len() - start, SAVE_WORDS);
    }

    fn restore_state(&mut self, w: &[f64]) -> Result<(), ModelError> {
        self.cache.invalidate();
        let bad = ModelError::NonFinite {
            what: "saved integrator state",
        };
        if w.len() != SAVE_WORDS || w.iter().any(|v| !v.is_finite()) {
            return Err(bad);
        }
        let kind = w[0];
        if kind == 0.0 {
            self.integrator = None;
            self.fsal_inputs = None;
            self.auto = None;
            return Ok(());
        }
        let words = Integrator::<NX>::WORDS;
        self.integrator = Some(Integrator::restore_words(&w[..words]).ok_or(bad)?);
        let rest = &w[words..];
        self.fsal_inputs = Inputs::restore(rest);
        self.auto = AutoPolicy::restore(&rest[Inputs::WORDS..]);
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
            None => "not initialized".into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Which method auto runs at each of `n` communication steps of 1 ms when a step of
    /// Kutta–Nyström costs `kn` internal steps and one of Dormand–Prince `dopri` (true: KN32).
    fn auto_choices(n: usize, kn: impl Fn(usize) -> u64, dopri: u64) -> Vec<bool> {
        let mut st =
            AdaptiveStepper::new(&KN32, AdaptiveSettings::default(), 0.0, State::zeros()).unwrap();
        let mut policy = AutoPolicy::new();
        (0..n)
            .map(|k| {
                let on_kn = std::ptr::eq(st.method(), &KN32);
                policy.after_step(&mut st, if on_kn { kn(k) } else { dopri }, 1e-3);
                on_kn
            })
            .collect()
    }

    #[test]
    fn auto_probes_a_dearer_method_less_and_less_often_and_follows_a_change_at_once() {
        // KN32 one step per communication step (2 costly stages), Dormand-Prince one (6).
        let runs = auto_choices(3000, |_| 1, 1);
        let probes: Vec<usize> = (0..runs.len()).filter(|&k| !runs[k]).collect();
        // The untried method after two steps; each probe finds it dearer, so the next comes
        // after 128, 256, then 512 steps (plus the probe step itself), and every 512 from then on.
        let gaps: Vec<usize> = probes.windows(2).map(|w| w[1] - w[0]).collect();
        assert_eq!(probes[0], 2, "{probes:?}");
        assert_eq!(&gaps[..5], &[129, 257, 513, 513, 513], "{probes:?}");
        // Once KN32 needs four steps per communication step (8 costly stages against 6), auto
        // leaves it at the next step and stays on Dormand-Prince, probing KN32 again after 64
        // steps, then 128, 256.
        let runs = auto_choices(1500, |k| if k < 1000 { 1 } else { 4 }, 1);
        assert!(runs[1000] && !runs[1001], "switches right after the change");
        let back: Vec<usize> = (1001..1500).filter(|&k| runs[k]).collect();
        assert_eq!(back, [1001 + 64, 1001 + 64 + 129, 1001 + 64 + 129 + 257]);
    }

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
        }
        let scale = e0
            .abs()
            .max(values[vr::W_IN as usize].abs())
            .max(values[vr::W_DISS as usize]);
        assert!(
            values[vr::W_DISS as usize] > 0.1 && values[vr::W_IN as usize].abs() > 0.1,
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
