//! ODE steppers that land exactly on a requested stop time.
//!
//! Two kinds of stepper share one interface, [`Stepper::advance_to`]:
//! - [`AdaptiveStepper`]: an embedded explicit Runge–Kutta pair with error control
//!   (Dormand–Prince 5(4) and Bogacki–Shampine 3(2), FSAL, or for a mechanical system the
//!   Runge–Kutta–Nyström 3(2) pair [`RKN32`], FSAL, and the Kutta–Nyström 3(2) pair [`KN32`]),
//!   relative and absolute tolerance, a maximum step, a maximum step count per call, and a typed
//!   error when the step size underflows;
//! - [`Rk4Stepper`]: the classical fixed-step fourth-order Runge–Kutta method.
//!
//! A stepper owns the state `x(t)` and moves it to `t_end` exactly: the last internal step is
//! shortened so that `t == t_end` bit for bit afterwards (`t` is assigned, never accumulated).
//! No method allocates: states are fixed-size nalgebra vectors and the stage buffers live in
//! the stepper.

use nalgebra::SVector;

use crate::error::{IntegratorError, ModelError};

/// A first-order system `x' = f(t, x)` of fixed dimension `N`.
pub trait OdeSystem<const N: usize> {
    /// Writes `f(t, x)` into every component of `dx` (whose old content is arbitrary). Must not
    /// allocate. Returns a [`ModelError`] for a state that
    /// is not physical (for example a collapsed spring), never a silent continuation.
    fn rhs(
        &mut self,
        t: f64,
        x: &SVector<f64, N>,
        dx: &mut SVector<f64, N>,
    ) -> Result<(), ModelError>;

    /// For a mechanical system: the number P of positions, when the first P states are
    /// positions and the next P their time derivatives (velocities), so that the first P entries
    /// of `dx` are always the velocities `x[P..2P]`. 0 (the default) for a general system. A
    /// Runge–Kutta–Nyström pair ([`Tableau::nystrom`]) needs P > 0.
    const POSITIONS: usize = 0;
}

/// Counters a caller can read after (or between) calls of [`Stepper::advance_to`]. They are
/// cumulative over the life of the stepper until [`Stats::reset`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted internal steps.
    pub accepted: u64,
    /// Rejected internal steps (error estimate above tolerance, or a stage state that was not
    /// physical).
    pub rejected: u64,
    /// Right-hand-side evaluations.
    pub rhs_evals: u64,
}

impl Stats {
    /// Sets every counter to zero.
    pub fn reset(&mut self) {
        *self = Stats::default();
    }
}

/// The common interface of all steppers.
pub trait Stepper<const N: usize> {
    /// Current time in s.
    fn t(&self) -> f64;
    /// Current state.
    fn x(&self) -> &SVector<f64, N>;
    /// Replaces time and state, and forgets everything derived from the old state (the FSAL
    /// stage). Call it when the state or the right-hand side changes discontinuously, for
    /// example when an input changes.
    fn reset_to(&mut self, t: f64, x: SVector<f64, N>);
    /// Forgets the cached FSAL stage (the right-hand side changed, e.g. new inputs) but keeps the
    /// step-size history.
    fn invalidate_rhs_cache(&mut self);
    /// Integrates from `t()` to exactly `t_end`. On error the stepper is left at the last accepted
    /// state (`t()` is the last successful time).
    fn advance_to<S: OdeSystem<N>>(
        &mut self,
        sys: &mut S,
        t_end: f64,
    ) -> Result<(), IntegratorError>;
    /// Step statistics.
    fn stats(&self) -> &Stats;
}

/// Butcher tableau of an explicit embedded pair with at most 7 stages.
#[derive(Debug)]
pub struct Tableau {
    /// Name used in logs, e.g. "Dormand-Prince 5(4)".
    pub name: &'static str,
    /// Number of stages.
    pub stages: usize,
    /// Strictly lower-triangular coefficient matrix.
    pub a: [[f64; 7]; 7],
    /// Weights of the propagated solution.
    pub b: [f64; 7],
    /// Weights of the error estimate: b − b̂.
    pub e: [f64; 7],
    /// Nodes.
    pub c: [f64; 7],
    /// Order of the propagated solution.
    pub order: u32,
    /// Order of the embedded solution (the error estimate is O(h^(embedded_order+1))).
    pub embedded_order: u32,
    /// First same as last: the last stage is f(t + h, x_new).
    pub fsal: bool,
    /// The Runge–Kutta–Nyström coefficients of the positions, for a pair that integrates a
    /// mechanical system ([`OdeSystem::POSITIONS`]) as a second-order one; None for a pair that
    /// treats every state alike.
    pub nystrom: Option<Nystrom>,
}

/// How a Runge–Kutta–Nyström pair moves the positions q of a system q' = v, v' = a(t, q, v)
/// (the velocities v and any other states follow the first-order coefficients `a`, `b`, `e` of
/// the [`Tableau`]): stage i is at the position Q_i = q + c_i h v + h² Σ_j ā_ij a_j, where a_j
/// are the stages' accelerations, and the new position is q + h v + h² Σ_j b̄_j a_j.
#[derive(Debug)]
pub struct Nystrom {
    /// ā, strictly lower triangular.
    pub abar: [[f64; 7]; 7],
    /// b̄: weights of the new position.
    pub bbar: [f64; 7],
}

/// Dormand–Prince 5(4) (Hairer, Nørsett, Wanner, Solving ODE I, Table 5.2), FSAL, 7 stages,
/// 6 new right-hand-side evaluations per accepted step.
pub static DOPRI5: Tableau = DOPRI5_TAB;

/// The coefficients of [`DOPRI5`] as a constant, so that the stepper specialized for it sees them
/// at compile time (zero entries drop out, the stage loops unroll).
const DOPRI5_TAB: Tableau = Tableau {
    name: "Dormand-Prince 5(4)",
    stages: 7,
    a: [
        [0.0; 7],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0, 0.0],
        [
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
            0.0,
            0.0,
        ],
        [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
            0.0,
        ],
    ],
    b: [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ],
    e: [
        35.0 / 384.0 - 5179.0 / 57600.0,
        0.0,
        500.0 / 1113.0 - 7571.0 / 16695.0,
        125.0 / 192.0 - 393.0 / 640.0,
        -2187.0 / 6784.0 + 92097.0 / 339200.0,
        11.0 / 84.0 - 187.0 / 2100.0,
        -1.0 / 40.0,
    ],
    c: [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    order: 5,
    embedded_order: 4,
    fsal: true,
    nystrom: None,
};

/// Bogacki–Shampine 3(2), FSAL, 4 stages, 3 new right-hand-side evaluations per accepted step.
/// Cheaper than [`DOPRI5`] at loose and moderate tolerances.
pub static BS32: Tableau = BS32_TAB;

/// The coefficients of [`BS32`] as a constant (see [`DOPRI5_TAB`]).
const BS32_TAB: Tableau = Tableau {
    name: "Bogacki-Shampine 3(2)",
    stages: 4,
    a: [
        [0.0; 7],
        [1.0 / 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 3.0 / 4.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0, 0.0, 0.0, 0.0],
        [0.0; 7],
        [0.0; 7],
        [0.0; 7],
    ],
    b: [2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0, 0.0, 0.0, 0.0],
    e: [
        2.0 / 9.0 - 7.0 / 24.0,
        1.0 / 3.0 - 1.0 / 4.0,
        4.0 / 9.0 - 1.0 / 3.0,
        -1.0 / 8.0,
        0.0,
        0.0,
        0.0,
    ],
    c: [0.0, 1.0 / 2.0, 3.0 / 4.0, 1.0, 0.0, 0.0, 0.0],
    order: 3,
    embedded_order: 2,
    fsal: true,
    nystrom: None,
};

/// A Runge–Kutta–Nyström 3(2) pair, FSAL, 4 stages, whose stages 2 and 3 sit at one position,
/// for a mechanical system q' = v, v' = a(t, q, v) ([`OdeSystem::POSITIONS`]). Where evaluating a
/// depends mostly on the position (the mass matrix and its factorization, the kinematics), the
/// third stage costs the velocity terms and a solve, so a step costs two position evaluations
/// instead of Bogacki–Shampine's three (and, with the first stage's solve at the cached state,
/// four solves in both).
///
/// The coefficients (derived in docs/DESIGN.md, checked in the tests): nodes c = (0, 2/3, 2/3, 1);
/// positions Q_2 = Q_3 = q + (2/3) h v + (2/9) h² a_1 and q_new = q + h v + h² (a_1/4 + a_2/8 +
/// a_3/8), which for a = a(q) is the classical two-stage RKN method of order 3; velocities by
/// Nyström's third-order Runge–Kutta weights, v_2 = v + (2/3) h a_1, v_3 = v + (2/3) h a_2,
/// v_new = v + h (a_1/4 + 3 a_2/8 + 3 a_3/8). The embedded second-order solution takes v̂ = v + h
/// (5 a_1/16 + 9 a_2/32 + 9 a_3/32 + a_4/8), with a_4 the FSAL stage at the new state (the same
/// leading error coefficient as Bogacki–Shampine's estimate); the positions' error estimate is
/// h Σ_j (b_j − b̂_j) v_j over the stage velocities, as for a first-order pair.
pub static RKN32: Tableau = RKN32_TAB;

