//! The Rust side of the benchmark (bench/run_bench.py): steps PassiveExo5.fmu through the FMI C
//! API (libloading, the importer `fmu_import`) with the reference PI + feed-forward controller
//! at 1 ms communication steps, and times it.
//!
//! ```text
//! bench_master phase --fmu F [--solver S] [--rtol R] [--atol A] [--max-step H] [--reps N]
//!                    [--t-end T] [--traj OUT.csv] [--stats]
//! bench_master sweep --fmu F [--runs N] [--threads T] [--t-end T] [--solver S] [--rtol R] [--atol A]
//! bench_master knee --fmu F [--solver S] [--rtol R] [--atol A] [--max-step H] [--reps N]
//!                   [--t-end T] [--spring-fraction F] [--traj OUT.csv] [--stats] [--profile DT]
//! bench_master knee-sweep --fmu F [--runs N] [--threads T] [--t-end T] [--solver S] [--rtol R]
//!                         [--atol A] [--max-step H]
//! bench_master walk [--fmu F] [--reps N]
//! ```
//!
//! `phase` runs the phase `reps` times, each time in a fresh instance (instantiate, set up,
//! initialize, 360 steps, terminate, free), and prints one JSON line: the median and minimum wall
//! time of the stepping loop (from the first fmi2DoStep to the last) and of the whole run, and
//! with `--stats` the integrator statistics the FMU logs at fmi2Terminate (a separate, untimed
//! run with the logSolver category on). `--traj` writes φ at every communication point of the
//! last run.
//!
//! `sweep` runs `runs` independent parameter sets (k_link and c_hinge scaled by factors in
//! [0.5, 2], a low-discrepancy sequence) on `threads` threads in this process, one instance per
//! run, and prints the wall time and the throughput.
//!
//! The loop of every run, per communication step k: fmi2GetReal(φ, φ̇) (10 values),
//! τ = τ_ff + Kp e + Ki ∫e with e = φ̇_ref − φ̇, fmi2SetReal(τ), fmi2DoStep(t_k, 1 ms). The Python
//! peers do exactly the same calls.
//!
//! `knee` and `knee-sweep` do the same for KneeExo4Bar.fmu under seed 001's two PI loops
//! (`exo_examples::knee_pi`, the loop of the example knee_pi_control: 1 ms steps over 1.5 s,
//! spring_fraction 0.5 unless given), reading per communication step only what the controllers
//! need, fmi2GetReal(w_crank, w_torso), then fmi2SetReal(tau_crank, tau_stab) and fmi2DoStep;
//! with `--traj` also knee_angle and phi_crank, written with the time at every communication
//! point. `--profile DT` adds the integrator statistics at t = DT, 2 DT, … (each from an
//! untimed run of that length, the same steps as the prefix of the full run). `knee-sweep`
//! varies spring_fraction in [0, 1] and contra_extension in [0.025, 0.045] m.
//!
//! `walk` times the demo walk of PassiveExo5Walk.fmu (`exo_examples::passive_walk::run_walk`,
//! ten strikes from the lead-in's state, 1 ms steps), `reps` times in fresh instances: the
//! master of the demo as it is, which saves the FMU state before every step (the rollback that
//! puts a communication point at each strike) and reads every output it records. It prints the
//! median and minimum wall time of a walk, the simulated time and their ratio.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use exo_examples::passive_pi::{read_feedforward, FeedForward, KI, KP};
use exo_examples::{knee_pi, passive_walk};
use fmu_core::passive_exo5::reference::FeedForwardRow;
use fmu_core::passive_exo5::Params;
use fmu_import::{Fmu, Instance};

