//! Prints M(q), h(q, q̇), ∂V/∂q, T and V of PassiveExo5 for states read from stdin, for the
//! independent sympy referee (tests/python/test_sympy_dynamics.py).
//!
//! Each input line holds 67 numbers: the 47 parameters (g, mass_factor, m[5], l_part[5],
//! I_part[5], xi_rest[5], k_link[5], b_link[5], c_hinge[5], phi_rest[5], d_hinge[5]), q (10) and
//! q̇ (10). Each output line holds 122 numbers: M row-major (100), h (10), ∂V/∂q (10), T, V.

use std::io::{self, BufRead, Write};

use fmu_core::passive_exo5::{params_from_values, Coords, PassiveExo5};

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
            67,
            "line {}: expected 67 numbers, got {}",
            lineno + 1,
            v.len()
        );
        // The first 47 numbers are the parameters in the variable table's order.
        let p = params_from_values(&v);
        let model = PassiveExo5::new(p).unwrap_or_else(|e| panic!("line {}: {e}", lineno + 1));
        let q = Coords::from_column_slice(&v[47..57]);
        let qd = Coords::from_column_slice(&v[57..67]);
        let t = model.terms(&q, &qd);
        let mut fields: Vec<String> = Vec::with_capacity(122);
        for r in 0..10 {
            for c in 0..10 {
                fields.push(format!("{:e}", t.mass[(r, c)]));
            }
        }
        fields.extend(t.h.iter().map(|x| format!("{x:e}")));
        fields.extend(t.grad_v.iter().map(|x| format!("{x:e}")));
        fields.push(format!("{:e}", t.e_kin));
        fields.push(format!("{:e}", t.e_pot));
        writeln!(out, "{}", fields.join(" ")).expect("stdout is writable");
    }
}
