use crate::{Kind, ModelDescription, Start, Variable, format_real};
use quick_xml::Writer;
use quick_xml::events::{BytesDecl, BytesStart, Event};
use std::io::Cursor;

pub(crate) type XmlWriter = Writer<Cursor<Vec<u8>>>;

pub(crate) fn bool_text(b: bool) -> &'static str {
    if b { "true" } else { "false" }
}

pub(crate) fn empty(w: &mut XmlWriter, element: BytesStart) {
    w.write_event(Event::Empty(element)).expect("writing to memory");
}

pub(crate) fn open(w: &mut XmlWriter, element: BytesStart) {
    w.write_event(Event::Start(element)).expect("writing to memory");
}

pub(crate) fn close(w: &mut XmlWriter, name: &str) {
    w.write_event(Event::End(quick_xml::events::BytesEnd::new(name))).expect("writing to memory");
}

pub(crate) fn element<'a>(name: &'a str, attributes: &[(&str, &str)]) -> BytesStart<'a> {
    let mut e = BytesStart::new(name);
    for &(key, value) in attributes {
        e.push_attribute((key, value));
    }
    e
}

pub(crate) fn write(d: &ModelDescription, guid: &str) -> String {
    let mut w = Writer::new_with_indent(Cursor::new(Vec::new()), b' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None))).expect("writing to memory");
    let info = &d.info;
    open(
        &mut w,
        element(
            "fmiModelDescription",
            &[
                ("fmiVersion", "2.0"),
                ("modelName", info.model_name),
                ("guid", guid),
                ("description", info.description),
                ("author", info.author),
                ("version", info.version),
                ("generationTool", concat!("model-description ", env!("CARGO_PKG_VERSION"))),
                ("variableNamingConvention", "flat"),
                ("numberOfEventIndicators", "0"),
            ],
        ),
    );
    let caps = &info.capabilities;
    let fmu_state = [
        ("canGetAndSetFMUstate", bool_text(caps.can_get_and_set_fmu_state)),
        ("canSerializeFMUstate", bool_text(caps.can_serialize_fmu_state)),
        ("providesDirectionalDerivative", bool_text(caps.provides_directional_derivative)),
    ];
    if caps.model_exchange {
        let mut attributes = vec![
            ("modelIdentifier", info.model_identifier),
            ("needsExecutionTool", "false"),
            ("completedIntegratorStepNotNeeded", "true"),
            ("canBeInstantiatedOnlyOncePerProcess", "false"),
            ("canNotUseMemoryManagementFunctions", "true"),
        ];
        attributes.extend(fmu_state);
        empty(&mut w, element("ModelExchange", &attributes));
    }
    let max_order = caps.max_output_derivative_order.to_string();
    let mut attributes = vec![
        ("modelIdentifier", info.model_identifier),
        ("needsExecutionTool", "false"),
        ("canHandleVariableCommunicationStepSize", bool_text(caps.can_handle_variable_communication_step_size)),
        ("canInterpolateInputs", bool_text(caps.can_interpolate_inputs)),
        ("maxOutputDerivativeOrder", max_order.as_str()),
        ("canRunAsynchronuously", "false"),
        ("canBeInstantiatedOnlyOncePerProcess", "false"),
        ("canNotUseMemoryManagementFunctions", "true"),
    ];
    attributes.extend(fmu_state);
    empty(&mut w, element("CoSimulation", &attributes));

    write_units(&mut w, info);

    let enum_types = d.enum_types();
    if !enum_types.is_empty() {
        open(&mut w, element("TypeDefinitions", &[]));
        for t in enum_types {
            open(&mut w, element("SimpleType", &[("name", t.name)]));
            open(&mut w, element("Enumeration", &[]));
            for item in t.items {
                let value = item.value.to_string();
                empty(
                    &mut w,
                    element("Item", &[("name", item.name), ("value", &value), ("description", item.description)]),
                );
            }
            close(&mut w, "Enumeration");
            close(&mut w, "SimpleType");
        }
        close(&mut w, "TypeDefinitions");
    }

    write_categories_and_experiment(&mut w, info, "fmi2");

    open(&mut w, element("ModelVariables", &[]));
    for v in &d.variables {
        write_variable(&mut w, v);
    }
    close(&mut w, "ModelVariables");

    open(&mut w, element("ModelStructure", &[]));
    let outputs: Vec<&Variable> = d.variables.iter().filter(|v| v.causality == crate::Causality::Output).collect();
    if !outputs.is_empty() {
        open(&mut w, element("Outputs", &[]));
        for v in outputs {
            write_unknown(&mut w, v, &v.dependencies);
        }
        close(&mut w, "Outputs");
    }
    let derivatives: Vec<&Variable> = d.derivatives().collect();
    if !derivatives.is_empty() {
        open(&mut w, element("Derivatives", &[]));
        for v in derivatives {
            write_unknown(&mut w, v, &v.dependencies);
        }
        close(&mut w, "Derivatives");
    }
    let initial_unknowns = initial_unknowns(d);
    if !initial_unknowns.is_empty() {
        open(&mut w, element("InitialUnknowns", &[]));
        for v in initial_unknowns {
            write_unknown(&mut w, v, &v.initial_dependencies);
        }
        close(&mut w, "InitialUnknowns");
    }
    close(&mut w, "ModelStructure");
    close(&mut w, "fmiModelDescription");

    let mut text = String::from_utf8(w.into_inner().into_inner()).expect("quick-xml writes UTF-8");
    text.push('\n');
    text
}

/// `UnitDefinitions`, the same in FMI 2.0 and 3.0.
/// `ModelStructure/InitialUnknowns`: the outputs, calculated parameters and state derivatives computed at
/// initialization, and the continuous states whose start is not exact.
pub(crate) fn initial_unknowns(d: &ModelDescription) -> Vec<&Variable> {
    let states = d.continuous_states();
    d.variables
        .iter()
        .filter(|v| {
            v.is_initial_unknown()
                || (states.contains(&v.value_reference)
                    && matches!(v.initial, Some(crate::Initial::Approx | crate::Initial::Calculated)))
        })
        .collect()
}

pub(crate) fn write_units(w: &mut XmlWriter, info: &crate::ModelInfo) {
    open(w, element("UnitDefinitions", &[]));
    for unit in &info.units {
        open(w, element("Unit", &[("name", unit.name)]));
        let exponents: Vec<(&str, String)> = [("kg", unit.kg), ("m", unit.m), ("s", unit.s), ("rad", unit.rad)]
            .into_iter()
            .filter(|&(_, e)| e != 0)
            .map(|(n, e)| (n, e.to_string()))
            .collect();
        let mut base: Vec<(&str, &str)> = exponents.iter().map(|(n, e)| (*n, e.as_str())).collect();
        let factor = format_real(unit.factor);
        if unit.factor != 1.0 {
            base.push(("factor", &factor));
        }
        empty(w, element("BaseUnit", &base));
        close(w, "Unit");
    }
    close(w, "UnitDefinitions");
}

/// `LogCategories` and `DefaultExperiment`, the same in FMI 2.0 and 3.0.
/// The categories' descriptions name the statuses of FMI 2 (`fmi2Error`); `status_prefix` is the one of
/// the description written.
pub(crate) fn write_categories_and_experiment(w: &mut XmlWriter, info: &crate::ModelInfo, status_prefix: &str) {
    open(w, element("LogCategories", &[]));
    for c in &info.log_categories {
        let description = c.description.replace("fmi2", status_prefix);
        empty(w, element("Category", &[("name", c.name), ("description", &description)]));
    }
    close(w, "LogCategories");

    let ex = &info.default_experiment;
    let (start, stop, step, tol) =
        (format_real(ex.start_time), format_real(ex.stop_time), format_real(ex.step_size), format_real(ex.tolerance));
    empty(
        w,
        element(
            "DefaultExperiment",
            &[("startTime", &start), ("stopTime", &stop), ("stepSize", &step), ("tolerance", &tol)],
        ),
    );
}

fn write_unknown(w: &mut XmlWriter, v: &Variable, dependencies: &[u32]) {
    let index = (v.value_reference + 1).to_string();
    let deps = dependency_list(dependencies.iter().map(|vr| vr + 1));
    empty(w, element("Unknown", &[("index", &index), ("dependencies", &deps)]));
}

/// A `dependencies` attribute: the numbers in ascending order, each once (FMI 2: indices, FMI 3: value
/// references).
pub(crate) fn dependency_list(numbers: impl Iterator<Item = u32>) -> String {
    let mut sorted: Vec<u32> = numbers.collect();
    sorted.sort_unstable();
    sorted.dedup();
    sorted.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(" ")
}

fn write_variable(w: &mut XmlWriter, v: &Variable) {
    let vr = v.value_reference.to_string();
    let mut attributes = vec![
        ("name", v.name),
        ("valueReference", vr.as_str()),
        ("description", v.description),
        ("causality", v.causality.as_str()),
        ("variability", v.variability.as_str()),
    ];
    if let Some(initial) = v.initial {
        attributes.push(("initial", initial.as_str()));
    }
    open(w, element("ScalarVariable", &attributes));

    let start = v.start.as_ref().map(|s| match s {
        Start::Real(x) => format_real(*x),
        Start::Integer(i) => i.to_string(),
        Start::Boolean(b) => bool_text(*b).to_string(),
        Start::String(s) => s.to_string(),
    });
    let (min, max) = (v.min.map(format_real), v.max.map(format_real));
    let derivative = v.derivative_of.map(|state| (state + 1).to_string());
    let mut typed: Vec<(&str, &str)> = Vec::new();
    let type_name = match v.kind {
        Kind::Real { unit } => {
            if !unit.is_empty() {
                typed.push(("unit", unit));
            }
            "Real"
        }
        Kind::Enumeration(t) => {
            typed.push(("declaredType", t.name));
            "Enumeration"
        }
        _ => v.kind.base_type().as_str(),
    };
    if let Some(start) = &start {
        typed.push(("start", start));
    }
    if let Some(min) = &min {
        typed.push(("min", min));
    }
    if let Some(max) = &max {
        typed.push(("max", max));
    }
    if let Some(index) = &derivative {
        typed.push(("derivative", index));
    }
    empty(w, element(type_name, &typed));
    close(w, "ScalarVariable");
}

/// A `ScalarVariable` as read back from the XML text, for tests and tools that check the file.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedVariable {
    pub name: String,
    pub value_reference: u32,
    pub causality: String,
    pub variability: String,
    pub initial: Option<String>,
    pub type_name: String,
    pub start: Option<String>,
    /// For an output listed under `ModelStructure/Outputs`: the variables (by name) it depends on directly.
    pub dependencies: Option<Vec<String>>,
    /// For a state derivative: the value reference of its state (the `derivative` attribute).
    pub derivative_of: Option<u32>,
}

