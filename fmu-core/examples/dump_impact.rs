//! Prints the heel-strike map and the leg exchange of PassiveExo5 (docs/WALKING.md) for states
//! read from stdin, for the independent sympy referee (tests/python/test_impact_sympy.py).
//!
//! Each input line holds 67 numbers, as for `dump_dynamics`: the 47 parameters (g, mass_factor,
//! m[5], l_part[5], I_part[5], xi_rest[5], k_link[5], b_link[5], c_hinge[5], phi_rest[5],
//! d_hinge[5]), q (10) and q̇ (10), a single-support state just before the swing ankle strikes.
//! Each output line holds 275 numbers:
//! - M_e(q) row-major (144), E2 = ∂A5/∂q_e row-major (24);
//! - rear foot leaves: q̇e⁺ (12), Λ2 (2), energy lost, consistent (1/0) (16);
//! - both feet down: q̇e⁺ (12), Λ1 (2), Λ2 (2), energy lost, consistent (1/0) (18);
//! - the chosen case (0 none consistent, 1 rear foot leaves, 2 both feet down) and whether both
//!   were consistent (1/0) (2);
//! - the leg exchange of the rear-foot-leaves post-impact state with the base at the origin:
//!   q_e' (12), q̇e' (12) (24);
//! - the relabelled parameters in the input order (47).

use std::io::{self, BufRead, Write};

use fmu_core::passive_exo5::impact::{
    extended_mass_matrix, heel_strike, relabel, relabel_params, single_support_velocities,
    solve_case, swing_ankle_jacobian, ExtCoords, ExtState, ImpactCase, ImpactError, IX0,
};
use fmu_core::passive_exo5::{params_from_values, Coords, PassiveExo5, NQ};

fn flag(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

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
        let fail = |e: &dyn std::fmt::Display| -> ! { panic!("line {}: {e}", lineno + 1) };
        let model = PassiveExo5::new(p).unwrap_or_else(|e| fail(&e));
        let q = Coords::from_column_slice(&v[47..57]);
        let qd = Coords::from_column_slice(&v[57..67]);
        let qdm = single_support_velocities(&qd);
        let mut f: Vec<f64> = Vec::with_capacity(275);
        let me = extended_mass_matrix(&model, &q);
        let e2 = swing_ankle_jacobian(&model, &q);
        for r in 0..me.nrows() {
            f.extend(me.row(r).iter());
        }
        for r in 0..2 {
            f.extend(e2.row(r).iter());
        }
        let a =
            solve_case(&model, &q, &qdm, ImpactCase::RearFootLeaves).unwrap_or_else(|e| fail(&e));
        f.extend(a.qd_plus.iter());
        f.extend([a.lambda2.x, a.lambda2.y, a.energy_loss, flag(a.consistent)]);
        let b = solve_case(&model, &q, &qdm, ImpactCase::BothFeetDown).unwrap_or_else(|e| fail(&e));
        f.extend(b.qd_plus.iter());
        f.extend([b.lambda1.x, b.lambda1.y, b.lambda2.x, b.lambda2.y]);
        f.extend([b.energy_loss, flag(b.consistent)]);
        match heel_strike(&model, &q, &qd) {
            Ok(hs) => f.extend([
                match hs.post.case {
                    ImpactCase::RearFootLeaves => 1.0,
                    ImpactCase::BothFeetDown => 2.0,
                },
                flag(hs.both_consistent),
            ]),
            Err(ImpactError::NoConsistentCase { .. }) => f.extend([0.0, 0.0]),
            Err(e) => fail(&e),
        }
        let mut qe = ExtCoords::zeros();
        qe.fixed_rows_mut::<NQ>(0).copy_from(&q);
        debug_assert_eq!(qe[IX0], 0.0);
        let n = relabel(
            &model,
            &ExtState {
                q: qe,
                qd: a.qd_plus,
            },
        );
        f.extend(n.q.iter());
        f.extend(n.qd.iter());
        let r = relabel_params(model.params());
        f.extend([r.g, r.mass_factor]);
        for a in [
            r.m, r.l_part, r.i_part, r.xi_rest, r.k_link, r.b_link, r.c_hinge, r.phi_rest,
            r.d_hinge,
        ] {
            f.extend(a);
        }
        assert_eq!(f.len(), 275);
        let fields: Vec<String> = f.iter().map(|x| format!("{x:e}")).collect();
        writeln!(out, "{}", fields.join(" ")).expect("stdout is writable");
    }
}
