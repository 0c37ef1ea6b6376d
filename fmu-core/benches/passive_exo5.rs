//! Criterion benchmarks of PassiveExo5 in fmu-core (no FMI in between):
//!
//! - `rhs/full`: one right-hand-side evaluation from scratch (kinematics, M, h, ∂V/∂q, the
//!   factorization and the solve, plus the input and damping powers), at a generic state;
//! - `rhs/new_inputs`: the evaluation the integrator makes at the start of each communication
//!   step, at the state of its last stage but with new inputs (the model reuses M's
//!   factorization, h and ∂V/∂q of that state);
//! - `phase/…`: the 0.36 s single-support phase under the reference PI + feed-forward controller
//!   at 1 ms communication steps (the "same work" of bench/run_bench.py), for the solver
//!   settings of the headline figures;
//! - `phase_open_loop/…`: the same 0.36 s in one call, inputs held at the first feed-forward row
//!   (no communication steps: the integrator's own cost).
//!
//! ```text
//! cargo bench -p fmu-core --bench passive_exo5
//! ```
//!
//! After criterion's own report it writes its figures to `bench/results/criterion_fmu_core.md`
//! (mean, 95 % interval, real-time factor, right-hand-side evaluations per phase). It measures;
//! it asserts nothing about time.

mod support;

use std::fmt::Write as _;
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::Criterion;
use fmu_core::passive_exo5::{PassiveExo5, State, NL, NQ};
use support::*;

fn main() {
    let ff = feedforward();
    let out_dir = root().join("target/criterion");
    let mut c = Criterion::default()
        .output_directory(&out_dir)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .configure_from_args();

    let model = PassiveExo5::default();
    let (q, qd) = generic_state(&ff);
    let tau = ff[100].tau;
    let f = [0.0; NL];
    {
        let mut g = c.benchmark_group("rhs");
        let mut x = State::zeros();
        x.fixed_rows_mut::<NQ>(0).copy_from(&q);
        x.fixed_rows_mut::<NQ>(NQ).copy_from(&qd);
        let mut cache = fmu_core::passive_exo5::RhsCache::default();
        let mut dx = State::zeros();
        g.bench_function("full", |b| {
            b.iter(|| {
                cache.invalidate();
                model
                    .state_derivative(&mut cache, black_box(&x), black_box(&tau), &f, &mut dx)
                    .unwrap();
                black_box(&dx);
            })
        });
        // The integrator's first stage of each communication step: same state, new inputs.
        let mut k = 0u64;
        g.bench_function("new_inputs", |b| {
            b.iter(|| {
                k += 1;
                let mut t2 = tau;
                t2[0] += (k & 7) as f64 * 1e-3;
                model
                    .state_derivative(&mut cache, black_box(&x), &t2, &f, &mut dx)
                    .unwrap();
                black_box(&dx);
            })
        });
        g.finish();
    }
    let values0 = start_values(&ff);
    let derivs = vec![0.0; values0.len()];
    let mut evals = Vec::new();
    {
        let mut g = c.benchmark_group("phase");
        g.sample_size(30);
        for s in PHASE_SETTINGS {
            evals.push((
                format!("phase/{}", s.name),
                phase(&ff, s, &values0, &derivs).1,
            ));
            g.bench_function(s.name, |b| {
                b.iter(|| black_box(phase(&ff, s, &values0, &derivs)))
            });
        }
        g.finish();
    }
    {
        let mut g = c.benchmark_group("phase_open_loop");
        g.sample_size(30);
        for rtol in [1e-6] {
            let name = format!("auto_rtol{rtol:e}");
            evals.push((
                format!("phase_open_loop/{name}"),
                open_loop(&ff, rtol, &values0, &derivs),
            ));
            g.bench_function(&name, |b| {
                b.iter(|| black_box(open_loop(&ff, rtol, &values0, &derivs)))
            });
        }
        g.finish();
    }
    c.final_summary();
    write_results(&out_dir, &evals);
}

/// Mean and 95 % bounds (ns) from criterion's estimates.json, without a JSON crate.
fn estimate(dir: &Path, id: &str) -> Option<(f64, f64, f64)> {
    let text = std::fs::read_to_string(dir.join(id).join("new/estimates.json")).ok()?;
    let mean = &text[text.find("\"mean\"")?..];
    let num = |key: &str| -> Option<f64> {
        let s = &mean[mean.find(key)? + key.len()..];
        let end = s.find([',', '}'])?;
        s[..end].trim().parse().ok()
    };
    Some((
        num("\"point_estimate\":")?,
        num("\"lower_bound\":")?,
        num("\"upper_bound\":")?,
    ))
}

fn write_results(dir: &Path, evals: &[(String, u64)]) {
    let mut md = String::new();
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let _ = writeln!(
        md,
        "# Criterion benchmarks of fmu-core (PassiveExo5, no FMI)\n"
    );
    let _ = writeln!(
        md,
        "Written by `cargo bench -p fmu-core --bench passive_exo5` on {cpu} ({} logical CPUs). \
         Mean of criterion's samples with its 95 % interval. Wall-clock figures on a shared \
         machine: compare them with each other, not with another machine.\n",
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    let _ = writeln!(
        md,
        "| benchmark | mean | 95 % interval | RHS evaluations | mean / evaluations | real-time factor |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    let ids = ["rhs/full", "rhs/new_inputs"]
        .into_iter()
        .map(String::from)
        .chain(evals.iter().map(|(id, _)| id.clone()));
    for id in ids {
        let Some((mean, lo, hi)) = estimate(dir, &id) else {
            continue;
        };
        let fmt = |ns: f64| {
            if ns < 1e3 {
                format!("{ns:.1} ns")
            } else if ns < 1e6 {
                format!("{:.2} µs", ns / 1e3)
            } else {
                format!("{:.3} ms", ns / 1e6)
            }
        };
        let (n, per, rtf) = match evals.iter().find(|(e, _)| *e == id) {
            Some((_, n)) => (
                n.to_string(),
                format!("{:.0}", mean / *n as f64),
                format!("{:.0}×", 0.36e9 / mean),
            ),
            None => ("1".into(), format!("{mean:.0}"), "".into()),
        };
        let _ = writeln!(
            md,
            "| `{id}` | {} | {} – {} | {n} | {per} | {rtf} |",
            fmt(mean),
            fmt(lo),
            fmt(hi)
        );
    }
    let _ = writeln!(
        md,
        "\n`phase/*`: the 0.36 s phase under the reference PI + feed-forward controller at 1 ms \
         communication steps (360 calls of `Simulation::do_step`, the states only: the \
         calculated outputs are computed when read, and this loop reads the states); \
         `phase_open_loop/*`: the same 0.36 s in one call with the inputs held (default atol). \
         `atol` is the FMU's default 1e-8 unless the name says otherwise. \
         \"mean / evaluations\" includes the integrator's work. The \
         real-time factor is 0.36 s divided by the mean. `rhs/full`: kinematics, M, h, ∂V/∂q, \
         LᵀDL factorization and solve; `rhs/new_inputs`: the solve alone, at the cached state."
    );
    let path = root().join("bench/results/criterion_fmu_core.md");
    if let Some(d) = path.parent() {
        let _ = std::fs::create_dir_all(d);
    }
    match std::fs::write(&path, md) {
        Ok(()) => println!("wrote {}", path.display()),
        Err(e) => eprintln!("cannot write {}: {e}", path.display()),
    }
}
