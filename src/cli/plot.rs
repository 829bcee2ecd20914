//! SVG plots of a run with plotters: one figure per coordinate, measured
//! from rest, against time, with a dashed vertical marker at every event.
//! The curves come from the run's decimated traces (every point of a run
//! of up to 2,048 rows; beyond, the first, last, smallest and largest point
//! of each of 2,048 stretches), so a plot's size does not grow with the
//! run and its peaks are the run's peaks.
//!
//! For the launcher (a model with the coordinates `z_C`, `phi`, `theta` and
//! `u`) these are the paper's Fig. 9-12. Text is written by plotters' SVG
//! backend as `<text>` elements (no font files needed); the layout uses
//! plotters' built-in estimate of text widths.

use std::path::Path;

use anyhow::{anyhow, Result};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use launcher::scenario::results::peaks;
use launcher::scenario::Run;

/// One figure: a coordinate from rest against time.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File name (`fig09_chassis_displacement.svg`).
    pub file: String,
    /// Title above the plot.
    pub title: String,
    /// Label of the y axis, with its unit.
    pub y_label: String,
    /// Index of the coordinate.
    pub coordinate: usize,
    /// Factor from the coordinate's unit to the plotted unit.
    pub scale: f64,
}

/// The paper's figures: (coordinate, file, title, quantity on the y axis).
const PAPER: [(&str, &str, &str, &str); 4] = [
    (
        "z_C",
        "fig09_chassis_displacement.svg",
        "Fig. 9: vertical displacement of the chassis centre of mass",
        "z_C (down +)",
    ),
    (
        "phi",
        "fig10_roll.svg",
        "Fig. 10: roll angle of the chassis",
        "roll φ",
    ),
    (
        "theta",
        "fig11_pitch.svg",
        "Fig. 11: pitch angle of the chassis",
        "pitch θ (nose up +)",
    ),
    (
        "u",
        "fig12_tip_deflection.svg",
        "Fig. 12: deflection of the ramp's tip",
        "tip deflection u",
    ),
];

/// The figures for `run`: the paper's four for the launcher, else one per
/// coordinate (`<model>_<coordinate>.svg`).
pub fn figures(run: &Run) -> Vec<Figure> {
    let info = &run.info;
    let peaks = peaks(run);
    let make = |i: usize, file: String, title: String, symbol: &str| {
        let c = &info.coordinates[i];
        let (scale, unit) = display_unit(&c.unit, peaks.coordinates_from_rest[i].peak_abs);
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" [{unit}]")
        };
        Figure {
            file,
            title,
            y_label: format!("{symbol} from rest{unit}"),
            coordinate: i,
            scale,
        }
    };
    let paper: Option<Vec<usize>> = PAPER.iter().map(|p| info.coordinate_index(p.0)).collect();
    match paper {
        Some(idx) => idx
            .into_iter()
            .zip(PAPER)
            .map(|(i, (_, file, title, symbol))| make(i, file.into(), title.into(), symbol))
            .collect(),
        None => info
            .coordinates
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let title = if c.description.is_empty() {
                    format!("{}: {}", info.name, c.name)
                } else {
                    format!("{}: {} ({})", info.name, c.name, c.description)
                };
                make(i, format!("{}_{}.svg", info.name, c.name), title, &c.name)
            })
            .collect(),
    }
}

/// Plotted unit for a quantity in `unit` whose peak is `peak`: millimetres
/// and milliradians for small lengths and angles.
fn display_unit(unit: &str, peak: f64) -> (f64, String) {
    match unit {
        "m" if peak < 0.1 => (1e3, "mm".into()),
        "rad" if peak < 0.1 => (1e3, "mrad".into()),
        u => (1.0, u.into()),
    }
}

/// Number of decimals for tick labels `step` apart.
fn decimals(step: f64) -> usize {
    if !(step.is_finite() && step > 0.0) {
        return 3;
    }
    (-step.log10().floor()).clamp(0.0, 12.0) as usize
}

/// A range around `[lo, hi]` with a margin (a wider one on top with room for
/// the event labels if `labels`), never empty.
fn padded(lo: f64, hi: f64, labels: bool) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let scale = lo.abs().max(hi.abs());
    if span <= 1e-12 * scale || span == 0.0 {
        let d = if scale > 0.0 { 0.1 * scale } else { 1.0 };
        return (lo - d, hi + d);
    }
    (
        lo - 0.08 * span,
        hi + if labels { 0.24 } else { 0.08 } * span,
    )
}

/// Draws `fig` for `run` into the SVG file `path`.
pub fn draw(run: &Run, fig: &Figure, path: &Path) -> Result<()> {
    let i = fig.coordinate;
    let rest = run.rest.q[i];
    let points: Vec<(f64, f64)> = run.traces.coordinates[i]
        .points()
        .map(|(t, q)| (t, (q - rest) * fig.scale))
        .collect();
    let events: Vec<(f64, &str)> = (run.summary.events.iter())
        .map(|e| (e.event.t, e.event.name.as_str()))
        .collect();
    chart(fig, &points, run.traces.span, &events, path)
}

