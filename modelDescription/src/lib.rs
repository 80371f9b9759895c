//! The variable table of an FMI 2.0 co-simulation FMU and everything derived from it:
//! `modelDescription.xml`, its GUID and the HTML documentation page.
//!
//! The table is the single source of truth: the binary takes its value references and start values
//! from the same `ModelDescription` that writes the XML, so the two cannot drift apart.

mod html;
mod xml;
mod xml3;

pub use html::{documentation_html, variables_markdown};
pub use xml::{ParsedDescription, ParsedVariable, parse_description, parse_scalar_variables};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
}

impl Causality {
    pub fn as_str(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

impl Variability {
    pub fn as_str(self) -> &'static str {
        match self {
            Variability::Constant => "constant",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
}

impl Initial {
    pub fn as_str(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Approx => "approx",
            Initial::Calculated => "calculated",
        }
    }
}

/// One item of an enumeration type: name, value, description.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnumItem {
    pub name: &'static str,
    pub value: i32,
    pub description: &'static str,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnumType {
    pub name: &'static str,
    pub items: &'static [EnumItem],
}

/// The FMI base type of a variable; an enumeration is read and written through the Integer API.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    Real { unit: &'static str },
    Integer,
    Boolean,
    String,
    Enumeration(&'static EnumType),
}

impl Kind {
    pub fn base_type(&self) -> BaseType {
        match self {
            Kind::Real { .. } => BaseType::Real,
            Kind::Integer | Kind::Enumeration(_) => BaseType::Integer,
            Kind::Boolean => BaseType::Boolean,
            Kind::String => BaseType::String,
        }
    }
}

/// The four value arrays of the FMI API.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseType {
    Real,
    Integer,
    Boolean,
    String,
}

