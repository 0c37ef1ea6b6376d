//! The Rust importer refuses archives that would escape their folder, model descriptions that do
//! not parse, and FMUs without a binary for this platform, each with a clear error.

use std::io::Write;
use std::path::PathBuf;

use exo_tests::built_fmu;
use fmu_import::{Fmu, ImportError};

fn zip_with(name: &str, entries: &[(&str, &[u8])]) -> PathBuf {
    let path =
        std::env::temp_dir().join(format!("exo-import-test-{}-{name}.fmu", std::process::id()));
    let mut z = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    for (n, data) in entries {
        z.start_file(*n, zip::write::SimpleFileOptions::default())
            .unwrap();
        z.write_all(data).unwrap();
    }
    z.finish().unwrap();
    path
}

fn model_description_xml() -> Vec<u8> {
    let dir = fmu_import::unpack(&built_fmu("PassiveExo5")).unwrap();
    let fmu = Fmu::load(&built_fmu("PassiveExo5")).unwrap();
    drop(dir);
    fmu.md.to_xml().unwrap().into_bytes()
}

#[test]
fn entries_with_absolute_paths_or_parent_components_are_refused() {
    for bad in ["/etc/evil", "../evil", "binaries/../../evil", "a\\..\\evil"] {
        let p = zip_with(
            "escape",
            &[("modelDescription.xml", b"<x/>"), (bad, b"boom")],
        );
        match Fmu::load(&p) {
            Err(ImportError::UnsafeEntry { entry, .. }) => assert_eq!(entry, bad),
            Err(e) => panic!("{bad}: wrong error {e}"),
            Ok(_) => panic!("{bad}: accepted"),
        }
        let msg = Fmu::load(&p).err().unwrap().to_string();
        assert!(msg.contains("outside its folder"), "{msg}");
    }
}

#[test]
fn a_model_description_that_does_not_parse_is_refused() {
    let p = zip_with(
        "badxml",
        &[(
            "modelDescription.xml",
            b"<fmiModelDescription fmiVersion=\"2.0\"",
        )],
    );
    let e = Fmu::load(&p).err().expect("refused");
    assert!(matches!(e, ImportError::ModelDescription { .. }), "{e}");
    let p = zip_with("noxml", &[("documentation/index.html", b"hi")]);
    assert!(matches!(
        Fmu::load(&p).err().unwrap(),
        ImportError::ModelDescription { .. }
    ));
}

#[test]
fn a_missing_binary_is_refused_naming_the_expected_path() {
    let xml = model_description_xml();
    let p = zip_with("nobin", &[("modelDescription.xml", &xml)]);
    let e = Fmu::load(&p).err().expect("refused");
    assert!(
        e.to_string().contains("binaries/linux64/PassiveExo5.so"),
        "{e}"
    );
}

#[test]
fn the_real_fmu_loads_and_its_unpack_folder_is_removed() {
    let fmu = Fmu::load(&built_fmu("PassiveExo5")).unwrap();
    let dir = fmu.dir().to_path_buf();
    assert!(dir.join("modelDescription.xml").is_file());
    drop(fmu);
    assert!(!dir.exists());
}
