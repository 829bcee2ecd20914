//! `include/launcher.h` declares exactly the exported functions, structs and
//! constants of the Rust source, with the same C types.
//!
//! The Rust side is read with `syn` (functions with `#[unsafe(no_mangle)]`
//! in `src/ffi.rs`, `#[repr(C)]` structs and `pub const` codes in
//! `src/lib.rs`) and rendered as C; the header is read with a small parser
//! for the subset it uses. Both are compared with whitespace removed.

use std::collections::BTreeMap;
use std::path::Path;

use syn::{Fields, FnArg, Item, Pat, ReturnType, Type};

fn source(path: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(path)).unwrap()
}

/// `LauncherLaunchOptions` -> `launcher_launch_options`.
fn snake(camel: &str) -> String {
    let mut out = String::new();
    for (i, c) in camel.chars().enumerate() {
        if c.is_uppercase() {
            if i > 0 {
                out.push('_');
            }
            out.extend(c.to_lowercase());
        } else {
            out.push(c);
        }
    }
    out
}

/// The C spelling of a Rust FFI type.
fn c_type(ty: &Type) -> String {
    match ty {
        Type::Ptr(p) => {
            let inner = c_type(&p.elem);
            if matches!(p.mutability, syn::PointerMutability::Const(_)) {
                format!("const {inner} *")
            } else {
                format!("{inner} *")
            }
        }
        Type::Path(p) => {
            let id = p.path.segments.last().unwrap().ident.to_string();
            match id.as_str() {
                "c_char" => "char".into(),
                "c_int" | "i32" => "int".into(),
                "f64" => "double".into(),
                "usize" => "size_t".into(),
                other if other.starts_with("Launcher") => snake(other),
                other => panic!("no C type for `{other}`"),
            }
        }
        _ => panic!("no C type for this Rust type"),
    }
}

fn squash(s: &str) -> String {
    s.chars().filter(|c| !c.is_whitespace()).collect()
}

/// Exported functions of `src/ffi.rs`: name -> squashed prototype.
fn rust_functions() -> BTreeMap<String, String> {
    let file = syn::parse_file(&source("src/ffi.rs")).unwrap();
    let mut out = BTreeMap::new();
    for item in file.items {
        let Item::Fn(f) = item else { continue };
        let exported = f.attrs.iter().any(|a| {
            a.path().is_ident("unsafe")
                && a.parse_args::<syn::Path>()
                    .is_ok_and(|p| p.is_ident("no_mangle"))
        });
        if !exported {
            continue;
        }
        assert!(f.sig.abi.is_some(), "{} is not extern \"C\"", f.sig.ident);
        let ret = match &f.sig.output {
            ReturnType::Default => "void".to_string(),
            ReturnType::Type(_, t) => c_type(t),
        };
        let params: Vec<String> = f
            .sig
            .inputs
            .iter()
            .map(|a| {
                let FnArg::Typed(pt) = a else {
                    panic!("self in an FFI function")
                };
                let Pat::Ident(id) = &*pt.pat else {
                    panic!("pattern parameter")
                };
                format!("{} {}", c_type(&pt.ty), id.ident)
            })
            .collect();
        let params = if params.is_empty() {
            "void".to_string()
        } else {
            params.join(", ")
        };
        let name = f.sig.ident.to_string();
        out.insert(name.clone(), squash(&format!("{ret} {name}({params})")));
    }
    out
}

/// `#[repr(C)]` structs of `src/lib.rs`: C name -> squashed fields.
fn rust_structs() -> BTreeMap<String, Vec<String>> {
    let file = syn::parse_file(&source("src/lib.rs")).unwrap();
    let mut out = BTreeMap::new();
    for item in file.items {
        let Item::Struct(s) = item else { continue };
        if !s.attrs.iter().any(|a| a.path().is_ident("repr")) {
            continue;
        }
        let Fields::Named(fields) = &s.fields else {
            panic!("tuple struct")
        };
        let fields = fields
            .named
            .iter()
            .map(|f| squash(&format!("{} {}", c_type(&f.ty), f.ident.as_ref().unwrap())))
            .collect();
        out.insert(snake(&s.ident.to_string()), fields);
    }
    out
}

