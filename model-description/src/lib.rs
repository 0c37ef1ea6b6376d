//! A typed FMI 2.0 `modelDescription.xml`.
//!
//! [`ModelDescription`] models the parts of the FMI 2.0 model description an FMU exporter
//! writes: the root attributes, `ModelExchange`, `CoSimulation`, `UnitDefinitions`,
//! `TypeDefinitions` (Real, Integer, Boolean and String simple types), `LogCategories`,
//! `DefaultExperiment`, `ModelVariables` and `ModelStructure`.
//!
//! * [`ModelDescription::to_xml`] writes it (UTF-8, pretty-printed, attributes in the order of
//!   the standard, every string escaped, floats in Rust's shortest round-trip form);
//! * [`ModelDescription::from_xml`] parses it back, skipping elements and attributes it does
//!   not model, rejecting malformed XML and bad values with a located [`Error`];
//! * [`ModelDescription::content_guid`] derives a deterministic GUID from the content;
//! * [`ModelDescription::validate`] checks the rules of the standard that the schema cannot
//!   express (an interface element present, causality/variability/initial combinations,
//!   start values, ModelStructure, units);
//! * [`fmi3::to_fmi3_xml`] writes the FMI 3.0 modelDescription.xml of the same model, for
//!   FMUs built in both versions from one declaration ([`fmi3::validate`] checks the rules
//!   FMI 3.0 adds).
//!
//! # Example
//!
//! ```
//! use model_description::*;
//!
//! let mut x = ScalarVariable::new("x", 0, Causality::Output, Variability::Continuous,
//!     VariableKind::real());
//! x.initial = Some(Initial::Exact);
//! if let VariableKind::Real { start, unit, .. } = &mut x.kind {
//!     *start = Some(1.0);
//!     *unit = Some("m".to_owned());
//! }
//! let mut der_x = ScalarVariable::new("der(x)", 1, Causality::Local,
//!     Variability::Continuous, VariableKind::real());
//! if let VariableKind::Real { derivative, .. } = &mut der_x.kind {
//!     *derivative = Some(1); // 1-based index of x
//! }
//!
//! let mut md = ModelDescription {
//!     model_name: "Example".to_owned(),
//!     co_simulation: Some(CoSimulation {
//!         model_identifier: "example".to_owned(),
//!         ..CoSimulation::default()
//!     }),
//!     unit_definitions: vec![Unit {
//!         name: "m".to_owned(),
//!         base_unit: Some(BaseUnit { m: 1, ..BaseUnit::default() }),
//!         display_units: vec![],
//!     }],
//!     model_variables: vec![x, der_x],
//!     ..ModelDescription::default()
//! };
//! md.model_structure.outputs = vec![Unknown::dependent_on(1, [1])];
//! md.model_structure.derivatives = vec![Unknown::dependent_on(2, [1])];
//! // Derived from the variables and the Derivatives, so it cannot be incomplete:
//! md.model_structure.initial_unknowns = md
//!     .required_initial_unknowns()
//!     .into_iter()
//!     .map(Unknown::new)
//!     .collect();
//! md.set_content_guid();
//!
//! assert_eq!(md.validate(), Vec::<String>::new());
//! let xml = md.to_xml()?;
//! assert_eq!(ModelDescription::from_xml(&xml)?, md);
//! # Ok::<(), model_description::Error>(())
//! ```
//!
//! # Indices
//!
//! Every index in this crate — [`Unknown::index`], [`Dependency::index`] and the `derivative`
//! attribute of [`VariableKind::Real`] — is the **1-based position** of a variable in
//! [`ModelDescription::model_variables`], as in the XML. It is never a value reference.
#![deny(unsafe_code)]
#![warn(missing_docs)]

mod error;
pub mod fmi3;
mod guid;
mod names;
mod parse;
mod validate;
mod write;

pub use error::Error;

use std::fmt;

