//! Leak checks: 10,000 instantiate/initialize/step/free cycles with every FMU-state function (each
//! in FMI 2.0 Co-Simulation, FMI 2.0 Model Exchange and FMI 3.0 Co-Simulation), plus
//! 20 load/unload cycles of the library, under valgrind memcheck: zero bytes definitely lost. And
//! the peak resident memory of a native run does not grow with the number of cycles. The walking
//! FMU's cycles (100 under valgrind, each stepping through the first heel strike) lose no byte
//! either.

use std::process::Command;

use exo_tests::{built_fmu, built_fmu3};

fn peaks(stdout: &str) -> (u64, u64) {
    let w: Vec<&str> = stdout.split_whitespace().collect();
    let get = |key: &str| {
        w.iter()
            .position(|x| *x == key)
            .and_then(|i| w.get(i + 1))
            .and_then(|v| v.parse().ok())
            .unwrap()
    };
    (get("peak_kib_at_tenth"), get("peak_kib_at_end"))
}

#[test]
fn ten_thousand_cycles_under_valgrind_lose_no_byte() {
    let cycles = std::env::var("EXO_LEAK_CYCLES").unwrap_or_else(|_| "10000".into());
    let out = Command::new("valgrind")
        .args([
            "--leak-check=full",
            "--errors-for-leak-kinds=definite",
            "--error-exitcode=33",
        ])
        .arg(env!("CARGO_BIN_EXE_leak_cycles"))
        .arg(built_fmu("PassiveExo5"))
        .arg(&cycles)
        .arg("20")
        .arg(built_fmu3("PassiveExo5"))
        .output()
        .expect("valgrind runs (Debian's valgrind package; scripts/setup.sh installs it)");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "valgrind reported errors ({:?}):\n{stderr}",
        out.status
    );
    assert_no_definite_leak(&stderr);
}

/// Valgrind's leak summary in `stderr` says that nothing is definitely lost.
fn assert_no_definite_leak(stderr: &str) {
    let lost = stderr
        .lines()
        .find(|l| l.contains("definitely lost:"))
        .unwrap_or("");
    assert!(
        lost.is_empty() || lost.contains("definitely lost: 0 bytes"),
        "{stderr}"
    );
    assert!(
        stderr.contains("All heap blocks were freed")
            || stderr.contains("definitely lost: 0 bytes"),
        "{stderr}"
    );
}

/// The walking FMU's cycles: 60 steps of 1 ms each, through the first heel strike (events
/// located in fmi2DoStep and fmi3DoStep, the strike applied by fmi2NewDiscreteStates in Model
/// Exchange), FMU states saved after it; 100 cycles (EXO_LEAK_CYCLES / 100) and 2 load/unload
/// cycles under valgrind lose no byte.
#[test]
fn the_walking_fmu_cycles_through_a_heel_strike_under_valgrind_lose_no_byte() {
    let cycles: usize = std::env::var("EXO_LEAK_CYCLES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000)
        / 100;
    let out = Command::new("valgrind")
        .args([
            "--leak-check=full",
            "--errors-for-leak-kinds=definite",
            "--error-exitcode=33",
        ])
        .arg(env!("CARGO_BIN_EXE_leak_cycles"))
        .arg(built_fmu("PassiveExo5Walk"))
        .arg(cycles.max(1).to_string())
        .arg("2")
        .arg(built_fmu3("PassiveExo5Walk"))
        .arg("60")
        .output()
        .expect("valgrind runs (Debian's valgrind package; scripts/setup.sh installs it)");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "valgrind reported errors ({:?}):\n{stderr}",
        out.status
    );
    assert!(
        String::from_utf8_lossy(&out.stdout)
            .contains(&format!("cycles {n} strikes {n} ", n = cycles.max(1))),
        "every cycle strikes once: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert_no_definite_leak(&stderr);
}

/// A host that frees an instance twice, calls it after freeing it and calls with pointers that
/// never were instances: every call is refused, and valgrind sees no read of freed or foreign
/// memory.
#[test]
fn calls_after_free_and_with_foreign_pointers_read_no_freed_memory() {
    let out = Command::new("valgrind")
        .args(["--error-exitcode=33", "--leak-check=no"])
        .arg(env!("CARGO_BIN_EXE_after_free"))
        .arg(built_fmu("PassiveExo5"))
        .output()
        .expect("valgrind runs (Debian's valgrind package; scripts/setup.sh installs it)");
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "valgrind or the host failed ({:?}):\n{stderr}",
        out.status
    );
    assert!(stdout.contains("refused 40"), "{stdout}");
    assert!(!stderr.contains("Invalid read"), "{stderr}");
    assert!(stderr.contains("ERROR SUMMARY: 0 errors"), "{stderr}");
}

#[test]
fn peak_memory_does_not_grow_with_the_number_of_cycles() {
    let out = Command::new(env!("CARGO_BIN_EXE_leak_cycles"))
        .arg(built_fmu("PassiveExo5"))
        .arg("10000")
        .arg("0")
        .arg(built_fmu3("PassiveExo5"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (tenth, end) = peaks(&String::from_utf8_lossy(&out.stdout));
    assert!(tenth > 0, "no memory figure read");
    // Peak after 1,000 cycles and after 10,000: the same, up to allocator noise (64 KiB).
    assert!(
        end <= tenth + 64,
        "peak memory grew from {tenth} KiB to {end} KiB over 9,000 cycles"
    );
}
