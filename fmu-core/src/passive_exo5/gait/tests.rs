use std::f64::consts::FRAC_PI_2;

use super::closed_loop::{walk, WalkSettings};
use super::*;

fn gait() -> (PassiveExo5, Gait) {
    let model = walk_model();
    let gait = Gait::new(&model).expect("the gait builds");
    (model, gait)
}

#[test]
fn the_walking_model_is_leg_symmetric() {
    // The leg exchange leaves the parameters unchanged, so one model serves both stance legs.
    let p = walk_params();
    assert_eq!(impact::relabel_params(&p), p);
}

#[test]
fn clamped_spline_interpolates_and_takes_the_end_slopes() {
    let t = [0.0, 0.1, 0.25, 0.4];
    let y = [1.0, -0.5, 0.3, 2.0];
    let s = ClampedSpline::new(&t, &y, 3.0, -2.0);
    for (ti, yi) in t.iter().zip(&y) {
        assert!((s.eval(*ti).0 - yi).abs() < 1e-14);
    }
    assert!((s.eval(0.0).1 - 3.0).abs() < 1e-12);
    assert!((s.eval(0.4).1 + 2.0).abs() < 1e-12);
    // Velocity and acceleration are the derivatives (central differences), continuous at knots.
    for x in [0.05, 0.1, 0.2, 0.33] {
        let h = 1e-6;
        let (p, _, _) = s.eval(x + h);
        let (m, _, _) = s.eval(x - h);
        let (_, d, _) = s.eval(x);
        assert!(((p - m) / (2.0 * h) - d).abs() < 1e-6);
    }
    let (_, d0, a0) = s.eval(0.25 - 1e-10);
    let (_, d1, a1) = s.eval(0.25 + 1e-10);
    assert!((d0 - d1).abs() < 1e-7 && (a0 - a1).abs() < 1e-6);
    // A cubic is reproduced exactly.
    let f = |x: f64| 2.0 * x * x * x - x * x + 0.5;
    let df = |x: f64| 6.0 * x * x - 2.0 * x;
    let c = ClampedSpline::new(&t, &t.map(f), df(0.0), df(0.4));
    let (v, d, _) = c.eval(0.17);
    assert!((v - f(0.17)).abs() < 1e-12 && (d - df(0.17)).abs() < 1e-12);
}

#[test]
fn posture_is_periodic_under_the_leg_exchange() {
    let (model, g) = gait();
    let (end, _, _) = g.at(g.step_time());
    let (start, _, _) = g.at(0.0);
    // The posture map alone, and through impact::relabel (which also moves the base).
    let r = relabel_angles(&end);
    let q = equilibrium_coords(&model, &end, &model.params().xi_rest).unwrap();
    let mut qe = ExtCoords::zeros();
    qe.fixed_rows_mut::<10>(0).copy_from(&q);
    let s = impact::relabel(
        &model,
        &ExtState {
            q: qe,
            qd: ExtCoords::zeros(),
        },
    );
    for j in 0..NL {
        assert!((impact::wrap_angle(r[j] - start[j])).abs() < 1e-12, "{j}");
        assert!((impact::wrap_angle(s.q[j] - start[j])).abs() < 1e-12, "{j}");
    }
    // In the relabelled state the new swing ankle (the old stance ankle, on the floor) is
    // −strike_height above the new stance ankle (the springs as the strike left them).
    let post = s.coords();
    let y = model.points(&post).a[4].y;
    assert!((y + Design::DEFAULT.strike_height).abs() < 1e-9, "{y}");
}

