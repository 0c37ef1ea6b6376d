//! A sweep of PassiveExo5's hinge springs: N parameter sets of `c_hinge[1..5]` and
//! `phi_rest[1..5]`, each run through the FMU over the 0.36 s phase under the reference PI +
//! feed-forward controller of [`crate::passive_pi`], with the human's effort read from the FMU at
//! the end. The example `sweep` runs it on all cores and writes the table; tests/tests/sweep.rs
//! and the Python sweep (examples/python/sweep_dask.py, the same design and the same run) check
//! it.
//!
//! # The parameter sets
//! Row 0 is the FMU's default parameter set (the start values of its model description, so a
//! change of the defaults in fmu-core follows here). Rows 1..N−1 are a Latin hypercube of N − 1
//! points in the 10 parameters: for each parameter j (c_hinge[1..5], then phi_rest[1..5]) a
//! random permutation π_j of 0..N−2 and per point m a jitter r ∈ [0, 1),
//! u_mj = (π_j(m) + r) / (N − 1), mapped linearly onto the parameter's bounds:
//!
//! - `c_hinge[i]` ∈ [0, [`C_MAX`]] N·m/rad and `phi_rest[i]` within the joint's range of motion
//!   ([`REST_MIN_DEG`], [`REST_MAX_DEG`]): the bounds of the spring design
//!   ([`crate::spring_design`], whose module documentation gives their reasons), so the sweep
//!   covers the box the optimization searched.
//!
//! The random numbers are SplitMix64 ([`SplitMix64`]) from `seed`: permutations by Fisher–Yates
//! (i from N−2 down to 1, k = next_u64 mod (i + 1), swap π(i), π(k)), then the N − 1 jitters,
//! parameter by parameter. The design depends on N: a 16-set sweep is not the first 16 rows of a
//! 10,000-set one.
//!
//! # The feed-forward of each set
//! The table's τ_ff is the inverse dynamics for the default springs. A hinge spring enters only
//! its own hinge's equation, and the table's link springs sit at static equilibrium whatever
//! c_hinge is, so for springs (c, φr) the exact feed-forward is
//! τ_ff,i(t) = τ_table,i(t) + ((c_i − c_def,i) φ_ref,i(t) − (c_i φr_i − c_def,i φr_def,i)),
//! evaluated in this order (the Python master does the same operations, so the torques agree
//! bit for bit).

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use fmu_import::{Fmu, Instance};

use crate::passive_pi::{Controller, FeedForward};
pub use crate::spring_design::{C_MAX, REST_MAX_DEG, REST_MIN_DEG};
/// The seed of the example's design.
pub const DEFAULT_SEED: u64 = 2026;
/// Communication step in s and number of steps of the phase (those of `pi_control`).
pub const H: f64 = 1e-3;
/// Number of communication steps over the 0.36 s phase.
pub const N_STEPS: usize = 360;

/// Positive and negative muscle work efficiencies of the metabolic proxy W⁺/0.25 + W⁻/1.2.
pub const EFF_POS: f64 = 0.25;
/// See [`EFF_POS`].
pub const EFF_NEG: f64 = 1.2;

/// The columns of the table, in order.
pub const COLUMNS: [&str; 17] = [
    "set",
    "c_hinge[1]",
    "c_hinge[2]",
    "c_hinge[3]",
    "c_hinge[4]",
    "c_hinge[5]",
    "phi_rest[1]",
    "phi_rest[2]",
    "phi_rest[3]",
    "phi_rest[4]",
    "phi_rest[5]",
    "J_tau2",
    "W_human_pos",
    "W_human_neg",
    "metabolic_proxy",
    "max_track_err_deg",
    "status",
];

/// One parameter set: the hinge spring stiffnesses (N·m/rad) and rest angles (rad), the spring
/// design's type.
pub use crate::spring_design::Design as Springs;

/// The bounds of the design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Lower bounds, in the order c_hinge[1..5], phi_rest[1..5].
    pub lo: [f64; 10],
    /// Upper bounds, same order.
    pub hi: [f64; 10],
}

