//! FMI 3.0 output: the structure of the XML [`fmi3::to_fmi3_xml`] writes, read back with
//! quick-xml, and the translation of indices into value references.
//!
//! Schema validation is not run here (it needs an external validator); the tests check the
//! element order and the attribute names against the FMI 3.0 schema instead.

mod common;

use common::*;
use model_description::fmi3::{self, to_fmi3_xml};
use model_description::*;
use quick_xml::events::{BytesStart, Event};
use quick_xml::{Reader, XmlVersion};

const TOKEN: &str = "{8c4e810f-3df3-4a00-8276-176fa3c9f000}";

/// A description using every construct the FMI 3.0 writer translates: both interfaces,
/// units with display units, type definitions of the four kinds, two states with their
/// derivatives, an input, parameters (fixed, tunable, calculated), Integer, Boolean and
/// String variables, log categories and a default experiment.
///
/// The value references are neither `index - 1` nor ascending, so that an index written
/// where a value reference belongs is visible.
///
/// | index | vr   | name       | causality           | variability | initial      |
/// |-------|------|------------|---------------------|-------------|--------------|
/// | 1     | 1000 | time       | independent         | continuous  |              |
/// | 2     | 7    | phi        | output              | continuous  | exact        |
/// | 3     | 13   | der(phi)   | local               | continuous  | (calculated) |
/// | 4     | 12   | omega      | output              | continuous  | exact        |
/// | 5     | 15   | der(omega) | local               | continuous  | (calculated) |
/// | 6     | 40   | tau        | input               | continuous  |              |
/// | 7     | 21   | m          | parameter           | fixed       | (exact)      |
/// | 8     | 22   | d          | parameter           | tunable     | exact        |
/// | 9     | 30   | J          | calculatedParameter | fixed       | (calculated) |
/// | 10    | 2    | mode       | input               | discrete    |              |
/// | 11    | 9    | steps      | output              | discrete    | exact        |
/// | 12    | 8    | enabled    | parameter           | fixed       | (exact)      |
/// | 13    | 11   | contact    | output              | discrete    | (calculated) |
/// | 14    | 6    | label      | parameter           | fixed       | (exact)      |
/// | 15    | 4    | energy     | output              | continuous  | (calculated) |
fn dual() -> ModelDescription {
    use Causality::*;
    use DependencyKind as K;
    use Variability::*;

    let unit = |name: &str, base: BaseUnit, display: &[(&str, f64)]| Unit {
        name: name.to_owned(),
        base_unit: Some(base),
        display_units: display
            .iter()
            .map(|&(name, factor)| DisplayUnit {
                name: name.to_owned(),
                factor,
                offset: 0.0,
            })
            .collect(),
    };
    let base = |kg, m, s, rad| BaseUnit {
        kg,
        m,
        s,
        rad,
        ..BaseUnit::default()
    };
    let derivative_of = |state: u32, unit: &str| {
        R {
            unit: Some(unit.to_owned()),
            derivative: Some(state),
            ..R::default()
        }
        .kind()
    };
    let deps = |list: &[(u32, DependencyKind)]| {
        Some(
            list.iter()
                .map(|&(index, kind)| Dependency { index, kind })
                .collect::<Vec<_>>(),
        )
    };

    let mut d = var(
        "d",
        22,
        Parameter,
        Tunable,
        Some(Initial::Exact),
        real(None, Some(0.1)),
    );
    d.description = Some("Damping <viscous> & \"linear\"".to_owned());
    let mut tau = var(
        "tau",
        40,
        Input,
        Continuous,
        None,
        real(Some("N.m"), Some(0.0)),
    );
    tau.can_handle_multiple_set_per_time_instant = Some(false);

    let mut md = ModelDescription {
        model_name: "Dual".to_owned(),
        description: Some("A pendulum described for FMI 2.0 and 3.0".to_owned()),
        author: Some("exo-fmu contributors".to_owned()),
        version: Some("0.1.0".to_owned()),
        copyright: Some("© 2024".to_owned()),
        license: Some("MIT OR Apache-2.0".to_owned()),
        generation_tool: Some("fmu-export 0.1.0".to_owned()),
        generation_date_and_time: Some("2024-05-01T12:00:00Z".to_owned()),
        variable_naming_convention: VariableNamingConvention::Structured,
        number_of_event_indicators: 0,
        model_exchange: Some(model_exchange("Dual")),
        co_simulation: Some(CoSimulation {
            can_interpolate_inputs: true,
            max_output_derivative_order: 1,
            can_run_asynchronuously: true,
            provides_directional_derivative: true,
            ..co_simulation("Dual")
        }),
        unit_definitions: vec![
            unit("s", base(0, 0, 1, 0), &[]),
            unit("rad", base(0, 0, 0, 1), &[("deg", DEG_PER_RAD)]),
            unit("rad/s", base(0, 0, -1, 1), &[]),
            unit("rad/s2", base(0, 0, -2, 1), &[]),
            unit("N.m", base(1, 2, -2, 0), &[]),
            unit("kg", base(1, 0, 0, 0), &[("g", 1000.0)]),
            unit("kg.m2", base(1, 2, 0, 0), &[]),
            unit("J", base(1, 2, -2, 0), &[("kJ", 0.001)]),
        ],
        type_definitions: vec![
            SimpleType {
                name: "Angle".to_owned(),
                description: Some("Joint angle".to_owned()),
                kind: SimpleTypeKind::Real {
                    quantity: Some("Angle".to_owned()),
                    unit: Some("rad".to_owned()),
                    display_unit: Some("deg".to_owned()),
                    min: Some(-std::f64::consts::PI),
                    max: Some(std::f64::consts::PI),
                },
            },
            SimpleType {
                name: "Mode".to_owned(),
                description: None,
                kind: SimpleTypeKind::Integer {
                    quantity: Some("Mode".to_owned()),
                    min: Some(0),
                    max: Some(2),
                },
            },
            SimpleType {
                name: "Switch".to_owned(),
                description: None,
                kind: SimpleTypeKind::Boolean,
            },
            SimpleType {
                name: "Label".to_owned(),
                description: None,
                kind: SimpleTypeKind::String,
            },
        ],
        log_categories: vec![
            LogCategory {
                name: "logEvents".to_owned(),
                description: Some("Events".to_owned()),
            },
            LogCategory {
                name: "logStatusError".to_owned(),
                description: None,
            },
        ],
        default_experiment: Some(DefaultExperiment {
            start_time: Some(0.0),
            stop_time: Some(10.0),
            tolerance: Some(1e-6),
            step_size: Some(1e-3),
        }),
        model_variables: vec![
            var(
                "time",
                1000,
                Independent,
                Continuous,
                None,
                real(Some("s"), None),
            ),
            var(
                "phi",
                7,
                Output,
                Continuous,
                Some(Initial::Exact),
                R {
                    declared_type: Some("Angle".to_owned()),
                    start: Some(0.5),
                    ..R::default()
                }
                .kind(),
            ),
            var(
                "der(phi)",
                13,
                Local,
                Continuous,
                None,
                derivative_of(2, "rad/s"),
            ),
            var(
                "omega",
                12,
                Output,
                Continuous,
                Some(Initial::Exact),
                R {
                    unit: Some("rad/s".to_owned()),
                    nominal: Some(10.0),
                    start: Some(0.0),
                    reinit: true,
                    ..R::default()
                }
                .kind(),
            ),
            var(
                "der(omega)",
                15,
                Local,
                Continuous,
                None,
                derivative_of(4, "rad/s2"),
            ),
            tau,
            var(
                "m",
                21,
                Parameter,
                Fixed,
                None,
                R {
                    unit: Some("kg".to_owned()),
                    display_unit: Some("g".to_owned()),
                    min: Some(0.0),
                    start: Some(1.5),
                    ..R::default()
                }
                .kind(),
            ),
            d,
            var(
                "J",
                30,
                CalculatedParameter,
                Fixed,
                None,
                real(Some("kg.m2"), None),
            ),
            var(
                "mode",
                2,
                Input,
                Discrete,
                None,
                VariableKind::Integer {
                    declared_type: Some("Mode".to_owned()),
                    min: None,
                    max: None,
                    start: Some(1),
                },
            ),
            var(
                "steps",
                9,
                Output,
                Discrete,
                Some(Initial::Exact),
                VariableKind::Integer {
                    declared_type: None,
                    min: Some(0),
                    max: None,
                    start: Some(0),
                },
            ),
            var(
                "enabled",
                8,
                Parameter,
                Fixed,
                None,
                VariableKind::Boolean {
                    declared_type: Some("Switch".to_owned()),
                    start: Some(true),
                },
            ),
            var(
                "contact",
                11,
                Output,
                Discrete,
                None,
                VariableKind::Boolean {
                    declared_type: None,
                    start: None,
                },
            ),
            var(
                "label",
                6,
                Parameter,
                Fixed,
                None,
                VariableKind::String {
                    declared_type: Some("Label".to_owned()),
                    start: Some("pendulum <1> & \"co\"".to_owned()),
                },
            ),
            var(
                "energy",
                4,
                Output,
                Continuous,
                None,
                R {
                    unit: Some("J".to_owned()),
                    display_unit: Some("kJ".to_owned()),
                    ..R::default()
                }
                .kind(),
            ),
        ],
        model_structure: ModelStructure {
            outputs: vec![
                Unknown {
                    index: 2,
                    dependencies: deps(&[(2, K::Constant)]),
                },
                Unknown::dependent_on(4, [4]),
                Unknown::new(11),
                Unknown {
                    index: 13,
                    dependencies: Some(vec![]),
                },
                Unknown::dependent_on(15, [2, 4]),
            ],
            derivatives: vec![
                Unknown {
                    index: 3,
                    dependencies: deps(&[(4, K::Constant)]),
                },
                Unknown {
                    index: 5,
                    dependencies: deps(&[
                        (2, K::Dependent),
                        (4, K::Dependent),
                        (6, K::Fixed),
                        (10, K::Discrete),
                    ]),
                },
            ],
            initial_unknowns: vec![
                Unknown {
                    index: 3,
                    dependencies: deps(&[(4, K::Constant)]),
                },
                Unknown::dependent_on(5, [2, 4, 6, 7, 8, 10]),
                Unknown::dependent_on(9, [7]),
                Unknown {
                    index: 13,
                    dependencies: Some(vec![]),
                },
                Unknown::new(15),
            ],
        },
        ..ModelDescription::default()
    };
    md.set_content_guid();
    md
}

