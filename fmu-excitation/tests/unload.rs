//! Alone in its test binary: nothing else holds the library loaded or allocates while it is measured.
// The library's mappings (/proc/self/maps) and glibc's heap counters: a Linux check.
#![cfg(all(target_os = "linux", target_env = "gnu"))]

mod common;

#[test]
fn loading_and_unloading_loses_no_memory() {
    fmi2_conformance::hardening::assert_unloading_loses_no_memory(common::subject());
}
