//! The Rust master: steps PassiveExo5.fmu through the FMI C API (libloading) at 1 ms
//! communication steps over the 0.36 s single-support phase, with the reference PI +
//! feed-forward controller of `exo_examples::passive_pi`, and writes the result as CSV in fmpy's conventions.
//!
//! ```text
//! cargo run --release -p exo-examples --example pi_control -- --fmu dist/PassiveExo5.fmu --out out/passive_exo5_pi_rust.csv [--controller-off]
//! ```

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use exo_examples::passive_pi::{read_feedforward, Controller};
use fmu_import::Fmu;

/// Steps PassiveExo5.fmu under the reference PI + feed-forward controller over the 0.36 s
/// single-support phase and writes the result as CSV.
#[derive(Parser)]
struct Cli {
    /// The FMU (default: dist/PassiveExo5.fmu in the repository).
    #[arg(long)]
    fmu: Option<PathBuf>,
    /// The CSV to write (default: out/passive_exo5_pi_rust.csv in the repository).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The feed-forward table (default: examples/data/passive_exo5_feedforward.csv).
    #[arg(long)]
    feedforward: Option<PathBuf>,
    /// Feed-forward only: no PI feedback.
    #[arg(long)]
    controller_off: bool,
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pi_control: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<(), String> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let fmu_path = cli.fmu.unwrap_or_else(|| root.join("dist/PassiveExo5.fmu"));
    let out = cli
        .out
        .unwrap_or_else(|| root.join("out/passive_exo5_pi_rust.csv"));
    let ff_path = cli
        .feedforward
        .unwrap_or_else(|| root.join("examples/data/passive_exo5_feedforward.csv"));
    let controller_on = !cli.controller_off;
    let ff = read_feedforward(&ff_path)?;
    let fmu = Fmu::load(&fmu_path).map_err(|e| {
        format!("{e} (build the FMU with `cargo run --release -p fmu-export -- build --out dist`)")
    })?;
    let inst = fmu.instantiate("pi_control").map_err(|e| e.to_string())?;
    let call = |r: Result<(), fmu_import::CallError>| {
        r.map_err(|e| format!("{e}: {:?}", inst.messages().last()))
    };
    let h = 1e-3;
    let n = 360;
    call(inst.setup_experiment(Some(1e-6), 0.0, Some(0.36)))?;
    let names = |p: &str| (1..=5).map(|i| format!("{p}[{i}]")).collect::<Vec<_>>();
    let vrs = |p: &str| fmu.vrs(&names(p));
    let r0 = &ff[0];
    call(inst.set_real(&vrs("phi"), &r0.phi_ref))?;
    call(inst.set_real(&vrs("dphi"), &r0.dphi_ref))?;
    call(inst.set_real(&vrs("xi"), &r0.xi_eq))?;
    call(inst.set_real(&vrs("dxi"), &[0.0; 5]))?;
    call(inst.set_boolean(&[fmu.vr("init_equilibrium")], &[true]))?;
    call(inst.enter_initialization_mode())?;
    call(inst.exit_initialization_mode())?;

    let mut cols: Vec<String> = Vec::new();
    for p in ["phi", "xi", "dphi", "dxi"] {
        cols.extend(names(p));
    }
    cols.extend(["E_kin", "E_pot", "E_total", "W_in", "W_diss"].map(String::from));
    let out_vrs: Vec<u32> = cols.iter().map(|c| fmu.vr(c)).collect();
    let tau_vrs = vrs("tau");
    let dphi_vrs = vrs("dphi");
    let mut header = vec!["time".to_string()];
    header.extend(cols.iter().cloned());
    header.extend(names("tau"));
    header.extend(names("phi_ref"));
    let mut csv = header
        .iter()
        .map(|c| format!("\"{c}\""))
        .collect::<Vec<_>>()
        .join(",")
        + "\n";
    let mut ctl = Controller::default();
    let mut y = vec![0.0; out_vrs.len()];
    let mut dphi = [0.0; 5];
    let mut tau = [0.0; 5];
    let mut worst = [0.0f64; 5];
    for k in 0..=n {
        let t = k as f64 * h;
        call(inst.get_real(&out_vrs, &mut y))?;
        if k < n {
            call(inst.get_real(&dphi_vrs, &mut dphi))?;
            tau = if controller_on {
                ctl.torques(&ff[k], &dphi, h)
            } else {
                ff[0].tau_ff
            };
        }
        for i in 0..5 {
            worst[i] = worst[i].max((y[i] - ff[k].phi_ref[i]).abs().to_degrees());
        }
        let mut row = vec![format!("{t:e}")];
        row.extend(y.iter().map(|v| format!("{v:e}")));
        row.extend(tau.iter().map(|v| format!("{v:e}")));
        row.extend(ff[k].phi_ref.iter().map(|v| format!("{v:e}")));
        csv += &(row.join(",") + "\n");
        if k < n {
            call(inst.set_real(&tau_vrs, &tau))?;
            call(inst.do_step(t, h))?;
        }
    }
    call(inst.terminate())?;
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    std::fs::write(&out, csv).map_err(|e| format!("cannot write {}: {e}", out.display()))?;
    println!("wrote {}", out.display());
    println!(
        "max angle error per hinge (deg): {}",
        worst
            .iter()
            .map(|w| format!("{w:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}
