//! The C boundary: every fmi2* function of FMI 2.0, Co-Simulation and Model Exchange (one library
//! serves both; fmi2Instantiate's fmuType chooses).
//!
//! Each body is one call of [`guard`], which catches panics, checks the component pointer, checks
//! the state machine (one table, `state.rs`), runs the safe method, maps its result to an
//! fmi2Status and logs every refusal through the importer's logger. Raw arrays become slices in
//! one checked helper, [`slice`].

#![allow(non_snake_case, clippy::missing_safety_doc)]

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;

use fmi::*;
use fmu_core::sim::VarType;

use crate::instance::{FmiResult, Instance, Refusal};
use crate::live;
use crate::serialize;
use crate::state::{Call, Interface};
use fmu_registry::registry::{models, ModelEntry};
use fmu_registry::LogCategory;

/// Turns a C array into a slice; a null pointer is refused unless the length is 0.
pub(crate) unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> FmiResult<&'a [T]> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(Refusal::error(format!(
            "argument {what} is a null pointer but its length is {n}"
        )));
    }
    if n > (isize::MAX as usize) / std::mem::size_of::<T>().max(1) {
        return Err(Refusal::error(format!(
            "length {n} of {what} is impossibly large"
        )));
    }
    // SAFETY: non-null, and the caller promises n readable elements.
    Ok(std::slice::from_raw_parts(p, n))
}

pub(crate) unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> FmiResult<&'a mut [T]> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(Refusal::error(format!(
            "argument {what} is a null pointer but its length is {n}"
        )));
    }
    if n > (isize::MAX as usize) / std::mem::size_of::<T>().max(1) {
        return Err(Refusal::error(format!(
            "length {n} of {what} is impossibly large"
        )));
    }
    // SAFETY: non-null, and the caller promises n writable elements.
    Ok(std::slice::from_raw_parts_mut(p, n))
}

pub(crate) fn panic_message(p: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}

/// The guard around every instance function.
pub(crate) fn guard(
    c: fmi2Component,
    call: Call,
    fname: &'static str,
    f: impl FnOnce(&mut Instance) -> FmiResult<fmi2Status>,
) -> fmi2Status {
    guard_logged(c, call, fname, || fname.to_string(), f)
}

/// [`guard`] with the line it logs in category logCalls (formatted only when it is sent): one
/// line per call, with the call's arguments where they say something.
pub(crate) fn guard_logged(
    c: fmi2Component,
    call: Call,
    fname: &'static str,
    describe: impl FnOnce() -> String,
    f: impl FnOnce(&mut Instance) -> FmiResult<fmi2Status>,
) -> fmi2Status {
    // A component that names no live instance (null, freed, foreign) is refused before any
    // memory it points to is read; there is no logger to tell.
    let Some(p) = live::get(c) else {
        return fmi2Error;
    };
    // SAFETY: the table holds only live instances, and the importer does not call one instance
    // from two threads at once (FMI 2.0, section 2.1.5).
    let inst = unsafe { &mut *p };
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        inst.log_call(describe);
        inst.check_version(fname)?;
        inst.check_state(call, fname)?;
        f(inst)
    }));
    match outcome {
        Ok(Ok(status)) => status,
        Ok(Err(refusal)) => {
            inst.log_refusal(&refusal);
            refusal.status.code()
        }
        Err(p) => {
            let msg = format!("{fname}: internal error ({}); the instance is now in the error state: call fmi2Reset or fmi2FreeInstance", panic_message(&p));
            inst.enter_error_state();
            // The logger itself may have panicked; do not let that escape either.
            let _ = catch_unwind(AssertUnwindSafe(|| inst.log_refusal(&Refusal::error(msg))));
            fmi2Error
        }
    }
}

pub(crate) fn ok(_: ()) -> fmi2Status {
    fmi2OK
}

// --- inquiry -------------------------------------------------------------------------------

/// fmi2GetTypesPlatform.
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    fmi2TypesPlatform.as_ptr()
}

