//! Instruction counts of the hot paths, by valgrind's callgrind: deterministic where wall clock is not,
//! the same on any CPU of a kind. Each region runs its operation N and 2N times inside one marker
//! function, `instructions_region`, which callgrind alone counts (`--toggle-collect`); the difference over
//! N is the count of one operation, without the region's own constant costs.
//!
//! ```sh
//! cargo run --release -p packaging --bin instructions -- --record   # measure, write benchmarks/INSTRUCTIONS.md and instructions.json
//! cargo run --release -p packaging --bin instructions -- --check    # measure, fail if a count grew more than 10 % over the recorded one
//! ```
//! Run from the workspace root after `package-fmus` (the loop reads `dist/GyroscopeLoop.ssp`).

use clap::Parser;
use fractional::{MemoryChoice, MemoryFactory, Operator, SoeMethod};
use packaging::hot_paths::{self, CallPattern};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

#[derive(Parser)]
struct Arguments {
    /// Write the counts to benchmarks/ as the recorded ones.
    #[arg(long)]
    record: bool,
    /// Compare the counts with the recorded ones: exit 1 when one grew by more than 10 %.
    #[arg(long)]
    check: bool,
    /// Folder of the recorded figures.
    #[arg(long, default_value = "benchmarks")]
    out: PathBuf,
    /// (Internal: the process callgrind runs.) The region to run, and how many operations.
    #[arg(long, requires = "iterations")]
    region: Option<String>,
    #[arg(long)]
    iterations: Option<usize>,
}

/// How much a count may grow over the recorded one before the check fails.
const ALLOWED_GROWTH: f64 = 0.10;

/// The regions: name, what one operation is, the N of the smaller run.
const REGIONS: [(&str, &str, usize); 10] = [
    ("loop_step", "one step of the closed loop through the C ABI (cosim-master, FOSMC+STC, SoeGl)", 400),
    ("loop_step_balanced", "the same with the balanced memory design (memory = 4, SoeGlBalanced)", 400),
    (
        "plant_call_pattern",
        "the plant's calls in a step: fmi2SetReal of 5 inputs, fmi2DoStep, fmi2GetReal of 4 outputs",
        2000,
    ),
    (
        "feedthrough_call_pattern",
        "the same calls to the C Reference FMU Feedthrough (5 Real inputs set, 4 Real outputs got, by its 2 of each)",
        2000,
    ),
    (
        "controller_sample",
        "one controller sample: fmi2SetReal of 4 inputs, fmi2DoStep by sample_period, fmi2GetReal of u",
        400,
    ),
    ("soegl_step", "one SoeGl step of an order-1.5 operator (K modes as the controller designs them)", 4000),
    ("soegl_balanced_step", "the same with the balanced design for the same tolerance and horizon", 4000),
    ("get_real_one", "fmi2GetReal of one variable of the plant", 4000),
    (
        "first_run_fixed_cost",
        "the first Simulation::new of the loop in a process, from its SSP to its first row: unpack, load, design the \
         memory, instantiate, initialize",
        1,
    ),
    (
        "run_fixed_cost",
        "a later Simulation::new of the loop in the same process to its first row: the archives unpacked and the \
         design made by the first are reused",
        1,
    ),
];

/// The loop's SSP, as `package-fmus` writes it.
const SSP: &str = "dist/GyroscopeLoop.ssp";

/// The function callgrind counts in: `work` runs `n` operations. Kept out of line under this unmangled
/// name, which `--toggle-collect` matches.
#[inline(never)]
#[unsafe(no_mangle)]
pub fn instructions_region(work: &mut dyn FnMut(usize), n: usize) {
    work(n);
}

