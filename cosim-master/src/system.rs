//! The master: runs the system of an SSP with units of either backend.
//!
//! Everything it needs comes from the SSP and from each FMU's own model description: the elements and
//! connections, the experiment and the step, the parameter values, the order in which a Gauss-Seidel
//! exchange must visit the elements (an element whose outputs depend directly on an input comes after
//! the element that feeds it, as ModelStructure declares), and the output columns.

use crate::archive::Limits;
use crate::catalog::Catalog;
use crate::ssp::{Ssp, System};
use crate::unit::{Fmi3Options, Fmu, Fmu3, Loaded, Loaded3, UNPACKED, UNPACKED3, Unit, archive_description};
use fmi2_framework::model_description::ParsedDescription;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// The FMU binaries of the SSP, loaded through their C ABI.
    Fmi,
    /// The models of a catalog called directly (their GUIDs must equal the SSP's FMUs').
    Direct(Catalog),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Coupling {
    /// Each element's inputs are set from elements already visited at this point: u_k uses q_k.
    GaussSeidel,
    /// Every output is read before any input is set: u_k uses q_(k-1).
    Jacobi,
}

/// How the master advances its time: the patterns of other tools' masters, played by this one.
#[derive(Clone, Debug, PartialEq)]
pub enum Clock {
    /// t_k = t_start + k h, exactly the points of the grid.
    Grid,
    /// t += h at every step and the last step clamped to the stop time, as OMSimulator's fixed-step master.
    Summed,
    /// The given steps in turn, cycled, the last clamped to the stop time: a variable-step master.
    Steps(Vec<f64>),
}

/// What a run chooses on top of the SSP.
#[derive(Clone, Debug)]
pub struct Options {
    /// How the communication points follow each other; `step` stays the nominal step (the one the SSP's
    /// step parameter follows).
    pub clock: Clock,
    /// Whether fmi2SetupExperiment announces the stop time (OMSimulator does not).
    pub announce_stop: bool,
    pub backend: Backend,
    pub coupling: Coupling,
    /// Parameter sets of the SSP applied after the ones it binds, in this order.
    pub parameter_sets: Vec<String>,
    /// `element.variable` = value, applied last.
    pub overrides: Vec<(String, String)>,
    pub step: Option<f64>,
    pub stop: Option<f64>,
    /// What an archive may hold (entries, unpacked bytes, XML size).
    pub limits: Limits,
    /// The most memory the trace of a run may take; a run that would need more is refused before it
    /// starts.
    pub max_trace_bytes: u64,
    /// FMI 3: let a unit that declares `mightReturnEarlyFromDoStep` end a step at its own instant; the
    /// other units then step to that time, which becomes a communication point of its own.
    pub early_return: bool,
    /// The columns the trace records, in this order (default: all); `time` is one of them.
    pub columns: Option<Vec<String>>,
}

/// The default bound of a run's trace: 4 GiB.
pub const MAX_TRACE_BYTES: u64 = 4 << 30;

/// The most steps of one run, whatever memory it is given: 1e9 (a day of 1e-4 steps, 27 hours).
pub const MAX_STEPS: f64 = 1e9;

impl Options {
    pub fn new(backend: Backend) -> Options {
        Options {
            clock: Clock::Grid,
            announce_stop: true,
            backend,
            coupling: Coupling::GaussSeidel,
            parameter_sets: Vec::new(),
            overrides: Vec::new(),
            step: None,
            stop: None,
            limits: Limits::DEFAULT,
            max_trace_bytes: MAX_TRACE_BYTES,
            early_return: false,
            columns: None,
        }
    }

    pub fn with_sets(mut self, sets: &[&str]) -> Options {
        self.parameter_sets.extend(sets.iter().map(|s| s.to_string()));
        self
    }
}

struct Element {
    name: String,
    unit: Box<dyn Unit>,
    output_vrs: Vec<u32>,
    /// Where its outputs sit in the point's values (`Simulation::point`), in the order of `output_vrs`.
    outputs: std::ops::Range<usize>,
}

