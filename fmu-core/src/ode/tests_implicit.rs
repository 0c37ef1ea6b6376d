//! Unit tests of the implicit TR-BDF2 stepper: order, stiff decay, tolerances, landing, step
//! budget, non-physical states, Jacobian reuse and saved states.

use super::tests::{Collapsing, Oscillator};
use super::*;
use crate::error::{IntegratorError, ModelError};
use nalgebra::{SVector, Vector1};

/// y1' = −y1², y2' = y1·y2 from (1, 1): y1 = 1/(1 + t), y2 = 1 + t (nonlinear and coupled).
struct Riccati;
impl OdeSystem<2> for Riccati {
    fn rhs(
        &mut self,
        _t: f64,
        x: &SVector<f64, 2>,
        dx: &mut SVector<f64, 2>,
    ) -> Result<(), ModelError> {
        dx[0] = -x[0] * x[0];
        dx[1] = x[0] * x[1];
        Ok(())
    }
}

fn riccati_exact(t: f64) -> SVector<f64, 2> {
    SVector::<f64, 2>::new(1.0 / (1.0 + t), 1.0 + t)
}

/// y' = −λ (y − cos t): stiff for large λ; its smooth solution is
/// (λ² cos t + λ sin t)/(λ² + 1), reached after a transient of 1/λ.
struct StiffCos {
    lambda: f64,
}
impl OdeSystem<1> for StiffCos {
    fn rhs(&mut self, t: f64, x: &Vector1<f64>, dx: &mut Vector1<f64>) -> Result<(), ModelError> {
        dx[0] = -self.lambda * (x[0] - t.cos());
        Ok(())
    }
}

fn stiff_cos_smooth(lambda: f64, t: f64) -> f64 {
    (lambda * lambda * t.cos() + lambda * t.sin()) / (lambda * lambda + 1.0)
}

fn settings(rtol: f64, atol: f64) -> AdaptiveSettings {
    AdaptiveSettings {
        rtol,
        atol,
        ..Default::default()
    }
}

/// The global error at t = 1 with fixed steps h = 1/n: a huge tolerance accepts every step,
/// max_step fixes it, and Newton is run to round-off.
fn fixed_step_error(n: u32) -> f64 {
    let h = 1.0 / n as f64;
    let s = AdaptiveSettings {
        rtol: 1e10,
        atol: 1e10,
        max_step: h,
        max_steps: 1_000_000,
    };
    let mut st = ImplicitStepper::new(s, &[1.0; 2], 0.0, SVector::<f64, 2>::new(1.0, 1.0)).unwrap();
    st.h_next = h;
    // 1e-24 in the norm scaled by 1e10: an absolute 1e-14.
    st.newton_tol = 1e-24;
    st.newton_max_it = 50;
    st.advance_to(&mut Riccati, 1.0).unwrap();
    assert_eq!(st.t(), 1.0);
    assert_eq!(st.stats().accepted, n as u64);
    assert_eq!(st.stats().rejected, 0);
    (st.x() - riccati_exact(1.0)).amax()
}

#[test]
fn tr_bdf2_reaches_second_order_on_a_nonlinear_problem() {
    let e = [
        fixed_step_error(10),
        fixed_step_error(20),
        fixed_step_error(40),
    ];
    for w in e.windows(2) {
        let p = (w[0] / w[1]).log2();
        assert!((1.9..2.2).contains(&p), "observed order {p}: errors {e:?}");
    }
}