/// The root element `<fmiModelDescription>` and everything in it.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDescription {
    /// `fmiVersion`, always `"2.0"` for this crate.
    pub fmi_version: String,
    /// `modelName`.
    pub model_name: String,
    /// `guid`: checked by the FMU at `fmi2Instantiate`. See [`ModelDescription::content_guid`].
    pub guid: String,
    /// `description`.
    pub description: Option<String>,
    /// `author`.
    pub author: Option<String>,
    /// `version` (of the model).
    pub version: Option<String>,
    /// `copyright`.
    pub copyright: Option<String>,
    /// `license`.
    pub license: Option<String>,
    /// `generationTool`.
    pub generation_tool: Option<String>,
    /// `generationDateAndTime`, an xs:dateTime such as `2024-05-01T12:00:00Z`.
    pub generation_date_and_time: Option<String>,
    /// `variableNamingConvention`.
    pub variable_naming_convention: VariableNamingConvention,
    /// `numberOfEventIndicators` (0 for a Co-Simulation-only FMU).
    pub number_of_event_indicators: u32,
    /// The `<ModelExchange>` element; `None` writes none.
    pub model_exchange: Option<ModelExchange>,
    /// The `<CoSimulation>` element; `None` writes none.
    pub co_simulation: Option<CoSimulation>,
    /// `<UnitDefinitions>`; omitted when empty.
    pub unit_definitions: Vec<Unit>,
    /// `<TypeDefinitions>`; omitted when empty.
    pub type_definitions: Vec<SimpleType>,
    /// `<LogCategories>`; omitted when empty.
    pub log_categories: Vec<LogCategory>,
    /// `<DefaultExperiment>`.
    pub default_experiment: Option<DefaultExperiment>,
    /// `<ModelVariables>`: the order defines the 1-based indices.
    pub model_variables: Vec<ScalarVariable>,
    /// `<ModelStructure>`.
    pub model_structure: ModelStructure,
}

impl Default for ModelDescription {
    /// An empty FMI 2.0 description (`fmi_version = "2.0"`, flat naming, nothing else).
    fn default() -> Self {
        ModelDescription {
            fmi_version: "2.0".to_owned(),
            model_name: String::new(),
            guid: String::new(),
            description: None,
            author: None,
            version: None,
            copyright: None,
            license: None,
            generation_tool: None,
            generation_date_and_time: None,
            variable_naming_convention: VariableNamingConvention::Flat,
            number_of_event_indicators: 0,
            model_exchange: None,
            co_simulation: None,
            unit_definitions: Vec::new(),
            type_definitions: Vec::new(),
            log_categories: Vec::new(),
            default_experiment: None,
            model_variables: Vec::new(),
            model_structure: ModelStructure::default(),
        }
    }
}

/// `variableNamingConvention`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum VariableNamingConvention {
    /// `flat`: any string without CR, LF or TAB.
    #[default]
    Flat,
    /// `structured`: `a.b[1,2]`, `der(x)`, `'quoted name'` (checked by `validate`).
    Structured,
}

/// The `<ModelExchange>` element (its `SourceFiles` child is not modelled). Every flag is
/// false when its attribute is absent, as the standard defines.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ModelExchange {
    /// `modelIdentifier`: the shared library's file name and function prefix; must be a valid
    /// C identifier.
    pub model_identifier: String,
    /// `needsExecutionTool`.
    pub needs_execution_tool: bool,
    /// `completedIntegratorStepNotNeeded`: the importer need not call
    /// `fmi2CompletedIntegratorStep`.
    pub completed_integrator_step_not_needed: bool,
    /// `canBeInstantiatedOnlyOncePerProcess`.
    pub can_be_instantiated_only_once_per_process: bool,
    /// `canNotUseMemoryManagementFunctions`.
    pub can_not_use_memory_management_functions: bool,
    /// `canGetAndSetFMUstate`.
    pub can_get_and_set_fmu_state: bool,
    /// `canSerializeFMUstate`.
    pub can_serialize_fmu_state: bool,
    /// `providesDirectionalDerivative`.
    pub provides_directional_derivative: bool,
}

