//! `validate()`: one small test per rule, each breaking the valid `small()` description
//! (see its table in common/mod.rs) in one way.

mod common;

use common::*;
use model_description::*;
use Causality::*;
use Variability::*;

/// The variable at a 1-based index.
fn at(md: &mut ModelDescription, index: usize) -> &mut ScalarVariable {
    &mut md.model_variables[index - 1]
}

fn set_start(variable: &mut ScalarVariable, value: Option<f64>) {
    match &mut variable.kind {
        VariableKind::Real { start, .. } => *start = value,
        _ => panic!("not Real"),
    }
}

fn real_attrs(variable: &mut ScalarVariable) -> &mut VariableKind {
    assert!(matches!(variable.kind, VariableKind::Real { .. }));
    &mut variable.kind
}

#[test]
fn the_fixtures_are_valid() {
    assert_eq!(small().validate(), Vec::<String>::new());
    assert_eq!(exoskeleton().validate(), Vec::<String>::new());
}

// ---- root ----------------------------------------------------------------------------------

#[test]
fn root_attributes() {
    let mut md = small();
    md.fmi_version = "2.1".to_owned();
    assert_problem(&md, "fmiVersion");
    let mut md = small();
    md.guid.clear();
    assert_problem(&md, "guid is empty");
    let mut md = small();
    md.model_name.clear();
    assert_problem(&md, "modelName is empty");
}

#[test]
fn model_variables_not_empty() {
    let mut md = small();
    md.model_variables.clear();
    md.model_structure = ModelStructure::default();
    assert_problem(&md, "ModelVariables is empty");
}

#[test]
fn co_simulation_element() {
    for bad in ["", "1abc", "my-model", "a b", "é"] {
        let mut md = small();
        md.co_simulation.as_mut().unwrap().model_identifier = bad.to_owned();
        assert_problem(&md, "not a valid C identifier");
    }
    let mut md = small();
    md.co_simulation.as_mut().unwrap().can_get_and_set_fmu_state = false;
    assert_problem(&md, "canSerializeFMUstate");
}

#[test]
fn model_exchange_element() {
    // Model Exchange alone is a complete FMU.
    let mut md = small();
    md.co_simulation = None;
    md.model_exchange = Some(model_exchange("Small"));
    assert_eq!(md.validate(), Vec::<String>::new());
    // So is both.
    let mut both = small();
    both.model_exchange = Some(model_exchange("Small"));
    assert_eq!(both.validate(), Vec::<String>::new());
    // Neither is not.
    let mut none = md.clone();
    none.model_exchange = None;
    assert_problem(&none, "no <ModelExchange> or <CoSimulation> element");

    for bad in ["", "1abc", "my-model", "a b", "é"] {
        let mut md = md.clone();
        md.model_exchange.as_mut().unwrap().model_identifier = bad.to_owned();
        assert_problem(
            &md,
            &format!("ModelExchange modelIdentifier {bad:?} is not a valid C identifier"),
        );
    }
    let mut bad = md.clone();
    let me = bad.model_exchange.as_mut().unwrap();
    me.can_serialize_fmu_state = true;
    me.can_get_and_set_fmu_state = false;
    assert_problem(
        &bad,
        "ModelExchange canSerializeFMUstate=\"true\" requires canGetAndSetFMUstate=\"true\"",
    );

    // The Derivatives rule holds for Model Exchange as well.
    md.model_structure.derivatives.push(Unknown::new(7));
    assert_problem(
        &md,
        "ModelStructure/Derivatives: variable \"y\" (index 7) has no derivative attribute",
    );
}

// ---- names and value references -----------------------------------------------------------

#[test]
fn names_are_unique() {
    let mut md = small();
    at(&mut md, 7).name = "x".to_owned();
    assert_problem(&md, "variable name \"x\" is not unique (indices 2 and 7)");
}

#[test]
fn names_are_not_empty() {
    let mut md = small();
    at(&mut md, 7).name.clear();
    assert_problem(&md, "index 7 has an empty name");
}

