//! FMI 3.0 output: the modelDescription.xml of the model a (FMI 2.0) [`ModelDescription`]
//! describes, so that one declaration gives the FMU in both versions with the same variables.
//!
//! [`to_fmi3_xml`] writes every variable with its name, value reference, description,
//! causality, variability, initial, start and unit attributes unchanged, and translates what
//! FMI 3.0 (standard 3.0.1, section 2.4, schema `fmi3ModelDescription.xsd`) spells or means
//! differently:
//!
//! | FMI 2.0 | FMI 3.0 |
//! |---------|---------|
//! | `guid` | `instantiationToken` (the argument) |
//! | `numberOfEventIndicators` | no attribute: event indicators are variables listed as `<EventIndicator>`; none are written |
//! | `<ScalarVariable><Real>` / `<Integer>` / `<Boolean>` / `<String>` | `<Float64>` / `<Int32>` / `<Boolean>` / `<String>` (its start as a `<Start value>` child) |
//! | `<SimpleType><Real>` / `<Integer>` / `<Boolean>` / `<String>` | `<Float64Type>` / `<Int32Type>` / `<BooleanType>` / `<StringType>` |
//! | `derivative`: 1-based index of the state | `derivative`: value reference of the state |
//! | `<Outputs>` / `<Derivatives>` / `<InitialUnknowns>` of `<Unknown index>` | `<Output>` / `<ContinuousStateDerivative>` / `<InitialUnknown>` `valueReference` |
//! | `dependencies`: indices | `dependencies`: value references (absent stays absent, empty stays empty) |
//! | `dependenciesKind` | the same five values with the same meaning |
//! | `canGetAndSetFMUstate`, `canSerializeFMUstate` | `canGetAndSetFMUState`, `canSerializeFMUState` |
//! | `providesDirectionalDerivative` | `providesDirectionalDerivatives` |
//! | `completedIntegratorStepNotNeeded` | `needsCompletedIntegratorStep`, negated |
//! | `canNotUseMemoryManagementFunctions`, `canInterpolateInputs`, `canRunAsynchronuously` | none (FMI 3.0 has no memory callbacks, no input derivatives, no asynchronous `doStep`) |
//!
//! Units and nominal values live on the declared types: a Real variable whose `unit` and
//! `displayUnit` are those of its `declaredType` (every variable of this project's descriptions)
//! is written without them, since FMI 3.0 takes them from the type; a variable with a `nominal`
//! gets a type of its own for it, the declared type with that nominal, named
//! `"<type>, nominal <value>"`. The meaning is the same, and importers whose FMI 3.0 parsers know
//! only the type attributes (fmi-sim 0.7 refuses `unit`, `displayUnit` and `nominal` on a
//! `<Float64>`) read the description.
//!
//! The capability flags FMI 3.0 adds (adjoint derivatives, per-element dependencies,
//! `fmi3EvaluateDiscreteStates`, intermediate update, early return, event mode in
//! Co-Simulation) are written `false`: the FMI 2.0 description promises none of them.
//!
//! Where FMI 3.0 and FMI 2.0 have the same rule (the legal causality/variability/initial
//! combinations, the defaults of `initial`, the required start values, the contents of the
//! ModelStructure lists, the dependency kinds allowed in InitialUnknowns) a description that
//! passes [`ModelDescription::validate`] translates into a valid FMI 3.0 one. [`validate`]
//! reports the rules FMI 3.0 adds.
//!
//! Parameters are knowns of Output and ContinuousStateDerivative dependencies in FMI 3.0 but
//! not in FMI 2.0, so the translated lists name no parameter, as in the FMI 2.0 description
//! (the Reference FMUs translate their dependencies the same way).

use std::collections::HashMap;

use crate::write::{self, Mode, Out};
use crate::{
    Causality, CoSimulation, Error, ModelDescription, ModelExchange, ModelStructure,
    ScalarVariable, SimpleType, SimpleTypeKind, Unknown, VariableKind,
};

