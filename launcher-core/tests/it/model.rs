//! The `Model`: it forwards every evaluation to its equations (the
//! provided ones included), adding only its contract for the frozen
//! coordinates; parameters reach the equations through it, checked against
//! their declared bounds; and the provided defaults of `Equations` agree
//! with the exact functions of a model that writes them out.

use std::sync::{Arc, LazyLock};

use crate::support::{coord, equations, CartPendulum, SpringPendulum};
use launcher_core::{
    Bounds, CoordInfo, Direction, Equations, EvalError, EventInfo, Model, ModelInfo, OutputInfo,
    ParamError, ParamInfo, PhaseInfo, SolveMethod, Workspace,
};

/// Wraps equations and forwards only what the trait requires (and the
/// choice of the set of equations, which the phase machine makes), so that
/// every provided function runs its default.
#[derive(Clone)]
struct Required<E>(E);

impl<E: Equations + Clone + 'static> Equations for Required<E> {
    fn info(&self) -> &Arc<ModelInfo> {
        self.0.info()
    }
    fn select(&mut self, set: usize) {
        self.0.select(set)
    }
    fn mass_matrix(&mut self, t: f64, q: &[f64], a: &mut [f64]) {
        self.0.mass_matrix(t, q, a)
    }
    fn rhs(&mut self, t: f64, q: &[f64], qd: &[f64], s: &mut [f64]) {
        self.0.rhs(t, q, qd, s)
    }
    fn potential_gradient(&mut self, t: f64, q: &[f64], g: &mut [f64]) {
        self.0.potential_gradient(t, q, g)
    }
    fn potential_energy(&mut self, t: f64, q: &[f64]) -> f64 {
        self.0.potential_energy(t, q)
    }
    fn dissipation(&mut self, t: f64, q: &[f64], qd: &[f64]) -> f64 {
        self.0.dissipation(t, q, qd)
    }
    fn generalized_forces(&mut self, t: f64, q: &[f64], qd: &[f64], f: &mut [f64]) {
        self.0.generalized_forces(t, q, qd, f)
    }
}

static PROBE_INFO: LazyLock<Arc<ModelInfo>> = LazyLock::new(|| {
    Arc::new(ModelInfo {
        description: "every function overridden with values no default gives".into(),
        source: "probe.toml".into(),
        params: vec![ParamInfo {
            bounds: Bounds {
                positive: true,
                ..Bounds::NONE
            },
            line: 7,
            ..ParamInfo::new("p", 7.0)
        }],
        // The start state is the description's: guesses and start rates.
        coordinates: vec![
            CoordInfo {
                guess: 91.0,
                start_rate: 93.0,
                ..coord("x")
            },
            CoordInfo {
                guess: 92.0,
                start_rate: 94.0,
                ..coord("y")
            },
        ],
        outputs: vec![OutputInfo::new("o")],
        events: vec![EventInfo::new("e", Direction::Rising, None, None, false)],
        phases: vec![PhaseInfo::new("a", &[]), PhaseInfo::new("b", &[1])],
        ..ModelInfo::new("probe")
    })
});

/// Equations whose every function returns something the defaults would
/// not.
#[derive(Clone)]
struct Probe {
    p: [f64; 1],
    /// The sets of equations selected, in order.
    selected: Vec<usize>,
    /// Whether it became a copy of another probe in place.
    assigned: bool,
}

impl Probe {
    fn new() -> Self {
        Self {
            p: [7.0],
            selected: Vec::new(),
            assigned: false,
        }
    }
}

