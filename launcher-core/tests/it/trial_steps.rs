//! Trial steps of the adaptive method that leave the region where a model is
//! defined.
//!
//! * `first_step_after_a_transition_is_chosen_afresh`: the regression test of
//!   the launcher's "singular mass matrix at t = t_end" (a rocket held, then
//!   released by a time event). The held phase is at rest, so DOPRI5's steps
//!   grow tenfold per step and the step that contains the release is far
//!   longer than the part of it before the event. The step that followed the
//!   transition used to be the controller's proposal for that untruncated
//!   step, ten times longer again and clamped to the end time: its stages
//!   left the region where the model is defined and the run ended with a
//!   singular mass matrix. After a transition the step size is now chosen
//!   afresh (Hairer's initial step, in the new phase, never below a hundred
//!   times the step-size underflow limit: see the rounding-noise test).
//! * The other tests: a singular mass matrix or a NaN in a *trial* stage is a
//!   rejected step (the step shrinks and is retried); the run ends with that
//!   error only when the solution itself goes there.

use std::sync::{Arc, LazyLock};

use launcher_core::{
    simulate, CoordInfo, Direction, Dopri5, Dopri5Options, Equations, EventInfo, Integrator, Model,
    ModelInfo, OutputGrid, PhaseInfo, Quantity, Rk4, SimError, SimOptions, State, StepOutcome,
    Stepper, StopReason,
};

fn coord(name: &str) -> CoordInfo {
    CoordInfo::new(name)
}

// ---------------------------------------------------------------------------
// A rocket on a mount: the slider `x` is held (frozen) until `t_rel`, then
// pushed with a constant acceleration `acc`; the reaction drives the mount
// `z`, a damped oscillator (`w`, `zeta`), to the deflection `kappa acc / w^2`.
// The mount breaks (its mass matrix row vanishes) beyond `|z| = z_break`,
// far beyond anything the true motion reaches.

static LAUNCH_INFO: LazyLock<Arc<ModelInfo>> = LazyLock::new(|| {
    Arc::new(ModelInfo {
        description: "slider held, then pushed; the reaction rings a stiff mount".into(),
        coordinates: vec![coord("x"), coord("z")],
        events: vec![EventInfo {
            description: "the hold lets go at t_rel".into(),
            ..EventInfo::new("release", Direction::Rising, Some(0), Some(1), false)
        }],
        phases: vec![PhaseInfo::new("held", &[0]), PhaseInfo::new("ramp", &[])],
        ..ModelInfo::new("held_launch")
    })
});

#[derive(Debug, Clone)]
struct HeldLaunch {
    t_rel: f64,
    acc: f64,
    w: f64,
    zeta: f64,
    kappa: f64,
    z_break: f64,
    /// The set of equations in use: the phase's.
    phase: usize,
    /// Evaluations of `A` at a state beyond `z_break`.
    broken_evaluations: usize,
}

impl HeldLaunch {
    fn new() -> Self {
        let w = 2.0 * std::f64::consts::PI * 10.0;
        let acc = 100.0;
        Self {
            t_rel: 0.05,
            acc,
            w,
            zeta: 0.05,
            // Static deflection of the mount under the push: 0.01.
            kappa: 0.01 * w * w / acc,
            z_break: 10.0,
            phase: 0,
            broken_evaluations: 0,
        }
    }

    fn held(&self) -> bool {
        self.phase == 0
    }

    /// Closed form `(x, z)` at `t` after the release (from rest, at 0).
    fn exact(&self, t: f64) -> (f64, f64) {
        let tau = (t - self.t_rel).max(0.0);
        let x = 0.5 * self.acc * tau * tau;
        let zs = self.kappa * self.acc / (self.w * self.w);
        let wd = self.w * (1.0 - self.zeta * self.zeta).sqrt();
        let decay = (-self.zeta * self.w * tau).exp();
        let z =
            zs * (1.0 - decay * ((wd * tau).cos() + self.zeta * self.w / wd * (wd * tau).sin()));
        (x, z)
    }
}

/// The equations of a model made of a `HeldLaunch`.
fn held_launch(model: &Model) -> &HeldLaunch {
    model
        .equations()
        .as_any()
        .downcast_ref()
        .expect("a HeldLaunch")
}