/// An element read back: name, attributes (unescaped) in document order, children.
#[derive(Debug)]
struct El {
    name: String,
    attrs: Vec<(String, String)>,
    children: Vec<El>,
}

impl El {
    fn attr(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    fn get(&self, key: &str) -> &str {
        self.attr(key)
            .unwrap_or_else(|| panic!("<{}> has no attribute {key}: {self:?}", self.name))
    }

    fn child(&self, name: &str) -> &El {
        let mut found = self.children.iter().filter(|c| c.name == name);
        let child = found
            .next()
            .unwrap_or_else(|| panic!("<{}> has no <{name}>", self.name));
        assert!(found.next().is_none(), "<{}> has two <{name}>", self.name);
        child
    }

    fn children_named<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a El> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }

    fn names(&self) -> Vec<&str> {
        self.children.iter().map(|c| c.name.as_str()).collect()
    }
}

/// Reads a well-formed document into a tree; panics on malformed XML.
fn read(xml: &str) -> El {
    fn el(start: &BytesStart<'_>) -> El {
        El {
            name: start.name().0.to_owned(),
            attrs: start
                .attributes()
                .map(|a| {
                    let a = a.expect("well-formed attribute");
                    let value = a
                        .normalized_value(XmlVersion::Implicit1_0)
                        .expect("valid attribute value");
                    (a.key.0.to_owned(), value.into_owned())
                })
                .collect(),
            children: Vec::new(),
        }
    }
    let mut reader = Reader::from_str(xml);
    reader.config_mut().check_end_names = true;
    let mut stack: Vec<El> = Vec::new();
    let mut root = None;
    loop {
        match reader.read_event().expect("well-formed XML") {
            Event::Start(start) => stack.push(el(&start)),
            Event::Empty(start) => match stack.last_mut() {
                Some(parent) => parent.children.push(el(&start)),
                None => root = Some(el(&start)),
            },
            Event::End(_) => {
                let done = stack.pop().expect("end tag with a start tag");
                match stack.last_mut() {
                    Some(parent) => parent.children.push(done),
                    None => {
                        assert!(root.is_none(), "a second root element");
                        root = Some(done);
                    }
                }
            }
            Event::Text(text) => assert!(
                text.xml10_content().trim().is_empty(),
                "text content where FMI has none"
            ),
            Event::Eof => break,
            _ => {}
        }
    }
    assert!(stack.is_empty(), "unclosed elements");
    root.expect("a root element")
}

