use super::*;
use crate::passive_exo5::reference::ReferenceMotion;
use crate::sim::Simulation;

/// The walker at the seed's first reference posture and velocities, links in equilibrium.
fn walker(edit: impl FnOnce(&mut Vec<f64>)) -> (PassiveExo5WalkSim, Vec<f64>) {
    let info = info();
    let mut values = info.start_values();
    let (phi, dphi, _) = ReferenceMotion::new().at(0.0);
    for i in 0..NL {
        values[vr::PHI as usize + i] = phi[i];
        values[vr::DPHI as usize + i] = dphi[i];
    }
    edit(&mut values);
    let mut sim = PassiveExo5WalkSim::new();
    sim.initialize(&mut values, 0.0, None).unwrap();
    (sim, values)
}

/// A stiff PD law on the seed's reference, its phase restarted at each strike and held at its
/// end after 0.36 s: not a gait (the walking gait is examples' business), a motion that strikes,
/// holds both feet down, lifts off and strikes again.
fn pd_torques(values: &[f64], t: f64) -> [f64; NL] {
    let s = (t - values[vr::T_STRIKE as usize]).clamp(0.0, 0.36);
    let (phi, dphi, _) = ReferenceMotion::new().at(s);
    let kp = [3000.0, 3000.0, 1500.0, 600.0, 2000.0];
    let kd = [300.0, 300.0, 100.0, 30.0, 150.0];
    std::array::from_fn(|i| {
        kp[i] * (phi[i] - values[vr::PHI as usize + i])
            + kd[i] * (dphi[i] - values[vr::DPHI as usize + i])
    })
}

fn balance(values: &[f64], e0: f64) -> f64 {
    values[vr::E_TOTAL as usize] - e0 - values[vr::W_IN as usize]
        + values[vr::W_DISS as usize]
        + values[vr::W_IMPACT as usize]
}

/// Steps the walker under [`pd_torques`] at 1 ms to `t_end`, calling `each` after every step.
fn run(sim: &mut PassiveExo5WalkSim, values: &mut [f64], t_end: f64, mut each: impl FnMut(&[f64])) {
    let derivs = vec![0.0; values.len()];
    let mut k = (sim.time() / 1e-3).round() as usize;
    while (k as f64) * 1e-3 < t_end - 1e-12 {
        let t = k as f64 * 1e-3;
        let tau = pd_torques(values, t);
        for i in 0..NL {
            values[vr::TAU as usize + i] = tau[i];
        }
        sim.do_step(values, (k + 1) as f64 * 1e-3, &derivs)
            .unwrap_or_else(|e| panic!("at t = {t}: {e}"));
        sim.step_outputs(values).unwrap();
        each(values);
        k += 1;
    }
}

#[test]
fn the_walker_strikes_holds_both_feet_lifts_off_and_the_energy_balance_closes() {
    let (mut sim, mut values) = walker(|v| {
        v[vr::SOLVER_RTOL as usize] = 1e-9;
    });
    let e0 = values[vr::E_TOTAL as usize];
    let (mut worst, mut scale) = (0.0f64, e0.abs());
    let (mut doubles, mut legs) = (0, [0; 2]);
    let mut last_double = 0.0;
    let mut lift_offs = 0;
    let mut t_prev = 0.0;
    run(&mut sim, &mut values, 0.44, |v| {
        let t = v[vr::T_LIFT_OFF as usize];
        if v[vr::DOUBLE_SUPPORT as usize] == 0.0 && last_double == 1.0 {
            // The lift-off came within the step that ended double support (at its start, too,
            // where the new inputs make it pending).
            assert!(
                t >= t_prev - 1e-12 && t <= t_prev + 1e-3 + 1e-12,
                "{t} after {t_prev}"
            );
            lift_offs += 1;
        }
        t_prev += 1e-3;
        worst = worst.max(balance(v, e0).abs());
        scale = scale
            .max(v[vr::W_IN as usize].abs())
            .max(v[vr::W_IMPACT as usize].abs());
        if v[vr::DOUBLE_SUPPORT as usize] == 1.0 && last_double == 0.0 {
            doubles += 1;
        }
        last_double = v[vr::DOUBLE_SUPPORT as usize];
        legs[v[vr::STANCE_LEG as usize] as usize - 1] += 1;
        assert!(v[vr::SWING_Y as usize] > -1e-6, "a foot below the floor");
    });
    assert_eq!(values[vr::N_STRIKES as usize], 1.0);
    assert!(doubles >= 1 && legs[0] > 0 && legs[1] > 0);
    assert!(lift_offs >= 1, "the rear foot lifts off");
    assert!(values[vr::W_IMPACT as usize] > 0.5, "the strike dissipates");
    println!("energy balance {worst:e} of {scale} J");
    assert!(worst <= 1e-6 * scale, "{worst:e} of {scale}");
}

