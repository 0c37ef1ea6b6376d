//! PassiveExo5's hinge-spring sweep on all cores: `--runs` parameter sets of c_hinge[1..5] and
//! phi_rest[1..5] (row 0 the FMU's defaults, the rest a Latin hypercube from `--seed`; see
//! `exo_examples::sweep`), each through PassiveExo5.fmu (libloading) over the 0.36 s phase under
//! the PI + feed-forward controller with that set's exact feed-forward, and one CSV table of the
//! human's effort at the end of the phase.
//!
//! ```text
//! cargo run --release -p exo-examples --example sweep -- [--runs 10000] [--threads N] [--seed 2026] \
//!     [--fmu dist/PassiveExo5.fmu] [--out out/sweep_passive_exo5.csv]
//! ```
//!
//! A set whose run fails (an FMU error, a non-finite torque) is recorded with its status and NaN
//! figures; the sweep goes on.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use exo_examples::passive_pi::read_feedforward;
use exo_examples::sweep::{self, Outcome};
use fmu_import::Fmu;
use indicatif::{ProgressBar, ProgressStyle};

/// Sweeps PassiveExo5's hinge springs (c_hinge, phi_rest) through the FMU under the PI +
/// feed-forward controller and writes the human's effort per parameter set as CSV.
#[derive(Parser)]
struct Cli {
    /// Number of parameter sets (row 0 is the FMU's default set).
    #[arg(long, default_value_t = 10_000)]
    runs: usize,
    /// Worker threads (default: the number of cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Seed of the Latin hypercube.
    #[arg(long, default_value_t = sweep::DEFAULT_SEED)]
    seed: u64,
    /// The CSV to write (default: out/sweep_passive_exo5.csv in the repository).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The FMU (default: dist/PassiveExo5.fmu in the repository).
    #[arg(long)]
    fmu: Option<PathBuf>,
    /// The feed-forward table (default: examples/data/passive_exo5_feedforward.csv).
    #[arg(long)]
    feedforward: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sweep: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<(), String> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let fmu_path = cli.fmu.unwrap_or_else(|| root.join("dist/PassiveExo5.fmu"));
    let out = cli
        .out
        .unwrap_or_else(|| root.join("out/sweep_passive_exo5.csv"));
    let ff_path = cli
        .feedforward
        .unwrap_or_else(|| root.join("examples/data/passive_exo5_feedforward.csv"));
    let threads = cli.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    if threads == 0 {
        return Err("--threads 0: give at least 1 (or leave it out for one per core)".into());
    }
    if cli.runs == 0 {
        return Err("--runs 0: give at least 1 parameter set".into());
    }
    let ff = read_feedforward(&ff_path)?;
    if ff.len() != sweep::N_STEPS + 1 {
        return Err(format!(
            "{}: {} rows, expected {} (every 1 ms from 0 to 0.36 s); regenerate it with \
             `cargo run --release -p fmu-core --example feedforward_table {}`",
            ff_path.display(),
            ff.len(),
            sweep::N_STEPS + 1,
            ff_path.display()
        ));
    }
    let fmu = Fmu::load(&fmu_path).map_err(|e| {
        format!("{e} (build the FMU with `cargo run --release -p fmu-export -- build --out dist`, or give --fmu)")
    })?;
    let defaults =
        sweep::default_springs(&fmu).map_err(|e| format!("{}: {e}", fmu_path.display()))?;
    let bounds = sweep::bounds();
    let sets = sweep::design(cli.runs, cli.seed, defaults, &bounds);

    let bar = if cli.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(sets.len() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} sets, {per_sec}, eta {eta}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    let t0 = Instant::now();
    let outcomes = sweep::sweep(&fmu, &ff, &defaults, &sets, threads, &|| bar.inc(1))
        .map_err(|e| format!("{}: {e}", fmu_path.display()))?;
    let wall = t0.elapsed().as_secs_f64();
    bar.finish_and_clear();
    sweep::write_csv(&out, &sets, &outcomes)?;

    let failed: Vec<(usize, &Outcome)> = outcomes
        .iter()
        .enumerate()
        .filter(|(_, o)| !matches!(o, Outcome::Ok(_)))
        .collect();
    for (n, o) in failed.iter().take(5) {
        eprintln!("set {n}: {o:?}");
    }
    println!("wrote {}", out.display());
    println!(
        "{} sets on {threads} threads in {wall:.2} s ({:.1} runs/s), {} failed",
        sets.len(),
        sets.len() as f64 / wall,
        failed.len()
    );
    Ok(())
}