fn written(md: &ModelDescription) -> (String, El) {
    let xml = to_fmi3_xml(md, TOKEN).unwrap();
    let root = read(&xml);
    (xml, root)
}

fn variable<'a>(root: &'a El, name: &str) -> &'a El {
    root.child("ModelVariables")
        .children
        .iter()
        .find(|v| v.attr("name") == Some(name))
        .unwrap_or_else(|| panic!("no variable {name:?}"))
}

#[test]
fn fixture_is_valid_fmi2_and_translatable() {
    let md = dual();
    assert_eq!(md.validate(), Vec::<String>::new());
    assert_eq!(fmi3::validate(&md, &[]), Vec::<String>::new());
    assert_eq!(md.required_initial_unknowns(), vec![3, 5, 9, 13, 15]);
    // The test of indices against value references needs them to differ.
    for (index, v) in (1u32..).zip(&md.model_variables) {
        assert_ne!(v.value_reference, index - 1, "{}", v.name);
        assert_ne!(v.value_reference, index, "{}", v.name);
    }
}

#[test]
fn well_formed_with_fmi3_root() {
    let md = dual();
    let (xml, root) = written(&md);
    assert!(xml.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"));
    assert!(xml.ends_with("</fmiModelDescription>\n"));
    assert_eq!(root.name, "fmiModelDescription");
    let names: Vec<&str> = root.attrs.iter().map(|(k, _)| k.as_str()).collect();
    assert_eq!(
        names,
        [
            "fmiVersion",
            "modelName",
            "instantiationToken",
            "description",
            "author",
            "version",
            "copyright",
            "license",
            "generationTool",
            "generationDateAndTime",
            "variableNamingConvention",
        ]
    );
    assert_eq!(root.get("fmiVersion"), "3.0");
    assert_eq!(root.get("instantiationToken"), TOKEN);
    assert_eq!(root.get("modelName"), "Dual");
    assert_eq!(root.get("copyright"), "© 2024");
    assert_eq!(root.get("generationDateAndTime"), "2024-05-01T12:00:00Z");
    assert_eq!(root.get("variableNamingConvention"), "structured");
    // The schema's sequence.
    assert_eq!(
        root.names(),
        [
            "ModelExchange",
            "CoSimulation",
            "UnitDefinitions",
            "TypeDefinitions",
            "LogCategories",
            "DefaultExperiment",
            "ModelVariables",
            "ModelStructure",
        ]
    );
    // The FMI 2.0 output is unaffected.
    assert_eq!(
        ModelDescription::from_xml(&md.to_xml().unwrap()).unwrap(),
        md
    );
}

/// Every attribute written is one the FMI 3.0 schema declares for its element
/// (fmi3ModelDescription.xsd, fmi3InterfaceType.xsd, fmi3Unit.xsd, fmi3Type.xsd,
/// fmi3Variable.xsd, fmi3AttributeGroups.xsd, fmi3VariableDependency.xsd), so that no FMI 2.0
/// spelling is left over.
#[test]
fn attributes_are_those_of_the_fmi3_schema() {
    const INTERFACE: &[&str] = &[
        "modelIdentifier",
        "needsExecutionTool",
        "canBeInstantiatedOnlyOncePerProcess",
        "canGetAndSetFMUState",
        "canSerializeFMUState",
        "providesDirectionalDerivatives",
        "providesAdjointDerivatives",
        "providesPerElementDependencies",
    ];
    const VARIABLE: &[&str] = &[
        "name",
        "valueReference",
        "description",
        "causality",
        "variability",
        "canHandleMultipleSetPerTimeInstant",
        "clocks",
        "intermediateUpdate",
        "previous",
        "declaredType",
        "initial",
    ];
    const FLOAT: &[&str] = &[
        "quantity",
        "unit",
        "displayUnit",
        "relativeQuantity",
        "unbounded",
        "min",
        "max",
        "nominal",
        "start",
        "derivative",
        "reinit",
    ];
    const UNKNOWN: &[&str] = &["valueReference", "dependencies", "dependenciesKind"];
    fn allowed(path: &str, name: &str) -> Vec<&'static str> {
        let own: &[&str] = match (path, name) {
            ("", "ModelExchange") => &[
                "needsCompletedIntegratorStep",
                "providesEvaluateDiscreteStates",
            ],
            ("", "CoSimulation") => &[
                "canHandleVariableCommunicationStepSize",
                "fixedInternalStepSize",
                "maxOutputDerivativeOrder",
                "recommendedIntermediateInputSmoothness",
                "providesIntermediateUpdate",
                "mightReturnEarlyFromDoStep",
                "canReturnEarlyAfterIntermediateUpdate",
                "hasEventMode",
                "providesEvaluateDiscreteStates",
            ],
            ("UnitDefinitions", "Unit") => &["name"],
            ("Unit", "BaseUnit") => &[
                "kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset",
            ],
            ("Unit", "DisplayUnit") => &["name", "factor", "offset", "inverse"],
            ("TypeDefinitions", "Float64Type") => &[
                "name",
                "description",
                "quantity",
                "unit",
                "displayUnit",
                "relativeQuantity",
                "unbounded",
                "min",
                "max",
                "nominal",
            ],
            ("TypeDefinitions", "Int32Type") => &["name", "description", "quantity", "min", "max"],
            ("TypeDefinitions", "BooleanType" | "StringType") => &["name", "description"],
            ("LogCategories", "Category") => &["name", "description"],
            ("", "DefaultExperiment") => &["startTime", "stopTime", "tolerance", "stepSize"],
            ("ModelVariables", "Float64") => FLOAT,
            ("ModelVariables", "Int32") => &["quantity", "min", "max", "start"],
            ("ModelVariables", "Boolean") => &["start"],
            ("ModelVariables", "String") => &[],
            ("String", "Start") => &["value"],
            ("ModelStructure", "Output" | "ContinuousStateDerivative" | "InitialUnknown") => {
                UNKNOWN
            }
            (
                "",
                "UnitDefinitions" | "TypeDefinitions" | "LogCategories" | "ModelVariables"
                | "ModelStructure",
            ) => &[],
            _ => panic!("element <{name}> in <{path}> is not expected"),
        };
        let mut list = own.to_vec();
        match (path, name) {
            ("", "ModelExchange" | "CoSimulation") => list.extend(INTERFACE),
            ("ModelVariables", _) => list.extend(VARIABLE),
            _ => {}
        }
        list
    }
    fn check(parent: &str, el: &El) {
        let allowed = allowed(parent, &el.name);
        for (key, _) in &el.attrs {
            assert!(
                allowed.contains(&key.as_str()),
                "<{}> in <{parent}> has attribute {key}, which the FMI 3.0 schema does not declare",
                el.name
            );
        }
        for child in &el.children {
            check(&el.name, child);
        }
    }
    let (_, root) = written(&dual());
    for child in &root.children {
        check("", child);
    }
}

