//! The adaptive L-stable implicit stepper [`ImplicitStepper`]: TR-BDF2, a trapezoidal stage to
//! `t + γh` followed by a BDF2 stage to `t + h`, with γ = 2 − √2, and its embedded third-order
//! error estimate.
//!
//! Why TR-BDF2 and not an ESDIRK 3(2) pair: it is the cheapest L-stable one-step method with an
//! embedded estimate. Written as an ESDIRK tableau it has an explicit first stage (f(t, x), which
//! the finite-difference Jacobian reuses) and two implicit stages with the same diagonal
//! coefficient d = γ/2 = 1 − √2/2, so both stages share one iteration matrix `I − d h J` and one
//! LU factorization; it is stiffly accurate (the last stage is the new state), so a stiff
//! component is damped to zero in one long step (R(∞) = 0). An ESDIRK 3(2) pair needs three
//! implicit stages, a third more Newton iterations per step, for an order the stiff contact
//! phases of KneeExo4Bar cannot use at the step sizes their stability allows anyway.
//!
//! The tableau (c | A, b; b̂ the third-order embedded weights, w = √2/4):
//!
//! ```text
//! 0 | 0  0  0
//! γ | d  d  0
//! 1 | w  w  d
//! --+---------------------------
//!   | w  w  d
//!   | (1 − w)/3  (3w + 1)/3  d/3
//! ```
//!
//! Each implicit stage `z = ψ + d h f(t_i, z)` is solved by simplified Newton with the
//! iteration matrix `I − d h J`, factored once (partial-pivoting LU of the fixed-size matrix,
//! [`Lu`]: nalgebra's LU of an `SMatrix<f64, N, N>` needs typenum bounds on `N` that every user of
//! an `Integrator<N>` would have to repeat). Stage derivatives are taken from the converged stage,
//! `k = (z − ψ)/(d h)`, not re-evaluated (an evaluation at a stage that Newton left a tolerance off
//! would amplify that residue by the stiffness). The iteration stops when the estimated distance
//! to the solution, η‖Δ‖ with η = θ/(1 − θ) from the contraction rate θ (Hairer's test; η carried
//! over from the last solve for the first iteration), is below [`NEWTON_TOL`] in the error norm,
//! and fails on divergence (θ ≥ 0.99), on a contraction too slow to get there in
//! [`NEWTON_MAX_IT`] iterations, or on a non-physical stage state.
//!
//! The Jacobian J is computed by forward differences (N evaluations; the unperturbed f(t, x) is
//! the first stage, counted in [`Stats::rhs_evals`] like every evaluation) and kept across steps
//! and across calls of [`Stepper::advance_to`] (communication points, where the inputs change)
//! while Newton converges well. It is recomputed before the next step when a Newton solve
//! contracted slower than [`THETA_REFRESH`], and at once (same step size) when a solve failed with
//! a Jacobian from an earlier state; a failure with a current Jacobian shrinks the step by 4. The
//! matrix is refactored when the step differs from the one it was factored for by more than
//! [`REFACTOR`] relative (or J is new); otherwise the old factors serve the simplified Newton
//! iteration (the residual uses the true h).
//!
//! Within one call of [`Stepper::advance_to`] a step starts from the last stage's derivative
//! k3 = (z − ψ)/(d h) of the step before (the new state is that stage), not a new evaluation;
//! a call starts with an evaluation, since the importer may have changed the inputs, and so does
//! a step that needs a new Jacobian (its difference quotients need the evaluated f(t, x)).
//!
//! Error control: the estimate `h Σ (b_i − b̂_i) k_i` of the second-order solution is filtered
//! through the factors, `(I − d h J)⁻¹ · estimate` (the filter of Shampine's stiff solvers): it
//! leaves the estimate of a non-stiff component unchanged and damps that of a stiff one, whose
//! raw estimate would grow like h·λ and reject steps the L-stable method takes accurately. Then
//! the same weighted RMS norm as the explicit pairs (scale atol_i + rtol·max(|x_i|, |y_i|),
//! atol_i = settings.atol · nominal_i), acceptance at ≤ 1. After an accepted step the next one is
//! h · 0.9 · err^(−0.7/3) · err_prev^(0.4/3), clamped to [0.2, 5] (a proportional-integral
//! controller over the last two accepted errors: on KneeExo4Bar's contact phases it cuts the
//! rejected steps by a quarter to a third against the plain 0.9·err^(−1/3), which keeps
//! overshooting after a run of small errors); after a rejection 0.9·err^(−1/3), at most 1.
//! Landing on `t_end`, `max_step` and `max_steps` work as in [`super::AdaptiveStepper`].
//!
//! The full state (t, x, the proposed step, the last accepted error, J and the flags that decide
//! its reuse, the step size of the factorization, η and the counters) is [`ImplicitSnapshot`]; the LU factors are
//! recomputed from J and that step size on restore (the same operations, so the same bits).
//! No heap allocation: every buffer is fixed-size and lives in the stepper.

