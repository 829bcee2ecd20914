//! The launch with its rows: the scenario's run, and rows that agree with
//! its report.

use launcher::scenario::{report::report, EndRule, Scenario, ScenarioError};
use launcher_embed::{builtin, launch, series, Error, ErrorKind, DEFAULT_MAX_ROWS};

#[test]
fn the_rows_are_those_the_report_summarizes() {
    let mut m = builtin("launcher").unwrap();
    let l = launch(&mut m, &Scenario::default(), DEFAULT_MAX_ROWS).unwrap();
    let r = report(&l.run);
    let exit = r.exit.as_ref().unwrap();
    assert_eq!(exit.event, "exit");
    assert_eq!(l.rows.len(), r.run.rows);
    assert_eq!(*l.rows.times.last().unwrap(), r.run.t_end);
    assert_eq!(r.run.t_end, exit.t + 1.0);
    assert_eq!(m.phase(), 2, "left in the phase the run ended in");
    // The peaks from rest are the extremes of the rows, bit for bit.
    for (i, p) in r.peaks.coordinates_from_rest.iter().enumerate() {
        let (peak, t_peak) = l
            .rows
            .coordinate(i)
            .zip(&l.rows.times)
            .map(|(q, &t)| ((q - p.rest).abs(), t))
            .fold((0.0, 0.0), |b, x| if x.0 > b.0 { x } else { b });
        assert_eq!(p.peak_abs, peak, "{}", p.name);
        if peak > 0.0 {
            assert_eq!(p.t_peak, t_peak, "{}", p.name);
        }
    }
    // Two rows at each event: before and after its transition.
    for e in &r.events {
        assert_eq!(l.rows.times.iter().filter(|&&t| t == e.t).count(), 2);
    }
    let u = series(&l.rows, &l.run.info, "u").unwrap();
    assert_eq!(series(&l.rows, &l.run.info, "tip_deflection").unwrap(), u);
    assert_eq!(
        series(&l.rows, &l.run.info, "der(xi)").unwrap(),
        series(&l.rows, &l.run.info, "rocket_speed_on_ramp").unwrap()
    );
    let e = series(&l.rows, &l.run.info, "nope").unwrap_err();
    assert_eq!(e.kind(), ErrorKind::UnknownName);
}

#[test]
fn a_run_that_would_not_fit_is_refused_before_it_runs() {
    let mut m = builtin("launcher").unwrap();
    let tiny = Scenario {
        output_dt: 1e-9,
        ..Scenario::default()
    };
    let e = launch(&mut m, &tiny, DEFAULT_MAX_ROWS).unwrap_err();
    assert!(
        matches!(e, Error::Scenario(ScenarioError::TooManyRows { .. })),
        "{e:?}"
    );
    assert_eq!(e.kind(), ErrorKind::Invalid);
    assert!(e.to_string().contains("larger output interval"), "{e}");
    let long = Scenario {
        end: EndRule::FreeTime {
            free: 1e12,
            max_time: 60.0,
        },
        ..Scenario::default()
    };
    assert!(launch(&mut m, &long, DEFAULT_MAX_ROWS).is_err());
    assert_eq!(m.phase(), 0, "nothing ran");
    let bad = Scenario {
        output_dt: f64::NAN,
        ..Scenario::default()
    };
    let e = launch(&mut m, &bad, DEFAULT_MAX_ROWS).unwrap_err();
    assert!(e.to_string().contains("output_dt"), "{e}");
}

#[test]
fn event_rows_over_the_bound_stop_the_run_with_an_error() {
    let mut m = builtin("launcher").unwrap();
    // The grid to 0.5 s is 501 rows and the bound allows 502 (the grid and
    // a last row off it); the two events add four rows.
    let sc = Scenario {
        end: EndRule::At(0.5),
        ..Scenario::default()
    };
    let max = sc.max_grid_rows(m.info()) as usize;
    assert_eq!(max, 502);
    let e = launch(&mut m, &sc, max).unwrap_err();
    assert!(
        matches!(e, Error::TooManyRows { max_rows: 502, .. }),
        "{e:?}"
    );
    let l = launch(&mut m, &sc, max + 3).unwrap();
    assert_eq!(l.rows.len(), 505);
}
