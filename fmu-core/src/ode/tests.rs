//! Unit tests of the steppers: orders, exact landing, error handling, saved states.

use super::adaptive::{inv_cbrt, step_factor};
use super::*;
use crate::error::{IntegratorError, ModelError};
use nalgebra::SVector;
use nalgebra::Vector1;

#[test]
fn an_absolute_tolerance_of_zero_follows_the_relative_one_and_a_positive_one_is_kept() {
    let s = AdaptiveSettings::from_parameters(1e-10, 0.0, 0.01, 300.0);
    assert_eq!(
        (s.rtol, s.atol, s.max_step, s.max_steps),
        (1e-10, 1e-10, 0.01, 300)
    );
    let s = AdaptiveSettings::from_parameters(1e-6, 1e-8, 0.01, -3.0);
    assert_eq!((s.atol, s.max_steps), (1e-8, 0));
    assert!(s.validate().is_err(), "no step budget");
    let s = AdaptiveSettings::from_parameters(1e-6, 1e-3, 0.01, 3.0);
    assert_eq!(
        s.atol, 1e-3,
        "an explicit atol looser than rtol is the user's choice"
    );
}

#[test]
fn the_absolute_tolerance_of_each_component_is_atol_times_its_nominal() {
    let settings = AdaptiveSettings::from_parameters(1e-6, 0.0, 1.0, 100.0);
    let st = AdaptiveStepper::new(
        &DOPRI5,
        settings,
        &[1.0, 0.1, 10.0],
        0.0,
        SVector::<f64, 3>::zeros(),
    )
    .unwrap();
    assert_eq!(st.atol().as_slice(), &[1e-6, 1e-6 * 0.1, 1e-6 * 10.0]);
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(
            AdaptiveStepper::new(
                &DOPRI5,
                settings,
                &[1.0, bad, 1.0],
                0.0,
                SVector::<f64, 3>::zeros()
            )
            .is_err(),
            "nominal {bad}"
        );
    }
    // The nominal weights the error test: x' = -x from 1e-3 at rtol 1e-3 and atol 1e-6 is held
    // to an absolute error of 1e-6 with nominal 1, 1e-9 with nominal 1e-3, which takes more
    // steps: as many as atol 1e-9 takes with nominal 1.
    let steps = |atol: f64, nominal: f64| {
        let mut st = AdaptiveStepper::new(
            &BS32,
            AdaptiveSettings::from_parameters(1e-3, atol, 1.0, 100_000.0),
            &[nominal],
            0.0,
            Vector1::new(1e-3),
        )
        .unwrap();
        st.advance_to(&mut Decay { k: 1.0 }, 5.0).unwrap();
        st.stats().accepted
    };
    let (loose, scaled) = (steps(1e-6, 1.0), steps(1e-6, 1e-3));
    assert!(scaled > loose, "{scaled} vs {loose}");
    assert_eq!(scaled, steps(1e-9, 1.0));
}

#[test]
fn inverse_cube_root_is_accurate_over_its_range() {
    let mut worst: f64 = 0.0;
    let mut x: f64 = 1e-9;
    while x <= 1e9 {
        let exact = x.powf(-1.0 / 3.0);
        worst = worst.max((inv_cbrt(x) - exact).abs() / exact);
        x *= 1.0137;
    }
    assert!(worst < 2e-5, "worst relative error {worst:e}");
    assert_eq!(step_factor(2.0, 4, 0.2), 2f64.powf(-0.2));
    assert_eq!(step_factor(1e-12, 2, 1.0 / 3.0), 1e-12f64.powf(-1.0 / 3.0));
}

/// x' = −k x, x(0) = 1.
struct Decay {
    k: f64,
}
impl OdeSystem<1> for Decay {
    fn rhs(&mut self, _t: f64, x: &Vector1<f64>, dx: &mut Vector1<f64>) -> Result<(), ModelError> {
        dx[0] = -self.k * x[0];
        Ok(())
    }
}

/// Harmonic oscillator x'' = −w² x with known solution cos(w t).
pub(super) struct Oscillator {
    pub(super) w: f64,
}
impl OdeSystem<2> for Oscillator {
    fn rhs(
        &mut self,
        _t: f64,
        x: &SVector<f64, 2>,
        dx: &mut SVector<f64, 2>,
    ) -> Result<(), ModelError> {
        dx[0] = x[1];
        dx[1] = -self.w * self.w * x[0];
        Ok(())
    }
    const POSITIONS: usize = 1;
}

