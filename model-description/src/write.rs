//! The writer: `ModelDescription` -> modelDescription.xml, with quick-xml.

use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, BytesText, Event};
use quick_xml::Writer;

use crate::{
    BaseUnit, CoSimulation, DefaultExperiment, Error, LogCategory, ModelDescription, ModelExchange,
    ModelStructure, ScalarVariable, SimpleType, SimpleTypeKind, Unit, Unknown, VariableKind,
};

/// What the XML is written for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Mode {
    /// The real document: non-finite numbers and unrepresentable characters are errors.
    Document,
    /// The input of the content hash: `guid` empty, `generationDateAndTime` left out, and
    /// nothing fails (non-finite numbers are written as NaN/INF, characters as they are), so
    /// the hash is defined for every description.
    Hash,
}

pub(crate) fn to_xml(md: &ModelDescription, mode: Mode) -> Result<String, Error> {
    let mut out = Out::document(mode)?;
    write_root(&mut out, md)?;
    out.finish()
}

/// A UTF-8 XML document being written, indented by two spaces.
pub(crate) struct Out {
    writer: Writer<Vec<u8>>,
    mode: Mode,
}

impl Out {
    /// A document with its XML declaration written.
    pub(crate) fn document(mode: Mode) -> Result<Out, Error> {
        let mut out = Out {
            writer: Writer::new_with_indent(Vec::new(), b' ', 2),
            mode,
        };
        out.event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
        Ok(out)
    }

    /// The document text, ending with a newline.
    pub(crate) fn finish(self) -> Result<String, Error> {
        let mut bytes = self.writer.into_inner();
        bytes.push(b'\n');
        // Everything written comes from `&str`s and ASCII markup.
        String::from_utf8(bytes).map_err(|e| Error::Write(e.to_string()))
    }

    fn event(&mut self, event: Event<'_>) -> Result<(), Error> {
        self.writer
            .write_event(event)
            .map_err(|e| Error::Write(e.to_string()))
    }

    pub(crate) fn attrs(&self, element: &'static str, context: String) -> Attrs {
        Attrs {
            element,
            context,
            list: Vec::new(),
            mode: self.mode,
        }
    }

    pub(crate) fn start(&mut self, attrs: &Attrs) -> Result<(), Error> {
        self.event(Event::Start(attrs.to_start()))
    }

    pub(crate) fn empty(&mut self, attrs: &Attrs) -> Result<(), Error> {
        self.event(Event::Empty(attrs.to_start()))
    }

    pub(crate) fn start_plain(&mut self, name: &'static str) -> Result<(), Error> {
        self.event(Event::Start(BytesStart::new(name)))
    }

    pub(crate) fn empty_plain(&mut self, name: &'static str) -> Result<(), Error> {
        self.event(Event::Empty(BytesStart::new(name)))
    }

    pub(crate) fn end(&mut self, name: &'static str) -> Result<(), Error> {
        self.event(Event::End(BytesEnd::new(name)))
    }

    fn comment(&mut self, text: String) -> Result<(), Error> {
        // Only used with digits and spaces: nothing to escape, no "--".
        self.event(Event::Comment(BytesText::from_escaped(text)))
    }
}

/// The attributes of one element, in the order they are added.
pub(crate) struct Attrs {
    element: &'static str,
    /// Human-readable location for error messages, e.g. `ScalarVariable "phi"`.
    context: String,
    list: Vec<(&'static str, String)>,
    mode: Mode,
}

impl Attrs {
    fn to_start(&self) -> BytesStart<'static> {
        let mut start = BytesStart::new(self.element);
        for (key, value) in &self.list {
            // quick-xml escapes < > & ' " and tab/LF/CR (as character references, so they
            // survive attribute-value normalization on the way back).
            start.push_attribute((*key, value.as_str()));
        }
        start
    }

    fn field(&self, key: &str) -> String {
        if self.context.is_empty() {
            format!("<{}> attribute {key}", self.element)
        } else {
            format!("{} <{}> attribute {key}", self.context, self.element)
        }
    }