/// Draws the curve `points` of `fig` over the time span `span`, with a
/// marker at each of the `events` (time, name), into the SVG file `path`.
fn chart(
    fig: &Figure,
    points: &[(f64, f64)],
    span: Option<(f64, f64)>,
    events: &[(f64, &str)],
    path: &Path,
) -> Result<()> {
    let (t0, t1) = span.unwrap_or((0.0, 1.0));
    let (t0, t1) = if t1 > t0 { (t0, t1) } else { (t0, t0 + 1.0) };
    let (lo, hi) = points
        .iter()
        .filter(|p| p.1.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (0.0, 0.0) };
    let (y0, y1) = padded(lo.min(0.0), hi.max(0.0), !events.is_empty());
    let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw `{}`: {e}", path.display());

    let root = SVGBackend::new(path, (960, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(&fig.title, ("sans-serif", 30).into_font())
        .margin(20)
        .x_label_area_size(64)
        .y_label_area_size(100)
        .build_cartesian_2d(t0..t1, y0..y1)
        .map_err(|e| err(&e))?;
    let x_dec = decimals((t1 - t0) / 10.0);
    let y_dec = decimals((y1 - y0) / 10.0);
    let x_fmt = move |v: &f64| format!("{v:.x_dec$}");
    let y_fmt = move |v: &f64| {
        let s = format!("{v:.y_dec$}");
        // No "-0.00".
        if s.trim_start_matches('-')
            .chars()
            .all(|c| c == '0' || c == '.')
        {
            s.trim_start_matches('-').to_string()
        } else {
            s
        }
    };
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(&fig.y_label)
        .x_labels(12)
        .y_labels(10)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .axis_desc_style(("sans-serif", 22))
        .label_style(("sans-serif", 18))
        .max_light_lines(1)
        .light_line_style(RGBColor(240, 240, 240))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(|e| err(&e))?;
    chart
        .draw_series(LineSeries::new([(t0, 0.0), (t1, 0.0)], BLACK.mix(0.4)))
        .map_err(|e| err(&e))?;

    let marker = RGBColor(200, 60, 40);
    for (k, &(ta, tb, ref names)) in coincident(events, (t1 - t0) * 0.005).iter().enumerate() {
        for &t in [ta, tb].iter().take(if ta == tb { 1 } else { 2 }) {
            chart
                .draw_series(DashedLineSeries::new(
                    [(t, y0), (t, y1)],
                    6,
                    4,
                    marker.stroke_width(1),
                ))
                .map_err(|e| err(&e))?;
        }
        // Stagger the labels of events close in time.
        let y = y1 - (y1 - y0) * (0.03 + 0.06 * (k % 3) as f64);
        let (a, b) = (format!("{ta:.4}"), format!("{tb:.4}"));
        let when = if a == b { a } else { format!("{a} to {b}") };
        let label = format!("{} ({when} s)", names.join(", "));
        // Beside the marker, on its left in the right part of the plot so
        // that the label stays inside.
        let font = ("sans-serif", 17).into_font().color(&marker);
        let (x, font) = if tb > t0 + 0.6 * (t1 - t0) {
            (
                ta - (t1 - t0) * 0.008,
                font.pos(Pos::new(HPos::Right, VPos::Top)),
            )
        } else {
            (tb + (t1 - t0) * 0.008, font)
        };
        chart
            .draw_series(std::iter::once(Text::new(label, (x, y), font)))
            .map_err(|e| err(&e))?;
    }
    if lo == 0.0 && hi == 0.0 {
        chart
            .draw_series(std::iter::once(Text::new(
                "stays at its rest value throughout this run",
                (t0 + (t1 - t0) * 0.3, (y0 + y1) / 2.0 + (y1 - y0) * 0.12),
                ("sans-serif", 20).into_font().color(&BLACK.mix(0.7)),
            )))
            .map_err(|e| err(&e))?;
    }
    chart
        .draw_series(LineSeries::new(
            points.iter().copied().filter(|p| p.1.is_finite()),
            BLUE.stroke_width(2),
        ))
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// The events (time, name) in groups of those within `gap` of the one
/// before (events that fire together, like rockets ignited at once): per
/// group the first and last time and the names, one label each.
fn coincident<'a>(events: &[(f64, &'a str)], gap: f64) -> Vec<(f64, f64, Vec<&'a str>)> {
    let mut groups: Vec<(f64, f64, Vec<&'a str>)> = Vec::new();
    for &(t, name) in events {
        match groups.last_mut() {
            Some((_, last, names)) if t - *last <= gap => {
                *last = t;
                names.push(name);
            }
            _ => groups.push((t, t, vec![name])),
        }
    }
    groups
}
