//! Drives FMUs through their whole life again and again, for valgrind: per FMU, `--cycles` times
//! instantiate, initialize, step, read every Real, get / serialize / deserialize / set / free FMU states,
//! reset, initialize again, step, terminate and free (and, for an FMU with Model Exchange, a Model
//! Exchange life: initialize, event and continuous-time mode, set states, read derivatives and the
//! Jacobian, FMU states, terminate, free); then `--loads` times load the binary, instantiate, initialize,
//! step, free and unload it. The FMI 3 archive of each FMU (`dist/fmi3/`) lives its FMI 3 life as many
//! times: co-simulation with early return and Event Mode, FMU states serialized and restored, reset, and
//! Model Exchange where it has it.
//!
//!     valgrind --leak-check=full --errors-for-leak-kinds=definite --error-exitcode=1 \
//!         target/release/lifecycle          # every FMU of the catalog, from dist/

use clap::Parser;
use cosim_master::unit::{Fmu, Fmu3};
use fmi2_host::fmi3::{CoSimulationOptions, Instance3};
use fmi2_host::{Binary, Slave};
use fmi2_types::{FMI2_MODEL_EXCHANGE, fmi2EventInfo, fmi2FMUstate, fmi2Status};
use std::path::PathBuf;

#[derive(Parser)]
#[command(about = "Instantiate-to-free and load-to-unload cycles of FMUs, for memory checkers")]
struct Arguments {
    /// The .fmu archives (default: every FMU of the catalog in `--dist`).
    fmus: Vec<PathBuf>,
    /// Where the packaged archives are, when none is named.
    #[arg(long, default_value = "dist")]
    dist: PathBuf,
    #[arg(long, default_value_t = 1000)]
    cycles: usize,
    #[arg(long, default_value_t = 100)]
    loads: usize,
}

/// The communication step: the controller's sample period, which the other FMUs accept too.
const STEP: f64 = 1e-4;

fn ok(s: &Slave, call: &str, status: fmi2Status) -> Result<(), String> {
    if status == fmi2Status::OK { Ok(()) } else { Err(format!("{call}: {} ({})", status.name(), s.last_message())) }
}

fn initialize_and_step(s: &Slave, stop: f64, steps: usize) -> Result<(), String> {
    ok(s, "fmi2SetupExperiment", s.setup_experiment(0.0, Some(stop)))?;
    ok(s, "fmi2EnterInitializationMode", s.enter_initialization_mode())?;
    ok(s, "fmi2ExitInitializationMode", s.exit_initialization_mode())?;
    for k in 0..steps {
        ok(s, "fmi2DoStep", s.do_step(k as f64 * STEP, STEP))?;
    }
    Ok(())
}

fn life(binary: &std::sync::Arc<Binary>, guid: &str, reals: &[u32]) -> Result<(), String> {
    let s = Slave::instantiate(binary, "lifecycle", guid, None, true)?;
    initialize_and_step(&s, 1.0, 3)?;
    let mut values = vec![0.0; reals.len()];
    ok(&s, "fmi2GetReal", s.get_real(reals, &mut values))?;
    let mut saved: fmi2FMUstate = std::ptr::null_mut();
    ok(&s, "fmi2GetFMUstate", s.get_fmu_state(&mut saved))?;
    let bytes = s.serialize(saved).map_err(|status| format!("fmi2SerializeFMUstate: {}", status.name()))?;
    let mut restored: fmi2FMUstate = std::ptr::null_mut();
    ok(&s, "fmi2DeSerializeFMUstate", s.deserialize(&bytes, &mut restored))?;
    ok(&s, "fmi2SetFMUstate", s.set_fmu_state(restored))?;
    ok(&s, "fmi2FreeFMUstate", s.free_fmu_state(&mut restored))?;
    ok(&s, "fmi2DoStep", s.do_step(3.0 * STEP, STEP))?;
    ok(&s, "fmi2SetFMUstate", s.set_fmu_state(saved))?;
    ok(&s, "fmi2FreeFMUstate", s.free_fmu_state(&mut saved))?;
    ok(&s, "fmi2Reset", s.reset())?;
    initialize_and_step(&s, 1.0, 1)?;
    ok(&s, "fmi2Terminate", s.terminate())?;
    Ok(())
}

