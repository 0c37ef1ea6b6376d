//! The FMI 3.0 C boundary: every fmi3* function of FMI 3.0.1 (`fmi3Functions.h`), Model Exchange
//! and Co-Simulation, on the same instances, state machine and safe methods as FMI 2.0
//! (`ffi.rs`). An FMI 3.0 instance is an [`Instance`] with an FMI 3.0 logger: the guard, the
//! refusals and their logging are FMI 2.0's, and the state machine is the table of `state.rs`
//! with its FMI 3.0 differences ([`crate::state::Call::allowed`]).
//!
//! What FMI 3.0 adds and these models do not use is refused with fmi3Error and a logged reason:
//! Scheduled Execution, clocks, configuration mode (no structural parameters), adjoint
//! derivatives, the event mode of Co-Simulation and early return (the description declares
//! none of them), and variables of the types the models have none of (Float32, the 8-, 16- and
//! 64-bit integers, String, Binary) beyond an empty call.

#![allow(non_snake_case, clippy::missing_safety_doc, clippy::too_many_arguments)]

use std::ffi::{c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;

use fmi::*;
use fmu_core::sim::VarType;

use crate::ffi::{guard, guard_logged, model_for, ok, slice, slice_mut};
use crate::instance::{FmiResult, Instance, Logger, Refusal};
use crate::state::{Call, Interface};
use fmu_registry::LogCategory;

/// The FMI 3.0 names of the FMI 2.0 functions the safe methods name in their messages, longest
/// first so that a name that contains another is replaced whole; any other `fmi2` prefix
/// becomes `fmi3` (fmi2DoStep is fmi3DoStep).
const RENAMED: &[(&str, &str)] = &[
    ("fmi2GetRealOutputDerivatives", "fmi3GetOutputDerivatives"),
    (
        "fmi2GetRealStatus(fmi2LastSuccessfulTime)",
        "fmi3DoStep's lastSuccessfulTime",
    ),
    ("fmi2SerializedFMUstateSize", "fmi3SerializedFMUStateSize"),
    ("fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState"),
    ("fmi2SerializeFMUstate", "fmi3SerializeFMUState"),
    ("fmi2GetFMUstate", "fmi3GetFMUState"),
    ("fmi2SetFMUstate", "fmi3SetFMUState"),
    ("fmi2FreeFMUstate", "fmi3FreeFMUState"),
    ("fmi2GetDerivatives", "fmi3GetContinuousStateDerivatives"),
    ("fmi2NewDiscreteStates", "fmi3UpdateDiscreteStates"),
    ("fmi2SetupExperiment", "fmi3EnterInitializationMode"),
    ("fmi2Terminated is", "terminateSimulation is"),
    ("fmi2GetInteger", "fmi3GetInt32"),
    ("fmi2SetInteger", "fmi3SetInt32"),
    ("fmi2GetReal", "fmi3GetFloat64"),
    ("fmi2SetReal", "fmi3SetFloat64"),
    ("fmi2Instantiate", "fmi3Instantiate"),
    ("fmi2Discard", "fmi3Discard"),
    ("fmi2Error", "fmi3Error"),
];

/// `message` with the FMI 2.0 function names replaced by their FMI 3.0 counterparts.
pub fn fmi3_names(message: &str) -> String {
    if !message.contains("fmi2") {
        return message.to_owned();
    }
    let mut s = message.to_owned();
    for (old, new) in RENAMED {
        if s.contains(old) {
            s = s.replace(old, new);
        }
    }
    s.replace("fmi2", "fmi3")
}

/// Logs through an FMI 3.0 callback before an instance exists (fmi3Instantiate* failures).
unsafe fn log_without_instance(
    environment: fmi3InstanceEnvironment,
    log: fmi3LogMessageCallback,
    message: &str,
) {
    if let Some(log) = log {
        let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
        log(
            environment,
            fmi3Error,
            LogCategory::StatusError.c_name().as_ptr(),
            text.as_ptr(),
        );
    }
}

/// The shared part of fmi3InstantiateModelExchange and fmi3InstantiateCoSimulation: the token
/// selects the model, the instance gets the FMI 3.0 logger. Null (and a logged reason) on
/// failure.
unsafe fn instantiate(
    fname: &str,
    interface: Interface,
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    refuse: Option<String>,
) -> fmi3Instance {
    let r = catch_unwind(AssertUnwindSafe(|| {
        let fail = |msg: String| {
            log_without_instance(instanceEnvironment, logMessage, &format!("{fname}: {msg}"));
            ptr::null_mut::<c_void>()
        };
        if let Some(why) = refuse {
            return fail(why);
        }
        if instanceName.is_null() || CStr::from_ptr(instanceName).to_bytes().is_empty() {
            return fail("instanceName is null or empty; give the instance a name".into());
        }
        if instantiationToken.is_null() {
            return fail("instantiationToken is null".into());
        }
        let name = CStr::from_ptr(instanceName).to_owned();
        let token = CStr::from_ptr(instantiationToken)
            .to_string_lossy()
            .into_owned();
        let entry = match model_for(&token) {
            Ok(e) => e,
            Err(msg) => return fail(fmi3_names(&msg).replace("GUID", "instantiationToken")),
        };
        let info = (entry.info)();
        let inst = Box::new(Instance::new(
            name,
            token,
            info,
            entry,
            interface,
            Logger::Fmi3 {
                environment: instanceEnvironment,
                log: logMessage,
            },
            loggingOn,
        ));
        if !resourcePath.is_null() {
            let path = CStr::from_ptr(resourcePath).to_string_lossy();
            inst.log_call(|| {
                format!("{fname}: resource path {path}; this model needs no resources")
            });
        }
        crate::ffi::register(inst, "fmi3FreeInstance").unwrap_or_else(fail)
    }));
    r.unwrap_or(ptr::null_mut())
}

/// A refusal for a function of FMI 3.0 these FMUs do not provide (the description says so).
fn unsupported(what: &str) -> FmiResult<fmi3Status> {
    Err(Refusal::error(format!(
        "{what}; see the capability flags of modelDescription.xml"
    )))
}

/// Checks that an FMI 3.0 getter or setter of scalars got one value per value reference.
fn same_length(fname: &str, n_vr: usize, n_values: usize) -> FmiResult {
    if n_vr == n_values {
        return Ok(());
    }
    Err(Refusal::error(format!(
        "{fname}: {n_vr} value references but {n_values} values; every variable of this FMU is a scalar"
    )))
}

// --- inquiry, logging, instantiation -------------------------------------------------------

/// fmi3GetVersion.
#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const fmi3Char {
    fmi3Version.as_ptr()
}

