//! The FMI 3.0 side of the importer: [`Fmu3::load`] unpacks an FMI 3.0 `.fmu`, reads the
//! instantiation token and the model identifier from its modelDescription.xml, loads
//! `binaries/<arch>-<os>/<modelIdentifier>.<ext>` and resolves the fmi3 functions into [`Api3`];
//! [`Instance3`] wraps the calls the tests and masters make. The variables' value references are
//! those of the FMI 2.0 description of the same model (the FMUs of this project declare the same
//! scalars in both versions), so this module reads no variable list.

use std::ffi::{c_char, CStr, CString};
use std::path::Path;

use fmi::*;

use crate::{unpack, ImportError, Log, LogRecord, UnpackDir, LIBRARY_EXTENSION};

/// FMI 3.0's platform tuple of the running platform (FMI 3.0.1, section 2.5.1.1).
pub const PLATFORM_TUPLE: &str = if cfg!(all(target_arch = "x86_64", target_os = "linux")) {
    "x86_64-linux"
} else if cfg!(all(target_arch = "aarch64", target_os = "linux")) {
    "aarch64-linux"
} else if cfg!(all(target_arch = "x86_64", target_os = "windows")) {
    "x86_64-windows"
} else if cfg!(all(target_arch = "aarch64", target_os = "macos")) {
    "aarch64-darwin"
} else if cfg!(all(target_arch = "x86_64", target_os = "macos")) {
    "x86_64-darwin"
} else {
    "unknown"
};

macro_rules! api3 {
    ($($field:ident : $ty:ty = $sym:literal),* $(,)?) => {
        /// The FMI 3.0 functions of a loaded binary this importer calls.
        #[allow(missing_docs)]
        pub struct Api3 { $(pub $field: $ty,)* }
        impl Api3 {
            unsafe fn load(lib: &libloading::Library, path: &Path) -> Result<Api3, ImportError> {
                Ok(Api3 { $($field: *lib.get::<$ty>($sym).map_err(|e| ImportError::Load {
                    path: path.into(), message: format!("missing function {}: {e}", String::from_utf8_lossy(&$sym[..$sym.len() - 1])),
                })?,)* })
            }
        }
    };
}