/// The coefficients of [`RKN32`] as a constant (see [`DOPRI5_TAB`]).
const RKN32_TAB: Tableau = Tableau {
    name: "Runge-Kutta-Nystrom 3(2)",
    stages: 4,
    a: [
        [0.0; 7],
        [2.0 / 3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 2.0 / 3.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [1.0 / 4.0, 3.0 / 8.0, 3.0 / 8.0, 0.0, 0.0, 0.0, 0.0],
        [0.0; 7],
        [0.0; 7],
        [0.0; 7],
    ],
    b: [1.0 / 4.0, 3.0 / 8.0, 3.0 / 8.0, 0.0, 0.0, 0.0, 0.0],
    e: [
        1.0 / 4.0 - 5.0 / 16.0,
        3.0 / 8.0 - 9.0 / 32.0,
        3.0 / 8.0 - 9.0 / 32.0,
        -1.0 / 8.0,
        0.0,
        0.0,
        0.0,
    ],
    c: [0.0, 2.0 / 3.0, 2.0 / 3.0, 1.0, 0.0, 0.0, 0.0],
    order: 3,
    embedded_order: 2,
    fsal: true,
    nystrom: Some(Nystrom {
        abar: [
            [0.0; 7],
            [2.0 / 9.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [2.0 / 9.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [1.0 / 4.0, 1.0 / 8.0, 1.0 / 8.0, 0.0, 0.0, 0.0, 0.0],
            [0.0; 7],
            [0.0; 7],
            [0.0; 7],
        ],
        bbar: [1.0 / 4.0, 1.0 / 8.0, 1.0 / 8.0, 0.0, 0.0, 0.0, 0.0],
    }),
};

/// Kutta's third-order Runge–Kutta method in Nyström form, with an embedded second-order
/// solution: a 3(2) pair of 3 stages, not FSAL, whose last stage sits at the position of the new
/// state, for a mechanical system q' = v, v' = a(t, q, v) ([`OdeSystem::POSITIONS`]).
///
/// The third stage is at (q_new, v_3) and the next step's first stage at (q_new, v_new): where an
/// evaluation depends mostly on the position (the mass matrix and its factorization, the
/// kinematics), that first stage costs the velocity terms and a solve. A step then costs two
/// position evaluations, one velocity update and three solves, as a step of [`RKN32`] within one
/// call does; but where the inputs change at every call (a co-simulation step), [`RKN32`]'s
/// first stage is its FSAL stage again with the new inputs (a further partial evaluation and a
/// fourth solve), and this pair's is not: it is evaluated when the step starts, with whatever
/// inputs hold then, so new inputs do not make it be evaluated twice.
///
/// The coefficients (derived in docs/DESIGN.md, checked in the tests): nodes c = (0, 1/2, 1);
/// velocities by Kutta's weights, v_2 = v + h a_1 / 2, v_3 = v + h (2 a_2 − a_1), v_new = v +
/// h (a_1 + 4 a_2 + a_3)/6; positions Q_2 = q + h v / 2 + h² a_1 / 8 and Q_3 = q_new = q + h v +
/// h² (a_1/6 + a_2/3). The embedded solution v̂ = v + h (a_1 + 10 a_2 + a_3)/12 is of second order,
/// with the same magnitude of leading error coefficient as Bogacki–Shampine's estimate (1/48 for a
/// quadrature);
/// the positions' error estimate is h Σ_j (b_j − b̂_j) v_j over the stage velocities, as for a
/// first-order pair.
pub static KN32: Tableau = KN32_TAB;

/// The coefficients of [`KN32`] as a constant (see [`DOPRI5_TAB`]).
const KN32_TAB: Tableau = Tableau {
    name: "Kutta-Nystrom 3(2)",
    stages: 3,
    a: [
        [0.0; 7],
        [1.0 / 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [-1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0; 7],
        [0.0; 7],
        [0.0; 7],
        [0.0; 7],
    ],
    b: [1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0, 0.0, 0.0, 0.0, 0.0],
    e: [
        1.0 / 6.0 - 1.0 / 12.0,
        2.0 / 3.0 - 5.0 / 6.0,
        1.0 / 6.0 - 1.0 / 12.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    c: [0.0, 1.0 / 2.0, 1.0, 0.0, 0.0, 0.0, 0.0],
    order: 3,
    embedded_order: 2,
    fsal: false,
    nystrom: Some(Nystrom {
        abar: [
            [0.0; 7],
            [1.0 / 8.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [1.0 / 6.0, 1.0 / 3.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0; 7],
            [0.0; 7],
            [0.0; 7],
            [0.0; 7],
        ],
        bbar: [1.0 / 6.0, 1.0 / 3.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    }),
};

/// Settings of the adaptive stepper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveSettings {
    /// Relative tolerance (1).
    pub rtol: f64,
    /// Absolute tolerance, in the units of each state component.
    pub atol: f64,
    /// Largest internal step in s (`f64::INFINITY` for none).
    pub max_step: f64,
    /// Largest number of internal steps (accepted + rejected) in one call of `advance_to`.
    pub max_steps: u64,
}

impl Default for AdaptiveSettings {
    fn default() -> Self {
        AdaptiveSettings {
            rtol: 1e-6,
            atol: 1e-9,
            max_step: f64::INFINITY,
            max_steps: 100_000,
        }
    }
}

impl AdaptiveSettings {
    /// The settings of a model's solver parameters: the relative tolerance `rtol` (the
    /// importer's, when it gave one to fmi2SetupExperiment), the parameter `atol`, capped at
    /// `rtol` so that a tolerance tighter than the default atol still takes effect, the largest
    /// step, and the step budget per call (a negative budget counts as 0 and fails validation).
    pub fn from_parameters(rtol: f64, atol: f64, max_step: f64, max_steps: f64) -> Self {
        AdaptiveSettings {
            rtol,
            atol: atol.min(rtol),
            max_step,
            max_steps: max_steps.max(0.0) as u64,
        }
    }

    /// Checks that the settings can be used: tolerances positive and finite, max_step positive,
    /// max_steps at least 1.
    pub fn validate(&self) -> Result<(), IntegratorError> {
        let bad = |reason| Err(IntegratorError::InvalidSettings { reason });
        if !(self.rtol.is_finite() && self.rtol > 0.0) {
            return bad("rtol must be positive and finite");
        }
        if !(self.atol.is_finite() && self.atol > 0.0) {
            return bad("atol must be positive and finite");
        }
        if !(self.max_step > 0.0) {
            return bad("max_step must be positive");
        }
        if self.max_steps == 0 {
            return bad("max_steps must be at least 1");
        }
        Ok(())
    }
}

const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 5.0;
/// A step lands on the end of the interval when the proposal reaches within this factor of it.
const STRETCH: f64 = 1.1;

/// An adaptive embedded Runge–Kutta stepper.
///
/// Its full state is `t`, `x`, the step size proposed for the next step, and the FSAL stage
/// `f(t, x)` when it is known: [`AdaptiveStepper::save`] and [`AdaptiveStepper::restore`] carry all
/// of them, so that a restored stepper continues bit-identically.
#[derive(Debug, Clone)]
pub struct AdaptiveStepper<const N: usize> {
    method: &'static Tableau,
    settings: AdaptiveSettings,
    t: f64,
    x: SVector<f64, N>,
    /// Proposed size of the next step in s; 0 when unknown (then an initial step is estimated).
    h_next: f64,
    /// `k[0]` holds f(t, x) when `fsal_valid`.
    k: [SVector<f64, N>; 7],
    /// Stage state buffer; after a rejected step it holds nothing of value.
    y: SVector<f64, N>,
    fsal_valid: bool,
    stats: Stats,
}

/// Everything an [`AdaptiveStepper`] needs to continue exactly where it was.
#[derive(Debug, Clone, PartialEq)]
pub struct AdaptiveSnapshot<const N: usize> {
    /// Time in s.
    pub t: f64,
    /// State.
    pub x: SVector<f64, N>,
    /// Proposed next step in s (0 = unknown).
    pub h_next: f64,
    /// The FSAL stage f(t, x), if known.
    pub fsal: Option<SVector<f64, N>>,
    /// Statistics.
    pub stats: Stats,
}

impl<const N: usize> AdaptiveStepper<N> {
    /// A stepper at `(t0, x0)` using `method`.
    pub fn new(
        method: &'static Tableau,
        settings: AdaptiveSettings,
        t0: f64,
        x0: SVector<f64, N>,
    ) -> Result<Self, IntegratorError> {
        settings.validate()?;
        Ok(AdaptiveStepper {
            method,
            settings,
            t: t0,
            x: x0,
            h_next: 0.0,
            k: [SVector::zeros(); 7],
            y: SVector::zeros(),
            fsal_valid: false,
            stats: Stats::default(),
        })
    }

    /// The method in use.
    pub fn method(&self) -> &'static Tableau {
        self.method
    }

    /// The settings in use.
    pub fn settings(&self) -> &AdaptiveSettings {
        &self.settings
    }

    /// Proposed size of the next internal step in s (0 when not yet known).
    pub fn h_next(&self) -> f64 {
        self.h_next
    }

    /// Mutable statistics, e.g. to reset them.
    pub fn stats_mut(&mut self) -> &mut Stats {
        &mut self.stats
    }

    /// The first stage of the next step, f(t, x), when it is known (after a step of an FSAL pair
    /// whose right-hand side has not been invalidated since).
    pub fn fsal_stage(&self) -> Option<&SVector<f64, N>> {
        self.fsal_valid.then_some(&self.k[0])
    }

    /// Continues with another embedded pair from the current `(t, x)`: keeps the FSAL stage
    /// f(t, x) (it does not depend on the method), the statistics and the settings; the proposed
    /// next step becomes `h_next` (0: estimate one at the next call). Returns the proposal of the
    /// method it leaves.
    pub fn switch_method(&mut self, method: &'static Tableau, h_next: f64) -> f64 {
        self.method = method;
        std::mem::replace(&mut self.h_next, h_next)
    }

    /// The complete state of the stepper.
    pub fn save(&self) -> AdaptiveSnapshot<N> {
        AdaptiveSnapshot {
            t: self.t,
            x: self.x,
            h_next: self.h_next,
            fsal: self.fsal_valid.then_some(self.k[0]),
            stats: self.stats,
        }
    }

    /// Restores a state saved by [`AdaptiveStepper::save`].
    pub fn restore(&mut self, s: &AdaptiveSnapshot<N>) {
        self.t = s.t;
        self.x = s.x;
        self.h_next = s.h_next;
        match s.fsal {
            Some(k0) => {
                self.k[0] = k0;
                self.fsal_valid = true;
            }
            None => self.fsal_valid = false,
        }
        self.stats = s.stats;
    }

    fn eval<S: OdeSystem<N>>(
        &mut self,
        sys: &mut S,
        t: f64,
        x: &SVector<f64, N>,
        stage: usize,
    ) -> Result<(), ModelError> {
        self.stats.rhs_evals += 1;
        // On an error the stage holds garbage; callers then discard it.
        sys.rhs(t, x, &mut self.k[stage])
    }

    /// Weighted RMS norm of `v` with scale atol + rtol·max(|x|, |y|).
    fn error_norm(&self, v: &SVector<f64, N>, x: &SVector<f64, N>, y: &SVector<f64, N>) -> f64 {
        let mut sum = 0.0;
        for i in 0..N {
            let sc = self.settings.atol + self.settings.rtol * x[i].abs().max(y[i].abs());
            let r = v[i] / sc;
            sum += r * r;
        }
        (sum / N as f64).sqrt()
    }

    /// Initial step estimate of Hairer, Nørsett & Wanner (II.4), one extra evaluation.
    fn initial_step<S: OdeSystem<N>>(&mut self, sys: &mut S, span: f64) -> Result<f64, ModelError> {
        let x0 = self.x;
        let f0 = self.k[0];
        let d0 = self.error_norm(&x0, &x0, &x0);
        let d1 = self.error_norm(&f0, &x0, &x0);
        let h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        let h0 = h0.min(span).min(self.settings.max_step);
        let x1 = x0 + f0 * h0;
        let t1 = self.t + h0;
        self.stats.rhs_evals += 1;
        let mut f1 = SVector::<f64, N>::zeros();
        sys.rhs(t1, &x1, &mut f1)?;
        let d2 = self.error_norm(&(f1 - f0), &x0, &x0) / h0;
        let p = self.method.embedded_order as f64 + 1.0;
        let h1 = if d1.max(d2) <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / d1.max(d2)).powf(1.0 / p)
        };
        Ok((100.0 * h0).min(h1).min(span).min(self.settings.max_step))
    }
}

/// err^(−expo) with expo = 1/(embedded_order + 1): a cube root for a 3(2) pair (cheaper than a
/// general power).
#[inline(always)]
fn step_factor(err: f64, embedded_order: u32, expo: f64) -> f64 {
    if embedded_order == 2 && (1e-9..=1e9).contains(&err) {
        inv_cbrt(err)
    } else {
        err.powf(-expo)
    }
}

/// x^(−1/3) for x in [1e-9, 1e9], to a relative 2e-5: a first guess from the exponent bits
/// (4 % off at most) and two Newton steps y ← y (4 − x y³)/3, which need no division. Cheaper
/// than `powf` or `cbrt`, and on the path from one step to the next, so short matters; a
/// step-size factor (times a safety factor of 0.9, clamped to [0.2, 5]) needs no more accuracy.
#[inline(always)]
fn inv_cbrt(x: f64) -> f64 {
    // (4/3) · (1023 − σ) · 2^52 with σ = 0.0450465 (the mean of log2(1 + m) − m).
    const MAGIC: u64 = 0x553F_09FC_6DA4_4800;
    let mut y = f64::from_bits(MAGIC - x.to_bits() / 3);
    for _ in 0..2 {
        y *= (4.0 - x * y * y * y) * (1.0 / 3.0);
    }
    y
}

/// `out = x + Σ_j coef_j k_j` over the stages j < n whose tableau entry `pattern_j` is not zero,
/// accumulated element by element in the order of j (the same operations, hence the same
/// rounding, as adding the scaled vectors one after the other).
#[inline(always)]
fn combine<const N: usize>(
    out: &mut SVector<f64, N>,
    x: &SVector<f64, N>,
    k: &[SVector<f64, N>; 7],
    coef: &[f64; 7],
    pattern: &[f64; 7],
    n: usize,
) {
    // Element by element, the stages innermost: the same additions in the same order as adding
    // the scaled vectors one after the other, without storing the partial sums (the element loop
    // vectorizes, the stage loop unrolls when `n` and `pattern` are constants).
    let out = out.as_mut_slice();
    let x = x.as_slice();
    for e in 0..N {
        let mut o = x[e];
        for j in 0..n {
            if pattern[j] != 0.0 {
                o += k[j][e] * coef[j];
            }
        }
        out[e] = o;
    }
}

/// The positions of a Nyström stage state: `out[e] = x[e] + ch·x[p + e] + Σ_j (h² abar_j) k_j[p + e]`
/// for e < p, over the stages j < n with abar_j ≠ 0 (the velocities and other states are left as
/// [`combine`] wrote them).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn nystrom_positions<const N: usize>(
    out: &mut SVector<f64, N>,
    x: &SVector<f64, N>,
    k: &[SVector<f64, N>; 7],
    ch: f64,
    h: f64,
    abar: &[f64; 7],
    n: usize,
    p: usize,
) {
    let h2 = h * h;
    let mut coef = [0.0; 7];
    for j in 0..n {
        coef[j] = h2 * abar[j];
    }
    let out = out.as_mut_slice();
    let x = x.as_slice();
    for e in 0..p {
        let mut o = x[e] + ch * x[p + e];
        for j in 0..n {
            if abar[j] != 0.0 {
                o += k[j][p + e] * coef[j];
            }
        }
        out[e] = o;
    }
}

/// Weighted RMS norm of the error estimate Σ_j coef_j k_j (over the j with `pattern_j` ≠ 0,
/// accumulated from zero in the order of j) with scale atol + rtol·max(|x|, |y|).
#[inline(always)]
fn error_norm<const N: usize>(
    settings: &AdaptiveSettings,
    k: &[SVector<f64, N>; 7],
    coef: &[f64; 7],
    pattern: &[f64; 7],
    n: usize,
    x: &SVector<f64, N>,
    y: &SVector<f64, N>,
) -> f64 {
    // The scaled squares element by element (that loop vectorizes), then summed in four
    // partial sums (element e into sum e mod 4, one vector accumulator), added at the end.
    let (x, y) = (x.as_slice(), y.as_slice());
    let mut sq = [0.0; N];
    for e in 0..N {
        let mut v = 0.0;
        for j in 0..n {
            if pattern[j] != 0.0 {
                v += k[j][e] * coef[j];
            }
        }
        let sc = settings.atol + settings.rtol * x[e].abs().max(y[e].abs());
        let r = v / sc;
        sq[e] = r * r;
    }
    let mut acc = [0.0; 4];
    let mut chunks = sq.chunks_exact(4);
    for c in &mut chunks {
        for l in 0..4 {
            acc[l] += c[l];
        }
    }
    for (l, r) in chunks.remainder().iter().enumerate() {
        acc[l] += r;
    }
    let sum = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    (sum / N as f64).sqrt()
}

impl<const N: usize> Stepper<N> for AdaptiveStepper<N> {
    fn t(&self) -> f64 {
        self.t
    }

    fn x(&self) -> &SVector<f64, N> {
        &self.x
    }

    fn reset_to(&mut self, t: f64, x: SVector<f64, N>) {
        self.t = t;
        self.x = x;
        self.fsal_valid = false;
    }

    fn invalidate_rhs_cache(&mut self) {
        self.fsal_valid = false;
    }

    fn stats(&self) -> &Stats {
        &self.stats
    }

    // Inlined into its caller, so that a caller compiled with more CPU features (AVX) compiles
    // the stage arithmetic with them too.
    #[inline(always)]
    fn advance_to<S: OdeSystem<N>>(
        &mut self,
        sys: &mut S,
        t_end: f64,
    ) -> Result<(), IntegratorError> {
        // The two built-in pairs get a copy of the stepper specialized for their coefficients;
        // the same operations in the same order as the general one, hence the same bits.
        if std::ptr::eq(self.method, &BS32) {
            self.advance_with::<S, 4>(sys, t_end, &BS32_TAB)
        } else if std::ptr::eq(self.method, &DOPRI5) {
            self.advance_with::<S, 7>(sys, t_end, &DOPRI5_TAB)
        } else if std::ptr::eq(self.method, &RKN32) {
            self.advance_with::<S, 4>(sys, t_end, &RKN32_TAB)
        } else if std::ptr::eq(self.method, &KN32) {
            self.advance_with::<S, 3>(sys, t_end, &KN32_TAB)
        } else {
            let tab = self.method;
            self.advance_with::<S, 0>(sys, t_end, tab)
        }
    }
}

impl<const N: usize> AdaptiveStepper<N> {
    /// Stage `i` of `s` of a step of size `h` from `(t, x)`: its state in `self.y`
    /// (x + Σ_j (h a_ij) k_j element by element, the positions of a Nyström pair as it says),
    /// its derivative in `self.k[i]`. The last stage of an FSAL pair is at the end of the step
    /// (`t_end` when `last`).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn stage<S: OdeSystem<N>>(
        &mut self,
        sys: &mut S,
        tab: &Tableau,
        i: usize,
        s: usize,
        h: f64,
        last: bool,
        t_end: f64,
    ) -> Result<(), ModelError> {
        let mut coef = [0.0; 7];
        for j in 0..i {
            coef[j] = h * tab.a[i][j];
        }
        combine(&mut self.y, &self.x, &self.k, &coef, &tab.a[i], i);
        if let Some(ny) = &tab.nystrom {
            let ch = tab.c[i] * h;
            nystrom_positions(
                &mut self.y,
                &self.x,
                &self.k,
                ch,
                h,
                &ny.abar[i],
                i,
                S::POSITIONS,
            );
        }
        let ti = if tab.fsal && i == s - 1 {
            if last {
                t_end
            } else {
                self.t + h
            }
        } else {
            self.t + tab.c[i] * h
        };
        self.stats.rhs_evals += 1;
        sys.rhs(ti, &self.y, &mut self.k[i])
    }

    /// [`Stepper::advance_to`] with the tableau `tab` of `STAGES` stages (0: `tab.stages`, known
    /// at run time only).
    #[inline(always)]
    fn advance_with<S: OdeSystem<N>, const STAGES: usize>(
        &mut self,
        sys: &mut S,
        t_end: f64,
        tab: &Tableau,
    ) -> Result<(), IntegratorError> {
        if !t_end.is_finite() || t_end < self.t {
            return Err(IntegratorError::InvalidTarget { t: self.t, t_end });
        }
        if tab.nystrom.is_some() && (S::POSITIONS == 0 || 2 * S::POSITIONS > N) {
            return Err(IntegratorError::InvalidSettings {
                reason: "a Runge-Kutta-Nystrom pair needs a system of positions and velocities",
            });
        }
        if t_end == self.t {
            return Ok(());
        }
        let s = if STAGES == 0 { tab.stages } else { STAGES };
        let expo = 1.0 / (tab.embedded_order as f64 + 1.0);
        let mut steps_this_call: u64 = 0;
        let mut last_model_error: Option<ModelError> = None;

        if !self.fsal_valid {
            let t = self.t;
            self.stats.rhs_evals += 1;
            sys.rhs(t, &self.x, &mut self.k[0])
                .map_err(|source| IntegratorError::Model { t, source })?;
            self.fsal_valid = true;
        }
        if !(self.h_next > 0.0) {
            let span = t_end - self.t;
            let t = self.t;
            self.h_next = self
                .initial_step(sys, span)
                .map_err(|source| IntegratorError::Model { t, source })?;
        }

        loop {
            let remaining = t_end - self.t;
            let mut h = self.h_next.min(self.settings.max_step);
            let unclipped = h;
            // Land exactly: take the rest when the proposal reaches within 10 % of it (as
            // MATLAB's ode45 does; the step-size factor's safety margin of 0.9 covers the
            // stretch), so that neither a sliver step nor a second step for the last tenth of
            // the interval is left. Not beyond the largest step, except by the rounding of an
            // interval made of max_step-long steps (a hair: a sliver step would follow).
            let last = h >= remaining * (1.0 - 1e-12)
                || (h * STRETCH >= remaining
                    && remaining * (1.0 - 1e-12) <= self.settings.max_step);
            if last {
                h = remaining;
            }
            let h_min = 16.0 * f64::EPSILON * self.t.abs().max(t_end.abs()).max(1.0);
            if h < h_min && !last {
                return Err(match last_model_error {
                    Some(source) => IntegratorError::Model { t: self.t, source },
                    None => IntegratorError::StepSizeTooSmall { t: self.t, h },
                });
            }
            if steps_this_call >= self.settings.max_steps {
                return Err(IntegratorError::MaxStepsExceeded {
                    t: self.t,
                    max_steps: self.settings.max_steps,
                });
            }
            steps_this_call += 1;

            // Stages 1..s-1 (stage 0 is the FSAL value f(t, x)). The stage states are built in
            // `self.y`, element by element in the order x + Σ_j (h a_ij) k_j, and the last one of
            // an FSAL pair is the new state.
            let stages = if STAGES == 0 {
                (1..s).try_for_each(|i| self.stage(sys, tab, i, s, h, last, t_end))
            } else {
                // One copy per stage, so that each sees its coefficients as constants (a loop
                // over the stages is not always unrolled).
                let mut r = Ok(());
                macro_rules! stage {
                    ($i:literal) => {
                        if $i < s && r.is_ok() {
                            r = self.stage(sys, tab, $i, s, h, last, t_end);
                        }
                    };
                }
                stage!(1);
                stage!(2);
                stage!(3);
                stage!(4);
                stage!(5);
                stage!(6);
                r
            };
            let stage_err = stages.err();
            if let Some(e) = stage_err {
                // A trial stage left the physical region: the step is too long. Shrink hard.
                self.stats.rejected += 1;
                last_model_error = Some(e);
                self.h_next = h * 0.25;
                continue;
            }
            if !tab.fsal {
                let mut coef = [0.0; 7];
                for j in 0..s {
                    coef[j] = h * tab.b[j];
                }
                // All weights, zero ones included, as the vector form y = x + Σ_j (h b_j) k_j.
                combine(&mut self.y, &self.x, &self.k, &coef, &[1.0; 7], s);
                if let Some(ny) = &tab.nystrom {
                    nystrom_positions::<N>(
                        &mut self.y,
                        &self.x,
                        &self.k,
                        h,
                        h,
                        &ny.bbar,
                        s,
                        S::POSITIONS,
                    );
                }
            }
            let mut ecoef = [0.0; 7];
            for j in 0..s {
                ecoef[j] = h * tab.e[j];
            }
            let err = error_norm(&self.settings, &self.k, &ecoef, &tab.e, s, &self.x, &self.y);
            if err.is_finite() && err <= 1.0 {
                self.stats.accepted += 1;
                self.t = if last { t_end } else { self.t + h };
                // Copies, not swaps: `y` and the last stage are scratch from here on.
                self.x = self.y;
                if tab.fsal {
                    // k[s-1] = f(t + h, x_new) is the next step's first stage.
                    self.k[0] = self.k[s - 1];
                } else {
                    self.fsal_valid = false;
                }
                let fac = if err == 0.0 {
                    FAC_MAX
                } else {
                    (SAFETY * step_factor(err, tab.embedded_order, expo)).clamp(FAC_MIN, FAC_MAX)
                };
                // A final step shortened to land on t_end says little about the step the
                // solution allows: keep the proposal it was shortened from, when that is longer.
                self.h_next = if last {
                    (h * fac).max(unclipped)
                } else {
                    h * fac
                };
                last_model_error = None;
                // The next step's first stage f(t, x): evaluated here when another step of this
                // call follows; after the call's last step at the start of the next call, where
                // an importer's new inputs would otherwise make it be evaluated twice.
                if !tab.fsal && !last {
                    let (t, x) = (self.t, self.x);
                    self.eval(sys, t, &x, 0)
                        .map_err(|source| IntegratorError::Model { t, source })?;
                    self.fsal_valid = true;
                }
                if last {
                    return Ok(());
                }
            } else {
                self.stats.rejected += 1;
                let fac = if err.is_finite() {
                    (SAFETY * step_factor(err, tab.embedded_order, expo)).clamp(FAC_MIN, 1.0)
                } else {
                    FAC_MIN
                };
                self.h_next = h * fac;
            }
        }
    }
}

/// The classical fourth-order Runge–Kutta method with a fixed step `h`. A call of
/// [`Stepper::advance_to`] divides `[t, t_end]` into `ceil((t_end − t)/h)` equal steps, so it lands
/// exactly.
#[derive(Debug, Clone)]
pub struct Rk4Stepper<const N: usize> {
    h: f64,
    t: f64,
    x: SVector<f64, N>,
    stats: Stats,
}

impl<const N: usize> Rk4Stepper<N> {
    /// A fixed-step RK4 stepper with step `h` (s) starting at `(t0, x0)`.
    pub fn new(h: f64, t0: f64, x0: SVector<f64, N>) -> Result<Self, IntegratorError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(IntegratorError::InvalidSettings {
                reason: "RK4 step must be positive and finite",
            });
        }
        Ok(Rk4Stepper {
            h,
            t: t0,
            x: x0,
            stats: Stats::default(),
        })
    }

    /// The nominal step in s.
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Mutable statistics.
    pub fn stats_mut(&mut self) -> &mut Stats {
        &mut self.stats
    }

    /// One RK4 step of size `h` from `(t, x)`.
    pub fn single_step<S: OdeSystem<N>>(
        sys: &mut S,
        stats: &mut Stats,
        t: f64,
        x: &SVector<f64, N>,
        h: f64,
    ) -> Result<SVector<f64, N>, ModelError> {
        let mut k1 = SVector::zeros();
        let mut k2 = SVector::zeros();
        let mut k3 = SVector::zeros();
        let mut k4 = SVector::zeros();
        sys.rhs(t, x, &mut k1)?;
        sys.rhs(t + 0.5 * h, &(x + k1 * (0.5 * h)), &mut k2)?;
        sys.rhs(t + 0.5 * h, &(x + k2 * (0.5 * h)), &mut k3)?;
        sys.rhs(t + h, &(x + k3 * h), &mut k4)?;
        stats.rhs_evals += 4;
        stats.accepted += 1;
        Ok(x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0))
    }
}