#[test]
fn tr_bdf2_is_l_stable_a_long_step_on_a_stiff_decay_damps_it_to_nothing() {
    // One step of h = 1 on y' = −1e6 y (h·λ = −1e6): R(∞) = 0, so y(1) is ~1/(hλ)² of y(0).
    let s = AdaptiveSettings {
        rtol: 1e10,
        atol: 1e10,
        max_step: 1.0,
        max_steps: 10,
    };
    let mut st = ImplicitStepper::new(s, &[1.0], 0.0, Vector1::new(1.0)).unwrap();
    st.h_next = 1.0;
    st.advance_to(&mut StiffCos { lambda: 1e6 }, 1.0).unwrap();
    assert_eq!(st.stats().accepted, 1);
    // Started on y = 1 at t = 0, where the smooth solution is cos: after the step, cos(1) to
    // within the second-order error of a step of 1 on a solution that moves like cos.
    assert!(
        (st.x()[0] - stiff_cos_smooth(1e6, 1.0)).abs() < 1e-5,
        "{}",
        st.x()[0]
    );
    // The same from y = 2: the transient (y − cos t) is gone in the one step.
    let mut st = ImplicitStepper::new(s, &[1.0], 0.0, Vector1::new(2.0)).unwrap();
    st.h_next = 1.0;
    st.advance_to(&mut StiffCos { lambda: 1e6 }, 1.0).unwrap();
    assert!((st.x()[0] - stiff_cos_smooth(1e6, 1.0)).abs() < 1e-5);
}

#[test]
fn the_stiff_problem_takes_steps_the_smooth_solution_allows_and_stays_accurate() {
    // y' = −1e6 (y − cos t) over 10 s at rtol = atol = 1e-6: an explicit pair would need
    // about 10·1e6/3 steps for stability alone; this one follows cos t.
    let lambda = 1e6;
    let mut st =
        ImplicitStepper::new(settings(1e-6, 1e-6), &[1.0], 0.0, Vector1::new(1.0)).unwrap();
    let mut sys = StiffCos { lambda };
    let mut worst: f64 = 0.0;
    for i in 1..=100 {
        let t = i as f64 * 0.1;
        st.advance_to(&mut sys, t).unwrap();
        assert_eq!(st.t(), t);
        worst = worst.max((st.x()[0] - stiff_cos_smooth(lambda, t)).abs());
    }
    let s = *st.stats();
    assert!(worst < 1e-5, "error {worst}");
    assert!(s.accepted < 1500, "{s:?}");
    assert!(s.rejected < s.accepted / 10, "{s:?}");
    // Linear in x: the Jacobian never changes, so the first one serves the whole run.
    assert_eq!(st.counts().jacobians, 1, "{:?}", st.counts());
}

#[test]
fn tr_bdf2_meets_its_tolerance_on_problems_with_known_solutions() {
    for rtol in [1e-4, 1e-6, 1e-8] {
        let mut st = ImplicitStepper::new(
            settings(rtol, rtol),
            &[1.0; 2],
            0.0,
            SVector::<f64, 2>::new(1.0, 1.0),
        )
        .unwrap();
        let mut worst: f64 = 0.0;
        for i in 1..=50 {
            let t = i as f64 * 0.1;
            st.advance_to(&mut Riccati, t).unwrap();
            assert_eq!(st.t(), t, "must land exactly");
            let e = st.x() - riccati_exact(t);
            worst = worst.max((e[0] * (1.0 + t)).abs().max((e[1] / (1.0 + t)).abs()));
        }
        // The method advances with its second-order solution and holds each step's local
        // error to the tolerance: the global error is at most the sum, steps × rtol, and
        // shrinks like h² ∝ rtol^(2/3).
        let steps = st.stats().accepted as f64;
        assert!(
            worst < 2.0 * steps * rtol,
            "rtol {rtol}: relative error {worst}, {steps} steps"
        );
        assert!(
            worst < 20.0 * rtol.powf(2.0 / 3.0),
            "rtol {rtol}: relative error {worst}"
        );

        // The undamped oscillator x'' = −9x over 2.4 periods (max_step finite, as the models'
        // is, so that the saved words below are finite).
        let mut st = ImplicitStepper::new(
            settings(rtol, rtol),
            &[1.0; 2],
            0.0,
            SVector::<f64, 2>::new(1.0, 0.0),
        )
        .unwrap();
        let mut sys = Oscillator { w: 3.0 };
        let mut worst: f64 = 0.0;
        for i in 1..=100 {
            let t = i as f64 * 0.05;
            st.advance_to(&mut sys, t).unwrap();
            worst = worst.max((st.x()[0] - (3.0 * t).cos()).abs());
        }
        // Over 2.4 periods the local errors of a second-order method add up: the global error
        // grows like h² ∝ rtol^(2/3) (about 5·rtol^(2/3) here).
        assert!(
            worst < 10.0 * rtol.powf(2.0 / 3.0),
            "rtol {rtol}: oscillator error {worst}"
        );
    }
}