api3! {
    get_version: fmi3GetVersionTYPE = b"fmi3GetVersion\0",
    instantiate_model_exchange: fmi3InstantiateModelExchangeTYPE = b"fmi3InstantiateModelExchange\0",
    instantiate_co_simulation: fmi3InstantiateCoSimulationTYPE = b"fmi3InstantiateCoSimulation\0",
    free_instance: fmi3FreeInstanceTYPE = b"fmi3FreeInstance\0",
    enter_initialization_mode: fmi3EnterInitializationModeTYPE = b"fmi3EnterInitializationMode\0",
    exit_initialization_mode: fmi3ExitInitializationModeTYPE = b"fmi3ExitInitializationMode\0",
    enter_event_mode: fmi3EnterEventModeTYPE = b"fmi3EnterEventMode\0",
    terminate: fmi3TerminateTYPE = b"fmi3Terminate\0",
    reset: fmi3ResetTYPE = b"fmi3Reset\0",
    get_float64: fmi3GetFloat64TYPE = b"fmi3GetFloat64\0",
    set_float64: fmi3SetFloat64TYPE = b"fmi3SetFloat64\0",
    get_int32: fmi3GetInt32TYPE = b"fmi3GetInt32\0",
    set_int32: fmi3SetInt32TYPE = b"fmi3SetInt32\0",
    get_boolean: fmi3GetBooleanTYPE = b"fmi3GetBoolean\0",
    set_boolean: fmi3SetBooleanTYPE = b"fmi3SetBoolean\0",
    get_float32: fmi3GetFloat32TYPE = b"fmi3GetFloat32\0",
    get_fmu_state: fmi3GetFMUStateTYPE = b"fmi3GetFMUState\0",
    set_fmu_state: fmi3SetFMUStateTYPE = b"fmi3SetFMUState\0",
    free_fmu_state: fmi3FreeFMUStateTYPE = b"fmi3FreeFMUState\0",
    serialized_fmu_state_size: fmi3SerializedFMUStateSizeTYPE = b"fmi3SerializedFMUStateSize\0",
    serialize_fmu_state: fmi3SerializeFMUStateTYPE = b"fmi3SerializeFMUState\0",
    deserialize_fmu_state: fmi3DeserializeFMUStateTYPE = b"fmi3DeserializeFMUState\0",
    get_directional_derivative: fmi3GetDirectionalDerivativeTYPE = b"fmi3GetDirectionalDerivative\0",
    get_number_of_variable_dependencies: fmi3GetNumberOfVariableDependenciesTYPE = b"fmi3GetNumberOfVariableDependencies\0",
    get_variable_dependencies: fmi3GetVariableDependenciesTYPE = b"fmi3GetVariableDependencies\0",
    get_interval_decimal: fmi3GetIntervalDecimalTYPE = b"fmi3GetIntervalDecimal\0",
    update_discrete_states: fmi3UpdateDiscreteStatesTYPE = b"fmi3UpdateDiscreteStates\0",
    enter_continuous_time_mode: fmi3EnterContinuousTimeModeTYPE = b"fmi3EnterContinuousTimeMode\0",
    completed_integrator_step: fmi3CompletedIntegratorStepTYPE = b"fmi3CompletedIntegratorStep\0",
    set_time: fmi3SetTimeTYPE = b"fmi3SetTime\0",
    set_continuous_states: fmi3SetContinuousStatesTYPE = b"fmi3SetContinuousStates\0",
    get_continuous_state_derivatives: fmi3GetContinuousStateDerivativesTYPE = b"fmi3GetContinuousStateDerivatives\0",
    get_event_indicators: fmi3GetEventIndicatorsTYPE = b"fmi3GetEventIndicators\0",
    get_continuous_states: fmi3GetContinuousStatesTYPE = b"fmi3GetContinuousStates\0",
    get_nominals_of_continuous_states: fmi3GetNominalsOfContinuousStatesTYPE = b"fmi3GetNominalsOfContinuousStates\0",
    get_number_of_continuous_states: fmi3GetNumberOfContinuousStatesTYPE = b"fmi3GetNumberOfContinuousStates\0",
    get_number_of_event_indicators: fmi3GetNumberOfEventIndicatorsTYPE = b"fmi3GetNumberOfEventIndicators\0",
    get_output_derivatives: fmi3GetOutputDerivativesTYPE = b"fmi3GetOutputDerivatives\0",
    do_step: fmi3DoStepTYPE = b"fmi3DoStep\0",
    // One FMI 2.0 function of the same library, for the test that an instance answers only the
    // functions of the version it was instantiated through.
    fmi2_enter_initialization_mode: fmi2EnterInitializationModeTYPE = b"fmi2EnterInitializationMode\0",
}

/// A loaded FMI 3.0 FMU.
pub struct Fmu3 {
    /// The `instantiationToken` of its modelDescription.xml.
    pub token: String,
    /// The functions.
    pub api: Api3,
    _lib: libloading::Library,
    _dir: UnpackDir,
}

/// The value of attribute `name` of the first element `element` in `xml`.
fn attribute(xml: &str, element: &str, name: &str) -> Option<String> {
    let start = xml.find(&format!("<{element} "))?;
    let tag = &xml[start..start + xml[start..].find('>')?];
    let key = format!(" {name}=\"");
    let at = tag.find(&key)? + key.len();
    Some(tag[at..at + tag[at..].find('"')?].to_string())
}

impl Fmu3 {
    /// Unpacks, reads and loads an FMI 3.0 .fmu.
    pub fn load(fmu: &Path) -> Result<Fmu3, ImportError> {
        let dir = unpack(fmu)?;
        let xml = std::fs::read_to_string(dir.path.join("modelDescription.xml")).map_err(|e| {
            ImportError::ModelDescription {
                path: fmu.into(),
                message: format!("cannot read it: {e}"),
            }
        })?;
        let bad = |message: &str| ImportError::ModelDescription {
            path: fmu.into(),
            message: message.into(),
        };
        if attribute(&xml, "fmiModelDescription", "fmiVersion").as_deref() != Some("3.0") {
            return Err(bad(
                "not an FMI 3.0 description (fmiVersion is not \"3.0\")",
            ));
        }
        let token = attribute(&xml, "fmiModelDescription", "instantiationToken")
            .ok_or_else(|| bad("no instantiationToken"))?;
        let id = attribute(&xml, "CoSimulation", "modelIdentifier")
            .or_else(|| attribute(&xml, "ModelExchange", "modelIdentifier"))
            .ok_or_else(|| bad("no ModelExchange or CoSimulation modelIdentifier"))?;
        let rel = format!("binaries/{PLATFORM_TUPLE}/{id}.{LIBRARY_EXTENSION}");
        let bin = dir.path.join(&rel);
        if !bin.is_file() {
            return Err(ImportError::MissingBinary {
                path: fmu.into(),
                expected: rel,
            });
        }
        // SAFETY: loading a library runs its initializers; the FMU is the code under test.
        let lib = unsafe { libloading::Library::new(&bin) }.map_err(|e| ImportError::Load {
            path: bin.clone(),
            message: e.to_string(),
        })?;
        let api = unsafe { Api3::load(&lib, &bin)? };
        Ok(Fmu3 {
            token,
            api,
            _lib: lib,
            _dir: dir,
        })
    }

