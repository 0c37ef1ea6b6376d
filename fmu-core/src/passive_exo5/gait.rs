//! A step-to-step periodic reference gait for the walking model (PassiveExo5Walk) and its
//! inverse-dynamics feed-forward.
//!
//! # What it is
//! One step, s ∈ [0, T] with T = 0.45 s, in the current labels (docs/MODEL.md §1.1: link 1 the
//! current stance shin, A1 the stance ankle at the origin, A5 the swing ankle): φ_ref(s),
//! φ̇_ref(s), φ̈_ref(s), one cubic spline per angle through seven knots at s = kT/6, with
//! prescribed end slopes (clamped splines, [`ClampedSpline`]). s is the time since the last
//! heel strike; double support, when the walker has one, is part of the step. Beyond T the end
//! values are held. The walking model is [`walk_model`]: PassiveExo5's link parameters,
//! c_hinge = (0, 60, 30, 60, 0) N·m/rad relaxed upright, link damping 2000 N·s/m (PassiveExo5Walk's
//! defaults); it is leg-symmetric, so the same model holds whichever leg stands.
//!
//! # Construction ([`Gait::with_design`] from a [`Design`])
//! 1. **Strike posture** φ(T): φ1 = 72° (stance shin 18° ahead of upright), φ2 = 5° (stance
//!    knee), φ4 = −3° (swing knee), the torso upright (θ5 = φ1 + φ2 + φ5 = 90°), and φ3 (between
//!    the thighs) solved by Newton's method so that the swing ankle A5 is at
//!    [`Design::strike_height`] = −8.7 mm, **with the link springs in static equilibrium**
//!    (`static_equilibrium_xi`, F = 0): φ3 = 35.425°. The 8.7 mm are what the closed-loop walk's
//!    stance leg is longer than at equilibrium late in the step (its springs unload as the body
//!    vaults over the stance foot: the shin and thigh springs about 7 mm each longer at s = T):
//!    with the reference's A5 on the floor the walk's swing foot is 8.7 mm up at s = T and
//!    strikes 10 ms late, on the held end of the table; with the offset it strikes at T to
//!    within a millisecond (docs/WALKING.md §11). The equilibrium ξ are used along the whole
//!    reference (the feed-forward's ξ too):
//!    the stance leg's shin and thigh springs are compressed by about 18 and 16 mm, the swing
//!    leg's stretched by under 3 mm, so the stance leg is about 37 mm shorter than the swing leg.
//! 2. **Start posture** φ(0) = the posture part of the leg exchange of φ(T) (φ1' = φ1 + φ2 + φ3 +
//!    φ4 wrapped, φ2' = −φ4, φ3' = −φ3, φ4' = −φ2, φ5' = φ5 − φ3; [`relabel_angles`]), so
//!    relabel(φ_ref(T)) = φ_ref(0) to rounding.
//! 3. **Interior knots**: the straight line from φ(0) to φ(T) plus the offsets of
//!    [`Design::offset_deg`] for φ1..φ4; the torso's absolute direction θ5 stays on its line
//!    (90° throughout), φ5 = θ5 − φ1 − φ2.
//! 4. **End slopes**: φ̇(T) = [`Design::strike_rate`] (φ̇5 from θ̇5 = 0); φ̇(0) = the φ̇ part of
//!    `impact::relabel` after `impact::heel_strike` of the reference pre-impact state (φ(T),
//!    equilibrium ξ, φ̇(T), ξ̇ = 0). So the reference velocity at s = 0 *is* the impact map of the
//!    one at s = T: the mismatch is zero by construction (to rounding; the strike also leaves
//!    ξ̇ ≠ 0, chiefly ξ̇4⁺ = −0.93 m/s in the old labels, which the reference, with ξ at
//!    equilibrium, does not carry).
//!
//! The offsets and strike rates come from `fmu-core/examples/gait_design.rs`: a Nelder–Mead
//! search from a hand-made start on the squared feed-forward torques plus penalties (A5 at least
//! 35 mm up from 12 % to 90 % of the step, a straight descent at 0.5 m/s over the last 10 %, the
//! knees' rates at the strike near zero, A5's velocity at the strike near (0.2, −0.6) m/s, the
//! smoothness of the offsets, the strike's energy loss), rounded.
//!
//! # Properties (unit tests in `gait/tests.rs`)
//! - Step length (A5_x at T) 0.5282 m, speed 1.174 m/s; the torso upright at every knot.
//! - A5 at T: at `strike_height` (to 1e-9 m), velocity (0.397, −0.808) m/s (down, slowly
//!   forward).
//! - Clearance: A5 (equilibrium ξ) at least 34.7 mm above the floor from 15 % to 85 % of the
//!   step; highest 113 mm at s = 0.102 s (23 %). At s = 0 the reference's A5 is 61 mm *below* the floor:
//!   the leg exchange turns the loaded stance leg into the swing leg and the unloaded swing leg
//!   into the stance leg, and the equilibrium ξ of the new labels lengthen the one and shorten the
//!   other by about 37 mm each. The real walker has the springs the strike left it, its rear foot
//!   on the floor, and keeps it there (double support) until the rear leg unloads; the
//!   reference lifts the foot kinematically, above the floor from s = 0.039 s (9 %).
//! - The reference strike: the rear foot leaves (the other case inconsistent), 0.880 J lost,
//!   impulse at A5 (−0.80, 1.79) N·s.
//! - Feed-forward peaks |τ_ff| = 221, 73, 150, 73, 72 N·m (hinges 1..5).
//!
//! # The closed loop ([`closed_loop`])
//! Without the FMU: RK4 at 0.1 ms, the PI + feed-forward at 1 ms, strikes located on A5's height,
//! double support until λ_y = 0. With the gains of [`closed_loop::Gains::WALK`] it walks 10 steps
//! periodically: strikes every 0.4502 to 0.4506 s (T = 0.45 s), step length 0.531 m, clearance
//! 36 mm, a 20.6 ms double support after each strike, 0.98 J lost per strike, post-impact states
//! of steps 5–10 within 1.1e-3 rad and 2.7e-5 m. That needs the link
//! springs damped (the walking model's b_link = 2000 N·s/m): undamped, the strike and the load
//! transfer leave the stance leg's springs oscillating (compressed by up to 55 mm), the hip
//! drops, and the swing foot touches down early from the second step on.

