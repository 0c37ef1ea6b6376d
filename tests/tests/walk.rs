//! The walking demo through the packaged PassiveExo5Walk.fmu: the Rust master of
//! exo_examples::passive_walk walks ten steps under the gait's PI + feed-forward controller, and
//! the walk is judged by the bounds (periodic post-impact states, even step lengths, the
//! swing foot's clearance, no foot below the floor, the energy balance, strikes at the planned
//! phase end) and by the figures README.md and docs/WALKING.md §11 print.

use std::path::Path;
use std::sync::OnceLock;

use exo_examples::passive_walk::{
    demo_walk, read_walk_table, run_walk, steps, Start, Step, WalkRun, GAINS, LEAD_IN_ROW, STRIKES,
    TABLE,
};
use exo_tests::built_fmu;
use fmu_core::passive_exo5::reference::FeedForwardRow;
use fmu_import::Fmu;

fn table() -> Vec<FeedForwardRow> {
    read_walk_table(&Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(TABLE)).unwrap()
}

/// The demo walk and its per-step summary, run once for the tests of this file.
fn demo() -> &'static (WalkRun, Vec<Step>) {
    static DEMO: OnceLock<(WalkRun, Vec<Step>)> = OnceLock::new();
    DEMO.get_or_init(|| {
        let fmu = Fmu::load(&built_fmu("PassiveExo5Walk")).unwrap();
        let run = demo_walk(&fmu, &table(), STRIKES).unwrap_or_else(|e| panic!("{e}"));
        let st = steps(&run);
        (run, st)
    })
}

/// The step time T of the table (s).
fn step_time() -> f64 {
    table().last().unwrap().t
}

fn spread(values: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = values.collect();
    v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
}

#[test]
fn the_gains_are_the_documented_ones() {
    // README.md and docs/WALKING.md §11: Kp = (360, 225, 100, 30, 105) N·m·s/rad, Ki = 10 Kp.
    assert_eq!(GAINS.kp, [360.0, 225.0, 100.0, 30.0, 105.0]);
    for j in 0..5 {
        assert_eq!(GAINS.ki[j], 10.0 * GAINS.kp[j]);
    }
    assert_eq!(GAINS.b_xi, [0.0; 5]);
}

#[test]
fn the_demo_walks_ten_strikes_alternating_the_legs() {
    let (run, st) = demo();
    assert_eq!(st.len(), 10);
    let n = run.series("n_strikes");
    let leg = run.series("stance_leg");
    assert_eq!(*n.last().unwrap(), 10.0);
    // n_strikes counts up by one at a time, and the stance leg changes at each strike.
    for i in 1..n.len() {
        assert!(n[i] == n[i - 1] || n[i] == n[i - 1] + 1.0, "row {i}");
        assert_eq!(leg[i] != leg[i - 1], n[i] != n[i - 1], "row {i}");
    }
    // The walk covers ten step lengths.
    let x = run.series("x_stance");
    assert!((x.last().unwrap() - 10.0 * st[9].step_length).abs() < 1e-3);
}

#[test]
fn the_post_impact_states_of_steps_5_to_10_repeat() {
    let (_, st) = demo();
    let late = &st[4..10];
    for j in 0..5 {
        let phi = spread(late.iter().map(|s| s.post.phi[j]));
        let xi = spread(late.iter().map(|s| s.post.xi[j]));
        // The bounds, and the figures docs/WALKING.md §11 gives (below 1e-4 rad and
        // 1e-6 m; measured 8.8e-5 rad at most, in phi[2], and 7.1e-7 m, in xi[4]).
        assert!(phi <= 1e-3, "phi[{}]: steps 5-10 spread {phi:e} rad", j + 1);
        assert!(xi <= 1e-4, "xi[{}]: steps 5-10 spread {xi:e} m", j + 1);
        assert!(
            phi < 1e-4,
            "phi[{}]: {phi:e} rad, documented below 1e-4",
            j + 1
        );
        assert!(xi < 1e-6, "xi[{}]: {xi:e} m, documented below 1e-6", j + 1);
    }
}

#[test]
fn the_post_impact_state_is_read_at_the_strike() {
    let (run, st) = demo();
    let (t, ts, ds, y) = (
        run.series("time"),
        run.series("t_strike"),
        run.series("double_support"),
        run.series("swing_y"),
    );
    let n = run.series("n_strikes");
    let phi1 = run.col("phi[1]");
    for s in st {
        let r = (0..n.len()).find(|&r| n[r] == s.step as f64).unwrap();
        // The communication point is the strike (or a nanosecond after it), in double support
        // with the rear foot on the floor, and its state is the summary's.
        assert!(
            t[r] - ts[r] >= 0.0 && t[r] - ts[r] <= 1.1e-9,
            "step {}",
            s.step
        );
        assert_eq!(ds[r], 1.0, "step {}", s.step);
        assert!(y[r].abs() < 1e-9, "step {}: rear ankle at {}", s.step, y[r]);
        assert_eq!(run.rows[r][phi1], s.post.phi[0]);
    }
}

