//! FFI types of the FMI 2.0 and FMI 3.0 C APIs.
//!
//! The crate root mirrors the two standard headers `fmi2TypesPlatform.h` and
//! `fmi2FunctionTypes.h` of FMI 2.0: the platform type aliases, the status/type/status-kind
//! codes, the two structs ([`fmi2CallbackFunctions`], [`fmi2EventInfo`]) and the
//! function-pointer type of every `fmi2*` function (common, Model Exchange and Co-Simulation).
//!
//! The [`fmi3`] module mirrors `fmi3PlatformTypes.h` and `fmi3FunctionTypes.h` of FMI 3.0.1 in
//! the same style (every `fmi3*` function of Model Exchange, Co-Simulation and Scheduled
//! Execution); its items are re-exported here. Every FMI 3 name starts with `fmi3`, so the two
//! versions share the root without clashes.
//!
//! It contains types only. The single piece of logic is the safe [`Status`] enum with its
//! conversions from and to the raw [`fmi2Status`] code (FMI 2.0 only).
//!
//! # Why the C enums are integer aliases
//!
//! `fmi2Status`, `fmi2Type` and `fmi2StatusKind` are C enums, so their values cross the ABI in
//! both directions as a C `int`. A Rust `enum` with `#[repr(C)]` would be undefined behaviour
//! the moment an importer passes an out-of-range value (say `fmi2Type = 7`), so here they are
//! `c_int` aliases with named constants. Convert to the safe [`Status`] with
//! [`Status::try_from`], which rejects unknown codes.
//!
//! # Function-pointer types
//!
//! The C headers declare function *types* (`typedef fmi2Status fmi2DoStepTYPE(...)`); the Rust
//! equivalents here are function *pointer* types (`unsafe extern "C" fn(...)`), which is what a
//! dynamic loader hands out. Nullable pointers are `Option<fmi2XxxTYPE>`.
//!
//! [`fmi2CallbackLogger`] is variadic (printf-like). Rust can call a variadic function pointer
//! but stable Rust cannot *define* one: a logger implemented in Rust for tests needs a C shim.
//! An FMU must call it with a `"%s"` format and the message as the argument.
#![allow(non_camel_case_types, non_upper_case_globals, non_snake_case)]
#![deny(missing_docs)]

use core::ffi::{c_char, c_int, c_uint, c_void, CStr};
use core::fmt;

pub mod fmi3;
pub use fmi3::*;

// ------------------------------------------------------------------------------------------
// fmi2TypesPlatform.h
// ------------------------------------------------------------------------------------------

/// Version of the platform types header: `fmi2GetTypesPlatform` returns this string.
pub const fmi2TypesPlatform: &CStr = c"default";

/// Version of the FMI standard: `fmi2GetVersion` returns this string.
pub const fmi2Version: &CStr = c"2.0";

/// Pointer to an FMU instance (opaque to the importer).
pub type fmi2Component = *mut c_void;
/// Pointer to the importer's environment, passed back unchanged in every callback.
pub type fmi2ComponentEnvironment = *mut c_void;
/// Pointer to a saved internal FMU state (opaque to the importer).
pub type fmi2FMUstate = *mut c_void;
/// Handle of a variable (the `valueReference` attribute of modelDescription.xml).
pub type fmi2ValueReference = c_uint;
/// Real value (C `double`).
pub type fmi2Real = f64;
/// Integer value (C `int`).
pub type fmi2Integer = c_int;
/// Boolean value (C `int`): [`fmi2True`] or [`fmi2False`].
pub type fmi2Boolean = c_int;
/// Character (C `char`).
pub type fmi2Char = c_char;
/// Null-terminated string (C `const char*`).
pub type fmi2String = *const fmi2Char;
/// Byte of a serialized FMU state (C `char`).
pub type fmi2Byte = c_char;

/// The value of a true [`fmi2Boolean`].
pub const fmi2True: fmi2Boolean = 1;
/// The value of a false [`fmi2Boolean`].
pub const fmi2False: fmi2Boolean = 0;

