//! `launcher::verify`: every shipped model passes, and seeded defects in
//! small specs under `tests/specs/` are caught by the right check.

use std::path::{Path, PathBuf};
use std::time::Instant;

use codegen::lower::Lowered;
use launcher::models;
use launcher::verify::{self, Report, VerifyOptions};

fn spec_files(dir: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    v
}

fn lower_test_spec(file: &str) -> Lowered {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/specs")
        .join(file);
    let spec = codegen::spec::load(&path).unwrap_or_else(|e| panic!("{e}"));
    codegen::lower::lower(&spec, &format!("tests/specs/{file}")).unwrap_or_else(|e| panic!("{e}"))
}

fn check<'r>(report: &'r Report, name: &str) -> Vec<&'r verify::CheckResult> {
    let v: Vec<_> = report.checks.iter().filter(|c| c.name == name).collect();
    assert!(!v.is_empty(), "no check `{name}` in\n{report}");
    v
}

/// The names of the built-in models are those of the specs in `model-spec/`.
#[test]
fn builtin_models_cover_every_shipped_spec() {
    let mut from_files: Vec<String> = spec_files("model-spec")
        .iter()
        .map(|p| {
            codegen::spec::load(p)
                .unwrap_or_else(|e| panic!("{e}"))
                .name
                .text
        })
        .collect();
    from_files.sort();
    let mut names: Vec<String> = models::NAMES.iter().map(|s| s.to_string()).collect();
    names.sort();
    assert_eq!(names, from_files);
    let specs: Vec<&str> = models::SPECS.iter().map(|s| s.0).collect();
    assert_eq!(specs, models::NAMES);
}

/// Every shipped model passes every check with the default options.
#[test]
fn every_builtin_model_passes() {
    let opts = VerifyOptions::default();
    for name in models::NAMES {
        let start = Instant::now();
        let report = verify::verify_builtin(name, &opts).expect("a built-in model");
        eprintln!("{report}({name}: {:.2?})", start.elapsed());
        assert!(report.passed(), "{report}");
        assert_eq!(report.model, name);
        for c in &report.checks {
            assert!(c.skipped || c.samples == opts.samples, "{c:?}");
        }
        let all = [
            verify::MASS_MATRIX_SYMMETRIC,
            verify::MASS_MATRIX_POSITIVE_DEFINITE,
            verify::GENERATED_EQUALS_TAPE,
            verify::TAPE_EQUALS_INTERPRETER,
            verify::JACOBIANS_MATCH_DIFFERENCES,
            verify::ENERGY_BALANCE,
            verify::DISSIPATION_NONNEGATIVE,
        ];
        for what in all {
            check(&report, what);
        }
    }
    assert!(verify::verify_builtin("no_such_model", &opts).is_none());
}

/// The shipped models also pass with the parameters that declare a range
/// sampled in it.
#[test]
fn every_builtin_model_passes_with_sampled_parameters() {
    for (name, path, source) in models::SPECS {
        let spec = codegen::spec::parse(source, path).unwrap_or_else(|e| panic!("{e}"));
        let opts = VerifyOptions {
            samples: 50,
            seed: 7,
            ..VerifyOptions::default()
        }
        .sampling_params_of(&spec);
        let report = verify::verify_builtin(name, &opts).expect("a built-in model");
        assert!(report.passed(), "{report}");
    }
}

/// A model checked against another model's spec is reported, not verified.
#[test]
fn a_model_against_the_wrong_spec_fails() {
    let lowered = lower_test_spec("wrong_sign_damper.toml");
    let mut m = models::pendulum::model();
    let report = verify::verify_model(&mut m, &lowered, &VerifyOptions::default());
    assert!(!report.passed());
    assert_eq!(report.checks[0].name, verify::MODEL_MATCHES_SPEC);
    assert!(
        report.to_string().contains(verify::MODEL_MATCHES_SPEC),
        "{report}"
    );
}

