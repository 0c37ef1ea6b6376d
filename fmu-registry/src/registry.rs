//! The models this library serves. The GUID passed to fmi2Instantiate selects one; adding a model
//! means adding a line here, not a second exporter.

use fmu_core::sim::{ModelInfo, Simulation};

/// One model of the library.
#[derive(Clone, Copy)]
pub struct ModelEntry {
    /// Static description (variable table, default experiment).
    pub info: fn() -> ModelInfo,
    /// A fresh simulation instance with default parameters.
    pub create: fn() -> Box<dyn Simulation>,
}

/// Every model of the library, in the order of the build-time GUID table.
pub fn models() -> [ModelEntry; 2] {
    [
        ModelEntry {
            info: fmu_core::passive_exo5::info,
            create: || Box::new(fmu_core::passive_exo5::PassiveExo5Sim::new()),
        },
        ModelEntry {
            info: fmu_core::knee_exo4bar::info,
            create: || Box::new(fmu_core::knee_exo4bar::KneeExo4BarSim::new()),
        },
    ]
}
