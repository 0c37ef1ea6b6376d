//! A closed-loop walk of the reference gait without the FMU: PassiveExo5 in single support,
//! `double_support` with the rear ankle pinned, `impact::heel_strike` + `impact::relabel` at each
//! strike, a fixed-step RK4 (0.1 ms) and the PI + feed-forward controller of
//! examples/src/passive_pi.rs at 1 ms on the hinge angular velocities.
//!
//! # What the walking FMU does, mimicked where the master sees it
//! - The inputs are held over each 1 ms communication step, also across a strike inside the step
//!   (then in the new labels).
//! - The master learns of a strike at the next communication point, where it restarts the phase
//!   s = t − t_strike and sets the integral terms to the angle error, I = φ_ref(s) − φ, so that
//!   the PI acts as a PD on the angle error from the start of every step. Beyond T the feed-forward
//!   table's last row is held. The table is interpolated linearly in s.
//! - Strike: A5's height crosses zero downwards after it rose above 5 mm, located to 1e-13 m by
//!   regula falsi (Illinois) on the RK4 step. Lift-off: λ_y of the rear ankle crosses zero.
//!
//! # "The rear foot would come right back"
//! After the rear-foot-leaves map the rear ankle rises at under 1 mm/s, but its leg's springs are
//! still loaded (the stance leg's compression), so in single support the foot accelerates *down*
//! at 150–350 m/s². The walk takes that as the test: if the rear ankle's vertical acceleration
//! (J5 q̈ + J̇5 q̇, single support, the held inputs) is negative, the foot stays down: the
//! both-feet-down impact if it is consistent, else the rear-foot-leaves velocities projected onto
//! J5 q̇ = 0 (`double_support::project_velocity`; the ankle's velocity it removes is a few mm/s).
//! At every strike of the walk below the second applies ([`StepRecord::projected`]).
//!
//! # Gains ([`Gains::WALK`])
//! Kp = (360, 225, 100, 30, 105) N·m·s/rad, Ki = 10 Kp: three times passive_pi's on the stance
//! ankle, the stance knee and the torso, five times on the hip between the thighs and the swing
//! knee. With passive_pi's gains the stance ankle's angle stiffness, Ki = 1200 N·m/rad, barely
//! exceeds the toppling stiffness of the body over the ankle (m g h ≈ 79 kg · 9.81 m/s² · 0.9 m ≈
//! 700 N·m/rad): the strikes' perturbations accumulate, the steps shorten from 0.42 to 0.24 s and
//! the angle errors reach 100° within ten steps. Three times leaves about 2900 N·m/rad net on
//! the ankle's 76 kg·m²; five times on the swing side (Ki/I ≈ 340 and 1300 s⁻², Kp h/I ≈ 0.03 and
//! 0.13 at 1 ms) keeps the swing foot on its path, which is what the clearance and the strike
//! time depend on (three times there walks too, with 33 mm of clearance). Four times on the
//! stance side goes unstable in the first step (torques of 10⁵ N·m, the torso's spring
//! collapses).
//!
//! The link springs are damped by the model's own b_link = 2000 N·s/m (PassiveExo5Walk's
//! default, `walk::LINK_DAMPING`); [`Gains::b_xi`] can add damping through the F inputs
//! instead (F = −b_xi ξ̇, sampled with the torques), 0 by default. Undamped, the strike and the
//! load transfer leave the stance leg's springs ringing (compressed by up to 55 mm, not 18 and
//! 16 mm), the hip drops and the swing foot touches down at s ≈ 0.13 s from the second step on.
//! 2000 N·s/m is, for the stance leg (two 40 kN/m springs in series under 79 kg, 15.9 rad/s), a
//! damping ratio of 0.4. Through F, sampled at 1 ms, 600 to 3000 N·s/m walk (clearance 14 to
//! 36 mm) and 300 N·s/m with 4 mm of clearance; on the lightest part (a shin part, 2.2 kg) the
//! sampled damper's b h / m = 0.92 stays below 2, its stability limit at 1 ms.
//!
//! # Result (10 steps, `WalkSettings::default()`, from the reference's own strike)
//! Strikes every 0.4499 to 0.4506 s from step 2 on (T = 0.45 s; step 1, the transient of the
//! reference's own strike, 0.4437 s), a 20.6 ms double support after each, clearance 36.4 mm,
//! step length 0.531 m, 0.98 J lost per strike (69 J before it), post-impact states of steps
//! 5–10 within 1.1e-3 rad and 2.7e-5 m (steps 6–10: 8.3e-4 rad, 2.6e-5 m), angle errors at
//! most 1.1, 0.8, 3.0, 3.2, 2.1°, torques at most 277, 280, 138, 127, 140 N·m (steps 3–10: 199,
//! 155, 138, 93, 118 N·m). The torso's peak is at the first communication point after the strike
//! ([`StepRecord::tau_max_at`]), as is the stance knee's in some steps: the post-impact rates
//! there, about (−1.70, 0.65, −0.72, 0.02, 1.10) rad/s, differ from φ̇_ref(0) = (−1.64, 0.36,
//! −0.58, 0.06, 1.28) rad/s (the reference's strike is its own, with ξ̇ = 0; the walk's has the
//! springs moving and is followed by double support), and Kp turns the difference into torque.
//! The inputs held across the strike (up to 1 ms of the old step's torques in the new labels)
//! make the post-impact states scatter by a few 1e-4 rad from step to step; the FMU masters of
//! examples/src/passive_walk.rs add a communication point at the strike instead.
//!
//! Started with the reference strike's velocities scaled by 0.7 to 1.3, the walk returns to the
//! same cycle (strikes every 0.4502 s, 36.4 mm clearance at step 10).

