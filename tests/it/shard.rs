//! A dispersion in shards (`--shard K/N`) and their merge (`launcher
//! merge`): the merged files are the single run's, byte for byte (the
//! output folder's manifest aside: it records the files' times), and parts
//! that do not make one whole study are refused naming the part.

use std::path::Path;

use crate::bin::{assert_ok, launcher, stderr, stdout, Scratch};

/// Every file of the folder `dir` but the manifest, sorted, with its bytes.
fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap() != ".launcher-output")
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    out.sort();
    out
}

/// Asserts that two folders hold the same files with the same bytes.
fn assert_same_files(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    let names = |f: &[(String, Vec<u8>)]| f.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&fa), names(&fb));
    for ((name, x), (_, y)) in fa.iter().zip(&fb) {
        assert!(x == y, "{name} differs between {a:?} and {b:?}");
    }
}

#[test]
fn shards_merged_give_the_files_of_the_single_run_byte_for_byte() {
    let s = Scratch::new("shards");
    std::fs::create_dir_all(s.path().join("single")).unwrap();
    std::fs::create_dir_all(s.path().join("merged")).unwrap();
    let map = std::fs::canonicalize("examples/miss-map.toml").unwrap();
    let study = [
        "dispersion",
        "--samples",
        "29",
        "--seed",
        "7",
        "--plot",
        "u",
        "--report",
        "--output-dt",
        "0.005",
        "--miss",
        map.to_str().unwrap(),
    ];
    let single = launcher(
        &s.path().join("single"),
        &[&study[..], &["--threads", "1", "--out", "out"]].concat(),
    );
    assert_ok(&single);
    // Three shards, one of them from the spec file of the built-in model
    // (the same text, so the same fingerprint and the same numbers).
    let spec = std::fs::canonicalize("model-spec/launcher.toml").unwrap();
    let spec = spec.to_str().unwrap();
    for (k, extra) in [
        ("0/3", &["--threads", "2"][..]),
        ("1/3", &["--spec", spec][..]),
        ("2/3", &["--threads", "1"][..]),
    ] {
        let out = format!("part{}", &k[..1]);
        let o = launcher(
            &s.path().join("merged"),
            &[&study[..], extra, &["--shard", k, "--out", &out]].concat(),
        );
        assert_ok(&o);
        assert!(stdout(&o).contains(&format!("shard {k}")), "{}", stdout(&o));
    }
    assert!(s.path().join("merged/part1/spec.toml").exists());
    let merged = launcher(
        &s.path().join("merged"),
        &["merge", "part2", "part0", "part1", "--out", "out"],
    );
    assert_ok(&merged);
    assert_eq!(stdout(&merged), stdout(&single));
    assert_same_files(&s.path().join("single/out"), &s.path().join("merged/out"));
    // The miss at the range too, from the map's text each part carries.
    assert!(s.path().join("merged/out/miss.json").exists());
    assert!(stdout(&merged).contains("miss at 4000 m by the map of"));
    // A part of the same study without the map is another study's.
    let without: Vec<&str> = study[..study.len() - 2].to_vec();
    let o = launcher(
        &s.path().join("merged"),
        &[&without[..], &["--shard", "2/3", "--out", "part2x"]].concat(),
    );
    assert_ok(&o);
    let o = launcher(
        &s.path().join("merged"),
        &["merge", "part0", "part1", "part2x", "--out", "out2"],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(
        stderr(&o).contains("`part2x` is a part of another study than `part0`: --miss"),
        "{}",
        stderr(&o)
    );
    // The traced series of the first launches came from all three shards.
    let u = std::fs::read_to_string(s.path().join("merged/out/u.svg")).unwrap();
    for k in 0..12 {
        assert!(
            u.contains(&format!("\nsample {k}\n")),
            "sample {k} in u.svg"
        );
    }
    // No scratch file stays behind.
    assert!(!s.path().join("merged/out/samples.stream").exists());
}

/// A part of the spring-mass-damper's dispersion (a quick launch).
fn part(s: &Scratch, shard: &str, out: &str, extra: &[&str]) {
    let o = launcher(
        s.path(),
        &[
            &[
                "dispersion",
                "--model",
                "spring_mass_damper",
                "--set",
                "w=0",
                "--free-time",
                "2",
                "--scatter",
                "k=truncnormal:40:2",
                "--samples",
                "10",
                "--no-plots",
                "--shard",
                shard,
                "--out",
                out,
            ][..],
            extra,
        ]
        .concat(),
    );
    assert_ok(&o);
}

/// The error of a merge that must fail; nothing is written.
fn refused(s: &Scratch, parts: &[&str]) -> String {
    let o = launcher(
        s.path(),
        &[&["merge"][..], parts, &["--out", "merged"]].concat(),
    );
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(!s.path().join("merged").exists());
    stderr(&o)
}

#[test]
fn parts_that_are_not_one_whole_study_are_refused_naming_the_part() {
    let s = Scratch::new("merge-refused");
    part(&s, "0/3", "a", &[]);
    part(&s, "1/3", "b", &[]);
    part(&s, "2/3", "c", &[]);
    part(&s, "2/3", "c_seed", &["--seed", "2"]);
    part(&s, "1/2", "half", &[]);
    part(&s, "2/3", "c_set", &["--set", "m=2"]);
    let e = refused(&s, &["a", "b"]);
    assert!(
        e.contains("shard 2/3 of the study is missing") && e.contains("1/3 from `b`"),
        "{e}"
    );
    let e = refused(&s, &["a", "b", "c", "b"]);
    assert!(e.contains("`b` and `b` are both shard 1/3"), "{e}");
    let e = refused(&s, &["a", "b", "c_seed"]);
    assert!(
        e.contains("`c_seed` is a part of another study than `a`: --seed `2` against `1`"),
        "{e}"
    );
    let e = refused(&s, &["a", "b", "c_set"]);
    assert!(
        e.contains(
            "`c_set` is a part of another study than `a`: parameters `m=2.0` against `m=1.0`"
        ),
        "{e}"
    );
    let e = refused(&s, &["a", "half"]);
    assert!(e.contains("`half` is shard 1/2 of another split"), "{e}");
    let e = refused(&s, &["a", "b", "nothing"]);
    assert!(e.contains("`nothing` is not a part of a dispersion"), "{e}");
    // A part cut short.
    let bin = s.path().join("c/samples.bin");
    let bytes = std::fs::read(&bin).unwrap();
    std::fs::write(&bin, &bytes[..bytes.len() - 8]).unwrap();
    let e = refused(&s, &["a", "b", "c"]);
    assert!(
        e.contains("c/samples.bin") && e.contains("cut short"),
        "{e}"
    );
    std::fs::write(&bin, &bytes[..bytes.len() / 3 * 2]).unwrap();
    let e = refused(&s, &["a", "b", "c"]);
    assert!(
        e.contains("c/samples.bin` holds 2 samples; shard 2/3 of 10 has 3"),
        "{e}"
    );
    // A shard beyond the samples, and a malformed one.
    let o = launcher(
        s.path(),
        &["dispersion", "--samples", "4", "--shard", "5/8"],
    );
    assert!(stderr(&o).contains("--shard 5/8: a study of 4 samples has no sample 5"));
    let o = launcher(s.path(), &["dispersion", "--shard", "3/3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("K must be below N"), "{}", stderr(&o));
}
