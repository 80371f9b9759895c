use clap::Parser;
use closed_loop::{Coupling, Scenario};

/// Runs plant and controller in one process, the models called directly, and writes the trace as CSV.
#[derive(Parser)]
struct Arguments {
    /// 1 = FOSMC, 2 = FOSMC+STC.
    #[arg(long, default_value_t = 2)]
    mode: i32,
    #[arg(long, default_value_t = 1e-4)]
    step: f64,
    #[arg(long, default_value_t = 10.0)]
    stop: f64,
    /// Amplitude a of E = a [sin t, cos t].
    #[arg(long, default_value_t = 0.0)]
    disturbance: f64,
    #[arg(long, default_value_t = 1.0)]
    stiffness_scale: f64,
    #[arg(long, default_value_t = 1.0)]
    damping_scale: f64,
    /// Jacobi coupling: u_k from the measurement of t_(k-1).
    #[arg(long)]
    jacobi: bool,
    /// Evaluate D^mu e from past samples only.
    #[arg(long)]
    explicit: bool,
    /// Memory of the fractional operators: 1 FullGl, 2 SoeGl, 3 ShortMemory (default: the FMU's, SoeGl).
    #[arg(long)]
    memory: Option<i32>,
    /// Window of ShortMemory in samples.
    #[arg(long)]
    memory_length: Option<i32>,
    /// Controller parameter, as name=value; repeatable.
    #[arg(long = "set", value_parser = parse_pair)]
    sets: Vec<(String, f64)>,
    /// CSV file to write (default: standard output).
    #[arg(long)]
    out: Option<std::path::PathBuf>,
}

fn parse_pair(text: &str) -> Result<(String, f64), String> {
    let (name, value) = text.split_once('=').ok_or("expected name=value")?;
    Ok((name.to_string(), value.parse().map_err(|e| format!("{value}: {e}"))?))
}

fn main() {
    let a = Arguments::parse();
    let scenario = Scenario {
        mode: a.mode,
        step: a.step,
        stop: a.stop,
        disturbance_amplitude: a.disturbance,
        stiffness_scale: a.stiffness_scale,
        damping_scale: a.damping_scale,
        coupling: if a.jacobi { Coupling::Jacobi } else { Coupling::GaussSeidel },
        controller_reals: a.sets,
        implicit: !a.explicit,
        memory: a.memory,
        memory_length: a.memory_length,
    };
    match closed_loop::run(&scenario) {
        Ok(trace) => {
            let csv = trace.csv();
            match a.out {
                Some(path) => std::fs::write(&path, csv).unwrap_or_else(|e| {
                    eprintln!("error: cannot write {}: {e}", path.display());
                    std::process::exit(1)
                }),
                None => print!("{csv}"),
            }
        }
        Err(message) => {
            eprintln!("error: {message}");
            std::process::exit(1);
        }
    }
}
