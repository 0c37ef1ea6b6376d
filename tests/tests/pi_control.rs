//! The Rust master of the co-simulation: the reference PI + feed-forward controller steps the
//! packaged PassiveExo5.fmu through libloading and tracks the reference motion; with the
//! controller off the error grows, so the tracking test cannot pass by accident.

use std::path::Path;

use exo_examples::passive_pi::{feedforward_of, read_feedforward, Controller, FeedForward};
use exo_examples::spring_design::Design;
use exo_tests::built_fmu;
use fmu_import::Fmu;

struct Run {
    phi: Vec<[f64; 5]>,
    tau: Vec<[f64; 5]>,
    energy_balance: Vec<f64>,
    energy_scale: f64,
    /// The FMU's effort outputs at the end: W_human_pos, W_human_neg, J_tau2, W_in.
    effort: [f64; 4],
}

impl Run {
    /// J_tau2 = ∫ Σ τ² dt of the applied torques (N²·m²·s): each is held over its 1 ms step, so
    /// the sum over the steps is the integral exactly.
    fn j_tau2(&self) -> f64 {
        self.tau
            .iter()
            .map(|t| t.iter().map(|x| x * x).sum::<f64>() * 1e-3)
            .sum()
    }
}

fn feedforward() -> Vec<FeedForward> {
    read_feedforward(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../examples/data/passive_exo5_feedforward.csv"),
    )
    .unwrap()
}

fn run(controller_on: bool) -> Run {
    run_with(controller_on, Some(1e-6), None)
}

/// The phase with the tolerance `tolerance` given to fmi2SetupExperiment (None: none given) and
/// the `solver` parameter `solver` (None: the FMU's default, auto); every other setting the FMU's
/// default.
fn run_with(controller_on: bool, tolerance: Option<f64>, solver: Option<i32>) -> Run {
    run_springs(controller_on, tolerance, solver, None, &feedforward())
}

