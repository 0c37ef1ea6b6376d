//! The packager as a user runs it: it writes one .fmu per model into a directory that may hold
//! other files, with standard zip paths, and its errors name the file and the fix.

use std::path::Path;
use std::process::Command;

fn packager() -> Command {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut c = Command::new(env!("CARGO"));
    c.args(["run", "--release", "-q", "-p", "fmu-export", "--"])
        .current_dir(root);
    c
}

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("exo-packager-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn build_writes_every_model_and_leaves_other_files_alone() {
    let out = scratch("ok");
    std::fs::write(out.join("notes.txt"), "keep me").unwrap();
    let r = packager()
        .args(["build", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "keep me"
    );
    let fmu = out.join("PassiveExo5.fmu");
    let mut z = zip::ZipArchive::new(std::fs::File::open(&fmu).unwrap()).unwrap();
    let mut names: Vec<String> = (0..z.len())
        .map(|i| z.by_index(i).unwrap().name().unwrap().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "binaries/linux64/PassiveExo5.so",
            "documentation/index.html",
            "modelDescription.xml"
        ]
    );
    for n in &names {
        assert!(
            !n.starts_with('/') && !n.starts_with("./") && !n.contains('\\'),
            "{n}"
        );
    }
    let mut doc = String::new();
    std::io::Read::read_to_string(
        &mut z.by_name("documentation/index.html").unwrap(),
        &mut doc,
    )
    .unwrap();
    assert!(
        doc.contains("<svg") && doc.contains("k_link[1]") && doc.contains("Conventions"),
        "documentation lacks the plot or the variables"
    );
    let mut xml = String::new();
    std::io::Read::read_to_string(&mut z.by_name("modelDescription.xml").unwrap(), &mut xml)
        .unwrap();
    let md = model_description::ModelDescription::from_xml(&xml).unwrap();
    assert!(md.validate().is_empty());
    let date = md.generation_date_and_time.unwrap();
    assert!(
        date.len() == 20 && date.as_bytes()[10] == b'T' && date.ends_with('Z'),
        "{date}"
    );
    // A second build into the same directory replaces the FMU in place.
    let r = packager()
        .args(["build", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success());
    assert!(!out.join("PassiveExo5.fmu.partial").exists());
}

#[test]
fn errors_name_the_file_and_the_fix() {
    let out = scratch("err");
    let r = packager()
        .args(["build", "--out"])
        .arg(&out)
        .args(["--lib", "/nonexistent/libfmu_runtime.so"])
        .output()
        .unwrap();
    assert!(!r.status.success());
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        e.contains("/nonexistent/libfmu_runtime.so")
            && e.contains("cargo build --release -p fmu-runtime --lib"),
        "{e}"
    );
    let r = packager()
        .args(["build", "--out"])
        .arg(&out)
        .args(["--model", "NoSuchModel"])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && e.contains("NoSuchModel") && e.contains("PassiveExo5"),
        "{e}"
    );
    // A --lib that is not this platform's shared library (here a text file).
    let not_lib = out.join("not-a-library.so");
    std::fs::write(&not_lib, "plain text").unwrap();
    let r = packager()
        .args(["build", "--out"])
        .arg(&out)
        .arg("--lib")
        .arg(&not_lib)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success()
            && e.contains("not-a-library.so")
            && e.contains(" is not ")
            && e.contains("--lib"),
        "{e}"
    );
    let blocked = out.join("file-not-dir");
    std::fs::write(&blocked, "x").unwrap();
    let r = packager()
        .args(["build", "--out"])
        .arg(&blocked)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && e.contains("file-not-dir"), "{e}");
    let r = packager().arg("--help").output().unwrap();
    let h = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success() && h.contains("build"), "{h}");
}

/// The sorted entry names of the zip at `fmu`.
fn zip_names(fmu: &Path) -> Vec<String> {
    let mut z = zip::ZipArchive::new(std::fs::File::open(fmu).unwrap()).unwrap();
    let mut names: Vec<String> = (0..z.len())
        .map(|i| z.by_index(i).unwrap().name().unwrap().into_owned())
        .collect();
    names.sort();
    names
}