#[test]
fn structured_names_follow_the_grammar() {
    let mut md = small();
    at(&mut md, 7).name = "y[1".to_owned();
    assert_problem(&md, "structured");
    let mut md = small();
    at(&mut md, 7).name = "2y".to_owned();
    assert_problem(&md, "structured");
}

#[test]
fn flat_names_have_no_line_breaks() {
    let mut md = small();
    md.variable_naming_convention = VariableNamingConvention::Flat;
    at(&mut md, 7).name = "any name [is] fine (flat)".to_owned();
    assert_eq!(md.validate(), Vec::<String>::new());
    at(&mut md, 7).name = "two\nlines".to_owned();
    assert_problem(&md, "CR, LF or TAB");
}

#[test]
fn value_references_are_unique_per_base_type() {
    let mut md = small();
    at(&mut md, 7).value_reference = 1;
    assert_problem(
        &md,
        "Real value reference 1 is already used by variable \"x\" (index 2)",
    );

    // The same number in another base type is fine.
    let mut md = small();
    md.model_variables.push(var(
        "flag",
        1,
        Parameter,
        Fixed,
        None,
        VariableKind::Boolean {
            declared_type: None,
            start: Some(true),
        },
    ));
    assert_eq!(md.validate(), Vec::<String>::new());
}

// ---- causality, variability, initial --------------------------------------------------------

#[test]
fn illegal_causality_variability_combinations() {
    for (index, causality, variability) in [
        (5, Parameter, Continuous),
        (5, Parameter, Constant),
        (5, Parameter, Discrete),
        (6, CalculatedParameter, Continuous),
        (4, Input, Constant),
        (4, Input, Fixed),
        (4, Input, Tunable),
        (7, Output, Fixed),
        (7, Output, Tunable),
        (1, Independent, Discrete),
        (1, Independent, Constant),
    ] {
        let mut md = small();
        let v = at(&mut md, index);
        v.causality = causality;
        v.variability = variability;
        assert_problem(
            &md,
            &format!("causality=\"{causality}\" with variability=\"{variability}\" is not allowed"),
        );
    }
}

#[test]
fn parameter_initial_must_be_exact() {
    for initial in [Initial::Approx, Initial::Calculated] {
        let mut md = small();
        at(&mut md, 5).initial = Some(initial);
        assert_problem(
            &md,
            &format!("initial=\"{initial}\" is not allowed with causality=\"parameter\""),
        );
    }
    let mut md = small();
    at(&mut md, 5).initial = Some(Initial::Exact);
    assert_eq!(
        md.validate(),
        Vec::<String>::new(),
        "explicit exact is fine"
    );
}

#[test]
fn calculated_parameter_initial_is_approx_or_calculated() {
    let mut md = small();
    at(&mut md, 6).initial = Some(Initial::Exact);
    set_start(at(&mut md, 6), Some(1.0));
    assert_problem(
        &md,
        "initial=\"exact\" is not allowed with causality=\"calculatedParameter\"",
    );
    // approx with a start is fine
    let mut md = small();
    at(&mut md, 6).initial = Some(Initial::Approx);
    set_start(at(&mut md, 6), Some(1.0));
    assert_eq!(md.validate(), Vec::<String>::new());
}

#[test]
fn constant_must_be_exact() {
    let mut md = small();
    md.model_variables.push(var(
        "c",
        50,
        Local,
        Constant,
        Some(Initial::Approx),
        real(None, Some(1.0)),
    ));
    assert_problem(
        &md,
        "initial=\"approx\" is not allowed with causality=\"local\" and variability=\"constant\"",
    );
}

#[test]
fn local_fixed_cannot_be_exact() {
    let mut md = small();
    md.model_variables.push(var(
        "lf",
        50,
        Local,
        Fixed,
        Some(Initial::Exact),
        real(None, Some(1.0)),
    ));
    assert_problem(
        &md,
        "initial=\"exact\" is not allowed with causality=\"local\" and variability=\"fixed\"",
    );
}