/// fmi2GetVersion.
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    fmi2Version.as_ptr()
}

// --- lifecycle -----------------------------------------------------------------------------

/// Logs through the callbacks before an instance exists (fmi2Instantiate failures).
pub(crate) unsafe fn log_without_instance(
    functions: *const fmi2CallbackFunctions,
    name: &CStr,
    message: &str,
) {
    if functions.is_null() {
        return;
    }
    let cb = &*functions;
    if let Some(logger) = cb.logger {
        let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
        logger(
            cb.componentEnvironment,
            name.as_ptr(),
            fmi2Error,
            LogCategory::StatusError.c_name().as_ptr(),
            c"%s".as_ptr(),
            text.as_ptr(),
        );
    }
}

/// Decodes a `file:` URI to a path, percent escapes included (FMI-PITFALLS 6). Returns `None`
/// for anything that is not a file URI.
pub fn file_uri_to_path(uri: &str) -> Option<String> {
    let rest = uri
        .strip_prefix("file://")
        .or_else(|| uri.strip_prefix("file:"))?;
    // file:///path, file://localhost/path, file:/path
    let rest = rest.strip_prefix("localhost").unwrap_or(rest);
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes.get(i + 1..i + 3)?;
            let hex = std::str::from_utf8(hex).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// The model whose GUID (FMI 3.0: instantiation token) is `guid`, or the message that says why
/// none is.
pub(crate) fn model_for(guid: &str) -> Result<ModelEntry, String> {
    let all = models();
    // The build-time table names every model; this build serves those `models()` lists.
    let entry = crate::guids::GUIDS
        .iter()
        .find(|(_, g)| *g == guid)
        .and_then(|(n, _)| all.iter().find(|e| e.name == *n));
    match entry {
        Some(&e) => Ok(e),
        None => {
            let known: Vec<String> = crate::guids::GUIDS
                .iter()
                .filter(|(n, _)| all.iter().any(|e| e.name == *n))
                .map(|(n, g)| format!("{n} {g}"))
                .collect();
            Err(format!(
                "GUID {guid} matches no model of this library (known: {}); the modelDescription.xml and the binary come from different builds: repackage the FMU",
                known.join(", ")
            ))
        }
    }
}

/// Puts a new instance into the table of live instances and returns its component, or the
/// message for an importer that has as many alive as the table holds (`free` names the function
/// that frees one).
pub(crate) fn register(inst: Box<Instance>, free: &str) -> Result<fmi2Component, String> {
    live::insert(inst).map_err(|inst| {
        drop(inst);
        format!(
            "{} instances are alive in this process, the most this library serves at once; free one with {free} first",
            live::CAPACITY
        )
    })
}

/// fmi2Instantiate: checks fmuType and GUID (which selects the model), tolerates a null or
/// unusual resource location. Returns null and logs the reason on failure.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    let r = catch_unwind(AssertUnwindSafe(|| {
        let name: CString = if instanceName.is_null() {
            c"".to_owned()
        } else {
            CStr::from_ptr(instanceName).to_owned()
        };
        let fail = |msg: String| {
            log_without_instance(functions, &name, &format!("fmi2Instantiate: {msg}"));
            ptr::null_mut::<c_void>()
        };
        if functions.is_null() {
            return ptr::null_mut();
        }
        if instanceName.is_null() || name.as_bytes().is_empty() {
            return fail("instanceName is null or empty; give the instance a name".into());
        }
        let interface = match fmuType {
            t if t == fmi2ModelExchange => Interface::ModelExchange,
            t if t == fmi2CoSimulation => Interface::CoSimulation,
            _ => {
                return fail(format!(
                    "fmuType {fmuType} is not an FMI 2.0 interface: pass fmi2ModelExchange = 0 or fmi2CoSimulation = 1"
                ))
            }
        };
        if fmuGUID.is_null() {
            return fail("fmuGUID is null".into());
        }
        let guid = CStr::from_ptr(fmuGUID).to_string_lossy().into_owned();
        let entry = match model_for(&guid) {
            Ok(e) => e,
            Err(msg) => return fail(msg),
        };
        let info = (entry.info)();
        let cb = *functions;
        let inst = Box::new(Instance::new(
            name.clone(),
            guid,
            info,
            entry,
            interface,
            crate::instance::Logger::Fmi2(cb),
            loggingOn != fmi2False,
        ));
        if !fmuResourceLocation.is_null() {
            let loc = CStr::from_ptr(fmuResourceLocation).to_string_lossy();
            let path = file_uri_to_path(&loc);
            inst.log_call(|| format!("fmi2Instantiate: resource location {loc} (path {path:?}); this model needs no resources"));
        }
        register(inst, "fmi2FreeInstance").unwrap_or_else(|msg| fail(msg))
    }));
    r.unwrap_or(ptr::null_mut())
}

