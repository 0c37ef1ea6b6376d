//! The parser: modelDescription.xml -> `ModelDescription`, with quick-xml.
//!
//! The document is first read into a small element tree (names, unescaped attributes, byte
//! positions), checking well-formedness; the tree is then mapped onto the types. Elements and
//! attributes that are not modelled are skipped.

use quick_xml::escape::resolve_xml_entity;
use quick_xml::events::{BytesStart, Event};
use quick_xml::{Reader, XmlVersion};

use crate::{
    BaseUnit, Causality, CoSimulation, DefaultExperiment, Dependency, DependencyKind, DisplayUnit,
    Error, Initial, LogCategory, ModelDescription, ModelExchange, ModelStructure, ScalarVariable,
    SimpleType, SimpleTypeKind, Unit, Unknown, Variability, VariableKind, VariableNamingConvention,
};

/// An element of the tree: name, attributes in document order (unescaped, normalized),
/// child elements, byte offset of its `<`.
#[derive(Debug)]
struct Element {
    name: String,
    attributes: Vec<(String, String)>,
    children: Vec<Element>,
    position: u64,
}

pub(crate) fn from_xml(xml: &str) -> Result<ModelDescription, Error> {
    let root = read_tree(xml)?;
    if root.name != "fmiModelDescription" {
        return Err(Error::UnexpectedRoot {
            found: root.name,
            position: root.position,
        });
    }
    model_description(&root)
}

// ------------------------------------------------------------------------------------------
// Tree building
// ------------------------------------------------------------------------------------------

fn xml_error(position: u64, message: impl Into<String>) -> Error {
    Error::Xml {
        position,
        message: message.into(),
    }
}

fn read_tree(xml: &str) -> Result<Element, Error> {
    let mut reader = Reader::from_str(xml);
    {
        let config = reader.config_mut();
        config.trim_text(false);
        config.check_end_names = true;
        config.allow_unmatched_ends = false;
        config.allow_dangling_amp = false;
        config.check_comments = true;
    }
    let mut stack: Vec<Element> = Vec::new();
    let mut root: Option<Element> = None;

    loop {
        let position = reader.buffer_position();
        let event = reader
            .read_event()
            .map_err(|e| xml_error(reader.error_position(), e.to_string()))?;
        match event {
            Event::Start(start) => {
                check_single_root(&root, &stack, &start, position)?;
                stack.push(element(&start, position)?);
            }
            Event::Empty(start) => {
                check_single_root(&root, &stack, &start, position)?;
                let element = element(&start, position)?;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(element),
                    None => root = Some(element),
                }
            }
            Event::End(_) => {
                // quick-xml has checked that the name matches the open element.
                let element = stack
                    .pop()
                    .ok_or_else(|| xml_error(position, "end tag without start tag"))?;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(element),
                    None => root = Some(element),
                }
            }
            Event::Text(text) => {
                if stack.is_empty()
                    && !text
                        .xml10_content()
                        .chars()
                        .all(|c| c.is_ascii_whitespace())
                {
                    return Err(xml_error(position, "text outside the root element"));
                }
            }
            Event::CData(_) => {
                if stack.is_empty() {
                    return Err(xml_error(position, "CDATA outside the root element"));
                }
            }
            Event::GeneralRef(reference) => {
                if stack.is_empty() {
                    return Err(xml_error(position, "reference outside the root element"));
                }
                if reference.is_char_ref() {
                    reference
                        .resolve_char_ref()
                        .map_err(|e| xml_error(position, e.to_string()))?;
                } else if resolve_xml_entity(&reference).is_none() {
                    return Err(xml_error(
                        position,
                        format!("undefined entity &{};", &*reference),
                    ));
                }
            }
            Event::Decl(_) | Event::PI(_) | Event::Comment(_) | Event::DocType(_) => {}
            Event::Eof => break,
        }
    }

    if let Some(open) = stack.last() {
        return Err(xml_error(
            xml.len() as u64,
            format!(
                "unexpected end of document: <{}> opened at byte {} is not closed",
                open.name, open.position
            ),
        ));
    }
    root.ok_or_else(|| xml_error(0, "no root element"))
}

