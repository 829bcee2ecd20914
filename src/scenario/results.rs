//! Derived results of a run: peaks from rest of every coordinate, rate and
//! output (from the run's bounded summary), and the state of the launch at
//! the transition into the last phase (for the launcher: the rocket's exit
//! from the ramp).
//!
//! Everything is looked up by the names in the model's description; a name
//! that the model lacks is simply left out.

use launcher_core::Extremes;
use serde::Serialize;

use launcher_core::EventSnapshot;

use super::Run;

/// Extremes of one series, as reported.
#[derive(Debug, Clone, Serialize)]
pub struct Peak {
    /// Series name (a coordinate, rate or output name).
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Value at rest that was subtracted (0 for rates and raw outputs).
    pub rest: f64,
    /// Largest absolute value.
    pub peak_abs: f64,
    /// Its time \[s\].
    pub t_peak: f64,
    /// Smallest value and its time.
    pub min: f64,
    /// Time of the smallest value.
    pub t_min: f64,
    /// Largest value.
    pub max: f64,
    /// Time of the largest value.
    pub t_max: f64,
}

impl Peak {
    fn new(name: &str, unit: &str, rest: f64, e: Option<Extremes>) -> Self {
        let e = e.unwrap_or(Extremes {
            max: f64::NAN,
            t_max: f64::NAN,
            min: f64::NAN,
            t_min: f64::NAN,
        });
        let (peak_abs, t_peak) = e.peak_abs();
        Self {
            name: name.to_string(),
            unit: unit.to_string(),
            rest,
            peak_abs,
            t_peak,
            min: e.min,
            t_min: e.t_min,
            max: e.max,
            t_max: e.t_max,
        }
    }
}

/// Peaks of every series of a run.
#[derive(Debug, Clone, Serialize)]
pub struct Peaks {
    /// Coordinates measured from rest.
    pub coordinates_from_rest: Vec<Peak>,
    /// Rates.
    pub rates: Vec<Peak>,
    /// Outputs as computed.
    pub outputs: Vec<Peak>,
    /// Outputs minus their value at rest (dynamic change).
    pub outputs_from_rest: Vec<Peak>,
}

/// Peaks of every coordinate (from rest), rate and output (raw and from
/// rest) of `run`.
pub fn peaks(run: &Run) -> Peaks {
    let s = &run.summary;
    let info = &run.info;
    let series = |v: &[Option<Extremes>], j: usize| v.get(j).copied().flatten();
    let coordinates_from_rest = info
        .coordinates
        .iter()
        .enumerate()
        .map(|(i, c)| Peak::new(&c.name, &c.unit, run.rest.q[i], series(&s.coordinates, i)))
        .collect();
    let rates = info
        .coordinates
        .iter()
        .enumerate()
        .map(|(i, c)| Peak::new(&c.name, &rate_unit(&c.unit), 0.0, series(&s.rates, i)))
        .collect();
    let outputs = info
        .outputs
        .iter()
        .enumerate()
        .map(|(j, o)| Peak::new(&o.name, &o.unit, 0.0, series(&s.outputs, j)))
        .collect();
    let outputs_from_rest = info
        .outputs
        .iter()
        .enumerate()
        .map(|(j, o)| {
            let rest = s.reference_outputs.get(j).copied().unwrap_or(f64::NAN);
            Peak::new(&o.name, &o.unit, rest, series(&s.outputs_from_reference, j))
        })
        .collect();
    Peaks {
        coordinates_from_rest,
        rates,
        outputs,
        outputs_from_rest,
    }
}

/// Unit of the rate of a quantity in `unit`.
pub fn rate_unit(unit: &str) -> String {
    if unit.is_empty() {
        "1/s".to_string()
    } else {
        format!("{unit}/s")
    }
}

/// A named value at the exit.
#[derive(Debug, Clone, Serialize)]
pub struct Quantity {
    /// Output name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Value (minus the value at rest for the angles).
    pub value: f64,
    /// What the value is.
    pub meaning: String,
}