/// fmi3SetDebugLogging.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: fmi3Instance,
    loggingOn: fmi3Boolean,
    nCategories: usize,
    categories: *const fmi3String,
) -> fmi3Status {
    guard(
        instance,
        Call::SetDebugLogging,
        "fmi3SetDebugLogging",
        |i| {
            let cats = slice(categories, nCategories, "categories")?;
            i.set_debug_logging(loggingOn, cats).map(ok)
        },
    )
}

/// fmi3InstantiateModelExchange.
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    _visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
) -> fmi3Instance {
    instantiate(
        "fmi3InstantiateModelExchange",
        Interface::ModelExchange,
        instanceName,
        instantiationToken,
        resourcePath,
        loggingOn,
        instanceEnvironment,
        logMessage,
        None,
    )
}

/// fmi3InstantiateCoSimulation: without event mode, early return or intermediate variables
/// (the description declares hasEventMode, mightReturnEarlyFromDoStep and
/// providesIntermediateUpdate false); asking for event mode or for intermediate variables is
/// refused, earlyReturnAllowed is accepted and never used.
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    _visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    eventModeUsed: fmi3Boolean,
    _earlyReturnAllowed: fmi3Boolean,
    _requiredIntermediateVariables: *const fmi3ValueReference,
    nRequiredIntermediateVariables: usize,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _intermediateUpdate: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    let refuse = if eventModeUsed {
        Some("eventModeUsed is true, but this FMU has no event mode in Co-Simulation (hasEventMode=\"false\"): instantiate it with eventModeUsed = false".to_owned())
    } else if nRequiredIntermediateVariables > 0 {
        Some(format!("{nRequiredIntermediateVariables} intermediate variables requested, but this FMU provides no intermediate update (providesIntermediateUpdate=\"false\")"))
    } else {
        None
    };
    instantiate(
        "fmi3InstantiateCoSimulation",
        Interface::CoSimulation,
        instanceName,
        instantiationToken,
        resourcePath,
        loggingOn,
        instanceEnvironment,
        logMessage,
        refuse,
    )
}

/// fmi3InstantiateScheduledExecution: not provided (the description has no
/// `<ScheduledExecution>`); returns null with a logged reason.
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _instanceName: fmi3String,
    _instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    _loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _clockUpdate: fmi3ClockUpdateCallback,
    _lockPreemption: fmi3LockPreemptionCallback,
    _unlockPreemption: fmi3UnlockPreemptionCallback,
) -> fmi3Instance {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        log_without_instance(instanceEnvironment, logMessage, "fmi3InstantiateScheduledExecution: this FMU provides Model Exchange and Co-Simulation, not Scheduled Execution");
    }));
    ptr::null_mut()
}

