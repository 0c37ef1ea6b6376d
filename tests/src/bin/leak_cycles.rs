//! Runs N instantiate / initialize / step / FMU-state / free cycles of PassiveExo5.fmu, each once
//! through Co-Simulation and once through Model Exchange, for the leak tests (run under LeakSanitizer and valgrind by tests/tests/leaks.rs). Prints the peak
//! resident memory after a tenth of the cycles and at the end, so that growth shows.
//!
//! Usage: `leak_cycles FMU N [LOADS [FMU3 [STEPS]]]` (LOADS: extra load/unload cycles of the
//! library; FMU3: the FMI 3.0 build of the same model, whose cycles run beside the FMI 2.0 ones, or
//! `-` for none; STEPS: the 1 ms steps of each cycle, 3 by default; the walking FMU's tests take
//! 60, through its first heel strike, which the Model Exchange cycle applies in Event Mode).

use std::path::PathBuf;

use fmu_import::fmi3::Fmu3;
use fmu_import::Fmu;

fn peak_kib() -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

/// One cycle; returns the heel strikes of its co-simulation run (0 for a model without
/// `n_strikes`).
fn cycle(fmu: &Fmu, k: usize, steps: usize) -> i32 {
    let i = fmu.instantiate("leak").expect("instantiate");
    i.setup_experiment(Some(1e-6), 0.0, Some(0.36)).unwrap();
    i.set_real(&[fmu.vr("tau[1]")], &[(k % 7) as f64]).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    let outs = [fmu.vr("phi[1]"), fmu.vr("E_total")];
    let mut y = [0.0; 2];
    for s in 0..steps {
        i.do_step(s as f64 * 1e-3, 1e-3).unwrap();
        i.get_real(&outs, &mut y).unwrap();
    }
    let st = i.get_state().unwrap();
    let bytes = i.serialize(st).unwrap();
    let st2 = i.deserialize(&bytes).unwrap();
    i.set_state(st2).unwrap();
    i.do_step(steps as f64 * 1e-3, 1e-3).unwrap();
    let mut strikes = 0;
    if fmu.md.model_variables.iter().any(|v| v.name == "n_strikes") {
        let vr = fmu.vr("n_strikes");
        let s = unsafe { (fmu.api.get_integer)(i.c, &vr, 1, &mut strikes) };
        assert_eq!(s, fmi::fmi2OK);
    }
    i.free_state(st).unwrap();
    i.free_state(st2).unwrap();
    // A state left unfreed is freed with the instance; a refused call allocates nothing lasting.
    let _unfreed = i.get_state().unwrap();
    let _ = i.set_real(&[9999], &[1.0]);
    let _ = i.deserialize(&bytes[..10]);
    i.terminate().unwrap();
    i.reset().unwrap();
    cycle_model_exchange(fmu, k, steps);
    strikes
}

/// The same through Model Exchange: the event iteration, a few Euler steps, FMU states.
fn cycle_model_exchange(fmu: &Fmu, k: usize, steps: usize) {
    let i = fmu
        .instantiate_model_exchange("leak-me")
        .expect("instantiate");
    i.setup_experiment(None, 0.0, None).unwrap();
    i.set_real(&[fmu.vr("tau[1]")], &[(k % 7) as f64]).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    i.new_discrete_states().unwrap();
    i.enter_continuous_time_mode().unwrap();
    let nx = fmu.continuous_state_count();
    let nz = fmu.md.number_of_event_indicators as usize;
    let (mut x, mut dx) = (vec![0.0; nx], vec![0.0; nx]);
    let (mut z0, mut z) = (vec![0.0; nz], vec![0.0; nz]);
    i.get_event_indicators(&mut z0).unwrap();
    for s in 0..steps {
        i.get_continuous_states(&mut x).unwrap();
        i.get_derivatives(&mut dx).unwrap();
        for (x, d) in x.iter_mut().zip(&dx) {
            *x += 1e-3 * d;
        }
        i.set_time((s + 1) as f64 * 1e-3).unwrap();
        i.set_continuous_states(&x).unwrap();
        i.completed_integrator_step().unwrap();
        i.get_event_indicators(&mut z).unwrap();
        if z.iter().zip(&z0).any(|(a, b)| (*a > 0.0) != (*b > 0.0)) {
            i.enter_event_mode().unwrap();
            i.new_discrete_states().unwrap();
            i.enter_continuous_time_mode().unwrap();
            i.get_event_indicators(&mut z).unwrap();
        }
        z0.copy_from_slice(&z);
    }
    let st = i.get_state().unwrap();
    let bytes = i.serialize(st).unwrap();
    let st2 = i.deserialize(&bytes).unwrap();
    i.set_state(st2).unwrap();
    i.free_state(st).unwrap();
    i.free_state(st2).unwrap();
    let _unfreed = i.get_state().unwrap();
    let _ = i.set_continuous_states(&x[..1]);
    let _ = i.get_derivatives(&mut dx[..2]);
    i.terminate().unwrap();
}

/// An FMI 3.0 Co-Simulation cycle: initialize, steps, FMU states, a refused call, free.
fn cycle_fmi3(fmu3: &Fmu3, tau1: u32, k: usize, steps: usize) {
    let i = fmu3
        .instantiate_co_simulation("leak3")
        .expect("instantiate");
    i.set_float64(&[tau1], &[(k % 7) as f64]).unwrap();
    i.enter_initialization_mode(Some(1e-6), 0.0, Some(0.36))
        .unwrap();
    i.exit_initialization_mode().unwrap();
    for s in 0..steps {
        assert_eq!(i.do_step(s as f64 * 1e-3, 1e-3).status, fmi::fmi3OK);
    }
    let st = i.get_state().unwrap();
    let bytes = i.serialize(st).unwrap();
    let st2 = i.deserialize(&bytes).unwrap();
    i.set_state(st2).unwrap();
    i.free_state(st).unwrap();
    let _unfreed = i.get_state().unwrap();
    let _ = i.set_float64(&[9999], &[1.0]);
    let _ = i.deserialize(&bytes[..10]);
    i.terminate().unwrap();
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = PathBuf::from(args.get(1).expect("usage: leak_cycles FMU N [LOADS]"));
    let n: usize = args
        .get(2)
        .and_then(|s| s.parse().ok())
        .expect("usage: leak_cycles FMU N [LOADS]");
    let loads: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(0);
    let steps: usize = args.get(5).and_then(|s| s.parse().ok()).unwrap_or(3);
    for _ in 0..loads {
        let fmu = Fmu::load(&path).expect("load");
        cycle(&fmu, 0, steps);
    }
    let fmu = Fmu::load(&path).expect("load");
    let fmu3 = args
        .get(4)
        .filter(|p| *p != "-")
        .map(|p| Fmu3::load(p.as_ref()).expect("load the FMI 3.0 FMU"));
    let tau1 = fmu.vr("tau[1]");
    let mut early = 0;
    let mut strikes = 0;
    for k in 0..n {
        strikes += cycle(&fmu, k, steps);
        if let Some(f3) = &fmu3 {
            cycle_fmi3(f3, tau1, k, steps);
        }
        if k + 1 == (n / 10).max(1) {
            early = peak_kib();
        }
    }
    println!(
        "cycles {n} strikes {strikes} peak_kib_at_tenth {early} peak_kib_at_end {}",
        peak_kib()
    );
}
