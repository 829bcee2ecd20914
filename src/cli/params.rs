//! Parameter values from a TOML file and from `--set`, checked against the
//! model's parameter names and the bounds its spec declares (`positive`,
//! `min`, `max`) before anything runs; start values of coordinates from
//! `--initial` and `--initial-rate`.

use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock};

use codegen::spec::Spec;

use anyhow::{anyhow, bail, Context, Result};
use launcher::core::{LaunchOptions, Model, ModelInfo, SimOptions};
use toml::de::{DeTable, DeValue};

use super::args::Assignment;

/// One parameter value and where it came from (for messages).
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    /// Parameter name.
    pub name: String,
    /// Value (finite).
    pub value: f64,
}

/// Reads a flat TOML table `name = number` and checks every name against
/// `info`; errors are `file:line:col: message`.
pub fn read_params_file(path: &Path, info: &ModelInfo) -> Result<Vec<Setting>> {
    let file = path.display().to_string();
    let text =
        std::fs::read_to_string(path).with_context(|| format!("--params: cannot read `{file}`"))?;
    parse_params(&text, &file, info)
}

/// Parses the text of a parameter file named `file` (see [`read_params_file`]).
pub fn parse_params(text: &str, file: &str, info: &ModelInfo) -> Result<Vec<Setting>> {
    let at = |offset: usize| {
        let (line, col) = line_col(text, offset);
        format!("{file}:{line}:{col}")
    };
    let root = DeTable::parse(text).map_err(|e| {
        let msg = e.message().trim().replace('\n', " ");
        anyhow!(
            "{}: TOML syntax error: {msg}",
            at(e.span().map_or(0, |s| s.start))
        )
    })?;
    let mut entries: Vec<_> = root.get_ref().iter().collect();
    entries.sort_by_key(|(k, _)| k.span().start);
    let mut out = Vec::with_capacity(entries.len());
    for (key, value) in entries {
        let name = key.get_ref().to_string();
        let key_at = at(key.span().start);
        check_name(&name, info).map_err(|e| anyhow!("{key_at}: {e}"))?;
        let value_at = at(value.span().start);
        let bounded = |v: f64| check_value(&name, v, info).map_err(|e| anyhow!("{value_at}: {e}"));
        let number = match value.get_ref() {
            DeValue::Integer(i) => {
                let digits = i.as_str().replace('_', "");
                if i.radix() == 10 {
                    digits.parse::<f64>().ok()
                } else {
                    u64::from_str_radix(&digits, i.radix())
                        .ok()
                        .map(|u| u as f64)
                }
            }
            DeValue::Float(f) => f.as_str().replace('_', "").parse::<f64>().ok(),
            other => bail!(
                "{value_at}: parameter `{name}` must be a number, found {}",
                type_name(other)
            ),
        };
        match number {
            Some(v) if v.is_finite() => {
                bounded(v)?;
                out.push(Setting { name, value: v });
            }
            _ => bail!("{value_at}: parameter `{name}` must be a finite number"),
        }
    }
    Ok(out)
}

/// Checks the `--set` names against `info`.
pub fn check_assignments(sets: &[Assignment], info: &ModelInfo) -> Result<Vec<Setting>> {
    sets.iter()
        .map(|a| {
            check_name(&a.name, info)
                .and_then(|()| check_value(&a.name, a.value, info))
                .map_err(|e| anyhow!("--set {}={}: {e}", a.name, a.value))?;
            Ok(Setting {
                name: a.name.clone(),
                value: a.value,
            })
        })
        .collect()
}

/// The specs of models made at run time (`--spec`), by the address of
/// their description.
static RUN_TIME_SPECS: OnceLock<Mutex<Vec<RunTimeSpec>>> = OnceLock::new();

/// The address of a model's description and its spec.
type RunTimeSpec = (usize, Arc<Spec>);

/// Makes `spec` the spec of the model described by `info` for the checks
/// of parameter values (a model derived from a spec file at run time).
pub fn register_spec(info: &'static ModelInfo, spec: Spec) {
    let key = std::ptr::from_ref(info) as usize;
    let mut specs = RUN_TIME_SPECS
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    specs.retain(|(k, _)| *k != key);
    specs.push((key, Arc::new(spec)));
}

/// The spec of the model `info` describes: one registered with
/// [`register_spec`], or the embedded spec of a built-in model.
fn spec_of(info: &ModelInfo) -> Option<Arc<Spec>> {
    let key = std::ptr::from_ref(info) as usize;
    if let Some(specs) = RUN_TIME_SPECS.get() {
        let specs = specs.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, s)) = specs.iter().find(|(k, _)| *k == key) {
            return Some(Arc::clone(s));
        }
    }
    let (_, label, source) = launcher::models::SPECS.iter().find(|s| s.0 == info.name)?;
    codegen::spec::parse(source, label).ok().map(Arc::new)
}

/// `Ok` if `value` may be given to the parameter `name` (its spec's
/// bounds: `positive`, `min`, `max`); else what the spec declares.
pub fn check_value(name: &str, value: f64, info: &ModelInfo) -> std::result::Result<(), String> {
    match spec_of(info) {
        Some(spec) => spec.check_parameter(name, value),
        None => Ok(()),
    }
}