/// fmi3FreeInstance: frees the instance and its FMU states; a null, freed or foreign instance
/// is ignored unread.
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
    crate::ffi::fmi2FreeInstance(instance)
}

// --- life cycle ----------------------------------------------------------------------------

/// fmi3EnterInitializationMode: the experiment (FMI 2.0's fmi2SetupExperiment), then
/// Initialization Mode.
#[no_mangle]
pub extern "C" fn fmi3EnterInitializationMode(
    instance: fmi3Instance,
    toleranceDefined: fmi3Boolean,
    tolerance: fmi3Float64,
    startTime: fmi3Float64,
    stopTimeDefined: fmi3Boolean,
    stopTime: fmi3Float64,
) -> fmi3Status {
    guard_logged(
        instance,
        Call::EnterInitializationMode,
        "fmi3EnterInitializationMode",
        || {
            format!("fmi3EnterInitializationMode(toleranceDefined={toleranceDefined}, tolerance={tolerance}, startTime={startTime}, stopTimeDefined={stopTimeDefined}, stopTime={stopTime})")
        },
        |i| {
            // All or nothing: a refused entry leaves the experiment as it was.
            let before = i.experiment();
            i.setup_experiment(
                toleranceDefined.then_some(tolerance),
                startTime,
                stopTimeDefined.then_some(stopTime),
            )?;
            i.enter_initialization_mode().map(ok).inspect_err(|_| {
                i.restore_experiment(before);
            })
        },
    )
}

/// fmi3ExitInitializationMode: Step Mode (Co-Simulation) or Event Mode (Model Exchange).
#[no_mangle]
pub extern "C" fn fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status {
    guard(
        instance,
        Call::ExitInitializationMode,
        "fmi3ExitInitializationMode",
        |i| i.exit_initialization_mode().map(ok),
    )
}

/// fmi3EnterEventMode (Model Exchange; Co-Simulation has no event mode here).
#[no_mangle]
pub extern "C" fn fmi3EnterEventMode(instance: fmi3Instance) -> fmi3Status {
    guard(instance, Call::EnterEventMode, "fmi3EnterEventMode", |i| {
        i.enter_event_mode().map(ok)
    })
}

/// fmi3Terminate.
#[no_mangle]
pub extern "C" fn fmi3Terminate(instance: fmi3Instance) -> fmi3Status {
    guard(instance, Call::Terminate, "fmi3Terminate", |i| {
        i.terminate().map(ok)
    })
}

/// fmi3Reset.
#[no_mangle]
pub extern "C" fn fmi3Reset(instance: fmi3Instance) -> fmi3Status {
    guard(instance, Call::Reset, "fmi3Reset", |i| i.reset().map(ok))
}

// --- getting and setting values ------------------------------------------------------------

/// fmi3GetFloat64: Real variables, and `time` and the event indicators after the table.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    guard(instance, Call::GetVariable, "fmi3GetFloat64", |i| {
        same_length("fmi3GetFloat64", nValueReferences, nValues)?;
        let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
        let out = slice_mut(values, nValues, "values")?;
        i.get_float64(vrs, out).map(ok)
    })
}

/// fmi3SetFloat64.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    guard(instance, Call::SetVariable, "fmi3SetFloat64", |i| {
        same_length("fmi3SetFloat64", nValueReferences, nValues)?;
        let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
        let vals = slice(values, nValues, "values")?;
        i.set_values(vrs, vals, VarType::Real, "fmi3SetFloat64")
            .map(ok)
    })
}

/// fmi3GetInt32: the Integer variables.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetInt32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Int32,
    nValues: usize,
) -> fmi3Status {
    guard(instance, Call::GetVariable, "fmi3GetInt32", |i| {
        same_length("fmi3GetInt32", nValueReferences, nValues)?;
        let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
        let out = slice_mut(values, nValues, "values")?;
        i.get_values(vrs, VarType::Integer, "fmi3GetInt32", |k, x| {
            out[k] = x as i32
        })
        .map(ok)
    })
}

/// fmi3SetInt32.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Int32,
    nValues: usize,
) -> fmi3Status {
    guard(instance, Call::SetVariable, "fmi3SetInt32", |i| {
        same_length("fmi3SetInt32", nValueReferences, nValues)?;
        let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
        let vals = slice(values, nValues, "values")?;
        let v: Vec<f64> = vals.iter().map(|&x| x as f64).collect();
        i.set_values(vrs, &v, VarType::Integer, "fmi3SetInt32")
            .map(ok)
    })
}

