//! PassiveExo5's reference controller, PI + feed-forward on the hinge angular velocities, and the
//! reader of its feed-forward table. The Rust masters (the examples `pi_control`, `sweep` and
//! `bench_master`) and tests/tests/pi_control.rs all run this code, so the tests check the
//! algorithm the examples ship. The Python master (examples/python/pi_control.py) implements the
//! same algorithm; the tests require the two to agree to 1e-9.
//!
//! # The loop (seed 001's form, one PI per hinge on the angular velocity)
//! At each communication point t_k = k·h (h = 1 ms, k = 0..359):
//! e_i = ω_ref,i(t_k) − ω_i(t_k); I_i += e_i·h; τ_i = τ_ff,i(t_k) + Kp_i e_i + Ki_i I_i,
//! held over [t_k, t_k + h]. τ_ff is the inverse-dynamics feed-forward table shipped in
//! `examples/data/passive_exo5_feedforward.csv` (fmu-core's `feedforward_table` example writes it).
//!
//! # Gains
//! Kp = (120, 75, 20, 6, 35) N·m·s/rad, Ki = 10·Kp N·m/rad (docs/MODEL.md §1.6). Kp is
//! ordered like the inertia each hinge drives (the diagonal of the angle block of M: about 76,
//! 36, 2.9, 0.23 and 9 kg·m²; the ankle moves the whole body, the stance knee everything above
//! it), but not proportional to it: Kp/I is about 1.6, 2.1, 7, 26 and 3.9 1/s, so the light
//! swing knee has the stiffest loop and the stance loops are slow; the feed-forward does most of
//! the work and the PI removes what it leaves. Ki = 10 Kp puts the integral corner at 10 rad/s
//! (time constant 0.1 s), well inside the 0.36 s phase, so the integral removes the drift the
//! feed-forward leaves (springs not exactly at equilibrium, model mismatch) without making the
//! loop oscillate.

use std::path::Path;

use fmu_core::passive_exo5::reference::feedforward_table;
use fmu_core::passive_exo5::{Params, PassiveExo5};

/// Proportional gains in N·m·s/rad, hinges 1..5.
pub const KP: [f64; 5] = [120.0, 75.0, 20.0, 6.0, 35.0];
/// Integral gains in N·m/rad (10 Kp).
pub const KI: [f64; 5] = [1200.0, 750.0, 200.0, 60.0, 350.0];

/// One row of the feed-forward table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedForward {
    /// Time in s.
    pub t: f64,
    /// Reference angles in rad.
    pub phi_ref: [f64; 5],
    /// Reference angular velocities in rad/s.
    pub dphi_ref: [f64; 5],
    /// Link spring lengths at static equilibrium in m.
    pub xi_eq: [f64; 5],
    /// Feed-forward torques in N·m.
    pub tau_ff: [f64; 5],
}

/// Reads the feed-forward CSV; the error names the file and the fix.
pub fn read_feedforward(path: &Path) -> Result<Vec<FeedForward>, String> {
    read_table(
        path,
        &format!(
            "cargo run --release -p fmu-core --example feedforward_table {}",
            path.display()
        ),
    )
}

/// Reads a feed-forward CSV in this table's 21 columns (time, phi_ref, dphi_ref, xi_eq, tau_ff);
/// `regenerate` is the command that writes it, which the error for a missing file names.
pub fn read_table(path: &Path, regenerate: &str) -> Result<Vec<FeedForward>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        format!(
            "cannot read the feed-forward table {}: {e}; regenerate it with `{regenerate}`",
            path.display()
        )
    })?;
    let mut rows = Vec::new();
    for (n, line) in text.lines().enumerate().skip(1) {
        let v: Result<Vec<f64>, _> = line.split(',').map(|s| s.trim().parse::<f64>()).collect();
        let v = v.map_err(|e| format!("{}:{}: {e}", path.display(), n + 1))?;
        if v.len() != 21 {
            return Err(format!(
                "{}:{}: expected 21 columns, found {}",
                path.display(),
                n + 1,
                v.len()
            ));
        }
        let a = |k: usize| [v[k], v[k + 1], v[k + 2], v[k + 3], v[k + 4]];
        rows.push(FeedForward {
            t: v[0],
            phi_ref: a(1),
            dphi_ref: a(6),
            xi_eq: a(11),
            tau_ff: a(16),
        });
    }
    Ok(rows)
}

/// The feed-forward table of `params` (the rows the shipped CSV holds for the defaults), for a
/// master that runs the FMU with other parameters.
pub fn feedforward_of(params: &Params) -> Result<Vec<FeedForward>, String> {
    let model = PassiveExo5::new(*params).map_err(|e| e.to_string())?;
    let rows = feedforward_table(&model, 0.36, 1e-3).map_err(|e| e.to_string())?;
    Ok(rows
        .iter()
        .map(|r| FeedForward {
            t: r.t,
            phi_ref: r.phi,
            dphi_ref: r.dphi,
            xi_eq: r.xi,
            tau_ff: r.tau,
        })
        .collect())
}

/// The PI + feed-forward controller state.
#[derive(Debug, Clone, Default)]
pub struct Controller {
    integral: [f64; 5],
}

impl Controller {
    /// Torques for the measured angular velocities `dphi` at row `ff` (step `h` in s).
    pub fn torques(&mut self, ff: &FeedForward, dphi: &[f64; 5], h: f64) -> [f64; 5] {
        let mut tau = [0.0; 5];
        for i in 0..5 {
            let e = ff.dphi_ref[i] - dphi[i];
            self.integral[i] += e * h;
            tau[i] = ff.tau_ff[i] + KP[i] * e + KI[i] * self.integral[i];
        }
        tau
    }
}