#[test]
fn interface_flags_are_translated() {
    let md = dual();
    let (_, root) = written(&md);
    let me = root.child("ModelExchange");
    let me2 = md.model_exchange.as_ref().unwrap();
    assert_eq!(me.get("modelIdentifier"), "Dual");
    assert_eq!(me.get("needsExecutionTool"), "false");
    assert_eq!(me.get("canBeInstantiatedOnlyOncePerProcess"), "false");
    assert_eq!(me.get("canGetAndSetFMUState"), "true");
    assert_eq!(me.get("canSerializeFMUState"), "false");
    assert_eq!(me.get("providesDirectionalDerivatives"), "true");
    assert_eq!(me.get("providesAdjointDerivatives"), "false");
    assert_eq!(me.get("providesPerElementDependencies"), "false");
    // completedIntegratorStepNotNeeded="true" means the step need not be completed.
    assert!(me2.completed_integrator_step_not_needed);
    assert_eq!(me.get("needsCompletedIntegratorStep"), "false");
    assert_eq!(me.get("providesEvaluateDiscreteStates"), "false");

    let cs = root.child("CoSimulation");
    assert_eq!(cs.get("modelIdentifier"), "Dual");
    assert_eq!(cs.get("canHandleVariableCommunicationStepSize"), "true");
    assert_eq!(cs.get("maxOutputDerivativeOrder"), "1");
    assert_eq!(cs.get("canGetAndSetFMUState"), "true");
    assert_eq!(cs.get("canSerializeFMUState"), "true");
    assert_eq!(cs.get("providesDirectionalDerivatives"), "true");
    for flag in [
        "providesIntermediateUpdate",
        "mightReturnEarlyFromDoStep",
        "canReturnEarlyAfterIntermediateUpdate",
        "hasEventMode",
        "providesEvaluateDiscreteStates",
    ] {
        assert_eq!(cs.get(flag), "false", "{flag}");
    }
    // No counterpart in FMI 3.0: dropped, although true in the FMI 2.0 description.
    assert!(cs.attr("canInterpolateInputs").is_none());
    assert!(cs.attr("canRunAsynchronuously").is_none());
    assert!(cs.attr("fixedInternalStepSize").is_none());

    // The other value of the negated flag.
    let mut md = md;
    md.model_exchange
        .as_mut()
        .unwrap()
        .completed_integrator_step_not_needed = false;
    let (_, root) = written(&md);
    assert_eq!(
        root.child("ModelExchange")
            .get("needsCompletedIntegratorStep"),
        "true"
    );
    // One interface only.
    md.model_exchange = None;
    let (_, root) = written(&md);
    assert_eq!(root.names()[0], "CoSimulation");
}

