//! The `cosim-master` command line, for the program that links the catalog's models (the composition
//! root's `cosim-master` binary), which calls [`main`].

use crate::catalog::Catalog;
use crate::ssp::Ssp;
use crate::{Backend, Coupling, Options, Simulation};
use clap::{Parser, ValueEnum};
use std::io::Write;
use std::path::PathBuf;

#[derive(Clone, Copy, ValueEnum)]
enum Format {
    /// Comma-separated text, one row per communication point.
    Csv,
    /// The CSV header, a `diverged_at` line, then the rows as little-endian f64 (exact, for programs).
    Binary,
}

#[derive(Clone, Copy, ValueEnum)]
enum BackendArg {
    /// The FMU binaries of the SSP through their C ABI.
    Fmi,
    /// The same models called directly in this process.
    Direct,
}

/// Runs the system of an SSP archive (by default the gyroscope loop) and writes its trace as CSV.
#[derive(Parser)]
#[command(name = "cosim-master")]
struct Arguments {
    #[arg(long, default_value = "dist/GyroscopeLoop.ssp")]
    ssp: PathBuf,
    /// A parameter set of the SSP (resources/<name>.ssv), applied after those the SSD binds; repeatable.
    #[arg(long = "parameter-set", value_name = "NAME")]
    parameter_sets: Vec<String>,
    /// A parameter, as element.variable=value, applied last; repeatable.
    #[arg(long = "set", value_parser = parse_pair, value_name = "ELEMENT.VARIABLE=VALUE")]
    sets: Vec<(String, String)>,
    /// Communication step (default: the SSP's).
    #[arg(long)]
    step: Option<f64>,
    /// Stop time (default: the SSP's).
    #[arg(long)]
    stop: Option<f64>,
    #[arg(long, value_enum, default_value = "fmi")]
    backend: BackendArg,
    /// Jacobi coupling: every output read before any input is set.
    #[arg(long)]
    jacobi: bool,
    /// List the SSP's parameter sets and stop.
    #[arg(long)]
    list: bool,
    /// File to write the trace to (default: standard output).
    #[arg(long)]
    out: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "csv")]
    format: Format,
}

fn parse_pair(text: &str) -> Result<(String, String), String> {
    let (name, value) = text.split_once('=').ok_or("expected element.variable=value")?;
    Ok((name.to_string(), value.to_string()))
}

/// Parses the process's arguments and runs; `catalog` serves `--backend direct`.
pub fn main(catalog: Catalog) {
    let a = Arguments::parse();
    let run = || -> Result<(), String> {
        let mut ssp = Ssp::open(&a.ssp)?;
        if a.list {
            for name in ssp.parameter_set_names() {
                println!("{name}");
            }
            return Ok(());
        }
        let backend = match a.backend {
            BackendArg::Fmi => Backend::Fmi,
            BackendArg::Direct => Backend::Direct(catalog),
        };
        let mut options = Options::new(backend);
        options.coupling = if a.jacobi { Coupling::Jacobi } else { Coupling::GaussSeidel };
        options.parameter_sets = a.parameter_sets.clone();
        options.overrides = a.sets.clone();
        options.step = a.step;
        options.stop = a.stop;
        let started = std::time::Instant::now();
        let mut simulation = Simulation::new(&mut ssp, &options)?;
        let n = simulation.steps();
        let trace = simulation.run()?;
        let seconds = started.elapsed().as_secs_f64();
        eprintln!("{n} co-simulation steps in {seconds:.3} s ({:.0} ns per step)", seconds * 1e9 / n.max(1) as f64);
        if let Some(t) = trace.diverged_at {
            eprintln!("stopped at t = {t}: a value left the finite numbers or exceeded 1e12");
        }
        let bytes = match a.format {
            Format::Csv => trace.csv().into_bytes(),
            Format::Binary => trace.binary(),
        };
        match &a.out {
            Some(out) => std::fs::write(out, bytes).map_err(|e| format!("cannot write {}: {e}", out.display()))?,
            None => std::io::stdout().write_all(&bytes).map_err(|e| format!("cannot write the trace: {e}"))?,
        }
        Ok(())
    };
    if let Err(message) = run() {
        eprintln!("error: {message}");
        std::process::exit(1);
    }
}