/// (a) A damper written with the wrong sign fails `dissipation_nonnegative`
/// at some state, and only that check.
#[test]
fn wrong_sign_damper_fails_dissipation_nonnegative() {
    let lowered = lower_test_spec("wrong_sign_damper.toml");
    let report = verify::verify_spec(&lowered, &VerifyOptions::default());
    eprintln!("{report}");
    assert!(!report.passed());
    let failed: Vec<&str> = report.failures().map(|c| c.name).collect();
    assert_eq!(failed, [verify::DISSIPATION_NONNEGATIVE], "{report}");
    let c = check(&report, verify::DISSIPATION_NONNEGATIVE)[0];
    let w = c.worst.as_ref().expect("a failing sample");
    assert_eq!((w.q.len(), w.qd.len()), (1, 1));
    assert!(w.qd[0] != 0.0);
    assert!(w.detail.contains("dissipated power"), "{}", w.detail);
    let text = report.to_string();
    assert!(
        text.contains(&format!("FAIL {}", verify::DISSIPATION_NONNEGATIVE)),
        "{text}"
    );
    assert!(text.contains("q' = [x = "), "{text}");
    // The energy balance holds whatever the sign: it is an identity of
    // Lagrange's equations.
    assert!(check(&report, verify::ENERGY_BALANCE)[0].passed);
    // Sampling the damping coefficient in its (positive) range does not
    // hide the defect, and the failing state names the parameter.
    let spec = codegen::spec::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/specs/wrong_sign_damper.toml"),
    )
    .unwrap();
    let opts = VerifyOptions::default().sampling_params_of(&spec);
    let report = verify::verify_spec(&lowered, &opts);
    let c = check(&report, verify::DISSIPATION_NONNEGATIVE)[0];
    let w = c.worst.as_ref().expect("a failing sample");
    assert_eq!(w.params.len(), 1);
    assert_eq!(w.params[0].0, "c");
    assert!(report.to_string().contains("parameters: c = "), "{report}");
}

/// (b) A negative bob mass makes the mass matrix indefinite: the report
/// gives the smallest (negative) eigenvalue.
#[test]
fn negative_mass_fails_positive_definite() {
    // A negative default mass fails already when the spec is lowered (and
    // so the build); a negative mass set at run time is what verify catches.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/specs/negative_mass.toml");
    let spec = codegen::spec::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let lowered = lower_test_spec("negative_mass.toml");
    let opts = VerifyOptions::default().sampling_params_of(&spec);
    let report = verify::verify_spec(&lowered, &opts);
    eprintln!("{report}");
    let c = check(&report, verify::MASS_MATRIX_POSITIVE_DEFINITE)[0];
    assert!(!c.passed);
    let w = c.worst.as_ref().expect("a failing sample");
    assert!(w.detail.contains("smallest eigenvalue -"), "{}", w.detail);
    assert!(check(&report, verify::MASS_MATRIX_SYMMETRIC)[0].passed);
    let text = report.to_string();
    assert!(
        text.contains(&format!("FAIL {}", verify::MASS_MATRIX_POSITIVE_DEFINITE)),
        "{text}"
    );
    assert!(text.contains("smallest eigenvalue"), "{text}");
}

/// (c) A correct spec passes every check a spec alone gets (the physics,
/// and its tapes against the CAS interpreter), with the parameters at
/// their defaults and sampled.
#[test]
fn correct_spec_passes() {
    let lowered = lower_test_spec("damped_cart_pendulum.toml");
    let report = verify::verify_spec(&lowered, &VerifyOptions::default());
    eprintln!("{report}");
    assert!(report.passed(), "{report}");
    let names: Vec<&str> = report.checks.iter().map(|c| c.name).collect();
    let mut want = verify::CHECKS.to_vec();
    want.retain(|&c| c != verify::GENERATED_EQUALS_TAPE);
    assert_eq!(names, want, "{report}");
    assert!(
        report.checks.iter().all(|c| !c.skipped && c.samples == 200),
        "{report}"
    );
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/specs/damped_cart_pendulum.toml");
    let spec = codegen::spec::load(&path).unwrap();
    let report = verify::verify_spec(
        &lowered,
        &VerifyOptions::default().sampling_params_of(&spec),
    );
    assert!(report.passed(), "{report}");
}

