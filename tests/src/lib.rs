//! Helpers of the cross-crate tests. The tests load the packaged FMUs with the `fmu-import`
//! crate; what they need beyond it is the FMUs themselves, built from this workspace's sources.
//! That lives here rather than in the importer because it runs the workspace's packager at a path
//! relative to this crate: it is a fact about this repository's layout, not about importing FMUs.

use std::path::{Path, PathBuf};

/// Path of `<model>.fmu` as the packager of this workspace builds it into `target/fmu-test/`.
/// The first call in a process runs `cargo run --release -p fmu-export -- build --out
/// target/fmu-test` from the workspace root, so the tests always load FMUs built from the sources
/// they test (cargo rebuilds the library only when it is out of date).
pub fn built_fmu(model: &str) -> PathBuf {
    static BUILT: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    BUILT
        .get_or_init(|| package("fmu-test", &[]))
        .join(format!("{model}.fmu"))
}

/// [`built_fmu`] for the FMI 3.0 FMUs: `--fmi-version 3` into `target/fmu-test3/`.
pub fn built_fmu3(model: &str) -> PathBuf {
    static BUILT: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    BUILT
        .get_or_init(|| package("fmu-test3", &["--fmi-version", "3"]))
        .join(format!("{model}.fmu"))
}

/// Path of a test-only model's `<model>.fmu` (a `test_entry` of the registry, such as
/// BouncingBall): the packager builds it when named (`--model <model>`, which builds the library
/// with the `test-models` feature), into `target/fmu-test-models/<model>-fmi<version>/`, once
/// per process and model and version (2 or 3).
pub fn built_test_fmu(model: &str, fmi_version: u8) -> PathBuf {
    static BUILT: std::sync::Mutex<Vec<(String, PathBuf)>> = std::sync::Mutex::new(Vec::new());
    let key = format!("{model}-fmi{fmi_version}");
    let mut built = BUILT.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, p)) = built.iter().find(|(k, _)| *k == key) {
        return p.clone();
    }
    let version = fmi_version.to_string();
    let out = package(
        &format!("fmu-test-models/{key}"),
        &["--model", model, "--fmi-version", &version],
    );
    let path = out.join(format!("{model}.fmu"));
    built.push((key, path.clone()));
    path
}

/// Runs the workspace's packager into `target/<folder>` with `extra` arguments.
fn package(folder: &str, extra: &[&str]) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf();
    let out = root.join("target").join(folder);
    let status = std::process::Command::new(env!("CARGO"))
        .args([
            "run",
            "--release",
            "-q",
            "-p",
            "fmu-export",
            "--",
            "build",
            "--out",
        ])
        .arg(&out)
        .args(extra)
        .current_dir(&root)
        .status()
        .expect("cargo runs");
    assert!(status.success(), "the packager failed");
    out
}