use nalgebra::{SMatrix, SVector};

use super::control::{initial_step, plan_step, weighted_rms, Planned, FAC_MAX, FAC_MIN, SAFETY};
use super::{AdaptiveSettings, OdeSystem, Stats, Stepper};
use crate::error::{IntegratorError, ModelError};

/// γ = 2 − √2: the trapezoidal stage ends at t + γh.
pub const GAMMA: f64 = 2.0 - std::f64::consts::SQRT_2;
/// The diagonal coefficient d = γ/2 = 1 − √2/2 of both implicit stages.
const D: f64 = 1.0 - std::f64::consts::FRAC_1_SQRT_2;
/// w = √2/4, the weight of the first two stages in the BDF2 stage.
const W: f64 = std::f64::consts::SQRT_2 / 4.0;
/// The error weights b − b̂.
const E: [f64; 3] = [(4.0 * W - 1.0) / 3.0, -1.0 / 3.0, 2.0 * D / 3.0];

/// Newton stops when its estimated distance to the stage solution is below this, in the error
/// norm (1 = the tolerance).
pub const NEWTON_TOL: f64 = 0.03;
/// Newton iterations per stage at most.
pub const NEWTON_MAX_IT: usize = 4;
/// A Newton contraction rate above this marks the Jacobian for recomputation before the next step.
pub const THETA_REFRESH: f64 = 0.3;
/// The iteration matrix is refactored when |h / h_factored − 1| exceeds this.
pub const REFACTOR: f64 = 0.2;

/// The exponents of the step-size controller after an accepted step: err^(−BETA1) ·
/// err_prev^(BETA2), for the error estimate of order 3 (the second-order solution's local error).
const BETA1: f64 = 0.7 / 3.0;
const BETA2: f64 = 0.4 / 3.0;
/// The smallest last error the controller remembers: an error near 0 would otherwise make the
/// next factor collapse through err_prev^(BETA2).
const ERR_PREV_MIN: f64 = 1e-4;

/// The LU factors (partial pivoting) of a fixed-size matrix, in place: unit lower triangle and
/// upper triangle in `m`, row interchanges in `piv`.
#[derive(Debug, Clone)]
pub struct Lu<const N: usize> {
    m: SMatrix<f64, N, N>,
    piv: [usize; N],
}

impl<const N: usize> Lu<N> {
    fn empty() -> Self {
        Lu {
            m: SMatrix::zeros(),
            piv: [0; N],
        }
    }