/// [`run_with`] with the hinge springs `springs` (None: the FMU's defaults) set before
/// initialization, and the feed-forward `ff`.
fn run_springs(
    controller_on: bool,
    tolerance: Option<f64>,
    solver: Option<i32>,
    springs: Option<&Design>,
    ff: &[FeedForward],
) -> Run {
    let fmu = Fmu::load(&built_fmu("PassiveExo5")).unwrap();
    let i = fmu.instantiate("pi").unwrap();
    let vrs = |p: &str| {
        (1..=5)
            .map(|k| fmu.vr(&format!("{p}[{k}]")))
            .collect::<Vec<u32>>()
    };
    i.setup_experiment(tolerance, 0.0, Some(0.36)).unwrap();
    if let Some(code) = solver {
        i.set_integer(&[fmu.vr("solver")], &[code]).unwrap();
    }
    if let Some(d) = springs {
        i.set_real(&vrs("c_hinge"), &d.c_hinge).unwrap();
        i.set_real(&vrs("phi_rest"), &d.phi_rest).unwrap();
    }
    i.set_real(&vrs("phi"), &ff[0].phi_ref).unwrap();
    i.set_real(&vrs("dphi"), &ff[0].dphi_ref).unwrap();
    i.set_real(&vrs("xi"), &ff[0].xi_eq).unwrap();
    i.set_boolean(&[fmu.vr("init_equilibrium")], &[true])
        .unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    let (phi_v, dphi_v, tau_v) = (vrs("phi"), vrs("dphi"), vrs("tau"));
    let e_v = [
        fmu.vr("E_total"),
        fmu.vr("W_in"),
        fmu.vr("W_diss"),
        fmu.vr("E_kin"),
    ];
    let mut ctl = Controller::default();
    let mut out = Run {
        phi: vec![],
        tau: vec![],
        energy_balance: vec![],
        energy_scale: 0.0,
        effort: [0.0; 4],
    };
    let mut e0 = None;
    for k in 0..=360 {
        let mut phi = [0.0; 5];
        let mut dphi = [0.0; 5];
        let mut e = [0.0; 4];
        i.get_real(&phi_v, &mut phi).unwrap();
        i.get_real(&dphi_v, &mut dphi).unwrap();
        i.get_real(&e_v, &mut e).unwrap();
        let e_start = *e0.get_or_insert(e[0]);
        out.energy_balance.push(e[0] - e_start - (e[1] - e[2]));
        out.energy_scale = out.energy_scale.max(e[0].abs()).max(e[1].abs()).max(e[3]);
        out.phi.push(phi);
        if k == 360 {
            let names = ["W_human_pos", "W_human_neg", "J_tau2", "W_in"];
            let v: Vec<u32> = names.iter().map(|n| fmu.vr(n)).collect();
            i.get_real(&v, &mut out.effort).unwrap();
            break;
        }
        let tau = if controller_on {
            ctl.torques(&ff[k], &dphi, 1e-3)
        } else {
            ff[0].tau_ff
        };
        out.tau.push(tau);
        i.set_real(&tau_v, &tau).unwrap();
        i.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
    out
}

fn errors_deg(r: &Run, ff: &[FeedForward]) -> ([f64; 5], [f64; 5]) {
    let mut rms = [0.0; 5];
    let mut max = [0.0f64; 5];
    for (phi, f) in r.phi.iter().zip(ff) {
        for j in 0..5 {
            let e = (phi[j] - f.phi_ref[j]).to_degrees();
            rms[j] += e * e;
            max[j] = max[j].max(e.abs());
        }
    }
    for v in rms.iter_mut() {
        *v = (*v / r.phi.len() as f64).sqrt();
    }
    (rms, max)
}

#[test]
fn the_rust_master_tracks_the_reference_motion() {
    let ff = feedforward();
    let r = run(true);
    let (rms, max) = errors_deg(&r, &ff);
    // The README: "both track the reference within 0.7° at every hinge". Observed max errors
    // (deg): 0.268, 0.215, 0.462, 0.618, 0.417; the integrator's share at tolerance 1e-6 is about
    // 1e-5 deg, so only a change of the model, the reference or the controller moves them.
    for j in 0..5 {
        assert!(
            rms[j] < 1.0 && max[j] < 0.7,
            "hinge {}: rms {} deg, max {} deg",
            j + 1,
            rms[j],
            max[j]
        );
    }
    // Torques stay finite and within the documented bound: 1.5 × the largest feed-forward
    // torque of the hinge plus 20 N·m.
    for j in 0..5 {
        let ff_max = ff.iter().map(|f| f.tau_ff[j].abs()).fold(0.0, f64::max);
        for t in &r.tau {
            assert!(
                t[j].is_finite() && t[j].abs() <= 1.5 * ff_max + 20.0,
                "hinge {}: {} N.m",
                j + 1,
                t[j]
            );
        }
    }
    // Energy balance of the closed loop: E_total(t) - E_total(0) = W_in - W_diss.
    let worst = r.energy_balance.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    assert!(
        worst < 1e-6 * r.energy_scale,
        "energy balance off by {worst} J (scale {} J)",
        r.energy_scale
    );
}

#[test]
fn at_the_default_settings_the_angle_error_stays_within_ten_times_the_tolerance() {
    // Only a tolerance (or none: solver_rtol's 1e-6) from fmi2SetupExperiment, solver auto, and
    // the absolute tolerance of each state rtol × its nominal. Against Dormand-Prince 5(4) at
    // 1e-12 (its own error is below 1e-11 rad), over the 361 communication points and 5 angles.
    let reference = run_with(true, Some(1e-12), Some(1));
    for tolerance in [
        None,
        Some(1e-3),
        Some(1e-4),
        Some(1e-5),
        Some(1e-6),
        Some(1e-7),
        Some(1e-8),
    ] {
        let r = run_with(true, tolerance, None);
        let err = r
            .phi
            .iter()
            .zip(&reference.phi)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
            .fold(0.0f64, f64::max);
        let rtol = tolerance.unwrap_or(1e-6);
        assert!(
            err <= 10.0 * rtol,
            "tolerance {tolerance:?}: max angle error {err:e} rad"
        );
        assert!(err > 0.0, "a different integration");
    }
}

#[test]
fn without_feedback_the_error_grows_past_ten_degrees() {
    let ff = feedforward();
    let (_, max) = errors_deg(&run(false), &ff);
    let worst = max.iter().fold(0.0f64, |a, b| a.max(*b));
    assert!(worst > 10.0, "max error only {worst} deg without feedback");
}

#[test]
fn the_shipped_feedforward_table_is_what_fmu_core_generates() {
    let model = fmu_core::passive_exo5::PassiveExo5::default();
    let rows = fmu_core::passive_exo5::reference::feedforward_table(&model, 0.36, 1e-3).unwrap();
    let shipped = feedforward();
    assert_eq!(rows.len(), shipped.len());
    for (a, b) in rows.iter().zip(&shipped) {
        for j in 0..5 {
            assert!(
                (a.tau[j] - b.tau_ff[j]).abs() <= 1e-12 * a.tau[j].abs().max(1.0),
                "t {}: {} vs {}",
                a.t,
                a.tau[j],
                b.tau_ff[j]
            );
            assert!((a.phi[j] - b.phi_ref[j]).abs() <= 1e-15);
        }
    }
}

/// (W_human_pos, W_human_neg) in J of the closed-loop run with the default springs and without
/// springs, as docs/ASSIST.md §1 gives them (to 0.1 J).
const ASSIST_WORK: [[f64; 2]; 2] = [[42.4, 40.5], [33.5, 81.5]];

#[test]
fn the_default_springs_lower_the_human_torque_in_closed_loop() {
    // The PI + feed-forward co-simulation with the FMU's default springs and without springs,
    // each with the inverse-dynamics feed-forward of its own parameters: J_tau2 of the applied
    // (human) torques falls by the spring design's share (docs/ASSIST.md §1), and the tracking
    // is as good without the springs' help as with it.
    let none = Design::none();
    let ff_none = feedforward_of(&none.apply(&fmu_core::passive_exo5::Params::default())).unwrap();
    let ff = feedforward();
    let with = run_springs(true, Some(1e-6), None, None, &ff);
    let without = run_springs(true, Some(1e-6), None, Some(&none), &ff_none);
    let (j, j0) = (with.j_tau2(), without.j_tau2());
    // The FMU measures the same: its J_tau2 integrates the held torques exactly, and its positive
    // minus its negative work is the input work (F = 0).
    for r in [&with, &without] {
        let [pos, neg, fmu_j, w_in] = r.effort;
        assert!(
            (fmu_j - r.j_tau2()).abs() <= 1e-12 * fmu_j,
            "FMU J_tau2 {fmu_j} against the master's {}",
            r.j_tau2()
        );
        assert!(
            ((pos - neg) - w_in).abs() <= 1e-7 * (pos + neg),
            "{:?}",
            r.effort
        );
    }
    // docs/ASSIST.md §1: the human's positive work, measured by the FMU, with the defaults and
    // without springs.
    for (r, want) in [(&with, ASSIST_WORK[0]), (&without, ASSIST_WORK[1])] {
        let got = [r.effort[0], r.effort[1]];
        assert!(
            (got[0] - want[0]).abs() < 0.05 && (got[1] - want[1]).abs() < 0.05,
            "W_human_pos, W_human_neg {got:?} against {want:?}: docs/ASSIST.md's figures moved"
        );
    }
    assert!(
        j <= 0.9 * j0,
        "J_tau2 {j} with the default springs vs {j0} without"
    );
    // docs/ASSIST.md §1: 8107 vs 11073 N²·m²·s, ratio 0.732 (the integrator's share at
    // tolerance 1e-6 is far below these digits).
    assert!(
        (j - 8107.0).abs() < 0.5 && (j0 - 11073.0).abs() < 0.5 && (j / j0 - 0.732).abs() < 5e-4,
        "J_tau2 {j} vs {j0}: docs/ASSIST.md's figures moved"
    );
    assert!(
        j0 > 1e4,
        "the run without springs must load the human: {j0}"
    );
    for (r, f) in [(&with, &ff), (&without, &ff_none)] {
        let (rms, max) = errors_deg(r, f);
        for k in 0..5 {
            assert!(
                rms[k] < 1.0 && max[k] < 0.7,
                "hinge {}: rms {} deg, max {} deg",
                k + 1,
                rms[k],
                max[k]
            );
        }
    }
}