    pub(crate) fn str(&mut self, key: &'static str, value: &str) -> Result<(), Error> {
        if self.mode == Mode::Document {
            if let Some(c) = value.chars().find(|&c| !is_xml10_char(c)) {
                return Err(Error::InvalidCharacter {
                    field: self.field(key),
                    code: u32::from(c),
                });
            }
        }
        self.list.push((key, value.to_owned()));
        Ok(())
    }

    pub(crate) fn opt_str(&mut self, key: &'static str, value: Option<&str>) -> Result<(), Error> {
        match value {
            Some(v) => self.str(key, v),
            None => Ok(()),
        }
    }

    pub(crate) fn bool(&mut self, key: &'static str, value: bool) {
        self.list
            .push((key, if value { "true" } else { "false" }.to_owned()));
    }

    pub(crate) fn display(&mut self, key: &'static str, value: impl std::fmt::Display) {
        self.list.push((key, value.to_string()));
    }

    pub(crate) fn f64(&mut self, key: &'static str, value: f64) -> Result<(), Error> {
        let text = match format_f64(value) {
            Some(text) => text,
            None if self.mode == Mode::Hash => format!("{value}"),
            None => {
                return Err(Error::NonFiniteNumber {
                    field: self.field(key),
                    value,
                })
            }
        };
        self.list.push((key, text));
        Ok(())
    }

    pub(crate) fn opt_f64(&mut self, key: &'static str, value: Option<f64>) -> Result<(), Error> {
        match value {
            Some(v) => self.f64(key, v),
            None => Ok(()),
        }
    }

    pub(crate) fn opt_display(&mut self, key: &'static str, value: Option<impl std::fmt::Display>) {
        if let Some(v) = value {
            self.display(key, v);
        }
    }
}

/// Characters of XML 1.0 (`Char` production): tab, LF, CR, U+0020..U+D7FF, U+E000..U+FFFD,
/// U+10000..U+10FFFF (Rust strings hold no surrogates).
pub(crate) fn is_xml10_char(c: char) -> bool {
    matches!(c, '\t' | '\n' | '\r' | '\u{20}'..='\u{D7FF}' | '\u{E000}'..='\u{FFFD}' | '\u{10000}'..)
}

/// Shortest text that parses back to the identical `f64` (Rust's `{:?}`: `1.0`, `0.001`,
/// `1e-7`, `1.5e300`), all valid xs:double. `None` for NaN and infinities.
pub(crate) fn format_f64(value: f64) -> Option<String> {
    value.is_finite().then(|| format!("{value:?}"))
}

fn write_root(out: &mut Out, md: &ModelDescription) -> Result<(), Error> {
    let mut a = out.attrs("fmiModelDescription", String::new());
    a.str("fmiVersion", &md.fmi_version)?;
    a.str("modelName", &md.model_name)?;
    match out.mode {
        Mode::Document => a.str("guid", &md.guid)?,
        Mode::Hash => a.str("guid", "")?,
    }
    a.opt_str("description", md.description.as_deref())?;
    a.opt_str("author", md.author.as_deref())?;
    a.opt_str("version", md.version.as_deref())?;
    a.opt_str("copyright", md.copyright.as_deref())?;
    a.opt_str("license", md.license.as_deref())?;
    a.opt_str("generationTool", md.generation_tool.as_deref())?;
    if out.mode == Mode::Document {
        a.opt_str(
            "generationDateAndTime",
            md.generation_date_and_time.as_deref(),
        )?;
    }
    a.display("variableNamingConvention", md.variable_naming_convention);
    a.display("numberOfEventIndicators", md.number_of_event_indicators);
    out.start(&a)?;

    // The schema's sequence: ModelExchange before CoSimulation.
    if let Some(me) = &md.model_exchange {
        write_model_exchange(out, me)?;
    }
    if let Some(cs) = &md.co_simulation {
        write_co_simulation(out, cs)?;
    }
    write_unit_definitions(out, &md.unit_definitions)?;
    if !md.type_definitions.is_empty() {
        out.start_plain("TypeDefinitions")?;
        for simple_type in &md.type_definitions {
            write_simple_type(out, simple_type)?;
        }
        out.end("TypeDefinitions")?;
    }
    write_log_categories(out, &md.log_categories)?;
    if let Some(experiment) = &md.default_experiment {
        write_default_experiment(out, experiment)?;
    }
    if md.model_variables.is_empty() {
        out.empty_plain("ModelVariables")?;
    } else {
        out.start_plain("ModelVariables")?;
        for (index, variable) in (1u64..).zip(&md.model_variables) {
            out.comment(format!(" index {index} "))?;
            write_variable(out, variable)?;
        }
        out.end("ModelVariables")?;
    }
    write_model_structure(out, &md.model_structure)?;
    out.end("fmiModelDescription")
}

