//! The parser rejects malformed XML and bad values, saying where.

mod common;

use common::*;
use model_description::*;

fn minimal(variable: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="M" guid="{{1}}">
  <ModelVariables>
    {variable}
  </ModelVariables>
  <ModelStructure/>
</fmiModelDescription>
"#
    )
}

fn parse_err(xml: &str) -> Error {
    match ModelDescription::from_xml(xml) {
        Ok(md) => panic!("expected an error, parsed {md:#?}"),
        Err(e) => e,
    }
}

#[test]
fn minimal_document_parses() {
    let md = ModelDescription::from_xml(&minimal(
        r#"<ScalarVariable name="x" valueReference="1"><Real/></ScalarVariable>"#,
    ))
    .unwrap();
    assert_eq!(md.model_variables.len(), 1);
}

#[test]
fn every_truncation_is_rejected() {
    let xml = exoskeleton().to_xml().unwrap();
    let end = xml.rfind('>').unwrap();
    let cuts: Vec<usize> = (0..end)
        .step_by(37)
        .chain([end, end - 1, 1, 40])
        .filter(|&i| xml.is_char_boundary(i))
        .collect();
    for cut in cuts {
        let result = ModelDescription::from_xml(&xml[..cut]);
        assert!(result.is_err(), "prefix of {cut} bytes was accepted");
    }
    // The complete document without its final newline is complete.
    assert!(ModelDescription::from_xml(&xml[..=end]).is_ok());
}

