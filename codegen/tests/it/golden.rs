//! The golden corpus of bad specs: every `tests/specs/bad/<case>.toml` must
//! be refused, when it is read or when it is lowered, with exactly the text
//! of `tests/specs/bad/<case>.expected` (every error, with its source line,
//! caret and help, as the build and the program print it).
//!
//! `GOLDEN_BLESS=1 cargo test -p codegen --test it golden` writes the
//! `.expected` files from what the code says now (review the diff).
//! TESTING.md lists every case.

use std::path::{Path, PathBuf};

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/specs/bad")
}

/// What the pipeline says about `input` (named `file`): the error's
/// display, or `None` when the spec is accepted.
fn refusal(input: &str, file: &str) -> Option<String> {
    let spec = match codegen::spec::parse(input, file) {
        Ok(s) => s,
        Err(e) => return Some(e.to_string()),
    };
    codegen::lower::lower(&spec, file)
        .err()
        .map(|e| e.to_string())
}

/// Checks one case: `input` is refused with exactly `expect`.
#[track_caller]
fn check(input: &str, file: &str, expect: &str) -> Result<(), String> {
    match refusal(input, file) {
        None => Err(format!("{file}: accepted, expected:\n{expect}")),
        Some(got) if got.trim_end() == expect.trim_end() => Ok(()),
        Some(got) => Err(format!(
            "{file}: the message differs\n--- expected\n{expect}\n--- got\n{got}\n"
        )),
    }
}

fn cases() -> Vec<(String, PathBuf)> {
    let mut v: Vec<(String, PathBuf)> = std::fs::read_dir(corpus_dir())
        .expect("tests/specs/bad exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| {
            let stem = p.file_stem().unwrap().to_string_lossy().into_owned();
            (stem, p)
        })
        .collect();
    v.sort();
    v
}

#[test]
fn every_bad_spec_gets_its_exact_message() {
    let bless = std::env::var_os("GOLDEN_BLESS").is_some();
    let cases = cases();
    assert!(cases.len() >= 40, "the corpus has {} cases", cases.len());
    let mut failures = Vec::new();
    for (stem, path) in &cases {
        let input = std::fs::read_to_string(path).expect("readable");
        let file = format!("tests/specs/bad/{stem}.toml");
        let expected_path = path.with_extension("expected");
        if bless {
            let got = refusal(&input, &file).unwrap_or_else(|| "ACCEPTED".to_string());
            std::fs::write(&expected_path, format!("{}\n", got.trim_end())).expect("writable");
            continue;
        }
        let expect = std::fs::read_to_string(&expected_path)
            .unwrap_or_else(|_| panic!("{} is missing", expected_path.display()));
        if let Err(e) = check(&input, &file, &expect) {
            failures.push(e);
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases differ:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[test]
fn testing_md_lists_every_case() {
    let doc = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../TESTING.md"))
        .expect("TESTING.md");
    let missing: Vec<String> = cases()
        .into_iter()
        .map(|(stem, _)| stem)
        .filter(|stem| !doc.contains(&format!("`{stem}`")))
        .collect();
    assert!(missing.is_empty(), "TESTING.md does not list {missing:?}");
}
