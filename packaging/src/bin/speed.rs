//! CPU time of the hot paths, as medians with their spread, each next to what it is compared with in the
//! same run: the closed loop, the plant's and the controller's calls and the fixed cost of a run, with the
//! FMUs of another commit (`--baseline`, its `dist/GyroscopeLoop.ssp`) driven by the same master; the
//! plant's calls next to the C Reference FMU Feedthrough's; the memory next to the C floor
//! `../shared/bench-anchors/soe_floor.c`; and the plant next to Feedthrough through fmpy. Writes
//! `benchmarks/SPEED.md` and `benchmarks/speed.json`.
//!
//! ```sh
//! cargo run --release -p packaging --bin speed -- --baseline ../old/dist/GyroscopeLoop.ssp --baseline-name 42c0ea0
//! ```
//!
//! Thread CPU time, not wall clock: a shared machine's other work then shows only as cache and frequency
//! effects. The windows of the things compared alternate, so a slower spell of the machine falls on both.

use clap::Parser;
use fractional::{GlMemory, Memory, MemoryChoice, MemoryFactory, PassForm, SoeMethod};
use packaging::hot_paths::{self, CallPattern, Spread, thread_cpu_seconds};
use std::ffi::{c_char, c_int};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

#[derive(Parser)]
struct Arguments {
    #[arg(long, default_value = "dist/GyroscopeLoop.ssp")]
    ssp: PathBuf,
    /// The loop's SSP as another commit's `package-fmus` wrote it: its FMUs are timed beside these.
    #[arg(long)]
    baseline: Option<PathBuf>,
    /// What to call the baseline in the tables (its commit).
    #[arg(long, default_value = "baseline")]
    baseline_name: String,
    #[arg(long, default_value = "benchmarks")]
    out: PathBuf,
    /// Python with fmpy, for the fmpy ratio (left out, with a note, when it cannot run).
    #[arg(long, default_value = ".venv/bin/python")]
    python: PathBuf,
    /// Windows timed of each thing.
    #[arg(long, default_value_t = 9)]
    repetitions: usize,
}

/// An operation timed in windows: `run(n)` makes n of its calls, in a loop of its own, so that what the
/// loop carries from one call to the next (a count, a sum) stays in registers, as in a caller's loop.
/// Timed one call per closure call, with that state in the frame that made the closure, a SoeGl step in
/// its AVX form measured 1.17 to 1.19 times the C floor's, and 0.94 to 1.07 with the loop inside (Zen 5,
/// a scratch harness).
type Operation<'a> = Box<dyn FnMut(usize) + 'a>;

/// An operation of `call` n times.
fn each<'a>(mut call: impl FnMut() + 'a) -> Operation<'a> {
    Box::new(move |n| {
        for _ in 0..n {
            call();
        }
    })
}

/// Times `operations` windows of `per_window` calls each, the operations taking turns window by window:
/// ns per call of each.
fn alternating(repetitions: usize, per_window: usize, operations: &mut [Operation]) -> Vec<Spread> {
    let mut samples = vec![Vec::new(); operations.len()];
    time_windows(repetitions, per_window, operations, &mut samples);
    samples.into_iter().map(Spread::of).collect()
}

/// `alternating`'s windows, their ns per call added to `samples`, one list per operation.
fn time_windows(repetitions: usize, per_window: usize, operations: &mut [Operation], samples: &mut [Vec<f64>]) {
    for _ in 0..repetitions {
        for (operation, times) in operations.iter_mut().zip(samples.iter_mut()) {
            let started = thread_cpu_seconds();
            operation(per_window);
            times.push((thread_cpu_seconds() - started) * 1e9 / per_window as f64);
        }
    }
}

/// The stack depths, 64 bytes or more apart, at which `alternating_at_depths` times its windows: 64, so
/// that they cover a page of 4 KiB.
const STACK_DEPTHS: usize = 64;