pub mod closed_loop;

use super::dynamics::{Coords, Params, PassiveExo5, NL};
use super::impact::{self, ExtCoords, ExtState, HeelStrike};
use super::reference::{CubicSpline, FeedForwardRow};
use crate::error::ModelError;

/// The design of a gait: what [`Gait::with_design`] builds the knots and end slopes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Design {
    /// Duration of one step T (s): from one heel strike to the next, double support included.
    pub step_time: f64,
    /// The posture at the strike (s = T) in degrees: φ1, φ2, φ3, φ4 and the torso's absolute
    /// direction θ5 = φ1 + φ2 + φ5 (not φ5). φ3 (the angle between the thighs) is only the first
    /// guess of the solve that puts A5 on the floor.
    pub strike_deg: [f64; NL],
    /// The height (m) of the swing ankle A5 at the strike posture with the link springs in static
    /// equilibrium: the strike posture's φ3 is solved for it. Negative puts the reference's A5
    /// below the floor at T by what the walk's stance leg, unloaded late in the step, is longer
    /// than at equilibrium, so that the walk's foot reaches the floor at T.
    pub strike_height: f64,
    /// The reference velocity at the strike, φ̇_ref(T) (rad/s), φ1..φ4, and θ̇5 in the last
    /// entry.
    pub strike_rate: [f64; NL],
    /// The interior knots (s = T/6 .. 5T/6): offsets in degrees from the straight line between
    /// the start and the strike posture, φ1..φ4, and θ5 (the torso's absolute direction) in the
    /// last column.
    pub offset_deg: [[f64; NL]; 5],
}

