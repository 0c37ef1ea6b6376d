//! `diffsol_peer`: the benchmark's closed loops of PassiveExo5 and KneeExo4Bar, run in-process
//! (no FMI) with the diffsol crate's solvers and with fmu-core's own steppers, on the same
//! harness: the same right-hand side (`Model::rhs`), the same controller, the same 1 ms
//! communication grid with the inputs held over each step, the same error measure. Prints one
//! JSON line per (solver, tolerance); bench/peers/diffsol/README.md describes the fields.
//!
//! Ours: fmu-core's [`Driver`] through [`Simulation`], the engine the FMU's fmi2DoStep calls,
//! with the FMU's `solver` codes (auto, DOPRI5, BS32, RKN32, KN32).
//!
//! diffsol: one problem whose right-hand side closure calls the model with the inputs held in a
//! cell. At every communication point the loop sets the new inputs, then writes
//! dy = f(t, y, u_new) into the solver's state through `state_mut()` (a continuation: the RK
//! methods keep their step size and take that as their first stage; BDF, told that its state
//! changed, restarts at order 1 with its last step size), sets the stop time t_{k+1} and steps
//! until it is reached. `bdf_cont` instead only changes the inputs and lets BDF carry its
//! history across the input jump. The implicit methods get the Jacobian of the right-hand side
//! by forward differences (one evaluation per state plus one at the point), computed when
//! diffsol asks for a Jacobian-vector product at a new (t, x, u) and reused for the columns at
//! the same point.

use std::cell::{Cell, RefCell};
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use diffsol::{
    NalgebraLU, NalgebraMat, OdeBuilder, OdeEquations, OdeSolverMethod, OdeSolverStopReason,
    Vector, VectorCommon,
};
use fmu_core::driver::Driver;
use fmu_core::knee_exo4bar::KneeExo4Bar;
use fmu_core::model::Model;
use fmu_core::passive_exo5::PassiveExo5;
use fmu_core::sim::Simulation;
use nalgebra::{SMatrix, SVector};

/// Communication step in s (both scenarios).
const H: f64 = 1e-3;
/// The reference: our Dormand-Prince 5(4) at rtol = atol = REF_TOL on the same harness.
const REF_TOL: f64 = 1e-12;

#[derive(Parser)]
#[command(about = "diffsol's solvers against fmu-core's steppers on one in-process closed loop")]
struct Cli {
    /// passive (PassiveExo5, 0.36 s PI + feed-forward phase) or knee (KneeExo4Bar, 1.5 s two PI
    /// loops).
    #[arg(long)]
    model: String,
    /// Comma-separated solvers. Ours: auto, dopri5, bs32, rkn32, kn32. diffsol: tsit45,
    /// tr_bdf2, esdirk34, bdf, bdf_cont.
    #[arg(
        long,
        default_value = "auto,dopri5,bs32,kn32,rkn32,ours_tr_bdf2,tsit45,tr_bdf2,esdirk34,bdf"
    )]
    solvers: String,
    /// Comma-separated tolerances (rtol = atol).
    #[arg(long, default_value = "1e-3,1e-4,1e-5,1e-6,1e-7,1e-8,1e-9")]
    tols: String,
    /// Timed repetitions per setting (after one untimed run that also gives the error).
    #[arg(long, default_value_t = 10)]
    reps: usize,
    /// The feed-forward table of PassiveExo5 (default: examples/data/passive_exo5_feedforward.csv).
    #[arg(long)]
    feedforward: Option<std::path::PathBuf>,
    /// Instead of the ladder: run this FMU (the model's, FMI 2.0) through fmu_import with the
    /// same loop at its defaults (solver auto, tolerance 1e-6, default solver_atol), compare
    /// with ours in the harness at the same setting, print one JSON line.
    #[arg(long)]
    check_fmu: Option<std::path::PathBuf>,
}

