fn main() {
    // Every FMU crate of the catalog is also an rlib that exports the 34 fmi2* C functions; linked side
    // by side, their copies of those symbols collide. Nothing here calls them (the models are called in
    // Rust, loaded FMUs through their own pointers), so the first copy may stand for all.
    println!("cargo:rustc-link-arg=-Wl,--allow-multiple-definition");
}
