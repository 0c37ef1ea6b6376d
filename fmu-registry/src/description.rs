//! modelDescription.xml from a model's variable table: the one mapping from the neutral roles of
//! `fmu-core` to FMI 2.0 causality, variability and initial, and the GUID derived from the content.
//!
//! | role | causality | variability | initial | start |
//! |---|---|---|---|---|
//! | Parameter | parameter | fixed | exact | yes |
//! | Input | input | continuous (Real) | – | yes |
//! | State (kept) | output | continuous | exact | yes |
//! | State (initialization may replace it) | output | continuous | approx | yes (first guess) |
//! | Output | output | continuous | calculated | no |
//!
//! Integer and Boolean variables are discrete where they are not parameters. ModelStructure
//! indices are 1-based positions in ModelVariables; since `variables[i].vr == i`, the index of a
//! variable is its value reference + 1.

use fmu_core::sim::{ModelInfo, Role, StateInit, VarType, Variable};

use crate::LogCategory;
use model_description::{
    BaseUnit, Causality, CoSimulation, DefaultExperiment, DisplayUnit, Initial, ModelDescription,
    ModelExchange, ModelStructure, ScalarVariable, SimpleType, SimpleTypeKind, Unit, Unknown,
    Variability, VariableKind, VariableNamingConvention,
};

/// The SI decomposition of a unit string of docs/MODEL.md, and its quantity name.
fn unit_definition(name: &str) -> Option<(BaseUnit, &'static str)> {
    let b = |kg: i32, m: i32, s: i32, rad: i32| BaseUnit {
        kg,
        m,
        s,
        rad,
        ..BaseUnit::default()
    };
    Some(match name {
        "rad" => (b(0, 0, 0, 1), "Angle"),
        "m" => (b(0, 1, 0, 0), "Length"),
        "rad/s" => (b(0, 0, -1, 1), "AngularVelocity"),
        "rad/s2" => (b(0, 0, -2, 1), "AngularAcceleration"),
        "m/s" => (b(0, 1, -1, 0), "Velocity"),
        "m/s2" => (b(0, 1, -2, 0), "Acceleration"),
        "N.m" => (b(1, 2, -2, 0), "Torque"),
        "N" => (b(1, 1, -2, 0), "Force"),
        "J" => (b(1, 2, -2, 0), "Energy"),
        "W" => (b(1, 2, -3, 0), "Power"),
        "kg" => (b(1, 0, 0, 0), "Mass"),
        "kg.m2" => (b(1, 2, 0, 0), "MomentOfInertia"),
        "N/m" => (b(1, 0, -2, 0), "TranslationalSpringConstant"),
        "N.s/m" => (b(1, 0, -1, 0), "TranslationalDampingConstant"),
        "N.m/rad" => (b(1, 2, -2, -1), "RotationalSpringConstant"),
        "N.m.s/rad" => (b(1, 2, -1, -1), "RotationalDampingConstant"),
        "s" => (b(0, 0, 1, 0), "Time"),
        "N2.m2" => (b(2, 4, -4, 0), "TorqueSquared"),
        "N2.m2.s" => (b(2, 4, -3, 0), "TorqueSquaredTime"),
        "1" => (b(0, 0, 0, 0), "Dimensionless"),
        "1/s" => (b(0, 0, -1, 0), "Frequency"),
        "kg.m/s" => (b(1, 1, -1, 0), "Momentum"),
        "N.s" => (b(1, 1, -1, 0), "Impulse"),
        "kg.m2/s" => (b(1, 2, -1, 0), "AngularMomentum"),
        _ => return None,
    })
}

/// Error building a model description.
#[derive(Debug, thiserror::Error)]
pub enum DescriptionError {
    /// A variable uses a unit string with no SI decomposition in [`unit_definition`].
    #[error("variable {variable} uses unit {unit:?}, which has no definition: add it to unit_definition() in fmu-registry/src/description.rs")]
    UnknownUnit {
        /// Variable name.
        variable: String,
        /// Unit string.
        unit: String,
    },
    /// The variable table is inconsistent.
    #[error("variable table of {model}: {reason}")]
    BadTable {
        /// Model name.
        model: String,
        /// What is wrong.
        reason: String,
    },
}

fn index_of(vr: u32) -> u32 {
    vr + 1
}