    /// Factors `a` into `self`; false when a pivot is zero or not finite (then `self` holds
    /// nothing of value).
    fn factor(&mut self, a: &SMatrix<f64, N, N>) -> bool {
        self.m = *a;
        let m = &mut self.m;
        for k in 0..N {
            let mut p = k;
            let mut best = m[(k, k)].abs();
            for i in k + 1..N {
                let v = m[(i, k)].abs();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            if !(best > 0.0 && best.is_finite()) {
                return false;
            }
            self.piv[k] = p;
            if p != k {
                m.swap_rows(k, p);
            }
            let inv = 1.0 / m[(k, k)];
            for i in k + 1..N {
                let l = m[(i, k)] * inv;
                m[(i, k)] = l;
                if l != 0.0 {
                    for j in k + 1..N {
                        m[(i, j)] -= l * m[(k, j)];
                    }
                }
            }
        }
        true
    }

    /// Overwrites `b` with the solution of A·y = b.
    fn solve(&self, b: &mut SVector<f64, N>) {
        let m = &self.m;
        for k in 0..N {
            b.swap_rows(k, self.piv[k]);
        }
        for i in 0..N {
            let mut s = b[i];
            for j in 0..i {
                s -= m[(i, j)] * b[j];
            }
            b[i] = s;
        }
        for i in (0..N).rev() {
            let mut s = b[i];
            for j in i + 1..N {
                s -= m[(i, j)] * b[j];
            }
            b[i] = s / m[(i, i)];
        }
    }
}

/// Counters of the implicit stepper beyond [`Stats`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ImplicitCounts {
    /// Finite-difference Jacobians (N evaluations each, included in [`Stats::rhs_evals`]).
    pub jacobians: u64,
    /// LU factorizations of the iteration matrix.
    pub factorizations: u64,
    /// Newton iterations (one evaluation each).
    pub newton_iterations: u64,
}

/// Everything an [`ImplicitStepper`] needs to continue exactly where it was.
#[derive(Debug, Clone, PartialEq)]
pub struct ImplicitSnapshot<const N: usize> {
    /// Time in s.
    pub t: f64,
    /// State.
    pub x: SVector<f64, N>,
    /// Proposed next step in s (0 = unknown).
    pub h_next: f64,
    /// The error of the last accepted step (1 before the first).
    pub err_prev: f64,
    /// The Jacobian, when one has been computed.
    pub jac: Option<SMatrix<f64, N, N>>,
    /// The Jacobian was computed at the current (t, x).
    pub jac_current: bool,
    /// The Jacobian is to be recomputed before the next step.
    pub jac_stale: bool,
    /// The step size of the factorization (0: none).
    pub h_lu: f64,
    /// Newton's carried-over η.
    pub eta: f64,
    /// Statistics.
    pub stats: Stats,
    /// Jacobians, factorizations, Newton iterations.
    pub counts: ImplicitCounts,
}

/// How a Newton solve ended.
enum Newton {
    /// Converged; the largest contraction rate seen (0 when one iteration sufficed).
    Converged(f64),
    /// Diverged, too slow, or a stage state that was not physical (the error).
    Failed(Option<ModelError>),
}

/// The adaptive TR-BDF2 stepper (module doc).
#[derive(Debug, Clone)]
pub struct ImplicitStepper<const N: usize> {
    settings: AdaptiveSettings,
    atol: SVector<f64, N>,
    /// Nominal values: the scale of the finite-difference increments.
    nominal: SVector<f64, N>,
    t: f64,
    x: SVector<f64, N>,
    pub(super) h_next: f64,
    /// The error of the last accepted step, for the step-size controller.
    err_prev: f64,
    jac: SMatrix<f64, N, N>,
    jac_valid: bool,
    jac_current: bool,
    jac_stale: bool,
    /// Step size the factors `lu` are for (0: no valid factors).
    h_lu: f64,
    lu: Lu<N>,
    eta: f64,
    /// Newton's stopping threshold, [`NEWTON_TOL`] (a field so that the order tests can solve the
    /// stages to round-off under a tolerance that accepts every step).
    pub(super) newton_tol: f64,
    /// Newton iterations per stage at most, [`NEWTON_MAX_IT`] (a field for the same reason).
    pub(super) newton_max_it: usize,
    // Scratch: f(t, x), the stage derivatives, the stage state, ψ, f at an iterate.
    k1: SVector<f64, N>,
    k2: SVector<f64, N>,
    k3: SVector<f64, N>,
    z: SVector<f64, N>,
    psi: SVector<f64, N>,
    fz: SVector<f64, N>,
    stats: Stats,
    counts: ImplicitCounts,
}