#[test]
fn units_types_categories_and_experiment() {
    let (_, root) = written(&dual());
    let units = root.child("UnitDefinitions");
    assert_eq!(units.children.len(), 8);
    let rad = &units.children[1];
    assert_eq!(rad.get("name"), "rad");
    assert_eq!(rad.names(), ["BaseUnit", "DisplayUnit"]);
    assert_eq!(
        rad.child("BaseUnit").attrs,
        [("rad".to_owned(), "1".to_owned())]
    );
    let deg = rad.child("DisplayUnit");
    assert_eq!(deg.get("name"), "deg");
    assert_eq!(deg.get("factor").parse::<f64>().unwrap(), DEG_PER_RAD);
    assert!(deg.attr("inverse").is_none());

    let types = root.child("TypeDefinitions");
    assert_eq!(
        types.names(),
        ["Float64Type", "Int32Type", "BooleanType", "StringType"]
    );
    let angle = &types.children[0];
    assert_eq!(angle.get("name"), "Angle");
    assert_eq!(angle.get("description"), "Joint angle");
    assert_eq!(angle.get("quantity"), "Angle");
    assert_eq!(angle.get("unit"), "rad");
    assert_eq!(angle.get("displayUnit"), "deg");
    assert_eq!(
        angle.get("max").parse::<f64>().unwrap(),
        std::f64::consts::PI
    );
    assert!(angle.children.is_empty());
    let mode = &types.children[1];
    assert_eq!(
        (mode.get("name"), mode.get("min"), mode.get("max")),
        ("Mode", "0", "2")
    );
    assert_eq!(
        types.children[2].attrs,
        [("name".to_owned(), "Switch".to_owned())]
    );
    assert_eq!(
        types.children[3].attrs,
        [("name".to_owned(), "Label".to_owned())]
    );

    let categories = root.child("LogCategories");
    assert_eq!(categories.children.len(), 2);
    assert_eq!(categories.children[0].get("description"), "Events");

    let experiment = root.child("DefaultExperiment");
    assert_eq!(experiment.get("stopTime"), "10.0");
    assert_eq!(experiment.get("tolerance"), "1e-6");
}

