//! The Model Exchange rules of FMI 2.0.4 (section 3.2.3) for an FMU that also carries that interface,
//! through the C ABI: the state machine, the separation of the two interfaces, argument checks, FMU
//! state, and the Jacobian against finite differences of the derivatives.

use crate::{Subject, Until, initialize_until};
use fmi2_host::Slave;
use fmi2_types::*;

const OK: fmi2Status = fmi2Status::OK;
const ERROR: fmi2Status = fmi2Status::Error;

/// The states of a Model Exchange instance a master can bring it to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeReached {
    Instantiated,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    Terminated,
    Error,
}

pub const ME_STATES: [MeReached; 6] = [
    MeReached::Instantiated,
    MeReached::InitializationMode,
    MeReached::EventMode,
    MeReached::ContinuousTimeMode,
    MeReached::Terminated,
    MeReached::Error,
];

impl Subject {
    pub fn me_slave(&self) -> Slave {
        Slave::instantiate_as(&self.binary, FMI2_MODEL_EXCHANGE, "model-exchange", &self.guid, None, true)
            .expect("Model Exchange instantiation with the right GUID")
    }

    pub fn state_count(&self) -> usize {
        self.description.continuous_states().len()
    }

    /// A fresh Model Exchange instance brought into the given state by allowed calls only.
    pub fn me_slave_in(&self, state: MeReached) -> Slave {
        let s = self.me_slave();
        let until = match state {
            MeReached::Instantiated => Until::Instantiated,
            MeReached::InitializationMode => Until::InitializationMode,
            _ => Until::Initialized,
        };
        initialize_until(&s, None, until);
        if until != Until::Initialized {
            return s;
        }
        let mut info = fmi2EventInfo::default();
        assert_eq!(s.new_discrete_states(&mut info), OK);
        assert_eq!(info.newDiscreteStatesNeeded, FMI2_FALSE, "no discrete states to iterate");
        match state {
            MeReached::ContinuousTimeMode => assert_eq!(s.enter_continuous_time_mode(), OK),
            MeReached::Terminated => assert_eq!(s.terminate(), OK),
            MeReached::Error => assert_eq!(s.enter_initialization_mode(), ERROR),
            _ => {}
        }
        s
    }
}

/// Where the standard's table (section 3.2.3) allows each probed call in Model Exchange.
fn allowed(call: &str) -> &'static [MeReached] {
    use MeReached::*;
    match call {
        "fmi2SetupExperiment" | "fmi2EnterInitializationMode" => &[Instantiated],
        "fmi2ExitInitializationMode" => &[InitializationMode],
        "fmi2Terminate" | "fmi2EnterEventMode" | "fmi2SetTime" => &[EventMode, ContinuousTimeMode],
        "fmi2Reset" | "fmi2SetDebugLogging" | "fmi2GetFMUstate" => {
            &[Instantiated, InitializationMode, EventMode, ContinuousTimeMode, Terminated, Error]
        }
        "fmi2GetReal" | "fmi2GetDirectionalDerivative" | "fmi2GetContinuousStates" | "fmi2GetEventIndicators" => {
            &[InitializationMode, EventMode, ContinuousTimeMode, Terminated, Error]
        }
        "fmi2SetReal(input)" => &[Instantiated, InitializationMode, EventMode, ContinuousTimeMode],
        "fmi2NewDiscreteStates" | "fmi2EnterContinuousTimeMode" => &[EventMode],
        "fmi2CompletedIntegratorStep" | "fmi2SetContinuousStates" => &[ContinuousTimeMode],
        "fmi2GetDerivatives" => &[EventMode, ContinuousTimeMode, Terminated, Error],
        "fmi2GetNominalsOfContinuousStates" => &[Instantiated, EventMode, ContinuousTimeMode, Terminated, Error],
        // Co-simulation functions exist in no Model Exchange state.
        "fmi2DoStep"
        | "fmi2GetStatus"
        | "fmi2GetRealStatus"
        | "fmi2SetRealInputDerivatives"
        | "fmi2GetRealOutputDerivatives" => &[],
        other => panic!("no table entry for {other}"),
    }
}

const CO_SIMULATION_ONLY: [&str; 5] =
    ["fmi2DoStep", "fmi2GetStatus", "fmi2GetRealStatus", "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives"];