impl<const N: usize> ImplicitStepper<N> {
    /// A stepper at `(t0, x0)` with the absolute tolerance `settings.atol · nominal[i]` on
    /// component i. Nominal values must be positive and finite.
    pub fn new(
        settings: AdaptiveSettings,
        nominal: &[f64; N],
        t0: f64,
        x0: SVector<f64, N>,
    ) -> Result<Self, IntegratorError> {
        settings.validate()?;
        if nominal.iter().any(|n| !(n.is_finite() && *n > 0.0)) {
            return Err(IntegratorError::InvalidSettings {
                reason: "nominal values must be positive and finite",
            });
        }
        Ok(ImplicitStepper {
            settings,
            atol: SVector::from_fn(|i, _| settings.atol * nominal[i]),
            nominal: SVector::from_fn(|i, _| nominal[i]),
            t: t0,
            x: x0,
            h_next: 0.0,
            err_prev: 1.0,
            jac: SMatrix::zeros(),
            jac_valid: false,
            jac_current: false,
            jac_stale: false,
            h_lu: 0.0,
            lu: Lu::empty(),
            eta: 1.0,
            newton_tol: NEWTON_TOL,
            newton_max_it: NEWTON_MAX_IT,
            k1: SVector::zeros(),
            k2: SVector::zeros(),
            k3: SVector::zeros(),
            z: SVector::zeros(),
            psi: SVector::zeros(),
            fz: SVector::zeros(),
            stats: Stats::default(),
            counts: ImplicitCounts::default(),
        })
    }

    /// The settings in use.
    pub fn settings(&self) -> &AdaptiveSettings {
        &self.settings
    }

    /// The absolute tolerance of each component (infinite for those outside the error control).
    pub fn atol(&self) -> &SVector<f64, N> {
        &self.atol
    }

    /// Leaves the components from `first` on out of the error control and out of the Newton
    /// iteration's convergence test (an infinite absolute tolerance,
    /// [`super::control::controlled`]); the Jacobian's difference quotients still use their
    /// nominal values.
    pub fn exclude_from_error_control(&mut self, first: usize) {
        for i in first..N {
            self.atol[i] = f64::INFINITY;
        }
    }

    /// Proposed size of the next internal step in s (0 when not yet known).
    pub fn h_next(&self) -> f64 {
        self.h_next
    }

    /// Jacobians, factorizations and Newton iterations so far.
    pub fn counts(&self) -> &ImplicitCounts {
        &self.counts
    }

    /// Mutable statistics, e.g. to reset them.
    pub fn stats_mut(&mut self) -> &mut Stats {
        &mut self.stats
    }

    /// The complete state of the stepper.
    pub fn save(&self) -> ImplicitSnapshot<N> {
        ImplicitSnapshot {
            t: self.t,
            x: self.x,
            h_next: self.h_next,
            err_prev: self.err_prev,
            jac: self.jac_valid.then_some(self.jac),
            jac_current: self.jac_current,
            jac_stale: self.jac_stale,
            h_lu: self.h_lu,
            eta: self.eta,
            stats: self.stats,
            counts: self.counts,
        }
    }

