//! The `Model` trait: `&mut M` forwards every function (the provided ones
//! included), and the provided defaults agree with the exact functions of a
//! model that writes them out.

use crate::support::{coord, CartPendulum, SpringPendulum};
use launcher_core::{Model, ModelInfo, ParamInfo, PhaseInfo, UnknownParameter};

/// Wraps a model and forwards only what the trait requires (and the
/// phase), so that every provided function runs its default.
struct Required<M>(M);

impl<const N: usize, M: Model<N>> Model<N> for Required<M> {
    fn info(&self) -> &'static ModelInfo {
        self.0.info()
    }
    fn phase(&self) -> usize {
        self.0.phase()
    }
    fn set_phase(&mut self, phase: usize) {
        self.0.set_phase(phase)
    }
    fn mass_matrix(&self, t: f64, q: &[f64; N], a: &mut [[f64; N]; N]) {
        self.0.mass_matrix(t, q, a)
    }
    fn rhs(&self, t: f64, q: &[f64; N], qd: &[f64; N], s: &mut [f64; N]) {
        self.0.rhs(t, q, qd, s)
    }
    fn potential_gradient(&self, t: f64, q: &[f64; N], g: &mut [f64; N]) {
        self.0.potential_gradient(t, q, g)
    }
    fn potential_energy(&self, t: f64, q: &[f64; N]) -> f64 {
        self.0.potential_energy(t, q)
    }
    fn dissipation(&self, t: f64, q: &[f64; N], qd: &[f64; N]) -> f64 {
        self.0.dissipation(t, q, qd)
    }
    fn generalized_forces(&self, t: f64, q: &[f64; N], qd: &[f64; N], f: &mut [f64; N]) {
        self.0.generalized_forces(t, q, qd, f)
    }
}

static PROBE_INFO: ModelInfo = ModelInfo {
    name: "probe",
    description: "every function overridden with values no default gives",
    params: &[ParamInfo {
        name: "p",
        default: 7.0,
        unit: "",
        description: "",
    }],
    coordinates: &[coord("x"), coord("y")],
    outputs: &[launcher_core::OutputInfo {
        name: "o",
        unit: "",
        description: "",
    }],
    events: &[],
    phases: &[
        PhaseInfo {
            name: "a",
            description: "",
            frozen: &[],
        },
        PhaseInfo {
            name: "b",
            description: "",
            frozen: &[1],
        },
    ],
};

/// A model whose every function returns something the defaults would not.
struct Probe {
    p: f64,
    phase: usize,
}

impl Model<2> for Probe {
    fn info(&self) -> &'static ModelInfo {
        &PROBE_INFO
    }
    fn param(&self, name: &str) -> Option<f64> {
        (name == "p").then_some(self.p)
    }
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), UnknownParameter> {
        if name == "p" {
            self.p = value;
            Ok(())
        } else {
            Err(UnknownParameter {
                name: name.into(),
                known: "p (probe)".into(),
            })
        }
    }
    fn phase(&self) -> usize {
        self.phase
    }
    fn set_phase(&mut self, phase: usize) {
        self.phase = phase + 10;
    }
    fn mass_matrix(&self, _t: f64, q: &[f64; 2], a: &mut [[f64; 2]; 2]) {
        *a = [[2.0 + q[0] * q[0], 0.5], [0.5, 3.0]];
    }
    fn rhs(&self, t: f64, q: &[f64; 2], qd: &[f64; 2], s: &mut [f64; 2]) {
        *s = [-self.p * q[0] + t, -q[1] * qd[0]];
    }
    fn mass_matrix_rhs(
        &self,
        _t: f64,
        _q: &[f64; 2],
        _qd: &[f64; 2],
        a: &mut [[f64; 2]; 2],
        s: &mut [f64; 2],
    ) {
        *a = [[11.0, 12.0], [12.0, 13.0]];
        *s = [14.0, 15.0];
    }
    fn potential_gradient(&self, _t: f64, q: &[f64; 2], g: &mut [f64; 2]) {
        *g = [self.p * q[0], 0.0];
    }
    fn potential_hessian(&self, _t: f64, _q: &[f64; 2], h: &mut [[f64; 2]; 2]) {
        *h = [[21.0, 22.0], [22.0, 23.0]];
    }
    fn rhs_jacobian_q(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2], j: &mut [[f64; 2]; 2]) {
        *j = [[31.0, 32.0], [33.0, 34.0]];
    }
    fn rhs_jacobian_qd(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2], j: &mut [[f64; 2]; 2]) {
        *j = [[41.0, 42.0], [43.0, 44.0]];
    }
    fn kinetic_energy(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2]) -> f64 {
        51.0
    }
    fn potential_energy(&self, _t: f64, q: &[f64; 2]) -> f64 {
        0.5 * self.p * q[0] * q[0]
    }
    fn dissipation(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2]) -> f64 {
        61.0
    }
    fn generalized_forces(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2], f: &mut [f64; 2]) {
        *f = [71.0, 72.0];
    }
    fn outputs(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2], out: &mut [f64]) {
        out[0] = 81.0;
    }
    fn initial_state(&self) -> ([f64; 2], [f64; 2]) {
        ([91.0, 92.0], [93.0, 94.0])
    }
    fn events(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2], out: &mut [f64]) {
        out.fill(101.0);
    }
}

