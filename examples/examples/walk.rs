//! The Rust master of the walk: steps PassiveExo5Walk.fmu through the FMI C API (libloading) at
//! 1 ms communication steps under the gait's PI + feed-forward controller
//! (`exo_examples::passive_walk`) until the tenth heel strike, writes the record and the per-step
//! table as CSV and prints the table.
//!
//! ```text
//! cargo run --release -p exo-examples --example walk -- [--fmu dist/PassiveExo5Walk.fmu] [--out out]
//! ```

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use exo_examples::passive_walk::{
    csv, demo_walk, read_walk_table, step_columns, steps, table_text, STRIKES, TABLE,
};
use fmu_import::Fmu;

/// Walks PassiveExo5Walk.fmu ten steps under the gait's PI + feed-forward controller and writes
/// out/passive_exo5_walk.csv and out/passive_exo5_walk_steps.csv.
#[derive(Parser)]
struct Cli {
    /// The FMU (default: dist/PassiveExo5Walk.fmu in the repository).
    #[arg(long)]
    fmu: Option<PathBuf>,
    /// The output directory (default: out/ in the repository).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The feed-forward table (default: examples/data/passive_exo5_walk_feedforward.csv).
    #[arg(long)]
    feedforward: Option<PathBuf>,
    /// Number of heel strikes to walk to.
    #[arg(long, default_value_t = STRIKES)]
    strikes: usize,
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("walk: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<(), String> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let fmu_path = cli
        .fmu
        .unwrap_or_else(|| root.join("dist/PassiveExo5Walk.fmu"));
    let out = cli.out.unwrap_or_else(|| root.join("out"));
    let table_path = cli.feedforward.unwrap_or_else(|| root.join(TABLE));
    let table = read_walk_table(&table_path)?;
    let fmu = Fmu::load(&fmu_path).map_err(|e| {
        format!("{e} (build the FMU with `cargo run --release -p fmu-export -- build --out dist`)")
    })?;
    let walk =
        demo_walk(&fmu, &table, cli.strikes).map_err(|e| format!("{}: {e}", fmu_path.display()))?;
    let summary = steps(&walk);
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let record = out.join("passive_exo5_walk.csv");
    let per_step = out.join("passive_exo5_walk_steps.csv");
    for (path, text) in [
        (&record, csv(&walk.columns, walk.rows.iter().cloned())),
        (
            &per_step,
            csv(&step_columns(), summary.iter().map(|s| s.values())),
        ),
    ] {
        std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        println!("wrote {}", path.display());
    }
    print!("{}", table_text(&summary));
    Ok(())
}