/// The `<CoSimulation>` element (its `SourceFiles` child is not modelled).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct CoSimulation {
    /// `modelIdentifier`: the shared library's file name and function prefix; must be a valid
    /// C identifier.
    pub model_identifier: String,
    /// `needsExecutionTool`.
    pub needs_execution_tool: bool,
    /// `canHandleVariableCommunicationStepSize`.
    pub can_handle_variable_communication_step_size: bool,
    /// `canInterpolateInputs`.
    pub can_interpolate_inputs: bool,
    /// `maxOutputDerivativeOrder`.
    pub max_output_derivative_order: u32,
    /// `canRunAsynchronuously` (the standard's spelling).
    pub can_run_asynchronuously: bool,
    /// `canBeInstantiatedOnlyOncePerProcess`.
    pub can_be_instantiated_only_once_per_process: bool,
    /// `canNotUseMemoryManagementFunctions`.
    pub can_not_use_memory_management_functions: bool,
    /// `canGetAndSetFMUstate`.
    pub can_get_and_set_fmu_state: bool,
    /// `canSerializeFMUstate`.
    pub can_serialize_fmu_state: bool,
    /// `providesDirectionalDerivative`.
    pub provides_directional_derivative: bool,
}

/// A `<Unit>` of `<UnitDefinitions>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    /// `name`, e.g. `"rad"`, `"N.m"`.
    pub name: String,
    /// `<BaseUnit>`: the unit in SI base units.
    pub base_unit: Option<BaseUnit>,
    /// `<DisplayUnit>`s.
    pub display_units: Vec<DisplayUnit>,
}

/// `<BaseUnit>`: `value_in_unit * factor + offset` is the value in
/// `kg^kg * m^m * s^s * A^a * K^k * mol^mol * cd^cd * rad^rad`.
///
/// Zero exponents, `factor = 1` and `offset = 0` are not written (they are the defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseUnit {
    /// Exponent of kilogram.
    pub kg: i32,
    /// Exponent of metre.
    pub m: i32,
    /// Exponent of second.
    pub s: i32,
    /// Exponent of ampere (attribute `A`).
    pub a: i32,
    /// Exponent of kelvin (attribute `K`).
    pub k: i32,
    /// Exponent of mole.
    pub mol: i32,
    /// Exponent of candela.
    pub cd: i32,
    /// Exponent of radian.
    pub rad: i32,
    /// `factor`, default 1.
    pub factor: f64,
    /// `offset`, default 0.
    pub offset: f64,
}

impl Default for BaseUnit {
    /// All exponents 0, factor 1, offset 0 (a dimensionless unit).
    fn default() -> Self {
        BaseUnit {
            kg: 0,
            m: 0,
            s: 0,
            a: 0,
            k: 0,
            mol: 0,
            cd: 0,
            rad: 0,
            factor: 1.0,
            offset: 0.0,
        }
    }
}

/// `<DisplayUnit>`: `value_in_display_unit = factor * value_in_unit + offset`.
#[derive(Debug, Clone, PartialEq)]
pub struct DisplayUnit {
    /// `name`, e.g. `"deg"`.
    pub name: String,
    /// `factor`, default 1 (57.29577951308232 for deg of rad).
    pub factor: f64,
    /// `offset`, default 0.
    pub offset: f64,
}

/// A `<SimpleType>` of `<TypeDefinitions>`.
#[derive(Debug, Clone, PartialEq)]
pub struct SimpleType {
    /// `name`, referenced by a variable's `declaredType`.
    pub name: String,
    /// `description`.
    pub description: Option<String>,
    /// The type element inside.
    pub kind: SimpleTypeKind,
}

/// The type element of a [`SimpleType`] (`Enumeration` is not modelled; the parser skips such
/// types).
#[derive(Debug, Clone, PartialEq)]
pub enum SimpleTypeKind {
    /// `<Real>`.
    Real {
        /// `quantity`, e.g. `"Angle"`.
        quantity: Option<String>,
        /// `unit`, must exist in `UnitDefinitions`.
        unit: Option<String>,
        /// `displayUnit`, must be a display unit of `unit`.
        display_unit: Option<String>,
        /// `min`.
        min: Option<f64>,
        /// `max`.
        max: Option<f64>,
    },
    /// `<Integer>`.
    Integer {
        /// `quantity`.
        quantity: Option<String>,
        /// `min`.
        min: Option<i32>,
        /// `max`.
        max: Option<i32>,
    },
    /// `<Boolean/>`.
    Boolean,
    /// `<String/>`.
    String,
}