fn check_single_root(
    root: &Option<Element>,
    stack: &[Element],
    start: &BytesStart<'_>,
    position: u64,
) -> Result<(), Error> {
    if stack.is_empty() && root.is_some() {
        return Err(xml_error(
            position,
            format!("second root element <{}>", start.name().0),
        ));
    }
    Ok(())
}

fn element(start: &BytesStart<'_>, position: u64) -> Result<Element, Error> {
    let name = start.name().0.to_owned();
    let mut attributes = Vec::new();
    for attribute in start.attributes() {
        let attribute = attribute.map_err(|e| xml_error(position, format!("in <{name}>: {e}")))?;
        let value = attribute
            .normalized_value(XmlVersion::Implicit1_0)
            .map_err(|e| {
                xml_error(
                    position,
                    format!("in <{name}> attribute {}: {e}", attribute.key.0),
                )
            })?;
        attributes.push((attribute.key.0.to_owned(), value.into_owned()));
    }
    Ok(Element {
        name,
        attributes,
        children: Vec::new(),
        position,
    })
}

// ------------------------------------------------------------------------------------------
// Attribute access
// ------------------------------------------------------------------------------------------

impl Element {
    fn attr(&self, key: &str) -> Option<&str> {
        self.attributes
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    fn required(&self, key: &str) -> Result<&str, Error> {
        self.attr(key).ok_or_else(|| Error::MissingAttribute {
            element: self.name.clone(),
            attribute: key.to_owned(),
            position: self.position,
        })
    }

    fn invalid(&self, key: &str, value: &str, expected: &str) -> Error {
        Error::InvalidAttribute {
            element: self.name.clone(),
            attribute: key.to_owned(),
            value: value.to_owned(),
            expected: expected.to_owned(),
            position: self.position,
        }
    }

    fn string(&self, key: &str) -> Option<String> {
        self.attr(key).map(str::to_owned)
    }

    /// An optional attribute parsed with `parse`.
    fn parsed<T>(
        &self,
        key: &str,
        parse: impl Fn(&str) -> Option<T>,
        expected: &str,
    ) -> Result<Option<T>, Error> {
        match self.attr(key) {
            None => Ok(None),
            Some(text) => parse(text)
                .map(Some)
                .ok_or_else(|| self.invalid(key, text, expected)),
        }
    }

    fn required_parsed<T>(
        &self,
        key: &str,
        parse: impl Fn(&str) -> Option<T>,
        expected: &str,
    ) -> Result<T, Error> {
        let text = self.required(key)?;
        parse(text).ok_or_else(|| self.invalid(key, text, expected))
    }

    fn f64(&self, key: &str) -> Result<Option<f64>, Error> {
        self.parsed(key, parse_f64, "a number (xs:double)")
    }

    fn i32(&self, key: &str) -> Result<Option<i32>, Error> {
        self.parsed(key, parse_int::<i32>, "a 32-bit integer")
    }

    fn u32(&self, key: &str) -> Result<Option<u32>, Error> {
        self.parsed(key, parse_int::<u32>, "an unsigned 32-bit integer")
    }

    fn bool(&self, key: &str) -> Result<Option<bool>, Error> {
        self.parsed(key, parse_bool, "true or false")
    }

    fn flag(&self, key: &str) -> Result<bool, Error> {
        Ok(self.bool(key)?.unwrap_or(false))
    }

    fn child(&self, name: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.name == name)
    }

    fn children_named<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Element> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }

    fn required_child(&self, name: &str) -> Result<&Element, Error> {
        self.child(name).ok_or_else(|| Error::MissingElement {
            parent: self.name.clone(),
            element: name.to_owned(),
            position: self.position,
        })
    }
}

