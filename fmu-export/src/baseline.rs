//! The glibc baseline of the Linux library.
//!
//! A library linked on this machine needs the glibc it was linked against (Debian 12's 2.36 asks
//! for symbols of GLIBC_2.34), so it does not load on RHEL 8 (2.28), Ubuntu 20.04 (2.31) or
//! Debian 11 (2.31), where many MATLAB and OpenModelica users are. `cargo zigbuild` (PyPI's
//! `cargo-zigbuild` and `ziglang`, installed into `.venv` by scripts/setup.sh) links the same
//! objects with zig's linker against glibc 2.17 stubs, so the library loads on glibc 2.17 and
//! newer. Rust still compiles the code (same compiler, same sources, same GUIDs from build.rs):
//! only the link step changes.
//!
//! When cargo-zigbuild is in the workspace's `.venv/bin` or on PATH, the packager runs
//! `cargo-zigbuild zigbuild -p fmu-runtime --lib --target x86_64-unknown-linux-gnu.2.17` (the
//! library alone: nothing that runs the packager, so no recursion; `FMU_EXPORT_ZIGBUILD` in the
//! child's environment guards it anyway) and packages
//! `target/x86_64-unknown-linux-gnu/<profile>/libfmu_runtime.so`. Without it, it packages cargo's
//! own build and says on one line which glibc that one needs.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::library::ProfileDir;

/// The glibc the baseline target links against.
pub const GLIBC_BASELINE: Glibc = Glibc([2, 17, 0]);

/// A glibc symbol version (`GLIBC_2.2.5` is `[2, 2, 5]`), ordered as glibc orders them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Glibc(pub [u32; 3]);

impl Glibc {
    /// `2.17` or `2.2.5` (from `GLIBC_2.17`'s suffix); `None` for `PRIVATE` and the like.
    pub fn parse(v: &str) -> Option<Glibc> {
        let mut out = [0; 3];
        let mut n = 0;
        for part in v.split('.') {
            *out.get_mut(n)? = part.parse().ok()?;
            n += 1;
        }
        (n >= 2).then_some(Glibc(out))
    }
}

impl std::fmt::Display for Glibc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [a, b, c] = self.0;
        if c == 0 {
            write!(f, "{a}.{b}")
        } else {
            write!(f, "{a}.{b}.{c}")
        }
    }
}

/// Set in the environment of the `cargo zigbuild` the packager starts: a packager that sees it
/// does not start another one.
const NESTED: &str = "FMU_EXPORT_ZIGBUILD";

/// The workspace this packager was built from (it builds the library there).
pub fn workspace_root() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent()?;
    root.join("Cargo.toml")
        .is_file()
        .then(|| root.to_path_buf())
}

/// The workspace's venv bin directory, where scripts/setup.sh installs cargo-zigbuild and zig.
fn venv_bin(root: Option<&Path>) -> Option<PathBuf> {
    root.map(|r| r.join(".venv").join("bin"))
}

/// `cargo-zigbuild` in `<root>/.venv/bin` (the version scripts/setup.sh pins), else on PATH.
pub fn find_zigbuild(root: Option<&Path>) -> Option<PathBuf> {
    let on_path = std::env::var_os("PATH")
        .into_iter()
        .flat_map(|p| std::env::split_paths(&p).collect::<Vec<_>>());
    venv_bin(root)
        .into_iter()
        .chain(on_path)
        .map(|d| d.join("cargo-zigbuild"))
        .find(|p| is_executable(p))
}

fn is_executable(p: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        p.metadata()
            .map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
            .unwrap_or(false)
    }
    #[cfg(not(unix))]
    {
        p.is_file()
    }
}

/// Whether this packager was started by the `cargo zigbuild` of another one.
pub fn nested() -> bool {
    std::env::var_os(NESTED).is_some()
}

/// Builds the library with `zigbuild` for `target` (e.g. `x86_64-unknown-linux-gnu.2.17`) in the
/// packager's profile and target directory `dir`, with `features` if given, and returns the
/// library's path (`<target-dir>/x86_64-unknown-linux-gnu/<profile>/<lib_file>`).
pub fn build_library(
    zigbuild: &Path,
    root: &Path,
    dir: &ProfileDir,
    target: &str,
    lib_file: &str,
    features: Option<&str>,
) -> Result<PathBuf, String> {
    // cargo's triple: the target without zigbuild's glibc suffix.
    let triple = target.split_once(".2.").map_or(target, |(t, _)| t);
    let mut args: Vec<String> = [
        "zigbuild",
        "--quiet",
        "-p",
        "fmu-runtime",
        "--lib",
        "--target",
        target,
    ]
    .map(String::from)
    .into();
    args.extend(dir.cargo_args());
    if let Some(f) = features {
        args.extend(["--features".into(), f.into()]);
    }
    let mut cmd = Command::new(zigbuild);
    cmd.args(&args)
        .arg("--target-dir")
        .arg(&dir.target_dir)
        .current_dir(root)
        .env(NESTED, "1");
    // cargo-zigbuild finds zig as `zig` or `python3 -m ziglang` on PATH: its own directory and
    // the venv's bin (ziglang) first.
    let rest = std::env::var_os("PATH").unwrap_or_default();
    let first = zigbuild.parent().map(Path::to_path_buf);
    let path = std::env::join_paths(
        first
            .into_iter()
            .chain(venv_bin(Some(root)))
            .chain(std::env::split_paths(&rest)),
    )
    .map_err(|e| format!("cannot extend PATH for cargo-zigbuild: {e}"))?;
    cmd.env("PATH", path);
    let shown = format!("{} {}", zigbuild.display(), args.join(" "));
    let status = cmd
        .status()
        .map_err(|e| format!("cannot run `{shown}`: {e}"))?;
    if !status.success() {
        return Err(format!(
            "`{shown}` failed ({status}); fix it (scripts/setup.sh reinstalls cargo-zigbuild and \
             ziglang into .venv), or package this machine's build with --native"
        ));
    }
    Ok(dir
        .target_dir
        .join(triple)
        .join(&dir.profile)
        .join(lib_file))
}

