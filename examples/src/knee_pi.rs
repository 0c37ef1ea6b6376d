//! KneeExo4Bar's co-simulation (seed 001's): two PI loops, one on the crank angular velocity and
//! one holding the torso still, step KneeExo4Bar.fmu at 1 ms communication steps over 1.5 s
//! while the contralateral leg shifts the weight onto the exoskeleton leg and back. This module
//! holds the scenario (the constants and the desired crank profile), the two PI loops
//! ([`Controller`]), the master that runs them through `fmu_import` ([`run`]) and the evaluation
//! ([`metrics`]); the example `knee_pi_control` writes its CSV and tests/tests/knee_exo4bar.rs
//! checks its figures. The Python master `examples/python/knee_pi_control.py` implements the
//! same algorithm (the tests require the two to agree to 1e-9).

use fmu_import::{CallError, Fmu, Instance};

/// Communication step in s.
pub const H: f64 = 1e-3;
/// Number of communication steps (1.5 s).
pub const N_STEPS: usize = 1500;
/// Stop time in s.
pub const T_END: f64 = 1.5;
/// Relative tolerance given to fmi2SetupExperiment.
pub const TOLERANCE: f64 = 1e-6;
/// Crank PI: proportional gain in N·m·s/rad. The sampled loop (1 ms, torque held over the
/// step) stays stable while Kp·h/J < 2 for the smallest crank inertia J it meets, about
/// 0.0105 kg·m² (the motor's reflected 0.01 plus the bars) when the knee is near its
/// extension toggle and the crank moves almost nothing else; Kp = 10 keeps Kp·h/J ≈ 1.
pub const KP_CRANK: f64 = 10.0;
/// Crank PI: integral gain in N·m/rad (10 Kp: integral corner at 10 rad/s).
pub const KI_CRANK: f64 = 100.0;
/// Torso PI: proportional gain in N·m·s/rad. With the torso's inertia about the hip
/// (about 9.5 kg·m²) and Ki = 10 Kp the loop has ω_n ≈ 18 rad/s and damping ≈ 0.9.
pub const KP_TORSO: f64 = 300.0;
/// Torso PI: integral gain in N·m/rad.
pub const KI_TORSO: f64 = 3000.0;
/// Crank stroke of the desired profile, rad (negative: clockwise, the knee-flexion direction
/// of the default linkage).
pub const CRANK_STROKE: f64 = -0.8;
/// The flexion half of the profile runs over [FLEX_START, FLEX_END], the extension half over
/// [FLEX_END, EXT_END], s.
pub const FLEX_START: f64 = 0.45;
/// End of the flexion half, s.
pub const FLEX_END: f64 = 0.85;
/// End of the extension half, s.
pub const EXT_END: f64 = 1.25;
/// Weight shift: the contralateral leg extends by this much (m) from 0.25 s to 0.45 s and
/// retracts from 1.25 s to 1.45 s (the model's shift_time, return_time, shift_duration).
pub const CONTRA_EXTENSION: f64 = 0.035;
/// The spring fraction of the run "with the spring" (the model's default, partial).
pub const SPRING_WITH: f64 = 0.5;
/// The three balance springs of docs/ASSIST.md §2: (name, spring_fraction, free length (m),
/// preload (N), hip-belt anchor angle (rad)) as the parameters [`run_with`] sets.
pub const DESIGNS: [(&str, f64, [(&str, f64); 3]); 3] = [
    ("none", 0.0, spring(0.0, 0.0, 0.0)),
    ("balancer", SPRING_WITH, spring(0.0, 0.0, 0.0)),
    (
        "biased",
        1.0,
        spring(0.0, 0.0, -30.0 * std::f64::consts::PI / 180.0),
    ),
];