/// One closed loop: the model, its start, its controller and what the error is measured on.
trait Scenario<M: Model<NX, NU>, const NX: usize, const NU: usize> {
    /// Number of communication steps.
    fn steps(&self) -> usize;
    /// The value array after the FMU's initialization with solver `code` at relative tolerance
    /// `tol` and solver_atol `atol` (None: the FMU's default), and the driver so initialized.
    fn initialized(&self, code: f64, tol: f64, atol: Option<f64>) -> (Vec<f64>, Driver<M, NX, NU>);
    /// Whether the controller or the error measure read calculated outputs (then both sides
    /// compute them at every communication point).
    fn needs_outputs(&self) -> bool;
    /// A fresh controller: given step k, the state and the value array (outputs up to date when
    /// `needs_outputs`), the inputs over [t_k, t_k + h].
    fn controller(
        &self,
        values0: &[f64],
    ) -> Box<dyn FnMut(usize, &SVector<f64, NX>, &[f64]) -> [f64; NU] + '_>;
    /// The angles compared with the reference at every communication point.
    fn measured(&self, x: &SVector<f64, NX>, values: &[f64]) -> Vec<f64>;
    /// The measured angles of the same loop through the FMU at solver auto, tolerance 1e-6.
    fn through_fmu(&self, fmu: &fmu_import::Fmu) -> Result<Vec<Vec<f64>>, String>;
}

fn vr(info: &fmu_core::sim::ModelInfo, name: &str) -> usize {
    info.by_name(name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .vr as usize
}

/// The driver initialized from `values` the way fmi2SetupExperiment(tol) + initialization
/// does it.
fn init_driver<M: Model<NX, NU>, const NX: usize, const NU: usize>(
    values: &mut [f64],
    code: f64,
    tol: f64,
    atol: Option<f64>,
) -> Driver<M, NX, NU> {
    let s = M::LAYOUT.solver;
    values[s.solver] = code;
    if let Some(a) = atol {
        values[s.atol] = a;
    }
    let mut d = Driver::<M, NX, NU>::new();
    d.initialize(values, 0.0, Some(tol))
        .unwrap_or_else(|e| panic!("initialize: {e}"));
    d
}

struct Passive {
    ff: Vec<exo_examples::passive_pi::FeedForward>,
    phi: [usize; 5],
    dphi: [usize; 5],
}

impl Scenario<PassiveExo5, { fmu_core::passive_exo5::NX }, 10> for Passive {
    fn steps(&self) -> usize {
        360
    }
    fn initialized(
        &self,
        code: f64,
        tol: f64,
        atol: Option<f64>,
    ) -> (Vec<f64>, Driver<PassiveExo5, { fmu_core::passive_exo5::NX }, 10>) {
        let info = PassiveExo5::info();
        let mut v = info.start_values();
        let r0 = &self.ff[0];
        for i in 0..5 {
            v[self.phi[i]] = r0.phi_ref[i];
            v[self.dphi[i]] = r0.dphi_ref[i];
            v[vr(&info, &format!("xi[{}]", i + 1))] = r0.xi_eq[i];
        }
        v[vr(&info, "init_equilibrium")] = 1.0;
        let d = init_driver(&mut v, code, tol, atol);
        (v, d)
    }
    fn needs_outputs(&self) -> bool {
        false
    }
    fn controller(
        &self,
        _v0: &[f64],
    ) -> Box<dyn FnMut(usize, &SVector<f64, { fmu_core::passive_exo5::NX }>, &[f64]) -> [f64; 10] + '_> {
        // The operations of bench_master's loop (and of passive_pi::Controller). φ and φ̇ are
        // the states 0..5 and 10..15 (q = (φ, ξ), q̇ = (φ̇, ξ̇)).
        let mut integral = [0.0; 5];
        Box::new(move |k, x, _v| {
            let row = &self.ff[k.min(self.ff.len() - 1)];
            let mut u = [0.0; 10];
            for i in 0..5 {
                let e = row.dphi_ref[i] - x[10 + i];
                integral[i] += e * H;
                u[i] = row.tau_ff[i]
                    + exo_examples::passive_pi::KP[i] * e
                    + exo_examples::passive_pi::KI[i] * integral[i];
            }
            u
        })
    }
    fn measured(&self, x: &SVector<f64, { fmu_core::passive_exo5::NX }>, _v: &[f64]) -> Vec<f64> {
        (0..5).map(|i| x[i]).collect()
    }
    fn through_fmu(&self, fmu: &fmu_import::Fmu) -> Result<Vec<Vec<f64>>, String> {
        // bench_master's loop (examples/examples/bench_master.rs) at its defaults.
        let inst = fmu.instantiate("check").map_err(|e| e.to_string())?;
        let c = |r: Result<(), fmu_import::CallError>| r.map_err(|e| e.to_string());
        let v = |p: &str| {
            (1..=5)
                .map(|i| fmu.vr(&format!("{p}[{i}]")))
                .collect::<Vec<u32>>()
        };
        let (phi, dphi, xi, tau) = (v("phi"), v("dphi"), v("xi"), v("tau"));
        let n = self.steps();
        c(inst.setup_experiment(Some(1e-6), 0.0, Some(n as f64 * H)))?;
        let r0 = &self.ff[0];
        c(inst.set_real(&phi, &r0.phi_ref))?;
        c(inst.set_real(&dphi, &r0.dphi_ref))?;
        c(inst.set_real(&xi, &r0.xi_eq))?;
        c(inst.set_boolean(&[fmu.vr("init_equilibrium")], &[true]))?;
        c(inst.enter_initialization_mode())?;
        c(inst.exit_initialization_mode())?;
        let mut both = phi.clone();
        both.extend(&dphi);
        let mut y = [0.0; 10];
        let mut x = SVector::<f64, { fmu_core::passive_exo5::NX }>::zeros();
        let mut ctl = self.controller(&[]);
        let mut traj = Vec::with_capacity(n + 1);
        for k in 0..=n {
            c(inst.get_real(&both, &mut y))?;
            traj.push(y[..5].to_vec());
            if k == n {
                break;
            }
            for i in 0..5 {
                x[10 + i] = y[5 + i];
            }
            let u = ctl(k, &x, &[]);
            c(inst.set_real(&tau, &u[..5]))?;
            c(inst.do_step(k as f64 * H, H))?;
        }
        c(inst.terminate())?;
        Ok(traj)
    }
}

