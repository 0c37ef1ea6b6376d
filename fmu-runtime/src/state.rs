//! The FMI 2.0 state machines in one table: which fmi2 function is allowed in which state, for
//! Co-Simulation (FMI 2.0.4, section 4.2.4, "State Machine of Calling Sequence from Master to
//! Slave") and for Model Exchange (section 3.2.3, "State Machine of Calling Sequence").
//!
//! The two interfaces share the states Instantiated, InitializationMode, Terminated and Error;
//! StepComplete and StepFailed belong to Co-Simulation, EventMode and ContinuousTimeMode to Model
//! Exchange. A function of one interface is refused by an instance of the other ([`Call::of`]).

/// The interface an instance was instantiated for (fmi2Instantiate's fmuType).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interface {
    /// fmi2ModelExchange: the importer integrates.
    ModelExchange,
    /// fmi2CoSimulation: the FMU integrates between communication points.
    CoSimulation,
}

impl Interface {
    /// The name in log messages.
    pub const fn name(self) -> &'static str {
        match self {
            Interface::ModelExchange => "Model Exchange",
            Interface::CoSimulation => "Co-Simulation",
        }
    }
}

/// The version of the standard an instance was instantiated through (fmi2Instantiate or
/// fmi3Instantiate*). One library serves both; the state machines differ in a few calls
/// ([`Call::allowed`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    /// FMI 2.0.
    V2,
    /// FMI 3.0.
    V3,
}

/// States of an instance. `StepInProgress` and `StepCanceled` never occur: this FMU is
/// synchronous (fmi2DoStep never returns fmi2Pending).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MachineState {
    /// After fmi2Instantiate or fmi2Reset.
    Instantiated,
    /// Between fmi2EnterInitializationMode and fmi2ExitInitializationMode.
    InitializationMode,
    /// Co-Simulation: initialized; the last step (if any) completed.
    StepComplete,
    /// Co-Simulation: the last fmi2DoStep returned fmi2Discard.
    StepFailed,
    /// Model Exchange: after fmi2ExitInitializationMode or fmi2EnterEventMode.
    EventMode,
    /// Model Exchange: after fmi2EnterContinuousTimeMode; the importer integrates.
    ContinuousTimeMode,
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
            MachineState::EventMode => 1 << 6,
            MachineState::ContinuousTimeMode => 1 << 7,
        }
    }

    /// Name for log messages.
    pub const fn name(self) -> &'static str {
        match self {
            MachineState::Instantiated => "Instantiated",
            MachineState::InitializationMode => "InitializationMode",
            MachineState::StepComplete => "StepComplete",
            MachineState::StepFailed => "StepFailed",
            MachineState::EventMode => "EventMode",
            MachineState::ContinuousTimeMode => "ContinuousTimeMode",
            MachineState::Terminated => "Terminated",
            MachineState::Error => "Error",
        }
    }

    /// Name for log messages in the words of `version`: FMI 3.0 calls StepComplete Step Mode (and
    /// has no StepFailed: after a discarded step an FMI 3.0 instance stays in Step Mode).
    pub const fn name_in(self, version: FmiVersion) -> &'static str {
        match (version, self) {
            (FmiVersion::V3, MachineState::StepComplete) => "StepMode",
            _ => self.name(),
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
            MachineState::EventMode => 6,
            MachineState::ContinuousTimeMode => 7,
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
            6 => MachineState::EventMode,
            7 => MachineState::ContinuousTimeMode,
            _ => return None,
        })
    }

    /// Whether an instance of `interface` can be in this state.
    pub const fn belongs_to(self, interface: Interface) -> bool {
        match self {
            MachineState::StepComplete | MachineState::StepFailed => {
                matches!(interface, Interface::CoSimulation)
            }
            MachineState::EventMode | MachineState::ContinuousTimeMode => {
                matches!(interface, Interface::ModelExchange)
            }
            _ => true,
        }
    }
}

const INST: u8 = MachineState::Instantiated.bit();
const INIT: u8 = MachineState::InitializationMode.bit();
const DONE: u8 = MachineState::StepComplete.bit();
const FAIL: u8 = MachineState::StepFailed.bit();
const TERM: u8 = MachineState::Terminated.bit();
const ERR: u8 = MachineState::Error.bit();
const EVT: u8 = MachineState::EventMode.bit();
const CONT: u8 = MachineState::ContinuousTimeMode.bit();
const ANY: u8 = INST | INIT | DONE | FAIL | EVT | CONT | TERM | ERR;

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
    // Co-Simulation
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    // Model Exchange
    EnterEventMode,
    NewDiscreteStates,
    EnterContinuousTimeMode,
    CompletedIntegratorStep,
    SetTime,
    SetContinuousStates,
    GetEventIndicators,
    GetContinuousStates,
    GetDerivatives,
    GetNominalsOfContinuousStates,
    // FMI 3.0 only
    GetVariableDependencies,
    /// fmi3GetNumberOfContinuousStates and fmi3GetNumberOfEventIndicators (Model Exchange).
    GetNumberOfStates,
    /// An FMI 3.0 function of a feature these FMUs do not provide (clocks, configuration mode,
    /// Scheduled Execution): refused in every state with its own reason, not the state's.
    NotProvided,
}

