//! The phase machine inside `Model` for a model whose phases form groups:
//! one set of equations that reads the phases' switches, which the model
//! writes; events watched and fired group by group; the frozen coordinates
//! of every group's current phase; the model's phase the group furthest
//! behind, so that a run ends a given time after the last group reaches
//! its last phase, in whatever order the groups go.

use std::sync::{Arc, LazyLock};

use crate::support::{coord, equations};
use launcher_core::{
    simulate, Direction, End, Equations, EventInfo, Integrator, Model, ModelInfo, OutputGrid,
    ParamError, ParamInfo, PhaseInfo, SimOptions, StopReason,
};

// ---------------------------------------------------------------------------
// Two sliders, `a` (x1) and `b` (x2), each held until its release time,
// then pushed with the acceleration `acc`. Each is a group of two phases:
// held (its slider frozen), then free. The equations are one set written
// with the switches (1 while the phase is current, 0 otherwise):
// x_i'' = acc * s_free_i, which is 0 while slider i is held.

/// Indices of the phases, in the description's order.
const A_HELD: usize = 0;
const A_FREE: usize = 1;
const B_HELD: usize = 2;
const B_FREE: usize = 3;

static PAIR_INFO: LazyLock<Arc<ModelInfo>> = LazyLock::new(|| {
    let switch = |name: &str, phase: usize| ParamInfo {
        switch_of: Some(phase),
        ..ParamInfo::new(
            name,
            if phase == A_HELD || phase == B_HELD {
                1.0
            } else {
                0.0
            },
        )
    };
    let phase = |name: &str, frozen: &[usize], group: usize, switch: usize| PhaseInfo {
        group,
        switch: Some(switch),
        ..PhaseInfo::new(name, frozen)
    };
    Arc::new(ModelInfo {
        description: "two sliders released one after the other".into(),
        params: vec![
            ParamInfo::new("acc", 2.0),
            ParamInfo::new("t_a", 0.1),
            ParamInfo::new("t_b", 0.3),
            switch("s_a_held", A_HELD),
            switch("s_a_free", A_FREE),
            switch("s_b_held", B_HELD),
            switch("s_b_free", B_FREE),
        ],
        coordinates: vec![coord("x1"), coord("x2")],
        events: vec![
            EventInfo::new(
                "release_a",
                Direction::Rising,
                Some(A_HELD),
                Some(A_FREE),
                false,
            ),
            EventInfo::new(
                "release_b",
                Direction::Rising,
                Some(B_HELD),
                Some(B_FREE),
                false,
            ),
            // Watched only while `a` is free; leads nowhere.
            EventInfo::new("a_far", Direction::Rising, Some(A_FREE), None, false),
        ],
        phases: vec![
            phase("a_held", &[0], 0, 3),
            phase("a_free", &[], 0, 4),
            phase("b_held", &[1], 1, 5),
            phase("b_free", &[], 1, 6),
        ],
        ..ModelInfo::new("pair")
    })
});

#[derive(Debug, Clone)]
struct Pair {
    /// `acc`, `t_a`, `t_b`, then the four switches.
    p: Vec<f64>,
    /// The sets of equations selected, in order.
    selected: Vec<usize>,
}

impl Pair {
    fn new(t_a: f64, t_b: f64) -> Self {
        let mut p: Vec<f64> = PAIR_INFO.params.iter().map(|p| p.default).collect();
        p[1] = t_a;
        p[2] = t_b;
        Self {
            p,
            selected: Vec::new(),
        }
    }
    fn acc(&self) -> f64 {
        self.p[0]
    }
    /// The switches of the free phases: whether each slider is free.
    fn free(&self) -> [f64; 2] {
        [self.p[4], self.p[6]]
    }
}

