use clap::Parser;
use cosim_master::{FmuPaths, LoopConfig, NativeLoop, csv};
use std::path::PathBuf;

/// Runs the closed loop of GyroscopePlant.fmu and FosmcStcController.fmu through their C ABI.
#[derive(Parser)]
struct Arguments {
    #[command(flatten)]
    fmus: FmuPaths,
    /// 1 = FOSMC, 2 = FOSMC+STC.
    #[arg(long, default_value_t = 2)]
    mode: i32,
    #[arg(long, default_value_t = 1e-4)]
    step: f64,
    #[arg(long, default_value_t = 10.0)]
    stop: f64,
    /// 1 FullGl, 2 SoeGl, 3 ShortMemory (default: the FMU's).
    #[arg(long)]
    memory: Option<i32>,
    /// Amplitude a of E = a [sin t, cos t].
    #[arg(long, default_value_t = 0.0)]
    disturbance: f64,
    /// CSV file to write.
    #[arg(long)]
    out: Option<PathBuf>,
}

fn main() {
    let a = Arguments::parse();
    let run = || -> Result<(), String> {
        let (plant, controller) = a.fmus.open()?;
        let mut config = LoopConfig::paper(a.mode, a.step, a.stop);
        config.memory = a.memory;
        config.disturbance_amplitude = a.disturbance;
        let started = std::time::Instant::now();
        let mut lp = NativeLoop::new(&plant, &controller, &config)?;
        let n = lp.steps();
        let mut rows = Vec::with_capacity(n + 1);
        for _ in 0..=n {
            rows.push(lp.advance()?);
        }
        let seconds = started.elapsed().as_secs_f64();
        eprintln!("{n} co-simulation steps in {seconds:.3} s ({:.0} ns per step)", seconds * 1e9 / n.max(1) as f64);
        if let Some(out) = &a.out {
            std::fs::write(out, csv(&rows)).map_err(|e| format!("cannot write {}: {e}", out.display()))?;
        }
        Ok(())
    };
    if let Err(message) = run() {
        eprintln!("error: {message}");
        std::process::exit(1);
    }
}