fn scalar_variable(v: &Variable, unit_types: &[(String, String)]) -> ScalarVariable {
    let (causality, variability, initial) = match (&v.role, v.ty) {
        (Role::Parameter, _) => (
            Causality::Parameter,
            Variability::Fixed,
            Some(Initial::Exact),
        ),
        (Role::Input, VarType::Real) => (Causality::Input, Variability::Continuous, None),
        (Role::Input, _) => (Causality::Input, Variability::Discrete, None),
        (Role::State { init, .. }, _) => (
            Causality::Output,
            Variability::Continuous,
            Some(match init {
                StateInit::Exact => Initial::Exact,
                StateInit::Approx { .. } => Initial::Approx,
            }),
        ),
        (Role::Output { .. }, VarType::Real) => (
            Causality::Output,
            Variability::Continuous,
            Some(Initial::Calculated),
        ),
        (Role::Output { .. }, _) => (
            Causality::Output,
            Variability::Discrete,
            Some(Initial::Calculated),
        ),
    };
    let has_start = !matches!(v.role, Role::Output { .. });
    let derivative = match &v.role {
        Role::State { derivative_of, .. } | Role::Output { derivative_of, .. } => {
            derivative_of.map(index_of)
        }
        _ => None,
    };
    let kind = match v.ty {
        VarType::Real => {
            let declared_type = unit_types
                .iter()
                .find(|(u, _)| u == v.unit)
                .map(|(_, t)| t.clone());
            VariableKind::Real {
                declared_type,
                quantity: None,
                unit: (!v.unit.is_empty()).then(|| v.unit.to_string()),
                display_unit: (v.unit == "rad").then(|| "deg".to_string()),
                relative_quantity: false,
                min: v.min,
                max: v.max,
                nominal: v.nominal,
                start: has_start.then_some(v.start),
                derivative,
                reinit: false,
            }
        }
        VarType::Integer => VariableKind::Integer {
            declared_type: None,
            min: v.min.map(|m| m as i32),
            max: v.max.map(|m| m as i32),
            start: has_start.then_some(v.start as i32),
        },
        VarType::Boolean => VariableKind::Boolean {
            declared_type: None,
            start: has_start.then_some(v.start != 0.0),
        },
    };
    ScalarVariable {
        name: v.name.clone(),
        value_reference: v.vr,
        description: Some(v.description.clone()),
        causality,
        variability,
        initial,
        can_handle_multiple_set_per_time_instant: None,
        kind,
    }
}

/// The model description of `info`, with its content GUID and without a generation date (the
/// packager adds one; it does not enter the GUID).
pub fn model_description(info: &ModelInfo) -> Result<ModelDescription, DescriptionError> {
    for (i, v) in info.variables.iter().enumerate() {
        if v.vr as usize != i {
            return Err(DescriptionError::BadTable {
                model: info.name.into(),
                reason: format!(
                    "variable {} has value reference {} at position {i}",
                    v.name, v.vr
                ),
            });
        }
    }
    // Units in order of first use, and one type definition per unit (a quantity name).
    let mut units: Vec<Unit> = Vec::new();
    let mut unit_types: Vec<(String, String)> = Vec::new();
    let mut types: Vec<SimpleType> = Vec::new();
    for v in &info.variables {
        if v.unit.is_empty() || units.iter().any(|u| u.name == v.unit) {
            continue;
        }
        let (base, quantity) =
            unit_definition(v.unit).ok_or_else(|| DescriptionError::UnknownUnit {
                variable: v.name.clone(),
                unit: v.unit.into(),
            })?;
        let display_units = if v.unit == "rad" {
            vec![DisplayUnit {
                name: "deg".into(),
                factor: 180.0 / std::f64::consts::PI,
                offset: 0.0,
            }]
        } else {
            Vec::new()
        };
        units.push(Unit {
            name: v.unit.into(),
            base_unit: Some(base),
            display_units,
        });
        if v.ty == VarType::Real {
            types.push(SimpleType {
                name: quantity.into(),
                description: None,
                kind: SimpleTypeKind::Real {
                    quantity: Some(quantity.into()),
                    unit: Some(v.unit.into()),
                    display_unit: (v.unit == "rad").then(|| "deg".to_string()),
                    min: None,
                    max: None,
                },
            });
            unit_types.push((v.unit.into(), quantity.into()));
        }
    }
    let variables: Vec<ScalarVariable> = info
        .variables
        .iter()
        .map(|v| scalar_variable(v, &unit_types))
        .collect();

    let mut structure = ModelStructure::default();
    for v in &info.variables {
        let idx = index_of(v.vr);
        match &v.role {
            Role::State {
                derivative_of,
                init,
            } => {
                // A state output at a communication point depends on itself only: no direct
                // feedthrough from any input.
                structure.outputs.push(Unknown::dependent_on(idx, [idx]));
                if derivative_of.is_some() {
                    structure
                        .derivatives
                        .push(Unknown::dependent_on(idx, [idx]));
                }
                // A state whose start value initialization may replace is an initial unknown,
                // with the knowns it is computed from.
                if let StateInit::Approx { depends_on } = init {
                    structure.initial_unknowns.push(Unknown::dependent_on(
                        idx,
                        depends_on.iter().map(|d| index_of(*d)),
                    ));
                }
            }
            Role::Output {
                derivative_of,
                depends_on,
            } => {
                let deps: Vec<u32> = depends_on.iter().map(|d| index_of(*d)).collect();
                structure
                    .outputs
                    .push(Unknown::dependent_on(idx, deps.iter().copied()));
                if derivative_of.is_some() {
                    structure
                        .derivatives
                        .push(Unknown::dependent_on(idx, deps.iter().copied()));
                }
                // Calculated outputs are the initial unknowns (exact states and inputs are not).
                structure.initial_unknowns.push(Unknown::new(idx));
            }
            Role::Parameter | Role::Input => {}
        }
    }
    structure.initial_unknowns.sort_by_key(|u| u.index);

    let e = info.experiment;
    let mut md = ModelDescription {
        model_name: info.name.into(),
        description: Some(info.description.into()),
        author: Some("exo-fmu contributors".into()),
        version: Some(env!("CARGO_PKG_VERSION").into()),
        license: Some("MIT OR Apache-2.0".into()),
        generation_tool: Some(format!("fmu-export {}", env!("CARGO_PKG_VERSION"))),
        variable_naming_convention: VariableNamingConvention::Structured,
        number_of_event_indicators: info.event_indicators as u32,
        // One library implements both interfaces (FMI 2.0.4, section 2.2.1: the same
        // modelIdentifier is allowed for both).
        model_exchange: Some(ModelExchange {
            model_identifier: info.name.into(),
            needs_execution_tool: false,
            // The models have no step events: fmi2CompletedIntegratorStep never asks for one.
            completed_integrator_step_not_needed: true,
            can_be_instantiated_only_once_per_process: false,
            can_not_use_memory_management_functions: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivative: true,
        }),
        co_simulation: Some(CoSimulation {
            model_identifier: info.name.into(),
            needs_execution_tool: false,
            can_handle_variable_communication_step_size: true,
            can_interpolate_inputs: true,
            max_output_derivative_order: 1,
            can_run_asynchronuously: false,
            can_be_instantiated_only_once_per_process: false,
            can_not_use_memory_management_functions: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivative: true,
        }),
        unit_definitions: units,
        type_definitions: types,
        log_categories: LogCategory::ALL
            .iter()
            .map(|c| model_description::LogCategory {
                name: c.name().into(),
                description: Some(c.description().into()),
            })
            .collect(),
        default_experiment: Some(DefaultExperiment {
            start_time: Some(e.start),
            stop_time: Some(e.stop),
            tolerance: Some(e.tolerance),
            step_size: Some(e.step),
        }),
        model_variables: variables,
        model_structure: structure,
        ..ModelDescription::default()
    };
    md.set_content_guid();
    Ok(md)
}

