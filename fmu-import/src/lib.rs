//! A small FMI importer: it loads a `.fmu` into the current process and calls its C functions
//! with typed Rust arguments: FMI 2.0 Co-Simulation and Model Exchange here, FMI 3.0 in
//! [`fmi3`].
//!
//! [`Fmu::load`] unpacks the archive with the zip crate into a temporary folder (refusing any
//! entry that would escape it; the folder is deleted when the [`Fmu`] is dropped), parses
//! `modelDescription.xml` with the `model-description` crate, loads
//! `binaries/<platform>/<modelIdentifier>.<ext>` with libloading and resolves every FMI 2.0
//! Co-Simulation function into [`Api`] (the `fmi` crate's function-pointer types).
//! [`Fmu::instantiate`] makes an [`Instance`] whose methods wrap the fmi2 calls, return a
//! [`CallError`] for any status other than fmi2OK, and free the instance on drop. Whatever the
//! FMU logs is captured per instance ([`Instance::messages`]).
//!
//! For users it is a way to drive these FMUs (or any FMI 2.0 Co-Simulation FMU with a binary for
//! the running platform) from Rust; the co-simulation masters of `exo-examples` are written
//! against it. For our tests it is the importer
//! that loads the packaged FMUs in the ABI, conformance, robustness and co-simulation tests of
//! `exo-tests`; [`Instance::do_step_status`] and [`Fmu::instantiate_with`] expose raw statuses
//! and arbitrary arguments for the misuse tests.
//!
//! ```no_run
//! use fmu_import::Fmu;
//!
//! let fmu = Fmu::load("dist/PassiveExo5.fmu".as_ref())?;
//! let inst = fmu.instantiate("demo")?;
//! inst.setup_experiment(Some(1e-6), 0.0, Some(0.36))?;
//! inst.enter_initialization_mode()?;
//! inst.exit_initialization_mode()?;
//! let phi = fmu.vrs(&["phi[1]", "phi[2]"]);
//! let mut y = [0.0; 2];
//! for k in 0..360 {
//!     inst.do_step(k as f64 * 1e-3, 1e-3)?;
//!     inst.get_real(&phi, &mut y)?;
//! }
//! inst.terminate()?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! The logger: FMI's logger is variadic and stable Rust cannot define a variadic function. The
//! importer's logger is a non-variadic `extern "C"` function taking the first variadic argument
//! as a sixth parameter. On x86_64 System V (linux64, the only platform these FMUs ship for) the
//! first six integer arguments travel in the same registers for variadic and non-variadic calls,
//! so this reads the text an FMU passes as `logger(..., "%s", text)`. Other formats are recorded
//! verbatim.

pub mod fmi3;

use std::ffi::{c_char, c_void, CStr, CString};
use std::path::{Component, Path, PathBuf};
use std::sync::{Arc, Mutex};

use fmi::*;
use model_description::ModelDescription;

/// The FMI 2.0 binaries folder this importer loads from, for the platform it runs on.
pub const PLATFORM_FOLDER: &str = if cfg!(target_os = "windows") {
    if cfg!(target_pointer_width = "64") {
        "win64"
    } else {
        "win32"
    }
} else if cfg!(target_os = "macos") {
    "darwin64"
} else if cfg!(target_pointer_width = "64") {
    "linux64"
} else {
    "linux32"
};

/// The extension of the FMU's library on this platform.
pub const LIBRARY_EXTENSION: &str = if cfg!(target_os = "windows") {
    "dll"
} else if cfg!(target_os = "macos") {
    "dylib"
} else {
    "so"
};

