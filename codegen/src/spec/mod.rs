//! The spec language front end: TOML text -> validated, located AST.
//!
//! ```
//! let spec = codegen::spec::parse(
//!     r#"
//! [parameters]
//! m = { value = 1.0, unit = "kg" }
//! g = 9.81
//! l = 1.0
//! [coordinates]
//! theta = { range = [-1.5, 1.5] }
//! [[frame]]
//! name = "arm"
//! rotation = [["y", "theta"]]
//! [[body]]
//! name = "bob"
//! frame = "arm"
//! mass = "m"
//! position = ["0", "0", "l"]
//! [gravity]
//! acceleration = "g"
//! "#,
//!     "pendulum.toml",
//! )
//! .unwrap();
//! assert_eq!(spec.name.text, "pendulum");
//! assert_eq!(spec.bodies[0].position[2].to_string(), "l");
//! ```
//!
//! Errors carry the file, a 1-based line and column and a message that says
//! what was found and what was expected:
//!
//! ```text
//! pendulum.toml:12:10: unknown symbol `m_rr` in the mass of body `bob` (did you mean `m_r`?)
//! ```
//!
//! The language is described in `model-spec/README.md`. [`parse`] never
//! panics, whatever its input.

mod ast;
mod error;
mod expr;
mod reader;
mod validate;

use std::path::Path;

pub use ast::*;
pub use error::{edit_distance, SpecError};

use error::Source;

/// Parses and validates the spec `source`; `file` is used in errors as given
/// and its stem is the model name unless `[model] name` overrides it.
pub fn parse(source: &str, file: &str) -> Result<Spec, SpecError> {
    let src = Source::new(source, file);
    let root = toml::de::DeTable::parse(source).map_err(|e| {
        let loc = src.loc(e.span().map_or(0, |s| s.start));
        let msg = e.message().trim().replace('\n', " ");
        src.err(loc, format!("TOML syntax error: {msg}"))
    })?;
    let raw = reader::Reader { src: &src }.read(root.get_ref())?;
    let name = raw
        .name
        .clone()
        .unwrap_or_else(|| Name::new(model_name_from_file(file), Loc::START));
    validate::validate(raw, &src, name)
}

/// Reads and parses the spec at `path` (the path, as given, names the file
/// in errors).
pub fn load(path: &Path) -> Result<Spec, SpecError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| SpecError::new(&file, Loc::START, format!("cannot read the spec: {e}")))?;
    parse(&text, &file)
}

/// Parses a single expression (no symbol checks); locations are within
/// `text`, and errors name the file `<expression>`.
pub fn parse_expression(text: &str) -> Result<Expr, SpecError> {
    let src = Source::new(text, "<expression>");
    expr::parse(text, &|off| src.loc(off)).map_err(|e| src.err(e.loc, e.message))
}

/// Why `name` cannot be declared in a spec (invalid identifier, reserved
/// word, Rust keyword), or `None` when it can.
pub fn name_problem(name: &str) -> Option<String> {
    reader::name_problem(name)
}

/// The file stem of `file` made into a valid model name.
fn model_name_from_file(file: &str) -> String {
    let stem = Path::new(file)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut name: String = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    while name.starts_with("__") {
        name.remove(0);
    }
    if name.is_empty() || name.starts_with(|c: char| c.is_ascii_digit()) {
        name.insert_str(0, "model_");
    }
    if reader::name_problem(&name).is_some() {
        name.push_str("_model");
    }
    name
}