impl Equations for Probe {
    fn info(&self) -> &Arc<ModelInfo> {
        &PROBE_INFO
    }
    fn params(&self) -> &[f64] {
        &self.p
    }
    fn set_param(&mut self, index: usize, value: f64) {
        self.p[index] = value;
    }
    fn select(&mut self, set: usize) {
        self.selected.push(set);
    }
    fn assign_from(&mut self, source: &dyn Equations) -> bool {
        let Some(source) = source.as_any().downcast_ref::<Probe>() else {
            return false;
        };
        self.p = source.p;
        self.selected.clone_from(&source.selected);
        self.assigned = true;
        true
    }
    fn mass_matrix(&mut self, _t: f64, q: &[f64], a: &mut [f64]) {
        a.copy_from_slice(&[2.0 + q[0] * q[0], 0.5, 0.5, 3.0]);
    }
    fn rhs(&mut self, t: f64, q: &[f64], qd: &[f64], s: &mut [f64]) {
        s.copy_from_slice(&[-self.p[0] * q[0] + t, -q[1] * qd[0]]);
    }
    fn mass_matrix_rhs(&mut self, _t: f64, _q: &[f64], _qd: &[f64], a: &mut [f64], s: &mut [f64]) {
        a.copy_from_slice(&[11.0, 12.0, 12.0, 13.0]);
        s.copy_from_slice(&[14.0, 15.0]);
    }
    fn accelerations(
        &mut self,
        _t: f64,
        _q: &[f64],
        _qd: &[f64],
        qdd: &mut [f64],
        _work: &mut Workspace,
    ) -> Result<SolveMethod, EvalError> {
        qdd.copy_from_slice(&[111.0, 112.0]);
        Ok(SolveMethod::Lu)
    }
    fn potential_gradient(&mut self, _t: f64, q: &[f64], g: &mut [f64]) {
        g.copy_from_slice(&[self.p[0] * q[0], 0.0]);
    }
    fn potential_hessian(&mut self, _t: f64, _q: &[f64], h: &mut [f64]) {
        h.copy_from_slice(&[21.0, 22.0, 22.0, 23.0]);
    }
    fn rhs_jacobian_q(&mut self, _t: f64, _q: &[f64], _qd: &[f64], j: &mut [f64]) {
        j.copy_from_slice(&[31.0, 32.0, 33.0, 34.0]);
    }
    fn rhs_jacobian_qd(&mut self, _t: f64, _q: &[f64], _qd: &[f64], j: &mut [f64]) {
        j.copy_from_slice(&[41.0, 42.0, 43.0, 44.0]);
    }
    fn kinetic_energy(&mut self, _t: f64, _q: &[f64], _qd: &[f64]) -> f64 {
        51.0
    }
    fn potential_energy(&mut self, _t: f64, q: &[f64]) -> f64 {
        0.5 * self.p[0] * q[0] * q[0]
    }
    fn dissipation(&mut self, _t: f64, _q: &[f64], _qd: &[f64]) -> f64 {
        61.0
    }
    fn generalized_forces(&mut self, _t: f64, _q: &[f64], _qd: &[f64], f: &mut [f64]) {
        f.copy_from_slice(&[71.0, 72.0]);
    }
    fn outputs(&mut self, _t: f64, _q: &[f64], _qd: &[f64], out: &mut [f64]) {
        out[0] = 81.0;
    }
    fn events(&mut self, _t: f64, _q: &[f64], _qd: &[f64], out: &mut [f64]) {
        out.fill(101.0);
    }
}

/// The state every evaluation is made at.
const T: f64 = 0.3;
const Q: [f64; 2] = [0.4, -0.2];
const QD: [f64; 2] = [0.1, 0.7];

/// Positions in the lists of `everything` (after the phase, the
/// parameter, the accelerations and their method, `A` and `S` twice and
/// the gradient): the Hessian and the two Jacobians, 4 entries each, row
/// by row.
const HESSIAN: usize = 5 + 2 * 6 + 2;
const JACOBIAN_Q: usize = HESSIAN + 4;
const JACOBIAN_QD: usize = JACOBIAN_Q + 4;

/// The evaluations that `Model` and `Equations` have alike (same names,
/// same arguments), of `$m` (`&mut Model` or `&mut dyn Equations`) at one
/// state, in one list (appended to `$v`).
macro_rules! evaluations {
    ($v:expr, $m:expr) => {{
        let (v, m) = ($v, $m);
        let (mut a, mut s) = ([0.0; 4], [0.0; 2]);
        m.mass_matrix(T, &Q, &mut a);
        m.rhs(T, &Q, &QD, &mut s);
        v.extend(a.iter().chain(&s));
        m.mass_matrix_rhs(T, &Q, &QD, &mut a, &mut s);
        v.extend(a.iter().chain(&s));
        let mut g = [0.0; 2];
        m.potential_gradient(T, &Q, &mut g);
        v.extend(g);
        let mut h = [0.0; 4];
        m.potential_hessian(T, &Q, &mut h);
        v.extend(h);
        m.rhs_jacobian_q(T, &Q, &QD, &mut h);
        v.extend(h);
        m.rhs_jacobian_qd(T, &Q, &QD, &mut h);
        v.extend(h);
        v.push(m.kinetic_energy(T, &Q, &QD));
        v.push(m.potential_energy(T, &Q));
        v.push(m.dissipation(T, &Q, &QD));
        m.generalized_forces(T, &Q, &QD, &mut g);
        v.extend(g);
        let mut out = [0.0];
        m.outputs(T, &Q, &QD, &mut out);
        v.extend(out);
        let mut ev = [0.0];
        m.events(T, &Q, &QD, &mut ev);
        v.extend(ev);
    }};
}