// ------------------------------------------------------------------------------------------
// fmi2FunctionTypes.h: enums (as C ints, see the crate documentation)
// ------------------------------------------------------------------------------------------

/// Return status of every `fmi2*` function (C enum `fmi2Status`).
pub type fmi2Status = c_int;
/// All well.
pub const fmi2OK: fmi2Status = 0;
/// Things are not quite right, but the computation can continue.
pub const fmi2Warning: fmi2Status = 1;
/// The call was refused or the step failed, the instance is still usable (e.g. a smaller step).
pub const fmi2Discard: fmi2Status = 2;
/// The call failed; the instance may only be freed or reset.
pub const fmi2Error: fmi2Status = 3;
/// The instance is corrupted; no further call is allowed.
pub const fmi2Fatal: fmi2Status = 4;
/// An asynchronous `fmi2DoStep` is still running (Co-Simulation only).
pub const fmi2Pending: fmi2Status = 5;

/// Kind of FMU requested at `fmi2Instantiate` (C enum `fmi2Type`).
pub type fmi2Type = c_int;
/// Model Exchange.
pub const fmi2ModelExchange: fmi2Type = 0;
/// Co-Simulation.
pub const fmi2CoSimulation: fmi2Type = 1;

/// What `fmi2Get*Status` is asked about (C enum `fmi2StatusKind`).
pub type fmi2StatusKind = c_int;
/// Status of an asynchronous `fmi2DoStep` (`fmi2GetStatus`).
pub const fmi2DoStepStatus: fmi2StatusKind = 0;
/// Text describing a pending `fmi2DoStep` (`fmi2GetStringStatus`).
pub const fmi2PendingStatus: fmi2StatusKind = 1;
/// Time of the last successful step after a Discard (`fmi2GetRealStatus`).
pub const fmi2LastSuccessfulTime: fmi2StatusKind = 2;
/// Whether the slave wants to terminate (`fmi2GetBooleanStatus`).
pub const fmi2Terminated: fmi2StatusKind = 3;

// ------------------------------------------------------------------------------------------
// Callbacks and structs
// ------------------------------------------------------------------------------------------

/// The importer's printf-like logger:
/// `logger(componentEnvironment, instanceName, status, category, message, ...)`.
///
/// `message` is a printf format; pass `"%s"` and the text as the variadic argument so that a
/// `%` in the text is harmless.
pub type fmi2CallbackLogger = unsafe extern "C" fn(
    componentEnvironment: fmi2ComponentEnvironment,
    instanceName: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    message: fmi2String,
    ...
);
/// calloc-like allocator: `allocateMemory(nobj, size)`.
pub type fmi2CallbackAllocateMemory = unsafe extern "C" fn(nobj: usize, size: usize) -> *mut c_void;
/// free-like deallocator.
pub type fmi2CallbackFreeMemory = unsafe extern "C" fn(obj: *mut c_void);
/// Called when an asynchronous `fmi2DoStep` has finished.
pub type fmi2StepFinished =
    unsafe extern "C" fn(componentEnvironment: fmi2ComponentEnvironment, status: fmi2Status);

/// The callbacks the importer passes to `fmi2Instantiate` (C struct `fmi2CallbackFunctions`).
///
/// Every function pointer may be null, hence the `Option`s (an `Option<extern fn>` has the size
/// and ABI of a nullable C function pointer).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct fmi2CallbackFunctions {
    /// Logger; an FMU must tolerate null.
    pub logger: Option<fmi2CallbackLogger>,
    /// Memory allocation (FMI 2.0 requires it from importers, FMUs may ignore it).
    pub allocateMemory: Option<fmi2CallbackAllocateMemory>,
    /// Memory deallocation.
    pub freeMemory: Option<fmi2CallbackFreeMemory>,
    /// Completion callback of asynchronous steps; null if the importer does not use them.
    pub stepFinished: Option<fmi2StepFinished>,
    /// Passed back unchanged as the first argument of `logger` and `stepFinished`.
    pub componentEnvironment: fmi2ComponentEnvironment,
}

