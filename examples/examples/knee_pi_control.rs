//! The Rust master of seed 001's co-simulation: two PI loops (crank angular velocity, torso
//! stability) step KneeExo4Bar.fmu through the FMI C API (libloading) at 1 ms communication
//! steps over 1.5 s, with the balance spring and without it, and write CSV in fmpy's
//! conventions. The Python master `examples/python/knee_pi_control.py` implements the same
//! algorithm (the tests require the two to agree to 1e-9); docs/KNEE_RESULTS.md reports the
//! results against the seed's. The scenario, the controller, the master loop and the figures are
//! library code (`exo_examples::knee_pi`), which tests/tests/knee_exo4bar.rs runs too; this file
//! is the command line and the CSV output.
//!
//! ```text
//! cargo run --release -p exo-examples --example knee_pi_control -- \
//!     [--fmu dist/KneeExo4Bar.fmu] [--out out/] [--spring-fraction F] [--crank-pi-off]
//! ```
//! Without `--spring-fraction` both runs are made: `knee_pi_spring_rust.csv` (F = 0.5, the
//! model's default partial compensation) and `knee_pi_nospring_rust.csv` (F = 0).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use exo_examples::knee_pi;
use fmu_import::Fmu;

/// Runs seed 001's co-simulation of KneeExo4Bar.fmu (two PI loops, 1.5 s) with and without the
/// balance spring, writes CSV and prints the figures of docs/KNEE_RESULTS.md.
#[derive(Parser)]
struct Cli {
    /// The FMU (default: dist/KneeExo4Bar.fmu in the repository).
    #[arg(long)]
    fmu: Option<PathBuf>,
    /// The folder for the CSV files (default: out/ in the repository).
    #[arg(long)]
    out: Option<PathBuf>,
    /// One run with this fraction of full gravity balance (default: two runs, 0.5 and 0).
    #[arg(long)]
    spring_fraction: Option<f64>,
    /// The crank torque from the feed-forward alone (no crank PI loop).
    #[arg(long)]
    crank_pi_off: bool,
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("knee_pi_control: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<(), String> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let fmu_path = cli.fmu.unwrap_or_else(|| root.join("dist/KneeExo4Bar.fmu"));
    let out = cli.out.unwrap_or_else(|| root.join("out"));
    let crank_pi = !cli.crank_pi_off;
    let fractions: Vec<(f64, &str)> = match cli.spring_fraction {
        Some(f) => vec![(f, "custom")],
        None => vec![(knee_pi::SPRING_WITH, "spring"), (0.0, "nospring")],
    };
    let fmu = Fmu::load(&fmu_path).map_err(|e| {
        format!("{e} (build the FMU with `cargo run --release -p fmu-export -- build --out dist`)")
    })?;
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    println!(
        "{:<10} {:>9} {:>17} {:>9} {:>15} {:>14} {:>12} {:>10}",
        "run",
        "knee ROM",
        "hip excursion",
        "hip ROM",
        "crank standing",
        "crank bearing",
        "crank swing",
        "swing s"
    );
    for (f, label) in fractions {
        let rec = knee_pi::run(&fmu, f, crank_pi)?;
        let name = format!(
            "knee_pi_{label}{}_rust.csv",
            if crank_pi { "" } else { "_crankoff" }
        );
        let path = out.join(&name);
        std::fs::write(&path, rec.to_csv())
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        let m = knee_pi::metrics(&rec);
        println!(
            "{:<10} {:>8.1}° {:>7.1}°..{:>5.1}° {:>8.1}° {:>11.2} N·m {:>10.2} N·m {:>8.2} N·m {:>9.3}",
            label,
            m.knee_rom,
            m.hip_excursion.0,
            m.hip_excursion.1,
            m.hip_rom,
            m.crank_standing,
            m.crank_bearing,
            m.crank_swing,
            m.swing_time
        );
        println!("wrote {}", path.display());
    }
    Ok(())
}