/// `<UnitDefinitions>`, left out when there are no units (the schema requires at least one
/// `<Unit>` in it). The same in FMI 2.0 and 3.0.
pub(crate) fn write_unit_definitions(out: &mut Out, units: &[Unit]) -> Result<(), Error> {
    if units.is_empty() {
        return Ok(());
    }
    out.start_plain("UnitDefinitions")?;
    for unit in units {
        write_unit(out, unit)?;
    }
    out.end("UnitDefinitions")
}

/// `<LogCategories>`, left out when there are none (the schema requires at least one
/// `<Category>` in it). The same in FMI 2.0 and 3.0.
pub(crate) fn write_log_categories(out: &mut Out, categories: &[LogCategory]) -> Result<(), Error> {
    if categories.is_empty() {
        return Ok(());
    }
    out.start_plain("LogCategories")?;
    for category in categories {
        let mut a = out.attrs("Category", format!("log category {:?}", category.name));
        a.str("name", &category.name)?;
        a.opt_str("description", category.description.as_deref())?;
        out.empty(&a)?;
    }
    out.end("LogCategories")
}

fn write_model_exchange(out: &mut Out, me: &ModelExchange) -> Result<(), Error> {
    let mut a = out.attrs("ModelExchange", String::new());
    a.str("modelIdentifier", &me.model_identifier)?;
    a.bool("needsExecutionTool", me.needs_execution_tool);
    a.bool(
        "completedIntegratorStepNotNeeded",
        me.completed_integrator_step_not_needed,
    );
    a.bool(
        "canBeInstantiatedOnlyOncePerProcess",
        me.can_be_instantiated_only_once_per_process,
    );
    a.bool(
        "canNotUseMemoryManagementFunctions",
        me.can_not_use_memory_management_functions,
    );
    a.bool("canGetAndSetFMUstate", me.can_get_and_set_fmu_state);
    a.bool("canSerializeFMUstate", me.can_serialize_fmu_state);
    a.bool(
        "providesDirectionalDerivative",
        me.provides_directional_derivative,
    );
    out.empty(&a)
}

fn write_co_simulation(out: &mut Out, cs: &CoSimulation) -> Result<(), Error> {
    let mut a = out.attrs("CoSimulation", String::new());
    a.str("modelIdentifier", &cs.model_identifier)?;
    a.bool("needsExecutionTool", cs.needs_execution_tool);
    a.bool(
        "canHandleVariableCommunicationStepSize",
        cs.can_handle_variable_communication_step_size,
    );
    a.bool("canInterpolateInputs", cs.can_interpolate_inputs);
    a.display("maxOutputDerivativeOrder", cs.max_output_derivative_order);
    a.bool("canRunAsynchronuously", cs.can_run_asynchronuously);
    a.bool(
        "canBeInstantiatedOnlyOncePerProcess",
        cs.can_be_instantiated_only_once_per_process,
    );
    a.bool(
        "canNotUseMemoryManagementFunctions",
        cs.can_not_use_memory_management_functions,
    );
    a.bool("canGetAndSetFMUstate", cs.can_get_and_set_fmu_state);
    a.bool("canSerializeFMUstate", cs.can_serialize_fmu_state);
    a.bool(
        "providesDirectionalDerivative",
        cs.provides_directional_derivative,
    );
    out.empty(&a)
}

fn write_unit(out: &mut Out, unit: &Unit) -> Result<(), Error> {
    let context = format!("unit {:?}", unit.name);
    let mut a = out.attrs("Unit", context.clone());
    a.str("name", &unit.name)?;
    if unit.base_unit.is_none() && unit.display_units.is_empty() {
        return out.empty(&a);
    }
    out.start(&a)?;
    if let Some(base) = &unit.base_unit {
        write_base_unit(out, base, &context)?;
    }
    for display in &unit.display_units {
        let mut a = out.attrs("DisplayUnit", context.clone());
        a.str("name", &display.name)?;
        if display.factor != 1.0 {
            a.f64("factor", display.factor)?;
        }
        if display.offset != 0.0 {
            a.f64("offset", display.offset)?;
        }
        out.empty(&a)?;
    }
    out.end("Unit")
}