/// One call of the exchange at a communication point.
enum Exchange {
    /// Sets inputs of an element: their value references, the point's columns their values come from,
    /// and the values to pass.
    Set { element: usize, vrs: Vec<u32>, sources: Vec<usize>, values: Vec<f64> },
    /// Reads an element's outputs into its columns.
    Read(usize),
}

impl Exchange {
    /// The call that sets these inputs, (value reference, source column) each; none for no inputs.
    fn set(element: usize, inputs: impl Iterator<Item = (u32, usize)>) -> Option<Exchange> {
        let (vrs, sources): (Vec<u32>, Vec<usize>) = inputs.unzip();
        (!vrs.is_empty()).then(|| Exchange::Set { element, values: vec![0.0; vrs.len()], vrs, sources })
    }
}

/// A recorded run: one row per communication point, the rows one after the other in one array.
pub struct Trace {
    pub columns: Vec<String>,
    values: Vec<f64>,
    /// The time at which a recorded value left the finite numbers or exceeded 1e12 in magnitude.
    pub diverged_at: Option<f64>,
}

impl Trace {
    /// A trace of these rows, each with one number per column.
    pub fn from_rows(columns: Vec<String>, rows: &[Vec<f64>]) -> Result<Trace, String> {
        if let Some(row) = rows.iter().find(|r| r.len() != columns.len()) {
            return Err(format!("a row of {} numbers for {} columns", row.len(), columns.len()));
        }
        Ok(Trace { values: rows.concat(), columns, diverged_at: None })
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.values.len() / self.columns.len().max(1)
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    pub fn rows(&self) -> impl Iterator<Item = &[f64]> {
        self.values.chunks_exact(self.columns.len().max(1))
    }

    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.columns.iter().position(|c| c == name)?;
        Some(self.rows().map(|r| r[i]).collect())
    }

    pub fn csv(&self) -> String {
        let mut text = self.columns.join(",");
        text.push('\n');
        for row in self.rows() {
            let cells: Vec<String> = row.iter().map(|x| format!("{x:e}")).collect();
            text.push_str(&cells.join(","));
            text.push('\n');
        }
        text
    }

    /// The trace for a program that reads it back: the CSV header line, a line `diverged_at <t>` (or
    /// `diverged_at -`), then the rows as little-endian f64, row after row. Exact and some 20 times
    /// smaller and faster to parse than the CSV, for the sweeps' native backend.
    pub fn binary(&self) -> Vec<u8> {
        let mut bytes = self.columns.join(",").into_bytes();
        let diverged = self.diverged_at.map_or("-".to_string(), |t| format!("{t:e}"));
        bytes.extend(format!("\ndiverged_at {diverged}\n").into_bytes());
        bytes.reserve(self.values.len() * 8);
        for x in &self.values {
            bytes.extend(x.to_le_bytes());
        }
        bytes
    }
}

/// Where in a row each of the asked columns is: every name once, each one of the system's.
fn recorded_columns(columns: &[String], names: &[String]) -> Result<Vec<usize>, String> {
    if names.is_empty() {
        return Err("no column asked for the trace".into());
    }
    let mut recorded = Vec::with_capacity(names.len());
    for name in names {
        let i = columns
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| format!("the system has no column '{name}'; its columns are {}", columns.join(", ")))?;
        if recorded.contains(&i) {
            return Err(format!("column '{name}' is asked for twice"));
        }
        recorded.push(i);
    }
    Ok(recorded)
}