/// Error at t = 1 of the embedded method run with fixed steps of size h (no adaptivity):
/// a huge tolerance makes every step acceptable, and max_step fixes the step.
fn fixed_step_error(tab: &'static Tableau, h: f64) -> f64 {
    let settings = AdaptiveSettings {
        rtol: 1e10,
        atol: 1e10,
        max_step: h,
        max_steps: 1_000_000,
    };
    let mut st = AdaptiveStepper::new(tab, settings, &[1.0; _], 0.0, Vector1::new(1.0)).unwrap();
    st.h_next = h;
    let mut sys = Decay { k: 2.0 };
    st.advance_to(&mut sys, 1.0).unwrap();
    assert_eq!(st.t(), 1.0);
    (st.x()[0] - (-2.0f64).exp()).abs()
}

fn observed_order(e_coarse: f64, e_fine: f64) -> f64 {
    (e_coarse / e_fine).log2()
}

#[test]
fn dopri5_reaches_fifth_order_on_decay() {
    let p = observed_order(
        fixed_step_error(&DOPRI5, 0.1),
        fixed_step_error(&DOPRI5, 0.05),
    );
    assert!((p - 5.0).abs() < 0.3, "observed order {p}");
}

#[test]
fn bs32_reaches_third_order_on_decay() {
    let p = observed_order(
        fixed_step_error(&BS32, 0.05),
        fixed_step_error(&BS32, 0.025),
    );
    assert!((p - 3.0).abs() < 0.2, "observed order {p}");
}

#[test]
fn rk4_reaches_fourth_order_on_decay() {
    let err = |h: f64| {
        let mut st = Rk4Stepper::new(h, 0.0, Vector1::new(1.0)).unwrap();
        st.advance_to(&mut Decay { k: 2.0 }, 1.0).unwrap();
        assert_eq!(st.t(), 1.0);
        (st.x()[0] - (-2.0f64).exp()).abs()
    };
    let p = observed_order(err(0.1), err(0.05));
    assert!((p - 4.0).abs() < 0.2, "observed order {p}");
    assert_eq!(
        Rk4Stepper::<1>::new(0.1, 0.0, Vector1::new(1.0)).map(|_| ()),
        Ok(())
    );
}

#[test]
fn embedded_error_estimates_have_their_order() {
    // The error estimate of a pair of orders p(p̂) scales as h^(p̂+1) per step.
    for (tab, expected) in [(&DOPRI5, 5.0), (&BS32, 3.0)] {
        let est = |h: f64| {
            let settings = AdaptiveSettings {
                rtol: 1e10,
                atol: 1e10,
                max_step: h,
                max_steps: 10,
            };
            let mut st =
                AdaptiveStepper::new(tab, settings, &[1.0; _], 0.0, Vector1::new(1.0)).unwrap();
            let mut sys = Decay { k: 2.0 };
            st.eval(&mut sys, 0.0, &Vector1::new(1.0), 0).unwrap();
            let x = st.x;
            for i in 1..tab.stages {
                let mut xi = x;
                for j in 0..i {
                    xi += st.k[j] * (h * tab.a[i][j]);
                }
                st.eval(&mut sys, tab.c[i] * h, &xi, i).unwrap();
            }
            let mut e = 0.0;
            for j in 0..tab.stages {
                e += st.k[j][0] * h * tab.e[j];
            }
            e.abs()
        };
        let p = observed_order(est(0.1), est(0.05));
        assert!(
            (p - expected).abs() < 0.3,
            "{}: estimate order {p}",
            tab.name
        );
    }
}

