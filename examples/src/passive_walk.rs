//! PassiveExo5Walk walking step after step: the controller of the reference gait
//! (fmu_core::passive_exo5::gait), the reader of its feed-forward table, the co-simulation
//! master over the packaged FMU and the per-step summary. The Rust master
//! (examples/examples/walk.rs) and tests/tests/walk.rs run this code; the Python master
//! (examples/python/walk.py) implements the same algorithm, and tests/python/test_walk.py
//! requires the two to agree to 1e-9.
//!
//! # The controller (fmu_core's `gait::closed_loop`, through the FMU)
//! PI + feed-forward on the hinge angular velocities, in the FMU's current labels (link 1 the
//! current stance shin), with the phase s = t − t₀ since the last strike:
//! e = ω_ref(s) − ω, I += e·Δt, τ = (τ_ff(s) + Kp e) + Ki I, Δt the coming communication step,
//! gains `Gains::WALK` (Kp = (360, 225, 100, 30, 105) N·m·s/rad, Ki = 10 Kp). The table (every
//! 1 ms from 0 to T = 0.45 s) is interpolated linearly in s (`closed_loop::interpolate`), its
//! last row held beyond T. At every communication point where `n_strikes` has changed, t₀ becomes
//! the FMU's `t_strike` and the integrals restart at the angle error, I = φ_ref(s) − φ, so that
//! the PI is a PD on the angle error from the start of each step. F = 0 (the links are damped by
//! the model's b_link).
//!
//! # The master
//! 1 ms communication steps on the grid t_k = k·1e-3, fmi2SetupExperiment(tolerance 1e-6,
//! start 0, no stop time). At each communication point t: read the outputs, restart the phase if
//! `n_strikes` changed, compute τ for the step to the next grid point (row i of the record holds
//! the outputs at its time and the τ applied from there to the next row), set τ, save the FMU
//! state (fmi2GetFMUstate), fmi2DoStep. The walk ends at the communication point of strike
//! `strikes` (its row repeats the last τ).
//!
//! **A communication point at each strike.** When a step contains a strike (`n_strikes` has
//! advanced), the master restores the state saved before it and steps to the strike time the FMU
//! reported (`t_strike`) instead; if that step ends just before the located event (the indicator
//! a hair above zero), a further [`STRIKE_NUDGE`] = 1e-9 s applies it. That point becomes a
//! communication point of the record: its state is the one right after the impact map and the
//! leg exchange, in the new labels (the post-impact state of the per-step table), and the
//! controller restarts there; the next step goes on to the next grid point. This is where the
//! masters differ from fmu_core's closed loop, which holds the old step's torques, in the new
//! labels, up to the next grid point: up to 1 ms of a stance-ankle torque of −185 N·m where the
//! new step wants −9 N·m, which scatters the post-impact states by a few 1e-4 rad from step to
//! step.
//!
//! # The start
//! A lead-in walk from the reference at table row [`LEAD_IN_ROW`] (s = 0.1 s, mid-swing): phi =
//! φ_ref, dphi = φ̇_ref, xi = ξ_eq with init_equilibrium = true, dxi = 0, phase origin
//! t₀ = −0.1 s, to [`LEAD_IN_STRIKES`] strikes and on to the first communication point at phase
//! [`LEAD_IN_PHASE`] = 0.2 s or later. The demo walk starts a fresh instance at that state (phi,
//! xi, dphi, dxi, init_equilibrium = false) with t₀ = −s there, so that it starts on its cycle:
//! walked from the reference's start directly (springs at rest in equilibrium), the first two
//! strikes come 7 ms late and 5 ms early and the post-impact states of steps 5–10 still spread
//! by 9.4e-4 rad; from the lead-in's state, by under 1e-4 rad.
//!
//! # The per-step summary ([`steps`])
//! Step j runs from strike j − 1 (the start for j = 1) to strike j.
//! - duration: the phase s at strike j, t_strike − t₀ (for step 1 from the start's phase);
//! - step length: the change of `x_stance` across strike j;
//! - double support: from strike j − 1 to the lift-off, whose time the FMU reports
//!   (`t_lift_off`, read at the first communication point after it); 0 for step 1, which starts
//!   in mid-swing;
//! - clearance: the lowest `swing_y` at the communication points between 15 % and 85 % of the
//!   swing, the swing from the lift-off (the start for step 1) to strike j; `lowest`: over the
//!   whole swing;
//! - energy lost: the change of `W_impact` across strike j;
//! - spring energy: max − min of `E_spring` over the communication points of the step (from the
//!   point of strike j − 1, or the start, to the last one before strike j): what the springs
//!   store and give back within it;
//! - the post-impact state: phi, xi, dphi, dxi at the communication point of strike j (above).

