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
        .args(["--lib", "/nonexistent/libfmu_export.so"])
        .output()
        .unwrap();
    assert!(!r.status.success());
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        e.contains("/nonexistent/libfmu_export.so")
            && e.contains("cargo build --release -p fmu-export"),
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
