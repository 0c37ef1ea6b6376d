//! Step-size control shared by the adaptive explicit stepper ([`super::AdaptiveStepper`]) and the
//! implicit one ([`super::ImplicitStepper`]): the factors a step size may change by, how a step
//! is cut to land on the end of a call, the checks before a step, the weighted RMS norm and the
//! initial step estimate.

use nalgebra::SVector;

use super::{OdeSystem, Stats};
use crate::error::{IntegratorError, ModelError};

/// Safety factor on the step-size factor err^(−1/(p+1)).
pub(super) const SAFETY: f64 = 0.9;
/// The smallest factor a step size changes by.
pub(super) const FAC_MIN: f64 = 0.2;
/// The largest factor a step size changes by.
pub(super) const FAC_MAX: f64 = 5.0;
/// A step lands on the end of the interval when the proposal reaches within this factor of it.
const STRETCH: f64 = 1.1;

/// The next step of a call of `advance_to(t_end)`.
pub(super) struct Planned {
    /// Its size in s.
    pub h: f64,
    /// The proposal before landing cut or stretched it (what a landed step hands on).
    pub unclipped: f64,
    /// Whether it lands on t_end.
    pub last: bool,
}

/// The step from `t` towards `t_end` for the proposal `h_next`, at most `max_step`, checked:
/// landing exactly, by taking the rest when the proposal reaches within 10 % of it (as MATLAB's
/// ode45 does; the step-size factor's safety margin of 0.9 covers the stretch), so that neither a
/// sliver step nor a second step for the last tenth of the interval is left, and not beyond
/// `max_step` except by the rounding of an interval made of max_step-long steps. Refused when
/// the step has shrunk to the rounding of t (with the model's last error, if a failed
/// evaluation shrank it) or when the call has taken `max_steps` steps.
pub(super) fn plan_step(
    t: f64,
    t_end: f64,
    h_next: f64,
    max_step: f64,
    steps_this_call: u64,
    max_steps: u64,
    last_model_error: &mut Option<ModelError>,
) -> Result<Planned, IntegratorError> {
    let remaining = t_end - t;
    let mut h = h_next.min(max_step);
    let unclipped = h;
    let last = h >= remaining * (1.0 - 1e-12)
        || (h * STRETCH >= remaining && remaining * (1.0 - 1e-12) <= max_step);
    if last {
        h = remaining;
    }
    let h_min = 16.0 * f64::EPSILON * t.abs().max(t_end.abs()).max(1.0);
    if h < h_min && !last {
        return Err(match last_model_error.take() {
            Some(source) => IntegratorError::Model { t, source },
            None => IntegratorError::StepSizeTooSmall { t, h },
        });
    }
    if steps_this_call >= max_steps {
        return Err(IntegratorError::MaxStepsExceeded { t, max_steps });
    }
    Ok(Planned { h, unclipped, last })
}

/// The number of components under error control: those with a finite absolute tolerance. A
/// component left out of it ([`super::Integrator::exclude_from_error_control`]) has an infinite
/// one, so its scaled error is 0 and adds nothing to a norm's sum, and the norm's mean is over
/// the others: a quadrature added to a system changes no step size.
#[inline(always)]
pub(super) fn controlled<const N: usize>(atol: &SVector<f64, N>) -> f64 {
    atol.iter().filter(|a| a.is_finite()).count() as f64
}

/// Weighted RMS norm of `v` with scale atol_i + rtol·max(|x_i|, |y_i|), over the components
/// under error control ([`controlled`]).
pub(super) fn weighted_rms<const N: usize>(
    v: &SVector<f64, N>,
    x: &SVector<f64, N>,
    y: &SVector<f64, N>,
    atol: &SVector<f64, N>,
    rtol: f64,
) -> f64 {
    let mut sum = 0.0;
    for i in 0..N {
        let sc = atol[i] + rtol * x[i].abs().max(y[i].abs());
        let r = v[i] / sc;
        sum += r * r;
    }
    (sum / controlled(atol)).sqrt()
}

/// Initial step estimate of Hairer, Nørsett & Wanner (II.4) at (t, x0) with f0 = f(t, x0), for
/// an error estimate of order `p` (the embedded order + 1), at most `span` and `max_step`; one
/// extra evaluation, counted in `stats`.
#[allow(clippy::too_many_arguments)]
pub(super) fn initial_step<S: OdeSystem<N>, const N: usize>(
    sys: &mut S,
    t: f64,
    x0: &SVector<f64, N>,
    f0: &SVector<f64, N>,
    atol: &SVector<f64, N>,
    rtol: f64,
    p: f64,
    span: f64,
    max_step: f64,
    stats: &mut Stats,
) -> Result<f64, ModelError> {
    let d0 = weighted_rms(x0, x0, x0, atol, rtol);
    let d1 = weighted_rms(f0, x0, x0, atol, rtol);
    let h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    let h0 = h0.min(span).min(max_step);
    let x1 = x0 + f0 * h0;
    stats.rhs_evals += 1;
    let mut f1 = SVector::<f64, N>::zeros();
    sys.rhs(t + h0, &x1, &mut f1)?;
    let d2 = weighted_rms(&(f1 - f0), x0, x0, atol, rtol) / h0;
    let h1 = if d1.max(d2) <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(1.0 / p)
    };
    Ok((100.0 * h0).min(h1).min(span).min(max_step))
}
