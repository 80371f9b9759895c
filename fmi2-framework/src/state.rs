//! The state machines of FMI 2.0.4: co-simulation (section 4.2.4) and Model Exchange (section 3.2.3).
//! Both share the states before and after simulation; a function restricted to one interface is also
//! checked against the instance's interface (see `ffi`).

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
    Fatal,
    /// Model Exchange: discrete states may change; after initialization and at events.
    EventMode,
    /// Model Exchange: the master integrates the continuous states.
    ContinuousTimeMode,
}

/// The interface an instance was instantiated for (`fmuType`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interface {
    ModelExchange,
    CoSimulation,
}

impl Interface {
    pub fn name(self) -> &'static str {
        match self {
            Interface::ModelExchange => "Model Exchange",
            Interface::CoSimulation => "co-simulation",
        }
    }
}

/// The C face an instance was made through: its functions, names and status type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Face {
    Fmi2,
    Fmi3,
}

impl State {
    /// The state's name in the standard of `face` (FMI 3 calls co-simulation's StepComplete Step Mode).
    pub fn name_in(self, face: Face) -> &'static str {
        match (face, self) {
            (Face::Fmi3, State::StepComplete) => "StepMode",
            (Face::Fmi3, State::StepFailed) => "StepMode (after fmi3Discard)",
            _ => self.name(),
        }
    }

    pub const fn bit(self) -> u16 {
        1 << self as u8
    }

    pub fn name(self) -> &'static str {
        match self {
            State::Instantiated => "Instantiated",
            State::InitializationMode => "InitializationMode",
            State::StepComplete => "StepComplete",
            State::StepFailed => "StepFailed",
            State::Terminated => "Terminated",
            State::Error => "Error",
            State::Fatal => "Fatal",
            State::EventMode => "EventMode",
            State::ContinuousTimeMode => "ContinuousTimeMode",
        }
    }

    pub fn from_code(code: u8) -> Option<State> {
        [
            State::Instantiated,
            State::InitializationMode,
            State::StepComplete,
            State::StepFailed,
            State::Terminated,
            State::Error,
            State::Fatal,
            State::EventMode,
            State::ContinuousTimeMode,
        ]
        .into_iter()
        .find(|s| *s as u8 == code)
    }
}

/// A set of states, as the standard's table lists them for each function.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct States(u16);

use State::*;

impl States {
    /// Every state but Fatal: the interface's own set is checked after the interface.
    pub const ALL: States = States::of(&[
        Instantiated,
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
        EventMode,
        ContinuousTimeMode,
    ]);

    pub const fn of(states: &[State]) -> States {
        let mut bits = 0;
        let mut i = 0;
        while i < states.len() {
            bits |= states[i].bit();
            i += 1;
        }
        States(bits)
    }

    pub fn contains(self, s: State) -> bool {
        self.0 & s.bit() != 0
    }
}

pub const SET_DEBUG_LOGGING: States = States::of(&[
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
    EventMode,
    ContinuousTimeMode,
]);
pub const SETUP_EXPERIMENT: States = States::of(&[Instantiated]);
pub const ENTER_INITIALIZATION: States = States::of(&[Instantiated]);
pub const EXIT_INITIALIZATION: States = States::of(&[InitializationMode]);
pub const TERMINATE: States = States::of(&[StepComplete, StepFailed, EventMode, ContinuousTimeMode]);
pub const RESET: States = SET_DEBUG_LOGGING;
pub const GET_VALUES: States =
    States::of(&[InitializationMode, StepComplete, StepFailed, Terminated, Error, EventMode, ContinuousTimeMode]);
pub const SET_VALUES: States =
    States::of(&[Instantiated, InitializationMode, StepComplete, EventMode, ContinuousTimeMode]);
pub const FMU_STATE: States = SET_DEBUG_LOGGING;
pub const DIRECTIONAL_DERIVATIVE: States = GET_VALUES;

// Co-simulation only.
pub const INPUT_DERIVATIVES: States = States::of(&[Instantiated, InitializationMode, StepComplete]);
pub const OUTPUT_DERIVATIVES: States = States::of(&[StepComplete, StepFailed, Terminated, Error]);
pub const DO_STEP: States = States::of(&[StepComplete]);
/// Only an asynchronous step can be cancelled, and this framework runs none.
pub const CANCEL_STEP: States = States::of(&[]);
pub const GET_STATUS: States = States::of(&[StepComplete, StepFailed, Terminated]);

// Model Exchange only.
pub const ENTER_EVENT_MODE: States = States::of(&[EventMode, ContinuousTimeMode]);
pub const NEW_DISCRETE_STATES: States = States::of(&[EventMode]);
pub const ENTER_CONTINUOUS_TIME_MODE: States = States::of(&[EventMode]);
pub const COMPLETED_INTEGRATOR_STEP: States = States::of(&[ContinuousTimeMode]);
pub const SET_TIME: States = States::of(&[EventMode, ContinuousTimeMode]);
pub const SET_CONTINUOUS_STATES: States = States::of(&[ContinuousTimeMode]);
pub const GET_CONTINUOUS_STATES: States =
    States::of(&[InitializationMode, EventMode, ContinuousTimeMode, Terminated, Error]);
pub const GET_EVENT_INDICATORS: States = GET_CONTINUOUS_STATES;
pub const GET_DERIVATIVES: States = States::of(&[EventMode, ContinuousTimeMode, Terminated, Error]);
pub const GET_NOMINALS: States = States::of(&[Instantiated, EventMode, ContinuousTimeMode, Terminated, Error]);

// FMI 3.0 (section 4.2 of its standard): the sets that differ from FMI 2's.

/// Model Exchange leaves Continuous-Time Mode for an event; co-simulation with eventModeUsed leaves Step
/// Mode (checked against the instance's flag).
pub const FMI3_ENTER_EVENT_MODE: States = States::of(&[EventMode, ContinuousTimeMode, StepComplete]);
pub const FMI3_UPDATE_DISCRETE_STATES: States = States::of(&[EventMode]);
pub const FMI3_ENTER_STEP_MODE: States = States::of(&[EventMode]);
/// fmi3EnterInitializationMode also sets up the experiment, as fmi2SetupExperiment did.
pub const FMI3_ENTER_INITIALIZATION: States = States::of(&[Instantiated]);