/// A `<Category>` of `<LogCategories>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogCategory {
    /// `name`, as passed to `fmi2SetDebugLogging` and to the logger.
    pub name: String,
    /// `description`.
    pub description: Option<String>,
}

/// `<DefaultExperiment>`; times in seconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DefaultExperiment {
    /// `startTime` in s.
    pub start_time: Option<f64>,
    /// `stopTime` in s.
    pub stop_time: Option<f64>,
    /// `tolerance` (relative).
    pub tolerance: Option<f64>,
    /// `stepSize` in s (the communication step size for Co-Simulation).
    pub step_size: Option<f64>,
}

/// A `<ScalarVariable>`.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarVariable {
    /// `name`, unique.
    pub name: String,
    /// `valueReference`: the handle used by `fmi2Get*`/`fmi2Set*`; unique per base type.
    pub value_reference: u32,
    /// `description`.
    pub description: Option<String>,
    /// `causality` (always written; `local` when absent on parse).
    pub causality: Causality,
    /// `variability` (always written; when absent on parse, `continuous` for Real and
    /// `discrete` for the other types).
    pub variability: Variability,
    /// `initial`; `None` writes none, meaning the default of the standard (see
    /// [`Initial::default_for`] and [`ScalarVariable::effective_initial`]).
    pub initial: Option<Initial>,
    /// `canHandleMultipleSetPerTimeInstant` (Model Exchange inputs only).
    pub can_handle_multiple_set_per_time_instant: Option<bool>,
    /// The type element and its attributes.
    pub kind: VariableKind,
}

/// The type element of a [`ScalarVariable`] (`Enumeration` variables are not supported).
#[derive(Debug, Clone, PartialEq)]
pub enum VariableKind {
    /// `<Real>`.
    Real {
        /// `declaredType`: name of a [`SimpleType`] with [`SimpleTypeKind::Real`].
        declared_type: Option<String>,
        /// `quantity`.
        quantity: Option<String>,
        /// `unit` (overrides the declared type's).
        unit: Option<String>,
        /// `displayUnit`.
        display_unit: Option<String>,
        /// `relativeQuantity` (written only when true).
        relative_quantity: bool,
        /// `min`.
        min: Option<f64>,
        /// `max`.
        max: Option<f64>,
        /// `nominal`.
        nominal: Option<f64>,
        /// `start`.
        start: Option<f64>,
        /// `derivative`: this variable is the derivative of the variable at this **1-based
        /// index** (a state).
        derivative: Option<u32>,
        /// `reinit` (Model Exchange; written only when true).
        reinit: bool,
    },
    /// `<Integer>`.
    Integer {
        /// `declaredType`.
        declared_type: Option<String>,
        /// `min`.
        min: Option<i32>,
        /// `max`.
        max: Option<i32>,
        /// `start`.
        start: Option<i32>,
    },
    /// `<Boolean>`.
    Boolean {
        /// `declaredType`.
        declared_type: Option<String>,
        /// `start`.
        start: Option<bool>,
    },
    /// `<String>`.
    String {
        /// `declaredType`.
        declared_type: Option<String>,
        /// `start`.
        start: Option<String>,
    },
}

/// The base type of a variable: value references are unique per base type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BaseType {
    /// fmi2Real.
    Real,
    /// fmi2Integer.
    Integer,
    /// fmi2Boolean.
    Boolean,
    /// fmi2String.
    String,
}

impl BaseType {
    /// The element name: `"Real"`, `"Integer"`, `"Boolean"`, `"String"`.
    pub const fn as_str(self) -> &'static str {
        match self {
            BaseType::Real => "Real",
            BaseType::Integer => "Integer",
            BaseType::Boolean => "Boolean",
            BaseType::String => "String",
        }
    }
}

impl VariableKind {
    /// The base type.
    pub const fn base_type(&self) -> BaseType {
        match self {
            VariableKind::Real { .. } => BaseType::Real,
            VariableKind::Integer { .. } => BaseType::Integer,
            VariableKind::Boolean { .. } => BaseType::Boolean,
            VariableKind::String { .. } => BaseType::String,
        }
    }

