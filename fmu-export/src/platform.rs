//! Where the binary goes in the .fmu, and what cargo calls the cdylib, on the platform the
//! packager runs on. FMI 2.0 (section 2.1 of the standard) names the binaries folders `win32`,
//! `win64`, `linux32`, `linux64`, `darwin32` and `darwin64`, and the library
//! `<modelIdentifier>.dll`, `.so` or `.dylib`. The packager packages the library built on the
//! same machine, so one run gives one platform's FMU.

/// One platform's names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Platform {
    /// The folder under `binaries/` (FMI 2.0's platform name).
    pub folder: &'static str,
    /// The file cargo writes for fmu-runtime's cdylib (`target/<profile>/<lib_file>`).
    pub lib_file: &'static str,
    /// The extension of the library in the .fmu.
    pub extension: &'static str,
    /// What the library is, for messages.
    pub kind: &'static str,
    /// Accepted first bytes of such a library (a quick check that --lib is the right file).
    pub magic: &'static [&'static [u8]],
    /// The `cargo zigbuild` target that links the library against an old glibc (x86-64 Linux:
    /// glibc 2.17, the baseline of RHEL 7 and of the manylinux2014 Python wheels), so that it loads
    /// on the distributions MATLAB and OpenModelica users run; `None` where the packager packages
    /// cargo's own build (see `main.rs`, module `baseline`).
    pub glibc_baseline_target: Option<&'static str>,
}

const ELF: &[&[u8]] = &[b"\x7fELF"];
const PE: &[&[u8]] = &[b"MZ"];
// 64-bit Mach-O (little endian) and universal binaries.
const MACH_O: &[&[u8]] = &[b"\xcf\xfa\xed\xfe", b"\xca\xfe\xba\xbe"];

/// The platform of `os` and `arch` (Rust's `std::env::consts` names), if FMI 2.0 names one.
pub fn platform(os: &str, arch: &str) -> Option<Platform> {
    let p = |folder, lib_file, extension, kind, magic| {
        Some(Platform {
            folder,
            lib_file,
            extension,
            kind,
            magic,
            glibc_baseline_target: None,
        })
    };
    match (os, arch) {
        ("linux", "x86_64") => Some(Platform {
            glibc_baseline_target: Some("x86_64-unknown-linux-gnu.2.17"),
            ..p(
                "linux64",
                "libfmu_runtime.so",
                "so",
                "an ELF shared library",
                ELF,
            )?
        }),
        ("linux", "x86") => p(
            "linux32",
            "libfmu_runtime.so",
            "so",
            "an ELF shared library",
            ELF,
        ),
        ("windows", "x86_64") => p("win64", "fmu_runtime.dll", "dll", "a Windows DLL", PE),
        ("windows", "x86") => p("win32", "fmu_runtime.dll", "dll", "a Windows DLL", PE),
        // FMI 2.0 has no separate name for Apple silicon: importers use darwin64 for both.
        ("macos", "x86_64" | "aarch64") => p(
            "darwin64",
            "libfmu_runtime.dylib",
            "dylib",
            "a Mach-O dynamic library",
            MACH_O,
        ),
        _ => None,
    }
}

/// The platform this program runs on, or an error that names it.
pub fn host() -> Result<Platform, String> {
    use std::env::consts::{ARCH, OS};
    platform(OS, ARCH).ok_or_else(|| {
        format!(
            "FMI 2.0 names no binaries folder for {OS}-{ARCH} (it knows win32/win64, linux32/linux64 \
             and darwin64): package the FMU on one of those platforms"
        )
    })
}

impl Platform {
    /// Whether `bytes` start like a library of this platform.
    pub fn looks_like_library(&self, bytes: &[u8]) -> bool {
        self.magic.iter().any(|m| bytes.starts_with(m))
    }

    /// The library's path inside the .fmu.
    pub fn entry(&self, model_identifier: &str) -> String {
        format!(
            "binaries/{}/{model_identifier}.{}",
            self.folder, self.extension
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_standard_platform_names_and_the_host() {
        let l = platform("linux", "x86_64").unwrap();
        assert_eq!(l.entry("PassiveExo5"), "binaries/linux64/PassiveExo5.so");
        assert!(l.looks_like_library(b"\x7fELF\x02\x01") && !l.looks_like_library(b"MZ\x90"));
        assert_eq!(
            l.glibc_baseline_target,
            Some("x86_64-unknown-linux-gnu.2.17")
        );
        let w = platform("windows", "x86_64").unwrap();
        assert_eq!(w.entry("PassiveExo5"), "binaries/win64/PassiveExo5.dll");
        assert_eq!(w.lib_file, "fmu_runtime.dll");
        let m = platform("macos", "aarch64").unwrap();
        assert_eq!(
            m.entry("KneeExo4Bar"),
            "binaries/darwin64/KneeExo4Bar.dylib"
        );
        assert!(m.looks_like_library(b"\xcf\xfa\xed\xfe\x0c"));
        assert_eq!(platform("linux", "aarch64"), None);
        let err = platform("freebsd", "x86_64");
        assert_eq!(err, None);
        // This test runs on the platform the CI packages for.
        let h = host().unwrap();
        assert_eq!(
            Some(h),
            platform(std::env::consts::OS, std::env::consts::ARCH)
        );
    }
}