/// The spring parameters [`run_with`] sets: free length (m), preload (N), anchor angle (rad).
const fn spring(free_length: f64, preload: f64, anchor_angle: f64) -> [(&'static str, f64); 3] {
    [
        ("spring_free_length", free_length),
        ("spring_preload", preload),
        ("spring_anchor_angle", anchor_angle),
    ]
}

/// End of the seed's standing phase, s (t = 0 to 0.25 s).
pub const STANDING_END: f64 = 0.25;

/// The outputs recorded every step, in this order after "time".
pub const OUTPUTS: [&str; 52] = [
    "x_hip",
    "y_hip",
    "theta_torso",
    "theta_thigh",
    "phi_crank",
    "vx_hip",
    "vy_hip",
    "w_torso",
    "w_thigh",
    "dphi_crank",
    "w_crank",
    "w_shank",
    "knee_angle",
    "hip_angle",
    "theta_crank",
    "transmission_angle",
    "velocity_ratio",
    "tau_crank_reaction",
    "tau_hip_reaction",
    "Fn_heel",
    "Ft_heel",
    "Fn_toe",
    "Ft_toe",
    "Fn_contra",
    "Ft_contra",
    "Fn_foot",
    "Ft_foot",
    "E_kin",
    "E_pot",
    "E_total",
    "W_in",
    "W_diss",
    "knee_x",
    "knee_y",
    "ankle_x",
    "ankle_y",
    "heel_x",
    "heel_y",
    "toe_x",
    "toe_y",
    "crank_x",
    "crank_y",
    "rocker_x",
    "rocker_y",
    "shoulder_x",
    "shoulder_y",
    "contra_x",
    "contra_y",
    "spring_torso_x",
    "spring_torso_y",
    "spring_thigh_x",
    "spring_thigh_y",
];
/// Columns the master adds after the outputs.
pub const EXTRA: [&str; 4] = ["tau_crank", "tau_stab", "w_crank_ref", "theta_crank_ref"];

/// Adams STEP (the same as fmu-core's), and its derivative.
pub fn step(x: f64, x0: f64, h0: f64, x1: f64, h1: f64) -> f64 {
    if x <= x0 {
        h0
    } else if x >= x1 {
        h1
    } else {
        let d = (x - x0) / (x1 - x0);
        h0 + (h1 - h0) * d * d * (3.0 - 2.0 * d)
    }
}

/// d STEP / dx.
pub fn step_dx(x: f64, x0: f64, h0: f64, x1: f64, h1: f64) -> f64 {
    if x <= x0 || x >= x1 {
        0.0
    } else {
        let d = (x - x0) / (x1 - x0);
        (h1 - h0) * 6.0 * d * (1.0 - d) / (x1 - x0)
    }
}

/// Desired crank angular velocity in rad/s at time t (s): the derivative of
/// `CRANK_STROKE·[STEP(t, 0.45, 0, 0.85, 1) − STEP(t, 0.85, 0, 1.25, 1)]`, a bell-shaped
/// flexion pulse followed by the mirror extension pulse (peak 1.5·|stroke|/0.4 s = 3 rad/s).
pub fn desired_crank_velocity(t: f64) -> f64 {
    CRANK_STROKE
        * (step_dx(t, FLEX_START, 0.0, FLEX_END, 1.0) - step_dx(t, FLEX_END, 0.0, EXT_END, 1.0))
}

/// Desired crank angle change from the start in rad (the integral of the velocity).
pub fn desired_crank_offset(t: f64) -> f64 {
    CRANK_STROKE * (step(t, FLEX_START, 0.0, FLEX_END, 1.0) - step(t, FLEX_END, 0.0, EXT_END, 1.0))
}

/// The two PI loops of the knee's co-simulation, on angular velocities like PassiveExo5's
/// controller: the crank loop tracks [`desired_crank_velocity`] on top of the static crank torque,
/// the torso loop holds the torso still on top of the static stability torque. The static
/// torques are the FMU's outputs tau_crank_static and tau_stab_static after initialization, the
/// torques that hold the start posture: they preset both loops' outputs, so the run starts in
/// equilibrium and the integrals only take up what the motion and the weight shift add.
#[derive(Debug, Clone)]
pub struct Controller {
    tau_crank_static: f64,
    tau_stab_static: f64,
    crank_pi: bool,
    integral_crank: f64,
    integral_torso: f64,
}

impl Controller {
    /// A controller with zero integrals around the static torques in N·m. With `crank_pi`
    /// false the crank torque stays at `tau_crank_static` (the torso loop still runs).
    pub fn new(tau_crank_static: f64, tau_stab_static: f64, crank_pi: bool) -> Controller {
        Controller {
            tau_crank_static,
            tau_stab_static,
            crank_pi,
            integral_crank: 0.0,
            integral_torso: 0.0,
        }
    }

    /// The torques (tau_crank, tau_stab) in N·m to hold over the next step of `h` s, from the
    /// desired and measured crank angular velocity and the measured torso angular velocity
    /// (rad/s): e_c = ω_ref − ω_crank, I_c += e_c·h, τ_c = (τ_c0 + Kp_c e_c) + Ki_c I_c, and
    /// e_s = 0 − ω_torso, I_s += e_s·h, τ_s = (τ_s0 + Kp_s e_s) + Ki_s I_s, in this order of
    /// floating-point operations (the Python master's).
    pub fn torques(&mut self, w_crank_ref: f64, w_crank: f64, w_torso: f64, h: f64) -> (f64, f64) {
        let ec = w_crank_ref - w_crank;
        self.integral_crank += ec * h;
        let tc = if self.crank_pi {
            (self.tau_crank_static + KP_CRANK * ec) + KI_CRANK * self.integral_crank
        } else {
            self.tau_crank_static
        };
        let es = 0.0 - w_torso;
        self.integral_torso += es * h;
        let ts = (self.tau_stab_static + KP_TORSO * es) + KI_TORSO * self.integral_torso;
        (tc, ts)
    }
}

/// The record of one run: one row per communication point t_k = k h, k = 0..=N_STEPS.
#[derive(Debug, Clone)]
pub struct Record {
    /// Column names: "time", [`OUTPUTS`], [`EXTRA`].
    pub columns: Vec<String>,
    /// Rows of values.
    pub rows: Vec<Vec<f64>>,
}

impl Record {
    /// One column by name.
    pub fn col(&self, name: &str) -> Vec<f64> {
        let k = self
            .columns
            .iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("no column {name}"));
        self.rows.iter().map(|r| r[k]).collect()
    }

    /// The record as CSV with a quoted header (fmpy's write_csv layout).
    pub fn to_csv(&self) -> String {
        let mut s = self
            .columns
            .iter()
            .map(|c| format!("\"{c}\""))
            .collect::<Vec<_>>()
            .join(",");
        s.push('\n');
        for r in &self.rows {
            s += &r
                .iter()
                .map(|v| format!("{v:e}"))
                .collect::<Vec<_>>()
                .join(",");
            s.push('\n');
        }
        s
    }
}