const MODEL_EXCHANGE_ONLY: [&str; 10] = [
    "fmi2EnterEventMode",
    "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep",
    "fmi2SetTime",
    "fmi2SetContinuousStates",
    "fmi2GetDerivatives",
    "fmi2GetEventIndicators",
    "fmi2GetContinuousStates",
    "fmi2GetNominalsOfContinuousStates",
];

fn probe(subject: &Subject, s: &Slave, call: &str) -> fmi2Status {
    let n = subject.state_count();
    let c = s.component;
    unsafe {
        match call {
            "fmi2SetupExperiment" => s.setup_experiment(0.0, None),
            "fmi2EnterInitializationMode" => s.enter_initialization_mode(),
            "fmi2ExitInitializationMode" => s.exit_initialization_mode(),
            "fmi2Terminate" => s.terminate(),
            "fmi2Reset" => s.reset(),
            "fmi2SetDebugLogging" => (s.f().set_debug_logging)(c, FMI2_TRUE, 0, std::ptr::null()),
            "fmi2GetFMUstate" => {
                let mut state: fmi2FMUstate = std::ptr::null_mut();
                let status = s.get_fmu_state(&mut state);
                if !state.is_null() {
                    assert_eq!(s.free_fmu_state(&mut state), OK);
                }
                status
            }
            "fmi2GetReal" => s.get_real(&[subject.output], &mut [0.0]),
            "fmi2SetReal(input)" => s.set_real(&[subject.input.0], &[subject.input.1]),
            "fmi2GetDirectionalDerivative" => {
                s.directional_derivative(&[subject.output], &[subject.input.0], &[1.0], &mut [0.0])
            }
            "fmi2EnterEventMode" => s.enter_event_mode(),
            "fmi2NewDiscreteStates" => s.new_discrete_states(&mut fmi2EventInfo::default()),
            "fmi2EnterContinuousTimeMode" => s.enter_continuous_time_mode(),
            "fmi2CompletedIntegratorStep" => s.completed_integrator_step().err().unwrap_or(OK),
            "fmi2SetTime" => s.set_time(0.5),
            "fmi2SetContinuousStates" => s.set_continuous_states(&vec![0.25; n]),
            "fmi2GetContinuousStates" => s.continuous_states(&mut vec![0.0; n]),
            "fmi2GetDerivatives" => s.derivatives(&mut vec![0.0; n]),
            "fmi2GetEventIndicators" => (s.me().get_event_indicators)(c, std::ptr::null_mut(), 0),
            "fmi2GetNominalsOfContinuousStates" => {
                (s.me().get_nominals_of_continuous_states)(c, vec![0.0; n].as_mut_ptr(), n)
            }
            "fmi2DoStep" => s.do_step(0.0, subject.step),
            "fmi2GetStatus" => {
                let mut value = OK;
                (s.f().get_status)(c, FMI2_DO_STEP_STATUS, &mut value)
            }
            "fmi2GetRealStatus" => {
                let mut t = 0.0;
                (s.f().get_real_status)(c, FMI2_LAST_SUCCESSFUL_TIME, &mut t)
            }
            "fmi2SetRealInputDerivatives" => s.set_input_derivatives(&[subject.input.0], &[1], &[1.0]),
            "fmi2GetRealOutputDerivatives" => s.output_derivatives(&[subject.output], &[1], &mut [0.0]),
            other => panic!("no probe for {other}"),
        }
    }
}

