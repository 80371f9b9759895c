//! The `cosim-master` command line, for the program that links the catalog's models (the composition
//! root's `cosim-master` binary), which calls [`main`].

use crate::archive::Limits;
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
    /// Communication step, positive and finite (default: the SSP's); it must divide the run.
    #[arg(long, value_parser = positive, allow_hyphen_values = true)]
    step: Option<f64>,
    /// Stop time, finite and not negative (default: the SSP's).
    #[arg(long, value_parser = not_negative, allow_hyphen_values = true)]
    stop: Option<f64>,
    /// Raise the limit of the bytes an archive of the SSP may unpack to, per entry and in all (default 256
    /// MiB an entry, 1 GiB an archive).
    #[arg(long, value_name = "MIB", value_parser = clap::value_parser!(u64).range(1..=1 << 20))]
    max_unpacked_mib: Option<u64>,
    /// Raise the limit of the memory the run's trace may take (default 4096 MiB).
    #[arg(long, value_name = "MIB", value_parser = clap::value_parser!(u64).range(1..=1 << 24))]
    max_trace_mib: Option<u64>,
    #[arg(long, value_enum, default_value = "fmi")]
    backend: BackendArg,
    /// Jacobi coupling: every output read before any input is set.
    #[arg(long)]
    jacobi: bool,
    /// FMI 3: allow early return; a unit that returns early at its own instant (the controller at its
    /// samples) makes that time a communication point, and the others step to it.
    #[arg(long)]
    early_return: bool,
    /// List the SSP's parameter sets and stop.
    #[arg(long)]
    list: bool,
    /// File to write the trace to (default: standard output).
    #[arg(long)]
    out: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "csv")]
    format: Format,
    /// The columns of the trace, in this order (default: all): a sweep that reads five of the sixteen
    /// moves and parses a third of the numbers. The run still stops where any value diverges.
    #[arg(long, value_delimiter = ',', value_name = "NAME,...")]
    columns: Option<Vec<String>>,
    /// Run the cases read from standard input, one per line, answering each on standard output (see
    /// `serve`): one process for many runs, which unpacks the archives once.
    #[arg(long, conflicts_with_all = ["out", "list"])]
    serve: bool,
}

impl Arguments {
    fn limits(&self) -> Limits {
        self.max_unpacked_mib.map_or(Limits::DEFAULT, Limits::with_total_mib)
    }
}

fn number(text: &str) -> Result<f64, String> {
    let x: f64 = text.trim().parse().map_err(|_| format!("'{text}' is not a number"))?;
    if x.is_finite() { Ok(x) } else { Err(format!("{text} is not finite")) }
}

fn positive(text: &str) -> Result<f64, String> {
    let x = number(text)?;
    if x > 0.0 { Ok(x) } else { Err(format!("{text} is not positive")) }
}

fn not_negative(text: &str) -> Result<f64, String> {
    let x = number(text)?;
    if x >= 0.0 { Ok(x) } else { Err(format!("{text} is negative")) }
}

fn parse_pair(text: &str) -> Result<(String, String), String> {
    let (name, value) = text.split_once('=').ok_or("expected element.variable=value")?;
    Ok((name.to_string(), value.to_string()))
}

/// Parses the process's arguments and runs; `catalog` serves `--backend direct`.
pub fn main(catalog: Catalog) {
    let a = Arguments::parse();
    crate::archive::remove_folders_at_signals();
    let outcome = if a.serve { serve(&a, catalog) } else { run_once(&a, catalog) };
    // Unpacked archives are kept for further runs in a process; `exit` need not run the thread's
    // destructors, which remove their folders.
    crate::unit::forget_unpacked();
    if let Err(message) = outcome {
        // A failed run leaves no partial trace behind.
        if let Some(path) = &a.out {
            let _ = std::fs::remove_file(path);
        }
        eprintln!("error: {message}");
        std::process::exit(1);
    }
}

