//! KneeExo4Bar's gravity-balance spring as a designer sizes it: seed 001's co-simulation (the
//! two PI loops of `exo_examples::knee_pi`, 1.5 s) through KneeExo4Bar.fmu over a grid of the
//! spring's stiffness (spring_fraction f, k = f m g s / (a r)), free length, preload and
//! hip-belt anchor angle. Per run: the hip excursion from standing, its mean relative to the run
//! without the spring, the anchor distance and tension the spring goes through, and what the
//! crank and stability torques cost. Writes the table as CSV (docs/ASSIST.md §2 describes the
//! columns) and prints the three designs of docs/ASSIST.md §2.
//!
//! ```text
//! cargo run --release -p exo-examples --example knee_spring_sweep -- \
//!     [--fmu dist/KneeExo4Bar.fmu] [--out out/knee_spring_sweep.csv]
//! ```
//! `examples/python/knee_spring_sweep.py` plots the CSV.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use exo_examples::knee_pi::{self, Record};
use fmu_import::Fmu;

/// Runs seed 001's co-simulation of KneeExo4Bar.fmu over a grid of balance springs and writes
/// the hip excursion and the torques' cost of each as CSV.
#[derive(Parser)]
struct Cli {
    /// The FMU (default: dist/KneeExo4Bar.fmu in the repository).
    #[arg(long)]
    fmu: Option<PathBuf>,
    /// The CSV file (default: out/knee_spring_sweep.csv in the repository).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Spring fractions f of the grid.
const FRACTIONS: [f64; 4] = [0.0, 0.5, 1.0, 2.0];
/// Hip-belt anchor angles of the grid, degrees (negative: forward of the torso axis).
const ANCHOR_DEG: [f64; 7] = [0.0, -10.0, -20.0, -30.0, -45.0, -60.0, -90.0];
/// Preloads of the grid, N.
const PRELOADS: [f64; 5] = [0.0, 25.0, 50.0, 100.0, 200.0];
/// Free lengths of the grid, m.
const FREE_LENGTHS: [f64; 3] = [0.0, 0.1, 0.2];

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("knee_spring_sweep: error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The spring stiffness the FMU uses at fraction `f` (its output k_spring_used).
fn k_used(fmu: &Fmu, f: f64) -> Result<f64, String> {
    let s = knee_pi::start(fmu, "k", f, knee_pi::TOLERANCE, knee_pi::T_END, |_| Ok(()))?;
    let mut k = [0.0];
    s.inst
        .get_real(&[fmu.vr("k_spring_used")], &mut k)
        .map_err(|e| e.to_string())?;
    Ok(k[0])
}

/// The anchor distance L (m) at every row.
fn anchor_distance(r: &Record) -> Vec<f64> {
    let (ax, ay) = (r.col("spring_torso_x"), r.col("spring_torso_y"));
    let (bx, by) = (r.col("spring_thigh_x"), r.col("spring_thigh_y"));
    (0..ax.len())
        .map(|k| (ax[k] - bx[k]).hypot(ay[k] - by[k]))
        .collect()
}

const HEADER: &str = "f,k_N_per_m,free_length_m,preload_N,anchor_deg,ok,hip0_deg,hip_min_deg,hip_max_deg,hip_range_deg,hip_bias_deg,L_min_m,L_max_m,T_min_N,T_max_N,spring_torque0_Nm,spring_torque_peak_Nm,torso_tilt_deg,knee_rom_deg,crank_error_deg,crank_rms_Nm,crank_peak_Nm,crank_sq_N2m2s,crank_pos_J,crank_neg_J,stab_rms_Nm,stab_peak_Nm,stab_pos_J,stab_neg_J";

fn run(cli: Cli) -> Result<(), String> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let fmu_path = cli.fmu.unwrap_or_else(|| root.join("dist/KneeExo4Bar.fmu"));
    let out = cli
        .out
        .unwrap_or_else(|| root.join("out/knee_spring_sweep.csv"));
    let fmu = Fmu::load(&fmu_path).map_err(|e| {
        format!("{e} (build the FMU with `cargo run --release -p fmu-export -- build --out dist`)")
    })?;
    let deg = 180.0 / std::f64::consts::PI;
    let bare = knee_pi::run(&fmu, 0.0, true)?;
    let bare_mean = mean(&bare.col("hip_angle"));
    let mut csv = String::from(HEADER);
    csv.push('\n');
    for &f in &FRACTIONS {
        let k = k_used(&fmu, f)?;
        for &l0 in &FREE_LENGTHS {
            for &f0 in &PRELOADS {
                for &a_deg in &ANCHOR_DEG {
                    let params = [
                        ("spring_free_length", l0),
                        ("spring_preload", f0),
                        ("spring_anchor_angle", a_deg / deg),
                    ];
                    let head = format!("{f},{k:.6},{l0},{f0},{a_deg}");
                    let rec = match knee_pi::run_with(&fmu, f, true, &params) {
                        Ok(r) => r,
                        Err(e) => {
                            eprintln!("{head}: {e}");
                            csv += &format!("{head},0{}\n", ",".repeat(23));
                            continue;
                        }
                    };
                    let m = knee_pi::metrics(&rec);
                    let e = knee_pi::effort(&rec);
                    let hip = rec.col("hip_angle");
                    let l = anchor_distance(&rec);
                    let (l_min, l_max) = (min(&l), max(&l));
                    let tension = |x: f64| (f0 + k * (x - l0)).max(0.0);
                    // The spring's torque on the thigh: the hip reaction on the torso is
                    // −tau_crank − spring torque, and tau_crank_reaction = −tau_crank.
                    let (tcr, thr) = (rec.col("tau_crank_reaction"), rec.col("tau_hip_reaction"));
                    let spring_torque: Vec<f64> = (0..tcr.len()).map(|k| tcr[k] - thr[k]).collect();
                    let row = [
                        hip[0] * deg,
                        m.hip_excursion.0,
                        m.hip_excursion.1,
                        m.hip_rom,
                        (mean(&hip) - bare_mean) * deg,
                        l_min,
                        l_max,
                        tension(l_min),
                        tension(l_max),
                        spring_torque[0],
                        max(&spring_torque.iter().map(|x| x.abs()).collect::<Vec<_>>()),
                        m.torso_tilt,
                        m.knee_rom,
                        m.crank_error,
                        e.crank_rms,
                        e.crank_peak,
                        e.crank_sq,
                        e.crank_work.0,
                        e.crank_work.1,
                        e.stab_rms,
                        e.stab_peak,
                        e.stab_work.0,
                        e.stab_work.1,
                    ];
                    csv += &head;
                    csv += ",1";
                    for v in row {
                        csv += &format!(",{v:.6}");
                    }
                    csv.push('\n');
                }
            }
        }
    }
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    std::fs::write(&out, &csv).map_err(|e| format!("cannot write {}: {e}", out.display()))?;
    println!("wrote {}", out.display());
    println!(
        "{:<10} {:>17} {:>10} {:>10} {:>21} {:>10} {:>10} {:>21}",
        "design",
        "hip excursion",
        "crank RMS",
        "crank pk",
        "crank work +/-",
        "stab RMS",
        "stab pk",
        "stab work +/-"
    );
    for (name, f, params) in knee_pi::DESIGNS {
        let rec = knee_pi::run_with(&fmu, f, true, &params)?;
        let m = knee_pi::metrics(&rec);
        let e = knee_pi::effort(&rec);
        println!(
            "{:<10} {:>7.1}°..{:>6.1}° {:>8.2} N·m {:>6.2} N·m {:>7.2} J / {:>6.2} J {:>6.2} N·m {:>6.1} N·m {:>7.2} J / {:>6.2} J",
            name,
            m.hip_excursion.0,
            m.hip_excursion.1,
            e.crank_rms,
            e.crank_peak,
            e.crank_work.0,
            e.crank_work.1,
            e.stab_rms,
            e.stab_peak,
            e.stab_work.0,
            e.stab_work.1
        );
    }
    Ok(())
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn min(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min)
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}
