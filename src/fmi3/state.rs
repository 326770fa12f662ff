//! The FMI 3.0 state machine as data: which function may be called in which state, for Model
//! Exchange (3.2) and Co-Simulation (4.2), from the common states of 2.3. Conditions on single
//! variables are the instance's. These FMUs have no clocks, no tunable structural parameter
//! (so no Reconfiguration Mode), no intermediate update and no Scheduled Execution.

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    ModelExchange,
    CoSimulation,
}

impl Kind {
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
    ConfigurationMode,
    InitializationMode,
    /// Model Exchange after fmi3ExitInitializationMode, and Co-Simulation with eventModeUsed.
    EventMode,
    /// Model Exchange: integrating.
    ContinuousTimeMode,
    /// Co-Simulation: ready for fmi3DoStep.
    StepMode,
    /// After fmi3Terminate, or a function that returned fmi3Error (2.3: "If any function called
    /// in super state FMU State Settable returns fmi3Error, the FMU enters state Terminated").
    Terminated,
    /// A function returned fmi3Fatal: only fmi3FreeInstance remains.
    Fatal,
}

pub const ALL_STATES: [State; 8] = [
    State::Instantiated,
    State::ConfigurationMode,
    State::InitializationMode,
    State::EventMode,
    State::ContinuousTimeMode,
    State::StepMode,
    State::Terminated,
    State::Fatal,
];

impl State {
    pub fn name(self) -> &'static str {
        match self {
            State::Instantiated => "Instantiated",
            State::ConfigurationMode => "Configuration Mode",
            State::InitializationMode => "Initialization Mode",
            State::EventMode => "Event Mode",
            State::ContinuousTimeMode => "Continuous-Time Mode",
            State::StepMode => "Step Mode",
            State::Terminated => "Terminated",
            State::Fatal => "Fatal",
        }
    }

    pub fn to_tag(self) -> u8 {
        self as u8
    }

    pub fn from_tag(tag: u8) -> Option<State> {
        ALL_STATES.get(tag as usize).copied()
    }

    /// The states an instance of `kind` can be in (`event_mode`: CS with eventModeUsed).
    pub fn reachable(self, kind: Kind, event_mode: bool) -> bool {
        match self {
            State::ContinuousTimeMode => kind == Kind::ModelExchange,
            State::StepMode => kind == Kind::CoSimulation,
            State::EventMode => kind == Kind::ModelExchange || event_mode,
            _ => true,
        }
    }
}

/// The value types of fmi3Get/Set{VariableType}.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VType {
    Float32,
    Float64,
    Int8,
    UInt8,
    Int16,
    UInt16,
    Int32,
    UInt32,
    Int64,
    UInt64,
    Boolean,
    String,
    Binary,
}

pub const ALL_VTYPES: [VType; 13] = [
    VType::Float32,
    VType::Float64,
    VType::Int8,
    VType::UInt8,
    VType::Int16,
    VType::UInt16,
    VType::Int32,
    VType::UInt32,
    VType::Int64,
    VType::UInt64,
    VType::Boolean,
    VType::String,
    VType::Binary,
];

/// The functions of the FMI 3.0 API that take an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Func {
    SetDebugLogging,
    FreeInstance,
    EnterConfigurationMode,
    ExitConfigurationMode,
    EnterInitializationMode,
    ExitInitializationMode,
    EnterEventMode,
    Terminate,
    Reset,
    Get(VType),
    Set(VType),
    GetNumberOfVariableDependencies,
    GetVariableDependencies,
    GetFMUState,
    SetFMUState,
    FreeFMUState,
    SerializedFMUStateSize,
    SerializeFMUState,
    DeserializeFMUState,
    GetDirectionalDerivative,
    GetAdjointDerivative,
    GetClock,
    SetClock,
    GetIntervalDecimal,
    GetIntervalFraction,
    GetShiftDecimal,
    GetShiftFraction,
    SetIntervalDecimal,
    SetIntervalFraction,
    SetShiftDecimal,
    SetShiftFraction,
    EvaluateDiscreteStates,
    UpdateDiscreteStates,
    // Model Exchange only.
    EnterContinuousTimeMode,
    CompletedIntegratorStep,
    SetTime,
    SetContinuousStates,
    GetContinuousStateDerivatives,
    GetEventIndicators,
    GetContinuousStates,
    GetNominalsOfContinuousStates,
    GetNumberOfEventIndicators,
    GetNumberOfContinuousStates,
    // Co-Simulation only.
    EnterStepMode,
    GetOutputDerivatives,
    DoStep,
    // Scheduled Execution only.
    ActivateModelPartition,
}