/// What a master needs of a model description.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedDescription {
    /// 2 or 3: the `fmiVersion` the description follows.
    pub fmi_version: u8,
    /// FMI 2's `guid`, or FMI 3's `instantiationToken`: what the binary is instantiated with.
    pub guid: String,
    pub model_identifier: String,
    /// The identifier of the `ModelExchange` element, if the FMU has that interface.
    pub model_exchange_identifier: Option<String>,
    pub variables: Vec<ParsedVariable>,
    /// FMI 3 co-simulation: a step may end before the time asked (`mightReturnEarlyFromDoStep`).
    pub might_return_early: bool,
    /// The co-simulation interface's `canBeInstantiatedOnlyOncePerProcess`.
    pub once_per_process: bool,
}

impl ParsedDescription {
    pub fn value_reference(&self, name: &str) -> Result<u32, String> {
        self.variables
            .iter()
            .find(|v| v.name == name)
            .map(|v| v.value_reference)
            .ok_or_else(|| format!("{} has no variable '{name}'", self.model_identifier))
    }

    pub fn variable(&self, name: &str) -> Result<&ParsedVariable, String> {
        self.variables
            .iter()
            .find(|v| v.name == name)
            .ok_or_else(|| format!("{} has no variable '{name}'", self.model_identifier))
    }