/// The state of the launch at the transition into the last phase.
#[derive(Debug, Clone, Serialize)]
pub struct Exit {
    /// Name of the event (for the launcher: `exit`).
    pub event: String,
    /// Time of the event \[s\].
    pub t: f64,
    /// Phase before the event.
    #[serde(skip)]
    pub phase_before: String,
    /// Phase entered.
    #[serde(skip)]
    pub phase_after: String,
    /// Speeds at the event (outputs `rocket_speed`, `rocket_speed_on_ramp`).
    pub speeds: Vec<Quantity>,
    /// The rocket's initial disturbances: its pitch and yaw relative to the
    /// ground minus their values at rest, their rates, and the launcher's
    /// roll and pitch rates.
    pub disturbances: Vec<Quantity>,
    /// The tip-off, for a model whose rocket pivots about its rear shoe
    /// before the exit (one with the output `pivot_angle`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tipoff: Option<TipOff>,
}

/// The tip-off: between its front shoe's exit and the exit (its rear
/// shoe's), the rocket pivots about its rear shoe (the phase before the
/// exit). What both shoes gave the rocket is its pitch rate when the pivot
/// began; what the pivot adds is the change from there to the exit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TipOff {
    /// The event that began the pivot (for `launcher_flex`: `front_exit`).
    pub event: String,
    /// The phase of the pivot.
    pub phase: String,
    /// When the pivot began \[s\].
    pub t: f64,
    /// How long it lasted, up to the exit \[s\].
    pub duration: f64,
    /// Unit of the rates (that of `rocket_pitch_rate`).
    pub rate_unit: String,
    /// The rocket's pitch rate when the pivot began: the launcher's part.
    pub pitch_rate_at_start: f64,
    /// The rocket's pitch rate at the exit.
    pub pitch_rate_at_exit: f64,
    /// What the pivot added: the exit's pitch rate minus the start's.
    pub pitch_rate_added: f64,
    /// The pivot's share of the two parts, by magnitude: `|added| /
    /// (|at start| + |added|)`, from 0 to 1 whether the parts add or cancel
    /// (`None` where both are 0).
    pub share: Option<f64>,
    /// Unit of the pivot angle.
    pub angle_unit: String,
    /// The rocket's pitch about its rear shoe from the ramp at the exit
    /// (output `pivot_angle`).
    pub pivot_angle_at_exit: f64,
}

/// Speed outputs at the exit: (name, meaning).
const SPEEDS: [(&str, &str); 2] = [
    ("rocket_speed", "rocket speed relative to the ground"),
    ("rocket_speed_on_ramp", "rocket speed along the ramp"),
];

/// Disturbance outputs at the exit: (name, subtract the value at rest, meaning).
const DISTURBANCES: [(&str, bool, &str); 6] = [
    (
        "rocket_pitch",
        true,
        "rocket pitch relative to the ground, from rest",
    ),
    (
        "rocket_yaw",
        true,
        "rocket yaw relative to the ground, from rest",
    ),
    ("rocket_pitch_rate", false, "rocket pitch rate"),
    ("rocket_yaw_rate", false, "rocket yaw rate"),
    ("roll_rate", false, "launcher roll rate"),
    ("pitch_rate", false, "launcher pitch rate"),
];

/// The exit of `run`: the event that entered the last phase, with the
/// outputs just before the transition (in the old phase).
pub fn exit(run: &Run) -> Option<Exit> {
    let ev = run.summary.entering(run.final_phase?)?;
    let info = &run.info;
    let rest_outputs = &run.summary.reference_outputs;
    let value = |name: &str, from_rest: bool| {
        let j = info.output_index(name)?;
        let v = *ev.outputs_before.get(j)?;
        Some((
            info.outputs[j].unit.to_string(),
            if from_rest { v - rest_outputs[j] } else { v },
        ))
    };
    let speeds = SPEEDS
        .iter()
        .filter_map(|&(name, meaning)| {
            let (unit, value) = value(name, false)?;
            Some(Quantity {
                name: name.into(),
                unit,
                value,
                meaning: meaning.into(),
            })
        })
        .collect();
    let disturbances = DISTURBANCES
        .iter()
        .filter_map(|&(name, from_rest, meaning)| {
            let (unit, value) = value(name, from_rest)?;
            Some(Quantity {
                name: name.into(),
                unit,
                value,
                meaning: meaning.into(),
            })
        })
        .collect();
    let phase = |p: usize| info.phase_name(p).to_string();
    Some(Exit {
        event: ev.event.name.clone(),
        t: ev.event.t,
        phase_before: phase(ev.event.phase_before),
        phase_after: phase(ev.event.phase_after),
        speeds,
        disturbances,
        tipoff: tipoff(run, ev),
    })
}

