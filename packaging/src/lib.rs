//! Builds an FMU's release binaries and writes the `.fmu` archive: `modelDescription.xml` at the root,
//! `binaries/linux64/<modelIdentifier>.so`, `binaries/win64/<modelIdentifier>.dll` and
//! `documentation/index.html`; and the SSP of the loop.
//!
//! This crate is the workspace's composition root: the one list of FMUs ([`CATALOG`]), the loop and its
//! scenarios ([`gyroscope_loop`]), and the programs that link every model (`cosim-master`, `bench`,
//! `worst_cases`, `lifecycle`). The master crate is generic and is handed the catalog.

use cosim_master::catalog::{Catalog, Entry};
use fmi2_framework::model_description::{ModelDescription, documentation_html};
pub mod cross_check;
pub mod docs;
pub mod gyroscope_loop;
pub mod hot_paths;

pub use gyroscope_loop::gyroscope_loop;

/// The FMUs of this workspace: the one list that packaging builds and archives, that the SSP writer
/// takes descriptions from, and that the masters instantiate directly when asked to run the models
/// in-process. Adding an FMU is one line here and its dependency in this crate's manifest.
pub const CATALOG: Catalog = Catalog(&[
    Entry::of::<fmu_plant::GyroscopePlant>("fmu-plant"),
    Entry::of::<fmu_controller::FosmcStcController>("fmu-controller"),
    Entry::of::<fmu_excitation::GyroscopeExcitation>("fmu-excitation"),
]);

/// The master's backend that calls this workspace's models in-process.
pub const DIRECT: cosim_master::Backend = cosim_master::Backend::Direct(CATALOG);

pub use fmi2_host::Platform;

/// The exporting tool's name in the FMI cross-check layout.
pub const TOOL: &str = "gyroscope-fmus";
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

/// Where cargo writes the release build of a platform: `target/release` for this machine's,
/// `target/<triple>/release` for a cross-build.
pub fn release_dir(root: &Path, platform: Platform) -> PathBuf {
    let target = target_dir(root);
    if platform == Platform::native() {
        target.join("release")
    } else {
        target.join(platform.rust_target()).join("release")
    }
}

/// `cargo build --release --lib` of the given FMUs for a platform, in the workspace at `root`.
pub fn build_release(root: &Path, entries: &[&Entry], platform: Platform) -> Result<(), String> {
    let mut command = Command::new(cargo());
    command.current_dir(root).args(["build", "--release", "--lib"]);
    if platform != Platform::native() {
        command.args(["--target", platform.rust_target()]);
    }
    for entry in entries {
        command.args(["-p", entry.package]);
    }
    let status = command.status().map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err(format!(
            "cargo build --release for {} failed ({status}); the cross-build needs `rustup target add {}` and \
             Debian's {}, which packaging/bootstrap.sh installs",
            platform.folder(),
            platform.rust_target(),
            match platform {
                Platform::Aarch64Linux => "gcc-aarch64-linux-gnu and libc6-dev-arm64-cross",
                _ => "gcc-mingw-w64-x86-64",
            }
        ));
    }
    Ok(())
}

/// The C functions an FMU of this description exports: FMI 2's 34 of co-simulation, and its 10 of Model
/// Exchange where it has that interface; and FMI 3's 75 (one binary serves both archives).
pub fn exported_functions(description: &ModelDescription) -> Vec<&'static str> {
    let mut names = fmi2_host::FUNCTION_NAMES.to_vec();
    if description.info.capabilities.model_exchange {
        names.extend(fmi2_host::MODEL_EXCHANGE_FUNCTION_NAMES);
    }
    names.extend(fmi2_host::fmi3::FUNCTION_NAMES);
    names.sort_unstable();
    names
}

/// The standard an archive follows: its description, its platform folders, how its binary is checked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Standard {
    Fmi2,
    Fmi3,
}

impl Standard {
    pub const ALL: [Standard; 2] = [Standard::Fmi2, Standard::Fmi3];

    pub fn xml(self, description: &ModelDescription) -> String {
        match self {
            Standard::Fmi2 => description.xml(),
            Standard::Fmi3 => description.xml3(),
        }
    }