#[test]
fn input_has_no_initial() {
    let mut md = small();
    at(&mut md, 4).initial = Some(Initial::Exact);
    assert_problem(
        &md,
        "causality=\"input\" must not have an initial attribute",
    );
}

#[test]
fn independent_has_no_initial() {
    let mut md = small();
    at(&mut md, 1).initial = Some(Initial::Exact);
    assert_problem(
        &md,
        "causality=\"independent\" must not have an initial attribute",
    );
}

#[test]
fn only_real_is_continuous() {
    let mut md = small();
    md.model_variables.push(var(
        "n",
        50,
        Local,
        Continuous,
        None,
        VariableKind::Integer {
            declared_type: None,
            min: None,
            max: None,
            start: None,
        },
    ));
    assert_problem(
        &md,
        "only Real variables can have variability=\"continuous\"",
    );
}

#[test]
fn independent_is_real() {
    let mut md = small();
    at(&mut md, 1).kind = VariableKind::Integer {
        declared_type: None,
        min: None,
        max: None,
        start: None,
    };
    at(&mut md, 1).variability = Discrete;
    assert_problem(&md, "the independent variable must be Real");
}

#[test]
fn can_handle_multiple_set_is_for_inputs() {
    let mut md = small();
    at(&mut md, 4).can_handle_multiple_set_per_time_instant = Some(false);
    assert_eq!(md.validate(), Vec::<String>::new());
    at(&mut md, 7).can_handle_multiple_set_per_time_instant = Some(true);
    assert_problem(
        &md,
        "canHandleMultipleSetPerTimeInstant is only allowed for inputs",
    );
}

// ---- start values ---------------------------------------------------------------------------

#[test]
fn input_needs_a_start() {
    let mut md = small();
    set_start(at(&mut md, 4), None);
    assert_problem(&md, "an input must have a start value");
}

#[test]
fn parameter_needs_a_start() {
    let mut md = small();
    set_start(at(&mut md, 5), None);
    assert_problem(
        &md,
        "\"k\" (index 5): initial=\"exact\" (the default) requires a start value",
    );
}

#[test]
fn exact_output_needs_a_start() {
    let mut md = small();
    set_start(at(&mut md, 2), None);
    assert_problem(
        &md,
        "\"x\" (index 2): initial=\"exact\" requires a start value",
    );
}

#[test]
fn approx_needs_a_start() {
    let mut md = small();
    at(&mut md, 7).initial = Some(Initial::Approx);
    assert_problem(&md, "initial=\"approx\" requires a start value");
}

#[test]
fn constant_needs_a_start() {
    let mut md = small();
    md.model_variables
        .push(var("c", 50, Output, Constant, None, real(None, None)));
    md.model_structure
        .outputs
        .push(Unknown::dependent_on(8, []));
    assert_problem(
        &md,
        "\"c\" (index 8): initial=\"exact\" (the default) requires a start value",
    );
}

#[test]
fn calculated_output_has_no_start() {
    let mut md = small();
    set_start(at(&mut md, 7), Some(0.0));
    assert_problem(
        &md,
        "\"y\" (index 7): initial=\"calculated\" (the default) must not have a start value",
    );
    let mut md = small();
    at(&mut md, 7).initial = Some(Initial::Calculated);
    set_start(at(&mut md, 7), Some(0.0));
    assert_problem(&md, "initial=\"calculated\" must not have a start value");
}

#[test]
fn calculated_parameter_has_no_start() {
    let mut md = small();
    set_start(at(&mut md, 6), Some(4.0));
    assert_problem(
        &md,
        "\"k2\" (index 6): initial=\"calculated\" (the default) must not have a start value",
    );
}

#[test]
fn independent_has_no_start() {
    let mut md = small();
    set_start(at(&mut md, 1), Some(0.0));
    assert_problem(&md, "the independent variable must not have a start value");
}