#[test]
fn variables_keep_names_value_references_and_attributes() {
    let md = dual();
    let (_, root) = written(&md);
    let variables = &root.child("ModelVariables").children;
    assert_eq!(variables.len(), md.model_variables.len());
    for (written, v) in variables.iter().zip(&md.model_variables) {
        let element = match v.kind {
            VariableKind::Real { .. } => "Float64",
            VariableKind::Integer { .. } => "Int32",
            VariableKind::Boolean { .. } => "Boolean",
            VariableKind::String { .. } => "String",
        };
        assert_eq!(written.name, element, "{}", v.name);
        assert_eq!(written.get("name"), v.name);
        assert_eq!(written.get("valueReference"), v.value_reference.to_string());
        assert_eq!(written.get("causality"), v.causality.as_str());
        assert_eq!(written.get("variability"), v.variability.as_str());
        assert_eq!(written.attr("initial"), v.initial.map(Initial::as_str));
        assert_eq!(written.attr("declaredType"), v.kind.declared_type());
        assert_eq!(written.attr("description"), v.description.as_deref());
    }

    let time = variable(&root, "time");
    assert_eq!(time.get("unit"), "s");
    assert!(time.attr("start").is_none());
    let phi = variable(&root, "phi");
    assert_eq!(phi.get("start"), "0.5");
    assert_eq!(phi.get("initial"), "exact");
    let omega = variable(&root, "omega");
    assert_eq!(omega.get("nominal"), "10.0");
    assert_eq!(omega.get("reinit"), "true");
    let m = variable(&root, "m");
    assert_eq!(
        (
            m.get("unit"),
            m.get("displayUnit"),
            m.get("min"),
            m.get("start")
        ),
        ("kg", "g", "0.0", "1.5")
    );
    assert_eq!(
        variable(&root, "d").get("description"),
        "Damping <viscous> & \"linear\""
    );
    assert_eq!(
        variable(&root, "tau").get("canHandleMultipleSetPerTimeInstant"),
        "false"
    );
    let mode = variable(&root, "mode");
    assert_eq!((mode.get("start"), mode.get("declaredType")), ("1", "Mode"));
    let steps = variable(&root, "steps");
    assert_eq!((steps.get("start"), steps.get("min")), ("0", "0"));
    assert_eq!(variable(&root, "enabled").get("start"), "true");
    assert!(variable(&root, "contact").attr("start").is_none());
    let label = variable(&root, "label");
    assert!(label.attr("start").is_none());
    assert_eq!(label.names(), ["Start"]);
    assert_eq!(label.child("Start").get("value"), "pendulum <1> & \"co\"");

    let mut md = md;
    if let VariableKind::Boolean { start, .. } = &mut md.model_variables[11].kind {
        *start = Some(false);
    }
    if let VariableKind::String { start, .. } = &mut md.model_variables[13].kind {
        *start = None;
    }
    let (_, root) = written(&md);
    assert_eq!(variable(&root, "enabled").get("start"), "false");
    assert!(variable(&root, "label").children.is_empty());
}

