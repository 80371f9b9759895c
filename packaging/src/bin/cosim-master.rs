//! The native master's command line, with every model of the workspace linked for `--backend direct`.

fn main() {
    cosim_master::cli::main(packaging::CATALOG);
}