/// fmi2FreeInstance: frees the instance and every FMU state it still owns. A null, freed or
/// foreign component is ignored without reading the memory it points to.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if let Some(inst) = live::remove(c) {
        let _ = catch_unwind(AssertUnwindSafe(|| drop(inst)));
    }
}

/// fmi2SetDebugLogging.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    n: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    guard(c, Call::SetDebugLogging, "fmi2SetDebugLogging", |i| {
        let cats = slice(categories, n, "categories")?;
        i.set_debug_logging(loggingOn != fmi2False, cats).map(ok)
    })
}

/// fmi2SetupExperiment.
#[no_mangle]
pub extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    guard_logged(
        c,
        Call::SetupExperiment,
        "fmi2SetupExperiment",
        || {
            format!("fmi2SetupExperiment(toleranceDefined={toleranceDefined}, tolerance={tolerance}, startTime={startTime}, stopTimeDefined={stopTimeDefined}, stopTime={stopTime})")
        },
        |i| {
            i.setup_experiment(
                (toleranceDefined != fmi2False).then_some(tolerance),
                startTime,
                (stopTimeDefined != fmi2False).then_some(stopTime),
            )
            .map(ok)
        },
    )
}

/// fmi2EnterInitializationMode.
#[no_mangle]
pub extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    guard(
        c,
        Call::EnterInitializationMode,
        "fmi2EnterInitializationMode",
        |i| i.enter_initialization_mode().map(ok),
    )
}

/// fmi2ExitInitializationMode.
#[no_mangle]
pub extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    guard(
        c,
        Call::ExitInitializationMode,
        "fmi2ExitInitializationMode",
        |i| i.exit_initialization_mode().map(ok),
    )
}

/// fmi2Terminate.
#[no_mangle]
pub extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    guard(c, Call::Terminate, "fmi2Terminate", |i| {
        i.terminate().map(ok)
    })
}

/// fmi2Reset.
#[no_mangle]
pub extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    guard(c, Call::Reset, "fmi2Reset", |i| i.reset().map(ok))
}

// --- get / set -----------------------------------------------------------------------------

/// fmi2GetReal.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    guard(c, Call::GetVariable, "fmi2GetReal", |i| {
        let vrs = slice(vr, n, "vr")?;
        let out = slice_mut(value, n, "value")?;
        i.get_values(vrs, VarType::Real, "fmi2GetReal", |k, x| out[k] = x)
            .map(ok)
    })
}

/// fmi2GetInteger.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    guard(c, Call::GetVariable, "fmi2GetInteger", |i| {
        let vrs = slice(vr, n, "vr")?;
        let out = slice_mut(value, n, "value")?;
        i.get_values(vrs, VarType::Integer, "fmi2GetInteger", |k, x| {
            out[k] = x as c_int
        })
        .map(ok)
    })
}

/// fmi2GetBoolean.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    guard(c, Call::GetVariable, "fmi2GetBoolean", |i| {
        let vrs = slice(vr, n, "vr")?;
        let out = slice_mut(value, n, "value")?;
        i.get_values(vrs, VarType::Boolean, "fmi2GetBoolean", |k, x| {
            out[k] = if x != 0.0 { fmi2True } else { fmi2False }
        })
        .map(ok)
    })
}