    /// The `declaredType` attribute.
    pub fn declared_type(&self) -> Option<&str> {
        match self {
            VariableKind::Real { declared_type, .. }
            | VariableKind::Integer { declared_type, .. }
            | VariableKind::Boolean { declared_type, .. }
            | VariableKind::String { declared_type, .. } => declared_type.as_deref(),
        }
    }

    /// Whether a `start` attribute is present.
    pub const fn has_start(&self) -> bool {
        match self {
            VariableKind::Real { start, .. } => start.is_some(),
            VariableKind::Integer { start, .. } => start.is_some(),
            VariableKind::Boolean { start, .. } => start.is_some(),
            VariableKind::String { start, .. } => start.is_some(),
        }
    }

    /// A plain `<Real/>`: every attribute absent or false.
    pub const fn real() -> VariableKind {
        VariableKind::Real {
            declared_type: None,
            quantity: None,
            unit: None,
            display_unit: None,
            relative_quantity: false,
            min: None,
            max: None,
            nominal: None,
            start: None,
            derivative: None,
            reinit: false,
        }
    }
}

impl ScalarVariable {
    /// A variable without description, `initial` or `canHandleMultipleSetPerTimeInstant`.
    pub fn new(
        name: impl Into<String>,
        value_reference: u32,
        causality: Causality,
        variability: Variability,
        kind: VariableKind,
    ) -> ScalarVariable {
        ScalarVariable {
            name: name.into(),
            value_reference,
            description: None,
            causality,
            variability,
            initial: None,
            can_handle_multiple_set_per_time_instant: None,
            kind,
        }
    }

    /// The value of `initial` that applies: the attribute if present, otherwise the default
    /// of the standard for this causality and variability ([`Initial::default_for`]).
    /// `None` for inputs and the independent variable, which have no `initial`.
    pub fn effective_initial(&self) -> Option<Initial> {
        self.initial
            .or_else(|| Initial::default_for(self.causality, self.variability))
    }

    /// The `derivative` attribute (1-based index of the state), for Real variables.
    pub const fn derivative(&self) -> Option<u32> {
        match self.kind {
            VariableKind::Real { derivative, .. } => derivative,
            _ => None,
        }
    }

    /// The base type of the variable.
    pub const fn base_type(&self) -> BaseType {
        self.kind.base_type()
    }
}

/// `causality`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Causality {
    /// `parameter`: set by the importer before initialization (fixed or tunable).
    Parameter,
    /// `calculatedParameter`: computed from parameters during initialization.
    CalculatedParameter,
    /// `input`.
    Input,
    /// `output`.
    Output,
    /// `local` (the default).
    #[default]
    Local,
    /// `independent`: the independent variable, usually time.
    Independent,
}

/// `variability`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Variability {
    /// `constant`.
    Constant,
    /// `fixed`: fixed after initialization.
    Fixed,
    /// `tunable`: changes only at events / communication points.
    Tunable,
    /// `discrete`.
    Discrete,
    /// `continuous` (the default; Real only).
    #[default]
    Continuous,
}

/// `initial`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Initial {
    /// `exact`: the start value is the initial value.
    Exact,
    /// `approx`: the start value is an iteration start.
    Approx,
    /// `calculated`: computed during initialization; no start value.
    Calculated,
}

impl Initial {
    /// The values of `initial` the FMI 2.0 standard allows for a causality/variability pair
    /// (the table of section 2.2.7). Empty for inputs and the independent variable (no
    /// `initial` allowed) and for illegal combinations.
    pub const fn allowed_for(causality: Causality, variability: Variability) -> &'static [Initial] {
        use Causality as C;
        use Initial::*;
        use Variability as V;
        match (causality, variability) {
            (C::Parameter, V::Fixed | V::Tunable) => &[Exact],
            (C::CalculatedParameter, V::Fixed | V::Tunable) => &[Approx, Calculated],
            (C::Output | C::Local, V::Constant) => &[Exact],
            (C::Local, V::Fixed | V::Tunable) => &[Approx, Calculated],
            (C::Output | C::Local, V::Discrete | V::Continuous) => &[Exact, Approx, Calculated],
            _ => &[],
        }
    }

    /// The value of `initial` that applies when the attribute is absent (FMI 2.0, section
    /// 2.2.7): exact for parameters and constants, calculated for calculated parameters,
    /// outputs and locals, none for inputs and the independent variable.
    pub const fn default_for(causality: Causality, variability: Variability) -> Option<Initial> {
        match causality {
            Causality::Parameter => Some(Initial::Exact),
            Causality::CalculatedParameter => Some(Initial::Calculated),
            Causality::Input | Causality::Independent => None,
            Causality::Output | Causality::Local => match variability {
                Variability::Constant => Some(Initial::Exact),
                _ => Some(Initial::Calculated),
            },
        }
    }
}