/// The bytes of the entry `name` of the zip at `fmu`.
fn zip_entry(fmu: &Path, name: &str) -> Vec<u8> {
    let mut z = zip::ZipArchive::new(std::fs::File::open(fmu).unwrap()).unwrap();
    let mut bytes = Vec::new();
    std::io::Read::read_to_end(
        &mut z
            .by_name(name)
            .unwrap_or_else(|e| panic!("{}: no {name}: {e}", fmu.display())),
        &mut bytes,
    )
    .unwrap();
    bytes
}

/// `--fmi-version 3` writes FMI 3.0 FMUs: fmiVersion="3.0" with the FMI 2.0 GUID as the
/// instantiationToken (the library checks it), the library under FMI 3.0's platform tuple, and
/// the knee's six event indicators listed in ModelStructure (PassiveExo5 has none).
#[cfg(all(target_os = "linux", target_arch = "x86_64"))]
#[test]
fn fmi_version_3_writes_fmi3_fmus_with_the_x86_64_linux_binary() {
    let out = scratch("fmi3");
    let r = packager()
        .args(["build", "--fmi-version", "3", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let list = packager().arg("list").output().unwrap();
    let list = String::from_utf8_lossy(&list.stdout);
    for (model, indicators) in [("PassiveExo5", 0), ("KneeExo4Bar", 6)] {
        let fmu = out.join(format!("{model}.fmu"));
        assert_eq!(
            zip_names(&fmu),
            [
                format!("binaries/x86_64-linux/{model}.so"),
                "documentation/index.html".into(),
                "modelDescription.xml".into()
            ]
        );
        let lib = zip_entry(&fmu, &format!("binaries/x86_64-linux/{model}.so"));
        assert!(
            lib.starts_with(b"\x7fELF"),
            "{model}.so is not an ELF library"
        );
        let xml = String::from_utf8(zip_entry(&fmu, "modelDescription.xml")).unwrap();
        assert!(xml.contains(r#"fmiVersion="3.0""#), "{xml}");
        assert_eq!(
            xml.matches("<EventIndicator").count(),
            indicators,
            "{model}: {xml}"
        );
        // The FMI 2.0 GUID (`list`) is the instantiationToken, and the packager says so.
        let guid = list
            .lines()
            .find_map(|l| l.strip_prefix(&format!("{model} ")))
            .and_then(|l| l.split_whitespace().next())
            .unwrap_or_else(|| panic!("`list` does not name {model}: {list}"));
        assert!(
            xml.contains(&format!(r#"instantiationToken="{guid}""#)),
            "{model}: {xml}"
        );
        assert!(
            stdout.contains(&format!(
                "wrote {} (FMI 3.0, instantiationToken {guid})",
                fmu.display()
            )),
            "{stdout}"
        );
        let doc = String::from_utf8(zip_entry(&fmu, "documentation/index.html")).unwrap();
        assert!(
            doc.contains("FMI 3.0 Co-Simulation and Model Exchange")
                && doc.contains("fmi3DoStep")
                && doc.contains("<svg"),
            "{model}: the documentation does not say FMI 3.0 or lacks the plot"
        );
    }
}

/// `--fmi-version 2` is the default spelled out: the same FMUs entry for entry, byte for byte
/// (SOURCE_DATE_EPOCH fixes generationDateAndTime), and the same `wrote ... (GUID ...)` lines.
#[test]
fn fmi_version_2_is_the_default_byte_for_byte() {
    let (default, explicit) = (scratch("fmi2-default"), scratch("fmi2-explicit"));
    let mut stdout = Vec::new();
    for (dir, extra) in [
        (&default, &[][..]),
        (&explicit, &["--fmi-version", "2"][..]),
    ] {
        let r = packager()
            .env("SOURCE_DATE_EPOCH", "1700000000")
            .args(["build", "--out"])
            .arg(dir)
            .args(extra)
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        stdout.push(String::from_utf8_lossy(&r.stdout).replace(&*dir.to_string_lossy(), "OUT"));
    }
    assert_eq!(stdout[0], stdout[1]);
    assert!(
        stdout[0].contains("wrote OUT/PassiveExo5.fmu (GUID {"),
        "{}",
        stdout[0]
    );
    for model in ["PassiveExo5", "KneeExo4Bar"] {
        let fmu = format!("{model}.fmu");
        let (a, b) = (default.join(&fmu), explicit.join(&fmu));
        let names = zip_names(&a);
        assert_eq!(names, zip_names(&b));
        assert_eq!(names.len(), 3, "{names:?}");
        for name in &names {
            assert!(
                zip_entry(&a, name) == zip_entry(&b, name),
                "{model}: {name} differs"
            );
        }
        let xml = String::from_utf8(zip_entry(&a, "modelDescription.xml")).unwrap();
        assert!(
            xml.contains(r#"fmiVersion="2.0""#)
                && xml.contains(r#"generationDateAndTime="2023-11-14T22:13:20Z""#),
            "{xml}"
        );
    }
}

/// Any other version is a usage error (clap's, exit code 2) that names the allowed values, and
/// `build --help` documents the option.
#[test]
fn fmi_version_other_than_2_or_3_is_refused() {
    let out = scratch("fmi4");
    let r = packager()
        .args(["build", "--fmi-version", "4", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{e}");
    assert!(
        e.contains("'4'") && e.contains("--fmi-version") && e.contains("[possible values: 2, 3]"),
        "{e}"
    );
    assert!(!out.join("PassiveExo5.fmu").exists());
    let r = packager().args(["build", "--help"]).output().unwrap();
    let h = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success() && h.contains("--fmi-version <VERSION>"),
        "{h}"
    );
}

/// The glibc versions (`GLIBC_2.2.5` as `[2, 2, 5]`) that the library at `so` asks for, read by
/// binutils' readelf from its `.gnu.version_r` section (independently of the packager's own ELF
/// reader, whose one-line report is checked against it).
fn glibc_versions(so: &Path) -> Vec<Vec<u32>> {
    let r = match Command::new("readelf")
        .args(["-V", "--wide"])
        .arg(so)
        .output()
    {
        Ok(r) => r,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => panic!(
            "readelf is not installed, so the glibc versions of {} cannot be read: install \
             binutils (`apt-get install binutils` on Debian and Ubuntu, `dnf install binutils` \
             on RHEL)",
            so.display()
        ),
        Err(e) => panic!("cannot run readelf: {e}"),
    };
    assert!(
        r.status.success(),
        "readelf -V {}: {}",
        so.display(),
        String::from_utf8_lossy(&r.stderr)
    );
    String::from_utf8_lossy(&r.stdout)
        .split_whitespace()
        .filter_map(|w| w.strip_prefix("GLIBC_"))
        .filter_map(|v| v.split('.').map(|p| p.parse().ok()).collect())
        .collect()
}

fn dotted(v: &[u32]) -> String {
    v.iter().map(u32::to_string).collect::<Vec<_>>().join(".")
}

/// The packaged library loads on glibc 2.17 and newer (RHEL 8's 2.28, Ubuntu 20.04's and Debian
/// 11's 2.31 included): the packager links it with `cargo zigbuild` against glibc 2.17, which
/// scripts/setup.sh installs into .venv. Without cargo-zigbuild the packager ships this machine's
/// build (Debian 12: GLIBC_2.34) and this test fails.
#[cfg(all(target_os = "linux", target_arch = "x86_64"))]
#[test]
fn the_linux_library_needs_at_most_glibc_2_17() {
    let out = scratch("glibc");
    let r = packager()
        .args(["build", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&r.stdout),
        String::from_utf8_lossy(&r.stderr),
    );
    assert!(r.status.success(), "{stderr}");
    for model in ["PassiveExo5", "KneeExo4Bar"] {
        let mut z =
            zip::ZipArchive::new(std::fs::File::open(out.join(format!("{model}.fmu"))).unwrap())
                .unwrap();
        let mut lib = Vec::new();
        std::io::Read::read_to_end(
            &mut z.by_name(&format!("binaries/linux64/{model}.so")).unwrap(),
            &mut lib,
        )
        .unwrap();
        let so = out.join(format!("{model}.so"));
        std::fs::write(&so, &lib).unwrap();
        let needs = glibc_versions(&so);
        let newest = needs
            .iter()
            .max()
            .expect("the library asks for versioned glibc symbols");
        assert!(
            *newest <= vec![2, 17],
            "{model}.so needs GLIBC_{}, above GLIBC_2.17, so it does not load on RHEL 8, Ubuntu \
             20.04 or Debian 11: install cargo-zigbuild and ziglang (`scripts/setup.sh`, or \
             `.venv/bin/pip install -r scripts/requirements-demo.txt`) so that the packager \
             links against glibc 2.17. Packager output:\n{stdout}{stderr}",
            dotted(newest)
        );
        // The packager's own report of what the library needs agrees with readelf.
        assert!(
            stdout.contains(&format!("needs glibc {} or newer", dotted(newest)))
                && stdout.contains("cargo-zigbuild"),
            "{stdout}"
        );
    }
}

/// Runs `model` for `steps` steps of 1 ms and returns the bits of every Real variable after each.
fn trajectory_bits(fmu: &Path, model: &str, steps: usize) -> Vec<u64> {
    let fmu = fmu_import::Fmu::load(fmu).unwrap();
    let reals: Vec<u32> = fmu
        .md
        .model_variables
        .iter()
        .filter(|v| matches!(v.kind, model_description::VariableKind::Real { .. }))
        .map(|v| v.value_reference)
        .collect();
    let c = fmu.instantiate("bits").unwrap();
    c.setup_experiment(Some(1e-6), 0.0, None).unwrap();
    if model == "PassiveExo5" {
        c.set_real(&[fmu.vr("tau[3]")], &[5.0]).unwrap();
        c.set_boolean(&[fmu.vr("init_equilibrium")], &[true])
            .unwrap();
    }
    c.enter_initialization_mode().unwrap();
    c.exit_initialization_mode().unwrap();
    let mut bits = Vec::new();
    let mut v = vec![0.0; reals.len()];
    for k in 0..steps {
        c.do_step(k as f64 * 1e-3, 1e-3).unwrap();
        c.get_real(&reals, &mut v).unwrap();
        bits.extend(v.iter().map(|x| x.to_bits()));
    }
    bits
}

/// Linking against glibc 2.17 changes no bit of the results: the code is the same compiler's
/// (only the link step differs), the `fma` of the baseline kernels is compiler-builtins' in both
/// libraries, and the libm functions called (sin, sincos, acos, atan2, pow) are the host's at run
/// time in both.
#[cfg(all(target_os = "linux", target_arch = "x86_64"))]
#[test]
fn the_glibc_2_17_library_computes_the_same_bits_as_this_machines_build() {
    let (portable, native) = (scratch("bits-2.17"), scratch("bits-native"));
    for (dir, extra) in [(&portable, None), (&native, Some("--native"))] {
        let r = packager()
            .args(["build", "--out"])
            .arg(dir)
            .args(extra)
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
    for (model, steps) in [("PassiveExo5", 360), ("KneeExo4Bar", 300)] {
        let fmu = format!("{model}.fmu");
        let (a, b) = (
            trajectory_bits(&portable.join(&fmu), model, steps),
            trajectory_bits(&native.join(&fmu), model, steps),
        );
        assert_eq!(a.len(), b.len());
        let first = a.iter().zip(&b).position(|(x, y)| x != y);
        assert_eq!(first, None, "{model}: the two builds differ");
    }
}