impl<const N: usize> Stepper<N> for Rk4Stepper<N> {
    fn t(&self) -> f64 {
        self.t
    }

    fn x(&self) -> &SVector<f64, N> {
        &self.x
    }

    fn reset_to(&mut self, t: f64, x: SVector<f64, N>) {
        self.t = t;
        self.x = x;
    }

    fn invalidate_rhs_cache(&mut self) {}

    fn stats(&self) -> &Stats {
        &self.stats
    }

    fn advance_to<S: OdeSystem<N>>(
        &mut self,
        sys: &mut S,
        t_end: f64,
    ) -> Result<(), IntegratorError> {
        if !t_end.is_finite() || t_end < self.t {
            return Err(IntegratorError::InvalidTarget { t: self.t, t_end });
        }
        let t0 = self.t;
        let span = t_end - t0;
        if span == 0.0 {
            return Ok(());
        }
        let n = ((span / self.h) * (1.0 - 1e-12)).ceil().max(1.0) as u64;
        let h = span / n as f64;
        for i in 0..n {
            let t = if i == 0 {
                t0
            } else {
                t0 + span * (i as f64 / n as f64)
            };
            let x = Self::single_step(sys, &mut self.stats, t, &self.x, h)
                .map_err(|source| IntegratorError::Model { t, source })?;
            self.x = x;
            self.t = if i + 1 == n {
                t_end
            } else {
                t0 + span * ((i + 1) as f64 / n as f64)
            };
        }
        Ok(())
    }
}