use nalgebra::Vector2;

use super::super::double_support::{self, Baumgarte};
use super::super::dynamics::{Coords, PassiveExo5, NL, NQ};
use super::super::impact::{self, ExtCoords, ExtState, ImpactCase};
use super::super::reference::FeedForwardRow;
use super::Gait;
use crate::error::ModelError;

/// The gains of the PI on the angular velocities: τ = τ_ff + Kp e + Ki ∫e, e = ω_ref − ω.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// N·m·s/rad.
    pub kp: [f64; NL],
    /// N·m/rad.
    pub ki: [f64; NL],
    /// Damping of the link springs by the axial forces (N·s/m): F = −b_xi ξ̇, sampled with the
    /// torques; zero leaves F = 0.
    pub b_xi: [f64; NL],
}

impl Gains {
    /// The gains of examples/src/passive_pi.rs: Kp = (120, 75, 20, 6, 35), Ki = 10 Kp.
    pub const PASSIVE_PI: Gains = Gains {
        kp: [120.0, 75.0, 20.0, 6.0, 35.0],
        ki: [1200.0, 750.0, 200.0, 60.0, 350.0],
        b_xi: [0.0; NL],
    };
    /// The walk's gains (module docs): 3 × passive_pi's on the stance ankle, the stance knee and
    /// the torso, 5 × on the hip between the thighs and the swing knee; Ki = 10 Kp.
    pub const WALK: Gains = Gains {
        kp: [360.0, 225.0, 100.0, 30.0, 105.0],
        ki: [3600.0, 2250.0, 1000.0, 300.0, 1050.0],
        b_xi: [0.0; NL],
    };
}

/// Settings of the closed-loop walk.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkSettings {
    /// Number of strikes to simulate.
    pub steps: usize,
    /// Communication step (s).
    pub h: f64,
    /// RK4 substeps per communication step.
    pub substeps: usize,
    /// Controller gains.
    pub gains: Gains,
    /// Height (m) the swing ankle must rise above before a strike is armed.
    pub arm_height: f64,
}

impl Default for WalkSettings {
    fn default() -> Self {
        WalkSettings {
            steps: 10,
            h: 1e-3,
            substeps: 10,
            gains: Gains::WALK,
            arm_height: 5e-3,
        }
    }
}