impl BaseType {
    pub fn as_str(self) -> &'static str {
        match self {
            BaseType::Real => "Real",
            BaseType::Integer => "Integer",
            BaseType::Boolean => "Boolean",
            BaseType::String => "String",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Start {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(&'static str),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    pub name: &'static str,
    pub value_reference: u32,
    pub description: &'static str,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Option<Initial>,
    pub kind: Kind,
    pub start: Option<Start>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    /// For outputs and state derivatives: the inputs and continuous states it depends on directly
    /// (ModelStructure/Outputs and Derivatives).
    pub dependencies: Vec<u32>,
    /// For a state derivative: the value reference of the continuous state it is the derivative of.
    pub derivative_of: Option<u32>,
    /// For initial unknowns: the parameters and inputs its initial value is computed from.
    pub initial_dependencies: Vec<u32>,
}

impl Variable {
    fn new(name: &'static str, kind: Kind, causality: Causality, variability: Variability) -> Self {
        Variable {
            name,
            value_reference: u32::MAX,
            description: "",
            causality,
            variability,
            initial: None,
            kind,
            start: None,
            min: None,
            max: None,
            dependencies: Vec::new(),
            initial_dependencies: Vec::new(),
            derivative_of: None,
        }
    }

    /// A fixed parameter with an exact start value.
    pub fn parameter(name: &'static str, unit: &'static str, start: f64) -> Self {
        let mut v = Variable::new(name, Kind::Real { unit }, Causality::Parameter, Variability::Fixed);
        v.initial = Some(Initial::Exact);
        v.start = Some(Start::Real(start));
        v
    }

    pub fn integer_parameter(name: &'static str, start: i32) -> Self {
        let mut v = Variable::new(name, Kind::Integer, Causality::Parameter, Variability::Fixed);
        v.initial = Some(Initial::Exact);
        v.start = Some(Start::Integer(start));
        v
    }

    pub fn boolean_parameter(name: &'static str, start: bool) -> Self {
        let mut v = Variable::new(name, Kind::Boolean, Causality::Parameter, Variability::Fixed);
        v.initial = Some(Initial::Exact);
        v.start = Some(Start::Boolean(start));
        v
    }

    pub fn enumeration_parameter(name: &'static str, ty: &'static EnumType, start: i32) -> Self {
        let mut v = Variable::new(name, Kind::Enumeration(ty), Causality::Parameter, Variability::Fixed);
        v.initial = Some(Initial::Exact);
        v.start = Some(Start::Integer(start));
        v
    }

    /// A parameter the model computes from other parameters.
    pub fn calculated(name: &'static str, unit: &'static str) -> Self {
        let mut v = Variable::new(name, Kind::Real { unit }, Causality::CalculatedParameter, Variability::Fixed);
        v.initial = Some(Initial::Calculated);
        v
    }

    /// An Integer the model computes from other parameters.
    pub fn calculated_integer(name: &'static str) -> Self {
        let mut v = Variable::new(name, Kind::Integer, Causality::CalculatedParameter, Variability::Fixed);
        v.initial = Some(Initial::Calculated);
        v
    }

    /// A continuous real input; inputs carry a start value and no `initial` attribute.
    pub fn input(name: &'static str, unit: &'static str, start: f64) -> Self {
        let mut v = Variable::new(name, Kind::Real { unit }, Causality::Input, Variability::Continuous);
        v.start = Some(Start::Real(start));
        v
    }

    pub fn output(name: &'static str, unit: &'static str) -> Self {
        let mut v = Variable::new(name, Kind::Real { unit }, Causality::Output, Variability::Continuous);
        v.initial = Some(Initial::Calculated);
        v
    }

    /// The time derivative of the continuous state `state` (Model Exchange), which the model computes.
    pub fn derivative(name: &'static str, unit: &'static str, state: u32) -> Self {
        let mut v = Variable::new(name, Kind::Real { unit }, Causality::Local, Variability::Continuous);
        v.initial = Some(Initial::Calculated);
        v.derivative_of = Some(state);
        v
    }

    /// A parameter that may also change between communication steps.
    pub fn tunable(mut self) -> Self {
        self.variability = Variability::Tunable;
        self
    }

    pub fn described(mut self, description: &'static str) -> Self {
        self.description = description;
        self
    }

    pub fn bounded(mut self, min: Option<f64>, max: Option<f64>) -> Self {
        self.min = min;
        self.max = max;
        self
    }

    pub fn depends_on(mut self, vrs: &[u32]) -> Self {
        self.dependencies = vrs.to_vec();
        self
    }

    pub fn initially_from(mut self, vrs: &[u32]) -> Self {
        self.initial_dependencies = vrs.to_vec();
        self
    }

    pub fn unit(&self) -> Option<&'static str> {
        match self.kind {
            Kind::Real { unit } if !unit.is_empty() => Some(unit),
            _ => None,
        }
    }

    /// Whether the variable belongs under `ModelStructure/InitialUnknowns` by itself: an output computed
    /// at initialization, a calculated parameter, or a state derivative (continuous states that are not
    /// outputs are added by the description, which knows them).
    pub fn is_initial_unknown(&self) -> bool {
        matches!(
            (self.causality, self.initial),
            (Causality::Output, Some(Initial::Approx | Initial::Calculated)) | (Causality::CalculatedParameter, _)
        ) || self.derivative_of.is_some()
    }
}

/// A unit of the `UnitDefinitions` element: exponents of the SI base units kg, m, s, rad, and a factor.
#[derive(Clone, Debug, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub rad: i32,
    pub factor: f64,
}

impl Unit {
    pub const fn si(name: &'static str, kg: i32, m: i32, s: i32, rad: i32) -> Self {
        Unit { name, kg, m, s, rad, factor: 1.0 }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct DefaultExperiment {
    pub start_time: f64,
    pub stop_time: f64,
    pub step_size: f64,
    pub tolerance: f64,
}

impl DefaultExperiment {
    /// From t = 0 to `stop_time` in steps of `step_size`; a tolerance of 1e-9 for masters that use one.
    pub fn fixed_step(stop_time: f64, step_size: f64) -> Self {
        DefaultExperiment { start_time: 0.0, stop_time, step_size, tolerance: 1e-9 }
    }
}

/// The capability flags; each must say what the binary really does.
#[derive(Clone, Debug, PartialEq)]
pub struct Capabilities {
    pub can_handle_variable_communication_step_size: bool,
    pub can_get_and_set_fmu_state: bool,
    pub can_serialize_fmu_state: bool,
    /// Co-simulation: inputs follow the derivatives set by fmi2SetRealInputDerivatives over a step.
    pub can_interpolate_inputs: bool,
    /// Co-simulation: the highest order fmi2GetRealOutputDerivatives answers.
    pub max_output_derivative_order: u32,
    pub provides_directional_derivative: bool,
    /// The FMU also carries the Model Exchange interface (its continuous states are the variables that
    /// a state derivative names).
    pub model_exchange: bool,
    /// FMI 3 co-simulation: the model acts at instants of its own (a sampled law), where a step may
    /// return early (`mightReturnEarlyFromDoStep`) and the master may handle them in Event Mode
    /// (`hasEventMode`); `fixedInternalStepSize` names the variable that holds their spacing.
    pub internal_instants: Option<InternalInstants>,
    /// The FMI 3 archive also offers Model Exchange (an FMU without continuous states whose outputs are
    /// functions of time, with time events): the FMI 2 archive, published before, stays as it is.
    pub fmi3_model_exchange: bool,
}

/// The instants a co-simulation FMU acts at by itself, for FMI 3's description.
#[derive(Clone, Debug, PartialEq)]
pub struct InternalInstants {
    /// The variable whose start value is the spacing of the instants (`fixedInternalStepSize`).
    pub spacing_variable: &'static str,
}

impl Capabilities {
    /// A co-simulation-only FMU with serializable FMU state and nothing optional beyond it.
    pub fn co_simulation(variable_steps: bool) -> Self {
        Capabilities {
            can_handle_variable_communication_step_size: variable_steps,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            can_interpolate_inputs: false,
            max_output_derivative_order: 0,
            provides_directional_derivative: false,
            model_exchange: false,
            internal_instants: None,
            fmi3_model_exchange: false,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct LogCategory {
    pub name: &'static str,
    pub description: &'static str,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ModelInfo {
    pub model_name: &'static str,
    pub model_identifier: &'static str,
    pub description: &'static str,
    pub author: &'static str,
    pub version: &'static str,
    pub capabilities: Capabilities,
    pub units: Vec<Unit>,
    pub log_categories: Vec<LogCategory>,
    pub default_experiment: DefaultExperiment,
    /// HTML fragment with the equations, for `documentation/index.html`.
    pub equations_html: &'static str,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ModelDescription {
    pub info: ModelInfo,
    pub variables: Vec<Variable>,
    /// The continuous states in the order of their derivatives, listed once: Model Exchange calls that
    /// run at every solver evaluation read it.
    states: Vec<u32>,
    guid: String,
    instantiation_token: String,
}

#[derive(Debug, Clone, PartialEq)]
pub struct TableError(pub String);

impl std::fmt::Display for TableError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl ModelDescription {
    /// Checks the table for the rules of the FMI 2.0 standard that a static validator misses, and derives
    /// the GUID from the content.
    pub fn new(info: ModelInfo, variables: Vec<Variable>) -> Result<Self, TableError> {
        let mut names = std::collections::HashSet::new();
        for (index, v) in variables.iter().enumerate() {
            let err = |what: &str| Err(TableError(format!("variable '{}': {what}", v.name)));
            if v.value_reference as usize != index {
                return err("value reference must equal its position in the table");
            }
            if !names.insert(v.name) {
                return err("duplicate name");
            }
            if v.description.is_empty() {
                return err("missing description");
            }
            if v.causality == Causality::Input && v.initial.is_some() {
                return err("an input carries no initial attribute");
            }
            let needs_start =
                v.causality == Causality::Input || matches!(v.initial, Some(Initial::Exact | Initial::Approx));
            if needs_start != v.start.is_some() {
                return err("start value present exactly when initial is exact/approx or the variable is an input");
            }
            if let Some(start) = &v.start {
                let matches_type = matches!(
                    (start, v.kind.base_type()),
                    (Start::Real(_), BaseType::Real)
                        | (Start::Integer(_), BaseType::Integer)
                        | (Start::Boolean(_), BaseType::Boolean)
                        | (Start::String(_), BaseType::String)
                );
                if !matches_type {
                    return err("start value of the wrong type");
                }
            }
            if let Some(unit) = v.unit()
                && !info.units.iter().any(|u| u.name == unit)
            {
                return err("unit not declared in UnitDefinitions");
            }
            for &dep in v.dependencies.iter().chain(&v.initial_dependencies).chain(&v.derivative_of) {
                if dep as usize >= variables.len() {
                    return err("dependency on an unknown value reference");
                }
            }
            if !v.dependencies.is_empty() && v.causality != Causality::Output && v.derivative_of.is_none() {
                return err("only outputs and state derivatives list direct dependencies");
            }
            if let Some(state) = v.derivative_of {
                if !info.capabilities.model_exchange {
                    return err("a state derivative needs the Model Exchange interface");
                }
                let s = &variables[state as usize];
                if s.kind.base_type() != BaseType::Real || s.variability != Variability::Continuous {
                    return err("the state of a derivative is a continuous Real");
                }
                if variables.iter().filter(|other| other.derivative_of == Some(state)).count() != 1 {
                    return err("each continuous state has one derivative");
                }
            }
        }
        let states = variables.iter().filter_map(|v| v.derivative_of).collect();
        if let Some(instants) = &info.capabilities.internal_instants {
            let spacing = variables.iter().find(|v| v.name == instants.spacing_variable);
            let positive_parameter = |v: &Variable| {
                v.causality == Causality::Parameter && matches!(v.start, Some(Start::Real(h)) if h > 0.0)
            };
            if !spacing.is_some_and(positive_parameter) {
                return Err(TableError(format!(
                    "internal instants: '{}' is no parameter with a positive Real start value",
                    instants.spacing_variable
                )));
            }
        }
        let mut description =
            ModelDescription { info, variables, states, guid: String::new(), instantiation_token: String::new() };
        description.guid = guid_of(&xml::write(&description, ""));
        description.instantiation_token = guid_of(&xml3::write(&description, ""));
        Ok(description)
    }

    pub fn guid(&self) -> &str {
        &self.guid
    }

    pub fn xml(&self) -> String {
        xml::write(self, &self.guid)
    }

    /// FMI 3's `instantiationToken`: the same hash, of the FMI 3 description written without it.
    pub fn instantiation_token(&self) -> &str {
        &self.instantiation_token
    }

    /// The FMI 3.0 `modelDescription.xml` of the same table.
    pub fn xml3(&self) -> String {
        xml3::write(self, &self.instantiation_token)
    }

    /// FMI 3's independent variable `time` takes the value reference after the table's variables.
    pub fn time_value_reference(&self) -> u32 {
        self.variables.len() as u32
    }

    /// Whether the FMI 3 archive offers Model Exchange.
    pub fn fmi3_model_exchange(&self) -> bool {
        self.info.capabilities.model_exchange || self.info.capabilities.fmi3_model_exchange
    }

    /// The spacing of the FMU's own instants (`fixedInternalStepSize`), if it has any.
    pub fn fixed_internal_step_size(&self) -> Option<f64> {
        let instants = self.info.capabilities.internal_instants.as_ref()?;
        match self.by_name(instants.spacing_variable)?.start {
            Some(Start::Real(h)) => Some(h),
            _ => None,
        }
    }

    pub fn variable(&self, vr: u32) -> Option<&Variable> {
        self.variables.get(vr as usize)
    }

    /// The state derivatives, in the order of the continuous-state vector of Model Exchange.
    pub fn derivatives(&self) -> impl Iterator<Item = &Variable> {
        self.variables.iter().filter(|v| v.derivative_of.is_some())
    }

    /// The continuous states' value references, in the order of their derivatives.
    pub fn continuous_states(&self) -> &[u32] {
        &self.states
    }

    /// The derivative variable of a continuous state.
    pub fn derivative_of_state(&self, state: u32) -> Option<&Variable> {
        self.derivatives().find(|d| d.derivative_of == Some(state))
    }

    pub fn by_name(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }

    pub fn enum_types(&self) -> Vec<&'static EnumType> {
        let mut types: Vec<&'static EnumType> = Vec::new();
        for v in &self.variables {
            if let Kind::Enumeration(t) = v.kind
                && !types.iter().any(|known| known.name == t.name)
            {
                types.push(t);
            }
        }
        types
    }
}

/// A GUID in the 8-4-4-4-12 form made of the first 16 bytes of the SHA-256 of the description
/// written with an empty GUID: the same description always gets the same GUID, a changed one another.
fn guid_of(content: &str) -> String {
    use sha2::{Digest, Sha256};
    let digest = Sha256::digest(content.as_bytes());
    let hex: String = digest[..16].iter().map(|b| format!("{b:02x}")).collect();
    format!("{{{}-{}-{}-{}-{}}}", &hex[0..8], &hex[8..12], &hex[12..16], &hex[16..20], &hex[20..32])
}

/// A float as the shortest text that reads back to the same bits.
pub fn format_real(x: f64) -> String {
    let magnitude = x.abs();
    if magnitude == 0.0 || (1e-4..1e15).contains(&magnitude) { format!("{x}") } else { format!("{x:e}") }
}

#[cfg(test)]
mod tests;
