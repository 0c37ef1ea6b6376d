//! Shared by the criterion bench (benches/passive_exo5.rs) and the callgrind probe
//! (benches/perf_probe.rs): the feed-forward table, the reference PI controller, and the runs
//! they measure. A module of each (`mod support;`), not part of the library, and not a bench
//! target of its own (fmu-core/Cargo.toml sets `autobenches = false`).

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use fmu_core::passive_exo5::{info, vr, Coords, PassiveExo5Sim, NL};
use fmu_core::sim::Simulation;

/// One row of examples/data/passive_exo5_feedforward.csv.
#[derive(Clone, Copy)]
pub struct Row {
    pub phi: [f64; 5],
    pub dphi: [f64; 5],
    pub xi: [f64; 5],
    pub tau: [f64; 5],
}

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf()
}

pub fn feedforward() -> Vec<Row> {
    let path = root().join("examples/data/passive_exo5_feedforward.csv");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|s| s.trim().parse().unwrap()).collect();
            let a = |k: usize| [v[k], v[k + 1], v[k + 2], v[k + 3], v[k + 4]];
            Row {
                phi: a(1),
                dphi: a(6),
                xi: a(11),
                tau: a(16),
            }
        })
        .collect()
}

/// The reference controller of examples/src/passive_pi.rs (same gains, same loop form).
pub const KP: [f64; 5] = [120.0, 75.0, 20.0, 6.0, 35.0];
pub const KI: [f64; 5] = [1200.0, 750.0, 200.0, 60.0, 350.0];

/// Solver settings of one phase run: `solver` code (0 auto, 1 DOPRI5, 2 BS32, 3 RK4, 4 RKN32,
/// 5 KN32),
/// rtol.
#[derive(Clone, Copy)]
pub struct Setting {
    pub name: &'static str,
    pub solver: f64,
    pub rtol: f64,
    /// solver_atol; 0 keeps the FMU's default.
    pub atol: f64,
}

/// Runs the 0.36 s phase under the PI + feed-forward controller at 1 ms steps; returns the
/// final angles and the right-hand-side evaluations.
pub fn phase(ff: &[Row], s: Setting, values0: &[f64], derivs: &[f64]) -> ([f64; 5], u64) {
    let mut values = values0.to_vec();
    values[vr::SOLVER as usize] = s.solver;
    if s.atol > 0.0 {
        values[vr::SOLVER_ATOL as usize] = s.atol;
    }
    let mut sim = PassiveExo5Sim::new();
    sim.initialize(&mut values, 0.0, Some(s.rtol)).unwrap();
    let h = 1e-3;
    let mut integral = [0.0; 5];
    for (k, row) in ff.iter().enumerate().take(360) {
        for i in 0..NL {
            let e = row.dphi[i] - values[vr::DPHI as usize + i];
            integral[i] += e * h;
            values[vr::TAU as usize + i] = row.tau[i] + KP[i] * e + KI[i] * integral[i];
        }
        sim.do_step(&mut values, (k + 1) as f64 * h, derivs)
            .unwrap();
    }
    let mut phi = [0.0; 5];
    phi.copy_from_slice(&values[vr::PHI as usize..vr::PHI as usize + 5]);
    (phi, sim.stats().rhs_evals)
}

/// Start values of the phase: the first reference posture, springs in static equilibrium.
pub fn start_values(ff: &[Row]) -> Vec<f64> {
    let mut values = info().start_values();
    for i in 0..NL {
        values[vr::PHI as usize + i] = ff[0].phi[i];
        values[vr::DPHI as usize + i] = ff[0].dphi[i];
        values[vr::XI as usize + i] = ff[0].xi[i];
    }
    values[vr::INIT_EQUILIBRIUM as usize] = 1.0;
    values
}

pub fn open_loop(ff: &[Row], rtol: f64, values0: &[f64], derivs: &[f64]) -> u64 {
    let mut values = values0.to_vec();
    for i in 0..NL {
        values[vr::TAU as usize + i] = ff[0].tau[i];
    }
    let mut sim = PassiveExo5Sim::new();
    sim.initialize(&mut values, 0.0, Some(rtol)).unwrap();
    sim.do_step(&mut values, 0.36, derivs).unwrap();
    sim.stats().rhs_evals
}

pub const PHASE_SETTINGS: [Setting; 6] = [
    // The FMU's defaults.
    Setting {
        name: "auto_rtol1e-6",
        solver: 0.0,
        rtol: 1e-6,
        atol: 0.0,
    },
    // The equal-accuracy setting of bench/run_bench.py: auto runs the Kutta–Nyström pair there
    // (max angle error 1.2e-7 rad).
    Setting {
        name: "auto_rtol1e-6_atol1e-6",
        solver: 0.0,
        rtol: 1e-6,
        atol: 1e-6,
    },
    Setting {
        name: "dopri5_rtol1e-6",
        solver: 1.0,
        rtol: 1e-6,
        atol: 0.0,
    },
    Setting {
        name: "kn32_rtol1e-6_atol1e-6",
        solver: 5.0,
        rtol: 1e-6,
        atol: 1e-6,
    },
    Setting {
        name: "rkn32_rtol1e-6_atol1e-6",
        solver: 4.0,
        rtol: 1e-6,
        atol: 1e-6,
    },
    Setting {
        name: "bs32_rtol1e-6_atol1e-6",
        solver: 2.0,
        rtol: 1e-6,
        atol: 1e-6,
    },
];

/// A generic state near the reference posture, moving.
pub fn generic_state(ff: &[Row]) -> (Coords, Coords) {
    let mut q = Coords::zeros();
    let mut qd = Coords::zeros();
    for i in 0..NL {
        q[i] = ff[100].phi[i];
        q[NL + i] = ff[100].xi[i] * (1.0 + 0.01 * i as f64);
        qd[i] = ff[100].dphi[i];
        qd[NL + i] = 0.01 * (i as f64 - 2.0);
    }
    (q, qd)
}