/// The figures docs/KNEE_RESULTS.md compares with the seed's (angles in degrees, torques in
/// N·m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    /// Knee range of motion: max − min of knee_angle.
    pub knee_rom: f64,
    /// Smallest and largest hip flexion relative to the start, hip_angle − hip_angle(0).
    pub hip_excursion: (f64, f64),
    /// Hip range of motion: max − min of hip_angle.
    pub hip_rom: f64,
    /// Largest |tau_crank| in the standing phase (t < 0.25 s, the leg bears the weight).
    pub crank_standing: f64,
    /// Largest |tau_crank| while the exoskeleton foot carries at least 90 % of the weight,
    /// over the whole run (the standing phase and the weight return).
    pub crank_bearing: f64,
    /// Largest |tau_crank| while the exoskeleton foot is off the floor (swing).
    pub crank_swing: f64,
    /// Time in s the exoskeleton foot is off the floor.
    pub swing_time: f64,
    /// Largest |theta_crank − theta_crank_ref|.
    pub crank_error: f64,
    /// Largest |theta_torso|.
    pub torso_tilt: f64,
    /// Largest |E_total − E_total(0) − (W_in − W_diss)| in J.
    pub energy_residual: f64,
    /// Energy scale in J: the largest of E_kin, |W_in|, W_diss.
    pub energy_scale: f64,
}