/// Either kind of stepper, as the models hold them, with its complete state as f64 words for
/// saved FMU states.
#[derive(Debug, Clone)]
pub enum Integrator<const N: usize> {
    /// An adaptive embedded pair.
    Adaptive(AdaptiveStepper<N>),
    /// Fixed-step RK4.
    Rk4(Rk4Stepper<N>),
}

/// The `solver` parameter of the models: which stepper integrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolverChoice {
    /// A lower-order pair to start with for rtol ≥ [`SolverChoice::AUTO_BS32_MIN_RTOL`]
    /// (Bogacki–Shampine 3(2), or Kutta–Nyström 3(2) where the model says; a model may then
    /// switch by cost; its docs say), else Dormand–Prince 5(4).
    Auto = 0,
    /// Dormand–Prince 5(4).
    Dopri5 = 1,
    /// Bogacki–Shampine 3(2).
    Bs32 = 2,
    /// Fixed-step RK4 with step `solver_max_step`.
    Rk4 = 3,
    /// The Runge–Kutta–Nyström 3(2) pair [`RKN32`] (a mechanical system only).
    Rkn32 = 4,
    /// The Kutta–Nyström 3(2) pair [`KN32`] (a mechanical system only).
    Kn32 = 5,
}

impl SolverChoice {
    /// Below this relative tolerance `Auto` uses Dormand–Prince 5(4): a tight tolerance asks for
    /// accuracy, and at equal tolerance the 5(4) pair is the more accurate one. At and above it
    /// `Auto` starts on a lower-order pair: Bogacki–Shampine 3(2) (hence the name) in KneeExo4Bar,
    /// Kutta–Nyström 3(2) in PassiveExo5.
    pub const AUTO_BS32_MIN_RTOL: f64 = 1e-7;

