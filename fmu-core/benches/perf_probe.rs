//! A fixed amount of work for `valgrind --tool=callgrind` (instruction counts are repeatable on a
//! noisy machine, wall time is not). bench/callgrind.sh runs it twice with different counts and
//! reports the difference per unit, so start-up and table reading cancel out.
//!
//! Built as the example `perf_probe` (fmu-core/Cargo.toml), for a fixed binary path
//! (target/release/examples/perf_probe) that `cargo bench` does not run; its source sits with the
//! benches to share their `support` module.
//!
//! ```text
//! perf_probe rhs N                 # N full right-hand-side evaluations
//! perf_probe rhs_new_inputs N      # N evaluations at the same state with new inputs
//! perf_probe rhs_new_velocities N  # N evaluations at the same coordinates with new velocities
//!                                  # (the third stage of the Runge–Kutta–Nyström pair, the
//!                                  # first of the Kutta–Nyström pair)
//! perf_probe rhs_chain N           # N full evaluations, each waiting on the last (latency)
//! perf_probe phase N [solver rtol atol] # N runs of the 0.36 s PI phase at 1 ms steps
//!                                      # (default auto, 1e-6, the FMU's atol)
//! ```

mod support;

use std::hint::black_box;

use fmu_core::passive_exo5::{PassiveExo5, RhsCache, State, NL, NQ};
use support::*;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map(String::as_str).unwrap_or("phase");
    let n: u64 = args.get(2).map_or(1, |s| s.parse().expect("N is a count"));
    let ff = feedforward();
    let model = PassiveExo5::default();
    let (q, qd) = generic_state(&ff);
    // The probes' state: (q, q̇) of a generic posture, zero energies.
    let mut x0 = State::zeros();
    x0.fixed_rows_mut::<NQ>(0).copy_from(&q);
    x0.fixed_rows_mut::<NQ>(NQ).copy_from(&qd);
    let f = [0.0; NL];
    match mode {
        "rhs" => {
            let x = x0;
            let (mut cache, mut dx) = (RhsCache::default(), State::zeros());
            let mut acc = 0.0;
            for k in 0..n {
                let mut tau = ff[100].tau;
                tau[0] += (k & 7) as f64 * 1e-3;
                cache.invalidate();
                model
                    .state_derivative(&mut cache, black_box(&x), &tau, &f, &mut dx)
                    .unwrap();
                acc += dx[NQ];
            }
            println!("rhs x {n}: {acc:e}");
        }
        "rhs_new_inputs" => {
            let x = x0;
            let (mut cache, mut dx) = (RhsCache::default(), State::zeros());
            let mut acc = 0.0;
            for k in 0..n {
                let mut tau = ff[100].tau;
                tau[0] += (k & 7) as f64 * 1e-3;
                model
                    .state_derivative(&mut cache, black_box(&x), &tau, &f, &mut dx)
                    .unwrap();
                acc += dx[NQ];
            }
            println!("rhs_new_inputs x {n}: {acc:e}");
        }
        "rhs_new_velocities" => {
            let mut x = x0;
            let (mut cache, mut dx) = (RhsCache::default(), State::zeros());
            let mut acc = 0.0;
            for k in 0..n {
                // Alternate between two velocity vectors, so that every call misses on q̇ only.
                x[NQ] = qd[0] + (k & 1) as f64 * 1e-3;
                model
                    .state_derivative(&mut cache, black_box(&x), &ff[100].tau, &f, &mut dx)
                    .unwrap();
                acc += dx[NQ];
            }
            println!("rhs_new_velocities x {n}: {acc:e}");
        }
        "rhs_chain" => {
            // Each evaluation waits on the last one (x[0] takes a term of its result that is
            // below half an ulp, so the state keeps its bits): latency rather than throughput.
            let mut x = x0;
            let phi1 = x[0];
            let (mut cache, mut dx) = (RhsCache::default(), State::zeros());
            for _ in 0..n {
                cache.invalidate();
                model
                    .state_derivative(&mut cache, black_box(&x), &ff[100].tau, &f, &mut dx)
                    .unwrap();
                x[0] = phi1 + dx[NQ + 9] * 1e-300;
            }
            println!("rhs_chain x {n}: {:e}", x[0]);
        }
        "phase" => {
            let solver: f64 = args.get(3).map_or(0.0, |s| s.parse().unwrap());
            let rtol: f64 = args.get(4).map_or(1e-6, |s| s.parse().unwrap());
            let atol: f64 = args.get(5).map_or(0.0, |s| s.parse().unwrap());
            let s = Setting {
                name: "probe",
                solver,
                rtol,
                atol,
            };
            let values0 = start_values(&ff);
            let derivs = vec![0.0; values0.len()];
            let mut last = ([0.0; 5], 0);
            for _ in 0..n {
                last = phase(&ff, s, &values0, &derivs);
            }
            println!(
                "phase x {n} (solver {solver}, rtol {rtol:e}): {} RHS evaluations per phase, phi(0.36) = {:?}",
                last.1, last.0
            );
        }
        other => panic!("unknown mode {other}: rhs, rhs_new_inputs, rhs_new_velocities or phase"),
    }
}
