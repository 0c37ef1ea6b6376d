//! The hinge-spring sweep (exo_examples::sweep, the example `sweep`): a 16-set sweep through the
//! packaged PassiveExo5.fmu. Its default row reproduces a plain run of the demo loop, its results
//! do not depend on the number of threads, every set tracks the reference (so each set's
//! feed-forward is right for its springs), and the design is the documented Latin hypercube.

use std::path::Path;

use exo_examples::passive_pi::{read_feedforward, Controller, FeedForward};
use exo_examples::sweep::{self, Effort, Outcome, Springs};
use exo_tests::built_fmu;
use fmu_import::Fmu;

const SETS: usize = 16;

fn feedforward() -> Vec<FeedForward> {
    read_feedforward(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../examples/data/passive_exo5_feedforward.csv"),
    )
    .unwrap()
}

fn efforts(out: &[Outcome]) -> Vec<Effort> {
    out.iter()
        .enumerate()
        .map(|(n, o)| match o {
            Outcome::Ok(e) => *e,
            other => panic!("set {n} failed: {other:?}"),
        })
        .collect()
}

/// The demo's loop (the example pi_control) with nothing but the start state set: the FMU's own
/// springs and the table's feed-forward; J_tau2 at the end.
fn plain_run_j_tau2(fmu: &Fmu, ff: &[FeedForward]) -> f64 {
    let vrs = |p: &str| fmu.vrs(&(1..=5).map(|i| format!("{p}[{i}]")).collect::<Vec<_>>());
    let inst = fmu.instantiate("plain").unwrap();
    inst.setup_experiment(Some(1e-6), 0.0, Some(0.36)).unwrap();
    inst.set_real(&vrs("phi"), &ff[0].phi_ref).unwrap();
    inst.set_real(&vrs("dphi"), &ff[0].dphi_ref).unwrap();
    inst.set_real(&vrs("xi"), &ff[0].xi_eq).unwrap();
    inst.set_real(&vrs("dxi"), &[0.0; 5]).unwrap();
    inst.set_boolean(&[fmu.vr("init_equilibrium")], &[true])
        .unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    let mut ctl = Controller::default();
    let mut dphi = [0.0; 5];
    for (k, row) in ff.iter().enumerate().take(360) {
        inst.get_real(&vrs("dphi"), &mut dphi).unwrap();
        let tau = ctl.torques(row, &dphi, 1e-3);
        inst.set_real(&vrs("tau"), &tau).unwrap();
        inst.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
    let mut j = [0.0];
    inst.get_real(&[fmu.vr("J_tau2")], &mut j).unwrap();
    inst.terminate().unwrap();
    j[0]
}

#[test]
fn small_sweep() {
    let ff = feedforward();
    let fmu = Fmu::load(&built_fmu("PassiveExo5")).unwrap();
    let defaults = sweep::default_springs(&fmu).unwrap();
    // The defaults come from the FMU's start values, which are fmu-core's Params::default().
    let p = fmu_core::passive_exo5::Params::default();
    assert_eq!(
        defaults,
        Springs {
            c_hinge: p.c_hinge,
            phi_rest: p.phi_rest
        }
    );
    let bounds = sweep::bounds();
    let sets = sweep::design(SETS, sweep::DEFAULT_SEED, defaults, &bounds);
    assert_eq!(sets.len(), SETS);
    assert_eq!(sets[0], defaults);

    let two = sweep::sweep(&fmu, &ff, &defaults, &sets, 2, &|| {}).unwrap();
    let one = sweep::sweep(&fmu, &ff, &defaults, &sets, 1, &|| {}).unwrap();
    let (e2, e1) = (efforts(&two), efforts(&one));
    for (n, (a, b)) in e2.iter().zip(&e1).enumerate() {
        for (x, y) in [
            (a.j_tau2, b.j_tau2),
            (a.w_pos, b.w_pos),
            (a.w_neg, b.w_neg),
            (a.max_err_deg, b.max_err_deg),
        ] {
            assert_eq!(
                x.to_bits(),
                y.to_bits(),
                "set {n}: 2 threads {a:?}, 1 thread {b:?}"
            );
        }
    }

    let plain = plain_run_j_tau2(&fmu, &ff);
    assert_eq!(
        e2[0].j_tau2.to_bits(),
        plain.to_bits(),
        "default row {} vs plain run {plain}",
        e2[0].j_tau2
    );

    for (n, e) in e2.iter().enumerate() {
        assert!(e.j_tau2 > 0.0 && e.j_tau2.is_finite(), "set {n}: {e:?}");
        assert!(e.w_pos > 0.0 && e.w_neg > 0.0, "set {n}: {e:?}");
        assert_eq!(e.metabolic(), e.w_pos / 0.25 + e.w_neg / 1.2);
        // With its own exact feed-forward every set tracks like the defaults do (below 1 deg; a
        // set run with the default table misses by tens of degrees at the swing knee).
        assert!(e.max_err_deg < 1.0, "set {n}: {e:?} {:?}", sets[n]);
    }
    // The springs matter: J_tau2 differs between the sets.
    let (lo, hi) = e2.iter().fold((f64::INFINITY, 0.0f64), |(l, h), e| {
        (l.min(e.j_tau2), h.max(e.j_tau2))
    });
    assert!(hi > 1.05 * lo, "J_tau2 from {lo} to {hi}");

    // The CSV: header, one row per set, status ok, values read back exactly.
    let csv = sweep::to_csv(&sets, &two);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], sweep::COLUMNS.join(","));
    assert_eq!(lines.len(), SETS + 1);
    for (n, line) in lines[1..].iter().enumerate() {
        let v: Vec<&str> = line.split(',').collect();
        assert_eq!(v.len(), sweep::COLUMNS.len());
        assert_eq!(v[0], n.to_string());
        assert_eq!(v[11].parse::<f64>().unwrap(), e2[n].j_tau2);
        assert_eq!(v[6].parse::<f64>().unwrap(), sets[n].phi_rest[0]);
        assert_eq!(v[16], "ok");
    }
}

