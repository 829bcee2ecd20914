//! The numbers a study keeps of each launch, and the one place that knows
//! which of them matter for the launcher.
//!
//! A [`Quantity`] is measured from a run's [`Probe`](super::probe::Probe):
//! the largest excursion of one or more series from rest (signed: the value
//! of largest magnitude), a series at the event that enters the model's last
//! phase (from its value at rest), that event's time, or the root sum of
//! squares of series at that event. [`catalogue`] lists the quantities of a
//! model: for a model with the launcher's names (the ramp's tip `u` or a beam's tip outputs, the
//! chassis `z_C`, the rocket's outputs, the support loads) the launcher's
//! headline numbers; for any other model the peak of every coordinate and,
//! if an event leads into a last phase, that event's time and every output
//! there. The defaults of each study (which quantities, which parameters
//! scatter) are chosen here too, by name, so a spec with the same names
//! gets the same study; the groups of parameters are the spec's own
//! (`[[group]]`).

use anyhow::{bail, Result};

use super::did_you_mean;
use crate::core::{final_phase, ModelInfo};

/// One series of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Series {
    /// A coordinate, from its value at rest.
    Coordinate(usize),
    /// A coordinate's rate.
    Rate(usize),
    /// An output, from its value at rest (rates zero, first phase).
    Output(usize),
}

impl Series {
    /// Name and unit of the series in `info`.
    pub fn name_unit(self, info: &ModelInfo) -> (String, String) {
        match self {
            Series::Coordinate(i) => {
                let c = &info.coordinates[i];
                (c.name.to_string(), c.unit.to_string())
            }
            Series::Rate(i) => {
                let c = &info.coordinates[i];
                (
                    format!("{}_rate", c.name),
                    crate::scenario::results::rate_unit(&c.unit),
                )
            }
            Series::Output(j) => {
                let o = &info.outputs[j];
                (o.name.to_string(), o.unit.to_string())
            }
        }
    }

    /// Whether measuring the series needs the outputs on every row.
    pub fn needs_row_outputs(self) -> bool {
        matches!(self, Series::Output(_))
    }

    /// The series called `name`: a coordinate first (no outputs needed on
    /// the rows), else an output.
    pub fn find(name: &str, info: &ModelInfo) -> Option<Series> {
        info.coordinate_index(name)
            .map(Series::Coordinate)
            .or_else(|| info.output_index(name).map(Series::Output))
    }
}

/// How a quantity is measured.
#[derive(Debug, Clone, PartialEq)]
pub enum Measure {
    /// The value of largest magnitude over the run of any of the series
    /// (from rest), with its time; several series: the largest of them.
    Peak(Vec<Series>),
    /// The series at the event that enters the last phase, before the
    /// transition, from its value at rest.
    AtEntry(Series),
    /// The root sum of squares of the series at that event.
    NormAtEntry(Vec<Series>),
    /// The time of that event.
    EntryTime,
}

impl Measure {
    /// Whether the measure needs the outputs on every row.
    pub fn needs_row_outputs(&self) -> bool {
        match self {
            Measure::Peak(s) => s.iter().any(|s| s.needs_row_outputs()),
            _ => false,
        }
    }
}

/// A number a study keeps of each launch.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    /// Column name (`peak_tip_deflection`).
    pub key: String,
    /// In words, for tables and plots (`largest tip deflection`).
    pub label: String,
    /// Unit of the value.
    pub unit: String,
    /// How it is measured.
    pub measure: Measure,
}