struct Knee {
    knee_angle: usize,
    w_crank: usize,
    w_torso: usize,
    tau_crank_static: usize,
    tau_stab_static: usize,
}

impl Scenario<KneeExo4Bar, { fmu_core::knee_exo4bar::NX }, { fmu_core::knee_exo4bar::NU }>
    for Knee
{
    fn steps(&self) -> usize {
        exo_examples::knee_pi::N_STEPS
    }
    fn initialized(
        &self,
        code: f64,
        tol: f64,
        atol: Option<f64>,
    ) -> (
        Vec<f64>,
        Driver<KneeExo4Bar, { fmu_core::knee_exo4bar::NX }, { fmu_core::knee_exo4bar::NU }>,
    ) {
        let info = KneeExo4Bar::info();
        let mut v = info.start_values();
        v[vr(&info, "spring_fraction")] = exo_examples::knee_pi::SPRING_WITH;
        v[vr(&info, "contra_extension")] = exo_examples::knee_pi::CONTRA_EXTENSION;
        let d = init_driver(&mut v, code, tol, atol);
        (v, d)
    }
    fn needs_outputs(&self) -> bool {
        true
    }
    fn controller(
        &self,
        v0: &[f64],
    ) -> Box<dyn FnMut(usize, &SVector<f64, { fmu_core::knee_exo4bar::NX }>, &[f64]) -> [f64; 2] + '_>
    {
        let mut ctl = exo_examples::knee_pi::Controller::new(
            v0[self.tau_crank_static],
            v0[self.tau_stab_static],
            true,
        );
        Box::new(move |k, _x, v| {
            let t = k as f64 * H;
            let w_ref = exo_examples::knee_pi::desired_crank_velocity(t);
            let (tc, ts) = ctl.torques(w_ref, v[self.w_crank], v[self.w_torso], H);
            [tc, ts]
        })
    }
    fn measured(&self, _x: &SVector<f64, { fmu_core::knee_exo4bar::NX }>, v: &[f64]) -> Vec<f64> {
        vec![v[self.knee_angle]]
    }
    fn through_fmu(&self, fmu: &fmu_import::Fmu) -> Result<Vec<Vec<f64>>, String> {
        // The example master itself (knee_pi::run: tolerance 1e-6, solver auto).
        let r = exo_examples::knee_pi::run(fmu, exo_examples::knee_pi::SPRING_WITH, true)?;
        Ok(r.col("knee_angle").into_iter().map(|a| vec![a]).collect())
    }
}