/// Writes the FMI 3.0 modelDescription.xml (UTF-8, `fmiVersion="3.0"`) of the model `md`
/// describes, with `instantiation_token` as `instantiationToken` (the FMU's
/// `fmi3Instantiate` compares it; the FMI 2.0 [`ModelDescription::guid`] is a good value).
/// See the [module documentation](self) for what is translated and how.
///
/// # Errors
///
/// [`Error::Fmi3Translation`] when two variables share a value reference (FMI 3.0 refers to
/// variables by value reference, so they must be unique across all types) or a `derivative`
/// or ModelStructure index names no variable; [`Error::NonFiniteNumber`] and
/// [`Error::InvalidCharacter`] as for [`ModelDescription::to_xml`].
pub fn to_fmi3_xml(md: &ModelDescription, instantiation_token: &str) -> Result<String, Error> {
    to_fmi3_xml_with_event_indicators(md, instantiation_token, &[])
}

/// [`to_fmi3_xml`] for a model with event indicators: `event_indicators` are the 1-based
/// ModelVariables indices of the variables that are the event indicators, in order (FMI 3.0
/// lists them in `ModelStructure/EventIndicator`; FMI 2.0 has only their number,
/// `numberOfEventIndicators`, which FMI 3.0 does not have).
pub fn to_fmi3_xml_with_event_indicators(
    md: &ModelDescription,
    instantiation_token: &str,
    event_indicators: &[u32],
) -> Result<String, Error> {
    let refs = ValueReferences::new(md)?;
    let types = Types::new(md);
    let mut out = Out::document(Mode::Document)?;
    write_root(
        &mut out,
        md,
        instantiation_token,
        &refs,
        &types,
        event_indicators,
    )?;
    out.finish()
}

/// The declared types of the FMI 3.0 description: those of the FMI 2.0 one, and one per
/// (declared type, nominal) that a variable uses (see the module documentation).
struct Types<'a> {
    md: &'a ModelDescription,
    /// (base type, nominal, name of the type with that nominal).
    with_nominal: Vec<(&'a SimpleType, f64, String)>,
}

impl<'a> Types<'a> {
    fn new(md: &'a ModelDescription) -> Self {
        let mut with_nominal: Vec<(&SimpleType, f64, String)> = Vec::new();
        for v in &md.model_variables {
            if let VariableKind::Real {
                declared_type: Some(t),
                nominal: Some(x),
                ..
            } = &v.kind
            {
                let Some(base) = md.simple_type(t) else {
                    continue;
                };
                if !with_nominal
                    .iter()
                    .any(|(b, y, _)| b.name == base.name && y.to_bits() == x.to_bits())
                {
                    with_nominal.push((base, *x, format!("{}, nominal {x}", base.name)));
                }
            }
        }
        Types { md, with_nominal }
    }

    /// The type a Real variable is written with, and whether its unit, display unit and nominal
    /// come from it (so that the variable omits them).
    fn of_real(
        &self,
        declared: Option<&str>,
        unit: Option<&str>,
        display: Option<&str>,
        nominal: Option<f64>,
    ) -> (Option<String>, bool, bool) {
        let Some(t) = declared else {
            return (None, false, false);
        };
        let Some(base) = self.md.simple_type(t) else {
            return (Some(t.to_string()), false, false);
        };
        let units_from_type = match &base.kind {
            SimpleTypeKind::Real {
                unit: tu,
                display_unit: td,
                ..
            } => tu.as_deref() == unit && (display.is_none() || td.as_deref() == display),
            _ => false,
        };
        let derived = nominal.and_then(|x| {
            self.with_nominal
                .iter()
                .find(|(b, y, _)| b.name == base.name && y.to_bits() == x.to_bits())
        });
        match derived {
            Some((_, _, name)) if units_from_type => (Some(name.clone()), true, true),
            _ => (Some(t.to_string()), units_from_type, false),
        }
    }
}