/// What can go wrong while importing an FMU.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The archive is not a valid zip file.
    #[error("{path}: not a valid FMU archive: {source}")]
    Zip {
        /// The archive.
        path: PathBuf,
        /// The cause.
        source: zip::result::ZipError,
    },
    /// An archive entry would be written outside the extraction folder.
    #[error("{path}: archive entry {entry:?} is an absolute path or contains '..'; refusing to unpack an FMU that would write outside its folder")]
    UnsafeEntry {
        /// The archive.
        path: PathBuf,
        /// The entry name.
        entry: String,
    },
    /// modelDescription.xml is missing or does not parse.
    #[error("{path}: modelDescription.xml: {message}")]
    ModelDescription {
        /// The archive.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The FMU does not support Co-Simulation.
    #[error("{path}: the FMU has no CoSimulation element")]
    NotCoSimulation {
        /// The archive.
        path: PathBuf,
    },
    /// The binary for this platform is missing.
    #[error("{path}: the FMU has no binary for this platform: expected {expected} in the archive")]
    MissingBinary {
        /// The archive.
        path: PathBuf,
        /// The expected entry.
        expected: String,
    },
    /// The binary could not be loaded or lacks a function.
    #[error("{path}: {message}")]
    Load {
        /// The binary.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// fmi2Instantiate returned null.
    #[error("fmi2Instantiate returned null; the FMU logged: {log}")]
    Instantiate {
        /// The log messages.
        log: String,
    },
}

/// The folder an FMU is unpacked into; deleted on drop.
#[derive(Debug)]
pub struct UnpackDir {
    path: PathBuf,
}

impl Drop for UnpackDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

fn safe_entry_path(name: &str) -> Option<PathBuf> {
    if name.starts_with('/') || name.starts_with('\\') || name.contains('\\') || name.contains('\0')
    {
        return None;
    }
    let p = Path::new(name);
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::Normal(s) => out.push(s),
            Component::CurDir => {}
            Component::ParentDir | Component::RootDir | Component::Prefix(_) => return None,
        }
    }
    Some(out)
}

/// Unpacks `fmu` into a new temporary folder, refusing any entry with an absolute path or `..`.
pub fn unpack(fmu: &Path) -> Result<UnpackDir, ImportError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ImportError::Io { path, source }
    };
    let file = std::fs::File::open(fmu).map_err(io(fmu))?;
    let mut archive = zip::ZipArchive::new(file).map_err(|source| ImportError::Zip {
        path: fmu.into(),
        source,
    })?;
    // Check every name before writing anything.
    for i in 0..archive.len() {
        let entry = archive.by_index(i).map_err(|source| ImportError::Zip {
            path: fmu.into(),
            source,
        })?;
        let name = entry
            .name()
            .map_err(|source| ImportError::Zip {
                path: fmu.into(),
                source,
            })?
            .into_owned();
        if safe_entry_path(&name).is_none() {
            return Err(ImportError::UnsafeEntry {
                path: fmu.into(),
                entry: name,
            });
        }
    }
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("exo-fmu-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let out = UnpackDir { path: dir.clone() };
    for i in 0..archive.len() {
        let mut entry = archive.by_index(i).map_err(|source| ImportError::Zip {
            path: fmu.into(),
            source,
        })?;
        let name = entry
            .name()
            .map_err(|source| ImportError::Zip {
                path: fmu.into(),
                source,
            })?
            .into_owned();
        let rel = safe_entry_path(&name).expect("checked above");
        let target = dir.join(rel);
        if entry.is_dir() {
            std::fs::create_dir_all(&target).map_err(io(&target))?;
            continue;
        }
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(io(parent))?;
        }
        let mut f = std::fs::File::create(&target).map_err(io(&target))?;
        std::io::copy(&mut entry, &mut f).map_err(io(&target))?;
    }
    Ok(out)
}

/// One log message from an FMU.
#[derive(Debug, Clone, PartialEq)]
pub struct LogRecord {
    /// Instance name passed back by the FMU.
    pub instance: String,
    /// Status code.
    pub status: fmi2Status,
    /// Category.
    pub category: String,
    /// The text.
    pub message: String,
}

/// Shared, thread-safe log of one instance; its address is the componentEnvironment.
pub type Log = Arc<Mutex<Vec<LogRecord>>>;

