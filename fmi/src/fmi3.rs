//! FFI types of the FMI 3.0 C API (FMI 3.0.1).
//!
//! Mirrors `fmi3PlatformTypes.h` and `fmi3FunctionTypes.h`, plus the `fmi3Version` macro of
//! `fmi3Functions.h`: the platform type aliases, the status and other codes, the callback
//! types and the function-pointer type of every `fmi3*` function (common, Model Exchange,
//! Co-Simulation and Scheduled Execution). There are no structs in the FMI 3.0 API: the event
//! information of FMI 2.0 became out-parameters of `fmi3UpdateDiscreteStates`, and the
//! callbacks are passed one by one to the `fmi3Instantiate*` functions.
//!
//! The conventions are those of the FMI 2.0 items in the crate root:
//!
//! * C enums are [`c_int`] aliases with named constants, so an out-of-range code from the
//!   other side of the ABI is a value, not undefined behaviour.
//! * `fmi3<Name>TYPE` is the function *pointer* type of `fmi3<Name>` (the header declares a
//!   function type); the doc comment of each gives the C prototype. `const T x[]` parameters
//!   are `*const T`, `T x[]` and `T*` are `*mut T`, `size_t` is `usize`.
//! * [`fmi3Boolean`] and [`fmi3Clock`] are C `bool`, which is Rust [`bool`] (one byte; Rust
//!   guarantees the layout and ABI of `bool` match C's `_Bool`). So `fmi3Boolean*` is
//!   `*mut bool`. Unlike FMI 2.0's `int`, a `bool` holding anything but 0 or 1 is undefined
//!   behaviour in Rust *and* in C; the importer is responsible for passing 0 or 1.
//!
//! One difference from FMI 2.0: the callback typedefs of FMI 3.0 are nullable C function
//! pointers passed directly as arguments of `fmi3Instantiate*`, so they are aliases of
//! `Option<unsafe extern "C" fn(...)>` here (e.g. [`fmi3LogMessageCallback`]), whereas
//! [`fmi2CallbackLogger`](crate::fmi2CallbackLogger) is the bare function pointer and the
//! struct field holding it is the `Option`. An `Option<extern fn>` has the size and ABI of a
//! nullable C function pointer. [`fmi3LogMessageCallback`] is not variadic, unlike FMI 2.0's
//! logger, so a logger can be written in Rust.

use core::ffi::{c_char, c_int, c_void, CStr};

// ------------------------------------------------------------------------------------------
// fmi3PlatformTypes.h
// ------------------------------------------------------------------------------------------

/// Pointer to an FMU instance (opaque to the importer).
pub type fmi3Instance = *mut c_void;
/// Pointer to the importer's environment, passed back unchanged in every callback.
pub type fmi3InstanceEnvironment = *mut c_void;
/// Pointer to a saved internal FMU state (opaque to the importer).
pub type fmi3FMUState = *mut c_void;
/// Handle of a variable (the `valueReference` attribute of modelDescription.xml), C `uint32_t`.
pub type fmi3ValueReference = u32;

/// Single precision floating point value (C `float`).
pub type fmi3Float32 = f32;
/// Double precision floating point value (C `double`).
pub type fmi3Float64 = f64;
/// 8-bit signed integer (C `int8_t`).
pub type fmi3Int8 = i8;
/// 8-bit unsigned integer (C `uint8_t`).
pub type fmi3UInt8 = u8;
/// 16-bit signed integer (C `int16_t`).
pub type fmi3Int16 = i16;
/// 16-bit unsigned integer (C `uint16_t`).
pub type fmi3UInt16 = u16;
/// 32-bit signed integer (C `int32_t`).
pub type fmi3Int32 = i32;
/// 32-bit unsigned integer (C `uint32_t`).
pub type fmi3UInt32 = u32;
/// 64-bit signed integer (C `int64_t`).
pub type fmi3Int64 = i64;
/// 64-bit unsigned integer (C `uint64_t`).
pub type fmi3UInt64 = u64;
/// Boolean value (C `bool`): [`fmi3True`] or [`fmi3False`].
pub type fmi3Boolean = bool;
/// One character of a string (C `char`).
pub type fmi3Char = c_char;
/// Null-terminated UTF-8 string (C `const char*`).
pub type fmi3String = *const fmi3Char;
/// Smallest addressable unit of the machine (C `uint8_t`).
pub type fmi3Byte = u8;
/// Binary data, its length passed separately (C `const uint8_t*`).
pub type fmi3Binary = *const fmi3Byte;
/// Clock value (C `bool`): [`fmi3ClockActive`] or [`fmi3ClockInactive`].
pub type fmi3Clock = bool;

/// The value of a true [`fmi3Boolean`].
pub const fmi3True: fmi3Boolean = true;
/// The value of a false [`fmi3Boolean`].
pub const fmi3False: fmi3Boolean = false;
/// The value of an active [`fmi3Clock`].
pub const fmi3ClockActive: fmi3Clock = true;
/// The value of an inactive [`fmi3Clock`].
pub const fmi3ClockInactive: fmi3Clock = false;

// ------------------------------------------------------------------------------------------
// fmi3Functions.h
// ------------------------------------------------------------------------------------------