/// The rules of FMI 3.0 that a description valid under FMI 2.0 ([`ModelDescription::validate`])
/// can still break in its translation by [`to_fmi3_xml`]: one message per problem, empty if
/// there is none.
///
/// * exactly one variable must have causality `independent` (FMI 2.0 allows none);
/// * value references must be unique across all variables (FMI 2.0: per base type);
/// * a Model Exchange FMU must list its event indicators in `ModelStructure/EventIndicator`,
///   which references event-indicator variables; the FMI 2.0 description has only their
///   number, so a non-zero `numberOfEventIndicators` needs that many `event_indicators`
///   (1-based ModelVariables indices, as for [`to_fmi3_xml_with_event_indicators`]).
pub fn validate(md: &ModelDescription, event_indicators: &[u32]) -> Vec<String> {
    let mut problems = Vec::new();
    let independent: Vec<&str> = md
        .model_variables
        .iter()
        .filter(|v| v.causality == Causality::Independent)
        .map(|v| v.name.as_str())
        .collect();
    if independent.len() != 1 {
        problems.push(format!(
            "FMI 3.0 requires exactly one variable with causality=\"independent\", found {} {independent:?}",
            independent.len()
        ));
    }
    for (index, other) in shared_value_references(md) {
        problems.push(duplicate_message(md, index, other));
    }
    if md.model_exchange.is_some()
        && md.number_of_event_indicators as usize != event_indicators.len()
    {
        problems.push(format!(
            "numberOfEventIndicators=\"{}\" has no FMI 3.0 counterpart: a Model Exchange FMU lists its event indicators as variables in ModelStructure/EventIndicator, and the description has no event-indicator variables, so the FMI 3.0 description declares none",
            md.number_of_event_indicators
        ));
    }
    problems
}

fn describe(md: &ModelDescription, index: u32) -> String {
    match md.variable(index) {
        Some(v) => format!("variable {:?} (index {index})", v.name),
        None => format!("index {index}"),
    }
}

/// `(index, first index)` for each variable whose value reference an earlier variable has.
fn shared_value_references(md: &ModelDescription) -> Vec<(u32, u32)> {
    let mut first: HashMap<u32, u32> = HashMap::new();
    let mut shared = Vec::new();
    for (index, variable) in (1u32..).zip(&md.model_variables) {
        match first.get(&variable.value_reference) {
            Some(&other) => shared.push((index, other)),
            None => {
                first.insert(variable.value_reference, index);
            }
        }
    }
    shared
}

fn duplicate_message(md: &ModelDescription, index: u32, other: u32) -> String {
    format!(
        "{} has value reference {}, already used by {}; FMI 3.0 value references must be unique across all variables",
        describe(md, index),
        md.model_variables[index as usize - 1].value_reference,
        describe(md, other)
    )
}

/// The value reference of each variable by 1-based index, checked unique.
struct ValueReferences<'a> {
    md: &'a ModelDescription,
}

impl<'a> ValueReferences<'a> {
    fn new(md: &'a ModelDescription) -> Result<Self, Error> {
        if let Some((index, other)) = shared_value_references(md).first() {
            return Err(Error::Fmi3Translation {
                message: duplicate_message(md, *index, *other),
            });
        }
        Ok(ValueReferences { md })
    }

    /// The value reference of the variable at `index`; `what` says where the index comes
    /// from, for the error.
    fn of(&self, index: u32, what: impl FnOnce() -> String) -> Result<u32, Error> {
        match self.md.variable(index) {
            Some(v) => Ok(v.value_reference),
            None => Err(Error::Fmi3Translation {
                message: format!(
                    "{}: index {index} names no variable (there are {})",
                    what(),
                    self.md.model_variables.len()
                ),
            }),
        }
    }
}