fn run_region(name: &str, n: usize) -> Result<(), String> {
    let ssp = Path::new(SSP);
    match name {
        "loop_step" | "loop_step_balanced" => {
            let settings: &[(&str, &str)] = if name == "loop_step" { &[] } else { &[hot_paths::BALANCED_MEMORY] };
            let mut lp = hot_paths::closed_loop_with(ssp, settings)?;
            let mut row = vec![0.0; lp.columns().len()];
            for _ in 0..10 {
                lp.advance(&mut row)?;
            }
            let mut failed = None;
            instructions_region(
                &mut |n| {
                    for _ in 0..n {
                        if let Err(e) = lp.advance(&mut row) {
                            failed = Some(e);
                        }
                        std::hint::black_box(&row);
                    }
                },
                n,
            );
            failed.map_or(Ok(()), Err)
        }
        "plant_call_pattern" | "get_real_one" | "feedthrough_call_pattern" | "controller_sample" => {
            let mut pattern = match name {
                "feedthrough_call_pattern" => CallPattern::feedthrough()?,
                "controller_sample" => CallPattern::controller(hot_paths::fmu_in(ssp, "FosmcStcController")?)?,
                _ => CallPattern::plant(hot_paths::fmu_in(ssp, "GyroscopePlant")?)?,
            };
            let one = name == "get_real_one";
            instructions_region(
                &mut |n| {
                    for _ in 0..n {
                        if one { pattern.get_one() } else { pattern.call() }
                    }
                },
                n,
            );
            Ok(())
        }
        "soegl_step" | "soegl_balanced_step" => {
            let method = if name == "soegl_step" { SoeMethod::Trapezoidal } else { SoeMethod::Balanced };
            let factory =
                MemoryFactory::new(0.5, MemoryChoice::SumOfExponentials { tolerance: 1e-9, horizon: 100_001, method })?;
            let mut op = Operator::new(1.5, &factory, 0)?;
            let h = 1e-4;
            for k in 0..1000 {
                op.step(libm::sin(k as f64 * h), h);
            }
            let mut sink = 0.0;
            instructions_region(
                &mut |n| {
                    for k in 0..n {
                        sink += op.step(k as f64 * 1e-7, h);
                    }
                },
                n,
            );
            std::hint::black_box(sink);
            Ok(())
        }
        "run_fixed_cost" | "first_run_fixed_cost" => {
            let mut failed = None;
            instructions_region(
                &mut |n| {
                    for _ in 0..n {
                        let started = hot_paths::closed_loop(ssp).and_then(|mut lp| {
                            let mut row = vec![0.0; lp.columns().len()];
                            lp.advance(&mut row)
                        });
                        if let Err(e) = started {
                            failed = Some(e);
                        }
                    }
                },
                n,
            );
            failed.map_or(Ok(()), Err)
        }
        other => Err(format!("no region '{other}'")),
    }
}

/// The instructions callgrind counted in the marker function when the region ran `n` operations.
fn count(name: &str, n: usize, folder: &Path) -> Result<u64, String> {
    let out = folder.join(format!("{name}.{n}.callgrind"));
    let me = std::env::current_exe().map_err(|e| e.to_string())?;
    let done = Command::new("valgrind")
        .args(["--tool=callgrind", "--collect-atstart=no", "--toggle-collect=instructions_region"])
        .arg(format!("--callgrind-out-file={}", out.display()))
        .arg(&me)
        .args(["--region", name, "--iterations", &n.to_string()])
        .output()
        .map_err(|e| format!("cannot run valgrind (packaging/bootstrap.sh installs it): {e}"))?;
    if !done.status.success() {
        return Err(format!("{name} under callgrind failed: {}", String::from_utf8_lossy(&done.stderr)));
    }
    let text = std::fs::read_to_string(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    totals(&text).ok_or_else(|| format!("{}: no totals line", out.display()))
}

/// The `totals:` (or `summary:`) line of a callgrind output file: its first event, Ir.
fn totals(text: &str) -> Option<u64> {
    text.lines()
        .find_map(|l| l.strip_prefix("totals:").or_else(|| l.strip_prefix("summary:")))
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|ir| ir.parse().ok())
}

/// The recorded counts: `"name": count` pairs of benchmarks/instructions.json.
fn recorded(path: &Path) -> Result<Vec<(String, f64)>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e} (record with --record)", path.display()))?;
    let counts = text.split("\"counts\"").nth(1).ok_or_else(|| format!("{}: no counts", path.display()))?;
    let body = &counts[counts.find('{').ok_or("no counts object")? + 1..counts.find('}').ok_or("no counts object")?];
    body.split(',')
        .filter(|p| !p.trim().is_empty())
        .map(|pair| {
            let (name, value) = pair.split_once(':').ok_or_else(|| format!("bad pair '{pair}'"))?;
            let value: f64 = value.trim().parse().map_err(|_| format!("bad count in '{pair}'"))?;
            Ok((name.trim().trim_matches('"').to_string(), value))
        })
        .collect()
}

