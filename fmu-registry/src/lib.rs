//! # fmu-registry: the models of the FMU library and their descriptions
//!
//! [`registry`] lists the models one library serves; [`description`] turns a model's variable
//! table into its modelDescription.xml and content GUID. Both the runtime (`fmu-runtime`, whose
//! build script computes the GUID table from this crate) and the packager (`fmu-export`, which
//! writes the XML into each .fmu) use this crate, so the GUID an instance is created with and the
//! one in the packaged description come from the same code.
//!
//! Cargo feature `test-models`: registers the test-only models; product builds leave it off.

pub mod description;
pub mod log_category;
pub mod registry;

pub use log_category::LogCategory;