/// Evaluates a record. The model's weight (for "bearing the weight") is the total contact
/// force at t = 0, where the model stands still.
pub fn metrics(r: &Record) -> Metrics {
    let deg = 180.0 / std::f64::consts::PI;
    let t = r.col("time");
    let knee = r.col("knee_angle");
    let hip = r.col("hip_angle");
    let tau = r.col("tau_crank");
    let fn_foot = r.col("Fn_foot");
    let weight = fn_foot[0] + r.col("Fn_contra")[0];
    let (e, w_in, w_diss, e_kin) = (
        r.col("E_total"),
        r.col("W_in"),
        r.col("W_diss"),
        r.col("E_kin"),
    );
    let th = r.col("theta_crank");
    let th_ref = r.col("theta_crank_ref");
    let max = |v: &mut dyn Iterator<Item = f64>| v.fold(f64::NEG_INFINITY, f64::max);
    let min = |v: &mut dyn Iterator<Item = f64>| v.fold(f64::INFINITY, f64::min);
    let n = t.len();
    // Row N repeats the torque of row N − 1; the applied torques are rows 0..N−1.
    let applied = 0..n - 1;
    let pick = |f: &dyn Fn(usize) -> bool| {
        applied
            .clone()
            .filter(|&k| f(k))
            .map(|k| tau[k].abs())
            .fold(0.0, f64::max)
    };
    Metrics {
        knee_rom: (max(&mut knee.iter().copied()) - min(&mut knee.iter().copied())) * deg,
        hip_excursion: (
            min(&mut hip.iter().map(|h| h - hip[0])) * deg,
            max(&mut hip.iter().map(|h| h - hip[0])) * deg,
        ),
        hip_rom: (max(&mut hip.iter().copied()) - min(&mut hip.iter().copied())) * deg,
        crank_standing: pick(&|k| t[k] < STANDING_END),
        crank_bearing: pick(&|k| fn_foot[k] >= 0.9 * weight),
        crank_swing: pick(&|k| fn_foot[k] == 0.0),
        swing_time: (0..n).filter(|&k| fn_foot[k] == 0.0).count() as f64 * H,
        crank_error: max(&mut (0..n).map(|k| (th[k] - th_ref[k]).abs())) * deg,
        torso_tilt: max(&mut r.col("theta_torso").iter().map(|v| v.abs())) * deg,
        energy_residual: max(&mut (0..n).map(|k| (e[k] - e[0] - (w_in[k] - w_diss[k])).abs())),
        energy_scale: max(&mut (0..n).map(|k| e_kin[k].max(w_in[k].abs()).max(w_diss[k]))),
    }
}

/// What the two input torques cost over a run (N·m, J; the applied torques, rows 0..N−1, each
/// held over its step h, with the velocities at the step's start: the rectangle rule).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Effort {
    /// Root mean square of tau_crank.
    pub crank_rms: f64,
    /// Largest |tau_crank|.
    pub crank_peak: f64,
    /// ∫ tau_crank² dt, N²·m²·s.
    pub crank_sq: f64,
    /// ∫ max(P, 0) dt and ∫ max(−P, 0) dt of the crank motor's power
    /// P = tau_crank (w_crank − w_torso) (it turns the crank relative to the hip belt), J.
    pub crank_work: (f64, f64),
    /// Root mean square of tau_stab.
    pub stab_rms: f64,
    /// Largest |tau_stab|.
    pub stab_peak: f64,
    /// ∫ max(P, 0) dt and ∫ max(−P, 0) dt of P = tau_stab·w_torso, J.
    pub stab_work: (f64, f64),
}

/// Evaluates the input torques of a record ([`Effort`]).
pub fn effort(r: &Record) -> Effort {
    let (tc, ts) = (r.col("tau_crank"), r.col("tau_stab"));
    let (wc, wt) = (r.col("w_crank"), r.col("w_torso"));
    let n = tc.len() - 1;
    let rms = |v: &[f64]| (v[..n].iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
    let peak = |v: &[f64]| v[..n].iter().fold(0.0, |m: f64, x| m.max(x.abs()));
    let work = |p: &dyn Fn(usize) -> f64| {
        (0..n).fold((0.0, 0.0), |(pos, neg), k| {
            let pk = p(k);
            (pos + pk.max(0.0) * H, neg + (-pk).max(0.0) * H)
        })
    };
    Effort {
        crank_rms: rms(&tc),
        crank_peak: peak(&tc),
        crank_sq: tc[..n].iter().map(|x| x * x * H).sum(),
        crank_work: work(&|k| tc[k] * (wc[k] - wt[k])),
        stab_rms: rms(&ts),
        stab_peak: peak(&ts),
        stab_work: work(&|k| ts[k] * wt[k]),
    }
}

fn call<T>(r: Result<T, CallError>, what: &str) -> Result<T, String> {
    r.map_err(|e| format!("{what}: {e}"))
}

/// The start of a run: the instance after initialization and what the master reads there.
pub struct Started<'a> {
    /// The initialized instance.
    pub inst: Instance<'a>,
    /// tau_crank_static, the crank torque holding the start posture, N·m.
    pub tau_crank_static: f64,
    /// tau_stab_static, the stability torque holding the start posture, N·m.
    pub tau_stab_static: f64,
    /// theta_crank at the start, rad.
    pub theta_crank0: f64,
}