use std::path::Path;

use fmu_core::passive_exo5::gait::closed_loop::{interpolate, Gains};
use fmu_core::passive_exo5::reference::FeedForwardRow;
use fmu_import::Fmu;

use crate::passive_pi::read_table;

/// Communication step (s).
pub const H: f64 = 1e-3;
/// The solver tolerance given to fmi2SetupExperiment.
pub const TOLERANCE: f64 = 1e-6;
/// Number of heel strikes the walk runs to.
pub const STRIKES: usize = 10;
/// The table row the lead-in walk starts at: the reference at s = 0.1 s.
pub const LEAD_IN_ROW: usize = 100;
/// The strikes of the lead-in walk before the demo walk's start.
pub const LEAD_IN_STRIKES: usize = 5;
/// The phase (s) after the last lead-in strike from which the demo walk starts (mid-swing).
pub const LEAD_IN_PHASE: f64 = 0.2;
/// The step (s) past the reported strike time that reads the state after the strike when the
/// step to the strike time ends just before the event.
pub const STRIKE_NUDGE: f64 = 1e-9;
/// The controller gains (`Gains::WALK`).
pub const GAINS: Gains = Gains::WALK;
/// The walk's feed-forward table, relative to the repository root.
pub const TABLE: &str = "examples/data/passive_exo5_walk_feedforward.csv";

/// The columns of the walk's CSV, in order; `time` first.
pub fn columns() -> Vec<String> {
    let mut c: Vec<String> = [
        "time",
        "n_strikes",
        "stance_leg",
        "double_support",
        "t_strike",
        "s",
        "x_stance",
        "swing_y",
        "y_rear",
    ]
    .map(String::from)
    .to_vec();
    c.extend(indexed("phi", 5));
    c.extend(indexed("xi", 5));
    c.extend(indexed("dphi", 5));
    c.extend(indexed("dxi", 5));
    c.extend(indexed("tau", 5));
    c.extend(indexed("phi_ref", 5));
    c.extend(REAL_SCALARS.map(String::from));
    for p in ["A_x", "A_y"] {
        c.extend(indexed(p, 6));
    }
    for p in ["B_x", "B_y", "C_x", "C_y"] {
        c.extend(indexed(p, 5));
    }
    c
}

const REAL_SCALARS: [&str; 8] = [
    "E_total",
    "W_in",
    "W_diss",
    "W_impact",
    "E_spring",
    "cop_x",
    "lambda_y",
    "t_lift_off",
];

fn indexed(p: &str, n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("{p}[{i}]")).collect()
}

/// The columns of the per-step CSV, in order.
pub fn step_columns() -> Vec<String> {
    let mut c: Vec<String> = [
        "step",
        "t_strike",
        "duration",
        "step_length",
        "double_support",
        "clearance",
        "lowest",
        "energy_lost",
        "spring_energy",
    ]
    .map(String::from)
    .to_vec();
    for p in ["phi", "xi", "dphi", "dxi"] {
        c.extend(indexed(&format!("{p}_post"), 5));
    }
    c
}

/// Reads the walk's feed-forward table (21 columns as passive_pi's); the error names the file
/// and the fix.
pub fn read_walk_table(path: &Path) -> Result<Vec<FeedForwardRow>, String> {
    let regen = format!(
        "cargo run --release -p fmu-core --example walk_feedforward {}",
        path.display()
    );
    let rows = read_table(path, &regen)?;
    if rows.len() < 2 || rows[0].t != 0.0 {
        return Err(format!(
            "{}: expected rows every 1 ms from s = 0; regenerate it with `{regen}`",
            path.display()
        ));
    }
    Ok(rows
        .iter()
        .map(|r| FeedForwardRow {
            t: r.t,
            phi: r.phi_ref,
            dphi: r.dphi_ref,
            xi: r.xi_eq,
            tau: r.tau_ff,
        })
        .collect())
}

/// The walk's controller: PI + feed-forward on the angular velocities with the phase restarted
/// at each strike (module docs).
#[derive(Debug, Clone)]
pub struct Controller {
    /// The gains.
    pub gains: Gains,
    integral: [f64; 5],
}

impl Controller {
    /// A controller with `gains`.
    pub fn new(gains: Gains) -> Self {
        Controller {
            gains,
            integral: [0.0; 5],
        }
    }

