//! Design of PassiveExo5's hinge torsion springs (docs/MODEL.md §1.4, docs/ASSIST.md §1): the
//! stiffness `c_hinge[i]` and rest angle `phi_rest[i]` of each hinge that minimise the human's
//! effort along the reference single-support motion (docs/MODEL.md §1.6).
//!
//! # The human's torque
//! The springs are part of the model and the input `tau` is what the human applies, so the
//! human's torque along the reference is the inverse-dynamics feed-forward of
//! `fmu_core::passive_exo5::reference::feedforward_table` for the parameter set in question.
//! Every cost here is evaluated from that table (1 ms rows over the 0.36 s phase, trapezoid rule),
//! not from a formula in the design variables: the optimizer treats the inverse dynamics as a
//! black box, and [`closed_form`] is the independent check.
//!
//! # The cost
//! J_tau2 = ∫ Σ_i τ_i² dt (N²·m²·s), the squared human torque: what the FMU's `J_tau2` output
//! integrates and what the assistance criterion of docs/ASSIST.md compares. It is smooth and
//! convex in the spring torques, so the optimum is unique where a spring is used. The positive
//! and negative work, the metabolic proxy, peak and RMS torque are reported beside it
//! ([`Costs`]) but not minimised: the work terms have kinks at τ φ̇ = 0.
//!
//! # Bounds ([`C_MAX`], [`REST_MIN_DEG`], [`REST_MAX_DEG`])
//! - 0 ≤ c_hinge ≤ 100 N·m/rad. A passive spring has no negative stiffness, so c ≥ 0. The upper
//!   bound is what a torsion spring worn at a joint can offer: at 100 N·m/rad a deflection of
//!   one radian (about the largest joint excursion of the reference, the swing knee's 63°)
//!   already gives 100 N·m, the order of the largest joint torques of walking, which the frame,
//!   the cuffs and the skin under them must carry. Without the bound the least squares takes
//!   several times that at the stance ankle and knee, springs that would carry the joint rather
//!   than assist it.
//! - Rest angles within each joint's range of motion, in the model's relative angles (§1.1):
//!   ankle 30° dorsiflexion to 50° plantarflexion (φ_1 in [60°, 140°]); stance knee straight to
//!   140° flexion (φ_2 in [0°, 140°]); between the thighs at most 150° either way (a hip's 120°
//!   flexion plus the other's 30° extension; φ_3 in [−150°, 150°]); swing knee 140° flexion to
//!   straight (φ_4 in [−140°, 0°], flexion is negative on the swing side); torso to stance thigh
//!   from 120° hip flexion to 30° extension (φ_5 in [−120°, 30°]). A rest angle the joint cannot
//!   reach would be a permanent preload, which a spring mounted on the joint cannot have.
//! - The link springs (`k_link`, `xi_rest`) are left alone: the inverse dynamics holds them at
//!   static equilibrium, where they pass the load along the link and take no part in the hinge
//!   torques, so they cannot change the human's torque.
//!
//! # The optimizer
//! argmin's L-BFGS (More–Thuente line search) per hinge over unconstrained u ∈ R² mapped onto
//! the box by p = lo + (hi − lo)(1 − cos u)/2, which is smooth and reaches both bounds; gradients
//! by central differences of the cost (step 1e-6 in u); three starts per hinge ([`optimize`] says
//! why). The human torque of hinge i is affine in
//! (c_i, c_i φ_rest,i) (the hinge spring enters only hinge i's equation, and the link springs'
//! equilibrium does not depend on c), so J_tau2 is a convex quadratic per hinge in those variables
//! and [`closed_form`] solves it exactly over the same bounds: the tests require the two to agree.

use argmin::core::{CostFunction, Error, Executor, Gradient, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use fmu_core::passive_exo5::reference::{feedforward_table, FeedForwardRow};
use fmu_core::passive_exo5::{Params, PassiveExo5, NL};

/// Largest hinge-spring stiffness in N·m/rad (module docs, Bounds).
pub const C_MAX: f64 = 100.0;
/// Smallest rest angle per hinge in degrees (each joint's range of motion, module docs).
pub const REST_MIN_DEG: [f64; NL] = [60.0, 0.0, -150.0, -140.0, -120.0];
/// Largest rest angle per hinge in degrees.
pub const REST_MAX_DEG: [f64; NL] = [140.0, 140.0, 150.0, 0.0, 30.0];
/// Length of the single-support phase in s and the row spacing of the feed-forward table.
pub const T_END: f64 = 0.36;
/// Row spacing of the feed-forward table in s.
pub const DT: f64 = 1e-3;

/// A spring design: stiffness (N·m/rad) and rest angle (rad) per hinge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Design {
    /// c_hinge[1..5] in N·m/rad.
    pub c_hinge: [f64; NL],
    /// phi_rest[1..5] in rad.
    pub phi_rest: [f64; NL],
}

