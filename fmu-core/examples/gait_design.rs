//! How the knot offsets and strike rates of `gait::Design::DEFAULT` were chosen: Nelder–Mead on
//! a cost of the reference alone (no closed loop), from a starting design, printing the best
//! design found.
//!
//! Cost: the squared feed-forward torques ∫ Σ (τ_ff,j / τ_scale,j)² ds, plus penalties: the swing
//! ankle (springs in static equilibrium) below `CLEAR` between 12 % and 90 % of the step, above
//! off the line `DESCENT` (T − s) in the last 10 % before the strike (so that it comes down steadily
//! and a late or early strike moves little), and the kinetic energy the reference strike loses.
//!
//! Usage: `gait_design [DESIGN_FILE] [ITERATIONS]` (the file format of `walk_closed_loop`; the
//! strike posture and T are kept, the 20 knot offsets of φ1..φ4 and the 4 strike rates of φ1..φ4
//! vary).

use fmu_core::passive_exo5::gait::{walk_model, Design, Gait};
use fmu_core::passive_exo5::PassiveExo5;

const CLEAR: f64 = 0.035;
const DESCENT: f64 = 0.5;

fn cost(model: &PassiveExo5, d: &Design) -> f64 {
    let Ok(g) = Gait::with_design(model, d) else {
        return 1e9;
    };
    let Ok(rows) = g.feedforward_table(model, 2e-3) else {
        return 1e9;
    };
    let t_end = g.step_time();
    let scale = [150.0, 100.0, 60.0, 20.0, 60.0];
    let mut c = 0.0;
    for r in &rows {
        let mut q = fmu_core::passive_exo5::Coords::zeros();
        for j in 0..5 {
            q[j] = r.phi[j];
            q[5 + j] = r.xi[j];
            c += (r.tau[j] / scale[j]).powi(2) * 2e-3 / t_end;
        }
        let y = model.points(&q).a[4].y;
        let u = r.t / t_end;
        if (0.12..=0.9).contains(&u) && y < CLEAR {
            c += 1e4 * (CLEAR - y).powi(2);
        }
        if u > 0.9 && u < 1.0 {
            let line = DESCENT * (t_end - r.t);
            c += 1e4 * (y - line).powi(2);
        }
    }
    // Smoothness: the second differences of the knot offsets (deg), and the knees' rates at
    // the strike held near zero (a knee that locks or buckles at the strike).
    for j in 0..4 {
        let mut o = vec![0.0];
        o.extend(d.offset_deg.iter().map(|r| r[j]));
        o.push(0.0);
        for w in o.windows(3) {
            c += 1e-3 * (w[0] - 2.0 * w[1] + w[2]).powi(2);
        }
    }
    c += d.strike_rate[1].powi(2) + d.strike_rate[3].powi(2);
    // The swing ankle comes down steeply and slowly forward at the strike (a small impulse).
    let (_, v) = g.swing_ankle(model, t_end);
    c += 10.0 * ((v[0] - 0.2).powi(2) + (v[1] + 0.6).powi(2));
    c + 0.2 * g.strike.post.energy_loss
}

fn pack(d: &Design) -> Vec<f64> {
    let mut v = Vec::new();
    for k in 0..5 {
        for j in 0..4 {
            v.push(d.offset_deg[k][j]);
        }
    }
    for j in 0..4 {
        v.push(d.strike_rate[j] * 10.0);
    }
    v
}

fn unpack(base: &Design, v: &[f64]) -> Design {
    let mut d = *base;
    for k in 0..5 {
        for j in 0..4 {
            d.offset_deg[k][j] = v[4 * k + j];
        }
    }
    for j in 0..4 {
        d.strike_rate[j] = v[20 + j] / 10.0;
    }
    d
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut base = Design::DEFAULT;
    if let Some(path) = args.next() {
        let v: Vec<f64> = std::fs::read_to_string(&path)
            .expect("readable")
            .split_whitespace()
            .map(|s| s.parse().expect("number"))
            .collect();
        base.step_time = v[0];
        for j in 0..5 {
            base.strike_deg[j] = v[1 + j];
            base.strike_rate[j] = v[6 + j];
            for k in 0..5 {
                base.offset_deg[k][j] = v[11 + 5 * k + j];
            }
        }
    }
    let iters: usize = args.next().map(|s| s.parse().unwrap()).unwrap_or(4000);
    let model = walk_model();
    let f = |v: &[f64]| cost(&model, &unpack(&base, v));
    // Nelder–Mead, initial simplex steps of 3 (deg, or 0.3 rad/s for the rates).
    let x0 = pack(&base);
    let n = x0.len();
    let mut simplex: Vec<(Vec<f64>, f64)> = vec![(x0.clone(), f(&x0))];
    for i in 0..n {
        let mut x = x0.clone();
        x[i] += 3.0;
        let fx = f(&x);
        simplex.push((x, fx));
    }
    for it in 0..iters {
        simplex.sort_by(|a, b| a.1.partial_cmp(&b.1).unwrap());
        if it % 500 == 0 {
            eprintln!("it {it}: best {:.5}", simplex[0].1);
        }
        let centroid: Vec<f64> = (0..n)
            .map(|i| simplex[..n].iter().map(|p| p.0[i]).sum::<f64>() / n as f64)
            .collect();
        let worst = simplex[n].clone();
        let at = |t: f64| -> Vec<f64> {
            (0..n)
                .map(|i| centroid[i] + t * (worst.0[i] - centroid[i]))
                .collect()
        };
        let xr = at(-1.0);
        let fr = f(&xr);
        if fr < simplex[0].1 {
            let xe = at(-2.0);
            let fe = f(&xe);
            simplex[n] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[n - 1].1 {
            simplex[n] = (xr, fr);
        } else {
            let xc = if fr < worst.1 { at(-0.5) } else { at(0.5) };
            let fc = f(&xc);
            if fc < worst.1.min(fr) {
                simplex[n] = (xc, fc);
            } else {
                let best = simplex[0].0.clone();
                for p in simplex.iter_mut().skip(1) {
                    for (x, b) in p.0.iter_mut().zip(&best) {
                        *x = b + 0.5 * (*x - b);
                    }
                    p.1 = f(&p.0);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.partial_cmp(&b.1).unwrap());
    let d = unpack(&base, &simplex[0].0);
    eprintln!("cost {:.5}", simplex[0].1);
    println!("{}", d.step_time);
    println!("{}", d.strike_deg.map(|v| format!("{v}")).join(" "));
    println!("{}", d.strike_rate.map(|v| format!("{v:.4}")).join(" "));
    for row in d.offset_deg {
        println!("{}", row.map(|v| format!("{v:.3}")).join(" "));
    }
}