fn write_root(
    out: &mut Out,
    md: &ModelDescription,
    instantiation_token: &str,
    refs: &ValueReferences<'_>,
    types: &Types<'_>,
    event_indicators: &[u32],
) -> Result<(), Error> {
    let mut a = out.attrs("fmiModelDescription", String::new());
    a.str("fmiVersion", "3.0")?;
    a.str("modelName", &md.model_name)?;
    a.str("instantiationToken", instantiation_token)?;
    a.opt_str("description", md.description.as_deref())?;
    a.opt_str("author", md.author.as_deref())?;
    a.opt_str("version", md.version.as_deref())?;
    a.opt_str("copyright", md.copyright.as_deref())?;
    a.opt_str("license", md.license.as_deref())?;
    a.opt_str("generationTool", md.generation_tool.as_deref())?;
    a.opt_str(
        "generationDateAndTime",
        md.generation_date_and_time.as_deref(),
    )?;
    a.display("variableNamingConvention", md.variable_naming_convention);
    out.start(&a)?;

    // The schema's sequence: ModelExchange, CoSimulation, (ScheduledExecution),
    // UnitDefinitions, TypeDefinitions, LogCategories, DefaultExperiment, ModelVariables,
    // ModelStructure.
    if let Some(me) = &md.model_exchange {
        write_model_exchange(out, me)?;
    }
    if let Some(cs) = &md.co_simulation {
        write_co_simulation(out, cs)?;
    }
    write::write_unit_definitions(out, &md.unit_definitions)?;
    if !md.type_definitions.is_empty() {
        out.start_plain("TypeDefinitions")?;
        for simple_type in &md.type_definitions {
            write_type_definition(out, simple_type, None)?;
        }
        for (base, nominal, name) in &types.with_nominal {
            write_type_definition(out, base, Some((name, *nominal)))?;
        }
        out.end("TypeDefinitions")?;
    }
    write::write_log_categories(out, &md.log_categories)?;
    if let Some(experiment) = &md.default_experiment {
        write::write_default_experiment(out, experiment)?;
    }
    // The schema requires at least one variable; an empty list is written as it is (and
    // reported by `validate`: the independent variable is missing).
    if md.model_variables.is_empty() {
        out.empty_plain("ModelVariables")?;
    } else {
        out.start_plain("ModelVariables")?;
        for (index, variable) in (1u32..).zip(&md.model_variables) {
            write_variable(out, index, variable, refs, types)?;
        }
        out.end("ModelVariables")?;
    }
    write_model_structure(out, &md.model_structure, refs, event_indicators)?;
    out.end("fmiModelDescription")
}

/// The capability flags common to the interface types (`fmi3InterfaceType`).
fn write_interface_flags(
    a: &mut write::Attrs,
    needs_execution_tool: bool,
    can_be_instantiated_only_once_per_process: bool,
    can_get_and_set_fmu_state: bool,
    can_serialize_fmu_state: bool,
    provides_directional_derivatives: bool,
) {
    a.bool("needsExecutionTool", needs_execution_tool);
    a.bool(
        "canBeInstantiatedOnlyOncePerProcess",
        can_be_instantiated_only_once_per_process,
    );
    a.bool("canGetAndSetFMUState", can_get_and_set_fmu_state);
    a.bool("canSerializeFMUState", can_serialize_fmu_state);
    a.bool(
        "providesDirectionalDerivatives",
        provides_directional_derivatives,
    );
    a.bool("providesAdjointDerivatives", false);
    a.bool("providesPerElementDependencies", false);
}

fn write_model_exchange(out: &mut Out, me: &ModelExchange) -> Result<(), Error> {
    let mut a = out.attrs("ModelExchange", String::new());
    a.str("modelIdentifier", &me.model_identifier)?;
    write_interface_flags(
        &mut a,
        me.needs_execution_tool,
        me.can_be_instantiated_only_once_per_process,
        me.can_get_and_set_fmu_state,
        me.can_serialize_fmu_state,
        me.provides_directional_derivative,
    );
    a.bool(
        "needsCompletedIntegratorStep",
        !me.completed_integrator_step_not_needed,
    );
    a.bool("providesEvaluateDiscreteStates", false);
    out.empty(&a)
}

