//! A system described as an SSP 1.0 archive: the FMUs under `resources/`, every connection, the
//! experiment, and parameter sets (`.ssv`). A [`LoopDescription`] (the gyroscope loop's is
//! `packaging::gyroscope_loop`) is turned into the archive by [`write`], and every master, this crate's
//! and the Python runner, reads the archive.
//!
//! SSP 1.0 has no element for a master's step, so it travels as an annotation of `DefaultExperiment`
//! (type [`MASTER_ANNOTATION`]): the communication step, and the parameter that must equal it (the
//! controller's sample period), so that changing the step changes both.

use crate::archive::{self, Limits};
use fmi2_framework::model_description::{ModelDescription, format_real};
use quick_xml::Reader;
use quick_xml::Writer;
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};
use std::io::Write;
use std::path::Path;

pub const SSD_NAMESPACE: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
pub const SSC_NAMESPACE: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
pub const SSV_NAMESPACE: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
pub const MASTER_ANNOTATION: &str = "org.gyroscope-fmus.master";
/// OMSimulator reads its master's settings only from its own annotation of the system; without it its
/// command line cannot import the archive, and its SSP API steps at its default of 1e-3.
pub const OMSIMULATOR_ANNOTATION: &str = "org.openmodelica";
/// OMSimulator's importer looks the elements up by the literal prefix `oms`, so the prefix is this one.
pub const OMSIMULATOR_NAMESPACE: &str =
    "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd";
const MASTER_NAMESPACE: &str = "urn:gyroscope-fmus:master";

#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
}

impl Value {
    fn ssv_element(&self) -> (&'static str, String) {
        match self {
            Value::Real(x) => ("ssv:Real", format_real(*x)),
            Value::Integer(k) => ("ssv:Integer", k.to_string()),
            Value::Boolean(b) => ("ssv:Boolean", b.to_string()),
        }
    }
}

/// A named set of parameter values; names are `<element>.<variable>`.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterSet {
    pub name: String,
    pub description: String,
    pub values: Vec<(String, Value)>,
}

/// Where the parameter set of this name lives in the archive.
pub fn parameter_set_resource(name: &str) -> String {
    format!("resources/{name}.ssv")
}

#[derive(Clone, Debug, PartialEq)]
pub struct Component {
    pub name: String,
    pub model_identifier: String,
}

impl Component {
    pub fn source(&self) -> String {
        format!("resources/{}.fmu", self.model_identifier)
    }
}

/// An output of one element feeding an input of another.
#[derive(Clone, Debug, PartialEq)]
pub struct Connection {
    pub from: (String, String),
    pub to: (String, String),
}

/// What the master needs besides the structure: the experiment and the step.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    pub start_time: f64,
    pub stop_time: f64,
    pub step: f64,
    /// The parameter (`element.variable`) that the master sets to the step.
    pub step_parameter: Option<String>,
}

/// A system of FMUs, as written to and read from `SystemStructure.ssd`.
#[derive(Clone, Debug, PartialEq)]
pub struct System {
    pub name: String,
    pub description: String,
    pub components: Vec<Component>,
    pub connections: Vec<Connection>,
    pub experiment: Experiment,
    /// Parameter sets the SSD binds: applied before any a run chooses.
    pub bound: Vec<String>,
}

/// A loop: its system and the parameter sets that travel with it.
pub struct LoopDescription {
    pub system: System,
    pub parameter_sets: Vec<ParameterSet>,
}

pub fn connection(from: &str, output: &str, to: &str, input: &str) -> Connection {
    Connection { from: (from.into(), output.into()), to: (to.into(), input.into()) }
}

fn io(e: impl std::fmt::Display) -> String {
    e.to_string()
}

fn start<'a>(name: &'a str, attributes: &[(&str, &str)]) -> BytesStart<'a> {
    let mut e = BytesStart::new(name);
    for (k, v) in attributes {
        e.push_attribute((*k, *v));
    }
    e
}