/// `alternating` at each of `STACK_DEPTHS` depths of the stack in turn, `repetitions` windows of each
/// operation at each. The cost of a short step depends on where the stack of its calls falls against
/// the addresses of its data, modulo 4 KiB (a load whose address matches an older store's in its low
/// twelve bits waits for it): on Zen 5, from one depth to another, a SoeGl step moved between 0.95 and
/// 1.35 times the C floor, the floor's own step as much, each at its own depths. At one depth, a run
/// measured the luck of its placement; over a page of depths, the same ones for both sides, it
/// measures the steps.
fn alternating_at_depths(repetitions: usize, per_window: usize, operations: &mut [Operation]) -> Vec<Spread> {
    let mut samples = vec![Vec::new(); operations.len()];
    for depth in 0..STACK_DEPTHS {
        at_depth(depth, &mut || time_windows(repetitions, per_window, operations, &mut samples));
    }
    samples.into_iter().map(Spread::of).collect()
}

/// Calls `f` with the stack `depth` frames of 64 bytes or more deeper than this call's.
#[inline(never)]
fn at_depth(depth: usize, f: &mut dyn FnMut()) {
    let pad = [0u8; 64];
    std::hint::black_box(&pad);
    if depth == 0 {
        f();
    } else {
        at_depth(depth - 1, f);
    }
    std::hint::black_box(&pad);
}

/// One operation per pattern: its communication step.
fn calls<'a>(patterns: impl Iterator<Item = &'a mut CallPattern>) -> Vec<Operation<'a>> {
    patterns.map(|p| each(move || p.call())).collect()
}

struct Row {
    what: String,
    per_window: usize,
    columns: Vec<(String, Spread)>,
    /// The first column over the last (see `row`).
    ratio: Option<f64>,
    note: String,
}

/// The first column over the last: the median of the ratios of windows timed in turn (the machine's
/// speed changes from minute to minute, and a pair of windows shares its moment), or of the medians where
/// the windows were not timed in turn (`paired` false).
fn row(what: &str, per_window: usize, names: &[String], spreads: Vec<Spread>, paired: bool, note: &str) -> Row {
    let ratio = (spreads.len() > 1).then(|| {
        let (first, last) = (&spreads[0], &spreads[spreads.len() - 1]);
        if paired {
            Spread::of(first.samples.iter().zip(&last.samples).map(|(a, b)| a / b).collect()).median
        } else {
            first.median / last.median
        }
    });
    Row {
        what: what.into(),
        per_window,
        columns: names.iter().cloned().zip(spreads).collect(),
        ratio,
        note: note.into(),
    }
}

/// The C floor `../shared/bench-anchors/soe_floor.c`, compiled with its own flags into a library of this
/// process, its `main` renamed: its two-pass step is then timed in windows that alternate with ours in
/// this thread, so that both meet the machine at the same moments. Run as a process of its own after
/// ours, the floor met other moments and its own placement in memory, and the ratio moved between 0.9
/// and 1.9 from one run to the next.
struct Floor {
    /// Its `main(argc, argv)`, which sets its arrays for K modes and times its own three repetitions.
    main: unsafe extern "C" fn(c_int, *const *const c_char) -> c_int,
    /// One step: the window against its weights, the modes against theirs, then the modes updated.
    two_pass: unsafe extern "C" fn(f64, *mut c_int) -> f64,
    _library: libloading::Library,
}

impl Floor {
    fn build() -> Result<Floor, String> {
        let library = std::env::current_dir().map_err(|e| e.to_string())?.join("target/libsoe_floor.so");
        let built = Command::new("gcc")
            .args(["-O3", "-mavx2", "-ffp-contract=off", "-shared", "-fPIC", "-Dmain=soe_floor_main", "-o"])
            .arg(&library)
            .arg("../shared/bench-anchors/soe_floor.c")
            .status()
            .map_err(|e| format!("cannot run gcc: {e}"))?;
        if !built.success() {
            return Err("gcc could not build ../shared/bench-anchors/soe_floor.c".into());
        }
        // SAFETY: the library just built from the floor's source, whose only initialization is libc's.
        let library = unsafe { libloading::Library::new(&library) }.map_err(|e| e.to_string())?;
        // SAFETY: the floor defines both with these signatures (main as C declares it).
        unsafe {
            let main = *library.get(b"soe_floor_main\0").map_err(|e| e.to_string())?;
            let two_pass = *library.get(b"two_pass\0").map_err(|e| e.to_string())?;
            Ok(Floor { main, two_pass, _library: library })
        }
    }