    pub fn binary_in_archive(self, platform: Platform, model_identifier: &str) -> String {
        match self {
            Standard::Fmi2 => platform.binary_in_archive(model_identifier),
            Standard::Fmi3 => platform.binary_in_fmi3_archive(model_identifier),
        }
    }

    /// Where its archives go inside the output folder: FMI 2's at the top, FMI 3's in `fmi3/`.
    pub fn folder(self, out_dir: &Path) -> PathBuf {
        match self {
            Standard::Fmi2 => out_dir.to_path_buf(),
            Standard::Fmi3 => out_dir.join("fmi3"),
        }
    }
}

/// Checks a Linux binary of another machine from its ELF tables: its architecture, and that it exports
/// at least the FMI functions (a Rust cdylib exports nothing else but what the linker adds).
pub fn check_elf_exports(bytes: &[u8], platform: Platform, expected: &[&str]) -> Result<(), String> {
    use object::{Object, ObjectSymbol};
    let file = object::File::parse(bytes).map_err(|e| format!("not an ELF file: {e}"))?;
    let machine = match platform {
        Platform::Aarch64Linux => object::Architecture::Aarch64,
        _ => object::Architecture::X86_64,
    };
    if file.architecture() != machine {
        return Err(format!("built for {:?}, not {machine:?}", file.architecture()));
    }
    let exported: std::collections::HashSet<String> = file
        .dynamic_symbols()
        .filter(|s| s.is_definition() && s.is_global())
        .filter_map(|s| s.name().ok().map(String::from))
        .collect();
    let missing: Vec<&&str> = expected.iter().filter(|name| !exported.contains(**name)).collect();
    if !missing.is_empty() {
        return Err(format!("the FMI functions {missing:?} are not exported"));
    }
    Ok(())
}

/// The exported names and the imported DLLs of a Windows binary, from its PE tables.
pub fn pe_tables(bytes: &[u8]) -> Result<(Vec<String>, Vec<String>), String> {
    use object::read::pe::PeFile64;
    let pe = PeFile64::parse(bytes).map_err(|e| format!("not a 64-bit PE file: {e}"))?;
    let table = pe.export_table().map_err(|e| format!("bad export table: {e}"))?;
    let mut exports: Vec<String> = match table {
        Some(table) => table
            .exports()
            .map_err(|e| format!("bad export table: {e}"))?
            .iter()
            .filter_map(|export| export.name.map(|name| String::from_utf8_lossy(name).into_owned()))
            .collect(),
        None => Vec::new(),
    };
    exports.sort_unstable();
    let mut imports = Vec::new();
    if let Some(table) = pe.import_table().map_err(|e| format!("bad import table: {e}"))? {
        let mut descriptors = table.descriptors().map_err(|e| format!("bad import table: {e}"))?;
        while let Some(descriptor) = descriptors.next().map_err(|e| format!("bad import table: {e}"))? {
            let name =
                table.name(descriptor.name.get(object::LittleEndian)).map_err(|e| format!("bad import name: {e}"))?;
            imports.push(String::from_utf8_lossy(name).into_owned());
        }
    }
    Ok((exports, imports))
}

/// The DLLs of Windows itself that an FMU may import: anything else (libgcc, libwinpthread, a C++
/// runtime) would have to ship beside it.
const WINDOWS_SYSTEM_DLLS: [&str; 8] = [
    "kernel32.dll",
    "ntdll.dll",
    "msvcrt.dll",
    "userenv.dll",
    "ws2_32.dll",
    "bcryptprimitives.dll",
    "advapi32.dll",
    "bcrypt.dll",
];

/// Checks a Windows binary's tables: it exports exactly the FMI functions, undecorated, and imports
/// only DLLs of Windows itself.
pub fn check_pe_tables(exports: &[String], imports: &[String], expected: &[&str]) -> Result<(), String> {
    if exports != expected {
        let extra: Vec<&String> = exports.iter().filter(|e| !expected.contains(&e.as_str())).collect();
        let missing: Vec<&&str> = expected.iter().filter(|e| !exports.iter().any(|x| x == *e)).collect();
        return Err(format!("the exports are not the FMI functions: missing {missing:?}, unexpected {extra:?}"));
    }
    let foreign: Vec<&String> = imports
        .iter()
        .filter(|dll| {
            let dll = dll.to_ascii_lowercase();
            !(WINDOWS_SYSTEM_DLLS.contains(&dll.as_str()) || dll.starts_with("api-ms-win-"))
        })
        .collect();
    if !foreign.is_empty() {
        return Err(format!("imports DLLs that are not part of Windows: {foreign:?}"));
    }
    Ok(())
}