#[test]
fn swing_ankle_reaches_the_floor_at_t_moving_down() {
    let (model, g) = gait();
    let t_end = g.step_time();
    assert_eq!(t_end, Design::DEFAULT.step_time);
    let (p, v) = g.swing_ankle(&model, t_end);
    assert!(
        (p[1] - Design::DEFAULT.strike_height).abs() < 1e-9,
        "A5_y(T) = {}",
        p[1]
    );
    assert_eq!(Design::DEFAULT.strike_height, -0.0087);
    assert!(v[1] < -0.5, "A5 comes down: {v:?}");
    // A step length and speed a person has.
    assert!((0.5..0.6).contains(&p[0]), "step length {}", p[0]);
    let speed = p[0] / t_end;
    assert!((1.0..1.4).contains(&speed), "{speed}");
    // And the floor is not reached before: A5 above 20 mm from 15 % to 85 %.
    let c = clearance(&g, &model, 0.15, 0.85);
    assert!(c >= 0.02, "clearance {c}");
    assert!(c > 0.0345, "the documented 34.7 mm: {c}");
    // The torso stays upright at the knots.
    for row in &g.knot_phi {
        assert!((row[0] + row[1] + row[4] - FRAC_PI_2).abs() < 1e-12);
    }
}

#[test]
fn start_velocity_is_the_impact_map_of_the_strike_velocity() {
    let (model, g) = gait();
    let (phi_t, dphi_t, _) = g.at(g.step_time());
    let (_, dphi_0, _) = g.at(0.0);
    for (a, b) in dphi_t.iter().zip(&g.dphi_strike) {
        assert!((a - b).abs() < 1e-12);
    }
    let q = equilibrium_coords(&model, &phi_t, &model.params().xi_rest).unwrap();
    let mut qd = Coords::zeros();
    for j in 0..NL {
        qd[j] = dphi_t[j];
    }
    let hs = impact::heel_strike(&model, &q, &qd).unwrap();
    assert_eq!(hs.post.case, impact::ImpactCase::RearFootLeaves);
    assert!(
        (0.875..0.885).contains(&hs.post.energy_loss),
        "the documented 0.880 J: {}",
        hs.post.energy_loss
    );
    let mut qe = ExtCoords::zeros();
    qe.fixed_rows_mut::<10>(0).copy_from(&q);
    let post = impact::relabel(
        &model,
        &ExtState {
            q: qe,
            qd: hs.post.qd_plus,
        },
    );
    for (j, d) in dphi_0.iter().enumerate() {
        assert!((post.qd[j] - d).abs() < 1e-12, "{j}");
    }
}

#[test]
fn feedforward_is_of_human_size() {
    let (model, g) = gait();
    let rows = g.feedforward_table(&model, 1e-3).unwrap();
    assert_eq!(rows.len(), 451);
    assert_eq!(rows.last().unwrap().t, 0.45);
    let peak: [f64; NL] =
        std::array::from_fn(|j| rows.iter().map(|r| r.tau[j].abs()).fold(0.0, f64::max));
    assert!(
        peak[0] < 300.0 && peak[1..].iter().all(|&t| t < 150.0),
        "{peak:?}"
    );
    // The table's ξ is the static equilibrium of its angles.
    for r in rows.iter().step_by(50) {
        let xi = model
            .static_equilibrium_xi(&r.phi, &model.params().xi_rest, &[0.0; NL])
            .unwrap();
        for (a, b) in xi.iter().zip(&r.xi) {
            assert!((a - b).abs() < 1e-12);
        }
    }
}

#[test]
fn shipped_csv_matches_a_regeneration() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../examples/data/passive_exo5_walk_feedforward.csv");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; regenerate it with `cargo run --release -p fmu-core --example \
             walk_feedforward examples/data/passive_exo5_walk_feedforward.csv`",
            path.display()
        )
    });
    let (model, g) = gait();
    let fresh = table_csv(&g.feedforward_table(&model, 1e-3).unwrap());
    let (a, b): (Vec<&str>, Vec<&str>) = (text.lines().collect(), fresh.lines().collect());
    assert_eq!(a.len(), b.len());
    assert_eq!(a[0], b[0], "header");
    for (la, lb) in a.iter().zip(&b).skip(1) {
        let va: Vec<f64> = la.split(',').map(|v| v.parse().unwrap()).collect();
        let vb: Vec<f64> = lb.split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(va.len(), 21);
        for (x, y) in va.iter().zip(&vb) {
            assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()), "{la}\n{lb}");
        }
    }
}

