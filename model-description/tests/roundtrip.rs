//! Writing: format, escaping, and write -> parse -> equal.

mod common;

use common::*;
use model_description::*;

#[test]
fn realistic_description_is_valid() {
    let md = exoskeleton();
    assert_eq!(md.model_variables.len(), 43);
    assert_eq!(md.validate(), Vec::<String>::new());
    assert_eq!(small().validate(), Vec::<String>::new());
}

#[test]
fn round_trip_realistic() {
    let md = exoskeleton();
    let xml = md.to_xml().unwrap();
    let back = ModelDescription::from_xml(&xml).unwrap();
    assert_eq!(back, md);
    // Writing the parsed description gives the same bytes.
    assert_eq!(back.to_xml().unwrap(), xml);
}

#[test]
fn round_trip_small_and_empty() {
    let md = small();
    assert_eq!(
        ModelDescription::from_xml(&md.to_xml().unwrap()).unwrap(),
        md
    );

    let empty = ModelDescription {
        model_name: "Empty".to_owned(),
        guid: "{0}".to_owned(),
        ..ModelDescription::default()
    };
    let xml = empty.to_xml().unwrap();
    assert!(xml.contains("<ModelVariables/>"), "{xml}");
    assert!(xml.contains("<ModelStructure/>"), "{xml}");
    assert_eq!(ModelDescription::from_xml(&xml).unwrap(), empty);
}

#[test]
fn round_trip_model_exchange_and_co_simulation() {
    let mut md = small();
    md.model_exchange = Some(model_exchange("Small"));
    md.set_content_guid();
    assert_eq!(md.validate(), Vec::<String>::new());
    let xml = md.to_xml().unwrap();
    let back = ModelDescription::from_xml(&xml).unwrap();
    assert_eq!(back, md);
    assert_eq!(back.to_xml().unwrap(), xml);

    // The schema's order, every attribute written, in the order of the standard.
    let me = xml.find("\n  <ModelExchange ").expect(&xml);
    let cs = xml.find("\n  <CoSimulation ").expect(&xml);
    assert!(me < cs, "{xml}");
    let line = xml.lines().find(|l| l.contains("<ModelExchange")).unwrap();
    assert_in_order(
        line,
        &[
            "modelIdentifier=\"Small\"",
            "needsExecutionTool=\"false\"",
            "completedIntegratorStepNotNeeded=\"true\"",
            "canBeInstantiatedOnlyOncePerProcess=\"false\"",
            "canNotUseMemoryManagementFunctions=\"true\"",
            "canGetAndSetFMUstate=\"true\"",
            "canSerializeFMUstate=\"false\"",
            "providesDirectionalDerivative=\"true\"",
        ],
    );

    // Model Exchange alone.
    md.co_simulation = None;
    md.set_content_guid();
    let xml = md.to_xml().unwrap();
    assert!(!xml.contains("<CoSimulation"), "{xml}");
    assert_eq!(ModelDescription::from_xml(&xml).unwrap(), md);
}