/// What happened in one step (from one strike, or the start, to the next strike).
#[derive(Debug, Clone, PartialEq)]
pub struct StepRecord {
    /// Time of the strike that ends the step (s).
    pub t_strike: f64,
    /// The step's duration, the phase s at its strike (s).
    pub duration: f64,
    /// Duration of the double-support phase at its start (s), 0 if the rear foot left at once.
    pub double_support: f64,
    /// Lowest swing-ankle height (m) between 15 % and 85 % of the swing (from lift-off to the
    /// strike).
    pub clearance: f64,
    /// Lowest swing-ankle height (m) over the whole swing (negative: the swing foot went below
    /// the floor before the strike was armed).
    pub lowest: f64,
    /// Distance from the stance ankle to the swing ankle at the strike (m).
    pub step_length: f64,
    /// Kinetic energy before the strike and lost in it (J).
    pub e_kin_before: f64,
    /// Kinetic energy lost in the strike (J): T⁻ minus the kinetic energy right after it (the
    /// projection onto the double-support constraint included).
    pub energy_loss: f64,
    /// The impact case chosen at the strike, and whether the rear foot was kept down because it
    /// would come right back.
    pub case: ImpactCase,
    /// The rear foot left in the impact map but its vertical acceleration was downward, so the
    /// both-feet-down solution was used.
    pub came_back: bool,
    /// With `came_back`: the both-feet-down impact was not consistent either, so the
    /// rear-foot-leaves velocities were projected onto the double-support constraint
    /// (`double_support::project_velocity`).
    pub projected: bool,
    /// The state right after the strike, in the new labels: (q, q̇).
    pub post: (Coords, Coords),
    /// Largest |τ| during the step (N·m), per hinge.
    pub tau_max: [f64; NL],
    /// The phase s (s) where each of `tau_max` occurred.
    pub tau_max_at: [f64; NL],
    /// Largest |φ − φ_ref| during the step (rad), per hinge.
    pub err_max: [f64; NL],
}

/// Why the walk stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum WalkEnd {
    /// All the requested steps.
    Done,
    /// A model error (the state became non-physical).
    Model(String),
    /// No consistent impact case.
    Impact(String),
    /// The step took more than twice T: the walker stopped or fell.
    NoStrike,
}

/// The result of a closed-loop walk.
#[derive(Debug, Clone, PartialEq)]
pub struct Walk {
    /// One record per strike.
    pub steps: Vec<StepRecord>,
    /// Why it stopped.
    pub end: WalkEnd,
}

/// Linear interpolation in the feed-forward table at phase s, held at the last row beyond T.
pub fn interpolate(rows: &[FeedForwardRow], s: f64) -> FeedForwardRow {
    let dt = rows[1].t - rows[0].t;
    let n = rows.len();
    if s <= 0.0 {
        return rows[0];
    }
    if s >= rows[n - 1].t {
        return rows[n - 1];
    }
    let i = ((s / dt).floor() as usize).min(n - 2);
    let w = (s - rows[i].t) / (rows[i + 1].t - rows[i].t);
    let lerp = |a: &[f64; NL], b: &[f64; NL]| -> [f64; NL] {
        std::array::from_fn(|j| a[j] + w * (b[j] - a[j]))
    };
    let (a, b) = (&rows[i], &rows[i + 1]);
    FeedForwardRow {
        t: s,
        phi: lerp(&a.phi, &b.phi),
        dphi: lerp(&a.dphi, &b.dphi),
        xi: lerp(&a.xi, &b.xi),
        tau: lerp(&a.tau, &b.tau),
    }
}

#[derive(Debug, Clone, Copy)]
enum Mode {
    Single,
    Double(Vector2<f64>),
}

type X = (Coords, Coords);

/// The inputs held over a communication step: hinge torques τ (N·m) and link forces F (N).
type Inputs = ([f64; NL], [f64; NL]);

fn deriv(model: &PassiveExo5, mode: Mode, x: &X, u: &Inputs) -> Result<X, ModelError> {
    let qdd = match mode {
        Mode::Single => model.accelerations(&x.0, &x.1, &u.0, &u.1)?.0,
        Mode::Double(anchor) => {
            double_support::solve(model, &x.0, &x.1, &u.0, &u.1, &anchor, Baumgarte::DEFAULT)?.qdd
        }
    };
    Ok((x.1, qdd))
}