unsafe fn cstr(p: *const c_char) -> String {
    if p.is_null() {
        "<null>".into()
    } else {
        CStr::from_ptr(p).to_string_lossy().into_owned()
    }
}

unsafe extern "C" fn logger6(
    env: fmi2ComponentEnvironment,
    instance: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    message: fmi2String,
    arg: *const c_char,
) {
    if env.is_null() {
        return;
    }
    let log = &*(env as *const Mutex<Vec<LogRecord>>);
    let fmt = cstr(message);
    let text = if fmt == "%s" { cstr(arg) } else { fmt };
    if let Ok(mut l) = log.lock() {
        l.push(LogRecord {
            instance: cstr(instance),
            status,
            category: cstr(category),
            message: text,
        });
    }
}

/// The logger callback in FMI's variadic type (see the module docs).
pub fn logger() -> fmi2CallbackLogger {
    // SAFETY: same ABI for the first six integer-class arguments on x86_64 System V.
    unsafe {
        std::mem::transmute::<
            unsafe extern "C" fn(
                fmi2ComponentEnvironment,
                fmi2String,
                fmi2Status,
                fmi2String,
                fmi2String,
                *const c_char,
            ),
            fmi2CallbackLogger,
        >(logger6)
    }
}

macro_rules! api {
    ($($field:ident : $ty:ty = $sym:literal),* $(,)?) => {
        /// Every FMI 2.0 function of a loaded binary (Co-Simulation and Model Exchange).
        #[allow(missing_docs, non_snake_case)]
        pub struct Api { $(pub $field: $ty,)* }
        impl Api {
            unsafe fn load(lib: &libloading::Library, path: &Path) -> Result<Api, ImportError> {
                Ok(Api { $($field: *lib.get::<$ty>($sym).map_err(|e| ImportError::Load {
                    path: path.into(), message: format!("missing function {}: {e}", String::from_utf8_lossy(&$sym[..$sym.len() - 1])),
                })?,)* })
            }
        }
    };
}