/// The quantities of a model and the defaults of the studies.
#[derive(Debug, Clone)]
pub struct Catalogue {
    /// Every quantity the model offers, in order.
    pub quantities: Vec<Quantity>,
    /// Keys of the sweep's default quantities.
    pub sweep: Vec<String>,
    /// Keys of the sensitivity study's default quantities.
    pub sensitivity: Vec<String>,
    /// Keys of the dispersion's default quantities (the disturbances).
    pub dispersion: Vec<String>,
    /// Keys of the heat maps of a sweep over two parameters; the first is
    /// the measure of the most favourable point (its smallest magnitude).
    pub heat: Vec<String>,
    /// Pairs of the dispersion's quantities drawn against each other with
    /// their 1 and 2 sigma ellipses (for the launcher the hits' exit pitch
    /// and yaw, and their rates).
    pub joint: Vec<(String, String)>,
    /// Series traced over time in a sweep (for the plots of every run):
    /// (series, title of its figure, file stem).
    pub traced: Vec<(Series, String, String)>,
    /// Groups of parameters that the sensitivity study also varies
    /// together: (name, members), those the spec declares.
    pub groups: Vec<(String, Vec<String>)>,
    /// The dispersion's default scatter: (parameter, distribution text).
    pub scatter: Vec<(String, String)>,
}

impl Catalogue {
    /// The quantity with `key`, or one of the forms `peak:NAME` and
    /// `entry:NAME` for any coordinate or output; an error naming the
    /// option and the known keys otherwise.
    pub fn resolve(&self, key: &str, info: &ModelInfo, option: &str) -> Result<Quantity> {
        if let Some(q) = self.quantities.iter().find(|q| q.key == key) {
            return Ok(q.clone());
        }
        if let Some((form, name)) = key.split_once(':') {
            let Some(series) = Series::find(name, info) else {
                let names: Vec<&str> = info
                    .coordinates
                    .iter()
                    .map(|c| c.name.as_str())
                    .chain(info.outputs.iter().map(|o| o.name.as_str()))
                    .collect();
                bail!(
                    "{option} {key}: model `{}` has no coordinate or output `{name}`{}",
                    info.name,
                    did_you_mean(name, &names)
                );
            };
            let (n, unit) = series.name_unit(info);
            return match form {
                "peak" => Ok(Quantity {
                    key: format!("peak_{n}"),
                    label: format!("largest {n} from rest"),
                    unit,
                    measure: Measure::Peak(vec![series]),
                }),
                "entry" if final_phase(info).is_some() => Ok(Quantity {
                    key: format!("entry_{n}"),
                    label: format!("{n} entering the last phase, from rest"),
                    unit,
                    measure: Measure::AtEntry(series),
                }),
                "entry" => bail!(
                    "{option} {key}: model `{}` has no event that leads into a last phase",
                    info.name
                ),
                _ => bail!(
                    "{option} {key}: expected a quantity's key, `peak:NAME` or `entry:NAME`, \
                     found the form `{form}:`"
                ),
            };
        }
        let keys: Vec<&str> = self.quantities.iter().map(|q| q.key.as_str()).collect();
        bail!(
            "{option} {key}: unknown quantity{}; the quantities of `{}`: {} (or `peak:NAME`, \
             `entry:NAME` for a coordinate or output)",
            did_you_mean(key, &keys),
            info.name,
            keys.join(", ")
        )
    }

    /// The quantities with `keys` (given by the user through `option`, or
    /// the study's `defaults`).
    pub fn select(
        &self,
        keys: &[String],
        defaults: &[String],
        info: &ModelInfo,
        option: &str,
    ) -> Result<Vec<Quantity>> {
        let chosen = if keys.is_empty() { defaults } else { keys };
        let mut out: Vec<Quantity> = Vec::new();
        for k in chosen {
            let q = self.resolve(k, info, option)?;
            if out.iter().any(|o| o.key == q.key) {
                bail!("{option} {k}: given twice");
            }
            out.push(q);
        }
        if out.is_empty() {
            bail!("{option}: no quantity to measure");
        }
        Ok(out)
    }
}

fn quantity(key: &str, label: &str, unit: &str, measure: Measure) -> Quantity {
    Quantity {
        key: key.to_string(),
        label: label.to_string(),
        unit: unit.to_string(),
        measure,
    }
}

fn keys(list: &[&str], quantities: &[Quantity]) -> Vec<String> {
    list.iter()
        .filter(|k| quantities.iter().any(|q| q.key == **k))
        .map(|k| k.to_string())
        .collect()
}

