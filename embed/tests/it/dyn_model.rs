//! `DynModel` against the typed `Model<N>` it wraps.

use launcher::core::Model;
use launcher::models::launcher as lm;
use launcher_embed::{builtin, builtin_names, Error};

/// A state away from rest, inside the spec's sampling ranges.
fn state() -> ([f64; 5], [f64; 5]) {
    (
        [0.004, -0.01, 0.02, 0.7, 0.03],
        [0.1, -0.2, 0.05, 12.0, -0.3],
    )
}

#[test]
fn every_builtin_model_is_reachable_by_name() {
    for &name in builtin_names() {
        let m = builtin(name).unwrap();
        assert_eq!(m.info().name, name);
        assert_eq!(m.n(), m.info().coordinates.len());
    }
    let e = builtin("launchr").err().unwrap();
    assert!(matches!(e, Error::UnknownModel { .. }));
    assert!(e.to_string().contains("launcher"), "{e}");
}

#[test]
fn values_equal_those_of_the_typed_model() {
    let mut typed = lm::Model::new();
    typed.set_param("psi", 0.3).unwrap();
    typed.set_phase(1);
    let mut m = builtin("launcher").unwrap();
    m.set_param("psi", 0.3).unwrap();
    m.set_phase(1).unwrap();
    let (q, qd) = state();
    let t = 0.05;

    let mut a = [[0.0; 5]; 5];
    let mut s = [0.0; 5];
    typed.mass_matrix_rhs(t, &q, &qd, &mut a, &mut s);
    let (mut ad, mut sd) = (vec![0.0; 25], vec![0.0; 5]);
    m.mass_matrix_rhs(t, &q, &qd, &mut ad, &mut sd).unwrap();
    for i in 0..5 {
        assert_eq!(sd[i], s[i]);
        for k in 0..5 {
            // Row-major.
            assert_eq!(ad[i * 5 + k], a[i][k]);
        }
    }

    let mut out = vec![0.0; lm::N_OUTPUTS];
    let mut out_d = vec![0.0; lm::N_OUTPUTS];
    typed.outputs(t, &q, &qd, &mut out);
    m.outputs(t, &q, &qd, &mut out_d).unwrap();
    assert_eq!(out, out_d);

    let (tk, v) = m.energies(t, &q, &qd).unwrap();
    assert_eq!(tk, typed.kinetic_energy(t, &q, &qd));
    assert_eq!(v, typed.potential_energy(t, &q));
    // T = 1/2 q'.A q'.
    let quad: f64 = (0..5)
        .map(|i| (0..5).map(|k| qd[i] * a[i][k] * qd[k]).sum::<f64>())
        .sum();
    assert!((tk - 0.5 * quad).abs() <= 1e-9 * tk.abs());
}

#[test]
fn accelerations_solve_the_equations_of_motion() {
    let m = builtin("launcher").unwrap();
    let (q, qd) = state();
    let (mut a, mut s, mut x) = (vec![0.0; 25], vec![0.0; 5], vec![0.0; 5]);
    m.mass_matrix_rhs(0.01, &q, &qd, &mut a, &mut s).unwrap();
    m.accelerations(0.01, &q, &qd, &mut x).unwrap();
    for i in 0..5 {
        let ax: f64 = (0..5).map(|k| a[i * 5 + k] * x[k]).sum();
        assert!((ax - s[i]).abs() <= 1e-9 * s[i].abs().max(1.0), "row {i}");
    }
    // Phase `held` freezes xi: identity row, zero acceleration.
    assert_eq!(m.phase(), 0);
    assert_eq!(x[3], 0.0);
}

#[test]
fn wrong_lengths_and_values_are_errors_not_panics() {
    let mut m = builtin("launcher").unwrap();
    let (q, qd) = state();
    let (mut a, mut s) = (vec![0.0; 24], vec![7.0; 5]);
    let e = m.mass_matrix_rhs(0.0, &q, &qd, &mut a, &mut s).unwrap_err();
    assert_eq!(
        e,
        Error::Length {
            what: "a",
            expected: 25,
            got: 24
        }
    );
    assert_eq!(s, vec![7.0; 5], "nothing written on error");
    assert!(m.outputs(0.0, &q[..4], &qd, &mut [0.0; 19]).is_err());
    assert!(m.events(0.0, &q, &qd, &mut [0.0; 3]).is_err());
    assert!(matches!(
        m.set_param("b_cill", 1.0),
        Err(Error::UnknownParameter { .. })
    ));
    assert!(matches!(
        m.set_param("b_cil", f64::NAN),
        Err(Error::Invalid { .. })
    ));
    assert!(m.set_phase(3).is_err());
    assert!(m.set_phase(2).is_ok());
}

#[test]
fn equilibrium_is_a_zero_of_the_potential_gradient() {
    let m = builtin("launcher").unwrap();
    let (mut q0, mut qd0) = (vec![0.0; 5], vec![0.0; 5]);
    m.initial_state(&mut q0, &mut qd0).unwrap();
    let mut rest = vec![0.0; 5];
    let residual = m.equilibrium(0.0, &q0, &mut rest).unwrap();
    assert!(residual <= 1e-9, "{residual}");
    // At rest and at t = 0 (no thrust yet) nothing accelerates.
    let mut x = vec![0.0; 5];
    m.accelerations(0.0, &rest, &qd0, &mut x).unwrap();
    assert!(x.iter().all(|v| v.abs() < 1e-9), "{x:?}");
    // The README's rest state.
    assert!((rest[0] - 0.0019492).abs() < 1e-7);
    assert!((rest[4] - 0.071231).abs() < 1e-6);
}