#[test]
fn adaptive_meets_its_tolerance_on_problems_with_known_solutions() {
    for tab in [&DOPRI5, &BS32] {
        for rtol in [1e-4, 1e-6, 1e-8] {
            // Stable decay over 5 time constants: the global relative error stays within a
            // small multiple of the tolerance (it grows with the number of steps, not
            // exponentially).
            let settings = AdaptiveSettings {
                rtol,
                atol: 1e-14,
                ..Default::default()
            };
            let mut st =
                AdaptiveStepper::new(tab, settings, &[1.0; _], 0.0, Vector1::new(1.0)).unwrap();
            let mut sys = Decay { k: 1.0 };
            let mut worst_rel: f64 = 0.0;
            for i in 1..=50 {
                let t = i as f64 * 0.1;
                st.advance_to(&mut sys, t).unwrap();
                assert_eq!(st.t(), t, "must land exactly");
                worst_rel = worst_rel.max((st.x()[0] / (-t).exp() - 1.0).abs());
            }
            assert!(
                worst_rel < 10.0 * rtol,
                "{} rtol {rtol}: decay relative error {worst_rel}",
                tab.name
            );

            // Undamped oscillator over 2.4 periods: local errors accumulate over the
            // hundreds of steps, so the global error is a modest multiple of the tolerance.
            let settings = AdaptiveSettings {
                rtol,
                atol: rtol,
                ..Default::default()
            };
            let mut st = AdaptiveStepper::new(
                tab,
                settings,
                &[1.0; _],
                0.0,
                SVector::<f64, 2>::new(1.0, 0.0),
            )
            .unwrap();
            let w = 3.0;
            let mut sys = Oscillator { w };
            let mut worst: f64 = 0.0;
            for i in 1..=100 {
                let t = i as f64 * 0.05;
                st.advance_to(&mut sys, t).unwrap();
                assert_eq!(st.t(), t, "must land exactly");
                worst = worst.max((st.x()[0] - (w * t).cos()).abs());
            }
            assert!(
                worst < 50.0 * rtol,
                "{} rtol {rtol}: oscillator global error {worst}",
                tab.name
            );
        }
    }
}

/// A nonlinear mechanical system whose accelerations depend on positions and velocities,
/// with a first-order extra state (like the models' energy integrals): x = (q1, q2, v1, v2,
/// w), q1'' = −sin q1 − 1.5 v1 + v1 v2 − 0.2 q2, q2'' = −q2³ − 2 v2 + 0.5 v1², w' = v1² + q2
/// (the velocity terms strong enough that a wrong velocity weight shows in the order).
struct Mech {
    /// Every stage state the stepper asked for, when recording.
    seen: Option<Vec<SVector<f64, 5>>>,
}
impl OdeSystem<5> for Mech {
    fn rhs(
        &mut self,
        _t: f64,
        x: &SVector<f64, 5>,
        dx: &mut SVector<f64, 5>,
    ) -> Result<(), ModelError> {
        if let Some(seen) = &mut self.seen {
            seen.push(*x);
        }
        let (q1, q2, v1, v2) = (x[0], x[1], x[2], x[3]);
        dx[0] = v1;
        dx[1] = v2;
        dx[2] = -q1.sin() - 1.5 * v1 + v1 * v2 - 0.2 * q2;
        dx[3] = -q2 * q2 * q2 - 2.0 * v2 + 0.5 * v1 * v1;
        dx[4] = v1 * v1 + q2;
        Ok(())
    }
    const POSITIONS: usize = 2;
}

const MECH_X0: [f64; 5] = [1.0, 0.5, 0.0, 0.3, 0.0];

fn mech_run(
    tab: &'static Tableau,
    settings: AdaptiveSettings,
    h0: f64,
) -> (SVector<f64, 5>, Stats) {
    let x0 = SVector::<f64, 5>::from(MECH_X0);
    let mut st = AdaptiveStepper::new(tab, settings, &[1.0; _], 0.0, x0).unwrap();
    st.h_next = h0;
    st.advance_to(&mut Mech { seen: None }, 2.0).unwrap();
    (*st.x(), *st.stats())
}

fn mech_reference() -> SVector<f64, 5> {
    let tight = AdaptiveSettings {
        rtol: 1e-13,
        atol: 1e-13,
        ..Default::default()
    };
    mech_run(&DOPRI5, tight, 0.0).0
}

/// The observed order of each component of a Nyström pair at fixed steps `h` and `h/2` on the
/// mechanical test system (a huge tolerance accepts every step, max_step fixes it), with
/// `evals(accepted)` the evaluations the pair must have made for that many steps.
fn nystrom_orders(tab: &'static Tableau, h: f64, evals: fn(u64) -> u64) -> [f64; 5] {
    let reference = mech_reference();
    let err = |h: f64| {
        let fixed = AdaptiveSettings {
            rtol: 1e10,
            atol: 1e10,
            max_step: h,
            max_steps: 1_000_000,
        };
        let (x, stats) = mech_run(tab, fixed, h);
        assert_eq!(stats.rhs_evals, evals(stats.accepted), "{}", tab.name);
        (x - reference).abs()
    };
    let (coarse, fine) = (err(h), err(h / 2.0));
    std::array::from_fn(|i| observed_order(coarse[i], fine[i]))
}