/// fmi2GetString: the models have no String variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    guard(c, Call::GetVariable, "fmi2GetString", |i| {
        let vrs = slice(vr, n, "vr")?;
        let _ = slice_mut(value, n, "value")?;
        i.get_string(vrs, "fmi2GetString").map(ok)
    })
}

/// fmi2SetReal: refuses NaN and Inf, fixed parameters after initialization, calculated outputs.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    guard(c, Call::SetVariable, "fmi2SetReal", |i| {
        let vrs = slice(vr, n, "vr")?;
        let vals = slice(value, n, "value")?;
        i.set_values(vrs, vals, VarType::Real, "fmi2SetReal")
            .map(ok)
    })
}

/// Small fixed buffer for Integer/Boolean sets, so that no allocation happens for short calls.
fn with_f64s<T: Copy>(
    vals: &[T],
    conv: impl Fn(T) -> f64,
    f: impl FnOnce(&[f64]) -> FmiResult,
) -> FmiResult {
    if vals.len() <= 64 {
        let mut buf = [0.0f64; 64];
        for (b, &v) in buf.iter_mut().zip(vals) {
            *b = conv(v);
        }
        f(&buf[..vals.len()])
    } else {
        let v: Vec<f64> = vals.iter().map(|&x| conv(x)).collect();
        f(&v)
    }
}

/// fmi2SetInteger.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    guard(c, Call::SetVariable, "fmi2SetInteger", |i| {
        let vrs = slice(vr, n, "vr")?;
        let vals = slice(value, n, "value")?;
        with_f64s(
            vals,
            |x| x as f64,
            |v| i.set_values(vrs, v, VarType::Integer, "fmi2SetInteger"),
        )
        .map(ok)
    })
}

/// fmi2SetBoolean.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    guard(c, Call::SetVariable, "fmi2SetBoolean", |i| {
        let vrs = slice(vr, n, "vr")?;
        let vals = slice(value, n, "value")?;
        with_f64s(
            vals,
            |x| if x != fmi2False { 1.0 } else { 0.0 },
            |v| i.set_values(vrs, v, VarType::Boolean, "fmi2SetBoolean"),
        )
        .map(ok)
    })
}

/// fmi2SetString: the models have no String variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2String,
) -> fmi2Status {
    guard(c, Call::SetVariable, "fmi2SetString", |i| {
        let vrs = slice(vr, n, "vr")?;
        let _ = slice(value, n, "value")?;
        i.get_string(vrs, "fmi2SetString").map(ok)
    })
}

// --- FMU state -----------------------------------------------------------------------------

/// fmi2GetFMUstate: a new state, or an update of `*state` if it is one of this instance's.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    get_fmu_state(c, state, "fmi2GetFMUstate")
}

/// The body of fmi2GetFMUstate and its FMI 3.0 counterpart, named `fname` in messages.
pub(crate) unsafe fn get_fmu_state(
    c: fmi2Component,
    state: *mut fmi2FMUstate,
    fname: &'static str,
) -> fmi2Status {
    guard(c, Call::GetFmuState, fname, |i| {
        if state.is_null() {
            return Err(Refusal::error(
                "fmi2GetFMUstate: FMUstate is a null pointer",
            ));
        }
        let existing = *state;
        if !existing.is_null() {
            if !i.update_fmu_state(existing) {
                return Err(Refusal::error("fmi2GetFMUstate: *FMUstate is neither null nor a state of this instance; pass a pointer to null to get a new state"));
            }
            return Ok(fmi2OK);
        }
        *state = i.new_fmu_state();
        Ok(fmi2OK)
    })
}

/// fmi2SetFMUstate.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    set_fmu_state(c, state, "fmi2SetFMUstate")
}