struct Xml(Writer<Vec<u8>>);

impl Xml {
    fn new() -> Result<Xml, String> {
        let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
        w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None))).map_err(io)?;
        Ok(Xml(w))
    }

    fn open(&mut self, name: &str, attributes: &[(&str, &str)]) -> Result<(), String> {
        self.0.write_event(Event::Start(start(name, attributes))).map_err(io)
    }

    fn empty(&mut self, name: &str, attributes: &[(&str, &str)]) -> Result<(), String> {
        self.0.write_event(Event::Empty(start(name, attributes))).map_err(io)
    }

    fn close(&mut self, name: &str) -> Result<(), String> {
        self.0.write_event(Event::End(BytesEnd::new(name))).map_err(io)
    }

    fn finish(self) -> String {
        String::from_utf8(self.0.into_inner()).expect("the writer writes UTF-8")
    }
}

fn type_element(type_name: &str) -> &'static str {
    match type_name {
        "Real" => "ssc:Real",
        "Boolean" => "ssc:Boolean",
        "String" => "ssc:String",
        _ => "ssc:Integer",
    }
}

/// `SystemStructure.ssd`: each component lists its outputs and its connected inputs (a connector left
/// open would be an input nobody sets).
pub fn ssd(system: &System, descriptions: &[&ModelDescription]) -> Result<String, String> {
    let mut x = Xml::new()?;
    let tool = format!("cosim-master {}", env!("CARGO_PKG_VERSION"));
    x.open(
        "ssd:SystemStructureDescription",
        &[
            ("xmlns:ssc", SSC_NAMESPACE),
            ("xmlns:ssd", SSD_NAMESPACE),
            ("xmlns:ssv", SSV_NAMESPACE),
            ("xmlns:oms", OMSIMULATOR_NAMESPACE),
            ("version", "1.0"),
            ("name", &system.name),
            ("generationTool", &tool),
        ],
    )?;
    x.open("ssd:System", &[("name", &system.name), ("description", &system.description)])?;
    if !system.bound.is_empty() {
        x.open("ssd:ParameterBindings", &[])?;
        for name in &system.bound {
            x.empty("ssd:ParameterBinding", &[("source", &parameter_set_resource(name))])?;
        }
        x.close("ssd:ParameterBindings")?;
    }
    x.open("ssd:Elements", &[])?;
    for (component, description) in system.components.iter().zip(descriptions) {
        x.open(
            "ssd:Component",
            &[("name", &component.name), ("type", "application/x-fmu-sharedlibrary"), ("source", &component.source())],
        )?;
        x.open("ssd:Connectors", &[])?;
        for v in &description.variables {
            let connected = system.connections.iter().any(|c| c.to == (component.name.clone(), v.name.to_string()));
            let kind = match v.causality.as_str() {
                "output" => "output",
                "input" if connected => "input",
                _ => continue,
            };
            x.open("ssd:Connector", &[("name", v.name), ("kind", kind)])?;
            x.empty(type_element(v.kind.base_type().as_str()), &[])?;
            x.close("ssd:Connector")?;
        }
        x.close("ssd:Connectors")?;
        x.close("ssd:Component")?;
    }
    x.close("ssd:Elements")?;
    x.open("ssd:Connections", &[])?;
    for c in &system.connections {
        x.empty(
            "ssd:Connection",
            &[
                ("startElement", &c.from.0),
                ("startConnector", &c.from.1),
                ("endElement", &c.to.0),
                ("endConnector", &c.to.1),
            ],
        )?;
    }
    x.close("ssd:Connections")?;
    let e = &system.experiment;
    // The same step for OMSimulator's fixed-step master, which reads no other tool's annotation.
    x.open("ssd:Annotations", &[])?;
    x.open("ssc:Annotation", &[("type", OMSIMULATOR_ANNOTATION)])?;
    x.open("oms:Annotations", &[])?;
    x.open("oms:SimulationInformation", &[])?;
    x.empty("oms:FixedStepMaster", &[("description", "oms-ma"), ("stepSize", &format_real(e.step))])?;
    x.close("oms:SimulationInformation")?;
    x.close("oms:Annotations")?;
    x.close("ssc:Annotation")?;
    x.close("ssd:Annotations")?;
    x.close("ssd:System")?;
    x.open(
        "ssd:DefaultExperiment",
        &[("startTime", &format_real(e.start_time)), ("stopTime", &format_real(e.stop_time))],
    )?;
    x.open("ssd:Annotations", &[])?;
    x.open("ssc:Annotation", &[("type", MASTER_ANNOTATION)])?;
    let step = format_real(e.step);
    let mut master = vec![("xmlns", MASTER_NAMESPACE), ("algorithm", "GaussSeidel"), ("stepSize", step.as_str())];
    if let Some(p) = &e.step_parameter {
        master.push(("stepParameter", p.as_str()));
    }
    x.empty("Master", &master)?;
    x.close("ssc:Annotation")?;
    x.close("ssd:Annotations")?;
    x.close("ssd:DefaultExperiment")?;
    x.close("ssd:SystemStructureDescription")?;
    Ok(x.finish())
}

