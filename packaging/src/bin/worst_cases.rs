//! The worst cases of time and memory a single call can take for an accepted input, written to
//! `benchmarks/WORST_CASES.md`: the exponential-sum memory design at the longest horizon, controller
//! initialization at the memory limits, and FMU-state restore. Run from the workspace root after
//! `cargo run --release -p packaging`: `cargo run --release -p packaging --bin worst_cases`.

use cosim_master::unit::Fmu;
use fmi2_host::{Slave, heap_in_use};
use fmi2_types::{fmi2FMUstate, fmi2Status};
use fmu_controller::{MAX_DESIGN_HORIZON, MAX_FULL_SAMPLES, MAX_SHORT_LENGTH};
use std::fmt::Write as _;
use std::time::Instant;

fn seconds<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let start = Instant::now();
    let value = f();
    (value, start.elapsed().as_secs_f64())
}

fn check(s: &Slave, what: &str, status: fmi2Status) {
    assert_eq!(status, fmi2Status::OK, "{what}: {}", s.last_message());
}

const HEAP_COUNTERS: &str = "the heap is measured by glibc's counters: run worst_cases on Linux";

/// Seconds of fmi2ExitInitializationMode and the heap the instance then holds, for the given stop time
/// and integer settings (memory, memory_length).
fn initialization(fmu: &Fmu, stop: f64, integers: &[(&str, i32)]) -> (f64, usize) {
    let before = heap_in_use().expect(HEAP_COUNTERS);
    let s = fmu.instantiate("worst").unwrap();
    check(&s, "setup", s.setup_experiment(0.0, Some(stop)));
    check(&s, "enter", s.enter_initialization_mode());
    for (name, k) in integers {
        let vr = fmu.description.value_reference(name).unwrap();
        check(&s, name, s.set_integer(&[vr], &[*k]));
    }
    let (status, time) = seconds(|| s.exit_initialization_mode());
    check(&s, "exit", status);
    check(&s, "step", s.do_step(0.0, 1e-4));
    (time, heap_in_use().expect(HEAP_COUNTERS).saturating_sub(before))
}

/// Seconds of one fmi2DeSerializeFMUstate + fmi2SetFMUstate of a state after `steps` steps (best of 5).
fn restore(fmu: &Fmu, steps: usize) -> (f64, usize) {
    let s = fmu.instantiate("restore").unwrap();
    check(&s, "setup", s.setup_experiment(0.0, Some(10.0)));
    check(&s, "enter", s.enter_initialization_mode());
    check(&s, "exit", s.exit_initialization_mode());
    for k in 0..steps {
        check(&s, "step", s.do_step(k as f64 * 1e-4, 1e-4));
    }
    let mut state: fmi2FMUstate = std::ptr::null_mut();
    check(&s, "get", s.get_fmu_state(&mut state));
    let bytes = s.serialize(state).unwrap();
    let best = (0..5)
        .map(|_| {
            let other = fmu.instantiate("into").unwrap();
            let mut restored: fmi2FMUstate = std::ptr::null_mut();
            let (_, time) = seconds(|| {
                check(&other, "deserialize", other.deserialize(&bytes, &mut restored));
                check(&other, "set", other.set_fmu_state(restored));
            });
            check(&other, "free", other.free_fmu_state(&mut restored));
            time
        })
        .fold(f64::MAX, f64::min);
    check(&s, "free", s.free_fmu_state(&mut state));
    (best, bytes.len())
}

