//! Damaged or missing archives are clear errors, for an FMU and for an SSP.

use cosim_master::Fmu;
use cosim_master::ssp::Ssp;

#[test]
fn a_damaged_archive_is_a_clear_error() {
    let path = std::env::temp_dir().join(format!("not-an-archive-{}", std::process::id()));
    std::fs::write(&path, b"this is no zip archive").unwrap();
    let fmu = Fmu::open(&path).err().unwrap();
    let ssp = Ssp::open(&path).err().unwrap();
    std::fs::remove_file(&path).unwrap();
    assert!(fmu.contains("not a zip archive"), "{fmu}");
    assert!(ssp.contains("not a zip archive"), "{ssp}");
    assert!(Fmu::open(std::path::Path::new("/nonexistent.fmu")).err().unwrap().contains("cannot open"));
    assert!(Ssp::open(std::path::Path::new("/nonexistent.ssp")).err().unwrap().contains("cannot open"));
}