fn write_base_unit(out: &mut Out, base: &BaseUnit, context: &str) -> Result<(), Error> {
    let mut a = out.attrs("BaseUnit", context.to_owned());
    for (key, exponent) in [
        ("kg", base.kg),
        ("m", base.m),
        ("s", base.s),
        ("A", base.a),
        ("K", base.k),
        ("mol", base.mol),
        ("cd", base.cd),
        ("rad", base.rad),
    ] {
        if exponent != 0 {
            a.display(key, exponent);
        }
    }
    // `!=` is true for NaN, which then fails in `f64` instead of vanishing.
    if base.factor != 1.0 {
        a.f64("factor", base.factor)?;
    }
    if base.offset != 0.0 {
        a.f64("offset", base.offset)?;
    }
    out.empty(&a)
}

fn write_simple_type(out: &mut Out, simple_type: &SimpleType) -> Result<(), Error> {
    let context = format!("simple type {:?}", simple_type.name);
    let mut a = out.attrs("SimpleType", context.clone());
    a.str("name", &simple_type.name)?;
    a.opt_str("description", simple_type.description.as_deref())?;
    out.start(&a)?;
    match &simple_type.kind {
        SimpleTypeKind::Real {
            quantity,
            unit,
            display_unit,
            min,
            max,
        } => {
            let mut a = out.attrs("Real", context);
            a.opt_str("quantity", quantity.as_deref())?;
            a.opt_str("unit", unit.as_deref())?;
            a.opt_str("displayUnit", display_unit.as_deref())?;
            a.opt_f64("min", *min)?;
            a.opt_f64("max", *max)?;
            out.empty(&a)?;
        }
        SimpleTypeKind::Integer { quantity, min, max } => {
            let mut a = out.attrs("Integer", context);
            a.opt_str("quantity", quantity.as_deref())?;
            a.opt_display("min", *min);
            a.opt_display("max", *max);
            out.empty(&a)?;
        }
        SimpleTypeKind::Boolean => out.empty_plain("Boolean")?,
        SimpleTypeKind::String => out.empty_plain("String")?,
    }
    out.end("SimpleType")
}

/// `<DefaultExperiment>`, the same in FMI 2.0 and 3.0.
pub(crate) fn write_default_experiment(
    out: &mut Out,
    experiment: &DefaultExperiment,
) -> Result<(), Error> {
    let mut a = out.attrs("DefaultExperiment", String::new());
    a.opt_f64("startTime", experiment.start_time)?;
    a.opt_f64("stopTime", experiment.stop_time)?;
    a.opt_f64("tolerance", experiment.tolerance)?;
    a.opt_f64("stepSize", experiment.step_size)?;
    out.empty(&a)
}

