//! Fixtures shared by the integration tests.
#![allow(dead_code)]

use model_description::*;

pub const DEG_PER_RAD: f64 = 57.29577951308232;

/// All the attributes of a `<Real>` variable, with defaults, for struct-update syntax
/// (which enum variants do not support).
#[derive(Debug, Clone, Default)]
pub struct R {
    pub declared_type: Option<String>,
    pub quantity: Option<String>,
    pub unit: Option<String>,
    pub display_unit: Option<String>,
    pub relative_quantity: bool,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub nominal: Option<f64>,
    pub start: Option<f64>,
    pub derivative: Option<u32>,
    pub reinit: bool,
}

impl R {
    pub fn kind(self) -> VariableKind {
        VariableKind::Real {
            declared_type: self.declared_type,
            quantity: self.quantity,
            unit: self.unit,
            display_unit: self.display_unit,
            relative_quantity: self.relative_quantity,
            min: self.min,
            max: self.max,
            nominal: self.nominal,
            start: self.start,
            derivative: self.derivative,
            reinit: self.reinit,
        }
    }
}

pub fn real(unit: Option<&str>, start: Option<f64>) -> VariableKind {
    R {
        unit: unit.map(str::to_owned),
        start,
        ..R::default()
    }
    .kind()
}

pub fn var(
    name: &str,
    value_reference: u32,
    causality: Causality,
    variability: Variability,
    initial: Option<Initial>,
    kind: VariableKind,
) -> ScalarVariable {
    ScalarVariable {
        name: name.to_owned(),
        value_reference,
        description: None,
        causality,
        variability,
        initial,
        can_handle_multiple_set_per_time_instant: None,
        kind,
    }
}

fn unit(name: &str, base: BaseUnit, display_units: Vec<DisplayUnit>) -> Unit {
    Unit {
        name: name.to_owned(),
        base_unit: Some(base),
        display_units,
    }
}

fn display(name: &str, factor: f64, offset: f64) -> DisplayUnit {
    DisplayUnit {
        name: name.to_owned(),
        factor,
        offset,
    }
}

fn deps(list: &[(u32, DependencyKind)]) -> Option<Vec<Dependency>> {
    Some(
        list.iter()
            .map(|&(index, kind)| Dependency { index, kind })
            .collect(),
    )
}

pub fn co_simulation(model_identifier: &str) -> CoSimulation {
    CoSimulation {
        model_identifier: model_identifier.to_owned(),
        can_handle_variable_communication_step_size: true,
        can_get_and_set_fmu_state: true,
        can_serialize_fmu_state: true,
        ..CoSimulation::default()
    }
}

/// A valid `<ModelExchange>` whose flags are not all equal, so that a flag written or parsed
/// under another flag's name does not round-trip.
pub fn model_exchange(model_identifier: &str) -> ModelExchange {
    ModelExchange {
        model_identifier: model_identifier.to_owned(),
        completed_integrator_step_not_needed: true,
        can_not_use_memory_management_functions: true,
        can_get_and_set_fmu_state: true,
        provides_directional_derivative: true,
        ..ModelExchange::default()
    }
}