impl Design {
    /// No hinge springs (the rest angles do not matter; upright).
    pub fn none() -> Self {
        Design {
            c_hinge: [0.0; NL],
            phi_rest: [std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0, 0.0],
        }
    }

    /// The design of a parameter set.
    pub fn of(p: &Params) -> Self {
        Design {
            c_hinge: p.c_hinge,
            phi_rest: p.phi_rest,
        }
    }

    /// `base` with this design's hinge springs.
    pub fn apply(&self, base: &Params) -> Params {
        Params {
            c_hinge: self.c_hinge,
            phi_rest: self.phi_rest,
            ..*base
        }
    }

    /// Whether every value is within the bounds (with `slack` in the same units).
    pub fn within_bounds(&self, slack: f64) -> bool {
        (0..NL).all(|i| {
            let r = self.phi_rest[i].to_degrees();
            self.c_hinge[i] >= -slack
                && self.c_hinge[i] <= C_MAX + slack
                && r >= REST_MIN_DEG[i] - slack
                && r <= REST_MAX_DEG[i] + slack
        })
    }
}

/// The human's effort along the reference motion for one design; integrals over the 0.36 s
/// phase by the trapezoid rule on the 1 ms rows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Costs {
    /// ∫ τ_i² dt per hinge, N²·m²·s.
    pub j_tau2: [f64; NL],
    /// RMS torque per hinge, N·m: sqrt(∫ τ_i² dt / 0.36 s).
    pub rms: [f64; NL],
    /// Largest |τ_i| per hinge, N·m.
    pub peak: [f64; NL],
    /// Positive work per hinge, ∫ max(τ_i φ̇_i, 0) dt, J.
    pub w_pos: [f64; NL],
    /// Negative work per hinge as a magnitude, ∫ max(−τ_i φ̇_i, 0) dt, J.
    pub w_neg: [f64; NL],
}

impl Costs {
    /// J_tau2 = ∫ Σ τ_i² dt, N²·m²·s (the criterion).
    pub fn j_tau2_total(&self) -> f64 {
        self.j_tau2.iter().sum()
    }
    /// Σ positive work, J.
    pub fn w_pos_total(&self) -> f64 {
        self.w_pos.iter().sum()
    }
    /// Σ negative work (magnitude), J.
    pub fn w_neg_total(&self) -> f64 {
        self.w_neg.iter().sum()
    }
    /// Metabolic proxy W_pos/0.25 + W_neg/1.2 in J: muscle's efficiency is about 25 % doing
    /// positive work and −120 % absorbing it.
    pub fn metabolic(&self) -> f64 {
        self.w_pos_total() / 0.25 + self.w_neg_total() / 1.2
    }
}

/// The human's torque along the reference for `params`: the feed-forward table's rows.
pub fn human_torque(params: &Params) -> Result<Vec<FeedForwardRow>, String> {
    let model = PassiveExo5::new(*params).map_err(|e| e.to_string())?;
    feedforward_table(&model, T_END, DT).map_err(|e| e.to_string())
}

/// The costs of the torques in `rows` (trapezoid rule).
pub fn costs_of(rows: &[FeedForwardRow]) -> Costs {
    let mut c = Costs {
        j_tau2: [0.0; NL],
        rms: [0.0; NL],
        peak: [0.0; NL],
        w_pos: [0.0; NL],
        w_neg: [0.0; NL],
    };
    for w in rows.windows(2) {
        let h = w[1].t - w[0].t;
        for i in 0..NL {
            let (a, b) = (w[0].tau[i], w[1].tau[i]);
            let (pa, pb) = (a * w[0].dphi[i], b * w[1].dphi[i]);
            c.j_tau2[i] += 0.5 * h * (a * a + b * b);
            c.w_pos[i] += 0.5 * h * (pa.max(0.0) + pb.max(0.0));
            c.w_neg[i] += 0.5 * h * ((-pa).max(0.0) + (-pb).max(0.0));
        }
    }
    let span = rows.last().map_or(0.0, |r| r.t) - rows.first().map_or(0.0, |r| r.t);
    for i in 0..NL {
        c.rms[i] = (c.j_tau2[i] / span).sqrt();
        c.peak[i] = rows.iter().map(|r| r.tau[i].abs()).fold(0.0, f64::max);
    }
    c
}