/// Version of the FMI standard: `fmi3GetVersion` returns this string.
pub const fmi3Version: &CStr = c"3.0";

// ------------------------------------------------------------------------------------------
// fmi3FunctionTypes.h: enums (as C ints, see the module documentation)
// ------------------------------------------------------------------------------------------

/// Return status of every `fmi3*` function (C enum `fmi3Status`).
pub type fmi3Status = c_int;
/// All well.
pub const fmi3OK: fmi3Status = 0;
/// Things are not quite right, but the computation can continue.
pub const fmi3Warning: fmi3Status = 1;
/// The call was refused or the step failed, the instance is still usable (e.g. a smaller step).
pub const fmi3Discard: fmi3Status = 2;
/// The call failed; the instance may only be freed or reset.
pub const fmi3Error: fmi3Status = 3;
/// The instance is corrupted; no further call is allowed.
pub const fmi3Fatal: fmi3Status = 4;

/// Interface type of an instance.
///
/// Not part of the FMI 3.0.1 headers: FMI 3.0 replaced `fmi2Instantiate(..., fmuType, ...)`
/// by one instantiate function per interface type, and no function takes this code. It is
/// kept (a `c_int` like the C enums, in the order of the `fmi3Instantiate*` functions) so
/// that code handling several interface types can name them.
pub type fmi3Type = c_int;
/// Model Exchange (`fmi3InstantiateModelExchange`).
pub const fmi3ModelExchange: fmi3Type = 0;
/// Co-Simulation (`fmi3InstantiateCoSimulation`).
pub const fmi3CoSimulation: fmi3Type = 1;
/// Scheduled Execution (`fmi3InstantiateScheduledExecution`).
pub const fmi3ScheduledExecution: fmi3Type = 2;

/// Kind of a dependency returned by `fmi3GetVariableDependencies` (C enum
/// `fmi3DependencyKind`).
pub type fmi3DependencyKind = c_int;
/// The unknown does not depend on the known (only for state derivatives and outputs at
/// initialization).
pub const fmi3Independent: fmi3DependencyKind = 0;
/// Constant factor: `dv = c * dk` with a constant `c`.
pub const fmi3Constant: fmi3DependencyKind = 1;
/// Fixed factor: `c` only changes during initialization.
pub const fmi3Fixed: fmi3DependencyKind = 2;
/// Tunable factor: `c` only changes at events where tunable parameters change.
pub const fmi3Tunable: fmi3DependencyKind = 3;
/// Discrete factor: `c` only changes at events.
pub const fmi3Discrete: fmi3DependencyKind = 4;
/// Dependency of an unknown kind (possibly nonlinear).
pub const fmi3Dependent: fmi3DependencyKind = 5;

/// Qualifier of a clock interval returned by `fmi3GetInterval*` (C enum
/// `fmi3IntervalQualifier`).
pub type fmi3IntervalQualifier = c_int;
/// The interval is not yet known.
pub const fmi3IntervalNotYetKnown: fmi3IntervalQualifier = 0;
/// The interval has not changed since the last call.
pub const fmi3IntervalUnchanged: fmi3IntervalQualifier = 1;
/// The interval has changed (the returned value is the new interval).
pub const fmi3IntervalChanged: fmi3IntervalQualifier = 2;

// ------------------------------------------------------------------------------------------
// Callbacks (nullable C function pointers, see the module documentation)
// ------------------------------------------------------------------------------------------

/// `void logMessage(instanceEnvironment, status, category, message)`; may be null.
///
/// Not variadic: `message` is the finished text, not a format.
pub type fmi3LogMessageCallback = Option<
    unsafe extern "C" fn(
        instanceEnvironment: fmi3InstanceEnvironment,
        status: fmi3Status,
        category: fmi3String,
        message: fmi3String,
    ),
>;

/// `void clockUpdate(instanceEnvironment)` (Scheduled Execution).
pub type fmi3ClockUpdateCallback =
    Option<unsafe extern "C" fn(instanceEnvironment: fmi3InstanceEnvironment)>;

/// `void intermediateUpdate(instanceEnvironment, intermediateUpdateTime,
/// intermediateVariableSetRequested, intermediateVariableGetAllowed, intermediateStepFinished,
/// canReturnEarly, fmi3Boolean* earlyReturnRequested, fmi3Float64* earlyReturnTime)`
/// (Co-Simulation); may be null.
pub type fmi3IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(
        instanceEnvironment: fmi3InstanceEnvironment,
        intermediateUpdateTime: fmi3Float64,
        intermediateVariableSetRequested: fmi3Boolean,
        intermediateVariableGetAllowed: fmi3Boolean,
        intermediateStepFinished: fmi3Boolean,
        canReturnEarly: fmi3Boolean,
        earlyReturnRequested: *mut fmi3Boolean,
        earlyReturnTime: *mut fmi3Float64,
    ),
>;

/// `void lockPreemption(void)` (Scheduled Execution).
///
/// The FMI 3.0.1 header writes the parameter list as `()`; later versions write `(void)`,
/// which is what both always meant.
pub type fmi3LockPreemptionCallback = Option<unsafe extern "C" fn()>;

/// `void unlockPreemption(void)` (Scheduled Execution).
pub type fmi3UnlockPreemptionCallback = Option<unsafe extern "C" fn()>;