/// Event information filled in by `fmi2NewDiscreteStates` (Model Exchange).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct fmi2EventInfo {
    /// Another event iteration is needed.
    pub newDiscreteStatesNeeded: fmi2Boolean,
    /// The FMU requests the simulation to stop.
    pub terminateSimulation: fmi2Boolean,
    /// The nominal values of the continuous states changed.
    pub nominalsOfContinuousStatesChanged: fmi2Boolean,
    /// The values of the continuous states changed.
    pub valuesOfContinuousStatesChanged: fmi2Boolean,
    /// `nextEventTime` is valid.
    pub nextEventTimeDefined: fmi2Boolean,
    /// Time of the next time event, if `nextEventTimeDefined`.
    pub nextEventTime: fmi2Real,
}

// ------------------------------------------------------------------------------------------
// Function-pointer types: common functions
// ------------------------------------------------------------------------------------------

/// `const char* fmi2GetTypesPlatform(void)`
pub type fmi2GetTypesPlatformTYPE = unsafe extern "C" fn() -> *const c_char;
/// `const char* fmi2GetVersion(void)`
pub type fmi2GetVersionTYPE = unsafe extern "C" fn() -> *const c_char;
/// `fmi2Status fmi2SetDebugLogging(c, loggingOn, nCategories, categories[])`
pub type fmi2SetDebugLoggingTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status;

