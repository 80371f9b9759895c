//! Benchmarks of the fractional operators and of the closed loop through the native master, written to
//! `benchmarks/RESULTS.md` and `benchmarks/results.json`. Run from the workspace root after
//! `cargo run --release -p packaging`: `cargo run --release -p packaging --bin bench`.

use clap::Parser;
use cosim_master::ssp::Ssp;
use cosim_master::{Backend, Fmu, Options, Simulation};
use fractional::{GlMemory, MemoryChoice, MemoryFactory, Operator, SoeMethod};
use packaging::hot_paths::{Spread, thread_cpu_seconds};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Windows timed of each operator and runs of each loop: their median and spread are reported.
const WINDOWS: usize = 5;

#[derive(Parser)]
struct Arguments {
    /// The SSP of the loop, as `package-fmus` writes it.
    #[arg(long, default_value = "dist/GyroscopeLoop.ssp")]
    ssp: PathBuf,
    /// Folder the results go to.
    #[arg(long, default_value = "benchmarks")]
    out: PathBuf,
    /// Python with fmpy, for the fmpy timing (skipped with a note when missing).
    #[arg(long, default_value = ".venv/bin/python")]
    python: PathBuf,
}

struct OperatorRow {
    method: &'static str,
    alpha: f64,
    n: usize,
    ns_per_step: Spread,
    steps_timed: usize,
    state_bytes: usize,
}

fn state_bytes(op: &Operator) -> usize {
    match op.kernel() {
        GlMemory::Full(m) => 8 * (2 * m.history().len() + 2),
        GlMemory::Soe(m) => 8 * (m.to_numbers().len()) + 24 * m.design().modes.len(),
        GlMemory::Short(m) => 8 * (2 * m.length() + 2),
    }
}

fn signal(k: usize, h: f64) -> f64 {
    let t = k as f64 * h;
    (3.0 * t).sin() + 0.5 * (7.3 * t).cos()
}

/// Fills the operator with n samples, then times `window` more steps.
fn time_operator(method: &'static str, choice: MemoryChoice, alpha: f64, n: usize, window: usize) -> OperatorRow {
    let h = 1e-4;
    let factory = MemoryFactory::new(alpha - alpha.floor(), choice).expect("design");
    let mut sink = 0.0;
    let mut op = match choice {
        // Full memory: stepping to n would cost O(n^2); the history is filled directly.
        MemoryChoice::Full => fill_full(alpha, &factory, n, window, h),
        _ => {
            let mut op = Operator::new(alpha, &factory, n + WINDOWS * window + 1).expect("operator");
            for k in 0..n {
                sink += op.step(signal(k, h), h);
            }
            op
        }
    };
    // Five windows in a row, thread CPU time: their median and spread.
    let mut windows = Vec::new();
    for repeat in 0..WINDOWS {
        let first = n + repeat * window;
        let started = thread_cpu_seconds();
        for k in first..first + window {
            sink += op.step(signal(k, h), h);
        }
        windows.push((thread_cpu_seconds() - started) * 1e9 / window as f64);
    }
    std::hint::black_box(sink);
    OperatorRow {
        method,
        alpha,
        n,
        ns_per_step: Spread::of(windows),
        steps_timed: window,
        state_bytes: state_bytes(&op),
    }
}

/// A full-memory operator holding n samples, made without evaluating the O(n) sums on the way.
fn fill_full(alpha: f64, factory: &MemoryFactory, n: usize, window: usize, h: f64) -> Operator {
    let mut op = Operator::new(alpha, factory, 0).expect("operator");
    let window = WINDOWS * window;
    // The same differences the operator would push.
    let m = alpha.floor() as usize;
    let mut history = Vec::with_capacity(n + window + 1);
    let mut previous = [0.0; 3];
    for k in 0..n {
        let x = signal(k, h);
        let input = if k < m {
            0.0
        } else {
            match m {
                0 => x,
                1 => x - previous[0],
                _ => x - 2.0 * previous[0] + previous[1],
            }
        };
        history.push(input);
        previous = [x, previous[0], previous[1]];
    }
    op.preload_full(history, previous, n, n + window + 1);
    op
}