// ---- ranges -----------------------------------------------------------------------------------

#[test]
fn min_not_above_max() {
    let mut md = small();
    if let VariableKind::Real { min, max, .. } = real_attrs(at(&mut md, 5)) {
        *min = Some(3.0);
        *max = Some(1.0);
    }
    assert_problem(&md, "min 3 is greater than max 1");
}

#[test]
fn start_within_min_max() {
    let mut md = small();
    if let VariableKind::Real { max, .. } = real_attrs(at(&mut md, 5)) {
        *max = Some(1.5);
    }
    assert_problem(&md, "start 2 is outside [min, max]");
    // also from a declared type
    let mut md = small();
    md.type_definitions.push(SimpleType {
        name: "Small".to_owned(),
        description: None,
        kind: SimpleTypeKind::Real {
            quantity: None,
            unit: None,
            display_unit: None,
            min: Some(5.0),
            max: None,
        },
    });
    if let VariableKind::Real { declared_type, .. } = real_attrs(at(&mut md, 5)) {
        *declared_type = Some("Small".to_owned());
    }
    assert_problem(&md, "start 2 is outside [min, max] = [5, inf]");
    // Integer too
    let mut md = small();
    md.model_variables.push(var(
        "n",
        50,
        Parameter,
        Fixed,
        None,
        VariableKind::Integer {
            declared_type: None,
            min: Some(0),
            max: Some(3),
            start: Some(4),
        },
    ));
    assert_problem(&md, "\"n\" (index 8): start 4 is outside");
}

#[test]
fn nominal_is_finite_and_non_zero() {
    let mut md = small();
    if let VariableKind::Real { nominal, .. } = real_attrs(at(&mut md, 2)) {
        *nominal = Some(0.0);
    }
    assert_problem(&md, "nominal must be finite and non-zero");
}

// ---- units and types --------------------------------------------------------------------------

#[test]
fn units_must_be_defined() {
    let mut md = small();
    if let VariableKind::Real { unit, .. } = real_attrs(at(&mut md, 7)) {
        *unit = Some("furlong".to_owned());
    }
    assert_problem(
        &md,
        "\"y\" (index 7): unit \"furlong\" is not defined in UnitDefinitions",
    );
}

#[test]
fn display_units_must_belong_to_the_unit() {
    let mut md = small();
    if let VariableKind::Real { display_unit, .. } = real_attrs(at(&mut md, 2)) {
        *display_unit = Some("mm".to_owned());
    }
    assert_eq!(
        md.validate(),
        Vec::<String>::new(),
        "mm is a display unit of m"
    );
    if let VariableKind::Real { display_unit, .. } = real_attrs(at(&mut md, 2)) {
        *display_unit = Some("deg".to_owned());
    }
    assert_problem(
        &md,
        "display unit \"deg\" is not a display unit of unit \"m\"",
    );
}

#[test]
fn display_unit_needs_a_unit() {
    let mut md = small();
    if let VariableKind::Real { display_unit, .. } = real_attrs(at(&mut md, 7)) {
        *display_unit = Some("mm".to_owned());
    }
    assert_problem(&md, "display unit \"mm\" is given without a unit");
}

#[test]
fn display_unit_may_use_the_declared_types_unit() {
    let mut md = small();
    md.type_definitions.push(SimpleType {
        name: "Length".to_owned(),
        description: None,
        kind: SimpleTypeKind::Real {
            quantity: Some("Length".to_owned()),
            unit: Some("m".to_owned()),
            display_unit: None,
            min: None,
            max: None,
        },
    });
    if let VariableKind::Real {
        declared_type,
        display_unit,
        ..
    } = real_attrs(at(&mut md, 7))
    {
        *declared_type = Some("Length".to_owned());
        *display_unit = Some("mm".to_owned());
    }
    assert_eq!(md.validate(), Vec::<String>::new());
}

