//! `ModelDescription::validate`: the rules of FMI 2.0 the XML schema does not express.
//!
//! Every message names the variable (by name and 1-based index) or element concerned.

use std::collections::{BTreeSet, HashMap, HashSet};

use crate::names::is_structured_name;
use crate::{
    is_legal_combination, BaseType, Causality, DependencyKind, Initial, ModelDescription,
    ScalarVariable, SimpleTypeKind, Unknown, Variability, VariableKind, VariableNamingConvention,
};

pub(crate) fn validate(md: &ModelDescription) -> Vec<String> {
    let mut v = Validator {
        md,
        problems: Vec::new(),
    };
    v.root();
    v.units_and_types();
    v.log_categories();
    v.default_experiment();
    v.names();
    v.value_references();
    for (index, variable) in (1u32..).zip(&md.model_variables) {
        v.variable(index, variable);
    }
    v.model_structure();
    v.problems
}

/// Outputs with initial approx/calculated, calculated parameters, and the states and
/// derivatives (of ModelStructure/Derivatives) with initial approx/calculated.
pub(crate) fn required_initial_unknowns(md: &ModelDescription) -> Vec<u32> {
    let computed = |v: &ScalarVariable| {
        matches!(
            v.effective_initial(),
            Some(Initial::Approx | Initial::Calculated)
        )
    };
    let mut set = BTreeSet::new();
    for (index, variable) in (1u32..).zip(&md.model_variables) {
        match variable.causality {
            Causality::Output if computed(variable) => {
                set.insert(index);
            }
            Causality::CalculatedParameter => {
                set.insert(index);
            }
            _ => {}
        }
    }
    for unknown in &md.model_structure.derivatives {
        let Some(derivative) = md.variable(unknown.index) else {
            continue;
        };
        if computed(derivative) {
            set.insert(unknown.index);
        }
        if let Some(state_index) = derivative.derivative() {
            if let Some(state) = md.variable(state_index) {
                if computed(state) {
                    set.insert(state_index);
                }
            }
        }
    }
    set.into_iter().collect()
}

struct Validator<'a> {
    md: &'a ModelDescription,
    problems: Vec<String>,
}

fn describe(index: u32, variable: &ScalarVariable) -> String {
    format!("variable {:?} (index {index})", variable.name)
}