/// xs:double: optional sign, digits with an optional fraction, optional exponent; or INF,
/// -INF, NaN. Surrounding whitespace is allowed (the type's whiteSpace facet is collapse).
/// Rust-only spellings (`inf`, `infinity`, `nan`) are rejected.
fn parse_f64(text: &str) -> Option<f64> {
    let text = text.trim_matches(|c: char| c.is_ascii_whitespace());
    match text {
        "INF" | "+INF" => return Some(f64::INFINITY),
        "-INF" => return Some(f64::NEG_INFINITY),
        "NaN" => return Some(f64::NAN),
        _ => {}
    }
    let bytes = text.as_bytes();
    let mut i = 0;
    if matches!(bytes.first(), Some(b'+' | b'-')) {
        i += 1;
    }
    let int_digits = bytes[i..].iter().take_while(|b| b.is_ascii_digit()).count();
    i += int_digits;
    let mut frac_digits = 0;
    if bytes.get(i) == Some(&b'.') {
        i += 1;
        frac_digits = bytes[i..].iter().take_while(|b| b.is_ascii_digit()).count();
        i += frac_digits;
    }
    if int_digits + frac_digits == 0 {
        return None;
    }
    if matches!(bytes.get(i), Some(b'e' | b'E')) {
        i += 1;
        if matches!(bytes.get(i), Some(b'+' | b'-')) {
            i += 1;
        }
        let exp_digits = bytes[i..].iter().take_while(|b| b.is_ascii_digit()).count();
        if exp_digits == 0 {
            return None;
        }
        i += exp_digits;
    }
    if i != bytes.len() {
        return None;
    }
    text.parse().ok()
}

/// xs:int / xs:unsignedInt: optional sign and decimal digits, in range.
fn parse_int<T: std::str::FromStr>(text: &str) -> Option<T> {
    let text = text.trim_matches(|c: char| c.is_ascii_whitespace());
    let digits = text.strip_prefix(['+', '-']).unwrap_or(text);
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    text.parse().ok()
}

/// xs:boolean: true, false, 1, 0.
fn parse_bool(text: &str) -> Option<bool> {
    match text.trim_matches(|c: char| c.is_ascii_whitespace()) {
        "true" | "1" => Some(true),
        "false" | "0" => Some(false),
        _ => None,
    }
}

// ------------------------------------------------------------------------------------------
// Mapping onto the types
// ------------------------------------------------------------------------------------------

fn model_description(root: &Element) -> Result<ModelDescription, Error> {
    let fmi_version = root.required("fmiVersion")?;
    if fmi_version.trim() != "2.0" && !fmi_version.trim().starts_with("2.0.") {
        return Err(Error::UnsupportedVersion {
            version: fmi_version.to_owned(),
            position: root.position,
        });
    }
    let mut md = ModelDescription {
        fmi_version: fmi_version.to_owned(),
        model_name: root.required("modelName")?.to_owned(),
        guid: root.required("guid")?.to_owned(),
        description: root.string("description"),
        author: root.string("author"),
        version: root.string("version"),
        copyright: root.string("copyright"),
        license: root.string("license"),
        generation_tool: root.string("generationTool"),
        generation_date_and_time: root.string("generationDateAndTime"),
        variable_naming_convention: root
            .parsed(
                "variableNamingConvention",
                VariableNamingConvention::from_xml_str,
                VariableNamingConvention::EXPECTED,
            )?
            .unwrap_or_default(),
        number_of_event_indicators: root.u32("numberOfEventIndicators")?.unwrap_or(0),
        ..ModelDescription::default()
    };

    if let Some(me) = root.child("ModelExchange") {
        md.model_exchange = Some(model_exchange(me)?);
    }
    if let Some(cs) = root.child("CoSimulation") {
        md.co_simulation = Some(co_simulation(cs)?);
    }
    if let Some(units) = root.child("UnitDefinitions") {
        md.unit_definitions = units
            .children_named("Unit")
            .map(unit)
            .collect::<Result<_, _>>()?;
    }
    if let Some(types) = root.child("TypeDefinitions") {
        for element in types.children_named("SimpleType") {
            if let Some(simple_type) = simple_type(element)? {
                md.type_definitions.push(simple_type);
            }
        }
    }
    if let Some(categories) = root.child("LogCategories") {
        md.log_categories = categories
            .children_named("Category")
            .map(|c| {
                Ok(LogCategory {
                    name: c.required("name")?.to_owned(),
                    description: c.string("description"),
                })
            })
            .collect::<Result<_, Error>>()?;
    }
    if let Some(experiment) = root.child("DefaultExperiment") {
        md.default_experiment = Some(DefaultExperiment {
            start_time: experiment.f64("startTime")?,
            stop_time: experiment.f64("stopTime")?,
            tolerance: experiment.f64("tolerance")?,
            step_size: experiment.f64("stepSize")?,
        });
    }
    md.model_variables = root
        .required_child("ModelVariables")?
        .children_named("ScalarVariable")
        .map(scalar_variable)
        .collect::<Result<_, _>>()?;
    md.model_structure = model_structure(root.required_child("ModelStructure")?)?;
    Ok(md)
}