#[test]
fn the_strike_map_is_the_impact_map_and_the_leg_exchange() {
    let (mut sim, mut values) = walker(|_| {});
    // The communication point just before the first strike.
    loop {
        let (before_sim, before) = (sim.clone(), values.clone());
        let t = sim.time();
        run(&mut sim, &mut values, t + 1e-3, |_| {});
        if values[vr::N_STRIKES as usize] == 1.0 {
            (sim, values) = (before_sim, before);
            break;
        }
    }
    assert_eq!(values[vr::N_STRIKES as usize], 0.0);
    let walk = sim.model().clone();
    let x: State = LAYOUT.read(&values);
    let (a5, v5) = walk.swing_ankle(&x).unwrap();
    assert!(a5.y > 0.0 && v5.y < 0.0);
    // Move the swing foot onto the floor along its velocity, then apply the map.
    let mut pre = x;
    let dt = -a5.y / v5.y;
    for i in 0..NQ {
        pre[i] += dt * x[NQ + i];
    }
    let u = [0.0; NU];
    let mut post = pre;
    walk.event_map(event::CONTACT, 0.5, &mut post, &u).unwrap();
    let (q, qd) = coords(&pre);
    let strike = impact::heel_strike(walk.leg_model(0), &q, &qd).unwrap();
    let mut ext = ExtCoords::zeros();
    ext.fixed_rows_mut::<NQ>(0).copy_from(&q);
    let expect = impact::relabel(
        walk.leg_model(0),
        &ExtState {
            q: ext,
            qd: strike.post.qd_plus,
        },
    );
    for i in 0..NQ {
        assert_eq!(post[i], expect.q[i], "coordinate {i}");
    }
    assert_eq!(post[I_LEG], 2.0);
    assert_eq!(post[I_STRIKES], 1.0);
    assert_eq!(post[I_T_STRIKE], 0.5);
    assert_eq!(post[I_X_STANCE], expect.q[IX0]);
    // Every hinge point keeps its world position: new A1..A5 are old A5..A1, the torso's top
    // stays. The new stance ankle is put on the floor: the old A5's height (here what the linear
    // move left, in the FMU the 1e-10 s of the located strike) is the only difference.
    let p_old = walk.leg_model(0).points(&q);
    let p_new = walk.leg_model(1).points(&coords(&post).0);
    let dy = p_old.a[4].y;
    assert!(dy.abs() < 1e-6, "{dy}");
    for (new, old) in [(0, 4), (1, 3), (2, 2), (3, 1), (4, 0), (5, 5)] {
        let d = p_new.a[new] + Vector2::new(post[I_X_STANCE], dy) - p_old.a[old];
        assert!(d.norm() < 1e-12, "A{} vs old A{}: {d}", new + 1, old + 1);
    }
    // Momentum: the floor's impulses at the two feet change it, and about the strike point only
    // the rear foot's does (the impulse assumption: no finite force acts in the instant).
    let (q_new, qd_new) = coords(&post);
    let (p0, h0) = impact::momenta(
        walk.leg_model(0),
        &q,
        &Vector2::zeros(),
        &impact::single_support_velocities(&qd),
        &p_old.a[4],
    );
    let (p1, h1) = impact::momenta(
        walk.leg_model(1),
        &q_new,
        &Vector2::zeros(),
        &impact::single_support_velocities(&qd_new),
        &Vector2::zeros(),
    );
    let stance = Vector2::new(post[I_IMPULSE], post[I_IMPULSE + 1]);
    let rear = Vector2::new(post[I_IMPULSE + 2], post[I_IMPULSE + 3]);
    let scale = p0.norm();
    assert!(
        (p1 - p0 - stance - rear).norm() < 1e-12 * scale,
        "{p0} {p1}"
    );
    let r_rear = Vector2::new(post[I_X_REAR] - post[I_X_STANCE], -dy);
    let dh = r_rear.x * rear.y - r_rear.y * rear.x;
    assert!((h1 - h0 - dh).abs() < 1e-12 * h0.abs(), "{h0} {h1} {dh}");
    assert!(
        stance.y > 0.0,
        "the floor pushes the new stance foot: {stance}"
    );
    // The energy that left is booked.
    let lost = post[I_W_IMPACT] - pre[I_W_IMPACT];
    let de = walk.total_energy(&pre).unwrap() - walk.total_energy(&post).unwrap();
    assert_eq!(lost, de);
    assert!(lost > 0.0);
    if strike.post.case == ImpactCase::RearFootLeaves && post[I_DOUBLE] == 0.0 {
        assert!((lost - strike.post.energy_loss).abs() < 1e-12 * lost);
    }
}

