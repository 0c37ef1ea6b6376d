//! Writes the feed-forward table of the reference walking gait (fmu_core::passive_exo5::gait):
//! examples/data/passive_exo5_walk_feedforward.csv is this program's output. Prints the gait's
//! properties to stderr.
//!
//! Columns as examples/data/passive_exo5_feedforward.csv: time (s, the phase s since the strike),
//! phi_ref[1..5] (rad), dphi_ref[1..5] (rad/s), xi_eq[1..5] (m), tau_ff[1..5] (N.m), every 1 ms
//! from 0 to T.
//!
//! Usage: `walk_feedforward [OUT.csv]` (default: stdout).

use std::io::Write;

use fmu_core::passive_exo5::gait::{walk_model, Gait};

fn main() {
    let model = walk_model();
    let gait = Gait::new(&model).expect("the gait builds");
    let rows = gait.feedforward_table(&model, 1e-3).expect("feed-forward");
    eprintln!("{}", gait.summary(&model));
    let text = fmu_core::passive_exo5::gait::table_csv(&rows);
    match std::env::args().nth(1) {
        Some(path) => {
            std::fs::write(&path, text).unwrap_or_else(|e| panic!("cannot write {path}: {e}"))
        }
        None => std::io::stdout()
            .write_all(text.as_bytes())
            .expect("stdout is writable"),
    }
}