/// Instantiates, sets up the experiment (`tolerance`, 0, `t_end`), sets spring_fraction = F and
/// contra_extension = [`CONTRA_EXTENSION`], lets `configure` set further values (solver
/// settings, parameters), initializes and reads the static torques and the start crank angle.
pub fn start<'a>(
    fmu: &'a Fmu,
    name: &str,
    spring_fraction: f64,
    tolerance: f64,
    t_end: f64,
    configure: impl FnOnce(&Instance) -> Result<(), String>,
) -> Result<Started<'a>, String> {
    let inst = fmu
        .instantiate(name)
        .map_err(|e| format!("instantiate: {e}"))?;
    call(
        inst.setup_experiment(Some(tolerance), 0.0, Some(t_end)),
        "setup",
    )?;
    call(
        inst.set_real(
            &[fmu.vr("spring_fraction"), fmu.vr("contra_extension")],
            &[spring_fraction, CONTRA_EXTENSION],
        ),
        "parameters",
    )?;
    configure(&inst)?;
    call(inst.enter_initialization_mode(), "enter initialization")?;
    call(inst.exit_initialization_mode(), "exit initialization")
        .map_err(|e| format!("{e}: {:?}", inst.messages().last()))?;
    let mut start = [0.0; 3];
    call(
        inst.get_real(
            &[
                fmu.vr("tau_crank_static"),
                fmu.vr("tau_stab_static"),
                fmu.vr("theta_crank"),
            ],
            &mut start,
        ),
        "start values",
    )?;
    Ok(Started {
        inst,
        tau_crank_static: start[0],
        tau_stab_static: start[1],
        theta_crank0: start[2],
    })
}

/// What the stepping loop reads at every communication point: the value references `vrs`, of
/// which `vrs[w_crank]` is w_crank and `vrs[w_torso]` is w_torso (the controllers' inputs).
#[derive(Debug, Clone, Copy)]
pub struct Reads<'v> {
    /// Value references read with one fmi2GetReal per communication point.
    pub vrs: &'v [u32],
    /// Position of w_crank in `vrs`.
    pub w_crank: usize,
    /// Position of w_torso in `vrs`.
    pub w_torso: usize,
}

/// The two PI loops over `n_steps` communication steps of [`H`] from t = 0: for k = 0..=n_steps,
/// t = k·h, reads `reads.vrs` into `y` (`y.len() == reads.vrs.len()`), computes the torques
/// for the next step (k < n_steps), calls `observe(k, t, y, tau_crank, tau_stab, w_ref)` (at
/// k = n_steps with the last step's torques) and, for k < n_steps, sets tau_crank and tau_stab
/// and calls fmi2DoStep(t, h). Allocates nothing.
#[allow(clippy::too_many_arguments)]
pub fn step_loop(
    fmu: &Fmu,
    s: &Started,
    crank_pi: bool,
    n_steps: usize,
    reads: Reads,
    y: &mut [f64],
    mut observe: impl FnMut(usize, f64, &[f64], f64, f64, f64),
) -> Result<(), String> {
    let inst = &s.inst;
    let tau_vrs = [fmu.vr("tau_crank"), fmu.vr("tau_stab")];
    let mut ctl = Controller::new(s.tau_crank_static, s.tau_stab_static, crank_pi);
    let (mut tc, mut ts) = (s.tau_crank_static, s.tau_stab_static);
    for k in 0..=n_steps {
        let t = k as f64 * H;
        call(inst.get_real(reads.vrs, y), "outputs")?;
        let w_ref = desired_crank_velocity(t);
        if k < n_steps {
            (tc, ts) = ctl.torques(w_ref, y[reads.w_crank], y[reads.w_torso], H);
        }
        observe(k, t, y, tc, ts, w_ref);
        if k < n_steps {
            if !(tc.is_finite() && ts.is_finite()) {
                return Err(format!("non-finite torque at t = {t}"));
            }
            call(inst.set_real(&tau_vrs, &[tc, ts]), "inputs")?;
            call(inst.do_step(t, H), "fmi2DoStep")
                .map_err(|e| format!("{e} at t = {t}: {:?}", inst.messages().last()))?;
        }
    }
    Ok(())
}

