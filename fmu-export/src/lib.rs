//! # fmu-export: the FMI 2.0 Co-Simulation library and its packager
//!
//! This crate is the only one with `extern "C"`. Built as a cdylib it exports every fmi2*
//! function ([`ffi`]); one library serves every model of [`registry`], chosen by the GUID passed
//! to fmi2Instantiate. The packager binary (`cargo run --release -p fmu-export -- build --out
//! dist`) writes modelDescription.xml from the same variable table ([`description`]) and zips
//! one .fmu per model.
//!
//! Guarantees at the boundary (see docs/GUARANTEES.md for how each is tested):
//! - no panic crosses it: every entry point runs inside `catch_unwind`;
//! - null pointers, unknown value references, wrong states, NaN/Inf inputs and bad step sizes are
//!   refused with fmi2Error and a logged reason, and a refused call changes nothing;
//! - every refusal is logged through the importer's logger, also with logging off;
//! - instances share nothing but the table of live instances ([`live`]), read without locks: no
//!   threads, no change of working directory; a freed or foreign component is refused unread.

pub mod ffi;
pub mod instance;
pub mod live;
pub mod platform;
pub mod serialize;
pub mod state;

pub use fmu_registry::{description, registry};

/// Build-time GUIDs of the models (see build.rs).
pub mod guids {
    include!(concat!(env!("OUT_DIR"), "/guids.rs"));
}

#[cfg(test)]
mod tests {
    #[test]
    fn build_time_guids_equal_the_run_time_ones() {
        let models = crate::registry::models();
        assert_eq!(models.len(), crate::guids::GUIDS.len());
        for (entry, guid) in models.iter().zip(crate::guids::GUIDS) {
            let md = crate::description::model_description(&(entry.info)()).unwrap();
            assert_eq!(&md.guid, guid);
        }
    }
}