    /// The torques at phase `s` for the measured angles `phi` and rates `dphi`, to be held for
    /// `dt` (the integral's increment); `restart`: the integrals restart at the angle error
    /// first (the start, or a new strike).
    pub fn torques(
        &mut self,
        table: &[FeedForwardRow],
        s: f64,
        restart: bool,
        phi: &[f64; 5],
        dphi: &[f64; 5],
        dt: f64,
    ) -> ([f64; 5], FeedForwardRow) {
        let ff = interpolate(table, s);
        let g = &self.gains;
        let mut tau = [0.0; 5];
        for j in 0..5 {
            if restart {
                self.integral[j] = ff.phi[j] - phi[j];
            }
            let e = ff.dphi[j] - dphi[j];
            self.integral[j] += e * dt;
            tau[j] = ff.tau[j] + g.kp[j] * e + g.ki[j] * self.integral[j];
        }
        (tau, ff)
    }
}

/// The state right after a strike, read at its communication point (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct StrikeState {
    /// The strike time the FMU reported (s).
    pub t_strike: f64,
    /// phi, xi, dphi, dxi in the new labels.
    pub phi: [f64; 5],
    /// Spring section lengths (m).
    pub xi: [f64; 5],
    /// Angular velocities (rad/s).
    pub dphi: [f64; 5],
    /// Spring section rates (m/s).
    pub dxi: [f64; 5],
}

/// Where a walk starts.
#[derive(Debug, Clone, PartialEq)]
pub enum Start {
    /// The reference at table row `row`: phi = φ_ref, dphi = φ̇_ref, the link springs in static
    /// equilibrium (init_equilibrium), dxi = 0, the phase the row's.
    Reference {
        /// The table row.
        row: usize,
    },
    /// A given single-support state at a given phase.
    State(StartState),
}

/// A single-support start state and its phase.
#[derive(Debug, Clone, PartialEq)]
pub struct StartState {
    /// The phase s at the start (s).
    pub phase: f64,
    /// Angles (rad).
    pub phi: [f64; 5],
    /// Spring section lengths (m).
    pub xi: [f64; 5],
    /// Angular velocities (rad/s).
    pub dphi: [f64; 5],
    /// Spring section rates (m/s).
    pub dxi: [f64; 5],
}

/// The demo walk's start (module docs): the lead-in walk from [`Start::Reference`] at
/// [`LEAD_IN_ROW`] to [`LEAD_IN_STRIKES`] strikes and on to the first communication point at
/// phase [`LEAD_IN_PHASE`] or later; its state and phase there.
pub fn lead_in(fmu: &Fmu, table: &[FeedForwardRow]) -> Result<StartState, String> {
    let lead = run_walk(
        fmu,
        table,
        &Start::Reference { row: LEAD_IN_ROW },
        LEAD_IN_STRIKES + 1,
    )
    .map_err(|e| format!("the lead-in walk: {e}"))?;
    let (n, s) = (lead.col("n_strikes"), lead.col("s"));
    let row = lead
        .rows
        .iter()
        .find(|r| r[n] == LEAD_IN_STRIKES as f64 && r[s] >= LEAD_IN_PHASE)
        .ok_or("the lead-in walk has no communication point at the start phase")?;
    let get = |p: &str| -> [f64; 5] {
        let i = lead.col(&format!("{p}[1]"));
        std::array::from_fn(|j| row[i + j])
    };
    Ok(StartState {
        phase: row[s],
        phi: get("phi"),
        xi: get("xi"),
        dphi: get("dphi"),
        dxi: get("dxi"),
    })
}

/// The demo walk: [`lead_in`], then `strikes` strikes ([`STRIKES`] in the demo) from its state.
pub fn demo_walk(fmu: &Fmu, table: &[FeedForwardRow], strikes: usize) -> Result<WalkRun, String> {
    let start = lead_in(fmu, table)?;
    run_walk(fmu, table, &Start::State(start), strikes)
}

/// The record of a walk.
#[derive(Debug, Clone)]
pub struct WalkRun {
    /// [`columns`].
    pub columns: Vec<String>,
    /// One row per communication point, t_k = k·h.
    pub rows: Vec<Vec<f64>>,
    /// The state at each strike.
    pub strikes: Vec<StrikeState>,
}

impl WalkRun {
    /// The index of column `name` (panics on an unknown name).
    pub fn col(&self, name: &str) -> usize {
        self.columns
            .iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    }

