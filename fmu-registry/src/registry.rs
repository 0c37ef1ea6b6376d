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
        entry::<exo5::walk::PassiveExo5Walk, { exo5::walk::NX }, { exo5::walk::NU }>(),
    ];
    #[cfg(feature = "test-models")]
    all.push(test_entry::<fmu_core::damped_pendulum::DampedPendulum, 4, 1>());
    #[cfg(feature = "test-models")]
    all.push(test_entry::<fmu_core::bouncing_ball::BouncingBall, 6, 1>());
    all
}

#[cfg(test)]
mod tests {
    use fmu_core::model::Model;
    use fmu_core::sim::Role;

    #[test]
    fn each_entry_is_named_as_its_declaration_and_steps_from_its_start_values() {
        let all = super::models();
        let mut names: Vec<&str> = all.iter().map(|e| e.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), all.len(), "model names are unique");
        for e in all {
            let info = (e.info)();
            assert_eq!(e.name, info.name);
            let mut values = info.start_values();
            let mut sim = (e.create)();
            sim.initialize(&mut values, 0.0, None).unwrap();
            sim.do_step(&mut values, info.experiment.step, &[]).unwrap();
            assert_eq!(sim.time(), info.experiment.step, "{}", e.name);
        }
    }

    /// The layout a model gives the driver points at the variables its declaration says.
    fn layout_matches_the_declaration<M: Model<NX, NU>, const NX: usize, const NU: usize>() {
        let info = M::info();
        let v = &info.variables;
        for (i, var) in v.iter().enumerate() {
            assert_eq!(var.vr as usize, i, "{}", var.name);
            assert_eq!(
                v.iter().filter(|w| w.name == var.name).count(),
                1,
                "{} is declared once",
                var.name
            );
        }
        for k in M::LAYOUT.inputs {
            assert_eq!(v[k].role, Role::Input, "{}", v[k].name);
        }
        let l = M::LAYOUT.states;
        let p = M::POSITIONS;
        assert_eq!(2 * p + l.integrals.len(), NX);
        assert_eq!(
            l.integrals.len(),
            2 + M::QUADRATURES + M::DISCRETE,
            "{}",
            M::NAME
        );
        for i in 0..2 * p {
            let derivative_of = match &v[l.first + i].role {
                Role::State { derivative_of, .. } => *derivative_of,
                r => panic!("{} is {r:?}, not a state", v[l.first + i].name),
            };
            let expect = (i >= p).then(|| (l.first + i - p) as u32);
            assert_eq!(derivative_of, expect, "{}", v[l.first + i].name);
        }
        assert_eq!(
            (
                v[l.integrals[0]].name.as_str(),
                v[l.integrals[1]].name.as_str()
            ),
            ("W_in", "W_diss")
        );
        // Model Exchange's state vector (the order of <Derivatives>) is the driver's
        // x = (q, q̇, W_in, W_diss, quadratures), and the integrals are states with their rates
        // as derivatives.
        let me_states: Vec<usize> = info
            .continuous_states()
            .iter()
            .map(|(s, _)| *s as usize)
            .collect();
        // The discrete states, the last of x, are outputs that Model Exchange keeps in the value
        // array, not continuous states.
        let driver_states: Vec<usize> = l.vrs(NX).take(NX - M::DISCRETE).collect();
        assert_eq!(me_states, driver_states, "{}", M::NAME);
        let (continuous, discrete) = l.integrals.split_at(l.integrals.len() - M::DISCRETE);
        for &k in continuous {
            assert!(matches!(v[k].role, Role::State { .. }), "{}", v[k].name);
        }
        for &k in discrete {
            assert!(
                matches!(&v[k].role, Role::Output { derivative_of: None, depends_on } if depends_on.is_empty()),
                "{} is a discrete state: an output of nothing",
                v[k].name
            );
        }
        assert_eq!(info.event_indicators, M::EVENT_INDICATORS, "{}", M::NAME);
        let s = M::LAYOUT.solver;
        let solver: Vec<&str> = [s.rtol, s.atol, s.max_step, s.solver, s.max_steps]
            .iter()
            .map(|k| v[*k].name.as_str())
            .collect();
        assert_eq!(
            solver,
            [
                "solver_rtol",
                "solver_atol",
                "solver_max_step",
                "solver",
                "solver_max_steps"
            ]
        );
        assert!(M::from_parameters(&info.start_values()).is_ok());
    }

    #[test]
    fn every_model_layout_matches_its_declaration() {
        use fmu_core::{knee_exo4bar as knee, passive_exo5 as exo5};
        layout_matches_the_declaration::<exo5::PassiveExo5, { exo5::NX }, { 2 * exo5::NL }>();
        layout_matches_the_declaration::<knee::KneeExo4Bar, { knee::NX }, { knee::NU }>();
        layout_matches_the_declaration::<
            exo5::walk::PassiveExo5Walk,
            { exo5::walk::NX },
            { exo5::walk::NU },
        >();
        #[cfg(feature = "test-models")]
        layout_matches_the_declaration::<fmu_core::damped_pendulum::DampedPendulum, 4, 1>();
        #[cfg(feature = "test-models")]
        layout_matches_the_declaration::<fmu_core::bouncing_ball::BouncingBall, 6, 1>();
    }
}