impl Call {
    /// The states in which the call is allowed.
    const fn mask(self) -> u8 {
        match self {
            Call::SetDebugLogging | Call::FreeInstance | Call::Reset => ANY,
            Call::SetupExperiment | Call::EnterInitializationMode => INST,
            Call::ExitInitializationMode => INIT,
            Call::Terminate => DONE | FAIL | EVT | CONT,
            Call::GetVariable | Call::GetDirectionalDerivative => {
                INIT | DONE | FAIL | EVT | CONT | TERM | ERR
            }
            // Parameters and start values before the end of initialization, inputs after it
            // (the value rules are in instance/values.rs).
            Call::SetVariable => INST | INIT | DONE | EVT | CONT,
            Call::GetFmuState
            | Call::SetFmuState
            | Call::FreeFmuState
            | Call::SerializedFmuStateSize
            | Call::SerializeFmuState
            | Call::DeSerializeFmuState => ANY,
            Call::SetRealInputDerivatives => INST | INIT | DONE,
            Call::GetRealOutputDerivatives => DONE | FAIL | TERM | ERR,
            Call::DoStep => DONE,
            // Only allowed while an asynchronous step is in progress, which never happens here.
            Call::CancelStep => 0,
            Call::GetStatus => DONE | FAIL | TERM,
            Call::EnterEventMode => EVT | CONT,
            Call::NewDiscreteStates | Call::EnterContinuousTimeMode => EVT,
            Call::CompletedIntegratorStep | Call::SetContinuousStates => CONT,
            Call::SetTime => EVT | CONT,
            Call::GetEventIndicators | Call::GetContinuousStates => INIT | EVT | CONT | TERM | ERR,
            Call::GetDerivatives => EVT | CONT | TERM | ERR,
            Call::GetNominalsOfContinuousStates => INST | EVT | CONT | TERM | ERR,
            Call::GetVariableDependencies | Call::GetNumberOfStates | Call::NotProvided => 0,
        }
    }

    /// The states in which an FMI 3.0 call is allowed (FMI 3.0.1, section 3.2 for Model
    /// Exchange and 4.2 for Co-Simulation), where they differ from FMI 2.0's: values can be read
    /// right after instantiation, the Model Exchange getters work in Initialization Mode but the
    /// nominals not before it, fmi3EnterEventMode is entered from Continuous-Time Mode only, and
    /// there are no input derivatives and no status queries.
    const fn mask3(self) -> u8 {
        match self {
            Call::GetVariable => ANY,
            Call::SetVariable => INST | INIT | DONE | EVT | CONT,
            Call::EnterEventMode => CONT,
            Call::GetDerivatives
            | Call::GetEventIndicators
            | Call::GetContinuousStates
            | Call::GetNominalsOfContinuousStates => INIT | EVT | CONT | TERM | ERR,
            Call::GetVariableDependencies | Call::GetNumberOfStates | Call::NotProvided => ANY,
            Call::SetRealInputDerivatives | Call::GetStatus | Call::SetupExperiment => 0,
            _ => self.mask(),
        }
    }

    /// Whether the call is allowed in `state` under the state machine of `version`.
    pub const fn allowed(self, version: FmiVersion, state: MachineState) -> bool {
        let mask = match version {
            FmiVersion::V2 => self.mask(),
            FmiVersion::V3 => self.mask3(),
        };
        mask & state.bit() != 0
    }

