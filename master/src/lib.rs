//! A native co-simulation master: unpacks `.fmu` archives, loads their binaries through the C ABI as any
//! simulator does, and runs the closed loop of the gyroscope plant and its controller (Gauss-Seidel:
//! plant outputs -> controller inputs -> u -> plant inputs -> step both).

use fmi2_framework::types::fmi2Status;
use fmi2_host::{Binary, Slave};
use model_description::{ParsedDescription, parse_description};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

/// An unpacked FMU with its binary loaded; the folder goes when the value does.
pub struct Fmu {
    pub folder: PathBuf,
    pub description: ParsedDescription,
    pub binary: Arc<Binary>,
}

impl Fmu {
    pub fn open(archive: &Path) -> Result<Fmu, String> {
        static COUNT: AtomicUsize = AtomicUsize::new(0);
        let folder = std::env::temp_dir().join(format!(
            "cosim-master-{}-{}",
            std::process::id(),
            COUNT.fetch_add(1, Ordering::Relaxed)
        ));
        let file = std::fs::File::open(archive).map_err(|e| format!("cannot open {}: {e}", archive.display()))?;
        let mut zip = zip::ZipArchive::new(file).map_err(|e| format!("{} is not a zip archive: {e}", archive.display()))?;
        zip.extract(&folder).map_err(|e| format!("cannot unpack {}: {e}", archive.display()))?;
        let xml = std::fs::read_to_string(folder.join("modelDescription.xml"))
            .map_err(|e| format!("{}: no modelDescription.xml: {e}", archive.display()))?;
        let description = parse_description(&xml)?;
        let library = folder.join("binaries").join("linux64").join(format!("{}.so", description.model_identifier));
        let binary = Binary::load(&library)?;
        Ok(Fmu { folder, description, binary })
    }

    pub fn instantiate(&self, name: &str) -> Result<Slave, String> {
        let resources = format!("file://{}", self.folder.join("resources").display());
        Slave::instantiate(&self.binary, name, &self.description.guid, Some(&resources), false)
    }

    pub fn vr(&self, name: &str) -> Result<u32, String> {
        self.description.value_reference(name)
    }

    pub fn vrs<const N: usize>(&self, names: [&str; N]) -> Result<[u32; N], String> {
        let mut out = [0; N];
        for (slot, name) in out.iter_mut().zip(names) {
            *slot = self.vr(name)?;
        }
        Ok(out)
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.folder);
    }
}

/// The two archives, as both commands of this crate take them.
#[derive(clap::Args, Clone, Debug)]
pub struct FmuPaths {
    #[arg(long, default_value = "dist/GyroscopePlant.fmu")]
    pub plant: PathBuf,
    #[arg(long, default_value = "dist/FosmcStcController.fmu")]
    pub controller: PathBuf,
}

impl FmuPaths {
    pub fn open(&self) -> Result<(Fmu, Fmu), String> {
        Ok((Fmu::open(&self.plant)?, Fmu::open(&self.controller)?))
    }
}

/// What the loop runs.
#[derive(Clone, Debug)]
pub struct LoopConfig {
    pub mode: i32,
    pub step: f64,
    pub stop: f64,
    /// The controller's `memory` (1 FullGl, 2 SoeGl, 3 ShortMemory); None keeps its default.
    pub memory: Option<i32>,
    /// E = amplitude [sin t, cos t] through the plant's E inputs.
    pub disturbance_amplitude: f64,
    pub plant_reals: Vec<(String, f64)>,
    pub controller_reals: Vec<(String, f64)>,
}

impl LoopConfig {
    pub fn paper(mode: i32, step: f64, stop: f64) -> LoopConfig {
        LoopConfig { mode, step, stop, memory: None, disturbance_amplitude: 0.0, plant_reals: vec![], controller_reals: vec![] }
    }
}

pub const COLUMNS: [&str; 13] = ["time", "x", "y", "v_x", "v_y", "u_x", "u_y", "x_d", "y_d", "e_x", "e_y", "s_x", "s_y"];

fn check(status: fmi2Status, what: &str, slave: &Slave) -> Result<(), String> {
    if status == fmi2Status::OK {
        Ok(())
    } else {
        Err(format!("{what} returned {}: {}", status.name(), slave.last_message()))
    }
}