// ------------------------------------------------------------------------------------------
// Function-pointer types: common functions
// ------------------------------------------------------------------------------------------

/// `const char* fmi3GetVersion(void)`
pub type fmi3GetVersionTYPE = unsafe extern "C" fn() -> *const c_char;

/// `fmi3Status fmi3SetDebugLogging(instance, loggingOn, size_t nCategories,
/// const fmi3String categories[])`
pub type fmi3SetDebugLoggingTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    loggingOn: fmi3Boolean,
    nCategories: usize,
    categories: *const fmi3String,
) -> fmi3Status;

/// `fmi3Instance fmi3InstantiateModelExchange(instanceName, instantiationToken, resourcePath,
/// visible, loggingOn, instanceEnvironment, logMessage)`; returns null on failure.
pub type fmi3InstantiateModelExchangeTYPE = unsafe extern "C" fn(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
) -> fmi3Instance;

/// `fmi3Instance fmi3InstantiateCoSimulation(instanceName, instantiationToken, resourcePath,
/// visible, loggingOn, eventModeUsed, earlyReturnAllowed,
/// const fmi3ValueReference requiredIntermediateVariables[],
/// size_t nRequiredIntermediateVariables, instanceEnvironment, logMessage,
/// intermediateUpdate)`; returns null on failure.
pub type fmi3InstantiateCoSimulationTYPE = unsafe extern "C" fn(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    eventModeUsed: fmi3Boolean,
    earlyReturnAllowed: fmi3Boolean,
    requiredIntermediateVariables: *const fmi3ValueReference,
    nRequiredIntermediateVariables: usize,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    intermediateUpdate: fmi3IntermediateUpdateCallback,
) -> fmi3Instance;

/// `fmi3Instance fmi3InstantiateScheduledExecution(instanceName, instantiationToken,
/// resourcePath, visible, loggingOn, instanceEnvironment, logMessage, clockUpdate,
/// lockPreemption, unlockPreemption)`; returns null on failure.
pub type fmi3InstantiateScheduledExecutionTYPE = unsafe extern "C" fn(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    clockUpdate: fmi3ClockUpdateCallback,
    lockPreemption: fmi3LockPreemptionCallback,
    unlockPreemption: fmi3UnlockPreemptionCallback,
) -> fmi3Instance;

/// `void fmi3FreeInstance(instance)`
pub type fmi3FreeInstanceTYPE = unsafe extern "C" fn(instance: fmi3Instance);

/// `fmi3Status fmi3EnterInitializationMode(instance, toleranceDefined, tolerance, startTime,
/// stopTimeDefined, stopTime)`
pub type fmi3EnterInitializationModeTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    toleranceDefined: fmi3Boolean,
    tolerance: fmi3Float64,
    startTime: fmi3Float64,
    stopTimeDefined: fmi3Boolean,
    stopTime: fmi3Float64,
) -> fmi3Status;
/// `fmi3Status fmi3ExitInitializationMode(instance)`
pub type fmi3ExitInitializationModeTYPE =
    unsafe extern "C" fn(instance: fmi3Instance) -> fmi3Status;
/// `fmi3Status fmi3EnterEventMode(instance)`
pub type fmi3EnterEventModeTYPE = unsafe extern "C" fn(instance: fmi3Instance) -> fmi3Status;
/// `fmi3Status fmi3Terminate(instance)`
pub type fmi3TerminateTYPE = unsafe extern "C" fn(instance: fmi3Instance) -> fmi3Status;
/// `fmi3Status fmi3Reset(instance)`
pub type fmi3ResetTYPE = unsafe extern "C" fn(instance: fmi3Instance) -> fmi3Status;

// Getters: `fmi3Status fmi3Get<T>(instance, const fmi3ValueReference valueReferences[],
// size_t nValueReferences, fmi3<T> values[], size_t nValues)`. `nValues` counts the scalar
// values, which differs from `nValueReferences` when arrays are involved.