    /// Whether some output depends directly on this input at a communication point (ModelStructure).
    pub fn feeds_through(&self, input: &str) -> bool {
        self.variables.iter().any(|v| v.dependencies.as_ref().is_some_and(|d| d.iter().any(|n| n == input)))
    }

    pub fn outputs(&self) -> impl Iterator<Item = &ParsedVariable> {
        self.variables.iter().filter(|v| v.causality == "output")
    }

    /// The Real outputs: what a master of Real signals records and passes on.
    pub fn real_outputs(&self) -> impl Iterator<Item = &ParsedVariable> {
        self.outputs().filter(|v| v.type_name == "Real")
    }

    /// The state derivatives in the order of the continuous-state vector, as (state, derivative).
    pub fn states_and_derivatives(&self) -> Vec<(u32, u32)> {
        self.variables.iter().filter_map(|v| v.derivative_of.map(|state| (state, v.value_reference))).collect()
    }
}

/// Reads the `guid` attribute and every `ScalarVariable` of a model description.
pub fn parse_scalar_variables(xml: &str) -> Result<(String, Vec<ParsedVariable>), String> {
    let d = parse_description(xml)?;
    Ok((d.guid, d.variables))
}

/// FMI 3's variable elements under the FMI 2 type names the masters read them by (`Real` for Float64).
fn fmi2_type_name(fmi3_element: &str) -> Option<&'static str> {
    Some(match fmi3_element {
        "Float64" | "Float32" => "Real",
        "Int8" | "UInt8" | "Int16" | "UInt16" | "Int32" | "UInt32" | "Int64" | "UInt64" => "Integer",
        "Enumeration" => "Enumeration",
        "Boolean" => "Boolean",
        "String" => "String",
        "Binary" => "Binary",
        "Clock" => "Clock",
        _ => return None,
    })
}

