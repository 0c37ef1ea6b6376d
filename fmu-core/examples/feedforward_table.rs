//! Writes the inverse-dynamics feed-forward table of PassiveExo5 along the reference
//! single-support motion (docs/MODEL.md §1) as CSV: the "control torques" a master in any language
//! reads (examples/data/passive_exo5_feedforward.csv is this program's output).
//!
//! Columns: time (s), phi_ref[1..5] (rad), dphi_ref[1..5] (rad/s), xi_eq[1..5] (m, link springs
//! in static equilibrium), tau_ff[1..5] (N.m). Rows every 1 ms from 0 to 0.36 s.
//!
//! Usage: `feedforward_table [OUT.csv]` (default: stdout).

use std::io::Write;

use fmu_core::passive_exo5::reference::feedforward_table;
use fmu_core::passive_exo5::PassiveExo5;

fn main() {
    let model = PassiveExo5::default();
    let rows = feedforward_table(&model, 0.36, 1e-3)
        .expect("the reference motion has a static equilibrium");
    let mut text = String::new();
    let names = |p: &str| {
        (1..=5)
            .map(|i| format!("{p}[{i}]"))
            .collect::<Vec<_>>()
            .join(",")
    };
    text += &format!(
        "time,{},{},{},{}\n",
        names("phi_ref"),
        names("dphi_ref"),
        names("xi_eq"),
        names("tau_ff")
    );
    for r in &rows {
        let mut fields = vec![format!("{:.3}", r.t)];
        for a in [&r.phi, &r.dphi, &r.xi, &r.tau] {
            fields.extend(a.iter().map(|x| format!("{x:.17e}")));
        }
        text += &fields.join(",");
        text += "\n";
    }
    match std::env::args().nth(1) {
        Some(path) => {
            std::fs::write(&path, text).unwrap_or_else(|e| panic!("cannot write {path}: {e}"))
        }
        None => std::io::stdout()
            .write_all(text.as_bytes())
            .expect("stdout is writable"),
    }
}
