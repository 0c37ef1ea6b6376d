//! Chooses PassiveExo5's hinge springs (c_hinge, phi_rest) that minimise the human's squared
//! torque J_tau2 = ∫ Σ τ² dt along the reference motion (`exo_examples::spring_design`), and
//! writes the comparison of docs/ASSIST.md §1: the costs of no springs, the old placeholder
//! defaults, the optimum and the FMU's defaults (the optimum rounded), and the human torque of
//! each along the phase.
//!
//! ```text
//! cargo run --release -p exo-examples --example spring_design -- \
//!     --out examples/data/passive_exo5_springs.csv --torques out/passive_exo5_assist_torques.csv
//! ```

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use exo_examples::spring_design::{
    closed_form, costs_of, human_torque, old_defaults, optimize, table_rows, write_table, Design,
};
use fmu_core::passive_exo5::Params;

/// Optimizes PassiveExo5's hinge springs and writes the comparison table.
#[derive(Parser)]
struct Cli {
    /// The table to write (default: stdout only).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The human torque of each design along the phase, CSV (default: not written).
    #[arg(long)]
    torques: Option<PathBuf>,
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("spring_design: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn write(path: &PathBuf, text: &str) -> Result<(), String> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn run(cli: Cli) -> Result<(), String> {
    let base = Params::default();
    let opt = optimize(&base)?;
    let exact = closed_form(&base)?;
    let fmt = |a: &[f64; 5], f: &dyn Fn(f64) -> f64| {
        a.iter()
            .map(|&x| format!("{:9.4}", f(x)))
            .collect::<Vec<_>>()
            .join(" ")
    };
    println!(
        "L-BFGS: {} iterations, J_tau2 {:.6} N2.m2.s",
        opt.iterations, opt.j_tau2
    );
    println!("  c_hinge   {}", fmt(&opt.design.c_hinge, &|x| x));
    println!(
        "  phi_rest  {} deg",
        fmt(&opt.design.phi_rest, &|x| x.to_degrees())
    );
    println!("closed form:");
    println!("  c_hinge   {}", fmt(&exact.c_hinge, &|x| x));
    println!(
        "  phi_rest  {} deg",
        fmt(&exact.phi_rest, &|x| x.to_degrees())
    );
    let designs = [
        ("none", Design::none()),
        ("old", old_defaults()),
        ("optimized", opt.design),
        ("defaults", Design::of(&base)),
    ];
    let mut rows = Vec::new();
    let mut series = Vec::new();
    for (name, d) in &designs {
        let tau = human_torque(&d.apply(&base))?;
        let c = costs_of(&tau);
        println!(
            "{name:>10}: J_tau2 {:9.3}  W+ {:7.3} J  W- {:7.3} J  metabolic {:7.3} J",
            c.j_tau2_total(),
            c.w_pos_total(),
            c.w_neg_total(),
            c.metabolic()
        );
        println!("            rms  {} N.m", fmt(&c.rms, &|x| x));
        println!("            peak {} N.m", fmt(&c.peak, &|x| x));
        rows.extend(table_rows(name, d, &c));
        series.push(tau);
    }
    let table = write_table(&rows);
    if let Some(out) = &cli.out {
        write(out, &table)?;
        println!("wrote {}", out.display());
    }
    if let Some(path) = &cli.torques {
        let mut text = String::from("time");
        for (name, _) in &designs {
            for i in 1..=5 {
                text += &format!(",{name}_tau[{i}]");
            }
        }
        text += "\n";
        for k in 0..series[0].len() {
            text += &format!("{:.3}", series[0][k].t);
            for s in &series {
                for v in s[k].tau {
                    text += &format!(",{v:.9e}");
                }
            }
            text += "\n";
        }
        write(path, &text)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