/// Reads the GUID (FMI 3: the instantiation token), the co-simulation model identifier and every
/// variable, of an FMI 2.0 or 3.0 description.
pub fn parse_description(xml: &str) -> Result<ParsedDescription, String> {
    use quick_xml::Reader;
    let mut reader = Reader::from_str(xml);
    let mut fmi_version = 2u8;
    let mut might_return_early = false;
    let mut once_per_process = false;
    let mut in_variables = false;
    let mut in_structure = false;
    let mut outputs3: Vec<(u32, Vec<u32>)> = Vec::new();
    let mut guid = None;
    let mut model_identifier = None;
    let mut model_exchange_identifier = None;
    let mut variables = Vec::new();
    let mut current: Option<ParsedVariable> = None;
    let mut in_outputs = false;
    let mut outputs: Vec<(usize, Vec<usize>)> = Vec::new();
    let attr = |e: &BytesStart, key: &str| -> Result<Option<String>, String> {
        match e.try_get_attribute(key).map_err(|e| e.to_string())? {
            Some(a) => Ok(Some(a.unescape_value().map_err(|e| e.to_string())?.into_owned())),
            None => Ok(None),
        }
    };
    loop {
        let event = reader.read_event().map_err(|e| e.to_string())?;
        // An FMI 3 variable with children (a String's Start) opens an element; the others are empty.
        let opens = matches!(event, Event::Start(_));
        match event {
            Event::Start(e) | Event::Empty(e) => {
                let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                match name.as_str() {
                    "fmiModelDescription" => {
                        let version = attr(&e, "fmiVersion")?.ok_or("no fmiVersion attribute")?;
                        fmi_version = match version.split('.').next() {
                            Some("2") => 2,
                            Some("3") => 3,
                            _ => return Err(format!("fmiVersion '{version}': only 2.0 and 3.0 are read")),
                        };
                        guid = attr(&e, if fmi_version == 3 { "instantiationToken" } else { "guid" })?;
                    }
                    "ModelVariables" => in_variables = true,
                    "ModelStructure" => in_structure = true,
                    "Output" if fmi_version == 3 && in_structure => {
                        let vr: u32 = attr(&e, "valueReference")?
                            .ok_or("Output without valueReference")?
                            .parse()
                            .map_err(|_| "bad Output valueReference")?;
                        let dependencies: Vec<u32> = match attr(&e, "dependencies")? {
                            Some(list) => list
                                .split_whitespace()
                                .map(|d| d.parse().map_err(|_| "bad dependency value reference"))
                                .collect::<Result<_, _>>()?,
                            None => Vec::new(),
                        };
                        outputs3.push((vr, dependencies));
                    }
                    element if fmi_version == 3 && in_variables && current.is_none() => {
                        let Some(type_name) = fmi2_type_name(element) else { continue };
                        let variable = ParsedVariable {
                            name: attr(&e, "name")?.ok_or("a variable without name")?,
                            value_reference: attr(&e, "valueReference")?
                                .ok_or("a variable without valueReference")?
                                .parse()
                                .map_err(|_| "bad valueReference")?,
                            causality: attr(&e, "causality")?.unwrap_or_else(|| "local".into()),
                            variability: attr(&e, "variability")?.unwrap_or_else(|| {
                                if type_name == "Real" { "continuous".into() } else { "discrete".into() }
                            }),
                            initial: attr(&e, "initial")?,
                            type_name: type_name.to_string(),
                            start: attr(&e, "start")?,
                            dependencies: None,
                            derivative_of: attr(&e, "derivative")?
                                .map(|r| r.parse().map_err(|_| "bad derivative value reference"))
                                .transpose()?,
                        };
                        if opens {
                            current = Some(variable);
                        } else {
                            variables.push(variable);
                        }
                    }
                    "Start" if fmi_version == 3 => {
                        if let Some(v) = current.as_mut() {
                            v.start = attr(&e, "value")?;
                        }
                    }
                    "CoSimulation" => {
                        model_identifier = attr(&e, "modelIdentifier")?;
                        might_return_early = attr(&e, "mightReturnEarlyFromDoStep")?.as_deref() == Some("true");
                        once_per_process = attr(&e, "canBeInstantiatedOnlyOncePerProcess")?.as_deref() == Some("true");
                    }
                    "ModelExchange" => model_exchange_identifier = attr(&e, "modelIdentifier")?,
                    "Outputs" => in_outputs = true,
                    "Unknown" if in_outputs => {
                        let index: usize = attr(&e, "index")?
                            .ok_or("Unknown without index")?
                            .parse()
                            .map_err(|_| "bad Unknown index")?;
                        let dependencies: Vec<usize> = match attr(&e, "dependencies")? {
                            Some(list) => list
                                .split_whitespace()
                                .map(|d| d.parse().map_err(|_| "bad dependency index"))
                                .collect::<Result<_, _>>()?,
                            None => Vec::new(),
                        };
                        outputs.push((index, dependencies));
                    }
                    "ScalarVariable" => {
                        current = Some(ParsedVariable {
                            name: attr(&e, "name")?.ok_or("ScalarVariable without name")?,
                            value_reference: attr(&e, "valueReference")?
                                .ok_or("ScalarVariable without valueReference")?
                                .parse()
                                .map_err(|_| "bad valueReference")?,
                            causality: attr(&e, "causality")?.unwrap_or_else(|| "local".into()),
                            variability: attr(&e, "variability")?.unwrap_or_else(|| "continuous".into()),
                            initial: attr(&e, "initial")?,
                            type_name: String::new(),
                            start: None,
                            dependencies: None,
                            derivative_of: None,
                        })
                    }
                    "Real" | "Integer" | "Boolean" | "String" | "Enumeration" => {
                        if let Some(v) = current.as_mut() {
                            v.type_name = name;
                            v.start = attr(&e, "start")?;
                            let derivative: Option<u32> = attr(&e, "derivative")?
                                .map(|i| i.parse().map_err(|_| "bad derivative index"))
                                .transpose()?;
                            v.derivative_of = match derivative {
                                Some(index) => {
                                    Some(index.checked_sub(1).ok_or("derivative index 0 names no variable")?)
                                }
                                None => None,
                            };
                        }
                    }
                    _ => {}
                }
            }
            Event::End(e) if e.name().as_ref() == b"Outputs" => in_outputs = false,
            Event::End(e) if e.name().as_ref() == b"ModelVariables" => in_variables = false,
            Event::End(e) if e.name().as_ref() == b"ModelStructure" => in_structure = false,
            Event::End(e)
                if fmi_version == 3
                    && current.is_some()
                    && fmi2_type_name(&String::from_utf8_lossy(e.name().as_ref())).is_some() =>
            {
                variables.push(current.take().ok_or("unbalanced variable element")?);
            }
            Event::End(e) if e.name().as_ref() == b"ScalarVariable" => {
                variables.push(current.take().ok_or("unbalanced ScalarVariable")?);
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if fmi_version == 3 {
        let by_reference = |variables: &[ParsedVariable], vr: u32| -> Result<usize, String> {
            variables
                .iter()
                .position(|v| v.value_reference == vr)
                .ok_or_else(|| format!("ModelStructure names value reference {vr}, which no variable has"))
        };
        for (vr, dependencies) in &outputs3 {
            let names = dependencies
                .iter()
                .map(|&d| Ok(variables[by_reference(&variables, d)?].name.clone()))
                .collect::<Result<_, String>>()?;
            let i = by_reference(&variables, *vr)?;
            variables[i].dependencies = Some(names);
        }
    }
    let name_of = |index: usize| -> Result<String, String> {
        variables
            .get(index.wrapping_sub(1))
            .map(|v: &ParsedVariable| v.name.clone())
            .ok_or_else(|| format!("ModelStructure index {index} names no variable"))
    };
    let mut resolved = Vec::new();
    for (index, dependencies) in &outputs {
        resolved.push((*index - 1, dependencies.iter().map(|&d| name_of(d)).collect::<Result<Vec<_>, _>>()?));
        name_of(*index)?;
    }
    for (i, dependencies) in resolved {
        variables[i].dependencies = Some(dependencies);
    }
    Ok(ParsedDescription {
        fmi_version,
        guid: guid.ok_or(if fmi_version == 3 { "no instantiationToken attribute" } else { "no guid attribute" })?,
        model_identifier: model_identifier.ok_or("no CoSimulation element with a modelIdentifier")?,
        model_exchange_identifier,
        variables,
        might_return_early,
        once_per_process,
    })
}
