//! Where the tests find the packaged loop: `dist/GyroscopeLoop.ssp` of the checkout that runs them,
#![allow(dead_code)] // each test file uses a part of these helpers
//! written by `package-fmus` (tests/run_all.sh packages before it tests).

use cosim_master::ssp::Ssp;
use cosim_master::{Backend, Options, Simulation, Trace};
use std::path::PathBuf;

pub fn ssp_path() -> PathBuf {
    ssp_in("dist")
}

/// The FMI 3 loop, `dist/fmi3/GyroscopeLoop.ssp`.
pub fn fmi3_ssp_path() -> PathBuf {
    ssp_in("dist/fmi3")
}

fn ssp_in(folder: &str) -> PathBuf {
    let manifest = std::env::var("CARGO_MANIFEST_DIR").expect("cargo test sets CARGO_MANIFEST_DIR");
    let path = PathBuf::from(manifest)
        .parent()
        .expect("the crate sits in the workspace")
        .join(folder)
        .join("GyroscopeLoop.ssp");
    assert!(
        path.is_file(),
        "{} is missing: run `cargo run --release -p packaging` first (tests/run_all.sh does)",
        path.display()
    );
    path
}

pub fn open() -> Ssp {
    Ssp::open(&ssp_path()).unwrap()
}

pub fn run(backend: Backend, sets: &[&str], configure: impl FnOnce(&mut Options)) -> Trace {
    run_ssp(&ssp_path(), backend, sets, configure)
}

pub fn run_ssp(ssp: &std::path::Path, backend: Backend, sets: &[&str], configure: impl FnOnce(&mut Options)) -> Trace {
    let mut options = Options::new(backend).with_sets(sets);
    configure(&mut options);
    Simulation::new(&mut Ssp::open(ssp).unwrap(), &options).unwrap().run().unwrap()
}

/// The columns of the closed loop before the excitation FMU existed.
pub const LOOP_COLUMNS: [&str; 13] =
    ["time", "x", "y", "v_x", "v_y", "u_x", "u_y", "x_d", "y_d", "e_x", "e_y", "s_x", "s_y"];

pub fn column(trace: &Trace, name: &str) -> Vec<f64> {
    trace.column(name).unwrap_or_else(|| panic!("no column {name} in {:?}", trace.columns))
}
