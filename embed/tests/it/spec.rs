//! A spec read at run time, through the same trait as the built-in models.

use launcher_embed::{builtin, spec, Error, LaunchOptions};

fn source(name: &str) -> (&'static str, &'static str) {
    let (_, path, text) = launcher::models::SPECS
        .iter()
        .find(|(n, _, _)| *n == name)
        .unwrap();
    (text, path)
}

#[test]
fn a_spec_launches_as_its_generated_model_to_the_last_bit() {
    let (text, path) = source("launcher");
    let mut derived = spec::from_source(text, path).unwrap();
    let mut generated = builtin("launcher").unwrap();
    for m in [&mut derived, &mut generated] {
        m.set_param("b_cil", 2e5).unwrap();
    }
    let opts = LaunchOptions::default();
    let (a, b) = (
        derived.launch(&opts).unwrap(),
        generated.launch(&opts).unwrap(),
    );
    assert!(a.times.len() > 1000 && a.events.len() == 2);
    assert_eq!(a, b);
}

#[test]
fn the_spring_mass_damper_has_its_closed_form_equations() {
    let (text, path) = source("spring_mass_damper");
    let mut m = spec::from_source(text, path).unwrap();
    m.set_param("k", 40.0).unwrap();
    let (t, q, qd) = (0.3, [0.05], [-0.2]);
    let (mut a, mut s) = ([0.0], [0.0]);
    m.mass_matrix_rhs(t, &q, &qd, &mut a, &mut s).unwrap();
    // m x'' = F0 cos(w t) - k x - c x' with m = 1, c = 0.5, F0 = 1, w = 2.
    assert_eq!(a, [1.0]);
    let want = (2.0 * t).cos() - 40.0 * q[0] - 0.5 * qd[0];
    assert!((s[0] - want).abs() < 1e-15, "{} vs {want}", s[0]);
    let mut qdd = [0.0];
    m.accelerations(t, &q, &qd, &mut qdd).unwrap();
    assert_eq!(qdd, s);
    // Wrong lengths are errors here as for the built-in models.
    let e = m.mass_matrix_rhs(t, &[0.0, 0.0], &qd, &mut a, &mut s);
    assert!(matches!(e, Err(Error::Length { what: "q", .. })), "{e:?}");
}

#[test]
fn a_bad_spec_is_an_error_with_its_place() {
    let bad = "[parameters]\nm = { value = 1.0 }\n\n[coordinates]\nx = { unit = \"m\" }\n\n\
               [[body]]\nname = \"b\"\nframe = \"ground\"\nmass = \"mm\"\n";
    let e = spec::from_source(bad, "bad.toml").err().unwrap();
    let Error::Spec(text) = &e else {
        panic!("{e:?}")
    };
    assert!(text.contains("bad.toml:10:"), "{text}");
    assert!(text.contains("`mm`"), "{text}");
}
