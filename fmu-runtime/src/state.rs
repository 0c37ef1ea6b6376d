//! The FMI 2.0 Co-Simulation state machine in one table: which fmi2 function is allowed in which
//! state (FMI 2.0.4, section 4.2.4, "State Machine of Calling Sequence from Master to Slave").

/// States of a Co-Simulation slave. `StepInProgress` and `StepCanceled` never occur: this FMU is
/// synchronous (fmi2DoStep never returns fmi2Pending).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MachineState {
    /// After fmi2Instantiate or fmi2Reset.
    Instantiated,
    /// Between fmi2EnterInitializationMode and fmi2ExitInitializationMode.
    InitializationMode,
    /// Initialized; the last step (if any) completed.
    StepComplete,
    /// The last fmi2DoStep returned fmi2Discard.
    StepFailed,
    /// After fmi2Terminate.
    Terminated,
    /// After an internal failure: only fmi2Reset, fmi2FreeInstance and the getters are allowed.
    Error,
}

impl MachineState {
    const fn bit(self) -> u8 {
        match self {
            MachineState::Instantiated => 1 << 0,
            MachineState::InitializationMode => 1 << 1,
            MachineState::StepComplete => 1 << 2,
            MachineState::StepFailed => 1 << 3,
            MachineState::Terminated => 1 << 4,
            MachineState::Error => 1 << 5,
        }
    }

    /// Name for log messages.
    pub const fn name(self) -> &'static str {
        match self {
            MachineState::Instantiated => "Instantiated",
            MachineState::InitializationMode => "InitializationMode",
            MachineState::StepComplete => "StepComplete",
            MachineState::StepFailed => "StepFailed",
            MachineState::Terminated => "Terminated",
            MachineState::Error => "Error",
        }
    }

    /// Code used in serialized states.
    pub const fn code(self) -> u8 {
        match self {
            MachineState::Instantiated => 0,
            MachineState::InitializationMode => 1,
            MachineState::StepComplete => 2,
            MachineState::StepFailed => 3,
            MachineState::Terminated => 4,
            MachineState::Error => 5,
        }
    }

    /// Inverse of [`MachineState::code`].
    pub const fn from_code(c: u8) -> Option<Self> {
        Some(match c {
            0 => MachineState::Instantiated,
            1 => MachineState::InitializationMode,
            2 => MachineState::StepComplete,
            3 => MachineState::StepFailed,
            4 => MachineState::Terminated,
            5 => MachineState::Error,
            _ => return None,
        })
    }
}

const INST: u8 = MachineState::Instantiated.bit();
const INIT: u8 = MachineState::InitializationMode.bit();
const DONE: u8 = MachineState::StepComplete.bit();
const FAIL: u8 = MachineState::StepFailed.bit();
const TERM: u8 = MachineState::Terminated.bit();
const ERR: u8 = MachineState::Error.bit();

/// Every fmi2 function that takes an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Call {
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetVariable,
    SetVariable,
    GetFmuState,
    SetFmuState,
    FreeFmuState,
    SerializedFmuStateSize,
    SerializeFmuState,
    DeSerializeFmuState,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    ModelExchangeOnly,
}

impl Call {
    /// The states in which the call is allowed.
    const fn mask(self) -> u8 {
        match self {
            Call::SetDebugLogging => INST | INIT | DONE | FAIL | TERM | ERR,
            Call::FreeInstance | Call::Reset => INST | INIT | DONE | FAIL | TERM | ERR,
            Call::SetupExperiment | Call::EnterInitializationMode => INST,
            Call::ExitInitializationMode => INIT,
            Call::Terminate => DONE | FAIL,
            Call::GetVariable | Call::GetDirectionalDerivative => INIT | DONE | FAIL | TERM | ERR,
            Call::SetVariable | Call::SetRealInputDerivatives => INST | INIT | DONE,
            Call::GetFmuState
            | Call::SetFmuState
            | Call::FreeFmuState
            | Call::SerializedFmuStateSize
            | Call::SerializeFmuState
            | Call::DeSerializeFmuState => INST | INIT | DONE | FAIL | TERM | ERR,
            Call::GetRealOutputDerivatives => DONE | FAIL | TERM | ERR,
            Call::DoStep => DONE,
            // Only allowed while an asynchronous step is in progress, which never happens here.
            Call::CancelStep => 0,
            Call::GetStatus => DONE | FAIL | TERM,
            Call::ModelExchangeOnly => 0,
        }
    }

    /// Whether the call is allowed in `state`.
    pub const fn allowed_in(self, state: MachineState) -> bool {
        self.mask() & state.bit() != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_follows_the_standard() {
        use MachineState as S;
        assert!(Call::DoStep.allowed_in(S::StepComplete));
        assert!(!Call::DoStep.allowed_in(S::InitializationMode));
        assert!(!Call::DoStep.allowed_in(S::StepFailed));
        assert!(Call::SetupExperiment.allowed_in(S::Instantiated));
        assert!(!Call::SetupExperiment.allowed_in(S::InitializationMode));
        assert!(!Call::GetVariable.allowed_in(S::Instantiated));
        assert!(Call::GetStatus.allowed_in(S::StepFailed));
        assert!(Call::SetFmuState.allowed_in(S::StepFailed));
        assert!(!Call::CancelStep.allowed_in(S::StepComplete));
        assert!(Call::Reset.allowed_in(S::Error) && Call::FreeInstance.allowed_in(S::Error));
        for c in 0..6 {
            assert_eq!(S::from_code(c).unwrap().code(), c);
        }
        assert!(S::from_code(6).is_none());
    }
}
