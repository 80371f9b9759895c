//! The co-simulation state machine of FMI 2.0.4 (section 4.2.4).

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
    Fatal,
}

impl State {
    pub const fn bit(self) -> u8 {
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
        ]
        .into_iter()
        .find(|s| *s as u8 == code)
    }
}

/// A set of states, as the standard's table lists them for each function.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct States(u8);

impl States {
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

use State::*;

pub const SET_DEBUG_LOGGING: States =
    States::of(&[Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error]);
pub const SETUP_EXPERIMENT: States = States::of(&[Instantiated]);
pub const ENTER_INITIALIZATION: States = States::of(&[Instantiated]);
pub const EXIT_INITIALIZATION: States = States::of(&[InitializationMode]);
pub const TERMINATE: States = States::of(&[StepComplete, StepFailed]);
pub const RESET: States =
    States::of(&[Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error]);
pub const GET_VALUES: States = States::of(&[InitializationMode, StepComplete, StepFailed, Terminated, Error]);
pub const SET_VALUES: States = States::of(&[Instantiated, InitializationMode, StepComplete]);
pub const FMU_STATE: States =
    States::of(&[Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error]);
pub const DIRECTIONAL_DERIVATIVE: States =
    States::of(&[InitializationMode, StepComplete, StepFailed, Terminated, Error]);
pub const INPUT_DERIVATIVES: States = States::of(&[Instantiated, InitializationMode, StepComplete]);
pub const OUTPUT_DERIVATIVES: States = States::of(&[StepComplete, StepFailed, Terminated, Error]);
pub const DO_STEP: States = States::of(&[StepComplete]);
/// Only an asynchronous step can be cancelled, and this framework runs none.
pub const CANCEL_STEP: States = States::of(&[]);
pub const GET_STATUS: States = States::of(&[StepComplete, StepFailed, Terminated]);