/// `pub const LAUNCHER_*: c_int = N;` of `src/lib.rs`.
fn rust_constants() -> BTreeMap<String, i64> {
    let file = syn::parse_file(&source("src/lib.rs")).unwrap();
    let mut out = BTreeMap::new();
    for item in file.items {
        let Item::Const(c) = item else { continue };
        let syn::Expr::Lit(syn::ExprLit {
            lit: syn::Lit::Int(v),
            ..
        }) = &*c.expr
        else {
            panic!("constant {} is not an integer literal", c.ident)
        };
        out.insert(c.ident.to_string(), v.base10_parse().unwrap());
    }
    out
}

/// The header without comments and preprocessor lines.
fn header_text() -> String {
    let raw = source("include/launcher.h");
    let mut text = String::new();
    let mut rest = raw.as_str();
    while let Some(i) = rest.find("/*") {
        text.push_str(&rest[..i]);
        let j = rest[i..].find("*/").expect("unterminated comment") + i + 2;
        rest = &rest[j..];
    }
    text.push_str(rest);
    text.lines()
        .filter(|l| !l.trim_start().starts_with('#'))
        .collect::<Vec<_>>()
        .join("\n")
        .replace("extern \"C\" {", "")
}

/// Takes the blocks `start ... { body } tail;` out of `text`.
fn take_blocks(text: &mut String, start: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    while let Some(i) = text.find(start) {
        let open = text[i..].find('{').unwrap() + i;
        let close = text[open..].find('}').unwrap() + open;
        let end = text[close..].find(';').unwrap() + close;
        let head = text[i + start.len()..open].trim().to_string();
        let tail = text[close + 1..end].trim().to_string();
        out.push((format!("{head}|{tail}"), text[open + 1..close].to_string()));
        text.replace_range(i..=end, "");
    }
    out
}

#[test]
fn the_header_declares_the_exported_functions() {
    let mut text = header_text();
    // Opaque types: `typedef struct name name;`, one a line.
    let opaque: Vec<String> = text
        .lines()
        .filter(|l| l.starts_with("typedef struct") && !l.contains('{'))
        .map(|l| l.split_whitespace().nth(2).unwrap().to_string())
        .collect();
    assert_eq!(opaque, ["launcher_model", "launcher_run"]);
    text = text
        .lines()
        .filter(|l| !l.starts_with("typedef struct") || l.contains('{'))
        .collect::<Vec<_>>()
        .join("\n");
    let structs = take_blocks(&mut text, "typedef struct");
    let enums = take_blocks(&mut text, "enum");

    // Functions.
    let mut header_fns = BTreeMap::new();
    for decl in text.split(';') {
        let decl = decl.trim().trim_start_matches('}').trim();
        if !decl.contains('(') {
            continue;
        }
        let name_end = decl.find('(').unwrap();
        let name = decl[..name_end]
            .rsplit(|c: char| c.is_whitespace() || c == '*')
            .next()
            .unwrap()
            .to_string();
        header_fns.insert(name, squash(decl));
    }
    let rust_fns = rust_functions();
    assert_eq!(
        header_fns.keys().collect::<Vec<_>>(),
        rust_fns.keys().collect::<Vec<_>>(),
        "function names"
    );
    for (name, proto) in &rust_fns {
        assert_eq!(&header_fns[name], proto, "prototype of {name}");
    }
    assert!(rust_fns.len() >= 25, "{} functions", rust_fns.len());

    // Structs: `typedef struct name { fields } name;`.
    let mut header_structs = BTreeMap::new();
    for (head, body) in structs {
        let (name, alias) = head.split_once('|').unwrap();
        assert_eq!(name, alias, "typedef of {name}");
        let fields: Vec<String> = body
            .split(';')
            .map(squash)
            .filter(|f| !f.is_empty())
            .collect();
        header_structs.insert(name.to_string(), fields);
    }
    assert_eq!(header_structs, rust_structs());

    // Constants: the anonymous enums.
    let mut header_consts = BTreeMap::new();
    for (_, body) in enums {
        for entry in body.split(',') {
            let Some((k, v)) = entry.split_once('=') else {
                continue;
            };
            header_consts.insert(k.trim().to_string(), v.trim().parse::<i64>().unwrap());
        }
    }
    assert_eq!(header_consts, rust_constants());
}
