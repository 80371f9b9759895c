//! The SSP archive against its one description: what is written reads back the same, and the order and
//! columns a master derives from it.

mod common;

use cosim_master::ssp::{self, Value};
use cosim_master::{Options, Simulation};

#[test]
fn the_archive_reads_back_to_the_description() {
    let description = packaging::gyroscope_loop();
    let mut archive = common::open();
    assert_eq!(archive.system, description.system);
    let mut names: Vec<String> = description.parameter_sets.iter().map(|s| s.name.clone()).collect();
    names.sort();
    assert_eq!(archive.parameter_set_names(), names);
    for set in &description.parameter_sets {
        let read = archive.parameter_set(&set.name).unwrap();
        assert_eq!(read.len(), set.values.len(), "{}", set.name);
        for ((name, kind, text), (expected_name, value)) in read.iter().zip(&set.values) {
            assert_eq!(name, expected_name);
            match value {
                Value::Real(x) => {
                    assert_eq!((kind.as_str(), text.parse::<f64>().unwrap().to_bits()), ("Real", x.to_bits()))
                }
                Value::Integer(k) => assert_eq!((kind.as_str(), text.parse::<i32>().unwrap()), ("Integer", *k)),
                Value::Boolean(b) => assert_eq!((kind.as_str(), text.parse::<bool>().unwrap()), ("Boolean", *b)),
            }
        }
    }
    for component in &description.system.components {
        let fmu = archive.entry(&component.source()).unwrap();
        assert!(fmu.starts_with(b"PK"), "{} is an archive", component.source());
    }
}

#[test]
fn columns_come_from_the_fmus_outputs_in_the_ssp_order() {
    let simulation = Simulation::new(&mut common::open(), &Options::new(packaging::DIRECT)).unwrap();
    let mut expected = vec!["time".to_string()];
    for entry in ["GyroscopePlant", "FosmcStcController", "GyroscopeExcitation"] {
        let table = (packaging::CATALOG.by_identifier(entry).unwrap().description)();
        expected
            .extend(table.variables.iter().filter(|v| v.causality.as_str() == "output").map(|v| v.name.to_string()));
    }
    assert_eq!(simulation.columns(), expected.as_slice());
}

#[test]
fn a_feedthrough_loop_is_refused() {
    // Plant -> controller -> plant has feedthrough only in the controller; two controllers feeding each
    // other through u -> x would be an algebraic loop.
    let mut system = packaging::gyroscope_loop().system;
    system.components.push(ssp::Component { name: "second".into(), model_identifier: "FosmcStcController".into() });
    system
        .connections
        .push(ssp::Connection { from: ("controller".into(), "u_x".into()), to: ("second".into(), "x".into()) });
    system
        .connections
        .push(ssp::Connection { from: ("second".into(), "u_x".into()), to: ("controller".into(), "v_x".into()) });
    let tables: Vec<_> = system
        .components
        .iter()
        .map(|c| (packaging::CATALOG.by_identifier(&c.model_identifier).unwrap().description)())
        .collect();
    let xml = ssp::ssd(&system, &tables).unwrap();
    let read = ssp::parse_ssd(&xml).unwrap();
    assert_eq!(read, system);
    let descriptions: Vec<_> =
        tables.iter().map(|t| fmi2_framework::model_description::parse_description(&t.xml()).unwrap()).collect();
    let refs: Vec<_> = descriptions.iter().collect();
    let err = cosim_master::system::exchange_order(&read, &refs).unwrap_err();
    assert!(err.contains("algebraic loop"), "{err}");
    let plain = packaging::gyroscope_loop().system;
    assert_eq!(cosim_master::system::exchange_order(&plain, &refs[..3]).unwrap(), [0, 1, 2], "plant before controller");
}

/// OMSimulator's fixed-step master reads only its own annotation of the system: the SSD carries it with
/// the loop's step, written from the same value as the project's master annotation.
#[test]
fn the_ssd_carries_omsimulators_annotation_with_the_loops_step() {
    let mut system = packaging::gyroscope_loop().system;
    let descriptions =
        packaging::CATALOG.descriptions(system.components.iter().map(|c| c.model_identifier.as_str())).unwrap();
    for step in [1e-4, 2.5e-4] {
        system.experiment.step = step;
        let text = ssp::ssd(&system, &descriptions).unwrap();
        let step_text = fmi2_framework::model_description::format_real(step);
        let oms = format!(r#"<oms:FixedStepMaster description="oms-ma" stepSize="{step_text}"/>"#);
        assert!(text.contains(&oms), "{text}");
        assert!(text.contains(&format!(r#"stepSize="{step_text}" stepParameter="controller.sample_period""#)));
        assert!(text.contains(&format!(r#"xmlns:oms="{}""#, ssp::OMSIMULATOR_NAMESPACE)));
        // Inside the system, under OMSimulator's annotation type, as its importer looks for it.
        let system_part = &text[text.find("<ssd:System ").unwrap()..text.find("</ssd:System>").unwrap()];
        let annotation = system_part.find(r#"<ssc:Annotation type="org.openmodelica">"#).unwrap();
        assert!(system_part[annotation..].contains("<oms:Annotations>\n"), "{system_part}");
        assert_eq!(ssp::parse_ssd(&text).unwrap().experiment.step, step, "the project's masters read their own");
    }
}