api! {
    get_types_platform: fmi2GetTypesPlatformTYPE = b"fmi2GetTypesPlatform\0",
    get_version: fmi2GetVersionTYPE = b"fmi2GetVersion\0",
    set_debug_logging: fmi2SetDebugLoggingTYPE = b"fmi2SetDebugLogging\0",
    instantiate: fmi2InstantiateTYPE = b"fmi2Instantiate\0",
    free_instance: fmi2FreeInstanceTYPE = b"fmi2FreeInstance\0",
    setup_experiment: fmi2SetupExperimentTYPE = b"fmi2SetupExperiment\0",
    enter_initialization_mode: fmi2EnterInitializationModeTYPE = b"fmi2EnterInitializationMode\0",
    exit_initialization_mode: fmi2ExitInitializationModeTYPE = b"fmi2ExitInitializationMode\0",
    terminate: fmi2TerminateTYPE = b"fmi2Terminate\0",
    reset: fmi2ResetTYPE = b"fmi2Reset\0",
    get_real: fmi2GetRealTYPE = b"fmi2GetReal\0",
    get_integer: fmi2GetIntegerTYPE = b"fmi2GetInteger\0",
    get_boolean: fmi2GetBooleanTYPE = b"fmi2GetBoolean\0",
    get_string: fmi2GetStringTYPE = b"fmi2GetString\0",
    set_real: fmi2SetRealTYPE = b"fmi2SetReal\0",
    set_integer: fmi2SetIntegerTYPE = b"fmi2SetInteger\0",
    set_boolean: fmi2SetBooleanTYPE = b"fmi2SetBoolean\0",
    set_string: fmi2SetStringTYPE = b"fmi2SetString\0",
    get_fmu_state: fmi2GetFMUstateTYPE = b"fmi2GetFMUstate\0",
    set_fmu_state: fmi2SetFMUstateTYPE = b"fmi2SetFMUstate\0",
    free_fmu_state: fmi2FreeFMUstateTYPE = b"fmi2FreeFMUstate\0",
    serialized_fmu_state_size: fmi2SerializedFMUstateSizeTYPE = b"fmi2SerializedFMUstateSize\0",
    serialize_fmu_state: fmi2SerializeFMUstateTYPE = b"fmi2SerializeFMUstate\0",
    de_serialize_fmu_state: fmi2DeSerializeFMUstateTYPE = b"fmi2DeSerializeFMUstate\0",
    get_directional_derivative: fmi2GetDirectionalDerivativeTYPE = b"fmi2GetDirectionalDerivative\0",
    set_real_input_derivatives: fmi2SetRealInputDerivativesTYPE = b"fmi2SetRealInputDerivatives\0",
    get_real_output_derivatives: fmi2GetRealOutputDerivativesTYPE = b"fmi2GetRealOutputDerivatives\0",
    do_step: fmi2DoStepTYPE = b"fmi2DoStep\0",
    cancel_step: fmi2CancelStepTYPE = b"fmi2CancelStep\0",
    get_status: fmi2GetStatusTYPE = b"fmi2GetStatus\0",
    get_real_status: fmi2GetRealStatusTYPE = b"fmi2GetRealStatus\0",
    get_integer_status: fmi2GetIntegerStatusTYPE = b"fmi2GetIntegerStatus\0",
    get_boolean_status: fmi2GetBooleanStatusTYPE = b"fmi2GetBooleanStatus\0",
    get_string_status: fmi2GetStringStatusTYPE = b"fmi2GetStringStatus\0",
    enter_event_mode: fmi2EnterEventModeTYPE = b"fmi2EnterEventMode\0",
    new_discrete_states: fmi2NewDiscreteStatesTYPE = b"fmi2NewDiscreteStates\0",
    enter_continuous_time_mode: fmi2EnterContinuousTimeModeTYPE = b"fmi2EnterContinuousTimeMode\0",
    completed_integrator_step: fmi2CompletedIntegratorStepTYPE = b"fmi2CompletedIntegratorStep\0",
    set_time: fmi2SetTimeTYPE = b"fmi2SetTime\0",
    set_continuous_states: fmi2SetContinuousStatesTYPE = b"fmi2SetContinuousStates\0",
    get_derivatives: fmi2GetDerivativesTYPE = b"fmi2GetDerivatives\0",
    get_event_indicators: fmi2GetEventIndicatorsTYPE = b"fmi2GetEventIndicators\0",
    get_continuous_states: fmi2GetContinuousStatesTYPE = b"fmi2GetContinuousStates\0",
    get_nominals_of_continuous_states: fmi2GetNominalsOfContinuousStatesTYPE = b"fmi2GetNominalsOfContinuousStates\0",
}

/// A loaded FMU.
pub struct Fmu {
    /// The parsed model description.
    pub md: ModelDescription,
    /// The functions.
    pub api: Api,
    _lib: libloading::Library,
    dir: UnpackDir,
}

impl Fmu {
    /// Unpacks, parses and loads a .fmu.
    pub fn load(fmu: &Path) -> Result<Fmu, ImportError> {
        let dir = unpack(fmu)?;
        let md_path = dir.path.join("modelDescription.xml");
        let xml = std::fs::read_to_string(&md_path).map_err(|e| ImportError::ModelDescription {
            path: fmu.into(),
            message: format!("cannot read it: {e}"),
        })?;
        let md = ModelDescription::from_xml(&xml).map_err(|e| ImportError::ModelDescription {
            path: fmu.into(),
            message: e.to_string(),
        })?;
        let cs = md
            .co_simulation
            .as_ref()
            .ok_or_else(|| ImportError::NotCoSimulation { path: fmu.into() })?;
        let rel = format!(
            "binaries/{PLATFORM_FOLDER}/{}.{LIBRARY_EXTENSION}",
            cs.model_identifier
        );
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
        let api = unsafe { Api::load(&lib, &bin)? };
        Ok(Fmu {
            md,
            api,
            _lib: lib,
            dir,
        })
    }