/// A kinetic energy that depends on t explicitly skips the energy balance,
/// with a note, and passes the rest.
#[test]
fn explicit_time_dependence_skips_energy_balance() {
    let lowered = lower_test_spec("driven_pivot.toml");
    let report = verify::verify_spec(&lowered, &VerifyOptions::default());
    assert!(report.passed(), "{report}");
    let c = check(&report, verify::ENERGY_BALANCE)[0];
    assert!(c.skipped && c.samples == 0, "{c:?}");
    assert!(
        c.note
            .as_deref()
            .is_some_and(|n| n.contains("on t explicitly")),
        "{c:?}"
    );
    assert!(
        report
            .to_string()
            .contains(&format!("SKIP {}", verify::ENERGY_BALANCE)),
        "{report}"
    );
}

/// A model checked against a spec edited after the build (a stale build)
/// fails `generated_equals_tape`, and only that check.
#[test]
fn stale_build_fails_generated_equals_tape() {
    let (_, path, source) = models::SPECS
        .iter()
        .find(|s| s.0 == "spring_mass_damper")
        .unwrap();
    let edited = source.replacen("k = { value = 10.0", "k = { value = 10.5", 1);
    assert_ne!(&edited, source);
    let spec = codegen::spec::parse(&edited, path).unwrap_or_else(|e| panic!("{e}"));
    let lowered = codegen::lower::lower(&spec, path).unwrap_or_else(|e| panic!("{e}"));
    let mut m = models::spring_mass_damper::model();
    let report = verify::verify_model(&mut m, &lowered, &VerifyOptions::default());
    let failed: Vec<&str> = report.failures().map(|c| c.name).collect();
    assert_eq!(failed, [verify::GENERATED_EQUALS_TAPE], "{report}");
    let text = report.to_string();
    assert!(text.contains("tape vs generated"), "{text}");
}

/// Each check catches a defect planted in the derived expressions of a
/// correct spec.
#[test]
fn planted_defects_fail_their_checks() {
    let base = lower_test_spec("damped_cart_pendulum.toml");
    let opts = VerifyOptions {
        samples: 20,
        ..VerifyOptions::default()
    };
    let plant = |f: &dyn Fn(&mut Lowered)| {
        let mut lw = base.clone();
        f(&mut lw);
        let report = verify::verify_spec(&lw, &opts);
        let mut failed: Vec<&str> = report.failures().map(|c| c.name).collect();
        failed.sort();
        (
            failed.into_iter().map(String::from).collect::<Vec<_>>(),
            report,
        )
    };
    // A_01 != A_10.
    let (failed, report) = plant(&|lw| {
        let eq = &mut lw.model.phases[0].eq;
        eq.mass[0][1] = lw.cas.scale(1.001, eq.mass[0][1]);
    });
    assert_eq!(failed, [verify::MASS_MATRIX_SYMMETRIC], "{report}");
    // A wrong entry of dS/dq'.
    let (failed, report) = plant(&|lw| {
        let eq = &mut lw.model.phases[0].eq;
        eq.rhs_jacobian_qd[1][1] = lw.cas.scale(1.01, eq.rhs_jacobian_qd[1][1]);
    });
    assert_eq!(failed, [verify::JACOBIANS_MATCH_DIFFERENCES], "{report}");
    assert!(
        report.to_string().contains("rhs_jacobian_qd[1][1]"),
        "{report}"
    );
    // A wrong gradient of V: both its differences and the energy balance.
    let (failed, report) = plant(&|lw| {
        let eq = &mut lw.model.phases[0].eq;
        eq.potential_gradient[1] = lw.cas.scale(1.01, eq.potential_gradient[1]);
    });
    assert_eq!(
        failed,
        [verify::ENERGY_BALANCE, verify::JACOBIANS_MATCH_DIFFERENCES],
        "{report}"
    );
    // A force missing from S: the energy balance.
    let (failed, report) = plant(&|lw| {
        let eq = &mut lw.model.phases[0].eq;
        let f = lw.cas.neg(eq.forces[0]);
        eq.rhs[0] = lw.cas.add(eq.rhs[0], f);
    });
    assert!(
        failed.contains(&verify::ENERGY_BALANCE.to_string()),
        "{report}"
    );
}

