//! KneeExo4Bar's seed closed loop on fmu-core's `Driver` (the engine behind fmi2DoStep), in
//! process: `exo_examples::knee_pi`'s two PI loops around the static torques over 1.5 s, with
//! spring_fraction and contra_extension as its master sets them, 1 ms communication steps,
//! inputs held over each step, rtol = solver_atol = tol. The driver, not the FMU, so that a test
//! can read the implicit stepper's counters.

use exo_examples::knee_pi;
use fmu_core::driver::Driver;
use fmu_core::knee_exo4bar::KneeExo4Bar;
use fmu_core::model::Model;
use fmu_core::ode::Integrator;
use fmu_core::sim::Simulation;

fn vr(info: &fmu_core::sim::ModelInfo, name: &str) -> usize {
    info.by_name(name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .vr as usize
}

/// What one run gives.
pub struct Out {
    /// knee_angle at every communication point.
    pub traj: Vec<f64>,
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Right-hand-side evaluations.
    pub rhs: u64,
    /// Jacobians (the implicit stepper's; 0 for the explicit ones).
    pub jac: u64,
}

/// The loop with the `solver` parameter `code` at tolerance `tol`.
pub fn knee(code: f64, tol: f64) -> Result<Out, String> {
    let info = KneeExo4Bar::info();
    let mut v = info.start_values();
    v[vr(&info, "spring_fraction")] = knee_pi::SPRING_WITH;
    v[vr(&info, "contra_extension")] = knee_pi::CONTRA_EXTENSION;
    let s = KneeExo4Bar::LAYOUT.solver;
    v[s.solver] = code;
    v[s.atol] = tol;
    let mut d = Driver::<KneeExo4Bar, 18, 2>::new();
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
    let h = knee_pi::H;
    let mut traj = Vec::with_capacity(n + 1);
    for k in 0..=n {
        traj.push(v[ka]);
        if k == n {
            break;
        }
        let t = k as f64 * h;
        let (tc, ts) = ctl.torques(knee_pi::desired_crank_velocity(t), v[wc], v[wt], h);
        v[inputs[0]] = tc;
        v[inputs[1]] = ts;
        d.do_step(&mut v, t + h, &[])
            .map_err(|e| format!("do_step at t = {t}: {e}"))?;
    }
    let st = d.stats();
    let jac = match d.integrator() {
        Some(Integrator::Implicit(i)) => i.counts().jacobians,
        _ => 0,
    };
    Ok(Out {
        traj,
        steps: st.accepted,
        rejected: st.rejected,
        rhs: st.rhs_evals,
        jac,
    })
}

/// The largest absolute difference between two trajectories.
pub fn max_error(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