/// `fmi2Component fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation,
/// functions, visible, loggingOn)`; returns null on failure.
pub type fmi2InstantiateTYPE = unsafe extern "C" fn(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component;
/// `void fmi2FreeInstance(c)`
pub type fmi2FreeInstanceTYPE = unsafe extern "C" fn(c: fmi2Component);

/// `fmi2Status fmi2SetupExperiment(c, toleranceDefined, tolerance, startTime, stopTimeDefined,
/// stopTime)`
pub type fmi2SetupExperimentTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status;
/// `fmi2Status fmi2EnterInitializationMode(c)`
pub type fmi2EnterInitializationModeTYPE = unsafe extern "C" fn(c: fmi2Component) -> fmi2Status;
/// `fmi2Status fmi2ExitInitializationMode(c)`
pub type fmi2ExitInitializationModeTYPE = unsafe extern "C" fn(c: fmi2Component) -> fmi2Status;
/// `fmi2Status fmi2Terminate(c)`
pub type fmi2TerminateTYPE = unsafe extern "C" fn(c: fmi2Component) -> fmi2Status;
/// `fmi2Status fmi2Reset(c)`
pub type fmi2ResetTYPE = unsafe extern "C" fn(c: fmi2Component) -> fmi2Status;

/// `fmi2Status fmi2GetReal(c, const vr[], nvr, value[])`
pub type fmi2GetRealTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status;
/// `fmi2Status fmi2GetInteger(c, const vr[], nvr, value[])`
pub type fmi2GetIntegerTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status;
/// `fmi2Status fmi2GetBoolean(c, const vr[], nvr, value[])`
pub type fmi2GetBooleanTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status;
/// `fmi2Status fmi2GetString(c, const vr[], nvr, value[])`; the strings stay owned by the FMU.
pub type fmi2GetStringTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status;

/// `fmi2Status fmi2SetReal(c, const vr[], nvr, const value[])`
pub type fmi2SetRealTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status;
/// `fmi2Status fmi2SetInteger(c, const vr[], nvr, const value[])`
pub type fmi2SetIntegerTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status;
/// `fmi2Status fmi2SetBoolean(c, const vr[], nvr, const value[])`
pub type fmi2SetBooleanTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status;
/// `fmi2Status fmi2SetString(c, const vr[], nvr, const value[])`
pub type fmi2SetStringTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status;

/// `fmi2Status fmi2GetFMUstate(c, FMUstate*)`
pub type fmi2GetFMUstateTYPE =
    unsafe extern "C" fn(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status;
/// `fmi2Status fmi2SetFMUstate(c, FMUstate)`
pub type fmi2SetFMUstateTYPE =
    unsafe extern "C" fn(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status;
/// `fmi2Status fmi2FreeFMUstate(c, FMUstate*)`
pub type fmi2FreeFMUstateTYPE =
    unsafe extern "C" fn(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status;
/// `fmi2Status fmi2SerializedFMUstateSize(c, FMUstate, size_t* size)`
pub type fmi2SerializedFMUstateSizeTYPE =
    unsafe extern "C" fn(c: fmi2Component, FMUstate: fmi2FMUstate, size: *mut usize) -> fmi2Status;
/// `fmi2Status fmi2SerializeFMUstate(c, FMUstate, fmi2Byte serializedState[], size)`
pub type fmi2SerializeFMUstateTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status;
/// `fmi2Status fmi2DeSerializeFMUstate(c, const fmi2Byte serializedState[], size, FMUstate*)`
pub type fmi2DeSerializeFMUstateTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status;

/// `fmi2Status fmi2GetDirectionalDerivative(c, vUnknown_ref[], nUnknown, vKnown_ref[], nKnown,
/// dvKnown[], dvUnknown[])`
pub type fmi2GetDirectionalDerivativeTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vUnknown_ref: *const fmi2ValueReference,
    nUnknown: usize,
    vKnown_ref: *const fmi2ValueReference,
    nKnown: usize,
    dvKnown: *const fmi2Real,
    dvUnknown: *mut fmi2Real,
) -> fmi2Status;

// ------------------------------------------------------------------------------------------
// Function-pointer types: Model Exchange
// ------------------------------------------------------------------------------------------

/// `fmi2Status fmi2EnterEventMode(c)`
pub type fmi2EnterEventModeTYPE = unsafe extern "C" fn(c: fmi2Component) -> fmi2Status;
/// `fmi2Status fmi2NewDiscreteStates(c, fmi2EventInfo*)`
pub type fmi2NewDiscreteStatesTYPE =
    unsafe extern "C" fn(c: fmi2Component, fmi2eventInfo: *mut fmi2EventInfo) -> fmi2Status;
/// `fmi2Status fmi2EnterContinuousTimeMode(c)`
pub type fmi2EnterContinuousTimeModeTYPE = unsafe extern "C" fn(c: fmi2Component) -> fmi2Status;
/// `fmi2Status fmi2CompletedIntegratorStep(c, noSetFMUStatePriorToCurrentPoint,
/// enterEventMode*, terminateSimulation*)`
pub type fmi2CompletedIntegratorStepTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
    enterEventMode: *mut fmi2Boolean,
    terminateSimulation: *mut fmi2Boolean,
) -> fmi2Status;
/// `fmi2Status fmi2SetTime(c, time)`
pub type fmi2SetTimeTYPE = unsafe extern "C" fn(c: fmi2Component, time: fmi2Real) -> fmi2Status;
/// `fmi2Status fmi2SetContinuousStates(c, const x[], nx)`
pub type fmi2SetContinuousStatesTYPE =
    unsafe extern "C" fn(c: fmi2Component, x: *const fmi2Real, nx: usize) -> fmi2Status;
/// `fmi2Status fmi2GetDerivatives(c, derivatives[], nx)`
pub type fmi2GetDerivativesTYPE =
    unsafe extern "C" fn(c: fmi2Component, derivatives: *mut fmi2Real, nx: usize) -> fmi2Status;
/// `fmi2Status fmi2GetEventIndicators(c, eventIndicators[], ni)`
pub type fmi2GetEventIndicatorsTYPE =
    unsafe extern "C" fn(c: fmi2Component, eventIndicators: *mut fmi2Real, ni: usize) -> fmi2Status;
/// `fmi2Status fmi2GetContinuousStates(c, x[], nx)`
pub type fmi2GetContinuousStatesTYPE =
    unsafe extern "C" fn(c: fmi2Component, x: *mut fmi2Real, nx: usize) -> fmi2Status;
/// `fmi2Status fmi2GetNominalsOfContinuousStates(c, x_nominal[], nx)`
pub type fmi2GetNominalsOfContinuousStatesTYPE =
    unsafe extern "C" fn(c: fmi2Component, x_nominal: *mut fmi2Real, nx: usize) -> fmi2Status;

// ------------------------------------------------------------------------------------------
// Function-pointer types: Co-Simulation
// ------------------------------------------------------------------------------------------

/// `fmi2Status fmi2SetRealInputDerivatives(c, const vr[], nvr, const order[], const value[])`
pub type fmi2SetRealInputDerivativesTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *const fmi2Real,
) -> fmi2Status;
/// `fmi2Status fmi2GetRealOutputDerivatives(c, const vr[], nvr, const order[], value[])`
pub type fmi2GetRealOutputDerivativesTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *mut fmi2Real,
) -> fmi2Status;
/// `fmi2Status fmi2DoStep(c, currentCommunicationPoint, communicationStepSize,
/// noSetFMUStatePriorToCurrentPoint)`
pub type fmi2DoStepTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status;
/// `fmi2Status fmi2CancelStep(c)`
pub type fmi2CancelStepTYPE = unsafe extern "C" fn(c: fmi2Component) -> fmi2Status;