/// Checks a binary before it goes into an archive. This machine's binary is loaded and must accept the
/// description's GUID, so that the archive never pairs an XML with a binary of another build; another
/// platform's is checked from its tables.
pub fn check_binary(platform: Platform, binary: &Path, description: &ModelDescription) -> Result<(), String> {
    if platform == Platform::native() {
        let loaded = fmi2_host::Binary::load(binary)?;
        fmi2_host::Slave::instantiate(&loaded, "packaging-check", description.guid(), None, false)
            .map_err(|e| format!("{}: {e}", binary.display()))?;
        let loaded = fmi2_host::fmi3::Binary3::load(binary)?;
        return fmi2_host::fmi3::Instance3::co_simulation(
            &loaded,
            "packaging-check",
            description.instantiation_token(),
            None,
            Default::default(),
        )
        .map(drop);
    }
    match platform {
        Platform::Win64 => {
            let bytes = std::fs::read(binary).map_err(|e| format!("cannot read {}: {e}", binary.display()))?;
            let (exports, imports) = pe_tables(&bytes).map_err(|e| format!("{}: {e}", binary.display()))?;
            check_pe_tables(&exports, &imports, &exported_functions(description))
                .map_err(|e| format!("{}: {e}", binary.display()))
        }
        Platform::Aarch64Linux | Platform::Linux64 => {
            let bytes = std::fs::read(binary).map_err(|e| format!("cannot read {}: {e}", binary.display()))?;
            check_elf_exports(&bytes, platform, &exported_functions(description))
                .map_err(|e| format!("{}: {e}", binary.display()))
        }
    }
}

/// Writes `<modelIdentifier>.fmu` of a standard from built binaries, one per platform, into the
/// standard's folder of `out_dir`; returns its path.
pub fn write_archive(
    entry: &Entry,
    standard: Standard,
    binaries: &[(Platform, PathBuf)],
    out_dir: &Path,
) -> Result<PathBuf, String> {
    let description = (entry.description)();
    let out_dir = &standard.folder(out_dir);
    let mut files: Vec<(String, Vec<u8>)> =
        vec![("modelDescription.xml".into(), standard.xml(description).into_bytes())];
    for (platform, binary) in binaries {
        if !binary.is_file() {
            return Err(format!(
                "build output {} is missing: was `cargo build --release -p {}` run for {}?",
                binary.display(),
                entry.package,
                platform.folder()
            ));
        }
        check_binary(*platform, binary, description)?;
        let library = std::fs::read(binary).map_err(|e| format!("cannot read {}: {e}", binary.display()))?;
        files.push((standard.binary_in_archive(*platform, entry.identifier()), library));
    }
    files.push(("documentation/index.html".into(), documentation_html(description).into_bytes()));
    std::fs::create_dir_all(out_dir).map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;
    let path = out_dir.join(format!("{}.fmu", entry.identifier()));
    let file = std::fs::File::create(&path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .unix_permissions(0o644);
    for (name, bytes) in files {
        zip.start_file(name.as_str(), options).map_err(|e| format!("{}: {e}", path.display()))?;
        zip.write_all(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    zip.finish().map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

/// Writes `GyroscopeLoop.ssp` of a standard around its archives, already in the standard's folder of
/// `out_dir`. FMI 3's binds no step parameter: the controller keeps its sample period and returns early
/// at its instants, so that a master may step coarser without opening the loop.
pub fn write_loop(out_dir: &Path, standard: Standard) -> Result<PathBuf, String> {
    let out_dir = &standard.folder(out_dir);
    let mut description = gyroscope_loop();
    if standard == Standard::Fmi3 {
        description.system.experiment.step_parameter = None;
    }
    let fmus: Vec<(String, PathBuf)> = description
        .system
        .components
        .iter()
        .map(|c| (c.model_identifier.clone(), out_dir.join(format!("{}.fmu", c.model_identifier))))
        .collect();
    let path = out_dir.join(format!("{}.ssp", description.system.name));
    cosim_master::ssp::write(&description, CATALOG, &fmus, &path)?;
    Ok(path)
}
