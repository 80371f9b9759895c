use clap::Parser;
use std::path::PathBuf;

/// Writes the FMI cross-check layout (fmus/2.0/{cs,me}/{linux64,win64}/<tool>/<version>/<model>/) of the
/// packaged FMUs, with references simulated by this project's host.
#[derive(Parser)]
struct Arguments {
    /// Folder of the packaged archives and the loop's SSP, relative to the workspace root unless absolute.
    #[arg(long, default_value = "dist")]
    dist: PathBuf,
    /// Folder the layout goes to (its fmus/ folder is what a vendor repository holds).
    #[arg(long, default_value = "dist/cross-check")]
    out: PathBuf,
}

fn main() {
    let arguments = Arguments::parse();
    let run = || -> Result<(), String> {
        let root = packaging::workspace_root()?;
        let absolute = |p: &PathBuf| if p.is_absolute() { p.clone() } else { root.join(p) };
        let folders = packaging::cross_check::write(
            &absolute(&arguments.dist),
            &absolute(&arguments.out),
            packaging::TOOL,
            env!("CARGO_PKG_VERSION"),
        )?;
        for folder in folders {
            println!("wrote {}", folder.display());
        }
        Ok(())
    };
    if let Err(message) = run() {
        eprintln!("error: {message}");
        std::process::exit(2);
    }
}
