//! The spring design (exo_examples::spring_design): the optimizer against the closed-form
//! least squares, the affine structure it rests on, and the shipped table re-evaluated.

use exo_examples::spring_design::{
    closed_form, design_in, evaluate, human_torque, optimize, read_table, table_rows, Design,
    TableRow, C_MAX, REST_MAX_DEG, REST_MIN_DEG,
};
use fmu_core::passive_exo5::{Params, NL};

#[test]
fn the_optimizer_finds_the_closed_form_optimum() {
    let base = Params::default();
    let opt = optimize(&base).unwrap();
    let exact = closed_form(&base).unwrap();
    assert!(opt.design.within_bounds(1e-9), "{:?}", opt.design);
    assert!(exact.within_bounds(1e-9), "{exact:?}");
    for i in 0..NL {
        assert!(
            (opt.design.c_hinge[i] - exact.c_hinge[i]).abs() < 1e-4,
            "hinge {}: c {} vs {}",
            i + 1,
            opt.design.c_hinge[i],
            exact.c_hinge[i]
        );
        if exact.c_hinge[i] > 0.0 {
            assert!(
                (opt.design.phi_rest[i] - exact.phi_rest[i]).abs() < 1e-5,
                "hinge {}: rest {} vs {} rad",
                i + 1,
                opt.design.phi_rest[i],
                exact.phi_rest[i]
            );
        }
    }
    let j_exact = evaluate(&base, &exact).unwrap().j_tau2_total();
    assert!(
        (opt.j_tau2 - j_exact).abs() <= 1e-9 * j_exact,
        "J_tau2 {} vs {j_exact}",
        opt.j_tau2
    );
    // The optimum is not trivial: some spring at each bound, one interior.
    assert!(exact.c_hinge.contains(&C_MAX) && exact.c_hinge.contains(&0.0));
    assert!(exact.c_hinge.iter().any(|&c| c > 0.0 && c < C_MAX));
}

#[test]
fn the_human_torque_is_affine_in_the_hinge_springs() {
    // τ_i(t) = τ0_i(t) + c_i (φ_i(t) − φ_rest,i): the structure closed_form relies on.
    let base = Params::default();
    let tau0 = human_torque(&Design::none().apply(&base)).unwrap();
    let d = Design {
        c_hinge: [80.0, 35.0, 12.0, 70.0, 5.0],
        phi_rest: [1.9, 0.4, -0.6, -0.9, 0.2],
    };
    let tau = human_torque(&d.apply(&base)).unwrap();
    for (a, b) in tau.iter().zip(&tau0) {
        for i in 0..NL {
            let want = b.tau[i] + d.c_hinge[i] * (b.phi[i] - d.phi_rest[i]);
            assert!(
                (a.tau[i] - want).abs() <= 1e-9 * want.abs().max(1.0),
                "t {} hinge {}: {} vs {want}",
                a.t,
                i + 1,
                a.tau[i]
            );
        }
    }
}

#[test]
fn the_closed_form_beats_every_design_on_a_grid() {
    // No design on a coarse grid of the bounds does better per hinge than the closed form.
    let base = Params::default();
    let exact = evaluate(&base, &closed_form(&base).unwrap()).unwrap();
    for i in 0..NL {
        for kc in 0..=4 {
            for kr in 0..=8 {
                let mut d = Design::none();
                d.c_hinge[i] = C_MAX * kc as f64 / 4.0;
                d.phi_rest[i] = (REST_MIN_DEG[i]
                    + (REST_MAX_DEG[i] - REST_MIN_DEG[i]) * kr as f64 / 8.0)
                    .to_radians();
                let j = evaluate(&base, &d).unwrap().j_tau2[i];
                assert!(
                    j >= exact.j_tau2[i] * (1.0 - 1e-12),
                    "hinge {}: {d:?} gives {j} < {}",
                    i + 1,
                    exact.j_tau2[i]
                );
            }
        }
    }
}