/// SplitMix64 (Steele, Lea and Flood's generator), small enough to write identically in Python.
#[derive(Debug, Clone)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A double in [0, 1): the top 53 bits times 2⁻⁵³.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// The FMU's default springs: the start values of `c_hinge[i]` and `phi_rest[i]` in its model
/// description.
pub fn default_springs(fmu: &Fmu) -> Result<Springs, String> {
    let start = |name: &str| -> Result<f64, String> {
        let v = fmu
            .md
            .model_variables
            .iter()
            .find(|v| v.name == name)
            .ok_or_else(|| format!("the FMU has no variable {name}: is it PassiveExo5.fmu?"))?;
        match &v.kind {
            model_description::VariableKind::Real { start: Some(s), .. } => Ok(*s),
            _ => Err(format!(
                "the FMU's {name} is not a Real with a start value: is it PassiveExo5.fmu?"
            )),
        }
    };
    let mut s = Springs {
        c_hinge: [0.0; 5],
        phi_rest: [0.0; 5],
    };
    for i in 0..5 {
        s.c_hinge[i] = start(&format!("c_hinge[{}]", i + 1))?;
        s.phi_rest[i] = start(&format!("phi_rest[{}]", i + 1))?;
    }
    Ok(s)
}

/// The design's bounds: c_hinge in [0, C_MAX], phi_rest within each joint's range of motion
/// ([`REST_MIN_DEG`], [`REST_MAX_DEG`]).
pub fn bounds() -> Bounds {
    let mut lo = [0.0; 10];
    let mut hi = [C_MAX; 10];
    for i in 0..5 {
        lo[5 + i] = REST_MIN_DEG[i].to_radians();
        hi[5 + i] = REST_MAX_DEG[i].to_radians();
    }
    Bounds { lo, hi }
}

/// The `n` parameter sets of the design (module docs): row 0 `defaults`, rows 1..n−1 the Latin
/// hypercube from `seed` within `bounds`.
pub fn design(n: usize, seed: u64, defaults: Springs, bounds: &Bounds) -> Vec<Springs> {
    let mut sets = Vec::with_capacity(n);
    if n == 0 {
        return sets;
    }
    sets.push(defaults);
    let m = n - 1;
    if m == 0 {
        return sets;
    }
    let mut rng = SplitMix64(seed);
    let mut u = vec![[0.0f64; 10]; m];
    for j in 0..10 {
        let mut perm: Vec<usize> = (0..m).collect();
        for i in (1..m).rev() {
            let k = (rng.next_u64() % (i as u64 + 1)) as usize;
            perm.swap(i, k);
        }
        for (row, &p) in u.iter_mut().zip(&perm) {
            row[j] = (p as f64 + rng.next_f64()) / m as f64;
        }
    }
    for row in &u {
        let x: [f64; 10] =
            std::array::from_fn(|j| bounds.lo[j] + (bounds.hi[j] - bounds.lo[j]) * row[j]);
        sets.push(Springs {
            c_hinge: [x[0], x[1], x[2], x[3], x[4]],
            phi_rest: [x[5], x[6], x[7], x[8], x[9]],
        });
    }
    sets
}

/// The feed-forward table for the springs `s`, from the table `ff` made for `defaults` (module
/// docs: exact, since a hinge spring only adds its own torque to its own hinge).
pub fn feedforward_for(ff: &[FeedForward], s: &Springs, defaults: &Springs) -> Vec<FeedForward> {
    ff.iter()
        .map(|r| {
            let mut r = *r;
            for i in 0..5 {
                let (c, pr) = (s.c_hinge[i], s.phi_rest[i]);
                let (cd, prd) = (defaults.c_hinge[i], defaults.phi_rest[i]);
                r.tau_ff[i] += (c - cd) * r.phi_ref[i] - (c * pr - cd * prd);
            }
            r
        })
        .collect()
}

/// The effort figures of one run, at the end of the phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Effort {
    /// ∫ Σ τᵢ² dt in N²·m²·s.
    pub j_tau2: f64,
    /// ∫ Σ max(τᵢ φ̇ᵢ, 0) dt in J.
    pub w_pos: f64,
    /// ∫ Σ max(−τᵢ φ̇ᵢ, 0) dt in J.
    pub w_neg: f64,
    /// The largest |φᵢ − φ_ref,i| over the 361 communication points and the 5 hinges, in degrees.
    pub max_err_deg: f64,
}

