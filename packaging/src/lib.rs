//! Builds an FMU's release binary and writes the `.fmu` archive: `modelDescription.xml` at the root,
//! `binaries/linux64/<modelIdentifier>.so` and `documentation/index.html`.

use model_description::{ModelDescription, documentation_html};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

/// One FMU of the workspace: the cdylib package that exports it and its model description.
pub struct FmuSpec {
    pub package: &'static str,
    pub description: fn() -> &'static ModelDescription,
}

impl FmuSpec {
    /// The file cargo writes for the package's cdylib.
    pub fn library_file(&self) -> String {
        format!("lib{}.so", self.package.replace('-', "_"))
    }

    pub fn identifier(&self) -> &'static str {
        (self.description)().info.model_identifier
    }
}

pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("packaging/ sits in the workspace").to_path_buf()
}

pub fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| workspace_root().join("target"))
}

/// `cargo build --release` of the given packages.
pub fn build_release(specs: &[&FmuSpec]) -> Result<(), String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut command = Command::new(&cargo);
    command.current_dir(workspace_root()).args(["build", "--release", "--lib"]);
    for spec in specs {
        command.args(["-p", spec.package]);
    }
    let status = command.status().map_err(|e| format!("cannot run {cargo}: {e}"))?;
    if !status.success() {
        return Err(format!("cargo build --release failed ({status})"));
    }
    Ok(())
}

/// Checks that the binary exports every FMI function and accepts the description's GUID: the archive
/// never pairs an XML with a binary of another build.
pub fn check_binary(binary: &Path, description: &ModelDescription) -> Result<(), String> {
    let loaded = fmi2_host::Binary::load(binary)?;
    fmi2_host::Slave::instantiate(&loaded, "packaging-check", description.guid(), None, false)
        .map(drop)
        .map_err(|e| format!("{}: {e}", binary.display()))
}

/// Writes `<out_dir>/<modelIdentifier>.fmu` from a built binary; returns its path.
pub fn write_archive(spec: &FmuSpec, binary: &Path, out_dir: &Path) -> Result<PathBuf, String> {
    let description = (spec.description)();
    if !binary.is_file() {
        return Err(format!("build output {} is missing: was `cargo build --release -p {}` run?", binary.display(), spec.package));
    }
    check_binary(binary, description)?;
    let library = std::fs::read(binary).map_err(|e| format!("cannot read {}: {e}", binary.display()))?;
    std::fs::create_dir_all(out_dir).map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;
    let path = out_dir.join(format!("{}.fmu", spec.identifier()));
    let file = std::fs::File::create(&path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .unix_permissions(0o644);
    let (xml, html) = (description.xml(), documentation_html(description));
    let entries: [(String, &[u8]); 3] = [
        ("modelDescription.xml".into(), xml.as_bytes()),
        (format!("binaries/linux64/{}.so", spec.identifier()), &library),
        ("documentation/index.html".into(), html.as_bytes()),
    ];
    for (name, bytes) in entries {
        zip.start_file(name.as_str(), options).map_err(|e| format!("{}: {e}", path.display()))?;
        zip.write_all(bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    zip.finish().map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

pub const PLANT: FmuSpec = FmuSpec { package: "fmu-plant", description: gyroscope_plant::description };

pub const CONTROLLER: FmuSpec = FmuSpec { package: "fmu-controller", description: fosmc_controller::description };

pub const ALL: [&FmuSpec; 2] = [&PLANT, &CONTROLLER];