    /// The floor's arrays set for K modes, by its own main (which prints its own three repetitions).
    fn set_modes(&self, modes: usize) {
        let k = std::ffi::CString::new(modes.to_string()).expect("digits have no NUL");
        let arguments = [c"soe_floor".as_ptr(), k.as_ptr()];
        println!("the C floor's own run, which sets its arrays for K = {modes}:");
        // SAFETY: argv holds argc C strings that live through the call. Its main ends without a return,
        // which only a program's own main may: the value it leaves means nothing.
        unsafe { (self.main)(2, arguments.as_ptr()) };
        // SAFETY: fflush(NULL) flushes every C stream: the floor's lines come before ours.
        unsafe { libc::fflush(std::ptr::null_mut()) };
    }
}

/// The plant's call pattern from Python through fmpy's `FMU2Slave`, and Feedthrough's with the same
/// calls, in alternating windows of 2e4 steps: ns per step of each (process CPU time).
fn fmpy_patterns(python: &Path, plant: &Path, repetitions: usize) -> Result<(Spread, Spread), String> {
    let script = format!(
        "import time\n\
         from fmpy import read_model_description, extract\n\
         from fmpy.fmi2 import FMU2Slave\n\
         def slave(path):\n\
         \x20   md = read_model_description(path)\n\
         \x20   s = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier, instanceName='bench')\n\
         \x20   s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()\n\
         \x20   return s, {{v.name: v.valueReference for v in md.modelVariables}}\n\
         plant, vr = slave({plant:?})\n\
         feedthrough, _ = slave({:?})\n\
         runs = {{'plant': [plant, [vr[n] for n in ('u_x', 'u_y', 'E_x', 'E_y', 'Omega_z')], [vr[n] for n in ('x', 'y', 'v_x', 'v_y')], 0],\n\
         \x20       'feedthrough': [feedthrough, [7, 9, 7, 9, 7], [8, 10, 8, 10], 0]}}\n\
         times = {{k: [] for k in runs}}\n\
         for _ in range({repetitions}):\n\
         \x20   for name, run in runs.items():\n\
         \x20       s, inputs, outputs, k0 = run\n\
         \x20       values = [0.0, 0.0, 0.0, 0.0, 0.1]\n\
         \x20       started = time.process_time()\n\
         \x20       for k in range(k0, k0 + 20000):\n\
         \x20           values[0] = k * 1e-6; values[1] = -k * 1e-6\n\
         \x20           s.setReal(inputs, values); s.doStep(k * 1e-4, 1e-4); s.getReal(outputs)\n\
         \x20       times[name].append((time.process_time() - started) * 1e9 / 20000)\n\
         \x20       run[3] = k0 + 20000\n\
         for k in runs: print(k, *times[k])\n",
        hot_paths::FEEDTHROUGH
    );
    let output =
        Command::new(python).args(["-c", &script]).output().map_err(|e| format!("{}: {e}", python.display()))?;
    if !output.status.success() {
        return Err(String::from_utf8_lossy(&output.stderr).lines().last().unwrap_or("").to_string());
    }
    let text = String::from_utf8_lossy(&output.stdout);
    let spread = |name: &str| -> Result<Spread, String> {
        let line = text.lines().find(|l| l.starts_with(name)).ok_or(format!("no {name} timings"))?;
        let samples = line.split_whitespace().skip(1).map(|x| x.parse::<f64>());
        Ok(Spread::of(samples.collect::<Result<_, _>>().map_err(|e| format!("{e}"))?))
    };
    Ok((spread("plant")?, spread("feedthrough")?))
}

/// Steps of each loop in alternating windows, after 10 steps in (the run has 1e5): the steps per window
/// and ns per step of each.
fn loop_steps(loops: &mut [cosim_master::Simulation], reps: usize) -> Result<(usize, Vec<Spread>), String> {
    let failed = std::cell::RefCell::new(None);
    let measured = {
        let failed = &failed;
        let mut steppers: Vec<Operation> = loops
            .iter_mut()
            .map(|lp| {
                let mut row = vec![0.0; lp.columns().len()];
                each(move || {
                    if let Err(e) = lp.advance(&mut row) {
                        *failed.borrow_mut() = Some(e);
                    }
                })
            })
            .collect();
        for step in steppers.iter_mut() {
            step(10);
        }
        let per_window = (hot_paths::STOP / hot_paths::STEP) as usize / reps - 10;
        (per_window, alternating(reps, per_window, &mut steppers))
    };
    failed.into_inner().map_or(Ok(measured), Err)
}