struct LoopRow {
    memory: &'static str,
    n: usize,
    ns_per_step: Option<Spread>,
    note: String,
}

fn time_loop(ssp: &mut Ssp, memory: i32, n: usize) -> Result<f64, String> {
    let stop = 10.0;
    let mut options = Options::new(Backend::Fmi).with_sets(&["fosmc_stc"]);
    options.step = Some(stop / n as f64);
    options.stop = Some(stop);
    options.overrides.push(("controller.memory".into(), memory.to_string()));
    let mut lp = Simulation::new(ssp, &options)?;
    let mut row = vec![0.0; lp.columns().len()];
    let started = thread_cpu_seconds();
    for _ in 0..=n {
        lp.advance(&mut row)?;
        std::hint::black_box(&row);
    }
    Ok((thread_cpu_seconds() - started) * 1e9 / n as f64)
}

/// The plant alone through its C ABI: a new u every step, as in the loop.
fn time_plant_step(plant: &Fmu, step: f64, n: usize) -> Result<f64, String> {
    let slave = plant.instantiate("plant-bench")?;
    slave.initialize(0.0, None, &[])?;
    let u = [plant.description.value_reference("u_x")?, plant.description.value_reference("u_y")?];
    let started = thread_cpu_seconds();
    for k in 0..n {
        let t = k as f64 * step;
        slave.set_real(&u, &[(3.0 * t).sin(), (2.0 * t).cos()]);
        if slave.do_step(t, step) != fmi2_framework::types::fmi2Status::OK {
            return Err(slave.last_message());
        }
    }
    Ok((thread_cpu_seconds() - started) * 1e9 / n as f64)
}

fn fmpy_timing(python: &PathBuf, n: usize) -> Result<f64, String> {
    let script = format!(
        "import time; from cosim.closed_loop import Scenario, run\n\
         s = Scenario('bench', ['fosmc_stc'], step=10.0 / {n}, stop=10.0)\n\
         t = time.perf_counter(); run(s); print((time.perf_counter() - t) * 1e9 / {n})"
    );
    let output = std::process::Command::new(python)
        .args(["-c", &script])
        .output()
        .map_err(|e| format!("cannot run {}: {e}", python.display()))?;
    if !output.status.success() {
        return Err(String::from_utf8_lossy(&output.stderr).into_owned());
    }
    String::from_utf8_lossy(&output.stdout).trim().parse().map_err(|e| format!("{e}"))
}