    /// The folder the FMU was unpacked into.
    pub fn dir(&self) -> &Path {
        &self.dir.path
    }

    /// The value reference of a variable by name.
    pub fn vr(&self, name: &str) -> u32 {
        self.md
            .model_variables
            .iter()
            .find(|v| v.name == name)
            .unwrap_or_else(|| panic!("no variable {name}"))
            .value_reference
    }

    /// The value references of `names`, in order (panics on an unknown name, like [`Fmu::vr`]).
    pub fn vrs<S: AsRef<str>>(&self, names: &[S]) -> Vec<u32> {
        names.iter().map(|n| self.vr(n.as_ref())).collect()
    }

    /// A `file:` URI of the unpacked resources folder.
    pub fn resource_uri(&self) -> String {
        format!("file://{}/resources", self.dir.path.display())
    }

    /// Instantiates a Co-Simulation slave with the FMU's own GUID.
    pub fn instantiate(&self, name: &str) -> Result<Instance<'_>, ImportError> {
        let guid = self.md.guid.clone();
        self.instantiate_with(name, &guid, fmi2CoSimulation, Some(&self.resource_uri()))
    }

    /// Instantiates for Model Exchange with the FMU's own GUID.
    pub fn instantiate_model_exchange(&self, name: &str) -> Result<Instance<'_>, ImportError> {
        let guid = self.md.guid.clone();
        self.instantiate_with(name, &guid, fmi2ModelExchange, Some(&self.resource_uri()))
    }

    /// The number of continuous states (the `<Derivatives>` of ModelStructure).
    pub fn continuous_state_count(&self) -> usize {
        self.md.model_structure.derivatives.len()
    }

    /// Instantiates with explicit arguments (for misuse tests).
    pub fn instantiate_with(
        &self,
        name: &str,
        guid: &str,
        kind: fmi2Type,
        resources: Option<&str>,
    ) -> Result<Instance<'_>, ImportError> {
        let log: Log = Arc::new(Mutex::new(Vec::new()));
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: Some(logger()),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: Arc::as_ptr(&log) as *mut c_void,
        });
        let cname = CString::new(name).expect("no NUL in name");
        let cguid = CString::new(guid).expect("no NUL in guid");
        let cres = resources.map(|r| CString::new(r).expect("no NUL in URI"));
        let c = unsafe {
            (self.api.instantiate)(
                cname.as_ptr(),
                kind,
                cguid.as_ptr(),
                cres.as_ref().map_or(std::ptr::null(), |r| r.as_ptr()),
                &*callbacks,
                fmi2False,
                fmi2False,
            )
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
        Ok(Instance {
            fmu: self,
            c,
            log,
            _callbacks: callbacks,
        })
    }
}

/// An instantiated slave; freed on drop.
pub struct Instance<'a> {
    /// The FMU.
    pub fmu: &'a Fmu,
    /// The component pointer.
    pub c: fmi2Component,
    /// Messages the FMU logged.
    pub log: Log,
    _callbacks: Box<fmi2CallbackFunctions>,
}

// The instance is used from one thread at a time; FMI allows moving it between threads.
unsafe impl Send for Instance<'_> {}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        unsafe { (self.fmu.api.free_instance)(self.c) };
    }
}

/// An fmi2 call that did not return fmi2OK.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{call} returned status {status}")]
pub struct CallError {
    /// The function.
    pub call: &'static str,
    /// The status.
    pub status: fmi2Status,
}

fn check(call: &'static str, status: fmi2Status) -> Result<(), CallError> {
    if status == fmi2OK {
        Ok(())
    } else {
        Err(CallError { call, status })
    }
}