#[test]
fn declared_types_must_exist_and_match() {
    let mut md = small();
    if let VariableKind::Real { declared_type, .. } = real_attrs(at(&mut md, 7)) {
        *declared_type = Some("Nope".to_owned());
    }
    assert_problem(
        &md,
        "declaredType \"Nope\" is not defined in TypeDefinitions",
    );

    let mut md = small();
    md.type_definitions.push(SimpleType {
        name: "Count".to_owned(),
        description: None,
        kind: SimpleTypeKind::Integer {
            quantity: None,
            min: None,
            max: None,
        },
    });
    if let VariableKind::Real { declared_type, .. } = real_attrs(at(&mut md, 7)) {
        *declared_type = Some("Count".to_owned());
    }
    assert_problem(&md, "declaredType \"Count\" is not a Real type");
}

#[test]
fn simple_types_check_their_units_and_names() {
    let mut md = small();
    md.type_definitions.push(SimpleType {
        name: "y".to_owned(),
        description: None,
        kind: SimpleTypeKind::Real {
            quantity: None,
            unit: Some("parsec".to_owned()),
            display_unit: None,
            min: None,
            max: None,
        },
    });
    assert_problem(&md, "simple type \"y\": unit \"parsec\" is not defined");
    assert_problem(&md, "simple type \"y\" has the name of a ScalarVariable");
    md.type_definitions.push(md.type_definitions[0].clone());
    assert_problem(&md, "simple type \"y\" is defined more than once");
}

#[test]
fn unit_definitions_are_unique() {
    let mut md = small();
    md.unit_definitions.push(md.unit_definitions[0].clone());
    assert_problem(&md, "unit \"s\" is defined more than once");
    let mut md = small();
    let du = md.unit_definitions[1].display_units[0].clone();
    md.unit_definitions[1].display_units.push(du);
    assert_problem(&md, "display unit \"mm\" is defined more than once");
    let mut md = small();
    md.unit_definitions[1].display_units[0].factor = 0.0;
    assert_problem(&md, "finite non-zero factor");
}

#[test]
fn log_categories_are_unique() {
    let mut md = small();
    let category = LogCategory {
        name: "logAll".to_owned(),
        description: None,
    };
    md.log_categories = vec![category.clone(), category];
    assert_problem(&md, "log category \"logAll\" is defined more than once");
}

#[test]
fn default_experiment_is_sane() {
    let mut md = small();
    md.default_experiment = Some(DefaultExperiment {
        start_time: Some(1.0),
        stop_time: Some(0.5),
        tolerance: Some(0.0),
        step_size: Some(-1e-3),
    });
    assert_problem(&md, "stopTime 0.5 is before startTime 1");
    assert_problem(&md, "tolerance must be positive");
    assert_problem(&md, "stepSize must be positive");
}

// ---- derivative attribute -----------------------------------------------------------------------

#[test]
fn derivative_attribute_in_range() {
    for bad in [0, 8, 1000] {
        let mut md = small();
        if let VariableKind::Real { derivative, .. } = real_attrs(at(&mut md, 3)) {
            *derivative = Some(bad);
        }
        assert_problem(
            &md,
            &format!("derivative=\"{bad}\" is not an index in 1..=7"),
        );
    }
}

#[test]
fn derivative_attribute_points_at_a_continuous_real() {
    let mut md = small();
    md.model_variables.push(var(
        "b",
        0,
        Local,
        Discrete,
        None,
        VariableKind::Boolean {
            declared_type: None,
            start: None,
        },
    ));
    if let VariableKind::Real { derivative, .. } = real_attrs(at(&mut md, 3)) {
        *derivative = Some(8);
    }
    assert_problem(&md, "points at variable \"b\" (index 8) which is not Real");

    let mut md = small();
    at(&mut md, 2).variability = Discrete;
    assert_problem(
        &md,
        "points at variable \"x\" (index 2) which is not continuous",
    );

    let mut md = small();
    if let VariableKind::Real { derivative, .. } = real_attrs(at(&mut md, 3)) {
        *derivative = Some(3);
    }
    assert_problem(&md, "points at itself");
}

