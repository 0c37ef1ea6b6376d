//! # fmu-core: exoskeleton models and ODE steppers
//!
//! The physics of the project, with no knowledge of FMI:
//! - [`passive_exo5`]: the planar passive exoskeleton of seed 000 (docs/MODEL.md §1), with its
//!   equations of motion ([`passive_exo5::dynamics`]), inverse dynamics, static equilibrium of the
//!   link springs, energies and drawing points, and the reference single-support motion;
//! - [`knee_exo4bar`]: the knee exoskeleton of seed 001 (docs/MODEL.md §2): the user's leg and
//!   torso with the four-bar linkage, the gravity-balance spring and foot contact;
//! - [`ode`]: steppers that land exactly on a requested time: adaptive Dormand–Prince 5(4),
//!   Bogacki–Shampine 3(2) and, for mechanical systems, Runge–Kutta–Nyström 3(2) and
//!   Kutta–Nyström 3(2); fixed-step RK4;
//! - [`sim`]: the neutral variable table and [`sim::Simulation`] interface an exporter drives;
//! - [`model`]: the contract a model implements ([`model::Model`]), and [`driver`]: the one
//!   generic co-simulation driver that implements [`sim::Simulation`] for every model;
//! - [`declare`]: every variable declared once ([`declare::Param`] for the parameters,
//!   [`declare::Var`] for the rest), from which value references, readers, writers and table rows
//!   derive; [`cpu`]: the one AVX dispatch decision;
//! - `damped_pendulum` (feature `test-models`): the test-only model of docs/ADDING_A_MODEL.md;
//!   `bouncing_ball` (same feature): the test-only model of events, in co-simulation (located by
//!   the driver) and in Model Exchange (discrete states, `pending_event`).
//!
//! Units are SI throughout (m, kg, s, rad, N, N·m, J); every public physical quantity states its
//! unit and frame in its doc comment. The frame is planar and sagittal: x forward (walking
//! direction), y up, gravity along −y.

#![warn(missing_docs)]

#[cfg(feature = "test-models")]
pub mod bouncing_ball;
pub mod cpu;
#[cfg(feature = "test-models")]
pub mod damped_pendulum;
pub mod declare;
pub mod driver;
pub mod error;
pub mod knee_exo4bar;
pub mod model;
pub mod ode;
pub mod passive_exo5;
pub mod sim;

pub use error::{IntegratorError, ModelError};
