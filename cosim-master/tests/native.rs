//! The native master against the pure-Rust loop: the same law and plant through the C ABI of packaged
//! archives give the same numbers.

use cosim_master::{Fmu, LoopConfig, NativeLoop};
use fmi2_host::built_library;

fn archives() -> (Fmu, Fmu) {
    let folder = std::env::temp_dir().join(format!("cosim-master-test-{}", std::process::id()));
    let plant = packaging::write_archive(&packaging::PLANT, &built_library("fmu-plant"), &folder).unwrap();
    let controller = packaging::write_archive(&packaging::CONTROLLER, &built_library("fmu-controller"), &folder).unwrap();
    let fmus = (Fmu::open(&plant).unwrap(), Fmu::open(&controller).unwrap());
    std::fs::remove_dir_all(&folder).unwrap();
    fmus
}

#[test]
fn native_master_reproduces_the_pure_rust_loop() {
    let (plant, controller) = archives();
    for (mode, disturbance) in [(1, 0.0), (2, 0.5)] {
        let mut config = LoopConfig::paper(mode, 1e-4, 0.5);
        config.disturbance_amplitude = disturbance;
        let mut native = NativeLoop::new(&plant, &controller, &config).unwrap();
        let mut scenario = closed_loop::Scenario::paper(mode, 1e-4, 0.5);
        scenario.disturbance_amplitude = disturbance;
        let reference = closed_loop::run(&scenario).unwrap();
        assert_eq!(native.steps() + 1, reference.rows.len());
        for expected in &reference.rows {
            let row = native.advance().unwrap();
            for (a, b) in row.iter().zip(expected) {
                assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{row:?} vs {expected:?}");
            }
        }
    }
}

#[test]
fn a_damaged_archive_is_a_clear_error() {
    let path = std::env::temp_dir().join(format!("not-an-fmu-{}.fmu", std::process::id()));
    std::fs::write(&path, b"this is no zip archive").unwrap();
    let err = Fmu::open(&path).err().unwrap();
    std::fs::remove_file(&path).unwrap();
    assert!(err.contains("not a zip archive"), "{err}");
    assert!(Fmu::open(std::path::Path::new("/nonexistent.fmu")).err().unwrap().contains("cannot open"));
}
