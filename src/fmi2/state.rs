//! The FMI 2.0 state machines as data: which function may be called in which state, for
//! Model Exchange (section 3.2.3) and Co-Simulation (section 4.2.4). Conditions on individual
//! variables (the tables' numbered cells) are checked by the instance.

/// Which of the two interfaces an instance was created for (fmi2Instantiate's fmuType).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    ModelExchange,
    CoSimulation,
}

impl Kind {
    pub fn from_fmi(fmu_type: i32) -> Option<Kind> {
        match fmu_type {
            0 => Some(Kind::ModelExchange),
            1 => Some(Kind::CoSimulation),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Kind::ModelExchange => "Model Exchange",
            Kind::CoSimulation => "Co-Simulation",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    Instantiated,
    InitializationMode,
    /// Model Exchange: after fmi2ExitInitializationMode and fmi2EnterEventMode.
    EventMode,
    /// Model Exchange: integrating.
    ContinuousTimeMode,
    /// Co-Simulation: ready for fmi2DoStep.
    StepComplete,
    /// Co-Simulation: fmi2DoStep returned fmi2Discard.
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
            State::EventMode => "EventMode",
            State::ContinuousTimeMode => "ContinuousTimeMode",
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

    /// The states an instance of `kind` can be in.
    pub fn of(kind: Kind) -> &'static [State] {
        match kind {
            Kind::ModelExchange => &ME_STATES,
            Kind::CoSimulation => &CS_STATES,
        }
    }
}

pub const ALL_STATES: [State; 9] = [
    State::Instantiated,
    State::InitializationMode,
    State::EventMode,
    State::ContinuousTimeMode,
    State::StepComplete,
    State::StepFailed,
    State::Terminated,
    State::Error,
    State::Fatal,
];

const ME_STATES: [State; 7] = [
    State::Instantiated,
    State::InitializationMode,
    State::EventMode,
    State::ContinuousTimeMode,
    State::Terminated,
    State::Error,
    State::Fatal,
];

const CS_STATES: [State; 7] = [
    State::Instantiated,
    State::InitializationMode,
    State::StepComplete,
    State::StepFailed,
    State::Terminated,
    State::Error,
    State::Fatal,
];

/// The functions of the FMI 2.0 API that take an instance.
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
    // Model Exchange only.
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
    // Co-Simulation only.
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

/// Every function, in declaration order (`ALL_FUNCS[f as usize] == f`).
pub const ALL_FUNCS: [Func; 41] = [
    Func::SetDebugLogging,
    Func::FreeInstance,
    Func::SetupExperiment,
    Func::EnterInitializationMode,
    Func::ExitInitializationMode,
    Func::Terminate,
    Func::Reset,
    Func::GetReal,
    Func::GetInteger,
    Func::GetBoolean,
    Func::GetString,
    Func::SetReal,
    Func::SetInteger,
    Func::SetBoolean,
    Func::SetString,
    Func::GetFMUstate,
    Func::SetFMUstate,
    Func::FreeFMUstate,
    Func::SerializedFMUstateSize,
    Func::SerializeFMUstate,
    Func::DeSerializeFMUstate,
    Func::GetDirectionalDerivative,
    Func::EnterEventMode,
    Func::NewDiscreteStates,
    Func::EnterContinuousTimeMode,
    Func::CompletedIntegratorStep,
    Func::SetTime,
    Func::SetContinuousStates,
    Func::GetEventIndicators,
    Func::GetContinuousStates,
    Func::GetDerivatives,
    Func::GetNominalsOfContinuousStates,
    Func::SetRealInputDerivatives,
    Func::GetRealOutputDerivatives,
    Func::DoStep,
    Func::CancelStep,
    Func::GetStatus,
    Func::GetRealStatus,
    Func::GetIntegerStatus,
    Func::GetBooleanStatus,
    Func::GetStringStatus,
];

/// `Func::rule` for every function, interface and state: bit `s` of `ALLOWED[f][kind]` says
/// whether f may be called in state s, so the check every call starts with is one load.
const ALLOWED: [[u16; 2]; ALL_FUNCS.len()] = {
    let mut table = [[0u16; 2]; ALL_FUNCS.len()];
    let mut f = 0;
    while f < ALL_FUNCS.len() {
        let mut s = 0;
        while s < ALL_STATES.len() {
            let bit = 1u16 << ALL_STATES[s] as u16;
            if ALL_FUNCS[f].rule(Kind::ModelExchange, ALL_STATES[s]) {
                table[f][Kind::ModelExchange as usize] |= bit;
            }
            if ALL_FUNCS[f].rule(Kind::CoSimulation, ALL_STATES[s]) {
                table[f][Kind::CoSimulation as usize] |= bit;
            }
            s += 1;
        }
        f += 1;
    }
    table
};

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
            EnterEventMode => "fmi2EnterEventMode",
            NewDiscreteStates => "fmi2NewDiscreteStates",
            EnterContinuousTimeMode => "fmi2EnterContinuousTimeMode",
            CompletedIntegratorStep => "fmi2CompletedIntegratorStep",
            SetTime => "fmi2SetTime",
            SetContinuousStates => "fmi2SetContinuousStates",
            GetEventIndicators => "fmi2GetEventIndicators",
            GetContinuousStates => "fmi2GetContinuousStates",
            GetDerivatives => "fmi2GetDerivatives",
            GetNominalsOfContinuousStates => "fmi2GetNominalsOfContinuousStates",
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

