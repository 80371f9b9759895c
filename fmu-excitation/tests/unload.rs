//! Alone in its test binary: nothing else holds the library loaded or allocates while it is measured.
// The library's mappings (/proc/self/maps) and glibc's heap counters: a Linux check.
#![cfg(all(target_os = "linux", target_env = "gnu"))]

mod common;

/// Before the library freed its statics at unload, each cycle lost about 13 kB.
#[test]
fn loading_and_unloading_loses_no_memory() {
    let lost = fmi2_conformance::hardening::load_unload_loses_no_memory(common::subject(), 1000);
    // Glibc keeps some freed chunks in its caches, which the count sees as in use: tens of kB in all,
    // whatever the number of cycles, against 13 kB per cycle for a leak.
    assert!(lost < 1024.0, "{lost} bytes lost per load and unload");
}