// ---- ModelStructure --------------------------------------------------------------------------------

#[test]
fn model_structure_indices_in_range() {
    for bad in [0, 8] {
        let mut md = small();
        md.model_structure.initial_unknowns.push(Unknown::new(bad));
        assert_problem(
            &md,
            &format!("ModelStructure/InitialUnknowns: index {bad} is not in 1..=7"),
        );
    }
}

#[test]
fn outputs_are_exactly_the_outputs() {
    // missing
    let mut md = small();
    md.model_structure.outputs.pop();
    assert_problem(&md, "ModelStructure/Outputs lists indices [2], but the variables with causality=\"output\" are [2, 7]");
    // extra (a local listed)
    let mut md = small();
    md.model_structure.outputs.push(Unknown::new(3));
    assert_problem(&md, "ModelStructure/Outputs lists indices [2, 7, 3]");
    // order
    let mut md = small();
    md.model_structure.outputs.reverse();
    assert_problem(&md, "ModelStructure/Outputs lists indices [7, 2]");
    // duplicate
    let mut md = small();
    md.model_structure.outputs.push(Unknown::new(7));
    assert_problem(&md, "ModelStructure/Outputs lists indices [2, 7, 7]");
}

#[test]
fn derivatives_have_a_derivative_attribute() {
    let mut md = small();
    md.model_structure.derivatives.push(Unknown::new(7));
    assert_problem(
        &md,
        "ModelStructure/Derivatives: variable \"y\" (index 7) has no derivative attribute",
    );
}

#[test]
fn every_derivative_is_listed() {
    let mut md = small();
    md.model_structure.derivatives.clear();
    assert_problem(&md, "variable \"der(x)\" (index 3) has a derivative attribute but is not listed in ModelStructure/Derivatives");
}

#[test]
fn derivatives_are_listed_once() {
    let mut md = small();
    md.model_structure.derivatives.push(Unknown::new(3));
    assert_problem(&md, "index 3 is listed more than once");
}

#[test]
fn initial_unknowns_are_complete() {
    // a derivative (calculated) missing
    let mut md = small();
    md.model_structure.initial_unknowns.remove(0);
    assert_problem(&md, "missing: [\"der(x)\" (index 3)]");
    // a calculated parameter missing
    let mut md = small();
    md.model_structure.initial_unknowns.remove(1);
    assert_problem(&md, "missing: [\"k2\" (index 6)]");
    // a calculated output missing
    let mut md = small();
    md.model_structure.initial_unknowns.remove(2);
    assert_problem(&md, "missing: [\"y\" (index 7)]");
    // an approx output is required too
    let mut md = small();
    at(&mut md, 2).initial = Some(Initial::Approx);
    assert_problem(&md, "missing: [\"x\" (index 2)]");
    // a state with initial approx is required
    let mut md = small();
    at(&mut md, 2).causality = Local;
    at(&mut md, 2).initial = Some(Initial::Approx);
    md.model_structure.outputs.remove(0);
    assert_problem(&md, "missing: [\"x\" (index 2)]");
}

#[test]
fn initial_unknowns_hold_nothing_else() {
    // an exact output is not an initial unknown
    let mut md = small();
    md.model_structure
        .initial_unknowns
        .insert(0, Unknown::new(2));
    assert_problem(&md, "not allowed: [\"x\" (index 2)]");
    // nor an input or a parameter
    let mut md = small();
    md.model_structure.initial_unknowns.push(Unknown::new(4));
    md.model_structure.initial_unknowns.sort_by_key(|u| u.index);
    assert_problem(&md, "not allowed: [\"u\" (index 4)]");
}

#[test]
fn initial_unknowns_are_sorted() {
    let mut md = small();
    md.model_structure.initial_unknowns.swap(0, 2);
    assert_problem(&md, "ModelStructure/InitialUnknowns must be sorted strictly ascending by index, found [7, 6, 3]");
    let mut md = small();
    md.model_structure.initial_unknowns.push(Unknown::new(7));
    assert_problem(&md, "sorted strictly ascending");
}