/// A small valid description: time, one state x (output, exact) with its derivative, an
/// input, a parameter, a calculated parameter and a calculated output.
///
/// | index | name   | causality           | variability | initial          |
/// |-------|--------|---------------------|-------------|------------------|
/// | 1     | time   | independent         | continuous  |                  |
/// | 2     | x      | output              | continuous  | exact, start 1   |
/// | 3     | der(x) | local               | continuous  | (calculated)     |
/// | 4     | u      | input               | continuous  | start 0          |
/// | 5     | k      | parameter           | fixed       | (exact), start 2 |
/// | 6     | k2     | calculatedParameter | fixed       | (calculated)     |
/// | 7     | y      | output              | continuous  | (calculated)     |
pub fn small() -> ModelDescription {
    use Causality::*;
    use Variability::*;
    let mut der_x = real(Some("m/s"), None);
    if let VariableKind::Real { derivative, .. } = &mut der_x {
        *derivative = Some(2);
    }
    let mut md = ModelDescription {
        model_name: "Small".to_owned(),
        variable_naming_convention: VariableNamingConvention::Structured,
        co_simulation: Some(co_simulation("Small")),
        unit_definitions: vec![
            unit(
                "s",
                BaseUnit {
                    s: 1,
                    ..BaseUnit::default()
                },
                vec![],
            ),
            unit(
                "m",
                BaseUnit {
                    m: 1,
                    ..BaseUnit::default()
                },
                vec![display("mm", 1000.0, 0.0)],
            ),
            unit(
                "m/s",
                BaseUnit {
                    m: 1,
                    s: -1,
                    ..BaseUnit::default()
                },
                vec![],
            ),
        ],
        model_variables: vec![
            var(
                "time",
                0,
                Independent,
                Continuous,
                None,
                real(Some("s"), None),
            ),
            var(
                "x",
                1,
                Output,
                Continuous,
                Some(Initial::Exact),
                real(Some("m"), Some(1.0)),
            ),
            var("der(x)", 2, Local, Continuous, None, der_x),
            var("u", 3, Input, Continuous, None, real(None, Some(0.0))),
            var("k", 4, Parameter, Fixed, None, real(None, Some(2.0))),
            var("k2", 5, CalculatedParameter, Fixed, None, real(None, None)),
            var("y", 6, Output, Continuous, None, real(None, None)),
        ],
        model_structure: ModelStructure {
            outputs: vec![
                Unknown::dependent_on(2, [2]),
                Unknown::dependent_on(7, [2, 4]),
            ],
            derivatives: vec![Unknown::dependent_on(3, [2, 4])],
            initial_unknowns: vec![
                Unknown::dependent_on(3, [2, 4, 5]),
                Unknown::dependent_on(6, [5]),
                Unknown::dependent_on(7, [2, 4, 5]),
            ],
        },
        ..ModelDescription::default()
    };
    md.set_content_guid();
    md
}