/// What one run gives.
#[derive(Default, Clone)]
struct RunOut {
    /// The measured angles at every communication point.
    traj: Vec<Vec<f64>>,
    /// Wall time of the stepping loop in s.
    wall: f64,
    rhs_evals: u64,
    rhs_evals_jacobian: u64,
    steps: u64,
    rejected: u64,
    jacobians: u64,
    factorizations: u64,
    newton_iterations: u64,
}

#[derive(Clone, Copy, PartialEq, Debug)]
enum Solver {
    Ours(f64, &'static str),
    Tsit45,
    TrBdf2,
    Esdirk34,
    Bdf { reinit: bool },
}

impl Solver {
    fn parse(s: &str) -> Option<Solver> {
        Some(match s {
            "auto" => Solver::Ours(0.0, "auto"),
            "dopri5" => Solver::Ours(1.0, "dopri5"),
            "bs32" => Solver::Ours(2.0, "bs32"),
            "rkn32" => Solver::Ours(4.0, "rkn32"),
            "kn32" => Solver::Ours(5.0, "kn32"),
            "ours_tr_bdf2" => Solver::Ours(6.0, "ours_tr_bdf2"),
            "tsit45" => Solver::Tsit45,
            "tr_bdf2" => Solver::TrBdf2,
            "esdirk34" => Solver::Esdirk34,
            "bdf" => Solver::Bdf { reinit: true },
            "bdf_cont" => Solver::Bdf { reinit: false },
            _ => return None,
        })
    }
    fn name(&self) -> &'static str {
        match self {
            Solver::Ours(_, n) => n,
            Solver::Tsit45 => "tsit45",
            Solver::TrBdf2 => "tr_bdf2",
            Solver::Esdirk34 => "esdirk34",
            Solver::Bdf { reinit: true } => "bdf",
            Solver::Bdf { reinit: false } => "bdf_cont",
        }
    }
    fn family(&self) -> &'static str {
        match self {
            Solver::Ours(..) => "fmu-core",
            _ => "diffsol",
        }
    }
}

/// Ours: the FMU's driver stepped to each communication point with the inputs held.
fn run_ours<S, M, const NX: usize, const NU: usize>(
    sc: &S,
    code: f64,
    tol: f64,
    atol: Option<f64>,
) -> Result<RunOut, String>
where
    S: Scenario<M, NX, NU>,
    M: Model<NX, NU>,
{
    let (mut v, mut d) = sc.initialized(code, tol, atol);
    let v0 = v.clone();
    let mut ctl = sc.controller(&v0);
    let n = sc.steps();
    let layout = M::LAYOUT;
    let mut traj = Vec::with_capacity(n + 1);
    let t0 = Instant::now();
    for k in 0..=n {
        let x = layout.states.read::<NX>(&v);
        traj.push(sc.measured(&x, &v));
        if k == n {
            break;
        }
        let u = ctl(k, &x, &v);
        for i in 0..NU {
            v[layout.inputs[i]] = u[i];
        }
        // t_k + h, the end the FMU computes from fmi2DoStep(t_k, h).
        d.do_step(&mut v, k as f64 * H + H, &[])
            .map_err(|e| format!("do_step at t = {}: {e}", k as f64 * H))?;
    }
    let wall = t0.elapsed().as_secs_f64();
    let st = d.stats();
    Ok(RunOut {
        traj,
        wall,
        rhs_evals: st.rhs_evals,
        steps: st.accepted,
        rejected: st.rejected,
        ..Default::default()
    })
}