#[test]
fn design_is_a_latin_hypercube_within_the_bounds() {
    let bounds = sweep::bounds();
    // c_hinge in [0, 100]; phi_rest within each joint's range of motion, the spring design's
    // bounds, which contain the reference motion and the optimized design of docs/ASSIST.md §1.
    let ff = feedforward();
    let optimized = fmu_core::passive_exo5::Params::default();
    for i in 0..5 {
        assert_eq!((bounds.lo[i], bounds.hi[i]), (0.0, sweep::C_MAX));
        assert_eq!(bounds.lo[5 + i], sweep::REST_MIN_DEG[i].to_radians());
        assert_eq!(bounds.hi[5 + i], sweep::REST_MAX_DEG[i].to_radians());
        let inside = |x: f64| x >= bounds.lo[5 + i] && x <= bounds.hi[5 + i];
        assert!(ff.iter().all(|r| inside(r.phi_ref[i])), "hinge {}", i + 1);
        assert!(inside(optimized.phi_rest[i]) && optimized.c_hinge[i] <= sweep::C_MAX);
    }
    let defaults = Springs {
        c_hinge: [1.0; 5],
        phi_rest: [0.5; 5],
    };
    let n = 101;
    let sets = sweep::design(n, 7, defaults, &bounds);
    assert_eq!(sets[0], defaults);
    let m = n - 1;
    for j in 0..10 {
        let mut seen = vec![false; m];
        for s in &sets[1..] {
            let x = if j < 5 {
                s.c_hinge[j]
            } else {
                s.phi_rest[j - 5]
            };
            assert!(x >= bounds.lo[j] && x <= bounds.hi[j]);
            let stratum = ((x - bounds.lo[j]) / (bounds.hi[j] - bounds.lo[j]) * m as f64) as usize;
            assert!(
                !seen[stratum.min(m - 1)],
                "parameter {j}: two points in stratum {stratum}"
            );
            seen[stratum.min(m - 1)] = true;
        }
    }
    // Seeded: the same seed gives the same sets, another seed others.
    assert_eq!(sets, sweep::design(n, 7, defaults, &bounds));
    assert_ne!(sets, sweep::design(n, 8, defaults, &bounds));
    // SplitMix64's published first output for seed 0.
    assert_eq!(sweep::SplitMix64(0).next_u64(), 0xE220_A839_7B1D_CDAF);
}