pub fn ssv(set: &ParameterSet) -> Result<String, String> {
    let mut x = Xml::new()?;
    x.open(
        "ssv:ParameterSet",
        &[
            ("xmlns:ssc", SSC_NAMESPACE),
            ("xmlns:ssv", SSV_NAMESPACE),
            ("version", "1.0"),
            ("name", &set.name),
            ("description", &set.description),
        ],
    )?;
    x.open("ssv:Parameters", &[])?;
    for (name, value) in &set.values {
        x.open("ssv:Parameter", &[("name", name)])?;
        let (element, text) = value.ssv_element();
        x.empty(element, &[("value", &text)])?;
        x.close("ssv:Parameter")?;
    }
    x.close("ssv:Parameters")?;
    x.close("ssv:ParameterSet")?;
    Ok(x.finish())
}

/// Writes the SSP archive of `description` with the given `.fmu` files (one per model identifier).
/// The catalog gives the model descriptions of the components (their connectors' types and units).
pub fn write(
    description: &LoopDescription,
    catalog: crate::catalog::Catalog,
    fmus: &[(String, std::path::PathBuf)],
    out: &Path,
) -> Result<(), String> {
    let system = &description.system;
    let tables = catalog.descriptions(system.components.iter().map(|c| c.model_identifier.as_str()))?;
    let file = std::fs::File::create(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .unix_permissions(0o644);
    // The .fmu archives are stored as they are: they are compressed already, and deflating them again
    // saves nearly nothing while every run that opens the SSP would pay to inflate them.
    let stored = options.compression_method(zip::CompressionMethod::Stored);
    let mut entry = |name: &str, bytes: &[u8]| -> Result<(), String> {
        zip.start_file(name, if name.ends_with(".fmu") { stored } else { options }).map_err(io)?;
        zip.write_all(bytes).map_err(io)
    };
    entry("SystemStructure.ssd", ssd(system, &tables)?.as_bytes())?;
    for set in &description.parameter_sets {
        entry(&parameter_set_resource(&set.name), ssv(set)?.as_bytes())?;
    }
    for component in &system.components {
        let (_, path) = fmus
            .iter()
            .find(|(id, _)| *id == component.model_identifier)
            .ok_or_else(|| format!("no .fmu given for {}", component.model_identifier))?;
        let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        entry(&component.source(), &bytes)?;
    }
    zip.finish().map_err(io)?;
    Ok(())
}

/// An SSP archive opened for reading.
pub struct Ssp {
    archive: zip::ZipArchive<std::io::BufReader<std::fs::File>>,
    pub system: System,
    limits: Limits,
}

fn attributes(e: &BytesStart) -> Result<Vec<(String, String)>, String> {
    e.attributes()
        .map(|a| {
            let a = a.map_err(io)?;
            Ok((String::from_utf8_lossy(a.key.as_ref()).into_owned(), a.unescape_value().map_err(io)?.into_owned()))
        })
        .collect()
}

fn get<'a>(attributes: &'a [(String, String)], key: &str, element: &str) -> Result<&'a str, String> {
    attributes.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str()).ok_or_else(|| format!("{element} without {key}"))
}

