//! The FMI cross-check layout of the packaged FMUs: `fmus/2.0/<cs|me>/<platform>/<tool>/<version>/<model>/`
//! with the `.fmu`, `<model>_ref.csv`, `<model>_ref.opt`, `<model>_in.csv` where the model has inputs, and a
//! `ReadMe.md` (the rules of https://github.com/modelica/fmi-cross-check). The references are simulated here
//! by this project's own host, through the linux64 binary of each archive; the win64 binary gives the same
//! bits (tests/wine/run_tests.sh), so one reference serves both platforms.

use cosim_master::{Backend, Fmu, Options, Simulation, Trace, ssp::Ssp};
use fmi2_host::{Platform, Slave};
use fmi2_types::fmi2Status;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The cross-check rules' limits on file sizes.
const MAX_CSV_BYTES: usize = 1_000_000;
const MAX_FMU_BYTES: u64 = 10_000_000;

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Interface {
    CoSimulation,
    ModelExchange,
}

impl Interface {
    fn folder(self) -> &'static str {
        match self {
            Interface::CoSimulation => "cs",
            Interface::ModelExchange => "me",
        }
    }
}

/// One experiment of the cross-check: an FMU, an interface, a time grid and the inputs at each point.
#[derive(Clone)]
pub struct Case {
    pub model: &'static str,
    pub interface: Interface,
    pub stop: f64,
    pub step: f64,
    /// The solver tolerance suggested to importers that integrate (Model Exchange).
    pub tolerance: f64,
    pub inputs: Vec<&'static str>,
    /// One row per grid point t_k = k step: the inputs' values there.
    pub input_rows: Vec<Vec<f64>>,
    pub outputs: Vec<&'static str>,
    pub about: String,
    /// An interface only the FMI 3 archive offers.
    pub fmi3_only: bool,
}

impl Case {
    fn points(&self) -> usize {
        (self.stop / self.step).round() as usize + 1
    }

    fn time(&self, k: usize) -> f64 {
        k as f64 * self.step
    }
}

fn csv(names: &[&str], rows: Vec<Vec<f64>>) -> Result<String, String> {
    Ok(Trace::from_rows(names.iter().map(|n| n.to_string()).collect(), &rows)?.csv())
}

fn checked(status: fmi2Status, what: &str, s: &Slave) -> Result<(), String> {
    if status == fmi2Status::OK { Ok(()) } else { Err(format!("{what}: {} ({})", status.name(), s.last_message())) }
}

/// Simulates the case with the project's host, as an importer of the rules does: the inputs of t_k are
/// set at t_k (for Model Exchange with the slope to t_(k+1), which the co-simulation of the same binary
/// integrates exactly: the solution for inputs interpolated linearly between the rows), the step is
/// taken, and the outputs of t_(k+1) are read before the inputs of t_(k+1) are set (fmpy's order).
pub fn reference(fmu: &Fmu, case: &Case) -> Result<Vec<Vec<f64>>, String> {
    let d = &fmu.description;
    let vrs = |names: &[&str]| names.iter().map(|n| d.value_reference(n)).collect::<Result<Vec<u32>, String>>();
    let (inputs, outputs) = (vrs(&case.inputs)?, vrs(&case.outputs)?);
    let s = fmu.instantiate("cross-check")?;
    let n = case.points();
    checked(s.setup_experiment(0.0, Some(case.stop)), "fmi2SetupExperiment", &s)?;
    checked(s.enter_initialization_mode(), "fmi2EnterInitializationMode", &s)?;
    if !inputs.is_empty() {
        checked(s.set_real(&inputs, &case.input_rows[0]), "fmi2SetReal", &s)?;
    }
    checked(s.exit_initialization_mode(), "fmi2ExitInitializationMode", &s)?;
    let read = |t: f64| -> Result<Vec<f64>, String> {
        let mut values = vec![0.0; outputs.len()];
        checked(s.get_real(&outputs, &mut values), "fmi2GetReal", &s)?;
        values.insert(0, t);
        Ok(values)
    };
    let mut rows = vec![read(0.0)?];
    for k in 0..n - 1 {
        if !inputs.is_empty() {
            checked(s.set_real(&inputs, &case.input_rows[k]), "fmi2SetReal", &s)?;
            if case.interface == Interface::ModelExchange {
                let slopes: Vec<f64> =
                    case.input_rows[k].iter().zip(&case.input_rows[k + 1]).map(|(a, b)| (b - a) / case.step).collect();
                let orders = vec![1; inputs.len()];
                checked(s.set_input_derivatives(&inputs, &orders, &slopes), "fmi2SetRealInputDerivatives", &s)?;
            }
        }
        checked(s.do_step(case.time(k), case.step), "fmi2DoStep", &s)?;
        rows.push(read(case.time(k + 1))?);
    }
    Ok(rows)
}