// FMU-state handles are opaque: the FMU, not this wrapper, dereferences them (and ours checks
// them against its own list before it does).
#[allow(clippy::not_unsafe_ptr_arg_deref)]
impl Instance<'_> {
    /// fmi2SetupExperiment.
    pub fn setup_experiment(
        &self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Result<(), CallError> {
        let s = unsafe {
            (self.fmu.api.setup_experiment)(
                self.c,
                tolerance.is_some() as i32,
                tolerance.unwrap_or(0.0),
                start,
                stop.is_some() as i32,
                stop.unwrap_or(0.0),
            )
        };
        check("fmi2SetupExperiment", s)
    }
    /// fmi2EnterInitializationMode.
    pub fn enter_initialization_mode(&self) -> Result<(), CallError> {
        check("fmi2EnterInitializationMode", unsafe {
            (self.fmu.api.enter_initialization_mode)(self.c)
        })
    }
    /// fmi2ExitInitializationMode.
    pub fn exit_initialization_mode(&self) -> Result<(), CallError> {
        check("fmi2ExitInitializationMode", unsafe {
            (self.fmu.api.exit_initialization_mode)(self.c)
        })
    }
    /// fmi2Terminate.
    pub fn terminate(&self) -> Result<(), CallError> {
        check("fmi2Terminate", unsafe { (self.fmu.api.terminate)(self.c) })
    }
    /// fmi2Reset.
    pub fn reset(&self) -> Result<(), CallError> {
        check("fmi2Reset", unsafe { (self.fmu.api.reset)(self.c) })
    }
    /// fmi2SetReal.
    pub fn set_real(&self, vrs: &[u32], values: &[f64]) -> Result<(), CallError> {
        assert_eq!(vrs.len(), values.len());
        check("fmi2SetReal", unsafe {
            (self.fmu.api.set_real)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr())
        })
    }
    /// fmi2GetReal.
    pub fn get_real(&self, vrs: &[u32], values: &mut [f64]) -> Result<(), CallError> {
        assert_eq!(vrs.len(), values.len());
        check("fmi2GetReal", unsafe {
            (self.fmu.api.get_real)(self.c, vrs.as_ptr(), vrs.len(), values.as_mut_ptr())
        })
    }
    /// fmi2GetInteger.
    pub fn get_integer(&self, vrs: &[u32], values: &mut [i32]) -> Result<(), CallError> {
        assert_eq!(vrs.len(), values.len());
        check("fmi2GetInteger", unsafe {
            (self.fmu.api.get_integer)(self.c, vrs.as_ptr(), vrs.len(), values.as_mut_ptr())
        })
    }
    /// fmi2GetBoolean.
    pub fn get_boolean(&self, vrs: &[u32], values: &mut [bool]) -> Result<(), CallError> {
        assert_eq!(vrs.len(), values.len());
        let mut v = vec![fmi2False; vrs.len()];
        check("fmi2GetBoolean", unsafe {
            (self.fmu.api.get_boolean)(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr())
        })?;
        for (b, x) in values.iter_mut().zip(&v) {
            *b = *x != fmi2False;
        }
        Ok(())
    }
    /// fmi2SetInteger.
    pub fn set_integer(&self, vrs: &[u32], values: &[i32]) -> Result<(), CallError> {
        check("fmi2SetInteger", unsafe {
            (self.fmu.api.set_integer)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr())
        })
    }
    /// fmi2SetBoolean.
    pub fn set_boolean(&self, vrs: &[u32], values: &[bool]) -> Result<(), CallError> {
        let v: Vec<i32> = values.iter().map(|&b| b as i32).collect();
        check("fmi2SetBoolean", unsafe {
            (self.fmu.api.set_boolean)(self.c, vrs.as_ptr(), vrs.len(), v.as_ptr())
        })
    }
    /// fmi2DoStep.
    pub fn do_step(&self, t: f64, h: f64) -> Result<(), CallError> {
        check("fmi2DoStep", unsafe {
            (self.fmu.api.do_step)(self.c, t, h, fmi2True)
        })
    }
    /// fmi2DoStep returning the raw status.
    pub fn do_step_status(&self, t: f64, h: f64) -> fmi2Status {
        unsafe { (self.fmu.api.do_step)(self.c, t, h, fmi2True) }
    }
    /// fmi2GetRealStatus(fmi2LastSuccessfulTime).
    pub fn last_successful_time(&self) -> Result<f64, CallError> {
        let mut t = f64::NAN;
        check("fmi2GetRealStatus", unsafe {
            (self.fmu.api.get_real_status)(self.c, fmi2LastSuccessfulTime, &mut t)
        })?;
        Ok(t)
    }
    /// fmi2GetBooleanStatus(fmi2Terminated).
    pub fn terminated(&self) -> Result<bool, CallError> {
        let mut b = fmi2False;
        check("fmi2GetBooleanStatus", unsafe {
            (self.fmu.api.get_boolean_status)(self.c, fmi2Terminated, &mut b)
        })?;
        Ok(b != fmi2False)
    }
    /// fmi2GetFMUstate (a new state).
    pub fn get_state(&self) -> Result<fmi2FMUstate, CallError> {
        let mut s: fmi2FMUstate = std::ptr::null_mut();
        check("fmi2GetFMUstate", unsafe {
            (self.fmu.api.get_fmu_state)(self.c, &mut s)
        })?;
        Ok(s)
    }
    /// fmi2SetFMUstate.
    pub fn set_state(&self, s: fmi2FMUstate) -> Result<(), CallError> {
        check("fmi2SetFMUstate", unsafe {
            (self.fmu.api.set_fmu_state)(self.c, s)
        })
    }
    /// fmi2FreeFMUstate.
    pub fn free_state(&self, mut s: fmi2FMUstate) -> Result<(), CallError> {
        check("fmi2FreeFMUstate", unsafe {
            (self.fmu.api.free_fmu_state)(self.c, &mut s)
        })
    }
    /// fmi2SerializedFMUstateSize + fmi2SerializeFMUstate.
    pub fn serialize(&self, s: fmi2FMUstate) -> Result<Vec<u8>, CallError> {
        let mut n = 0usize;
        check("fmi2SerializedFMUstateSize", unsafe {
            (self.fmu.api.serialized_fmu_state_size)(self.c, s, &mut n)
        })?;
        let mut buf = vec![0u8; n];
        check("fmi2SerializeFMUstate", unsafe {
            (self.fmu.api.serialize_fmu_state)(self.c, s, buf.as_mut_ptr() as *mut fmi2Byte, n)
        })?;
        Ok(buf)
    }
    /// fmi2DeSerializeFMUstate (a new state).
    pub fn deserialize(&self, bytes: &[u8]) -> Result<fmi2FMUstate, CallError> {
        let mut s: fmi2FMUstate = std::ptr::null_mut();
        check("fmi2DeSerializeFMUstate", unsafe {
            (self.fmu.api.de_serialize_fmu_state)(
                self.c,
                bytes.as_ptr() as *const fmi2Byte,
                bytes.len(),
                &mut s,
            )
        })?;
        Ok(s)
    }
    /// fmi2EnterEventMode.
    pub fn enter_event_mode(&self) -> Result<(), CallError> {
        check("fmi2EnterEventMode", unsafe {
            (self.fmu.api.enter_event_mode)(self.c)
        })
    }
    /// fmi2NewDiscreteStates.
    pub fn new_discrete_states(&self) -> Result<fmi2EventInfo, CallError> {
        let mut info = fmi2EventInfo {
            newDiscreteStatesNeeded: fmi2True,
            terminateSimulation: fmi2True,
            nominalsOfContinuousStatesChanged: fmi2True,
            valuesOfContinuousStatesChanged: fmi2True,
            nextEventTimeDefined: fmi2True,
            nextEventTime: f64::NAN,
        };
        check("fmi2NewDiscreteStates", unsafe {
            (self.fmu.api.new_discrete_states)(self.c, &mut info)
        })?;
        Ok(info)
    }
    /// fmi2EnterContinuousTimeMode.
    pub fn enter_continuous_time_mode(&self) -> Result<(), CallError> {
        check("fmi2EnterContinuousTimeMode", unsafe {
            (self.fmu.api.enter_continuous_time_mode)(self.c)
        })
    }
    /// fmi2CompletedIntegratorStep: (enterEventMode, terminateSimulation).
    pub fn completed_integrator_step(&self) -> Result<(bool, bool), CallError> {
        let (mut enter, mut stop) = (fmi2True, fmi2True);
        check("fmi2CompletedIntegratorStep", unsafe {
            (self.fmu.api.completed_integrator_step)(self.c, fmi2True, &mut enter, &mut stop)
        })?;
        Ok((enter != fmi2False, stop != fmi2False))
    }
    /// fmi2SetTime.
    pub fn set_time(&self, t: f64) -> Result<(), CallError> {
        check("fmi2SetTime", unsafe { (self.fmu.api.set_time)(self.c, t) })
    }
    /// fmi2SetContinuousStates.
    pub fn set_continuous_states(&self, x: &[f64]) -> Result<(), CallError> {
        check("fmi2SetContinuousStates", unsafe {
            (self.fmu.api.set_continuous_states)(self.c, x.as_ptr(), x.len())
        })
    }
    /// fmi2GetContinuousStates.
    pub fn get_continuous_states(&self, x: &mut [f64]) -> Result<(), CallError> {
        check("fmi2GetContinuousStates", unsafe {
            (self.fmu.api.get_continuous_states)(self.c, x.as_mut_ptr(), x.len())
        })
    }
    /// fmi2GetDerivatives.
    pub fn get_derivatives(&self, dx: &mut [f64]) -> Result<(), CallError> {
        check("fmi2GetDerivatives", unsafe {
            (self.fmu.api.get_derivatives)(self.c, dx.as_mut_ptr(), dx.len())
        })
    }
    /// fmi2GetEventIndicators.
    pub fn get_event_indicators(&self, z: &mut [f64]) -> Result<(), CallError> {
        check("fmi2GetEventIndicators", unsafe {
            (self.fmu.api.get_event_indicators)(self.c, z.as_mut_ptr(), z.len())
        })
    }
    /// fmi2GetNominalsOfContinuousStates.
    pub fn get_nominals(&self, x: &mut [f64]) -> Result<(), CallError> {
        check("fmi2GetNominalsOfContinuousStates", unsafe {
            (self.fmu.api.get_nominals_of_continuous_states)(self.c, x.as_mut_ptr(), x.len())
        })
    }
    /// fmi2GetDirectionalDerivative.
    pub fn get_directional_derivative(
        &self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Result<(), CallError> {
        assert_eq!(knowns.len(), seed.len());
        assert_eq!(unknowns.len(), out.len());
        check("fmi2GetDirectionalDerivative", unsafe {
            (self.fmu.api.get_directional_derivative)(
                self.c,
                unknowns.as_ptr(),
                unknowns.len(),
                knowns.as_ptr(),
                knowns.len(),
                seed.as_ptr(),
                out.as_mut_ptr(),
            )
        })
    }
    /// The messages logged so far.
    pub fn messages(&self) -> Vec<LogRecord> {
        self.log.lock().map(|l| l.clone()).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entry_names_that_would_leave_the_folder_are_refused() {
        assert_eq!(
            safe_entry_path("binaries/linux64/a.so"),
            Some(PathBuf::from("binaries/linux64/a.so"))
        );
        assert_eq!(
            safe_entry_path("./resources/x"),
            Some(PathBuf::from("resources/x"))
        );
        for bad in ["/etc/passwd", "\\x", "a/../../b", "..", "a\\b", "a\0b"] {
            assert_eq!(safe_entry_path(bad), None, "{bad:?}");
        }
    }
}
