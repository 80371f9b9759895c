use clap::Parser;
use cosim_master::catalog::Entry;
use packaging::{CATALOG, Platform};
use std::path::PathBuf;

/// Builds the release binaries of the FMUs, writes the .fmu archives and the SSP of the loop.
#[derive(Parser)]
struct Arguments {
    /// Model identifiers to package (default: all, and the SSP).
    #[arg(value_name = "MODEL")]
    models: Vec<String>,
    /// Folder the archives go to, relative to the workspace root unless absolute.
    #[arg(long, default_value = "dist")]
    out: PathBuf,
    /// Package what is already built instead of running cargo build first.
    #[arg(long)]
    no_build: bool,
    /// Platforms to carry binaries for (default: linux64 and win64 in both standards' archives, and
    /// aarch64-linux in FMI 3's).
    #[arg(long = "platform", value_name = "PLATFORM", value_parser = ["linux64", "win64", "aarch64-linux"])]
    platforms: Vec<String>,
    /// Print the catalog (model identifier, cargo package, archive name) and stop: the one list of FMUs
    /// that scripts and tests ask for.
    #[arg(long)]
    list: bool,
    /// Rewrite the variable tables of docs/FMUS.md from the models and stop.
    #[arg(long)]
    docs: bool,
}

fn main() {
    let arguments = Arguments::parse();
    let run = || -> Result<(), String> {
        if arguments.list {
            for entry in CATALOG.entries() {
                println!("{} {} {}.fmu", entry.identifier(), entry.package, entry.identifier());
            }
            return Ok(());
        }
        if arguments.docs {
            let path = packaging::workspace_root()?.join(packaging::docs::PAGE);
            let text = std::fs::read_to_string(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            let fresh = packaging::docs::refresh(&text, CATALOG)?;
            std::fs::write(&path, fresh).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
            println!("wrote the variable tables of {}", path.display());
            return Ok(());
        }
        let entries: Vec<&Entry> = if arguments.models.is_empty() {
            CATALOG.entries().iter().collect()
        } else {
            arguments.models.iter().map(|m| CATALOG.by_identifier(m)).collect::<Result<_, _>>()?
        };
        let platforms: Vec<Platform> = if arguments.platforms.is_empty() {
            Platform::ALL.to_vec()
        } else {
            Platform::ALL.into_iter().filter(|p| arguments.platforms.iter().any(|name| name == p.folder())).collect()
        };
        let root = packaging::workspace_root()?;
        let mut platforms = platforms;
        if !arguments.no_build {
            let mut built = Vec::new();
            for &platform in &platforms {
                match packaging::build_release(&root, &entries, platform) {
                    Ok(()) => built.push(platform),
                    // The FMI 3 archives go without aarch64 binaries, said in one line; the test command's
                    // aarch64 tests then fail with the reason.
                    Err(why) if platform == Platform::Aarch64Linux => {
                        eprintln!("package-fmus: no aarch64-linux binaries in the FMI 3 archives: {why}")
                    }
                    Err(why) => return Err(why),
                }
            }
            platforms = built;
        }
        let out = if arguments.out.is_absolute() { arguments.out.clone() } else { root.join(&arguments.out) };
        for entry in &entries {
            let binaries: Vec<(Platform, PathBuf)> = platforms
                .iter()
                .map(|&platform| (platform, packaging::release_dir(&root, platform).join(entry.library_file(platform))))
                .collect();
            for standard in packaging::Standard::ALL {
                let binaries: Vec<(Platform, PathBuf)> = binaries
                    .iter()
                    .filter(|(p, _)| standard == packaging::Standard::Fmi3 || p.in_fmi2())
                    .cloned()
                    .collect();
                let path = packaging::write_archive(entry, standard, &binaries, &out)?;
                println!("wrote {}", path.display());
            }
        }
        if arguments.models.is_empty() {
            for standard in packaging::Standard::ALL {
                println!("wrote {}", packaging::write_loop(&out, standard)?.display());
            }
        }
        Ok(())
    };
    if let Err(message) = run() {
        eprintln!("error: {message}");
        std::process::exit(2);
    }
}