/// The quantities of the model described by `info` (see the module docs).
pub fn catalogue(info: &ModelInfo) -> Catalogue {
    launcher_catalogue(info).unwrap_or_else(|| generic_catalogue(info))
}

/// The launcher's headline numbers, if the model has the launcher's names
/// (the ramp's tip `u`, or the outputs `tip_deflection` and
/// `tip_deflection_rate` of a ramp that is a beam; the rocket's outputs at
/// the exit, a last phase).
fn launcher_catalogue(info: &ModelInfo) -> Option<Catalogue> {
    let c = |n: &str| info.coordinate_index(n);
    let o = |n: &str| info.output_index(n);
    // The ramp's tip: the paper's coordinate `u`, or the outputs of a
    // ramp that is a beam (`launcher_flex`).
    let (tip, tip_rate) = match c("u") {
        Some(u) => (Series::Coordinate(u), Series::Rate(u)),
        None => (
            Series::Output(o("tip_deflection")?),
            Series::Output(o("tip_deflection_rate")?),
        ),
    };
    let (tip_unit, tip_rate_unit) = (tip.name_unit(info).1, tip_rate.name_unit(info).1);
    let (z, theta) = (c("z_C")?, c("theta")?);
    let pitch = o("rocket_pitch")?;
    let pitch_rate = o("rocket_pitch_rate")?;
    let speed = o("rocket_speed")?;
    final_phase(info)?;
    let mut q = vec![
        quantity(
            "peak_tip_deflection",
            "largest tip deflection",
            &tip_unit,
            Measure::Peak(vec![tip]),
        ),
        quantity(
            "exit_tip_deflection",
            "tip deflection at the exit",
            &tip_unit,
            Measure::AtEntry(tip),
        ),
        quantity(
            "peak_tip_deflection_rate",
            "largest tip deflection velocity",
            &tip_rate_unit,
            Measure::Peak(vec![tip_rate]),
        ),
        quantity(
            "peak_chassis_displacement",
            "largest chassis displacement",
            &info.coordinates[z].unit,
            Measure::Peak(vec![Series::Coordinate(z)]),
        ),
        quantity(
            "peak_pitch",
            "largest chassis pitch",
            &info.coordinates[theta].unit,
            Measure::Peak(vec![Series::Coordinate(theta)]),
        ),
    ];
    if let Some(phi) = c("phi") {
        q.push(quantity(
            "peak_roll",
            "largest chassis roll",
            &info.coordinates[phi].unit,
            Measure::Peak(vec![Series::Coordinate(phi)]),
        ));
    }
    let loads: Vec<Series> = ["load_11", "load_12", "load_21", "load_22"]
        .iter()
        .filter_map(|n| o(n).map(Series::Output))
        .collect();
    if !loads.is_empty() {
        q.push(quantity(
            "peak_support_load",
            "largest dynamic support load",
            "N",
            Measure::Peak(loads),
        ));
    }
    q.push(quantity("t_exit", "exit time", "s", Measure::EntryTime));
    q.push(quantity(
        "exit_speed",
        "rocket speed at the exit",
        &info.outputs[speed].unit,
        Measure::AtEntry(Series::Output(speed)),
    ));
    q.push(quantity(
        "exit_rocket_pitch",
        "rocket pitch at the exit",
        &info.outputs[pitch].unit,
        Measure::AtEntry(Series::Output(pitch)),
    ));
    let yaw = o("rocket_yaw");
    if let Some(yaw) = yaw {
        q.push(quantity(
            "exit_rocket_yaw",
            "rocket yaw at the exit",
            &info.outputs[yaw].unit,
            Measure::AtEntry(Series::Output(yaw)),
        ));
    }
    q.push(quantity(
        "exit_rocket_pitch_rate",
        "rocket pitch rate at the exit",
        &info.outputs[pitch_rate].unit,
        Measure::AtEntry(Series::Output(pitch_rate)),
    ));
    let yaw_rate = o("rocket_yaw_rate");
    if let Some(yaw_rate) = yaw_rate {
        q.push(quantity(
            "exit_rocket_yaw_rate",
            "rocket yaw rate at the exit",
            &info.outputs[yaw_rate].unit,
            Measure::AtEntry(Series::Output(yaw_rate)),
        ));
        q.push(quantity(
            "exit_angular_rate",
            "rocket angular rate at the exit (root sum of squares)",
            &info.outputs[pitch_rate].unit,
            Measure::NormAtEntry(vec![Series::Output(pitch_rate), Series::Output(yaw_rate)]),
        ));
    }
    let sweep = q.iter().map(|q| q.key.clone()).collect();
    let sensitivity = keys(
        &[
            "peak_tip_deflection",
            "exit_tip_deflection",
            "peak_chassis_displacement",
            "exit_rocket_pitch",
            "exit_rocket_pitch_rate",
            "peak_support_load",
        ],
        &q,
    );
    let dispersion = keys(
        &[
            "exit_rocket_pitch",
            "exit_rocket_yaw",
            "exit_rocket_pitch_rate",
            "exit_rocket_yaw_rate",
            "exit_speed",
        ],
        &q,
    );
    let heat = keys(
        &[
            "exit_angular_rate",
            "exit_rocket_pitch_rate",
            "exit_rocket_yaw_rate",
        ],
        &q,
    );
    let traced = vec![
        (
            tip,
            "tip deflection".to_string(),
            "tip_deflection".to_string(),
        ),
        (
            tip_rate,
            "tip deflection velocity".to_string(),
            "tip_deflection_rate".to_string(),
        ),
    ];
    let groups = declared_groups(info);
    // What scatters in service, with illustrative spreads (not measured:
    // the soil under each support, the oil's temperature in the cylinder,
    // the rocket's mass within its tolerance, the propellant's temperature
    // in the thrust's build-up, the guide's friction).
    let scatter: Vec<(String, String)> = [
        ("c_11", "truncnormal:4e5:5%"),
        ("c_12", "truncnormal:4e5:5%"),
        ("c_21", "truncnormal:4e5:5%"),
        ("c_22", "truncnormal:4e5:5%"),
        ("b_cil", "truncnormal:1.5e5:5%"),
        ("m_r", "uniform:64:68"),
        ("k_thrust", "truncnormal:582130.98:17464"),
        ("mu", "uniform:0.08:0.12"),
    ]
    .iter()
    .filter(|(n, _)| info.params.iter().any(|p| p.name == *n))
    .map(|(n, d)| (n.to_string(), d.to_string()))
    .collect();
    let joint = [
        ("exit_rocket_pitch", "exit_rocket_yaw"),
        ("exit_rocket_pitch_rate", "exit_rocket_yaw_rate"),
    ]
    .iter()
    .filter(|(a, b)| q.iter().any(|x| x.key == *a) && q.iter().any(|x| x.key == *b))
    .map(|(a, b)| (a.to_string(), b.to_string()))
    .collect();
    Some(Catalogue {
        quantities: q,
        joint,
        sweep,
        sensitivity,
        dispersion,
        heat,
        traced,
        groups,
        scatter,
    })
}