/// The costs of `design` on `base` from the inverse dynamics.
pub fn evaluate(base: &Params, design: &Design) -> Result<Costs, String> {
    Ok(costs_of(&human_torque(&design.apply(base))?))
}

/// The design with hinge `i`'s spring at the unconstrained point `u` = (u_c, u_r) and no other
/// spring: p = lo + (hi − lo)(1 − cos u)/2 for c in [0, C_MAX] and the rest angle in the range of
/// motion.
fn design_at(i: usize, u: &[f64]) -> Design {
    let map = |lo: f64, hi: f64, u: f64| lo + (hi - lo) * 0.5 * (1.0 - u.cos());
    let mut d = Design::none();
    d.c_hinge[i] = map(0.0, C_MAX, u[0]);
    d.phi_rest[i] = map(
        REST_MIN_DEG[i].to_radians(),
        REST_MAX_DEG[i].to_radians(),
        u[1],
    );
    d
}

/// ∫ τ_i² dt of hinge `i` as a function of its spring's unconstrained variables, for argmin.
struct Problem {
    base: Params,
    hinge: usize,
}

impl Problem {
    fn j(&self, u: &[f64]) -> Result<f64, Error> {
        evaluate(&self.base, &design_at(self.hinge, u))
            .map(|c| c.j_tau2[self.hinge])
            .map_err(Error::msg)
    }
}

impl CostFunction for Problem {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Self::Param) -> Result<f64, Error> {
        self.j(u)
    }
}

impl Gradient for Problem {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, u: &Self::Param) -> Result<Vec<f64>, Error> {
        const H: f64 = 1e-6;
        let mut g = vec![0.0; u.len()];
        let mut v = u.clone();
        for k in 0..u.len() {
            v[k] = u[k] + H;
            let jp = self.j(&v)?;
            v[k] = u[k] - H;
            let jm = self.j(&v)?;
            v[k] = u[k];
            g[k] = (jp - jm) / (2.0 * H);
        }
        Ok(g)
    }
}

/// The result of [`optimize`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Optimum {
    /// The best design found.
    pub design: Design,
    /// Its J_tau2 in N²·m²·s.
    pub j_tau2: f64,
    /// L-BFGS iterations taken over all hinges and starts.
    pub iterations: u64,
}

/// Rest-angle starts of [`optimize`], as fractions of each hinge's range of motion.
pub const REST_STARTS: [f64; 3] = [0.1, 0.5, 0.9];

/// Minimises J_tau2 over the bounded design space with argmin's L-BFGS, the rest of `base`
/// held.
///
/// Hinge i's spring enters only hinge i's equation, so J_tau2 = Σ_i ∫ τ_i² dt splits into five
/// problems in (c_i, φ_rest,i), solved one at a time. In these variables a problem is not convex:
/// with c_i = 0 the rest angle does not matter, and wherever the slope ∂J/∂c_i at c_i = 0 is
/// positive, (0, φ_rest) is a local minimum of the bounded problem (the swing knee has such
/// rest angles). So each hinge starts from c = C_MAX/2 and rest angles at 10 %, 50 % and 90 % of
/// its range, and the best of the three is kept.
pub fn optimize(base: &Params) -> Result<Optimum, String> {
    let mut best = Design::none();
    let mut iterations = 0;
    for hinge in 0..NL {
        let mut hinge_best: Option<(f64, Design)> = None;
        for f in REST_STARTS {
            let solver = LBFGS::new(MoreThuenteLineSearch::new(), 7)
                .with_tolerance_grad(1e-8)
                .and_then(|s| s.with_tolerance_cost(1e-14))
                .map_err(|e| e.to_string())?;
            // u = π/2 is the middle of the range, u = acos(1 − 2f) the fraction f.
            let u0 = vec![std::f64::consts::FRAC_PI_2, (1.0 - 2.0 * f).acos()];
            let res = Executor::new(Problem { base: *base, hinge }, solver)
                .configure(|s| s.param(u0).max_iters(200))
                .run()
                .map_err(|e| e.to_string())?;
            let state = res.state();
            iterations += state.get_iter();
            let u = state
                .get_best_param()
                .ok_or("the optimizer returned no parameter")?;
            let j = state.get_best_cost();
            match hinge_best {
                Some((jb, _)) if jb <= j => {}
                _ => hinge_best = Some((j, design_at(hinge, u))),
            }
        }
        let (_, d) = hinge_best.expect("three starts");
        // A spring of a millionth of the bound does nothing: no spring, and then the rest angle
        // is meaningless, so it is Design::none's.
        if d.c_hinge[hinge] > 1e-6 * C_MAX {
            best.c_hinge[hinge] = d.c_hinge[hinge];
            best.phi_rest[hinge] = d.phi_rest[hinge];
        }
    }
    Ok(Optimum {
        design: best,
        j_tau2: evaluate(base, &best)?.j_tau2_total(),
        iterations,
    })
}