#[test]
fn step_lengths_of_steps_5_to_10_agree_within_one_percent() {
    let (_, st) = demo();
    let l: Vec<f64> = st[4..10].iter().map(|s| s.step_length).collect();
    let mean = l.iter().sum::<f64>() / l.len() as f64;
    let rel = spread(l.iter().cloned()) / mean;
    assert!(rel <= 0.01, "step lengths {l:?}");
    // docs/WALKING.md §11: within 1e-4 of each other (measured 4.7e-5).
    assert!(rel < 1e-4, "{rel:e}");
}

#[test]
fn the_swing_foot_clears_the_floor_by_10_mm() {
    let (run, st) = demo();
    for s in st {
        assert!(
            s.clearance >= 0.010,
            "step {}: lowest swing_y {} m from 15 % to 85 % of the swing",
            s.step,
            s.clearance
        );
    }
    // The window is not empty: every step's clearance is a sample of swing_y.
    let y = run.series("swing_y");
    for s in st {
        assert!(y.contains(&s.clearance), "step {}", s.step);
    }
}

#[test]
fn no_lifted_foot_is_below_the_floor() {
    let (run, _) = demo();
    for name in ["swing_y", "y_rear"] {
        let low = run.series(name).into_iter().fold(f64::INFINITY, f64::min);
        assert!(low >= -1e-6, "{name} reaches {low} m");
    }
}

#[test]
fn the_energy_balance_closes() {
    let (run, _) = demo();
    let (e, w_in, w_diss, w_imp, e_spring) = (
        run.series("E_total"),
        run.series("W_in"),
        run.series("W_diss"),
        run.series("W_impact"),
        run.series("E_spring"),
    );
    let b0 = e[0] - w_in[0] + w_diss[0] + w_imp[0];
    let worst = (0..e.len())
        .map(|i| (e[i] - w_in[i] + w_diss[i] + w_imp[i] - b0).abs())
        .fold(0.0, f64::max);
    let scale = (0..e.len())
        .map(|i| {
            (e[i] - e[0])
                .abs()
                .max(w_in[i].abs())
                .max(w_diss[i])
                .max(w_imp[i])
                .max(e_spring[i])
        })
        .fold(0.0, f64::max);
    assert!(scale > 300.0, "energy scale {scale} J");
    assert!(
        worst <= 1e-6 * scale,
        "E_total - W_in + W_diss + W_impact drifts by {worst} J (scale {scale} J)"
    );
    // The strikes do book energy: about 0.98 J each.
    assert!(
        (w_imp.last().unwrap() - 9.77).abs() < 0.05,
        "{}",
        w_imp.last().unwrap()
    );
}

#[test]
fn each_strike_comes_within_a_millisecond_of_the_planned_phase_end() {
    let (_, st) = demo();
    let t_end = step_time();
    assert_eq!(t_end, 0.45);
    for s in st {
        assert!(
            (s.duration - t_end).abs() <= 1e-3,
            "step {}: strike at phase {} s, T = {t_end} s",
            s.step,
            s.duration
        );
    }
}

/// The per-step table of README.md and docs/WALKING.md §11: duration (ms), step length (mm),
/// double support (ms), clearance (mm), energy lost at the strike (J), spring energy (J), each
/// to the last digit printed.
const README_STEPS: [[f64; 6]; 10] = [
    [450.3, 531.3, 0.0, 22.4, 0.979, 26.6],
    [450.5, 531.4, 20.6, 36.4, 0.975, 35.4],
    [450.4, 531.3, 20.6, 36.4, 0.978, 35.4],
    [450.4, 531.3, 20.6, 36.4, 0.978, 35.4],
    [450.4, 531.3, 20.6, 36.4, 0.977, 35.4],
    [450.4, 531.3, 20.6, 36.4, 0.977, 35.4],
    [450.4, 531.3, 20.6, 36.4, 0.977, 35.4],
    [450.4, 531.3, 20.6, 36.4, 0.977, 35.4],
    [450.4, 531.3, 20.6, 36.4, 0.977, 35.4],
    [450.4, 531.3, 20.6, 36.4, 0.977, 35.4],
];

#[test]
fn the_per_step_table_is_the_documented_one() {
    let (_, st) = demo();
    let half = [0.05, 0.05, 0.05, 0.05, 0.0005, 0.05];
    for (s, want) in st.iter().zip(&README_STEPS) {
        let got = [
            s.duration * 1e3,
            s.step_length * 1e3,
            s.double_support * 1e3,
            s.clearance * 1e3,
            s.energy_lost,
            s.spring_energy,
        ];
        for c in 0..6 {
            assert!(
                (got[c] - want[c]).abs() <= half[c],
                "step {}, column {c}: {} against the documented {}",
                s.step,
                got[c],
                want[c]
            );
        }
    }
}

/// Without the lead-in, from the reference's mid-swing with the springs at rest in equilibrium,
/// the first strikes are off the planned phase end by several ms (docs/WALKING.md §11): the
/// start the demo uses is what makes the walk periodic from the first step.
#[test]
fn from_the_reference_start_the_first_strikes_are_off_by_milliseconds() {
    let fmu = Fmu::load(&built_fmu("PassiveExo5Walk")).unwrap();
    let run = run_walk(&fmu, &table(), &Start::Reference { row: LEAD_IN_ROW }, 3).unwrap();
    let st = steps(&run);
    let off: Vec<f64> = st.iter().map(|s| (s.duration - 0.45) * 1e3).collect();
    assert!(off[0] > 5.0 && off[1] < -3.0, "{off:?} ms");
}