impl Equations for HeldLaunch {
    fn info(&self) -> &Arc<ModelInfo> {
        &LAUNCH_INFO
    }
    fn select(&mut self, set: usize) {
        self.phase = set;
    }
    fn mass_matrix(&mut self, _t: f64, q: &[f64], a: &mut [f64]) {
        let broken = q[1].abs() > self.z_break;
        if broken {
            self.broken_evaluations += 1;
        }
        a.copy_from_slice(&[1.0, 0.0, 0.0, if broken { 0.0 } else { 1.0 }]);
    }
    fn rhs(&mut self, _t: f64, q: &[f64], qd: &[f64], s: &mut [f64]) {
        let push = if self.held() { 0.0 } else { self.acc };
        s[0] = push;
        s[1] = -self.w * self.w * q[1] - 2.0 * self.zeta * self.w * qd[1] + self.kappa * push;
        if self.held() {
            s[0] = 0.0;
        }
    }
    fn potential_gradient(&mut self, _t: f64, q: &[f64], g: &mut [f64]) {
        g.copy_from_slice(&[0.0, self.w * self.w * q[1]]);
    }
    fn potential_energy(&mut self, _t: f64, q: &[f64]) -> f64 {
        0.5 * self.w * self.w * q[1] * q[1]
    }
    fn dissipation(&mut self, _t: f64, _q: &[f64], qd: &[f64]) -> f64 {
        self.zeta * self.w * qd[1] * qd[1]
    }
    fn generalized_forces(&mut self, _t: f64, _q: &[f64], _qd: &[f64], f: &mut [f64]) {
        let push = if self.held() { 0.0 } else { self.acc };
        f.copy_from_slice(&[push, self.kappa * push]);
    }
    fn events(&mut self, t: f64, _q: &[f64], _qd: &[f64], out: &mut [f64]) {
        out[0] = t - self.t_rel;
    }
}

fn dopri(h_init: Option<f64>) -> Integrator {
    Integrator::Dopri5 {
        rtol: 1e-9,
        atol: 1e-12,
        h_init,
        h_max: f64::INFINITY,
    }
}

#[test]
fn first_step_after_a_transition_is_chosen_afresh() {
    // Whatever the end time: the old failure was at t_end for all of these.
    for t_end in [0.3, 0.5, 0.79, 1.0, 2.0] {
        for output in [OutputGrid::EveryStep, OutputGrid::Uniform { dt: 1e-3 }] {
            let launch = HeldLaunch::new();
            let mut m = Model::new(launch.clone());
            let opts = SimOptions::new(dopri(None), t_end).with_output(output);
            let rec = simulate(&mut m, 0.0, &[0.0; 2], &[0.0; 2], &opts)
                .unwrap_or_else(|e| panic!("t_end {t_end}, {output:?}: {e}"));
            assert_eq!(rec.stop, StopReason::EndTime);
            assert_eq!(rec.events.len(), 1);
            assert!((rec.events[0].t - launch.t_rel).abs() < 1e-12);
            assert_eq!(m.phase(), 1);
            // No evaluation, trial or not, went where the mount breaks: the
            // true motion stays within 0.02 of rest.
            assert_eq!(
                held_launch(&m).broken_evaluations,
                0,
                "t_end {t_end}: a trial step left the region of the solution"
            );
            // Every row, the last one included, is on the closed form.
            let (t_last, q_last, _) = rec.last().unwrap();
            assert_eq!(t_last, t_end);
            for (k, &t) in rec.times.iter().enumerate() {
                let (x, z) = launch.exact(t);
                let q = rec.q_row(k);
                assert!(
                    (q[0] - x).abs() < 1e-6 * (1.0 + x) && (q[1] - z).abs() < 1e-7,
                    "t_end {t_end}, t {t}: q {q:?}, exact ({x}, {z})"
                );
            }
            assert!(q_last[1].abs() < 0.03);
        }
    }
}

#[test]
fn restart_after_a_transition_uses_the_new_phase() {
    // Stepping by hand: the step truncated at the release is much longer
    // than the part before the event; the next step is sized for the new
    // phase, not ten times the truncated one.
    let mut m = Model::new(HeldLaunch::new());
    let opts = Dopri5Options::with_tolerances(1e-9, 1e-12);
    let mut st = Dopri5::new(&mut m, 0.0, &State::zeros(2), 1.0, opts).unwrap();
    let (h_event_step, t_event) = loop {
        match st.step().unwrap() {
            StepOutcome::Event { t, .. } => {
                let (a, _) = st.last_step();
                break (st.next_step_size(), t - a);
            }
            StepOutcome::Step => {}
            StepOutcome::StopTime | StepOutcome::Terminated => panic!("no release"),
        }
    };
    assert!(h_event_step > 10.0 * t_event, "{h_event_step} vs {t_event}");
    st.apply_pending_event().unwrap();
    // The first step in the new phase (chosen when it is taken): 1 / w =
    // 0.016 s, a step of that order, not of the whole run.
    let rejected_before = st.stats().rejected_steps;
    assert_eq!(st.step().unwrap(), StepOutcome::Step);
    let (a, b) = st.last_step();
    assert!(b - a < 0.02, "first step in the new phase: {}", b - a);
    // The next steps grow from there without failing.
    for _ in 0..9 {
        assert_eq!(st.step().unwrap(), StepOutcome::Step);
    }
    let early = st.stats().rejected_steps - rejected_before;
    assert!(
        early <= 1,
        "{early} rejections in the first steps after the release"
    );
    let mut steps = 10;
    while st.step().unwrap() != StepOutcome::StopTime {
        steps += 1;
    }
    assert!(steps > 50);
    drop(st);
    assert_eq!(held_launch(&m).broken_evaluations, 0);
}