impl Design {
    /// The gait the walking model's demo uses (module docs).
    pub const DEFAULT: Design = Design {
        step_time: 0.45,
        strike_deg: [72.0, 5.0, 38.0, -3.0, 90.0],
        strike_height: -0.0087,
        strike_rate: [-1.7969, -0.0657, 0.5544, -0.0321, 0.0],
        offset_deg: [
            [3.006, -4.646, -0.552, -38.393, 0.0],
            [4.852, -7.122, 3.951, -44.324, 0.0],
            [5.197, -6.730, 13.874, -45.168, 0.0],
            [3.604, -3.429, 20.682, -42.448, 0.0],
            [1.477, -0.363, 18.376, -36.370, 0.0],
        ],
    };
}

/// Knot positions as fractions of the step time.
pub const KNOT_U: [f64; 7] = [
    0.0,
    1.0 / 6.0,
    2.0 / 6.0,
    3.0 / 6.0,
    4.0 / 6.0,
    5.0 / 6.0,
    1.0,
];

/// The walking model's parameters in the current labels: PassiveExo5Walk's defaults
/// ([`super::walk::default_body`]), leg-symmetric, so the leg exchange leaves them unchanged.
pub fn walk_params() -> Params {
    super::walk::default_body()
}

/// The walking model with [`walk_params`].
pub fn walk_model() -> PassiveExo5 {
    PassiveExo5::new(walk_params()).expect("the walking parameters are valid")
}

/// A cubic spline with prescribed end slopes (the "clamped" or complete spline); evaluated as
/// the reference's [`CubicSpline`], from its second derivatives at the knots.
#[derive(Debug, Clone, PartialEq)]
pub struct ClampedSpline(CubicSpline);

impl ClampedSpline {
    /// The spline through (t_i, y_i) with y'(t_0) = `d0` and y'(t_n) = `dn`; `t` strictly
    /// increasing, at least two knots.
    pub fn new(t: &[f64], y: &[f64], d0: f64, dn: f64) -> Self {
        let n = t.len();
        assert!(n >= 2 && y.len() == n);
        assert!(
            t.windows(2).all(|w| w[1] > w[0]),
            "knot times must increase"
        );
        let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        // Tridiagonal system a m_{i-1} + b m_i + c m_{i+1} = d (first and last rows from the
        // end slopes), solved by the Thomas algorithm.
        let mut a = vec![0.0; n];
        let mut b = vec![0.0; n];
        let mut c = vec![0.0; n];
        let mut d = vec![0.0; n];
        b[0] = 2.0 * h[0];
        c[0] = h[0];
        d[0] = 6.0 * ((y[1] - y[0]) / h[0] - d0);
        for i in 1..n - 1 {
            a[i] = h[i - 1];
            b[i] = 2.0 * (h[i - 1] + h[i]);
            c[i] = h[i];
            d[i] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
        }
        a[n - 1] = h[n - 2];
        b[n - 1] = 2.0 * h[n - 2];
        d[n - 1] = 6.0 * (dn - (y[n - 1] - y[n - 2]) / h[n - 2]);
        for i in 1..n {
            let w = a[i] / b[i - 1];
            b[i] -= w * c[i - 1];
            d[i] -= w * d[i - 1];
        }
        let mut m = vec![0.0; n];
        m[n - 1] = d[n - 1] / b[n - 1];
        for i in (0..n - 1).rev() {
            m[i] = (d[i] - c[i] * m[i + 1]) / b[i];
        }
        ClampedSpline(CubicSpline::from_second_derivatives(t, y, m))
    }

    /// Value, first and second derivative at `x` (clamped to the knot range: beyond the ends the
    /// end values are held).
    pub fn eval(&self, x: f64) -> (f64, f64, f64) {
        self.0.eval(x)
    }
}

/// The posture part of the leg exchange (docs/WALKING.md §5), angles wrapped into (−π, π].
pub fn relabel_angles(phi: &[f64; NL]) -> [f64; NL] {
    let a = [
        phi[0] + phi[1] + phi[2] + phi[3],
        -phi[3],
        -phi[2],
        -phi[1],
        phi[4] - phi[2],
    ];
    a.map(impact::wrap_angle)
}