impl Validator<'_> {
    fn problem(&mut self, message: String) {
        self.problems.push(message);
    }

    fn n(&self) -> u32 {
        u32::try_from(self.md.model_variables.len()).unwrap_or(u32::MAX)
    }

    fn root(&mut self) {
        let md = self.md;
        if md.fmi_version != "2.0" {
            self.problem(format!(
                "fmiVersion is {:?}, must be \"2.0\"",
                md.fmi_version
            ));
        }
        if md.model_name.is_empty() {
            self.problem("modelName is empty".to_owned());
        }
        if md.guid.is_empty() {
            self.problem("guid is empty".to_owned());
        }
        if md.model_variables.is_empty() {
            self.problem(
                "ModelVariables is empty (the schema requires at least one ScalarVariable)"
                    .to_owned(),
            );
        }
        if md.model_exchange.is_none() && md.co_simulation.is_none() {
            self.problem(
                "no <ModelExchange> or <CoSimulation> element: the FMU implements no interface"
                    .to_owned(),
            );
        }
        if let Some(me) = &md.model_exchange {
            self.interface(
                "ModelExchange",
                &me.model_identifier,
                me.can_get_and_set_fmu_state,
                me.can_serialize_fmu_state,
            );
        }
        if let Some(cs) = &md.co_simulation {
            self.interface(
                "CoSimulation",
                &cs.model_identifier,
                cs.can_get_and_set_fmu_state,
                cs.can_serialize_fmu_state,
            );
        }
    }

    /// The rules shared by `<ModelExchange>` and `<CoSimulation>`: the modelIdentifier names
    /// the shared library and prefixes its functions, so it must be a C identifier; a state
    /// can only be serialized if it can be got.
    fn interface(
        &mut self,
        element: &str,
        model_identifier: &str,
        can_get_and_set_fmu_state: bool,
        can_serialize_fmu_state: bool,
    ) {
        if !is_c_identifier(model_identifier) {
            self.problem(format!(
                "{element} modelIdentifier {model_identifier:?} is not a valid C identifier"
            ));
        }
        if can_serialize_fmu_state && !can_get_and_set_fmu_state {
            self.problem(format!(
                "{element} canSerializeFMUstate=\"true\" requires canGetAndSetFMUstate=\"true\""
            ));
        }
    }

    fn units_and_types(&mut self) {
        let md = self.md;
        let mut unit_names = HashSet::new();
        for unit in &md.unit_definitions {
            if unit.name.is_empty() {
                self.problem("a Unit has an empty name".to_owned());
            }
            if !unit_names.insert(unit.name.as_str()) {
                self.problem(format!("unit {:?} is defined more than once", unit.name));
            }
            if let Some(base) = &unit.base_unit {
                if !base.factor.is_finite() || base.factor == 0.0 || !base.offset.is_finite() {
                    self.problem(format!(
                        "unit {:?}: BaseUnit factor must be finite and non-zero, offset finite",
                        unit.name
                    ));
                }
            }
            let mut display_names = HashSet::new();
            for display in &unit.display_units {
                if display.name.is_empty() {
                    self.problem(format!(
                        "unit {:?}: a DisplayUnit has an empty name",
                        unit.name
                    ));
                }
                if !display_names.insert(display.name.as_str()) {
                    self.problem(format!(
                        "unit {:?}: display unit {:?} is defined more than once",
                        unit.name, display.name
                    ));
                }
                if !display.factor.is_finite()
                    || display.factor == 0.0
                    || !display.offset.is_finite()
                {
                    self.problem(format!(
                        "unit {:?}: display unit {:?} must have a finite non-zero factor and a finite offset",
                        unit.name, display.name
                    ));
                }
            }
        }

        let variable_names: HashSet<&str> =
            md.model_variables.iter().map(|v| v.name.as_str()).collect();
        let mut type_names = HashSet::new();
        for simple_type in &md.type_definitions {
            let what = format!("simple type {:?}", simple_type.name);
            if simple_type.name.is_empty() {
                self.problem("a SimpleType has an empty name".to_owned());
            }
            if !type_names.insert(simple_type.name.as_str()) {
                self.problem(format!("{what} is defined more than once"));
            }
            if variable_names.contains(simple_type.name.as_str()) {
                self.problem(format!(
                    "{what} has the name of a ScalarVariable (not allowed in FMI 2.0)"
                ));
            }
            match &simple_type.kind {
                SimpleTypeKind::Real {
                    unit,
                    display_unit,
                    min,
                    max,
                    ..
                } => {
                    self.unit_reference(&what, unit.as_deref(), display_unit.as_deref());
                    self.range(&what, *min, *max, None);
                }
                SimpleTypeKind::Integer { min, max, .. } => {
                    self.range(&what, min.map(f64::from), max.map(f64::from), None);
                }
                SimpleTypeKind::Boolean | SimpleTypeKind::String => {}
            }
        }
    }

    /// A `unit` must be defined; a `displayUnit` needs a unit and must be one of its display
    /// units.
    fn unit_reference(&mut self, what: &str, unit: Option<&str>, display_unit: Option<&str>) {
        let defined = unit.and_then(|u| self.md.unit(u));
        if let (Some(u), None) = (unit, defined) {
            self.problem(format!(
                "{what}: unit {u:?} is not defined in UnitDefinitions"
            ));
        }
        if let Some(d) = display_unit {
            match (unit, defined) {
                (None, _) => self.problem(format!(
                    "{what}: display unit {d:?} is given without a unit"
                )),
                (Some(u), Some(defined)) => {
                    if !defined.display_units.iter().any(|du| du.name == d) {
                        self.problem(format!(
                            "{what}: display unit {d:?} is not a display unit of unit {u:?}"
                        ));
                    }
                }
                (Some(_), None) => {} // already reported
            }
        }
    }

    /// min <= max, min <= start <= max; all finite.
    fn range(&mut self, what: &str, min: Option<f64>, max: Option<f64>, start: Option<f64>) {
        for (name, value) in [("min", min), ("max", max), ("start", start)] {
            if let Some(x) = value {
                if !x.is_finite() {
                    self.problem(format!("{what}: {name} is {x}, not a finite number"));
                }
            }
        }
        if let (Some(lo), Some(hi)) = (min, max) {
            if lo > hi {
                self.problem(format!("{what}: min {lo} is greater than max {hi}"));
            }
        }
        if let Some(s) = start {
            if min.is_some_and(|lo| s < lo) || max.is_some_and(|hi| s > hi) {
                self.problem(format!(
                    "{what}: start {s} is outside [min, max] = [{}, {}]",
                    min.map_or("-inf".to_owned(), |x| x.to_string()),
                    max.map_or("inf".to_owned(), |x| x.to_string())
                ));
            }
        }
    }

    fn log_categories(&mut self) {
        let mut names = HashSet::new();
        for category in &self.md.log_categories {
            if category.name.is_empty() {
                self.problem("a log Category has an empty name".to_owned());
            }
            if !names.insert(category.name.as_str()) {
                self.problem(format!(
                    "log category {:?} is defined more than once",
                    category.name
                ));
            }
        }
    }

    fn default_experiment(&mut self) {
        let Some(e) = self.md.default_experiment else {
            return;
        };
        for (name, value) in [
            ("startTime", e.start_time),
            ("stopTime", e.stop_time),
            ("tolerance", e.tolerance),
            ("stepSize", e.step_size),
        ] {
            if let Some(x) = value {
                if !x.is_finite() {
                    self.problem(format!(
                        "DefaultExperiment {name} is {x}, not a finite number"
                    ));
                }
            }
        }
        if let (Some(start), Some(stop)) = (e.start_time, e.stop_time) {
            if stop < start {
                self.problem(format!(
                    "DefaultExperiment stopTime {stop} is before startTime {start}"
                ));
            }
        }
        if e.tolerance.is_some_and(|t| t <= 0.0) {
            self.problem("DefaultExperiment tolerance must be positive".to_owned());
        }
        if e.step_size.is_some_and(|h| h <= 0.0) {
            self.problem("DefaultExperiment stepSize must be positive".to_owned());
        }
    }

    fn names(&mut self) {
        let md = self.md;
        let mut first: HashMap<&str, u32> = HashMap::new();
        for (index, variable) in (1u32..).zip(&md.model_variables) {
            let name = variable.name.as_str();
            if name.is_empty() {
                self.problem(format!("variable at index {index} has an empty name"));
                continue;
            }
            if let Some(other) = first.get(name) {
                self.problem(format!(
                    "variable name {name:?} is not unique (indices {other} and {index})"
                ));
            } else {
                first.insert(name, index);
            }
            match md.variable_naming_convention {
                VariableNamingConvention::Flat => {
                    if name.contains(['\r', '\n', '\t']) {
                        self.problem(format!(
                            "{}: a flat name must not contain CR, LF or TAB",
                            describe(index, variable)
                        ));
                    }
                }
                VariableNamingConvention::Structured => {
                    if !is_structured_name(name) {
                        self.problem(format!(
                            "{}: not a legal name under variableNamingConvention=\"structured\"",
                            describe(index, variable)
                        ));
                    }
                }
            }
        }
    }

    fn value_references(&mut self) {
        let md = self.md;
        let mut seen: HashMap<(BaseType, u32), u32> = HashMap::new();
        for (index, variable) in (1u32..).zip(&md.model_variables) {
            let key = (variable.base_type(), variable.value_reference);
            if let Some(other) = seen.get(&key) {
                self.problem(format!(
                    "{}: {} value reference {} is already used by variable {:?} (index {other})",
                    describe(index, variable),
                    key.0.as_str(),
                    variable.value_reference,
                    md.model_variables[*other as usize - 1].name
                ));
            } else {
                seen.insert(key, index);
            }
        }
    }

    fn variable(&mut self, index: u32, variable: &ScalarVariable) {
        let md = self.md;
        let what = describe(index, variable);
        let (causality, variability) = (variable.causality, variable.variability);

        // Causality and variability (FMI 2.0, section 2.2.7).
        let legal = is_legal_combination(causality, variability);
        if !legal {
            self.problem(format!(
                "{what}: causality=\"{causality}\" with variability=\"{variability}\" is not allowed"
            ));
        }
        if variable.base_type() != BaseType::Real && variability == Variability::Continuous {
            self.problem(format!(
                "{what}: only Real variables can have variability=\"continuous\""
            ));
        }
        if causality == Causality::Independent && variable.base_type() != BaseType::Real {
            self.problem(format!("{what}: the independent variable must be Real"));
        }

        // Initial.
        if let Some(initial) = variable.initial {
            if matches!(causality, Causality::Input | Causality::Independent) {
                self.problem(format!(
                    "{what}: causality=\"{causality}\" must not have an initial attribute"
                ));
            } else if legal && !Initial::allowed_for(causality, variability).contains(&initial) {
                let allowed: Vec<&str> = Initial::allowed_for(causality, variability)
                    .iter()
                    .map(|i| i.as_str())
                    .collect();
                self.problem(format!(
                    "{what}: initial=\"{initial}\" is not allowed with causality=\"{causality}\" and variability=\"{variability}\" (allowed: {})",
                    allowed.join(", ")
                ));
            }
        }

        // Start values.
        let has_start = variable.kind.has_start();
        let effective = variable.effective_initial();
        if causality == Causality::Input && !has_start {
            self.problem(format!("{what}: an input must have a start value"));
        }
        if causality == Causality::Independent && has_start {
            self.problem(format!(
                "{what}: the independent variable must not have a start value"
            ));
        }
        match effective {
            Some(i @ (Initial::Exact | Initial::Approx)) if !has_start => self.problem(format!(
                "{what}: initial=\"{i}\"{} requires a start value",
                if variable.initial.is_none() {
                    " (the default)"
                } else {
                    ""
                }
            )),
            Some(Initial::Calculated) if has_start => self.problem(format!(
                "{what}: initial=\"calculated\"{} must not have a start value",
                if variable.initial.is_none() {
                    " (the default)"
                } else {
                    ""
                }
            )),
            _ => {}
        }

        if variable.can_handle_multiple_set_per_time_instant.is_some()
            && causality != Causality::Input
        {
            self.problem(format!(
                "{what}: canHandleMultipleSetPerTimeInstant is only allowed for inputs"
            ));
        }

        // Type-specific: declared type, units, ranges, derivative.
        let declared = variable
            .kind
            .declared_type()
            .map(|name| (name, md.simple_type(name)));
        if let Some((name, None)) = declared {
            self.problem(format!(
                "{what}: declaredType {name:?} is not defined in TypeDefinitions"
            ));
        }
        let declared_kind = declared.and_then(|(_, t)| t).map(|t| &t.kind);
        let kind_matches = matches!(
            (declared_kind, &variable.kind),
            (None, _)
                | (Some(SimpleTypeKind::Real { .. }), VariableKind::Real { .. })
                | (
                    Some(SimpleTypeKind::Integer { .. }),
                    VariableKind::Integer { .. }
                )
                | (Some(SimpleTypeKind::Boolean), VariableKind::Boolean { .. })
                | (Some(SimpleTypeKind::String), VariableKind::String { .. })
        );
        if !kind_matches {
            self.problem(format!(
                "{what}: declaredType {:?} is not a {} type",
                variable.kind.declared_type().unwrap_or_default(),
                variable.base_type().as_str()
            ));
        }

        match &variable.kind {
            VariableKind::Real {
                unit,
                display_unit,
                min,
                max,
                nominal,
                start,
                derivative,
                ..
            } => {
                // Attributes not given on the variable come from its declared type.
                let (type_unit, type_display, type_min, type_max) = match declared_kind {
                    Some(SimpleTypeKind::Real {
                        unit,
                        display_unit,
                        min,
                        max,
                        ..
                    }) => (unit.as_deref(), display_unit.as_deref(), *min, *max),
                    _ => (None, None, None, None),
                };
                let unit = unit.as_deref().or(type_unit);
                let display_unit = display_unit.as_deref().or(type_display);
                // Units given only by the declared type were checked with the type.
                if variable_kind_unit_given(&variable.kind) {
                    self.unit_reference(&what, unit, display_unit);
                }
                self.range(&what, min.or(type_min), max.or(type_max), *start);
                if let Some(x) = nominal {
                    if !x.is_finite() || *x == 0.0 {
                        self.problem(format!("{what}: nominal must be finite and non-zero"));
                    }
                }
                if let Some(state_index) = *derivative {
                    self.derivative_attribute(index, variable, state_index);
                }
            }
            VariableKind::Integer {
                min, max, start, ..
            } => {
                let (type_min, type_max) = match declared_kind {
                    Some(SimpleTypeKind::Integer { min, max, .. }) => (*min, *max),
                    _ => (None, None),
                };
                self.range(
                    &what,
                    min.or(type_min).map(f64::from),
                    max.or(type_max).map(f64::from),
                    start.map(f64::from),
                );
            }
            VariableKind::Boolean { .. } | VariableKind::String { .. } => {}
        }
    }

    fn derivative_attribute(&mut self, index: u32, variable: &ScalarVariable, state_index: u32) {
        let what = describe(index, variable);
        match self.md.variable(state_index) {
            None => self.problem(format!(
                "{what}: derivative=\"{state_index}\" is not an index in 1..={}",
                self.n()
            )),
            Some(_) if state_index == index => self.problem(format!(
                "{what}: derivative=\"{state_index}\" points at itself"
            )),
            Some(state) => {
                if state.base_type() != BaseType::Real {
                    self.problem(format!(
                        "{what}: derivative=\"{state_index}\" points at {} which is not Real",
                        describe(state_index, state)
                    ));
                } else if state.variability != Variability::Continuous {
                    self.problem(format!(
                        "{what}: derivative=\"{state_index}\" points at {} which is not continuous",
                        describe(state_index, state)
                    ));
                }
                if variable.variability != Variability::Continuous {
                    self.problem(format!(
                        "{what}: a state derivative must have variability=\"continuous\""
                    ));
                }
            }
        }
    }

    fn model_structure(&mut self) {
        let md = self.md;
        let structure = &md.model_structure;
        let n = self.n();

        // Indices in range.
        for (list_name, list) in [
            ("Outputs", &structure.outputs),
            ("Derivatives", &structure.derivatives),
            ("InitialUnknowns", &structure.initial_unknowns),
        ] {
            for unknown in list {
                if unknown.index == 0 || unknown.index > n {
                    self.problem(format!(
                        "ModelStructure/{list_name}: index {} is not in 1..={n}",
                        unknown.index
                    ));
                }
                self.dependencies(list_name, unknown);
            }
        }

        // Outputs: exactly the outputs, in order.
        let listed: Vec<u32> = structure.outputs.iter().map(|u| u.index).collect();
        let expected = md.output_indices();
        if listed != expected {
            self.problem(format!(
                "ModelStructure/Outputs lists indices {listed:?}, but the variables with causality=\"output\" are {expected:?} (all of them, in order)"
            ));
        }

        // Derivatives: each is a Real with a derivative attribute, once; and every
        // variable with a derivative attribute is listed.
        let mut listed_derivatives = HashSet::new();
        for unknown in &structure.derivatives {
            let Some(variable) = md.variable(unknown.index) else {
                continue; // reported above
            };
            if variable.derivative().is_none() {
                self.problem(format!(
                    "ModelStructure/Derivatives: {} has no derivative attribute",
                    describe(unknown.index, variable)
                ));
            }
            if !listed_derivatives.insert(unknown.index) {
                self.problem(format!(
                    "ModelStructure/Derivatives: index {} is listed more than once",
                    unknown.index
                ));
            }
        }
        for (index, variable) in (1u32..).zip(&md.model_variables) {
            if variable.derivative().is_some() && !listed_derivatives.contains(&index) {
                self.problem(format!(
                    "{} has a derivative attribute but is not listed in ModelStructure/Derivatives",
                    describe(index, variable)
                ));
            }
        }

        // InitialUnknowns: exactly the required set, ascending.
        let listed: Vec<u32> = structure.initial_unknowns.iter().map(|u| u.index).collect();
        if listed.windows(2).any(|w| w[0] >= w[1]) {
            self.problem(format!(
                "ModelStructure/InitialUnknowns must be sorted strictly ascending by index, found {listed:?}"
            ));
        }
        let required = required_initial_unknowns(md);
        let listed_set: BTreeSet<u32> = listed.iter().copied().collect();
        let required_set: BTreeSet<u32> = required.iter().copied().collect();
        if listed_set != required_set {
            let missing: Vec<String> = required_set
                .difference(&listed_set)
                .map(|&i| self.name_of(i))
                .collect();
            let extra: Vec<String> = listed_set
                .difference(&required_set)
                .map(|&i| self.name_of(i))
                .collect();
            self.problem(format!(
                "ModelStructure/InitialUnknowns must be exactly {required:?} (outputs with initial approx/calculated, calculated parameters, states and derivatives with initial approx/calculated); missing: [{}], not allowed: [{}]",
                missing.join(", "),
                extra.join(", ")
            ));
        }
    }

    fn name_of(&self, index: u32) -> String {
        match self.md.variable(index) {
            Some(v) => format!("{:?} (index {index})", v.name),
            None => format!("index {index}"),
        }
    }

    fn dependencies(&mut self, list_name: &str, unknown: &Unknown) {
        let Some(dependencies) = &unknown.dependencies else {
            return;
        };
        let md = self.md;
        let n = self.n();
        let what = format!("ModelStructure/{list_name} Unknown index {}", unknown.index);
        let unknown_variable = md.variable(unknown.index);
        let states: HashSet<u32> = md
            .model_variables
            .iter()
            .filter_map(|v| v.derivative())
            .collect();
        let initial = list_name == "InitialUnknowns";

        if dependencies.windows(2).any(|w| w[0].index >= w[1].index) {
            self.problem(format!(
                "{what}: dependencies must be sorted strictly ascending by index"
            ));
        }
        for dependency in dependencies {
            let Some(known) = md.variable(dependency.index) else {
                self.problem(format!(
                    "{what}: dependency index {} is not in 1..={n}",
                    dependency.index
                ));
                continue;
            };
            // The knowns an unknown may depend on (FMI 2.0, section 2.2.8).
            let is_known = if initial {
                matches!(known.causality, Causality::Input | Causality::Independent)
                    || known.effective_initial() == Some(Initial::Exact)
            } else {
                matches!(known.causality, Causality::Input | Causality::Independent)
                    || states.contains(&dependency.index)
            };
            if !is_known {
                self.problem(format!(
                    "{what}: dependency {} is not a known ({})",
                    self.name_of(dependency.index),
                    if initial {
                        "in Initialization Mode the knowns are inputs, the independent variable and variables with initial=\"exact\""
                    } else {
                        "the knowns are inputs, continuous states and the independent variable"
                    }
                ));
            }
            if dependency.kind != DependencyKind::Dependent {
                if unknown_variable.is_some_and(|v| v.base_type() != BaseType::Real) {
                    self.problem(format!(
                        "{what}: dependenciesKind \"{}\" is only allowed for Real unknowns",
                        dependency.kind
                    ));
                } else if initial && dependency.kind != DependencyKind::Constant {
                    self.problem(format!(
                        "{what}: dependenciesKind \"{}\" is not allowed in InitialUnknowns (only dependent and constant)",
                        dependency.kind
                    ));
                }
            }
        }
    }
}

/// Whether the variable itself gives a unit or display unit (those of a declared type are
/// checked with the type).
fn variable_kind_unit_given(kind: &VariableKind) -> bool {
    matches!(
        kind,
        VariableKind::Real { unit, display_unit, .. } if unit.is_some() || display_unit.is_some()
    )
}

fn is_c_identifier(s: &str) -> bool {
    let mut bytes = s.bytes();
    matches!(bytes.next(), Some(b) if b == b'_' || b.is_ascii_alphabetic())
        && bytes.all(|b| b == b'_' || b.is_ascii_alphanumeric())
}
