//! The win64 binaries in the packaged archives (`dist/`, written by the packaging command before the
//! tests run): exactly the FMI functions exported, undecorated, and only Windows' own DLLs imported.

use packaging::{Platform, check_pe_tables, exported_functions, pe_tables};
use std::io::Read;

fn win64_binary(identifier: &str) -> Vec<u8> {
    let path = packaging::workspace_root().unwrap().join("dist").join(format!("{identifier}.fmu"));
    let mut zip =
        zip::ZipArchive::new(std::fs::File::open(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap();
    let mut bytes = Vec::new();
    zip.by_name(&Platform::Win64.binary_in_archive(identifier)).unwrap().read_to_end(&mut bytes).unwrap();
    bytes
}

#[test]
fn every_archive_carries_a_dll_with_exactly_the_fmi_functions() {
    for entry in packaging::CATALOG.entries() {
        let description = (entry.description)();
        let (exports, imports) = pe_tables(&win64_binary(entry.identifier())).unwrap();
        let expected = exported_functions(description);
        assert_eq!(expected.len(), 75 + if description.info.capabilities.model_exchange { 44 } else { 34 });
        assert_eq!(exports, expected, "{}", entry.identifier());
        assert!(imports.iter().any(|dll| dll.eq_ignore_ascii_case("kernel32.dll")), "{imports:?}");
        check_pe_tables(&exports, &imports, &expected).unwrap_or_else(|e| panic!("{}: {e}", entry.identifier()));
        for dll in &imports {
            let dll = dll.to_ascii_lowercase();
            assert!(
                !dll.contains("gcc") && !dll.contains("pthread") && !dll.contains("stdc++"),
                "{}: {dll}",
                entry.identifier()
            );
        }
    }
}

#[test]
fn the_check_refuses_other_tables() {
    let expected = ["fmi2DoStep", "fmi2GetReal"];
    let owned = |names: &[&str]| names.iter().map(|n| n.to_string()).collect::<Vec<_>>();
    let system = owned(&["KERNEL32.dll", "api-ms-win-core-synch-l1-2-0.dll"]);
    assert!(check_pe_tables(&owned(&expected), &system, &expected).is_ok());
    let decorated = check_pe_tables(&owned(&["_fmi2DoStep@32", "fmi2GetReal"]), &system, &expected).unwrap_err();
    assert!(decorated.contains("_fmi2DoStep@32") && decorated.contains("\"fmi2DoStep\""), "{decorated}");
    let extra =
        check_pe_tables(&owned(&["fmi2DoStep", "fmi2GetReal", "rust_eh_personality"]), &system, &expected).unwrap_err();
    assert!(extra.contains("rust_eh_personality"), "{extra}");
    for runtime in ["libgcc_s_seh-1.dll", "libwinpthread-1.dll", "libstdc++-6.dll"] {
        let mut imports = system.clone();
        imports.push(runtime.into());
        let err = check_pe_tables(&owned(&expected), &imports, &expected).unwrap_err();
        assert!(err.contains(runtime), "{err}");
    }
    assert!(pe_tables(b"\x7fELF not a PE file").is_err());
}