#[test]
fn the_momentum_rate_is_the_derivative_of_the_momentum() {
    let walk = PassiveExo5Walk::default();
    let (phi, dphi, _) = ReferenceMotion::new().at(0.2);
    let mut q = Coords::zeros();
    let mut qd = Coords::zeros();
    let mut qdd = Coords::zeros();
    for i in 0..NL {
        q[i] = phi[i];
        q[NL + i] = 0.08 + 0.002 * i as f64;
        qd[i] = dphi[i] + 0.3 * (i as f64).sin();
        qd[NL + i] = 0.05 * (i as f64 - 2.0);
        qdd[i] = 2.0 * (1.0 + i as f64).cos();
        qdd[NL + i] = 0.7 * (i as f64 - 1.5);
    }
    let p = |q: &Coords, qd: &Coords| {
        impact::momenta(
            walk.leg_model(0),
            q,
            &Vector2::zeros(),
            &impact::single_support_velocities(qd),
            &Vector2::zeros(),
        )
        .0
    };
    let h = 1e-6;
    let fd = (p(&(q + qd * h), &(qd + qdd * h)) - p(&(q - qd * h), &(qd - qdd * h))) / (2.0 * h);
    let rate = walk.momentum_rate(0, &q, &qd, &qdd);
    assert!((fd - rate).norm() < 1e-6 * rate.norm(), "{fd} vs {rate}");
}

#[test]
fn the_extra_springs_are_the_gradient_of_their_energy() {
    let s = ExtraSprings {
        torso_swing: (40.0, 0.2),
        rear_ankle: (70.0, 1.4),
    };
    let mut q = Coords::zeros();
    for i in 0..NQ {
        q[i] = 0.3 + 0.1 * i as f64;
    }
    for double in [false, true] {
        let t = s.torques(&q, double);
        for k in 0..NL {
            let mut a = q;
            let mut b = q;
            a[k] += 1e-6;
            b[k] -= 1e-6;
            let g = (s.energy(&a, double) - s.energy(&b, double)) / 2e-6;
            assert!((t[k] + g).abs() < 1e-6, "hinge {k}: {} vs {}", t[k], -g);
        }
    }
}

#[test]
fn asymmetric_physical_springs_keep_the_balance_and_the_leg_2_model_has_leg_2_springs() {
    let (mut sim, mut values) = walker(|v| {
        v[vr::SOLVER_RTOL as usize] = 1e-9;
        v[vr::C_HINGE as usize] = 40.0;
        v[vr::C_ANKLE2 as usize] = 25.0;
        v[vr::C_TORSO2 as usize] = 30.0;
        v[vr::PHI_REST_TORSO2 as usize] = 0.1;
        v[vr::C_HINGE as usize + 4] = 20.0;
        v[vr::C_HINGE as usize + 1] = 80.0;
    });
    let walk = sim.model().clone();
    let legs = [walk.leg_model(0).params(), walk.leg_model(1).params()];
    assert_eq!(legs[1].c_hinge, [25.0, 60.0, 30.0, 80.0, 30.0]);
    assert_eq!(legs[0].c_hinge, [40.0, 80.0, 30.0, 60.0, 20.0]);
    assert_eq!(walk.extra_springs(0).torso_swing, (30.0, 0.1));
    assert_eq!(walk.extra_springs(1).rear_ankle.0, 40.0);
    let e0 = values[vr::E_TOTAL as usize];
    let (mut worst, mut scale) = (0.0f64, e0.abs());
    run(&mut sim, &mut values, 0.40, |v| {
        worst = worst.max(balance(v, e0).abs());
        scale = scale.max(v[vr::W_IN as usize].abs());
    });
    assert_eq!(values[vr::N_STRIKES as usize], 1.0);
    assert!(worst <= 1e-6 * scale, "{worst:e} of {scale}");
}