/// The exact optimum from the affine structure τ_i = τ0_i + c_i φ_i − s_i, s_i = c_i φ_rest,i,
/// where τ0 is the human torque without hinge springs: per hinge a convex quadratic in (c, s)
/// over the polygon 0 ≤ c ≤ C_MAX, c·r_min ≤ s ≤ c·r_max, minimised over its interior
/// stationary point and its three edges (trapezoid weights as in [`costs_of`]). Hinges whose
/// optimum has c = 0 keep the rest angle of `Design::none`.
pub fn closed_form(base: &Params) -> Result<Design, String> {
    let rows = human_torque(&Design::none().apply(base))?;
    let n = rows.len();
    let w: Vec<f64> = (0..n)
        .map(|k| {
            let left = if k > 0 {
                rows[k].t - rows[k - 1].t
            } else {
                0.0
            };
            let right = if k + 1 < n {
                rows[k + 1].t - rows[k].t
            } else {
                0.0
            };
            0.5 * (left + right)
        })
        .collect();
    let mut d = Design::none();
    for i in 0..NL {
        // J(c, s) = Σ w (τ0 + c φ − s)²; moments of the weighted data.
        let (mut s0, mut sf, mut sff, mut st, mut stf, mut stt) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for (r, &wk) in rows.iter().zip(&w) {
            let (t0, f) = (r.tau[i], r.phi[i]);
            s0 += wk;
            sf += wk * f;
            sff += wk * f * f;
            st += wk * t0;
            stf += wk * t0 * f;
            stt += wk * t0 * t0;
        }
        let j = |c: f64, s: f64| {
            stt + c * c * sff + s * s * s0 + 2.0 * c * stf - 2.0 * s * st - 2.0 * c * s * sf
        };
        let (rmin, rmax) = (REST_MIN_DEG[i].to_radians(), REST_MAX_DEG[i].to_radians());
        let mut cands: Vec<(f64, f64)> = Vec::new();
        // Interior: ∂J/∂c = 2(c sff + stf − s sf) = 0, ∂J/∂s = 2(s s0 − st − c sf) = 0.
        let det = sff * s0 - sf * sf;
        let c_in = (sf * st - s0 * stf) / det;
        let s_in = (st + c_in * sf) / s0;
        if (0.0..=C_MAX).contains(&c_in) && s_in >= c_in * rmin && s_in <= c_in * rmax {
            cands.push((c_in, s_in));
        }
        // Edge c = C_MAX, s in [C_MAX rmin, C_MAX rmax]: minimise over s.
        let s_edge = ((st + C_MAX * sf) / s0).clamp(C_MAX * rmin, C_MAX * rmax);
        cands.push((C_MAX, s_edge));
        // Edges s = c r for r = rmin and r = rmax, c in [0, C_MAX]:
        // J = stt + c²(sff + r² s0 − 2 r sf) + 2c(stf − r st).
        for r in [rmin, rmax] {
            let a = sff + r * r * s0 - 2.0 * r * sf;
            let c = (-(stf - r * st) / a).clamp(0.0, C_MAX);
            cands.push((c, c * r));
        }
        let best = cands
            .into_iter()
            .min_by(|x, y| j(x.0, x.1).total_cmp(&j(y.0, y.1)))
            .expect("candidates");
        d.c_hinge[i] = best.0;
        if best.0 > 0.0 {
            d.phi_rest[i] = best.1 / best.0;
        }
    }
    Ok(d)
}