    /// From the Integer parameter value; None for anything but 0, 1, 2, 3, 4, 5.
    pub fn from_code(code: f64) -> Option<Self> {
        if code.fract() != 0.0 {
            return None;
        }
        match code as i64 {
            0 => Some(SolverChoice::Auto),
            1 => Some(SolverChoice::Dopri5),
            2 => Some(SolverChoice::Bs32),
            3 => Some(SolverChoice::Rk4),
            4 => Some(SolverChoice::Rkn32),
            5 => Some(SolverChoice::Kn32),
            _ => None,
        }
    }
}

impl<const N: usize> Integrator<N> {
    /// Number of words [`Integrator::save_words`] writes: kind, t, x, h, FSAL flag, FSAL stage,
    /// statistics (3), settings (4).
    pub const WORDS: usize = 2 * N + 11;

    /// The stepper `choice` asks for, at `(t0, x0)`: RK4 with the step `settings.max_step`;
    /// `Auto` starts with the lower-order pair `auto_low` ([`BS32`], or [`KN32`] for a model
    /// whose evaluations reuse their position part) for rtol ≥
    /// [`SolverChoice::AUTO_BS32_MIN_RTOL`] and Dormand–Prince 5(4) below.
    pub fn for_choice(
        choice: SolverChoice,
        auto_low: &'static Tableau,
        settings: AdaptiveSettings,
        t0: f64,
        x0: SVector<f64, N>,
    ) -> Result<Self, IntegratorError> {
        Ok(match choice {
            SolverChoice::Rk4 => Integrator::Rk4(Rk4Stepper::new(settings.max_step, t0, x0)?),
            SolverChoice::Dopri5 => {
                Integrator::Adaptive(AdaptiveStepper::new(&DOPRI5, settings, t0, x0)?)
            }
            SolverChoice::Bs32 => {
                Integrator::Adaptive(AdaptiveStepper::new(&BS32, settings, t0, x0)?)
            }
            SolverChoice::Rkn32 => {
                Integrator::Adaptive(AdaptiveStepper::new(&RKN32, settings, t0, x0)?)
            }
            SolverChoice::Kn32 => {
                Integrator::Adaptive(AdaptiveStepper::new(&KN32, settings, t0, x0)?)
            }
            SolverChoice::Auto => {
                let tab = if settings.rtol >= SolverChoice::AUTO_BS32_MIN_RTOL {
                    auto_low
                } else {
                    &DOPRI5
                };
                Integrator::Adaptive(AdaptiveStepper::new(tab, settings, t0, x0)?)
            }
        })
    }

    /// Current time in s.
    pub fn t(&self) -> f64 {
        match self {
            Integrator::Adaptive(st) => st.t(),
            Integrator::Rk4(st) => st.t(),
        }
    }

    /// Step statistics.
    pub fn stats(&self) -> Stats {
        match self {
            Integrator::Adaptive(st) => *st.stats(),
            Integrator::Rk4(st) => *st.stats(),
        }
    }

    /// Appends the complete state ([`Integrator::WORDS`] words; kind 1 Dormand–Prince 5(4),
    /// 2 Bogacki–Shampine 3(2), 3 RK4, 4 Runge–Kutta–Nyström 3(2), 5 Kutta–Nyström 3(2)).
    pub fn save_words(&self, out: &mut Vec<f64>) {
        match self {
            Integrator::Adaptive(st) => {
                let s = st.save();
                out.push(if std::ptr::eq(st.method(), &DOPRI5) {
                    1.0
                } else if std::ptr::eq(st.method(), &RKN32) {
                    4.0
                } else if std::ptr::eq(st.method(), &KN32) {
                    5.0
                } else {
                    2.0
                });
                out.push(s.t);
                out.extend(s.x.iter());
                out.push(s.h_next);
                out.push(if s.fsal.is_some() { 1.0 } else { 0.0 });
                out.extend(s.fsal.unwrap_or_else(SVector::zeros).iter());
                out.extend([
                    s.stats.accepted as f64,
                    s.stats.rejected as f64,
                    s.stats.rhs_evals as f64,
                ]);
                let c = st.settings();
                out.extend([c.rtol, c.atol, c.max_step, c.max_steps as f64]);
            }
            Integrator::Rk4(st) => {
                out.push(3.0);
                out.push(st.t());
                out.extend(st.x().iter());
                out.push(st.h());
                out.push(0.0);
                out.extend(SVector::<f64, N>::zeros().iter());
                let s = st.stats();
                out.extend([s.accepted as f64, s.rejected as f64, s.rhs_evals as f64]);
                out.extend([0.0, 0.0, st.h(), 1.0]);
            }
        }
    }