fn number(text: &str, what: &str) -> Result<f64, String> {
    text.parse().map_err(|_| format!("{what} '{text}' is not a number"))
}

impl Ssp {
    /// Opens an SSP with the default limits of [`Limits`].
    pub fn open(path: &Path) -> Result<Ssp, String> {
        Ssp::open_within(path, Limits::DEFAULT)
    }

    /// Opens an untrusted SSP: every entry checked against `limits` and the rules of [`crate::archive`]
    /// (exactly one SystemStructure.ssd among them) before the SSD is read and parsed.
    pub fn open_within(path: &Path, limits: Limits) -> Result<Ssp, String> {
        let file = std::fs::File::open(path).map_err(|e| format!("cannot open {}: {e}", path.display()))?;
        let label = path.display().to_string();
        let mut archive = archive::open(std::io::BufReader::new(file), &label, &limits)?;
        let ssd = archive::read_entry(&mut archive, "SystemStructure.ssd", limits.max_xml_bytes, &label)?;
        let ssd = String::from_utf8(ssd).map_err(|_| format!("{label}: SystemStructure.ssd is not UTF-8"))?;
        let system = parse_ssd(&ssd).map_err(|e| format!("{label}: SystemStructure.ssd: {e}"))?;
        Ok(Ssp { archive, system, limits })
    }

    pub fn entry(&mut self, name: &str) -> Result<Vec<u8>, String> {
        let limit = if name.ends_with(".ssv") { self.limits.max_xml_bytes } else { self.limits.max_entry_bytes };
        archive::read_entry(&mut self.archive, name, limit, "the SSP")
    }

    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The parameter sets the archive carries, by name.
    pub fn parameter_set_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self
            .archive
            .file_names()
            .filter_map(|n| n.strip_prefix("resources/").and_then(|n| n.strip_suffix(".ssv")).map(String::from))
            .collect();
        names.sort();
        names
    }

    /// The values of `resources/<name>.ssv`, as type and text.
    pub fn parameter_set(&mut self, name: &str) -> Result<Vec<(String, String, String)>, String> {
        let bytes = self
            .entry(&parameter_set_resource(name))
            .map_err(|e| format!("{e} (parameter sets in this SSP: {})", self.parameter_set_names().join(", ")))?;
        parse_ssv(&String::from_utf8_lossy(&bytes))
    }
}

fn local(name: &[u8]) -> String {
    let name = String::from_utf8_lossy(name);
    name.rsplit(':').next().unwrap_or_default().to_string()
}

