//! A spec derived at run time launches as the generated model of the same
//! spec, to the last bit; the grouped burst model included, whose events
//! the doors once lost.

use launcher::scenario::Scenario;
use launcher_embed::{builtin, from_source, launch, Error, DEFAULT_MAX_ROWS};

use crate::json_without_wall_time;

fn source(name: &str) -> (&'static str, &'static str) {
    let (_, path, text) = launcher::models::SPECS
        .iter()
        .find(|(n, _, _)| *n == name)
        .unwrap();
    (text, path)
}

#[test]
fn a_spec_launches_as_its_generated_model_to_the_last_bit() {
    for name in ["launcher", "launcher_burst"] {
        let (text, path) = source(name);
        let mut derived = from_source(text, path).unwrap();
        let mut generated = builtin(name).unwrap();
        let sc = Scenario::default();
        let a = launch(&mut derived, &sc, DEFAULT_MAX_ROWS).unwrap();
        let b = launch(&mut generated, &sc, DEFAULT_MAX_ROWS).unwrap();
        assert_eq!(a.rows, b.rows, "{name}");
        assert_eq!(
            json_without_wall_time(&a.run),
            json_without_wall_time(&b.run)
        );
    }
}

/// The figures of the program before the refactor, whose built-in runs
/// are the reference: the burst fires its eight events and ends 1 s after
/// the last rocket's exit.
#[test]
fn the_burst_fires_its_eight_events_from_its_spec() {
    let (text, path) = source("launcher_burst");
    let mut m = from_source(text, path).unwrap();
    let l = launch(&mut m, &Scenario::default(), DEFAULT_MAX_ROWS).unwrap();
    let names: Vec<&str> = (l.run.summary.events.iter())
        .map(|e| e.event.name.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "release_1",
            "exit_1",
            "release_2",
            "exit_2",
            "release_3",
            "exit_3",
            "release_4",
            "exit_4"
        ]
    );
    assert_eq!(l.run.outcome.t, 2.6152562869255567);
    assert_eq!(l.run.summary.events[7].event.t, 1.6152562869255567);
}

#[test]
fn the_spring_mass_damper_has_its_closed_form_equations() {
    let (text, path) = source("spring_mass_damper");
    let mut m = from_source(text, path).unwrap();
    m.set_param("k", 40.0).unwrap();
    let (t, q, qd) = (0.3, [0.05], [-0.2]);
    let (mut a, mut s) = ([0.0], [0.0]);
    launcher_embed::eval::mass_matrix_rhs(&mut m, t, &q, &qd, &mut a, &mut s).unwrap();
    // m x'' = F0 cos(w t) - k x - c x' with m = 1, c = 0.5, F0 = 1, w = 2.
    assert_eq!(a, [1.0]);
    let want = (2.0 * t).cos() - 40.0 * q[0] - 0.5 * qd[0];
    assert!((s[0] - want).abs() < 1e-15, "{} vs {want}", s[0]);
}

#[test]
fn a_bad_spec_is_an_error_with_its_place() {
    let bad = "[parameters]\nm = { value = 1.0 }\n\n[coordinates]\nx = { unit = \"m\" }\n\n\
               [[body]]\nname = \"b\"\nframe = \"ground\"\nmass = \"mm\"\n";
    let e = from_source(bad, "bad.toml").unwrap_err();
    let Error::Spec(text) = &e else {
        panic!("{e:?}")
    };
    assert!(text.contains("bad.toml:10:"), "{text}");
    assert!(text.contains("`mm`"), "{text}");
}
