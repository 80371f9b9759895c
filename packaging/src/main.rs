use clap::Parser;
use std::path::PathBuf;

/// Builds the release binaries of the FMUs and writes the .fmu archives.
#[derive(Parser)]
struct Arguments {
    /// Model identifiers to package (default: all).
    #[arg(value_name = "MODEL")]
    models: Vec<String>,
    /// Folder the archives go to.
    #[arg(long, default_value = "dist")]
    out: PathBuf,
    /// Package what is already built instead of running cargo build first.
    #[arg(long)]
    no_build: bool,
}

fn main() {
    let arguments = Arguments::parse();
    let specs: Vec<&packaging::FmuSpec> = packaging::ALL
        .into_iter()
        .filter(|s| arguments.models.is_empty() || arguments.models.iter().any(|m| m == s.identifier()))
        .collect();
    if let Some(unknown) = arguments.models.iter().find(|m| !packaging::ALL.iter().any(|s| s.identifier() == *m)) {
        let known: Vec<&str> = packaging::ALL.iter().map(|s| s.identifier()).collect();
        eprintln!("error: no FMU '{unknown}' (known: {})", known.join(", "));
        std::process::exit(2);
    }
    let run = || -> Result<(), String> {
        if !arguments.no_build {
            packaging::build_release(&specs)?;
        }
        let out = if arguments.out.is_absolute() { arguments.out.clone() } else { packaging::workspace_root().join(&arguments.out) };
        for spec in &specs {
            let binary = packaging::target_dir().join("release").join(spec.library_file());
            let path = packaging::write_archive(spec, &binary, &out)?;
            println!("wrote {}", path.display());
        }
        Ok(())
    };
    if let Err(message) = run() {
        eprintln!("error: {message}");
        std::process::exit(1);
    }
}