/// `fmi2Status fmi2GetStatus(c, const fmi2StatusKind s, fmi2Status* value)`
pub type fmi2GetStatusTYPE =
    unsafe extern "C" fn(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Status) -> fmi2Status;
/// `fmi2Status fmi2GetRealStatus(c, const fmi2StatusKind s, fmi2Real* value)`
pub type fmi2GetRealStatusTYPE =
    unsafe extern "C" fn(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Real) -> fmi2Status;
/// `fmi2Status fmi2GetIntegerStatus(c, const fmi2StatusKind s, fmi2Integer* value)`
pub type fmi2GetIntegerStatusTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status;
/// `fmi2Status fmi2GetBooleanStatus(c, const fmi2StatusKind s, fmi2Boolean* value)`
pub type fmi2GetBooleanStatusTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status;
/// `fmi2Status fmi2GetStringStatus(c, const fmi2StatusKind s, fmi2String* value)`
pub type fmi2GetStringStatusTYPE =
    unsafe extern "C" fn(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2String) -> fmi2Status;

// ------------------------------------------------------------------------------------------
// The safe status
// ------------------------------------------------------------------------------------------

/// Safe counterpart of [`fmi2Status`].
///
/// Convert with `fmi2Status::from(status)` (infallible) and `Status::try_from(code)` (rejects
/// codes outside 0..=5 with [`UnknownStatus`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Status {
    /// [`fmi2OK`]
    Ok,
    /// [`fmi2Warning`]
    Warning,
    /// [`fmi2Discard`]
    Discard,
    /// [`fmi2Error`]
    Error,
    /// [`fmi2Fatal`]
    Fatal,
    /// [`fmi2Pending`]
    Pending,
}

impl Status {
    /// Every status, in the order of the C codes.
    pub const ALL: [Status; 6] = [
        Status::Ok,
        Status::Warning,
        Status::Discard,
        Status::Error,
        Status::Fatal,
        Status::Pending,
    ];

    /// Severity rank used by [`Status::worst`]: Ok < Warning < Pending < Discard < Error < Fatal.
    ///
    /// Pending (an asynchronous step still running) is not a failure, so it ranks above
    /// Warning and below every refusal, unlike its C code 5.
    pub const fn severity(self) -> u8 {
        match self {
            Status::Ok => 0,
            Status::Warning => 1,
            Status::Pending => 2,
            Status::Discard => 3,
            Status::Error => 4,
            Status::Fatal => 5,
        }
    }

    /// The more severe of two statuses (see [`Status::severity`]), e.g. to combine the
    /// statuses of several sub-steps into the one returned to the importer.
    pub const fn worst(a: Status, b: Status) -> Status {
        if b.severity() > a.severity() {
            b
        } else {
            a
        }
    }