    /// Instantiates for Co-Simulation (no event mode, no early return) with the FMU's token.
    pub fn instantiate_co_simulation(&self, name: &str) -> Result<Instance3<'_>, ImportError> {
        self.instantiate_with(name, &self.token.clone(), false)
    }

    /// Instantiates for Model Exchange with the FMU's token.
    pub fn instantiate_model_exchange(&self, name: &str) -> Result<Instance3<'_>, ImportError> {
        self.instantiate_with(name, &self.token.clone(), true)
    }

    /// Instantiates with an explicit token (for misuse tests).
    pub fn instantiate_with(
        &self,
        name: &str,
        token: &str,
        model_exchange: bool,
    ) -> Result<Instance3<'_>, ImportError> {
        let log: Box<Log> = Box::default();
        let env = &*log as *const Log as fmi3InstanceEnvironment;
        let cname = CString::new(name).expect("no NUL in name");
        let ctoken = CString::new(token).expect("no NUL in token");
        let c = unsafe {
            if model_exchange {
                (self.api.instantiate_model_exchange)(
                    cname.as_ptr(),
                    ctoken.as_ptr(),
                    std::ptr::null(),
                    false,
                    false,
                    env,
                    Some(log3),
                )
            } else {
                (self.api.instantiate_co_simulation)(
                    cname.as_ptr(),
                    ctoken.as_ptr(),
                    std::ptr::null(),
                    false,
                    false,
                    false,
                    false,
                    std::ptr::null(),
                    0,
                    env,
                    Some(log3),
                    None,
                )
            }
        };
        if c.is_null() {
            let text = log
                .lock()
                .map(|l| {
                    l.iter()
                        .map(|r| r.message.clone())
                        .collect::<Vec<_>>()
                        .join("; ")
                })
                .unwrap_or_default();
            return Err(ImportError::Instantiate { log: text });
        }
        Ok(Instance3 { fmu: self, c, log })
    }
}

unsafe fn cstr(p: *const c_char) -> String {
    if p.is_null() {
        "<null>".into()
    } else {
        CStr::from_ptr(p).to_string_lossy().into_owned()
    }
}

/// The FMI 3.0 logger: its environment is the instance's [`Log`].
unsafe extern "C" fn log3(
    env: fmi3InstanceEnvironment,
    status: fmi3Status,
    category: fmi3String,
    message: fmi3String,
) {
    if env.is_null() {
        return;
    }
    let log = &*(env as *const Log);
    if let Ok(mut l) = log.lock() {
        l.push(LogRecord {
            instance: String::new(),
            status,
            category: cstr(category),
            message: cstr(message),
        });
    }
}

/// An instantiated FMI 3.0 FMU; freed on drop.
pub struct Instance3<'a> {
    /// The FMU.
    pub fmu: &'a Fmu3,
    /// The instance pointer.
    pub c: fmi3Instance,
    log: Box<Log>,
}

// Used from one thread at a time; FMI allows moving an instance between threads.
unsafe impl Send for Instance3<'_> {}

impl Drop for Instance3<'_> {
    fn drop(&mut self) {
        unsafe { (self.fmu.api.free_instance)(self.c) };
    }
}

/// An fmi3 call that did not return fmi3OK.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{call} returned status {status}")]
pub struct Call3Error {
    /// The function.
    pub call: &'static str,
    /// The status.
    pub status: fmi3Status,
}

fn check(call: &'static str, status: fmi3Status) -> Result<(), Call3Error> {
    if status == fmi3OK {
        Ok(())
    } else {
        Err(Call3Error { call, status })
    }
}