/// The body of fmi2SetFMUstate and its FMI 3.0 counterpart, named `fname` in messages.
pub(crate) unsafe fn set_fmu_state(
    c: fmi2Component,
    state: fmi2FMUstate,
    fname: &'static str,
) -> fmi2Status {
    guard(c, Call::SetFmuState, fname, |i| {
        if !i.restore_fmu_state(state) {
            return Err(Refusal::error("fmi2SetFMUstate: the FMUstate is not one made by fmi2GetFMUstate of this instance (or it was freed)"));
        }
        Ok(fmi2OK)
    })
}

/// fmi2FreeFMUstate: tolerates `*state == null`.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    free_fmu_state(c, state, "fmi2FreeFMUstate")
}

/// The body of fmi2FreeFMUstate and its FMI 3.0 counterpart, named `fname` in messages.
pub(crate) unsafe fn free_fmu_state(
    c: fmi2Component,
    state: *mut fmi2FMUstate,
    fname: &'static str,
) -> fmi2Status {
    guard(c, Call::FreeFmuState, fname, |i| {
        if state.is_null() {
            return Err(Refusal::error(
                "fmi2FreeFMUstate: FMUstate is a null pointer",
            ));
        }
        if (*state).is_null() {
            return Ok(fmi2OK);
        }
        if !i.snapshots.free(*state) {
            return Err(Refusal::error("fmi2FreeFMUstate: the FMUstate is not one of this instance's (or it was freed already)"));
        }
        *state = ptr::null_mut();
        Ok(fmi2OK)
    })
}

/// fmi2SerializedFMUstateSize.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    serialized_fmu_state_size(c, state, size, "fmi2SerializedFMUstateSize")
}

/// The body of fmi2SerializedFMUstateSize and its FMI 3.0 counterpart, named `fname` in messages.
pub(crate) unsafe fn serialized_fmu_state_size(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
    fname: &'static str,
) -> fmi2Status {
    guard(c, Call::SerializedFmuStateSize, fname, |i| {
        let Some(snap) = i.snapshots.get(state) else {
            return Err(Refusal::error(
                "fmi2SerializedFMUstateSize: the FMUstate is not one of this instance's",
            ));
        };
        if size.is_null() {
            return Err(Refusal::error(
                "fmi2SerializedFMUstateSize: size is a null pointer",
            ));
        }
        *size = serialize::size(i, snap);
        Ok(fmi2OK)
    })
}

/// fmi2SerializeFMUstate.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    state: fmi2FMUstate,
    bytes: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    serialize_fmu_state(c, state, bytes, size, "fmi2SerializeFMUstate")
}

/// The body of fmi2SerializeFMUstate and its FMI 3.0 counterpart, named `fname` in messages.
pub(crate) unsafe fn serialize_fmu_state(
    c: fmi2Component,
    state: fmi2FMUstate,
    bytes: *mut fmi2Byte,
    size: usize,
    fname: &'static str,
) -> fmi2Status {
    guard(c, Call::SerializeFmuState, fname, |i| {
        let Some(snap) = i.snapshots.get(state) else {
            return Err(Refusal::error(
                "fmi2SerializeFMUstate: the FMUstate is not one of this instance's",
            ));
        };
        let data = serialize::to_bytes(i, snap);
        if size != data.len() {
            return Err(Refusal::error(format!(
                "fmi2SerializeFMUstate: buffer size {size} differs from fmi2SerializedFMUstateSize = {}",
                data.len()
            )));
        }
        let out = slice_mut(bytes as *mut u8, size, "serializedState")?;
        out.copy_from_slice(&data);
        Ok(fmi2OK)
    })
}

/// fmi2DeSerializeFMUstate: refuses a truncated, corrupted or foreign buffer.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    bytes: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    deserialize_fmu_state(c, bytes, size, state, "fmi2DeSerializeFMUstate")
}

