//! The controllers of the co-simulation examples, as a library: the examples (examples/*.rs)
//! run them on the packaged FMUs through `fmu_import`, and the tests in exo-tests run the same
//! code, so what the tests check is what the examples ship.
//!
//! - [`passive_pi`]: PassiveExo5's reference PI + feed-forward controller and its feed-forward
//!   table.
//! - [`passive_walk`]: PassiveExo5Walk walking step after step: the gait's controller, the
//!   master over the FMU and the per-step summary.
//! - [`knee_pi`]: KneeExo4Bar's co-simulation: the scenario, the crank and torso PI loops, the
//!   master that steps the FMU and the figures it is judged by.
//! - [`spring_design`]: PassiveExo5's hinge springs chosen to minimise the human's torque along
//!   the reference motion (docs/ASSIST.md §1).
//! - [`sweep`]: PassiveExo5's hinge-spring sweep: the parameter design, each set's exact
//!   feed-forward, the run through the FMU on all cores and the table of the human's effort.

pub mod knee_pi;
pub mod passive_pi;
pub mod passive_walk;
pub mod spring_design;
pub mod sweep;
