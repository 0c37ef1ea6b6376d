//! KneeExo4Bar (docs/MODEL.md §2): the four-bar's kinematics under the seed's STEP drive,
//! the gravity balance, the packaged FMU (interface, DefaultExperiment, FMU states), and the
//! seed's co-simulation (two PI loops, with and without the spring) run by `exo_examples::knee_pi`,
//! the Rust master behind the example knee_pi_control.
//! The documented figures are those of docs/KNEE_EXO4BAR.md and docs/KNEE_RESULTS.md.

use std::f64::consts::PI;

use exo_examples::knee_pi;
use exo_tests::built_fmu;
use fmu_core::knee_exo4bar::adams::step;
use fmu_core::knee_exo4bar::dynamics::NQ;
use fmu_core::knee_exo4bar::fourbar::{
    grubler, wrap, GrashofClass, FOURBAR_HIGHER_PAIRS, FOURBAR_LINKS, FOURBAR_LOWER_PAIRS,
};
use fmu_core::knee_exo4bar::{KneeExo4Bar, Params, DEFAULT_KNEE_STANDING};
use fmu_import::Fmu;

const DEG: f64 = PI / 180.0;

#[test]
fn grubler_gives_one_degree_of_freedom_for_the_four_bar_and_five_for_the_model() {
    // The seed's equation 1: F = 3(4 − 1) − 2·4 − 0 = 1.
    assert_eq!(
        grubler(FOURBAR_LINKS, FOURBAR_LOWER_PAIRS, FOURBAR_HIGHER_PAIRS),
        1
    );
    // The whole model: ground, torso, thigh (frame), crank, coupler, shank (rocker) = 6 links;
    // revolutes hip, crank pivot, crank–coupler, coupler–rocker, knee = 5; the torso's planar
    // joint with the ground constrains nothing in the plane. 3·5 − 2·5 = 5 generalized
    // coordinates, as the model has.
    assert_eq!(grubler(6, 5, 0), NQ as i32);
    let model = KneeExo4Bar::default();
    assert_eq!(model.fourbar().grashof(), GrashofClass::CrankRocker);
}

#[test]
fn adams_step_passes_the_adams_example() {
    let got: Vec<f64> = [2.0, 3.0, 3.5, 4.0, 5.0]
        .iter()
        .map(|&x| step(x, 3.0, 0.0, 4.0, 1.0))
        .collect();
    assert_eq!(got, vec![0.0, 0.0, 0.5, 1.0, 1.0]);
    // The master's copy of STEP is the same function.
    for k in 0..=100 {
        let x = 2.0 + k as f64 * 0.03;
        assert_eq!(
            knee_pi::step(x, 3.0, 0.0, 4.0, 1.0),
            step(x, 3.0, 0.0, 4.0, 1.0)
        );
    }
}

/// The seed's kinematic drive in the flexion direction (clockwise) from the standing crank
/// angle: φ(t) = φ0 − [STEP(t, 0, 0, 5, 90°) + STEP(t, 10, 0, 15, −90°)], and φ̇(t).
fn drive(t: f64, phi0: f64) -> (f64, f64) {
    use fmu_core::knee_exo4bar::adams::step_dx;
    let q = PI / 2.0;
    (
        phi0 - (step(t, 0.0, 0.0, 5.0, q) + step(t, 10.0, 0.0, 15.0, -q)),
        -(step_dx(t, 0.0, 0.0, 5.0, q) + step_dx(t, 10.0, 0.0, 15.0, -q)),
    )
}

