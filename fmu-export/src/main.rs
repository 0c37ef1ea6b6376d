//! The packager: writes one .fmu per model of the library.
//!
//! ```text
//! cargo run --release -p fmu-export -- build --out dist
//! ```
//! Each FMU holds modelDescription.xml (generated from the model's variable table, the same table
//! the library dispatches through), this crate's cdylib for the platform the packager runs on
//! (`binaries/linux64/<Model>.so` here; `win64/<Model>.dll` or `darwin64/<Model>.dylib` when run
//! there, see [`fmu_export::platform`]), and `documentation/index.html`.
//!
//! On x86-64 Linux the library is linked against glibc 2.17 with `cargo zigbuild` when that tool
//! is in the workspace's `.venv/bin` or on PATH (scripts/setup.sh installs it from PyPI), so that
//! the FMU loads on RHEL 8, Ubuntu 20.04 and Debian 11 too ([`baseline`]). Without it the packager
//! needs only cargo (no Python, no network) and packages cargo's own build, saying which glibc
//! that one needs.

mod baseline;
mod docs;

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use fmu_export::description::model_description;
use fmu_export::platform::{self, Platform};
use fmu_export::registry::models;

#[derive(Parser)]
#[command(
    name = "fmu-export",
    version,
    about = "Packages the exoskeleton models of this library as FMI 2.0 Co-Simulation FMUs"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Write <OUT>/<Model>.fmu for every model (or the ones named with --model).
    Build {
        /// Output directory; created if missing, other files in it are left alone.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// The FMU library to package. Default on x86-64 Linux: the library linked against glibc
        /// 2.17, which the packager builds with `cargo zigbuild` when cargo-zigbuild is in
        /// .venv/bin or on PATH; otherwise (and elsewhere) libfmu_export.so, fmu_export.dll or
        /// libfmu_export.dylib next to this executable, which `cargo build --release -p
        /// fmu-export` produces.
        #[arg(long, value_name = "PATH", conflicts_with = "native")]
        lib: Option<PathBuf>,
        /// Package the library cargo built for this machine (next to this executable, linked
        /// against this machine's glibc) even where cargo-zigbuild is available.
        #[arg(long)]
        native: bool,
        /// Package only this model (repeatable). Default: every model.
        #[arg(long = "model", value_name = "NAME")]
        models: Vec<String>,
    },
    /// List the models of the library with their GUIDs.
    List,
}

fn default_lib(platform: &Platform) -> Result<PathBuf, String> {
    let exe = std::env::current_exe()
        .map_err(|e| format!("cannot locate the packager executable: {e}; pass --lib PATH"))?;
    let dir = exe
        .parent()
        .ok_or("the packager executable has no parent directory; pass --lib PATH")?;
    Ok(dir.join(platform.lib_file))
}

/// xs:dateTime in UTC for a Unix time (SOURCE_DATE_EPOCH is honoured for reproducible builds).
fn date_time_utc(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = if m <= 2 { y + 1 } else { y };
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

fn now_secs() -> u64 {
    if let Some(s) = std::env::var("SOURCE_DATE_EPOCH")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        return s;
    }
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}

fn write_fmu(path: &Path, xml: &str, lib: &[u8], lib_entry: &str, doc: &str) -> Result<(), String> {
    let tmp = path.with_extension("fmu.partial");
    let file = fs::File::create(&tmp).map_err(|e| {
        format!(
            "cannot create {}: {e}; check that the directory is writable",
            tmp.display()
        )
    })?;
    let mut zip = zip::ZipWriter::new(file);
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    let entries: [(String, &[u8], u32); 3] = [
        ("modelDescription.xml".into(), xml.as_bytes(), 0o644),
        (lib_entry.to_owned(), lib, 0o755),
        ("documentation/index.html".into(), doc.as_bytes(), 0o644),
    ];
    let err = |e: &dyn std::fmt::Display| format!("cannot write {}: {e}", tmp.display());
    for (name, data, mode) in entries {
        zip.start_file(name, opts.unix_permissions(mode))
            .map_err(|e| err(&e))?;
        zip.write_all(data).map_err(|e| err(&e))?;
    }
    zip.finish().map_err(|e| err(&e))?;
    fs::rename(&tmp, path)
        .map_err(|e| format!("cannot move {} to {}: {e}", tmp.display(), path.display()))?;
    Ok(())
}

/// Where the library to package came from.
enum Source {
    /// `--lib PATH`.
    Given,
    /// Cargo's build for this machine, asked for with `--native` or where FMI names no baseline.
    Native,
    /// Cargo's build for this machine because the baseline could not be built: why.
    Fallback(String),
    /// Built against the glibc baseline by `cargo zigbuild`.
    Baseline,
}