#[test]
fn derivative_is_the_value_reference_of_the_state() {
    let md = dual();
    let (_, root) = written(&md);
    // der(phi): FMI 2.0 derivative="2" (index of phi), phi has value reference 7.
    assert_eq!(md.model_variables[2].derivative(), Some(2));
    assert_eq!(variable(&root, "der(phi)").get("derivative"), "7");
    // der(omega): index 4, value reference 12.
    assert_eq!(md.model_variables[4].derivative(), Some(4));
    assert_eq!(variable(&root, "der(omega)").get("derivative"), "12");
    for name in ["phi", "omega", "time", "m"] {
        assert!(variable(&root, name).attr("derivative").is_none(), "{name}");
    }
}

#[test]
fn model_structure_refers_to_value_references() {
    let (_, root) = written(&dual());
    let structure = root.child("ModelStructure");
    // The schema's sequence, no list wrappers, no event indicators.
    assert_eq!(
        structure.names(),
        [
            "Output",
            "Output",
            "Output",
            "Output",
            "Output",
            "ContinuousStateDerivative",
            "ContinuousStateDerivative",
            "InitialUnknown",
            "InitialUnknown",
            "InitialUnknown",
            "InitialUnknown",
            "InitialUnknown",
        ]
    );
    let rows = |name: &str| -> Vec<(String, Option<String>, Option<String>)> {
        structure
            .children_named(name)
            .map(|u| {
                (
                    u.get("valueReference").to_owned(),
                    u.attr("dependencies").map(str::to_owned),
                    u.attr("dependenciesKind").map(str::to_owned),
                )
            })
            .collect()
    };
    let row = |vr: &str, deps: Option<&str>, kinds: Option<&str>| {
        (
            vr.to_owned(),
            deps.map(str::to_owned),
            kinds.map(str::to_owned),
        )
    };
    assert_eq!(
        rows("Output"),
        [
            // phi (index 2) on phi
            row("7", Some("7"), Some("constant")),
            // omega (index 4) on omega
            row("12", Some("12"), Some("dependent")),
            // steps: no dependency information stays without
            row("9", None, None),
            // contact: depends on no known stays an empty list
            row("11", Some(""), Some("")),
            // energy on phi, omega
            row("4", Some("7 12"), Some("dependent dependent")),
        ]
    );
    assert_eq!(
        rows("ContinuousStateDerivative"),
        [
            // der(phi) on omega
            row("13", Some("12"), Some("constant")),
            // der(omega) on phi, omega, tau, mode
            row(
                "15",
                Some("7 12 40 2"),
                Some("dependent dependent fixed discrete")
            ),
        ]
    );
    assert_eq!(
        rows("InitialUnknown"),
        [
            row("13", Some("12"), Some("constant")),
            // der(omega) on phi, omega, tau, m, d, mode
            row(
                "15",
                Some("7 12 40 21 22 2"),
                Some("dependent dependent dependent dependent dependent dependent")
            ),
            // J on m
            row("30", Some("21"), Some("dependent")),
            row("11", Some(""), Some("")),
            row("4", None, None),
        ]
    );
}