#[test]
fn dependency_indices_in_range() {
    let mut md = small();
    md.model_structure.outputs[1] = Unknown::dependent_on(7, [2, 9]);
    assert_problem(
        &md,
        "ModelStructure/Outputs Unknown index 7: dependency index 9 is not in 1..=7",
    );
    let mut md = small();
    md.model_structure.outputs[1] = Unknown::dependent_on(7, [0, 2]);
    assert_problem(&md, "dependency index 0 is not in 1..=7");
}

#[test]
fn dependencies_are_sorted() {
    let mut md = small();
    md.model_structure.derivatives[0] = Unknown::dependent_on(3, [4, 2]);
    assert_problem(&md, "ModelStructure/Derivatives Unknown index 3: dependencies must be sorted strictly ascending");
}

#[test]
fn dependencies_are_knowns() {
    // Outputs/Derivatives: a parameter is not a known
    let mut md = small();
    md.model_structure.outputs[1] = Unknown::dependent_on(7, [2, 4, 5]);
    assert_problem(
        &md,
        "dependency \"k\" (index 5) is not a known (the knowns are inputs, continuous states",
    );
    // InitialUnknowns: a calculated variable is not a known
    let mut md = small();
    md.model_structure.initial_unknowns[2] = Unknown::dependent_on(7, [2, 3]);
    assert_problem(
        &md,
        "dependency \"der(x)\" (index 3) is not a known (in Initialization Mode",
    );
    // time and inputs are knowns everywhere
    let mut md = small();
    md.model_structure.outputs[1] = Unknown::dependent_on(7, [1, 2, 4]);
    md.model_structure.initial_unknowns[2] = Unknown::dependent_on(7, [1, 2, 4, 5]);
    assert_eq!(md.validate(), Vec::<String>::new());
}

#[test]
fn dependency_kinds() {
    let with_kind = |index, on: u32, kind| Unknown {
        index,
        dependencies: Some(vec![Dependency { index: on, kind }]),
    };
    // fixed/tunable/discrete are fine in Outputs, not in InitialUnknowns
    let mut md = small();
    md.model_structure.outputs[1] = with_kind(7, 4, DependencyKind::Tunable);
    assert_eq!(md.validate(), Vec::<String>::new());
    md.model_structure.initial_unknowns[2] = with_kind(7, 4, DependencyKind::Fixed);
    assert_problem(
        &md,
        "dependenciesKind \"fixed\" is not allowed in InitialUnknowns",
    );
    md.model_structure.initial_unknowns[2] = with_kind(7, 4, DependencyKind::Constant);
    assert_eq!(
        md.validate(),
        Vec::<String>::new(),
        "constant is allowed there"
    );

    // only dependent for a non-Real unknown
    let mut md = small();
    md.model_variables.push(var(
        "n",
        0,
        Output,
        Discrete,
        None,
        VariableKind::Integer {
            declared_type: None,
            min: None,
            max: None,
            start: None,
        },
    ));
    md.model_structure
        .outputs
        .push(with_kind(8, 4, DependencyKind::Constant));
    md.model_structure.initial_unknowns.push(Unknown::new(8));
    assert_problem(
        &md,
        "dependenciesKind \"constant\" is only allowed for Real unknowns",
    );
    md.model_structure.outputs[2] = with_kind(8, 4, DependencyKind::Dependent);
    assert_eq!(md.validate(), Vec::<String>::new());
}

#[test]
fn problems_are_all_reported() {
    let mut md = small();
    md.guid.clear();
    at(&mut md, 7).name = "x".to_owned();
    set_start(at(&mut md, 4), None);
    md.model_structure.outputs.clear();
    let problems = md.validate();
    assert!(problems.len() >= 4, "{problems:#?}");
}