/// fmi3GetBoolean: the Boolean variables.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetBoolean(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    guard(instance, Call::GetVariable, "fmi3GetBoolean", |i| {
        same_length("fmi3GetBoolean", nValueReferences, nValues)?;
        let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
        // Written as bytes: the importer's array may hold values that are not valid Rust bools
        // before it is written.
        let out = slice_mut(values as *mut u8, nValues, "values")?;
        i.get_values(vrs, VarType::Boolean, "fmi3GetBoolean", |k, x| {
            out[k] = u8::from(x != 0.0)
        })
        .map(ok)
    })
}

/// fmi3SetBoolean.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetBoolean(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    guard(instance, Call::SetVariable, "fmi3SetBoolean", |i| {
        same_length("fmi3SetBoolean", nValueReferences, nValues)?;
        let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
        // Read the C bools as bytes: a value other than 0 or 1 is not a valid Rust bool.
        let vals = slice(values as *const u8, nValues, "values")?;
        let v: Vec<f64> = vals
            .iter()
            .map(|&b| if b != 0 { 1.0 } else { 0.0 })
            .collect();
        i.set_values(vrs, &v, VarType::Boolean, "fmi3SetBoolean")
            .map(ok)
    })
}

/// The getters and setters of the types these models have no variable of: an empty call is
/// fine, any value reference is refused, naming its variable's type.
macro_rules! no_variables_of_this_type {
    ($($get:ident / $set:ident : $ty:ty, $name:literal;)*) => {$(
        #[doc = concat!("fmi3Get", $name, ": the models have no ", $name, " variables.")]
        #[no_mangle]
        pub unsafe extern "C" fn $get(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut $ty,
            nValues: usize,
        ) -> fmi3Status {
            guard(instance, Call::GetVariable, stringify!($get), |i| {
                same_length(stringify!($get), nValueReferences, nValues)?;
                let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
                let _ = slice_mut(values, nValues, "values")?;
                i.refuse_type(vrs, $name, stringify!($get)).map(ok)
            })
        }

        #[doc = concat!("fmi3Set", $name, ": the models have no ", $name, " variables.")]
        #[no_mangle]
        pub unsafe extern "C" fn $set(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const $ty,
            nValues: usize,
        ) -> fmi3Status {
            guard(instance, Call::SetVariable, stringify!($set), |i| {
                same_length(stringify!($set), nValueReferences, nValues)?;
                let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
                let _ = slice(values, nValues, "values")?;
                i.refuse_type(vrs, $name, stringify!($set)).map(ok)
            })
        }
    )*};
}

no_variables_of_this_type! {
    fmi3GetFloat32 / fmi3SetFloat32: fmi3Float32, "Float32";
    fmi3GetInt8 / fmi3SetInt8: fmi3Int8, "Int8";
    fmi3GetUInt8 / fmi3SetUInt8: fmi3UInt8, "UInt8";
    fmi3GetInt16 / fmi3SetInt16: fmi3Int16, "Int16";
    fmi3GetUInt16 / fmi3SetUInt16: fmi3UInt16, "UInt16";
    fmi3GetUInt32 / fmi3SetUInt32: fmi3UInt32, "UInt32";
    fmi3GetInt64 / fmi3SetInt64: fmi3Int64, "Int64";
    fmi3GetUInt64 / fmi3SetUInt64: fmi3UInt64, "UInt64";
    fmi3GetString / fmi3SetString: fmi3String, "String";
}

/// fmi3GetBinary: the models have no Binary variables.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    valueSizes: *mut usize,
    values: *mut fmi3Binary,
    nValues: usize,
) -> fmi3Status {
    guard(instance, Call::GetVariable, "fmi3GetBinary", |i| {
        same_length("fmi3GetBinary", nValueReferences, nValues)?;
        let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
        let _ = slice_mut(valueSizes, nValues, "valueSizes")?;
        let _ = slice_mut(values, nValues, "values")?;
        i.refuse_type(vrs, "Binary", "fmi3GetBinary").map(ok)
    })
}

/// fmi3SetBinary: the models have no Binary variables.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    valueSizes: *const usize,
    values: *const fmi3Binary,
    nValues: usize,
) -> fmi3Status {
    guard(instance, Call::SetVariable, "fmi3SetBinary", |i| {
        same_length("fmi3SetBinary", nValueReferences, nValues)?;
        let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
        let _ = slice(valueSizes, nValues, "valueSizes")?;
        let _ = slice(values, nValues, "values")?;
        i.refuse_type(vrs, "Binary", "fmi3SetBinary").map(ok)
    })
}

/// fmi3GetClock: the models have no clocks.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetClock(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _values: *mut fmi3Clock,
) -> fmi3Status {
    guard(instance, Call::GetVariable, "fmi3GetClock", |i| {
        let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
        i.refuse_type(vrs, "Clock", "fmi3GetClock").map(ok)
    })
}

