fn main() {
    // This crate links every FMU crate of the catalog (the composition root, and the only crate that
    // does). Each FMU crate is also an rlib that exports the 34 fmi2* C functions, so their copies of
    // those symbols collide. Nothing here calls them (the models are called in Rust, loaded FMUs through
    // their own pointers), so the first copy may stand for all.
    println!("cargo:rustc-link-arg=-Wl,--allow-multiple-definition");
}