#[test]
fn document_format() {
    let xml = exoskeleton().to_xml().unwrap();
    let mut lines = xml.lines();
    assert_eq!(
        lines.next(),
        Some(r#"<?xml version="1.0" encoding="UTF-8"?>"#)
    );
    assert!(lines
        .next()
        .unwrap()
        .starts_with("<fmiModelDescription fmiVersion=\"2.0\""));
    assert!(xml.ends_with("</fmiModelDescription>\n"));
    // Pretty-printed: nested elements indented.
    assert!(xml.contains("\n  <CoSimulation "), "{xml}");
    assert!(xml.contains("\n    <ScalarVariable name=\"time\""), "{xml}");
    assert!(xml.contains("\n      <Real "), "{xml}");
    // Index comments.
    assert!(xml.contains("<!-- index 1 -->"));
    assert!(xml.contains("<!-- index 43 -->"));
    // One element per line, the order of the standard.
    let order = [
        "<fmiModelDescription",
        "<CoSimulation",
        "<UnitDefinitions>",
        "<TypeDefinitions>",
        "<LogCategories>",
        "<DefaultExperiment",
        "<ModelVariables>",
        "<ModelStructure>",
        "<Outputs>",
        "<Derivatives>",
        "<InitialUnknowns>",
    ];
    let positions: Vec<usize> = order.iter().map(|tag| xml.find(tag).unwrap()).collect();
    assert!(positions.windows(2).all(|w| w[0] < w[1]), "{positions:?}");
}

fn assert_in_order(haystack: &str, needles: &[&str]) {
    let mut from = 0;
    for needle in needles {
        let at = haystack[from..]
            .find(needle)
            .unwrap_or_else(|| panic!("{needle:?} not found after byte {from} in {haystack}"));
        from += at + needle.len();
    }
}

#[test]
fn attribute_order_follows_the_standard() {
    let xml = exoskeleton().to_xml().unwrap();
    let root = xml.lines().nth(1).unwrap();
    assert_in_order(
        root,
        &[
            "fmiVersion=",
            "modelName=",
            "guid=",
            "description=",
            "author=",
            "version=",
            "copyright=",
            "license=",
            "generationTool=",
            "generationDateAndTime=",
            "variableNamingConvention=",
            "numberOfEventIndicators=",
        ],
    );
    let cs = xml.lines().find(|l| l.contains("<CoSimulation")).unwrap();
    assert_in_order(
        cs,
        &[
            "modelIdentifier=",
            "needsExecutionTool=",
            "canHandleVariableCommunicationStepSize=",
            "canInterpolateInputs=",
            "maxOutputDerivativeOrder=",
            "canRunAsynchronuously=",
            "canBeInstantiatedOnlyOncePerProcess=",
            "canNotUseMemoryManagementFunctions=",
            "canGetAndSetFMUstate=",
            "canSerializeFMUstate=",
            "providesDirectionalDerivative=",
        ],
    );
    let tau = xml
        .lines()
        .find(|l| l.contains("name=\"tau_motor[1]\""))
        .unwrap();
    assert_in_order(
        tau,
        &[
            "name=",
            "valueReference=",
            "causality=",
            "variability=",
            "canHandleMultipleSetPerTimeInstant=",
        ],
    );
    let filtered = xml
        .lines()
        .skip_while(|l| !l.contains("name=\"u_filtered\""))
        .nth(1)
        .unwrap();
    assert_in_order(
        filtered,
        &[
            "<Real",
            "relativeQuantity=",
            "min=",
            "max=",
            "nominal=",
            "start=",
        ],
    );
    let der = xml
        .lines()
        .skip_while(|l| !l.contains("name=\"der(phi[1])\""))
        .nth(1)
        .unwrap();
    assert_in_order(der, &["<Real", "unit=\"rad/s\"", "derivative=\"2\""]);
}

#[test]
fn units_omit_defaults() {
    let xml = exoskeleton().to_xml().unwrap();
    assert!(xml.contains(r#"<Unit name="rad">"#), "{xml}");
    assert!(xml.contains(r#"<BaseUnit rad="1"/>"#), "{xml}");
    assert!(
        xml.contains(r#"<DisplayUnit name="deg" factor="57.29577951308232"/>"#),
        "{xml}"
    );
    assert!(xml.contains(r#"<BaseUnit kg="1" m="2" s="-2"/>"#), "{xml}");
    assert!(
        xml.contains(r#"<BaseUnit K="1" offset="273.15"/>"#),
        "{xml}"
    );
    assert!(xml.contains(r#"<BaseUnit A="1" factor="0.001"/>"#), "{xml}");
    assert!(xml.contains(r#"<BaseUnit mol="-1" cd="1"/>"#), "{xml}");
    assert!(
        xml.contains(r#"<DisplayUnit name="degF" factor="1.8" offset="32.0"/>"#),
        "{xml}"
    );
    // A unit without BaseUnit.
    assert!(xml.contains("<Unit name=\"1\">\n"), "{xml}");
}

#[test]
fn dependencies_and_kinds_come_from_one_list() {
    let md = exoskeleton();
    let xml = md.to_xml().unwrap();
    for line in xml.lines().filter(|l| l.contains("<Unknown ")) {
        let attr = |name: &str| {
            let key = format!(" {name}=\"");
            line.find(&key).map(|at| {
                let rest = &line[at + key.len()..];
                rest[..rest.find('"').unwrap()].to_owned()
            })
        };
        match (attr("dependencies"), attr("dependenciesKind")) {
            (None, None) => {}
            (Some(d), Some(k)) => assert_eq!(
                d.split_whitespace().count(),
                k.split_whitespace().count(),
                "{line}"
            ),
            _ => panic!("only one of the two attributes in {line}"),
        }
    }
    // None writes neither, Some(empty) writes both empty.
    assert!(xml.contains(r#"<Unknown index="37"/>"#), "{xml}");
    assert!(
        xml.contains(r#"<Unknown index="38" dependencies="" dependenciesKind=""/>"#),
        "{xml}"
    );
    assert!(
        xml.contains(r#"<Unknown index="35" dependencies="6 7 18 19 22" dependenciesKind="fixed fixed tunable tunable discrete"/>"#),
        "{xml}"
    );
}

#[test]
fn floats_round_trip_exactly() {
    let mut md = small();
    let values = [
        1.0,
        0.1,
        -0.0,
        1e-7,
        5e-324,
        f64::MAX,
        f64::MIN_POSITIVE,
        DEG_PER_RAD,
        std::f64::consts::PI,
        2.0f64.sqrt(),
        1.0 / 3.0,
        123456.789e100,
    ];
    for (i, x) in values.into_iter().enumerate() {
        md.model_variables.push(var(
            &format!("p{i}"),
            100 + i as u32,
            Causality::Parameter,
            Variability::Fixed,
            None,
            real(None, Some(x)),
        ));
    }
    let xml = md.to_xml().unwrap();
    assert!(xml.contains(r#"start="1.0""#), "1.0 is written as 1.0");
    let back = ModelDescription::from_xml(&xml).unwrap();
    for (a, b) in md.model_variables.iter().zip(&back.model_variables) {
        match (&a.kind, &b.kind) {
            (VariableKind::Real { start: x, .. }, VariableKind::Real { start: y, .. }) => {
                assert_eq!(x.map(f64::to_bits), y.map(f64::to_bits), "{}", a.name)
            }
            _ => assert_eq!(a, b),
        }
    }
}

#[test]
fn escaping_round_trip() {
    let nasty = "a < b && c > d \"dq\" 'sq' \n newline \t tab \r cr &amp; literal ]]> φ ✓ 😀";
    let mut md = small();
    md.description = Some(nasty.to_owned());
    md.author = Some("<script>alert('x')</script>".to_owned());
    md.model_variables[1].description = Some(nasty.to_owned());
    md.model_variables.push(var(
        "s",
        0,
        Causality::Parameter,
        Variability::Fixed,
        None,
        VariableKind::String {
            declared_type: None,
            start: Some(nasty.to_owned()),
        },
    ));
    md.log_categories.push(LogCategory {
        name: "cat&<>".to_owned(),
        description: Some(nasty.to_owned()),
    });
    md.variable_naming_convention = VariableNamingConvention::Flat;
    md.model_variables[3].name = "u<&>\"'[1]".to_owned();

    let xml = md.to_xml().unwrap();
    assert!(!xml.contains("a < b"), "raw < in an attribute");
    assert!(!xml.contains("&& c"), "raw & in an attribute");
    assert!(xml.contains("&lt;script&gt;"));
    assert!(
        xml.contains("&#10;"),
        "newline kept as a character reference"
    );
    assert!(
        xml.contains("&amp;amp;"),
        "an existing entity is escaped again"
    );
    let back = ModelDescription::from_xml(&xml).unwrap();
    assert_eq!(back, md);
    assert_eq!(back.model_variables[1].description.as_deref(), Some(nasty));
}

#[test]
fn names_with_brackets_are_written_as_is() {
    let xml = exoskeleton().to_xml().unwrap();
    assert!(xml.contains(r#"name="phi[1]""#));
    assert!(xml.contains(r#"name="der(omega[4])""#));
}

#[test]
fn non_finite_numbers_are_not_written() {
    for value in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut md = small();
        md.model_variables[1].kind = real(Some("m"), Some(value));
        match md.to_xml() {
            Err(Error::NonFiniteNumber { field, value: v }) => {
                assert!(field.contains("\"x\""), "{field}");
                assert!(field.contains("start"), "{field}");
                assert_eq!(v.to_bits(), value.to_bits());
            }
            other => panic!("expected NonFiniteNumber, got {other:?}"),
        }
    }
    let mut md = small();
    md.default_experiment = Some(DefaultExperiment {
        stop_time: Some(f64::INFINITY),
        ..DefaultExperiment::default()
    });
    assert!(matches!(md.to_xml(), Err(Error::NonFiniteNumber { .. })));
    let mut md = small();
    md.unit_definitions[1].display_units[0].factor = f64::NAN;
    assert!(matches!(md.to_xml(), Err(Error::NonFiniteNumber { .. })));
}

#[test]
fn characters_xml_cannot_carry_are_not_written() {
    let mut md = small();
    md.model_variables[2].description = Some("bell \u{7}".to_owned());
    match md.to_xml() {
        Err(Error::InvalidCharacter { field, code }) => {
            assert_eq!(code, 7);
            assert!(field.contains("der(x)"), "{field}");
        }
        other => panic!("expected InvalidCharacter, got {other:?}"),
    }
    let mut md = small();
    md.model_name = "nul\0".to_owned();
    assert!(matches!(
        md.to_xml(),
        Err(Error::InvalidCharacter { code: 0, .. })
    ));
}

#[test]
fn parse_tolerates_what_it_does_not_model() {
    let xml = r#"<?xml version="1.0" encoding="UTF-8"?>
<!-- generated elsewhere -->
<fmiModelDescription xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
  fmiVersion="2.0" modelName="M" guid="{1}" vendorExtension="yes">
  <ModelExchange modelIdentifier="M_me"/>
  <CoSimulation modelIdentifier="M" canHandleVariableCommunicationStepSize="true">
    <SourceFiles><File name="a.c"/></SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="E"><Enumeration><Item name="a" value="1"/></Enumeration></SimpleType>
    <SimpleType name="Angle"><Real unit="rad" unbounded="true"/></SimpleType>
  </TypeDefinitions>
  <VendorAnnotations><Tool name="T"><anything deep="1"><x/></anything></Tool></VendorAnnotations>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" initial="exact" futureAttribute="1">
      <Real declaredType="Angle" start="1" unbounded="false"/>
      <Annotations><Tool name="T"/></Annotations>
    </ScalarVariable>
    <ScalarVariable name="n" valueReference="0">
      <Integer quantity="count" start="3"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1" dependencies=" 1 " /></Outputs>
  </ModelStructure>
</fmiModelDescription>
"#;
    let md = ModelDescription::from_xml(xml).unwrap();
    assert_eq!(md.model_name, "M");
    assert_eq!(
        md.model_exchange,
        Some(ModelExchange {
            model_identifier: "M_me".to_owned(),
            ..ModelExchange::default()
        }),
        "absent flags are false"
    );
    assert_eq!(md.co_simulation.as_ref().unwrap().model_identifier, "M");
    assert!(
        md.co_simulation
            .as_ref()
            .unwrap()
            .can_handle_variable_communication_step_size
    );
    assert_eq!(
        md.type_definitions.len(),
        1,
        "the Enumeration type is skipped"
    );
    assert_eq!(md.model_variables.len(), 2);
    let x = &md.model_variables[0];
    assert_eq!(x.causality, Causality::Output);
    assert_eq!(x.variability, Variability::Continuous, "default for Real");
    assert_eq!(x.initial, Some(Initial::Exact));
    assert!(matches!(x.kind, VariableKind::Real { start: Some(s), .. } if s == 1.0));
    let n = &md.model_variables[1];
    assert_eq!(n.causality, Causality::Local, "default causality");
    assert_eq!(n.variability, Variability::Discrete, "default for non-Real");
    assert_eq!(
        md.model_structure.outputs,
        vec![Unknown {
            index: 1,
            dependencies: Some(vec![Dependency {
                index: 1,
                kind: DependencyKind::Dependent
            }])
        }],
        "dependencies without dependenciesKind are all dependent"
    );
    assert_eq!(
        md.variable_naming_convention,
        VariableNamingConvention::Flat
    );
    assert_eq!(md.number_of_event_indicators, 0);
}

#[test]
fn accessors() {
    let md = exoskeleton();
    assert_eq!(md.index_of("phi[1]"), Some(2));
    assert_eq!(md.index_of("nope"), None);
    assert_eq!(md.variable(2).unwrap().name, "phi[1]");
    assert!(md.variable(0).is_none());
    assert!(md.variable(44).is_none());
    assert_eq!(md.unit("rad").unwrap().display_units[0].name, "deg");
    assert!(md.simple_type("Torque").is_some());
    assert_eq!(
        md.output_indices(),
        vec![2, 3, 4, 5, 6, 7, 8, 9, 33, 34, 35, 37, 38, 39, 40]
    );
    assert_eq!(
        md.required_initial_unknowns(),
        vec![10, 11, 12, 13, 14, 15, 16, 17, 31, 32, 33, 34, 35, 38, 40]
    );
    let k = md.variable(28).unwrap();
    assert_eq!(k.name, "k_spring");
    assert_eq!(k.effective_initial(), Some(Initial::Exact));
    assert_eq!(md.variable(1).unwrap().effective_initial(), None);
    assert_eq!(md.variable(10).unwrap().derivative(), Some(2));
}

#[test]
fn initial_table() {
    use Causality::*;
    use Initial::*;
    use Variability::*;
    assert_eq!(Initial::allowed_for(Parameter, Fixed), &[Exact]);
    assert_eq!(Initial::allowed_for(Parameter, Tunable), &[Exact]);
    assert_eq!(
        Initial::allowed_for(CalculatedParameter, Fixed),
        &[Approx, Calculated]
    );
    assert_eq!(Initial::allowed_for(Local, Tunable), &[Approx, Calculated]);
    assert_eq!(Initial::allowed_for(Output, Constant), &[Exact]);
    assert_eq!(
        Initial::allowed_for(Output, Continuous),
        &[Exact, Approx, Calculated]
    );
    assert_eq!(
        Initial::allowed_for(Local, Discrete),
        &[Exact, Approx, Calculated]
    );
    assert!(Initial::allowed_for(Input, Continuous).is_empty());
    assert!(Initial::allowed_for(Independent, Continuous).is_empty());
    assert!(Initial::allowed_for(Parameter, Continuous).is_empty());
    // Every default is allowed wherever the combination is legal and initial allowed.
    for &c in Causality::ALL {
        for &v in Variability::ALL {
            let allowed = Initial::allowed_for(c, v);
            if is_legal_combination(c, v) && !allowed.is_empty() {
                assert!(
                    allowed.contains(&Initial::default_for(c, v).unwrap()),
                    "{c} {v}"
                );
            }
            if !is_legal_combination(c, v) {
                assert!(allowed.is_empty(), "{c} {v}");
            }
        }
    }
    let legal: usize = Causality::ALL
        .iter()
        .flat_map(|&c| Variability::ALL.iter().map(move |&v| (c, v)))
        .filter(|&(c, v)| is_legal_combination(c, v))
        .count();
    assert_eq!(legal, 15, "the 15 legal combinations of FMI 2.0");
}