fn main() {
    let a = Arguments::parse();
    if let (Some(region), Some(n)) = (&a.region, a.iterations) {
        if let Err(e) = run_region(region, n) {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
        return;
    }
    let folder = tempfile::tempdir().expect("a temporary folder");
    let mut measured = Vec::new();
    for (name, what, n) in REGIONS {
        // The first run's cost is the region's whole count: a process has one first run.
        let first_only = name == "first_run_fixed_cost";
        let counted = if first_only {
            count(name, 1, folder.path()).map(|one| (0, one))
        } else {
            count(name, n, folder.path()).and_then(|small| Ok((small, count(name, 2 * n, folder.path())?)))
        };
        let (small, large) = counted.unwrap_or_else(|e| {
            eprintln!("error: {e}");
            std::process::exit(2);
        });
        let per = (large as f64 - small as f64) / n as f64;
        println!("{name}: {per:.0} instructions ({what})");
        measured.push((name, what, per));
    }
    let json_path = a.out.join("instructions.json");
    if a.check {
        let recorded = recorded(&json_path).unwrap_or_else(|e| {
            eprintln!("error: {e}");
            std::process::exit(2)
        });
        let mut grown = Vec::new();
        for (name, _, per) in &measured {
            match recorded.iter().find(|(n, _)| n == name) {
                Some((_, before)) if *per > before * (1.0 + ALLOWED_GROWTH) => grown.push(format!(
                    "{name}: {per:.0} instructions, recorded {before:.0} (+{:.0} %)",
                    (per / before - 1.0) * 100.0
                )),
                Some(_) => {}
                None => grown.push(format!("{name}: no recorded count in {}", json_path.display())),
            }
        }
        if !grown.is_empty() {
            eprintln!(
                "instruction counts grew more than {:.0} % over benchmarks/instructions.json:",
                ALLOWED_GROWTH * 100.0
            );
            for g in &grown {
                eprintln!("  {g}");
            }
            eprintln!("a commit that changes them on purpose records them anew (--record) and says why");
            std::process::exit(1);
        }
        println!("every count within {:.0} % of the recorded one", ALLOWED_GROWTH * 100.0);
    }
    if a.record {
        let (cpu, commit) = (hot_paths::cpu(), hot_paths::commit());
        let mut json = format!("{{\n  \"cpu\": \"{cpu}\",\n  \"commit\": \"{commit}\",\n  \"counts\": {{\n");
        let body: Vec<String> = measured.iter().map(|(name, _, per)| format!("    \"{name}\": {per:.0}")).collect();
        let _ = write!(json, "{}\n  }}\n}}\n", body.join(",\n"));
        let mut md = String::from("# Instruction counts\n\n");
        let _ = writeln!(
            md,
            "Written by `cargo run --release -p packaging --bin instructions -- --record` at commit {commit} on {cpu}, \
             counted by valgrind's callgrind (instructions executed, Ir: the same on any CPU of the kind, unlike wall \
             clock). Each is the difference between runs of 2N and N operations, over N, but the first run's fixed \
             cost, which is the whole count of one. The exponential-sum memory takes its AVX form on a CPU with AVX, \
             and the controller's powers their AVX2 form on one with AVX2 (every x86_64 CPU of this kind has both, \
             and callgrind runs them; the bits are the same either way): the counts are for those. Callgrind runs \
             no AVX-512, so the memory's AVX-512 form, which a CPU that has it takes outside callgrind, is not \
             counted here. The test \
             command runs `instructions --check`, which fails when a count grows more than {:.0} % over this record.\n",
            ALLOWED_GROWTH * 100.0
        );
        md.push_str("| region | instructions | one operation |\n|---|---|---|\n");
        for (name, what, per) in &measured {
            let _ = writeln!(md, "| `{name}` | {per:.0} | {what} |");
        }
        std::fs::create_dir_all(&a.out).expect("the benchmarks folder");
        std::fs::write(&json_path, json).expect("benchmarks/instructions.json");
        std::fs::write(a.out.join("INSTRUCTIONS.md"), md).expect("benchmarks/INSTRUCTIONS.md");
        println!("wrote {} and INSTRUCTIONS.md", json_path.display());
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_totals_line_gives_the_count() {
        assert_eq!(super::totals("events: Ir\nsummary: 1234\ntotals: 1234\n"), Some(1234));
        assert_eq!(super::totals("events: Ir\n"), None);
    }
}
