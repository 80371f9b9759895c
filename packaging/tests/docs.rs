//! The variable tables of docs/FMUS.md are the models' own (the source of the XML).

use std::path::Path;

#[test]
fn the_docs_variable_tables_are_the_models() {
    let page = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().join(packaging::docs::PAGE);
    let text = std::fs::read_to_string(&page).unwrap();
    let fresh = packaging::docs::refresh(&text, packaging::CATALOG).unwrap();
    assert!(
        fresh == text,
        "{} differs from the models' variable tables: run `cargo run --release -p packaging -- --docs`",
        page.display()
    );
}

#[test]
fn a_changed_or_missing_table_is_found() {
    let text = "<!-- variables of GyroscopePlant -->\n| stale |\n<!-- end of variables -->\n";
    let refreshed = packaging::docs::refresh(text, packaging::CATALOG);
    assert!(refreshed.unwrap_err().contains("<!-- variables of FosmcStcController -->"), "every FMU needs a table");
    let all: String = packaging::CATALOG
        .entries()
        .iter()
        .map(|e| format!("<!-- variables of {} -->\n| stale |\n<!-- end of variables -->\n", e.identifier()))
        .collect();
    let fresh = packaging::docs::refresh(&all, packaging::CATALOG).unwrap();
    assert!(!fresh.contains("| stale |") && fresh.contains("| `k_xx` | "), "{fresh}");
    assert_eq!(packaging::docs::refresh(&fresh, packaging::CATALOG).unwrap(), fresh, "a fresh page stays as it is");
}