fn write_co_simulation(out: &mut Out, cs: &CoSimulation) -> Result<(), Error> {
    let mut a = out.attrs("CoSimulation", String::new());
    a.str("modelIdentifier", &cs.model_identifier)?;
    write_interface_flags(
        &mut a,
        cs.needs_execution_tool,
        cs.can_be_instantiated_only_once_per_process,
        cs.can_get_and_set_fmu_state,
        cs.can_serialize_fmu_state,
        cs.provides_directional_derivative,
    );
    a.bool(
        "canHandleVariableCommunicationStepSize",
        cs.can_handle_variable_communication_step_size,
    );
    a.display("maxOutputDerivativeOrder", cs.max_output_derivative_order);
    a.bool("providesIntermediateUpdate", false);
    a.bool("mightReturnEarlyFromDoStep", false);
    a.bool("canReturnEarlyAfterIntermediateUpdate", false);
    a.bool("hasEventMode", false);
    a.bool("providesEvaluateDiscreteStates", false);
    out.empty(&a)
}

/// Writes `simple_type`, or with `with_nominal` = (name, nominal) a copy of it under that name
/// with that nominal value.
fn write_type_definition(
    out: &mut Out,
    simple_type: &SimpleType,
    with_nominal: Option<(&str, f64)>,
) -> Result<(), Error> {
    let context = format!("type definition {:?}", simple_type.name);
    let element = match simple_type.kind {
        SimpleTypeKind::Real { .. } => "Float64Type",
        SimpleTypeKind::Integer { .. } => "Int32Type",
        SimpleTypeKind::Boolean => "BooleanType",
        SimpleTypeKind::String => "StringType",
    };
    let mut a = out.attrs(element, context);
    a.str("name", with_nominal.map_or(&simple_type.name, |(n, _)| n))?;
    a.opt_str("description", simple_type.description.as_deref())?;
    match &simple_type.kind {
        SimpleTypeKind::Real {
            quantity,
            unit,
            display_unit,
            min,
            max,
        } => {
            a.opt_str("quantity", quantity.as_deref())?;
            a.opt_str("unit", unit.as_deref())?;
            a.opt_str("displayUnit", display_unit.as_deref())?;
            a.opt_f64("min", *min)?;
            a.opt_f64("max", *max)?;
            a.opt_f64("nominal", with_nominal.map(|(_, x)| x))?;
        }
        SimpleTypeKind::Integer { quantity, min, max } => {
            a.opt_str("quantity", quantity.as_deref())?;
            a.opt_display("min", *min);
            a.opt_display("max", *max);
        }
        SimpleTypeKind::Boolean | SimpleTypeKind::String => {}
    }
    out.empty(&a)
}

