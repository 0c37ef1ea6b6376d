//! Compile-time check that every exported fmi2* function has exactly the C signature the FMI 2.0
//! headers declare for it: each export is assigned below to its `fmi2*TYPE` function-pointer alias
//! of the `fmi` crate (the types the importers load it as). `#[no_mangle]` exports by name only,
//! so a wrong parameter type or count would otherwise compile and fail, or corrupt memory, in an
//! importer's process; here it is a type error. The test at the end checks that every export of
//! `ffi.rs` has its line here.

#![allow(non_snake_case)]

use crate::ffi::*;

const _: fmi::fmi2GetTypesPlatformTYPE = fmi2GetTypesPlatform;
const _: fmi::fmi2GetVersionTYPE = fmi2GetVersion;
const _: fmi::fmi2SetDebugLoggingTYPE = fmi2SetDebugLogging;
const _: fmi::fmi2InstantiateTYPE = fmi2Instantiate;
const _: fmi::fmi2FreeInstanceTYPE = fmi2FreeInstance;
const _: fmi::fmi2SetupExperimentTYPE = fmi2SetupExperiment;
const _: fmi::fmi2EnterInitializationModeTYPE = fmi2EnterInitializationMode;
const _: fmi::fmi2ExitInitializationModeTYPE = fmi2ExitInitializationMode;
const _: fmi::fmi2TerminateTYPE = fmi2Terminate;
const _: fmi::fmi2ResetTYPE = fmi2Reset;
const _: fmi::fmi2GetRealTYPE = fmi2GetReal;
const _: fmi::fmi2GetIntegerTYPE = fmi2GetInteger;
const _: fmi::fmi2GetBooleanTYPE = fmi2GetBoolean;
const _: fmi::fmi2GetStringTYPE = fmi2GetString;
const _: fmi::fmi2SetRealTYPE = fmi2SetReal;
const _: fmi::fmi2SetIntegerTYPE = fmi2SetInteger;
const _: fmi::fmi2SetBooleanTYPE = fmi2SetBoolean;
const _: fmi::fmi2SetStringTYPE = fmi2SetString;
const _: fmi::fmi2GetFMUstateTYPE = fmi2GetFMUstate;
const _: fmi::fmi2SetFMUstateTYPE = fmi2SetFMUstate;
const _: fmi::fmi2FreeFMUstateTYPE = fmi2FreeFMUstate;
const _: fmi::fmi2SerializedFMUstateSizeTYPE = fmi2SerializedFMUstateSize;
const _: fmi::fmi2SerializeFMUstateTYPE = fmi2SerializeFMUstate;
const _: fmi::fmi2DeSerializeFMUstateTYPE = fmi2DeSerializeFMUstate;
const _: fmi::fmi2GetDirectionalDerivativeTYPE = fmi2GetDirectionalDerivative;
const _: fmi::fmi2EnterEventModeTYPE = fmi2EnterEventMode;
const _: fmi::fmi2NewDiscreteStatesTYPE = fmi2NewDiscreteStates;
const _: fmi::fmi2EnterContinuousTimeModeTYPE = fmi2EnterContinuousTimeMode;
const _: fmi::fmi2CompletedIntegratorStepTYPE = fmi2CompletedIntegratorStep;
const _: fmi::fmi2SetTimeTYPE = fmi2SetTime;
const _: fmi::fmi2SetContinuousStatesTYPE = fmi2SetContinuousStates;
const _: fmi::fmi2GetDerivativesTYPE = fmi2GetDerivatives;
const _: fmi::fmi2GetEventIndicatorsTYPE = fmi2GetEventIndicators;
const _: fmi::fmi2GetContinuousStatesTYPE = fmi2GetContinuousStates;
const _: fmi::fmi2GetNominalsOfContinuousStatesTYPE = fmi2GetNominalsOfContinuousStates;
const _: fmi::fmi2SetRealInputDerivativesTYPE = fmi2SetRealInputDerivatives;
const _: fmi::fmi2GetRealOutputDerivativesTYPE = fmi2GetRealOutputDerivatives;
const _: fmi::fmi2DoStepTYPE = fmi2DoStep;
const _: fmi::fmi2CancelStepTYPE = fmi2CancelStep;
const _: fmi::fmi2GetStatusTYPE = fmi2GetStatus;
const _: fmi::fmi2GetRealStatusTYPE = fmi2GetRealStatus;
const _: fmi::fmi2GetIntegerStatusTYPE = fmi2GetIntegerStatus;
const _: fmi::fmi2GetBooleanStatusTYPE = fmi2GetBooleanStatus;
const _: fmi::fmi2GetStringStatusTYPE = fmi2GetStringStatus;

#[cfg(test)]
mod tests {
    /// The names of the `extern "C" fn fmi2*` functions `ffi.rs` defines.
    fn exported() -> Vec<String> {
        let src = include_str!("ffi.rs");
        src.lines()
            .filter_map(|line| line.split_once("extern \"C\" fn fmi2"))
            .map(|(_, rest)| format!("fmi2{}", rest.split('(').next().unwrap()))
            .collect()
    }

    #[test]
    fn every_export_has_its_signature_check() {
        let checks = include_str!("signatures.rs");
        let names = exported();
        // 44 functions: the whole fmi2 API of FMI 2.0 Co-Simulation and Model Exchange.
        assert_eq!(names.len(), 44, "{names:?}");
        for n in &names {
            let line = format!("const _: fmi::{n}TYPE = {n};");
            assert!(checks.contains(&line), "signatures.rs lacks `{line}`");
        }
    }
}
