//! Prints the double-support dynamics of PassiveExo5 (docs/WALKING.md §9) for states read from
//! stdin, for the independent sympy referee (tests/python/test_double_support_sympy.py).
//!
//! Each input line holds 81 numbers: the 47 parameters (g, mass_factor, m[5], l_part[5],
//! I_part[5], xi_rest[5], k_link[5], b_link[5], c_hinge[5], phi_rest[5], d_hinge[5]), q (10),
//! q̇ (10), τ (5), F (5), the rear ankle's anchor (x, y, relative to A1), and the Baumgarte
//! constants α, β (1/s). Each output line holds 37 numbers: A5(q) (2), J5 = ∂A5/∂q row-major
//! (20), J̇5 q̇ (2), q̈ (10), λ (2), and λ·(J5 q̇) (1).

use std::io::{self, BufRead, Write};

use fmu_core::passive_exo5::double_support::{solve, Baumgarte};
use fmu_core::passive_exo5::{params_from_values, Coords, PassiveExo5};
use nalgebra::Vector2;

fn main() {
    let stdin = io::stdin();
    let stdout = io::stdout();
    let mut out = stdout.lock();
    for (lineno, line) in stdin.lock().lines().enumerate() {
        let line = line.expect("stdin is readable");
        if line.trim().is_empty() {
            continue;
        }
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|s| {
                s.parse()
                    .unwrap_or_else(|e| panic!("line {}: bad number {s:?}: {e}", lineno + 1))
            })
            .collect();
        assert_eq!(
            v.len(),
            81,
            "line {}: expected 81 numbers, got {}",
            lineno + 1,
            v.len()
        );
        // The first 47 numbers are the parameters in the variable table's order.
        let p = params_from_values(&v);
        let fail = |e: &dyn std::fmt::Display| -> ! { panic!("line {}: {e}", lineno + 1) };
        let model = PassiveExo5::new(p).unwrap_or_else(|e| fail(&e));
        let q = Coords::from_column_slice(&v[47..57]);
        let qd = Coords::from_column_slice(&v[57..67]);
        let tau: [f64; 5] = v[67..72].try_into().expect("five torques");
        let force: [f64; 5] = v[72..77].try_into().expect("five forces");
        let anchor = Vector2::new(v[77], v[78]);
        let stab = Baumgarte {
            alpha: v[79],
            beta: v[80],
        };
        let ds = solve(&model, &q, &qd, &tau, &force, &anchor, stab).unwrap_or_else(|e| fail(&e));
        let mut f: Vec<f64> = Vec::with_capacity(37);
        f.extend(ds.ankle.a5.iter());
        for r in 0..2 {
            f.extend(ds.ankle.jac.row(r).iter());
        }
        f.extend(ds.ankle.jdot_qd.iter());
        f.extend(ds.qdd.iter());
        f.extend(ds.lambda.iter());
        f.push(ds.constraint_power());
        assert_eq!(f.len(), 37);
        let fields: Vec<String> = f.iter().map(|x| format!("{x:e}")).collect();
        writeln!(out, "{}", fields.join(" ")).expect("stdout is writable");
    }
}