/// fmi3SetClock: the models have no clocks.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetClock(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _values: *const fmi3Clock,
) -> fmi3Status {
    guard(instance, Call::SetVariable, "fmi3SetClock", |i| {
        let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
        i.refuse_type(vrs, "Clock", "fmi3SetClock").map(ok)
    })
}

// --- variable dependencies -----------------------------------------------------------------

/// fmi3GetNumberOfVariableDependencies.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
    instance: fmi3Instance,
    valueReference: fmi3ValueReference,
    nDependencies: *mut usize,
) -> fmi3Status {
    const F: &str = "fmi3GetNumberOfVariableDependencies";
    guard(instance, Call::GetVariableDependencies, F, |i| {
        if nDependencies.is_null() {
            return Err(Refusal::error(format!(
                "{F}: nDependencies is a null pointer"
            )));
        }
        *nDependencies = i.variable_dependencies(valueReference, F)?.len();
        Ok(fmi3OK)
    })
}

/// fmi3GetVariableDependencies: the knowns of the ModelStructure, each a scalar (element
/// index 0) with dependency kind `dependent`.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetVariableDependencies(
    instance: fmi3Instance,
    dependent: fmi3ValueReference,
    elementIndicesOfDependent: *mut usize,
    independents: *mut fmi3ValueReference,
    elementIndicesOfIndependents: *mut usize,
    dependencyKinds: *mut fmi3DependencyKind,
    nDependencies: usize,
) -> fmi3Status {
    const F: &str = "fmi3GetVariableDependencies";
    guard(instance, Call::GetVariableDependencies, F, |i| {
        let deps = i.variable_dependencies(dependent, F)?;
        if deps.len() != nDependencies {
            return Err(Refusal::error(format!(
                "{F}: nDependencies is {nDependencies}, but the variable has {} (fmi3GetNumberOfVariableDependencies)",
                deps.len()
            )));
        }
        let e_dep = slice_mut(
            elementIndicesOfDependent,
            nDependencies,
            "elementIndicesOfDependent",
        )?;
        let ind = slice_mut(independents, nDependencies, "independents")?;
        let e_ind = slice_mut(
            elementIndicesOfIndependents,
            nDependencies,
            "elementIndicesOfIndependents",
        )?;
        let kinds = slice_mut(dependencyKinds, nDependencies, "dependencyKinds")?;
        for (k, vr) in deps.into_iter().enumerate() {
            e_dep[k] = 0;
            ind[k] = vr;
            e_ind[k] = 0;
            kinds[k] = fmi3Dependent;
        }
        Ok(fmi3OK)
    })
}

// --- FMU states ----------------------------------------------------------------------------

/// fmi3GetFMUState.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(
    instance: fmi3Instance,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    crate::ffi::get_fmu_state(instance, FMUState, "fmi3GetFMUState")
}

/// fmi3SetFMUState.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetFMUState(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
) -> fmi3Status {
    crate::ffi::set_fmu_state(instance, FMUState, "fmi3SetFMUState")
}

/// fmi3FreeFMUState.
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(
    instance: fmi3Instance,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    crate::ffi::free_fmu_state(instance, FMUState, "fmi3FreeFMUState")
}

/// fmi3SerializedFMUStateSize.
#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    crate::ffi::serialized_fmu_state_size(instance, FMUState, size, "fmi3SerializedFMUStateSize")
}

/// fmi3SerializeFMUState.
#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    serializedState: *mut fmi3Byte,
    size: usize,
) -> fmi3Status {
    crate::ffi::serialize_fmu_state(
        instance,
        FMUState,
        serializedState as *mut fmi2Byte,
        size,
        "fmi3SerializeFMUState",
    )
}

/// fmi3DeserializeFMUState.
#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    instance: fmi3Instance,
    serializedState: *const fmi3Byte,
    size: usize,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    crate::ffi::deserialize_fmu_state(
        instance,
        serializedState as *const fmi2Byte,
        size,
        FMUState,
        "fmi3DeserializeFMUState",
    )
}

// --- partial derivatives -------------------------------------------------------------------

/// fmi3GetDirectionalDerivative: as fmi2GetDirectionalDerivative (fourth-order central
/// differences of the outputs and state derivatives).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
    instance: fmi3Instance,
    unknowns: *const fmi3ValueReference,
    nUnknowns: usize,
    knowns: *const fmi3ValueReference,
    nKnowns: usize,
    seed: *const fmi3Float64,
    nSeed: usize,
    sensitivity: *mut fmi3Float64,
    nSensitivity: usize,
) -> fmi3Status {
    const F: &str = "fmi3GetDirectionalDerivative";
    guard(instance, Call::GetDirectionalDerivative, F, |i| {
        if nSeed != nKnowns || nSensitivity != nUnknowns {
            return Err(Refusal::error(format!(
                "{F}: {nKnowns} knowns with {nSeed} seeds and {nUnknowns} unknowns with {nSensitivity} sensitivities; every variable of this FMU is a scalar, so the counts must agree"
            )));
        }
        let u = slice(unknowns, nUnknowns, "unknowns")?;
        let k = slice(knowns, nKnowns, "knowns")?;
        let dv = slice(seed, nSeed, "seed")?;
        let out = slice_mut(sensitivity, nSensitivity, "sensitivity")?;
        i.get_directional_derivative(u, k, dv, out).map(ok)
    })
}

