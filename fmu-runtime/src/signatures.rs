//! Compile-time check that every exported fmi2* function has exactly the C signature the FMI 2.0
//! headers declare for it: each export is assigned below to its `fmi2*TYPE` function-pointer alias
//! of the `fmi` crate (the types the importers load it as). `#[no_mangle]` exports by name only,
//! so a wrong parameter type or count would otherwise compile and fail, or corrupt memory, in an
//! importer's process; here it is a type error. The tests at the end check that every export of
//! `ffi.rs` has its line here, and that every FMI 3.0 function is exported by `ffi3.rs` with its
//! `fmi3*TYPE`.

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

// FMI 3.0 (ffi3.rs): every function of fmi3FunctionTypes.h.
const _: fmi::fmi3GetVersionTYPE = crate::ffi3::fmi3GetVersion;
const _: fmi::fmi3SetDebugLoggingTYPE = crate::ffi3::fmi3SetDebugLogging;
const _: fmi::fmi3InstantiateModelExchangeTYPE = crate::ffi3::fmi3InstantiateModelExchange;
const _: fmi::fmi3InstantiateCoSimulationTYPE = crate::ffi3::fmi3InstantiateCoSimulation;
const _: fmi::fmi3InstantiateScheduledExecutionTYPE =
    crate::ffi3::fmi3InstantiateScheduledExecution;
const _: fmi::fmi3FreeInstanceTYPE = crate::ffi3::fmi3FreeInstance;
const _: fmi::fmi3EnterInitializationModeTYPE = crate::ffi3::fmi3EnterInitializationMode;
const _: fmi::fmi3ExitInitializationModeTYPE = crate::ffi3::fmi3ExitInitializationMode;
const _: fmi::fmi3EnterEventModeTYPE = crate::ffi3::fmi3EnterEventMode;
const _: fmi::fmi3TerminateTYPE = crate::ffi3::fmi3Terminate;
const _: fmi::fmi3ResetTYPE = crate::ffi3::fmi3Reset;
const _: fmi::fmi3GetFloat32TYPE = crate::ffi3::fmi3GetFloat32;
const _: fmi::fmi3GetFloat64TYPE = crate::ffi3::fmi3GetFloat64;
const _: fmi::fmi3GetInt8TYPE = crate::ffi3::fmi3GetInt8;
const _: fmi::fmi3GetUInt8TYPE = crate::ffi3::fmi3GetUInt8;
const _: fmi::fmi3GetInt16TYPE = crate::ffi3::fmi3GetInt16;
const _: fmi::fmi3GetUInt16TYPE = crate::ffi3::fmi3GetUInt16;
const _: fmi::fmi3GetInt32TYPE = crate::ffi3::fmi3GetInt32;
const _: fmi::fmi3GetUInt32TYPE = crate::ffi3::fmi3GetUInt32;
const _: fmi::fmi3GetInt64TYPE = crate::ffi3::fmi3GetInt64;
const _: fmi::fmi3GetUInt64TYPE = crate::ffi3::fmi3GetUInt64;
const _: fmi::fmi3GetBooleanTYPE = crate::ffi3::fmi3GetBoolean;
const _: fmi::fmi3GetStringTYPE = crate::ffi3::fmi3GetString;
const _: fmi::fmi3GetBinaryTYPE = crate::ffi3::fmi3GetBinary;
const _: fmi::fmi3GetClockTYPE = crate::ffi3::fmi3GetClock;
const _: fmi::fmi3SetFloat32TYPE = crate::ffi3::fmi3SetFloat32;
const _: fmi::fmi3SetFloat64TYPE = crate::ffi3::fmi3SetFloat64;
const _: fmi::fmi3SetInt8TYPE = crate::ffi3::fmi3SetInt8;
const _: fmi::fmi3SetUInt8TYPE = crate::ffi3::fmi3SetUInt8;
const _: fmi::fmi3SetInt16TYPE = crate::ffi3::fmi3SetInt16;
const _: fmi::fmi3SetUInt16TYPE = crate::ffi3::fmi3SetUInt16;
const _: fmi::fmi3SetInt32TYPE = crate::ffi3::fmi3SetInt32;
const _: fmi::fmi3SetUInt32TYPE = crate::ffi3::fmi3SetUInt32;
const _: fmi::fmi3SetInt64TYPE = crate::ffi3::fmi3SetInt64;
const _: fmi::fmi3SetUInt64TYPE = crate::ffi3::fmi3SetUInt64;
const _: fmi::fmi3SetBooleanTYPE = crate::ffi3::fmi3SetBoolean;
const _: fmi::fmi3SetStringTYPE = crate::ffi3::fmi3SetString;
const _: fmi::fmi3SetBinaryTYPE = crate::ffi3::fmi3SetBinary;
const _: fmi::fmi3SetClockTYPE = crate::ffi3::fmi3SetClock;
const _: fmi::fmi3GetNumberOfVariableDependenciesTYPE =
    crate::ffi3::fmi3GetNumberOfVariableDependencies;