impl Func {
    #[inline]
    pub fn name(self) -> &'static str {
        use Func::*;
        match self {
            SetDebugLogging => "fmi3SetDebugLogging",
            FreeInstance => "fmi3FreeInstance",
            EnterConfigurationMode => "fmi3EnterConfigurationMode",
            ExitConfigurationMode => "fmi3ExitConfigurationMode",
            EnterInitializationMode => "fmi3EnterInitializationMode",
            ExitInitializationMode => "fmi3ExitInitializationMode",
            EnterEventMode => "fmi3EnterEventMode",
            Terminate => "fmi3Terminate",
            Reset => "fmi3Reset",
            Get(t) => GET_NAMES[t as usize],
            Set(t) => SET_NAMES[t as usize],
            GetNumberOfVariableDependencies => "fmi3GetNumberOfVariableDependencies",
            GetVariableDependencies => "fmi3GetVariableDependencies",
            GetFMUState => "fmi3GetFMUState",
            SetFMUState => "fmi3SetFMUState",
            FreeFMUState => "fmi3FreeFMUState",
            SerializedFMUStateSize => "fmi3SerializedFMUStateSize",
            SerializeFMUState => "fmi3SerializeFMUState",
            DeserializeFMUState => "fmi3DeserializeFMUState",
            GetDirectionalDerivative => "fmi3GetDirectionalDerivative",
            GetAdjointDerivative => "fmi3GetAdjointDerivative",
            GetClock => "fmi3GetClock",
            SetClock => "fmi3SetClock",
            GetIntervalDecimal => "fmi3GetIntervalDecimal",
            GetIntervalFraction => "fmi3GetIntervalFraction",
            GetShiftDecimal => "fmi3GetShiftDecimal",
            GetShiftFraction => "fmi3GetShiftFraction",
            SetIntervalDecimal => "fmi3SetIntervalDecimal",
            SetIntervalFraction => "fmi3SetIntervalFraction",
            SetShiftDecimal => "fmi3SetShiftDecimal",
            SetShiftFraction => "fmi3SetShiftFraction",
            EvaluateDiscreteStates => "fmi3EvaluateDiscreteStates",
            UpdateDiscreteStates => "fmi3UpdateDiscreteStates",
            EnterContinuousTimeMode => "fmi3EnterContinuousTimeMode",
            CompletedIntegratorStep => "fmi3CompletedIntegratorStep",
            SetTime => "fmi3SetTime",
            SetContinuousStates => "fmi3SetContinuousStates",
            GetContinuousStateDerivatives => "fmi3GetContinuousStateDerivatives",
            GetEventIndicators => "fmi3GetEventIndicators",
            GetContinuousStates => "fmi3GetContinuousStates",
            GetNominalsOfContinuousStates => "fmi3GetNominalsOfContinuousStates",
            GetNumberOfEventIndicators => "fmi3GetNumberOfEventIndicators",
            GetNumberOfContinuousStates => "fmi3GetNumberOfContinuousStates",
            EnterStepMode => "fmi3EnterStepMode",
            GetOutputDerivatives => "fmi3GetOutputDerivatives",
            DoStep => "fmi3DoStep",
            ActivateModelPartition => "fmi3ActivateModelPartition",
        }
    }

    /// The interface a function belongs to; `None` for the common ones.
    pub fn only_for(self) -> Option<Kind> {
        use Func::*;
        match self {
            EnterContinuousTimeMode
            | CompletedIntegratorStep
            | SetTime
            | SetContinuousStates
            | GetContinuousStateDerivatives
            | GetEventIndicators
            | GetContinuousStates
            | GetNominalsOfContinuousStates
            | GetNumberOfEventIndicators
            | GetNumberOfContinuousStates => Some(Kind::ModelExchange),
            EnterStepMode | GetOutputDerivatives | DoStep => Some(Kind::CoSimulation),
            _ => None,
        }
    }

    /// Functions these FMUs do not provide in any state, and the capability that says so.
    pub fn not_provided(self) -> Option<&'static str> {
        use Func::*;
        match self {
            GetClock | SetClock | GetIntervalDecimal | GetIntervalFraction | GetShiftDecimal
            | GetShiftFraction | SetIntervalDecimal | SetIntervalFraction | SetShiftDecimal
            | SetShiftFraction => Some("the modelDescription declares no Clock"),
            EvaluateDiscreteStates => Some("providesEvaluateDiscreteStates is false"),
            ActivateModelPartition => {
                Some("the modelDescription has no ScheduledExecution element")
            }
            _ => None,
        }
    }

    /// `allowed_in`, with the calls of every communication step (the gets, the sets and
    /// fmi3DoStep in Step Mode) answered by one comparison before the tables are consulted: the
    /// same answers (tests below).
    #[inline]
    pub fn allowed(self, kind: Kind, event_mode: bool, s: State) -> bool {
        if s == State::StepMode
            && kind == Kind::CoSimulation
            && matches!(self, Func::Get(_) | Func::Set(_) | Func::DoStep)
        {
            return true;
        }
        self.allowed_in(kind, event_mode, s)
    }

    /// The state tables of 2.3 (common states), 3.2 and 4.2. `event_mode`: a Co-Simulation
    /// instance made with eventModeUsed.
    pub fn allowed_in(self, kind: Kind, event_mode: bool, s: State) -> bool {
        use Func::*;
        use State::*;
        if self.only_for().is_some_and(|k| k != kind) || self.not_provided().is_some() {
            return false;
        }
        if !s.reachable(kind, event_mode) {
            return false;
        }
        match self {
            FreeInstance => true,
            SetDebugLogging | Reset => s != Fatal,
            // Configuration Mode only from Instantiated: the FMUs have no tunable structural
            // parameter, so Reconfiguration Mode must not be entered (2.3).
            EnterConfigurationMode => s == Instantiated,
            ExitConfigurationMode => s == ConfigurationMode,
            EnterInitializationMode => s == Instantiated,
            ExitInitializationMode => s == InitializationMode,
            EnterEventMode => match kind {
                Kind::ModelExchange => s == ContinuousTimeMode,
                Kind::CoSimulation => event_mode && s == StepMode,
            },
            Terminate => matches!(s, EventMode | ContinuousTimeMode | StepMode),
            Get(_) => s != Fatal,
            Set(_) => matches!(
                s,
                Instantiated
                    | ConfigurationMode
                    | InitializationMode
                    | EventMode
                    | ContinuousTimeMode
                    | StepMode
            ),
            // The dimensions of the arrays are settled outside Configuration Mode only.
            GetNumberOfVariableDependencies | GetVariableDependencies => {
                !matches!(s, ConfigurationMode | Fatal)
            }
            GetFMUState
            | SetFMUState
            | FreeFMUState
            | SerializedFMUStateSize
            | SerializeFMUState
            | DeserializeFMUState => s != Fatal,
            GetDirectionalDerivative | GetAdjointDerivative => matches!(
                s,
                InitializationMode | EventMode | ContinuousTimeMode | StepMode | Terminated
            ),
            UpdateDiscreteStates => s == EventMode,
            EnterContinuousTimeMode => s == EventMode,
            CompletedIntegratorStep | SetContinuousStates => s == ContinuousTimeMode,
            SetTime => matches!(s, EventMode | ContinuousTimeMode),
            GetContinuousStateDerivatives
            | GetEventIndicators
            | GetContinuousStates
            | GetNominalsOfContinuousStates => matches!(
                s,
                InitializationMode | EventMode | ContinuousTimeMode | Terminated
            ),
            GetNumberOfEventIndicators | GetNumberOfContinuousStates => {
                !matches!(s, ConfigurationMode | Fatal)
            }
            EnterStepMode => s == EventMode,
            GetOutputDerivatives => matches!(s, StepMode | Terminated),
            DoStep => s == StepMode,
            GetClock
            | SetClock
            | GetIntervalDecimal
            | GetIntervalFraction
            | GetShiftDecimal
            | GetShiftFraction
            | SetIntervalDecimal
            | SetIntervalFraction
            | SetShiftDecimal
            | SetShiftFraction
            | EvaluateDiscreteStates
            | ActivateModelPartition => false,
        }
    }

    /// The states the table allows `self` in, for a message.
    pub fn allowed_states(self, kind: Kind, event_mode: bool) -> String {
        let names: Vec<&str> = ALL_STATES
            .iter()
            .filter(|&&s| self.allowed_in(kind, event_mode, s))
            .map(|s| s.name())
            .collect();
        match names.is_empty() {
            true => "no state".into(),
            false => names.join(", "),
        }
    }
}