/// The body of fmi2DeSerializeFMUstate and its FMI 3.0 counterpart, named `fname` in messages.
pub(crate) unsafe fn deserialize_fmu_state(
    c: fmi2Component,
    bytes: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
    fname: &'static str,
) -> fmi2Status {
    guard(c, Call::DeSerializeFmuState, fname, |i| {
        if state.is_null() {
            return Err(Refusal::error(
                "fmi2DeSerializeFMUstate: FMUstate is a null pointer",
            ));
        }
        let data = slice(bytes as *const u8, size, "serializedState")?;
        let snap = serialize::from_bytes(i, data)
            .map_err(|e| Refusal::error(format!("fmi2DeSerializeFMUstate: {e}")))?;
        match i.snapshots.get_mut(*state) {
            Some(existing) => *existing = snap,
            None => *state = i.snapshots.insert(snap),
        }
        Ok(fmi2OK)
    })
}

/// fmi2GetDirectionalDerivative (central finite differences; declared in the description).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    vUnknown_ref: *const fmi2ValueReference,
    nUnknown: usize,
    vKnown_ref: *const fmi2ValueReference,
    nKnown: usize,
    dvKnown: *const fmi2Real,
    dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    guard(
        c,
        Call::GetDirectionalDerivative,
        "fmi2GetDirectionalDerivative",
        |i| {
            let u = slice(vUnknown_ref, nUnknown, "vUnknown_ref")?;
            let k = slice(vKnown_ref, nKnown, "vKnown_ref")?;
            let dv = slice(dvKnown, nKnown, "dvKnown")?;
            let out = slice_mut(dvUnknown, nUnknown, "dvUnknown")?;
            i.get_directional_derivative(u, k, dv, out).map(ok)
        },
    )
}

// --- Co-Simulation -------------------------------------------------------------------------

/// fmi2SetRealInputDerivatives.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    order: *const fmi2Integer,
    value: *const fmi2Real,
) -> fmi2Status {
    guard(
        c,
        Call::SetRealInputDerivatives,
        "fmi2SetRealInputDerivatives",
        |i| {
            let vrs = slice(vr, n, "vr")?;
            let ord = slice(order, n, "order")?;
            let vals = slice(value, n, "value")?;
            i.set_real_input_derivatives(vrs, ord, vals)
                .map(|s| s.code())
        },
    )
}

/// fmi2GetRealOutputDerivatives.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    order: *const fmi2Integer,
    value: *mut fmi2Real,
) -> fmi2Status {
    guard(
        c,
        Call::GetRealOutputDerivatives,
        "fmi2GetRealOutputDerivatives",
        |i| {
            let vrs = slice(vr, n, "vr")?;
            let ord = slice(order, n, "order")?;
            let out = slice_mut(value, n, "value")?;
            i.get_real_output_derivatives(vrs, ord, out).map(ok)
        },
    )
}

/// fmi2DoStep: lands exactly on currentCommunicationPoint + communicationStepSize.
#[no_mangle]
pub extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    guard(c, Call::DoStep, "fmi2DoStep", |i| {
        i.do_step(currentCommunicationPoint, communicationStepSize)
            .map(ok)
    })
}

/// fmi2CancelStep: this FMU is synchronous, so no step is ever in progress to cancel.
#[no_mangle]
pub extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    guard(
        c,
        Call::CancelStep,
        "fmi2CancelStep (no asynchronous step is in progress: this FMU is synchronous)",
        |_| Ok(fmi2OK),
    )
}

/// A status kind this slave cannot answer for a query of `fname`: fmi2Discard with the reason
/// (FMI 2.0.4, section 4.2.3: "If the slave is not able to return the requested status
/// information, fmi2Discard is returned").
fn cannot_answer(fname: &str, s: fmi2StatusKind, answered: &str) -> Refusal {
    Refusal::discard(format!(
        "{fname}: status kind {s} cannot be answered by this slave (it answers {answered})"
    ))
}

/// fmi2GetStatus: fmi2DoStepStatus gives the status of the last step; other kinds are
/// fmi2Discard.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    guard(c, Call::GetStatus, "fmi2GetStatus", |i| {
        if value.is_null() {
            return Err(Refusal::error("fmi2GetStatus: value is a null pointer"));
        }
        if s != fmi2DoStepStatus {
            return Err(cannot_answer("fmi2GetStatus", s, "fmi2DoStepStatus = 0"));
        }
        *value = i.do_step_status().code();
        Ok(fmi2OK)
    })
}