/// Everything a model's functions return at one state, in one list.
fn everything<M: Model<2>>(m: &M) -> Vec<f64> {
    let (t, q, qd) = (0.3, [0.4, -0.2], [0.1, 0.7]);
    let mut v = vec![m.phase() as f64, m.param("p").unwrap_or(-1.0)];
    let (mut a, mut s) = ([[0.0; 2]; 2], [0.0; 2]);
    m.mass_matrix(t, &q, &mut a);
    m.rhs(t, &q, &qd, &mut s);
    v.extend(a.iter().flatten().chain(&s));
    m.mass_matrix_rhs(t, &q, &qd, &mut a, &mut s);
    v.extend(a.iter().flatten().chain(&s));
    let mut g = [0.0; 2];
    m.potential_gradient(t, &q, &mut g);
    v.extend(g);
    let mut h = [[0.0; 2]; 2];
    m.potential_hessian(t, &q, &mut h);
    v.extend(h.iter().flatten());
    m.rhs_jacobian_q(t, &q, &qd, &mut h);
    v.extend(h.iter().flatten());
    m.rhs_jacobian_qd(t, &q, &qd, &mut h);
    v.extend(h.iter().flatten());
    v.push(m.kinetic_energy(t, &q, &qd));
    v.push(m.potential_energy(t, &q));
    v.push(m.dissipation(t, &q, &qd));
    m.generalized_forces(t, &q, &qd, &mut g);
    v.extend(g);
    let mut out = [0.0];
    m.outputs(t, &q, &qd, &mut out);
    v.extend(out);
    let (q0, qd0) = m.initial_state();
    v.extend(q0.iter().chain(&qd0));
    let mut ev = [0.0; 1];
    m.events(t, &q, &qd, &mut ev);
    v.extend(ev);
    v
}

#[test]
fn a_mutable_reference_forwards_every_function() {
    let mut probe = Probe { p: 7.0, phase: 1 };
    let direct = everything(&probe);
    let by_ref = everything(&&mut probe);
    assert_eq!(direct, by_ref);
    // The probe overrides every provided function, so the test can fail:
    // the defaults give something else in each of those places.
    let defaults = everything(&Required(Probe { p: 7.0, phase: 1 }));
    let differ = direct.iter().zip(&defaults).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 26, "{direct:?}\n{defaults:?}");
    assert_eq!(
        <&mut Probe as Model<2>>::initial_state(&&mut probe),
        ([91.0, 92.0], [93.0, 94.0])
    );
    // Through the reference, the mutating functions reach the model.
    {
        let mut r: &mut Probe = &mut probe;
        <&mut Probe as Model<2>>::set_param(&mut r, "p", 3.0).unwrap();
        <&mut Probe as Model<2>>::set_phase(&mut r, 0);
        let e = <&mut Probe as Model<2>>::set_param(&mut r, "q", 1.0).unwrap_err();
        assert_eq!(
            e.known, "p (probe)",
            "the model's own error, not the default's"
        );
    }
    assert_eq!((probe.p, probe.phase), (3.0, 10));
}