    /// Column `name` over all rows.
    pub fn series(&self, name: &str) -> Vec<f64> {
        let i = self.col(name);
        self.rows.iter().map(|r| r[i]).collect()
    }
}

/// Runs the walk on `fmu` (PassiveExo5Walk.fmu) with the feed-forward `table` to `strikes`
/// strikes; the error says where and why the FMU stopped.
pub fn run_walk(
    fmu: &Fmu,
    table: &[FeedForwardRow],
    start: &Start,
    strikes: usize,
) -> Result<WalkRun, String> {
    let inst = fmu.instantiate("walk").map_err(|e| e.to_string())?;
    let last_message = || {
        inst.messages()
            .last()
            .map(|m| m.message.clone())
            .unwrap_or_default()
    };
    let call =
        |r: Result<(), fmu_import::CallError>| r.map_err(|e| format!("{e}: {}", last_message()));
    call(inst.setup_experiment(Some(TOLERANCE), 0.0, None))?;
    let vrs = |p: &str| fmu.vrs(&indexed(p, 5));
    let (phi0, xi0, dphi0, dxi0, equilibrium, phase0) = match start {
        Start::Reference { row } => {
            let r0 = table
                .get(*row)
                .ok_or_else(|| format!("the feed-forward table has no row {row}"))?;
            (r0.phi, r0.xi, r0.dphi, [0.0; 5], true, r0.t)
        }
        Start::State(x) => (x.phi, x.xi, x.dphi, x.dxi, false, x.phase),
    };
    call(inst.set_real(&vrs("phi"), &phi0))?;
    call(inst.set_real(&vrs("dphi"), &dphi0))?;
    call(inst.set_real(&vrs("xi"), &xi0))?;
    call(inst.set_real(&vrs("dxi"), &dxi0))?;
    call(inst.set_boolean(&[fmu.vr("init_equilibrium")], &[equilibrium]))?;
    call(inst.enter_initialization_mode())?;
    call(inst.exit_initialization_mode())?;

    let columns = columns();
    // The real outputs read at each point, and where they go in the row.
    let real_names: Vec<String> = columns
        .iter()
        .filter(|c| {
            !matches!(
                c.as_str(),
                "time" | "n_strikes" | "stance_leg" | "double_support" | "s"
            ) && !c.starts_with("tau[")
                && !c.starts_with("phi_ref[")
        })
        .cloned()
        .collect();
    let real_vrs = fmu.vrs(&real_names);
    let real_at: Vec<usize> = real_names
        .iter()
        .map(|n| columns.iter().position(|c| c == n).unwrap())
        .collect();
    let at = |name: &str| columns.iter().position(|c| c == name).unwrap();
    let (i_time, i_n, i_leg, i_ds, i_s) = (
        at("time"),
        at("n_strikes"),
        at("stance_leg"),
        at("double_support"),
        at("s"),
    );
    let (i_phi, i_xi, i_dphi, i_dxi, i_tau, i_ref, i_tstrike) = (
        at("phi[1]"),
        at("xi[1]"),
        at("dphi[1]"),
        at("dxi[1]"),
        at("tau[1]"),
        at("phi_ref[1]"),
        at("t_strike"),
    );
    let int_vrs = [fmu.vr("n_strikes"), fmu.vr("stance_leg")];
    let ds_vr = [fmu.vr("double_support")];
    let tau_vrs = vrs("tau");
    let t_strike_vr = [fmu.vr("t_strike")];
    let mut ctl = Controller::new(GAINS);
    let t_end_phase = table.last().unwrap().t;
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut post = Vec::new();
    let mut origin = -phase0;
    let mut n_seen: i32 = 0;
    let mut real = vec![0.0; real_vrs.len()];
    let mut ints = [0i32; 2];
    let mut ds = [false];
    // The communication point t and the next point of the 1 ms grid, (k + 1)·h.
    let mut t = 0.0_f64;
    let mut k: u64 = 0;
    loop {
        let t_next = (k + 1) as f64 * H;
        call(inst.get_real(&real_vrs, &mut real))?;
        call(inst.get_integer(&int_vrs, &mut ints))?;
        call(inst.get_boolean(&ds_vr, &mut ds))?;
        let mut row = vec![0.0; columns.len()];
        for (v, &i) in real.iter().zip(&real_at) {
            row[i] = *v;
        }
        row[i_time] = t;
        row[i_n] = ints[0] as f64;
        row[i_leg] = ints[1] as f64;
        row[i_ds] = if ds[0] { 1.0 } else { 0.0 };
        let restart = rows.is_empty() || ints[0] != n_seen;
        if ints[0] != n_seen {
            origin = row[i_tstrike];
            n_seen = ints[0];
            post.push(StrikeState {
                t_strike: origin,
                phi: std::array::from_fn(|j| row[i_phi + j]),
                xi: std::array::from_fn(|j| row[i_xi + j]),
                dphi: std::array::from_fn(|j| row[i_dphi + j]),
                dxi: std::array::from_fn(|j| row[i_dxi + j]),
            });
        }
        let s = t - origin;
        row[i_s] = s;
        let done = n_seen as usize >= strikes;
        if !done && s > 2.0 * t_end_phase {
            return Err(format!(
                "no heel strike for {s:.3} s after t = {origin:.4} s (more than twice the step \
                 time T = {t_end_phase} s): the walker stopped"
            ));
        }
        let phi: [f64; 5] = std::array::from_fn(|j| row[i_phi + j]);
        let dphi: [f64; 5] = std::array::from_fn(|j| row[i_dphi + j]);
        let dt = t_next - t;
        let (tau, ff) = if done {
            // The last row repeats the last torque.
            let prev = rows.last().unwrap();
            (
                std::array::from_fn(|j| prev[i_tau + j]),
                interpolate(table, s),
            )
        } else {
            ctl.torques(table, s, restart, &phi, &dphi, dt)
        };
        row[i_tau..i_tau + 5].copy_from_slice(&tau);
        row[i_ref..i_ref + 5].copy_from_slice(&ff.phi);
        rows.push(row);
        if done {
            break;
        }
        if tau.iter().any(|x| !x.is_finite()) {
            return Err(format!("non-finite torque at t = {t}: {tau:?}"));
        }
        call(inst.set_real(&tau_vrs, &tau))?;
        let before = inst.get_state().map_err(|e| e.to_string())?;
        let status = inst.do_step_status(t, dt);
        if status != 0 {
            let terminated = inst.terminated().unwrap_or(false);
            let _ = inst.free_state(before);
            return Err(format!(
                "fmi2DoStep({t}, {dt:e}) returned status {status}{} at n_strikes = {n_seen}: {}",
                if terminated {
                    " (terminated: the walker fell)"
                } else {
                    ""
                },
                last_message()
            ));
        }
        call(inst.get_integer(&int_vrs, &mut ints))?;
        if ints[0] != n_seen {
            // A strike inside the step: back to t, and a communication point at the strike
            // (module docs).
            let mut ts = [0.0];
            call(inst.get_real(&t_strike_vr, &mut ts))?;
            call(inst.set_state(before))?;
            let to_strike = ts[0] - t;
            call(inst.do_step(t, to_strike))?;
            let mut t_new = t + to_strike;
            let mut n2 = [0i32; 2];
            call(inst.get_integer(&int_vrs, &mut n2))?;
            if n2[0] != ints[0] {
                // The step ended just before the located event: it comes within a nanosecond.
                call(inst.do_step(t_new, STRIKE_NUDGE))?;
                t_new += STRIKE_NUDGE;
                call(inst.get_integer(&int_vrs, &mut n2))?;
            }
            if n2[0] != ints[0] {
                return Err(format!(
                    "stepping from t = {t} to the strike at t = {} gave n_strikes = {}, not {}",
                    ts[0], n2[0], ints[0]
                ));
            }
            call(inst.free_state(before))?;
            t = t_new;
            // The strike point is the communication point before the next grid point.
            while (k + 1) as f64 * H <= t + 1e-9 {
                k += 1;
            }
            continue;
        }
        call(inst.free_state(before))?;
        t = t_next;
        k += 1;
    }
    call(inst.terminate())?;
    Ok(WalkRun {
        columns,
        rows,
        strikes: post,
    })
}

