//! Runnable co-simulations. The controller lives in the importer crate (`exo_tests::control`),
//! so that the tests and the examples run exactly the same algorithm.

pub use exo_tests::control::*;
