//! The launch scenario against one plain `simulate` run over the same span,
//! and the co-simulation stretches against the scenario.

use launcher::core::{simulate, Integrator, OutputGrid, SimOptions};
use launcher::models::launcher as lm;
use launcher_embed::{builtin, AdvanceOptions, AdvanceStop, Error, LaunchOptions};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

#[test]
fn the_launch_is_one_run_from_rest_through_both_events() {
    let mut m = builtin("launcher").unwrap();
    let run = m.launch(&LaunchOptions::default()).unwrap();
    let names: Vec<&str> = run.events.iter().map(|e| e.name).collect();
    assert_eq!(names, ["release", "exit"]);
    let exit = run.transition_event().unwrap();
    assert_eq!(exit.name, "exit");
    assert!((run.t_end - (exit.t + 1.0)).abs() < 1e-12);
    assert_eq!(m.phase(), 2, "left in the phase the run ended in");
    assert!(run.warnings.is_empty(), "{:?}", run.warnings);

    // The same span in one `simulate` call on the typed model.
    let mut typed = lm::Model::new();
    let opts = SimOptions::new(
        Integrator::Dopri5 {
            rtol: 1e-9,
            atol: 1e-12,
            h_init: None,
            h_max: f64::INFINITY,
        },
        run.t_end,
    )
    .with_output(OutputGrid::Uniform { dt: 1e-3 });
    let rest: [f64; 5] = run.rest.as_slice().try_into().unwrap();
    let rec = simulate(&mut typed, 0.0, rest, [0.0; 5], &opts).unwrap();
    assert_eq!(rec.events.len(), 2);
    for (a, b) in run.events.iter().zip(&rec.events) {
        assert_eq!(a.name, b.name);
        assert!((a.t - b.t).abs() < 1e-10, "{} {} {}", a.name, a.t, b.t);
    }
    // Peaks from rest of z_C and u, and the tip deflection output.
    let peaks = run.peaks();
    let summary = rec.summary(Some(&rest));
    for i in [0, 2, 4] {
        let (p, _) = summary.coordinates[i].unwrap().peak_abs();
        assert!(
            rel(peaks.coordinates_from_rest[i].peak_abs, p) < 1e-7,
            "coordinate {i}"
        );
    }
    // The README's figures of the default launch.
    assert!((exit.t - 0.115418).abs() < 1e-6, "{}", exit.t);
    assert!((peaks.coordinates_from_rest[0].peak_abs - 0.0085109).abs() < 1e-7);
    assert!((peaks.coordinates_from_rest[4].peak_abs - 0.035933).abs() < 1e-6);

    // Series and the peaks agree.
    let u = run.series("u").unwrap();
    let peak_u = u
        .iter()
        .map(|v| (v - run.rest[4]).abs())
        .fold(0.0, f64::max);
    assert_eq!(peak_u, peaks.coordinates_from_rest[4].peak_abs);
    assert_eq!(run.series("tip_deflection").unwrap(), u);
    assert_eq!(
        run.series("der(xi)").unwrap(),
        run.series("rocket_speed_on_ramp").unwrap()
    );
    assert!(matches!(
        run.series("nope"),
        Err(Error::UnknownSeries { .. })
    ));
    // Rows on the 1 ms grid, two rows at each event and one at the end
    // (1 s after the exit, off the grid).
    assert_eq!(run.rows(), run.phases.len());
    assert_eq!(run.q.len(), run.rows() * 5);
    let on_grid = run
        .times
        .iter()
        .filter(|t| ((*t * 1e3) - (*t * 1e3).round()).abs() < 1e-9)
        .count();
    assert_eq!(on_grid + 4 + 1, run.rows());
}

#[test]
fn parameters_set_before_the_launch_take_effect() {
    let mut m = builtin("launcher").unwrap();
    let base = m.launch(&LaunchOptions::default()).unwrap();
    let mut m = builtin("launcher").unwrap();
    m.set_param("l_travel", 1.2).unwrap();
    let short = m.launch(&LaunchOptions::default()).unwrap();
    let (t0, t1) = (
        base.transition_event().unwrap().t,
        short.transition_event().unwrap().t,
    );
    assert!(t1 < t0, "a shorter ramp is left earlier: {t1} vs {t0}");
    // At the exit the rocket has travelled the ramp's length.
    let j = short.info.output_index("rocket_travel").unwrap();
    let exit = short.transition_event().unwrap();
    assert!((exit.outputs_before[j] - 1.2).abs() < 1e-9);
    assert_eq!(
        short.params.iter().find(|p| p.0 == "l_travel").unwrap().1,
        1.2
    );
}

#[test]
fn a_model_without_phase_changes_runs_for_the_free_time() {
    let mut m = builtin("pendulum").unwrap();
    let opts = LaunchOptions {
        free_time: 2.0,
        ..LaunchOptions::default()
    };
    let run = m.launch(&opts).unwrap();
    assert_eq!(run.t_end, 2.0);
    assert!(run.events.is_empty());
    assert!(run.final_phase.is_none());
    assert!(run.end_rule.contains("from the start"), "{}", run.end_rule);
}

#[test]
fn bad_options_are_rejected_before_anything_runs() {
    let mut m = builtin("launcher").unwrap();
    for opts in [
        LaunchOptions {
            rtol: 0.0,
            ..Default::default()
        },
        LaunchOptions {
            output_dt: f64::NAN,
            ..Default::default()
        },
        LaunchOptions {
            free_time: -1.0,
            ..Default::default()
        },
        LaunchOptions {
            max_time: f64::INFINITY,
            ..Default::default()
        },
    ] {
        assert!(
            matches!(m.launch(&opts), Err(Error::Invalid { .. })),
            "{opts:?}"
        );
    }
}

/// Stretches of 10 ms, as a co-simulation master would ask for, reach the
/// same exit and the same state 1 s after it as the launch.
#[test]
fn advancing_in_stretches_follows_the_launch() {
    let mut m = builtin("launcher").unwrap();
    let run = m.launch(&LaunchOptions::default()).unwrap();
    let exit_t = run.transition_event().unwrap().t;

    let mut m = builtin("launcher").unwrap();
    let (mut q, mut qd) = (run.rest.clone(), vec![0.0; 5]);
    let opts = AdvanceOptions {
        rtol: 1e-9,
        atol: 1e-12,
        h_init: None,
    };
    let (mut t, mut h) = (0.0, None);
    let mut changes = Vec::new();
    let mut t_stop = f64::INFINITY;
    while t < t_stop {
        let target = (t + 0.01).min(t_stop);
        let a = m
            .advance(
                t,
                &mut q,
                &mut qd,
                target,
                &AdvanceOptions { h_init: h, ..opts },
            )
            .unwrap();
        t = a.t;
        h = a.h_next;
        if let AdvanceStop::PhaseChange { to, .. } = a.stop {
            changes.push((t, to));
            if to == 2 {
                t_stop = t + 1.0;
            }
        }
    }
    assert_eq!(changes.len(), 2);
    assert!(
        (changes[1].0 - exit_t).abs() < 1e-9,
        "{changes:?} vs {exit_t}"
    );
    let last = run.rows() - 1;
    for i in 0..5 {
        let want = run.q[last * 5 + i];
        assert!(
            (q[i] - want).abs() < 1e-7 * (1.0 + want.abs()),
            "q[{i}]: {} vs {want}",
            q[i]
        );
    }
}
