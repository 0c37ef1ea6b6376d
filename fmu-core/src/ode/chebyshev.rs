//! A stabilized explicit pair for mechanical models with one stiff, strongly damped mode: the
//! seven-stage second-order Runge–Kutta–Chebyshev method [`RKC72`] (van der Houwen and
//! Sommeijer's recurrence, written out as a Butcher tableau) with an error estimate of its own
//! local error.
//!
//! Why: a model whose Jacobian has a large negative real eigenvalue λ (KneeExo4Bar in stance:
//! the stiction branch of the foot friction law acts as a viscous damper of about 90·F_n N·s/m,
//! λ ≈ −3·10⁴ s⁻¹) limits every classical explicit pair to h |λ| below its real stability
//! boundary, 2.5 for Bogacki–Shampine 3(2), 3.3 for Dormand–Prince 5(4): tens of steps per
//! millisecond whatever the tolerance. A Chebyshev method spends its stages on the length of
//! the stability interval instead of on the order: with s = 7 stages and damping ε = 2/13 its
//! stability polynomial R(z) stays within |R| ≤ 1 on [−32.3, 0] (the undamped bound is 32.9;
//! the damping keeps |R| below 1 inside the interval, so stiff components decay), against
//! 2.5 for the three evaluations of a Bogacki–Shampine step.
//!
//! The coefficients (bench/rkc_coefficients.py derives them, the tests below check them): w₀ = 1 + ε/s², w₁ = T_s′(w₀)/T_s″(w₀), b_j = T_j″(w₀)/T_j′(w₀)² (b₀ = b₁ = b₂),
//! a_j = 1 − b_j T_j(w₀); Y₁ = Y₀ + b₁w₁ h F₀ and Y_j = (1 − μ_j − ν_j) Y₀ + μ_j Y_{j−1} +
//! ν_j Y_{j−2} + μ̃_j h F_{j−1} − a_{j−1} μ̃_j h F₀ with μ_j = 2 b_j w₀/b_{j−1},
//! ν_j = −b_j/b_{j−2}, μ̃_j = 2 b_j w₁/b_{j−1}; stage i of the tableau is Y_i, the new state Y₇.
//! Second order for nonlinear problems (Σb = 1, Σ b c = 1/2).
//!
//! The error estimate h Σ e_j F_j uses the same seven stages. It satisfies Σ e = 0 and
//! Σ e c = 0 (so it is O(h³), the order of the method's own local error) and Σ e A c =
//! b A c − 1/6, so that on y′ = λy it equals the method's local error R(z) − e^z to leading
//! order (its Σ e c² = −0.1439 is then within 0.4 % of the local error's b c² − 1/3 = −0.1434
//! as well, so the same holds for nonlinear problems). The remaining freedom minimizes its
//! largest amplification of a stiff component, max |E(z)| over z in [−32.3, −1]: 4.5 (an Euler
//! estimate would give 31). The step control treats it as a 3(2) pair's estimate (exponent 1/3).
//!
//! Not FSAL: with new inputs at every communication step the first stage is evaluated anew at
//! each step anyway, so seven stages cost seven evaluations per step either way.
//!
//! It is `solver = 7` of every model (a saved FMU state records it as kind 7) and no model's
//! `solver = 0`: second order, it pays only at loose accuracy (docs/DESIGN.md).

use super::Tableau;

/// The seven-stage second-order Runge–Kutta–Chebyshev method with damping 2/13 and its own
/// local-error estimate (see the module notes): real stability interval [−32.3, 0], seven
/// right-hand-side evaluations per step.
pub static RKC72: Tableau = Tableau {
    name: "Runge-Kutta-Chebyshev 2, 7 stages",
    stages: 7,
    a: [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.015866081958069787, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [
            -0.06406335924078407,
            0.12772694712905155,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            -0.28236545455470863,
            0.3015026045980799,
            0.1502794672370711,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            -0.6060022990175589,
            0.47462257448541645,
            0.3147689381983394,
            0.1333470255778448,
            0.0,
            0.0,
            0.0,
        ],
        [
            -1.0186128695062284,
            0.644298610171038,
            0.47971685975359807,
            0.27040290042964255,
            0.12909788382715287,
            0.0,
            0.0,
        ],
        [
            -1.5114613394802212,
            0.8103241802401369,
            0.6422363412871139,
            0.4064204473427876,
            0.25817740247315707,
            0.1273181191344779,
            0.0,
        ],
    ],
    b: [
        -2.077857464479968,
        0.9726682269731429,
        0.8013993547932103,
        0.5398435935396035,
        0.3850037313750725,
        0.25262238185578223,
        0.1263201759431569,
    ],
    e: [
        -0.20860721680675656,
        -0.696056334141936,
        0.12320703010649615,
        0.43069632792548546,
        0.7612561004783832,
        0.04377198318125552,
        -0.4542678907429276,
    ],
    c: [
        0.0,
        0.015866081958069787,
        0.06366358788826748,
        0.1694166172804424,
        0.3167362392440418,
        0.504903384675203,
        0.7330151509974521,
    ],
    order: 2,
    embedded_order: 2,
    fsal: false,
    nystrom: None,
};

#[cfg(test)]
mod tests {
    use nalgebra::Vector1;

