//! The effort table of docs/ASSIST.md, from the FMUs: does the exoskeleton help?
//!
//! PassiveExo5: the PI + feed-forward co-simulation of the demonstration, with each spring
//! design's own feed-forward (no springs, the first version's placeholder springs, the default
//! springs chosen by optimization), and the human's effort as the FMU integrates it. KneeExo4Bar:
//! seed 001's co-simulation with no spring, the balancer and the biased spring.
//!
//! ```text
//! cargo run --release -p exo-examples --example assist -- [--dist dist]
//! ```

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use exo_examples::passive_pi::read_feedforward;
use exo_examples::spring_design::{old_defaults, Design};
use exo_examples::{knee_pi, sweep};
use fmu_import::Fmu;

/// Prints the human's effort with and without the exoskeleton's springs, for both FMUs.
#[derive(Parser)]
struct Cli {
    /// The folder with PassiveExo5.fmu and KneeExo4Bar.fmu (default: dist/ in the repository).
    #[arg(long)]
    dist: Option<PathBuf>,
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("assist: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn load(path: PathBuf) -> Result<Fmu, String> {
    Fmu::load(&path).map_err(|e| {
        format!(
            "{}: {e} (build the FMUs with `cargo run --release -p fmu-export -- build --out dist`)",
            path.display()
        )
    })
}

fn run(cli: Cli) -> Result<(), String> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let dist = cli.dist.unwrap_or_else(|| root.join("dist"));
    let ff_path = root.join("examples/data/passive_exo5_feedforward.csv");

    let passive = load(dist.join("PassiveExo5.fmu"))?;
    let ff = read_feedforward(&ff_path)?;
    let defaults = sweep::default_springs(&passive)?;
    let vrs = sweep::Vrs::new(&passive)?;
    println!("PassiveExo5, the 0.36 s single-support phase under PI + feed-forward (FMU outputs):");
    println!(
        "{:<34} {:>10} {:>9} {:>9} {:>12} {:>10}",
        "design", "J_tau2", "W+ (J)", "W- (J)", "W+/.25+W-/1.2", "max err"
    );
    let designs: [(&str, Design); 3] = [
        ("no springs", Design::none()),
        ("first version (50/60/30/60/30)", old_defaults()),
        ("defaults (optimized)", defaults),
    ];
    let mut none_j = None;
    for (name, d) in designs {
        let own = sweep::feedforward_for(&ff, &d, &defaults);
        let e = match sweep::run_phase(&passive, &vrs, &own, Some(&d)) {
            sweep::Outcome::Ok(e) => e,
            other => return Err(format!("PassiveExo5, {name}: {other:?}")),
        };
        let j0 = *none_j.get_or_insert(e.j_tau2);
        println!(
            "{:<34} {:>10.0} {:>9.1} {:>9.1} {:>12.1} {:>9.2}°   J_tau2 {:.3} of no springs",
            name,
            e.j_tau2,
            e.w_pos,
            e.w_neg,
            e.metabolic(),
            e.max_err_deg,
            e.j_tau2 / j0
        );
    }

    let knee = load(dist.join("KneeExo4Bar.fmu"))?;
    println!();
    println!("KneeExo4Bar, seed 001's co-simulation (RMS / peak in N.m, work in J):");
    println!(
        "{:<10} {:>16} {:>16} {:>12} {:>16} {:>12}",
        "design", "hip (deg)", "tau_crank", "crank W+/W-", "tau_stab", "stab W+/W-"
    );
    for (name, f, params) in knee_pi::DESIGNS {
        let rec = knee_pi::run_with(&knee, f, true, &params)?;
        let (m, e) = (knee_pi::metrics(&rec), knee_pi::effort(&rec));
        println!(
            "{:<10} {:>16} {:>16} {:>12} {:>16} {:>12}",
            name,
            format!("{:.1} .. {:.1}", m.hip_excursion.0, m.hip_excursion.1),
            format!("{:.2} / {:.2}", e.crank_rms, e.crank_peak),
            format!("{:.2} / {:.2}", e.crank_work.0, e.crank_work.1),
            format!("{:.2} / {:.2}", e.stab_rms, e.stab_peak),
            format!("{:.2} / {:.2}", e.stab_work.0, e.stab_work.1),
        );
    }
    println!("(docs/ASSIST.md explains the designs and how each figure is checked)");
    Ok(())
}