impl Effort {
    /// The metabolic proxy W⁺/0.25 + W⁻/1.2 in J.
    pub fn metabolic(&self) -> f64 {
        self.w_pos / EFF_POS + self.w_neg / EFF_NEG
    }
}

/// How a run ended: its effort, or why not.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The phase ran to its end.
    Ok(Effort),
    /// An FMI call returned an error (the message says which and what the FMU logged).
    FmuError(String),
    /// The controller produced a non-finite torque.
    NonFinite(String),
}

impl Outcome {
    /// The table's status column.
    pub fn status(&self) -> &'static str {
        match self {
            Outcome::Ok(_) => "ok",
            Outcome::FmuError(_) => "fmu_error",
            Outcome::NonFinite(_) => "nonfinite",
        }
    }
}

/// The value references a run needs.
pub struct Vrs {
    phi: Vec<u32>,
    dphi: Vec<u32>,
    xi: Vec<u32>,
    dxi: Vec<u32>,
    tau: Vec<u32>,
    c_hinge: Vec<u32>,
    phi_rest: Vec<u32>,
    measured: Vec<u32>,
    effort: Vec<u32>,
    init_equilibrium: u32,
}

impl Vrs {
    /// Looks the names up once (an FMU without them is not PassiveExo5: an error naming it).
    pub fn new(fmu: &Fmu) -> Result<Vrs, String> {
        let find = |n: &str| {
            fmu.md
                .model_variables
                .iter()
                .find(|v| v.name == n)
                .map(|v| v.value_reference)
                .ok_or_else(|| format!("the FMU has no variable {n}: is it PassiveExo5.fmu?"))
        };
        let five = |p: &str| -> Result<Vec<u32>, String> {
            (1..=5).map(|i| find(&format!("{p}[{i}]"))).collect()
        };
        let phi: Vec<u32> = five("phi")?;
        let dphi: Vec<u32> = five("dphi")?;
        Ok(Vrs {
            measured: phi.iter().chain(&dphi).copied().collect(),
            phi,
            dphi,
            xi: five("xi")?,
            dxi: five("dxi")?,
            tau: five("tau")?,
            c_hinge: five("c_hinge")?,
            phi_rest: five("phi_rest")?,
            effort: vec![find("J_tau2")?, find("W_human_pos")?, find("W_human_neg")?],
            init_equilibrium: find("init_equilibrium")?,
        })
    }
}

/// One phase in a fresh instance, the calls of the example `pi_control` (tolerance 1e-6, start
/// state the reference's, the link springs' static equilibrium), with `springs` set before
/// initialization (None: the FMU's defaults untouched) and the feed-forward `ff` (for those
/// springs: [`feedforward_for`]).
pub fn run_phase(fmu: &Fmu, vrs: &Vrs, ff: &[FeedForward], springs: Option<&Springs>) -> Outcome {
    let inst = match fmu.instantiate("sweep") {
        Ok(i) => i,
        Err(e) => return Outcome::FmuError(e.to_string()),
    };
    match phase(&inst, vrs, ff, springs) {
        Ok(o) => o,
        Err(e) => Outcome::FmuError(format!("{e}: {:?}", inst.messages().last())),
    }
}

fn phase(
    inst: &Instance<'_>,
    vrs: &Vrs,
    ff: &[FeedForward],
    springs: Option<&Springs>,
) -> Result<Outcome, fmu_import::CallError> {
    inst.setup_experiment(Some(1e-6), 0.0, Some(0.36))?;
    let r0 = &ff[0];
    inst.set_real(&vrs.phi, &r0.phi_ref)?;
    inst.set_real(&vrs.dphi, &r0.dphi_ref)?;
    inst.set_real(&vrs.xi, &r0.xi_eq)?;
    inst.set_real(&vrs.dxi, &[0.0; 5])?;
    inst.set_boolean(&[vrs.init_equilibrium], &[true])?;
    if let Some(s) = springs {
        inst.set_real(&vrs.c_hinge, &s.c_hinge)?;
        inst.set_real(&vrs.phi_rest, &s.phi_rest)?;
    }
    inst.enter_initialization_mode()?;
    inst.exit_initialization_mode()?;
    let mut ctl = Controller::default();
    let mut y = [0.0; 10];
    let mut worst = 0.0f64;
    for (k, row) in ff.iter().enumerate().take(N_STEPS + 1) {
        inst.get_real(&vrs.measured, &mut y)?;
        for (phi, phi_ref) in y[..5].iter().zip(&row.phi_ref) {
            worst = worst.max((phi - phi_ref).abs());
        }
        if k < N_STEPS {
            let dphi = [y[5], y[6], y[7], y[8], y[9]];
            let tau = ctl.torques(row, &dphi, H);
            if !tau.iter().all(|t| t.is_finite()) {
                let _ = inst.terminate();
                return Ok(Outcome::NonFinite(format!(
                    "non-finite torque at t = {}: {tau:?}",
                    k as f64 * H
                )));
            }
            inst.set_real(&vrs.tau, &tau)?;
            inst.do_step(k as f64 * H, H)?;
        }
    }
    let mut e = [0.0; 3];
    inst.get_real(&vrs.effort, &mut e)?;
    inst.terminate()?;
    Ok(Outcome::Ok(Effort {
        j_tau2: e[0],
        w_pos: e[1],
        w_neg: e[2],
        max_err_deg: worst.to_degrees(),
    }))
}