/// The coordinates (φ, ξ) with the link springs in static equilibrium for F = 0.
pub fn equilibrium_coords(
    model: &PassiveExo5,
    phi: &[f64; NL],
    xi_guess: &[f64; NL],
) -> Result<Coords, ModelError> {
    let xi = model.static_equilibrium_xi(phi, xi_guess, &[0.0; NL])?;
    let mut q = Coords::zeros();
    for j in 0..NL {
        q[j] = phi[j];
        q[NL + j] = xi[j];
    }
    Ok(q)
}

/// The swing ankle's height (m) at the angles φ with the link springs in static equilibrium.
pub fn swing_ankle_height(model: &PassiveExo5, phi: &[f64; NL]) -> Result<f64, ModelError> {
    let q = equilibrium_coords(model, phi, &model.params().xi_rest)?;
    Ok(model.points(&q).a[4].y)
}

/// The reference gait: one step in the current labels, s ∈ [0, T].
#[derive(Debug, Clone, PartialEq)]
pub struct Gait {
    splines: Vec<ClampedSpline>,
    /// Knot times (s).
    pub knot_t: [f64; 7],
    /// Knot angles (rad), rows knots, columns φ1..φ5.
    pub knot_phi: [[f64; NL]; 7],
    /// The reference velocity at the strike, φ̇_ref(T) (rad/s).
    pub dphi_strike: [f64; NL],
    /// The heel strike of the reference pre-impact state (ξ at equilibrium, ξ̇ = 0).
    pub strike: HeelStrike,
    /// The post-impact velocities relabelled (φ̇ part): φ̇_ref(0) (rad/s).
    pub dphi_start: [f64; NL],
}

impl Gait {
    /// Builds the gait of [`Design::DEFAULT`] for `model` (the walking model).
    pub fn new(model: &PassiveExo5) -> Result<Self, ModelError> {
        Self::with_design(model, &Design::DEFAULT)
    }

    /// Builds the gait of `design` for `model`.
    pub fn with_design(model: &PassiveExo5, design: &Design) -> Result<Self, ModelError> {
        let t_end = design.step_time;
        let knot_t = KNOT_U.map(|u| u * t_end);
        // The strike posture: φ5 from the torso direction, φ3 by Newton's method (central
        // differences) so that A5 is on the floor with the springs in static equilibrium.
        let d = design.strike_deg.map(f64::to_radians);
        let mut end = [d[0], d[1], d[2], d[3], d[4] - d[0] - d[1]];
        for _ in 0..50 {
            let y = swing_ankle_height(model, &end)? - design.strike_height;
            if y.abs() < 1e-15 {
                break;
            }
            let hd = 1e-7;
            let mut p = end;
            let mut m = end;
            p[2] += hd;
            m[2] -= hd;
            let dy = (swing_ankle_height(model, &p)? - swing_ankle_height(model, &m)?) / (2.0 * hd);
            end[2] -= y / dy;
        }
        // The start posture: the leg exchange of the strike posture (posture periodicity).
        let start = relabel_angles(&end);
        let mut knot_phi = [[0.0; NL]; 7];
        knot_phi[0] = start;
        knot_phi[6] = end;
        let theta5 = |p: &[f64; NL]| p[0] + p[1] + p[4];
        for (k, row) in design.offset_deg.iter().enumerate() {
            let u = KNOT_U[k + 1];
            let r = row.map(f64::to_radians);
            let mut p = [0.0; NL];
            for j in 0..4 {
                p[j] = start[j] + u * (end[j] - start[j]) + r[j];
            }
            let th5 = theta5(&start) + u * (theta5(&end) - theta5(&start)) + r[4];
            p[4] = th5 - p[0] - p[1];
            knot_phi[k + 1] = p;
        }
        let sr = design.strike_rate;
        let dphi_strike = [sr[0], sr[1], sr[2], sr[3], sr[4] - sr[0] - sr[1]];
        // The start slopes: the heel strike and leg exchange of the reference pre-impact state
        // (springs in equilibrium, ξ̇ = 0).
        let q = equilibrium_coords(model, &end, &model.params().xi_rest)?;
        let mut qd = Coords::zeros();
        for j in 0..NL {
            qd[j] = dphi_strike[j];
        }
        let strike = impact::heel_strike(model, &q, &qd).map_err(|e| match e {
            impact::ImpactError::Model(m) => m,
            _ => ModelError::NonFinite {
                what: "reference heel strike (no consistent case)",
            },
        })?;
        let mut qe = ExtCoords::zeros();
        qe.fixed_rows_mut::<10>(0).copy_from(&q);
        let post = impact::relabel(
            model,
            &ExtState {
                q: qe,
                qd: strike.post.qd_plus,
            },
        );
        let dphi_start: [f64; NL] = std::array::from_fn(|j| post.qd[j]);
        let splines = (0..NL)
            .map(|j| {
                let y: Vec<f64> = knot_phi.iter().map(|r| r[j]).collect();
                ClampedSpline::new(&knot_t, &y, dphi_start[j], dphi_strike[j])
            })
            .collect();
        Ok(Gait {
            splines,
            knot_t,
            knot_phi,
            dphi_strike,
            strike,
            dphi_start,
        })
    }