/// fmi3GetAdjointDerivative: not provided (providesAdjointDerivatives="false").
#[no_mangle]
pub unsafe extern "C" fn fmi3GetAdjointDerivative(
    instance: fmi3Instance,
    _unknowns: *const fmi3ValueReference,
    _nUnknowns: usize,
    _knowns: *const fmi3ValueReference,
    _nKnowns: usize,
    _seed: *const fmi3Float64,
    _nSeed: usize,
    _sensitivity: *mut fmi3Float64,
    _nSensitivity: usize,
) -> fmi3Status {
    guard(
        instance,
        Call::GetDirectionalDerivative,
        "fmi3GetAdjointDerivative",
        |_| {
            unsupported("fmi3GetAdjointDerivative: this FMU provides directional derivatives, not adjoint ones (providesAdjointDerivatives=\"false\"); use fmi3GetDirectionalDerivative")
        },
    )
}

// --- what these models do not use ----------------------------------------------------------

/// The FMI 3.0 functions of features these FMUs do not have: each refuses with fmi3Error and
/// the reason.
macro_rules! not_provided {
    ($($name:ident ( $($arg:ident : $ty:ty),* ) => $why:literal;)*) => {$(
        #[doc = concat!(stringify!($name), ": not provided: ", $why, ".")]
        #[no_mangle]
        pub extern "C" fn $name(instance: fmi3Instance $(, $arg: $ty)*) -> fmi3Status {
            $(let _ = $arg;)*
            guard(instance, Call::NotProvided, stringify!($name), |_| {
                unsupported(concat!(stringify!($name), ": ", $why))
            })
        }
    )*};
}

not_provided! {
    fmi3EnterConfigurationMode() => "the models have no structural parameters";
    fmi3ExitConfigurationMode() => "the models have no structural parameters";
    fmi3GetIntervalDecimal(vr: *const fmi3ValueReference, n: usize, intervals: *mut fmi3Float64, q: *mut fmi3IntervalQualifier) => "the models have no clocks";
    fmi3GetIntervalFraction(vr: *const fmi3ValueReference, n: usize, c: *mut fmi3UInt64, r: *mut fmi3UInt64, q: *mut fmi3IntervalQualifier) => "the models have no clocks";
    fmi3GetShiftDecimal(vr: *const fmi3ValueReference, n: usize, shifts: *mut fmi3Float64) => "the models have no clocks";
    fmi3GetShiftFraction(vr: *const fmi3ValueReference, n: usize, c: *mut fmi3UInt64, r: *mut fmi3UInt64) => "the models have no clocks";
    fmi3SetIntervalDecimal(vr: *const fmi3ValueReference, n: usize, intervals: *const fmi3Float64) => "the models have no clocks";
    fmi3SetIntervalFraction(vr: *const fmi3ValueReference, n: usize, c: *const fmi3UInt64, r: *const fmi3UInt64) => "the models have no clocks";
    fmi3SetShiftDecimal(vr: *const fmi3ValueReference, n: usize, shifts: *const fmi3Float64) => "the models have no clocks";
    fmi3SetShiftFraction(vr: *const fmi3ValueReference, n: usize, c: *const fmi3UInt64, r: *const fmi3UInt64) => "the models have no clocks";
    fmi3EvaluateDiscreteStates() => "the models have no discrete states (providesEvaluateDiscreteStates=\"false\")";
    fmi3EnterStepMode() => "Co-Simulation has no event mode here (hasEventMode=\"false\"): fmi3ExitInitializationMode enters Step Mode";
    fmi3ActivateModelPartition(clock: fmi3ValueReference, t: fmi3Float64) => "this FMU has no Scheduled Execution";
}

// --- Model Exchange ------------------------------------------------------------------------