    /// Restores a state saved by [`ImplicitStepper::save`], refactoring the iteration matrix
    /// from the Jacobian and the saved step size (the same bits as the factors it had).
    pub fn restore(&mut self, s: &ImplicitSnapshot<N>) {
        self.t = s.t;
        self.x = s.x;
        self.h_next = s.h_next;
        self.err_prev = s.err_prev;
        self.jac_valid = s.jac.is_some();
        self.jac = s.jac.unwrap_or_else(SMatrix::zeros);
        self.jac_current = s.jac_current;
        self.jac_stale = s.jac_stale;
        self.eta = s.eta;
        self.stats = s.stats;
        self.counts = s.counts;
        self.h_lu = 0.0;
        if self.jac_valid && s.h_lu > 0.0 && self.factor(s.h_lu) {
            self.h_lu = s.h_lu;
        }
    }

    /// Factors I − d h J into `lu`; false if singular.
    fn factor(&mut self, h: f64) -> bool {
        let mut m = self.jac * (-(D * h));
        for i in 0..N {
            m[(i, i)] += 1.0;
        }
        self.lu.factor(&m)
    }

    /// Weighted RMS norm of `v` with scale atol_i + rtol·max(|x_i|, |y_i|).
    fn norm(&self, v: &SVector<f64, N>, y: &SVector<f64, N>) -> f64 {
        weighted_rms(v, &self.x, y, &self.atol, self.settings.rtol)
    }

    /// Makes `k1` the evaluated f(t, x) if it is the last step's stage (the difference
    /// quotients of the Jacobian need the evaluated value).
    fn exact_k1<S: OdeSystem<N>>(
        &mut self,
        sys: &mut S,
        exact: &mut bool,
    ) -> Result<(), ModelError> {
        if !*exact {
            self.stats.rhs_evals += 1;
            sys.rhs(self.t, &self.x, &mut self.k1)?;
            *exact = true;
        }
        Ok(())
    }

    /// J by forward differences at (t, x), with f(t, x) in `k1`.
    fn jacobian<S: OdeSystem<N>>(&mut self, sys: &mut S) -> Result<(), ModelError> {
        let sq = f64::EPSILON.sqrt();
        for j in 0..N {
            let xj = self.x[j];
            let step = sq * xj.abs().max(self.nominal[j]);
            let mut xp = self.x;
            xp[j] = xj + step;
            // The increment actually represented.
            let dj = xp[j] - xj;
            self.stats.rhs_evals += 1;
            sys.rhs(self.t, &xp, &mut self.fz)?;
            let inv = 1.0 / dj;
            for i in 0..N {
                self.jac[(i, j)] = (self.fz[i] - self.k1[i]) * inv;
            }
        }
        self.counts.jacobians += 1;
        self.jac_valid = true;
        self.jac_current = true;
        self.jac_stale = false;
        self.h_lu = 0.0;
        Ok(())
    }

    /// Solves z = ψ + hd·f(ti, z) from the guess in `self.z` by simplified Newton with the
    /// factors in `lu`.
    fn newton<S: OdeSystem<N>>(&mut self, sys: &mut S, ti: f64, hd: f64) -> Newton {
        self.eta = self.eta.max(f64::EPSILON).powf(0.8);
        let mut nd_prev = 0.0;
        let mut theta_max: f64 = 0.0;
        for it in 0..self.newton_max_it {
            self.stats.rhs_evals += 1;
            self.counts.newton_iterations += 1;
            if let Err(e) = sys.rhs(ti, &self.z, &mut self.fz) {
                return Newton::Failed(Some(e));
            }
            // Δ = M⁻¹ (ψ + hd f(z) − z)
            let mut delta = self.psi + self.fz * hd - self.z;
            self.lu.solve(&mut delta);
            let nd = self.norm(&delta, &self.z);
            self.z += delta;
            if !nd.is_finite() {
                return Newton::Failed(None);
            }
            let mut theta = 0.0;
            if it > 0 {
                theta = nd / nd_prev;
                theta_max = theta_max.max(theta);
                if theta >= 0.99 {
                    return Newton::Failed(None);
                }
                self.eta = theta / (1.0 - theta);
            }
            if self.eta * nd <= self.newton_tol || nd == 0.0 {
                return Newton::Converged(theta_max);
            }
            if it > 0
                && theta.powi((self.newton_max_it - 1 - it) as i32) / (1.0 - theta) * nd
                    > self.newton_tol
            {
                return Newton::Failed(None);
            }
            nd_prev = nd;
        }
        Newton::Failed(None)
    }
}