/// The library to package when no --lib is given (see [`baseline`]).
fn library(platform: &Platform, native: bool) -> Result<(PathBuf, Source), String> {
    let native_lib = default_lib(platform)?;
    let target = match platform.glibc_baseline_target {
        Some(t) if !native => t,
        _ => return Ok((native_lib, Source::Native)),
    };
    let root = baseline::workspace_root();
    let zigbuild = baseline::find_zigbuild(root.as_deref());
    let (zigbuild, root) = match (zigbuild, root) {
        _ if baseline::nested() => {
            let why = "started by the packager's own cargo zigbuild".to_owned();
            return Ok((native_lib, Source::Fallback(why)));
        }
        (None, _) => {
            let why =
                "cargo-zigbuild is neither on PATH nor in .venv/bin (scripts/setup.sh installs it)";
            return Ok((native_lib, Source::Fallback(why.into())));
        }
        (Some(_), None) => {
            let why = format!(
                "the workspace this packager was built from is no longer at {}",
                Path::new(env!("CARGO_MANIFEST_DIR")).display()
            );
            return Ok((native_lib, Source::Fallback(why)));
        }
        (Some(z), Some(r)) => (z, r),
    };
    let profile_dir = native_lib
        .parent()
        .ok_or("the packager executable has no parent directory; pass --lib PATH")?;
    eprintln!(
        "fmu-export: building the library against glibc {} with {}",
        baseline::GLIBC_BASELINE,
        zigbuild.display()
    );
    let lib = baseline::build_library(&zigbuild, &root, profile_dir, target, platform.lib_file)?;
    Ok((lib, Source::Baseline))
}

fn build(out: &Path, lib: Option<PathBuf>, only: &[String], native: bool) -> Result<(), String> {
    let platform = platform::host()?;
    let all = models();
    let names: Vec<&str> = all.iter().map(|m| (m.info)().name).collect();
    for n in only {
        if !names.contains(&n.as_str()) {
            return Err(format!(
                "unknown model {n:?} in --model; the models are {}",
                names.join(", ")
            ));
        }
    }
    fs::create_dir_all(out)
        .map_err(|e| format!("cannot create the output directory {}: {e}", out.display()))?;
    let (lib_path, source) = match lib {
        Some(p) => (p, Source::Given),
        None => library(&platform, native)?,
    };
    let lib_bytes = fs::read(&lib_path).map_err(|e| {
        format!(
            "cannot read the FMU library {}: {e}. Build it first with `cargo build --release -p fmu-export` \
             (`cargo run --release -p fmu-export -- build` does both), or pass --lib PATH",
            lib_path.display()
        )
    })?;
    if !platform.looks_like_library(&lib_bytes) {
        return Err(format!(
            "{} is not {}; pass the {} built by cargo with --lib",
            lib_path.display(),
            platform.kind,
            platform.lib_file
        ));
    }
    // The glibc the library needs (ELF platforms only: elsewhere there is no glibc to name).
    let need = lib_bytes
        .starts_with(b"\x7fELF")
        .then(|| baseline::glibc_needed(&lib_bytes));
    if let (Source::Baseline, Some(Ok(Some(v)))) = (&source, &need) {
        if *v > baseline::GLIBC_BASELINE {
            return Err(format!(
                "{} needs glibc {v}, above the {} baseline it was linked against: check the \
                 cargo-zigbuild and ziglang of .venv (scripts/setup.sh), or package this \
                 machine's build with --native",
                lib_path.display(),
                baseline::GLIBC_BASELINE
            ));
        }
    }
    let date = date_time_utc(now_secs());
    for entry in all {
        let info = (entry.info)();
        if !only.is_empty() && !only.iter().any(|n| n == info.name) {
            continue;
        }
        let mut md = model_description(&info).map_err(|e| e.to_string())?;
        let problems = md.validate();
        if !problems.is_empty() {
            return Err(format!(
                "the model description of {} is invalid:\n  {}",
                info.name,
                problems.join("\n  ")
            ));
        }
        md.generation_date_and_time = Some(date.clone());
        let xml = md
            .to_xml()
            .map_err(|e| format!("cannot write the model description of {}: {e}", info.name))?;
        let doc = docs::index_html(&info, &md, entry.create);
        let path = out.join(format!("{}.fmu", info.name));
        let entry_name = platform.entry(info.name);
        write_fmu(&path, &xml, &lib_bytes, &entry_name, &doc)?;
        println!("wrote {} (GUID {})", path.display(), md.guid);
    }
    if let Some(need) = need {
        let needs = baseline::describe(&need);
        let lib = lib_path.display();
        match source {
            Source::Baseline => println!(
                "library: {lib}, linked against glibc {} by cargo-zigbuild: needs {needs}",
                baseline::GLIBC_BASELINE
            ),
            Source::Given => println!("library: {lib} (--lib): needs {needs}"),
            Source::Native => println!("library: {lib}, this machine's build: needs {needs}"),
            Source::Fallback(why) => eprintln!(
                "fmu-export: warning: packaged this machine's build {lib}, which needs {needs} \
                 (not glibc {}): {why}",
                baseline::GLIBC_BASELINE
            ),
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Build {
            out,
            lib,
            models,
            native,
        } => build(&out, lib, &models, native),
        Command::List => {
            for entry in models() {
                let info = (entry.info)();
                match model_description(&info) {
                    Ok(md) => println!(
                        "{} {} ({} variables)",
                        info.name,
                        md.guid,
                        info.variables.len()
                    ),
                    Err(e) => println!("{} error: {e}", info.name),
                }
            }
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("fmu-export: error: {e}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::date_time_utc;

    #[test]
    fn dates_are_xs_datetime() {
        assert_eq!(date_time_utc(0), "1970-01-01T00:00:00Z");
        assert_eq!(date_time_utc(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(date_time_utc(1_796_000_000), "2026-11-30T00:53:20Z");
    }
}
