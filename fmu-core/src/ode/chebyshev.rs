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
//! No model's `solver = 0` runs it yet: a saved FMU state records the method as a kind number
//! (ode/saved.rs), which has none for this pair, so a restored instance would continue with
//! Bogacki–Shampine 3(2).

use super::Tableau;

/// The seven-stage second-order Runge–Kutta–Chebyshev method with damping 2/13 and its own
/// local-error estimate (see the module notes): real stability interval [−32.3, 0], seven
/// right-hand-side evaluations per step.
pub static RKC72: Tableau = Tableau {
    name: "Runge-Kutta-Chebyshev 2, 7 stages",
    stages: 7,
    a: [
        [0.00000000000000000e+00, 0.00000000000000000e+00, 0.00000000000000000e+00, 0.00000000000000000e+00, 0.00000000000000000e+00, 0.00000000000000000e+00, 0.00000000000000000e+00],
        [1.58660819580697873e-02, 0.00000000000000000e+00, 0.00000000000000000e+00, 0.00000000000000000e+00, 0.00000000000000000e+00, 0.00000000000000000e+00, 0.00000000000000000e+00],
        [-6.40633592407840735e-02, 1.27726947129051555e-01, 0.00000000000000000e+00, 0.00000000000000000e+00, 0.00000000000000000e+00, 0.00000000000000000e+00, 0.00000000000000000e+00],
        [-2.82365454554708628e-01, 3.01502604598079926e-01, 1.50279467237071113e-01, 0.00000000000000000e+00, 0.00000000000000000e+00, 0.00000000000000000e+00, 0.00000000000000000e+00],
        [-6.06002299017558865e-01, 4.74622574485416449e-01, 3.14768938198339399e-01, 1.33347025577844808e-01, 0.00000000000000000e+00, 0.00000000000000000e+00, 0.00000000000000000e+00],
        [-1.01861286950622842e+00, 6.44298610171037955e-01, 4.79716859753598068e-01, 2.70402900429642545e-01, 1.29097883827152871e-01, 0.00000000000000000e+00, 0.00000000000000000e+00],
        [-1.51146133948022121e+00, 8.10324180240136860e-01, 6.42236341287113932e-01, 4.06420447342787594e-01, 2.58177402473157069e-01, 1.27318119134477908e-01, 0.00000000000000000e+00],
    ],
    b: [-2.07785746447996811e+00, 9.72668226973142924e-01, 8.01399354793210339e-01, 5.39843593539603539e-01, 3.85003731375072489e-01, 2.52622381855782230e-01, 1.26320175943156893e-01],
    e: [-2.08607216806756562e-01, -6.96056334141936017e-01, 1.23207030106496154e-01, 4.30696327925485456e-01, 7.61256100478383213e-01, 4.37719831812555180e-02, -4.54267890742927616e-01],
    c: [0.00000000000000000e+00, 1.58660819580697873e-02, 6.36635878882674811e-02, 1.69416617280442411e-01, 3.16736239244041817e-01, 5.04903384675203015e-01, 7.33015150997452070e-01],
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
            assert!((e / local - 1.0).abs() < 0.05, "z = {z}: {e} against {local}");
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
        fn rhs(&mut self, t: f64, x: &Vector1<f64>, dx: &mut Vector1<f64>) -> Result<(), ModelError> {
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
        let mut st = AdaptiveStepper::new(&RKC72, settings, 0.0, Vector1::new(1.0)).unwrap();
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
                fn rhs(&mut self, _t: f64, x: &Vector1<f64>, dx: &mut Vector1<f64>) -> Result<(), ModelError> {
                    dx[0] = -x[0] * x[0];
                    Ok(())
                }
            }
            let mut st = AdaptiveStepper::new(&RKC72, settings, 0.0, Vector1::new(1.0)).unwrap();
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