/// Runs the co-simulation with the given spring fraction and records every output. `crank_pi`
/// false holds the crank torque at its start value (the negative case of the tests).
///
/// The algorithm, exactly (the Python master spells out the same operations in the same
/// order):
/// - instantiate; fmi2SetupExperiment(1e-6, 0, 1.5); parameters spring_fraction = F and
///   contra_extension = 0.035 (every other value at its start value: the user stands on the
///   exoskeleton leg, knee flexed 5°, init_equilibrium on); enter and exit initialization;
/// - read tau_crank_static = τc0, tau_stab_static = τs0 and theta_crank = θ0; integrals
///   Ic = Is = 0;
/// - for k = 0..1499, t = k·h: read the outputs; ec = ω_ref(t) − w_crank; Ic = Ic + ec·h;
///   τc = (τc0 + Kp_c·ec) + Ki_c·Ic; es = 0 − w_torso; Is = Is + es·h;
///   τs = (τs0 + Kp_s·es) + Ki_s·Is; set tau_crank, tau_stab; fmi2DoStep(t, h);
/// - row k holds the outputs at t_k, the torques applied over [t_k, t_k + h] (row 1500
///   repeats the last), ω_ref(t_k) and θ0 + offset(t_k).
///
/// [`start`] and [`step_loop`] are the parts; bench_master runs them with fewer reads.
pub fn run(fmu: &Fmu, spring_fraction: f64, crank_pi: bool) -> Result<Record, String> {
    run_with(fmu, spring_fraction, crank_pi, &[])
}

/// [`run`] with further Real parameters set before initialization (name, value), e.g. the
/// balance spring's free length, preload and anchor angle; with none it is [`run`].
pub fn run_with(
    fmu: &Fmu,
    spring_fraction: f64,
    crank_pi: bool,
    params: &[(&str, f64)],
) -> Result<Record, String> {
    let s = start(
        fmu,
        "knee_pi_control",
        spring_fraction,
        TOLERANCE,
        T_END,
        |inst| {
            if params.is_empty() {
                return Ok(());
            }
            let names: Vec<&str> = params.iter().map(|p| p.0).collect();
            let values: Vec<f64> = params.iter().map(|p| p.1).collect();
            call(inst.set_real(&fmu.vrs(&names), &values), "parameters")
        },
    )?;
    let out_vrs: Vec<u32> = fmu.vrs(&OUTPUTS);
    let reads = Reads {
        vrs: &out_vrs,
        w_crank: OUTPUTS.iter().position(|n| *n == "w_crank").unwrap(),
        w_torso: OUTPUTS.iter().position(|n| *n == "w_torso").unwrap(),
    };
    let mut columns = vec!["time".to_string()];
    columns.extend(OUTPUTS.iter().map(|s| s.to_string()));
    columns.extend(EXTRA.iter().map(|s| s.to_string()));
    let mut rows = Vec::with_capacity(N_STEPS + 1);
    let mut y = vec![0.0; OUTPUTS.len()];
    let th0 = s.theta_crank0;
    let width = columns.len();
    step_loop(
        fmu,
        &s,
        crank_pi,
        N_STEPS,
        reads,
        &mut y,
        |_, t, y, tc, ts, w_ref| {
            let mut row = Vec::with_capacity(width);
            row.push(t);
            row.extend(y.iter().copied());
            row.extend([tc, ts, w_ref, th0 + desired_crank_offset(t)]);
            rows.push(row);
        },
    )?;
    call(s.inst.terminate(), "terminate")?;
    Ok(Record { columns, rows })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_controller_adds_proportional_and_integral_terms_to_the_static_torques() {
        let mut c = Controller::new(2.0, -3.0, true);
        // One step with crank error 0.5 rad/s and torso velocity 0.1 rad/s.
        let (tc, ts) = c.torques(1.5, 1.0, 0.1, H);
        assert_eq!(tc, (2.0 + KP_CRANK * 0.5) + KI_CRANK * (0.5 * H));
        assert_eq!(ts, (-3.0 + KP_TORSO * -0.1) + KI_TORSO * (-0.1 * H));
        // The integrals accumulate: the same errors again double the integral terms.
        let (tc2, _) = c.torques(1.5, 1.0, 0.1, H);
        assert_eq!(tc2, (2.0 + KP_CRANK * 0.5) + KI_CRANK * (0.5 * H + 0.5 * H));
    }

    #[test]
    fn without_the_crank_loop_the_crank_torque_stays_static_and_the_torso_loop_runs() {
        let mut c = Controller::new(2.0, -3.0, false);
        for _ in 0..10 {
            let (tc, ts) = c.torques(1.5, 1.0, 0.1, H);
            assert_eq!(tc, 2.0);
            assert!(ts < -3.0);
        }
    }
}