/// One step of the walk (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// 1-based.
    pub step: usize,
    /// Time of the strike that ends it (s).
    pub t_strike: f64,
    /// The phase at its strike (s).
    pub duration: f64,
    /// x_stance after the strike minus before (m).
    pub step_length: f64,
    /// Double support at its start (s).
    pub double_support: f64,
    /// Lowest swing_y from 15 % to 85 % of the swing (m).
    pub clearance: f64,
    /// Lowest swing_y over the swing (m).
    pub lowest: f64,
    /// W_impact after the strike minus before (J).
    pub energy_lost: f64,
    /// max − min of E_spring over the step (J).
    pub spring_energy: f64,
    /// The state at the strike.
    pub post: StrikeState,
}

impl Step {
    /// The values in the order of [`step_columns`].
    pub fn values(&self) -> Vec<f64> {
        let mut v = vec![
            self.step as f64,
            self.t_strike,
            self.duration,
            self.step_length,
            self.double_support,
            self.clearance,
            self.lowest,
            self.energy_lost,
            self.spring_energy,
        ];
        for a in [
            &self.post.phi,
            &self.post.xi,
            &self.post.dphi,
            &self.post.dxi,
        ] {
            v.extend_from_slice(a);
        }
        v
    }
}

/// The per-step summary of a walk (module docs).
pub fn steps(run: &WalkRun) -> Vec<Step> {
    let t = run.series("time");
    let n = run.series("n_strikes");
    let ds = run.series("double_support");
    let t_strike = run.series("t_strike");
    let x_stance = run.series("x_stance");
    let swing_y = run.series("swing_y");
    let w_impact = run.series("W_impact");
    let e_spring = run.series("E_spring");
    let t_lift_off = run.series("t_lift_off");
    let mut out = Vec::new();
    // Row ranges of each step: rows [first, last] have n_strikes = j − 1.
    let mut first = 0usize;
    let mut origin = -run.rows[0][run.col("s")];
    for j in 1..=run.strikes.len() {
        let Some(after) = (first..t.len()).find(|&r| n[r] >= j as f64) else {
            break;
        };
        let last = after - 1;
        let ts = t_strike[after];
        // The lift-off after the previous strike (none before step 1).
        let (t_lift, double_support) = if j == 1 {
            (t[first], 0.0)
        } else {
            match (first..=last).find(|&r| ds[r] == 0.0) {
                // The FMU's lift-off time, read at the first point after it.
                Some(r) if r > first => (t_lift_off[r], t_lift_off[r] - origin),
                // The rear foot left at the strike.
                _ => (origin, 0.0),
            }
        };
        let (w0, w1) = (t_lift + 0.15 * (ts - t_lift), t_lift + 0.85 * (ts - t_lift));
        let mut clearance = f64::INFINITY;
        let mut lowest = f64::INFINITY;
        let mut e_min = f64::INFINITY;
        let mut e_max = f64::NEG_INFINITY;
        for r in first..=last {
            e_min = e_min.min(e_spring[r]);
            e_max = e_max.max(e_spring[r]);
            if t[r] >= t_lift && ds[r] == 0.0 {
                lowest = lowest.min(swing_y[r]);
                if t[r] >= w0 && t[r] <= w1 {
                    clearance = clearance.min(swing_y[r]);
                }
            }
        }
        out.push(Step {
            step: j,
            t_strike: ts,
            duration: ts - origin,
            step_length: x_stance[after] - x_stance[last],
            double_support,
            clearance,
            lowest,
            energy_lost: w_impact[after] - w_impact[last],
            spring_energy: e_max - e_min,
            post: run.strikes[j - 1].clone(),
        });
        origin = ts;
        first = after;
    }
    out
}