/// fmi2GetRealStatus: fmi2LastSuccessfulTime; other kinds are fmi2Discard.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    guard(c, Call::GetStatus, "fmi2GetRealStatus", |i| {
        if value.is_null() {
            return Err(Refusal::error("fmi2GetRealStatus: value is a null pointer"));
        }
        if s != fmi2LastSuccessfulTime {
            return Err(cannot_answer(
                "fmi2GetRealStatus",
                s,
                "fmi2LastSuccessfulTime = 2",
            ));
        }
        *value = i.last_successful_time();
        Ok(fmi2OK)
    })
}

/// fmi2GetIntegerStatus: no status kind has an Integer answer here, so every query is
/// fmi2Discard.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    guard(c, Call::GetStatus, "fmi2GetIntegerStatus", |_| {
        if value.is_null() {
            return Err(Refusal::error(
                "fmi2GetIntegerStatus: value is a null pointer",
            ));
        }
        Err(cannot_answer(
            "fmi2GetIntegerStatus",
            s,
            "no Integer status",
        ))
    })
}

/// fmi2GetBooleanStatus: fmi2Terminated; other kinds are fmi2Discard.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    guard(c, Call::GetStatus, "fmi2GetBooleanStatus", |i| {
        if value.is_null() {
            return Err(Refusal::error(
                "fmi2GetBooleanStatus: value is a null pointer",
            ));
        }
        if s != fmi2Terminated {
            return Err(cannot_answer(
                "fmi2GetBooleanStatus",
                s,
                "fmi2Terminated = 3",
            ));
        }
        *value = if i.terminated() { fmi2True } else { fmi2False };
        Ok(fmi2OK)
    })
}

/// fmi2GetStringStatus: fmi2PendingStatus answers that nothing is pending; other kinds are
/// fmi2Discard.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    guard(c, Call::GetStatus, "fmi2GetStringStatus", |_| {
        if value.is_null() {
            return Err(Refusal::error(
                "fmi2GetStringStatus: value is a null pointer",
            ));
        }
        if s != fmi2PendingStatus {
            return Err(cannot_answer(
                "fmi2GetStringStatus",
                s,
                "fmi2PendingStatus = 1",
            ));
        }
        *value = c"no asynchronous step is pending: this FMU is synchronous".as_ptr();
        Ok(fmi2OK)
    })
}

// --- Model Exchange ------------------------------------------------------------------------

/// fmi2EnterEventMode.
#[no_mangle]
pub extern "C" fn fmi2EnterEventMode(c: fmi2Component) -> fmi2Status {
    guard(c, Call::EnterEventMode, "fmi2EnterEventMode", |i| {
        i.enter_event_mode().map(ok)
    })
}

/// fmi2NewDiscreteStates: applies the model's pending events to its discrete (and continuous)
/// states, iterated to the fixed point; reports the next time event.
#[no_mangle]
pub unsafe extern "C" fn fmi2NewDiscreteStates(
    c: fmi2Component,
    eventInfo: *mut fmi2EventInfo,
) -> fmi2Status {
    guard(c, Call::NewDiscreteStates, "fmi2NewDiscreteStates", |i| {
        if eventInfo.is_null() {
            return Err(Refusal::error(
                "fmi2NewDiscreteStates: eventInfo is a null pointer",
            ));
        }
        // SAFETY: non-null, and the caller passes a writable fmi2EventInfo.
        i.new_discrete_states(&mut *eventInfo).map(ok)
    })
}

/// fmi2EnterContinuousTimeMode.
#[no_mangle]
pub extern "C" fn fmi2EnterContinuousTimeMode(c: fmi2Component) -> fmi2Status {
    guard(
        c,
        Call::EnterContinuousTimeMode,
        "fmi2EnterContinuousTimeMode",
        |i| i.enter_continuous_time_mode().map(ok),
    )
}