#[test]
fn parameters_and_phases_default_to_none_and_one() {
    let mut m = Required(Probe { p: 7.0, phase: 0 });
    assert_eq!(Model::<2>::param(&m, "p"), None);
    let e = Model::<2>::set_param(&mut m, "p", 1.0).unwrap_err();
    // The default names what the info lists.
    assert_eq!((e.name.as_str(), e.known.as_str()), ("p", "p"));
    let cp = Required(CartPendulum::new());
    assert_eq!(Model::<2>::phase(&cp), 0);
    let (q0, qd0) = Model::<2>::initial_state(&cp);
    assert_eq!((q0, qd0), ([0.0; 2], [0.0; 2]));
}

/// Largest relative difference between two matrices, scaled by the larger
/// entry of `exact`.
fn rel_diff<const N: usize>(a: &[[f64; N]; N], exact: &[[f64; N]; N]) -> f64 {
    let scale = exact
        .iter()
        .flatten()
        .fold(1e-300f64, |m, v| m.max(v.abs()));
    let mut worst = 0.0f64;
    for i in 0..N {
        for k in 0..N {
            worst = worst.max((a[i][k] - exact[i][k]).abs() / scale);
        }
    }
    worst
}

#[test]
fn provided_functions_agree_with_the_exact_ones() {
    // A nonlinear model with a frozen coordinate in its second phase, at
    // states spread over its sampling range; the exact functions are
    // written out by hand in `support`.
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for phase in [0, 1] {
        let mut exact = SpringPendulum::new(2.0, 50.0, 1.0, 9.81, 3.0);
        exact.set_phase(phase);
        let mut dflt = Required(exact.clone());
        dflt.set_phase(phase);
        for _ in 0..50 {
            let q = [1.0 + 0.3 * next(), 1.2 * next()];
            let qd = [next(), next()];
            let t = next();
            // mass_matrix_rhs: the same two calls, bit for bit.
            let (mut a1, mut s1, mut a2, mut s2) =
                ([[0.0; 2]; 2], [0.0; 2], [[0.0; 2]; 2], [0.0; 2]);
            exact.mass_matrix_rhs(t, &q, &qd, &mut a1, &mut s1);
            dflt.mass_matrix_rhs(t, &q, &qd, &mut a2, &mut s2);
            assert_eq!((a1, s1), (a2, s2));
            // T = m (r'^2 + r^2 theta'^2) / 2 (exact in the free phase; in
            // the radial phase the frozen rate enters with the identity row
            // of A, and a run keeps it at zero).
            let qd_run = if phase == 1 { [qd[0], 0.0] } else { qd };
            let t_exact = 0.5 * 2.0 * (qd_run[0].powi(2) + q[0].powi(2) * qd_run[1].powi(2));
            let t_dflt = dflt.kinetic_energy(t, &q, &qd_run);
            assert!(
                (t_dflt - t_exact).abs() <= 1e-15 * t_exact.max(1.0),
                "{t_dflt} vs {t_exact}"
            );
            // Differences against the exact Jacobians and Hessian.
            let (mut je, mut jd) = ([[0.0; 2]; 2], [[0.0; 2]; 2]);
            exact.rhs_jacobian_q(t, &q, &qd, &mut je);
            dflt.rhs_jacobian_q(t, &q, &qd, &mut jd);
            assert!(rel_diff(&jd, &je) < 1e-8, "phase {phase}: {jd:?} vs {je:?}");
            exact.rhs_jacobian_qd(t, &q, &qd, &mut je);
            dflt.rhs_jacobian_qd(t, &q, &qd, &mut jd);
            assert!(rel_diff(&jd, &je) < 1e-8, "phase {phase}: {jd:?} vs {je:?}");
            exact.potential_hessian(t, &q, &mut je);
            dflt.potential_hessian(t, &q, &mut jd);
            assert!(rel_diff(&jd, &je) < 1e-8, "phase {phase}: {jd:?} vs {je:?}");
            if phase == 1 {
                // Exactly the frozen coordinate's identity row and column.
                assert_eq!((jd[1][0], jd[0][1], jd[1][1]), (0.0, 0.0, 1.0));
                dflt.rhs_jacobian_q(t, &q, &qd, &mut jd);
                assert_eq!((jd[1][0], jd[0][1], jd[1][1]), (0.0, 0.0, 0.0));
            }
        }
    }
}
