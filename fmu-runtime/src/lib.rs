//! # fmu-runtime: the FMI 2.0 Co-Simulation library
//!
//! This crate is the only one with `extern "C"`. Built as a cdylib it exports every fmi2*
//! function ([`ffi`]); one library serves every model of `fmu_registry::registry`, chosen by the
//! GUID passed to fmi2Instantiate and compared against the table [`guids`] that build.rs computes
//! from the same registry. The packager (`cargo run --release -p fmu-export -- build --out dist`)
//! builds this library and zips it, with modelDescription.xml, into one .fmu per model.
//!
//! The library depends on the model code, the FMI types and the registry (whose description code
//! brings modelDescription.xml's writer, quick-xml, along): no command line, no zip, so that what
//! runs inside an importer's process is what the models and their descriptions need.
//!
//! Guarantees at the boundary (see docs/GUARANTEES.md for how each is tested):
//! - no panic crosses it: every entry point runs inside `catch_unwind`;
//! - null pointers, unknown value references, wrong states, NaN/Inf inputs and bad step sizes are
//!   refused with fmi2Error and a logged reason, and a refused call changes nothing;
//! - every refusal is logged through the importer's logger, also with logging off;
//! - instances share nothing but the table of live instances ([`live`]), read without locks: no
//!   threads, no change of working directory; a freed or foreign component is refused unread.
//!
//! Cargo feature `test-models`: registers the test-only models of fmu-registry (and their GUIDs);
//! product builds leave it off.

pub mod ffi;
pub mod ffi3;
pub mod instance;
pub mod live;
pub mod serialize;
mod signatures;
pub mod state;

/// Build-time GUIDs of the models (see build.rs).
pub mod guids {
    include!(concat!(env!("OUT_DIR"), "/guids.rs"));
}

#[cfg(test)]
mod tests {
    use fmu_registry::{description, registry};

    #[test]
    fn build_time_guids_equal_the_run_time_ones() {
        let models = registry::models();
        for entry in &models {
            let md = description::model_description(&(entry.info)()).unwrap();
            assert!(
                crate::guids::GUIDS.contains(&(entry.name, md.guid.as_str())),
                "{}",
                entry.name
            );
        }
        // Names and GUIDs each identify one model.
        let mut names: Vec<&str> = crate::guids::GUIDS.iter().map(|(n, _)| *n).collect();
        let mut guids: Vec<&str> = crate::guids::GUIDS.iter().map(|(_, g)| *g).collect();
        names.sort_unstable();
        names.dedup();
        guids.sort_unstable();
        guids.dedup();
        assert_eq!(
            (names.len(), guids.len()),
            (crate::guids::GUIDS.len(), crate::guids::GUIDS.len())
        );
    }
}