/// Whether the FMI 2.0 standard allows this causality with this variability (section 2.2.7).
pub const fn is_legal_combination(causality: Causality, variability: Variability) -> bool {
    use Causality as C;
    use Variability as V;
    matches!(
        (causality, variability),
        (C::Parameter | C::CalculatedParameter, V::Fixed | V::Tunable)
            | (C::Input, V::Discrete | V::Continuous)
            | (C::Output, V::Constant | V::Discrete | V::Continuous)
            | (C::Local, _)
            | (C::Independent, V::Continuous)
    )
}

/// `<ModelStructure>`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ModelStructure {
    /// `<Outputs>`: one entry per output, in the order of ModelVariables.
    pub outputs: Vec<Unknown>,
    /// `<Derivatives>`: one entry per state derivative (the order defines the state vector).
    pub derivatives: Vec<Unknown>,
    /// `<InitialUnknowns>`: sorted ascending by index.
    pub initial_unknowns: Vec<Unknown>,
}

/// An `<Unknown>` of the ModelStructure.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unknown {
    /// 1-based index of the variable in ModelVariables.
    pub index: u32,
    /// `None`: no `dependencies`/`dependenciesKind` attributes (depends on all knowns).
    /// `Some(empty)`: `dependencies="" dependenciesKind=""` (depends on no known).
    /// Both attributes are written from this one list, so their lengths always agree.
    pub dependencies: Option<Vec<Dependency>>,
}

impl Unknown {
    /// An unknown without dependency information.
    pub const fn new(index: u32) -> Unknown {
        Unknown {
            index,
            dependencies: None,
        }
    }

    /// An unknown that depends on the given indices, all with [`DependencyKind::Dependent`].
    pub fn dependent_on(index: u32, on: impl IntoIterator<Item = u32>) -> Unknown {
        Unknown {
            index,
            dependencies: Some(
                on.into_iter()
                    .map(|index| Dependency {
                        index,
                        kind: DependencyKind::Dependent,
                    })
                    .collect(),
            ),
        }
    }
}

/// One entry of `dependencies` with its `dependenciesKind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Dependency {
    /// 1-based index of the known in ModelVariables.
    pub index: u32,
    /// How the known enters.
    pub kind: DependencyKind,
}

/// An entry of `dependenciesKind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum DependencyKind {
    /// `dependent`: no particular structure.
    #[default]
    Dependent,
    /// `constant`: constant factor.
    Constant,
    /// `fixed`: factor fixed after initialization.
    Fixed,
    /// `tunable`: factor changes at events.
    Tunable,
    /// `discrete`: factor changes at events.
    Discrete,
}

macro_rules! string_enum {
    ($ty:ident { $($variant:ident => $text:literal),+ $(,)? }) => {
        impl $ty {
            /// Every value, in declaration order.
            pub const ALL: &'static [$ty] = &[$($ty::$variant),+];

            /// The XML spelling.
            pub const fn as_str(self) -> &'static str {
                match self {
                    $($ty::$variant => $text),+
                }
            }

            /// Parses the XML spelling.
            pub fn from_xml_str(text: &str) -> Option<$ty> {
                match text {
                    $($text => Some($ty::$variant),)+
                    _ => None,
                }
            }

            pub(crate) const EXPECTED: &'static str = concat!("one of", $(" \"", $text, "\""),+);
        }

        impl fmt::Display for $ty {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.as_str())
            }
        }
    };
}