const GET_NAMES: [&str; 13] = [
    "fmi3GetFloat32",
    "fmi3GetFloat64",
    "fmi3GetInt8",
    "fmi3GetUInt8",
    "fmi3GetInt16",
    "fmi3GetUInt16",
    "fmi3GetInt32",
    "fmi3GetUInt32",
    "fmi3GetInt64",
    "fmi3GetUInt64",
    "fmi3GetBoolean",
    "fmi3GetString",
    "fmi3GetBinary",
];

const SET_NAMES: [&str; 13] = [
    "fmi3SetFloat32",
    "fmi3SetFloat64",
    "fmi3SetInt8",
    "fmi3SetUInt8",
    "fmi3SetInt16",
    "fmi3SetUInt16",
    "fmi3SetInt32",
    "fmi3SetUInt32",
    "fmi3SetInt64",
    "fmi3SetUInt64",
    "fmi3SetBoolean",
    "fmi3SetString",
    "fmi3SetBinary",
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_step_calls_short_cut_gives_the_tables_answers() {
        let funcs = ALL_VTYPES
            .iter()
            .flat_map(|&t| [Func::Get(t), Func::Set(t)])
            .chain([Func::DoStep, Func::EnterStepMode, Func::Terminate]);
        for f in funcs {
            for kind in [Kind::ModelExchange, Kind::CoSimulation] {
                for event_mode in [false, true] {
                    for s in ALL_STATES {
                        assert_eq!(
                            f.allowed(kind, event_mode, s),
                            f.allowed_in(kind, event_mode, s),
                            "{f:?} {kind:?} event_mode {event_mode} {s:?}"
                        );
                    }
                }
            }
        }
    }
}