/// diffsol: the same loop, the model's right-hand side behind diffsol's closure interface.
fn run_diffsol<S, M, const NX: usize, const NU: usize>(
    sc: &S,
    solver: Solver,
    tol: f64,
) -> Result<RunOut, String>
where
    S: Scenario<M, NX, NU>,
    M: Model<NX, NU>,
{
    // The start exactly as ours has it (the driver's initialization; its solver is not used).
    let (v0, d) = sc.initialized(1.0, tol, Some(tol));
    let model = d.model().clone();
    let layout = M::LAYOUT;
    let x0 = layout.states.read::<NX>(&v0);

    let u = Cell::new([0.0; NU]);
    let cache = RefCell::new(M::Cache::default());
    let n_rhs = Cell::new(0u64);
    let n_rhs_jac = Cell::new(0u64);
    let n_jac = Cell::new(0u64);
    let failure: RefCell<Option<String>> = RefCell::new(None);
    let eval = |x: &SVector<f64, NX>, t: f64, dx: &mut SVector<f64, NX>| {
        if let Err(e) = model.rhs(&mut cache.borrow_mut(), t, x, &u.get(), dx) {
            // diffsol's closures cannot fail: a non-physical state gives NaN, which fails the
            // step's error test; the error is kept for the report if the run fails.
            failure
                .borrow_mut()
                .get_or_insert(format!("{e} at t = {t}"));
            dx.fill(f64::NAN);
        }
        // The model's quadratures (the effort integrals), which our steppers leave out of their
        // error control, are held at 0 here, so they add nothing to diffsol's error norm either
        // (see `controlled` below for its mean).
        for k in NX - M::QUADRATURES..NX {
            dx[k] = 0.0;
        }
    };
    let rhs = |x: &[f64], _p: &[f64], t: f64, y: &mut [f64]| {
        n_rhs.set(n_rhs.get() + 1);
        let xv = SVector::<f64, NX>::from_column_slice(x);
        let mut dx = SVector::<f64, NX>::zeros();
        eval(&xv, t, &mut dx);
        y.copy_from_slice(dx.as_slice());
    };
    // Forward-difference Jacobian, one per (t, x, u) diffsol asks at.
    type Jac<const NX: usize, const NU: usize> =
        (f64, SVector<f64, NX>, [f64; NU], SMatrix<f64, NX, NX>);
    let jac: RefCell<Option<Box<Jac<NX, NU>>>> = RefCell::new(None);
    let jac_mul = |x: &[f64], _p: &[f64], t: f64, v: &[f64], y: &mut [f64]| {
        let xv = SVector::<f64, NX>::from_column_slice(x);
        let mut slot = jac.borrow_mut();
        let hit = matches!(&*slot, Some(j) if j.0 == t && j.1 == xv && j.2 == u.get());
        if !hit {
            n_jac.set(n_jac.get() + 1);
            n_rhs_jac.set(n_rhs_jac.get() + NX as u64 + 1);
            let mut f0 = SVector::<f64, NX>::zeros();
            eval(&xv, t, &mut f0);
            let mut m = SMatrix::<f64, NX, NX>::zeros();
            let mut xp = xv;
            let mut fp = SVector::<f64, NX>::zeros();
            for j in 0..NX {
                let e = f64::EPSILON.sqrt() * xv[j].abs().max(1.0);
                xp[j] = xv[j] + e;
                let e = xp[j] - xv[j];
                eval(&xp, t, &mut fp);
                m.set_column(j, &((fp - f0) / e));
                xp[j] = xv[j];
            }
            *slot = Some(Box::new((t, xv, u.get(), m)));
        }
        let m = &slot.as_ref().unwrap().3;
        let r = m * SVector::<f64, NX>::from_column_slice(v);
        y.copy_from_slice(r.as_slice());
    };
    // diffsol's RMS norm averages over all NX states, ours over the NX − Q controlled ones: with
    // the Q quadratures at 0 its norm is sqrt((NX − Q)/NX) times ours, so its tolerances are
    // scaled by that factor and both accept the same errors in the controlled states.
    let controlled = ((NX - M::QUADRATURES) as f64 / NX as f64).sqrt();
    let mut problem = OdeBuilder::<NalgebraMat<f64>>::new()
        .t0(0.0)
        .rtol(tol * controlled)
        .atol([tol * controlled])
        .rhs_implicit(rhs, jac_mul)
        .init(move |_p, _t, y| y.copy_from_slice(x0.as_slice()), NX)
        .build()
        .map_err(|e| format!("build: {e}"))?;
    // diffsol's default budget is 5000 steps over the solver's life (the knee's loop takes more
    // at every tolerance); ours is 100,000 per communication step: effectively no limit on both.
    problem.ode_options.max_number_timesteps = usize::MAX;

    let mut out = match solver {
        Solver::Tsit45 => drive(
            sc,
            &model,
            &cache,
            &u,
            &eval,
            &n_rhs,
            problem.tsit45().map_err(|e| e.to_string())?,
            &v0,
            true,
        )?,
        Solver::TrBdf2 => drive(
            sc,
            &model,
            &cache,
            &u,
            &eval,
            &n_rhs,
            problem
                .tr_bdf2::<NalgebraLU<f64>>()
                .map_err(|e| e.to_string())?,
            &v0,
            true,
        )?,
        Solver::Esdirk34 => drive(
            sc,
            &model,
            &cache,
            &u,
            &eval,
            &n_rhs,
            problem
                .esdirk34::<NalgebraLU<f64>>()
                .map_err(|e| e.to_string())?,
            &v0,
            true,
        )?,
        Solver::Bdf { reinit } => drive(
            sc,
            &model,
            &cache,
            &u,
            &eval,
            &n_rhs,
            problem
                .bdf::<NalgebraLU<f64>>()
                .map_err(|e| e.to_string())?,
            &v0,
            reinit,
        )?,
        Solver::Ours(..) => unreachable!(),
    }
    .map_err(|e| match failure.borrow().as_ref() {
        Some(f) => format!("{e} (model: {f})"),
        None => e,
    })?;
    out.rhs_evals_jacobian = n_rhs_jac.get();
    out.rhs_evals = n_rhs.get() + n_rhs_jac.get();
    out.jacobians = n_jac.get();
    Ok(out)
}

