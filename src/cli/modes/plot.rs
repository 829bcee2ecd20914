//! `mode_shapes.svg`: one panel per mode, a bar per free coordinate with its
//! share of the mode's kinetic energy, coloured by whether the coordinate
//! moves with the dominant one or against it, labelled with its phase.

use std::path::Path;

use anyhow::{anyhow, Result};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{fixed, Analysis};
use launcher::core::ModeKind;

/// Most panels drawn (the CSV files have every mode).
const MAX_PANELS: usize = 12;

const WITH: RGBColor = RGBColor(40, 90, 180);
const AGAINST: RGBColor = RGBColor(210, 100, 30);

/// Draws the mode shapes of `an` into the SVG file `path`.
pub fn draw_shapes(an: &Analysis, path: &Path) -> Result<()> {
    let info = &an.info;
    let free = &an.free;
    let modes = &an.modes;
    let shown = modes.len().min(MAX_PANELS);
    let cols = if shown > 1 { 2 } else { 1 };
    let rows = shown.div_ceil(cols).max(1);
    let panel_h = 150 + 44 * free.len() as u32;
    let (w, h) = (
        if cols == 1 { 1000 } else { 1280 },
        100 + panel_h * rows as u32,
    );
    let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw `{}`: {e}", path.display());

    let root = SVGBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let phase = info
        .phases
        .get(an.phase)
        .map_or("main", |p| p.name.as_str());
    let title = format!(
        "Mode shapes of `{}` at rest in phase `{phase}`{}",
        info.name,
        if shown < modes.len() {
            format!(" (first {shown} of {})", modes.len())
        } else {
            String::new()
        }
    );
    let (top, body) = root.split_vertically(100);
    top.draw(&Text::new(
        title,
        (20, 14),
        ("sans-serif", 26).into_font().color(&BLACK),
    ))
    .map_err(|e| err(&e))?;
    top.draw(&Text::new(
        "bars: each coordinate's share of the mode's kinetic energy, A_ii |x_i|^2 / \
         sum A_jj |x_j|^2;",
        (20, 50),
        ("sans-serif", 16).into_font().color(&BLACK.mix(0.75)),
    ))
    .map_err(|e| err(&e))?;
    top.draw(&Text::new(
        "blue: in phase with the dominant coordinate, orange: against it (phase in brackets)",
        (20, 70),
        ("sans-serif", 16).into_font().color(&BLACK.mix(0.75)),
    ))
    .map_err(|e| err(&e))?;
    if modes.is_empty() {
        body.draw(&Text::new(
            "no free coordinates in this phase: no modes",
            (40, 40),
            ("sans-serif", 20).into_font(),
        ))
        .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
        return Ok(());
    }
    let panels = body.split_evenly((rows, cols));
    let lo = modes
        .iter()
        .flat_map(|m| free.iter().map(move |&i| m.kinetic_share[i]))
        .fold(0f64, f64::min);
    let x0 = if lo < 0.0 {
        (lo * 100.0 - 15.0).max(-100.0)
    } else {
        0.0
    };
    for (k, (m, area)) in modes.iter().zip(&panels).enumerate().take(shown) {
        let head = match m.kind {
            ModeKind::RigidBody => "rigid-body mode, 0 Hz".to_string(),
            ModeKind::Oscillatory => format!(
                "{:.3} Hz, {} % of critical damping",
                m.natural_frequency_hz().unwrap_or(f64::NAN),
                fixed(100.0 * m.damping_ratio().unwrap_or(f64::NAN), 1)
            ),
            ModeKind::Overdamped => {
                format!("decays without oscillating, s = {:.4} 1/s", m.eigenvalue.re)
            }
            ModeKind::Divergent => format!("diverges, s = {:.4} 1/s", m.eigenvalue.re),
        };
        let caption = format!(
            "mode {}: {}, {head}",
            k + 1,
            info.coordinates[m.dominant].name
        );
        let n = free.len() as f64;
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 20).into_font())
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..118.0, 0.0..n)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .y_labels(0)
            .x_desc("share of kinetic energy [%]")
            .x_labels(8)
            .x_label_formatter(&|v: &f64| format!("{v:.0}"))
            .axis_desc_style(("sans-serif", 16))
            .label_style(("sans-serif", 16))
            .max_light_lines(1)
            .light_line_style(RGBColor(240, 240, 240))
            .bold_line_style(RGBColor(220, 220, 220))
            .draw()
            .map_err(|e| err(&e))?;
        // Rows top to bottom in coordinate order, the names left of the
        // axis.
        for (row, &i) in free.iter().enumerate() {
            let y = n - 1.0 - row as f64;
            let (px, py) = chart.backend_coord(&(x0, y + 0.5));
            area.draw(&Text::new(
                info.coordinates[i].name.as_str(),
                (
                    px - 10 - area.get_base_pixel().0,
                    py - area.get_base_pixel().1,
                ),
                ("sans-serif", 16)
                    .into_font()
                    .color(&BLACK)
                    .pos(Pos::new(HPos::Right, VPos::Center)),
            ))
            .map_err(|e| err(&e))?;
            let share = 100.0 * m.kinetic_share[i];
            let z = m.shape[i];
            let phase = if z.norm() > 0.0 {
                z.arg().to_degrees()
            } else {
                0.0
            };
            let color = if phase.abs() <= 90.0 { WITH } else { AGAINST };
            let (a, b) = if share >= 0.0 {
                (0.0, share)
            } else {
                (share, 0.0)
            };
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a, y + 0.2), (b, y + 0.8)],
                    color.mix(0.85).filled(),
                )))
                .map_err(|e| err(&e))?;
            let label = if z.norm() == 0.0 || share.abs() < 0.05 {
                format!("{share:.1} %")
            } else {
                format!("{share:.1} % ({}°)", fixed(phase, 0))
            };
            chart
                .draw_series(std::iter::once(Text::new(
                    label,
                    (b.max(0.0) + 1.5, y + 0.5),
                    ("sans-serif", 15)
                        .into_font()
                        .color(&BLACK)
                        .pos(Pos::new(HPos::Left, VPos::Center)),
                )))
                .map_err(|e| err(&e))?;
        }
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