    /// The C constant's name, e.g. `"fmi2Discard"`.
    pub const fn name(self) -> &'static str {
        match self {
            Status::Ok => "fmi2OK",
            Status::Warning => "fmi2Warning",
            Status::Discard => "fmi2Discard",
            Status::Error => "fmi2Error",
            Status::Fatal => "fmi2Fatal",
            Status::Pending => "fmi2Pending",
        }
    }

    /// The raw C code (same as `fmi2Status::from(self)`, usable in const context).
    pub const fn code(self) -> fmi2Status {
        match self {
            Status::Ok => fmi2OK,
            Status::Warning => fmi2Warning,
            Status::Discard => fmi2Discard,
            Status::Error => fmi2Error,
            Status::Fatal => fmi2Fatal,
            Status::Pending => fmi2Pending,
        }
    }
}

impl From<Status> for fmi2Status {
    fn from(status: Status) -> fmi2Status {
        status.code()
    }
}

/// A raw [`fmi2Status`] code that is none of the six defined ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct UnknownStatus(pub fmi2Status);

impl fmt::Display for UnknownStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "unknown fmi2Status code {}", self.0)
    }
}

impl std::error::Error for UnknownStatus {}

impl TryFrom<fmi2Status> for Status {
    type Error = UnknownStatus;