/// fmi3UpdateDiscreteStates (FMI 2.0's fmi2NewDiscreteStates): applies the model's pending
/// events, iterated to the fixed point (discreteStatesNeedUpdate is false); the next time event.
#[no_mangle]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
    instance: fmi3Instance,
    discreteStatesNeedUpdate: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    nominalsOfContinuousStatesChanged: *mut fmi3Boolean,
    valuesOfContinuousStatesChanged: *mut fmi3Boolean,
    nextEventTimeDefined: *mut fmi3Boolean,
    nextEventTime: *mut fmi3Float64,
) -> fmi3Status {
    const F: &str = "fmi3UpdateDiscreteStates";
    guard(instance, Call::NewDiscreteStates, F, |i| {
        let outs = [
            discreteStatesNeedUpdate,
            terminateSimulation,
            nominalsOfContinuousStatesChanged,
            valuesOfContinuousStatesChanged,
            nextEventTimeDefined,
        ];
        if outs.iter().any(|p| p.is_null()) || nextEventTime.is_null() {
            return Err(Refusal::error(format!(
                "{F}: an output argument is a null pointer"
            )));
        }
        let mut info = fmi2EventInfo {
            newDiscreteStatesNeeded: fmi2False,
            terminateSimulation: fmi2False,
            nominalsOfContinuousStatesChanged: fmi2False,
            valuesOfContinuousStatesChanged: fmi2False,
            nextEventTimeDefined: fmi2False,
            nextEventTime: 0.0,
        };
        i.new_discrete_states(&mut info)?;
        *discreteStatesNeedUpdate = info.newDiscreteStatesNeeded != fmi2False;
        *terminateSimulation = info.terminateSimulation != fmi2False;
        *nominalsOfContinuousStatesChanged = info.nominalsOfContinuousStatesChanged != fmi2False;
        *valuesOfContinuousStatesChanged = info.valuesOfContinuousStatesChanged != fmi2False;
        *nextEventTimeDefined = info.nextEventTimeDefined != fmi2False;
        *nextEventTime = info.nextEventTime;
        Ok(fmi3OK)
    })
}

/// fmi3EnterContinuousTimeMode.
#[no_mangle]
pub extern "C" fn fmi3EnterContinuousTimeMode(instance: fmi3Instance) -> fmi3Status {
    guard(
        instance,
        Call::EnterContinuousTimeMode,
        "fmi3EnterContinuousTimeMode",
        |i| i.enter_continuous_time_mode().map(ok),
    )
}

/// fmi3CompletedIntegratorStep: never asks for an event or for the end of the simulation.
#[no_mangle]
pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
    instance: fmi3Instance,
    _noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    enterEventMode: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
) -> fmi3Status {
    const F: &str = "fmi3CompletedIntegratorStep";
    guard(instance, Call::CompletedIntegratorStep, F, |i| {
        if enterEventMode.is_null() || terminateSimulation.is_null() {
            return Err(Refusal::error(format!(
                "{F}: enterEventMode or terminateSimulation is a null pointer"
            )));
        }
        let (enter, stop) = i.completed_integrator_step();
        *enterEventMode = enter;
        *terminateSimulation = stop;
        Ok(fmi3OK)
    })
}

/// fmi3SetTime.
#[no_mangle]
pub extern "C" fn fmi3SetTime(instance: fmi3Instance, time: fmi3Float64) -> fmi3Status {
    guard_logged(
        instance,
        Call::SetTime,
        "fmi3SetTime",
        || format!("fmi3SetTime({time})"),
        |i| i.set_time(time).map(ok),
    )
}

/// fmi3SetContinuousStates.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetContinuousStates(
    instance: fmi3Instance,
    continuousStates: *const fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    guard(
        instance,
        Call::SetContinuousStates,
        "fmi3SetContinuousStates",
        |i| {
            let x = slice(continuousStates, nContinuousStates, "continuousStates")?;
            i.set_continuous_states(x).map(ok)
        },
    )
}

/// fmi3GetContinuousStateDerivatives.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
    instance: fmi3Instance,
    derivatives: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    guard(
        instance,
        Call::GetDerivatives,
        "fmi3GetContinuousStateDerivatives",
        |i| {
            let out = slice_mut(derivatives, nContinuousStates, "derivatives")?;
            i.get_derivatives(out).map(ok)
        },
    )
}

/// fmi3GetEventIndicators.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetEventIndicators(
    instance: fmi3Instance,
    eventIndicators: *mut fmi3Float64,
    nEventIndicators: usize,
) -> fmi3Status {
    guard(
        instance,
        Call::GetEventIndicators,
        "fmi3GetEventIndicators",
        |i| {
            let out = slice_mut(eventIndicators, nEventIndicators, "eventIndicators")?;
            i.get_event_indicators(out).map(ok)
        },
    )
}

/// fmi3GetContinuousStates.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStates(
    instance: fmi3Instance,
    continuousStates: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    guard(
        instance,
        Call::GetContinuousStates,
        "fmi3GetContinuousStates",
        |i| {
            let out = slice_mut(continuousStates, nContinuousStates, "continuousStates")?;
            i.get_continuous_states(out).map(ok)
        },
    )
}

