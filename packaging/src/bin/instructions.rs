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
use cosim_master::ssp::Ssp;
use cosim_master::{Backend, Fmu, Options, Simulation};
use fractional::{MemoryChoice, MemoryFactory, Operator};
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
const REGIONS: [(&str, &str, usize); 6] = [
    ("loop_step", "one step of the closed loop through the C ABI (cosim-master, FOSMC+STC, SoeGl)", 400),
    (
        "plant_call_pattern",
        "the plant's calls in a step: fmi2SetReal of 5 inputs, fmi2DoStep, fmi2GetReal of 4 outputs",
        2000,
    ),
    (
        "controller_sample",
        "one controller sample: fmi2SetReal of 4 inputs, fmi2DoStep by sample_period, fmi2GetReal of u",
        400,
    ),
    ("soegl_step", "one SoeGl step of an order-1.5 operator (K modes as the controller designs them)", 4000),
    ("get_real_one", "fmi2GetReal of one variable of the plant", 4000),
    (
        "run_fixed_cost",
        "Simulation::new of the loop from its SSP (unpack, load, instantiate, initialize) to its first row",
        1,
    ),
];

fn ssp() -> Ssp {
    Ssp::open(Path::new("dist/GyroscopeLoop.ssp")).expect("dist/GyroscopeLoop.ssp (run package-fmus first)")
}

fn loop_options() -> Options {
    let mut options = Options::new(Backend::Fmi).with_sets(&["fosmc_stc"]);
    options.stop = Some(10.0);
    options
}

fn fmu(name: &str) -> Fmu {
    let bytes = ssp().entry(&format!("resources/{name}.fmu")).expect("the FMU in the SSP");
    Fmu::unpack(std::io::Cursor::new(bytes), name).expect("the FMU")
}

/// The function callgrind counts in: `work` runs `n` operations. Kept out of line under this unmangled
/// name, which `--toggle-collect` matches.
#[inline(never)]
#[unsafe(no_mangle)]
pub fn instructions_region(work: &mut dyn FnMut(usize), n: usize) {
    work(n);
}

fn run_region(name: &str, n: usize) -> Result<(), String> {
    match name {
        "loop_step" => {
            let mut lp = Simulation::new(&mut ssp(), &loop_options())?;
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
        "plant_call_pattern" | "get_real_one" => {
            let plant = fmu("GyroscopePlant");
            let s = plant.instantiate("instructions")?;
            s.initialize(0.0, None, &[])?;
            let vr = |names: &[&str]| {
                names.iter().map(|n| plant.description.value_reference(n)).collect::<Result<Vec<u32>, _>>()
            };
            let inputs = vr(&["u_x", "u_y", "E_x", "E_y", "Omega_z"])?;
            let outputs = vr(&["x", "y", "v_x", "v_y"])?;
            let (h, mut out, mut one) = (1e-4, [0.0; 4], [0.0]);
            let pattern = name == "plant_call_pattern";
            instructions_region(
                &mut |n| {
                    for k in 0..n {
                        if pattern {
                            let x = k as f64 * 1e-6;
                            s.set_real(&inputs, &[x, -x, 0.0, 0.0, 0.1]);
                            s.do_step(k as f64 * h, h);
                            s.get_real(&outputs, &mut out);
                        } else {
                            s.get_real(&outputs[..1], &mut one);
                        }
                    }
                },
                n,
            );
            std::hint::black_box((out, one));
            Ok(())
        }
        "controller_sample" => {
            let controller = fmu("FosmcStcController");
            let s = controller.instantiate("instructions")?;
            s.initialize(0.0, Some(10.0), &[])?;
            let vr = |names: &[&str]| {
                names.iter().map(|n| controller.description.value_reference(n)).collect::<Result<Vec<u32>, _>>()
            };
            let (inputs, u) = (vr(&["x", "y", "v_x", "v_y"])?, vr(&["u_x", "u_y"])?);
            let (h, mut out) = (1e-4, [0.0; 2]);
            instructions_region(
                &mut |n| {
                    for k in 0..n {
                        let x = 0.5 + k as f64 * 1e-6;
                        s.set_real(&inputs, &[x, x, 0.0, 0.0]);
                        s.do_step(k as f64 * h, h);
                        s.get_real(&u, &mut out);
                    }
                },
                n,
            );
            std::hint::black_box(out);
            Ok(())
        }
        "soegl_step" => {
            let factory =
                MemoryFactory::new(0.5, MemoryChoice::SumOfExponentials { tolerance: 1e-9, horizon: 100_001 })?;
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
        "run_fixed_cost" => {
            let mut failed = None;
            instructions_region(
                &mut |n| {
                    for _ in 0..n {
                        let started = Simulation::new(&mut ssp(), &loop_options()).and_then(|mut lp| {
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

fn cpu() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

fn commit() -> String {
    Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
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
        let (small, large) = match (count(name, n, folder.path()), count(name, 2 * n, folder.path())) {
            (Ok(s), Ok(l)) => (s, l),
            (Err(e), _) | (_, Err(e)) => {
                eprintln!("error: {e}");
                std::process::exit(2);
            }
        };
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
        let (cpu, commit) = (cpu(), commit());
        let mut json = format!("{{\n  \"cpu\": \"{cpu}\",\n  \"commit\": \"{commit}\",\n  \"counts\": {{\n");
        let body: Vec<String> = measured.iter().map(|(name, _, per)| format!("    \"{name}\": {per:.0}")).collect();
        let _ = write!(json, "{}\n  }}\n}}\n", body.join(",\n"));
        let mut md = String::from("# Instruction counts\n\n");
        let _ = writeln!(
            md,
            "Written by `cargo run --release -p packaging --bin instructions -- --record` at commit {commit} on {cpu}, \
             counted by valgrind's callgrind (instructions executed, Ir: the same on any CPU of the kind, unlike wall \
             clock). Each is the difference between runs of 2N and N operations, over N. The test command runs \
             `instructions --check`, which fails when a count grows more than {:.0} % over this record.\n",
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
