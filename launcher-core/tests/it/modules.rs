//! The crate's modules import one another without cycles: the
//! description and the state are leaves, the errors and the phase machine
//! know the description alone, `solve` is pure linear algebra, and every
//! other module sits above what it uses.

use std::collections::BTreeMap;
use std::path::Path;

/// `module -> modules it names as crate::<module>` (comments ignored).
fn import_graph() -> BTreeMap<String, Vec<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files: Vec<_> = std::fs::read_dir(&src)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "rs"))
        .collect();
    files.sort();
    let modules: Vec<String> = files
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .filter(|m| m != "lib")
        .collect();
    let mut graph = BTreeMap::new();
    for (path, name) in files
        .iter()
        .zip(files.iter().map(|p| p.file_stem().unwrap()))
    {
        let name = name.to_string_lossy().into_owned();
        if name == "lib" {
            continue;
        }
        let text = std::fs::read_to_string(path).unwrap();
        let mut uses = Vec::new();
        for line in text.lines() {
            let code = line.split("//").next().unwrap();
            for (i, _) in code.match_indices("crate::") {
                let rest = &code[i + "crate::".len()..];
                let word: String = rest
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                if modules.contains(&word) && word != name && !uses.contains(&word) {
                    uses.push(word);
                }
            }
        }
        uses.sort();
        graph.insert(name, uses);
    }
    graph
}

/// A cycle through `start`, if there is one (depth-first search).
fn cycle(graph: &BTreeMap<String, Vec<String>>) -> Option<Vec<String>> {
    fn visit(
        g: &BTreeMap<String, Vec<String>>,
        m: &str,
        path: &mut Vec<String>,
        done: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|p| p == m) {
            let mut c = path[i..].to_vec();
            c.push(m.to_string());
            return Some(c);
        }
        if done.iter().any(|d| d == m) {
            return None;
        }
        path.push(m.to_string());
        for n in g.get(m).into_iter().flatten() {
            if let Some(c) = visit(g, n, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.push(m.to_string());
        None
    }
    let mut done = Vec::new();
    for m in graph.keys() {
        if let Some(c) = visit(graph, m, &mut Vec::new(), &mut done) {
            return Some(c);
        }
    }
    None
}

#[test]
fn no_import_cycle() {
    let g = import_graph();
    assert!(g.len() >= 10, "{g:?}");
    if let Some(c) = cycle(&g) {
        panic!("import cycle {}\n{g:#?}", c.join(" -> "));
    }
}

#[test]
fn leaves_and_pure_linear_algebra() {
    let g = import_graph();
    for leaf in ["info", "state", "solve"] {
        assert_eq!(
            g[leaf],
            Vec::<String>::new(),
            "`{leaf}` imports {:?}",
            g[leaf]
        );
    }
    for above_info in ["error", "phases"] {
        assert_eq!(
            g[above_info],
            ["info"],
            "`{above_info}` imports {:?}",
            g[above_info]
        );
    }
    // The model-dependent accelerations sit above the solver, and the
    // first-order system above the model.
    assert!(g["model"].contains(&"solve".to_string()));
    assert!(g["ode"].contains(&"model".to_string()));
}

#[test]
fn the_cycle_finder_finds_cycles() {
    let mut g = BTreeMap::new();
    g.insert("a".to_string(), vec!["b".to_string()]);
    g.insert("b".to_string(), vec!["c".to_string()]);
    g.insert("c".to_string(), vec!["a".to_string()]);
    assert_eq!(cycle(&g).unwrap(), ["a", "b", "c", "a"]);
    g.insert("c".to_string(), vec![]);
    assert!(cycle(&g).is_none());
}