/// Every probed call in every reachable Model Exchange state: allowed ones succeed, the others return
/// fmi2Error naming the function and leave the instance in Error; co-simulation functions are refused in
/// every state with the interface named.
pub fn state_machine(subject: &Subject) {
    let calls = [
        "fmi2SetupExperiment",
        "fmi2EnterInitializationMode",
        "fmi2ExitInitializationMode",
        "fmi2Terminate",
        "fmi2Reset",
        "fmi2SetDebugLogging",
        "fmi2GetFMUstate",
        "fmi2GetReal",
        "fmi2SetReal(input)",
        "fmi2GetDirectionalDerivative",
        "fmi2EnterEventMode",
        "fmi2NewDiscreteStates",
        "fmi2EnterContinuousTimeMode",
        "fmi2CompletedIntegratorStep",
        "fmi2SetTime",
        "fmi2SetContinuousStates",
        "fmi2GetContinuousStates",
        "fmi2GetDerivatives",
        "fmi2GetEventIndicators",
        "fmi2GetNominalsOfContinuousStates",
        "fmi2DoStep",
        "fmi2GetStatus",
        "fmi2GetRealStatus",
        "fmi2SetRealInputDerivatives",
        "fmi2GetRealOutputDerivatives",
    ];
    for state in ME_STATES {
        for call in calls {
            let s = subject.me_slave_in(state);
            s.clear_messages();
            let status = probe(subject, &s, call);
            let message = s.last_message();
            if allowed(call).contains(&state) {
                assert_eq!(status, OK, "{call} in {state:?} must be allowed: {message}");
                continue;
            }
            assert_eq!(status, ERROR, "{call} in {state:?} must be refused");
            let function = call.split('(').next().unwrap();
            assert!(message.contains(function), "'{message}' names {function}");
            if CO_SIMULATION_ONLY.contains(&call) && state != MeReached::Error {
                assert!(message.contains("co-simulation function") || message.contains("not allowed"), "'{message}'");
            }
            // After fmi2Error the instance is in Error: integrating is refused, reading and resetting work.
            assert_eq!(s.set_continuous_states(&vec![0.0; subject.state_count()]), ERROR);
            assert_eq!(s.get_real(&[subject.output], &mut [0.0]), OK, "reading in Error");
            assert_eq!(s.reset(), OK, "fmi2Reset leaves Error");
        }
    }
}

/// A co-simulation instance refuses every Model Exchange function, and an FMU state of one interface is
/// refused by an instance of the other.
pub fn interfaces_stay_apart(subject: &Subject) {
    for call in MODEL_EXCHANGE_ONLY {
        let s = subject.slave_in(crate::Reached::StepComplete);
        assert_eq!(probe(subject, &s, call), ERROR, "{call} on a co-simulation instance");
        assert!(s.last_message().contains("Model Exchange function"), "{call}: '{}'", s.last_message());
    }
    let cs = subject.slave_in(crate::Reached::StepComplete);
    let me = subject.me_slave_in(MeReached::ContinuousTimeMode);
    for (from, into, interface) in [(&cs, &me, "co-simulation"), (&me, &cs, "Model Exchange")] {
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(from.get_fmu_state(&mut state), OK);
        let bytes = from.serialize(state).expect("serializable");
        assert_eq!(from.free_fmu_state(&mut state), OK);
        let mut restored: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(into.deserialize(&bytes, &mut restored), OK, "{}", into.last_message());
        assert_eq!(into.set_fmu_state(restored), ERROR, "a {interface} state");
        assert!(
            into.last_message().contains(&format!("taken from a {interface} instance")),
            "'{}'",
            into.last_message()
        );
        assert_eq!(into.free_fmu_state(&mut restored), OK);
        assert_eq!(into.reset(), OK);
    }
}

/// Wrong counts, NULL arrays and non-finite values get fmi2Error with the reason, and nothing is taken.
pub fn bad_arguments(subject: &Subject) {
    let n = subject.state_count();
    let fresh = || subject.me_slave_in(MeReached::ContinuousTimeMode);
    let states_of = |s: &Slave| {
        let mut x = vec![0.0; n];
        assert_eq!(s.continuous_states(&mut x), OK);
        x
    };

    for values in [vec![0.0; n + 1], vec![0.0; n - 1]] {
        let s = fresh();
        assert_eq!(s.set_continuous_states(&values), ERROR);
        assert!(s.last_message().contains(&format!("the model has {n} continuous states")), "'{}'", s.last_message());
    }
    let s = fresh();
    let before = states_of(&s);
    let mut bad = before.clone();
    bad[n - 1] = f64::NAN;
    assert_eq!(s.set_continuous_states(&bad), ERROR);
    assert!(s.last_message().contains("non-finite"), "'{}'", s.last_message());
    assert_eq!(states_of(&s), before, "a refused vector is not taken, not even in part");

    let s = fresh();
    assert_eq!(unsafe { (s.me().set_continuous_states)(s.component, std::ptr::null(), n) }, ERROR);
    assert!(s.last_message().contains("NULL"), "'{}'", s.last_message());
    let s = fresh();
    assert_eq!(unsafe { (s.me().get_derivatives)(s.component, std::ptr::null_mut(), n) }, ERROR);
    assert!(s.last_message().contains("NULL"), "'{}'", s.last_message());
    let s = fresh();
    assert_eq!(s.derivatives(&mut vec![0.0; n + 1]), ERROR);
    let s = fresh();
    assert_eq!(unsafe { (s.me().get_event_indicators)(s.component, [0.0].as_mut_ptr(), 1) }, ERROR);
    assert!(s.last_message().contains("numberOfEventIndicators"), "'{}'", s.last_message());
    let s = fresh();
    assert_eq!(
        unsafe {
            (s.me().completed_integrator_step)(s.component, FMI2_TRUE, std::ptr::null_mut(), std::ptr::null_mut())
        },
        ERROR
    );
    let s = subject.me_slave_in(MeReached::EventMode);
    assert_eq!(unsafe { (s.me().new_discrete_states)(s.component, std::ptr::null_mut()) }, ERROR);
    assert!(s.last_message().contains("NULL"), "'{}'", s.last_message());
    for t in [f64::NAN, f64::INFINITY, -1.0] {
        let s = fresh();
        assert_eq!(s.set_time(t), ERROR, "time {t}");
    }
    let s = fresh();
    assert_eq!(
        s.set_real(&[subject.fixed_parameter.0], &[subject.fixed_parameter.1]),
        ERROR,
        "a fixed parameter after initialization"
    );

    let mut nominals = vec![0.0; n];
    let s = subject.me_slave();
    assert_eq!(unsafe { (s.me().get_nominals_of_continuous_states)(s.component, nominals.as_mut_ptr(), n) }, OK);
    assert!(nominals.iter().all(|&x| x > 0.0 && x.is_finite()), "{nominals:?}");
}

