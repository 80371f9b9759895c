//! The FMI 3.0 `modelDescription.xml` of a table: the same variables, units, enumerations, categories and
//! experiment as the FMI 2.0 one, in FMI 3's elements (`Float64`, `Int32`, `Enumeration`, the independent
//! variable `time`, the model structure by value reference).

use crate::xml::{
    XmlWriter, bool_text, close, dependency_list, element, empty, initial_unknowns, open,
    write_categories_and_experiment, write_units,
};
use crate::{Kind, ModelDescription, Start, Variable, format_real};
use quick_xml::Writer;
use quick_xml::events::{BytesDecl, Event};
use std::io::Cursor;

pub(crate) fn write(d: &ModelDescription, token: &str) -> String {
    let mut w = Writer::new_with_indent(Cursor::new(Vec::new()), b' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None))).expect("writing to memory");
    let info = &d.info;
    open(
        &mut w,
        element(
            "fmiModelDescription",
            &[
                ("fmiVersion", "3.0"),
                ("modelName", info.model_name),
                ("instantiationToken", token),
                ("description", info.description),
                ("author", info.author),
                ("version", info.version),
                ("generationTool", concat!("model-description ", env!("CARGO_PKG_VERSION"))),
                ("variableNamingConvention", "flat"),
            ],
        ),
    );
    let caps = &info.capabilities;
    let derivatives = bool_text(caps.provides_directional_derivative);
    let common = [
        ("modelIdentifier", info.model_identifier),
        ("needsExecutionTool", "false"),
        ("canBeInstantiatedOnlyOncePerProcess", "false"),
        ("canGetAndSetFMUState", bool_text(caps.can_get_and_set_fmu_state)),
        ("canSerializeFMUState", bool_text(caps.can_serialize_fmu_state)),
        // The adjoint is the transpose of the same exact Jacobian.
        ("providesDirectionalDerivatives", derivatives),
        ("providesAdjointDerivatives", derivatives),
    ];
    if d.fmi3_model_exchange() {
        let mut attributes = common.to_vec();
        attributes.push(("needsCompletedIntegratorStep", "false"));
        empty(&mut w, element("ModelExchange", &attributes));
    }
    let max_order = caps.max_output_derivative_order.to_string();
    let fixed_step = d.fixed_internal_step_size().map(format_real);
    let own_instants = bool_text(caps.internal_instants.is_some());
    let mut attributes = common.to_vec();
    attributes.extend([
        ("canHandleVariableCommunicationStepSize", bool_text(caps.can_handle_variable_communication_step_size)),
        ("maxOutputDerivativeOrder", max_order.as_str()),
        ("providesIntermediateUpdate", "false"),
        ("mightReturnEarlyFromDoStep", own_instants),
        ("canReturnEarlyAfterIntermediateUpdate", "false"),
        ("hasEventMode", own_instants),
    ]);
    if let Some(step) = &fixed_step {
        attributes.push(("fixedInternalStepSize", step));
    }
    empty(&mut w, element("CoSimulation", &attributes));

    write_units(&mut w, info);
    let enum_types = d.enum_types();
    if !enum_types.is_empty() {
        open(&mut w, element("TypeDefinitions", &[]));
        for t in enum_types {
            open(&mut w, element("EnumerationType", &[("name", t.name)]));
            for item in t.items {
                let value = item.value.to_string();
                empty(
                    &mut w,
                    element("Item", &[("name", item.name), ("value", &value), ("description", item.description)]),
                );
            }
            close(&mut w, "EnumerationType");
        }
        close(&mut w, "TypeDefinitions");
    }
    write_categories_and_experiment(&mut w, info, "fmi3");

    open(&mut w, element("ModelVariables", &[]));
    let time = d.time_value_reference().to_string();
    let mut independent = vec![
        ("name", "time"),
        ("valueReference", time.as_str()),
        ("description", "Simulation time"),
        ("causality", "independent"),
        ("variability", "continuous"),
    ];
    // A unit attribute must name a declared unit: seconds only where the FMU declares them.
    if info.units.iter().any(|u| u.name == "s") {
        independent.push(("unit", "s"));
    }
    empty(&mut w, element("Float64", &independent));
    for v in &d.variables {
        write_variable(&mut w, v);
    }
    close(&mut w, "ModelVariables");

    open(&mut w, element("ModelStructure", &[]));
    for v in d.variables.iter().filter(|v| v.causality == crate::Causality::Output) {
        write_unknown(&mut w, "Output", v, &v.dependencies);
    }
    for v in d.derivatives() {
        write_unknown(&mut w, "ContinuousStateDerivative", v, &v.dependencies);
    }
    for v in initial_unknowns(d) {
        write_unknown(&mut w, "InitialUnknown", v, &v.initial_dependencies);
    }
    close(&mut w, "ModelStructure");
    close(&mut w, "fmiModelDescription");

    let mut text = String::from_utf8(w.into_inner().into_inner()).expect("quick-xml writes UTF-8");
    text.push('\n');
    text
}

/// FMI 3 lists dependencies by value reference.
fn write_unknown(w: &mut XmlWriter, name: &str, v: &Variable, dependencies: &[u32]) {
    let vr = v.value_reference.to_string();
    let deps = dependency_list(dependencies.iter().copied());
    empty(w, element(name, &[("valueReference", &vr), ("dependencies", &deps)]));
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
    let type_name = match v.kind {
        Kind::Real { unit } => {
            if !unit.is_empty() {
                attributes.push(("unit", unit));
            }
            "Float64"
        }
        Kind::Enumeration(t) => {
            attributes.push(("declaredType", t.name));
            "Enumeration"
        }
        Kind::Integer => "Int32",
        Kind::Boolean => "Boolean",
        Kind::String => "String",
    };
    // A String's start is a child element in FMI 3; every other type's an attribute.
    let start = match &v.start {
        Some(Start::Real(x)) => Some(format_real(*x)),
        Some(Start::Integer(i)) => Some(i.to_string()),
        Some(Start::Boolean(b)) => Some(bool_text(*b).to_string()),
        Some(Start::String(_)) | None => None,
    };
    let (min, max) = (v.min.map(format_real), v.max.map(format_real));
    let derivative = v.derivative_of.map(|state| state.to_string());
    for (key, value) in [("start", &start), ("min", &min), ("max", &max), ("derivative", &derivative)] {
        if let Some(value) = value {
            attributes.push((key, value));
        }
    }
    match v.start {
        Some(Start::String(text)) => {
            open(w, element(type_name, &attributes));
            empty(w, element("Start", &[("value", text)]));
            close(w, type_name);
        }
        _ => empty(w, element(type_name, &attributes)),
    }
}