fn shipped() -> Vec<TableRow> {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/passive_exo5_springs.csv");
    read_table(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

#[test]
fn the_shipped_table_is_what_the_inverse_dynamics_gives() {
    // Every design in examples/data/passive_exo5_springs.csv re-evaluated from its c_hinge and
    // phi_rest rows (not by re-running the optimizer): every reported cost to 1e-9 relative (the
    // file holds 12 significant digits).
    let rows = shipped();
    let base = Params::default();
    let names = ["none", "old", "optimized", "defaults"];
    for name in names {
        let d = design_in(&rows, name).unwrap_or_else(|| panic!("{name} missing"));
        let want = table_rows(name, &d, &evaluate(&base, &d).unwrap());
        for w in &want {
            let got = rows
                .iter()
                .find(|r| r.design == w.design && r.quantity == w.quantity)
                .unwrap_or_else(|| panic!("{name} {} missing", w.quantity));
            let close = |a: f64, b: f64| {
                (a.is_nan() && b.is_nan()) || (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-3)
            };
            for i in 0..NL {
                assert!(
                    close(got.hinge[i], w.hinge[i]),
                    "{name} {} [{}]: {} vs {}",
                    w.quantity,
                    i + 1,
                    got.hinge[i],
                    w.hinge[i]
                );
            }
            assert!(
                close(got.total, w.total),
                "{name} {} total: {} vs {}",
                w.quantity,
                got.total,
                w.total
            );
        }
    }
    assert_eq!(rows.len(), 8 * names.len());
}

#[test]
fn the_defaults_are_the_shipped_design_rounded_and_assist() {
    let rows = shipped();
    let p = Params::default();
    let defaults = design_in(&rows, "defaults").unwrap();
    let optimized = design_in(&rows, "optimized").unwrap();
    for i in 0..NL {
        assert!((defaults.c_hinge[i] - p.c_hinge[i]).abs() < 1e-9);
        assert!((defaults.phi_rest[i] - p.phi_rest[i]).abs() < 1e-11);
        // Rounded: to 5 N·m/rad and 1°, and from the optimum by at most half of that.
        assert!((p.c_hinge[i] / 5.0 - (p.c_hinge[i] / 5.0).round()).abs() < 1e-12);
        let deg = p.phi_rest[i].to_degrees();
        assert!((deg - deg.round()).abs() < 1e-9, "hinge {}: {deg}", i + 1);
        assert!((p.c_hinge[i] - optimized.c_hinge[i]).abs() <= 2.5 + 1e-9);
        if optimized.c_hinge[i] > 0.0 {
            assert!((deg - optimized.phi_rest[i].to_degrees()).abs() <= 0.5 + 1e-9);
        }
    }
    assert!(Design::of(&p).within_bounds(0.0));
    let total = |name: &str| {
        rows.iter()
            .find(|r| r.design == name && r.quantity == "J_tau2")
            .unwrap()
            .total
    };
    // docs/ASSIST.md §1: 0.721 of no springs along the reference; the rounding costs 0.03 %.
    let (j, j0, jopt) = (total("defaults"), total("none"), total("optimized"));
    assert!(
        j <= 0.9 * j0 && (j / j0 - 0.721).abs() < 5e-4,
        "{j} vs {j0}"
    );
    assert!(
        j >= jopt && (j / jopt - 1.0 - 0.0002).abs() < 5e-5,
        "{j} vs the optimum {jopt}"
    );
    // The exact optimum as docs/ASSIST.md §1 writes it.
    let c = [100.0, 100.0, 17.3, 10.8, 0.0];
    let rest = [122.1, 17.4, -25.4, -67.6];
    for (i, (got, want)) in optimized.c_hinge.iter().zip(c).enumerate() {
        assert!((got - want).abs() <= 0.05, "c[{}]: {got}", i + 1);
    }
    for (i, (got, want)) in optimized.phi_rest.iter().zip(rest).enumerate() {
        let deg = got.to_degrees();
        assert!((deg - want).abs() <= 0.05, "rest[{}]: {deg}", i + 1);
    }
    assert!((jopt - 8258.0).abs() < 0.5, "{jopt}");
}

#[test]
fn the_tables_of_docs_assist_are_the_shipped_table() {
    // Every figure of docs/ASSIST.md §1's two tables against the shipped table, to half a unit
    // of its last printed digit.
    let rows = shipped();
    let doc = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/ASSIST.md"),
    )
    .unwrap();
    let get = |d: &str, q: &str| {
        rows.iter()
            .find(|r| r.design == d && r.quantity == q)
            .unwrap()
            .clone()
    };
    let mut checked = 0;
    for line in doc.lines() {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        if cells.len() < 3 {
            continue;
        }
        let design = match cells[1] {
            "no springs" => "none",
            "old defaults" => "old",
            "new defaults" => "defaults",
            _ => continue,
        };
        let printed: Vec<&str> = cells[2..]
            .iter()
            .flat_map(|c| c.split('/'))
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .collect();
        let want: Vec<f64> = if printed.len() == 10 {
            let (rms, peak) = (get(design, "rms_tau"), get(design, "peak_tau"));
            (0..NL)
                .flat_map(|i| [rms.hinge[i], peak.hinge[i]])
                .collect()
        } else {
            assert_eq!(printed.len(), 5, "{line}");
            let j0 = get("none", "J_tau2").total;
            let j = get(design, "J_tau2").total;
            vec![
                get(design, "W_pos").total,
                get(design, "W_neg").total,
                get(design, "metabolic").total,
                j,
                j / j0,
            ]
        };
        for (p, w) in printed.iter().zip(&want) {
            let decimals = p.split('.').nth(1).map_or(0, str::len) as i32;
            let value: f64 = p.parse().unwrap();
            assert!(
                (value - w).abs() <= 0.5 * 10f64.powi(-decimals) + 1e-12,
                "docs/ASSIST.md, {design}: {p} vs {w}"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 3 * 10 + 3 * 5);
}
