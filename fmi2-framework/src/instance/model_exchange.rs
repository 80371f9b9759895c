//! The Model Exchange side of an instance: the master owns time and the continuous states, the model
//! computes their derivatives from them. This framework's models have no events, so event iteration
//! ends at once.

use super::Instance;
use crate::model::{Failure, Model};
use crate::state::State;
use crate::types::number;

/// What fmi2NewDiscreteStates reports; the models of this framework have no discrete states, so every
/// flag is false.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventInfo {
    pub new_discrete_states_needed: bool,
    pub terminate_simulation: bool,
    pub nominals_of_continuous_states_changed: bool,
    pub values_of_continuous_states_changed: bool,
    pub next_event_time: Option<f64>,
}

impl<M: Model> Instance<M> {
    fn check_state_count(what: &str, n: usize) -> Result<&'static [u32], Failure> {
        let states = M::description().continuous_states();
        if n != states.len() {
            return Err(Failure::error(format!(
                "{what}: {n} values announced, the model has {} continuous states",
                states.len()
            )));
        }
        Ok(states)
    }

    pub fn enter_event_mode(&mut self) -> Result<(), Failure> {
        self.core.state = State::EventMode;
        Ok(())
    }

    pub fn new_discrete_states(&mut self) -> Result<EventInfo, Failure> {
        self.refresh()?;
        Ok(EventInfo::default())
    }

    pub fn enter_continuous_time_mode(&mut self) -> Result<(), Failure> {
        self.core.state = State::ContinuousTimeMode;
        Ok(())
    }

    pub fn set_time(&mut self, time: f64) -> Result<(), Failure> {
        if !time.is_finite() {
            return Err(Failure::error(format!("time {} is not finite", number(time))));
        }
        if time < self.core.start_time {
            return Err(Failure::error(format!(
                "time {} is before the start time {}",
                number(time),
                number(self.core.start_time)
            )));
        }
        // No bound at the stop time: a variable-step solver evaluates the derivatives past its output
        // time and interpolates back (CVode does at the end of a run).
        self.core.time = time;
        self.core.last_successful_time = time;
        self.core.stale = true;
        Ok(())
    }

    /// Checks every value before any is taken, so that a refused call changes nothing.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), Failure> {
        let states = Self::check_state_count("continuous states", x.len())?;
        for (&vr, &value) in states.iter().zip(x) {
            if !value.is_finite() {
                let name = M::description().variables[vr as usize].name;
                return Err(Failure::error(format!("the state '{name}' cannot take the non-finite value {value}")));
            }
        }
        for (&vr, &value) in states.iter().zip(x) {
            self.values.reals[vr as usize] = value;
        }
        self.core.stale = true;
        Ok(())
    }

    pub fn continuous_states(&mut self, out: &mut [f64]) -> Result<(), Failure> {
        let states = Self::check_state_count("continuous states", out.len())?;
        self.refresh()?;
        for (slot, &vr) in out.iter_mut().zip(states) {
            *slot = self.values.reals[vr as usize];
        }
        Ok(())
    }

    pub fn derivatives(&mut self, out: &mut [f64]) -> Result<(), Failure> {
        Self::check_state_count("derivatives", out.len())?;
        self.refresh()?;
        for (slot, d) in out.iter_mut().zip(M::description().derivatives()) {
            *slot = self.values.reals[d.value_reference as usize];
        }
        Ok(())
    }

    /// The states are positions and velocities of order one: a nominal of 1 for each.
    pub fn nominals(&self, out: &mut [f64]) -> Result<(), Failure> {
        Self::check_state_count("nominals", out.len())?;
        out.fill(1.0);
        Ok(())
    }

    pub fn event_indicators(&self, n: usize) -> Result<(), Failure> {
        if n != 0 {
            return Err(Failure::error(format!(
                "{n} event indicators asked for; the model has none (numberOfEventIndicators=\"0\")"
            )));
        }
        Ok(())
    }
}