impl<const N: usize> Stepper<N> for ImplicitStepper<N> {
    fn t(&self) -> f64 {
        self.t
    }

    fn x(&self) -> &SVector<f64, N> {
        &self.x
    }

    fn reset_to(&mut self, t: f64, x: SVector<f64, N>) {
        self.t = t;
        self.x = x;
        self.jac_current = false;
    }

    /// f(t, x) is evaluated at the start of every call, so there is nothing to forget; the
    /// Jacobian is kept (its reuse is decided by Newton's convergence).
    fn invalidate_rhs_cache(&mut self) {}

    fn stats(&self) -> &Stats {
        &self.stats
    }

    fn advance_to<S: OdeSystem<N>>(
        &mut self,
        sys: &mut S,
        t_end: f64,
    ) -> Result<(), IntegratorError> {
        self.advance(sys, t_end, false)
    }
}

impl<const N: usize> ImplicitStepper<N> {
    /// One accepted internal step towards `t_end` (as [`Stepper::advance_to`] would take it from
    /// here, except that f(t, x) is evaluated anew at its start, as at the start of every call),
    /// after as many rejected ones as it needs. The event-locating driver steps with it.
    pub fn step_toward<S: OdeSystem<N>>(
        &mut self,
        sys: &mut S,
        t_end: f64,
    ) -> Result<(), IntegratorError> {
        self.advance(sys, t_end, true)
    }

    /// Restarts at `(t, x)` after a discontinuity (an event map): forgets the proposed step and
    /// the step-size controller's memory; the Jacobian is kept but no longer current (a failing
    /// Newton solve recomputes it).
    pub fn restart(&mut self, t: f64, x: SVector<f64, N>) {
        self.reset_to(t, x);
        self.h_next = 0.0;
        self.err_prev = 1.0;
    }

