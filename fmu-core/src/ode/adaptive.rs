//! The adaptive embedded Runge–Kutta stepper: its settings ([`AdaptiveSettings`]), the stepper
//! ([`AdaptiveStepper`]) with its step-size control, its complete state ([`AdaptiveSnapshot`]),
//! and the stage arithmetic it is built from.

use nalgebra::SVector;

use super::control::{initial_step, plan_step, Planned, FAC_MAX, FAC_MIN, SAFETY};
use super::tableau::{
    Tableau, BS32, BS32_TAB, DOPRI5, DOPRI5_TAB, KN32, KN32_TAB, RKN32, RKN32_TAB,
};
use super::{OdeSystem, Stats, Stepper};
use crate::error::{IntegratorError, ModelError};

/// Settings of the adaptive stepper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveSettings {
    /// Relative tolerance (1).
    pub rtol: f64,
    /// Absolute tolerance per unit of each state component's nominal value: the stepper's
    /// absolute tolerance of component i is `atol · nominal[i]` ([`AdaptiveStepper::new`]).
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
    /// importer's, when it gave one to fmi2SetupExperiment), the parameter `atol` (0, the
    /// default, stands for `rtol`, so that the absolute tolerance of a state is `rtol` times its
    /// nominal value and follows the importer's tolerance), the largest step, and the step budget
    /// per call (a negative budget counts as 0 and fails validation).
    pub fn from_parameters(rtol: f64, atol: f64, max_step: f64, max_steps: f64) -> Self {
        AdaptiveSettings {
            rtol,
            atol: if atol == 0.0 { rtol } else { atol },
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

/// An adaptive embedded Runge–Kutta stepper.
///
/// Its full state is `t`, `x`, the step size proposed for the next step, and the FSAL stage
/// `f(t, x)` when it is known: [`AdaptiveStepper::save`] and [`AdaptiveStepper::restore`] carry all
/// of them, so that a restored stepper continues bit-identically.
#[derive(Debug, Clone)]
pub struct AdaptiveStepper<const N: usize> {
    method: &'static Tableau,
    settings: AdaptiveSettings,
    /// Absolute tolerance of each component: `settings.atol · nominal[i]`.
    atol: SVector<f64, N>,
    t: f64,
    pub(super) x: SVector<f64, N>,
    /// Proposed size of the next step in s; 0 when unknown (then an initial step is estimated).
    pub(super) h_next: f64,
    /// `k[0]` holds f(t, x) when `fsal_valid`.
    pub(super) k: [SVector<f64, N>; 7],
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
    /// A stepper at `(t0, x0)` using `method`, with the absolute tolerance `settings.atol ·
    /// nominal[i]` on component i. Nominal values must be positive and finite.
    pub fn new(
        method: &'static Tableau,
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
        Ok(AdaptiveStepper {
            method,
            settings,
            atol: SVector::from_fn(|i, _| settings.atol * nominal[i]),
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

    /// The absolute tolerance of each component (infinite for those outside the error control).
    pub fn atol(&self) -> &SVector<f64, N> {
        &self.atol
    }

    /// Leaves the components from `first` on out of the error control (an infinite absolute
    /// tolerance, [`super::control::controlled`]).
    pub fn exclude_from_error_control(&mut self, first: usize) {
        for i in first..N {
            self.atol[i] = f64::INFINITY;
        }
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

    pub(super) fn eval<S: OdeSystem<N>>(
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
}

/// err^(−expo) with expo = 1/(embedded_order + 1): a cube root for a 3(2) pair (cheaper than a
/// general power).
#[inline(always)]
pub(super) fn step_factor(err: f64, embedded_order: u32, expo: f64) -> f64 {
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
pub(super) fn inv_cbrt(x: f64) -> f64 {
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
/// accumulated from zero in the order of j) with scale atol_i + rtol·max(|x_i|, |y_i|).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn error_norm<const N: usize>(
    rtol: f64,
    atol: &SVector<f64, N>,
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
        let sc = atol[e] + rtol * x[e].abs().max(y[e].abs());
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
    (sum / super::control::controlled(atol)).sqrt()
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
        self.dispatch(sys, t_end, false)
    }
}

impl<const N: usize> AdaptiveStepper<N> {
    /// One accepted internal step towards `t_end` (the step [`Stepper::advance_to`] would take
    /// from here, landing on `t_end` the same way), after as many rejected ones as it needs; the
    /// FSAL stage f(t, x) of the new state is then known ([`AdaptiveStepper::fsal_stage`]). The
    /// event-locating driver steps with it; `max_steps` counts the rejections of this call only.
    pub fn step_toward<S: OdeSystem<N>>(
        &mut self,
        sys: &mut S,
        t_end: f64,
    ) -> Result<(), IntegratorError> {
        self.dispatch(sys, t_end, true)
    }

    /// [`Stepper::advance_to`] (`one` false) or [`AdaptiveStepper::step_toward`] (`one` true).
    #[inline(always)]
    fn dispatch<S: OdeSystem<N>>(
        &mut self,
        sys: &mut S,
        t_end: f64,
        one: bool,
    ) -> Result<(), IntegratorError> {
        // The two built-in pairs get a copy of the stepper specialized for their coefficients;
        // the same operations in the same order as the general one, hence the same bits.
        if std::ptr::eq(self.method, &BS32) {
            self.advance_with::<S, 4>(sys, t_end, &BS32_TAB, one)
        } else if std::ptr::eq(self.method, &DOPRI5) {
            self.advance_with::<S, 7>(sys, t_end, &DOPRI5_TAB, one)
        } else if std::ptr::eq(self.method, &RKN32) {
            self.advance_with::<S, 4>(sys, t_end, &RKN32_TAB, one)
        } else if std::ptr::eq(self.method, &KN32) {
            self.advance_with::<S, 3>(sys, t_end, &KN32_TAB, one)
        } else {
            let tab = self.method;
            self.advance_with::<S, 0>(sys, t_end, tab, one)
        }
    }

    /// Restarts at `(t, x)` after a discontinuity (an event map): forgets the FSAL stage and the
    /// proposed step (the next call estimates an initial one), keeps settings and statistics.
    pub fn restart(&mut self, t: f64, x: SVector<f64, N>) {
        self.reset_to(t, x);
        self.h_next = 0.0;
    }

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
    /// at run time only); with `one`, returns after the first accepted step.
    #[inline(always)]
    fn advance_with<S: OdeSystem<N>, const STAGES: usize>(
        &mut self,
        sys: &mut S,
        t_end: f64,
        tab: &Tableau,
        one: bool,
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
            let t = self.t;
            let p = self.method.embedded_order as f64 + 1.0;
            self.h_next = initial_step(
                sys,
                t,
                &self.x,
                &self.k[0],
                &self.atol,
                self.settings.rtol,
                p,
                t_end - t,
                self.settings.max_step,
                &mut self.stats,
            )
            .map_err(|source| IntegratorError::Model { t, source })?;
        }

        loop {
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
            let err = error_norm(
                self.settings.rtol,
                &self.atol,
                &self.k,
                &ecoef,
                &tab.e,
                s,
                &self.x,
                &self.y,
            );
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
                if last || one {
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
