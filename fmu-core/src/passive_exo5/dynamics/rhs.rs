//! The right-hand side of PassiveExo5's 25 integrated states, x = (φ, ξ, φ̇, ξ̇, W_in, W_diss,
//! W_human_pos, W_human_neg, J_tau2),
//! and the cache that lets an evaluation at the coordinates of the last one skip the kinematics
//! and the factorization of M.

use super::{store_pairs, ModelError, PassiveExo5, Workspace, NL, NQ};
use crate::passive_exo5::{State, NX};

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
    pub(in crate::passive_exo5) ws: Workspace,
    /// Evaluations at new coordinates so far (the costly ones), for
    /// [`PassiveExo5Sim::position_evaluations`]. Not part of any decision: the cache is not saved.
    position_evals: u64,
}

impl RhsCache {
    /// Evaluations at new coordinates so far (the costly ones), over the life of the cache.
    pub fn position_evaluations(&self) -> u64 {
        self.position_evals
    }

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
    /// The right-hand side of the 25 integrated states x = (φ, ξ, φ̇, ξ̇, W_in, W_diss,
    /// W_human_pos, W_human_neg, J_tau2) for hinge torques τ (N·m) and axial forces F (N):
    /// dx = (φ̇, ξ̇, φ̈, ξ̈, P_in, P_diss, the effort rates of [`PassiveExo5::effort_rates`]).
    /// Reuses `cache` when x's (q, q̇) is the state it holds. No heap allocation.
    #[inline(always)]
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
        let (pw, effort) = rest.split_first_chunk_mut::<2>().expect("NX = 2 NQ + 5");
        store_pairs(pw, &[p_in, p_diss]);
        let effort: &mut [f64; 3] = effort.try_into().expect("NX = 2 NQ + 5");
        *effort = Self::effort_rates(qd, tau);
        Ok(())
    }
}
