use crate::{ModelDescription, Start, Variable, format_real};

fn escape(text: &str) -> String {
    quick_xml::escape::escape(text).into_owned()
}

/// The start value as the tables of the documentation write it (None: no start value).
fn start_text(v: &Variable) -> Option<String> {
    v.start.as_ref().map(|start| match start {
        Start::Real(x) => format_real(*x),
        Start::Integer(i) => i.to_string(),
        Start::Boolean(b) => b.to_string(),
        Start::String(s) => s.to_string(),
    })
}

/// The variable table as Markdown, for the docs: the same columns as `documentation/index.html`'s.
pub fn variables_markdown(d: &ModelDescription) -> String {
    let cell = |text: &str| text.replace('|', "\\|");
    let mut table = String::from(
        "| name | value reference | causality | variability | unit | start | description |\n|---|---|---|---|---|---|---|\n",
    );
    for v in &d.variables {
        table.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} | {} |\n",
            v.name,
            v.value_reference,
            v.causality.as_str(),
            v.variability.as_str(),
            cell(v.unit().unwrap_or("")),
            cell(&start_text(v).unwrap_or_default()),
            cell(v.description),
        ));
    }
    table
}

/// `documentation/index.html`: what the FMU is, its equations and the table of its variables.
pub fn documentation_html(d: &ModelDescription) -> String {
    let info = &d.info;
    let mut rows = String::new();
    for v in &d.variables {
        let start = start_text(v).map(|s| escape(&s)).unwrap_or_else(|| String::from("&ndash;"));
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(v.name),
            v.value_reference,
            v.causality.as_str(),
            v.variability.as_str(),
            escape(v.unit().unwrap_or("")),
            start,
            escape(v.description),
        ));
    }
    format!(
        r#"<!DOCTYPE html>
<html lang="en">
<head><meta charset="utf-8"><title>{name}</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:auto}} td,th{{border:1px solid #ccc;padding:2px 6px}} table{{border-collapse:collapse}}</style>
</head>
<body>
<h1>{name}</h1>
<p>{description}</p>
<p>FMI 2.0 co-simulation, model identifier <code>{identifier}</code>, version {version}, GUID <code>{guid}</code>.</p>
<h2>Equations</h2>
{equations}
<h2>Variables</h2>
<table>
<tr><th>name</th><th>value reference</th><th>causality</th><th>variability</th><th>unit</th><th>start</th><th>description</th></tr>
{rows}</table>
</body>
</html>
"#,
        name = escape(info.model_name),
        description = escape(info.description),
        identifier = escape(info.model_identifier),
        version = escape(info.version),
        guid = escape(d.guid()),
        equations = info.equations_html,
    )
}