#[test]
fn restart_from_a_state_of_rounding_noise_does_not_underflow() {
    // The mount rests at 1e-16 (an equilibrium computed to rounding) and
    // the push is large: HINIT's estimate `0.01 |y| / |f|` is then ~1e-20,
    // below the resolution of t. The restart must still make progress.
    let launch = HeldLaunch::new();
    let mut m = Model::new(launch.clone());
    let opts = SimOptions::new(dopri(None), 1.0);
    let rec = simulate(&mut m, 0.0, &[0.0, 1e-16], &[0.0; 2], &opts).unwrap();
    assert_eq!(rec.stop, StopReason::EndTime);
    assert_eq!(rec.events.len(), 1);
    let (t, q, _) = rec.last().unwrap();
    let (x, z) = launch.exact(t);
    assert!(
        (q[0] - x).abs() < 1e-6 * x && (q[1] - z).abs() < 1e-7,
        "{q:?}"
    );
}

// ---------------------------------------------------------------------------
// An oscillator `z'' = -w^2 z` defined only for `|z| < z_lim`: beyond, its
// mass matrix vanishes (`Breakdown::Singular`) or its right-hand side is NaN
// (`Breakdown::NaN`).

#[derive(Debug, Clone, Copy, PartialEq)]
enum Breakdown {
    Singular,
    NaN,
}

static FRAGILE_INFO: LazyLock<Arc<ModelInfo>> = LazyLock::new(|| {
    Arc::new(ModelInfo {
        description: "an oscillator defined only near rest".into(),
        coordinates: vec![coord("z")],
        ..ModelInfo::new("fragile_oscillator")
    })
});

#[derive(Debug, Clone)]
struct Fragile {
    w: f64,
    z_lim: f64,
    breakdown: Breakdown,
}

impl Fragile {
    fn new(breakdown: Breakdown) -> Self {
        Self {
            w: 2.0 * std::f64::consts::PI,
            z_lim: 1.0,
            breakdown,
        }
    }
    fn outside(&self, q: &[f64]) -> bool {
        q[0].abs() >= self.z_lim
    }
}

impl Equations for Fragile {
    fn info(&self) -> &Arc<ModelInfo> {
        &FRAGILE_INFO
    }
    fn mass_matrix(&mut self, _t: f64, q: &[f64], a: &mut [f64]) {
        a[0] = if self.breakdown == Breakdown::Singular && self.outside(q) {
            0.0
        } else {
            1.0
        };
    }
    fn rhs(&mut self, _t: f64, q: &[f64], _qd: &[f64], s: &mut [f64]) {
        s[0] = if self.breakdown == Breakdown::NaN && self.outside(q) {
            f64::NAN
        } else {
            -self.w * self.w * q[0]
        };
    }
    fn potential_gradient(&mut self, _t: f64, q: &[f64], g: &mut [f64]) {
        g[0] = self.w * self.w * q[0];
    }
    fn potential_energy(&mut self, _t: f64, q: &[f64]) -> f64 {
        0.5 * self.w * self.w * q[0] * q[0]
    }
    fn dissipation(&mut self, _t: f64, _q: &[f64], _qd: &[f64]) -> f64 {
        0.0
    }
    fn generalized_forces(&mut self, _t: f64, _q: &[f64], _qd: &[f64], f: &mut [f64]) {
        f[0] = 0.0;
    }
}