/// An FMU state taken in ContinuousTimeMode brings back the states, the time and the mode, in memory
/// and serialized.
pub fn fmu_state(subject: &Subject) {
    let n = subject.state_count();
    let s = subject.me_slave_in(MeReached::ContinuousTimeMode);
    let x: Vec<f64> = (0..n).map(|i| 0.1 * (i as f64 + 1.0)).collect();
    assert_eq!(s.set_time(0.25), OK);
    assert_eq!(s.set_continuous_states(&x), OK);
    let mut derivatives = vec![0.0; n];
    assert_eq!(s.derivatives(&mut derivatives), OK);
    let mut state: fmi2FMUstate = std::ptr::null_mut();
    assert_eq!(s.get_fmu_state(&mut state), OK);
    let bytes = s.serialize(state).expect("serializable");

    assert_eq!(s.set_continuous_states(&vec![-3.0; n]), OK);
    assert_eq!(s.enter_event_mode(), OK);
    assert_eq!(s.set_fmu_state(state), OK, "{}", s.last_message());
    let check = |s: &Slave| {
        let (mut back, mut d) = (vec![0.0; n], vec![0.0; n]);
        assert_eq!(s.continuous_states(&mut back), OK);
        assert_eq!(back, x);
        assert_eq!(s.derivatives(&mut d), OK);
        assert_eq!(d, derivatives);
        assert_eq!(s.completed_integrator_step(), Ok((false, false)), "back in ContinuousTimeMode");
    };
    check(&s);
    let other = subject.me_slave_in(MeReached::EventMode);
    let mut restored: fmi2FMUstate = std::ptr::null_mut();
    assert_eq!(other.deserialize(&bytes, &mut restored), OK);
    assert_eq!(other.set_fmu_state(restored), OK, "{}", other.last_message());
    check(&other);
    assert_eq!(s.free_fmu_state(&mut state), OK);
    assert_eq!(other.free_fmu_state(&mut restored), OK);
}

