//! The Rust side of the benchmark (bench/run_bench.py): steps PassiveExo5.fmu through the FMI C
//! API (libloading, the importer of `exo_tests`) with the reference PI + feed-forward controller
//! at 1 ms communication steps, and times it.
//!
//! ```text
//! bench_master phase --fmu F [--solver S] [--rtol R] [--atol A] [--max-step H] [--reps N]
//!                    [--t-end T] [--traj OUT.csv] [--stats]
//! bench_master sweep --fmu F [--runs N] [--threads T] [--t-end T] [--solver S] [--rtol R] [--atol A]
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

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use exo_examples::{read_feedforward, FeedForward, KI, KP};
use exo_tests::{Fmu, Instance};

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn num<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> Result<T, String> {
    match arg(args, name) {
        None => Ok(default),
        Some(s) => s.parse().map_err(|_| format!("{name}: cannot parse {s:?}")),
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
const C_HINGE: [f64; 5] = [50.0, 60.0, 30.0, 60.0, 30.0];

/// Times of one run in s, and φ at every communication point if asked.
struct RunOut {
    phase_s: f64,
    run_s: f64,
    traj: Vec<[f64; 5]>,
    log: Vec<String>,
}

fn err(inst: &Instance, e: exo_tests::CallError) -> String {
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
    let c = |r: Result<(), exo_tests::CallError>| r.map_err(|e| err(&inst, e));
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
        c(inst.set_real(&vrs.c_hinge, &C_HINGE.map(|x| x * s.c_scale)))?;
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

fn setup_from(args: &[String]) -> Result<Setup, String> {
    Ok(Setup {
        solver: num(args, "--solver", 0)?,
        rtol: num(args, "--rtol", 1e-6)?,
        atol: arg(args, "--atol")
            .map(|s| s.parse())
            .transpose()
            .map_err(|_| "--atol")?,
        max_step: arg(args, "--max-step")
            .map(|s| s.parse())
            .transpose()
            .map_err(|_| "--max-step")?,
        t_end: num(args, "--t-end", 0.36)?,
        k_scale: 1.0,
        c_scale: 1.0,
    })
}

fn phase(args: &[String], fmu: &Fmu, ff: &[FeedForward]) -> Result<(), String> {
    let s = setup_from(args)?;
    let reps: usize = num(args, "--reps", 20)?;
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
    if let Some(path) = arg(args, "--traj") {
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
        std::fs::write(&path, text).map_err(|e| format!("cannot write {path}: {e}"))?;
    }
    let mut stats = String::from("null");
    if args.iter().any(|a| a == "--stats") {
        let out = run_once(fmu, &vrs, ff, &s, false, true)?;
        // "terminated at t = 0.36 s: A accepted and R rejected steps, E right-hand-side evaluations"
        if let Some(line) = out.log.iter().find(|m| m.starts_with("terminated at")) {
            let nums: Vec<u64> = line
                .split(|c: char| !c.is_ascii_digit() && c != '.')
                .filter_map(|w| w.parse::<u64>().ok())
                .collect();
            if nums.len() >= 3 {
                let k = nums.len();
                stats = format!(
                    "{{\"accepted\":{},\"rejected\":{},\"rhs_evals\":{}}}",
                    nums[k - 3],
                    nums[k - 2],
                    nums[k - 1]
                );
            }
        }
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

/// The i-th parameter set of the sweep: scales in [0.5, 2] from a golden-ratio sequence.
fn scales(i: usize) -> (f64, f64) {
    let u = (0.5 + i as f64 * 0.618_033_988_749_895) % 1.0;
    let v = (0.5 + i as f64 * 0.754_877_666_246_693) % 1.0;
    (0.5 * 4f64.powf(u), 0.5 * 4f64.powf(v))
}

fn sweep(args: &[String], fmu: &Fmu, ff: &[FeedForward]) -> Result<(), String> {
    let base = setup_from(args)?;
    let runs: usize = num(args, "--runs", 1000)?;
    let threads: usize = num(args, "--threads", 2)?;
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

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let run = || -> Result<(), String> {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
        let fmu_path = arg(&args, "--fmu")
            .map(PathBuf::from)
            .unwrap_or_else(|| root.join("dist/PassiveExo5.fmu"));
        let ff_path = arg(&args, "--feedforward")
            .map(PathBuf::from)
            .unwrap_or_else(|| root.join("examples/data/passive_exo5_feedforward.csv"));
        let ff = read_feedforward(&ff_path)?;
        let fmu = Fmu::load(&fmu_path).map_err(|e| e.to_string())?;
        match args.get(1).map(String::as_str) {
            Some("phase") => phase(&args, &fmu, &ff),
            Some("sweep") => sweep(&args, &fmu, &ff),
            _ => Err("usage: bench_master phase|sweep --fmu F [options] (see the source)".into()),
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