fn run_once(a: &Arguments, catalog: Catalog) -> Result<(), String> {
    // The output is checked (made) before the run, not found out after it.
    let mut out = match &a.out {
        Some(path) => Some(std::fs::File::create(path).map_err(|e| format!("cannot write {}: {e}", path.display()))?),
        None => None,
    };
    let mut ssp = Ssp::open_within(&a.ssp, a.limits())?;
    if a.list {
        for name in ssp.parameter_set_names() {
            println!("{name}");
        }
        return Ok(());
    }
    let started = std::time::Instant::now();
    let (n, bytes) = simulate(a, catalog, &mut ssp)?;
    let seconds = started.elapsed().as_secs_f64();
    eprintln!("{n} co-simulation steps in {seconds:.3} s ({:.0} ns per step)", seconds * 1e9 / n.max(1) as f64);
    match &mut out {
        Some(file) => file.write_all(&bytes).map_err(|e| format!("cannot write the trace: {e}")),
        None => std::io::stdout().write_all(&bytes).map_err(|e| format!("cannot write the trace: {e}")),
    }
}

/// One run as the arguments say: its number of steps and its trace in their format.
fn simulate(a: &Arguments, catalog: Catalog, ssp: &mut Ssp) -> Result<(usize, Vec<u8>), String> {
    let backend = match a.backend {
        BackendArg::Fmi => Backend::Fmi,
        BackendArg::Direct => Backend::Direct(catalog),
    };
    let mut options = Options::new(backend);
    options.coupling = if a.jacobi { Coupling::Jacobi } else { Coupling::GaussSeidel };
    options.early_return = a.early_return;
    options.parameter_sets = a.parameter_sets.clone();
    options.overrides = a.sets.clone();
    options.step = a.step;
    options.stop = a.stop;
    options.limits = a.limits();
    options.columns = a.columns.clone();
    if let Some(mib) = a.max_trace_mib {
        options.max_trace_bytes = mib << 20;
    }
    let mut simulation = Simulation::new(ssp, &options)?;
    let n = simulation.steps();
    let trace = simulation.run()?;
    if let Some(t) = trace.diverged_at
        && !a.serve
    {
        eprintln!("stopped at t = {t}: a value left the finite numbers or exceeded 1e12");
    }
    let bytes = match a.format {
        Format::Csv => trace.csv().into_bytes(),
        Format::Binary => trace.binary(),
    };
    Ok((n, bytes))
}

/// Runs one case per line of standard input, each line the arguments of one run separated by tabs
/// (those given on the command line apply first; the SSP is the command line's), and answers each on
/// standard output with `ok <length>` and that many bytes of its trace, or `error <message>`, one line.
/// The archives are unpacked and loaded once, and the FMUs' libraries keep what they computed (the
/// memory designs) for the runs after: a sweep's worker keeps one such process for all its runs.
fn serve(a: &Arguments, catalog: Catalog) -> Result<(), String> {
    let base: Vec<String> = std::env::args().skip(1).collect();
    let mut stdout = std::io::stdout().lock();
    for line in std::io::stdin().lines() {
        let line = line.map_err(|e| format!("cannot read a case: {e}"))?;
        let args = base.iter().map(String::as_str).chain(line.split('\t').filter(|s| !s.is_empty()));
        let answer = Arguments::try_parse_from(std::iter::once("cosim-master").chain(args))
            .map_err(|e| e.to_string())
            .and_then(|case| {
                if case.ssp != a.ssp || case.out.is_some() || case.list {
                    return Err("a served case names no other SSP, output or listing".into());
                }
                simulate(&case, catalog, &mut Ssp::open_within(&case.ssp, case.limits())?)
            });
        let written = match answer {
            Ok((_, bytes)) => writeln!(stdout, "ok {}", bytes.len()).and_then(|()| stdout.write_all(&bytes)),
            Err(message) => writeln!(stdout, "error {}", message.replace('\n', " ").trim()),
        };
        written.and_then(|()| stdout.flush()).map_err(|e| format!("cannot answer: {e}"))?;
    }
    Ok(())
}