    /// [`Stepper::advance_to`] (`one` false) or [`ImplicitStepper::step_toward`] (`one` true).
    fn advance<S: OdeSystem<N>>(
        &mut self,
        sys: &mut S,
        t_end: f64,
        one: bool,
    ) -> Result<(), IntegratorError> {
        if !t_end.is_finite() || t_end < self.t {
            return Err(IntegratorError::InvalidTarget { t: self.t, t_end });
        }
        if t_end == self.t {
            return Ok(());
        }
        let mut steps_this_call: u64 = 0;
        let mut last_model_error: Option<ModelError> = None;
        // Whether k1 holds f(t, x) of the current state (it does after a rejected step), and
        // whether it was evaluated rather than taken from the last stage of the step before.
        let mut k1_valid = false;
        let mut k1_exact = false;
        loop {
            if !k1_valid {
                let t = self.t;
                self.stats.rhs_evals += 1;
                sys.rhs(t, &self.x, &mut self.k1)
                    .map_err(|source| IntegratorError::Model { t, source })?;
                k1_valid = true;
                k1_exact = true;
            }
            if !(self.h_next > 0.0) {
                // The estimate for an error estimate of order 3 (the second-order solution's).
                let t = self.t;
                self.h_next = initial_step(
                    sys,
                    t,
                    &self.x,
                    &self.k1,
                    &self.atol,
                    self.settings.rtol,
                    3.0,
                    t_end - t,
                    self.settings.max_step,
                    &mut self.stats,
                )
                .map_err(|source| IntegratorError::Model { t, source })?;
            }
            let Planned { h, unclipped, last } = plan_step(
                self.t,
                t_end,
                self.h_next,
                self.settings.max_step,
                steps_this_call,
                self.settings.max_steps,
                &mut last_model_error,
            )?;
            steps_this_call += 1;

            if !self.jac_valid || self.jac_stale {
                let t = self.t;
                self.exact_k1(sys, &mut k1_exact)
                    .and_then(|()| self.jacobian(sys))
                    .map_err(|source| IntegratorError::Model { t, source })?;
            }
            if !(self.h_lu > 0.0) || (h / self.h_lu - 1.0).abs() > REFACTOR {
                self.counts.factorizations += 1;
                if self.factor(h) {
                    self.h_lu = h;
                } else {
                    self.h_lu = 0.0;
                    self.stats.rejected += 1;
                    self.h_next = h * 0.25;
                    continue;
                }
            }
            let hd = h * D;
            // Stage 2, the trapezoid to t + γh: z = x + hd k1 + hd f(z), from an Euler guess.
            self.psi = self.x + self.k1 * hd;
            self.z = self.x + self.k1 * (GAMMA * h);
            let mut outcome = self.newton(sys, self.t + GAMMA * h, hd);
            let mut theta_max = 0.0;
            if let Newton::Converged(th) = outcome {
                theta_max = th;
                self.k2 = (self.z - self.psi) * (1.0 / hd);
                // Stage 3, BDF2 to t + h: z = x + hw (k1 + k2) + hd f(z), guessing f(z) ≈ k2.
                let hw = h * W;
                self.psi = self.x + self.k1 * hw + self.k2 * hw;
                self.z = self.psi + self.k2 * hd;
                let t3 = if last { t_end } else { self.t + h };
                outcome = self.newton(sys, t3, hd);
                if let Newton::Converged(th) = outcome {
                    theta_max = theta_max.max(th);
                }
            }
            if let Newton::Failed(e) = outcome {
                self.stats.rejected += 1;
                if e.is_some() {
                    last_model_error = e;
                }
                if self.jac_current {
                    // Newton fails with a Jacobian of this state: the step is too long.
                    self.h_next = h * 0.25;
                } else {
                    // A Jacobian of an earlier state: recompute it and retry the same step.
                    let t = self.t;
                    self.exact_k1(sys, &mut k1_exact)
                        .and_then(|()| self.jacobian(sys))
                        .map_err(|source| IntegratorError::Model { t, source })?;
                    self.h_next = if last { unclipped } else { h };
                }
                continue;
            }
            self.k3 = (self.z - self.psi) * (1.0 / hd);
            // The error estimate h Σ (b_i − b̂_i) k_i, filtered through (I − d h J)⁻¹.
            let mut est = self.k1 * (h * E[0]) + self.k2 * (h * E[1]) + self.k3 * (h * E[2]);
            self.lu.solve(&mut est);
            let err = self.norm(&est, &self.z);
            if err.is_finite() && err <= 1.0 {
                self.stats.accepted += 1;
                self.t = if last { t_end } else { self.t + h };
                self.x = self.z;
                // The last stage's derivative k3 = f(t + h, x_new) up to Newton's residue is the
                // next step's first stage within this call (the next call has new inputs).
                self.k1 = self.k3;
                k1_exact = false;
                self.jac_current = false;
                if theta_max > THETA_REFRESH {
                    self.jac_stale = true;
                }
                let fac = if err == 0.0 {
                    FAC_MAX
                } else {
                    (SAFETY * err.powf(-BETA1) * self.err_prev.powf(BETA2)).clamp(FAC_MIN, FAC_MAX)
                };
                self.err_prev = err.max(ERR_PREV_MIN);
                self.h_next = if last {
                    (h * fac).max(unclipped)
                } else {
                    h * fac
                };
                last_model_error = None;
                if last || one {
                    return Ok(());
                }
            } else {
                self.stats.rejected += 1;
                let fac = if err.is_finite() {
                    (SAFETY * err.powf(-1.0 / 3.0)).clamp(FAC_MIN, 1.0)
                } else {
                    FAC_MIN
                };
                self.h_next = h * fac;
            }
        }
    }
}