    fn try_from(code: fmi2Status) -> Result<Status, UnknownStatus> {
        match code {
            fmi2OK => Ok(Status::Ok),
            fmi2Warning => Ok(Status::Warning),
            fmi2Discard => Ok(Status::Discard),
            fmi2Error => Ok(Status::Error),
            fmi2Fatal => Ok(Status::Fatal),
            fmi2Pending => Ok(Status::Pending),
            other => Err(UnknownStatus(other)),
        }
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    #[test]
    fn status_round_trip_for_every_code() {
        for (code, status) in (0..).zip(Status::ALL) {
            assert_eq!(fmi2Status::from(status), code);
            assert_eq!(Status::try_from(code), Ok(status));
            assert_eq!(Status::try_from(fmi2Status::from(status)), Ok(status));
        }
        assert_eq!(fmi2Status::from(Status::Ok), fmi2OK);
        assert_eq!(fmi2Status::from(Status::Warning), fmi2Warning);
        assert_eq!(fmi2Status::from(Status::Discard), fmi2Discard);
        assert_eq!(fmi2Status::from(Status::Error), fmi2Error);
        assert_eq!(fmi2Status::from(Status::Fatal), fmi2Fatal);
        assert_eq!(fmi2Status::from(Status::Pending), fmi2Pending);
    }

    #[test]
    fn unknown_codes_are_rejected() {
        for code in [-1, 6, 7, 42, c_int::MIN, c_int::MAX] {
            assert_eq!(Status::try_from(code), Err(UnknownStatus(code)));
        }
        assert_eq!(UnknownStatus(6).to_string(), "unknown fmi2Status code 6");
    }

    #[test]
    fn display_uses_the_c_names() {
        assert_eq!(Status::Ok.to_string(), "fmi2OK");
        assert_eq!(Status::Discard.to_string(), "fmi2Discard");
        assert_eq!(Status::Pending.to_string(), "fmi2Pending");
    }

    #[test]
    fn worst_orders_by_severity() {
        use Status::*;
        assert_eq!(Status::worst(Ok, Ok), Ok);
        assert_eq!(Status::worst(Ok, Warning), Warning);
        assert_eq!(Status::worst(Discard, Warning), Discard);
        assert_eq!(Status::worst(Error, Discard), Error);
        assert_eq!(Status::worst(Error, Fatal), Fatal);
        assert_eq!(Status::worst(Fatal, Pending), Fatal);
        assert_eq!(Status::worst(Pending, Warning), Pending);
        assert_eq!(Status::worst(Pending, Discard), Discard);
        // symmetric and idempotent
        for a in Status::ALL {
            assert_eq!(Status::worst(a, a), a);
            for b in Status::ALL {
                assert_eq!(Status::worst(a, b), Status::worst(b, a));
            }
        }
    }

    #[test]
    fn callback_functions_layout_is_five_pointers() {
        let p = size_of::<*const c_void>();
        assert_eq!(size_of::<fmi2CallbackFunctions>(), 5 * p);
        assert_eq!(
            align_of::<fmi2CallbackFunctions>(),
            align_of::<*const c_void>()
        );
        assert_eq!(offset_of!(fmi2CallbackFunctions, logger), 0);
        assert_eq!(offset_of!(fmi2CallbackFunctions, allocateMemory), p);
        assert_eq!(offset_of!(fmi2CallbackFunctions, freeMemory), 2 * p);
        assert_eq!(offset_of!(fmi2CallbackFunctions, stepFinished), 3 * p);
        assert_eq!(
            offset_of!(fmi2CallbackFunctions, componentEnvironment),
            4 * p
        );
        // A nullable function pointer is exactly one pointer wide.
        assert_eq!(size_of::<Option<fmi2CallbackLogger>>(), p);
        assert_eq!(size_of::<Option<fmi2DoStepTYPE>>(), p);
    }

    #[test]
    fn event_info_layout_matches_c() {
        let i = size_of::<c_int>();
        assert_eq!(offset_of!(fmi2EventInfo, newDiscreteStatesNeeded), 0);
        assert_eq!(offset_of!(fmi2EventInfo, terminateSimulation), i);
        assert_eq!(
            offset_of!(fmi2EventInfo, nominalsOfContinuousStatesChanged),
            2 * i
        );
        assert_eq!(
            offset_of!(fmi2EventInfo, valuesOfContinuousStatesChanged),
            3 * i
        );
        assert_eq!(offset_of!(fmi2EventInfo, nextEventTimeDefined), 4 * i);
        let a = align_of::<f64>();
        let next = (5 * i).div_ceil(a) * a;
        assert_eq!(offset_of!(fmi2EventInfo, nextEventTime), next);
        assert_eq!(size_of::<fmi2EventInfo>(), next + size_of::<f64>());
    }

    #[test]
    fn platform_types_match_the_header() {
        assert_eq!(size_of::<fmi2ValueReference>(), size_of::<c_uint>());
        assert_eq!(size_of::<fmi2Boolean>(), size_of::<c_int>());
        assert_eq!(size_of::<fmi2Byte>(), 1);
        assert_eq!(fmi2True, 1);
        assert_eq!(fmi2False, 0);
        assert_eq!(fmi2Version.to_bytes(), b"2.0");
        assert_eq!(fmi2TypesPlatform.to_bytes(), b"default");
        assert_eq!(fmi2ModelExchange, 0);
        assert_eq!(fmi2CoSimulation, 1);
        assert_eq!(
            [
                fmi2DoStepStatus,
                fmi2PendingStatus,
                fmi2LastSuccessfulTime,
                fmi2Terminated
            ],
            [0, 1, 2, 3]
        );
    }

    // Compile-time check that Rust functions with the C signatures coerce to the pointer types.
    unsafe extern "C" fn do_step(
        _c: fmi2Component,
        _t: fmi2Real,
        _h: fmi2Real,
        _no_set: fmi2Boolean,
    ) -> fmi2Status {
        fmi2OK
    }
    unsafe extern "C" fn get_version() -> *const c_char {
        fmi2Version.as_ptr()
    }
    unsafe extern "C" fn step_finished(_env: fmi2ComponentEnvironment, _status: fmi2Status) {}

    #[test]
    fn rust_functions_fit_the_pointer_types() {
        let step: fmi2DoStepTYPE = do_step;
        let version: fmi2GetVersionTYPE = get_version;
        let callbacks = fmi2CallbackFunctions {
            logger: None,
            allocateMemory: None,
            freeMemory: None,
            stepFinished: Some(step_finished),
            componentEnvironment: core::ptr::null_mut(),
        };
        // SAFETY: the functions above have no preconditions.
        unsafe {
            assert_eq!(step(core::ptr::null_mut(), 0.0, 1e-3, fmi2True), fmi2OK);
            assert_eq!(CStr::from_ptr(version()), fmi2Version);
            (callbacks.stepFinished.unwrap())(callbacks.componentEnvironment, fmi2OK);
        }
        assert!(callbacks.logger.is_none());
    }
}