impl Equations for Pair {
    fn info(&self) -> &Arc<ModelInfo> {
        &PAIR_INFO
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
    fn mass_matrix(&mut self, _t: f64, _q: &[f64], a: &mut [f64]) {
        // The identity: also the identity row of a held slider.
        a.copy_from_slice(&[1.0, 0.0, 0.0, 1.0]);
    }
    fn rhs(&mut self, _t: f64, _q: &[f64], _qd: &[f64], s: &mut [f64]) {
        let [fa, fb] = self.free();
        s.copy_from_slice(&[self.acc() * fa, self.acc() * fb]);
    }
    fn potential_gradient(&mut self, _t: f64, _q: &[f64], g: &mut [f64]) {
        g.fill(0.0);
    }
    fn potential_energy(&mut self, _t: f64, _q: &[f64]) -> f64 {
        0.0
    }
    fn dissipation(&mut self, _t: f64, _q: &[f64], _qd: &[f64]) -> f64 {
        0.0
    }
    fn generalized_forces(&mut self, _t: f64, _q: &[f64], _qd: &[f64], f: &mut [f64]) {
        let [fa, fb] = self.free();
        f.copy_from_slice(&[self.acc() * fa, self.acc() * fb]);
    }
    fn events(&mut self, t: f64, q: &[f64], _qd: &[f64], out: &mut [f64]) {
        out[0] = t - self.p[1];
        out[1] = t - self.p[2];
        out[2] = q[0] - 1.0;
    }
}

/// The switches as the equations hold them.
fn switches(model: &Model) -> Vec<f64> {
    model.params()[3..].to_vec()
}

#[test]
fn the_machine_moves_one_group_at_a_time() {
    let mut model = Model::new(Pair::new(0.1, 0.3));
    assert!(model.info().has_groups());
    assert_eq!(model.info().group_count(), 2);
    // Every group in its first phase; both sliders held.
    assert_eq!(model.phases().current(), [A_HELD, B_HELD]);
    assert_eq!(model.frozen(), [0, 1]);
    assert_eq!(switches(&model), [1.0, 0.0, 1.0, 0.0]);
    // Of two groups equally far behind, the last one's phase.
    assert_eq!(model.phase(), B_HELD);
    assert!(model.watches(0) && model.watches(1) && !model.watches(2));

    // `release_a` moves group `a` alone.
    assert_eq!(model.fire(0), Some(A_FREE));
    assert_eq!(model.phases().current(), [A_FREE, B_HELD]);
    assert_eq!(model.frozen(), [1]);
    assert_eq!(switches(&model), [0.0, 1.0, 1.0, 0.0]);
    assert_eq!(model.phase(), B_HELD, "group `b` is furthest behind");
    assert!(!model.watches(0) && model.watches(1) && model.watches(2));
    // Not watched any more: nothing happens.
    assert_eq!(model.fire(0), None);
    // Watched, but leads nowhere.
    assert_eq!(model.fire(2), None);
    assert_eq!(model.phases().current(), [A_FREE, B_HELD]);

    assert_eq!(model.fire(1), Some(B_FREE));
    assert_eq!(model.phases().current(), [A_FREE, B_FREE]);
    assert!(model.frozen().is_empty());
    assert_eq!(switches(&model), [0.0, 1.0, 0.0, 1.0]);
    assert_eq!(model.phase(), B_FREE);
    assert_eq!(model.info().final_phase(), Some(B_FREE));

    // `set_phase` puts every group back at its start, then the phase's
    // group in the phase.
    model.set_phase(B_FREE);
    assert_eq!(model.phases().current(), [A_HELD, B_FREE]);
    assert_eq!(model.frozen(), [0]);
    assert_eq!(switches(&model), [1.0, 0.0, 0.0, 1.0]);
    assert_eq!(model.phase(), A_HELD, "group `a` is furthest behind");
    model.set_phase(0);
    assert_eq!(model.phases().current(), [A_HELD, B_HELD]);
    assert_eq!(switches(&model), [1.0, 0.0, 1.0, 0.0]);

    // The one set of equations, whatever the phases.
    let selected = &equations::<Pair>(&model).selected;
    assert!(!selected.is_empty() && selected.iter().all(|&s| s == 0));
}

#[test]
fn the_switches_are_the_machines_alone() {
    let mut model = Model::new(Pair::new(0.1, 0.3));
    match model.set_param("s_a_free", 1.0) {
        Err(ParamError::Switch { name, phase }) => {
            assert_eq!((&*name, &*phase), ("s_a_free", "a_free"))
        }
        other => panic!("{other:?}"),
    }
    assert!(model.set_params([("acc", 3.0), ("s_b_free", 1.0)]).is_err());
    assert_eq!(model.param("acc"), Some(2.0), "nothing set");
    model.fire(0);
    model.set_param("acc", 3.0).unwrap();
    assert_eq!(switches(&model), [0.0, 1.0, 1.0, 0.0]);
    // Back at the defaults, the switches at the current phases (not at
    // their declared defaults).
    model.reset_params();
    assert_eq!(model.param("acc"), Some(2.0));
    assert_eq!(model.param("t_b"), Some(0.3));
    assert_eq!(switches(&model), [0.0, 1.0, 1.0, 0.0]);
}

#[test]
fn a_run_ends_after_the_last_group_reaches_its_last_phase() {
    // Released at 0.1 and 0.3 (in either order), run on for 0.2 s after
    // the second release: the end is 0.5, the first slider has moved for
    // 0.4 s (acc t^2 / 2 = 0.16), the second for 0.2 s (0.04).
    let (acc, after) = (2.0, 0.2);
    for (t_a, t_b) in [(0.1, 0.3), (0.3, 0.1)] {
        for integrator in [
            Integrator::Rk4 { h: 1e-3 },
            Integrator::dopri5(1e-10, 1e-12),
        ] {
            let mut model = Model::new(Pair::new(t_a, t_b));
            let opts = SimOptions::new(integrator, 0.0)
                .with_end(End::AfterPhase {
                    phase: B_FREE,
                    after,
                    max_wait: 10.0,
                })
                .with_output(OutputGrid::Uniform { dt: 0.01 });
            // Rates given to the held sliders are zeroed at the start.
            let rec = simulate(&mut model, 0.0, &[0.0; 2], &[1.0, 1.0], &opts).unwrap();
            assert_eq!(rec.qd_row(0), [0.0, 0.0]);
            assert_eq!(rec.stop, StopReason::EndTime);
            let names: Vec<&str> = rec.events.iter().map(|e| e.name.as_str()).collect();
            let order = if t_a < t_b {
                ["release_a", "release_b"]
            } else {
                ["release_b", "release_a"]
            };
            assert_eq!(names, order, "{integrator:?}");
            let (t_first, t_last) = (t_a.min(t_b), t_a.max(t_b));
            assert!((rec.events[0].t - t_first).abs() < 1e-12);
            assert!((rec.events[1].t - t_last).abs() < 1e-12);
            // The model's phase enters `b_free` only with the last release.
            assert_eq!(rec.events[1].phase_after, B_FREE);
            assert_ne!(rec.events[0].phase_after, B_FREE);
            let (t, q, qd) = rec.last().unwrap();
            assert_eq!(t, rec.events[1].t + after);
            let moved = |t_rel: f64| 0.5 * acc * (t - t_rel).powi(2);
            assert!((q[0] - moved(t_a)).abs() < 1e-9, "{integrator:?}: {q:?}");
            assert!((q[1] - moved(t_b)).abs() < 1e-9, "{integrator:?}: {q:?}");
            assert!((qd[0] - acc * (t - t_a)).abs() < 1e-9);
            // Each slider held still until its own release.
            for r in 0..rec.len() {
                let (t, q) = (rec.times[r], rec.q_row(r));
                if t < t_a {
                    assert_eq!(q[0], 0.0, "x1 at {t}");
                }
                if t < t_b {
                    assert_eq!(q[1], 0.0, "x2 at {t}");
                }
            }
            assert_eq!(model.phases().current(), [A_FREE, B_FREE]);
        }
    }
}