/// Two carts on springs, each a group of phases: `a` held, then loose;
/// `b` held, loose, then worn (its dashpot at half strength). The first
/// group state, `held_a, held_b`, freezes both carts.
const TWO_CARTS: &str = r#"
[model]
description = "Two carts, each a group of phases"

[parameters]
m_a = { value = 1.0, unit = "kg" }
m_b = { value = 2.0, unit = "kg" }
k = { value = 10.0, unit = "N/m" }
c_b = { value = 0.5, unit = "N s/m" }

[coordinates]
x_a = { unit = "m", range = [-1.0, 1.0], rate_range = [-2.0, 2.0] }
x_b = { unit = "m", range = [-1.0, 1.0], rate_range = [-2.0, 2.0] }

[[frame]]
name = "cart_a"
origin = ["x_a", "0", "0"]

[[frame]]
name = "cart_b"
origin = ["x_b", "0", "0"]

[[body]]
name = "a"
frame = "cart_a"
mass = "m_a"

[[body]]
name = "b"
frame = "cart_b"
mass = "m_b"

[[spring]]
name = "anchor"
stiffness = "k"
deflection = "x_a"

[[spring]]
name = "coupling"
stiffness = "k"
deflection = "x_b - x_a"

[[damper]]
name = "dashpot_b"
coefficient = "c_b"
deflection = "x_b"

[[phase]]
name = "held_a"
group = "a"
frozen = ["x_a"]

[[phase]]
name = "loose_a"
group = "a"

[[phase]]
name = "held_b"
group = "b"
frozen = ["x_b"]

[[phase]]
name = "loose_b"
group = "b"

[[phase]]
name = "worn_b"
group = "b"
substitute = { c_b = "0.25" }

[[event]]
name = "release_a"
when = "t - 1"
direction = "rising"
from = "held_a"
to = "loose_a"

[[event]]
name = "release_b"
when = "t - 2"
direction = "rising"
from = "held_b"
to = "loose_b"

[[event]]
name = "wear_b"
when = "t - 3"
direction = "rising"
from = "loose_b"
to = "worn_b"
"#;

fn lower_text(text: &str) -> Lowered {
    let spec = codegen::spec::parse(text, "two_carts.toml").unwrap_or_else(|e| panic!("{e}"));
    codegen::lower::lower(&spec, "two_carts.toml").unwrap_or_else(|e| panic!("{e}"))
}