#[test]
fn empty_structure_and_event_indicators() {
    let mut md = dual();
    md.model_structure = ModelStructure::default();
    let (xml, root) = written(&md);
    assert!(xml.contains("<ModelStructure/>"), "{xml}");
    assert!(root.child("ModelStructure").children.is_empty());

    // numberOfEventIndicators has no FMI 3.0 attribute; nothing is written and nothing fails,
    // but `validate` says that the count is not carried over.
    let mut md = dual();
    md.number_of_event_indicators = 6;
    let (xml, root) = written(&md);
    assert!(!xml.contains("numberOfEventIndicators"));
    assert!(!xml.contains("EventIndicator"));
    assert!(root.attr("numberOfEventIndicators").is_none());
    let problems = fmi3::validate(&md, &[]);
    assert_eq!(problems.len(), 1, "{problems:#?}");
    assert!(
        problems[0].contains("numberOfEventIndicators=\"6\""),
        "{problems:#?}"
    );
    // Co-Simulation only: event indicators are internal.
    md.model_exchange = None;
    assert_eq!(fmi3::validate(&md, &[]), Vec::<String>::new());
}

#[test]
fn shared_value_references_are_refused() {
    // Valid in FMI 2.0 (value references are unique per base type), not in FMI 3.0.
    let md = exoskeleton();
    assert_eq!(md.validate(), Vec::<String>::new());
    let err = to_fmi3_xml(&md, TOKEN).unwrap_err();
    let Error::Fmi3Translation { message } = &err else {
        panic!("unexpected error {err:?}");
    };
    assert!(
        message.contains("\"enable\" (index 22) has value reference 0, already used by variable \"time\" (index 1)"),
        "{message}"
    );
    assert!(
        err.to_string().starts_with("cannot write FMI 3.0: "),
        "{err}"
    );
    let problems = fmi3::validate(&md, &[]);
    assert!(
        problems.iter().any(|p| p.contains("\"enable\" (index 22)")),
        "{problems:#?}"
    );
    assert!(
        problems.iter().any(|p| p.contains("\"status\" (index 39)")),
        "{problems:#?}"
    );
}

#[test]
fn dangling_indices_are_refused() {
    let mut md = dual();
    if let VariableKind::Real { derivative, .. } = &mut md.model_variables[2].kind {
        *derivative = Some(99);
    }
    let err = to_fmi3_xml(&md, TOKEN).unwrap_err();
    assert!(
        matches!(&err, Error::Fmi3Translation { message }
            if message.contains("\"der(phi)\" (index 3): derivative: index 99 names no variable")),
        "{err}"
    );

    let mut md = dual();
    md.model_structure.derivatives[1].dependencies = Some(vec![Dependency {
        index: 0,
        kind: DependencyKind::Dependent,
    }]);
    let err = to_fmi3_xml(&md, TOKEN).unwrap_err();
    assert!(
        matches!(&err, Error::Fmi3Translation { message }
            if message.contains("ModelStructure/Derivatives Unknown index 5 dependency: index 0 names no variable")),
        "{err}"
    );

    let mut md = dual();
    md.model_structure.initial_unknowns.push(Unknown::new(16));
    let err = to_fmi3_xml(&md, TOKEN).unwrap_err();
    assert!(
        matches!(&err, Error::Fmi3Translation { message }
            if message.contains("ModelStructure/InitialUnknowns Unknown index 16: index 16 names no variable")),
        "{err}"
    );
}

#[test]
fn fmi3_rules_beyond_fmi2() {
    // FMI 2.0 allows a description without the independent variable; FMI 3.0 does not.
    let mut md = small();
    md.model_variables.remove(0);
    md.model_structure = ModelStructure::default();
    let problems = fmi3::validate(&md, &[]);
    assert_eq!(problems.len(), 1, "{problems:#?}");
    assert!(
        problems[0].contains("exactly one variable with causality=\"independent\", found 0"),
        "{problems:#?}"
    );
    // It is still written: the translation itself is defined.
    to_fmi3_xml(&md, TOKEN).unwrap();
}

#[test]
fn writer_errors_are_those_of_fmi2() {
    let mut md = dual();
    if let VariableKind::Real { start, .. } = &mut md.model_variables[1].kind {
        *start = Some(f64::NAN);
    }
    let err = to_fmi3_xml(&md, TOKEN).unwrap_err();
    assert!(matches!(err, Error::NonFiniteNumber { .. }), "{err}");

    let err = to_fmi3_xml(&dual(), "{\u{1}}").unwrap_err();
    assert!(
        matches!(&err, Error::InvalidCharacter { field, code: 1 } if field.contains("instantiationToken")),
        "{err}"
    );
}

#[test]
fn output_is_deterministic() {
    let md = dual();
    assert_eq!(
        to_fmi3_xml(&md, TOKEN).unwrap(),
        to_fmi3_xml(&md, TOKEN).unwrap()
    );
}