/// The tip-off before the exit `exit`: for a model with the outputs
/// `pivot_angle` and `rocket_pitch_rate`, whose phase before the exit was
/// entered by an event of the run.
fn tipoff(run: &Run, exit: &EventSnapshot) -> Option<TipOff> {
    let info = &run.info;
    let angle = info.output_index("pivot_angle")?;
    let rate = info.output_index("rocket_pitch_rate")?;
    let start = run.summary.entering(exit.event.phase_before)?;
    if start.event.t > exit.event.t {
        return None;
    }
    let at_start = *start.outputs_before.get(rate)?;
    let at_exit = *exit.outputs_before.get(rate)?;
    let added = at_exit - at_start;
    Some(TipOff {
        event: start.event.name.clone(),
        phase: info.phase_name(exit.event.phase_before).to_string(),
        t: start.event.t,
        duration: exit.event.t - start.event.t,
        rate_unit: info.outputs[rate].unit.to_string(),
        pitch_rate_at_start: at_start,
        pitch_rate_at_exit: at_exit,
        pitch_rate_added: added,
        share: {
            let whole = at_start.abs() + added.abs();
            (whole > 0.0).then(|| added.abs() / whole)
        },
        angle_unit: info.outputs[angle].unit.to_string(),
        pivot_angle_at_exit: *exit.outputs_before.get(angle)?,
    })
}

/// One flight of a support that acts in compression only: when it lifted
/// off, when it touched down again and how far it rose clear of the ground.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Liftoff {
    /// The support (its spring's name).
    pub support: String,
    /// When it lifted off \[s\] (`None`: clear of the ground at the start).
    pub lifted_off: Option<f64>,
    /// When it touched down again \[s\] (`None`: still clear at the end of
    /// the run, or of the events kept).
    pub touched_down: Option<f64>,
    /// The largest gap of the flight, in the unit of the support's
    /// compression (minus the lowest compression at the integrator's steps
    /// in between; `None` without a touchdown). A support that the damper
    /// let go of while still compressed and that touched down again before
    /// its compression ended has a gap of 0.
    pub largest_gap: Option<f64>,
}

/// Every flight of the supports that act in compression only, in the
/// order they lifted off (empty for a model without such supports, or a
/// run in which none lifts).
pub fn liftoffs(run: &Run) -> Vec<Liftoff> {
    let info = &run.info;
    let mut out: Vec<Liftoff> = Vec::new();
    let mut open: Vec<Option<usize>> = vec![None; info.contacts.len()];
    for e in &run.summary.events {
        let f = &e.event;
        let Some((c, touchdown)) = info.contact_of_event(f.index) else {
            continue;
        };
        if !touchdown {
            open[c] = Some(out.len());
            out.push(Liftoff {
                support: info.contacts[c].name.clone(),
                lifted_off: Some(f.t),
                touched_down: None,
                largest_gap: None,
            });
            continue;
        }
        let gap = if f.lowest.is_finite() {
            (-f.lowest).max(0.0)
        } else {
            0.0
        };
        match open[c].take() {
            Some(k) => {
                out[k].touched_down = Some(f.t);
                out[k].largest_gap = Some(gap);
            }
            None => out.push(Liftoff {
                support: info.contacts[c].name.clone(),
                lifted_off: None,
                touched_down: Some(f.t),
                largest_gap: Some(gap),
            }),
        }
    }
    out
}