/// The system, initialized and connected, stepped one communication point at a time.
pub struct Simulation {
    elements: Vec<Element>,
    /// The current communication point's row: the time, then every element's Real outputs as read there,
    /// element by element (the columns). The exchange reads its inputs from here.
    point: Vec<f64>,
    /// The order in which the elements step: those that may return early first, each with that flag.
    stepping: Vec<(usize, bool)>,
    /// The exchange at a point before its row is written, in order. Gauss-Seidel: each element in the
    /// visiting order gets the inputs from elements visited before it, then is read. Jacobi: every
    /// element is read. Made once, with no call for an element without such inputs.
    before_row: Vec<Exchange>,
    /// The exchange after the row, before the steps (none at the last point): Gauss-Seidel, the inputs
    /// from elements visited later, the feedback; Jacobi, all inputs.
    after_row: Vec<Exchange>,
    columns: Vec<String>,
    /// The indices in a row of the columns the trace records.
    recorded: Vec<usize>,
    start: f64,
    step: f64,
    steps: usize,
    k: usize,
    clock: Clock,
    stop: f64,
    /// The current communication point.
    time: f64,
    done: bool,
}

fn value_of(description: &ParsedDescription, element: &str, variable: &str, text: &str) -> Result<Typed, String> {
    let v = description.variable(variable).map_err(|e| format!("{element}: {e}"))?;
    let bad = |what: &str| format!("{element}.{variable} = '{text}' is not {what}");
    Ok(match v.type_name.as_str() {
        "Real" => Typed::Real(v.value_reference, text.parse().map_err(|_| bad("a number"))?),
        "Integer" | "Enumeration" => Typed::Integer(v.value_reference, text.parse().map_err(|_| bad("an integer"))?),
        "Boolean" => Typed::Boolean(
            v.value_reference,
            match text {
                "true" | "1" => true,
                "false" | "0" => false,
                _ => return Err(bad("a Boolean")),
            },
        ),
        other => return Err(format!("{element}.{variable} is of type {other}, which this master does not set")),
    })
}

/// Makes the calls of an exchange, in order, with the point's values.
fn exchange(calls: &mut [Exchange], elements: &mut [Element], point: &mut [f64]) -> Result<(), String> {
    for call in calls {
        match call {
            Exchange::Set { element, vrs, sources, values } => {
                for (value, &column) in values.iter_mut().zip(sources.iter()) {
                    *value = point[column];
                }
                elements[*element].unit.set_reals(vrs, values)?;
            }
            Exchange::Read(element) => {
                let el = &mut elements[*element];
                el.unit.get_reals(&el.output_vrs, &mut point[el.outputs.clone()])?;
            }
        }
    }
    Ok(())
}

enum Typed {
    Real(u32, f64),
    Integer(u32, i32),
    Boolean(u32, bool),
}

/// The order of a Gauss-Seidel exchange: an element comes after every element that feeds one of its
/// inputs with direct feedthrough; otherwise the SSP's order.
pub fn exchange_order(system: &System, descriptions: &[&ParsedDescription]) -> Result<Vec<usize>, String> {
    let index = |name: &str| system.components.iter().position(|c| c.name == name);
    let n = system.components.len();
    let mut before: Vec<Vec<usize>> = vec![Vec::new(); n];
    for c in &system.connections {
        let (from, to) = (
            index(&c.from.0).ok_or(format!("no element '{}'", c.from.0))?,
            index(&c.to.0).ok_or(format!("no element '{}'", c.to.0))?,
        );
        if descriptions[to].feeds_through(&c.to.1) {
            before[to].push(from);
        }
    }
    let mut order = Vec::with_capacity(n);
    while order.len() < n {
        let next = (0..n)
            .find(|&i| !order.contains(&i) && before[i].iter().all(|j| order.contains(j)))
            .ok_or("the connections close a loop through direct feedthrough (an algebraic loop)")?;
        order.push(next);
    }
    Ok(order)
}