/// The two slaves connected.
pub struct NativeLoop {
    config: LoopConfig,
    plant: Slave,
    controller: Slave,
    plant_out: [u32; 4],
    controller_in: [u32; 4],
    controller_out: [u32; 8],
    plant_in: [u32; 4],
    k: usize,
}

impl NativeLoop {
    pub fn new(plant_fmu: &Fmu, controller_fmu: &Fmu, config: &LoopConfig) -> Result<NativeLoop, String> {
        let plant = plant_fmu.instantiate("plant")?;
        let controller = controller_fmu.instantiate("controller")?;
        for s in [&plant, &controller] {
            check(s.setup_experiment(0.0, Some(config.stop)), "fmi2SetupExperiment", s)?;
            check(s.enter_initialization_mode(), "fmi2EnterInitializationMode", s)?;
        }
        let set_reals = |fmu: &Fmu, s: &Slave, pairs: &[(String, f64)]| -> Result<(), String> {
            for (name, x) in pairs {
                check(s.set_real(&[fmu.vr(name)?], &[*x]), &format!("fmi2SetReal({name})"), s)?;
            }
            Ok(())
        };
        set_reals(plant_fmu, &plant, &config.plant_reals)?;
        let mut controller_reals = vec![("sample_period".to_string(), config.step)];
        controller_reals.extend(config.controller_reals.iter().cloned());
        set_reals(controller_fmu, &controller, &controller_reals)?;
        check(controller.set_integer(&[controller_fmu.vr("mode")?], &[config.mode]), "fmi2SetInteger(mode)", &controller)?;
        if let Some(memory) = config.memory {
            check(controller.set_integer(&[controller_fmu.vr("memory")?], &[memory]), "fmi2SetInteger(memory)", &controller)?;
        }
        for s in [&plant, &controller] {
            check(s.exit_initialization_mode(), "fmi2ExitInitializationMode", s)?;
        }
        Ok(NativeLoop {
            config: config.clone(),
            plant_out: plant_fmu.vrs(["x", "y", "v_x", "v_y"])?,
            controller_in: controller_fmu.vrs(["x", "y", "v_x", "v_y"])?,
            controller_out: controller_fmu.vrs(["u_x", "u_y", "x_d", "y_d", "e_x", "e_y", "s_x", "s_y"])?,
            plant_in: plant_fmu.vrs(["u_x", "u_y", "E_x", "E_y"])?,
            plant,
            controller,
            k: 0,
        })
    }

    pub fn steps(&self) -> usize {
        (self.config.stop / self.config.step).round() as usize
    }

    /// The values at the current communication point; then, unless it is the last, both units step.
    pub fn advance(&mut self) -> Result<[f64; 13], String> {
        let h = self.config.step;
        let t = self.k as f64 * h;
        let mut q = [0.0; 4];
        let mut c = [0.0; 8];
        check(self.plant.get_real(&self.plant_out, &mut q), "plant fmi2GetReal", &self.plant)?;
        check(self.controller.set_real(&self.controller_in, &q), "controller fmi2SetReal", &self.controller)?;
        check(self.controller.get_real(&self.controller_out, &mut c), "controller fmi2GetReal", &self.controller)?;
        if self.k < self.steps() {
            let a = self.config.disturbance_amplitude;
            let forcing = [c[0], c[1], a * t.sin(), a * t.cos()];
            check(self.plant.set_real(&self.plant_in, &forcing), "plant fmi2SetReal", &self.plant)?;
            check(self.plant.do_step(t, h), "plant fmi2DoStep", &self.plant)?;
            check(self.controller.do_step(t, h), "controller fmi2DoStep", &self.controller)?;
        }
        self.k += 1;
        let mut row = [0.0; 13];
        row[0] = t;
        row[1..5].copy_from_slice(&q);
        row[5..].copy_from_slice(&c);
        Ok(row)
    }
}

pub fn csv(rows: &[[f64; 13]]) -> String {
    let mut text = COLUMNS.join(",");
    text.push('\n');
    for row in rows {
        let cells: Vec<String> = row.iter().map(|x| format!("{x:e}")).collect();
        text.push_str(&cells.join(","));
        text.push('\n');
    }
    text
}