fn model_exchange_life(
    binary: &std::sync::Arc<Binary>,
    guid: &str,
    states: &[u32],
    derivatives: &[u32],
) -> Result<(), String> {
    let s = Slave::instantiate_as(binary, FMI2_MODEL_EXCHANGE, "lifecycle-me", guid, None, true)?;
    ok(&s, "fmi2SetupExperiment", s.setup_experiment(0.0, Some(1.0)))?;
    ok(&s, "fmi2EnterInitializationMode", s.enter_initialization_mode())?;
    ok(&s, "fmi2ExitInitializationMode", s.exit_initialization_mode())?;
    ok(&s, "fmi2NewDiscreteStates", s.new_discrete_states(&mut fmi2EventInfo::default()))?;
    ok(&s, "fmi2EnterContinuousTimeMode", s.enter_continuous_time_mode())?;
    let mut x = vec![0.0; states.len()];
    ok(&s, "fmi2GetContinuousStates", s.continuous_states(&mut x))?;
    let mut saved: fmi2FMUstate = std::ptr::null_mut();
    ok(&s, "fmi2GetFMUstate", s.get_fmu_state(&mut saved))?;
    let mut dx = vec![0.0; states.len()];
    for k in 1..=3 {
        ok(&s, "fmi2SetTime", s.set_time(k as f64 * STEP))?;
        ok(&s, "fmi2SetContinuousStates", s.set_continuous_states(&x))?;
        ok(&s, "fmi2GetDerivatives", s.derivatives(&mut dx))?;
        for (xi, di) in x.iter_mut().zip(&dx) {
            *xi += STEP * di;
        }
        s.completed_integrator_step().map_err(|status| format!("fmi2CompletedIntegratorStep: {}", status.name()))?;
    }
    let mut column = vec![0.0; derivatives.len()];
    ok(&s, "fmi2GetDirectionalDerivative", s.directional_derivative(derivatives, &states[..1], &[1.0], &mut column))?;
    let bytes = s.serialize(saved).map_err(|status| format!("fmi2SerializeFMUstate: {}", status.name()))?;
    let mut restored: fmi2FMUstate = std::ptr::null_mut();
    ok(&s, "fmi2DeSerializeFMUstate", s.deserialize(&bytes, &mut restored))?;
    ok(&s, "fmi2SetFMUstate", s.set_fmu_state(restored))?;
    ok(&s, "fmi2FreeFMUstate", s.free_fmu_state(&mut restored))?;
    ok(&s, "fmi2FreeFMUstate", s.free_fmu_state(&mut saved))?;
    ok(&s, "fmi2EnterEventMode", s.enter_event_mode())?;
    ok(&s, "fmi2Terminate", s.terminate())?;
    Ok(())
}

/// An FMI 3 life: co-simulation with early return and Event Mode, FMU states, reset; Model Exchange.
fn fmi3_life(fmu: &Fmu3, model_exchange: bool) -> Result<(), String> {
    let token = &fmu.description.guid;
    let options = CoSimulationOptions { early_return_allowed: true, event_mode_used: true, logging_on: true };
    let s = Instance3::co_simulation(&fmu.binary, "lifecycle3", token, None, options)?;
    s.enter_initialization_mode(0.0, Some(1.0))?;
    s.exit_initialization_mode()?;
    s.update_discrete_states()?;
    s.enter_step_mode()?;
    let mut t = 0.0;
    for _ in 0..3 {
        let step = s.do_step(t, 10.0 * STEP)?;
        t = step.last_successful_time;
        if step.event_handling_needed {
            s.enter_event_mode()?;
            s.update_discrete_states()?;
            s.enter_step_mode()?;
        }
    }
    let bytes = s.serialized_state()?;
    s.do_step(t, STEP)?;
    s.restore_serialized(&bytes)?;
    unsafe { (fmu.binary.functions.reset)(s.instance) };
    s.enter_initialization_mode(0.0, None)?;
    s.exit_initialization_mode()?;
    s.terminate()?;
    drop(s);
    if model_exchange {
        let m = Instance3::model_exchange(&fmu.binary, "lifecycle3-me", token, true)?;
        m.enter_initialization_mode(0.0, Some(1.0))?;
        m.exit_initialization_mode()?;
        m.update_discrete_states()?;
        let bytes = m.serialized_state()?;
        m.restore_serialized(&bytes)?;
        m.terminate()?;
    }
    Ok(())
}

fn main() -> Result<(), String> {
    let arguments = Arguments::parse();
    let archives: Vec<PathBuf> = if arguments.fmus.is_empty() {
        packaging::CATALOG.entries().iter().map(|e| arguments.dist.join(format!("{}.fmu", e.identifier()))).collect()
    } else {
        arguments.fmus.clone()
    };
    for archive in &archives {
        let Fmu { folder, description, binary } = Fmu::open(archive)?;
        let reals: Vec<u32> =
            description.variables.iter().filter(|v| v.type_name == "Real").map(|v| v.value_reference).collect();
        let (states, derivatives): (Vec<u32>, Vec<u32>) = description.states_and_derivatives().into_iter().unzip();
        for _ in 0..arguments.cycles {
            life(&binary, &description.guid, &reals)?;
            if binary.model_exchange.is_some() {
                model_exchange_life(&binary, &description.guid, &states, &derivatives)?;
            }
        }
        let path = binary.path.clone();
        drop(binary);
        for _ in 0..arguments.loads {
            let binary = Binary::load(&path)?;
            let s = Slave::instantiate(&binary, "load", &description.guid, None, false)?;
            // A short experiment: the controller designs its memory once per load.
            initialize_and_step(&s, 0.01, 2)?;
        }
        println!("{}: {} lives, {} loads", description.model_identifier, arguments.cycles, arguments.loads);
        drop(folder);
        let fmi3 = archive
            .parent()
            .unwrap_or(std::path::Path::new("."))
            .join("fmi3")
            .join(archive.file_name().unwrap_or_default());
        if fmi3.is_file() {
            let fmu = Fmu3::open(&fmi3)?;
            let model_exchange = fmu.description.model_exchange_identifier.is_some();
            for _ in 0..arguments.cycles {
                fmi3_life(&fmu, model_exchange)?;
            }
            println!("{} (FMI 3): {} lives", fmu.description.model_identifier, arguments.cycles);
        }
    }
    Ok(())
}
