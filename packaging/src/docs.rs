//! The variable tables of `docs/FMUS.md`, generated from the models' variable tables (the source the
//! XML is written from): each sits between `<!-- variables of ID -->` and `<!-- end of variables -->`.
//! `package-fmus --docs` rewrites them; a test fails when the page and the models differ.

use cosim_master::catalog::Catalog;
use fmi2_framework::model_description::variables_markdown;

pub const PAGE: &str = "docs/FMUS.md";
const END: &str = "<!-- end of variables -->";

fn begin(identifier: &str) -> String {
    format!("<!-- variables of {identifier} -->")
}

/// `text` with every marked table replaced by the model's own; every FMU of the catalog must have one.
pub fn refresh(text: &str, catalog: Catalog) -> Result<String, String> {
    let mut out = text.to_string();
    for entry in catalog.entries() {
        let marker = begin(entry.identifier());
        let start = out.find(&marker).ok_or_else(|| format!("{PAGE} has no '{marker}'"))? + marker.len();
        let length = out[start..].find(END).ok_or_else(|| format!("{PAGE}: '{marker}' has no '{END}' after it"))?;
        let table = format!("\n{}", variables_markdown((entry.description)()));
        out.replace_range(start..start + length, &table);
    }
    Ok(out)
}