#[test]
fn the_step_drive_moves_the_knee_through_the_documented_range_with_no_toggle() {
    let model = KneeExo4Bar::default();
    let fb = model.fourbar();
    let phi0 = model.crank_for_knee(DEFAULT_KNEE_STANDING, 1.0).unwrap();
    let n = 15000;
    let mut knee = Vec::with_capacity(n + 1);
    let (mut mu_lo, mut mu_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut r_lo, mut r_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..=n {
        let t = k as f64 * 1e-3;
        let (phi, _) = drive(t, phi0);
        let cl = fb.solve(phi);
        knee.push(model.knee_of_psi(cl.psi));
        mu_lo = mu_lo.min(cl.transmission_angle());
        mu_hi = mu_hi.max(cl.transmission_angle());
        r_lo = r_lo.min(cl.dpsi);
        r_hi = r_hi.max(cl.dpsi);
    }
    // Documented range (docs/KNEE_EXO4BAR.md): knee 5.0° → 52.7° → 5.0°.
    assert!((knee[0] - 5.0 * DEG).abs() < 1e-12);
    assert!(
        (knee[5000] - 52.67 * DEG).abs() < 0.01 * DEG,
        "{}",
        knee[5000] / DEG
    );
    assert!((knee[n] - 5.0 * DEG).abs() < 1e-9);
    // Flexes monotonically over the first STEP, holds, extends monotonically over the second.
    for k in 1..=5000 {
        assert!(knee[k] > knee[k - 1], "not monotonic at {k} ms");
    }
    for k in 5001..=10000 {
        assert_eq!(knee[k], knee[5000]);
    }
    for k in 10001..=n {
        assert!(knee[k] < knee[k - 1], "not monotonic at {k} ms");
    }
    // No toggle inside: the transmission angle stays well inside (0, 180°) (documented
    // 74.7°..119.8°) and the velocity ratio keeps its sign, bounded away from zero (0.316..0.600):
    // no rocker limit position in the working range.
    assert!(
        mu_lo > 74.0 * DEG && mu_hi < 120.5 * DEG,
        "{} {}",
        mu_lo / DEG,
        mu_hi / DEG
    );
    assert!(r_lo > 0.31 && r_hi < 0.61, "{r_lo} {r_hi}");
}

#[test]
fn rocker_velocity_from_the_closure_jacobian_matches_finite_differences_of_the_exact_closure() {
    let model = KneeExo4Bar::default();
    let fb = model.fourbar();
    let phi0 = model.crank_for_knee(DEFAULT_KNEE_STANDING, 1.0).unwrap();
    let psi_at = |t: f64| fb.solve(drive(t, phi0).0).psi;
    let h = 1e-3;
    let mut worst: f64 = 0.0;
    let mut moving = 0;
    for k in 0..1500 {
        let t = k as f64 * 0.01 + 0.003;
        // Stay clear of the kinks of the STEP drive (second derivative jumps at 0, 5, 10, 15 s).
        if [0.0, 5.0, 10.0, 15.0]
            .iter()
            .any(|&c: &f64| (t - c).abs() < 3.0 * h)
        {
            continue;
        }
        let (phi, dphi) = drive(t, phi0);
        let jac = fb.solve(phi).dpsi * dphi;
        let p0 = psi_at(t);
        let f = |s: f64| p0 + wrap(psi_at(s) - p0);
        let fd = (-f(t + 2.0 * h) + 8.0 * f(t + h) - 8.0 * f(t - h) + f(t - 2.0 * h)) / (12.0 * h);
        worst = worst.max((jac - fd).abs());
        if dphi.abs() > 0.05 {
            moving += 1;
        }
    }
    assert!(
        moving > 600,
        "the drive must move the crank at most sample points"
    );
    assert!(worst < 1e-9, "rocker angular velocity off by {worst} rad/s");
}

#[test]
fn full_balance_holds_the_thigh_at_every_angle_and_a_fraction_leaves_one_minus_f() {
    let thigh_moment = |f: f64| {
        let p = Params {
            spring_fraction: f,
            ..Params::default()
        };
        KneeExo4Bar::new(p).unwrap()
    };
    let bare = thigh_moment(0.0);
    let full = thigh_moment(1.0);
    let b = bare.thigh_body();
    let scale = b.mass * bare.params().g * b.com_len;
    // Eq. 8 with the thigh body (human thigh + exoskeleton thigh bar): k = m g s / (a r).
    let k8 = b.mass * 9.81 * b.com_len / (0.10 * 0.20);
    assert!((full.k_spring() - k8).abs() < 1e-12 * k8);
    for k in 0..=210 {
        let th = (-90.0 + k as f64) * DEG;
        assert!(
            full.thigh_holding_torque(th, 0.0).abs() < 1e-13 * scale,
            "full compensation leaves {} N·m at {} deg",
            full.thigh_holding_torque(th, 0.0),
            th / DEG
        );
        let tau0 = bare.thigh_holding_torque(th, 0.0);
        for f in [0.25, 0.5, 0.75] {
            let tau = thigh_moment(f).thigh_holding_torque(th, 0.0);
            assert!(
                (tau - (1.0 - f) * tau0).abs() < 1e-13 * scale,
                "f {f} at {} deg",
                th / DEG
            );
        }
    }
}

fn knee_fmu() -> Fmu {
    Fmu::load(&built_fmu("KneeExo4Bar")).expect("KneeExo4Bar.fmu loads")
}

#[test]
fn the_fmu_has_the_interface_of_issue_6() {
    use model_description::Causality;
    let fmu = knee_fmu();
    let md = &fmu.md;
    let names = |c: Causality| -> Vec<String> {
        md.model_variables
            .iter()
            .filter(|v| v.causality == c)
            .map(|v| v.name.clone())
            .collect()
    };
    assert_eq!(names(Causality::Input), vec!["tau_crank", "tau_stab"]);
    let outputs = names(Causality::Output);
    for o in [
        "w_crank",
        "w_shank",
        "w_thigh",
        "w_torso",
        "knee_angle",
        "hip_angle",
        "tau_crank_reaction",
        "tau_hip_reaction",
        "Fn_heel",
        "Ft_heel",
        "Fn_toe",
        "Ft_toe",
        "Fn_contra",
        "Ft_contra",
    ] {
        assert!(outputs.iter().any(|n| n == o), "missing output {o}");
    }
    let params = names(Causality::Parameter);
    for p in [
        "l_thigh",
        "l_shank",
        "l_crank",
        "l_coupler",
        "l_rocker",
        "m_thigh",
        "m_shank",
        "m_foot",
        "m_torso",
        "m_crank",
        "m_coupler",
        "spring_a",
        "spring_r",
        "spring_fraction",
        "k_spring",
        "spring_free_length",
        "spring_preload",
        "spring_anchor_angle",
        "mu_static",
        "mu_dynamic",
        "solver_rtol",
        "solver",
    ] {
        assert!(params.iter().any(|n| n == p), "missing parameter {p}");
    }
    let e = md.default_experiment.as_ref().unwrap();
    assert_eq!(e.stop_time, Some(1.5));
}

#[test]
fn the_default_experiment_stands_still_to_stop_time() {
    let fmu = knee_fmu();
    let i = fmu.instantiate("default").unwrap();
    i.setup_experiment(Some(1e-6), 0.0, Some(1.5)).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    let q_names = ["x_hip", "y_hip", "theta_torso", "theta_thigh", "phi_crank"];
    let vrs: Vec<u32> = fmu.vrs(&q_names);
    let mut q0 = [0.0; 5];
    i.get_real(&vrs, &mut q0).unwrap();
    for k in 0..1500 {
        i.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
    let mut q = [0.0; 5];
    i.get_real(&vrs, &mut q).unwrap();
    for j in 0..5 {
        assert!(
            (q[j] - q0[j]).abs() < 1e-6,
            "{} drifted by {}",
            q_names[j],
            q[j] - q0[j]
        );
    }
    // The exoskeleton foot carries the weight, the contralateral foot nothing.
    let mut f = [0.0; 2];
    i.get_real(&[fmu.vr("Fn_foot"), fmu.vr("Fn_contra")], &mut f)
        .unwrap();
    assert!((f[0] - 76.5 * 9.81).abs() < 1e-3 && f[1] == 0.0, "{f:?}");
}

#[test]
fn a_restored_fmu_state_continues_bit_identically() {
    let fmu = knee_fmu();
    // Auto, and the implicit TR-BDF2 (whose state carries its Jacobian).
    for solver in [0, 6] {
        restored_state_continues(&fmu, solver);
    }
}

fn restored_state_continues(fmu: &Fmu, solver: i32) {
    let i = fmu.instantiate("state").unwrap();
    i.setup_experiment(Some(1e-6), 0.0, None).unwrap();
    i.set_integer(&[fmu.vr("solver")], &[solver]).unwrap();
    i.set_real(&[fmu.vr("contra_extension")], &[0.035]).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    let vrs: Vec<u32> = fmu.vrs(&["phi_crank", "theta_thigh", "y_hip", "W_in", "W_diss"]);
    let tau = [fmu.vr("tau_crank"), fmu.vr("tau_stab")];
    let drive = |k: usize| [3.0 * (k as f64 * 0.01).sin(), 2.0];
    for k in 0..300 {
        i.set_real(&tau, &drive(k)).unwrap();
        i.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
    let s = i.get_state().unwrap();
    let bytes = i.serialize(s).unwrap();
    let run = |from: usize| {
        let mut y = [0.0; 5];
        for k in from..from + 300 {
            i.set_real(&tau, &drive(k)).unwrap();
            i.do_step(k as f64 * 1e-3, 1e-3).unwrap();
        }
        i.get_real(&vrs, &mut y).unwrap();
        y
    };
    let a = run(300);
    i.set_state(s).unwrap();
    let b = run(300);
    let s2 = i.deserialize(&bytes).unwrap();
    i.set_state(s2).unwrap();
    let c = run(300);
    assert_eq!(a, b);
    assert_eq!(a, c);
    i.free_state(s).unwrap();
    i.free_state(s2).unwrap();
}

#[test]
fn the_seed_co_simulation_with_and_without_the_spring() {
    let fmu = knee_fmu();
    let with = knee_pi::run(&fmu, knee_pi::SPRING_WITH, true).unwrap();
    let without = knee_pi::run(&fmu, 0.0, true).unwrap();
    let (mw, mo) = (knee_pi::metrics(&with), knee_pi::metrics(&without));
    for m in [&mw, &mo] {
        // The documented results (docs/KNEE_RESULTS.md) with margins.
        assert!(
            m.knee_rom > 18.0 && m.knee_rom < 30.0,
            "knee ROM {}",
            m.knee_rom
        );
        assert!(
            m.hip_excursion.0 < -7.0,
            "the hip swings back: {:?}",
            m.hip_excursion
        );
        assert!(m.hip_rom > 8.0 && m.hip_rom < 15.0, "hip ROM {}", m.hip_rom);
        assert!(
            m.crank_standing > 6.0 && m.crank_standing < 9.0,
            "standing crank torque {}",
            m.crank_standing
        );
        assert!(
            m.crank_bearing < 20.0,
            "weight-bearing crank torque {}",
            m.crank_bearing
        );
        assert!(m.crank_swing < 1.5, "swing crank torque {}", m.crank_swing);
        assert!(
            m.swing_time > 0.9,
            "the foot leaves the floor for {} s",
            m.swing_time
        );
        assert!(
            m.crank_error < 10.0,
            "crank tracking error {}",
            m.crank_error
        );
        assert!(m.torso_tilt < 1.0, "torso tilt {}", m.torso_tilt);
        assert!(
            m.energy_residual < 1e-6 * m.energy_scale,
            "energy balance {} J (scale {} J)",
            m.energy_residual,
            m.energy_scale
        );
    }
    // The spring lifts the hip curve: both extremes higher than without it.
    assert!(mw.hip_excursion.1 > mo.hip_excursion.1 + 0.3);
    assert!(mw.hip_excursion.0 > mo.hip_excursion.0);
    // The foot is off the floor through the whole desired crank motion.
    let t = with.col("time");
    let fn_foot = with.col("Fn_foot");
    for k in 0..t.len() {
        if t[k] >= knee_pi::FLEX_START && t[k] <= knee_pi::EXT_END {
            assert_eq!(fn_foot[k], 0.0, "foot on the floor at {} s", t[k]);
        }
    }
    // The standing phase is held by the static torque (bumpless start): a start that is not
    // bumpless moves the torque by N·m; what remains is the integrator's error at the tolerance
    // 1e-6 (absolute 1e-6 rad/s on the velocities the loops read) through the PI gains.
    let tau = with.col("tau_crank");
    assert!((tau[0] - tau[100]).abs() < 1e-5, "{} {}", tau[0], tau[100]);
}

/// The default balance spring (zero free length, no preload, anchor on the torso axis) takes
/// the floating-point path of the zero-free-length formula ½ k L² = ½ k (a² + r²) + k a r cos β:
/// tests/data/knee_pi_spring_reference.csv holds every 50th communication point of the seed
/// co-simulation with the spring (f = 0.5), the states, works, energy, angles and torques as
/// `knee_pi_control` writes them (`{:e}`, the shortest decimal that reads back to the same f64),
/// from the code before the spring had a free length, a preload and an anchor angle; the run
/// must reproduce them bit for bit. A deliberate change of the trajectory (the model, the
/// integrator, the master) regenerates the file from `out/knee_pi_spring_rust.csv`.
#[test]
fn the_default_spring_reproduces_the_reference_run_bit_for_bit() {
    let reference = include_str!("../data/knee_pi_spring_reference.csv");
    let mut lines = reference.lines();
    let cols: Vec<&str> = lines.next().unwrap().split(',').collect();
    let fmu = knee_fmu();
    let run = knee_pi::run(&fmu, knee_pi::SPRING_WITH, true).unwrap();
    let got: Vec<Vec<f64>> = cols.iter().map(|c| run.col(c)).collect();
    let mut n = 0;
    for (i, line) in lines.enumerate() {
        let k = 50 * i;
        for (j, v) in line.split(',').enumerate() {
            let want: f64 = v.parse().unwrap();
            assert_eq!(
                got[j][k].to_bits(),
                want.to_bits(),
                "{} at row {k}: {:e} against {:e}",
                cols[j],
                got[j][k],
                want
            );
        }
        n += 1;
    }
    assert_eq!(n, 31);
    // Setting the new parameters to their defaults changes nothing.
    let zeros = [
        ("spring_free_length", 0.0),
        ("spring_preload", 0.0),
        ("spring_anchor_angle", 0.0),
    ];
    let same = knee_pi::run_with(&fmu, knee_pi::SPRING_WITH, true, &zeros).unwrap();
    assert_eq!(same.rows, run.rows);
}

/// Each of the spring's free length, preload and anchor angle, set alone, changes the seed
/// co-simulation (so the reference test above is not vacuous), in the direction its physics
/// says: a free length slackens the spring (the hip rises less than with the zero-free-length
/// spring of the same k), a preload and a forward anchor both raise the hip.
#[test]
fn the_new_spring_parameters_change_the_co_simulation() {
    let fmu = knee_fmu();
    let f = knee_pi::SPRING_WITH;
    let base = knee_pi::metrics(&knee_pi::run(&fmu, f, true).unwrap());
    let with = |name: &str, v: f64| {
        knee_pi::metrics(&knee_pi::run_with(&fmu, f, true, &[(name, v)]).unwrap())
    };
    let slack = with("spring_free_length", 0.1);
    let preload = with("spring_preload", 25.0);
    let forward = with("spring_anchor_angle", -10.0 * DEG);
    assert!(
        slack.hip_excursion.1 < base.hip_excursion.1 - 0.1,
        "{slack:?}"
    );
    assert!(
        preload.hip_excursion.1 > base.hip_excursion.1 + 0.1,
        "{preload:?}"
    );
    assert!(
        forward.hip_excursion.1 > base.hip_excursion.1 + 1.0,
        "{forward:?}"
    );
}

/// The three balance springs of docs/ASSIST.md §2 in the seed co-simulation: every figure of
/// its table, to its last digit (hip excursion from standing in degrees; RMS and peak torques in
/// N·m; positive and negative work of each input in J), and that only the biased spring moves
/// the hip forward by the seed's 10°.
#[test]
fn the_assist_designs_give_the_documented_hip_motion_and_torques() {
    let fmu = knee_fmu();
    // (hip min, hip max, crank RMS, crank peak, crank +W, crank −W, stab RMS, stab peak,
    // stab +W, stab −W), as docs/ASSIST.md prints them.
    let table = [
        (
            "none",
            [
                "-10.5", "0.4", "4.66", "14.75", "0.57", "1.17", "7.78", "19.19", "0.01", "0.06",
            ],
        ),
        (
            "balancer",
            [
                "-10.2", "1.1", "4.65", "14.26", "0.54", "1.17", "7.37", "17.99", "0.01", "0.05",
            ],
        ),
        (
            "biased",
            [
                "-0.4", "22.9", "5.24", "11.34", "0.18", "0.21", "16.76", "26.09", "0.05", "0.21",
            ],
        ),
    ];
    for ((name, f, params), (want_name, want)) in knee_pi::DESIGNS.iter().zip(table) {
        assert_eq!(*name, want_name);
        let rec = knee_pi::run_with(&fmu, *f, true, params).unwrap();
        let m = knee_pi::metrics(&rec);
        let e = knee_pi::effort(&rec);
        let got = [
            format!("{:.1}", m.hip_excursion.0),
            format!("{:.1}", m.hip_excursion.1),
            format!("{:.2}", e.crank_rms),
            format!("{:.2}", e.crank_peak),
            format!("{:.2}", e.crank_work.0),
            format!("{:.2}", e.crank_work.1),
            format!("{:.2}", e.stab_rms),
            format!("{:.2}", e.stab_peak),
            format!("{:.2}", e.stab_work.0),
            format!("{:.2}", e.stab_work.1),
        ];
        assert_eq!(got, want, "{name}: {m:?} {e:?}");
        assert_eq!(m.hip_excursion.1 >= 10.0, *name == "biased");
        // Zero free length, no preload: the tension k L, within the 210 N of docs/ASSIST.md.
        let k = f * KneeExo4Bar::default().k_spring_full();
        let (ax, ay) = (rec.col("spring_torso_x"), rec.col("spring_torso_y"));
        let (bx, by) = (rec.col("spring_thigh_x"), rec.col("spring_thigh_y"));
        for j in 0..ax.len() {
            let t = k * (ax[j] - bx[j]).hypot(ay[j] - by[j]);
            assert!(
                t <= 210.0 && (*f == 0.0 || t > 100.0),
                "{name}: tension {t} N"
            );
        }
        assert!(m.torso_tilt < 1.0 && m.crank_error < 10.0, "{name}: {m:?}");
    }
    // The strongest zero-offset spring within the bounds of docs/ASSIST.md (tension ≤ 210 N),
    // eq. 8's full balancer, lifts the hip by less than 2°.
    let full = knee_pi::metrics(&knee_pi::run(&fmu, 1.0, true).unwrap());
    assert!(full.hip_excursion.1 < 2.0, "{full:?}");
}

#[test]
fn without_the_crank_loop_the_crank_does_not_follow_its_profile() {
    let fmu = knee_fmu();
    let off = knee_pi::run(&fmu, knee_pi::SPRING_WITH, false).unwrap();
    let m = knee_pi::metrics(&off);
    assert!(
        m.crank_error > 30.0,
        "crank error only {} deg",
        m.crank_error
    );
}

mod driver_loop;

/// The implicit TR-BDF2 (`solver = 6`) on the seed co-simulation through the driver, against
/// Bogacki–Shampine 3(2) (docs/DESIGN.md, TR-BDF2): the stiff stiction mode holds the explicit
/// pair to its stability limit, the L-stable method is not.
#[test]
fn tr_bdf2_takes_the_stiff_seed_loop_in_a_third_of_the_explicit_steps() {
    let reference = driver_loop::knee(1.0, 1e-12).unwrap().traj;
    let bs32 = driver_loop::knee(2.0, 1e-6).unwrap();
    let tr = driver_loop::knee(6.0, 1e-6).unwrap();
    let tight = driver_loop::knee(6.0, 1e-7).unwrap();
    let err = |o: &driver_loop::Out| driver_loop::max_error(&o.traj, &reference);
    assert!(
        tr.steps * 5 < bs32.steps * 2 && tr.rejected * 4 < bs32.rejected,
        "steps {} / {} against {} / {}",
        tr.steps,
        tr.rejected,
        bs32.steps,
        bs32.rejected
    );
    assert!(
        tr.rhs * 2 < bs32.rhs,
        "evaluations {} against {}",
        tr.rhs,
        bs32.rhs
    );
    assert!(tr.jac > 0 && tr.jac * 50 < tr.steps, "{} Jacobians", tr.jac);
    assert!(err(&tr) < 3e-6, "knee angle error {} at 1e-6", err(&tr));
    assert!(
        err(&tight) < 1e-6,
        "knee angle error {} at 1e-7",
        err(&tight)
    );
    assert!(
        tight.rhs * 4 < bs32.rhs * 3,
        "evaluations at 1e-7 {} against Bogacki-Shampine's {} at 1e-6",
        tight.rhs,
        bs32.rhs
    );
}

/// At the FMU's default solver settings (auto, each state's absolute tolerance the tolerance
/// times its nominal) the seed co-simulation's knee angle stays within 10 × the tolerance of
/// Dormand–Prince 5(4) at 1e-12, as PassiveExo5's angles do (tests/tests/pi_control.rs).
#[test]
fn at_the_default_settings_the_knee_angle_error_stays_within_ten_times_the_tolerance() {
    let reference = driver_loop::knee(1.0, 1e-12).unwrap().traj;
    for tol in [1e-3, 1e-4, 1e-5, 1e-6, 1e-7] {
        // solver_atol = tol is what the default 0 stands for at that tolerance.
        let run = driver_loop::knee(0.0, tol).unwrap();
        let err = driver_loop::max_error(&run.traj, &reference);
        assert!(
            err <= 10.0 * tol,
            "tolerance {tol:e}: knee angle error {err:e} rad"
        );
        assert!(err > 0.0, "a different integration");
    }
}
