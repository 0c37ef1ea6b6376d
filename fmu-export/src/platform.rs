//! Where the binary goes in the .fmu, and what cargo calls the cdylib, on the platform the
//! packager runs on. The packager packages the library built on the same machine, so one run gives
//! one platform's FMU.
//!
//! The folder under `binaries/` depends on the FMI version of the FMU ([`FmiVersion`]):
//! - FMI 2.0 (section 2.1 of the standard) names the folders `win32`, `win64`, `linux32`,
//!   `linux64`, `darwin32` and `darwin64`. It has no name for 64-bit ARM Linux, and none of its
//!   own for Apple silicon, where importers look in `darwin64` (so the packager puts an arm64
//!   macOS build there too).
//! - FMI 3.0 (section 2.5.1.1) names them by the platform tuple `<arch>-<os>`: `x86_64-linux`,
//!   `x86-linux`, `aarch64-linux`, `x86_64-windows`, `x86-windows`, `x86_64-darwin` and
//!   `aarch64-darwin` for the platforms below (an arm64 macOS build is `aarch64-darwin`, never
//!   `darwin64`).
//!
//! The library is `<modelIdentifier>.dll`, `.so` or `.dylib` in both versions. On 64-bit ARM
//! Linux the packager writes FMI 3.0 FMUs only: an FMI 2.0 build there fails before anything is
//! built, with an error that names `--fmi-version 3` (an FMI 2.0 folder of our own invention would
//! be one no importer looks in).

/// The FMI version of the FMUs the packager writes (`build --fmi-version`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FmiVersion {
    /// FMI 2.0: modelDescription.xml with fmiVersion="2.0", binaries/linux64, win64, darwin64...
    #[value(name = "2")]
    Fmi2,
    /// FMI 3.0: fmiVersion="3.0" (the FMI 2.0 GUID is the instantiationToken), time and the event
    /// indicators as variables, binaries/x86_64-linux, x86_64-windows, aarch64-darwin...
    #[value(name = "3")]
    Fmi3,
}

impl FmiVersion {
    /// The version as the standard writes it: `2.0` or `3.0`.
    pub fn number(self) -> &'static str {
        match self {
            FmiVersion::Fmi2 => "2.0",
            FmiVersion::Fmi3 => "3.0",
        }
    }
}

/// One platform's names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Platform {
    /// The folder under `binaries/` of an FMI 2.0 FMU; `None` where FMI 2.0 names none (64-bit
    /// ARM Linux).
    pub fmi2_folder: Option<&'static str>,
    /// The folder under `binaries/` of an FMI 3.0 FMU: the platform tuple `<arch>-<os>`, which
    /// also names the platform in messages.
    pub fmi3_folder: &'static str,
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

/// The platform of `os` and `arch` (Rust's `std::env::consts` names), if FMI 2.0 or FMI 3.0
/// names one.
pub fn platform(os: &str, arch: &str) -> Option<Platform> {
    // What cargo calls the cdylib, its extension in the .fmu, what it is, its first bytes.
    type Library = (
        &'static str,
        &'static str,
        &'static str,
        &'static [&'static [u8]],
    );
    let so: Library = ("libfmu_runtime.so", "so", "an ELF shared library", ELF);
    let dll: Library = ("fmu_runtime.dll", "dll", "a Windows DLL", PE);
    let dylib: Library = (
        "libfmu_runtime.dylib",
        "dylib",
        "a Mach-O dynamic library",
        MACH_O,
    );
    let with = |fmi2_folder, fmi3_folder, (lib_file, extension, kind, magic): Library| {
        Some(Platform {
            fmi2_folder,
            fmi3_folder,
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
            ..with(Some("linux64"), "x86_64-linux", so)?
        }),
        ("linux", "x86") => with(Some("linux32"), "x86-linux", so),
        // FMI 2.0 has no name for 64-bit ARM Linux (see the module documentation).
        ("linux", "aarch64") => with(None, "aarch64-linux", so),
        ("windows", "x86_64") => with(Some("win64"), "x86_64-windows", dll),
        ("windows", "x86") => with(Some("win32"), "x86-windows", dll),
        ("macos", "x86_64") => with(Some("darwin64"), "x86_64-darwin", dylib),
        // FMI 2.0 has no separate name for Apple silicon: importers use darwin64 for both.
        ("macos", "aarch64") => with(Some("darwin64"), "aarch64-darwin", dylib),
        _ => None,
    }
}

/// The platform this program runs on, or an error that names it.
pub fn host() -> Result<Platform, String> {
    use std::env::consts::{ARCH, OS};
    platform(OS, ARCH).ok_or_else(|| {
        format!(
            "FMI names no binaries folder the packager knows for {OS}-{ARCH} (FMI 2.0: win32/win64, \
             linux32/linux64 and darwin64; FMI 3.0: x86-/x86_64-linux, aarch64-linux, \
             x86-/x86_64-windows, x86_64-/aarch64-darwin): package the FMU on one of those platforms"
        )
    })
}

impl Platform {
    /// Whether `bytes` start like a library of this platform.
    pub fn looks_like_library(&self, bytes: &[u8]) -> bool {
        self.magic.iter().any(|m| bytes.starts_with(m))
    }

