//! The archive layout, and a clear error for a missing build output.

use packaging::{Platform, Standard};
use std::io::Read;
use std::path::PathBuf;

#[test]
fn a_missing_binary_is_a_clear_error() {
    let out = std::env::temp_dir().join(format!("packaging-test-missing-{}", std::process::id()));
    let plant = packaging::CATALOG.by_identifier("GyroscopePlant").unwrap();
    let missing = [(Platform::native(), PathBuf::from("/nonexistent/libfmu_plant.so"))];
    let err = packaging::write_archive(plant, Standard::Fmi2, &missing, &out).unwrap_err();
    assert!(err.contains("missing") && err.contains("cargo build --release -p fmu-plant"), "{err}");
}

#[test]
fn the_archive_holds_the_three_entries_with_forward_slashes() {
    let out = std::env::temp_dir().join(format!("packaging-test-{}", std::process::id()));
    let binary = fmi2_conformance::built_library("fmu-plant");
    let plant = packaging::CATALOG.by_identifier("GyroscopePlant").unwrap();
    for (standard, folder, binary_path, xml) in [
        (Standard::Fmi2, out.clone(), "binaries/linux64/GyroscopePlant.so", fmu_plant::description().xml()),
        (Standard::Fmi3, out.join("fmi3"), "binaries/x86_64-linux/GyroscopePlant.so", fmu_plant::description().xml3()),
    ] {
        let path = packaging::write_archive(plant, standard, &[(Platform::native(), binary.clone())], &out).unwrap();
        assert_eq!(path, folder.join("GyroscopePlant.fmu"));
        let mut zip = zip::ZipArchive::new(std::fs::File::open(&path).unwrap()).unwrap();
        let mut names: Vec<String> = zip.file_names().map(String::from).collect();
        names.sort();
        assert_eq!(names, [binary_path, "documentation/index.html", "modelDescription.xml"]);
        let mut text = String::new();
        zip.by_name("modelDescription.xml").unwrap().read_to_string(&mut text).unwrap();
        assert_eq!(text, xml);
        assert_eq!(zip.by_name("modelDescription.xml").unwrap().compression(), zip::CompressionMethod::Deflated);
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn every_fmu_of_the_workspace_is_in_the_catalog() {
    // The catalog is the list packaging works from: a crate fmu-* missing from it would not be shipped.
    let root = packaging::workspace_root().unwrap();
    let mut folders: Vec<String> = std::fs::read_dir(&root)
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.starts_with("fmu-") && root.join(n).join("Cargo.toml").is_file())
        .collect();
    folders.sort();
    let mut listed: Vec<String> = packaging::CATALOG.entries().iter().map(|e| e.package.to_string()).collect();
    listed.sort();
    assert_eq!(folders, listed);
}