fn rk4(model: &PassiveExo5, mode: Mode, x: &X, u: &Inputs, dt: f64) -> Result<X, ModelError> {
    let add = |x: &X, k: &X, c: f64| (x.0 + k.0 * c, x.1 + k.1 * c);
    let k1 = deriv(model, mode, x, u)?;
    let k2 = deriv(model, mode, &add(x, &k1, dt / 2.0), u)?;
    let k3 = deriv(model, mode, &add(x, &k2, dt / 2.0), u)?;
    let k4 = deriv(model, mode, &add(x, &k3, dt), u)?;
    Ok((
        x.0 + (k1.0 + k2.0 * 2.0 + k3.0 * 2.0 + k4.0) * (dt / 6.0),
        x.1 + (k1.1 + k2.1 * 2.0 + k3.1 * 2.0 + k4.1) * (dt / 6.0),
    ))
}

/// The event function of a mode: A5's height in single support, the rear foot's vertical force
/// λ_y in double support.
fn event(model: &PassiveExo5, mode: Mode, x: &X, u: &Inputs) -> Result<f64, ModelError> {
    match mode {
        Mode::Single => Ok(model.points(&x.0).a[4].y),
        Mode::Double(anchor) => {
            Ok(
                double_support::solve(model, &x.0, &x.1, &u.0, &u.1, &anchor, Baumgarte::DEFAULT)?
                    .lambda
                    .y,
            )
        }
    }
}

/// Locates the zero of the event function inside an RK4 step of length `dt` from `x` (positive
/// at 0, ≤ 0 at dt) by the Illinois variant of regula falsi on the step length; returns the
/// step length and the state there.
fn locate(
    model: &PassiveExo5,
    mode: Mode,
    x: &X,
    u: &Inputs,
    dt: f64,
    g0: f64,
    g1: f64,
) -> Result<(f64, X), ModelError> {
    let (mut a, mut ga) = (0.0, g0);
    let (mut b, mut gb) = (dt, g1);
    let mut side = 0;
    let mut best = (dt, rk4(model, mode, x, u, dt)?);
    for _ in 0..60 {
        let c = (a * gb - b * ga) / (gb - ga);
        let xc = rk4(model, mode, x, u, c)?;
        let gc = event(model, mode, &xc, u)?;
        best = (c, xc);
        if gc.abs() < 1e-13 || (b - a) < 1e-15 {
            break;
        }
        if gc > 0.0 {
            a = c;
            ga = gc;
            if side == 1 {
                gb /= 2.0;
            }
            side = 1;
        } else {
            b = c;
            gb = gc;
            if side == -1 {
                ga /= 2.0;
            }
            side = -1;
        }
    }
    Ok(best)
}

fn kinetic(model: &PassiveExo5, x: &X) -> f64 {
    model.terms(&x.0, &x.1).e_kin
}

/// Walks `settings.steps` steps of `gait` from the state right after the reference's own
/// strike (the strike posture with the springs in static equilibrium and the reference velocity,
/// mapped by `heel_strike` and relabelled: φ = φ_ref(0), φ̇ = φ̇_ref(0), the springs as the
/// strike left them), the same start every later step has.
pub fn walk(
    model: &PassiveExo5,
    gait: &Gait,
    table: &[FeedForwardRow],
    settings: &WalkSettings,
) -> Walk {
    let (phi_t, dphi_t, _) = gait.at(gait.step_time());
    let q = super::equilibrium_coords(model, &phi_t, &model.params().xi_rest)
        .expect("the gait's strike has an equilibrium");
    let mut qd = Coords::zeros();
    for j in 0..NL {
        qd[j] = dphi_t[j];
    }
    walk_from(model, gait, table, settings, (q, qd), true)
}