    /// The interface a function belongs to; `None` for the common ones.
    pub const fn only_for(self) -> Option<Kind> {
        use Func::*;
        match self {
            EnterEventMode
            | NewDiscreteStates
            | EnterContinuousTimeMode
            | CompletedIntegratorStep
            | SetTime
            | SetContinuousStates
            | GetEventIndicators
            | GetContinuousStates
            | GetDerivatives
            | GetNominalsOfContinuousStates => Some(Kind::ModelExchange),
            SetRealInputDerivatives
            | GetRealOutputDerivatives
            | DoStep
            | CancelStep
            | GetStatus
            | GetRealStatus
            | GetIntegerStatus
            | GetBooleanStatus
            | GetStringStatus => Some(Kind::CoSimulation),
            _ => None,
        }
    }

    /// The tables of sections 3.2.3 (Model Exchange) and 4.2.4 (Co-Simulation). Co-Simulation's
    /// stepInProgress and stepCanceled never occur (fmi2DoStep is synchronous), so their
    /// columns are absent. fmi2FreeInstance is also accepted in Fatal, so that an importer can
    /// release the memory. Variable-level conditions (the numbered cells) are the instance's.
    pub fn allowed_in(self, kind: Kind, s: State) -> bool {
        ALLOWED[self as usize][kind as usize] & (1 << s as u16) != 0
    }

    /// The tables themselves, evaluated once into `ALLOWED` at compile time.
    const fn rule(self, kind: Kind, s: State) -> bool {
        use Func::*;
        use State::*;
        let of_kind = match self.only_for() {
            Some(k) => k as u8 == kind as u8,
            None => true,
        };
        let in_kind = match kind {
            Kind::ModelExchange => !matches!(s, StepComplete | StepFailed),
            Kind::CoSimulation => !matches!(s, EventMode | ContinuousTimeMode),
        };
        if !of_kind || !in_kind {
            return false;
        }
        match self {
            SetDebugLogging => !matches!(s, Fatal),
            FreeInstance => true,
            SetupExperiment | EnterInitializationMode => matches!(s, Instantiated),
            ExitInitializationMode => matches!(s, InitializationMode),
            Terminate => matches!(
                s,
                EventMode | ContinuousTimeMode | StepComplete | StepFailed
            ),
            Reset => !matches!(s, Fatal),
            GetReal | GetInteger | GetBoolean | GetString | GetDirectionalDerivative => {
                !matches!(s, Instantiated | Fatal)
            }
            // Which variables may be set in which state is checked per variable.
            SetReal => !matches!(s, StepFailed | Terminated | Error | Fatal),
            SetInteger | SetBoolean | SetString => {
                matches!(
                    s,
                    Instantiated | InitializationMode | EventMode | StepComplete
                )
            }
            GetFMUstate
            | SetFMUstate
            | FreeFMUstate
            | SerializedFMUstateSize
            | SerializeFMUstate
            | DeSerializeFMUstate => !matches!(s, Fatal),
            EnterEventMode => matches!(s, EventMode | ContinuousTimeMode),
            NewDiscreteStates | EnterContinuousTimeMode => matches!(s, EventMode),
            CompletedIntegratorStep | SetContinuousStates => matches!(s, ContinuousTimeMode),
            // Cell 8 (fmi2SetTime in Event Mode) is for pure discrete-time FMUs: not these.
            SetTime => matches!(s, ContinuousTimeMode),
            GetEventIndicators | GetContinuousStates | GetDerivatives => {
                !matches!(s, Instantiated | Fatal)
            }
            GetNominalsOfContinuousStates => !matches!(s, Fatal),
            SetRealInputDerivatives => {
                matches!(s, Instantiated | InitializationMode | StepComplete)
            }
            GetRealOutputDerivatives => matches!(s, StepComplete | StepFailed | Terminated | Error),
            DoStep => matches!(s, StepComplete),
            CancelStep => false,
            GetStatus | GetRealStatus | GetIntegerStatus | GetBooleanStatus | GetStringStatus => {
                matches!(s, StepComplete | StepFailed | Terminated)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_function_is_listed_in_order_and_the_table_is_the_rule() {
        assert_eq!(ALL_FUNCS.len(), Func::GetStringStatus as usize + 1);
        for (i, &f) in ALL_FUNCS.iter().enumerate() {
            assert_eq!(f as usize, i, "{}", f.name());
            for kind in [Kind::ModelExchange, Kind::CoSimulation] {
                for &s in &ALL_STATES {
                    assert_eq!(f.allowed_in(kind, s), f.rule(kind, s), "{} {s:?}", f.name());
                    // Outside the interface's functions and states nothing is allowed.
                    if f.only_for().is_some_and(|k| k != kind) || !State::of(kind).contains(&s) {
                        assert!(!f.allowed_in(kind, s), "{} {s:?}", f.name());
                    }
                }
            }
        }
    }
}