fn model_exchange(e: &Element) -> Result<ModelExchange, Error> {
    Ok(ModelExchange {
        model_identifier: e.required("modelIdentifier")?.to_owned(),
        needs_execution_tool: e.flag("needsExecutionTool")?,
        completed_integrator_step_not_needed: e.flag("completedIntegratorStepNotNeeded")?,
        can_be_instantiated_only_once_per_process: e.flag("canBeInstantiatedOnlyOncePerProcess")?,
        can_not_use_memory_management_functions: e.flag("canNotUseMemoryManagementFunctions")?,
        can_get_and_set_fmu_state: e.flag("canGetAndSetFMUstate")?,
        can_serialize_fmu_state: e.flag("canSerializeFMUstate")?,
        provides_directional_derivative: e.flag("providesDirectionalDerivative")?,
    })
}

fn co_simulation(e: &Element) -> Result<CoSimulation, Error> {
    Ok(CoSimulation {
        model_identifier: e.required("modelIdentifier")?.to_owned(),
        needs_execution_tool: e.flag("needsExecutionTool")?,
        can_handle_variable_communication_step_size: e
            .flag("canHandleVariableCommunicationStepSize")?,
        can_interpolate_inputs: e.flag("canInterpolateInputs")?,
        max_output_derivative_order: e.u32("maxOutputDerivativeOrder")?.unwrap_or(0),
        can_run_asynchronuously: e.flag("canRunAsynchronuously")?,
        can_be_instantiated_only_once_per_process: e.flag("canBeInstantiatedOnlyOncePerProcess")?,
        can_not_use_memory_management_functions: e.flag("canNotUseMemoryManagementFunctions")?,
        can_get_and_set_fmu_state: e.flag("canGetAndSetFMUstate")?,
        can_serialize_fmu_state: e.flag("canSerializeFMUstate")?,
        provides_directional_derivative: e.flag("providesDirectionalDerivative")?,
    })
}

fn unit(e: &Element) -> Result<Unit, Error> {
    let base_unit = match e.child("BaseUnit") {
        None => None,
        Some(b) => Some(BaseUnit {
            kg: b.i32("kg")?.unwrap_or(0),
            m: b.i32("m")?.unwrap_or(0),
            s: b.i32("s")?.unwrap_or(0),
            a: b.i32("A")?.unwrap_or(0),
            k: b.i32("K")?.unwrap_or(0),
            mol: b.i32("mol")?.unwrap_or(0),
            cd: b.i32("cd")?.unwrap_or(0),
            rad: b.i32("rad")?.unwrap_or(0),
            factor: b.f64("factor")?.unwrap_or(1.0),
            offset: b.f64("offset")?.unwrap_or(0.0),
        }),
    };
    let display_units = e
        .children_named("DisplayUnit")
        .map(|d| {
            Ok(DisplayUnit {
                name: d.required("name")?.to_owned(),
                factor: d.f64("factor")?.unwrap_or(1.0),
                offset: d.f64("offset")?.unwrap_or(0.0),
            })
        })
        .collect::<Result<_, Error>>()?;
    Ok(Unit {
        name: e.required("name")?.to_owned(),
        base_unit,
        display_units,
    })
}