/// [`walk`] from a given single-support state `x0` (q, q̇); with `strike_first`, `x0` is a
/// pre-impact state on the floor and the walk begins with its strike (not recorded as a step).
pub fn walk_from(
    model: &PassiveExo5,
    gait: &Gait,
    table: &[FeedForwardRow],
    settings: &WalkSettings,
    x0: X,
    strike_first: bool,
) -> Walk {
    let h = settings.h;
    let dts = h / settings.substeps as f64;
    let t_step = gait.step_time();
    let g = settings.gains;
    let mut x = x0;
    let mut mode = Mode::Single;
    let mut t_strike = 0.0_f64;
    let mut strike_seen = true; // the start counts as a strike: I is set at t = 0
    let mut integral = [0.0; NL];
    let mut armed = false;
    // A strike at t = 0 (the reference's own) is not a step of the record.
    let mut skip_record = strike_first;
    let mut t_lift = 0.0_f64; // start of the swing
    let mut ds_time = 0.0;
    let mut swing: Vec<(f64, f64)> = Vec::new(); // (t, A5_y) in single support
    let mut tau_max = [0.0_f64; NL];
    let mut tau_max_at = [0.0_f64; NL];
    let mut err_max = [0.0_f64; NL];
    let mut records = Vec::new();
    let mut k: u64 = 0;
    let end = 'outer: loop {
        let t = k as f64 * h;
        let s = t - t_strike;
        if s > 2.0 * t_step {
            break WalkEnd::NoStrike;
        }
        let ff = interpolate(table, s);
        let mut tau = [0.0; NL];
        let mut force = [0.0; NL];
        for j in 0..NL {
            if strike_seen {
                integral[j] = ff.phi[j] - x.0[j];
            }
            let e = ff.dphi[j] - x.1[j];
            integral[j] += e * h;
            tau[j] = ff.tau[j] + g.kp[j] * e + g.ki[j] * integral[j];
            if tau[j].abs() > tau_max[j] {
                tau_max[j] = tau[j].abs();
                tau_max_at[j] = s;
            }
            force[j] = -g.b_xi[j] * x.1[NL + j];
            err_max[j] = err_max[j].max((ff.phi[j] - x.0[j]).abs());
        }
        strike_seen = false;
        let u: Inputs = (tau, force);
        // Integrate over [t, t + h] with the torques held, handling events.
        let t_end = (k + 1) as f64 * h;
        let mut tc = t;
        while tc < t_end - 1e-15 {
            let dt = dts.min(t_end - tc);
            let g0 = match event(model, mode, &x, &u) {
                Ok(v) => v,
                Err(e) => break 'outer WalkEnd::Model(e.to_string()),
            };
            let x1 = match rk4(model, mode, &x, &u, dt) {
                Ok(v) => v,
                Err(e) => break 'outer WalkEnd::Model(e.to_string()),
            };
            let g1 = match event(model, mode, &x1, &u) {
                Ok(v) => v,
                Err(e) => break 'outer WalkEnd::Model(e.to_string()),
            };
            let fires = skip_record
                || match mode {
                    Mode::Single => armed && g1 <= 0.0 && g0 > 0.0,
                    Mode::Double(_) => g1 <= 0.0,
                };
            if !fires {
                x = x1;
                tc += dt;
                if let Mode::Single = mode {
                    swing.push((tc, g1));
                    if g1 > settings.arm_height {
                        armed = true;
                    }
                }
                continue;
            }
            let (dte, xe) = if g0 > 0.0 {
                match locate(model, mode, &x, &u, dt, g0, g1) {
                    Ok(v) => v,
                    Err(e) => break 'outer WalkEnd::Model(e.to_string()),
                }
            } else {
                (0.0, x)
            };
            x = xe;
            tc += dte;
            match mode {
                Mode::Double(_) => {
                    // Lift-off: the rear foot's vertical force reached zero.
                    ds_time = tc - t_strike;
                    t_lift = tc;
                    mode = Mode::Single;
                    armed = false;
                    swing.clear();
                }
                Mode::Single => {
                    swing.push((tc, 0.0));
                    let a5 = model.points(&x.0).a[4];
                    let e_kin_before = kinetic(model, &x);
                    let hs = match impact::heel_strike(model, &x.0, &x.1) {
                        Ok(v) => v,
                        Err(e) => break 'outer WalkEnd::Impact(e.to_string()),
                    };
                    let mut post = hs.post;
                    let mut came_back = false;
                    let mut projected = false;
                    let mut qe = ExtCoords::zeros();
                    qe.fixed_rows_mut::<NQ>(0).copy_from(&x.0);
                    let relabelled = |qd_plus: &ExtCoords| {
                        impact::relabel(
                            model,
                            &ExtState {
                                q: qe,
                                qd: *qd_plus,
                            },
                        )
                    };
                    let mut ns = relabelled(&post.qd_plus);
                    if post.case == ImpactCase::RearFootLeaves {
                        // Would the rear foot come right back? Its vertical acceleration in
                        // single support with the torques held.
                        let (q, qd) = (ns.coords(), ns.velocities());
                        let acc = match model.accelerations(&q, &qd, &u.0, &u.1) {
                            Ok(v) => v.0,
                            Err(e) => break 'outer WalkEnd::Model(e.to_string()),
                        };
                        let ak = double_support::ankle_kinematics(model, &q, &qd);
                        let ay = (ak.jac * acc + ak.jdot_qd).y;
                        if ay < 0.0 {
                            // The rear foot is pushed back into the floor: it stays down. The
                            // both-feet-down impact if it is consistent, else the rear-foot-
                            // leaves velocities projected onto the double-support constraint
                            // (the rear ankle's velocity is then a few mm/s at most).
                            came_back = true;
                            match impact::solve_case(
                                model,
                                &x.0,
                                &impact::single_support_velocities(&x.1),
                                ImpactCase::BothFeetDown,
                            ) {
                                Ok(stay) if stay.consistent => {
                                    post = stay;
                                    ns = relabelled(&post.qd_plus);
                                }
                                _ => {
                                    let (q, qd) = (ns.coords(), ns.velocities());
                                    match double_support::project_velocity(model, &q, &qd) {
                                        Some(v) => {
                                            ns.qd.fixed_rows_mut::<NQ>(0).copy_from(&v);
                                        }
                                        None => {
                                            break 'outer WalkEnd::Model(
                                                "singular rear-ankle Jacobian".into(),
                                            )
                                        }
                                    }
                                    post.case = ImpactCase::BothFeetDown;
                                    projected = true;
                                }
                            }
                        }
                    }
                    let q = ns.coords();
                    let qd = ns.velocities();
                    let duration = tc - t_strike;
                    let lowest = swing.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
                    let (w0, w1) = (t_lift + 0.15 * (tc - t_lift), t_lift + 0.85 * (tc - t_lift));
                    let clearance = swing
                        .iter()
                        .filter(|p| p.0 >= w0 && p.0 <= w1)
                        .map(|p| p.1)
                        .fold(f64::INFINITY, f64::min);
                    if !skip_record {
                        records.push(StepRecord {
                            t_strike: tc,
                            duration,
                            double_support: ds_time,
                            clearance,
                            lowest,
                            step_length: a5.norm(),
                            e_kin_before,
                            energy_loss: e_kin_before - kinetic(model, &(q, qd)),
                            case: post.case,
                            came_back,
                            projected,
                            post: (q, qd),
                            tau_max,
                            tau_max_at,
                            err_max,
                        });
                    }
                    skip_record = false;
                    tau_max = [0.0; NL];
                    tau_max_at = [0.0; NL];
                    err_max = [0.0; NL];
                    x = (q, qd);
                    t_strike = tc;
                    strike_seen = true;
                    swing.clear();
                    armed = false;
                    ds_time = 0.0;
                    t_lift = tc;
                    mode = if post.case == ImpactCase::BothFeetDown {
                        Mode::Double(model.points(&q).a[4])
                    } else {
                        Mode::Single
                    };
                    if records.len() >= settings.steps {
                        break 'outer WalkEnd::Done;
                    }
                }
            }
        }
        k += 1;
    };
    Walk {
        steps: records,
        end,
    }
}