#[test]
fn failed_trial_stages_are_rejected_steps() {
    // Amplitude 0.1, the model is defined up to 1; a first step of a whole
    // period (h w = 2 pi) throws the stages far beyond.
    for breakdown in [Breakdown::Singular, Breakdown::NaN] {
        for h_init in [0.5, 1.0, 3.0] {
            let fragile = Fragile::new(breakdown);
            let mut m = Model::new(fragile.clone());
            let t_end = 3.0;
            let opts = SimOptions::new(dopri(Some(h_init)), t_end);
            let rec = simulate(&mut m, 0.0, &[0.1], &[0.0], &opts)
                .unwrap_or_else(|e| panic!("{breakdown:?}, h_init {h_init}: {e}"));
            assert_eq!(rec.stop, StopReason::EndTime);
            assert!(rec.stats.rejected_steps > 0);
            for (k, &t) in rec.times.iter().enumerate() {
                let z = 0.1 * (fragile.w * t).cos();
                assert!(
                    (rec.q_row(k)[0] - z).abs() < 1e-7,
                    "{breakdown:?}, h_init {h_init}, t {t}: {} vs {z}",
                    rec.q_row(k)[0]
                );
            }
            assert_eq!(*rec.times.last().unwrap(), t_end);
        }
    }
}

#[test]
fn failed_stages_shrink_the_step_by_four() {
    let mut m = Model::new(Fragile::new(Breakdown::Singular));
    let opts = Dopri5Options {
        h_init: Some(1.0),
        ..Dopri5Options::with_tolerances(1e-9, 1e-12)
    };
    let y0 = State::new(&[0.1], &[0.0]);
    let mut st = Dopri5::new(&mut m, 0.0, &y0, 3.0, opts).unwrap();
    assert_eq!(st.step().unwrap(), StepOutcome::Step);
    let s = st.stats();
    assert!(s.rejected_steps >= 1);
    // The accepted step is at most the first trial divided by 4 for each
    // rejection (by stage failure or by the error estimate, which shrinks
    // by at most 5).
    let (a, b) = st.last_step();
    assert!(b - a <= 1.0 / 4.0 + 1e-15, "accepted step {}", b - a);
    // Each attempt costs at most six evaluations: one for the initial
    // derivative, then six per attempt at most (a failed one stops early).
    assert!(s.rhs_evaluations <= 1 + 6 * (s.steps + s.rejected_steps));
}

#[test]
fn the_error_ends_the_run_when_the_solution_itself_gets_there() {
    // Amplitude 1.5 on a model defined up to 1: z = 1.5 sin(w t) reaches 1
    // at t = asin(2/3) / w. The steps shrink onto that time until they
    // underflow, and the run ends with the evaluation's error (what failed,
    // when, where), not with a bare step-size underflow.
    for breakdown in [Breakdown::Singular, Breakdown::NaN] {
        let fragile = Fragile::new(breakdown);
        let t_edge = (1.0f64 / 1.5).asin() / fragile.w;
        let opts = SimOptions::new(dopri(None), 3.0);
        let v0 = 1.5 * fragile.w;
        let err = simulate(&mut Model::new(fragile), 0.0, &[0.0], &[v0], &opts).unwrap_err();
        match (breakdown, &err) {
            (Breakdown::Singular, SimError::SingularMassMatrix { t, q, .. })
            | (
                Breakdown::NaN,
                SimError::NonFinite {
                    t,
                    q,
                    quantity: Quantity::RightHandSide,
                    ..
                },
            ) => {
                assert!((t - t_edge).abs() < 1e-6, "{breakdown:?}: t = {t}");
                assert!((q[0].abs() - 1.0).abs() < 1e-6, "{breakdown:?}: q = {q:?}");
            }
            _ => panic!("{breakdown:?}: unexpected {err:?}"),
        }
    }
}

#[test]
fn rk4_has_no_step_to_shrink_and_reports_at_once() {
    // The fixed-step method cannot retry smaller: a step that leaves the
    // region ends the run with the evaluation's error, at the stage's time.
    let fragile = Fragile::new(Breakdown::Singular);
    let mut m = Model::new(fragile.clone());
    let y0 = State::new(&[0.1], &[0.0]);
    let mut st = Rk4::new(&mut m, 0.0, &y0, 3.0, 1.0).unwrap();
    let err = st.step().unwrap_err();
    match err {
        SimError::SingularMassMatrix { t, q, .. } => {
            assert!(t > 0.0 && t <= 1.0, "t = {t}");
            assert!(q[0].abs() >= 1.0, "q = {q:?}");
        }
        other => panic!("expected SingularMassMatrix, got {other:?}"),
    }
    // With a sensible step it runs and is accurate.
    let rec = simulate(
        &mut m,
        0.0,
        &[0.1],
        &[0.0],
        &SimOptions::new(Integrator::Rk4 { h: 1e-3 }, 3.0),
    )
    .unwrap();
    let (t, q, _) = rec.last().unwrap();
    assert!((q[0] - 0.1 * (fragile.w * t).cos()).abs() < 1e-9);
}