/// `None` for an Enumeration type (not modelled, skipped).
fn simple_type(e: &Element) -> Result<Option<SimpleType>, Error> {
    let name = e.required("name")?.to_owned();
    let type_element = e
        .children
        .iter()
        .find(|c| {
            matches!(
                c.name.as_str(),
                "Real" | "Integer" | "Boolean" | "String" | "Enumeration"
            )
        })
        .ok_or_else(|| Error::MissingElement {
            parent: e.name.clone(),
            element: "Real|Integer|Boolean|String|Enumeration".to_owned(),
            position: e.position,
        })?;
    let kind = match type_element.name.as_str() {
        "Real" => SimpleTypeKind::Real {
            quantity: type_element.string("quantity"),
            unit: type_element.string("unit"),
            display_unit: type_element.string("displayUnit"),
            min: type_element.f64("min")?,
            max: type_element.f64("max")?,
        },
        "Integer" => SimpleTypeKind::Integer {
            quantity: type_element.string("quantity"),
            min: type_element.i32("min")?,
            max: type_element.i32("max")?,
        },
        "Boolean" => SimpleTypeKind::Boolean,
        "String" => SimpleTypeKind::String,
        _ => return Ok(None),
    };
    Ok(Some(SimpleType {
        name,
        description: e.string("description"),
        kind,
    }))
}

fn scalar_variable(e: &Element) -> Result<ScalarVariable, Error> {
    let name = e.required("name")?.to_owned();
    let value_reference = e.required_parsed(
        "valueReference",
        parse_int::<u32>,
        "an unsigned 32-bit integer",
    )?;
    let type_element = e
        .children
        .iter()
        .find(|c| {
            matches!(
                c.name.as_str(),
                "Real" | "Integer" | "Boolean" | "String" | "Enumeration"
            )
        })
        .ok_or_else(|| Error::MissingElement {
            parent: format!("{} name=\"{name}\"", e.name),
            element: "Real|Integer|Boolean|String".to_owned(),
            position: e.position,
        })?;
    let t = type_element;
    let kind = match t.name.as_str() {
        "Real" => VariableKind::Real {
            declared_type: t.string("declaredType"),
            quantity: t.string("quantity"),
            unit: t.string("unit"),
            display_unit: t.string("displayUnit"),
            relative_quantity: t.flag("relativeQuantity")?,
            min: t.f64("min")?,
            max: t.f64("max")?,
            nominal: t.f64("nominal")?,
            start: t.f64("start")?,
            derivative: t.u32("derivative")?,
            reinit: t.flag("reinit")?,
        },
        "Integer" => VariableKind::Integer {
            declared_type: t.string("declaredType"),
            min: t.i32("min")?,
            max: t.i32("max")?,
            start: t.i32("start")?,
        },
        "Boolean" => VariableKind::Boolean {
            declared_type: t.string("declaredType"),
            start: t.bool("start")?,
        },
        "String" => VariableKind::String {
            declared_type: t.string("declaredType"),
            start: t.string("start"),
        },
        _ => {
            return Err(Error::Unsupported {
                element: e.name.clone(),
                message: format!(
                    "variable \"{name}\" is an Enumeration, which this crate does not model"
                ),
                position: e.position,
            })
        }
    };
    let default_variability = match kind {
        VariableKind::Real { .. } => Variability::Continuous,
        _ => Variability::Discrete,
    };
    Ok(ScalarVariable {
        name,
        value_reference,
        description: e.string("description"),
        causality: e
            .parsed("causality", Causality::from_xml_str, Causality::EXPECTED)?
            .unwrap_or_default(),
        variability: e
            .parsed(
                "variability",
                Variability::from_xml_str,
                Variability::EXPECTED,
            )?
            .unwrap_or(default_variability),
        initial: e.parsed("initial", Initial::from_xml_str, Initial::EXPECTED)?,
        can_handle_multiple_set_per_time_instant: e.bool("canHandleMultipleSetPerTimeInstant")?,
        kind,
    })
}

