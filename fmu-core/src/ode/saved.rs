//! The saved format of an [`Integrator`]: its complete state as [`Integrator::WORDS`] f64 words
//! (for saved FMU states), written by [`Integrator::save_words`] and read back by
//! [`Integrator::restore_words`].

use nalgebra::{SMatrix, SVector};

use super::{AdaptiveSettings, AdaptiveSnapshot, AdaptiveStepper, Integrator, Rk4Stepper, Stats};
use super::{
    ImplicitCounts, ImplicitSnapshot, ImplicitStepper, Stepper, BS32, DOPRI5, KN32, RKN32,
};

/// Words of an explicit stepper: kind, t, x, h, FSAL flag, FSAL stage, statistics (3),
/// settings (4).
const fn explicit_words(n: usize) -> usize {
    2 * n + 11
}

/// Words of the implicit stepper: kind, t, x, h, statistics (3), settings (4), the step size of
/// the factorization, the flags (Jacobian present, current, stale), η, the counters (3), the
/// last accepted error, and the Jacobian (N², column by column).
const fn implicit_words(n: usize) -> usize {
    n * n + n + 19
}

impl<const N: usize> Integrator<N> {
    /// Number of words [`Integrator::save_words`] writes: the longer of the two layouts
    /// (explicit, implicit); the shorter is padded with zeros.
    pub const WORDS: usize = if implicit_words(N) > explicit_words(N) {
        implicit_words(N)
    } else {
        explicit_words(N)
    };
    /// Appends the complete state ([`Integrator::WORDS`] words; kind 1 Dormand–Prince 5(4),
    /// 2 Bogacki–Shampine 3(2), 3 RK4, 4 Runge–Kutta–Nyström 3(2), 5 Kutta–Nyström 3(2),
    /// 6 TR-BDF2).
    pub fn save_words(&self, out: &mut Vec<f64>) {
        let start = out.len();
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
            Integrator::Implicit(st) => {
                let s = st.save();
                out.push(6.0);
                out.push(s.t);
                out.extend(s.x.iter());
                out.push(s.h_next);
                out.extend([
                    s.stats.accepted as f64,
                    s.stats.rejected as f64,
                    s.stats.rhs_evals as f64,
                ]);
                let c = st.settings();
                out.extend([c.rtol, c.atol, c.max_step, c.max_steps as f64]);
                let flag = |b: bool| if b { 1.0 } else { 0.0 };
                out.extend([
                    s.h_lu,
                    flag(s.jac.is_some()),
                    flag(s.jac_current),
                    flag(s.jac_stale),
                    s.eta,
                    s.counts.jacobians as f64,
                    s.counts.factorizations as f64,
                    s.counts.newton_iterations as f64,
                    s.err_prev,
                ]);
                out.extend(s.jac.unwrap_or_else(SMatrix::zeros).iter());
            }
        }
        out.resize(start + Self::WORDS, 0.0);
    }

    /// The implicit stepper from its words (kind 6).
    fn restore_implicit(w: &[f64], nominal: &[f64; N]) -> Option<Self> {
        let t = w[1];
        let x = SVector::<f64, N>::from_column_slice(&w[2..2 + N]);
        let h_next = w[2 + N];
        let st = &w[3 + N..6 + N];
        let c = &w[6 + N..10 + N];
        let r = &w[10 + N..19 + N];
        let counters = [st[0], st[1], st[2], r[5], r[6], r[7], c[3]];
        if counters.iter().any(|v| *v < 0.0 || v.fract() != 0.0) {
            return None;
        }
        let settings = AdaptiveSettings {
            rtol: c[0],
            atol: c[1],
            max_step: c[2],
            max_steps: c[3] as u64,
        };
        let jac = SMatrix::<f64, N, N>::from_column_slice(&w[19 + N..19 + N + N * N]);
        let mut s = ImplicitStepper::new(settings, nominal, t, x).ok()?;
        s.restore(&ImplicitSnapshot {
            t,
            x,
            h_next,
            err_prev: r[8],
            jac: (r[1] != 0.0).then_some(jac),
            jac_current: r[2] != 0.0,
            jac_stale: r[3] != 0.0,
            h_lu: r[0],
            eta: r[4],
            stats: Stats {
                accepted: st[0] as u64,
                rejected: st[1] as u64,
                rhs_evals: st[2] as u64,
            },
            counts: ImplicitCounts {
                jacobians: r[5] as u64,
                factorizations: r[6] as u64,
                newton_iterations: r[7] as u64,
            },
        });
        Some(Integrator::Implicit(s))
    }

    /// Rebuilds a stepper from words written by [`Integrator::save_words`], with the nominal
    /// values of the model's states (constants of the model, so not saved); `None` for words of
    /// the wrong length, an unknown kind, non-integer or negative counters, or invalid settings.
    pub fn restore_words(w: &[f64], nominal: &[f64; N]) -> Option<Self> {
        if w.len() != Self::WORDS || w.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let kind = w[0];
        if kind == 6.0 {
            return Self::restore_implicit(w, nominal);
        }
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
            let mut a = AdaptiveStepper::new(tab, settings, nominal, t, x).ok()?;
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