/// The wiring rules every run must meet, checked before anything is loaded: each connection joins a Real
/// output of an element of the system to a Real input of another, and no input is driven twice.
pub fn check_wiring(system: &System, descriptions: &[&ParsedDescription]) -> Result<(), String> {
    let index = |name: &str| system.components.iter().position(|c| c.name == name);
    for (k, c) in system.connections.iter().enumerate() {
        let what = format!("connection {}.{} -> {}.{}", c.from.0, c.from.1, c.to.0, c.to.1);
        // Each end: an element of the system, a variable of it, of the right causality and type.
        for ((element, connector), causality) in [(&c.from, "output"), (&c.to, "input")] {
            let i = index(element).ok_or_else(|| format!("{what}: no element '{element}'"))?;
            let v = descriptions[i]
                .variables
                .iter()
                .find(|v| v.name == *connector)
                .ok_or_else(|| format!("{what}: {element} has no variable '{connector}'"))?;
            if v.causality != causality {
                return Err(format!("{what}: {element}.{connector} is {}, not an {causality}", v.causality));
            }
            if v.type_name != "Real" {
                return Err(format!(
                    "{what}: {element}.{connector} is {}, and this master passes Real signals",
                    v.type_name
                ));
            }
        }
        if let Some(first) = system.connections[..k].iter().find(|d| d.to == c.to) {
            return Err(format!(
                "{}.{} is driven by two connections, from {}.{} and from {}.{}",
                c.to.0, c.to.1, first.from.0, first.from.1, c.from.0, c.from.1
            ));
        }
    }
    Ok(())
}

/// The steps of a run from `start` to `stop` by `step` on the grid t_k = start + k step, refused unless
/// the step divides the run (within 1e-9 of a step) and the run is bounded: this master never ends a grid
/// run short of, or past, its stop time. (The summed and listed clocks clamp their last step instead.)
pub fn grid_steps(start: f64, stop: f64, step: f64, clock: &Clock) -> Result<f64, String> {
    if !(step.is_finite() && step > 0.0) {
        return Err(format!("the step {step} must be positive and finite"));
    }
    if !(stop.is_finite() && start.is_finite() && stop >= start) {
        return Err(format!("the stop time {stop} must be finite and not before the start time {start}"));
    }
    let n = (stop - start) / step;
    let smallest = match clock {
        Clock::Steps(steps) => steps.iter().cloned().fold(step, f64::min),
        _ => step,
    };
    let bound = (stop - start) / smallest;
    if !(bound <= MAX_STEPS) {
        return Err(format!(
            "{} steps of {smallest} from {start} to {stop}: more than this master's limit of {MAX_STEPS:e}",
            fmi2_types::number(bound.ceil())
        ));
    }
    if *clock == Clock::Grid && (n - n.round()).abs() > 1e-9 * n.max(1.0) {
        return Err(format!(
            "the step {step} does not divide the run from {start} to {stop} ({n:.4} steps): the grid would end at {} \
             instead; choose a step that divides it",
            fmi2_types::number(start + n.floor() * step)
        ));
    }
    Ok(bound.ceil())
}