/// Any model: the peak of every coordinate that some phase leaves free,
/// and the event into the last phase with every output there.
fn generic_catalogue(info: &ModelInfo) -> Catalogue {
    let always_frozen =
        |i: usize| !info.phases.is_empty() && info.phases.iter().all(|p| p.frozen.contains(&i));
    let mut q: Vec<Quantity> = info
        .coordinates
        .iter()
        .enumerate()
        .filter(|(i, _)| !always_frozen(*i))
        .map(|(i, c)| {
            quantity(
                &format!("peak_{}", c.name),
                &format!("largest {} from rest", c.name),
                &c.unit,
                Measure::Peak(vec![Series::Coordinate(i)]),
            )
        })
        .collect();
    let peaks: Vec<String> = q.iter().map(|q| q.key.clone()).collect();
    let mut entry = Vec::new();
    if let Some(p) = final_phase(info) {
        let event = info
            .events
            .iter()
            .find(|e| e.to_phase == Some(p))
            .map_or("entry", |e| e.name.as_str());
        q.push(quantity(
            &format!("t_{event}"),
            &format!("time of `{event}`"),
            "s",
            Measure::EntryTime,
        ));
        for (j, o) in info.outputs.iter().enumerate() {
            let key = format!("{event}_{}", o.name);
            entry.push(key.clone());
            q.push(quantity(
                &key,
                &format!("{} at `{event}`, from rest", o.name),
                &o.unit,
                Measure::AtEntry(Series::Output(j)),
            ));
        }
    }
    let traced = info
        .coordinates
        .iter()
        .enumerate()
        .filter(|(i, _)| !always_frozen(*i))
        .map(|(i, c)| {
            (
                Series::Coordinate(i),
                c.name.to_string(),
                c.name.to_string(),
            )
        })
        .collect();
    Catalogue {
        sweep: q.iter().map(|q| q.key.clone()).collect(),
        sensitivity: peaks.clone(),
        dispersion: if entry.is_empty() {
            peaks.clone()
        } else {
            entry
        },
        heat: peaks,
        joint: Vec::new(),
        quantities: q,
        traced,
        groups: declared_groups(info),
        scatter: Vec::new(),
    }
}