/// fmi2GetDirectionalDerivative against central differences of fmi2GetDerivatives, for every state and
/// Real input as the known. The differences are exact for a model affine in each known up to rounding,
/// about eps |f| / delta = 1e-16 * 1e3 / 1e-6 = 1e-7, so the tolerance is 1e-6 relative.
pub fn jacobian_matches_finite_differences(subject: &Subject, x: &[f64], inputs: &[(u32, f64)]) {
    let description = subject.description;
    let n = subject.state_count();
    let states = description.continuous_states();
    let derivatives: Vec<u32> = description.derivatives().map(|d| d.value_reference).collect();
    let s = subject.me_slave_in(MeReached::ContinuousTimeMode);
    for &(vr, value) in inputs {
        assert_eq!(s.set_real(&[vr], &[value]), OK, "{}", s.last_message());
    }
    let f_at = |x: &[f64], input: Option<(u32, f64)>| -> Vec<f64> {
        assert_eq!(s.set_continuous_states(x), OK);
        for &(vr, value) in inputs {
            let v = if input.is_some_and(|(i, _)| i == vr) { input.unwrap().1 } else { value };
            assert_eq!(s.set_real(&[vr], &[v]), OK);
        }
        let mut d = vec![0.0; n];
        assert_eq!(s.derivatives(&mut d), OK, "{}", s.last_message());
        d
    };
    let mut knowns: Vec<(u32, Option<usize>)> = states.iter().enumerate().map(|(i, &vr)| (vr, Some(i))).collect();
    knowns.extend(inputs.iter().map(|&(vr, _)| (vr, None)));
    for (known, state_index) in knowns {
        let base = state_index.map_or_else(|| inputs.iter().find(|(vr, _)| *vr == known).unwrap().1, |i| x[i]);
        let delta = 1e-6 * base.abs().max(1.0);
        let (plus, minus) = match state_index {
            Some(i) => {
                let (mut up, mut down) = (x.to_vec(), x.to_vec());
                up[i] += delta;
                down[i] -= delta;
                (f_at(&up, None), f_at(&down, None))
            }
            None => (f_at(x, Some((known, base + delta))), f_at(x, Some((known, base - delta)))),
        };
        f_at(x, None);
        let mut column = vec![0.0; n];
        assert_eq!(s.directional_derivative(&derivatives, &[known], &[1.0], &mut column), OK, "{}", s.last_message());
        for i in 0..n {
            let difference = (plus[i] - minus[i]) / (2.0 * delta);
            let scale = 1.0 + difference.abs().max(column[i].abs());
            assert!(
                (column[i] - difference).abs() <= 1e-6 * scale,
                "d {} / d {}: directional derivative {} against central difference {difference}",
                description.variables[derivatives[i] as usize].name,
                description.variables[known as usize].name,
                column[i]
            );
        }
    }
    // Linear in the seed: J (2 a + 3 b) = 2 J a + 3 J b.
    let pair = [states[0], inputs[0].0];
    let (mut a, mut b, mut both) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    assert_eq!(s.directional_derivative(&derivatives, &pair[..1], &[1.0], &mut a), OK);
    assert_eq!(s.directional_derivative(&derivatives, &pair[1..], &[1.0], &mut b), OK);
    assert_eq!(s.directional_derivative(&derivatives, &pair, &[2.0, 3.0], &mut both), OK);
    for i in 0..n {
        assert!((both[i] - (2.0 * a[i] + 3.0 * b[i])).abs() <= 1e-12 * (1.0 + both[i].abs()));
    }
    // Unknowns and knowns outside the Jacobian's sets are refused with the reason.
    let parameter = subject.fixed_parameter.0;
    assert_eq!(s.directional_derivative(&[parameter], &[states[0]], &[1.0], &mut [0.0]), ERROR);
    assert!(s.last_message().contains("no unknown"), "'{}'", s.last_message());
    let s = subject.me_slave_in(MeReached::ContinuousTimeMode);
    assert_eq!(s.directional_derivative(&derivatives[..1], &[parameter], &[1.0], &mut [0.0]), ERROR);
    assert!(s.last_message().contains("no known"), "'{}'", s.last_message());
    let s = subject.me_slave_in(MeReached::ContinuousTimeMode);
    assert_eq!(s.directional_derivative(&derivatives[..1], &[states[0]], &[f64::NAN], &mut [0.0]), ERROR);
}

#[macro_export]
macro_rules! model_exchange_tests {
    ($subject:ident, states = $x:expr, inputs = $inputs:expr) => {
        mod model_exchange_conformance {
            use super::*;

            #[test]
            fn state_machine() {
                $crate::model_exchange::state_machine(&$subject());
            }

            #[test]
            fn interfaces_stay_apart() {
                $crate::model_exchange::interfaces_stay_apart(&$subject());
            }

            #[test]
            fn bad_arguments() {
                $crate::model_exchange::bad_arguments(&$subject());
            }

            #[test]
            fn fmu_state() {
                $crate::model_exchange::fmu_state(&$subject());
            }

            #[test]
            fn jacobian_matches_finite_differences() {
                $crate::model_exchange::jacobian_matches_finite_differences(&$subject(), &$x, &$inputs);
            }
        }
    };
}