/// The loop with the balanced memory design beside the default one, both today's, in alternating windows.
fn memories_in_the_loop(ssp: &Path, reps: usize, today: &str) -> Result<Row, String> {
    let mut loops = [hot_paths::closed_loop_with(ssp, &[hot_paths::BALANCED_MEMORY])?, hot_paths::closed_loop(ssp)?];
    let (per_window, spreads) = loop_steps(&mut loops, reps)?;
    let names = [format!("{today}, memory = 4 (SoeGlBalanced)"), format!("{today}, memory = 2 (SoeGl)")];
    Ok(row(
        "closed loop step by memory design (ns)",
        per_window,
        &names,
        spreads,
        true,
        "FOSMC+STC, h = 1e-4, this master; ratio: the balanced design's over the default's",
    ))
}

/// Steps of a SoeGl, or of the C floor, in a window of `soegl_row`.
const SOEGL_WINDOW: usize = 50_000;

/// One SoeGl step as the controller calls it (the sum at the new sample, then the push) with the design
/// `method` makes for order 0.5 at 1e-9 over 100,001 samples, in the pass's `form` (the fastest this CPU
/// has where None), in windows that alternate with the C floor's two-pass step. The floor has the
/// design's K, or `floor_modes` (the other design's, for the same bound). Returns the design's K.
fn soegl_row(
    rows: &mut Vec<Row>,
    reps: usize,
    today: &str,
    floor: &Result<Floor, String>,
    (method, form): (SoeMethod, Option<PassForm>),
    floor_modes: Option<usize>,
) -> Result<usize, String> {
    let factory =
        MemoryFactory::new(0.5, MemoryChoice::SumOfExponentials { tolerance: 1e-9, horizon: 100_001, method })?;
    let modes = factory.modes();
    let floor_modes = floor_modes.unwrap_or(modes);
    // On the heap, as the controller's memories are, in its instance (what a push stores and its modes
    // are in a page of their own wherever the memory is: see fractional's State and docs/LOOP.md).
    let mut memory = Box::new(factory.empty(0)?);
    let GlMemory::Soe(soe) = &mut *memory else {
        return Err("the exponential-sum factory made another kind of memory".into());
    };
    if let Some(form) = form {
        soe.take_pass_form(form)?;
    }
    let form = soe.pass_form();
    let (mut k, mut sink) = (0u64, 0.0);
    let mut steps = |n: usize| {
        let (mut count, mut sum) = (k, 0.0);
        for _ in 0..n {
            let x = 1e-3 * (count & 255) as f64;
            sum += memory.scaled_sum(x, 3.0);
            memory.push(x);
            count += 1;
        }
        (k, sink) = (count, sink + sum);
    };
    let timed = floor.as_ref().map_err(String::clone).map(|floor| {
        floor.set_modes(floor_modes);
        let (mut head, mut k, mut sink) = (0 as c_int, 0u64, 0.0);
        let mut floor_steps = |n: usize| {
            let (mut position, mut count, mut sum) = (head, k, 0.0);
            for _ in 0..n {
                // SAFETY: position is the floor's window position, 0 to 15, as its main keeps it.
                sum += unsafe { (floor.two_pass)(1e-3 * (count & 255) as f64, &mut position) };
                count += 1;
            }
            (head, k, sink) = (position, count, sink + sum);
        };
        let spreads =
            alternating_at_depths(reps, SOEGL_WINDOW, &mut [Box::new(&mut steps), Box::new(&mut floor_steps)]);
        std::hint::black_box(sink);
        spreads
    });
    let names = [
        format!("{today}, {form:?} form"),
        format!("C floor at K = {floor_modes} (two-pass, gcc -O3 -mavx2 -ffp-contract=off)"),
    ];
    let (what, note) = match method {
        SoeMethod::Trapezoidal => (
            format!("SoeGl step at K = {modes}, {form:?} form (ns)"),
            format!(
                "ratio: SoeGl over the C floor at the same K (5e4 steps a window, each window one loop of steps, as \
                 many windows as the other rows at each of 64 stack depths in turn, the floor's two-pass step in a \
                 library of this process, in turns with ours){}",
                if form == PassForm::fastest() {
                    ", in the fastest form of this CPU's pass"
                } else {
                    ": the form a CPU without the wider registers takes, the bits the same"
                }
            ),
        ),
        SoeMethod::Balanced => (
            format!("SoeGlBalanced step at K = {modes}, {form:?} form (ns)"),
            format!(
                "memory = 4: the balanced design for the same tolerance and horizon; ratio: over the C floor at the \
                 trapezoidal design's K = {floor_modes}, the cost of the same bound"
            ),
        ),
    };
    rows.push(match timed {
        Ok(spreads) => row(&what, SOEGL_WINDOW, &names, spreads, true, &note),
        Err(e) => {
            let ours = alternating_at_depths(reps, SOEGL_WINDOW, &mut [Box::new(&mut steps)]);
            row(&what, SOEGL_WINDOW, &names[..1], ours, true, &format!("C floor not measured: {e}"))
        }
    });
    std::hint::black_box(sink);
    Ok(modes)
}