/// Every component of `nystrom_orders` within 0.3 of 3.
fn assert_third_order(tab: &'static Tableau, h: f64, evals: fn(u64) -> u64) {
    for (i, p) in nystrom_orders(tab, h, evals).iter().enumerate() {
        assert!(
            (p - 3.0).abs() < 0.3,
            "{} component {i}: observed order {p}",
            tab.name
        );
    }
}

/// A stepper of `tab` on the mechanical test system, after three fixed steps of 0.1 s in
/// one call, and every stage state it evaluated.
fn three_recorded_steps(tab: &'static Tableau) -> (AdaptiveStepper<5>, Mech) {
    let mut sys = Mech {
        seen: Some(Vec::new()),
    };
    let fixed = AdaptiveSettings {
        rtol: 1e10,
        atol: 1e10,
        max_step: 0.1,
        max_steps: 100,
    };
    let mut st =
        AdaptiveStepper::new(tab, fixed, &[1.0; _], 0.0, SVector::<f64, 5>::from(MECH_X0)).unwrap();
    st.h_next = 0.1;
    st.advance_to(&mut sys, 0.3).unwrap();
    (st, sys)
}

#[test]
fn rkn32_reaches_third_order_on_a_nonlinear_mechanical_system() {
    // FSAL: 3 new stages a step. Positions, velocities and the first-order state each
    // converge at third order.
    assert_third_order(&RKN32, 0.04, |steps| 1 + 3 * steps);
}

#[test]
fn rkn32_evaluates_stages_two_and_three_at_one_position() {
    let (_, sys) = three_recorded_steps(&RKN32);
    let seen = sys.seen.unwrap();
    // f(x0), then three stages per step.
    assert_eq!(seen.len(), 1 + 3 * 3);
    for step in 0..3 {
        let (s2, s3) = (seen[1 + 3 * step], seen[2 + 3 * step]);
        assert_eq!(
            s2.fixed_rows::<2>(0),
            s3.fixed_rows::<2>(0),
            "step {step}: positions"
        );
        assert_ne!(
            s2.fixed_rows::<2>(2),
            s3.fixed_rows::<2>(2),
            "step {step}: velocities"
        );
    }
}

/// A Nyström pair meets its tolerance at 1e-4, 1e-6 and 1e-8 on the mechanical test system,
/// costs more at a tighter one, and refuses a system without positions.
fn assert_meets_its_tolerance_and_refuses_a_first_order_system(tab: &'static Tableau) {
    let reference = mech_reference();
    let mut last_evals = 0;
    for rtol in [1e-4, 1e-6, 1e-8] {
        let settings = AdaptiveSettings {
            rtol,
            atol: rtol,
            ..Default::default()
        };
        let (x, stats) = mech_run(tab, settings, 0.0);
        let worst = (x - reference).abs().max();
        assert!(
            worst < 50.0 * rtol,
            "{} rtol {rtol}: global error {worst}",
            tab.name
        );
        assert!(
            stats.rhs_evals > last_evals,
            "a tighter tolerance costs more"
        );
        last_evals = stats.rhs_evals;
    }
    let mut st = AdaptiveStepper::new(
        tab,
        AdaptiveSettings::default(),
        &[1.0; _],
        0.0,
        Vector1::new(1.0),
    )
    .unwrap();
    assert!(matches!(
        st.advance_to(&mut Decay { k: 1.0 }, 1.0),
        Err(IntegratorError::InvalidSettings { .. })
    ));
    assert_eq!(st.t(), 0.0);
}

#[test]
fn rkn32_meets_its_tolerance_and_refuses_a_first_order_system() {
    assert_meets_its_tolerance_and_refuses_a_first_order_system(&RKN32);
}

#[test]
fn kn32_reaches_third_order_on_a_nonlinear_mechanical_system() {
    // The first stage of each step (after the first, evaluated before the loop) is
    // evaluated after the step before, within one call: three evaluations a step. Position 0
    // has a small error coefficient at t = 2 (its error nearly cancels): it is in its
    // asymptotic range only from about h = 0.01 (observed orders 2.0, 2.7, 2.9 from h = 0.04
    // on; the other components are at 3.0 throughout).
    assert_third_order(&KN32, 0.01, |steps| 3 * steps);
}