    /// The interface the function belongs to; None for the functions both have.
    pub const fn of(self) -> Option<Interface> {
        match self {
            Call::SetRealInputDerivatives
            | Call::GetRealOutputDerivatives
            | Call::DoStep
            | Call::CancelStep
            | Call::GetStatus => Some(Interface::CoSimulation),
            Call::EnterEventMode
            | Call::NewDiscreteStates
            | Call::EnterContinuousTimeMode
            | Call::CompletedIntegratorStep
            | Call::SetTime
            | Call::SetContinuousStates
            | Call::GetEventIndicators
            | Call::GetContinuousStates
            | Call::GetDerivatives
            | Call::GetNominalsOfContinuousStates
            | Call::GetNumberOfStates => Some(Interface::ModelExchange),
            _ => None,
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
    }

    #[test]
    fn fmi3_differs_from_fmi2_where_the_standard_does() {
        use FmiVersion::{V2, V3};
        use MachineState as S;
        // Values are readable right after instantiation in FMI 3.0 only.
        assert!(Call::GetVariable.allowed(V3, S::Instantiated));
        assert!(!Call::GetVariable.allowed(V2, S::Instantiated));
        // The Model Exchange getters work in Initialization Mode; the nominals not before it.
        assert!(Call::GetDerivatives.allowed(V3, S::InitializationMode));
        assert!(!Call::GetDerivatives.allowed(V2, S::InitializationMode));
        assert!(!Call::GetNominalsOfContinuousStates.allowed(V3, S::Instantiated));
        assert!(Call::GetNominalsOfContinuousStates.allowed(V2, S::Instantiated));
        // No input derivatives, status queries or fmi3SetupExperiment in FMI 3.0.
        for c in [
            Call::SetRealInputDerivatives,
            Call::GetStatus,
            Call::SetupExperiment,
        ] {
            assert!(!c.allowed(V3, S::StepComplete) && !c.allowed(V3, S::Instantiated));
        }
        // The rest is FMI 2.0's table.
        assert!(
            Call::DoStep.allowed(V3, S::StepComplete) && !Call::DoStep.allowed(V3, S::StepFailed)
        );
        assert!(Call::Terminate.allowed(V3, S::StepFailed));
        assert_eq!(S::StepComplete.name_in(V3), "StepMode");
        assert_eq!(S::StepFailed.name_in(V2), "StepFailed");
        // fmi3EnterEventMode only from Continuous-Time Mode; no sets after termination.
        assert!(!Call::EnterEventMode.allowed(V3, S::EventMode));
        assert!(Call::EnterEventMode.allowed(V2, S::EventMode));
        assert!(!Call::SetVariable.allowed(V3, S::Terminated));
        assert_eq!(Call::GetNumberOfStates.of(), Some(Interface::ModelExchange));
    }

    #[test]
    fn model_exchange_table_follows_the_standard() {
        use MachineState as S;
        // Section 3.2.3: the event loop and the continuous-time loop.
        assert!(Call::NewDiscreteStates.allowed_in(S::EventMode));
        assert!(!Call::NewDiscreteStates.allowed_in(S::ContinuousTimeMode));
        assert!(Call::EnterContinuousTimeMode.allowed_in(S::EventMode));
        assert!(Call::EnterEventMode.allowed_in(S::ContinuousTimeMode));
        assert!(Call::EnterEventMode.allowed_in(S::EventMode));
        assert!(Call::SetContinuousStates.allowed_in(S::ContinuousTimeMode));
        assert!(!Call::SetContinuousStates.allowed_in(S::EventMode));
        assert!(Call::CompletedIntegratorStep.allowed_in(S::ContinuousTimeMode));
        assert!(!Call::CompletedIntegratorStep.allowed_in(S::EventMode));
        assert!(
            Call::SetTime.allowed_in(S::EventMode)
                && Call::SetTime.allowed_in(S::ContinuousTimeMode)
        );
        assert!(!Call::SetTime.allowed_in(S::Instantiated));
        assert!(Call::GetNominalsOfContinuousStates.allowed_in(S::Instantiated));
        assert!(!Call::GetDerivatives.allowed_in(S::InitializationMode));
        assert!(Call::GetContinuousStates.allowed_in(S::InitializationMode));
        assert!(
            Call::Terminate.allowed_in(S::EventMode)
                && Call::Terminate.allowed_in(S::ContinuousTimeMode)
        );
        assert!(!Call::DoStep.allowed_in(S::ContinuousTimeMode));
        // Each interface's functions belong to it, and each interface's states too.
        assert_eq!(Call::DoStep.of(), Some(Interface::CoSimulation));
        assert_eq!(Call::GetDerivatives.of(), Some(Interface::ModelExchange));
        assert_eq!(Call::GetVariable.of(), None);
        assert!(!S::EventMode.belongs_to(Interface::CoSimulation));
        assert!(!S::StepComplete.belongs_to(Interface::ModelExchange));
        assert!(S::Terminated.belongs_to(Interface::ModelExchange));
        for c in 0..8 {
            assert_eq!(S::from_code(c).unwrap().code(), c);
        }
        assert!(S::from_code(8).is_none());
    }
}