    /// The step time T (s).
    pub fn step_time(&self) -> f64 {
        self.knot_t[6]
    }

    /// φ_ref, φ̇_ref, φ̈_ref at phase s (s), held at the ends outside [0, T].
    pub fn at(&self, s: f64) -> ([f64; NL], [f64; NL], [f64; NL]) {
        let mut q = [0.0; NL];
        let mut qd = [0.0; NL];
        let mut qdd = [0.0; NL];
        for j in 0..NL {
            let (a, b, c) = self.splines[j].eval(s);
            q[j] = a;
            qd[j] = b;
            qdd[j] = c;
        }
        (q, qd, qdd)
    }

    /// The inverse-dynamics feed-forward along the gait every `dt` seconds from 0 to T, the link
    /// springs in static equilibrium, F = 0 (as `reference::feedforward_table`).
    pub fn feedforward_table(
        &self,
        model: &PassiveExo5,
        dt: f64,
    ) -> Result<Vec<FeedForwardRow>, ModelError> {
        super::reference::feedforward_along(model, |s| self.at(s), self.step_time(), dt)
    }
}

/// The swing ankle's height (m) along the gait (springs in static equilibrium) at `n + 1`
/// evenly spaced phases from 0 to T: (s, A5_y).
pub fn ankle_heights(gait: &Gait, model: &PassiveExo5, n: usize) -> Vec<(f64, f64)> {
    let t_end = gait.step_time();
    (0..=n)
        .map(|i| {
            let s = t_end * i as f64 / n as f64;
            let (phi, _, _) = gait.at(s);
            (s, swing_ankle_height(model, &phi).unwrap_or(f64::NAN))
        })
        .collect()
}

/// The lowest swing-ankle height (m) between the fractions `u0` and `u1` of the step.
pub fn clearance(gait: &Gait, model: &PassiveExo5, u0: f64, u1: f64) -> f64 {
    let t_end = gait.step_time();
    ankle_heights(gait, model, 2000)
        .into_iter()
        .filter(|p| p.0 >= u0 * t_end - 1e-12 && p.0 <= u1 * t_end + 1e-12)
        .map(|p| p.1)
        .fold(f64::INFINITY, f64::min)
}

impl Gait {
    /// The swing ankle's position (m) and velocity (m/s) at phase s with the springs in static
    /// equilibrium (ξ̇ = 0).
    pub fn swing_ankle(&self, model: &PassiveExo5, s: f64) -> ([f64; 2], [f64; 2]) {
        let (phi, dphi, _) = self.at(s);
        let q = equilibrium_coords(model, &phi, &model.params().xi_rest).expect("equilibrium");
        let mut qd = Coords::zeros();
        for j in 0..NL {
            qd[j] = dphi[j];
        }
        let k = super::double_support::ankle_kinematics(model, &q, &qd);
        ([k.a5.x, k.a5.y], [k.v5.x, k.v5.y])
    }

