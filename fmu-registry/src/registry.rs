//! The models this library serves. The GUID passed to fmi2Instantiate selects one; adding a model
//! means adding a line here (docs/ADDING_A_MODEL.md), not a second exporter.

use fmu_core::driver::Driver;
use fmu_core::model::Model;
use fmu_core::sim::{ModelInfo, Simulation};

/// One model of the library.
#[derive(Clone, Copy)]
pub struct ModelEntry {
    /// The model's name ([`Model::NAME`]).
    pub name: &'static str,
    /// Static description (variable table, default experiment).
    pub info: fn() -> ModelInfo,
    /// A fresh simulation instance with default parameters.
    pub create: fn() -> Box<dyn Simulation>,
    /// A model for tests only (cargo feature `test-models`): the packager leaves it out unless
    /// asked for it by name.
    pub test_only: bool,
}

fn create<M: Model<NX, NU>, const NX: usize, const NU: usize>() -> Box<dyn Simulation> {
    Box::new(Driver::<M, NX, NU>::new())
}

/// The entry of the model `M`, driven by the generic driver.
pub fn entry<M: Model<NX, NU>, const NX: usize, const NU: usize>() -> ModelEntry {
    ModelEntry {
        name: M::NAME,
        info: M::info,
        create: create::<M, NX, NU>,
        test_only: false,
    }
}

/// The entry of a test-only model `M`.
#[cfg(feature = "test-models")]
pub fn test_entry<M: Model<NX, NU>, const NX: usize, const NU: usize>() -> ModelEntry {
    ModelEntry {
        test_only: true,
        ..entry::<M, NX, NU>()
    }
}

/// Every model of the library.
pub fn models() -> Vec<ModelEntry> {
    use fmu_core::{knee_exo4bar as knee, passive_exo5 as exo5};
    #[allow(unused_mut)]
    let mut all = vec![
        entry::<exo5::PassiveExo5, { exo5::NX }, { 2 * exo5::NL }>(),
        entry::<knee::KneeExo4Bar, { knee::NX }, { knee::NU }>(),
    ];
    #[cfg(feature = "test-models")]
    all.push(test_entry::<fmu_core::damped_pendulum::DampedPendulum, 4, 1>());
    all
}

#[cfg(test)]
mod tests {
    #[test]
    fn each_entry_is_named_as_its_declaration() {
        for e in super::models() {
            assert_eq!(e.name, (e.info)().name);
        }
    }
}