/// The Rust side of bench/run_bench.py: times PassiveExo5.fmu under the reference PI +
/// feed-forward controller at 1 ms communication steps; prints one JSON line.
#[derive(Parser)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// The phase `reps` times, each in a fresh instance: median and minimum wall times.
    Phase {
        #[command(flatten)]
        common: Common,
        /// Timed repetitions (after one untimed warm-up run).
        #[arg(long, default_value_t = 20)]
        reps: usize,
        /// Write φ at every communication point of the last run to this CSV.
        #[arg(long)]
        traj: Option<PathBuf>,
        /// Also report the integrator statistics (from a separate, untimed run).
        #[arg(long)]
        stats: bool,
    },
    /// `runs` independent parameter sets on `threads` threads of this process.
    Sweep {
        #[command(flatten)]
        common: Common,
        /// Number of runs (parameter sets).
        #[arg(long, default_value_t = 1000)]
        runs: usize,
        /// Threads.
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
    /// KneeExo4Bar under seed 001's PI loops, `reps` times in fresh instances.
    Knee {
        #[command(flatten)]
        common: KneeCommon,
        /// Timed repetitions (after one untimed warm-up run).
        #[arg(long, default_value_t = 20)]
        reps: usize,
        /// Write time, knee_angle and phi_crank at every communication point of the last run.
        #[arg(long)]
        traj: Option<PathBuf>,
        /// Also report the integrator statistics (from a separate, untimed run).
        #[arg(long)]
        stats: bool,
        /// Also report the statistics at t = DT, 2 DT, ... (untimed runs of those lengths).
        #[arg(long)]
        profile: Option<f64>,
    },
    /// PassiveExo5Walk's demo walk, `reps` times in fresh instances.
    Walk {
        /// The FMU (default: dist/PassiveExo5Walk.fmu in the repository).
        #[arg(long)]
        fmu: Option<PathBuf>,
        /// Timed repetitions (after one untimed warm-up run).
        #[arg(long, default_value_t = 10)]
        reps: usize,
    },
    /// KneeExo4Bar: `runs` parameter sets on `threads` threads of this process.
    KneeSweep {
        #[command(flatten)]
        common: KneeCommon,
        /// Number of runs (parameter sets).
        #[arg(long, default_value_t = 100)]
        runs: usize,
        /// Threads.
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
}

/// Options of the knee subcommands.
#[derive(Args)]
struct KneeCommon {
    /// The FMU (default: dist/KneeExo4Bar.fmu in the repository).
    #[arg(long)]
    fmu: Option<PathBuf>,
    /// The FMU's `solver` parameter (codes as for `phase`).
    #[arg(long, default_value_t = 0)]
    solver: i32,
    /// Relative tolerance (fmi2SetupExperiment).
    #[arg(long, default_value_t = 1e-6)]
    rtol: f64,
    /// The FMU's `solver_atol` (default: the FMU's own).
    #[arg(long)]
    atol: Option<f64>,
    /// The FMU's `solver_max_step` (the RK4 step; default: the FMU's own).
    #[arg(long)]
    max_step: Option<f64>,
    /// Simulated time in s.
    #[arg(long, default_value_t = knee_pi::T_END)]
    t_end: f64,
    /// The model's spring_fraction.
    #[arg(long, default_value_t = knee_pi::SPRING_WITH)]
    spring_fraction: f64,
}

impl KneeCommon {
    fn setup(&self) -> KneeSetup {
        KneeSetup {
            solver: self.solver,
            rtol: self.rtol,
            atol: self.atol,
            max_step: self.max_step,
            t_end: self.t_end,
            spring_fraction: self.spring_fraction,
            contra_extension: knee_pi::CONTRA_EXTENSION,
        }
    }
}

/// Solver settings and parameters of one knee run.
#[derive(Clone, Copy, Debug)]
struct KneeSetup {
    solver: i32,
    rtol: f64,
    atol: Option<f64>,
    max_step: Option<f64>,
    t_end: f64,
    spring_fraction: f64,
    contra_extension: f64,
}

/// Options of both subcommands.
#[derive(Args)]
struct Common {
    /// The FMU (default: dist/PassiveExo5.fmu in the repository).
    #[arg(long)]
    fmu: Option<PathBuf>,
    /// The feed-forward table (default: examples/data/passive_exo5_feedforward.csv).
    #[arg(long)]
    feedforward: Option<PathBuf>,
    /// The FMU's `solver` parameter: 0 auto, 1 Dormand-Prince 5(4), 2 Bogacki-Shampine 3(2), 3 RK4,
    /// 4 Runge-Kutta-Nystrom 3(2), 5 Kutta-Nystrom 3(2).
    #[arg(long, default_value_t = 0)]
    solver: i32,
    /// Relative tolerance (fmi2SetupExperiment).
    #[arg(long, default_value_t = 1e-6)]
    rtol: f64,
    /// The FMU's `solver_atol` (default: the FMU's own).
    #[arg(long)]
    atol: Option<f64>,
    /// The FMU's `solver_max_step` (the RK4 step; default: the FMU's own).
    #[arg(long)]
    max_step: Option<f64>,
    /// Simulated time in s.
    #[arg(long, default_value_t = 0.36)]
    t_end: f64,
}

impl Common {
    fn setup(&self) -> Setup {
        Setup {
            solver: self.solver,
            rtol: self.rtol,
            atol: self.atol,
            max_step: self.max_step,
            t_end: self.t_end,
            k_scale: 1.0,
            c_scale: 1.0,
        }
    }
}

/// Solver settings and parameter scales of one run.
#[derive(Clone, Copy, Debug)]
struct Setup {
    solver: i32,
    rtol: f64,
    atol: Option<f64>,
    max_step: Option<f64>,
    t_end: f64,
    k_scale: f64,
    c_scale: f64,
}

/// Value references used by the loop.
struct Vrs {
    phi_dphi: Vec<u32>,
    tau: Vec<u32>,
    phi: Vec<u32>,
    dphi: Vec<u32>,
    xi: Vec<u32>,
    k_link: Vec<u32>,
    c_hinge: Vec<u32>,
    solver: u32,
    atol: u32,
    max_step: u32,
    init_eq: u32,
}

impl Vrs {
    fn new(fmu: &Fmu) -> Vrs {
        let v = |p: &str| {
            (1..=5)
                .map(|i| fmu.vr(&format!("{p}[{i}]")))
                .collect::<Vec<u32>>()
        };
        let mut phi_dphi = v("phi");
        phi_dphi.extend(v("dphi"));
        Vrs {
            phi_dphi,
            tau: v("tau"),
            phi: v("phi"),
            dphi: v("dphi"),
            xi: v("xi"),
            k_link: v("k_link"),
            c_hinge: v("c_hinge"),
            solver: fmu.vr("solver"),
            atol: fmu.vr("solver_atol"),
            max_step: fmu.vr("solver_max_step"),
            init_eq: fmu.vr("init_equilibrium"),
        }
    }
}

const H: f64 = 1e-3;

/// Times of one run in s, and φ at every communication point if asked.
struct RunOut {
    phase_s: f64,
    run_s: f64,
    traj: Vec<[f64; 5]>,
    log: Vec<String>,
}

fn err(inst: &Instance, e: fmu_import::CallError) -> String {
    format!("{e}: {:?}", inst.messages().last().map(|m| &m.message))
}

fn run_once(
    fmu: &Fmu,
    vrs: &Vrs,
    ff: &[FeedForward],
    s: &Setup,
    record: bool,
    stats: bool,
) -> Result<RunOut, String> {
    let t_start = Instant::now();
    let inst = fmu.instantiate("bench").map_err(|e| e.to_string())?;
    let c = |r: Result<(), fmu_import::CallError>| r.map_err(|e| err(&inst, e));
    if stats {
        let off = [c"logCalls".as_ptr()];
        let on = [c"logSolver".as_ptr()];
        unsafe {
            (fmu.api.set_debug_logging)(inst.c, 0, 1, off.as_ptr());
            (fmu.api.set_debug_logging)(inst.c, 1, 1, on.as_ptr());
        }
    }
    let n = (s.t_end / H).round() as usize;
    c(inst.setup_experiment(Some(s.rtol), 0.0, Some(n as f64 * H)))?;
    let r0 = &ff[0];
    c(inst.set_real(&vrs.phi, &r0.phi_ref))?;
    c(inst.set_real(&vrs.dphi, &r0.dphi_ref))?;
    c(inst.set_real(&vrs.xi, &r0.xi_eq))?;
    c(inst.set_boolean(&[vrs.init_eq], &[true]))?;
    c(inst.set_integer(&[vrs.solver], &[s.solver]))?;
    if let Some(a) = s.atol {
        c(inst.set_real(&[vrs.atol], &[a]))?;
    }
    if let Some(m) = s.max_step {
        c(inst.set_real(&[vrs.max_step], &[m]))?;
    }
    if s.k_scale != 1.0 {
        c(inst.set_real(&vrs.k_link, &[40000.0 * s.k_scale; 5]))?;
    }
    if s.c_scale != 1.0 {
        // The FMU's default springs scaled (Params::default is what the FMU declares).
        c(inst.set_real(
            &vrs.c_hinge,
            &Params::default().c_hinge.map(|x| x * s.c_scale),
        ))?;
    }
    c(inst.enter_initialization_mode())?;
    c(inst.exit_initialization_mode())?;
    let mut y = [0.0; 10];
    let mut integral = [0.0; 5];
    let mut tau = [0.0; 5];
    let mut traj = Vec::with_capacity(if record { n + 1 } else { 0 });
    let t0 = Instant::now();
    for k in 0..n {
        c(inst.get_real(&vrs.phi_dphi, &mut y))?;
        if record {
            traj.push([y[0], y[1], y[2], y[3], y[4]]);
        }
        let row = &ff[k.min(ff.len() - 1)];
        for i in 0..5 {
            let e = row.dphi_ref[i] - y[5 + i];
            integral[i] += e * H;
            tau[i] = row.tau_ff[i] + KP[i] * e + KI[i] * integral[i];
        }
        c(inst.set_real(&vrs.tau, &tau))?;
        c(inst.do_step(k as f64 * H, H))?;
    }
    let phase_s = t0.elapsed().as_secs_f64();
    c(inst.get_real(&vrs.phi_dphi, &mut y))?;
    if record {
        traj.push([y[0], y[1], y[2], y[3], y[4]]);
    }
    c(inst.terminate())?;
    let log = if stats {
        inst.messages().into_iter().map(|m| m.message).collect()
    } else {
        Vec::new()
    };
    drop(inst);
    Ok(RunOut {
        phase_s,
        run_s: t_start.elapsed().as_secs_f64(),
        traj,
        log,
    })
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn phase(
    s: Setup,
    reps: usize,
    traj: Option<PathBuf>,
    with_stats: bool,
    fmu: &Fmu,
    ff: &[FeedForward],
) -> Result<(), String> {
    let vrs = Vrs::new(fmu);
    // One untimed warm-up run (page faults, lazy symbol binding, first-touch allocations).
    let mut last = run_once(fmu, &vrs, ff, &s, true, false)?;
    let mut phase_t = Vec::with_capacity(reps);
    let mut run_t = Vec::with_capacity(reps);
    for i in 0..reps {
        let out = run_once(fmu, &vrs, ff, &s, i + 1 == reps, false)?;
        phase_t.push(out.phase_s);
        run_t.push(out.run_s);
        if i + 1 == reps {
            last = out;
        }
    }
    if let Some(path) = traj {
        let mut text = String::from("time,phi[1],phi[2],phi[3],phi[4],phi[5]\n");
        for (k, p) in last.traj.iter().enumerate() {
            text += &format!(
                "{:e},{:e},{:e},{:e},{:e},{:e}\n",
                k as f64 * H,
                p[0],
                p[1],
                p[2],
                p[3],
                p[4]
            );
        }
        std::fs::write(&path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    let mut stats = String::from("null");
    if with_stats {
        let out = run_once(fmu, &vrs, ff, &s, false, true)?;
        stats = parse_stats(&out.log);
    }
    let phase_med = median(&mut phase_t.clone());
    let phase_min = phase_t.iter().cloned().fold(f64::INFINITY, f64::min);
    let run_med = median(&mut run_t.clone());
    let run_min = run_t.iter().cloned().fold(f64::INFINITY, f64::min);
    println!(
        "{{\"peer\":\"rust_master\",\"solver\":{},\"rtol\":{:e},\"atol\":{},\"max_step\":{},\"t_end\":{},\"reps\":{reps},\
         \"phase_s_median\":{phase_med:e},\"phase_s_min\":{phase_min:e},\"run_s_median\":{run_med:e},\"run_s_min\":{run_min:e},\"stats\":{stats}}}",
        s.solver,
        s.rtol,
        s.atol.map_or("null".into(), |a| format!("{a:e}")),
        s.max_step.map_or("null".into(), |a| format!("{a:e}")),
        s.t_end
    );
    Ok(())
}

/// The integrator statistics of a run's log as JSON, from the line "terminated at t = T s: A
/// accepted and R rejected steps, E right-hand-side evaluations"; "null" without it.
fn parse_stats(log: &[String]) -> String {
    if let Some(line) = log.iter().find(|m| m.starts_with("terminated at")) {
        let nums: Vec<u64> = line
            .split(|c: char| !c.is_ascii_digit() && c != '.')
            .filter_map(|w| w.parse::<u64>().ok())
            .collect();
        if nums.len() >= 3 {
            let k = nums.len();
            return format!(
                "{{\"accepted\":{},\"rejected\":{},\"rhs_evals\":{}}}",
                nums[k - 3],
                nums[k - 2],
                nums[k - 1]
            );
        }
    }
    "null".into()
}

/// The i-th parameter set of the sweep: scales in [0.5, 2] from a golden-ratio sequence.
fn scales(i: usize) -> (f64, f64) {
    let u = (0.5 + i as f64 * 0.618_033_988_749_895) % 1.0;
    let v = (0.5 + i as f64 * 0.754_877_666_246_693) % 1.0;
    (0.5 * 4f64.powf(u), 0.5 * 4f64.powf(v))
}

fn sweep(
    base: Setup,
    runs: usize,
    threads: usize,
    fmu: &Fmu,
    ff: &[FeedForward],
) -> Result<(), String> {
    if threads == 0 {
        return Err("--threads must be at least 1".into());
    }
    let vrs = Vrs::new(fmu);
    let next = AtomicUsize::new(0);
    let failures = AtomicUsize::new(0);
    let t0 = Instant::now();
    let results: Vec<Result<f64, String>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| -> Result<f64, String> {
                    let mut busy = 0.0;
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= runs {
                            break;
                        }
                        let (k_scale, c_scale) = scales(i);
                        let s = Setup {
                            k_scale,
                            c_scale,
                            ..base
                        };
                        match run_once(fmu, &vrs, ff, &s, false, false) {
                            Ok(out) => busy += out.run_s,
                            Err(_) => {
                                failures.fetch_add(1, Ordering::Relaxed);
                            }
                        }
                    }
                    Ok(busy)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let wall = t0.elapsed().as_secs_f64();
    let mut busy = 0.0;
    for r in results {
        busy += r?;
    }
    println!(
        "{{\"peer\":\"rust_master_sweep\",\"runs\":{runs},\"threads\":{threads},\"t_end\":{},\"solver\":{},\"rtol\":{:e},\
         \"wall_s\":{wall:e},\"runs_per_s\":{:e},\"busy_s\":{busy:e},\"failures\":{}}}",
        base.t_end,
        base.solver,
        base.rtol,
        runs as f64 / wall,
        failures.load(Ordering::Relaxed)
    );
    Ok(())
}

/// One knee run's times in s, and (time, knee_angle, phi_crank) at every communication point if
/// asked.
struct KneeOut {
    loop_s: f64,
    run_s: f64,
    traj: Vec<[f64; 3]>,
    log: Vec<String>,
}

/// One KneeExo4Bar run in a fresh instance: instantiate, set up, initialize, the stepping loop
/// of knee_pi (timed alone as `loop_s`), terminate, free (all of it `run_s`).
fn knee_once(fmu: &Fmu, s: &KneeSetup, record: bool, stats: bool) -> Result<KneeOut, String> {
    let t_start = Instant::now();
    let n = (s.t_end / knee_pi::H).round() as usize;
    let started = knee_pi::start(
        fmu,
        "bench",
        s.spring_fraction,
        s.rtol,
        n as f64 * knee_pi::H,
        |inst| {
            let c = |r: Result<(), fmu_import::CallError>| r.map_err(|e| err(inst, e));
            if stats {
                let off = [c"logCalls".as_ptr()];
                let on = [c"logSolver".as_ptr()];
                unsafe {
                    (fmu.api.set_debug_logging)(inst.c, 0, 1, off.as_ptr());
                    (fmu.api.set_debug_logging)(inst.c, 1, 1, on.as_ptr());
                }
            }
            c(inst.set_integer(&[fmu.vr("solver")], &[s.solver]))?;
            if let Some(a) = s.atol {
                c(inst.set_real(&[fmu.vr("solver_atol")], &[a]))?;
            }
            if let Some(m) = s.max_step {
                c(inst.set_real(&[fmu.vr("solver_max_step")], &[m]))?;
            }
            if s.contra_extension != knee_pi::CONTRA_EXTENSION {
                c(inst.set_real(&[fmu.vr("contra_extension")], &[s.contra_extension]))?;
            }
            Ok(())
        },
    )?;
    let vrs = fmu.vrs(&["w_crank", "w_torso", "knee_angle", "phi_crank"]);
    let vrs = if record { &vrs[..] } else { &vrs[..2] };
    let reads = knee_pi::Reads {
        vrs,
        w_crank: 0,
        w_torso: 1,
    };
    let mut y = [0.0; 4];
    let mut traj = Vec::with_capacity(if record { n + 1 } else { 0 });
    let t0 = Instant::now();
    knee_pi::step_loop(
        fmu,
        &started,
        true,
        n,
        reads,
        &mut y[..vrs.len()],
        |_, t, y, _, _, _| {
            if record {
                traj.push([t, y[2], y[3]]);
            }
        },
    )?;
    let loop_s = t0.elapsed().as_secs_f64();
    let inst = &started.inst;
    inst.terminate().map_err(|e| err(inst, e))?;
    let log = if stats {
        inst.messages().into_iter().map(|m| m.message).collect()
    } else {
        Vec::new()
    };
    drop(started);
    Ok(KneeOut {
        loop_s,
        run_s: t_start.elapsed().as_secs_f64(),
        traj,
        log,
    })
}

fn knee(
    s: KneeSetup,
    reps: usize,
    traj: Option<PathBuf>,
    with_stats: bool,
    profile: Option<f64>,
    fmu: &Fmu,
) -> Result<(), String> {
    let mut last = knee_once(fmu, &s, traj.is_some(), false)?;
    let mut loop_t = Vec::with_capacity(reps);
    let mut run_t = Vec::with_capacity(reps);
    for i in 0..reps {
        let out = knee_once(fmu, &s, false, false)?;
        loop_t.push(out.loop_s);
        run_t.push(out.run_s);
        if i + 1 == reps && traj.is_none() {
            last = out;
        }
    }
    if let Some(path) = traj {
        let mut text = String::from("time,knee_angle,phi_crank\n");
        for p in &last.traj {
            text += &format!("{:e},{:e},{:e}\n", p[0], p[1], p[2]);
        }
        std::fs::write(&path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    let stats = if with_stats {
        parse_stats(&knee_once(fmu, &s, false, true)?.log)
    } else {
        "null".into()
    };
    let profile = match profile {
        Some(dt) if dt > 0.0 => {
            let n = (s.t_end / dt).round() as usize;
            let mut rows = Vec::with_capacity(n);
            for i in 1..=n {
                let t_end = (i as f64 * dt).min(s.t_end);
                let out = knee_once(fmu, &KneeSetup { t_end, ..s }, false, true)?;
                rows.push(format!(
                    "{{\"t\":{t_end},\"stats\":{}}}",
                    parse_stats(&out.log)
                ));
            }
            format!("[{}]", rows.join(","))
        }
        _ => "null".into(),
    };
    let loop_med = median(&mut loop_t.clone());
    let loop_min = loop_t.iter().cloned().fold(f64::INFINITY, f64::min);
    let run_med = median(&mut run_t.clone());
    let run_min = run_t.iter().cloned().fold(f64::INFINITY, f64::min);
    println!(
        "{{\"peer\":\"rust_master_knee\",\"solver\":{},\"rtol\":{:e},\"atol\":{},\"max_step\":{},\"t_end\":{},\"spring_fraction\":{},\"reps\":{reps},\
         \"loop_s_median\":{loop_med:e},\"loop_s_min\":{loop_min:e},\"run_s_median\":{run_med:e},\"run_s_min\":{run_min:e},\
         \"realtime_factor\":{:e},\"stats\":{stats},\"profile\":{profile}}}",
        s.solver,
        s.rtol,
        s.atol.map_or("null".into(), |a| format!("{a:e}")),
        s.max_step.map_or("null".into(), |a| format!("{a:e}")),
        s.t_end,
        s.spring_fraction,
        s.t_end / run_min
    );
    Ok(())
}

/// The i-th parameter set of the knee sweep: spring_fraction in [0, 1] and contra_extension in
/// [0.025, 0.045] m from a golden-ratio sequence.
fn knee_params(i: usize) -> (f64, f64) {
    let u = (0.5 + i as f64 * 0.618_033_988_749_895) % 1.0;
    let v = (0.5 + i as f64 * 0.754_877_666_246_693) % 1.0;
    (u, 0.025 + 0.02 * v)
}

fn knee_sweep(base: KneeSetup, runs: usize, threads: usize, fmu: &Fmu) -> Result<(), String> {
    if threads == 0 {
        return Err("--threads must be at least 1".into());
    }
    let next = AtomicUsize::new(0);
    let failures = AtomicUsize::new(0);
    let t0 = Instant::now();
    let busy: Vec<f64> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let mut busy = 0.0;
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= runs {
                            break;
                        }
                        let (spring_fraction, contra_extension) = knee_params(i);
                        let s = KneeSetup {
                            spring_fraction,
                            contra_extension,
                            ..base
                        };
                        match knee_once(fmu, &s, false, false) {
                            Ok(out) => busy += out.run_s,
                            Err(_) => {
                                failures.fetch_add(1, Ordering::Relaxed);
                            }
                        }
                    }
                    busy
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let wall = t0.elapsed().as_secs_f64();
    let busy: f64 = busy.iter().sum();
    println!(
        "{{\"peer\":\"rust_master_knee_sweep\",\"runs\":{runs},\"threads\":{threads},\"t_end\":{},\"solver\":{},\"rtol\":{:e},\"atol\":{},\
         \"wall_s\":{wall:e},\"runs_per_s\":{:e},\"busy_s\":{busy:e},\"failures\":{}}}",
        base.t_end,
        base.solver,
        base.rtol,
        base.atol.map_or("null".into(), |a| format!("{a:e}")),
        runs as f64 / wall,
        failures.load(Ordering::Relaxed)
    );
    Ok(())
}

/// The demo walk `reps` times: one JSON line.
fn walk(fmu: &Fmu, table: &[FeedForwardRow], reps: usize) -> Result<(), String> {
    let start = passive_walk::lead_in(fmu, table)?;
    let start = passive_walk::Start::State(start);
    let once = || -> Result<(f64, f64), String> {
        let t0 = Instant::now();
        let run = passive_walk::run_walk(fmu, table, &start, passive_walk::STRIKES)?;
        let wall = t0.elapsed().as_secs_f64();
        let t = run.series("time");
        Ok((wall, t[t.len() - 1] - t[0]))
    };
    let (_, simulated) = once()?;
    let mut walls = Vec::with_capacity(reps);
    for _ in 0..reps.max(1) {
        walls.push(once()?.0);
    }
    let min = walls.iter().cloned().fold(f64::INFINITY, f64::min);
    let med = median(&mut walls);
    println!(
        "{{\"model\": \"PassiveExo5Walk\", \"strikes\": {}, \"simulated_s\": {simulated}, \"wall_median_s\": {med}, \"wall_min_s\": {min}, \"realtime_factor_median\": {}, \"reps\": {}}}",
        passive_walk::STRIKES,
        simulated / med,
        reps.max(1)
    );
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let run = || -> Result<(), String> {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
        if let Cmd::Walk { fmu, reps } = &cli.cmd {
            let path = fmu
                .clone()
                .unwrap_or_else(|| root.join("dist/PassiveExo5Walk.fmu"));
            let fmu = Fmu::load(&path).map_err(|e| {
                format!("{e} (build the FMU with `cargo run --release -p fmu-export -- build --out dist`)")
            })?;
            let table = passive_walk::read_walk_table(&root.join(passive_walk::TABLE))?;
            return walk(&fmu, &table, *reps);
        }
        let common = match &cli.cmd {
            Cmd::Phase { common, .. } | Cmd::Sweep { common, .. } => common,
            Cmd::Walk { .. } => unreachable!(),
            Cmd::Knee { common, .. } | Cmd::KneeSweep { common, .. } => {
                let path = common
                    .fmu
                    .clone()
                    .unwrap_or_else(|| root.join("dist/KneeExo4Bar.fmu"));
                let fmu = Fmu::load(&path).map_err(|e| {
                    format!("{e} (build the FMU with `cargo run --release -p fmu-export -- build --out dist`)")
                })?;
                return match &cli.cmd {
                    Cmd::Knee {
                        common,
                        reps,
                        traj,
                        stats,
                        profile,
                    } => knee(common.setup(), *reps, traj.clone(), *stats, *profile, &fmu),
                    Cmd::KneeSweep {
                        common,
                        runs,
                        threads,
                    } => knee_sweep(common.setup(), *runs, *threads, &fmu),
                    _ => unreachable!(),
                };
            }
        };
        let fmu_path = common
            .fmu
            .clone()
            .unwrap_or_else(|| root.join("dist/PassiveExo5.fmu"));
        let ff_path = common
            .feedforward
            .clone()
            .unwrap_or_else(|| root.join("examples/data/passive_exo5_feedforward.csv"));
        let ff = read_feedforward(&ff_path)?;
        let fmu = Fmu::load(&fmu_path).map_err(|e| {
            format!(
                "{e} (build the FMU with `cargo run --release -p fmu-export -- build --out dist`)"
            )
        })?;
        match &cli.cmd {
            Cmd::Phase {
                common,
                reps,
                traj,
                stats,
            } => phase(common.setup(), *reps, traj.clone(), *stats, &fmu, &ff),
            Cmd::Sweep {
                common,
                runs,
                threads,
            } => sweep(common.setup(), *runs, *threads, &fmu, &ff),
            Cmd::Knee { .. } | Cmd::KneeSweep { .. } | Cmd::Walk { .. } => unreachable!(),
        }
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bench_master: error: {e}");
            ExitCode::FAILURE
        }
    }
}
