//! The short table that `simulate` prints: the run, the rest state, the
//! events, the exit, the peak from rest of every coordinate and output
//! (with its value at rest) and the rocket's initial disturbances.

use std::fmt::Write as _;

use launcher::scenario::results::{exit, peaks, Peak};
use launcher::scenario::{num, Method, Run};

fn method_text(method: Method) -> String {
    match method {
        Method::Rk4 { h } => format!("RK4 (step {h:e} s)"),
        Method::Dopri5 { rtol, atol } => format!("DOPRI5 (rtol {rtol:e}, atol {atol:e})"),
    }
}

fn peak_line(out: &mut String, label: &str, p: &Peak) {
    let _ = writeln!(
        out,
        "  {label:<34} {:>13} {:<8} {:>10} {:>12}",
        num(p.peak_abs),
        p.unit,
        num(p.t_peak),
        num(p.rest)
    );
}

/// The table for `run`.
pub fn table(run: &Run) -> String {
    let info = &run.info;
    let mut out = String::new();
    let s = &run.outcome.stats;
    let _ = writeln!(
        out,
        "model `{}`: {}, t = 0 .. {} s ({})",
        info.name,
        method_text(run.method),
        num(run.outcome.t),
        run.end_rule
    );
    let _ = writeln!(
        out,
        "  {} steps, {} rejected, {} rhs evaluations, {:.2} ms wall time, {} rows",
        s.steps,
        s.rejected_steps,
        s.rhs_evaluations,
        run.wall.as_secs_f64() * 1e3,
        run.outcome.rows
    );
    let rest: Vec<String> = info
        .coordinates
        .iter()
        .zip(&run.rest.q)
        .map(|(c, v)| {
            format!("{} = {} {}", c.name, num(*v), c.unit)
                .trim_end()
                .to_string()
        })
        .collect();
    let _ = writeln!(
        out,
        "rest (phase `{}`): {}",
        info.phases.first().map_or("main", |p| p.name.as_str()),
        rest.join(", ")
    );
    if run.start != run.rest.q || run.qd0.iter().any(|&v| v != 0.0) {
        let start: Vec<String> = info
            .coordinates
            .iter()
            .zip(run.start.iter().zip(&run.qd0))
            .map(|(c, (q, qd))| {
                let rate = if *qd == 0.0 {
                    String::new()
                } else {
                    format!(" (rate {} {}/s)", num(*qd), c.unit)
                };
                format!("{} = {} {}{rate}", c.name, num(*q), c.unit)
                    .trim_end()
                    .to_string()
            })
            .collect();
        let _ = writeln!(out, "start: {}", start.join(", "));
    }
    match &run.frequencies_hz {
        Ok(f) => {
            let f: Vec<String> = f
                .iter()
                .map(|&v| {
                    if v == 0.0 {
                        "0 (rigid-body mode)".to_string()
                    } else if v < 0.0 {
                        format!("{} (statically unstable)", num(v))
                    } else {
                        num(v)
                    }
                })
                .collect();
            let _ = writeln!(out, "natural frequencies at rest [Hz]: {}", f.join(", "));
        }
        Err(e) => {
            let _ = writeln!(out, "natural frequencies at rest: not available ({e})");
        }
    }
    if !run.summary.events.is_empty() {
        let _ = writeln!(out, "\nevents");
        for e in &run.summary.events {
            let f = &e.event;
            let phase = |p: usize| info.phase_name(p);
            // The event's own transition (in a model with groups of phases,
            // that of its group; the model's phase is that of the group
            // furthest behind).
            let (before, after) = match info.events.get(f.index) {
                Some(ev) if !f.terminal => (
                    ev.from_phase.unwrap_or(f.phase_before),
                    ev.to_phase.unwrap_or(f.phase_after),
                ),
                _ => (f.phase_before, f.phase_after),
            };
            let change = match info.contact_of_event(f.index) {
                Some((c, false)) => format!("{} lifts off", info.contacts[c].name),
                Some((c, true)) => format!("{} touches down", info.contacts[c].name),
                None => format!("{} -> {}", phase(before), phase(after)),
            };
            let _ = writeln!(out, "  {:<14} t = {:>10.6} s   {change}", f.name, f.t);
        }
    }
    let flights = launcher::scenario::results::liftoffs(run);
    if !flights.is_empty() {
        let _ = writeln!(out, "\nsupports that lifted off");
        let time = |t: Option<f64>| t.map_or("         -".to_string(), |t| format!("{t:>10.6}"));
        for f in &flights {
            let gap = f
                .largest_gap
                .map_or("still clear at the end".to_string(), |g| {
                    format!("largest gap {g:.4e}")
                });
            let _ = writeln!(
                out,
                "  {:<14} lifted off t = {} s   touched down t = {} s   {gap}",
                f.support,
                time(f.lifted_off),
                time(f.touched_down),
            );
        }
    }
    let exit = exit(run);
    if let Some(x) = &exit {
        let _ = writeln!(
            out,
            "\n{} at t = {:.6} s ({} -> {})",
            x.event, x.t, x.phase_before, x.phase_after
        );
        for q in &x.speeds {
            let _ = writeln!(out, "  {:<42} {:>13} {}", q.meaning, num(q.value), q.unit);
        }
    }
    let p = peaks(run);
    let _ = writeln!(
        out,
        "\npeaks from rest                      {:>13} {:<8} {:>10} {:>12}",
        "max |value|", "unit", "at t [s]", "at rest"
    );
    for c in &p.coordinates_from_rest {
        peak_line(&mut out, &c.name, c);
    }
    if !p.outputs_from_rest.is_empty() {
        let _ = writeln!(out, "outputs");
        for o in &p.outputs_from_rest {
            peak_line(&mut out, &o.name, o);
        }
    }
    if let Some(x) = exit.filter(|x| !x.disturbances.is_empty()) {
        let _ = writeln!(out, "\ninitial disturbances of the rocket at `{}`", x.event);
        for q in &x.disturbances {
            let _ = writeln!(
                out,
                "  {:<18} {:>13} {:<6} {}",
                q.name,
                num(q.value),
                q.unit,
                q.meaning
            );
        }
        if let Some(tip) = &x.tipoff {
            let _ = writeln!(
                out,
                "\ntip-off: the rocket pivots about its rear shoe from `{}` at t = {:.6} s to `{}`, {:.6} s (phase {})",
                tip.event, tip.t, x.event, tip.duration, tip.phase
            );
            let u = &tip.rate_unit;
            let line = |out: &mut String, what: &str, v: f64, unit: &str| {
                let _ = writeln!(out, "  {what:<42} {:>13} {unit}", num(v));
            };
            line(
                &mut out,
                "rocket pitch rate as the pivot began",
                tip.pitch_rate_at_start,
                u,
            );
            line(&mut out, "added by the pivot", tip.pitch_rate_added, u);
            line(
                &mut out,
                "rocket pitch rate at the exit",
                tip.pitch_rate_at_exit,
                u,
            );
            line(
                &mut out,
                "pivot angle at the exit (from the ramp)",
                tip.pivot_angle_at_exit,
                &tip.angle_unit,
            );
            if let Some(share) = tip.share {
                let how = if tip.pitch_rate_added * tip.pitch_rate_at_start < 0.0 {
                    "the two parts are of opposite signs"
                } else {
                    "the two parts are of the same sign"
                };
                let share = format!("{:.1}", 100.0 * share);
                let _ = writeln!(
                    out,
                    "  {:<42} {share:>13} %  ({how})",
                    "the pivot's share of the two parts"
                );
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::num;

    #[test]
    fn numbers() {
        assert_eq!(num(0.0), "0");
        assert_eq!(num(1.23456789), "1.2346");
        assert_eq!(num(123.456789), "123.46");
        assert_eq!(num(0.0091234), "0.0091234");
        assert_eq!(num(1.5e-5), "1.5000e-5");
    }
}