/// `Ok` if `name` is a parameter of the model, else a message with the
/// closest name and the list of known ones (or, for a definition or a
/// coordinate of the spec, why it cannot be set).
pub fn check_name(name: &str, info: &ModelInfo) -> std::result::Result<(), String> {
    if info.params.iter().any(|p| p.name == name) {
        return Ok(());
    }
    if let Some(spec) = spec_of(info) {
        if spec.parameter(name).is_none() && spec.symbol(name).is_some() {
            return spec.check_parameter(name, 0.0);
        }
    }
    let names: Vec<&str> = info.params.iter().map(|p| p.name).collect();
    Err(format!(
        "unknown parameter `{name}` of model `{}`{}; known parameters: {}",
        info.name,
        did_you_mean(name, &names),
        names.join(", ")
    ))
}

/// ` (did you mean `x`?)` for the closest of `candidates`, or nothing when
/// none is close.
pub fn did_you_mean(name: &str, candidates: &[&str]) -> String {
    let lower = name.to_lowercase();
    // Closest first; among equally close names, those that extend `name`.
    let best = candidates
        .iter()
        .map(|c| {
            let cl = c.to_lowercase();
            (
                (
                    codegen::spec::edit_distance(&lower, &cl),
                    !cl.starts_with(&lower),
                ),
                *c,
            )
        })
        .min_by_key(|&(key, _)| key);
    match best {
        Some(((d, _), c)) if d <= 2.max(name.chars().count() / 3) => {
            format!(" (did you mean `{c}`?)")
        }
        _ => String::new(),
    }
}

/// Start values and rates of coordinates (index, value), from `--initial`
/// and `--initial-rate`.
#[derive(Debug, Clone, Default)]
pub struct Starts {
    /// Coordinates held at a start value while the others settle.
    pub q: Vec<(usize, f64)>,
    /// Coordinates started with a rate.
    pub qd: Vec<(usize, f64)>,
}

impl Starts {
    /// `--initial` and `--initial-rate`, checked against the coordinates
    /// of `info`.
    pub fn new(initial: &[Assignment], rates: &[Assignment], info: &ModelInfo) -> Result<Self> {
        Ok(Self {
            q: check_starts("--initial", initial, info)?,
            qd: check_starts("--initial-rate", rates, info)?,
        })
    }

    /// The launch options of `model` with these starts.
    pub fn options<const N: usize, M: Model<N>>(
        &self,
        model: &M,
        sim: SimOptions,
    ) -> LaunchOptions<N> {
        let mut options = LaunchOptions::new(sim);
        for &(i, q) in &self.q {
            options = options.with_start(model, i, q);
        }
        for &(i, qd) in &self.qd {
            options = options.with_start_rate(model, i, qd);
        }
        options
    }
}

/// Checks `--initial` (or `--initial-rate`, named by `option`) against the
/// coordinates of `info`: the index and value of each, in order.
fn check_starts(
    option: &str,
    starts: &[Assignment],
    info: &ModelInfo,
) -> Result<Vec<(usize, f64)>> {
    starts
        .iter()
        .map(|a| {
            let names: Vec<&str> = info.coordinates.iter().map(|c| c.name).collect();
            match names.iter().position(|&c| c == a.name) {
                Some(i) => Ok((i, a.value)),
                None => bail!(
                    "{option} {}={}: unknown coordinate `{}` of model `{}`{}; its coordinates: {}",
                    a.name,
                    a.value,
                    a.name,
                    info.name,
                    did_you_mean(&a.name, &names),
                    names.join(", ")
                ),
            }
        })
        .collect()
}

/// 1-based line and column (in characters) of byte `offset` in `text`.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while offset > 0 && !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, text[start..offset].chars().count() + 1)
}

fn type_name(v: &DeValue<'_>) -> &'static str {
    match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) => "an integer",
        DeValue::Float(_) => "a float",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a datetime",
        DeValue::Array(_) => "an array",
        DeValue::Table(_) => "a table",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info() -> &'static ModelInfo {
        &launcher::models::pendulum::INFO
    }

    #[test]
    fn file_values_and_errors() {
        let s = parse_params("m = 2\nl = 1.5\n", "p.toml", info()).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!((s[0].name.as_str(), s[0].value), ("m", 2.0));
        let e = parse_params("m = 2\nl = \"x\"\n", "p.toml", info()).unwrap_err();
        assert!(e
            .to_string()
            .starts_with("p.toml:2:5: parameter `l` must be a number"));
        let e = parse_params("mm = 2\n", "p.toml", info()).unwrap_err();
        assert!(e.to_string().contains("did you mean `m`?"), "{e}");
        let e = parse_params("m = \n", "p.toml", info()).unwrap_err();
        assert!(e.to_string().starts_with("p.toml:1:"), "{e}");
        let e = parse_params("m = inf\n", "p.toml", info()).unwrap_err();
        assert!(e.to_string().contains("finite"), "{e}");
    }

    #[test]
    fn distances() {
        assert_eq!(codegen::spec::edit_distance("c_1", "c_11"), 1);
        assert_eq!(codegen::spec::edit_distance("", "ab"), 2);
        assert_eq!(did_you_mean("zzzzzz", &["m", "l"]), "");
        assert_eq!(
            did_you_mean("c_1", &["m_1", "c_11", "c_12"]),
            " (did you mean `c_11`?)"
        );
    }
}
