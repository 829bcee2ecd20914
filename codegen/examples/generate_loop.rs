//! Runs `codegen::lower::generate` on a spec a number of times, for
//! profilers (callgrind counts one call with a count of 1); `--stages N`
//! prints the median time of load, lower, emit and drop of the launcher;
//! `--dump DIR OUT` writes the generated module of every spec in `DIR`
//! (whole and cut into pieces, as `build.rs` does), to compare the output
//! before and after a change.
//!
//! ```sh
//! cargo run --release -p codegen --example generate_loop -- model-spec/launcher.toml 100
//! valgrind --tool=callgrind target/release/examples/generate_loop model-spec/launcher.toml 1
//! cargo run --release -p codegen --example generate_loop -- --dump model-spec gen-before
//! ```

use std::path::{Path, PathBuf};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--dump") {
        let (dir, out) = (Path::new(&args[1]), PathBuf::from(&args[2]));
        std::fs::create_dir_all(&out).expect("output directory");
        let mut specs: Vec<PathBuf> = std::fs::read_dir(dir)
            .expect("spec directory")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        specs.sort();
        for path in specs {
            let label = format!("model-spec/{}", path.file_name().unwrap().to_string_lossy());
            let (code, _, lowered) = codegen::lower::generate(&path, &label).expect("generate");
            let name = &lowered.model.info.name;
            std::fs::write(out.join(format!("{name}.rs")), &code).expect("write");
            let opts = codegen::emit::EmitOptions { piece_ops: 200 };
            let (split, _) = codegen::emit::emit_model_with(&lowered.cas, &lowered.model, &opts);
            std::fs::write(out.join(format!("{name}_pieces.rs")), &split).expect("write");
        }
        return;
    }
    if args.first().map(String::as_str) == Some("--stages") {
        let n = args.get(1).map_or(100, |s| s.parse().expect("a count"));
        stages(Path::new("model-spec/launcher.toml"), n);
        return;
    }
    let path = PathBuf::from(
        args.first()
            .map_or("model-spec/launcher.toml", String::as_str),
    );
    let n: usize = args.get(1).map_or(1, |s| s.parse().expect("a count"));
    let label = "model-spec/launcher.toml";
    let mut bytes = 0;
    let start = std::time::Instant::now();
    for _ in 0..n {
        let (code, _, _) = codegen::lower::generate(&path, label).expect("generate");
        bytes += code.len();
    }
    let per = start.elapsed().as_secs_f64() * 1e3 / n as f64;
    eprintln!("{n} x generate: {per:.2} ms each, {} bytes", bytes / n);
}

/// Medians of the stages of `generate` over `n` runs.
fn stages(path: &Path, n: usize) {
    let label = "model-spec/launcher.toml";
    let mut t = vec![Vec::new(); 5];
    for _ in 0..n {
        let s0 = std::time::Instant::now();
        let spec = codegen::spec::load(path).expect("load");
        let s1 = std::time::Instant::now();
        let lowered = codegen::lower::lower(&spec, label).expect("lower");
        let s2 = std::time::Instant::now();
        let (code, _stats) = codegen::emit::emit_model(&lowered.cas, &lowered.model);
        let s3 = std::time::Instant::now();
        drop(code);
        drop(lowered);
        drop(spec);
        let s4 = std::time::Instant::now();
        for (k, (a, b)) in [(s0, s1), (s1, s2), (s2, s3), (s3, s4), (s0, s4)]
            .into_iter()
            .enumerate()
        {
            t[k].push((b - a).as_secs_f64() * 1e3);
        }
    }
    for (name, mut v) in ["load", "lower", "emit", "drop", "all"].into_iter().zip(t) {
        v.sort_by(f64::total_cmp);
        eprintln!("{name}: {:.3} ms", v[v.len() / 2]);
    }
}