#[test]
fn truncation_error_says_what_is_open() {
    let xml = small().to_xml().unwrap();
    let cut = xml.find("</ModelVariables>").unwrap();
    match parse_err(&xml[..cut]) {
        Error::Xml { message, position } => {
            assert!(message.contains("ModelVariables"), "{message}");
            assert_eq!(position, cut as u64);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn malformed_xml_is_rejected() {
    let cases = [
        "",
        "   ",
        "not xml at all",
        "<fmiModelDescription",
        r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="1"><ModelVariables></ModelStructure></fmiModelDescription>"#,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="1"></fmiModelDescriptio>"#,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="1" guid="2"><ModelVariables/><ModelStructure/></fmiModelDescription>"#,
        r#"<fmiModelDescription fmiVersion=2.0 modelName="M" guid="1"><ModelVariables/><ModelStructure/></fmiModelDescription>"#,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="M & N" guid="1"><ModelVariables/><ModelStructure/></fmiModelDescription>"#,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="&nbsp;" guid="1"><ModelVariables/><ModelStructure/></fmiModelDescription>"#,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="1"><ModelVariables/><ModelStructure/></fmiModelDescription><second/>"#,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="1"><ModelVariables/><ModelStructure/></fmiModelDescription> trailing text"#,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="1"><ModelVariables/><ModelStructure/></fmiModelDescription></extra>"#,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="1">&undefined;<ModelVariables/><ModelStructure/></fmiModelDescription>"#,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="1"><!-- a -- b --><ModelVariables/><ModelStructure/></fmiModelDescription>"#,
    ];
    for xml in cases {
        let e = parse_err(xml);
        assert!(matches!(e, Error::Xml { .. }), "{xml:?} gave {e:?}");
        assert!(e.to_string().starts_with("malformed XML at byte "), "{e}");
    }
}

#[test]
fn wrong_root_and_version() {
    assert!(matches!(
        parse_err(r#"<fmiModelDescriptions fmiVersion="2.0"/>"#),
        Error::UnexpectedRoot { found, position: 0 } if found == "fmiModelDescriptions"
    ));
    assert!(matches!(
        parse_err(r#"<fmiModelDescription fmiVersion="3.0" modelName="M" instantiationToken="x"/>"#),
        Error::UnsupportedVersion { version, .. } if version == "3.0"
    ));
    assert!(matches!(
        parse_err(r#"<fmiModelDescription fmiVersion="1.0" modelName="M" guid="1"/>"#),
        Error::UnsupportedVersion { .. }
    ));
}

fn assert_missing(xml: &str, element: &str, attribute: &str) {
    match parse_err(xml) {
        Error::MissingAttribute {
            element: e,
            attribute: a,
            position,
        } => {
            assert_eq!(e, element);
            assert_eq!(a, attribute);
            // The position is that of the element's `<`.
            assert_eq!(
                &xml[position as usize..][..1 + element.len()],
                format!("<{element}")
            );
        }
        other => panic!("expected MissingAttribute {element}@{attribute}, got {other:?}"),
    }
}

#[test]
fn missing_required_attributes() {
    assert_missing(
        r#"<fmiModelDescription modelName="M" guid="1"><ModelVariables/><ModelStructure/></fmiModelDescription>"#,
        "fmiModelDescription",
        "fmiVersion",
    );
    assert_missing(
        r#"<fmiModelDescription fmiVersion="2.0" guid="1"><ModelVariables/><ModelStructure/></fmiModelDescription>"#,
        "fmiModelDescription",
        "modelName",
    );
    assert_missing(
        r#"<fmiModelDescription fmiVersion="2.0" modelName="M"><ModelVariables/><ModelStructure/></fmiModelDescription>"#,
        "fmiModelDescription",
        "guid",
    );
    assert_missing(
        &minimal(r#"<ScalarVariable valueReference="1"><Real/></ScalarVariable>"#),
        "ScalarVariable",
        "name",
    );
    assert_missing(
        &minimal(r#"<ScalarVariable name="x"><Real/></ScalarVariable>"#),
        "ScalarVariable",
        "valueReference",
    );
    let mut xml = small().to_xml().unwrap();
    xml = xml.replacen(
        r#"<CoSimulation modelIdentifier="Small""#,
        "<CoSimulation",
        1,
    );
    assert_missing(&xml, "CoSimulation", "modelIdentifier");
    let mut md = small();
    md.model_exchange = Some(model_exchange("Small"));
    let xml = md.to_xml().unwrap().replacen(
        r#"<ModelExchange modelIdentifier="Small""#,
        "<ModelExchange",
        1,
    );
    assert_missing(&xml, "ModelExchange", "modelIdentifier");
    let xml = small()
        .to_xml()
        .unwrap()
        .replacen(r#"<Unknown index="2""#, "<Unknown", 1);
    assert_missing(&xml, "Unknown", "index");
    let xml = small()
        .to_xml()
        .unwrap()
        .replacen(r#"<Unit name="s""#, "<Unit", 1);
    assert_missing(&xml, "Unit", "name");
}

#[test]
fn missing_required_elements() {
    let e = parse_err(
        r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="1"><ModelStructure/></fmiModelDescription>"#,
    );
    assert!(
        matches!(e, Error::MissingElement { ref element, .. } if element == "ModelVariables"),
        "{e:?}"
    );
    let e = parse_err(
        r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="1"><ModelVariables/></fmiModelDescription>"#,
    );
    assert!(
        matches!(e, Error::MissingElement { ref element, .. } if element == "ModelStructure"),
        "{e:?}"
    );
    let e = parse_err(&minimal(
        r#"<ScalarVariable name="x" valueReference="1"></ScalarVariable>"#,
    ));
    assert!(matches!(e, Error::MissingElement { .. }), "{e:?}");
    assert!(e.to_string().contains("name=\"x\""), "{e}");
}

fn assert_invalid(xml: &str, attribute: &str, value: &str) {
    match parse_err(xml) {
        Error::InvalidAttribute {
            attribute: a,
            value: v,
            ..
        } => {
            assert_eq!(a, attribute);
            assert_eq!(v, value);
        }
        other => panic!("expected InvalidAttribute {attribute}={value:?}, got {other:?}"),
    }
}

#[test]
fn bad_attribute_values() {
    let sv = |attrs: &str, child: &str| {
        minimal(&format!(
            r#"<ScalarVariable name="x" valueReference="1" {attrs}>{child}</ScalarVariable>"#
        ))
    };
    assert_invalid(
        &sv(r#"causality="inputs""#, "<Real/>"),
        "causality",
        "inputs",
    );
    assert_invalid(&sv(r#"causality="Input""#, "<Real/>"), "causality", "Input");
    assert_invalid(
        &sv(r#"variability="static""#, "<Real/>"),
        "variability",
        "static",
    );
    assert_invalid(&sv(r#"initial="exactly""#, "<Real/>"), "initial", "exactly");
    assert_invalid(
        &sv(r#"canHandleMultipleSetPerTimeInstant="yes""#, "<Real/>"),
        "canHandleMultipleSetPerTimeInstant",
        "yes",
    );
    assert_invalid(&sv("", r#"<Real start="1.2.3"/>"#), "start", "1.2.3");
    assert_invalid(&sv("", r#"<Real start="inf"/>"#), "start", "inf");
    assert_invalid(&sv("", r#"<Real min=""/>"#), "min", "");
    assert_invalid(&sv("", r#"<Real nominal="1,5"/>"#), "nominal", "1,5");
    assert_invalid(&sv("", r#"<Real derivative="-1"/>"#), "derivative", "-1");
    assert_invalid(
        &sv("", r#"<Real relativeQuantity="True"/>"#),
        "relativeQuantity",
        "True",
    );
    assert_invalid(&sv("", r#"<Integer start="1.0"/>"#), "start", "1.0");
    assert_invalid(
        &sv("", r#"<Integer start="2147483648"/>"#),
        "start",
        "2147483648",
    );
    assert_invalid(&sv("", r#"<Boolean start="yes"/>"#), "start", "yes");
    assert_invalid(
        &minimal(r#"<ScalarVariable name="x" valueReference="-1"><Real/></ScalarVariable>"#),
        "valueReference",
        "-1",
    );
    assert_invalid(
        &minimal(r#"<ScalarVariable name="x" valueReference="0x10"><Real/></ScalarVariable>"#),
        "valueReference",
        "0x10",
    );
    assert_invalid(
        r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="1" variableNamingConvention="tree"><ModelVariables/><ModelStructure/></fmiModelDescription>"#,
        "variableNamingConvention",
        "tree",
    );
    assert_invalid(
        r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="1" numberOfEventIndicators="many"><ModelVariables/><ModelStructure/></fmiModelDescription>"#,
        "numberOfEventIndicators",
        "many",
    );

    let base = small().to_xml().unwrap();
    let bad = |from: &str, to: &str| {
        assert!(base.contains(from), "{from}");
        base.replacen(from, to, 1)
    };
    assert_invalid(
        &bad(r#"<BaseUnit s="1"/>"#, r#"<BaseUnit s="one"/>"#),
        "s",
        "one",
    );
    assert_invalid(&bad(r#"factor="1000.0""#, r#"factor="1e""#), "factor", "1e");
    assert_invalid(
        &bad(
            r#"canGetAndSetFMUstate="true""#,
            r#"canGetAndSetFMUstate="maybe""#,
        ),
        "canGetAndSetFMUstate",
        "maybe",
    );
    assert_invalid(
        &bad(r#"<Unknown index="2""#, r#"<Unknown index="two""#),
        "index",
        "two",
    );
    assert_invalid(
        &bad(r#"dependencies="2 4""#, r#"dependencies="2 four""#),
        "dependencies",
        "2 four",
    );
    assert_invalid(
        &bad(
            r#"dependenciesKind="dependent dependent""#,
            r#"dependenciesKind="dependent sometimes""#,
        ),
        "dependenciesKind",
        "dependent sometimes",
    );
}

#[test]
fn dependency_lists_of_different_lengths_are_rejected() {
    let base = small().to_xml().unwrap();
    let xml = base.replacen(
        r#"dependencies="2 4" dependenciesKind="dependent dependent""#,
        r#"dependencies="2 4" dependenciesKind="dependent""#,
        1,
    );
    assert_ne!(xml, base);
    match parse_err(&xml) {
        Error::InvalidAttribute {
            element,
            attribute,
            expected,
            ..
        } => {
            assert_eq!(element, "Unknown");
            assert_eq!(attribute, "dependenciesKind");
            assert!(
                expected.contains("as many entries as dependencies (2), found 1"),
                "{expected}"
            );
        }
        other => panic!("{other:?}"),
    }
    let xml = base.replacen(r#"dependencies="2 4" "#, "", 1);
    assert!(matches!(parse_err(&xml), Error::MissingAttribute { .. }));
}

#[test]
fn enumeration_variables_are_unsupported() {
    let e = parse_err(&minimal(
        r#"<ScalarVariable name="e" valueReference="1" variability="discrete"><Enumeration declaredType="E" start="1"/></ScalarVariable>"#,
    ));
    assert!(matches!(e, Error::Unsupported { .. }), "{e:?}");
    assert!(e.to_string().contains("\"e\""), "{e}");
}

#[test]
fn error_messages_locate_the_problem() {
    let xml = minimal(
        r#"<ScalarVariable name="x" valueReference="1" causality="sideways"><Real/></ScalarVariable>"#,
    );
    let e = parse_err(&xml);
    let at = xml.find("<ScalarVariable").unwrap();
    assert_eq!(
        e.to_string(),
        format!(
            "<ScalarVariable> at byte {at}: attribute causality=\"sideways\" is invalid: expected one of \"parameter\" \"calculatedParameter\" \"input\" \"output\" \"local\" \"independent\""
        )
    );
}