#[test]
fn a_restore_before_the_strike_reproduces_the_run_bit_for_bit() {
    let (mut sim, mut values) = walker(|_| {});
    run(&mut sim, &mut values, 0.25, |_| {});
    assert_eq!(values[vr::N_STRIKES as usize], 0.0);
    let mut saved = Vec::new();
    sim.save_state(&mut saved);
    let values_saved = values.clone();
    let mut first = Vec::new();
    run(&mut sim, &mut values, 0.40, |v| first.push(v.to_vec()));
    assert!(values[vr::N_STRIKES as usize] == 1.0);
    sim.restore_state(&saved).unwrap();
    let mut values = values_saved;
    let mut second = Vec::new();
    run(&mut sim, &mut values, 0.40, |v| second.push(v.to_vec()));
    assert_eq!(first.len(), second.len());
    for (a, b) in first.iter().zip(&second) {
        assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
}

#[test]
fn bad_discrete_states_and_parameters_are_refused() {
    let mut x = State::zeros();
    x[I_LEG] = 3.0;
    assert!(Hybrid::of(&x).is_err());
    x[I_LEG] = 1.0;
    x[I_DOUBLE] = 0.5;
    assert!(Hybrid::of(&x).is_err());
    for (k, v) in [
        (vr::CLEARANCE_ARM, 0.0),
        (vr::C_ANKLE2, -1.0),
        (vr::PHI_REST_TORSO2, f64::NAN),
    ] {
        let mut values = info().start_values();
        values[k as usize] = v;
        assert!(PassiveExo5Walk::from_parameters(&values).is_err(), "{k}");
    }
}

#[test]
fn every_solver_locates_the_first_strike_at_the_same_time() {
    // No inputs from the default start: the swing foot comes down and strikes at about 0.052 s.
    let mut times = Vec::new();
    for solver in 0..=6 {
        let info = info();
        let mut values = info.start_values();
        values[vr::SOLVER as usize] = solver as f64;
        values[vr::SOLVER_MAX_STEP as usize] = 1e-4;
        let mut sim = PassiveExo5WalkSim::new();
        sim.initialize(&mut values, 0.0, Some(1e-8)).unwrap();
        let derivs = vec![0.0; values.len()];
        let mut k = 1;
        while values[vr::N_STRIKES as usize] == 0.0 && k <= 200 {
            sim.do_step(&mut values, k as f64 * 1e-3, &derivs)
                .unwrap_or_else(|e| panic!("solver {solver}: {e}"));
            k += 1;
        }
        assert_eq!(values[vr::N_STRIKES as usize], 1.0, "solver {solver}");
        times.push(values[vr::T_STRIKE as usize]);
    }
    println!("strike times {times:?}");
    let spread = times.iter().cloned().fold(f64::MIN, f64::max)
        - times.iter().cloned().fold(f64::MAX, f64::min);
    assert!((0.05..0.055).contains(&times[0]), "{times:?}");
    assert!(spread < 1e-6, "{times:?}");
}

/// The default experiment with no inputs (two strikes, double support, lift-off and a
/// touch-down in 1 s) stepped at `grid`, with the values at the end.
fn free_run(grid: &[f64]) -> Vec<f64> {
    let info = info();
    let mut values = info.start_values();
    let mut sim = PassiveExo5WalkSim::new();
    sim.initialize(&mut values, 0.0, Some(1e-10)).unwrap();
    let derivs = vec![0.0; values.len()];
    for &t in grid {
        sim.do_step(&mut values, t, &derivs)
            .unwrap_or_else(|e| panic!("to {t}: {e}"));
    }
    sim.step_outputs(&mut values).unwrap();
    values
}

#[test]
fn several_events_in_one_step_and_an_event_on_a_communication_point_are_each_handled_once() {
    let fine: Vec<f64> = (1..=1000).map(|k| k as f64 * 1e-3).collect();
    let a = free_run(&fine);
    assert!(
        a[vr::N_STRIKES as usize] >= 2.0,
        "the free run strikes twice"
    );
    // One communication step over the whole second: every event inside it.
    let b = free_run(&[1.0]);
    // A communication point exactly at the first strike, then on to 1 s.
    let t1 = free_run(&[0.06])[vr::T_STRIKE as usize];
    let c = free_run(&[t1, 1.0]);
    for (name, k) in [
        ("n_strikes", vr::N_STRIKES),
        ("stance_leg", vr::STANCE_LEG),
        ("double_support", vr::DOUBLE_SUPPORT),
    ] {
        assert_eq!(a[k as usize], b[k as usize], "{name}");
        assert_eq!(a[k as usize], c[k as usize], "{name}");
    }
    for (name, k, tol) in [
        ("t_strike", vr::T_STRIKE, 1e-6),
        ("x_stance", vr::X_STANCE, 1e-6),
        ("W_impact", vr::W_IMPACT, 1e-6),
        ("E_total", vr::E_TOTAL, 1e-6),
    ] {
        let scale = a[k as usize].abs().max(1.0);
        assert!(
            (a[k as usize] - b[k as usize]).abs() < tol * scale,
            "{name}: {} vs {}",
            a[k as usize],
            b[k as usize]
        );
        assert!(
            (a[k as usize] - c[k as usize]).abs() < tol * scale,
            "{name}: {} vs {}",
            a[k as usize],
            c[k as usize]
        );
    }
}