    /// A human-readable summary of the gait's properties (the example prints it).
    pub fn summary(&self, model: &PassiveExo5) -> String {
        let t_end = self.step_time();
        let (p_end, v_end) = self.swing_ankle(model, t_end);
        let (p0, _) = self.swing_ankle(model, 0.0);
        let mut out = String::new();
        out += &format!(
            "T = {t_end} s, step length {:.4} m, speed {:.3} m/s\n",
            p_end[0],
            p_end[0] / t_end
        );
        out += &format!(
            "A5 at T: y = {:.3e} m, velocity ({:.4}, {:.4}) m/s; A5 at 0: ({:.4}, {:.4}) m\n",
            p_end[1], v_end[0], v_end[1], p0[0], p0[1]
        );
        out += &format!(
            "clearance 15-85 %: {:.4} m; 10-90 %: {:.4} m; 20-80 %: {:.4} m\n",
            clearance(self, model, 0.15, 0.85),
            clearance(self, model, 0.10, 0.90),
            clearance(self, model, 0.20, 0.80)
        );
        for (t, row) in self.knot_t.iter().zip(&self.knot_phi) {
            let d = row.map(f64::to_degrees);
            out += &format!(
                "knot {t:.4}: {:8.3} {:8.3} {:8.3} {:8.3} {:8.3} (torso {:6.2})\n",
                d[0],
                d[1],
                d[2],
                d[3],
                d[4],
                d[0] + d[1] + d[4]
            );
        }
        out += &format!(
            "dphi(T) = {:?}\n",
            self.dphi_strike.map(|v| (v * 1e4).round() / 1e4)
        );
        out += &format!(
            "dphi(0) = {:?}\n",
            self.dphi_start.map(|v| (v * 1e4).round() / 1e4)
        );
        let p = &self.strike.post;
        out += &format!(
            "strike: {:?} (both consistent {}), energy lost {:.3} J, Lambda2 ({:.3}, {:.3}) N.s, rear ankle vy+ {:.2e} m/s, dxi+ {:?}\n",
            p.case,
            self.strike.both_consistent,
            p.energy_loss,
            p.lambda2.x,
            p.lambda2.y,
            p.qd_plus[super::impact::IX0 + 1],
            (5..10).map(|i| (p.qd_plus[i] * 1e4).round() / 1e4).collect::<Vec<_>>()
        );
        let heights = ankle_heights(self, model, 45);
        out += "A5_y(s) mm:";
        for (_, y) in heights.iter().step_by(3) {
            out += &format!(" {:.1}", y * 1e3);
        }
        out += "\n";
        if let Ok(rows) = self.feedforward_table(model, 1e-3) {
            let mut mx = [0.0_f64; NL];
            for r in &rows {
                for (m, t) in mx.iter_mut().zip(&r.tau) {
                    *m = m.max(t.abs());
                }
            }
            out += &format!("max |tau_ff| = {:?} N.m\n", mx.map(|v| v.round()));
        }
        out
    }
}

/// The feed-forward table as CSV text, in the columns of examples/data/passive_exo5_feedforward.csv.
pub fn table_csv(rows: &[FeedForwardRow]) -> String {
    let names = |p: &str| {
        (1..=NL)
            .map(|i| format!("{p}[{i}]"))
            .collect::<Vec<_>>()
            .join(",")
    };
    let mut text = format!(
        "time,{},{},{},{}\n",
        names("phi_ref"),
        names("dphi_ref"),
        names("xi_eq"),
        names("tau_ff")
    );
    for r in rows {
        let mut fields = vec![format!("{:.3}", r.t)];
        for a in [&r.phi, &r.dphi, &r.xi, &r.tau] {
            fields.extend(a.iter().map(|x| format!("{x:.17e}")));
        }
        text += &fields.join(",");
        text += "\n";
    }
    text
}

#[cfg(test)]
mod tests;
