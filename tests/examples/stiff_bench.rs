//! The seed closed loops of both models on fmu-core's `Driver` (the engine behind fmi2DoStep),
//! in process, for comparing the steppers: KneeExo4Bar's two PI loops over 1.5 s
//! (`exo_examples::knee_pi`'s controller around the static torques, spring_fraction and
//! contra_extension as its master sets them) and PassiveExo5's PI + feed-forward phase over
//! 0.36 s, 1 ms communication steps, inputs held over each step. The loop is the one of
//! bench/peers/diffsol (the fmu-core side) without diffsol.
//!
//! For each solver code and tolerance (rtol = solver_atol = tol) it prints one line: accepted
//! steps, rejected steps, right-hand-side evaluations, Jacobians and factorizations (implicit
//! stepper), the median wall time of the stepping loop over `REPS` interleaved rounds, and the
//! largest angle error against Dormand–Prince 5(4) at 1e-12 (KneeExo4Bar: knee_angle over the
//! 1501 points; PassiveExo5: the 5 angles φ over the 361 points).
//!
//! `cargo run --release -p exo-tests --example stiff_bench -- [knee|passive] [reps] [codes] [tols]`

use std::time::Instant;

use fmu_core::driver::Driver;
use fmu_core::knee_exo4bar::KneeExo4Bar;
use fmu_core::model::Model;
use fmu_core::ode::Integrator;
use fmu_core::passive_exo5::PassiveExo5;
use fmu_core::sim::Simulation;

const H: f64 = 1e-3;

fn vr(info: &fmu_core::sim::ModelInfo, name: &str) -> usize {
    info.by_name(name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .vr as usize
}

#[derive(Default, Clone)]
struct Out {
    traj: Vec<Vec<f64>>,
    wall: f64,
    steps: u64,
    rejected: u64,
    rhs: u64,
    jac: u64,
    fact: u64,
    newton: u64,
}

fn finish<M: Model<NX, NU>, const NX: usize, const NU: usize>(
    d: &Driver<M, NX, NU>,
    traj: Vec<Vec<f64>>,
    wall: f64,
) -> Out {
    let s = d.stats();
    let (jac, fact, newton) = match d.integrator() {
        Some(Integrator::Implicit(st)) => {
            let c = st.counts();
            (c.jacobians, c.factorizations, c.newton_iterations)
        }
        _ => (0, 0, 0),
    };
    Out {
        traj,
        wall,
        steps: s.accepted,
        rejected: s.rejected,
        rhs: s.rhs_evals,
        jac,
        fact,
        newton,
    }
}

fn knee(code: f64, tol: f64) -> Result<Out, String> {
    use exo_examples::knee_pi;
    let info = KneeExo4Bar::info();
    let mut v = info.start_values();
    v[vr(&info, "spring_fraction")] = knee_pi::SPRING_WITH;
    v[vr(&info, "contra_extension")] = knee_pi::CONTRA_EXTENSION;
    let s = KneeExo4Bar::LAYOUT.solver;
    v[s.solver] = code;
    v[s.atol] = tol;
    let mut d = Driver::<KneeExo4Bar, 12, 2>::new();
    d.initialize(&mut v, 0.0, Some(tol))
        .map_err(|e| e.to_string())?;
    let (ka, wc, wt) = (
        vr(&info, "knee_angle"),
        vr(&info, "w_crank"),
        vr(&info, "w_torso"),
    );
    let mut ctl = knee_pi::Controller::new(
        v[vr(&info, "tau_crank_static")],
        v[vr(&info, "tau_stab_static")],
        true,
    );
    let inputs = KneeExo4Bar::LAYOUT.inputs;
    let n = knee_pi::N_STEPS;
    let mut traj = Vec::with_capacity(n + 1);
    let t0 = Instant::now();
    for k in 0..=n {
        traj.push(vec![v[ka]]);
        if k == n {
            break;
        }
        let t = k as f64 * H;
        let (tc, ts) = ctl.torques(knee_pi::desired_crank_velocity(t), v[wc], v[wt], H);
        v[inputs[0]] = tc;
        v[inputs[1]] = ts;
        d.do_step(&mut v, t + H, &[])
            .map_err(|e| format!("do_step at t = {t}: {e}"))?;
    }
    let wall = t0.elapsed().as_secs_f64();
    Ok(finish(&d, traj, wall))
}

fn passive(
    ff: &[exo_examples::passive_pi::FeedForward],
    code: f64,
    tol: f64,
) -> Result<Out, String> {
    let info = PassiveExo5::info();
    let mut v = info.start_values();
    let r0 = &ff[0];
    for i in 0..5 {
        v[vr(&info, &format!("phi[{}]", i + 1))] = r0.phi_ref[i];
        v[vr(&info, &format!("dphi[{}]", i + 1))] = r0.dphi_ref[i];
        v[vr(&info, &format!("xi[{}]", i + 1))] = r0.xi_eq[i];
    }
    v[vr(&info, "init_equilibrium")] = 1.0;
    let s = PassiveExo5::LAYOUT.solver;
    v[s.solver] = code;
    v[s.atol] = tol;
    let mut d = Driver::<PassiveExo5, 22, 10>::new();
    d.initialize(&mut v, 0.0, Some(tol))
        .map_err(|e| e.to_string())?;
    let layout = PassiveExo5::LAYOUT;
    let mut integral = [0.0; 5];
    let n = 360;
    let mut traj = Vec::with_capacity(n + 1);
    let t0 = Instant::now();
    for k in 0..=n {
        let x = layout.states.read::<22>(&v);
        traj.push((0..5).map(|i| x[i]).collect());
        if k == n {
            break;
        }
        let row = &ff[k.min(ff.len() - 1)];
        for i in 0..5 {
            let e = row.dphi_ref[i] - x[10 + i];
            integral[i] += e * H;
            v[layout.inputs[i]] = row.tau_ff[i]
                + exo_examples::passive_pi::KP[i] * e
                + exo_examples::passive_pi::KI[i] * integral[i];
        }
        for i in 5..10 {
            v[layout.inputs[i]] = 0.0;
        }
        d.do_step(&mut v, k as f64 * H + H, &[])
            .map_err(|e| format!("do_step at t = {}: {e}", k as f64 * H))?;
    }
    let wall = t0.elapsed().as_secs_f64();
    Ok(finish(&d, traj, wall))
}

fn max_error(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(r, s)| r.iter().zip(s).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max)
}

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