/// The cases: the plant under smooth forces (both interfaces), the controller under the plant's outputs
/// of a closed-loop run with the paper's parameters, the excitation at its defaults.
pub fn cases(ssp: &Path) -> Result<Vec<Case>, String> {
    let plant_inputs = vec!["u_x", "u_y", "E_x", "E_y", "Omega_z"];
    let (plant_stop, plant_step) = (2.0, 1e-3);
    let plant_rows: Vec<Vec<f64>> = (0..=(plant_stop / plant_step) as usize)
        .map(|k| {
            let t = k as f64 * plant_step;
            vec![0.5 * libm::sin(2.0 * t), 0.3 * libm::cos(3.0 * t), 0.1 * libm::sin(t), 0.0, 0.1]
        })
        .collect();
    let plant = |interface| Case {
        model: "GyroscopePlant",
        interface,
        stop: plant_stop,
        step: plant_step,
        tolerance: 1e-10,
        inputs: plant_inputs.clone(),
        input_rows: plant_rows.clone(),
        outputs: vec!["x", "y", "v_x", "v_y"],
        about:
            "The plant (eqs. 1-10) from x = y = 0.5 at rest, under u = [0.5 sin 2t, 0.3 cos 3t], E = [0.1 sin t, 0] \
                and Omega_z = 0.1, nondimensional time."
                .into(),
        fmi3_only: false,
    };
    let (controller_stop, controller_step) = (0.1, 1e-4);
    let options = Options { stop: Some(controller_stop), step: Some(controller_step), ..Options::new(Backend::Fmi) }
        .with_sets(&["fosmc_stc"]);
    let trace = Simulation::new(&mut Ssp::open(ssp)?, &options)?.run()?;
    let measured = ["x", "y", "v_x", "v_y"];
    let columns: Vec<Vec<f64>> = measured
        .iter()
        .map(|c| trace.column(c).ok_or_else(|| format!("the loop's trace has no {c}")))
        .collect::<Result<_, _>>()?;
    let controller_rows: Vec<Vec<f64>> =
        (0..columns[0].len()).map(|k| columns.iter().map(|c| c[k]).collect()).collect();
    let controller = Case {
        model: "FosmcStcController",
        interface: Interface::CoSimulation,
        stop: controller_stop,
        step: controller_step,
        tolerance: 1e-10,
        inputs: measured.to_vec(),
        input_rows: controller_rows,
        outputs: vec!["u_x", "u_y", "e_x", "e_y", "s_x", "s_y"],
        about: "The FOSMC+STC law (eqs. 11-23) with the paper's gains, fed the plant's outputs of the closed loop \
                `cosim-master --parameter-set fosmc_stc` (the step is the law's sample period, 1e-4)."
            .into(),
        fmi3_only: false,
    };
    let excitation = Case {
        model: "GyroscopeExcitation",
        interface: Interface::CoSimulation,
        stop: 10.0,
        step: 1e-2,
        tolerance: 1e-10,
        inputs: vec![],
        input_rows: vec![],
        outputs: vec!["Omega_z", "E_x", "E_y"],
        about: "The excitation at its defaults: Omega_z = 0.1 (the paper's), E = 0.".into(),
        fmi3_only: false,
    };
    Ok(vec![plant(Interface::CoSimulation), plant(Interface::ModelExchange), controller, excitation])
}

fn readme(case: &Case, tool: &str, version: &str, fmi3: bool) -> String {
    let mut text =
        format!("# {} ({}, exported by {tool} {version})\n\n{}\n\n", case.model, case.interface.folder(), case.about);
    let _ = writeln!(
        text,
        "StartTime 0, StopTime {}, StepSize {} (the communication step{}). The reference `{}_ref.csv` was simulated by the \
         exporter's own FMI host (`package-fmus`' crate `packaging`, `cross-check` command) through the linux64 binary; the \
         win64 binary gives the same bits. At each point t_k the inputs of `{}_in.csv` at t_k are set, the step is taken, \
         and the outputs at t_(k+1) are recorded before the inputs of t_(k+1) are set, as fmpy does.{}",
        case.stop,
        case.step,
        if case.interface == Interface::ModelExchange {
            "; the output interval for a Model Exchange importer"
        } else {
            ""
        },
        case.model,
        case.model,
        if case.interface == Interface::ModelExchange {
            " For Model Exchange the reference is the exact solution for inputs interpolated linearly between the rows \
             (the co-simulation interface of the same binary, given the slopes by fmi2SetRealInputDerivatives); \
             fmpy's CVode at RelTol 1e-10 reproduces it to about 2e-6."
        } else {
            ""
        }
    );
    if fmi3 {
        text.push_str(
            "\nThis is the FMI 3.0 archive of the same binary: its FMI 3 face gives the FMI 2 face's numbers bit for \
             bit (the project's FMI 3 conformance suite checks it), so the reference is the same.\n",
        );
    }
    if case.inputs.is_empty() {
        text.push_str("\nThe FMU has no inputs.\n");
    }
    text.push_str("\nTime is nondimensional (omega_0 t); see the FMU's documentation/index.html.\n");
    text
}