impl Simulation {
    pub fn new(ssp: &mut Ssp, options: &Options) -> Result<Simulation, String> {
        let system = ssp.system.clone();
        // Everything that can be known before a unit is loaded is checked first: the wiring, the
        // experiment, the memory of the trace, the overrides.
        // Each FMU is read from the SSP once: its description now, its bytes for the unit below.
        let mut archives = Vec::new();
        let mut read = Vec::new();
        for component in &system.components {
            let bytes = ssp.entry(&component.source())?;
            read.push(archive_description(std::io::Cursor::new(&bytes), &component.source(), &options.limits)?);
            archives.push(bytes);
        }
        let described: Vec<&ParsedDescription> = read.iter().collect();
        check_wiring(&system, &described)?;
        let e = &system.experiment;
        let steps = grid_steps(
            e.start_time,
            options.stop.unwrap_or(e.stop_time),
            options.step.unwrap_or(e.step),
            &options.clock,
        )?;
        let all_columns = 1 + described.iter().map(|d| d.real_outputs().count()).sum::<usize>();
        let columns_count = options.columns.as_ref().map_or(all_columns, Vec::len);
        let trace_bytes = (steps + 1.0) * columns_count as f64 * 8.0;
        if trace_bytes > options.max_trace_bytes as f64 {
            return Err(format!(
                "the run's trace would take {} MB ({} rows of {columns_count} columns), more than the limit of {} MB",
                fmi2_types::number((trace_bytes / 1e6).ceil()),
                fmi2_types::number(steps + 1.0),
                options.max_trace_bytes / 1_000_000
            ));
        }
        if let Some(p) = &e.step_parameter
            && let Some((name, _)) = options.overrides.iter().find(|(name, _)| name == p)
        {
            return Err(format!(
                "{name} is the SSP's step parameter, which the communication step sets: choose the step instead"
            ));
        }
        let mut units: Vec<Box<dyn Unit>> = Vec::new();
        for ((component, bytes), archived) in system.components.iter().zip(archives).zip(&read) {
            let fmi3 =
                (archived.fmi_version == 3).then_some(Fmi3Options { early_return_allowed: options.early_return });
            let unit: Box<dyn Unit> = match options.backend {
                Backend::Fmi if fmi3.is_some() => {
                    let label = component.source();
                    let fmu = crate::unit::unpacked(&UNPACKED3, bytes, |b| {
                        Fmu3::unpack_within(std::io::Cursor::new(b), &label, &options.limits)
                    })?;
                    Box::new(Loaded3::new(fmu, &component.name, fmi3.unwrap_or_default())?)
                }
                Backend::Fmi => {
                    let fmu = crate::unit::unpacked(&UNPACKED, bytes, |b| {
                        Fmu::unpack_within(std::io::Cursor::new(b), &component.source(), &options.limits)
                    })?;
                    Box::new(Loaded::new(fmu, &component.name)?)
                }
                Backend::Direct(catalog) => {
                    // Only the archive's GUID (FMI 3: token) is needed: its binary is neither unpacked nor loaded.
                    let guid = &archived.guid;
                    let unit = (catalog.by_identifier(&component.model_identifier)?.direct)(&component.name, fmi3)?;
                    if unit.description().guid != *guid {
                        return Err(format!(
                            "{}: the SSP's FMU has GUID {guid}, the model linked into this master {}: they are different builds",
                            component.source(),
                            unit.description().guid
                        ));
                    }
                    unit
                }
            };
            units.push(unit);
        }
        let owned: Vec<ParsedDescription> = units.iter().map(|u| u.description().clone()).collect();
        let descriptions: Vec<&ParsedDescription> = owned.iter().collect();
        let order = exchange_order(&system, &descriptions)?;

        let mut columns = vec!["time".to_string()];
        let mut all_outputs: Vec<(usize, String)> = Vec::new();
        for (i, d) in descriptions.iter().enumerate() {
            all_outputs.extend(d.real_outputs().map(|v| (i, v.name.clone())));
        }
        for (i, name) in &all_outputs {
            let shared = all_outputs.iter().filter(|(_, n)| n == name).count() > 1;
            columns.push(if shared { format!("{}.{name}", system.components[*i].name) } else { name.clone() });
        }
        let recorded = match &options.columns {
            None => (0..columns.len()).collect(),
            Some(names) => recorded_columns(&columns, names)?,
        };

        let mut elements = Vec::new();
        // Each element's connected inputs: (value reference, source element, its column in the point).
        let mut connected: Vec<Vec<(u32, usize, usize)>> = Vec::new();
        let first_column =
            |element: usize| 1 + descriptions[..element].iter().map(|d| d.real_outputs().count()).sum::<usize>();
        for (i, unit) in units.into_iter().enumerate() {
            let d = unit.description();
            // The trace and the exchange are of Real signals; an FMU's other outputs are not read.
            let output_vrs: Vec<u32> = d.real_outputs().map(|v| v.value_reference).collect();
            let mut inputs = Vec::new();
            for c in system.connections.iter().filter(|c| c.to.0 == system.components[i].name) {
                let from = system
                    .components
                    .iter()
                    .position(|e| e.name == c.from.0)
                    .ok_or(format!("no element '{}'", c.from.0))?;
                let slot = descriptions[from].real_outputs().position(|v| v.name == c.from.1).ok_or_else(|| {
                    format!(
                        "connection from {}.{}: no such Real output (this master passes Real signals)",
                        c.from.0, c.from.1
                    )
                })?;
                let input = d.variable(&c.to.1).map_err(|e| format!("{}: {e}", c.to.0))?;
                if input.causality != "input" || input.type_name != "Real" {
                    return Err(format!("connection to {}.{}: not a Real input", c.to.0, c.to.1));
                }
                inputs.push((input.value_reference, from, first_column(from) + slot));
            }
            elements.push(Element {
                name: system.components[i].name.clone(),
                outputs: first_column(i)..first_column(i) + output_vrs.len(),
                output_vrs,
                unit,
            });
            connected.push(inputs);
        }

        let e = &system.experiment;
        let step = options.step.unwrap_or(e.step);
        let stop = options.stop.unwrap_or(e.stop_time);
        if !(step > 0.0 && step.is_finite() && stop >= e.start_time) {
            return Err(format!("step {step} and stop time {stop} do not make an experiment from {}", e.start_time));
        }
        let mut assignments: Vec<(String, String)> = Vec::new();
        for name in system.bound.iter().chain(&options.parameter_sets) {
            assignments.extend(ssp.parameter_set(name)?.into_iter().map(|(n, _, v)| (n, v)));
        }
        assignments.extend(options.overrides.iter().cloned());
        if let Some(p) = &e.step_parameter {
            assignments.push((p.clone(), format!("{step:e}")));
        }

        let position = |i: usize| order.iter().position(|&o| o == i).expect("every element is ordered");
        // Element i's inputs, as (vr, column): all of them, or those whose sources are visited before it
        // (or after it).
        let inputs_of = |i: usize, before: Option<bool>| {
            connected[i]
                .iter()
                .filter(move |&&(_, from, _)| before.is_none_or(|b| (position(from) < position(i)) == b))
                .map(|&(vr, _, column)| (vr, column))
        };
        let (before_row, after_row): (Vec<Exchange>, Vec<Exchange>) = match options.coupling {
            Coupling::GaussSeidel => (
                order
                    .iter()
                    .flat_map(|&i| Exchange::set(i, inputs_of(i, Some(true))).into_iter().chain([Exchange::Read(i)]))
                    .collect(),
                order.iter().filter_map(|&i| Exchange::set(i, inputs_of(i, Some(false)))).collect(),
            ),
            Coupling::Jacobi => (
                order.iter().map(|&i| Exchange::Read(i)).collect(),
                order.iter().filter_map(|&i| Exchange::set(i, inputs_of(i, None))).collect(),
            ),
        };
        let early = |i: &&usize| elements[**i].unit.description().might_return_early;
        let stepping =
            order.iter().filter(early).chain(order.iter().filter(|i| !early(i))).map(|i| (*i, early(&i))).collect();
        let mut simulation = Simulation {
            point: vec![0.0; columns.len()],
            elements,
            before_row,
            after_row,
            stepping,
            columns,
            recorded,
            start: e.start_time,
            step,
            steps: ((stop - e.start_time) / step).round() as usize,
            k: 0,
            clock: options.clock.clone(),
            stop,
            time: e.start_time,
            done: false,
        };
        for el in &mut simulation.elements {
            el.unit.setup_experiment(e.start_time, options.announce_stop.then_some(stop))?;
            el.unit.enter_initialization()?;
        }
        for (name, text) in &assignments {
            simulation.assign(name, text)?;
        }
        for el in &mut simulation.elements {
            el.unit.exit_initialization()?;
        }
        Ok(simulation)
    }