/// The groups of two or more parameters the spec declares (`[[group]]`):
/// (name, members).
fn declared_groups(info: &ModelInfo) -> Vec<(String, Vec<String>)> {
    (info.param_groups.iter())
        .filter(|g| g.members.len() > 1)
        .map(|g| {
            let members = (g.members.iter())
                .filter_map(|&k| info.params.get(k))
                .map(|p| p.name.clone())
                .collect();
            (g.name.clone(), members)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_launcher_gets_its_headlines_and_other_models_their_peaks() {
        let info = &crate::models::launcher::INFO;
        let c = catalogue(info);
        assert_eq!(c.sensitivity.len(), 6);
        assert_eq!(c.dispersion.len(), 5);
        assert_eq!(c.heat[0], "exit_angular_rate");
        assert_eq!(c.groups[0].1, ["c_11", "c_12", "c_21", "c_22"]);
        let q = c.resolve("peak:load_11", info, "--quantity").unwrap();
        let j = info.output_index("load_11").unwrap();
        assert_eq!(q.measure, Measure::Peak(vec![Series::Output(j)]));
        let e = c
            .resolve("peak_tip_deflexion", info, "--quantity")
            .unwrap_err();
        assert!(
            e.to_string()
                .contains("did you mean `peak_tip_deflection`?"),
            "{e}"
        );
        let smd = &crate::models::spring_mass_damper::INFO;
        let c = catalogue(smd);
        assert_eq!(c.sensitivity, ["peak_x"]);
        assert!(c.resolve("entry:x", smd, "--quantity").is_err());
    }

    /// The launcher on a flexible ramp has no `u`: its tip is the beam's
    /// outputs, and the studies get the launcher's headlines and defaults.
    #[test]
    fn the_launcher_on_a_beam_gets_the_launchers_headlines() {
        let (flex, paper) = (
            &crate::models::launcher_flex::INFO,
            &crate::models::launcher::INFO,
        );
        let (c, p) = (catalogue(flex), catalogue(paper));
        let keys = |c: &Catalogue| {
            c.quantities
                .iter()
                .map(|q| q.key.clone())
                .collect::<Vec<_>>()
        };
        assert_eq!(keys(&c), keys(&p));
        assert_eq!(
            (&c.dispersion, &c.sensitivity),
            (&p.dispersion, &p.sensitivity)
        );
        assert_eq!(c.scatter, p.scatter);
        let tip = flex.output_index("tip_deflection").unwrap();
        let q = c
            .resolve("peak_tip_deflection", flex, "--quantity")
            .unwrap();
        assert_eq!(q.measure, Measure::Peak(vec![Series::Output(tip)]));
        assert_eq!(q.unit, "m");
        let rate = c
            .resolve("peak_tip_deflection_rate", flex, "--quantity")
            .unwrap();
        assert_eq!(rate.unit, "m/s");
    }
}
