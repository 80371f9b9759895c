//! The fuzzed path: bytes become a sealed FMU state (valid header and checksum), which the model's
//! instance reads; a state it accepts is restored and driven through a few calls. The first input byte
//! chooses how the rest is read:
//! - even: the rest is the state's payload itself;
//! - odd: the rest edits the payload of a valid state after a few steps (a step count, then pairs of
//!   offset and byte), which reaches deep into the model's part without a corpus.
//!
//! A crash, an abort or a hang is a finding; a refused state is the expected answer.

use fmi2_framework::logger::Logger;
use fmi2_framework::model::Model;
use fmi2_framework::snapshot::{seal, unseal};
use fmi2_framework::{Instance, Interface, State};

fn instance<M: Model>(interface: Interface) -> Instance<M> {
    Instance::new(Logger::new(None, std::ptr::null_mut(), "fuzz", false, &[]), None, interface)
}

/// The payload of a real state of `M` after `steps % 8` steps of `step`, made once per step count.
fn valid_payload<M: Model>(steps: u8, step: f64) -> Vec<u8> {
    static MADE: std::sync::Mutex<Vec<(std::any::TypeId, u8, Vec<u8>)>> = std::sync::Mutex::new(Vec::new());
    let key = (std::any::TypeId::of::<M>(), steps % 8);
    let mut made = MADE.lock().unwrap();
    if let Some((_, _, payload)) = made.iter().find(|(t, s, _)| (*t, *s) == key) {
        return payload.clone();
    }
    let payload = make_payload::<M>(steps, step);
    made.push((key.0, key.1, payload.clone()));
    payload
}

fn make_payload<M: Model>(steps: u8, step: f64) -> Vec<u8> {
    let mut inst = instance::<M>(Interface::CoSimulation);
    inst.setup_experiment(None, 0.0, Some(1.0)).unwrap();
    inst.enter_initialization().unwrap();
    inst.exit_initialization().unwrap();
    for k in 0..steps % 8 {
        inst.do_step(k as f64 * step, step).unwrap();
    }
    let bytes = Instance::serialize(&inst.snapshot());
    let d = M::description();
    unseal(d.info.model_identifier, d.guid(), &bytes).unwrap().to_vec()
}

pub fn fuzz_state<M: Model>(data: &[u8], step: f64) {
    let Some((&mode, rest)) = data.split_first() else { return };
    let payload = if mode % 2 == 0 {
        rest.to_vec()
    } else {
        let Some((&steps, edits)) = rest.split_first() else { return };
        let mut payload = valid_payload::<M>(steps, step);
        for pair in edits.chunks_exact(3) {
            let offset = u16::from_le_bytes([pair[0], pair[1]]) as usize;
            if !payload.is_empty() {
                let at = offset % payload.len();
                payload[at] = pair[2];
            }
        }
        payload
    };
    let d = M::description();
    let sealed = seal(d.info.model_identifier, d.guid(), &payload);
    let Ok(snapshot) = Instance::<M>::deserialize(&sealed) else { return };
    // An accepted state is restored into an instance of its interface (the other refuses it; a state in
    // co-simulation's Event Mode needs an FMI 3 instance with eventModeUsed), which must then answer every
    // call without crashing or hanging.
    let candidates =
        [(Interface::CoSimulation, false), (Interface::CoSimulation, true), (Interface::ModelExchange, false)];
    let Some(mut inst) = candidates.into_iter().find_map(|(interface, event_mode)| {
        let mut inst = instance::<M>(interface);
        inst.use_event_mode(event_mode);
        inst.restore(&snapshot).is_ok().then_some(inst)
    }) else {
        panic!("an accepted state restores into no instance");
    };
    let mut reals = vec![0.0; d.variables.len()];
    let vrs: Vec<u32> = d
        .variables
        .iter()
        .filter(|v| v.kind.base_type() == fmi2_framework::model_description::BaseType::Real)
        .map(|v| v.value_reference)
        .collect();
    let _ =
        inst.get(fmi2_framework::model_description::BaseType::Real, &vrs, &mut reals[..vrs.len()], |v, i| v.reals[i]);
    if inst.interface() == Interface::ModelExchange
        && matches!(inst.state(), State::EventMode | State::ContinuousTimeMode)
    {
        let n = d.continuous_states().len();
        let mut x = vec![0.0; n];
        let _ = inst.derivatives(&mut x);
        let _ = inst.continuous_states(&mut x);
        let _ = inst.set_time(inst.time() + step);
    }
    if inst.state() == State::StepComplete {
        let t = inst.time();
        for k in 0..3 {
            if inst.do_step(t + k as f64 * step, step).is_err() {
                break;
            }
        }
    }
    let again = Instance::serialize(&inst.snapshot());
    if let Err(why) = Instance::<M>::deserialize(&again) {
        panic!("a state the FMU wrote itself does not read back: {why}");
    }
}