    fn assign(&mut self, name: &str, text: &str) -> Result<(), String> {
        let (element, variable) =
            name.split_once('.').ok_or_else(|| format!("parameter '{name}' is not <element>.<variable>"))?;
        let el = self
            .elements
            .iter_mut()
            .find(|e| e.name == element)
            .ok_or_else(|| format!("parameter '{name}': no element '{element}'"))?;
        match value_of(el.unit.description(), element, variable, text)? {
            Typed::Real(vr, x) => el.unit.set_reals(&[vr], &[x]),
            Typed::Integer(vr, k) => el.unit.set_integers(&[vr], &[k]),
            Typed::Boolean(vr, b) => el.unit.set_booleans(&[vr], &[b]),
        }
    }

    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// The number of steps; the run records one more row than this.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Whether the last communication point (the stop time) has been advanced.
    pub fn finished(&self) -> bool {
        self.done
    }

    /// The communication step from the current point, and the point it leads to.
    fn next_step(&self) -> (f64, f64) {
        let t = self.time;
        match &self.clock {
            Clock::Grid => {
                let next = self.start + (self.k + 1) as f64 * self.step;
                // Off the grid only after an early return: the step then ends at the next grid point.
                let on_grid = t == self.start + self.k as f64 * self.step;
                (if on_grid { self.step } else { next - t }, next)
            }
            Clock::Summed | Clock::Steps(_) => {
                let wanted = match &self.clock {
                    Clock::Steps(steps) => steps[self.k % steps.len()],
                    _ => self.step,
                };
                let step = if t + wanted > self.stop { self.stop - t } else { wanted };
                (step, if step == wanted { t + step } else { self.stop })
            }
        }
    }