fn main() {
    let a = Arguments::parse();
    let machine = packaging::hot_paths::cpu();

    let mut operators = Vec::new();
    for alpha in [0.5, 1.5, 2.5] {
        for n in [1_000usize, 10_000, 100_000, 1_000_000] {
            let soe = MemoryChoice::SumOfExponentials {
                tolerance: 1e-9,
                horizon: n + 600_000,
                method: SoeMethod::Trapezoidal,
            };
            operators.push(time_operator("SoeGl (eps 1e-9)", soe, alpha, n, 200_000));
            operators.push(time_operator(
                "ShortMemory (L = 10^4)",
                MemoryChoice::Short { length: 10_000 },
                alpha,
                n,
                20_000,
            ));
            let window = if n >= 100_000 { 200 } else { 2_000 };
            operators.push(time_operator("FullGl", MemoryChoice::Full, alpha, n, window));
        }
    }

    let mut ssp = Ssp::open(&a.ssp).expect("the SSP of the loop");
    let plant_bytes = ssp.entry("resources/GyroscopePlant.fmu").expect("the plant in the SSP");
    let plant = Fmu::unpack(std::io::Cursor::new(plant_bytes), "GyroscopePlant.fmu").expect("the plant FMU");
    let mut loops = Vec::new();
    for n in [100_000usize, 1_000_000] {
        let runs = if n <= 100_000 { WINDOWS } else { 3 };
        let soe = Spread::of((0..runs).map(|_| time_loop(&mut ssp, 2, n).expect("SoeGl loop")).collect());
        loops.push(LoopRow { memory: "SoeGl", n, ns_per_step: Some(soe.clone()), note: format!("{runs} runs") });
        if n <= 100_000 {
            let full = time_loop(&mut ssp, 1, n).expect("FullGl loop");
            loops.push(LoopRow {
                memory: "FullGl",
                n,
                ns_per_step: Some(Spread::of(vec![full])),
                note: "1 run".into(),
            });
        } else {
            // Six order-0.5 sums whose length grows to n: their mean cost is that at n / 2.
            let half = time_operator("FullGl", MemoryChoice::Full, 0.5, n / 2, 200).ns_per_step.median;
            let estimate = soe.median + 6.0 * half;
            loops.push(LoopRow {
                memory: "FullGl",
                n,
                ns_per_step: None,
                note: format!(
                    "not run: estimated {:.0} ns per step (SoeGl loop + 6 full sums at n/2), {:.1} h for T = 10",
                    estimate,
                    estimate * n as f64 / 3.6e12
                ),
            });
        }
    }
    let plant_step =
        Spread::of((0..WINDOWS).map(|_| time_plant_step(&plant, 1e-4, 1_000_000).expect("plant steps")).collect());
    let fmpy: Vec<(usize, Result<f64, String>)> =
        [10_000usize, 100_000].into_iter().map(|n| (n, fmpy_timing(&a.python, n))).collect();

    let mut md = String::new();
    let _ = writeln!(md, "# Benchmarks\n");
    let _ = writeln!(md, "Written by `cargo run --release -p packaging --bin bench` (one run, {machine}).");
    let _ = writeln!(
        md,
        "Thread CPU time of one run on a shared 2-core machine: compare within the table, not across machines; \
         benchmarks/SPEED.md compares with another commit and with C anchors in alternating windows.\n"
    );
    let _ = writeln!(md, "## Fractional operators (split form, order-0.5 kernel), ns per step at n past samples\n");
    let _ = writeln!(
        md,
        "| method | alpha | n = 1e3 | n = 1e4 | n = 1e5 | n = 1e6 | state bytes at 1e6 | steps timed at 1e6 |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    for method in ["SoeGl (eps 1e-9)", "ShortMemory (L = 10^4)", "FullGl"] {
        for alpha in [0.5, 1.5, 2.5] {
            let rows: Vec<&OperatorRow> = operators.iter().filter(|r| r.method == method && r.alpha == alpha).collect();
            let last = rows.last().expect("four sizes");
            let _ = writeln!(
                md,
                "| {method} | {alpha} | {} | {} | {} |",
                rows.iter().map(|r| r.ns_per_step.cell()).collect::<Vec<_>>().join(" | "),
                last.state_bytes,
                last.steps_timed
            );
        }
    }
    let soe_rows: Vec<&OperatorRow> = operators.iter().filter(|r| r.method.starts_with("SoeGl")).collect();
    let flatness = soe_rows
        .chunks(4)
        .map(|c| {
            let (lo, hi) = c
                .iter()
                .fold((f64::MAX, 0.0f64), |(lo, hi), r| (lo.min(r.ns_per_step.median), hi.max(r.ns_per_step.median)));
            hi / lo - 1.0
        })
        .fold(0.0f64, f64::max);
    let slowest_soe = soe_rows.iter().map(|r| r.ns_per_step.median).fold(0.0f64, f64::max);
    let _ = writeln!(
        md,
        "\nSoeGl from n = 1e3 to 1e6: cost per step varies by at most {:.0} % (target: flat within 20 %); slowest {slowest_soe:.1} ns, i.e. {:.2e} operator steps per second (target: at least 1e7).",
        100.0 * flatness,
        1e9 / slowest_soe
    );
    let _ = writeln!(
        md,
        "Each figure is the median (least - largest) of {WINDOWS} windows of steps in a row, in thread CPU time. FullGl at n >= 1e5 is timed at checkpoints: the history is filled without evaluating, then windows of 200 steps are timed.\n"
    );
    let _ = writeln!(md, "## The plant alone\n");
    let _ = writeln!(
        md,
        "GyroscopePlant through its C ABI, fmi2SetReal of u then fmi2DoStep, h = 1e-4, 1e6 steps, median (least - largest) of {WINDOWS} runs: {} ns per step.\n",
        plant_step.cell()
    );
    let _ = writeln!(
        md,
        "## Closed loop through the native master (dist/GyroscopeLoop.ssp: its three FMUs through the C ABI), FOSMC+STC, T = 10\n"
    );
    let _ = writeln!(md, "Thread CPU time, median (least - largest) of the runs the last column gives.\n");
    let _ = writeln!(md, "| memory | N steps (h = 10/N) | ns per co-simulation step | |");
    let _ = writeln!(md, "|---|---|---|---|");
    for r in &loops {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} |",
            r.memory,
            r.n,
            r.ns_per_step.as_ref().map_or("-".into(), Spread::cell),
            r.note
        );
    }
    let _ = writeln!(md, "\n## The same loop through fmpy (`cosim/closed_loop.py`, SoeGl)\n");
    let _ = writeln!(md, "| N steps | ns per co-simulation step |");
    let _ = writeln!(md, "|---|---|");
    for (n, t) in &fmpy {
        let cell = match t {
            Ok(x) => format!("{x:.0}"),
            Err(e) => format!("not measured: {}", e.lines().last().unwrap_or("")),
        };
        let _ = writeln!(md, "| {n} | {cell} |");
    }
    if let (Some(native), Some((_, Ok(py)))) = (
        loops
            .iter()
            .find(|r| r.memory == "SoeGl" && r.n == 100_000)
            .and_then(|r| r.ns_per_step.as_ref())
            .map(|s| s.median),
        fmpy.iter().find(|(n, _)| *n == 100_000),
    ) {
        let _ = writeln!(
            md,
            "\nAt N = 1e5 the fmpy loop takes {:.1} times as long as the native one: the FMUs' own work is {native:.0} ns per step, the rest is Python and ctypes.",
            py / native
        );
    }

    let mut json = String::from("{\n  \"operators\": [\n");
    for (i, r) in operators.iter().enumerate() {
        let _ = writeln!(
            json,
            "    {{\"method\": \"{}\", \"alpha\": {}, \"n\": {}, \"ns_per_step\": {:.3}, \"state_bytes\": {}}}{}",
            r.method,
            r.alpha,
            r.n,
            r.ns_per_step.median,
            r.state_bytes,
            if i + 1 < operators.len() { "," } else { "" }
        );
    }
    let _ = write!(json, "  ],\n  \"plant_step_ns\": {},\n  \"closed_loop\": [\n", plant_step.json());
    for (i, r) in loops.iter().enumerate() {
        let _ = writeln!(
            json,
            "    {{\"memory\": \"{}\", \"n\": {}, \"ns_per_step\": {}}}{}",
            r.memory,
            r.n,
            r.ns_per_step.as_ref().map_or("null".into(), Spread::json),
            if i + 1 < loops.len() { "," } else { "" }
        );
    }
    json.push_str("  ]\n}\n");
    std::fs::create_dir_all(&a.out).expect("benchmarks folder");
    std::fs::write(a.out.join("RESULTS.md"), &md).expect("RESULTS.md");
    std::fs::write(a.out.join("results.json"), &json).expect("results.json");
    print!("{md}");
}
