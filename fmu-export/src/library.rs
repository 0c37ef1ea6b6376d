//! The library to package: which build of `fmu-runtime` goes into the .fmu, and building it.
//!
//! The packager and the library are separate packages, so `cargo run -p fmu-export` builds only
//! the packager; the packager builds the library itself, in the workspace it was built from and
//! into the same target directory and profile as its own executable (`<target-dir>/release/`
//! for `cargo run --release`), so that a second run finds everything up to date:
//! - on x86-64 Linux with cargo-zigbuild available, `cargo zigbuild -p fmu-runtime --lib` against
//!   the glibc baseline ([`crate::baseline`]);
//! - otherwise `$CARGO build -p fmu-runtime --lib` (`CARGO` is the cargo that started the
//!   packager; `cargo` on PATH when it was started otherwise), and the library cargo writes
//!   next to the packager.
//!
//! `--lib PATH` skips the build and packages the given file.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::baseline;
use crate::platform::Platform;

/// Where the library to package came from.
pub enum Source {
    /// `--lib PATH`.
    Given,
    /// Cargo's build for this machine, asked for with `--native` or where FMI names no baseline.
    Native,
    /// Cargo's build for this machine because the baseline could not be built: why.
    Fallback(String),
    /// Built against the glibc baseline by `cargo zigbuild`.
    Baseline,
}

/// The cargo output directory of one profile: `<dir>/<profile>/`, where the packager runs from.
pub struct ProfileDir {
    /// The target directory (`target`, or CARGO_TARGET_DIR).
    pub target_dir: PathBuf,
    /// The profile's name (`release`, `debug` or a custom profile).
    pub profile: String,
}

impl ProfileDir {
    /// The directory of the running packager executable.
    pub fn of_this_executable() -> Result<ProfileDir, String> {
        let exe = std::env::current_exe()
            .map_err(|e| format!("cannot locate the packager executable: {e}; pass --lib PATH"))?;
        let not_cargo =
            "the packager is not in a cargo target directory; pass --lib PATH".to_owned();
        let dir = exe.parent().ok_or(not_cargo.clone())?;
        let profile = dir
            .file_name()
            .and_then(|n| n.to_str())
            .ok_or(not_cargo.clone())?
            .to_owned();
        let target_dir = dir.parent().ok_or(not_cargo)?.to_path_buf();
        Ok(ProfileDir {
            target_dir,
            profile,
        })
    }

    /// `<target-dir>/<profile>`.
    pub fn path(&self) -> PathBuf {
        self.target_dir.join(&self.profile)
    }

    /// The cargo arguments that select this profile (`--release` for `release`).
    pub fn cargo_args(&self) -> Vec<String> {
        match self.profile.as_str() {
            "debug" => vec![],
            "release" => vec!["--release".into()],
            other => vec!["--profile".into(), other.into()],
        }
    }
}

/// Runs `cmd` (shown as `shown` in messages), failing with what to do instead.
fn run(mut cmd: Command, shown: &str, instead: &str) -> Result<(), String> {
    let status = cmd
        .status()
        .map_err(|e| format!("cannot run `{shown}`: {e}; {instead}"))?;
    if !status.success() {
        return Err(format!("`{shown}` failed ({status}); {instead}"));
    }
    Ok(())
}

/// Builds the library for this machine with cargo (`cargo build -p fmu-runtime --lib`, in the
/// packager's profile and target directory, with `features` if given) and returns its path.
fn build_native(
    platform: &Platform,
    root: &Path,
    dir: &ProfileDir,
    features: Option<&str>,
) -> Result<PathBuf, String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut args: Vec<String> = vec![
        "build".into(),
        "--quiet".into(),
        "-p".into(),
        "fmu-runtime".into(),
        "--lib".into(),
    ];
    args.extend(dir.cargo_args());
    if let Some(f) = features {
        args.extend(["--features".into(), f.into()]);
    }
    let shown = format!("cargo {}", args.join(" "));
    eprintln!("fmu-export: building the library with `{shown}`");
    let mut cmd = Command::new(&cargo);
    cmd.args(&args)
        .arg("--target-dir")
        .arg(&dir.target_dir)
        .current_dir(root);
    run(
        cmd,
        &shown,
        "fix the build, or build the library yourself and pass it with --lib PATH",
    )?;
    Ok(dir.path().join(platform.lib_file))
}

/// The library to package when no --lib is given, built first: against the glibc baseline where
/// FMI's platform has one and cargo-zigbuild is available (unless `native`), else by cargo for
/// this machine.
pub fn build(
    platform: &Platform,
    native: bool,
    features: Option<&str>,
) -> Result<(PathBuf, Source), String> {
    let dir = ProfileDir::of_this_executable()?;
    let root = baseline::workspace_root();
    let source = match platform.glibc_baseline_target {
        Some(target) if !native => {
            let zigbuild = baseline::find_zigbuild(root.as_deref());
            match (zigbuild, root.as_deref()) {
                _ if baseline::nested() => Source::Fallback(
                    "started by the packager's own cargo zigbuild".to_owned(),
                ),
                (None, _) => Source::Fallback(
                    "cargo-zigbuild is neither on PATH nor in .venv/bin (scripts/setup.sh installs it)"
                        .to_owned(),
                ),
                (Some(_), None) => Source::Native,
                (Some(z), Some(r)) => {
                    eprintln!(
                        "fmu-export: building the library against glibc {} with {}",
                        baseline::GLIBC_BASELINE,
                        z.display()
                    );
                    let lib =
                        baseline::build_library(&z, r, &dir, target, platform.lib_file, features)?;
                    return Ok((lib, Source::Baseline));
                }
            }
        }
        _ => Source::Native,
    };
    let root = root.ok_or_else(|| {
        format!(
            "the workspace this packager was built from is no longer at {}, so it cannot build the \
             library: pass --lib PATH",
            Path::new(env!("CARGO_MANIFEST_DIR")).display()
        )
    })?;
    let lib = build_native(platform, &root, &dir, features)?;
    Ok((lib, source))
}