/// `TWO_CARTS` with `worn_b`'s substitution replaced by `substitute`.
fn worn_b(substitute: &str) -> String {
    let edited = TWO_CARTS.replacen(r#"substitute = { c_b = "0.25" }"#, substitute, 1);
    assert_ne!(edited, TWO_CARTS);
    edited
}

/// The samples (of `opts`) in which group `b` is in `worn_b`.
fn worn_samples(lowered: &Lowered, opts: &VerifyOptions) -> usize {
    let states = verify::group_states(lowered, opts);
    assert_eq!(states.len(), opts.samples);
    states.iter().filter(|s| s[1] == "worn_b").count()
}

/// A model whose phases form groups is verified in every group state: the
/// correct spec passes in all six, each group in each of its phases.
#[test]
fn a_grouped_spec_is_verified_in_every_group_state() {
    let lowered = lower_text(TWO_CARTS);
    let opts = VerifyOptions::default();
    let report = verify::verify_spec(&lowered, &opts);
    assert!(report.passed(), "{report}");
    let g = report.group_states.as_ref().expect("a model with groups");
    assert_eq!(g.combinations, 6);
    let all: Vec<Vec<&str>> = ["held_a", "loose_a"]
        .iter()
        .flat_map(|a| ["held_b", "loose_b", "worn_b"].map(|b| vec![*a, b]))
        .collect();
    assert_eq!(g.sampled, all, "{report}");
    assert!(
        report.to_string().contains("group states: 6 of 6"),
        "{report}"
    );
    // The same seed gives the same states, another seed others.
    let states = verify::group_states(&lowered, &opts);
    assert_eq!(states, verify::group_states(&lowered, &opts));
    let other = VerifyOptions {
        seed: opts.seed + 1,
        ..opts.clone()
    };
    assert_ne!(states, verify::group_states(&lowered, &other));
    // A model without groups has none.
    let plain = lower_test_spec("damped_cart_pendulum.toml");
    assert!(verify::group_states(&plain, &opts).is_empty());
    assert_eq!(verify::verify_spec(&plain, &opts).group_states, None);
}

/// A phase no event enters is entered by `set_phase`, which puts every
/// other group in its first phase: with one such phase every state is
/// sampled, with two the state holding both is not (the `Model` trait
/// cannot enter it), and what is sampled is what every side was set to
/// (the tapes agree with the interpreter, which reads the switches of the
/// state drawn).
#[test]
fn phases_no_event_enters_are_entered_by_set_phase() {
    let event = |name: &str| {
        let at = TWO_CARTS.find(&format!("name = \"{name}\"")).unwrap();
        let start = TWO_CARTS[..at].rfind("[[event]]").unwrap();
        let end = TWO_CARTS[at..]
            .find("\n\n")
            .map_or(TWO_CARTS.len(), |k| at + k);
        &TWO_CARTS[start..end]
    };
    let opts = VerifyOptions::default();
    let one = TWO_CARTS.replacen(event("wear_b"), "", 1);
    let report = verify::verify_spec(&lower_text(&one), &opts);
    assert!(report.passed(), "{report}");
    let g = report.group_states.unwrap();
    assert_eq!((g.sampled.len(), g.combinations), (6, 6));
    let two = one.replacen(event("release_a"), "", 1);
    let report = verify::verify_spec(&lower_text(&two), &opts);
    assert!(report.passed(), "{report}");
    let g = report.group_states.unwrap();
    assert_eq!((g.sampled.len(), g.combinations), (5, 6));
    assert!(!g.sampled.contains(&vec!["loose_a".into(), "worn_b".into()]));
}

/// A damper with the wrong sign in the last phase of group `b` only: the
/// spec lowers (its physics is checked at the start, both carts held),
/// and verify fails `dissipation_nonnegative` exactly at the samples with
/// `b` in `worn_b`, naming that state. Sampling only the first group
/// state (the switches at their defaults) would pass it.
#[test]
fn a_wrong_sign_damper_in_a_later_group_state_fails() {
    let lowered = lower_text(&worn_b(r#"substitute = { c_b = "-0.25" }"#));
    let opts = VerifyOptions::default();
    let report = verify::verify_spec(&lowered, &opts);
    eprintln!("{report}");
    let failed: Vec<&str> = report.failures().map(|c| c.name).collect();
    assert_eq!(failed, [verify::DISSIPATION_NONNEGATIVE], "{report}");
    let c = check(&report, verify::DISSIPATION_NONNEGATIVE)[0];
    let worn = worn_samples(&lowered, &opts);
    assert!(worn > 0 && worn < opts.samples);
    assert_eq!(c.failed, worn, "{report}");
    let w = c.worst.as_ref().expect("a failing sample");
    assert_eq!(w.phases[1], "worn_b", "{w:?}");
    assert!(
        report
            .to_string()
            .contains(&format!("in phases: {}, worn_b", w.phases[0])),
        "{report}"
    );
}

/// A negative mass in the last phase of group `b` only: the mass matrix
/// is indefinite exactly at the samples with `b` in `worn_b`.
#[test]
fn a_negative_mass_in_a_later_group_state_fails_positive_definite() {
    let lowered = lower_text(&worn_b(r#"substitute = { m_b = "-2" }"#));
    let opts = VerifyOptions::default();
    let report = verify::verify_spec(&lowered, &opts);
    eprintln!("{report}");
    let c = check(&report, verify::MASS_MATRIX_POSITIVE_DEFINITE)[0];
    assert_eq!(c.failed, worn_samples(&lowered, &opts), "{report}");
    let w = c.worst.as_ref().expect("a failing sample");
    assert_eq!(w.phases[1], "worn_b", "{w:?}");
    assert!(w.detail.contains("smallest eigenvalue -"), "{}", w.detail);
    assert!(check(&report, verify::MASS_MATRIX_SYMMETRIC)[0].passed);
}

/// A wrong entry of `dS/dq'` planted with the factor of `worn_b`'s switch,
/// so that it is wrong in that phase only: `jacobians_match_differences`
/// fails exactly at the samples with `b` in `worn_b`.
#[test]
fn a_defect_in_a_later_group_state_fails_its_check() {
    let mut lowered = lower_text(TWO_CARTS);
    let k = (lowered.model.info.params.iter())
        .position(|p| p.name == "in_worn_b")
        .expect("the switch of `worn_b`");
    let switch = lowered.cas.sym(lowered.params[k]);
    let eq = &mut lowered.model.phases[0].eq;
    let wrong = lowered.cas.scale(0.01, eq.rhs_jacobian_qd[1][1]);
    let wrong = lowered.cas.mul(switch, wrong);
    eq.rhs_jacobian_qd[1][1] = lowered.cas.add(eq.rhs_jacobian_qd[1][1], wrong);
    let opts = VerifyOptions::default();
    let report = verify::verify_spec(&lowered, &opts);
    let failed: Vec<&str> = report.failures().map(|c| c.name).collect();
    assert_eq!(failed, [verify::JACOBIANS_MATCH_DIFFERENCES], "{report}");
    let c = check(&report, verify::JACOBIANS_MATCH_DIFFERENCES)[0];
    assert_eq!(c.failed, worn_samples(&lowered, &opts), "{report}");
    let w = c.worst.as_ref().expect("a failing sample");
    assert_eq!(w.phases[1], "worn_b", "{w:?}");
    assert!(w.detail.contains("rhs_jacobian_qd[1][1]"), "{}", w.detail);
}

/// A row of S that is identically zero in a phase, and evaluates to
/// rounding noise (the cart held, gravity across the swing, a force on the
/// angle written as terms that cancel): every check passes in both phases,
/// the tolerances having an absolute floor from the magnitudes of the
/// terms. A derivative that is wrong in that row by far less than those
/// terms still fails.
#[test]
fn a_row_identically_zero_in_a_phase_passes() {
    let lowered = lower_test_spec("frozen_cancelling_force.toml");
    let opts = VerifyOptions::default();
    let report = verify::verify_spec(&lowered, &opts);
    eprintln!("{report}");
    assert!(report.passed(), "{report}");
    assert_eq!(report.checks.len(), 12, "{report}");
    // The row is noise, not zero: the force's terms are of size 100.
    let mut lw = lowered.clone();
    let eq = &mut lw.model.phases[0].eq;
    let planted = lw.cas.num(1e-6);
    eq.rhs_jacobian_q[1][1] = lw.cas.add(eq.rhs_jacobian_q[1][1], planted);
    let report = verify::verify_spec(&lw, &opts);
    let failed: Vec<&str> = report.failures().map(|c| c.name).collect();
    assert_eq!(failed, [verify::JACOBIANS_MATCH_DIFFERENCES], "{report}");
    assert_eq!(report.failures().next().unwrap().phase, "held");
    // A dissipation with the wrong sign in the held phase still fails.
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/specs/frozen_cancelling_force.toml"),
    )
    .unwrap();
    // (`m l^2 sqrt(k/m)` gives it the dimension of a power.)
    let text = format!(
        "{text}\n[[dissipation]]\nname = \"wrong\"\nexpr = \"-1/2*0.01*m*l^2*sqrt(k/m)*dot(theta)^2\"\n"
    );
    let report = verify::verify_spec(&lower_text(&text), &opts);
    let failed: Vec<&str> = report.failures().map(|c| c.name).collect();
    assert_eq!(
        failed,
        [
            verify::DISSIPATION_NONNEGATIVE,
            verify::DISSIPATION_NONNEGATIVE
        ],
        "{report}"
    );
}

/// A force on a cart of about 100,000 characters, `-k x` plus 2,500 terms
/// `(x + c)^2 - x^2 - 2 c x - c^2` that cancel: a central difference with
/// the smallest step is off by about 1e-4 there (its rounding error), and
/// the ladder of steps picks a larger one. The right Jacobian passes; one
/// wrong by a thousandth fails.
#[test]
fn a_long_expression_passes_and_a_wrong_derivative_of_it_fails() {
    let terms: Vec<String> = (1..=2500)
        .map(|k| {
            let c = (0.37 * f64::from(k)) % 30.0 + 1.0;
            // Each term is zero; `s` (1 N/m^2) and `L` (1 m) give it the
            // dimension of a force and change no bit.
            format!("s*((x + {c}*L)^2 - x^2 - {}*L*x - {}*L^2)", 2.0 * c, c * c)
        })
        .collect();
    let force = format!("-k*x + {}", terms.join(" + "));
    assert!(force.len() > 100_000, "{}", force.len());
    let text = format!(
        r#"
[model]
description = "Cart with a long force"

[parameters]
m = {{ value = 1.0, unit = "kg" }}
k = {{ value = 10.0, unit = "N/m" }}
s = {{ value = 1.0, unit = "N/m^2" }}
L = {{ value = 1.0, unit = "m" }}

[coordinates]
x = {{ unit = "m", range = [-1.0, 1.0], rate_range = [-2.0, 2.0] }}

[[frame]]
name = "cart"
origin = ["x", "0", "0"]

[[body]]
name = "c"
frame = "cart"
mass = "m"

[[force]]
name = "long"
coordinate = "x"
value = "{force}"
"#
    );
    let lowered = lower_text(&text);
    let opts = VerifyOptions {
        samples: 50,
        ..VerifyOptions::default()
    };
    let report = verify::verify_spec(&lowered, &opts);
    eprintln!("{report}");
    assert!(report.passed(), "{report}");
    let mut lw = lowered.clone();
    let eq = &mut lw.model.phases[0].eq;
    eq.rhs_jacobian_q[0][0] = lw.cas.scale(1.001, eq.rhs_jacobian_q[0][0]);
    let report = verify::verify_spec(&lw, &opts);
    let failed: Vec<&str> = report.failures().map(|c| c.name).collect();
    assert_eq!(failed, [verify::JACOBIANS_MATCH_DIFFERENCES], "{report}");
    assert_eq!(report.checks[3].failed, opts.samples, "{report}");
}

/// Every spec under `tests/specs/` is used by a test above (or, for
/// `stepped_gravity.toml`, by `cli_spec.rs`; the bouncing mass by
/// `contact.rs`; the tip-off's rail by `tipoff.rs`; the two written out are held to the shipped launcher and
/// burst, whose supports and tubes are `[[repeat]]`s, by
/// `codegen/tests/it/repeat.rs`, the burst's by `burst.rs` too).
#[test]
fn every_test_spec_is_used() {
    let used = [
        "bouncing_mass.toml",
        "damped_cart_pendulum.toml",
        "driven_pivot.toml",
        "frozen_cancelling_force.toml",
        "launcher_burst_written_out.toml",
        "launcher_written_out.toml",
        "negative_mass.toml",
        "stepped_gravity.toml",
        "tipoff_rail.toml",
        "wrong_sign_damper.toml",
    ];
    let files: Vec<String> = spec_files("tests/specs")
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(files, used);
}