/// `fmi3Status fmi3GetFloat32(instance, const valueReferences[], nValueReferences,
/// fmi3Float32 values[], nValues)`
pub type fmi3GetFloat32TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Float32,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetFloat64(instance, const valueReferences[], nValueReferences,
/// fmi3Float64 values[], nValues)`
pub type fmi3GetFloat64TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Float64,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetInt8(instance, const valueReferences[], nValueReferences,
/// fmi3Int8 values[], nValues)`
pub type fmi3GetInt8TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Int8,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetUInt8(instance, const valueReferences[], nValueReferences,
/// fmi3UInt8 values[], nValues)`
pub type fmi3GetUInt8TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3UInt8,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetInt16(instance, const valueReferences[], nValueReferences,
/// fmi3Int16 values[], nValues)`
pub type fmi3GetInt16TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Int16,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetUInt16(instance, const valueReferences[], nValueReferences,
/// fmi3UInt16 values[], nValues)`
pub type fmi3GetUInt16TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3UInt16,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetInt32(instance, const valueReferences[], nValueReferences,
/// fmi3Int32 values[], nValues)`
pub type fmi3GetInt32TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Int32,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetUInt32(instance, const valueReferences[], nValueReferences,
/// fmi3UInt32 values[], nValues)`
pub type fmi3GetUInt32TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3UInt32,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetInt64(instance, const valueReferences[], nValueReferences,
/// fmi3Int64 values[], nValues)`
pub type fmi3GetInt64TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Int64,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetUInt64(instance, const valueReferences[], nValueReferences,
/// fmi3UInt64 values[], nValues)`
pub type fmi3GetUInt64TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3UInt64,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetBoolean(instance, const valueReferences[], nValueReferences,
/// fmi3Boolean values[], nValues)`
pub type fmi3GetBooleanTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Boolean,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetString(instance, const valueReferences[], nValueReferences,
/// fmi3String values[], nValues)`; the strings stay owned by the FMU.
pub type fmi3GetStringTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3String,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetBinary(instance, const valueReferences[], nValueReferences,
/// size_t valueSizes[], fmi3Binary values[], nValues)`; the data stay owned by the FMU.
pub type fmi3GetBinaryTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    valueSizes: *mut usize,
    values: *mut fmi3Binary,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetClock(instance, const valueReferences[], nValueReferences,
/// fmi3Clock values[])` (no `nValues`: clocks are scalar).
pub type fmi3GetClockTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Clock,
) -> fmi3Status;

/// `fmi3Status fmi3SetFloat32(instance, const valueReferences[], nValueReferences,
/// const fmi3Float32 values[], nValues)`
pub type fmi3SetFloat32TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Float32,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3SetFloat64(instance, const valueReferences[], nValueReferences,
/// const fmi3Float64 values[], nValues)`
pub type fmi3SetFloat64TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Float64,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3SetInt8(instance, const valueReferences[], nValueReferences,
/// const fmi3Int8 values[], nValues)`
pub type fmi3SetInt8TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Int8,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3SetUInt8(instance, const valueReferences[], nValueReferences,
/// const fmi3UInt8 values[], nValues)`
pub type fmi3SetUInt8TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3UInt8,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3SetInt16(instance, const valueReferences[], nValueReferences,
/// const fmi3Int16 values[], nValues)`
pub type fmi3SetInt16TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Int16,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3SetUInt16(instance, const valueReferences[], nValueReferences,
/// const fmi3UInt16 values[], nValues)`
pub type fmi3SetUInt16TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3UInt16,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3SetInt32(instance, const valueReferences[], nValueReferences,
/// const fmi3Int32 values[], nValues)`
pub type fmi3SetInt32TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Int32,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3SetUInt32(instance, const valueReferences[], nValueReferences,
/// const fmi3UInt32 values[], nValues)`
pub type fmi3SetUInt32TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3UInt32,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3SetInt64(instance, const valueReferences[], nValueReferences,
/// const fmi3Int64 values[], nValues)`
pub type fmi3SetInt64TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Int64,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3SetUInt64(instance, const valueReferences[], nValueReferences,
/// const fmi3UInt64 values[], nValues)`
pub type fmi3SetUInt64TYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3UInt64,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3SetBoolean(instance, const valueReferences[], nValueReferences,
/// const fmi3Boolean values[], nValues)`
pub type fmi3SetBooleanTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Boolean,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3SetString(instance, const valueReferences[], nValueReferences,
/// const fmi3String values[], nValues)`
pub type fmi3SetStringTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3String,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3SetBinary(instance, const valueReferences[], nValueReferences,
/// const size_t valueSizes[], const fmi3Binary values[], nValues)`
pub type fmi3SetBinaryTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    valueSizes: *const usize,
    values: *const fmi3Binary,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3SetClock(instance, const valueReferences[], nValueReferences,
/// const fmi3Clock values[])`
pub type fmi3SetClockTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Clock,
) -> fmi3Status;

/// `fmi3Status fmi3GetNumberOfVariableDependencies(instance, valueReference,
/// size_t* nDependencies)`
pub type fmi3GetNumberOfVariableDependenciesTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReference: fmi3ValueReference,
    nDependencies: *mut usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetVariableDependencies(instance, dependent,
/// size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
/// size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
/// nDependencies)`
pub type fmi3GetVariableDependenciesTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    dependent: fmi3ValueReference,
    elementIndicesOfDependent: *mut usize,
    independents: *mut fmi3ValueReference,
    elementIndicesOfIndependents: *mut usize,
    dependencyKinds: *mut fmi3DependencyKind,
    nDependencies: usize,
) -> fmi3Status;

/// `fmi3Status fmi3GetFMUState(instance, fmi3FMUState* FMUState)`
pub type fmi3GetFMUStateTYPE =
    unsafe extern "C" fn(instance: fmi3Instance, FMUState: *mut fmi3FMUState) -> fmi3Status;
/// `fmi3Status fmi3SetFMUState(instance, FMUState)`
pub type fmi3SetFMUStateTYPE =
    unsafe extern "C" fn(instance: fmi3Instance, FMUState: fmi3FMUState) -> fmi3Status;
/// `fmi3Status fmi3FreeFMUState(instance, fmi3FMUState* FMUState)`
pub type fmi3FreeFMUStateTYPE =
    unsafe extern "C" fn(instance: fmi3Instance, FMUState: *mut fmi3FMUState) -> fmi3Status;
/// `fmi3Status fmi3SerializedFMUStateSize(instance, FMUState, size_t* size)`
pub type fmi3SerializedFMUStateSizeTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status;
/// `fmi3Status fmi3SerializeFMUState(instance, FMUState, fmi3Byte serializedState[], size)`
pub type fmi3SerializeFMUStateTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    serializedState: *mut fmi3Byte,
    size: usize,
) -> fmi3Status;
/// `fmi3Status fmi3DeserializeFMUState(instance, const fmi3Byte serializedState[], size,
/// fmi3FMUState* FMUState)`
pub type fmi3DeserializeFMUStateTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    serializedState: *const fmi3Byte,
    size: usize,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status;

/// `fmi3Status fmi3GetDirectionalDerivative(instance, const unknowns[], nUnknowns,
/// const knowns[], nKnowns, const fmi3Float64 seed[], nSeed, fmi3Float64 sensitivity[],
/// nSensitivity)`
pub type fmi3GetDirectionalDerivativeTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    unknowns: *const fmi3ValueReference,
    nUnknowns: usize,
    knowns: *const fmi3ValueReference,
    nKnowns: usize,
    seed: *const fmi3Float64,
    nSeed: usize,
    sensitivity: *mut fmi3Float64,
    nSensitivity: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetAdjointDerivative(instance, const unknowns[], nUnknowns,
/// const knowns[], nKnowns, const fmi3Float64 seed[], nSeed, fmi3Float64 sensitivity[],
/// nSensitivity)`
pub type fmi3GetAdjointDerivativeTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    unknowns: *const fmi3ValueReference,
    nUnknowns: usize,
    knowns: *const fmi3ValueReference,
    nKnowns: usize,
    seed: *const fmi3Float64,
    nSeed: usize,
    sensitivity: *mut fmi3Float64,
    nSensitivity: usize,
) -> fmi3Status;

/// `fmi3Status fmi3EnterConfigurationMode(instance)`
pub type fmi3EnterConfigurationModeTYPE =
    unsafe extern "C" fn(instance: fmi3Instance) -> fmi3Status;
/// `fmi3Status fmi3ExitConfigurationMode(instance)`
pub type fmi3ExitConfigurationModeTYPE = unsafe extern "C" fn(instance: fmi3Instance) -> fmi3Status;

/// `fmi3Status fmi3GetIntervalDecimal(instance, const valueReferences[], nValueReferences,
/// fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])`
pub type fmi3GetIntervalDecimalTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    intervals: *mut fmi3Float64,
    qualifiers: *mut fmi3IntervalQualifier,
) -> fmi3Status;
/// `fmi3Status fmi3GetIntervalFraction(instance, const valueReferences[], nValueReferences,
/// fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])`
pub type fmi3GetIntervalFractionTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    counters: *mut fmi3UInt64,
    resolutions: *mut fmi3UInt64,
    qualifiers: *mut fmi3IntervalQualifier,
) -> fmi3Status;
/// `fmi3Status fmi3GetShiftDecimal(instance, const valueReferences[], nValueReferences,
/// fmi3Float64 shifts[])`
pub type fmi3GetShiftDecimalTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    shifts: *mut fmi3Float64,
) -> fmi3Status;
/// `fmi3Status fmi3GetShiftFraction(instance, const valueReferences[], nValueReferences,
/// fmi3UInt64 counters[], fmi3UInt64 resolutions[])`
pub type fmi3GetShiftFractionTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    counters: *mut fmi3UInt64,
    resolutions: *mut fmi3UInt64,
) -> fmi3Status;
/// `fmi3Status fmi3SetIntervalDecimal(instance, const valueReferences[], nValueReferences,
/// const fmi3Float64 intervals[])`
pub type fmi3SetIntervalDecimalTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    intervals: *const fmi3Float64,
) -> fmi3Status;
/// `fmi3Status fmi3SetIntervalFraction(instance, const valueReferences[], nValueReferences,
/// const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])`
pub type fmi3SetIntervalFractionTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    counters: *const fmi3UInt64,
    resolutions: *const fmi3UInt64,
) -> fmi3Status;
/// `fmi3Status fmi3SetShiftDecimal(instance, const valueReferences[], nValueReferences,
/// const fmi3Float64 shifts[])`
pub type fmi3SetShiftDecimalTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    shifts: *const fmi3Float64,
) -> fmi3Status;
/// `fmi3Status fmi3SetShiftFraction(instance, const valueReferences[], nValueReferences,
/// const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])`
pub type fmi3SetShiftFractionTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    counters: *const fmi3UInt64,
    resolutions: *const fmi3UInt64,
) -> fmi3Status;

/// `fmi3Status fmi3EvaluateDiscreteStates(instance)`
pub type fmi3EvaluateDiscreteStatesTYPE =
    unsafe extern "C" fn(instance: fmi3Instance) -> fmi3Status;
/// `fmi3Status fmi3UpdateDiscreteStates(instance, fmi3Boolean* discreteStatesNeedUpdate,
/// fmi3Boolean* terminateSimulation, fmi3Boolean* nominalsOfContinuousStatesChanged,
/// fmi3Boolean* valuesOfContinuousStatesChanged, fmi3Boolean* nextEventTimeDefined,
/// fmi3Float64* nextEventTime)`
pub type fmi3UpdateDiscreteStatesTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    discreteStatesNeedUpdate: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    nominalsOfContinuousStatesChanged: *mut fmi3Boolean,
    valuesOfContinuousStatesChanged: *mut fmi3Boolean,
    nextEventTimeDefined: *mut fmi3Boolean,
    nextEventTime: *mut fmi3Float64,
) -> fmi3Status;

// ------------------------------------------------------------------------------------------
// Function-pointer types: Model Exchange
// ------------------------------------------------------------------------------------------

/// `fmi3Status fmi3EnterContinuousTimeMode(instance)`
pub type fmi3EnterContinuousTimeModeTYPE =
    unsafe extern "C" fn(instance: fmi3Instance) -> fmi3Status;
/// `fmi3Status fmi3CompletedIntegratorStep(instance, noSetFMUStatePriorToCurrentPoint,
/// fmi3Boolean* enterEventMode, fmi3Boolean* terminateSimulation)`
pub type fmi3CompletedIntegratorStepTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    enterEventMode: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
) -> fmi3Status;
/// `fmi3Status fmi3SetTime(instance, time)`
pub type fmi3SetTimeTYPE =
    unsafe extern "C" fn(instance: fmi3Instance, time: fmi3Float64) -> fmi3Status;
/// `fmi3Status fmi3SetContinuousStates(instance, const fmi3Float64 continuousStates[],
/// nContinuousStates)`
pub type fmi3SetContinuousStatesTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    continuousStates: *const fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetContinuousStateDerivatives(instance, fmi3Float64 derivatives[],
/// nContinuousStates)`
pub type fmi3GetContinuousStateDerivativesTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    derivatives: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetEventIndicators(instance, fmi3Float64 eventIndicators[],
/// nEventIndicators)`
pub type fmi3GetEventIndicatorsTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    eventIndicators: *mut fmi3Float64,
    nEventIndicators: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetContinuousStates(instance, fmi3Float64 continuousStates[],
/// nContinuousStates)`
pub type fmi3GetContinuousStatesTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    continuousStates: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetNominalsOfContinuousStates(instance, fmi3Float64 nominals[],
/// nContinuousStates)`
pub type fmi3GetNominalsOfContinuousStatesTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    nominals: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status;
/// `fmi3Status fmi3GetNumberOfEventIndicators(instance, size_t* nEventIndicators)`
pub type fmi3GetNumberOfEventIndicatorsTYPE =
    unsafe extern "C" fn(instance: fmi3Instance, nEventIndicators: *mut usize) -> fmi3Status;
/// `fmi3Status fmi3GetNumberOfContinuousStates(instance, size_t* nContinuousStates)`
pub type fmi3GetNumberOfContinuousStatesTYPE =
    unsafe extern "C" fn(instance: fmi3Instance, nContinuousStates: *mut usize) -> fmi3Status;

// ------------------------------------------------------------------------------------------
// Function-pointer types: Co-Simulation
// ------------------------------------------------------------------------------------------

/// `fmi3Status fmi3EnterStepMode(instance)`
pub type fmi3EnterStepModeTYPE = unsafe extern "C" fn(instance: fmi3Instance) -> fmi3Status;
/// `fmi3Status fmi3GetOutputDerivatives(instance, const valueReferences[], nValueReferences,
/// const fmi3Int32 orders[], fmi3Float64 values[], nValues)`
pub type fmi3GetOutputDerivativesTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    orders: *const fmi3Int32,
    values: *mut fmi3Float64,
    nValues: usize,
) -> fmi3Status;
/// `fmi3Status fmi3DoStep(instance, currentCommunicationPoint, communicationStepSize,
/// noSetFMUStatePriorToCurrentPoint, fmi3Boolean* eventHandlingNeeded,
/// fmi3Boolean* terminateSimulation, fmi3Boolean* earlyReturn,
/// fmi3Float64* lastSuccessfulTime)`
pub type fmi3DoStepTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    currentCommunicationPoint: fmi3Float64,
    communicationStepSize: fmi3Float64,
    noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    eventHandlingNeeded: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    earlyReturn: *mut fmi3Boolean,
    lastSuccessfulTime: *mut fmi3Float64,
) -> fmi3Status;

// ------------------------------------------------------------------------------------------
// Function-pointer types: Scheduled Execution
// ------------------------------------------------------------------------------------------

/// `fmi3Status fmi3ActivateModelPartition(instance, fmi3ValueReference clockReference,
/// activationTime)`
pub type fmi3ActivateModelPartitionTYPE = unsafe extern "C" fn(
    instance: fmi3Instance,
    clockReference: fmi3ValueReference,
    activationTime: fmi3Float64,
) -> fmi3Status;

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, size_of};

    #[test]
    fn enum_constants_match_the_header() {
        assert_eq!(
            [fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal],
            [0, 1, 2, 3, 4]
        );
        assert_eq!(
            [fmi3ModelExchange, fmi3CoSimulation, fmi3ScheduledExecution],
            [0, 1, 2]
        );
        assert_eq!(
            [
                fmi3Independent,
                fmi3Constant,
                fmi3Fixed,
                fmi3Tunable,
                fmi3Discrete,
                fmi3Dependent
            ],
            [0, 1, 2, 3, 4, 5]
        );
        assert_eq!(
            [
                fmi3IntervalNotYetKnown,
                fmi3IntervalUnchanged,
                fmi3IntervalChanged
            ],
            [0, 1, 2]
        );
        // C enums are `int`.
        assert_eq!(size_of::<fmi3Status>(), size_of::<c_int>());
        assert_eq!(size_of::<fmi3DependencyKind>(), size_of::<c_int>());
        assert_eq!(size_of::<fmi3IntervalQualifier>(), size_of::<c_int>());
    }

    #[test]
    fn platform_types_match_the_header() {
        assert_eq!(size_of::<fmi3Boolean>(), 1);
        assert_eq!(align_of::<fmi3Boolean>(), 1);
        assert_eq!(size_of::<fmi3Clock>(), 1);
        assert_eq!(align_of::<fmi3Clock>(), 1);
        assert_eq!(fmi3True as u8, 1);
        assert_eq!(fmi3False as u8, 0);
        assert_eq!(fmi3ClockActive as u8, 1);
        assert_eq!(fmi3ClockInactive as u8, 0);
        assert_eq!(size_of::<fmi3ValueReference>(), 4);
        assert_eq!(size_of::<fmi3Float32>(), 4);
        assert_eq!(size_of::<fmi3Float64>(), 8);
        assert_eq!(size_of::<fmi3Char>(), 1);
        assert_eq!(size_of::<fmi3Byte>(), 1);
        let p = size_of::<*const c_void>();
        for size in [
            size_of::<fmi3Instance>(),
            size_of::<fmi3InstanceEnvironment>(),
            size_of::<fmi3FMUState>(),
            size_of::<fmi3String>(),
            size_of::<fmi3Binary>(),
        ] {
            assert_eq!(size, p);
        }
        assert_eq!(fmi3Version.to_bytes(), b"3.0");
    }

    #[test]
    fn callbacks_are_nullable_pointers() {
        let p = size_of::<*const c_void>();
        assert_eq!(size_of::<fmi3LogMessageCallback>(), p);
        assert_eq!(size_of::<fmi3ClockUpdateCallback>(), p);
        assert_eq!(size_of::<fmi3IntermediateUpdateCallback>(), p);
        assert_eq!(size_of::<fmi3LockPreemptionCallback>(), p);
        assert_eq!(size_of::<fmi3UnlockPreemptionCallback>(), p);
    }

    /// The name and size of each listed type; compiles only if every name is a type.
    macro_rules! function_types {
        ($($name:ident),* $(,)?) => {
            [$((stringify!($name), size_of::<Option<$name>>())),*]
        };
    }

    /// `fmi3FunctionTypes.h` of FMI 3.0.1 declares 75 function types
    /// (`typedef ... fmi3<Name>TYPE(...)`), one per function of the API.
    const HEADER_FUNCTION_TYPES: usize = 75;

    #[test]
    fn one_pointer_type_per_function_of_the_header() {
        let types = function_types![
            // common
            fmi3GetVersionTYPE,
            fmi3SetDebugLoggingTYPE,
            fmi3InstantiateModelExchangeTYPE,
            fmi3InstantiateCoSimulationTYPE,
            fmi3InstantiateScheduledExecutionTYPE,
            fmi3FreeInstanceTYPE,
            fmi3EnterInitializationModeTYPE,
            fmi3ExitInitializationModeTYPE,
            fmi3EnterEventModeTYPE,
            fmi3TerminateTYPE,
            fmi3ResetTYPE,
            fmi3GetFloat32TYPE,
            fmi3GetFloat64TYPE,
            fmi3GetInt8TYPE,
            fmi3GetUInt8TYPE,
            fmi3GetInt16TYPE,
            fmi3GetUInt16TYPE,
            fmi3GetInt32TYPE,
            fmi3GetUInt32TYPE,
            fmi3GetInt64TYPE,
            fmi3GetUInt64TYPE,
            fmi3GetBooleanTYPE,
            fmi3GetStringTYPE,
            fmi3GetBinaryTYPE,
            fmi3GetClockTYPE,
            fmi3SetFloat32TYPE,
            fmi3SetFloat64TYPE,
            fmi3SetInt8TYPE,
            fmi3SetUInt8TYPE,
            fmi3SetInt16TYPE,
            fmi3SetUInt16TYPE,
            fmi3SetInt32TYPE,
            fmi3SetUInt32TYPE,
            fmi3SetInt64TYPE,
            fmi3SetUInt64TYPE,
            fmi3SetBooleanTYPE,
            fmi3SetStringTYPE,
            fmi3SetBinaryTYPE,
            fmi3SetClockTYPE,
            fmi3GetNumberOfVariableDependenciesTYPE,
            fmi3GetVariableDependenciesTYPE,
            fmi3GetFMUStateTYPE,
            fmi3SetFMUStateTYPE,
            fmi3FreeFMUStateTYPE,
            fmi3SerializedFMUStateSizeTYPE,
            fmi3SerializeFMUStateTYPE,
            fmi3DeserializeFMUStateTYPE,
            fmi3GetDirectionalDerivativeTYPE,
            fmi3GetAdjointDerivativeTYPE,
            fmi3EnterConfigurationModeTYPE,
            fmi3ExitConfigurationModeTYPE,
            fmi3GetIntervalDecimalTYPE,
            fmi3GetIntervalFractionTYPE,
            fmi3GetShiftDecimalTYPE,
            fmi3GetShiftFractionTYPE,
            fmi3SetIntervalDecimalTYPE,
            fmi3SetIntervalFractionTYPE,
            fmi3SetShiftDecimalTYPE,
            fmi3SetShiftFractionTYPE,
            fmi3EvaluateDiscreteStatesTYPE,
            fmi3UpdateDiscreteStatesTYPE,
            // Model Exchange
            fmi3EnterContinuousTimeModeTYPE,
            fmi3CompletedIntegratorStepTYPE,
            fmi3SetTimeTYPE,
            fmi3SetContinuousStatesTYPE,
            fmi3GetContinuousStateDerivativesTYPE,
            fmi3GetEventIndicatorsTYPE,
            fmi3GetContinuousStatesTYPE,
            fmi3GetNominalsOfContinuousStatesTYPE,
            fmi3GetNumberOfEventIndicatorsTYPE,
            fmi3GetNumberOfContinuousStatesTYPE,
            // Co-Simulation
            fmi3EnterStepModeTYPE,
            fmi3GetOutputDerivativesTYPE,
            fmi3DoStepTYPE,
            // Scheduled Execution
            fmi3ActivateModelPartitionTYPE,
        ];
        assert_eq!(types.len(), HEADER_FUNCTION_TYPES);

        let mut names: Vec<&str> = types.iter().map(|(name, _)| *name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), HEADER_FUNCTION_TYPES, "a name is listed twice");

        for (name, size) in types {
            assert_eq!(size, size_of::<*const c_void>(), "{name}");
        }

        // The list above is exactly the set of `fmi3*TYPE` aliases defined in this file.
        let mut defined: Vec<&str> = include_str!("fmi3.rs")
            .lines()
            .filter_map(|line| line.strip_prefix("pub type "))
            .filter_map(|rest| rest.split([' ', '=']).next())
            .filter(|name| name.starts_with("fmi3") && name.ends_with("TYPE"))
            .collect();
        defined.sort_unstable();
        assert_eq!(defined, names);
    }

    // Compile-time check that Rust functions with the C signatures coerce to the pointer
    // types, and a log callback written in Rust (possible in FMI 3.0: not variadic).
    #[allow(clippy::too_many_arguments)]
    unsafe extern "C" fn do_step(
        _instance: fmi3Instance,
        _t: fmi3Float64,
        _h: fmi3Float64,
        _no_set: fmi3Boolean,
        event_handling_needed: *mut fmi3Boolean,
        terminate_simulation: *mut fmi3Boolean,
        early_return: *mut fmi3Boolean,
        last_successful_time: *mut fmi3Float64,
    ) -> fmi3Status {
        *event_handling_needed = fmi3False;
        *terminate_simulation = fmi3False;
        *early_return = fmi3False;
        *last_successful_time = 1.0;
        fmi3OK
    }
    unsafe extern "C" fn get_version() -> *const c_char {
        fmi3Version.as_ptr()
    }
    unsafe extern "C" fn log_message(
        env: fmi3InstanceEnvironment,
        status: fmi3Status,
        _category: fmi3String,
        _message: fmi3String,
    ) {
        *env.cast::<fmi3Status>() = status;
    }
    // Logs a warning through the (nullable) callback and returns the environment as instance.
    unsafe extern "C" fn instantiate_me(
        _name: fmi3String,
        _token: fmi3String,
        _resources: fmi3String,
        _visible: fmi3Boolean,
        _logging_on: fmi3Boolean,
        env: fmi3InstanceEnvironment,
        log: fmi3LogMessageCallback,
    ) -> fmi3Instance {
        if let Some(log) = log {
            log(env, fmi3Warning, c"logAll".as_ptr(), c"100% done".as_ptr());
        }
        env
    }

    #[test]
    fn rust_functions_fit_the_pointer_types() {
        let step: fmi3DoStepTYPE = do_step;
        let version: fmi3GetVersionTYPE = get_version;
        let instantiate: fmi3InstantiateModelExchangeTYPE = instantiate_me;
        let (mut event, mut terminate, mut early, mut last) = (true, true, true, 0.0);
        let mut logged = fmi3OK;
        // SAFETY: every pointer points to a live local of the right type.
        unsafe {
            let status = step(
                core::ptr::null_mut(),
                0.0,
                1.0,
                fmi3True,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            );
            assert_eq!(status, fmi3OK);
            assert_eq!(CStr::from_ptr(version()), fmi3Version);
            let env: fmi3InstanceEnvironment = (&mut logged as *mut fmi3Status).cast();
            let args = (c"m".as_ptr(), c"{token}".as_ptr(), core::ptr::null());
            let instance = instantiate(args.0, args.1, args.2, false, true, env, None);
            assert_eq!(instance, env);
            assert_eq!(logged, fmi3OK, "a null logger is not called");
            let instance = instantiate(args.0, args.1, args.2, false, true, env, Some(log_message));
            assert_eq!(instance, env);
        }
        assert_eq!((event, terminate, early, last), (false, false, false, 1.0));
        assert_eq!(logged, fmi3Warning);
    }
}