/// Runs every set of `sets` (each with its own feed-forward from the table `ff` made for
/// `defaults`) on `threads` threads; `done` is called after each run (the progress bar). The
/// outcomes are in the order of `sets` whatever the number of threads: every run is a fresh
/// instance, so a run's result does not depend on which thread ran it or when.
///
/// Threads: std::thread::scope with an atomic counter handing out the next set (dynamic load
/// balancing, a failed or slow run does not hold back a thread's share); the FMU is loaded once
/// and shared, each run instantiates its own slave.
pub fn sweep(
    fmu: &Fmu,
    ff: &[FeedForward],
    defaults: &Springs,
    sets: &[Springs],
    threads: usize,
    done: &(dyn Fn() + Sync),
) -> Result<Vec<Outcome>, String> {
    if threads == 0 {
        return Err("--threads must be at least 1".into());
    }
    if ff.len() != N_STEPS + 1 {
        return Err(format!(
            "the feed-forward table has {} rows, the phase needs {} (every 1 ms from 0 to 0.36 s)",
            ff.len(),
            N_STEPS + 1
        ));
    }
    let vrs = Vrs::new(fmu)?;
    let next = AtomicUsize::new(0);
    let slots: Mutex<Vec<Option<Outcome>>> = Mutex::new(vec![None; sets.len()]);
    std::thread::scope(|scope| {
        for _ in 0..threads.min(sets.len().max(1)) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= sets.len() {
                    break;
                }
                let table = feedforward_for(ff, &sets[i], defaults);
                let out = run_phase(fmu, &vrs, &table, Some(&sets[i]));
                slots.lock().unwrap()[i] = Some(out);
                done();
            });
        }
    });
    Ok(slots
        .into_inner()
        .unwrap()
        .into_iter()
        .map(|o| o.expect("every set ran"))
        .collect())
}

/// The table as CSV: the header [`COLUMNS`], one row per set; numbers in Rust's shortest
/// round-trip form (a reader gets the same doubles back), NaN for the figures of a failed set.
pub fn to_csv(sets: &[Springs], outcomes: &[Outcome]) -> String {
    let mut s = COLUMNS.join(",") + "\n";
    for (n, (p, o)) in sets.iter().zip(outcomes).enumerate() {
        let mut row = vec![n.to_string()];
        row.extend(
            p.c_hinge
                .iter()
                .chain(&p.phi_rest)
                .map(|v| format!("{v:e}")),
        );
        let figs = match o {
            Outcome::Ok(e) => [e.j_tau2, e.w_pos, e.w_neg, e.metabolic(), e.max_err_deg],
            _ => [f64::NAN; 5],
        };
        row.extend(figs.iter().map(|v| format!("{v:e}")));
        row.push(o.status().to_string());
        s += &(row.join(",") + "\n");
    }
    s
}

/// Writes [`to_csv`] to `path`, creating its folder.
pub fn write_csv(path: &Path, sets: &[Springs], outcomes: &[Outcome]) -> Result<(), String> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| {
            format!(
                "cannot create the folder {}: {e}; choose another --out",
                dir.display()
            )
        })?;
    }
    std::fs::write(path, to_csv(sets, outcomes))
        .map_err(|e| format!("cannot write {}: {e}; choose another --out", path.display()))
}