pub fn parse_ssd(xml: &str) -> Result<System, String> {
    let mut reader = Reader::from_str(xml);
    let mut system = System {
        name: String::new(),
        description: String::new(),
        components: Vec::new(),
        connections: Vec::new(),
        experiment: Experiment { start_time: 0.0, stop_time: f64::NAN, step: f64::NAN, step_parameter: None },
        bound: Vec::new(),
    };
    let mut depth_of_system = 0;
    let mut depth: usize = 0;
    loop {
        let event = reader.read_event().map_err(io)?;
        let (e, empty) = match &event {
            Event::Start(e) => (e, false),
            Event::Empty(e) => (e, true),
            Event::End(_) => {
                depth = depth.checked_sub(1).ok_or("an end tag without its start")?;
                continue;
            }
            Event::Eof => {
                if depth != 0 {
                    return Err(format!("the document ends with {depth} elements still open (truncated?)"));
                }
                break;
            }
            _ => continue,
        };
        let a = attributes(e)?;
        let name = local(e.name().as_ref());
        match name.as_str() {
            "System" if depth_of_system == 0 => {
                depth_of_system = depth + 1;
                system.name = get(&a, "name", "System")?.into();
                system.description = get(&a, "description", "System").unwrap_or_default().into();
            }
            "System" => return Err("nested systems are not supported by this master".into()),
            "ParameterBinding" if depth == depth_of_system + 1 => {
                let source = get(&a, "source", "ParameterBinding")?;
                let name = source
                    .strip_prefix("resources/")
                    .and_then(|s| s.strip_suffix(".ssv"))
                    .ok_or_else(|| format!("parameter binding '{source}' is not a resources/<name>.ssv file"))?;
                system.bound.push(name.into());
            }
            "Component" => {
                let source = get(&a, "source", "Component")?;
                let identifier = source
                    .strip_prefix("resources/")
                    .and_then(|s| s.strip_suffix(".fmu"))
                    .filter(|id| archive::is_plain_name(id))
                    .ok_or_else(|| {
                        format!("component source '{source}' is not a resources/<model>.fmu file of this archive")
                    })?;
                let name = get(&a, "name", "Component")?;
                if system.components.iter().any(|c| c.name == name) {
                    return Err(format!("two components are named '{name}'"));
                }
                if !archive::is_plain_name(name) {
                    return Err(format!("component name '{name}' is not a plain name (letters, digits, _ - .)"));
                }
                system.components.push(Component { name: name.into(), model_identifier: identifier.into() });
            }
            "Connection" => system.connections.push(Connection {
                from: (get(&a, "startElement", "Connection")?.into(), get(&a, "startConnector", "Connection")?.into()),
                to: (get(&a, "endElement", "Connection")?.into(), get(&a, "endConnector", "Connection")?.into()),
            }),
            "DefaultExperiment" => {
                if let Ok(t) = get(&a, "startTime", "DefaultExperiment") {
                    system.experiment.start_time = number(t, "startTime")?;
                }
                system.experiment.stop_time = number(get(&a, "stopTime", "DefaultExperiment")?, "stopTime")?;
            }
            "Master" => {
                system.experiment.step = number(get(&a, "stepSize", "Master")?, "stepSize")?;
                system.experiment.step_parameter = get(&a, "stepParameter", "Master").ok().map(String::from);
                let algorithm = get(&a, "algorithm", "Master")?;
                if algorithm != "GaussSeidel" {
                    return Err(format!("master algorithm '{algorithm}' is not GaussSeidel"));
                }
            }
            _ => {}
        }
        if !empty {
            depth += 1;
        }
    }
    if system.components.is_empty() {
        return Err("the SSD has no components".into());
    }
    if !(system.experiment.step > 0.0) {
        return Err(format!("the SSD gives no positive step (annotation {MASTER_ANNOTATION} of DefaultExperiment)"));
    }
    Ok(system)
}

/// Each parameter as (name, type, value text).
pub fn parse_ssv(xml: &str) -> Result<Vec<(String, String, String)>, String> {
    let mut reader = Reader::from_str(xml);
    let mut values = Vec::new();
    let mut current: Option<String> = None;
    loop {
        match reader.read_event().map_err(io)? {
            Event::Start(e) | Event::Empty(e) => {
                let a = attributes(&e)?;
                match local(e.name().as_ref()).as_str() {
                    "Parameter" => current = Some(get(&a, "name", "Parameter")?.into()),
                    kind @ ("Real" | "Integer" | "Boolean" | "Enumeration" | "String") => {
                        let name = current.take().ok_or_else(|| format!("a {kind} value outside a Parameter"))?;
                        values.push((name, kind.to_string(), get(&a, "value", kind)?.to_string()));
                    }
                    _ => {}
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    Ok(values)
}