fn method_code(m: SolveMethod) -> f64 {
    match m {
        SolveMethod::Cholesky => 1.0,
        SolveMethod::Lu => 2.0,
    }
}

/// Everything a model's functions return at one state, through the
/// model, in one list: its phase, its parameter, the accelerations and the
/// method that solved for them, every evaluation, its start state.
fn everything(m: &mut Model) -> Vec<f64> {
    let mut v = vec![m.phase() as f64, m.param("p").unwrap_or(-1.0)];
    let mut qdd = [0.0; 2];
    let method = m.accelerations(T, &Q, &QD, &mut qdd).unwrap();
    v.extend(qdd);
    v.push(method_code(method));
    evaluations!(&mut v, &mut *m);
    let (q0, qd0) = m.initial_state();
    v.extend(q0.iter().chain(&qd0));
    v
}

/// [`everything`] as the equations give it themselves (the phase and the
/// start state are the model's).
fn everything_raw(m: &mut Model) -> Vec<f64> {
    let p = m.equations().params().first().copied();
    let mut v = vec![m.phase() as f64, p.unwrap_or(-1.0)];
    let mut qdd = [0.0; 2];
    let mut work = Workspace::new(2);
    let method = (m.equations_mut())
        .accelerations(T, &Q, &QD, &mut qdd, &mut work)
        .unwrap();
    v.extend(qdd);
    v.push(method_code(method));
    evaluations!(&mut v, m.equations_mut());
    let (q0, qd0) = m.initial_state();
    v.extend(q0.iter().chain(&qd0));
    v
}

#[test]
fn the_model_forwards_every_function() {
    let mut model = Model::new(Probe::new());
    let direct = everything_raw(&mut model);
    let through = everything(&mut model);
    assert_eq!(through, direct);
    assert_eq!(&through[HESSIAN..HESSIAN + 4], [21.0, 22.0, 22.0, 23.0]);
    // The probe overrides every provided function, so the test can fail:
    // the defaults give something else in each of those places (the
    // parameter, the accelerations and their method, `mass_matrix_rhs`,
    // the Hessian, both Jacobians, T, the output and the event).
    let defaults = everything(&mut Model::new(Required(Probe::new())));
    let differ = through
        .iter()
        .zip(&defaults)
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(differ, 25, "{through:?}\n{defaults:?}");
    // The start state comes from the description.
    assert_eq!(model.initial_state(), (vec![91.0, 92.0], vec![93.0, 94.0]));

    // In phase `b` (y frozen) the model adds its contract to what the
    // equations give, and only that: identity row and column of y in the
    // Hessian, zero rows and columns in the Jacobians.
    model.set_phase(1);
    assert_eq!(model.frozen(), [1]);
    let mut expected = everything_raw(&mut model);
    assert_eq!(expected[0], 1.0);
    expected[HESSIAN + 1..HESSIAN + 4].copy_from_slice(&[0.0, 0.0, 1.0]);
    for j in [JACOBIAN_Q, JACOBIAN_QD] {
        expected[j + 1..j + 4].copy_from_slice(&[0.0; 3]);
    }
    assert_eq!(everything(&mut model), expected);

    // Through the model, the parameter and the phase reach the equations.
    model.set_param("p", 3.0).unwrap();
    model.set_phase(0);
    assert_eq!(model.param("p"), Some(3.0));
    let probe = equations::<Probe>(&model);
    assert_eq!(probe.p, [3.0]);
    // The phase's own set of equations: the first phase when made, then
    // each phase set.
    assert_eq!(probe.selected, [0, 1, 0]);
    // A copy made in place reuses the equations (`assign_from`).
    let mut copy = Model::new(Probe::new());
    copy.clone_from(&model);
    let copied = equations::<Probe>(&copy);
    assert!(copied.assigned && copied.p == [3.0]);
    assert_eq!(copy.param("p"), Some(3.0));
}