/// fmi2CompletedIntegratorStep: never asks for an event or for the end of the simulation.
#[no_mangle]
pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
    c: fmi2Component,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
    enterEventMode: *mut fmi2Boolean,
    terminateSimulation: *mut fmi2Boolean,
) -> fmi2Status {
    guard(
        c,
        Call::CompletedIntegratorStep,
        "fmi2CompletedIntegratorStep",
        |i| {
            if enterEventMode.is_null() || terminateSimulation.is_null() {
                return Err(Refusal::error("fmi2CompletedIntegratorStep: enterEventMode or terminateSimulation is a null pointer"));
            }
            let (enter, stop) = i.completed_integrator_step();
            *enterEventMode = if enter { fmi2True } else { fmi2False };
            *terminateSimulation = if stop { fmi2True } else { fmi2False };
            Ok(fmi2OK)
        },
    )
}

/// fmi2SetTime.
#[no_mangle]
pub extern "C" fn fmi2SetTime(c: fmi2Component, time: fmi2Real) -> fmi2Status {
    guard_logged(
        c,
        Call::SetTime,
        "fmi2SetTime",
        || format!("fmi2SetTime({time})"),
        |i| i.set_time(time).map(ok),
    )
}

/// fmi2SetContinuousStates.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetContinuousStates(
    c: fmi2Component,
    x: *const fmi2Real,
    nx: usize,
) -> fmi2Status {
    guard(
        c,
        Call::SetContinuousStates,
        "fmi2SetContinuousStates",
        |i| {
            let x = slice(x, nx, "x")?;
            i.set_continuous_states(x).map(ok)
        },
    )
}

/// fmi2GetContinuousStates.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetContinuousStates(
    c: fmi2Component,
    x: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    guard(
        c,
        Call::GetContinuousStates,
        "fmi2GetContinuousStates",
        |i| {
            let out = slice_mut(x, nx, "x")?;
            i.get_continuous_states(out).map(ok)
        },
    )
}

/// fmi2GetDerivatives.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDerivatives(
    c: fmi2Component,
    derivatives: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    guard(c, Call::GetDerivatives, "fmi2GetDerivatives", |i| {
        let out = slice_mut(derivatives, nx, "derivatives")?;
        i.get_derivatives(out).map(ok)
    })
}

/// fmi2GetEventIndicators.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetEventIndicators(
    c: fmi2Component,
    eventIndicators: *mut fmi2Real,
    ni: usize,
) -> fmi2Status {
    guard(c, Call::GetEventIndicators, "fmi2GetEventIndicators", |i| {
        let out = slice_mut(eventIndicators, ni, "eventIndicators")?;
        i.get_event_indicators(out).map(ok)
    })
}

/// fmi2GetNominalsOfContinuousStates.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
    c: fmi2Component,
    x_nominal: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    guard(
        c,
        Call::GetNominalsOfContinuousStates,
        "fmi2GetNominalsOfContinuousStates",
        |i| {
            let out = slice_mut(x_nominal, nx, "x_nominal")?;
            i.get_nominals(out).map(ok)
        },
    )
}

#[cfg(test)]
mod tests {
    use super::file_uri_to_path;

    #[test]
    fn resource_uris_are_decoded() {
        assert_eq!(
            file_uri_to_path("file:///tmp/a%20b/resources").as_deref(),
            Some("/tmp/a b/resources")
        );
        assert_eq!(file_uri_to_path("file:/tmp/x").as_deref(), Some("/tmp/x"));
        assert_eq!(
            file_uri_to_path("file://localhost/tmp/x").as_deref(),
            Some("/tmp/x")
        );
        assert_eq!(file_uri_to_path("http://example/x"), None);
        assert_eq!(file_uri_to_path("file:///bad%zz"), None);
        assert_eq!(file_uri_to_path("file:///trunc%2"), None);
    }
}