/// The FMI 3.0 form of `info`'s description: the FMI 2.0 one ([`model_description`]; its GUID is
/// the FMI 3.0 instantiation token) with what FMI 3.0 needs and FMI 2.0 does without, at the
/// value references after the table's, which the FMU answers through fmi3GetFloat64:
/// - the independent variable `time` (the current time);
/// - for a model with event indicators, one variable per indicator, `event_indicator[k]`
///   (causality local, continuous, calculated), which FMI 3.0 lists in
///   `ModelStructure/EventIndicator`.
///
/// Returns the description and the 1-based ModelVariables indices of the event indicators, for
/// [`model_description::fmi3::to_fmi3_xml_with_event_indicators`].
pub fn fmi3_model_description(
    info: &ModelInfo,
) -> Result<(ModelDescription, Vec<u32>), DescriptionError> {
    let mut md = model_description(info)?;
    let n = md.model_variables.len() as u32;
    let real = |with_unit: Option<&str>| {
        let mut kind = VariableKind::real();
        if let VariableKind::Real { unit, .. } = &mut kind {
            *unit = with_unit.map(str::to_string);
        }
        kind
    };
    // Time in s, with the model's type of that unit where it has one.
    let seconds = md.unit_definitions.iter().any(|u| u.name == "s");
    let time_type = md.type_definitions.iter().find_map(|t| match &t.kind {
        SimpleTypeKind::Real { unit: Some(u), .. } if u == "s" => Some(t.name.clone()),
        _ => None,
    });
    let mut time_kind = real(seconds.then_some("s"));
    if let VariableKind::Real { declared_type, .. } = &mut time_kind {
        *declared_type = time_type;
    }
    md.model_variables.push(ScalarVariable {
        name: "time".into(),
        value_reference: n,
        description: Some("simulation time".into()),
        causality: Causality::Independent,
        variability: Variability::Continuous,
        initial: None,
        can_handle_multiple_set_per_time_instant: None,
        kind: time_kind,
    });
    let mut indicators = Vec::with_capacity(info.event_indicators);
    for k in 1..=info.event_indicators as u32 {
        md.model_variables.push(ScalarVariable {
            name: format!("event_indicator[{k}]"),
            value_reference: n + k,
            description: Some(format!(
                "event indicator {k}: a zero crossing marks a switch of the right-hand side (see the model's documentation)"
            )),
            causality: Causality::Local,
            variability: Variability::Continuous,
            initial: Some(Initial::Calculated),
            can_handle_multiple_set_per_time_instant: None,
            kind: real(None),
        });
        indicators.push(n + k + 1);
    }
    Ok((md, indicators))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn md() -> ModelDescription {
        model_description(&fmu_core::passive_exo5::info()).unwrap()
    }

    #[test]
    fn passive_exo5_description_is_valid_and_round_trips() {
        let md = md();
        let problems = md.validate();
        assert!(problems.is_empty(), "{problems:#?}");
        let xml = md.to_xml().unwrap();
        let back = ModelDescription::from_xml(&xml).unwrap();
        assert_eq!(back, md);
    }

    #[test]
    fn guid_is_deterministic_and_changes_with_the_variables() {
        let a = md();
        let b = md();
        assert_eq!(a.guid, b.guid);
        let mut info = fmu_core::passive_exo5::info();
        info.variables[0].start = 9.80665;
        let c = model_description(&info).unwrap();
        assert_ne!(a.guid, c.guid);
    }

    #[test]
    fn indices_are_positions_and_structure_matches_the_roles() {
        let md = md();
        let pos = |name: &str| {
            md.model_variables
                .iter()
                .position(|v| v.name == name)
                .unwrap() as u32
                + 1
        };
        // dphi[1] is the derivative of phi[1], ddphi[1] of dphi[1]: positions, not value references.
        match &md.model_variables[pos("dphi[1]") as usize - 1].kind {
            VariableKind::Real { derivative, .. } => assert_eq!(*derivative, Some(pos("phi[1]"))),
            _ => panic!(),
        }
        let outputs: Vec<u32> = md.model_structure.outputs.iter().map(|u| u.index).collect();
        assert_eq!(
            outputs.len(),
            md.model_variables
                .iter()
                .filter(|v| v.causality == Causality::Output)
                .count()
        );
        assert!(outputs.contains(&pos("E_total")));
        // Exact states are not initial unknowns; calculated outputs are.
        let iu: Vec<u32> = md
            .model_structure
            .initial_unknowns
            .iter()
            .map(|u| u.index)
            .collect();
        assert!(!iu.contains(&pos("phi[1]")));
        assert!(iu.contains(&pos("E_kin")) && iu.contains(&pos("ddphi[5]")));
        // Accelerations depend directly on the torques.
        let dd = md
            .model_structure
            .outputs
            .iter()
            .find(|u| u.index == pos("ddphi[2]"))
            .unwrap();
        assert!(dd
            .dependencies
            .as_ref()
            .unwrap()
            .iter()
            .any(|d| d.index == pos("tau[3]")));
    }

    #[test]
    fn the_fmi3_description_adds_time_and_the_event_indicators_and_is_valid() {
        for info in [
            fmu_core::passive_exo5::info(),
            fmu_core::knee_exo4bar::info(),
        ] {
            let (md, indicators) = fmi3_model_description(&info).unwrap();
            let n = info.variables.len();
            assert_eq!(md.model_variables.len(), n + 1 + info.event_indicators);
            assert_eq!(md.model_variables[n].name, "time");
            assert_eq!(md.model_variables[n].value_reference, n as u32);
            assert_eq!(indicators.len(), info.event_indicators);
            assert_eq!(
                model_description::fmi3::validate(&md, &indicators),
                Vec::<String>::new()
            );
            let xml = model_description::fmi3::to_fmi3_xml_with_event_indicators(
                &md,
                &md.guid,
                &indicators,
            )
            .unwrap();
            assert!(xml.contains("fmiVersion=\"3.0\""));
            assert_eq!(
                xml.matches("<EventIndicator ").count(),
                info.event_indicators
            );
        }
    }

    #[test]
    fn log_categories_are_the_runtime_ones_in_order() {
        let md = md();
        let names: Vec<&str> = md.log_categories.iter().map(|c| c.name.as_str()).collect();
        let expected: Vec<&str> = LogCategory::ALL.iter().map(|c| c.name()).collect();
        assert_eq!(names, expected);
        assert_eq!(names.len(), 7);
        assert_eq!(names[0], "logStatusWarning");
    }

    #[test]
    fn unknown_unit_is_a_clear_error() {
        let mut info = fmu_core::passive_exo5::info();
        info.variables[0].unit = "furlong";
        let err = model_description(&info).unwrap_err().to_string();
        assert!(
            err.contains("furlong") && err.contains("unit_definition"),
            "{err}"
        );
    }
}