string_enum!(Causality {
    Parameter => "parameter",
    CalculatedParameter => "calculatedParameter",
    Input => "input",
    Output => "output",
    Local => "local",
    Independent => "independent",
});
string_enum!(Variability {
    Constant => "constant",
    Fixed => "fixed",
    Tunable => "tunable",
    Discrete => "discrete",
    Continuous => "continuous",
});
string_enum!(Initial {
    Exact => "exact",
    Approx => "approx",
    Calculated => "calculated",
});
string_enum!(VariableNamingConvention {
    Flat => "flat",
    Structured => "structured",
});
string_enum!(DependencyKind {
    Dependent => "dependent",
    Constant => "constant",
    Fixed => "fixed",
    Tunable => "tunable",
    Discrete => "discrete",
});

impl ModelDescription {
    /// Writes the description as a UTF-8 modelDescription.xml document.
    ///
    /// # Errors
    ///
    /// [`Error::NonFiniteNumber`] for a NaN or infinite float, [`Error::InvalidCharacter`] for
    /// a string XML 1.0 cannot carry (control characters other than tab, LF, CR).
    pub fn to_xml(&self) -> Result<String, Error> {
        write::to_xml(self, write::Mode::Document)
    }

    /// Parses a modelDescription.xml document.
    ///
    /// # Errors
    ///
    /// Any variant but the writer's: malformed XML, a root other than `fmiModelDescription`,
    /// an fmiVersion other than 2.0, a missing required attribute or element, a value that
    /// is not of its type, an Enumeration variable. Each carries the byte position.
    pub fn from_xml(xml: &str) -> Result<ModelDescription, Error> {
        parse::from_xml(xml)
    }

    /// A GUID derived from the content: the MD5 of the XML written with an empty `guid` and
    /// without `generationDateAndTime`, formatted as a name-based (version 3) UUID in braces,
    /// `{xxxxxxxx-xxxx-3xxx-yxxx-xxxxxxxxxxxx}`.
    ///
    /// The same content gives the same GUID on every build; any change of a variable, a unit,
    /// the model structure or a root attribute other than those two gives another one.
    pub fn content_guid(&self) -> String {
        guid::content_guid(self)
    }

    /// Sets [`ModelDescription::guid`] to [`ModelDescription::content_guid`].
    pub fn set_content_guid(&mut self) {
        self.guid = self.content_guid();
    }

    /// Checks the rules of FMI 2.0 the XML schema cannot express; returns one message per
    /// problem, empty if the description is valid.
    pub fn validate(&self) -> Vec<String> {
        validate::validate(self)
    }

    /// The variable at a 1-based index.
    pub fn variable(&self, index: u32) -> Option<&ScalarVariable> {
        let i = usize::try_from(index).ok()?.checked_sub(1)?;
        self.model_variables.get(i)
    }

    /// The 1-based index of the variable with this name.
    pub fn index_of(&self, name: &str) -> Option<u32> {
        self.model_variables
            .iter()
            .position(|v| v.name == name)
            .and_then(|i| u32::try_from(i + 1).ok())
    }

    /// The unit definition with this name.
    pub fn unit(&self, name: &str) -> Option<&Unit> {
        self.unit_definitions.iter().find(|u| u.name == name)
    }

    /// The simple type with this name.
    pub fn simple_type(&self, name: &str) -> Option<&SimpleType> {
        self.type_definitions.iter().find(|t| t.name == name)
    }

    /// The 1-based indices of the outputs (`causality = output`), ascending: exactly what
    /// `ModelStructure/Outputs` must list.
    pub fn output_indices(&self) -> Vec<u32> {
        (1..)
            .zip(&self.model_variables)
            .filter(|(_, v)| v.causality == Causality::Output)
            .map(|(i, _)| i)
            .collect()
    }

    /// The 1-based indices that `ModelStructure/InitialUnknowns` must list, ascending:
    /// outputs with initial approx or calculated, calculated parameters, and the states and
    /// state derivatives of `ModelStructure/Derivatives` whose initial is approx or
    /// calculated. Build the InitialUnknowns from this, after the Derivatives.
    pub fn required_initial_unknowns(&self) -> Vec<u32> {
        validate::required_initial_unknowns(self)
    }
}