/// CSV text: a quoted header (fmpy's conventions) and every value printed so that it reads back
/// exactly.
pub fn csv(columns: &[String], rows: impl Iterator<Item = Vec<f64>>) -> String {
    let mut text = columns
        .iter()
        .map(|c| format!("\"{c}\""))
        .collect::<Vec<_>>()
        .join(",")
        + "\n";
    for r in rows {
        text += &r
            .iter()
            .map(|v| format!("{v:e}"))
            .collect::<Vec<_>>()
            .join(",");
        text += "\n";
    }
    text
}

/// The per-step table as text (the example prints it).
pub fn table_text(steps: &[Step]) -> String {
    let mut s = String::from(
        " step  t_strike  duration  length  double   clear  lost  spring   phi_post (deg)\n\
         \x20          (s)       (s)     (m)    (ms)    (mm)   (J)     (J)\n",
    );
    for st in steps {
        let p = st.post.phi.map(f64::to_degrees);
        s += &format!(
            "{:5} {:9.4} {:9.4} {:7.4} {:7.2} {:7.2} {:5.3} {:7.3}   {:.2} {:.2} {:.2} {:.2} {:.2}\n",
            st.step,
            st.t_strike,
            st.duration,
            st.step_length,
            st.double_support * 1e3,
            st.clearance * 1e3,
            st.energy_lost,
            st.spring_energy,
            p[0],
            p[1],
            p[2],
            p[3],
            p[4]
        );
    }
    s
}