fn model_structure(e: &Element) -> Result<ModelStructure, Error> {
    let list = |name: &str| -> Result<Vec<Unknown>, Error> {
        match e.child(name) {
            None => Ok(Vec::new()),
            Some(list) => list.children_named("Unknown").map(unknown).collect(),
        }
    };
    Ok(ModelStructure {
        outputs: list("Outputs")?,
        derivatives: list("Derivatives")?,
        initial_unknowns: list("InitialUnknowns")?,
    })
}

fn unknown(e: &Element) -> Result<Unknown, Error> {
    let index = e.required_parsed("index", parse_int::<u32>, "an unsigned 32-bit integer")?;
    let indices = e.parsed(
        "dependencies",
        |text| {
            text.split_ascii_whitespace()
                .map(parse_int::<u32>)
                .collect::<Option<Vec<u32>>>()
        },
        "a space-separated list of unsigned integers",
    )?;
    let kinds = e.parsed(
        "dependenciesKind",
        |text| {
            text.split_ascii_whitespace()
                .map(DependencyKind::from_xml_str)
                .collect::<Option<Vec<DependencyKind>>>()
        },
        &format!("a space-separated list, each {}", DependencyKind::EXPECTED),
    )?;
    let dependencies = match (indices, kinds) {
        (None, None) => None,
        (None, Some(_)) => {
            return Err(Error::MissingAttribute {
                element: e.name.clone(),
                attribute: "dependencies (required with dependenciesKind)".to_owned(),
                position: e.position,
            })
        }
        // Without dependenciesKind every dependency is of the kind `dependent`.
        (Some(indices), None) => Some(
            indices
                .into_iter()
                .map(|index| Dependency {
                    index,
                    kind: DependencyKind::Dependent,
                })
                .collect(),
        ),
        (Some(indices), Some(kinds)) => {
            if indices.len() != kinds.len() {
                return Err(e.invalid(
                    "dependenciesKind",
                    e.attr("dependenciesKind").unwrap_or_default(),
                    &format!(
                        "as many entries as dependencies ({}), found {}",
                        indices.len(),
                        kinds.len()
                    ),
                ));
            }
            Some(
                indices
                    .into_iter()
                    .zip(kinds)
                    .map(|(index, kind)| Dependency { index, kind })
                    .collect(),
            )
        }
    };
    Ok(Unknown {
        index,
        dependencies,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xs_double() {
        assert_eq!(parse_f64("1"), Some(1.0));
        assert_eq!(parse_f64("1.0"), Some(1.0));
        assert_eq!(parse_f64(" -1.5e-3 "), Some(-1.5e-3));
        assert_eq!(parse_f64(".5"), Some(0.5));
        assert_eq!(parse_f64("5."), Some(5.0));
        assert_eq!(parse_f64("+2E10"), Some(2e10));
        assert_eq!(parse_f64("INF"), Some(f64::INFINITY));
        assert_eq!(parse_f64("-INF"), Some(f64::NEG_INFINITY));
        assert!(parse_f64("NaN").unwrap().is_nan());
        for bad in [
            "", ".", "1.2.3", "abc", "1e", "1e+", "inf", "infinity", "nan", "1,5", "0x10", "1 2",
            "--1",
        ] {
            assert_eq!(parse_f64(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn xs_int_and_bool() {
        assert_eq!(parse_int::<u32>("42"), Some(42));
        assert_eq!(parse_int::<u32>("+42"), Some(42));
        assert_eq!(parse_int::<u32>("-1"), None);
        assert_eq!(parse_int::<u32>("4294967296"), None);
        assert_eq!(parse_int::<i32>("-2147483648"), Some(i32::MIN));
        assert_eq!(parse_int::<i32>("1.0"), None);
        assert_eq!(parse_int::<i32>(""), None);
        assert_eq!(parse_int::<i32>("+"), None);
        assert_eq!(parse_bool("true"), Some(true));
        assert_eq!(parse_bool("0"), Some(false));
        assert_eq!(parse_bool("True"), None);
        assert_eq!(parse_bool("yes"), None);
    }
}
