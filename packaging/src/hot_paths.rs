//! The hot paths the benchmarks measure, set up one way for both of them: the instruction counts
//! (`--bin instructions`, callgrind) and the CPU times (`--bin speed`); and what their records say of
//! the machine and the code.

use cosim_master::ssp::Ssp;
use cosim_master::{Backend, Fmu, Options, Simulation};
use fmi2_host::Slave;
use std::path::Path;

/// The C Reference FMU the plant's calls are compared with (`../shared/tools/README.md`), from the
/// workspace root.
pub const FEEDTHROUGH: &str = "../shared/tools/reference-fmus/fmi2/Feedthrough.fmu";

/// The step of every call pattern, the loop's.
pub const STEP: f64 = 1e-4;

/// The stop time the controller and the loop are set up with: a benchmark takes at most 10 / STEP steps.
pub const STOP: f64 = 10.0;

/// One FMU of an SSP (`resources/<name>.fmu`), unpacked.
pub fn fmu_in(ssp: &Path, name: &str) -> Result<Fmu, String> {
    let bytes = Ssp::open(ssp)?.entry(&format!("resources/{name}.fmu"))?;
    Fmu::unpack(std::io::Cursor::new(bytes), name)
}

/// The closed loop of an SSP as the benchmarks run it: FOSMC+STC through the C ABI, stop time [`STOP`].
pub fn closed_loop(ssp: &Path) -> Result<Simulation, String> {
    closed_loop_with(ssp, &[])
}

/// The same with settings of the loop's elements, as (`element.variable`, value).
pub fn closed_loop_with(ssp: &Path, settings: &[(&str, &str)]) -> Result<Simulation, String> {
    let mut options = Options::new(Backend::Fmi).with_sets(&["fosmc_stc"]);
    options.stop = Some(STOP);
    options.overrides = settings.iter().map(|&(name, value)| (name.to_string(), value.to_string())).collect();
    Simulation::new(&mut Ssp::open(ssp)?, &options)
}

/// The setting of the balanced exponential-sum memory (SoeGlBalanced).
pub const BALANCED_MEMORY: (&str, &str) = ("controller.memory", "4");

/// An instance driven as a master drives it in one communication step: set the inputs, step by
/// [`STEP`], get the outputs.
pub struct CallPattern {
    // Declared before the FMU: the instance is freed before its binary and folder go.
    slave: Slave,
    inputs: Vec<u32>,
    outputs: Vec<u32>,
    /// The inputs at step k: `first(k)` for the first two, then the rest as they are.
    values: Vec<f64>,
    first: fn(usize) -> [f64; 2],
    out: Vec<f64>,
    k: usize,
    _fmu: Fmu,
}

impl CallPattern {
    fn new(
        fmu: Fmu,
        inputs: Vec<u32>,
        values: Vec<f64>,
        outputs: Vec<u32>,
        first: fn(usize) -> [f64; 2],
        stop: Option<f64>,
    ) -> Result<CallPattern, String> {
        let slave = fmu.instantiate("benchmark")?;
        slave.initialize(0.0, stop, &[])?;
        let out = vec![0.0; outputs.len()];
        Ok(CallPattern { slave, inputs, outputs, values, first, out, k: 0, _fmu: fmu })
    }

    fn references(fmu: &Fmu, names: &[&str]) -> Result<Vec<u32>, String> {
        names.iter().map(|n| fmu.description.value_reference(n)).collect()
    }

    /// The plant: u_x, u_y, E_x, E_y and Omega_z set, x, y, v_x and v_y got.
    pub fn plant(fmu: Fmu) -> Result<CallPattern, String> {
        let inputs = Self::references(&fmu, &["u_x", "u_y", "E_x", "E_y", "Omega_z"])?;
        let outputs = Self::references(&fmu, &["x", "y", "v_x", "v_y"])?;
        Self::new(fmu, inputs, vec![0.0, 0.0, 0.0, 0.0, 0.1], outputs, |k| [k as f64 * 1e-6, -(k as f64) * 1e-6], None)
    }