#[test]
fn tr_bdf2_lands_exactly_on_every_communication_point_and_honours_max_step() {
    let s = AdaptiveSettings {
        max_step: 0.013,
        ..settings(1e-6, 1e-6)
    };
    let mut st = ImplicitStepper::new(s, &[1.0; 2], 0.0, SVector::<f64, 2>::new(1.0, 1.0)).unwrap();
    for i in 1..=360 {
        let t = i as f64 * 7e-3;
        st.advance_to(&mut Riccati, t).unwrap();
        assert_eq!(st.t(), t);
    }
    // 2.52 s in steps of at most 0.013 s.
    assert!(st.stats().accepted >= (2.52f64 / 0.013).ceil() as u64);
    assert!((st.x() - riccati_exact(2.52)).amax() < 1e-4);
}

#[test]
fn tr_bdf2_max_steps_is_a_typed_error_and_the_state_stays_at_the_last_success() {
    let s = AdaptiveSettings {
        max_steps: 5,
        max_step: 1.0,
        ..settings(1e-10, 1e-10)
    };
    let mut st = ImplicitStepper::new(s, &[1.0; 2], 0.0, SVector::<f64, 2>::new(1.0, 0.0)).unwrap();
    match st.advance_to(&mut Oscillator { w: 3.0 }, 10.0).unwrap_err() {
        IntegratorError::MaxStepsExceeded { t, max_steps } => {
            assert_eq!(max_steps, 5);
            assert_eq!(t, st.t());
            assert!(t > 0.0 && t < 10.0);
        }
        other => panic!("unexpected {other:?}"),
    }
    // Through the driver's choice: code 6 builds it, the Integrator reports the same error.
    let mut i = Integrator::for_choice(
        SolverChoice::TrBdf2,
        &BS32,
        s,
        &[1.0; 2],
        0.0,
        SVector::<f64, 2>::new(1.0, 0.0),
    )
    .unwrap();
    assert_eq!(SolverChoice::from_code(6.0), Some(SolverChoice::TrBdf2));
    let Integrator::Implicit(st) = &mut i else {
        panic!("code 6 is the implicit stepper")
    };
    assert!(matches!(
        st.advance_to(&mut Oscillator { w: 3.0 }, 10.0),
        Err(IntegratorError::MaxStepsExceeded { .. })
    ));
}

#[test]
fn tr_bdf2_stops_with_a_typed_error_at_a_non_physical_state() {
    let mut st =
        ImplicitStepper::new(settings(1e-6, 1e-6), &[1.0], 0.0, Vector1::new(1.0)).unwrap();
    match st.advance_to(&mut Collapsing, 2.0).unwrap_err() {
        IntegratorError::Model {
            t,
            source: ModelError::NonPhysicalLength { .. },
        } => {
            assert!((t - 0.5).abs() < 1e-6, "stopped at {t}");
            assert!(st.x()[0] > 0.5);
        }
        other => panic!("unexpected {other:?}"),
    }
}

/// A Van der Pol oscillator, stiff (μ = 1000) and nonlinear: the Jacobian changes along the
/// solution, so it must be recomputed now and then, but not at every step.
struct VanDerPol;
impl OdeSystem<2> for VanDerPol {
    fn rhs(
        &mut self,
        _t: f64,
        x: &SVector<f64, 2>,
        dx: &mut SVector<f64, 2>,
    ) -> Result<(), ModelError> {
        dx[0] = x[1];
        dx[1] = 1000.0 * ((1.0 - x[0] * x[0]) * x[1] - x[0]);
        Ok(())
    }
}

