//! Compares the steppers on the seed closed loops of both models on fmu-core's `Driver`
//! (driver_loops/mod.rs). For each solver code and tolerance (rtol = solver_atol = tol) it
//! prints one line: accepted steps, rejected steps, right-hand-side evaluations, Jacobians and factorizations (implicit
//! stepper), the median wall time of the stepping loop over `REPS` interleaved rounds, and the
//! largest angle error against Dormand–Prince 5(4) at 1e-12 (KneeExo4Bar: knee_angle over the
//! 1501 points; PassiveExo5: the 5 angles φ over the 361 points).
//!
//! `cargo run --release -p exo-tests --example stiff_bench -- [knee|passive] [reps] [codes] [tols]`

#[path = "driver_loops/mod.rs"]
mod driver_loops;

use driver_loops::{knee, max_error, passive, Out};

fn name(code: f64) -> &'static str {
    match code as i64 {
        0 => "auto",
        1 => "dopri5",
        2 => "bs32",
        4 => "rkn32",
        5 => "kn32",
        6 => "tr_bdf2",
        _ => "?",
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let model = args
        .get(1)
        .map(String::as_str)
        .unwrap_or("knee")
        .to_string();
    let reps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5);
    let list = |i: usize, default: &str| -> Vec<f64> {
        args.get(i)
            .map(String::as_str)
            .unwrap_or(default)
            .split(',')
            .map(|s| s.parse().unwrap())
            .collect()
    };
    let codes = list(3, "6,2,5");
    let tols = list(4, "1e-4,1e-5,1e-6,1e-7,1e-8");
    let ff = if model == "passive" {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../examples/data/passive_exo5_feedforward.csv");
        exo_examples::passive_pi::read_feedforward(&path).unwrap()
    } else {
        Vec::new()
    };
    let run = |code: f64, tol: f64| -> Result<Out, String> {
        if model == "passive" {
            passive(&ff, code, tol)
        } else {
            knee(code, tol)
        }
    };
    let reference = run(1.0, 1e-12).expect("reference").traj;
    let settings: Vec<(f64, f64)> = codes
        .iter()
        .flat_map(|&c| tols.iter().map(move |&t| (c, t)))
        .collect();
    let first: Vec<Result<Out, String>> = settings.iter().map(|&(c, t)| run(c, t)).collect();
    let mut walls = vec![Vec::new(); settings.len()];
    for _ in 0..reps {
        for (i, &(c, t)) in settings.iter().enumerate() {
            if first[i].is_ok() {
                walls[i].push(run(c, t).unwrap().wall);
            }
        }
    }
    println!("| model | solver | tol | max angle error (rad) | wall median (ms) | RHS evals | steps / rejected | Jacobians / factorizations | Newton iterations |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (i, &(c, t)) in settings.iter().enumerate() {
        match &first[i] {
            Err(e) => println!("| {model} | {} | {t:e} | failed: {e} |", name(c)),
            Ok(o) => {
                let w = &mut walls[i];
                w.sort_by(|a, b| a.partial_cmp(b).unwrap());
                let med = if w.is_empty() { o.wall } else { w[w.len() / 2] };
                println!(
                    "| {model} | {} | {t:e} | {:.1e} | {:.2} | {} | {} / {} | {} / {} | {} |",
                    name(c),
                    max_error(&o.traj, &reference),
                    med * 1e3,
                    o.rhs,
                    o.steps,
                    o.rejected,
                    o.jac,
                    o.fact,
                    o.newton
                );
            }
        }
    }
}