/// A realistic description of a four-joint exoskeleton, 43 variables of every kind.
pub fn exoskeleton() -> ModelDescription {
    use Causality::*;
    use DependencyKind as K;
    use Variability::*;

    let units = vec![
        unit(
            "s",
            BaseUnit {
                s: 1,
                ..BaseUnit::default()
            },
            vec![display("ms", 1000.0, 0.0)],
        ),
        unit(
            "rad",
            BaseUnit {
                rad: 1,
                ..BaseUnit::default()
            },
            vec![display("deg", DEG_PER_RAD, 0.0)],
        ),
        unit(
            "rad/s",
            BaseUnit {
                rad: 1,
                s: -1,
                ..BaseUnit::default()
            },
            vec![
                display("deg/s", DEG_PER_RAD, 0.0),
                display("rpm", 9.549296585513721, 0.0),
            ],
        ),
        unit(
            "rad/s2",
            BaseUnit {
                rad: 1,
                s: -2,
                ..BaseUnit::default()
            },
            vec![],
        ),
        unit(
            "N.m",
            BaseUnit {
                kg: 1,
                m: 2,
                s: -2,
                ..BaseUnit::default()
            },
            vec![display("N.cm", 100.0, 0.0)],
        ),
        unit(
            "N.m/rad",
            BaseUnit {
                kg: 1,
                m: 2,
                s: -2,
                rad: -1,
                ..BaseUnit::default()
            },
            vec![],
        ),
        unit(
            "N.m.s/rad",
            BaseUnit {
                kg: 1,
                m: 2,
                s: -1,
                rad: -1,
                ..BaseUnit::default()
            },
            vec![],
        ),
        unit(
            "kg",
            BaseUnit {
                kg: 1,
                ..BaseUnit::default()
            },
            vec![display("g", 1000.0, 0.0)],
        ),
        unit(
            "m",
            BaseUnit {
                m: 1,
                ..BaseUnit::default()
            },
            vec![display("mm", 1000.0, 0.0)],
        ),
        unit(
            "kg.m2",
            BaseUnit {
                kg: 1,
                m: 2,
                ..BaseUnit::default()
            },
            vec![],
        ),
        unit(
            "m/s2",
            BaseUnit {
                m: 1,
                s: -2,
                ..BaseUnit::default()
            },
            vec![],
        ),
        unit(
            "W",
            BaseUnit {
                kg: 1,
                m: 2,
                s: -3,
                ..BaseUnit::default()
            },
            vec![],
        ),
        unit(
            "J",
            BaseUnit {
                kg: 1,
                m: 2,
                s: -2,
                ..BaseUnit::default()
            },
            vec![display("kJ", 0.001, 0.0)],
        ),
        unit(
            "degC",
            BaseUnit {
                k: 1,
                offset: 273.15,
                ..BaseUnit::default()
            },
            vec![display("degF", 1.8, 32.0)],
        ),
        unit(
            "mA",
            BaseUnit {
                a: 1,
                factor: 0.001,
                ..BaseUnit::default()
            },
            vec![],
        ),
        unit(
            "cd/mol",
            BaseUnit {
                cd: 1,
                mol: -1,
                ..BaseUnit::default()
            },
            vec![],
        ),
        Unit {
            name: "1".to_owned(),
            base_unit: None,
            display_units: vec![display("%", 100.0, 0.0)],
        },
    ];

    let types = vec![
        SimpleType {
            name: "Angle".to_owned(),
            description: Some("Joint angle, positive in flexion".to_owned()),
            kind: SimpleTypeKind::Real {
                quantity: Some("Angle".to_owned()),
                unit: Some("rad".to_owned()),
                display_unit: Some("deg".to_owned()),
                min: Some(-std::f64::consts::PI),
                max: Some(std::f64::consts::PI),
            },
        },
        SimpleType {
            name: "AngularVelocity".to_owned(),
            description: None,
            kind: SimpleTypeKind::Real {
                quantity: Some("AngularVelocity".to_owned()),
                unit: Some("rad/s".to_owned()),
                display_unit: None,
                min: None,
                max: None,
            },
        },
        SimpleType {
            name: "Torque".to_owned(),
            description: Some("Joint torque about the joint axis".to_owned()),
            kind: SimpleTypeKind::Real {
                quantity: Some("Torque".to_owned()),
                unit: Some("N.m".to_owned()),
                display_unit: None,
                min: Some(-200.0),
                max: Some(200.0),
            },
        },
        SimpleType {
            name: "ControlMode".to_owned(),
            description: Some("0 off, 1 torque, 2 impedance, 3 position".to_owned()),
            kind: SimpleTypeKind::Integer {
                quantity: None,
                min: Some(0),
                max: Some(3),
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
    ];

    let typed = |declared: &str, start: Option<f64>| {
        R {
            declared_type: Some(declared.to_owned()),
            start,
            ..R::default()
        }
        .kind()
    };
    let derivative_of = |state: u32, unit: &str| {
        R {
            unit: Some(unit.to_owned()),
            derivative: Some(state),
            ..R::default()
        }
        .kind()
    };

    let mut v = Vec::new();
    // 1
    v.push(var(
        "time",
        0,
        Independent,
        Continuous,
        None,
        real(Some("s"), None),
    ));
    // 2..=5 joint angles: states, outputs, exact
    for (i, start) in [0.1, -0.2, 0.35, 0.0].into_iter().enumerate() {
        let mut s = var(
            &format!("phi[{}]", i + 1),
            1 + i as u32,
            Output,
            Continuous,
            Some(Initial::Exact),
            typed("Angle", Some(start)),
        );
        s.description = Some(format!("Angle of joint {} (rad)", i + 1));
        v.push(s);
    }
    // 6..=9 joint velocities: states, outputs, exact
    for i in 0..4u32 {
        v.push(var(
            &format!("omega[{}]", i + 1),
            5 + i,
            Output,
            Continuous,
            Some(Initial::Exact),
            typed("AngularVelocity", Some(0.0)),
        ));
    }
    // 10..=13 der(phi[i]) = omega[i]
    for i in 0..4u32 {
        v.push(var(
            &format!("der(phi[{}])", i + 1),
            9 + i,
            Local,
            Continuous,
            None,
            derivative_of(2 + i, "rad/s"),
        ));
    }
    // 14..=17 der(omega[i])
    for i in 0..4u32 {
        v.push(var(
            &format!("der(omega[{}])", i + 1),
            13 + i,
            Local,
            Continuous,
            Some(Initial::Calculated),
            derivative_of(6 + i, "rad/s2"),
        ));
    }
    // 18..=21 motor torques: inputs
    for i in 0..4u32 {
        let mut tau = var(
            &format!("tau_motor[{}]", i + 1),
            17 + i,
            Input,
            Continuous,
            None,
            typed("Torque", Some(0.0)),
        );
        if i == 0 {
            tau.can_handle_multiple_set_per_time_instant = Some(true);
        }
        v.push(tau);
    }
    // 22 enable (Boolean input, vr 0 like time: value references are per base type)
    v.push(var(
        "enable",
        0,
        Input,
        Discrete,
        None,
        VariableKind::Boolean {
            declared_type: Some("Switch".to_owned()),
            start: Some(true),
        },
    ));
    // 23 mode (Integer input)
    v.push(var(
        "mode",
        0,
        Input,
        Discrete,
        None,
        VariableKind::Integer {
            declared_type: Some("ControlMode".to_owned()),
            min: None,
            max: None,
            start: Some(1),
        },
    ));
    // 24..=29 parameters
    let params: [(&str, &str, f64, Variability); 6] = [
        ("m_thigh", "kg", 7.5, Fixed),
        ("m_shank", "kg", 3.25, Fixed),
        ("l_thigh", "m", 0.43, Fixed),
        ("l_shank", "m", 0.41, Fixed),
        ("k_spring", "N.m/rad", 30.0, Tunable),
        ("d_damper", "N.m.s/rad", 0.5, Tunable),
    ];
    for (j, (name, u, start, variability)) in params.into_iter().enumerate() {
        let mut kind = real(Some(u), Some(start));
        if let VariableKind::Real {
            min, display_unit, ..
        } = &mut kind
        {
            *min = Some(0.0);
            if u == "m" {
                *display_unit = Some("mm".to_owned());
            }
        }
        v.push(var(name, 21 + j as u32, Parameter, variability, None, kind));
    }
    // 30 gravity: local constant
    v.push(var(
        "g",
        27,
        Local,
        Constant,
        Some(Initial::Exact),
        R {
            quantity: Some("Acceleration".to_owned()),
            unit: Some("m/s2".to_owned()),
            start: Some(9.80665),
            ..R::default()
        }
        .kind(),
    ));
    // 31 total mass: calculated parameter (initial calculated by default)
    v.push(var(
        "m_total",
        28,
        CalculatedParameter,
        Fixed,
        None,
        real(Some("kg"), None),
    ));
    // 32 inertia: calculated parameter with an iteration start
    v.push(var(
        "I_total",
        29,
        CalculatedParameter,
        Tunable,
        Some(Initial::Approx),
        R {
            unit: Some("kg.m2".to_owned()),
            nominal: Some(0.1),
            start: Some(0.12),
            ..R::default()
        }
        .kind(),
    ));
    // 33..=35 calculated outputs
    v.push(var(
        "E_kin",
        30,
        Output,
        Continuous,
        None,
        real(Some("J"), None),
    ));
    v.push(var(
        "E_pot",
        31,
        Output,
        Continuous,
        Some(Initial::Calculated),
        real(Some("J"), None),
    ));
    v.push(var(
        "P_motor",
        32,
        Output,
        Continuous,
        None,
        real(Some("W"), None),
    ));
    // 36 local algebraic
    v.push(var(
        "tau_spring[1]",
        33,
        Local,
        Continuous,
        None,
        R {
            declared_type: Some("Torque".to_owned()),
            display_unit: Some("N.cm".to_owned()),
            unit: Some("N.m".to_owned()),
            ..R::default()
        }
        .kind(),
    ));
    // 37 step counter: Integer output, exact
    v.push(var(
        "step_count",
        1,
        Output,
        Discrete,
        Some(Initial::Exact),
        VariableKind::Integer {
            declared_type: None,
            min: Some(0),
            max: None,
            start: Some(0),
        },
    ));
    // 38 contact: Boolean output, calculated
    v.push(var(
        "contact",
        1,
        Output,
        Discrete,
        None,
        VariableKind::Boolean {
            declared_type: None,
            start: None,
        },
    ));
    // 39 status text: String output, exact
    v.push(var(
        "status",
        0,
        Output,
        Discrete,
        Some(Initial::Exact),
        VariableKind::String {
            declared_type: None,
            start: Some("ok <&> \"quoted\" 'single'".to_owned()),
        },
    ));
    // 40 temperature: output with initial approx (needs a start, is an initial unknown)
    v.push(var(
        "T_motor",
        34,
        Output,
        Continuous,
        Some(Initial::Approx),
        R {
            unit: Some("degC".to_owned()),
            display_unit: Some("degF".to_owned()),
            relative_quantity: false,
            start: Some(36.6),
            max: Some(120.0),
            ..R::default()
        }
        .kind(),
    ));
    // 41 local discrete with a nasty description and extreme numbers
    let mut filtered = var(
        "u_filtered",
        35,
        Local,
        Discrete,
        Some(Initial::Exact),
        R {
            relative_quantity: true,
            min: Some(-1e300),
            max: Some(1.7976931348623157e308),
            nominal: Some(5e-324),
            start: Some(1e-7),
            reinit: false,
            ..R::default()
        }
        .kind(),
    );
    filtered.description =
        Some("Filtered <input> & \"more\" 'quotes'\nsecond line\ttab\r\nφ Kniewinkel ✓".to_owned());
    v.push(filtered);
    // 42 label: String parameter
    v.push(var(
        "label",
        1,
        Parameter,
        Fixed,
        None,
        VariableKind::String {
            declared_type: Some("Label".to_owned()),
            start: Some("exo <v1> & co".to_owned()),
        },
    ));
    // 43 flag: Boolean parameter
    v.push(var(
        "use_friction",
        2,
        Parameter,
        Tunable,
        Some(Initial::Exact),
        VariableKind::Boolean {
            declared_type: Some("Switch".to_owned()),
            start: Some(false),
        },
    ));
    assert_eq!(v.len(), 43);

    let phi = |i: u32| 2 + i;
    let omega = |i: u32| 6 + i;
    let tau = |i: u32| 18 + i;

    let mut outputs = Vec::new();
    for i in 0..4 {
        outputs.push(Unknown {
            index: phi(i),
            dependencies: deps(&[(phi(i), K::Constant)]),
        });
    }
    for i in 0..4 {
        outputs.push(Unknown {
            index: omega(i),
            dependencies: deps(&[(omega(i), K::Constant)]),
        });
    }
    outputs.push(Unknown::dependent_on(33, (2..=9).collect::<Vec<_>>()));
    outputs.push(Unknown {
        index: 34,
        dependencies: deps(&[
            (2, K::Dependent),
            (3, K::Dependent),
            (4, K::Dependent),
            (5, K::Dependent),
        ]),
    });
    outputs.push(Unknown {
        index: 35,
        dependencies: deps(&[
            (6, K::Fixed),
            (7, K::Fixed),
            (18, K::Tunable),
            (19, K::Tunable),
            (22, K::Discrete),
        ]),
    });
    outputs.push(Unknown::new(37));
    outputs.push(Unknown {
        index: 38,
        dependencies: Some(vec![]),
    });
    outputs.push(Unknown::new(39));
    outputs.push(Unknown {
        index: 40,
        dependencies: deps(&[(1, K::Dependent)]),
    });

    let mut derivatives = Vec::new();
    for i in 0..4 {
        derivatives.push(Unknown {
            index: 10 + i,
            dependencies: deps(&[(omega(i), K::Constant)]),
        });
    }
    for i in 0..4 {
        let mut list: Vec<(u32, DependencyKind)> = (0..4).map(|j| (phi(j), K::Dependent)).collect();
        list.extend((0..4).map(|j| (omega(j), K::Dependent)));
        list.push((tau(i), K::Fixed));
        list.push((22, K::Discrete));
        list.push((23, K::Discrete));
        derivatives.push(Unknown {
            index: 14 + i,
            dependencies: deps(&list),
        });
    }

    let mut initial_unknowns = Vec::new();
    for i in 0..4 {
        initial_unknowns.push(Unknown::dependent_on(10 + i, [omega(i)]));
    }
    for i in 0..4 {
        initial_unknowns.push(Unknown {
            index: 14 + i,
            dependencies: deps(&[
                (2, K::Dependent),
                (3, K::Dependent),
                (4, K::Dependent),
                (5, K::Dependent),
                (tau(i), K::Constant),
                (24, K::Dependent),
                (25, K::Dependent),
                (28, K::Dependent),
                (29, K::Dependent),
                (30, K::Dependent),
            ]),
        });
    }
    initial_unknowns.push(Unknown::dependent_on(31, [24, 25]));
    initial_unknowns.push(Unknown::dependent_on(32, [24, 25, 26, 27]));
    initial_unknowns.push(Unknown::dependent_on(33, [6, 7, 8, 9, 24, 25]));
    initial_unknowns.push(Unknown::new(34));
    initial_unknowns.push(Unknown::dependent_on(35, [6, 7, 8, 9, 18, 19, 20, 21]));
    initial_unknowns.push(Unknown {
        index: 38,
        dependencies: Some(vec![]),
    });
    initial_unknowns.push(Unknown::dependent_on(40, [1]));

    let mut md = ModelDescription {
        fmi_version: "2.0".to_owned(),
        model_name: "KneeExo4 \"passive\" <v2> & co".to_owned(),
        guid: String::new(),
        description: Some(
            "Four-joint lower-limb exoskeleton: rigid links, spring & damper at each joint"
                .to_owned(),
        ),
        author: Some("Exo Lab <exo@example.org>".to_owned()),
        version: Some("0.1.0".to_owned()),
        copyright: Some("© 2024 Exo Lab".to_owned()),
        license: Some("MIT OR Apache-2.0".to_owned()),
        generation_tool: Some("fmu-export 0.1.0".to_owned()),
        generation_date_and_time: Some("2024-05-01T12:00:00Z".to_owned()),
        variable_naming_convention: VariableNamingConvention::Structured,
        number_of_event_indicators: 0,
        model_exchange: None,
        co_simulation: Some(CoSimulation {
            model_identifier: "exo_fmu".to_owned(),
            needs_execution_tool: false,
            can_handle_variable_communication_step_size: true,
            can_interpolate_inputs: false,
            max_output_derivative_order: 0,
            can_run_asynchronuously: false,
            can_be_instantiated_only_once_per_process: false,
            can_not_use_memory_management_functions: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivative: false,
        }),
        unit_definitions: units,
        type_definitions: types,
        log_categories: vec![
            LogCategory {
                name: "logEvents".to_owned(),
                description: Some("Events & state changes".to_owned()),
            },
            LogCategory {
                name: "logStatusWarning".to_owned(),
                description: None,
            },
            LogCategory {
                name: "logStatusDiscard".to_owned(),
                description: Some("Refused steps (\"Discard\")".to_owned()),
            },
            LogCategory {
                name: "logStatusError".to_owned(),
                description: None,
            },
            LogCategory {
                name: "logAll".to_owned(),
                description: Some("Everything <verbose>".to_owned()),
            },
        ],
        default_experiment: Some(DefaultExperiment {
            start_time: Some(0.0),
            stop_time: Some(10.0),
            tolerance: Some(1e-6),
            step_size: Some(1e-3),
        }),
        model_variables: v,
        model_structure: ModelStructure {
            outputs,
            derivatives,
            initial_unknowns,
        },
    };
    md.set_content_guid();
    md
}

/// Asserts that `validate` reports a problem containing `needle`.
pub fn assert_problem(md: &ModelDescription, needle: &str) {
    let problems = md.validate();
    assert!(
        problems.iter().any(|p| p.contains(needle)),
        "expected a problem containing {needle:?}, got {problems:#?}"
    );
}
