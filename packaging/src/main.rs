use clap::Parser;
use cosim_master::catalog::{self, Entry};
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
}

fn main() {
    let arguments = Arguments::parse();
    let run = || -> Result<(), String> {
        let entries: Vec<&Entry> = if arguments.models.is_empty() {
            catalog::FMUS.iter().collect()
        } else {
            arguments.models.iter().map(|m| catalog::by_identifier(m)).collect::<Result<_, _>>()?
        };
        let root = packaging::workspace_root()?;
        if !arguments.no_build {
            packaging::build_release(&root, &entries)?;
        }
        let out = if arguments.out.is_absolute() { arguments.out.clone() } else { root.join(&arguments.out) };
        for entry in &entries {
            let binary = packaging::target_dir(&root).join("release").join(entry.library_file());
            let path = packaging::write_archive(entry, &binary, &out)?;
            println!("wrote {}", path.display());
        }
        if arguments.models.is_empty() {
            println!("wrote {}", packaging::write_loop(&out)?.display());
        }
        Ok(())
    };
    if let Err(message) = run() {
        eprintln!("error: {message}");
        std::process::exit(2);
    }
}