    /// Rebuilds a stepper from words written by [`Integrator::save_words`]; `None` for words of
    /// the wrong length, an unknown kind, non-integer or negative counters, or invalid settings.
    pub fn restore_words(w: &[f64]) -> Option<Self> {
        if w.len() != Self::WORDS || w.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let kind = w[0];
        let t = w[1];
        let x = SVector::<f64, N>::from_column_slice(&w[2..2 + N]);
        let h = w[2 + N];
        let has_fsal = w[3 + N] != 0.0;
        let fsal = SVector::<f64, N>::from_column_slice(&w[4 + N..4 + 2 * N]);
        let st = &w[4 + 2 * N..7 + 2 * N];
        if st.iter().any(|v| *v < 0.0 || v.fract() != 0.0) {
            return None;
        }
        let stats = Stats {
            accepted: st[0] as u64,
            rejected: st[1] as u64,
            rhs_evals: st[2] as u64,
        };
        let c = &w[7 + 2 * N..11 + 2 * N];
        let settings = AdaptiveSettings {
            rtol: c[0],
            atol: c[1],
            max_step: c[2],
            max_steps: c[3] as u64,
        };
        if kind == 1.0 || kind == 2.0 || kind == 4.0 || kind == 5.0 {
            let tab = if kind == 1.0 {
                &DOPRI5
            } else if kind == 4.0 {
                &RKN32
            } else if kind == 5.0 {
                &KN32
            } else {
                &BS32
            };
            let mut a = AdaptiveStepper::new(tab, settings, t, x).ok()?;
            a.restore(&AdaptiveSnapshot {
                t,
                x,
                h_next: h,
                fsal: has_fsal.then_some(fsal),
                stats,
            });
            Some(Integrator::Adaptive(a))
        } else if kind == 3.0 {
            let mut r = Rk4Stepper::new(h, t, x).ok()?;
            *r.stats_mut() = stats;
            Some(Integrator::Rk4(r))
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector1;

    #[test]
    fn a_tight_importer_tolerance_caps_the_absolute_one() {
        let s = AdaptiveSettings::from_parameters(1e-10, 1e-8, 0.01, 300.0);
        assert_eq!(
            (s.rtol, s.atol, s.max_step, s.max_steps),
            (1e-10, 1e-10, 0.01, 300)
        );
        let s = AdaptiveSettings::from_parameters(1e-6, 1e-8, 0.01, -3.0);
        assert_eq!((s.atol, s.max_steps), (1e-8, 0));
        assert!(s.validate().is_err(), "no step budget");
    }

    #[test]
    fn inverse_cube_root_is_accurate_over_its_range() {
        let mut worst: f64 = 0.0;
        let mut x: f64 = 1e-9;
        while x <= 1e9 {
            let exact = x.powf(-1.0 / 3.0);
            worst = worst.max((inv_cbrt(x) - exact).abs() / exact);
            x *= 1.0137;
        }
        assert!(worst < 2e-5, "worst relative error {worst:e}");
        assert_eq!(step_factor(2.0, 4, 0.2), 2f64.powf(-0.2));
        assert_eq!(step_factor(1e-12, 2, 1.0 / 3.0), 1e-12f64.powf(-1.0 / 3.0));
    }

    /// x' = −k x, x(0) = 1.
    struct Decay {
        k: f64,
    }
    impl OdeSystem<1> for Decay {
        fn rhs(
            &mut self,
            _t: f64,
            x: &Vector1<f64>,
            dx: &mut Vector1<f64>,
        ) -> Result<(), ModelError> {
            dx[0] = -self.k * x[0];
            Ok(())
        }
    }

    /// Harmonic oscillator x'' = −w² x with known solution cos(w t).
    struct Oscillator {
        w: f64,
    }
    impl OdeSystem<2> for Oscillator {
        fn rhs(
            &mut self,
            _t: f64,
            x: &SVector<f64, 2>,
            dx: &mut SVector<f64, 2>,
        ) -> Result<(), ModelError> {
            dx[0] = x[1];
            dx[1] = -self.w * self.w * x[0];
            Ok(())
        }
        const POSITIONS: usize = 1;
    }

    /// Error at t = 1 of the embedded method run with fixed steps of size h (no adaptivity):
    /// a huge tolerance makes every step acceptable, and max_step fixes the step.
    fn fixed_step_error(tab: &'static Tableau, h: f64) -> f64 {
        let settings = AdaptiveSettings {
            rtol: 1e10,
            atol: 1e10,
            max_step: h,
            max_steps: 1_000_000,
        };
        let mut st = AdaptiveStepper::new(tab, settings, 0.0, Vector1::new(1.0)).unwrap();
        st.h_next = h;
        let mut sys = Decay { k: 2.0 };
        st.advance_to(&mut sys, 1.0).unwrap();
        assert_eq!(st.t(), 1.0);
        (st.x()[0] - (-2.0f64).exp()).abs()
    }

    fn observed_order(e_coarse: f64, e_fine: f64) -> f64 {
        (e_coarse / e_fine).log2()
    }

    #[test]
    fn dopri5_reaches_fifth_order_on_decay() {
        let p = observed_order(
            fixed_step_error(&DOPRI5, 0.1),
            fixed_step_error(&DOPRI5, 0.05),
        );
        assert!((p - 5.0).abs() < 0.3, "observed order {p}");
    }

    #[test]
    fn bs32_reaches_third_order_on_decay() {
        let p = observed_order(
            fixed_step_error(&BS32, 0.05),
            fixed_step_error(&BS32, 0.025),
        );
        assert!((p - 3.0).abs() < 0.2, "observed order {p}");
    }

    #[test]
    fn rk4_reaches_fourth_order_on_decay() {
        let err = |h: f64| {
            let mut st = Rk4Stepper::new(h, 0.0, Vector1::new(1.0)).unwrap();
            st.advance_to(&mut Decay { k: 2.0 }, 1.0).unwrap();
            assert_eq!(st.t(), 1.0);
            (st.x()[0] - (-2.0f64).exp()).abs()
        };
        let p = observed_order(err(0.1), err(0.05));
        assert!((p - 4.0).abs() < 0.2, "observed order {p}");
        assert_eq!(
            Rk4Stepper::<1>::new(0.1, 0.0, Vector1::new(1.0)).map(|_| ()),
            Ok(())
        );
    }

    #[test]
    fn embedded_error_estimates_have_their_order() {
        // The error estimate of a pair of orders p(p̂) scales as h^(p̂+1) per step.
        for (tab, expected) in [(&DOPRI5, 5.0), (&BS32, 3.0)] {
            let est = |h: f64| {
                let settings = AdaptiveSettings {
                    rtol: 1e10,
                    atol: 1e10,
                    max_step: h,
                    max_steps: 10,
                };
                let mut st = AdaptiveStepper::new(tab, settings, 0.0, Vector1::new(1.0)).unwrap();
                let mut sys = Decay { k: 2.0 };
                st.eval(&mut sys, 0.0, &Vector1::new(1.0), 0).unwrap();
                let x = st.x;
                for i in 1..tab.stages {
                    let mut xi = x;
                    for j in 0..i {
                        xi += st.k[j] * (h * tab.a[i][j]);
                    }
                    st.eval(&mut sys, tab.c[i] * h, &xi, i).unwrap();
                }
                let mut e = 0.0;
                for j in 0..tab.stages {
                    e += st.k[j][0] * h * tab.e[j];
                }
                e.abs()
            };
            let p = observed_order(est(0.1), est(0.05));
            assert!(
                (p - expected).abs() < 0.3,
                "{}: estimate order {p}",
                tab.name
            );
        }
    }

    #[test]
    fn adaptive_meets_its_tolerance_on_problems_with_known_solutions() {
        for tab in [&DOPRI5, &BS32] {
            for rtol in [1e-4, 1e-6, 1e-8] {
                // Stable decay over 5 time constants: the global relative error stays within a
                // small multiple of the tolerance (it grows with the number of steps, not
                // exponentially).
                let settings = AdaptiveSettings {
                    rtol,
                    atol: 1e-14,
                    ..Default::default()
                };
                let mut st = AdaptiveStepper::new(tab, settings, 0.0, Vector1::new(1.0)).unwrap();
                let mut sys = Decay { k: 1.0 };
                let mut worst_rel: f64 = 0.0;
                for i in 1..=50 {
                    let t = i as f64 * 0.1;
                    st.advance_to(&mut sys, t).unwrap();
                    assert_eq!(st.t(), t, "must land exactly");
                    worst_rel = worst_rel.max((st.x()[0] / (-t).exp() - 1.0).abs());
                }
                assert!(
                    worst_rel < 10.0 * rtol,
                    "{} rtol {rtol}: decay relative error {worst_rel}",
                    tab.name
                );

                // Undamped oscillator over 2.4 periods: local errors accumulate over the
                // hundreds of steps, so the global error is a modest multiple of the tolerance.
                let settings = AdaptiveSettings {
                    rtol,
                    atol: rtol,
                    ..Default::default()
                };
                let mut st =
                    AdaptiveStepper::new(tab, settings, 0.0, SVector::<f64, 2>::new(1.0, 0.0))
                        .unwrap();
                let w = 3.0;
                let mut sys = Oscillator { w };
                let mut worst: f64 = 0.0;
                for i in 1..=100 {
                    let t = i as f64 * 0.05;
                    st.advance_to(&mut sys, t).unwrap();
                    assert_eq!(st.t(), t, "must land exactly");
                    worst = worst.max((st.x()[0] - (w * t).cos()).abs());
                }
                assert!(
                    worst < 50.0 * rtol,
                    "{} rtol {rtol}: oscillator global error {worst}",
                    tab.name
                );
            }
        }
    }

    /// A nonlinear mechanical system whose accelerations depend on positions and velocities,
    /// with a first-order extra state (like the models' energy integrals): x = (q1, q2, v1, v2,
    /// w), q1'' = −sin q1 − 1.5 v1 + v1 v2 − 0.2 q2, q2'' = −q2³ − 2 v2 + 0.5 v1², w' = v1² + q2
    /// (the velocity terms strong enough that a wrong velocity weight shows in the order).
    struct Mech {
        /// Every stage state the stepper asked for, when recording.
        seen: Option<Vec<SVector<f64, 5>>>,
    }
    impl OdeSystem<5> for Mech {
        fn rhs(
            &mut self,
            _t: f64,
            x: &SVector<f64, 5>,
            dx: &mut SVector<f64, 5>,
        ) -> Result<(), ModelError> {
            if let Some(seen) = &mut self.seen {
                seen.push(*x);
            }
            let (q1, q2, v1, v2) = (x[0], x[1], x[2], x[3]);
            dx[0] = v1;
            dx[1] = v2;
            dx[2] = -q1.sin() - 1.5 * v1 + v1 * v2 - 0.2 * q2;
            dx[3] = -q2 * q2 * q2 - 2.0 * v2 + 0.5 * v1 * v1;
            dx[4] = v1 * v1 + q2;
            Ok(())
        }
        const POSITIONS: usize = 2;
    }

    const MECH_X0: [f64; 5] = [1.0, 0.5, 0.0, 0.3, 0.0];

    fn mech_run(
        tab: &'static Tableau,
        settings: AdaptiveSettings,
        h0: f64,
    ) -> (SVector<f64, 5>, Stats) {
        let x0 = SVector::<f64, 5>::from(MECH_X0);
        let mut st = AdaptiveStepper::new(tab, settings, 0.0, x0).unwrap();
        st.h_next = h0;
        st.advance_to(&mut Mech { seen: None }, 2.0).unwrap();
        (*st.x(), *st.stats())
    }

    fn mech_reference() -> SVector<f64, 5> {
        let tight = AdaptiveSettings {
            rtol: 1e-13,
            atol: 1e-13,
            ..Default::default()
        };
        mech_run(&DOPRI5, tight, 0.0).0
    }

    /// The observed order of each component of a Nyström pair at fixed steps `h` and `h/2` on the
    /// mechanical test system (a huge tolerance accepts every step, max_step fixes it), with
    /// `evals(accepted)` the evaluations the pair must have made for that many steps.
    fn nystrom_orders(tab: &'static Tableau, h: f64, evals: fn(u64) -> u64) -> [f64; 5] {
        let reference = mech_reference();
        let err = |h: f64| {
            let fixed = AdaptiveSettings {
                rtol: 1e10,
                atol: 1e10,
                max_step: h,
                max_steps: 1_000_000,
            };
            let (x, stats) = mech_run(tab, fixed, h);
            assert_eq!(stats.rhs_evals, evals(stats.accepted), "{}", tab.name);
            (x - reference).abs()
        };
        let (coarse, fine) = (err(h), err(h / 2.0));
        std::array::from_fn(|i| observed_order(coarse[i], fine[i]))
    }

    /// Every component of `nystrom_orders` within 0.3 of 3.
    fn assert_third_order(tab: &'static Tableau, h: f64, evals: fn(u64) -> u64) {
        for (i, p) in nystrom_orders(tab, h, evals).iter().enumerate() {
            assert!(
                (p - 3.0).abs() < 0.3,
                "{} component {i}: observed order {p}",
                tab.name
            );
        }
    }

    /// A stepper of `tab` on the mechanical test system, after three fixed steps of 0.1 s in
    /// one call, and every stage state it evaluated.
    fn three_recorded_steps(tab: &'static Tableau) -> (AdaptiveStepper<5>, Mech) {
        let mut sys = Mech {
            seen: Some(Vec::new()),
        };
        let fixed = AdaptiveSettings {
            rtol: 1e10,
            atol: 1e10,
            max_step: 0.1,
            max_steps: 100,
        };
        let mut st =
            AdaptiveStepper::new(tab, fixed, 0.0, SVector::<f64, 5>::from(MECH_X0)).unwrap();
        st.h_next = 0.1;
        st.advance_to(&mut sys, 0.3).unwrap();
        (st, sys)
    }

    #[test]
    fn rkn32_reaches_third_order_on_a_nonlinear_mechanical_system() {
        // FSAL: 3 new stages a step. Positions, velocities and the first-order state each
        // converge at third order.
        assert_third_order(&RKN32, 0.04, |steps| 1 + 3 * steps);
    }

    #[test]
    fn rkn32_evaluates_stages_two_and_three_at_one_position() {
        let (_, sys) = three_recorded_steps(&RKN32);
        let seen = sys.seen.unwrap();
        // f(x0), then three stages per step.
        assert_eq!(seen.len(), 1 + 3 * 3);
        for step in 0..3 {
            let (s2, s3) = (seen[1 + 3 * step], seen[2 + 3 * step]);
            assert_eq!(
                s2.fixed_rows::<2>(0),
                s3.fixed_rows::<2>(0),
                "step {step}: positions"
            );
            assert_ne!(
                s2.fixed_rows::<2>(2),
                s3.fixed_rows::<2>(2),
                "step {step}: velocities"
            );
        }
    }

    /// A Nyström pair meets its tolerance at 1e-4, 1e-6 and 1e-8 on the mechanical test system,
    /// costs more at a tighter one, and refuses a system without positions.
    fn assert_meets_its_tolerance_and_refuses_a_first_order_system(tab: &'static Tableau) {
        let reference = mech_reference();
        let mut last_evals = 0;
        for rtol in [1e-4, 1e-6, 1e-8] {
            let settings = AdaptiveSettings {
                rtol,
                atol: rtol,
                ..Default::default()
            };
            let (x, stats) = mech_run(tab, settings, 0.0);
            let worst = (x - reference).abs().max();
            assert!(
                worst < 50.0 * rtol,
                "{} rtol {rtol}: global error {worst}",
                tab.name
            );
            assert!(
                stats.rhs_evals > last_evals,
                "a tighter tolerance costs more"
            );
            last_evals = stats.rhs_evals;
        }
        let mut st =
            AdaptiveStepper::new(tab, AdaptiveSettings::default(), 0.0, Vector1::new(1.0)).unwrap();
        assert!(matches!(
            st.advance_to(&mut Decay { k: 1.0 }, 1.0),
            Err(IntegratorError::InvalidSettings { .. })
        ));
        assert_eq!(st.t(), 0.0);
    }

    #[test]
    fn rkn32_meets_its_tolerance_and_refuses_a_first_order_system() {
        assert_meets_its_tolerance_and_refuses_a_first_order_system(&RKN32);
    }

    #[test]
    fn kn32_reaches_third_order_on_a_nonlinear_mechanical_system() {
        // The first stage of each step (after the first, evaluated before the loop) is
        // evaluated after the step before, within one call: three evaluations a step. Position 0
        // has a small error coefficient at t = 2 (its error nearly cancels): it is in its
        // asymptotic range only from about h = 0.01 (observed orders 2.0, 2.7, 2.9 from h = 0.04
        // on; the other components are at 3.0 throughout).
        assert_third_order(&KN32, 0.01, |steps| 3 * steps);
    }

    #[test]
    fn kn32_puts_its_third_stage_at_the_new_position_and_defers_the_next_first_stage() {
        let (mut st, mut sys) = three_recorded_steps(&KN32);
        // f(x0); stages 2 and 3 of each step; the first stage of steps 2 and 3; none after the
        // call's last step: the next call evaluates it (with whatever inputs hold then).
        let seen = sys.seen.take().unwrap();
        assert_eq!(seen.len(), 1 + 2 + 3 + 3);
        assert!(st.fsal_stage().is_none());
        let x_after = *st.x();
        sys.seen = Some(Vec::new());
        st.advance_to(&mut sys, 0.4).unwrap();
        let next = sys.seen.take().unwrap();
        assert_eq!(
            next[0], x_after,
            "the next call starts by evaluating its first stage"
        );
        let firsts: Vec<_> = [seen[3], seen[6], next[0]].into();
        for (step, first) in firsts.iter().enumerate() {
            let s3 = seen[2 + 3 * step];
            assert_eq!(
                s3.fixed_rows::<2>(0),
                first.fixed_rows::<2>(0),
                "step {step}: the third stage is at the new position, bit for bit"
            );
            assert_ne!(
                s3.fixed_rows::<2>(2),
                first.fixed_rows::<2>(2),
                "step {step}: with other velocities"
            );
        }
    }

    #[test]
    fn kn32_meets_its_tolerance_and_refuses_a_first_order_system() {
        assert_meets_its_tolerance_and_refuses_a_first_order_system(&KN32);
    }

    #[test]
    fn a_proposal_within_a_tenth_of_the_rest_lands_in_one_step_but_never_beyond_max_step() {
        let loose = AdaptiveSettings {
            rtol: 1e-3,
            atol: 1e-3,
            ..Default::default()
        };
        for (max_step, steps) in [(f64::INFINITY, 1), (0.095, 2)] {
            let settings = AdaptiveSettings { max_step, ..loose };
            let mut st = AdaptiveStepper::new(&BS32, settings, 0.0, Vector1::new(1.0)).unwrap();
            st.h_next = 0.095;
            st.advance_to(&mut Decay { k: 1.0 }, 0.1).unwrap();
            assert_eq!(st.t(), 0.1);
            assert_eq!(st.stats().accepted, steps, "max_step {max_step}");
        }
        // A proposal short of the rest by more than a tenth takes two steps.
        let mut st = AdaptiveStepper::new(&BS32, loose, 0.0, Vector1::new(1.0)).unwrap();
        st.h_next = 0.09;
        st.advance_to(&mut Decay { k: 1.0 }, 0.1).unwrap();
        assert_eq!(st.stats().accepted, 2);
    }

    #[test]
    fn intervals_of_max_step_each_take_one_step_however_time_rounds() {
        // t accumulates by max_step, so the rest of an interval is often a few ulps more than
        // max_step: the step must still land (a proposal within 1e-12 relative of the rest
        // takes the rest), not leave a sliver or a zero-length step behind.
        for (pair, max_step, comm, calls) in [
            (&BS32, 1e-3, 1e-3, 1000),
            (&BS32, 1e-4, 1e-3, 200),
            (&BS32, 0.1, 0.1, 100),
            (&DOPRI5, 1e-3, 1e-3, 1000),
        ] {
            let settings = AdaptiveSettings {
                rtol: 1e-3,
                atol: 1e-3,
                max_step,
                max_steps: 1000,
            };
            let mut st = AdaptiveStepper::new(pair, settings, 0.0, Vector1::new(1.0)).unwrap();
            // The first call starts from the initial-step estimate; count from the second.
            st.advance_to(&mut Decay { k: 0.1 }, comm).unwrap();
            let first = st.stats().accepted;
            for k in 2..=calls {
                st.advance_to(&mut Decay { k: 0.1 }, k as f64 * comm)
                    .unwrap();
            }
            let per_call = (comm / max_step).round() as u64;
            assert_eq!(
                st.stats().accepted - first,
                (calls - 1) * per_call,
                "{} max_step {max_step} interval {comm}",
                pair.name
            );
        }
    }

    #[test]
    fn a_step_shortened_to_land_keeps_the_proposal_it_was_shortened_from() {
        let loose = AdaptiveSettings {
            rtol: 1e-3,
            atol: 1e-3,
            ..Default::default()
        };
        let mut st = AdaptiveStepper::new(&BS32, loose, 0.0, Vector1::new(1.0)).unwrap();
        st.h_next = 0.3;
        // A sliver of 0.01 s: its own error says "grow by 5" (0.05 s); the 0.3 s proposal stands.
        st.advance_to(&mut Decay { k: 1.0 }, 0.01).unwrap();
        assert_eq!(st.h_next(), 0.3);
    }

    /// The classical two-stage Runge–Kutta–Nyström method of order 3 for q'' = a(q) (c_2 = 2/3,
    /// ā_21 = 2/9, b̄ = (1/4, 1/4), b = (1/4, 3/4)), not FSAL, with Euler as its embedded
    /// method: a user tableau, so it takes the general stepper and the non-FSAL Nyström path.
    static RKN3_CLASSICAL: Tableau = Tableau {
        name: "classical RKN3",
        stages: 2,
        a: [
            [0.0; 7],
            [2.0 / 3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0; 7],
            [0.0; 7],
            [0.0; 7],
            [0.0; 7],
            [0.0; 7],
        ],
        b: [1.0 / 4.0, 3.0 / 4.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        e: [1.0 / 4.0 - 1.0, 3.0 / 4.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        c: [0.0, 2.0 / 3.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        order: 3,
        embedded_order: 1,
        fsal: false,
        nystrom: Some(Nystrom {
            abar: [
                [0.0; 7],
                [2.0 / 9.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                [0.0; 7],
                [0.0; 7],
                [0.0; 7],
                [0.0; 7],
                [0.0; 7],
            ],
            bbar: [1.0 / 4.0, 1.0 / 4.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        }),
    };

    /// The pendulum q'' = −sin q, x = (q, v).
    struct Pendulum;
    impl OdeSystem<2> for Pendulum {
        fn rhs(
            &mut self,
            _t: f64,
            x: &SVector<f64, 2>,
            dx: &mut SVector<f64, 2>,
        ) -> Result<(), ModelError> {
            dx[0] = x[1];
            dx[1] = -x[0].sin();
            Ok(())
        }
        const POSITIONS: usize = 1;
    }

    #[test]
    fn a_user_nystrom_tableau_without_fsal_reaches_its_order() {
        let x0 = SVector::<f64, 2>::new(1.2, 0.0);
        let tight = AdaptiveSettings {
            rtol: 1e-13,
            atol: 1e-13,
            ..Default::default()
        };
        let mut r = AdaptiveStepper::new(&DOPRI5, tight, 0.0, x0).unwrap();
        r.advance_to(&mut Pendulum, 3.0).unwrap();
        let err = |h: f64| {
            let fixed = AdaptiveSettings {
                rtol: 1e10,
                atol: 1e10,
                max_step: h,
                max_steps: 1_000_000,
            };
            let mut st = AdaptiveStepper::new(&RKN3_CLASSICAL, fixed, 0.0, x0).unwrap();
            st.h_next = h;
            st.advance_to(&mut Pendulum, 3.0).unwrap();
            assert_eq!(st.t(), 3.0);
            (st.x() - r.x()).abs()
        };
        let (coarse, fine) = (err(0.05), err(0.025));
        for i in 0..2 {
            let p = observed_order(coarse[i], fine[i]);
            assert!((p - 3.0).abs() < 0.3, "component {i}: observed order {p}");
        }
    }

    #[test]
    fn tighter_tolerance_costs_more_and_is_more_accurate() {
        let run = |rtol: f64| {
            let settings = AdaptiveSettings {
                rtol,
                atol: rtol,
                ..Default::default()
            };
            let mut st =
                AdaptiveStepper::new(&DOPRI5, settings, 0.0, SVector::<f64, 2>::new(1.0, 0.0))
                    .unwrap();
            st.advance_to(&mut Oscillator { w: 3.0 }, 5.0).unwrap();
            ((st.x()[0] - 15.0f64.cos()).abs(), st.stats().rhs_evals)
        };
        let (e1, n1) = run(1e-5);
        let (e2, n2) = run(1e-9);
        assert!(e2 < e1 && n2 > n1, "{e1} {n1} {e2} {n2}");
    }

    #[test]
    fn max_steps_is_a_typed_error_and_state_stays_at_last_success() {
        let settings = AdaptiveSettings {
            rtol: 1e-12,
            atol: 1e-12,
            max_step: 1.0,
            max_steps: 5,
        };
        let mut st =
            AdaptiveStepper::new(&DOPRI5, settings, 0.0, SVector::<f64, 2>::new(1.0, 0.0)).unwrap();
        let err = st.advance_to(&mut Oscillator { w: 3.0 }, 10.0).unwrap_err();
        match err {
            IntegratorError::MaxStepsExceeded { t, max_steps } => {
                assert_eq!(max_steps, 5);
                assert_eq!(t, st.t());
                assert!(t > 0.0 && t < 10.0);
            }
            other => panic!("unexpected {other:?}"),
        }
    }

    /// A system whose state becomes non-physical when x < 0.5 (like a collapsing spring).
    struct Collapsing;
    impl OdeSystem<1> for Collapsing {
        fn rhs(
            &mut self,
            _t: f64,
            x: &Vector1<f64>,
            dx: &mut Vector1<f64>,
        ) -> Result<(), ModelError> {
            if x[0] <= 0.5 {
                return Err(ModelError::NonPhysicalLength {
                    link: 1,
                    value: x[0],
                });
            }
            dx[0] = -1.0;
            Ok(())
        }
    }

    #[test]
    fn a_non_physical_state_is_a_typed_error_not_a_continuation() {
        let mut st =
            AdaptiveStepper::new(&DOPRI5, AdaptiveSettings::default(), 0.0, Vector1::new(1.0))
                .unwrap();
        let err = st.advance_to(&mut Collapsing, 2.0).unwrap_err();
        match err {
            IntegratorError::Model {
                t,
                source: ModelError::NonPhysicalLength { .. },
            } => {
                assert!((t - 0.5).abs() < 1e-6, "stopped at {t}");
                assert!(st.x()[0] > 0.5);
            }
            other => panic!("unexpected {other:?}"),
        }
        let mut rk = Rk4Stepper::new(0.01, 0.0, Vector1::new(1.0)).unwrap();
        assert!(matches!(
            rk.advance_to(&mut Collapsing, 2.0),
            Err(IntegratorError::Model { .. })
        ));
    }

    #[test]
    fn save_and_restore_continue_bit_identically() {
        let settings = AdaptiveSettings {
            rtol: 1e-7,
            atol: 1e-9,
            ..Default::default()
        };
        let mut a =
            AdaptiveStepper::new(&DOPRI5, settings, 0.0, SVector::<f64, 2>::new(1.0, 0.0)).unwrap();
        let mut sys = Oscillator { w: 3.0 };
        a.advance_to(&mut sys, 0.7).unwrap();
        let snap = a.save();
        a.advance_to(&mut sys, 2.0).unwrap();
        let mut b =
            AdaptiveStepper::new(&DOPRI5, settings, 0.0, SVector::<f64, 2>::zeros()).unwrap();
        b.restore(&snap);
        b.advance_to(&mut sys, 2.0).unwrap();
        assert_eq!(a.x(), b.x());
        assert_eq!(a.stats(), b.stats());
        assert_eq!(a.h_next(), b.h_next());
    }

    #[test]
    fn integrator_words_round_trip_and_refuse_garbage() {
        let settings = AdaptiveSettings {
            rtol: 1e-7,
            atol: 1e-9,
            max_step: 1.0,
            ..Default::default()
        };
        let mut sys = Oscillator { w: 3.0 };
        for mut i in [
            Integrator::Adaptive(
                AdaptiveStepper::new(&BS32, settings, 0.0, SVector::<f64, 2>::new(1.0, 0.0))
                    .unwrap(),
            ),
            Integrator::Adaptive(
                AdaptiveStepper::new(&RKN32, settings, 0.0, SVector::<f64, 2>::new(1.0, 0.0))
                    .unwrap(),
            ),
            Integrator::Adaptive(
                AdaptiveStepper::new(&KN32, settings, 0.0, SVector::<f64, 2>::new(1.0, 0.0))
                    .unwrap(),
            ),
            Integrator::Rk4(Rk4Stepper::new(1e-3, 0.0, SVector::<f64, 2>::new(1.0, 0.0)).unwrap()),
        ] {
            let advance = |i: &mut Integrator<2>, sys: &mut Oscillator, t: f64| match i {
                Integrator::Adaptive(st) => st.advance_to(sys, t).unwrap(),
                Integrator::Rk4(st) => st.advance_to(sys, t).unwrap(),
            };
            advance(&mut i, &mut sys, 0.3);
            let mut w = Vec::new();
            i.save_words(&mut w);
            assert_eq!(w.len(), Integrator::<2>::WORDS);
            let mut j = Integrator::<2>::restore_words(&w).unwrap();
            advance(&mut i, &mut sys, 0.9);
            advance(&mut j, &mut sys, 0.9);
            let (a, b) = match (&i, &j) {
                (Integrator::Adaptive(a), Integrator::Adaptive(b)) => {
                    assert!(std::ptr::eq(a.method(), b.method()), "method changed");
                    (*a.x(), *b.x())
                }
                (Integrator::Rk4(a), Integrator::Rk4(b)) => (*a.x(), *b.x()),
                _ => panic!("kind changed"),
            };
            assert_eq!(a, b);
            assert_eq!(i.stats(), j.stats());
            let mut bad = w.clone();
            bad[0] = 7.0;
            assert!(Integrator::<2>::restore_words(&bad).is_none());
            assert!(Integrator::<2>::restore_words(&w[1..]).is_none());
            let mut bad = w.clone();
            bad[2 * 2 + 4] = 0.5;
            assert!(Integrator::<2>::restore_words(&bad).is_none());
        }
    }

    #[test]
    fn bad_settings_and_targets_are_refused() {
        let bad = AdaptiveSettings {
            rtol: f64::NAN,
            ..Default::default()
        };
        assert!(AdaptiveStepper::new(&DOPRI5, bad, 0.0, Vector1::new(1.0)).is_err());
        let bad = AdaptiveSettings {
            max_steps: 0,
            ..Default::default()
        };
        assert!(AdaptiveStepper::new(&DOPRI5, bad, 0.0, Vector1::new(1.0)).is_err());
        let mut st =
            AdaptiveStepper::new(&DOPRI5, AdaptiveSettings::default(), 1.0, Vector1::new(1.0))
                .unwrap();
        assert!(matches!(
            st.advance_to(&mut Decay { k: 1.0 }, 0.5),
            Err(IntegratorError::InvalidTarget { .. })
        ));
        assert!(st.advance_to(&mut Decay { k: 1.0 }, f64::NAN).is_err());
        assert!(Rk4Stepper::new(0.0, 0.0, Vector1::new(1.0)).is_err());
    }

    #[test]
    fn landing_on_many_communication_points_is_exact() {
        let mut st =
            AdaptiveStepper::new(&BS32, AdaptiveSettings::default(), 0.0, Vector1::new(1.0))
                .unwrap();
        let mut sys = Decay { k: 1.0 };
        for i in 1..=360 {
            let t = i as f64 * 1e-3;
            st.advance_to(&mut sys, t).unwrap();
            assert_eq!(st.t(), t);
        }
        assert!((st.x()[0] - (-0.36f64).exp()).abs() < 1e-6);
    }
}