/// Writes the layout under `out` for every case and platform, from the archives in `dist` (FMI 2's) and
/// `dist/fmi3` (FMI 3's, under `fmus/3.0/` with FMI 3's platform tuples); returns the model folders
/// written. The FMI 3 references are the FMI 2 face's: the same binary, whose FMI 3 face gives the same
/// bits (fmi2-conformance's FMI 3 suite checks it for every FMU); FMI 3 adds the excitation's Model
/// Exchange, whose outputs are the same functions of time.
pub fn write(dist: &Path, out: &Path, tool: &str, version: &str) -> Result<Vec<PathBuf>, String> {
    let mut written = Vec::new();
    let mut all = cases(&dist.join("GyroscopeLoop.ssp"))?;
    let excitation_me = all.iter().find(|c| c.model == "GyroscopeExcitation").map(|c| Case {
        interface: Interface::ModelExchange,
        about: format!("{} Model Exchange: no continuous states, the outputs are functions of time.", c.about),
        fmi3_only: true,
        ..c.clone()
    });
    all.extend(excitation_me);
    for case in all {
        let archive = dist.join(format!("{}.fmu", case.model));
        let size = std::fs::metadata(&archive).map_err(|e| format!("{}: {e}", archive.display()))?.len();
        if size > MAX_FMU_BYTES {
            return Err(format!("{} is {size} bytes, more than the rules' {MAX_FMU_BYTES}", archive.display()));
        }
        let fmu = Fmu::open(&archive)?;
        // An interface of the FMI 3 archive only is referenced by the co-simulation of the same outputs.
        let simulated =
            if case.fmi3_only { Case { interface: Interface::CoSimulation, ..case.clone() } } else { case.clone() };
        let rows = reference(&fmu, &simulated)?;
        let mut names = vec!["time"];
        names.extend(&case.outputs);
        let reference_csv = csv(&names, rows)?;
        let inputs_csv = (!case.inputs.is_empty()).then(|| {
            let mut names = vec!["time"];
            names.extend(&case.inputs);
            let rows: Vec<Vec<f64>> = case
                .input_rows
                .iter()
                .enumerate()
                .map(|(k, row)| std::iter::once(case.time(k)).chain(row.iter().copied()).collect())
                .collect();
            csv(&names, rows)
        });
        let inputs_csv = inputs_csv.transpose()?;
        let options =
            format!("StartTime, 0\nStopTime, {}\nStepSize, {}\nRelTol, {}\n", case.stop, case.step, case.tolerance);
        let fmi3_archive = dist.join("fmi3").join(format!("{}.fmu", case.model));
        let layouts: Vec<(&str, &str, &Path)> = Platform::ALL
            .into_iter()
            .filter(|p| p.in_fmi2() && !case.fmi3_only)
            .map(|p| ("fmus/2.0", p.folder(), archive.as_path()))
            .chain(Platform::ALL.into_iter().map(|p| ("fmus/3.0", p.fmi3_folder(), fmi3_archive.as_path())))
            .collect();
        for (standard, platform, archive) in layouts {
            let folder = out
                .join(standard)
                .join(case.interface.folder())
                .join(platform)
                .join(tool)
                .join(version)
                .join(case.model);
            std::fs::create_dir_all(&folder).map_err(|e| format!("{}: {e}", folder.display()))?;
            let file = |suffix: &str| folder.join(format!("{}{suffix}", case.model));
            let mut files = vec![(file("_ref.csv"), reference_csv.clone()), (file("_ref.opt"), options.clone())];
            if let Some(inputs) = &inputs_csv {
                files.push((file("_in.csv"), inputs.clone()));
            }
            files.push((folder.join("ReadMe.md"), readme(&case, tool, version, standard == "fmus/3.0")));
            for (path, text) in files {
                if path.extension().is_some_and(|e| e == "csv") && text.len() > MAX_CSV_BYTES {
                    return Err(format!(
                        "{} would be {} bytes, more than the rules' {MAX_CSV_BYTES}",
                        path.display(),
                        text.len()
                    ));
                }
                std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
            }
            std::fs::copy(archive, file(".fmu")).map_err(|e| format!("{}: {e}", archive.display()))?;
            written.push(folder);
        }
    }
    Ok(written)
}