/// What fmi3DoStep returns beside its status.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// The status.
    pub status: fmi3Status,
    /// eventHandlingNeeded.
    pub event_handling_needed: bool,
    /// terminateSimulation.
    pub terminate_simulation: bool,
    /// earlyReturn.
    pub early_return: bool,
    /// lastSuccessfulTime.
    pub last_successful_time: f64,
}

#[allow(clippy::not_unsafe_ptr_arg_deref)]
impl Instance3<'_> {
    /// fmi3EnterInitializationMode.
    pub fn enter_initialization_mode(
        &self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Result<(), Call3Error> {
        check("fmi3EnterInitializationMode", unsafe {
            (self.fmu.api.enter_initialization_mode)(
                self.c,
                tolerance.is_some(),
                tolerance.unwrap_or(0.0),
                start,
                stop.is_some(),
                stop.unwrap_or(0.0),
            )
        })
    }
    /// fmi3ExitInitializationMode.
    pub fn exit_initialization_mode(&self) -> Result<(), Call3Error> {
        check("fmi3ExitInitializationMode", unsafe {
            (self.fmu.api.exit_initialization_mode)(self.c)
        })
    }
    /// fmi3Terminate.
    pub fn terminate(&self) -> Result<(), Call3Error> {
        check("fmi3Terminate", unsafe { (self.fmu.api.terminate)(self.c) })
    }
    /// fmi3Reset.
    pub fn reset(&self) -> Result<(), Call3Error> {
        check("fmi3Reset", unsafe { (self.fmu.api.reset)(self.c) })
    }
    /// fmi3GetFloat64.
    pub fn get_float64(&self, vrs: &[u32], values: &mut [f64]) -> Result<(), Call3Error> {
        check("fmi3GetFloat64", unsafe {
            (self.fmu.api.get_float64)(
                self.c,
                vrs.as_ptr(),
                vrs.len(),
                values.as_mut_ptr(),
                values.len(),
            )
        })
    }
    /// fmi3SetFloat64.
    pub fn set_float64(&self, vrs: &[u32], values: &[f64]) -> Result<(), Call3Error> {
        check("fmi3SetFloat64", unsafe {
            (self.fmu.api.set_float64)(
                self.c,
                vrs.as_ptr(),
                vrs.len(),
                values.as_ptr(),
                values.len(),
            )
        })
    }
    /// fmi3SetBoolean.
    pub fn set_boolean(&self, vrs: &[u32], values: &[bool]) -> Result<(), Call3Error> {
        check("fmi3SetBoolean", unsafe {
            (self.fmu.api.set_boolean)(
                self.c,
                vrs.as_ptr(),
                vrs.len(),
                values.as_ptr(),
                values.len(),
            )
        })
    }
    /// fmi3DoStep.
    pub fn do_step(&self, t: f64, h: f64) -> StepOutcome {
        let (mut e, mut s, mut r, mut last) = (true, true, true, f64::NAN);
        let status = unsafe {
            (self.fmu.api.do_step)(self.c, t, h, true, &mut e, &mut s, &mut r, &mut last)
        };
        StepOutcome {
            status,
            event_handling_needed: e,
            terminate_simulation: s,
            early_return: r,
            last_successful_time: last,
        }
    }
    /// fmi3GetFMUState (a new state).
    pub fn get_state(&self) -> Result<fmi3FMUState, Call3Error> {
        let mut s: fmi3FMUState = std::ptr::null_mut();
        check("fmi3GetFMUState", unsafe {
            (self.fmu.api.get_fmu_state)(self.c, &mut s)
        })?;
        Ok(s)
    }
    /// fmi3SetFMUState.
    pub fn set_state(&self, s: fmi3FMUState) -> Result<(), Call3Error> {
        check("fmi3SetFMUState", unsafe {
            (self.fmu.api.set_fmu_state)(self.c, s)
        })
    }
    /// fmi3FreeFMUState.
    pub fn free_state(&self, mut s: fmi3FMUState) -> Result<(), Call3Error> {
        check("fmi3FreeFMUState", unsafe {
            (self.fmu.api.free_fmu_state)(self.c, &mut s)
        })
    }
    /// fmi3SerializedFMUStateSize + fmi3SerializeFMUState.
    pub fn serialize(&self, s: fmi3FMUState) -> Result<Vec<u8>, Call3Error> {
        let mut n = 0usize;
        check("fmi3SerializedFMUStateSize", unsafe {
            (self.fmu.api.serialized_fmu_state_size)(self.c, s, &mut n)
        })?;
        let mut buf = vec![0u8; n];
        check("fmi3SerializeFMUState", unsafe {
            (self.fmu.api.serialize_fmu_state)(self.c, s, buf.as_mut_ptr(), n)
        })?;
        Ok(buf)
    }
    /// fmi3DeserializeFMUState (a new state).
    pub fn deserialize(&self, bytes: &[u8]) -> Result<fmi3FMUState, Call3Error> {
        let mut s: fmi3FMUState = std::ptr::null_mut();
        check("fmi3DeserializeFMUState", unsafe {
            (self.fmu.api.deserialize_fmu_state)(self.c, bytes.as_ptr(), bytes.len(), &mut s)
        })?;
        Ok(s)
    }
    /// fmi3UpdateDiscreteStates: (discreteStatesNeedUpdate, terminateSimulation,
    /// nextEventTime if defined).
    pub fn update_discrete_states(&self) -> Result<(bool, bool, Option<f64>), Call3Error> {
        let (mut need, mut stop, mut nominals, mut values, mut defined, mut next) =
            (true, true, true, true, false, f64::NAN);
        check("fmi3UpdateDiscreteStates", unsafe {
            (self.fmu.api.update_discrete_states)(
                self.c,
                &mut need,
                &mut stop,
                &mut nominals,
                &mut values,
                &mut defined,
                &mut next,
            )
        })?;
        Ok((need, stop, defined.then_some(next)))
    }
    /// fmi3EnterContinuousTimeMode.
    pub fn enter_continuous_time_mode(&self) -> Result<(), Call3Error> {
        check("fmi3EnterContinuousTimeMode", unsafe {
            (self.fmu.api.enter_continuous_time_mode)(self.c)
        })
    }
    /// fmi3CompletedIntegratorStep: (enterEventMode, terminateSimulation).
    pub fn completed_integrator_step(&self) -> Result<(bool, bool), Call3Error> {
        let (mut e, mut s) = (true, true);
        check("fmi3CompletedIntegratorStep", unsafe {
            (self.fmu.api.completed_integrator_step)(self.c, true, &mut e, &mut s)
        })?;
        Ok((e, s))
    }
    /// fmi3SetTime.
    pub fn set_time(&self, t: f64) -> Result<(), Call3Error> {
        check("fmi3SetTime", unsafe { (self.fmu.api.set_time)(self.c, t) })
    }
    /// fmi3SetContinuousStates.
    pub fn set_continuous_states(&self, x: &[f64]) -> Result<(), Call3Error> {
        check("fmi3SetContinuousStates", unsafe {
            (self.fmu.api.set_continuous_states)(self.c, x.as_ptr(), x.len())
        })
    }
    /// fmi3GetContinuousStates.
    pub fn get_continuous_states(&self, x: &mut [f64]) -> Result<(), Call3Error> {
        check("fmi3GetContinuousStates", unsafe {
            (self.fmu.api.get_continuous_states)(self.c, x.as_mut_ptr(), x.len())
        })
    }
    /// fmi3GetContinuousStateDerivatives.
    pub fn get_derivatives(&self, dx: &mut [f64]) -> Result<(), Call3Error> {
        check("fmi3GetContinuousStateDerivatives", unsafe {
            (self.fmu.api.get_continuous_state_derivatives)(self.c, dx.as_mut_ptr(), dx.len())
        })
    }
    /// fmi3GetNumberOfContinuousStates.
    pub fn number_of_continuous_states(&self) -> Result<usize, Call3Error> {
        let mut n = 0;
        check("fmi3GetNumberOfContinuousStates", unsafe {
            (self.fmu.api.get_number_of_continuous_states)(self.c, &mut n)
        })?;
        Ok(n)
    }
    /// fmi3GetNumberOfEventIndicators.
    pub fn number_of_event_indicators(&self) -> Result<usize, Call3Error> {
        let mut n = 0;
        check("fmi3GetNumberOfEventIndicators", unsafe {
            (self.fmu.api.get_number_of_event_indicators)(self.c, &mut n)
        })?;
        Ok(n)
    }
    /// The messages logged so far.
    pub fn messages(&self) -> Vec<LogRecord> {
        self.log.lock().map(|l| l.clone()).unwrap_or_default()
    }
}