/// The closed loop on a diffsol solver (see the module comment for what happens at each
/// communication point). The outer Result is a setup error, the inner one a failed run.
#[allow(clippy::too_many_arguments)]
fn drive<'a, S, M, Eqn, Sol, const NX: usize, const NU: usize>(
    sc: &S,
    model: &M,
    cache: &RefCell<M::Cache>,
    u: &Cell<[f64; NU]>,
    eval: &dyn Fn(&SVector<f64, NX>, f64, &mut SVector<f64, NX>),
    n_rhs: &Cell<u64>,
    mut solver: Sol,
    v0: &[f64],
    refresh: bool,
) -> Result<Result<RunOut, String>, String>
where
    S: Scenario<M, NX, NU>,
    M: Model<NX, NU>,
    Eqn: OdeEquations<T = f64, V = diffsol::NalgebraVec<f64>> + 'a,
    Sol: OdeSolverMethod<'a, Eqn>,
{
    let layout = M::LAYOUT;
    let mut v = v0.to_vec();
    let mut ctl = sc.controller(v0);
    let n = sc.steps();
    let mut traj = Vec::with_capacity(n + 1);
    let t0 = Instant::now();
    for k in 0..=n {
        let t = k as f64 * H;
        let x = SVector::<f64, NX>::from_column_slice(solver.state().y.inner().as_slice());
        if k > 0 && sc.needs_outputs() {
            layout.states.write(&mut v, &x);
            if let Err(e) = model.outputs(&mut cache.borrow_mut(), t, &x, &u.get(), &mut v) {
                return Ok(Err(format!("outputs at t = {t}: {e}")));
            }
        }
        traj.push(sc.measured(&x, &v));
        if k == n {
            break;
        }
        u.set(ctl(k, &x, &v));
        if refresh {
            // The new inputs: dy = f(t, y, u_new) into the state (one evaluation, as our
            // driver's fresh first stage), and the solver told that its state changed.
            let st = solver.state_mut();
            let mut dx = SVector::<f64, NX>::zeros();
            n_rhs.set(n_rhs.get() + 1);
            eval(&x, t, &mut dx);
            st.dy
                .inner_mut()
                .as_mut_slice()
                .copy_from_slice(dx.as_slice());
        }
        // t_k + h, the end the FMU computes from fmi2DoStep(t_k, h).
        let t_next = k as f64 * H + H;
        if let Err(e) = solver.set_stop_time(t_next) {
            return Ok(Err(format!("set_stop_time({t_next}): {e}")));
        }
        loop {
            match solver.step() {
                Ok(OdeSolverStopReason::TstopReached) => break,
                Ok(OdeSolverStopReason::InternalTimestep) => {}
                Ok(OdeSolverStopReason::RootFound(..)) => unreachable!("no root function"),
                Err(e) => return Ok(Err(format!("step at t = {}: {e}", solver.state().t))),
            }
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let st = solver.get_statistics();
    Ok(Ok(RunOut {
        traj,
        wall,
        steps: st.number_of_steps as u64,
        rejected: st.number_of_error_test_failures as u64,
        factorizations: st.number_of_linear_solver_setups as u64,
        newton_iterations: st.number_of_nonlinear_solver_iterations as u64,
        ..Default::default()
    }))
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn max_error(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(r, s)| r.iter().zip(s).map(|(x, y)| (x - y).abs()))
        .fold(0.0, |m, e| if e.is_nan() { f64::NAN } else { m.max(e) })
}

fn run_one<S, M, const NX: usize, const NU: usize>(
    sc: &S,
    solver: Solver,
    tol: f64,
) -> Result<RunOut, String>
where
    S: Scenario<M, NX, NU>,
    M: Model<NX, NU>,
{
    match solver {
        Solver::Ours(code, _) => run_ours(sc, code, tol, Some(tol)),
        s => run_diffsol(sc, s, tol),
    }
}

/// Ours in the harness against the FMU through fmu_import, both at solver auto, tolerance 1e-6
/// and the FMU's default solver_atol.
fn check_fmu<S, M, const NX: usize, const NU: usize>(
    sc: &S,
    model: &str,
    path: &std::path::Path,
) -> Result<(), String>
where
    S: Scenario<M, NX, NU>,
    M: Model<NX, NU>,
{
    let fmu = fmu_import::Fmu::load(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let via_fmu = sc.through_fmu(&fmu)?;
    let harness = run_ours(sc, 0.0, 1e-6, None)?.traj;
    let d = max_error(&harness, &via_fmu);
    println!(
        "{{\"model\":\"{model}\",\"check\":\"fmu-core driver in the harness vs the FMU through fmu_import\",\"fmu\":{:?},\"solver\":\"auto\",\"rtol\":1e-6,\"atol\":\"FMU default\",\"points\":{},\"max_abs_difference\":{d:e}}}",
        path.display().to_string(),
        via_fmu.len()
    );
    Ok(())
}

fn bench<S, M, const NX: usize, const NU: usize>(
    sc: &S,
    model: &str,
    measure: &str,
    solvers: &[Solver],
    tols: &[f64],
    reps: usize,
) where
    S: Scenario<M, NX, NU>,
    M: Model<NX, NU>,
{
    let reference = run_ours(sc, 1.0, REF_TOL, Some(REF_TOL))
        .expect("reference run")
        .traj;
    // One untimed run per setting (error and counters), then `reps` rounds that time every
    // setting that ran once each, in turn: the load of a shared machine falls on all settings
    // alike rather than on whichever ran while another process was busy.
    let settings: Vec<(Solver, f64)> = solvers
        .iter()
        .flat_map(|&s| tols.iter().map(move |&t| (s, t)))
        .collect();
    let mut first: Vec<Result<RunOut, String>> =
        settings.iter().map(|&(s, t)| run_one(sc, s, t)).collect();
    let mut walls: Vec<Vec<f64>> = vec![Vec::with_capacity(reps); settings.len()];
    for _ in 0..reps {
        for (i, &(s, t)) in settings.iter().enumerate() {
            if first[i].is_err() {
                continue;
            }
            match run_one(sc, s, t) {
                Ok(r) => walls[i].push(r.wall),
                Err(e) => first[i] = Err(format!("a timed repetition failed: {e}")),
            }
        }
    }
    for (i, &(solver, tol)) in settings.iter().enumerate() {
        let mut line = format!(
            "{{\"model\":\"{model}\",\"family\":\"{}\",\"solver\":\"{}\",\"rtol\":{tol:e},\"atol\":{tol:e},\"error_measure\":\"{measure}\",\"reference\":\"fmu-core dopri5 rtol=atol={REF_TOL:e}\"",
            solver.family(),
            solver.name()
        );
        match &first[i] {
            Err(e) => line += &format!(",\"ok\":false,\"error\":{:?}}}", e),
            Ok(f) => {
                let err = max_error(&f.traj, &reference);
                let w = &mut walls[i];
                let min = w.iter().copied().fold(f64::INFINITY, f64::min);
                let med = median(w);
                line += &format!(
                    ",\"ok\":true,\"max_angle_error\":{err:e},\"wall_median_s\":{med:e},\"wall_min_s\":{min:e},\"reps\":{reps},\"rhs_evals\":{},\"rhs_evals_jacobian\":{},\"steps\":{},\"rejected\":{},\"jacobians\":{},\"factorizations\":{},\"newton_iterations\":{}}}",
                    f.rhs_evals,
                    f.rhs_evals_jacobian,
                    f.steps,
                    f.rejected,
                    f.jacobians,
                    f.factorizations,
                    f.newton_iterations
                );
            }
        }
        println!("{line}");
    }
}

fn report(r: Result<(), String>) -> ExitCode {
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let mut solvers = Vec::new();
    for s in cli.solvers.split(',').filter(|s| !s.is_empty()) {
        match Solver::parse(s.trim()) {
            Some(x) => solvers.push(x),
            None => {
                eprintln!("unknown solver {s}");
                return ExitCode::FAILURE;
            }
        }
    }
    let tols: Result<Vec<f64>, _> = cli
        .tols
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect();
    let Ok(tols) = tols else {
        eprintln!("--tols: comma-separated numbers");
        return ExitCode::FAILURE;
    };
    match cli.model.as_str() {
        "passive" => {
            let path = cli.feedforward.unwrap_or_else(|| {
                std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("../../../examples/data/passive_exo5_feedforward.csv")
            });
            let ff = match exo_examples::passive_pi::read_feedforward(&path) {
                Ok(f) => f,
                Err(e) => {
                    eprintln!("{e}");
                    return ExitCode::FAILURE;
                }
            };
            let info = PassiveExo5::info();
            let sc = Passive {
                ff,
                phi: std::array::from_fn(|i| vr(&info, &format!("phi[{}]", i + 1))),
                dphi: std::array::from_fn(|i| vr(&info, &format!("dphi[{}]", i + 1))),
            };
            if let Some(p) = &cli.check_fmu {
                return report(check_fmu(&sc, "PassiveExo5", p));
            }
            bench(
                &sc,
                "PassiveExo5",
                "max |phi error| over 5 angles x 361 points (rad)",
                &solvers,
                &tols,
                cli.reps,
            );
        }
        "knee" => {
            let info = KneeExo4Bar::info();
            let sc = Knee {
                knee_angle: vr(&info, "knee_angle"),
                w_crank: vr(&info, "w_crank"),
                w_torso: vr(&info, "w_torso"),
                tau_crank_static: vr(&info, "tau_crank_static"),
                tau_stab_static: vr(&info, "tau_stab_static"),
            };
            if let Some(p) = &cli.check_fmu {
                return report(check_fmu(&sc, "KneeExo4Bar", p));
            }
            bench(
                &sc,
                "KneeExo4Bar",
                "max |knee_angle error| over 1501 points (rad)",
                &solvers,
                &tols,
                cli.reps,
            );
        }
        m => {
            eprintln!("--model passive|knee, not {m}");
            return ExitCode::FAILURE;
        }
    }
    ExitCode::SUCCESS
}