    /// Feedthrough with the plant's calls: its continuous and discrete Real inputs (7, 9) and outputs
    /// (8, 10), as many of each as the plant's.
    pub fn feedthrough() -> Result<CallPattern, String> {
        let fmu = Fmu::open(Path::new(FEEDTHROUGH))?;
        Self::new(
            fmu,
            vec![7, 9, 7, 9, 7],
            vec![0.0, 0.0, 0.0, 0.0, 0.1],
            vec![8, 10, 8, 10],
            |k| [k as f64 * 1e-6, -(k as f64) * 1e-6],
            None,
        )
    }

    /// The controller, one sample a step: x, y, v_x and v_y set, u_x and u_y got; stop time [`STOP`].
    pub fn controller(fmu: Fmu) -> Result<CallPattern, String> {
        let inputs = Self::references(&fmu, &["x", "y", "v_x", "v_y"])?;
        let outputs = Self::references(&fmu, &["u_x", "u_y"])?;
        Self::new(fmu, inputs, vec![0.0; 4], outputs, |k| [0.5 + k as f64 * 1e-6; 2], Some(STOP))
    }

    /// One communication step.
    pub fn call(&mut self) {
        self.values[..2].copy_from_slice(&(self.first)(self.k));
        self.slave.set_real(&self.inputs, &self.values);
        self.slave.do_step(self.k as f64 * STEP, STEP);
        self.slave.get_real(&self.outputs, &mut self.out);
        self.k += 1;
        std::hint::black_box(&self.out);
    }

    /// fmi2GetReal of the first output alone.
    pub fn get_one(&mut self) {
        self.slave.get_real(&self.outputs[..1], &mut self.out[..1]);
        std::hint::black_box(&self.out);
    }
}

/// The CPU's model name, as the records name the machine.
pub fn cpu() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

/// The commit measured (`unknown` outside a git checkout).
pub fn commit() -> String {
    // "-dirty" when the work tree has changes: figures recorded before the commit that brings them.
    std::process::Command::new("git")
        .args(["describe", "--always", "--dirty", "--abbrev=7"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

/// This thread's CPU time: a shared machine's other work then shows only as cache and frequency effects.
#[cfg(unix)]
pub fn thread_cpu_seconds() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: t is a valid timespec to write.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + 1e-9 * t.tv_nsec as f64
}

/// Wall-clock seconds where no thread CPU clock is at hand (the benchmarks run on Linux; this keeps the
/// crate building for the other targets its tests run on).
#[cfg(not(unix))]
pub fn thread_cpu_seconds() -> f64 {
    static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    START.get_or_init(std::time::Instant::now).elapsed().as_secs_f64()
}

/// The median of some timings, with the least and the largest.
#[derive(Clone)]
pub struct Spread {
    pub median: f64,
    pub low: f64,
    pub high: f64,
    /// Every window's figure, in the order timed.
    pub samples: Vec<f64>,
}

impl Spread {
    pub fn of(samples: Vec<f64>) -> Spread {
        let mut sorted = samples.clone();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len();
        let median = if n % 2 == 1 { sorted[n / 2] } else { 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]) };
        Spread { median, low: sorted[0], high: sorted[n - 1], samples }
    }

    pub fn scaled(&self, factor: f64) -> Spread {
        Spread::of(self.samples.iter().map(|x| x * factor).collect())
    }

    pub fn cell(&self) -> String {
        format!("{} ({} - {})", short(self.median), short(self.low), short(self.high))
    }

    pub fn json(&self) -> String {
        let samples: Vec<String> = self.samples.iter().map(|x| format!("{x:.4}")).collect();
        format!(
            "{{\"median\": {:.4}, \"low\": {:.4}, \"high\": {:.4}, \"windows\": [{}]}}",
            self.median,
            self.low,
            self.high,
            samples.join(", ")
        )
    }
}

fn short(x: f64) -> String {
    if x >= 100.0 { format!("{x:.0}") } else { format!("{x:.1}") }
}
