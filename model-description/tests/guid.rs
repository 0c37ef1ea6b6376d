//! The content GUID: deterministic, and sensitive to every change of the content.

mod common;

use std::collections::HashSet;

use common::*;
use model_description::*;

fn is_guid(s: &str) -> bool {
    let b = s.as_bytes();
    b.len() == 38
        && b[0] == b'{'
        && b[37] == b'}'
        && [9, 14, 19, 24].iter().all(|&i| b[i] == b'-')
        && b[1..37].iter().enumerate().all(|(i, c)| {
            [8, 13, 18, 23].contains(&i) || (c.is_ascii_hexdigit() && !c.is_ascii_uppercase())
        })
}

#[test]
fn format() {
    let guid = exoskeleton().content_guid();
    assert!(is_guid(&guid), "{guid}");
    assert_eq!(&guid[15..16], "3", "version 3 (name-based, MD5): {guid}");
    assert!("89ab".contains(&guid[20..21]), "RFC 4122 variant: {guid}");
}

#[test]
fn same_content_same_guid() {
    let a = exoskeleton();
    let b = exoskeleton();
    assert_eq!(a.content_guid(), b.content_guid());
    assert_eq!(a.content_guid(), a.clone().content_guid());
    assert_eq!(a.guid, a.content_guid(), "the fixture set it");
    // Through the XML and back.
    let parsed = ModelDescription::from_xml(&a.to_xml().unwrap()).unwrap();
    assert_eq!(parsed.content_guid(), a.content_guid());
}

#[test]
fn guid_and_generation_time_do_not_count() {
    let a = exoskeleton();
    let mut b = a.clone();
    b.guid = "{something-else}".to_owned();
    b.generation_date_and_time = Some("2031-12-31T23:59:59Z".to_owned());
    assert_eq!(a.content_guid(), b.content_guid());
    b.generation_date_and_time = None;
    assert_eq!(a.content_guid(), b.content_guid());
}

#[test]
fn every_change_gives_another_guid() {
    let base = exoskeleton();
    let mut variants: Vec<(&str, ModelDescription)> = Vec::new();
    let mut change = |what: &'static str, f: &dyn Fn(&mut ModelDescription)| {
        let mut md = base.clone();
        f(&mut md);
        assert_ne!(md, base, "{what} changed nothing");
        variants.push((what, md));
    };
    change("name", &|md| {
        md.model_variables[4].name = "phi[99]".to_owned()
    });
    change("value reference", &|md| {
        md.model_variables[4].value_reference = 999
    });
    change("start", &|md| {
        if let VariableKind::Real { start, .. } = &mut md.model_variables[4].kind {
            *start = Some(start.unwrap() + 1e-12);
        }
    });
    change("unit", &|md| {
        if let VariableKind::Real { unit, .. } = &mut md.model_variables[4].kind {
            *unit = Some("m".to_owned());
        }
    });
    change("causality", &|md| {
        md.model_variables[4].causality = Causality::Local
    });
    change("variability", &|md| {
        md.model_variables[32].variability = Variability::Discrete
    });
    change("initial", &|md| md.model_variables[4].initial = None);
    change("description", &|md| {
        md.model_variables[4].description = None
    });
    change("type", &|md| {
        md.model_variables[36].kind = VariableKind::Integer {
            declared_type: None,
            min: None,
            max: None,
            start: Some(1),
        }
    });
    change("order", &|md| md.model_variables.swap(23, 24));
    change("added variable", &|md| {
        md.model_variables.push(var(
            "extra",
            500,
            Causality::Local,
            Variability::Continuous,
            None,
            real(None, None),
        ))
    });
    change("removed variable", &|md| {
        md.model_variables.pop();
    });
    change("dependency", &|md| {
        md.model_structure.outputs[0].dependencies = None;
    });
    change("dependency kind", &|md| {
        md.model_structure.outputs[0].dependencies.as_mut().unwrap()[0].kind =
            DependencyKind::Dependent;
    });
    change("display unit factor", &|md| {
        md.unit_definitions[1].display_units[0].factor = 57.3;
    });
    change("model name", &|md| md.model_name = "Other".to_owned());
    change("model identifier", &|md| {
        md.co_simulation.as_mut().unwrap().model_identifier = "other".to_owned()
    });
    change("model exchange", &|md| {
        md.model_exchange = Some(model_exchange("Small"));
    });
    change("capability flag", &|md| {
        md.co_simulation.as_mut().unwrap().can_serialize_fmu_state = false
    });
    change("default experiment", &|md| {
        md.default_experiment.as_mut().unwrap().step_size = Some(2e-3)
    });
    change("version", &|md| md.version = Some("0.1.1".to_owned()));

    let mut guids = HashSet::new();
    guids.insert(base.content_guid());
    for (what, md) in &variants {
        let guid = md.content_guid();
        assert!(guids.insert(guid.clone()), "{what}: {guid} is not new");
    }
}

#[test]
fn unwritable_descriptions_still_have_a_guid() {
    let mut md = small();
    md.model_variables[1].kind = real(Some("m"), Some(f64::NAN));
    assert!(md.to_xml().is_err());
    let nan = md.content_guid();
    md.model_variables[1].kind = real(Some("m"), Some(f64::INFINITY));
    let inf = md.content_guid();
    assert!(is_guid(&nan) && is_guid(&inf));
    assert_ne!(nan, inf);
    assert_ne!(nan, small().content_guid());
}

#[test]
fn different_models_different_guids() {
    assert_ne!(small().content_guid(), exoskeleton().content_guid());
    let empty = ModelDescription::default();
    assert_ne!(empty.content_guid(), small().content_guid());
}
