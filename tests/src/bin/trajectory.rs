//! Prints the bits of a PassiveExo5 trajectory (50 steps with time-varying inputs), so that
//! tests can compare runs in separate processes bit for bit. Usage: `trajectory FMU`.

use fmu_import::Fmu;

fn main() {
    let path = std::env::args().nth(1).expect("usage: trajectory FMU");
    let fmu = Fmu::load(std::path::Path::new(&path)).expect("load");
    let i = fmu.instantiate("trajectory").expect("instantiate");
    i.setup_experiment(Some(1e-6), 0.0, Some(0.36)).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    let outs: Vec<u32> = fmu.vrs(&[
        "phi[1]", "phi[2]", "phi[3]", "phi[4]", "phi[5]", "xi[1]", "E_total",
    ]);
    let mut y = vec![0.0; outs.len()];
    for s in 0..50 {
        i.set_real(&[fmu.vr("tau[2]")], &[(s as f64 * 0.1).cos() * 5.0])
            .unwrap();
        i.do_step(s as f64 * 1e-3, 1e-3).unwrap();
        i.get_real(&outs, &mut y).unwrap();
        let line: Vec<String> = y.iter().map(|v| format!("{:016x}", v.to_bits())).collect();
        println!("{}", line.join(" "));
    }
}