    /// Exchanges the values at the current communication point and writes its row into `row`, one number
    /// per column; then, unless it is the last point, steps every element.
    pub fn advance(&mut self, row: &mut [f64]) -> Result<(), String> {
        if row.len() != self.point.len() {
            return Err(format!("a row of {} numbers for {} columns", row.len(), self.point.len()));
        }
        let t = self.time;
        exchange(&mut self.before_row, &mut self.elements, &mut self.point)?;
        self.point[0] = t;
        row.copy_from_slice(&self.point);
        let last = match self.clock {
            Clock::Grid => self.k >= self.steps,
            Clock::Summed | Clock::Steps(_) => t >= self.stop,
        };
        if !last {
            exchange(&mut self.after_row, &mut self.elements, &mut self.point)?;
            let (step, next) = self.next_step();
            // A unit that may return early steps first; the others then step to the time it reached.
            let mut reached: Option<f64> = None;
            for &(i, may_return_early) in &self.stepping {
                let el = &mut self.elements[i];
                let h = reached.map_or(step, |r| r - t);
                if let Some(r) = el.unit.do_step(t, h)? {
                    if reached.is_some() || !may_return_early {
                        return Err(format!(
                            "{} returned early at {r} after another unit stepped further: this master does not roll \
                             units back",
                            el.name
                        ));
                    }
                    reached = Some(r);
                }
            }
            self.time = reached.unwrap_or(next);
            self.done = false;
            if reached.is_some() {
                // An extra communication point between two of the grid: the grid's count stays.
                return Ok(());
            }
        }
        self.k += 1;
        self.done = last;
        Ok(())
    }

    /// Runs to the stop time, or until a value diverges.
    /// Steps to the end and records the trace's columns at each point; a run stops at the first point
    /// where any value, recorded or not, leaves the finite numbers or exceeds 1e12 in magnitude.
    pub fn run(&mut self) -> Result<Trace, String> {
        let mut values = Vec::with_capacity((self.steps + 1) * self.recorded.len());
        let mut diverged_at = None;
        let mut row = vec![0.0; self.columns.len()];
        while !self.finished() {
            self.advance(&mut row)?;
            values.extend(self.recorded.iter().map(|&i| row[i]));
            if row.iter().any(|x| !x.is_finite() || x.abs() > 1e12) {
                diverged_at = Some(row[0]);
                break;
            }
        }
        for el in &mut self.elements {
            el.unit.terminate()?;
        }
        let columns = self.recorded.iter().map(|&i| self.columns[i].clone()).collect();
        Ok(Trace { columns, values, diverged_at })
    }
}