const _: fmi::fmi3GetVariableDependenciesTYPE = crate::ffi3::fmi3GetVariableDependencies;
const _: fmi::fmi3GetFMUStateTYPE = crate::ffi3::fmi3GetFMUState;
const _: fmi::fmi3SetFMUStateTYPE = crate::ffi3::fmi3SetFMUState;
const _: fmi::fmi3FreeFMUStateTYPE = crate::ffi3::fmi3FreeFMUState;
const _: fmi::fmi3SerializedFMUStateSizeTYPE = crate::ffi3::fmi3SerializedFMUStateSize;
const _: fmi::fmi3SerializeFMUStateTYPE = crate::ffi3::fmi3SerializeFMUState;
const _: fmi::fmi3DeserializeFMUStateTYPE = crate::ffi3::fmi3DeserializeFMUState;
const _: fmi::fmi3GetDirectionalDerivativeTYPE = crate::ffi3::fmi3GetDirectionalDerivative;
const _: fmi::fmi3GetAdjointDerivativeTYPE = crate::ffi3::fmi3GetAdjointDerivative;
const _: fmi::fmi3EnterConfigurationModeTYPE = crate::ffi3::fmi3EnterConfigurationMode;
const _: fmi::fmi3ExitConfigurationModeTYPE = crate::ffi3::fmi3ExitConfigurationMode;
const _: fmi::fmi3GetIntervalDecimalTYPE = crate::ffi3::fmi3GetIntervalDecimal;
const _: fmi::fmi3GetIntervalFractionTYPE = crate::ffi3::fmi3GetIntervalFraction;
const _: fmi::fmi3GetShiftDecimalTYPE = crate::ffi3::fmi3GetShiftDecimal;
const _: fmi::fmi3GetShiftFractionTYPE = crate::ffi3::fmi3GetShiftFraction;
const _: fmi::fmi3SetIntervalDecimalTYPE = crate::ffi3::fmi3SetIntervalDecimal;
const _: fmi::fmi3SetIntervalFractionTYPE = crate::ffi3::fmi3SetIntervalFraction;
const _: fmi::fmi3SetShiftDecimalTYPE = crate::ffi3::fmi3SetShiftDecimal;
const _: fmi::fmi3SetShiftFractionTYPE = crate::ffi3::fmi3SetShiftFraction;
const _: fmi::fmi3EvaluateDiscreteStatesTYPE = crate::ffi3::fmi3EvaluateDiscreteStates;
const _: fmi::fmi3UpdateDiscreteStatesTYPE = crate::ffi3::fmi3UpdateDiscreteStates;
const _: fmi::fmi3EnterContinuousTimeModeTYPE = crate::ffi3::fmi3EnterContinuousTimeMode;
const _: fmi::fmi3CompletedIntegratorStepTYPE = crate::ffi3::fmi3CompletedIntegratorStep;
const _: fmi::fmi3SetTimeTYPE = crate::ffi3::fmi3SetTime;
const _: fmi::fmi3SetContinuousStatesTYPE = crate::ffi3::fmi3SetContinuousStates;
const _: fmi::fmi3GetContinuousStateDerivativesTYPE =
    crate::ffi3::fmi3GetContinuousStateDerivatives;
const _: fmi::fmi3GetEventIndicatorsTYPE = crate::ffi3::fmi3GetEventIndicators;
const _: fmi::fmi3GetContinuousStatesTYPE = crate::ffi3::fmi3GetContinuousStates;
const _: fmi::fmi3GetNominalsOfContinuousStatesTYPE =
    crate::ffi3::fmi3GetNominalsOfContinuousStates;
const _: fmi::fmi3GetNumberOfEventIndicatorsTYPE = crate::ffi3::fmi3GetNumberOfEventIndicators;
const _: fmi::fmi3GetNumberOfContinuousStatesTYPE = crate::ffi3::fmi3GetNumberOfContinuousStates;
const _: fmi::fmi3EnterStepModeTYPE = crate::ffi3::fmi3EnterStepMode;
const _: fmi::fmi3GetOutputDerivativesTYPE = crate::ffi3::fmi3GetOutputDerivatives;
const _: fmi::fmi3DoStepTYPE = crate::ffi3::fmi3DoStep;
const _: fmi::fmi3ActivateModelPartitionTYPE = crate::ffi3::fmi3ActivateModelPartition;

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
    fn every_fmi3_function_is_exported_with_its_signature() {
        // Whitespace-normalized, so that rustfmt's line breaks do not matter.
        let checks: String = include_str!("signatures.rs")
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        let types = include_str!("../../fmi/src/fmi3.rs");
        let names: Vec<&str> = types
            .lines()
            .filter_map(|l| l.strip_prefix("pub type fmi3"))
            .filter_map(|l| l.split_once("TYPE"))
            .map(|(n, _)| n)
            .collect();
        // FMI 3.0.1 declares 75 functions.
        assert_eq!(names.len(), 75);
        for n in names {
            let line = format!("const _: fmi::fmi3{n}TYPE = crate::ffi3::fmi3{n};");
            assert!(checks.contains(&line), "signatures.rs lacks `{line}`");
        }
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