/// fmi3GetNominalsOfContinuousStates.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
    instance: fmi3Instance,
    nominals: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    guard(
        instance,
        Call::GetNominalsOfContinuousStates,
        "fmi3GetNominalsOfContinuousStates",
        |i| {
            let out = slice_mut(nominals, nContinuousStates, "nominals")?;
            i.get_nominals(out).map(ok)
        },
    )
}

/// fmi3GetNumberOfEventIndicators.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(
    instance: fmi3Instance,
    nEventIndicators: *mut usize,
) -> fmi3Status {
    const F: &str = "fmi3GetNumberOfEventIndicators";
    guard(instance, Call::GetNumberOfStates, F, |i| {
        if nEventIndicators.is_null() {
            return Err(Refusal::error(format!(
                "{F}: nEventIndicators is a null pointer"
            )));
        }
        *nEventIndicators = i.event_indicator_count();
        Ok(fmi3OK)
    })
}

/// fmi3GetNumberOfContinuousStates.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(
    instance: fmi3Instance,
    nContinuousStates: *mut usize,
) -> fmi3Status {
    const F: &str = "fmi3GetNumberOfContinuousStates";
    guard(instance, Call::GetNumberOfStates, F, |i| {
        if nContinuousStates.is_null() {
            return Err(Refusal::error(format!(
                "{F}: nContinuousStates is a null pointer"
            )));
        }
        *nContinuousStates = i.continuous_state_count();
        Ok(fmi3OK)
    })
}

// --- Co-Simulation -------------------------------------------------------------------------

/// fmi3GetOutputDerivatives (order 1).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetOutputDerivatives(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    orders: *const fmi3Int32,
    values: *mut fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    const F: &str = "fmi3GetOutputDerivatives";
    guard(instance, Call::GetRealOutputDerivatives, F, |i| {
        same_length(F, nValueReferences, nValues)?;
        let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
        let ord = slice(orders, nValueReferences, "orders")?;
        let out = slice_mut(values, nValues, "values")?;
        i.get_real_output_derivatives(vrs, ord, out).map(ok)
    })
}

/// fmi3DoStep: lands exactly on currentCommunicationPoint + communicationStepSize, never
/// returns early and needs no event handling; after fmi3Discard, `lastSuccessfulTime` is the
/// time the state is kept at and `terminateSimulation` says whether the model can go on.
#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    instance: fmi3Instance,
    currentCommunicationPoint: fmi3Float64,
    communicationStepSize: fmi3Float64,
    _noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    eventHandlingNeeded: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    earlyReturn: *mut fmi3Boolean,
    lastSuccessfulTime: *mut fmi3Float64,
) -> fmi3Status {
    const F: &str = "fmi3DoStep";
    guard(instance, Call::DoStep, F, |i| {
        let outs = [eventHandlingNeeded, terminateSimulation, earlyReturn];
        if outs.iter().any(|p| p.is_null()) || lastSuccessfulTime.is_null() {
            return Err(Refusal::error(format!(
                "{F}: eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime is a null pointer"
            )));
        }
        let r = i.do_step(currentCommunicationPoint, communicationStepSize);
        *eventHandlingNeeded = false;
        *earlyReturn = false;
        *terminateSimulation = i.terminated();
        *lastSuccessfulTime = i.last_successful_time();
        r.map(ok)
    })
}

impl Instance {
    /// Refuses value references of a type these models have no variable of (an empty list is
    /// fine), naming the type of the variable each one is.
    fn refuse_type(&self, vrs: &[u32], ty: &str, fname: &str) -> FmiResult {
        let Some(&vr) = vrs.first() else {
            return Ok(());
        };
        Err(Refusal::error(match self.info.variables.get(vr as usize) {
            Some(v) => format!(
                "{fname}: value reference {vr} ({}) is a {:?} variable; the models have no {ty} variables",
                v.name, v.ty
            ),
            None => format!("{fname}: unknown value reference {vr}; the models have no {ty} variables"),
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::fmi3_names;

    #[test]
    fn messages_name_the_fmi3_functions() {
        assert_eq!(
            fmi3_names("fmi2GetReal: unknown value reference 9"),
            "fmi3GetFloat64: unknown value reference 9"
        );
        assert_eq!(
            fmi3_names("fmi2DoStep from 0 s failed; fmi2Terminated is true"),
            "fmi3DoStep from 0 s failed; terminateSimulation is true"
        );
        assert_eq!(
            fmi3_names("fmi2GetRealOutputDerivatives: x"),
            "fmi3GetOutputDerivatives: x"
        );
        assert_eq!(fmi3_names("no names here"), "no names here");
    }
}
