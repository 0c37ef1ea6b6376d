//! The seed closed loops of both models on fmu-core's `Driver` (the engine behind fmi2DoStep),
//! in process: KneeExo4Bar's two PI loops over 1.5 s (`exo_examples::knee_pi`'s controller
//! around the static torques, spring_fraction and contra_extension as its master sets them) and
//! PassiveExo5's PI + feed-forward phase over 0.36 s, 1 ms communication steps, inputs held over
//! each step, rtol = solver_atol = tol. The fmu-core side of bench/peers/diffsol's loop.
//! Shared by the example stiff_bench and tests/tests/knee_exo4bar.rs.

use std::time::Instant;

use fmu_core::driver::Driver;
use fmu_core::knee_exo4bar::KneeExo4Bar;
use fmu_core::model::Model;
use fmu_core::ode::Integrator;
use fmu_core::passive_exo5::PassiveExo5;
use fmu_core::sim::Simulation;

/// The communication step in s.
const H: f64 = 1e-3;

fn vr(info: &fmu_core::sim::ModelInfo, name: &str) -> usize {
    info.by_name(name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .vr as usize
}

/// What one run gives.
#[derive(Default, Clone)]
pub struct Out {
    /// The measured angles at every communication point.
    pub traj: Vec<Vec<f64>>,
    /// Wall time of the stepping loop in s.
    pub wall: f64,
    pub steps: u64,
    pub rejected: u64,
    pub rhs: u64,
    pub jac: u64,
    pub fact: u64,
    pub newton: u64,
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

/// KneeExo4Bar's loop with solver `code`; the trajectory is knee_angle.
pub fn knee(code: f64, tol: f64) -> Result<Out, String> {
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

/// PassiveExo5's loop with solver `code`; the trajectory is the 5 angles φ.
pub fn passive(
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

/// The largest absolute difference between two trajectories.
pub fn max_error(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(r, s)| r.iter().zip(s).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max)
}