/// The newest `GLIBC_x.y` version that an ELF library asks for (its `.gnu.version_r` section),
/// `None` if it asks for none; an error for what is not a 64-bit little-endian ELF file.
pub fn glibc_needed(elf: &[u8]) -> Result<Option<Glibc>, String> {
    let u16_at = |o: usize| {
        elf.get(o..o + 2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]) as usize)
            .ok_or("the ELF file is truncated")
    };
    let u32_at = |o: usize| {
        elf.get(o..o + 4)
            .map(|b| u32::from_le_bytes(b.try_into().unwrap()) as usize)
            .ok_or("the ELF file is truncated")
    };
    let u64_at = |o: usize| {
        elf.get(o..o + 8)
            .map(|b| u64::from_le_bytes(b.try_into().unwrap()) as usize)
            .ok_or("the ELF file is truncated")
    };
    if !elf.starts_with(b"\x7fELF\x02\x01") {
        return Err("not a 64-bit little-endian ELF file".into());
    }
    let (shoff, shentsize, shnum) = (u64_at(0x28)?, u16_at(0x3a)?, u16_at(0x3c)?);
    let section = |i: usize| shoff + i * shentsize;
    const SHT_GNU_VERNEED: usize = 0x6fff_fffe;
    let mut newest: Option<Glibc> = None;
    for i in 0..shnum {
        let sh = section(i);
        if u32_at(sh + 4)? != SHT_GNU_VERNEED {
            continue;
        }
        let (mut vn, count) = (u64_at(sh + 0x18)?, u32_at(sh + 0x2c)?);
        let strtab = u64_at(section(u32_at(sh + 0x28)?) + 0x18)?;
        for _ in 0..count {
            let mut aux = vn + u32_at(vn + 8)?;
            for _ in 0..u16_at(vn + 2)? {
                let name_at = strtab + u32_at(aux + 8)?;
                let name = elf
                    .get(name_at..)
                    .and_then(|s| s.split(|&b| b == 0).next())
                    .ok_or("the ELF file is truncated")?;
                if let Some(v) = std::str::from_utf8(name)
                    .ok()
                    .and_then(|n| n.strip_prefix("GLIBC_"))
                    .and_then(Glibc::parse)
                {
                    newest = newest.max(Some(v));
                }
                aux += u32_at(aux + 12)?;
            }
            vn += u32_at(vn + 12)?;
        }
    }
    Ok(newest)
}

/// What a library needs, for messages: "glibc 2.34 or newer".
pub fn describe(need: &Result<Option<Glibc>, String>) -> String {
    match need {
        Ok(Some(v)) => format!("glibc {v} or newer"),
        Ok(None) => "no versioned glibc symbol".into(),
        Err(e) => format!("an unknown glibc ({e})"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_glibc_versions_this_test_binary_needs() {
        // The test binary is linked on this machine against its glibc: it needs GLIBC_2.2.5 at
        // least (the x86-64 baseline of every versioned symbol).
        let me = std::fs::read(std::env::current_exe().unwrap()).unwrap();
        let need = glibc_needed(&me).unwrap().expect("a glibc-linked binary");
        assert!(need >= Glibc([2, 2, 5]), "{need:?}");
        assert_eq!(Glibc::parse("2.2.5"), Some(Glibc([2, 2, 5])));
        assert_eq!(Glibc::parse("2.34"), Some(Glibc([2, 34, 0])));
        assert!(Glibc([2, 2, 5]) < GLIBC_BASELINE && GLIBC_BASELINE < Glibc([2, 34, 0]));
        assert_eq!(Glibc([2, 2, 5]).to_string(), "2.2.5");
        assert_eq!(GLIBC_BASELINE.to_string(), "2.17");
        for bad in ["PRIVATE", "2", "2.x", "2.1.2.3"] {
            assert_eq!(Glibc::parse(bad), None, "{bad}");
        }
        assert!(glibc_needed(b"MZ\x90\x00").is_err());
        assert!(glibc_needed(b"\x7fELF\x02\x01\x01").is_err());
    }
}
