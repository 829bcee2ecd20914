//! The textbook specs in `model-spec/` load, with the structure their
//! equations of motion rely on.

use std::path::{Path, PathBuf};

use codegen::spec::{self, Axis, ForceKind, Rotation, Spec};

fn spec_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("model-spec")
        .join(name)
}

fn load(name: &str) -> Spec {
    match spec::load(&spec_path(name)) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    }
}

fn names<T>(items: &[T], f: impl Fn(&T) -> &str) -> Vec<String> {
    items.iter().map(|x| f(x).to_string()).collect()
}

#[test]
fn pendulum_loads() {
    let s = load("pendulum.toml");
    assert_eq!(s.name.text, "pendulum");
    assert_eq!(names(&s.coordinates, |c| &c.name.text), ["theta"]);
    assert_eq!(names(&s.parameters, |c| &c.name.text), ["m", "l", "g", "c"]);
    assert_eq!(s.parameter("c").unwrap().value, 0.0);
    let arm = s.frame("arm").unwrap();
    assert_eq!(arm.parent.text, "ground");
    let Rotation::Sequence(r) = &arm.rotation else {
        panic!("expected a rotation sequence")
    };
    assert_eq!(r.len(), 1);
    assert_eq!(r[0].axis, Axis::Y);
    assert_eq!(r[0].angle.to_string(), "theta");
    let bob = s.body("bob").unwrap();
    assert_eq!(bob.frame.text, "arm");
    assert_eq!(bob.mass.to_string(), "m");
    let pos: Vec<String> = bob.position.iter().map(|e| e.to_string()).collect();
    assert_eq!(pos, ["0", "0", "l"]);
    assert_eq!(bob.inertia.xx.as_num(), Some(0.0));
    let g = s.gravity.as_ref().unwrap();
    assert_eq!(g.acceleration.to_string(), "g");
    assert_eq!(s.dissipations.len(), 1);
    assert_eq!(s.dissipations[0].expr.to_string(), "1/2*c*dot(theta)^2");
    assert_eq!(s.phases.len(), 1);
    assert!(s.phases[0].implicit);
    assert_eq!(s.phases[0].name.text, "main");
}

#[test]
fn spring_mass_damper_loads() {
    let s = load("spring_mass_damper.toml");
    assert_eq!(s.name.text, "spring_mass_damper");
    assert!(s.gravity.is_none());
    assert_eq!(s.springs[0].stiffness.to_string(), "k");
    match &s.springs[0].stretch {
        spec::Stretch::Deflection(d) => assert_eq!(d.to_string(), "x"),
        other => panic!("a coordinate spring, found {other:?}"),
    }
    assert_eq!(s.springs[0].preload.as_num(), Some(0.0));
    assert_eq!(s.dampers[0].coefficient.to_string(), "c");
    let ForceKind::Coordinate { coordinate, value } = &s.forces[0].kind else {
        panic!("expected a coordinate force")
    };
    assert_eq!(coordinate.text, "x");
    assert_eq!(value.to_string(), "F0*cos(w*t)");
    let origin: Vec<String> = s.frames[0].origin.iter().map(|e| e.to_string()).collect();
    assert_eq!(origin, ["x", "0", "0"]);
}

#[test]
fn double_pendulum_loads() {
    let s = load("double_pendulum.toml");
    assert_eq!(
        names(&s.coordinates, |c| &c.name.text),
        ["theta1", "theta2"]
    );
    let chain: Vec<&str> = s
        .frame_chain("arm2")
        .iter()
        .map(|f| f.name.as_str())
        .collect();
    assert_eq!(chain, ["arm1", "arm2"]);
    assert_eq!(s.bodies.len(), 2);
}

#[test]
fn cart_pole_loads() {
    let s = load("cart_pole.toml");
    assert_eq!(names(&s.coordinates, |c| &c.name.text), ["x", "theta"]);
    let pole = s.body("pole").unwrap();
    assert_eq!(pole.inertia.yy.to_string(), "m*(2*l_half)^2/12");
    assert_eq!(pole.inertia.zz.as_num(), Some(0.0));
    assert_eq!(s.events.len(), 1);
    assert!(s.events[0].terminal);
}

#[test]
fn every_spec_in_the_folder_loads() {
    let dir = spec_path("");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            if let Err(e) = spec::load(&path) {
                panic!("{e}");
            }
            n += 1;
        }
    }
    assert!(
        n >= 4,
        "expected the four textbook specs in {}",
        dir.display()
    );
}

#[test]
fn coordinate_ranges_suit_sampling() {
    for f in [
        "pendulum.toml",
        "spring_mass_damper.toml",
        "double_pendulum.toml",
        "cart_pole.toml",
    ] {
        let s = load(f);
        for c in &s.coordinates {
            assert!(c.range.lo < c.range.hi && c.rate_range.lo < c.rate_range.hi);
            assert!(c.range.hi - c.range.lo <= 4.0, "{f}: {}", c.name);
        }
    }
}