/// The closed loop of [`closed_loop`] walks ten periodic steps with the walk's gains.
#[test]
fn closed_loop_walks_ten_periodic_steps() {
    let (model, g) = gait();
    let table = g.feedforward_table(&model, 1e-3).unwrap();
    let w = walk(&model, &g, &table, &WalkSettings::default());
    assert_eq!(w.end, closed_loop::WalkEnd::Done);
    assert_eq!(w.steps.len(), 10);
    for (i, r) in w.steps.iter().enumerate() {
        assert!((0.44..0.48).contains(&r.duration), "step {i}: {r:?}");
        assert!(r.clearance >= 0.02, "step {i}: clearance {}", r.clearance);
        assert!(
            r.lowest >= -1e-9,
            "step {i}: the swing foot went below the floor"
        );
        assert!((0.5..0.6).contains(&r.step_length), "step {i}");
        assert!(r.energy_loss > 0.0 && r.energy_loss < 2.0, "step {i}");
    }
    // Post-impact states repeat: the spread over steps 5..10 (1.10e-3 rad, 2.7e-5 m) and over
    // 6..10 (8.3e-4 rad): the inputs held across each strike scatter them (module docs).
    let spread = |from: usize, k: usize| {
        let v: Vec<f64> = w.steps[from..].iter().map(|r| r.post.0[k]).collect();
        v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
    };
    for j in 0..NL {
        assert!(spread(4, j) < 1.5e-3, "angle {j}: {}", spread(4, j));
        assert!(spread(5, j) < 1e-3, "angle {j}: {}", spread(5, j));
        assert!(spread(4, NL + j) < 1e-4, "xi {j}: {}", spread(4, NL + j));
    }
}

/// Without the link damping (b_link = 0), the same loop loses the gait within two steps
/// (module docs): the swing foot touches down early.
#[test]
fn without_link_damping_the_closed_loop_does_not_walk() {
    let (model, g) = gait();
    let table = g.feedforward_table(&model, 1e-3).unwrap();
    let undamped = PassiveExo5::new(Params {
        b_link: [0.0; NL],
        ..walk_params()
    })
    .unwrap();
    let w = walk(&undamped, &g, &table, &WalkSettings::default());
    assert!(
        w.steps.iter().take(3).any(|r| r.duration < 0.3),
        "{:?}",
        w.steps
    );
}

#[test]
#[ignore = "prints the numbers of the module docs"]
fn print_properties() {
    let (model, g) = gait();
    println!("{}", g.summary(&model));
    let h = ankle_heights(&g, &model, 450);
    let top = h
        .iter()
        .cloned()
        .fold((0.0, f64::MIN), |a, b| if b.1 > a.1 { b } else { a });
    let up = h.iter().find(|p| p.0 > 0.0 && p.1 > 0.0).unwrap();
    println!("highest {top:?}, first above the floor {up:?}");
}

/// Started with the reference's strike velocities scaled by 0.8 or 1.2, the walk returns to the
/// same cycle: its 10th post-impact state is the nominal walk's to 2e-3 rad and 1e-4 m.
#[test]
fn closed_loop_returns_to_its_cycle_after_a_perturbed_start() {
    let (model, g) = gait();
    let table = g.feedforward_table(&model, 1e-3).unwrap();
    let settings = WalkSettings::default();
    let nominal = walk(&model, &g, &table, &settings);
    let (phi, dphi, _) = g.at(g.step_time());
    let q = equilibrium_coords(&model, &phi, &model.params().xi_rest).unwrap();
    for f in [0.8, 1.2] {
        let mut qd = Coords::zeros();
        for j in 0..NL {
            qd[j] = f * dphi[j];
        }
        let w = closed_loop::walk_from(&model, &g, &table, &settings, (q, qd), true);
        assert_eq!(w.end, closed_loop::WalkEnd::Done, "{f}");
        let (a, b) = (&w.steps[9].post.0, &nominal.steps[9].post.0);
        for j in 0..NL {
            assert!((a[j] - b[j]).abs() < 2e-3, "{f}: angle {j}");
            assert!((a[NL + j] - b[NL + j]).abs() < 1e-4, "{f}: xi {j}");
        }
    }
}