#[test]
fn the_model_checks_parameters_against_the_description() {
    let mut model = Model::new(Probe::new());
    // A name the description does not list: the model's error, naming
    // what it does list.
    match model.set_param("q", 1.0) {
        Err(ParamError::Unknown { name, known, .. }) => assert_eq!((&*name, &*known), ("q", "p")),
        other => panic!("{other:?}"),
    }
    // `p` is declared positive: a value out of its bounds is refused,
    // with where it is declared, and changes nothing.
    for bad in [-1.0, 0.0, f64::NAN, f64::INFINITY] {
        match model.set_param("p", bad) {
            Err(ParamError::OutOfBounds {
                name, spec, line, ..
            }) => assert_eq!((&*name, &*spec, line), ("p", "probe.toml", 7)),
            other => panic!("{bad}: {other:?}"),
        }
    }
    assert_eq!(model.param("p"), Some(7.0));
    // Several at once: one refused, none set.
    assert!(model.set_params([("p", 5.0), ("q", 1.0)]).is_err());
    assert_eq!(model.param("p"), Some(7.0));
    model.set_params([("p", 5.0)]).unwrap();
    assert_eq!(equations::<Probe>(&model).p, [5.0]);
    model.reset_params();
    assert_eq!(model.param("p"), Some(7.0));
}

#[test]
fn parameters_and_phases_default_to_none_and_one() {
    let mut m = Model::new(Required(Probe::new()));
    // The default: no parameter values, whatever the description lists.
    assert!(m.equations().params().is_empty());
    assert_eq!(m.param("p"), None);
    // Names are the model's to check: the error names what the
    // description lists.
    let e = m.set_param("q", 1.0).unwrap_err();
    match e {
        ParamError::Unknown { name, known, .. } => assert_eq!((&*name, &*known), ("q", "p")),
        other => panic!("{other:?}"),
    }
    // A description made with `ModelInfo::new` has one phase, `main`.
    let cp = Model::new(Required(CartPendulum::new()));
    assert_eq!(cp.phase(), 0);
    assert_eq!(cp.info().phases.len(), 1);
    assert_eq!(cp.info().phases[0].name, "main");
    assert!(cp.frozen().is_empty());
    let (q0, qd0) = cp.initial_state();
    assert_eq!((q0, qd0), (vec![0.0; 2], vec![0.0; 2]));
}

/// Largest relative difference between two `n * n` matrices, scaled by the
/// larger entry of `exact`.
fn rel_diff(a: &[f64], exact: &[f64]) -> f64 {
    let scale = exact.iter().fold(1e-300f64, |m, v| m.max(v.abs()));
    let mut worst = 0.0f64;
    for (x, e) in a.iter().zip(exact) {
        worst = worst.max((x - e).abs() / scale);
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
        let mut exact = SpringPendulum::model(2.0, 50.0, 1.0, 9.81, 3.0);
        exact.set_phase(phase);
        let mut dflt = Model::new(Required(SpringPendulum::new(2.0, 50.0, 1.0, 9.81, 3.0)));
        dflt.set_phase(phase);
        for _ in 0..50 {
            let q = [1.0 + 0.3 * next(), 1.2 * next()];
            let qd = [next(), next()];
            let t = next();
            // mass_matrix_rhs: the same two calls, bit for bit.
            let (mut a1, mut s1, mut a2, mut s2) = ([0.0; 4], [0.0; 2], [0.0; 4], [0.0; 2]);
            exact.mass_matrix_rhs(t, &q, &qd, &mut a1, &mut s1);
            dflt.mass_matrix_rhs(t, &q, &qd, &mut a2, &mut s2);
            assert_eq!((a1, s1), (a2, s2));
            // The accelerations: the same solve on the same A and S.
            let (mut qdd1, mut qdd2) = ([0.0; 2], [0.0; 2]);
            let m1 = exact.accelerations(t, &q, &qd, &mut qdd1).unwrap();
            let m2 = dflt.accelerations(t, &q, &qd, &mut qdd2).unwrap();
            assert_eq!((m1, qdd1), (m2, qdd2));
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
            let (mut je, mut jd) = ([0.0; 4], [0.0; 4]);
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
                assert_eq!((jd[2], jd[1], jd[3]), (0.0, 0.0, 1.0));
                dflt.rhs_jacobian_q(t, &q, &qd, &mut jd);
                assert_eq!((jd[2], jd[1], jd[3]), (0.0, 0.0, 0.0));
            }
        }
    }
}
