//! The FMI 2.0 co-simulation state machine (section 4.2.4) as data: which function may be
//! called in which state. Conditions on individual variables (the table's numbered cells) are
//! checked by `access`.

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    Instantiated,
    InitializationMode,
    StepComplete,
    /// fmi2DoStep returned fmi2Discard.
    StepFailed,
    Terminated,
    /// A function returned fmi2Error: only the calls of the table's "error" column remain.
    Error,
    /// A function returned fmi2Fatal: only fmi2FreeInstance remains.
    Fatal,
}

impl State {
    pub fn name(self) -> &'static str {
        match self {
            State::Instantiated => "Instantiated",
            State::InitializationMode => "InitializationMode",
            State::StepComplete => "StepComplete",
            State::StepFailed => "StepFailed",
            State::Terminated => "Terminated",
            State::Error => "Error",
            State::Fatal => "Fatal",
        }
    }

    pub fn to_tag(self) -> u8 {
        self as u8
    }

    pub fn from_tag(tag: u8) -> Option<State> {
        ALL_STATES.get(tag as usize).copied()
    }
}

pub const ALL_STATES: [State; 7] = [
    State::Instantiated,
    State::InitializationMode,
    State::StepComplete,
    State::StepFailed,
    State::Terminated,
    State::Error,
    State::Fatal,
];

/// The functions of the FMI 2.0 common and co-simulation API that take an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Func {
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFMUstate,
    SetFMUstate,
    FreeFMUstate,
    SerializedFMUstateSize,
    SerializeFMUstate,
    DeSerializeFMUstate,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
}

impl Func {
    pub fn name(self) -> &'static str {
        use Func::*;
        match self {
            SetDebugLogging => "fmi2SetDebugLogging",
            FreeInstance => "fmi2FreeInstance",
            SetupExperiment => "fmi2SetupExperiment",
            EnterInitializationMode => "fmi2EnterInitializationMode",
            ExitInitializationMode => "fmi2ExitInitializationMode",
            Terminate => "fmi2Terminate",
            Reset => "fmi2Reset",
            GetReal => "fmi2GetReal",
            GetInteger => "fmi2GetInteger",
            GetBoolean => "fmi2GetBoolean",
            GetString => "fmi2GetString",
            SetReal => "fmi2SetReal",
            SetInteger => "fmi2SetInteger",
            SetBoolean => "fmi2SetBoolean",
            SetString => "fmi2SetString",
            GetFMUstate => "fmi2GetFMUstate",
            SetFMUstate => "fmi2SetFMUstate",
            FreeFMUstate => "fmi2FreeFMUstate",
            SerializedFMUstateSize => "fmi2SerializedFMUstateSize",
            SerializeFMUstate => "fmi2SerializeFMUstate",
            DeSerializeFMUstate => "fmi2DeSerializeFMUstate",
            GetDirectionalDerivative => "fmi2GetDirectionalDerivative",
            SetRealInputDerivatives => "fmi2SetRealInputDerivatives",
            GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives",
            DoStep => "fmi2DoStep",
            CancelStep => "fmi2CancelStep",
            GetStatus => "fmi2GetStatus",
            GetRealStatus => "fmi2GetRealStatus",
            GetIntegerStatus => "fmi2GetIntegerStatus",
            GetBooleanStatus => "fmi2GetBooleanStatus",
            GetStringStatus => "fmi2GetStringStatus",
        }
    }

    /// The table of section 4.2.4. The states stepInProgress and stepCanceled never occur
    /// (fmi2DoStep is synchronous), so their columns are absent. fmi2FreeInstance is also
    /// accepted in Fatal, so that an importer can release the memory.
    pub fn allowed_in(self, s: State) -> bool {
        use Func::*;
        use State::*;
        match self {
            SetDebugLogging => s != Fatal,
            FreeInstance => true,
            SetupExperiment | EnterInitializationMode => s == Instantiated,
            ExitInitializationMode => s == InitializationMode,
            Terminate => matches!(s, StepComplete | StepFailed),
            Reset => s != Fatal,
            GetReal | GetInteger | GetBoolean | GetString | GetDirectionalDerivative => {
                matches!(
                    s,
                    InitializationMode | StepComplete | StepFailed | Terminated | Error
                )
            }
            SetReal | SetInteger | SetBoolean | SetString | SetRealInputDerivatives => {
                matches!(s, Instantiated | InitializationMode | StepComplete)
            }
            GetFMUstate
            | SetFMUstate
            | FreeFMUstate
            | SerializedFMUstateSize
            | SerializeFMUstate
            | DeSerializeFMUstate => s != Fatal,
            GetRealOutputDerivatives => matches!(s, StepComplete | StepFailed | Terminated | Error),
            DoStep => s == StepComplete,
            CancelStep => false,
            GetStatus | GetRealStatus | GetIntegerStatus | GetBooleanStatus | GetStringStatus => {
                matches!(s, StepComplete | StepFailed | Terminated)
            }
        }
    }
}
