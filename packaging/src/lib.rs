//! Builds an FMU's release binary and writes the `.fmu` archive: `modelDescription.xml` at the root,
//! `binaries/linux64/<modelIdentifier>.so` and `documentation/index.html`; and the SSP of the loop.
//! The FMUs are those of `cosim_master::catalog`, the workspace's one list.

use cosim_master::catalog::Entry;
use fmi2_framework::model_description::{ModelDescription, documentation_html};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".into())
}

/// The workspace that the current folder belongs to, as cargo finds it.
pub fn workspace_root() -> Result<PathBuf, String> {
    let output = Command::new(cargo())
        .args(["locate-project", "--workspace", "--message-format", "plain"])
        .output()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !output.status.success() {
        return Err(format!("not inside the workspace: {}", String::from_utf8_lossy(&output.stderr).trim()));
    }
    let manifest = PathBuf::from(String::from_utf8_lossy(&output.stdout).trim());
    Ok(manifest.parent().expect("a manifest sits in a folder").to_path_buf())
}

pub fn target_dir(root: &Path) -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root.join("target"))
}

/// `cargo build --release --lib` of the given FMUs, in the workspace at `root`.
pub fn build_release(root: &Path, entries: &[&Entry]) -> Result<(), String> {
    let mut command = Command::new(cargo());
    command.current_dir(root).args(["build", "--release", "--lib"]);
    for entry in entries {
        command.args(["-p", entry.package]);
    }
    let status = command.status().map_err(|e| format!("cannot run cargo: {e}"))?;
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
pub fn write_archive(entry: &Entry, binary: &Path, out_dir: &Path) -> Result<PathBuf, String> {
    let description = (entry.description)();
    if !binary.is_file() {
        return Err(format!("build output {} is missing: was `cargo build --release -p {}` run?", binary.display(), entry.package));
    }
    check_binary(binary, description)?;
    let library = std::fs::read(binary).map_err(|e| format!("cannot read {}: {e}", binary.display()))?;
    std::fs::create_dir_all(out_dir).map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;
    let path = out_dir.join(format!("{}.fmu", entry.identifier()));
    let file = std::fs::File::create(&path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .unix_permissions(0o644);
    let (xml, html) = (description.xml(), documentation_html(description));
    let entries: [(String, &[u8]); 3] = [
        ("modelDescription.xml".into(), xml.as_bytes()),
        (format!("binaries/linux64/{}.so", entry.identifier()), &library),
        ("documentation/index.html".into(), html.as_bytes()),
    ];
    for (name, bytes) in entries {
        zip.start_file(name.as_str(), options).map_err(|e| format!("{}: {e}", path.display()))?;
        zip.write_all(bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    zip.finish().map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

/// Writes `<out_dir>/GyroscopeLoop.ssp` around the archives already in `out_dir`.
pub fn write_loop(out_dir: &Path) -> Result<PathBuf, String> {
    let description = cosim_master::ssp::gyroscope_loop();
    let fmus: Vec<(String, PathBuf)> = description
        .system
        .components
        .iter()
        .map(|c| (c.model_identifier.clone(), out_dir.join(format!("{}.fmu", c.model_identifier))))
        .collect();
    let path = out_dir.join(format!("{}.ssp", description.system.name));
    cosim_master::ssp::write(&description, &fmus, &path)?;
    Ok(path)
}
