//! Simulates the closed-loop walk of the reference gait (fmu_core::passive_exo5::gait) without
//! the FMU and prints one line per step, then the post-impact states.
//!
//! Usage: `walk_closed_loop [STEPS] [DESIGN_FILE]` (default 10 steps, `Design::DEFAULT`, the
//! gains of `Gains::WALK`). A design file holds whitespace-separated numbers: T, the strike
//! posture (5), the strike rates (5), the 5×5 knot offsets, and optionally Kp (5) and Ki (5):
//! the way to try a variant without rebuilding.

use fmu_core::passive_exo5::gait::closed_loop::{walk, walk_from, Gains, WalkSettings};
use fmu_core::passive_exo5::gait::{equilibrium_coords, walk_model, Design, Gait};

fn main() {
    let mut args = std::env::args().skip(1);
    let steps = args
        .next()
        .map(|s| s.parse().expect("STEPS is a number"))
        .unwrap_or(10);
    let mut design = Design::DEFAULT;
    let mut gains = Gains::WALK;
    // GAIT_B_XI=b (N.s/m): damp the link springs through the F inputs, F = -b dxi.
    if let Ok(b) = std::env::var("GAIT_B_XI") {
        gains.b_xi = [b.parse().expect("GAIT_B_XI is a number"); 5];
    }
    if let Some(path) = args.next() {
        let text = std::fs::read_to_string(&path).expect("the design file is readable");
        let v: Vec<f64> = text
            .split_whitespace()
            .map(|s| s.parse().expect("a number"))
            .collect();
        assert!(v.len() == 36 || v.len() == 46, "36 or 46 numbers");
        design.step_time = v[0];
        for j in 0..5 {
            design.strike_deg[j] = v[1 + j];
            design.strike_rate[j] = v[6 + j];
            for k in 0..5 {
                design.offset_deg[k][j] = v[11 + 5 * k + j];
            }
        }
        if v.len() == 46 {
            gains.kp.copy_from_slice(&v[36..41]);
            gains.ki.copy_from_slice(&v[41..46]);
        }
    }
    // GAIT_B_LINK=b (N.s/m): link damping in every link spring, to see what it changes (the
    // walking model's default is none).
    let model = match std::env::var("GAIT_B_LINK") {
        Ok(b) => {
            let b: f64 = b.parse().expect("GAIT_B_LINK is a number");
            fmu_core::passive_exo5::PassiveExo5::new(fmu_core::passive_exo5::Params {
                b_link: [b; 5],
                ..fmu_core::passive_exo5::gait::walk_params()
            })
            .expect("valid parameters")
        }
        Err(_) => walk_model(),
    };
    let gait = Gait::with_design(&model, &design).expect("the gait builds");
    println!("{}", gait.summary(&model));
    let table = gait.feedforward_table(&model, 1e-3).expect("feed-forward");
    let settings = WalkSettings {
        steps,
        gains,
        ..WalkSettings::default()
    };
    // GAIT_SCALE_V=f: start from the reference's strike with the velocities scaled by f (a
    // perturbation, to see whether the walk comes back to its cycle).
    let w = match std::env::var("GAIT_SCALE_V") {
        Ok(f) => {
            let f: f64 = f.parse().expect("GAIT_SCALE_V is a number");
            let (phi, dphi, _) = gait.at(gait.step_time());
            let q = equilibrium_coords(&model, &phi, &model.params().xi_rest).expect("equilibrium");
            let mut qd = fmu_core::passive_exo5::Coords::zeros();
            for j in 0..5 {
                qd[j] = f * dphi[j];
            }
            walk_from(&model, &gait, &table, &settings, (q, qd), true)
        }
        Err(_) => walk(&model, &gait, &table, &settings),
    };
    println!("step t_strike duration ds clearance lowest step_len Ekin- loss case came_back projected err_max(deg) tau_max");
    for (i, r) in w.steps.iter().enumerate() {
        println!(
            "{:2} {:.4} {:.4} {:.4} {:7.4} {:7.4} {:.4} {:6.2} {:5.2} {:?} {} {} {:?} {:?}",
            i + 1,
            r.t_strike,
            r.duration,
            r.double_support,
            r.clearance,
            r.lowest,
            r.step_length,
            r.e_kin_before,
            r.energy_loss,
            r.case,
            r.came_back,
            r.projected,
            r.err_max.map(|e| (e.to_degrees() * 10.0).round() / 10.0),
            r.tau_max.map(|e| e.round()),
        );
    }
    for (i, r) in w.steps.iter().enumerate() {
        let q: Vec<String> = r.post.0.iter().map(|v| format!("{v:.5}")).collect();
        let qd: Vec<String> = r.post.1.iter().map(|v| format!("{v:.4}")).collect();
        println!("post {:2} q [{}] qd [{}]", i + 1, q.join(" "), qd.join(" "));
    }
    for (i, r) in w.steps.iter().enumerate() {
        println!(
            "tau_max_at {:2} {:?}",
            i + 1,
            r.tau_max_at.map(|v| (v * 1e3).round() / 1e3)
        );
    }
    // The spread of the post-impact states over steps 5..10 and 6..10 (angles, ξ, rates).
    for from in [4, 5] {
        if w.steps.len() > from + 1 {
            let spread = |k: usize, vel: bool| {
                let v: Vec<f64> = w.steps[from..]
                    .iter()
                    .map(|r| if vel { r.post.1[k] } else { r.post.0[k] })
                    .collect();
                v.iter().cloned().fold(f64::MIN, f64::max)
                    - v.iter().cloned().fold(f64::MAX, f64::min)
            };
            let a = (0..5).map(|k| spread(k, false)).fold(0.0, f64::max);
            let x = (5..10).map(|k| spread(k, false)).fold(0.0, f64::max);
            let da = (0..5).map(|k| spread(k, true)).fold(0.0, f64::max);
            let dx = (5..10).map(|k| spread(k, true)).fold(0.0, f64::max);
            println!(
                "post-impact spread over steps {}..{}: angles {a:.2e} rad, xi {x:.2e} m, dphi {da:.2e} rad/s, dxi {dx:.2e} m/s",
                from + 1,
                w.steps.len()
            );
        }
    }
    println!("end: {:?}", w.end);
}