    use super::*;
    use crate::error::ModelError;
    use crate::ode::{AdaptiveSettings, AdaptiveStepper, OdeSystem, Stepper};

    /// R(z) of the propagated solution and E(z) of the estimate on y′ = λy, z = hλ.
    fn polys(z: f64) -> (f64, f64) {
        let t = &RKC72;
        let mut y = [0.0; 7];
        for i in 0..t.stages {
            y[i] = 1.0 + z * (0..i).map(|j| t.a[i][j] * y[j]).sum::<f64>();
        }
        let r = 1.0 + z * (0..7).map(|j| t.b[j] * y[j]).sum::<f64>();
        let e = z * (0..7).map(|j| t.e[j] * y[j]).sum::<f64>();
        (r, e)
    }

    #[test]
    fn the_tableau_is_consistent_and_second_order_with_a_third_order_estimate() {
        let t = &RKC72;
        let sum = |v: &[f64]| v.iter().sum::<f64>();
        for i in 0..7 {
            assert!((sum(&t.a[i][..i]) - t.c[i]).abs() < 1e-15, "row {i}");
        }
        let bc: f64 = (0..7).map(|j| t.b[j] * t.c[j]).sum();
        assert!((sum(&t.b) - 1.0).abs() < 1e-14 && (bc - 0.5).abs() < 1e-14);
        let ec: f64 = (0..7).map(|j| t.e[j] * t.c[j]).sum();
        assert!(sum(&t.e).abs() < 1e-14 && ec.abs() < 1e-14);
        // On y′ = λy the estimate is the local error R(z) − e^z to leading order (z³).
        for z in [-1e-2, -1e-3] {
            let (r, e) = polys(z);
            let local = r - f64::exp(z);
            assert!(
                (e / local - 1.0).abs() < 0.05,
                "z = {z}: {e} against {local}"
            );
        }
    }

    #[test]
    fn the_real_stability_interval_reaches_32_and_the_estimate_stays_small_on_it() {
        for k in 0..=3220 {
            let z = -0.01 * k as f64;
            let (r, e) = polys(z);
            assert!(r.abs() <= 1.0 + 1e-12, "|R({z})| = {}", r.abs());
            if z < -1.0 {
                assert!(e.abs() < 4.6, "|E({z})| = {}", e.abs());
            }
        }
        assert!(polys(-33.0).0.abs() > 1.0);
    }

    /// y′ = −k (y − cos t) − sin t: the solution from y(0) = 1 is cos t, and −k the eigenvalue.
    struct StiffCosine {
        k: f64,
    }

    impl OdeSystem<1> for StiffCosine {
        fn rhs(
            &mut self,
            t: f64,
            x: &Vector1<f64>,
            dx: &mut Vector1<f64>,
        ) -> Result<(), ModelError> {
            dx[0] = -self.k * (x[0] - t.cos()) - t.sin();
            Ok(())
        }
    }

    fn run(k: f64, rtol: f64, t_end: f64) -> (f64, u64) {
        let settings = AdaptiveSettings {
            rtol,
            atol: rtol,
            max_step: 0.01,
            max_steps: 1_000_000,
        };
        let mut st =
            AdaptiveStepper::new(&RKC72, settings, &[1.0], 0.0, Vector1::new(1.0)).unwrap();
        let mut sys = StiffCosine { k };
        // Communication points of 1 ms, as the FMU steps.
        let n = (t_end / 1e-3).round() as usize;
        let mut err: f64 = 0.0;
        for i in 1..=n {
            let t = i as f64 * 1e-3;
            st.advance_to(&mut sys, t).unwrap();
            err = err.max((st.x()[0] - t.cos()).abs());
        }
        (err, st.stats().accepted + st.stats().rejected)
    }

    #[test]
    fn a_stiff_problem_takes_about_one_step_per_millisecond_where_bs32_needs_twelve() {
        // h |λ| = 30 at 1 ms: inside the interval [−32.3, 0], far outside Bogacki–Shampine's.
        let (err, steps) = run(3.0e4, 1e-6, 0.5);
        assert!(err < 1e-6, "error {err}");
        assert!(steps < 600, "{steps} steps for 500 communication steps");
    }

    #[test]
    fn the_method_converges_with_second_order_on_a_smooth_problem() {
        let err = |h: f64| {
            let settings = AdaptiveSettings {
                rtol: 1e10,
                atol: 1e10,
                max_step: h,
                max_steps: 1_000_000,
            };
            // y′ = −y²: y = 1/(1 + t).
            struct Quadratic;
            impl OdeSystem<1> for Quadratic {
                fn rhs(
                    &mut self,
                    _t: f64,
                    x: &Vector1<f64>,
                    dx: &mut Vector1<f64>,
                ) -> Result<(), ModelError> {
                    dx[0] = -x[0] * x[0];
                    Ok(())
                }
            }
            let mut st =
                AdaptiveStepper::new(&RKC72, settings, &[1.0], 0.0, Vector1::new(1.0)).unwrap();
            let mut t = 0.0;
            while t < 1.0 - 1e-12 {
                t = (t + h).min(1.0);
                st.advance_to(&mut Quadratic, t).unwrap();
            }
            (st.x()[0] - 0.5).abs()
        };
        let p = (err(0.1) / err(0.05)).log2();
        assert!((p - 2.0).abs() < 0.2, "observed order {p}");
    }
}
