use super::*;

fn sample() -> Result<ModelDescription, TableError> {
    let info = ModelInfo {
        model_name: "Sample",
        model_identifier: "Sample",
        description: "a sample",
        author: "tests",
        version: "1",
        capabilities: Capabilities::co_simulation(true),
        units: vec![Unit::si("m", 0, 1, 0, 0), Unit::si("1", 0, 0, 0, 0)],
        log_categories: vec![LogCategory { name: "logEvents", description: "events" }],
        default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 1e-3, tolerance: 1e-6 },
        equations_html: "<p>x' = u</p>",
    };
    let mut gain = Variable::parameter("gain", "1", 1.8e-7).described("a gain & <more>");
    gain.value_reference = 0;
    let mut u = Variable::input("u", "m", 0.25).described("input");
    u.value_reference = 1;
    let mut y = Variable::output("y", "m").described("output").depends_on(&[1]).initially_from(&[0, 1]);
    y.value_reference = 2;
    ModelDescription::new(info, vec![gain, u, y])
}

#[test]
fn xml_reads_back_to_the_table() {
    let d = sample().unwrap();
    let (guid, parsed) = parse_scalar_variables(&d.xml()).unwrap();
    assert_eq!(guid, d.guid());
    assert_eq!(parsed.len(), d.variables.len());
    for (p, v) in parsed.iter().zip(&d.variables) {
        assert_eq!(p.name, v.name);
        assert_eq!(p.value_reference, v.value_reference);
        assert_eq!(p.causality, v.causality.as_str());
        assert_eq!(p.variability, v.variability.as_str());
        assert_eq!(p.initial.as_deref(), v.initial.map(|i| i.as_str()));
        let start = p.start.as_ref().map(|s| s.parse::<f64>().unwrap());
        let expected = v.start.as_ref().map(|s| match s {
            Start::Real(x) => *x,
            _ => unreachable!(),
        });
        assert_eq!(start, expected, "{} start must read back to the same bits", v.name);
    }
    let xml = d.xml();
    assert!(xml.contains(r#"description="a gain &amp; &lt;more&gt;""#));
    assert!(xml.contains(r#"<Unknown index="3" dependencies="2"/>"#), "{xml}");
    assert!(xml.contains(r#"canNotUseMemoryManagementFunctions="true""#));
}

#[test]
fn guid_is_deterministic_and_follows_content() {
    let a = sample().unwrap();
    let b = sample().unwrap();
    assert_eq!(a.guid(), b.guid());
    assert_eq!(a.guid().len(), 38);
    let mut changed = b.info.clone();
    changed.version = "2";
    let c = ModelDescription::new(changed, b.variables.clone()).unwrap();
    assert_ne!(a.guid(), c.guid());
}

#[test]
fn table_rules_are_enforced() {
    let d = sample().unwrap();
    let mut vars = d.variables.clone();
    vars[1].initial = Some(Initial::Exact);
    assert!(ModelDescription::new(d.info.clone(), vars).unwrap_err().0.contains("input"));
    let mut vars = d.variables.clone();
    vars[2].value_reference = 7;
    assert!(ModelDescription::new(d.info.clone(), vars).is_err());
    let mut vars = d.variables.clone();
    vars[0].description = "";
    assert!(ModelDescription::new(d.info.clone(), vars).is_err());
    let mut vars = d.variables.clone();
    vars[0].kind = Kind::Real { unit: "furlong" };
    assert!(ModelDescription::new(d.info.clone(), vars).unwrap_err().0.contains("unit"));
}

#[test]
fn reals_format_round_trip() {
    for x in [0.0, 1.0, -2.5, 1.8e-7, 355.3, 1e300, 5e-324, 0.1 + 0.2] {
        assert_eq!(format_real(x).parse::<f64>().unwrap().to_bits(), x.to_bits());
    }
}

/// The FMI 3 description of the same table reads back to the same variables, types named as FMI 2's,
/// with the independent variable `time` after them and the token in place of the GUID.
#[test]
fn fmi3_xml_reads_back_to_the_table() {
    let d = sample().unwrap();
    let parsed = parse_description(&d.xml3()).unwrap();
    assert_eq!(parsed.fmi_version, 3);
    assert_eq!(parsed.guid, d.instantiation_token());
    assert_ne!(d.instantiation_token(), d.guid());
    assert_eq!(parsed.variables.len(), d.variables.len() + 1);
    let time = &parsed.variables[0];
    assert_eq!((time.name.as_str(), time.value_reference, time.causality.as_str()), ("time", 3, "independent"));
    for (p, v) in parsed.variables[1..].iter().zip(&d.variables) {
        assert_eq!((p.name.as_str(), p.value_reference, p.type_name.as_str()), (v.name, v.value_reference, "Real"));
        assert_eq!(p.causality, v.causality.as_str());
        let start = p.start.as_ref().map(|s| s.parse::<f64>().unwrap());
        let expected = v.start.as_ref().map(|s| match s {
            Start::Real(x) => *x,
            _ => unreachable!(),
        });
        assert_eq!(start, expected, "{} start must read back to the same bits", v.name);
    }
    assert_eq!(parsed.variables[3].dependencies.as_deref(), Some(&["u".to_string()][..]));
    let xml = d.xml3();
    assert!(xml.contains(r#"<Output valueReference="2" dependencies="1"/>"#), "{xml}");
    assert!(xml.contains(r#"<InitialUnknown valueReference="2" dependencies="0 1"/>"#), "{xml}");
    assert!(xml.contains(r#"fmiVersion="3.0""#) && !xml.contains("ScalarVariable"), "{xml}");
    // A co-simulation FMU without instants of its own neither returns early nor has Event Mode.
    assert!(xml.contains(r#"mightReturnEarlyFromDoStep="false""#) && xml.contains(r#"hasEventMode="false""#));
    assert!(!xml.contains("fixedInternalStepSize"), "{xml}");
}

#[test]
fn internal_instants_give_the_fixed_internal_step_size() {
    let base = sample().unwrap();
    let mut info = base.info.clone();
    info.capabilities.internal_instants = Some(InternalInstants { spacing_variable: "gain" });
    let d = ModelDescription::new(info.clone(), base.variables.clone()).unwrap();
    assert_eq!(d.fixed_internal_step_size(), Some(1.8e-7));
    let xml = d.xml3();
    assert!(xml.contains(r#"fixedInternalStepSize="1.8e-7""#) && xml.contains(r#"hasEventMode="true""#), "{xml}");
    // The FMI 2 description does not change: its GUID is the table's without the FMI 3 capabilities.
    assert_eq!(d.xml(), base.xml());
    info.capabilities.internal_instants = Some(InternalInstants { spacing_variable: "u" });
    let refused = ModelDescription::new(info, base.variables.clone()).unwrap_err();
    assert!(refused.0.contains("'u' is no parameter with a positive Real start"), "{}", refused.0);
}