fn main() {
    let mut md = String::new();
    writeln!(md, "# Worst cases of one call\n\nWritten by `cargo run --release -p packaging --bin worst_cases` on this machine (2 cores); \
        wall-clock seconds of one run each, so a shared machine adds noise upward.\n").unwrap();

    writeln!(md, "## Exponential-sum memory design at the longest horizon ({MAX_DESIGN_HORIZON} samples)\n").unwrap();
    writeln!(md, "The design any experiment longer than the horizon gets. Kernel order q = mu - 2; tolerance is `memory_tolerance`.\n").unwrap();
    writeln!(md, "SoeGl's trapezoidal design (memory = 2) and SoeGlBalanced's (memory = 4), each with its seconds, modes and error.\n").unwrap();
    writeln!(
        md,
        "| q | tolerance | seconds | modes K | measured l1 error | balanced: seconds | modes K | measured l1 error |\n\
         |---|---|---|---|---|---|---|---|"
    )
    .unwrap();
    let mut worst: f64 = 0.0;
    for q in [1e-6, 0.01, 0.5, 0.99, 0.999999] {
        // The declared range of memory_tolerance; q spans the declared range of mu - 2.
        for tolerance in [1e-12, 1e-9, 1e-6, 1e-2] {
            write!(md, "| {q} | {tolerance:e} |").unwrap();
            for method in [fractional::SoeMethod::Trapezoidal, fractional::SoeMethod::Balanced] {
                let (design, time) =
                    seconds(|| fractional::SoeDesign::with_method(q, tolerance, MAX_DESIGN_HORIZON, method));
                worst = worst.max(time);
                match design {
                    Ok(d) if d.method == method => {
                        write!(md, " {time:.3} | {} | {:.2e} |", d.modes.len(), d.weight_error)
                    }
                    Ok(d) => write!(
                        md,
                        " {time:.3} | {} (no smaller cut: the trapezoidal design) | {:.2e} |",
                        d.modes.len(),
                        d.weight_error
                    ),
                    Err(_) => write!(md, " {time:.3} | refused (no design of at most 256 modes) | |"),
                }
                .unwrap();
            }
            md.push('\n');
        }
    }
    writeln!(
        md,
        "\nLongest: {worst:.2} s. Each distinct setting is designed once per loaded library and then reused.\n"
    )
    .unwrap();

    let controller =
        Fmu::open(std::path::Path::new("dist/FosmcStcController.fmu")).expect("dist/FosmcStcController.fmu");
    let plant = Fmu::open(std::path::Path::new("dist/GyroscopePlant.fmu")).expect("dist/GyroscopePlant.fmu");
    writeln!(md, "## Controller initialization at the limits (through the C ABI)\n").unwrap();
    writeln!(md, "| case | fmi2ExitInitializationMode [s] | heap held by the instance [MB] |\n|---|---|---|").unwrap();
    let longest_full = (MAX_FULL_SAMPLES - 2) as f64 * 1e-4;
    // (what, stop time, the controller's Integer parameters)
    type Case = (&'static str, f64, Vec<(&'static str, i32)>);
    let cases: [Case; 7] = [
        ("SoeGl, stop 1e6 (capped horizon), first in the process", 1e6, vec![]),
        ("SoeGl, stop 1e6, same settings again (design reused)", 1e6, vec![]),
        ("SoeGl, paper's T = 10", 10.0, vec![]),
        ("SoeGlBalanced, stop 1e6 (capped horizon)", 1e6, vec![("memory", 4)]),
        ("SoeGlBalanced, paper's T = 10", 10.0, vec![("memory", 4)]),
        ("FullGl at its limit of 1e6 samples", longest_full, vec![("memory", 1)]),
        (
            "ShortMemory at its limit of 1e6 samples",
            10.0,
            vec![("memory", 3), ("memory_length", MAX_SHORT_LENGTH as i32)],
        ),
    ];
    for (name, stop, integers) in &cases {
        let (time, heap) = initialization(&controller, *stop, integers);
        writeln!(md, "| {name} | {time:.4} | {:.3} |", heap as f64 / 1e6).unwrap();
    }

    writeln!(md, "\n## FMU-state restore (fmi2DeSerializeFMUstate + fmi2SetFMUstate, best of 5)\n").unwrap();
    writeln!(md, "| FMU | state after | bytes | ms |\n|---|---|---|---|").unwrap();
    for (name, fmu) in [("FosmcStcController (SoeGl, T = 10)", &controller), ("GyroscopePlant", &plant)] {
        let (time, size) = restore(fmu, 10_000);
        writeln!(md, "| {name} | 10,000 steps | {size} | {:.3} |", time * 1e3).unwrap();
    }
    writeln!(md, "\nBefore the design cache, each restore of the controller redesigned its memory (53 ms at the defaults, as issue 10 measured).").unwrap();
    std::fs::write("benchmarks/WORST_CASES.md", &md).unwrap();
    print!("{md}");
}