/// The shipped table (examples/data/passive_exo5_springs.csv): for each design, rows
/// `design,quantity,unit,v1,v2,v3,v4,v5,total`.
#[derive(Debug, Clone, PartialEq)]
pub struct TableRow {
    /// Design name: `none`, `old`, `optimized` or `defaults`.
    pub design: String,
    /// Quantity: `c_hinge`, `phi_rest`, `rms_tau`, `peak_tau`, `W_pos`, `W_neg`, `J_tau2`,
    /// `metabolic`.
    pub quantity: String,
    /// Per-hinge values.
    pub hinge: [f64; NL],
    /// The total over the hinges (NaN where a total has no meaning).
    pub total: f64,
}

/// The rows of one design in the shipped table.
pub fn table_rows(name: &str, design: &Design, costs: &Costs) -> Vec<TableRow> {
    let row = |q: &str, hinge: [f64; NL], total: f64| TableRow {
        design: name.to_string(),
        quantity: q.to_string(),
        hinge,
        total,
    };
    vec![
        row("c_hinge", design.c_hinge, f64::NAN),
        row("phi_rest", design.phi_rest, f64::NAN),
        row("rms_tau", costs.rms, f64::NAN),
        row("peak_tau", costs.peak, f64::NAN),
        row("W_pos", costs.w_pos, costs.w_pos_total()),
        row("W_neg", costs.w_neg, costs.w_neg_total()),
        row("J_tau2", costs.j_tau2, costs.j_tau2_total()),
        row("metabolic", [f64::NAN; NL], costs.metabolic()),
    ]
}

/// Units of the table's quantities.
pub fn unit_of(quantity: &str) -> &'static str {
    match quantity {
        "c_hinge" => "N.m/rad",
        "phi_rest" => "rad",
        "rms_tau" | "peak_tau" => "N.m",
        "W_pos" | "W_neg" | "metabolic" => "J",
        "J_tau2" => "N2.m2.s",
        _ => "",
    }
}

/// The table as CSV text (values with 12 significant digits).
pub fn write_table(rows: &[TableRow]) -> String {
    let mut s = String::from("design,quantity,unit,1,2,3,4,5,total\n");
    let f = |x: f64| {
        if x.is_nan() {
            String::new()
        } else {
            format!("{x:.11e}")
        }
    };
    for r in rows {
        let mut fields = vec![
            r.design.clone(),
            r.quantity.clone(),
            unit_of(&r.quantity).to_string(),
        ];
        fields.extend(r.hinge.iter().map(|&x| f(x)));
        fields.push(f(r.total));
        s += &fields.join(",");
        s += "\n";
    }
    s
}

/// Parses [`write_table`]'s CSV (empty fields are NaN).
pub fn read_table(text: &str) -> Result<Vec<TableRow>, String> {
    let mut rows = Vec::new();
    for (n, line) in text.lines().enumerate().skip(1) {
        let v: Vec<&str> = line.split(',').collect();
        if v.len() != 9 {
            return Err(format!(
                "line {}: expected 9 fields, found {}",
                n + 1,
                v.len()
            ));
        }
        let num = |s: &str| -> Result<f64, String> {
            if s.is_empty() {
                Ok(f64::NAN)
            } else {
                s.parse().map_err(|e| format!("line {}: {s}: {e}", n + 1))
            }
        };
        let mut hinge = [0.0; NL];
        for i in 0..NL {
            hinge[i] = num(v[3 + i])?;
        }
        rows.push(TableRow {
            design: v[0].to_string(),
            quantity: v[1].to_string(),
            hinge,
            total: num(v[8])?,
        });
    }
    Ok(rows)
}

/// The design named `name` in the table.
pub fn design_in(rows: &[TableRow], name: &str) -> Option<Design> {
    let get = |q: &str| {
        rows.iter()
            .find(|r| r.design == name && r.quantity == q)
            .map(|r| r.hinge)
    };
    Some(Design {
        c_hinge: get("c_hinge")?,
        phi_rest: get("phi_rest")?,
    })
}

/// The old placeholder defaults (50, 60, 30, 60, 30 N·m/rad, relaxed standing upright), kept for
/// the comparison of docs/ASSIST.md.
pub fn old_defaults() -> Design {
    Design {
        c_hinge: [50.0, 60.0, 30.0, 60.0, 30.0],
        phi_rest: [std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0, 0.0],
    }
}