fn write_variable(
    out: &mut Out,
    index: u32,
    variable: &ScalarVariable,
    refs: &ValueReferences<'_>,
    types: &Types<'_>,
) -> Result<(), Error> {
    let element = match variable.kind {
        VariableKind::Real { .. } => "Float64",
        VariableKind::Integer { .. } => "Int32",
        VariableKind::Boolean { .. } => "Boolean",
        VariableKind::String { .. } => "String",
    };
    let context = format!("variable {:?}", variable.name);
    let mut a = out.attrs(element, context);
    // Attributes in the order of the schema's type hierarchy.
    a.str("name", &variable.name)?;
    a.display("valueReference", variable.value_reference);
    a.opt_str("description", variable.description.as_deref())?;
    a.display("causality", variable.causality);
    a.display("variability", variable.variability);
    if let Some(b) = variable.can_handle_multiple_set_per_time_instant {
        a.bool("canHandleMultipleSetPerTimeInstant", b);
    }
    let (declared, units_from_type, nominal_from_type) = match &variable.kind {
        VariableKind::Real {
            declared_type,
            unit,
            display_unit,
            nominal,
            ..
        } => types.of_real(
            declared_type.as_deref(),
            unit.as_deref(),
            display_unit.as_deref(),
            *nominal,
        ),
        other => (other.declared_type().map(str::to_string), false, false),
    };
    a.opt_str("declaredType", declared.as_deref())?;
    a.opt_display("initial", variable.initial);
    match &variable.kind {
        VariableKind::Real {
            declared_type: _,
            quantity,
            unit,
            display_unit,
            relative_quantity,
            min,
            max,
            nominal,
            start,
            derivative,
            reinit,
        } => {
            a.opt_str("quantity", quantity.as_deref())?;
            if !units_from_type {
                a.opt_str("unit", unit.as_deref())?;
                a.opt_str("displayUnit", display_unit.as_deref())?;
            }
            if *relative_quantity {
                a.bool("relativeQuantity", true);
            }
            a.opt_f64("min", *min)?;
            a.opt_f64("max", *max)?;
            if !nominal_from_type {
                a.opt_f64("nominal", *nominal)?;
            }
            a.opt_f64("start", *start)?;
            if let Some(state) = *derivative {
                let vr = refs.of(state, || {
                    format!("{}: derivative", describe(refs.md, index))
                })?;
                a.display("derivative", vr);
            }
            if *reinit {
                a.bool("reinit", true);
            }
            out.empty(&a)
        }
        VariableKind::Integer {
            declared_type: _,
            min,
            max,
            start,
        } => {
            a.opt_display("min", *min);
            a.opt_display("max", *max);
            a.opt_display("start", *start);
            out.empty(&a)
        }
        VariableKind::Boolean {
            declared_type: _,
            start,
        } => {
            if let Some(b) = start {
                a.bool("start", *b);
            }
            out.empty(&a)
        }
        VariableKind::String {
            declared_type: _,
            start,
        } => match start {
            None => out.empty(&a),
            Some(text) => {
                out.start(&a)?;
                let mut s = out.attrs("Start", format!("variable {:?}", variable.name));
                s.str("value", text)?;
                out.empty(&s)?;
                out.end("String")
            }
        },
    }
}

fn write_model_structure(
    out: &mut Out,
    structure: &ModelStructure,
    refs: &ValueReferences<'_>,
    event_indicators: &[u32],
) -> Result<(), Error> {
    let lists = [
        ("Outputs", "Output", &structure.outputs),
        (
            "Derivatives",
            "ContinuousStateDerivative",
            &structure.derivatives,
        ),
        (
            "InitialUnknowns",
            "InitialUnknown",
            &structure.initial_unknowns,
        ),
    ];
    if lists.iter().all(|(_, _, list)| list.is_empty()) && event_indicators.is_empty() {
        return out.empty_plain("ModelStructure");
    }
    out.start_plain("ModelStructure")?;
    for (fmi2_list, element, list) in lists {
        for unknown in list {
            write_unknown(out, fmi2_list, element, unknown, refs)?;
        }
    }
    // After InitialUnknown in the schema's sequence; each depends on every known.
    for &index in event_indicators {
        let mut a = out.attrs("EventIndicator", "ModelStructure/EventIndicator".into());
        a.display(
            "valueReference",
            refs.of(index, || format!("event indicator index {index}"))?,
        );
        out.empty(&a)?;
    }
    out.end("ModelStructure")
}

fn write_unknown(
    out: &mut Out,
    fmi2_list: &str,
    element: &'static str,
    unknown: &Unknown,
    refs: &ValueReferences<'_>,
) -> Result<(), Error> {
    let where_ = || format!("ModelStructure/{fmi2_list} Unknown index {}", unknown.index);
    let mut a = out.attrs(element, format!("ModelStructure/{element}"));
    a.display("valueReference", refs.of(unknown.index, where_)?);
    if let Some(dependencies) = &unknown.dependencies {
        // Both attributes from the one list, single spaces, as in FMI 2.0.
        let vrs = dependencies
            .iter()
            .map(|d| refs.of(d.index, || format!("{} dependency", where_())))
            .map(|vr| vr.map(|vr| vr.to_string()))
            .collect::<Result<Vec<_>, _>>()?;
        let kinds: Vec<&str> = dependencies.iter().map(|d| d.kind.as_str()).collect();
        a.display("dependencies", vrs.join(" "));
        a.display("dependenciesKind", kinds.join(" "));
    }
    out.empty(&a)
}