#[test]
fn kn32_puts_its_third_stage_at_the_new_position_and_defers_the_next_first_stage() {
    let (mut st, mut sys) = three_recorded_steps(&KN32);
    // f(x0); stages 2 and 3 of each step; the first stage of steps 2 and 3; none after the
    // call's last step: the next call evaluates it (with whatever inputs hold then).
    let seen = sys.seen.take().unwrap();
    assert_eq!(seen.len(), 1 + 2 + 3 + 3);
    assert!(st.fsal_stage().is_none());
    let x_after = *st.x();
    sys.seen = Some(Vec::new());
    st.advance_to(&mut sys, 0.4).unwrap();
    let next = sys.seen.take().unwrap();
    assert_eq!(
        next[0], x_after,
        "the next call starts by evaluating its first stage"
    );
    let firsts: Vec<_> = [seen[3], seen[6], next[0]].into();
    for (step, first) in firsts.iter().enumerate() {
        let s3 = seen[2 + 3 * step];
        assert_eq!(
            s3.fixed_rows::<2>(0),
            first.fixed_rows::<2>(0),
            "step {step}: the third stage is at the new position, bit for bit"
        );
        assert_ne!(
            s3.fixed_rows::<2>(2),
            first.fixed_rows::<2>(2),
            "step {step}: with other velocities"
        );
    }
}

#[test]
fn kn32_meets_its_tolerance_and_refuses_a_first_order_system() {
    assert_meets_its_tolerance_and_refuses_a_first_order_system(&KN32);
}

#[test]
fn a_proposal_within_a_tenth_of_the_rest_lands_in_one_step_but_never_beyond_max_step() {
    let loose = AdaptiveSettings {
        rtol: 1e-3,
        atol: 1e-3,
        ..Default::default()
    };
    for (max_step, steps) in [(f64::INFINITY, 1), (0.095, 2)] {
        let settings = AdaptiveSettings { max_step, ..loose };
        let mut st =
            AdaptiveStepper::new(&BS32, settings, &[1.0; _], 0.0, Vector1::new(1.0)).unwrap();
        st.h_next = 0.095;
        st.advance_to(&mut Decay { k: 1.0 }, 0.1).unwrap();
        assert_eq!(st.t(), 0.1);
        assert_eq!(st.stats().accepted, steps, "max_step {max_step}");
    }
    // A proposal short of the rest by more than a tenth takes two steps.
    let mut st = AdaptiveStepper::new(&BS32, loose, &[1.0; _], 0.0, Vector1::new(1.0)).unwrap();
    st.h_next = 0.09;
    st.advance_to(&mut Decay { k: 1.0 }, 0.1).unwrap();
    assert_eq!(st.stats().accepted, 2);
}

#[test]
fn intervals_of_max_step_each_take_one_step_however_time_rounds() {
    // t accumulates by max_step, so the rest of an interval is often a few ulps more than
    // max_step: the step must still land (a proposal within 1e-12 relative of the rest
    // takes the rest), not leave a sliver or a zero-length step behind.
    for (pair, max_step, comm, calls) in [
        (&BS32, 1e-3, 1e-3, 1000),
        (&BS32, 1e-4, 1e-3, 200),
        (&BS32, 0.1, 0.1, 100),
        (&DOPRI5, 1e-3, 1e-3, 1000),
    ] {
        let settings = AdaptiveSettings {
            rtol: 1e-3,
            atol: 1e-3,
            max_step,
            max_steps: 1000,
        };
        let mut st =
            AdaptiveStepper::new(pair, settings, &[1.0; _], 0.0, Vector1::new(1.0)).unwrap();
        // The first call starts from the initial-step estimate; count from the second.
        st.advance_to(&mut Decay { k: 0.1 }, comm).unwrap();
        let first = st.stats().accepted;
        for k in 2..=calls {
            st.advance_to(&mut Decay { k: 0.1 }, k as f64 * comm)
                .unwrap();
        }
        let per_call = (comm / max_step).round() as u64;
        assert_eq!(
            st.stats().accepted - first,
            (calls - 1) * per_call,
            "{} max_step {max_step} interval {comm}",
            pair.name
        );
    }
}