    /// The folder under `binaries/` for an FMU of `version`, or an error saying that this FMI
    /// version has none for this platform and what to do instead.
    pub fn folder(&self, version: FmiVersion) -> Result<&'static str, String> {
        match version {
            FmiVersion::Fmi3 => Ok(self.fmi3_folder),
            FmiVersion::Fmi2 => self.fmi2_folder.ok_or_else(|| {
                format!(
                    "FMI 2.0 names no binaries folder for {} (it knows win32/win64, \
                     linux32/linux64 and darwin32/darwin64), so no FMI 2.0 importer would find the \
                     library here: package FMI 3.0 FMUs with `--fmi-version 3` (binaries/{}), or \
                     package FMI 2.0 ones on one of those platforms",
                    self.fmi3_folder, self.fmi3_folder
                )
            }),
        }
    }

    /// The library's path inside an .fmu of `version`; an error as [`Platform::folder`]'s.
    pub fn entry(&self, version: FmiVersion, model_identifier: &str) -> Result<String, String> {
        Ok(format!(
            "binaries/{}/{model_identifier}.{}",
            self.folder(version)?,
            self.extension
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use FmiVersion::{Fmi2, Fmi3};

    #[test]
    fn the_standard_platform_names_and_the_host() {
        let l = platform("linux", "x86_64").unwrap();
        assert_eq!(
            l.entry(Fmi2, "PassiveExo5").unwrap(),
            "binaries/linux64/PassiveExo5.so"
        );
        assert_eq!(
            l.entry(Fmi3, "PassiveExo5").unwrap(),
            "binaries/x86_64-linux/PassiveExo5.so"
        );
        assert!(l.looks_like_library(b"\x7fELF\x02\x01") && !l.looks_like_library(b"MZ\x90"));
        assert_eq!(
            l.glibc_baseline_target,
            Some("x86_64-unknown-linux-gnu.2.17")
        );
        let w = platform("windows", "x86_64").unwrap();
        assert_eq!(
            w.entry(Fmi2, "PassiveExo5").unwrap(),
            "binaries/win64/PassiveExo5.dll"
        );
        assert_eq!(
            w.entry(Fmi3, "PassiveExo5").unwrap(),
            "binaries/x86_64-windows/PassiveExo5.dll"
        );
        assert_eq!(w.lib_file, "fmu_runtime.dll");
        let m = platform("macos", "aarch64").unwrap();
        assert_eq!(
            m.entry(Fmi2, "KneeExo4Bar").unwrap(),
            "binaries/darwin64/KneeExo4Bar.dylib"
        );
        assert_eq!(
            m.entry(Fmi3, "KneeExo4Bar").unwrap(),
            "binaries/aarch64-darwin/KneeExo4Bar.dylib"
        );
        assert!(m.looks_like_library(b"\xcf\xfa\xed\xfe\x0c"));
        let err = platform("freebsd", "x86_64");
        assert_eq!(err, None);
        // This test runs on the platform the CI packages for.
        let h = host().unwrap();
        assert_eq!(
            Some(h),
            platform(std::env::consts::OS, std::env::consts::ARCH)
        );
    }

    /// Every (os, arch) pair [`platform`] knows, with its FMI 2.0 and FMI 3.0 folders.
    #[test]
    fn every_platform_has_its_fmi2_and_fmi3_folder() {
        let table = [
            ("linux", "x86_64", Some("linux64"), "x86_64-linux", "so"),
            ("linux", "x86", Some("linux32"), "x86-linux", "so"),
            ("linux", "aarch64", None, "aarch64-linux", "so"),
            ("windows", "x86_64", Some("win64"), "x86_64-windows", "dll"),
            ("windows", "x86", Some("win32"), "x86-windows", "dll"),
            (
                "macos",
                "x86_64",
                Some("darwin64"),
                "x86_64-darwin",
                "dylib",
            ),
            (
                "macos",
                "aarch64",
                Some("darwin64"),
                "aarch64-darwin",
                "dylib",
            ),
        ];
        for (os, arch, fmi2, fmi3, ext) in table {
            let p = platform(os, arch).unwrap_or_else(|| panic!("{os}-{arch} is not known"));
            assert_eq!(p.fmi2_folder, fmi2, "{os}-{arch}");
            assert_eq!(p.folder(Fmi2).ok(), fmi2, "{os}-{arch}");
            assert_eq!(p.folder(Fmi3), Ok(fmi3), "{os}-{arch}");
            assert_eq!(p.extension, ext, "{os}-{arch}");
            assert_eq!(
                p.entry(Fmi3, "M").unwrap(),
                format!("binaries/{fmi3}/M.{ext}")
            );
        }
        // Apple silicon is aarch64-darwin in FMI 3.0, never darwin64.
        assert_eq!(
            platform("macos", "aarch64").unwrap().fmi3_folder,
            "aarch64-darwin"
        );
        assert_eq!(
            platform("linux", "x86_64").unwrap().fmi3_folder,
            "x86_64-linux"
        );
        for (os, arch) in [
            ("freebsd", "x86_64"),
            ("windows", "aarch64"),
            ("linux", "riscv64"),
        ] {
            assert_eq!(platform(os, arch), None, "{os}-{arch}");
        }
    }

    /// On 64-bit ARM Linux an FMI 2.0 build fails with the fix; an FMI 3.0 one has its folder.
    #[test]
    fn fmi2_has_no_folder_for_arm64_linux_and_says_to_use_fmi3() {
        let a = platform("linux", "aarch64").unwrap();
        let e = a.entry(Fmi2, "PassiveExo5").unwrap_err();
        assert!(
            e.contains("aarch64-linux") && e.contains("--fmi-version 3") && e.contains("linux64"),
            "{e}"
        );
        assert_eq!(
            a.entry(Fmi3, "PassiveExo5").unwrap(),
            "binaries/aarch64-linux/PassiveExo5.so"
        );
        assert!(a.looks_like_library(b"\x7fELF\x02\x01"));
        assert_eq!(a.glibc_baseline_target, None);
    }

    #[test]
    fn fmi_version_numbers() {
        assert_eq!(Fmi2.number(), "2.0");
        assert_eq!(Fmi3.number(), "3.0");
    }
}
