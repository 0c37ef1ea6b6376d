//! Integrates PassiveExo5 directly with fmu-core (no FMI in between) over its default experiment
//! and prints a CSV (time and every state and output, fmpy's column names), so that tests can
//! compare the FMU with the model it wraps.
//!
//! Usage: `default_run [rtol] [stop_time]`; inputs stay at their start values (zero).

use fmu_core::passive_exo5::{info, PassiveExo5Sim};
use fmu_core::sim::{Role, Simulation};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let info = info();
    let rtol: f64 = args
        .get(1)
        .map(|s| s.parse().expect("rtol is a number"))
        .unwrap_or(info.experiment.tolerance);
    let stop: f64 = args
        .get(2)
        .map(|s| s.parse().expect("stop time is a number"))
        .unwrap_or(info.experiment.stop);
    let mut sim = PassiveExo5Sim::new();
    let mut values = info.start_values();
    let derivs = vec![0.0; values.len()];
    sim.initialize(&mut values, 0.0, Some(rtol))
        .expect("default start values are valid");
    let cols: Vec<usize> = info
        .variables
        .iter()
        .filter(|v| matches!(v.role, Role::State { .. } | Role::Output { .. }))
        .map(|v| v.vr as usize)
        .collect();
    let header: Vec<&str> = cols
        .iter()
        .map(|&k| info.variables[k].name.as_str())
        .collect();
    println!("time,{}", header.join(","));
    let row = |t: f64, values: &[f64]| {
        let r: Vec<String> = cols.iter().map(|&k| format!("{:e}", values[k])).collect();
        println!("{t:e},{}", r.join(","));
    };
    row(0.0, &values);
    let h = info.experiment.step;
    let n = (stop / h).round() as usize;
    for i in 1..=n {
        let t = if i == n { stop } else { i as f64 * h };
        sim.do_step(&mut values, t, &derivs)
            .expect("integration succeeds");
        sim.step_outputs(&mut values)
            .expect("outputs of a successful step");
        row(t, &values);
    }
}