#[test]
fn a_step_shortened_to_land_keeps_the_proposal_it_was_shortened_from() {
    let loose = AdaptiveSettings {
        rtol: 1e-3,
        atol: 1e-3,
        ..Default::default()
    };
    let mut st = AdaptiveStepper::new(&BS32, loose, &[1.0; _], 0.0, Vector1::new(1.0)).unwrap();
    st.h_next = 0.3;
    // A sliver of 0.01 s: its own error says "grow by 5" (0.05 s); the 0.3 s proposal stands.
    st.advance_to(&mut Decay { k: 1.0 }, 0.01).unwrap();
    assert_eq!(st.h_next(), 0.3);
}

/// The classical two-stage Runge–Kutta–Nyström method of order 3 for q'' = a(q) (c_2 = 2/3,
/// ā_21 = 2/9, b̄ = (1/4, 1/4), b = (1/4, 3/4)), not FSAL, with Euler as its embedded
/// method: a user tableau, so it takes the general stepper and the non-FSAL Nyström path.
static RKN3_CLASSICAL: Tableau = Tableau {
    name: "classical RKN3",
    stages: 2,
    a: [
        [0.0; 7],
        [2.0 / 3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0; 7],
        [0.0; 7],
        [0.0; 7],
        [0.0; 7],
        [0.0; 7],
    ],
    b: [1.0 / 4.0, 3.0 / 4.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    e: [1.0 / 4.0 - 1.0, 3.0 / 4.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    c: [0.0, 2.0 / 3.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    order: 3,
    embedded_order: 1,
    fsal: false,
    nystrom: Some(Nystrom {
        abar: [
            [0.0; 7],
            [2.0 / 9.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0; 7],
            [0.0; 7],
            [0.0; 7],
            [0.0; 7],
            [0.0; 7],
        ],
        bbar: [1.0 / 4.0, 1.0 / 4.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    }),
};

/// The pendulum q'' = −sin q, x = (q, v).
struct Pendulum;
impl OdeSystem<2> for Pendulum {
    fn rhs(
        &mut self,
        _t: f64,
        x: &SVector<f64, 2>,
        dx: &mut SVector<f64, 2>,
    ) -> Result<(), ModelError> {
        dx[0] = x[1];
        dx[1] = -x[0].sin();
        Ok(())
    }
    const POSITIONS: usize = 1;
}

#[test]
fn a_user_nystrom_tableau_without_fsal_reaches_its_order() {
    let x0 = SVector::<f64, 2>::new(1.2, 0.0);
    let tight = AdaptiveSettings {
        rtol: 1e-13,
        atol: 1e-13,
        ..Default::default()
    };
    let mut r = AdaptiveStepper::new(&DOPRI5, tight, &[1.0; _], 0.0, x0).unwrap();
    r.advance_to(&mut Pendulum, 3.0).unwrap();
    let err = |h: f64| {
        let fixed = AdaptiveSettings {
            rtol: 1e10,
            atol: 1e10,
            max_step: h,
            max_steps: 1_000_000,
        };
        let mut st = AdaptiveStepper::new(&RKN3_CLASSICAL, fixed, &[1.0; _], 0.0, x0).unwrap();
        st.h_next = h;
        st.advance_to(&mut Pendulum, 3.0).unwrap();
        assert_eq!(st.t(), 3.0);
        (st.x() - r.x()).abs()
    };
    let (coarse, fine) = (err(0.05), err(0.025));
    for i in 0..2 {
        let p = observed_order(coarse[i], fine[i]);
        assert!((p - 3.0).abs() < 0.3, "component {i}: observed order {p}");
    }
}

#[test]
fn tighter_tolerance_costs_more_and_is_more_accurate() {
    let run = |rtol: f64| {
        let settings = AdaptiveSettings {
            rtol,
            atol: rtol,
            ..Default::default()
        };
        let mut st = AdaptiveStepper::new(
            &DOPRI5,
            settings,
            &[1.0; _],
            0.0,
            SVector::<f64, 2>::new(1.0, 0.0),
        )
        .unwrap();
        st.advance_to(&mut Oscillator { w: 3.0 }, 5.0).unwrap();
        ((st.x()[0] - 15.0f64.cos()).abs(), st.stats().rhs_evals)
    };
    let (e1, n1) = run(1e-5);
    let (e2, n2) = run(1e-9);
    assert!(e2 < e1 && n2 > n1, "{e1} {n1} {e2} {n2}");
}

#[test]
fn max_steps_is_a_typed_error_and_state_stays_at_last_success() {
    let settings = AdaptiveSettings {
        rtol: 1e-12,
        atol: 1e-12,
        max_step: 1.0,
        max_steps: 5,
    };
    let mut st = AdaptiveStepper::new(
        &DOPRI5,
        settings,
        &[1.0; _],
        0.0,
        SVector::<f64, 2>::new(1.0, 0.0),
    )
    .unwrap();
    let err = st.advance_to(&mut Oscillator { w: 3.0 }, 10.0).unwrap_err();
    match err {
        IntegratorError::MaxStepsExceeded { t, max_steps } => {
            assert_eq!(max_steps, 5);
            assert_eq!(t, st.t());
            assert!(t > 0.0 && t < 10.0);
        }
        other => panic!("unexpected {other:?}"),
    }
}

/// A system whose state becomes non-physical when x < 0.5 (like a collapsing spring).
pub(super) struct Collapsing;
impl OdeSystem<1> for Collapsing {
    fn rhs(&mut self, _t: f64, x: &Vector1<f64>, dx: &mut Vector1<f64>) -> Result<(), ModelError> {
        if x[0] <= 0.5 {
            return Err(ModelError::NonPhysicalLength {
                link: 1,
                value: x[0],
            });
        }
        dx[0] = -1.0;
        Ok(())
    }
}

#[test]
fn a_non_physical_state_is_a_typed_error_not_a_continuation() {
    let mut st = AdaptiveStepper::new(
        &DOPRI5,
        AdaptiveSettings::default(),
        &[1.0; _],
        0.0,
        Vector1::new(1.0),
    )
    .unwrap();
    let err = st.advance_to(&mut Collapsing, 2.0).unwrap_err();
    match err {
        IntegratorError::Model {
            t,
            source: ModelError::NonPhysicalLength { .. },
        } => {
            assert!((t - 0.5).abs() < 1e-6, "stopped at {t}");
            assert!(st.x()[0] > 0.5);
        }
        other => panic!("unexpected {other:?}"),
    }
    let mut rk = Rk4Stepper::new(0.01, 0.0, Vector1::new(1.0)).unwrap();
    assert!(matches!(
        rk.advance_to(&mut Collapsing, 2.0),
        Err(IntegratorError::Model { .. })
    ));
}

#[test]
fn save_and_restore_continue_bit_identically() {
    let settings = AdaptiveSettings {
        rtol: 1e-7,
        atol: 1e-9,
        ..Default::default()
    };
    let mut a = AdaptiveStepper::new(
        &DOPRI5,
        settings,
        &[1.0; _],
        0.0,
        SVector::<f64, 2>::new(1.0, 0.0),
    )
    .unwrap();
    let mut sys = Oscillator { w: 3.0 };
    a.advance_to(&mut sys, 0.7).unwrap();
    let snap = a.save();
    a.advance_to(&mut sys, 2.0).unwrap();
    let mut b = AdaptiveStepper::new(
        &DOPRI5,
        settings,
        &[1.0; _],
        0.0,
        SVector::<f64, 2>::zeros(),
    )
    .unwrap();
    b.restore(&snap);
    b.advance_to(&mut sys, 2.0).unwrap();
    assert_eq!(a.x(), b.x());
    assert_eq!(a.stats(), b.stats());
    assert_eq!(a.h_next(), b.h_next());
}

#[test]
fn integrator_words_round_trip_and_refuse_garbage() {
    let settings = AdaptiveSettings {
        rtol: 1e-7,
        atol: 1e-9,
        max_step: 1.0,
        ..Default::default()
    };
    let mut sys = Oscillator { w: 3.0 };
    for mut i in [
        Integrator::Adaptive(
            AdaptiveStepper::new(
                &BS32,
                settings,
                &[1.0; _],
                0.0,
                SVector::<f64, 2>::new(1.0, 0.0),
            )
            .unwrap(),
        ),
        Integrator::Adaptive(
            AdaptiveStepper::new(
                &RKN32,
                settings,
                &[1.0; _],
                0.0,
                SVector::<f64, 2>::new(1.0, 0.0),
            )
            .unwrap(),
        ),
        Integrator::Adaptive(
            AdaptiveStepper::new(
                &KN32,
                settings,
                &[1.0; _],
                0.0,
                SVector::<f64, 2>::new(1.0, 0.0),
            )
            .unwrap(),
        ),
        Integrator::Rk4(Rk4Stepper::new(1e-3, 0.0, SVector::<f64, 2>::new(1.0, 0.0)).unwrap()),
        Integrator::Implicit(
            ImplicitStepper::new(settings, &[1.0; _], 0.0, SVector::<f64, 2>::new(1.0, 0.0))
                .unwrap(),
        ),
    ] {
        let advance = |i: &mut Integrator<2>, sys: &mut Oscillator, t: f64| match i {
            Integrator::Adaptive(st) => st.advance_to(sys, t).unwrap(),
            Integrator::Rk4(st) => st.advance_to(sys, t).unwrap(),
            Integrator::Implicit(st) => st.advance_to(sys, t).unwrap(),
        };
        advance(&mut i, &mut sys, 0.3);
        let mut w = Vec::new();
        i.save_words(&mut w);
        assert_eq!(w.len(), Integrator::<2>::WORDS);
        let mut j = Integrator::<2>::restore_words(&w, &[1.0; 2]).unwrap();
        advance(&mut i, &mut sys, 0.9);
        advance(&mut j, &mut sys, 0.9);
        let (a, b) = match (&i, &j) {
            (Integrator::Adaptive(a), Integrator::Adaptive(b)) => {
                assert!(std::ptr::eq(a.method(), b.method()), "method changed");
                (*a.x(), *b.x())
            }
            (Integrator::Rk4(a), Integrator::Rk4(b)) => (*a.x(), *b.x()),
            (Integrator::Implicit(a), Integrator::Implicit(b)) => {
                assert_eq!(a.counts(), b.counts());
                (*a.x(), *b.x())
            }
            _ => panic!("kind changed"),
        };
        assert_eq!(a, b);
        assert_eq!(i.stats(), j.stats());
        let mut bad = w.clone();
        bad[0] = 7.0;
        assert!(Integrator::<2>::restore_words(&bad, &[1.0; 2]).is_none());
        assert!(Integrator::<2>::restore_words(&w[1..], &[1.0; 2]).is_none());
        // The accepted-step counter, which must be an integer.
        let accepted = if matches!(i, Integrator::Implicit(_)) {
            2 + 3
        } else {
            2 * 2 + 4
        };
        let mut bad = w.clone();
        bad[accepted] = 0.5;
        assert!(Integrator::<2>::restore_words(&bad, &[1.0; 2]).is_none());
    }
}

#[test]
fn bad_settings_and_targets_are_refused() {
    let bad = AdaptiveSettings {
        rtol: f64::NAN,
        ..Default::default()
    };
    assert!(AdaptiveStepper::new(&DOPRI5, bad, &[1.0; _], 0.0, Vector1::new(1.0)).is_err());
    let bad = AdaptiveSettings {
        max_steps: 0,
        ..Default::default()
    };
    assert!(AdaptiveStepper::new(&DOPRI5, bad, &[1.0; _], 0.0, Vector1::new(1.0)).is_err());
    let mut st = AdaptiveStepper::new(
        &DOPRI5,
        AdaptiveSettings::default(),
        &[1.0],
        1.0,
        Vector1::new(1.0),
    )
    .unwrap();
    assert!(matches!(
        st.advance_to(&mut Decay { k: 1.0 }, 0.5),
        Err(IntegratorError::InvalidTarget { .. })
    ));
    assert!(st.advance_to(&mut Decay { k: 1.0 }, f64::NAN).is_err());
    assert!(Rk4Stepper::new(0.0, 0.0, Vector1::new(1.0)).is_err());
}

#[test]
fn landing_on_many_communication_points_is_exact() {
    let mut st = AdaptiveStepper::new(
        &BS32,
        AdaptiveSettings::default(),
        &[1.0; _],
        0.0,
        Vector1::new(1.0),
    )
    .unwrap();
    let mut sys = Decay { k: 1.0 };
    for i in 1..=360 {
        let t = i as f64 * 1e-3;
        st.advance_to(&mut sys, t).unwrap();
        assert_eq!(st.t(), t);
    }
    assert!((st.x()[0] - (-0.36f64).exp()).abs() < 1e-6);
}