fn write_variable(out: &mut Out, variable: &ScalarVariable) -> Result<(), Error> {
    let context = format!("ScalarVariable {:?}", variable.name);
    let mut a = out.attrs("ScalarVariable", context.clone());
    a.str("name", &variable.name)?;
    a.display("valueReference", variable.value_reference);
    a.opt_str("description", variable.description.as_deref())?;
    a.display("causality", variable.causality);
    a.display("variability", variable.variability);
    a.opt_display("initial", variable.initial);
    if let Some(b) = variable.can_handle_multiple_set_per_time_instant {
        a.bool("canHandleMultipleSetPerTimeInstant", b);
    }
    out.start(&a)?;
    match &variable.kind {
        VariableKind::Real {
            declared_type,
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
            let mut a = out.attrs("Real", context);
            a.opt_str("declaredType", declared_type.as_deref())?;
            a.opt_str("quantity", quantity.as_deref())?;
            a.opt_str("unit", unit.as_deref())?;
            a.opt_str("displayUnit", display_unit.as_deref())?;
            if *relative_quantity {
                a.bool("relativeQuantity", true);
            }
            a.opt_f64("min", *min)?;
            a.opt_f64("max", *max)?;
            a.opt_f64("nominal", *nominal)?;
            a.opt_f64("start", *start)?;
            a.opt_display("derivative", *derivative);
            if *reinit {
                a.bool("reinit", true);
            }
            out.empty(&a)?;
        }
        VariableKind::Integer {
            declared_type,
            min,
            max,
            start,
        } => {
            let mut a = out.attrs("Integer", context);
            a.opt_str("declaredType", declared_type.as_deref())?;
            a.opt_display("min", *min);
            a.opt_display("max", *max);
            a.opt_display("start", *start);
            out.empty(&a)?;
        }
        VariableKind::Boolean {
            declared_type,
            start,
        } => {
            let mut a = out.attrs("Boolean", context);
            a.opt_str("declaredType", declared_type.as_deref())?;
            if let Some(b) = start {
                a.bool("start", *b);
            }
            out.empty(&a)?;
        }
        VariableKind::String {
            declared_type,
            start,
        } => {
            let mut a = out.attrs("String", context);
            a.opt_str("declaredType", declared_type.as_deref())?;
            a.opt_str("start", start.as_deref())?;
            out.empty(&a)?;
        }
    }
    out.end("ScalarVariable")
}

fn write_model_structure(out: &mut Out, structure: &ModelStructure) -> Result<(), Error> {
    let lists = [
        ("Outputs", &structure.outputs),
        ("Derivatives", &structure.derivatives),
        ("InitialUnknowns", &structure.initial_unknowns),
    ];
    if lists.iter().all(|(_, list)| list.is_empty()) {
        return out.empty_plain("ModelStructure");
    }
    out.start_plain("ModelStructure")?;
    // The schema requires at least one <Unknown> in each list element present, so empty lists
    // are left out.
    for (name, list) in lists {
        if list.is_empty() {
            continue;
        }
        out.start_plain(name)?;
        for unknown in list {
            write_unknown(out, name, unknown)?;
        }
        out.end(name)?;
    }
    out.end("ModelStructure")
}

fn write_unknown(out: &mut Out, list: &str, unknown: &Unknown) -> Result<(), Error> {
    let mut a = out.attrs("Unknown", format!("ModelStructure/{list}"));
    a.display("index", unknown.index);
    if let Some(dependencies) = &unknown.dependencies {
        // Both attributes from the one list: they cannot differ in length. Single spaces,
        // because some importers split on " ".
        let indices: Vec<String> = dependencies.iter().map(|d| d.index.to_string()).collect();
        let kinds: Vec<&str> = dependencies.iter().map(|d| d.kind.as_str()).collect();
        a.display("dependencies", indices.join(" "));
        a.display("dependenciesKind", kinds.join(" "));
    }
    out.empty(&a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_are_shortest_round_trip() {
        for v in [
            0.0,
            -0.0,
            1.0,
            -1.5,
            0.1,
            1e-7,
            1e-300,
            5e-324,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            57.29577951308232,
            std::f64::consts::PI,
            123_456_789.123_456_79,
            1e16,
            1e22,
        ] {
            let text = format_f64(v).unwrap();
            let back: f64 = text.parse().unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{v} written as {text}");
            assert!(
                text.bytes()
                    .all(|b| b.is_ascii_digit() || matches!(b, b'-' | b'.' | b'e')),
                "{text} is not a plain xs:double"
            );
        }
        assert_eq!(format_f64(1.0).unwrap(), "1.0");
        assert_eq!(format_f64(1e-7).unwrap(), "1e-7");
        assert_eq!(format_f64(f64::NAN), None);
        assert_eq!(format_f64(f64::INFINITY), None);
        assert_eq!(format_f64(f64::NEG_INFINITY), None);
    }

    #[test]
    fn xml_chars() {
        assert!(is_xml10_char('a'));
        assert!(is_xml10_char('\n'));
        assert!(is_xml10_char('\u{10FFFF}'));
        assert!(is_xml10_char('é'));
        assert!(!is_xml10_char('\u{0}'));
        assert!(!is_xml10_char('\u{1B}'));
        assert!(!is_xml10_char('\u{FFFE}'));
        assert!(!is_xml10_char('\u{FFFF}'));
    }
}