fn main() {
    let a = Arguments::parse();
    if let Err(e) = run(&a) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn run(a: &Arguments) -> Result<(), String> {
    let reps = a.repetitions.max(1);
    let today = format!("today ({})", hot_paths::commit());
    let mut ssps = vec![(today.clone(), a.ssp.clone())];
    if let Some(baseline) = &a.baseline {
        ssps.push((a.baseline_name.clone(), baseline.clone()));
    }
    let names: Vec<String> = ssps.iter().map(|(n, _)| n.clone()).collect();
    let mut rows = Vec::new();

    // The loop: 10 steps in first, then windows of 1e4 steps (the run has 1e5).
    let mut loops = ssps.iter().map(|(_, ssp)| hot_paths::closed_loop(ssp)).collect::<Result<Vec<_>, _>>()?;
    let (per_window, spreads) = loop_steps(&mut loops, reps)?;
    rows.push(row(
        "closed loop step (ns)",
        per_window,
        &names,
        spreads,
        true,
        "FOSMC+STC, SoeGl, h = 1e-4, this master; ratio: today over the baseline",
    ));
    drop(loops);
    rows.push(memories_in_the_loop(&a.ssp, reps, &today)?);

    let mut plants = ssps
        .iter()
        .map(|(_, ssp)| CallPattern::plant(hot_paths::fmu_in(ssp, "GyroscopePlant")?))
        .collect::<Result<Vec<_>, _>>()?;
    let mut feedthrough = CallPattern::feedthrough()?;
    let spreads = alternating(reps, 100_000, &mut calls(plants.iter_mut()));
    rows.push(row(
        "plant call pattern (ns)",
        100_000,
        &names,
        spreads,
        true,
        "5 fmi2SetReal values, fmi2DoStep, 4 fmi2GetReal values",
    ));
    let spreads = alternating(reps, 100_000, &mut calls([&mut plants[0], &mut feedthrough].into_iter()));
    let pair_names = [today.clone(), "C Feedthrough".to_string()];
    rows.push(row(
        "plant vs C Reference FMU, same calls (ns)",
        100_000,
        &pair_names,
        spreads,
        true,
        "ratio: plant over Feedthrough",
    ));
    drop(plants);

    let mut controllers = ssps
        .iter()
        .map(|(_, ssp)| CallPattern::controller(hot_paths::fmu_in(ssp, "FosmcStcController")?))
        .collect::<Result<Vec<_>, _>>()?;
    let per_window = (hot_paths::STOP / hot_paths::STEP) as usize / reps - 1;
    let spreads = alternating(reps, per_window, &mut calls(controllers.iter_mut()));
    rows.push(row(
        "controller sample (ns)",
        per_window,
        &names,
        spreads,
        true,
        "4 fmi2SetReal values, fmi2DoStep by h, 2 fmi2GetReal values",
    ));
    drop(controllers);

    let mut fixed: Vec<Operation> = ssps
        .iter()
        .map(|(_, ssp)| {
            let ssp = ssp.clone();
            each(move || {
                let started = hot_paths::closed_loop(&ssp).and_then(|mut lp| {
                    let mut row = vec![0.0; lp.columns().len()];
                    lp.advance(&mut row)
                });
                std::hint::black_box(started.is_ok());
            })
        })
        .collect();
    let spreads = alternating(reps.min(5), 1, &mut fixed);
    let in_ms: Vec<Spread> = spreads.iter().map(|s| s.scaled(1e-6)).collect();
    rows.push(row(
        "fixed cost of a run (ms)",
        1,
        &names,
        in_ms,
        true,
        "a later run in this process, to its first row: the archives were unpacked and loaded by the first (for the baseline's too: the master is this one), so what remains is reading the SSP, instantiating, initializing, and the controller's memory design unless its library kept it; a first run is `first_run_fixed_cost` in INSTRUCTIONS.md",
    ));

    let floor = Floor::build();
    let trapezoidal_modes = soegl_row(&mut rows, reps, &today, &floor, (SoeMethod::Trapezoidal, None), None)?;
    // The narrower forms this CPU also runs, as CPUs without its wider registers take them: the AVX form
    // where the fastest is AVX-512 (the portable form is what the compiler makes of plain Rust).
    for form in PassForm::available().into_iter().filter(|&f| f != PassForm::Portable && f != PassForm::fastest()) {
        soegl_row(&mut rows, reps, &today, &floor, (SoeMethod::Trapezoidal, Some(form)), None)?;
    }
    soegl_row(&mut rows, reps, &today, &floor, (SoeMethod::Balanced, None), Some(trapezoidal_modes))?;

    let plant_file = tempfile::Builder::new().suffix(".fmu").tempfile().map_err(|e| e.to_string())?;
    std::fs::write(plant_file.path(), cosim_master::ssp::Ssp::open(&a.ssp)?.entry("resources/GyroscopePlant.fmu")?)
        .map_err(|e| e.to_string())?;
    let fmpy_names = ["plant through fmpy".to_string(), "C Feedthrough through fmpy".to_string()];
    match fmpy_patterns(&a.python, plant_file.path(), reps) {
        Ok((plant, feedthrough)) => rows.push(row(
            "the plant's call pattern from Python, fmpy's FMU2Slave (ns)",
            20_000,
            &fmpy_names,
            vec![plant, feedthrough],
            true,
            "process CPU time; ratio: plant over Feedthrough",
        )),
        Err(e) => eprintln!("fmpy ratio not measured: {e}"),
    }

    let (cpu, commit) = (hot_paths::cpu(), hot_paths::commit());
    let mut md = String::from("# Speed: CPU time, side by side\n\n");
    let _ = writeln!(
        md,
        "Written by `cargo run --release -p packaging --bin speed` at commit {commit} on {cpu}. Each cell is the median \
         of {reps} windows of thread CPU time (more where the row says), with the least and the largest; the things \
         in a row are timed in alternating windows in one run, and the ratio is the median of the ratios of windows \
         timed in turn (the machine's speed changes from minute to minute; a pair of windows shares its moment), \
         of the medians where the row says so. Compare within a row, not across runs or machines.\n"
    );
    md.push_str("| what | compared | ratio | calls per window | note |\n|---|---|---|---|---|\n");
    for r in &rows {
        let cells: Vec<String> = r.columns.iter().map(|(n, s)| format!("{n}: {}", s.cell())).collect();
        let ratio = r.ratio.map_or("-".into(), |x| format!("{x:.2}"));
        let _ = writeln!(md, "| {} | {} | {ratio} | {} | {} |", r.what, cells.join("<br>"), r.per_window, r.note);
    }
    let mut json = format!("{{\n  \"cpu\": \"{cpu}\",\n  \"commit\": \"{commit}\",\n  \"rows\": [\n");
    let body: Vec<String> = rows
        .iter()
        .map(|r| {
            let columns: Vec<String> = r.columns.iter().map(|(n, s)| format!("\"{n}\": {}", s.json())).collect();
            format!(
                "    {{\"what\": \"{}\", \"ratio\": {}, \"columns\": {{{}}}}}",
                r.what,
                r.ratio.map_or("null".into(), |x| format!("{x:.4}")),
                columns.join(", ")
            )
        })
        .collect();
    let _ = write!(json, "{}\n  ]\n}}\n", body.join(",\n"));
    std::fs::create_dir_all(&a.out).map_err(|e| e.to_string())?;
    std::fs::write(a.out.join("SPEED.md"), &md).map_err(|e| e.to_string())?;
    std::fs::write(a.out.join("speed.json"), json).map_err(|e| e.to_string())?;
    print!("{md}");
    Ok(())
}