#[test]
fn the_jacobian_is_reused_across_steps_and_calls_and_renewed_when_newton_slows() {
    let mut st = ImplicitStepper::new(
        settings(1e-6, 1e-6),
        &[1.0; 2],
        0.0,
        SVector::<f64, 2>::new(2.0, 0.0),
    )
    .unwrap();
    for i in 1..=100 {
        st.advance_to(&mut VanDerPol, i as f64 * 0.1).unwrap();
    }
    let (s, c) = (*st.stats(), *st.counts());
    // Against Dormand–Prince 5(4) at 1e-10 (stability-limited: some 10⁴ steps).
    let mut r = AdaptiveStepper::new(
        &DOPRI5,
        AdaptiveSettings {
            max_steps: 10_000_000,
            ..settings(1e-10, 1e-10)
        },
        &[1.0; 2],
        0.0,
        SVector::<f64, 2>::new(2.0, 0.0),
    )
    .unwrap();
    r.advance_to(&mut VanDerPol, 10.0).unwrap();
    let err = (st.x()[0] - r.x()[0]).abs();
    assert!(err < 5e-3, "x1 {} against {}", st.x()[0], r.x()[0]);
    assert!(s.accepted * 2 < r.stats().accepted, "{s:?} {:?}", r.stats());
    assert!(c.jacobians > 1, "the Jacobian must be renewed: {c:?}");
    assert!(
        c.jacobians * 5 < s.accepted,
        "reused over several steps: {c:?} {s:?}"
    );
    // Every evaluation is a Newton iteration, a Jacobian column, the initial step estimate, or
    // an evaluated first stage f(t, x): one per call (new inputs), and one before a Jacobian
    // where the first stage was the last step's k3; within a call the other steps start from
    // k3, and a retry after a rejection from the same first stage.
    let first_stages = s.rhs_evals - c.newton_iterations - 2 * c.jacobians - 1;
    assert!(
        (100..=100 + c.jacobians).contains(&first_stages),
        "{first_stages} first stages: {s:?} {c:?}"
    );
}

#[test]
fn tr_bdf2_save_and_restore_continue_bit_identically() {
    let s = AdaptiveSettings {
        max_step: 1.0,
        ..settings(1e-6, 1e-6)
    };
    let mut a = ImplicitStepper::new(s, &[1.0; 2], 0.0, SVector::<f64, 2>::new(2.0, 0.0)).unwrap();
    for i in 1..=7 {
        a.advance_to(&mut VanDerPol, i as f64 * 0.1).unwrap();
    }
    let snap = a.save();
    let mut words = Vec::new();
    Integrator::Implicit(a.clone()).save_words(&mut words);
    assert_eq!(words.len(), Integrator::<2>::WORDS);
    for i in 8..=30 {
        a.advance_to(&mut VanDerPol, i as f64 * 0.1).unwrap();
    }
    let mut b = ImplicitStepper::new(s, &[1.0; 2], 0.0, SVector::zeros()).unwrap();
    b.restore(&snap);
    let Some(Integrator::Implicit(mut c)) = Integrator::<2>::restore_words(&words, &[1.0; 2])
    else {
        panic!("kind 6 restores the implicit stepper")
    };
    for i in 8..=30 {
        b.advance_to(&mut VanDerPol, i as f64 * 0.1).unwrap();
        c.advance_to(&mut VanDerPol, i as f64 * 0.1).unwrap();
    }
    let bits = |v: &SVector<f64, 2>| v.map(f64::to_bits);
    for other in [&b, &c] {
        assert_eq!(bits(a.x()), bits(other.x()));
        assert_eq!(a.stats(), other.stats());
        assert_eq!(a.counts(), other.counts());
        assert_eq!(a.h_next().to_bits(), other.h_next().to_bits());
    }
    assert!(a.counts().jacobians > 1, "the run renews its Jacobian");
    // Garbage is refused.
    let mut bad = words.clone();
    bad[3 + 2] = 0.5; // accepted steps
    assert!(Integrator::<2>::restore_words(&bad, &[1.0; 2]).is_none());
    assert!(Integrator::<2>::restore_words(&words[1..], &[1.0; 2]).is_none());
}
