//! `launcher.batch`: many launches of one model, one per parameter set, in
//! parallel on every core (rayon) with the GIL released, the numbers of
//! each launch returned as numpy arrays.
//!
//! Each launch is the library's scenario (`launcher::scenario::run`, what
//! `launcher simulate` runs) on a working copy of the model, with no rows
//! kept; its numbers are the scenario's results (`scenario::results`):
//! the time of the event into the last phase and the exit quantities (the
//! speeds and the rocket's disturbances from rest, as `summary.json`'s
//! `exit`), and the peak of every coordinate, rate and output from rest
//! (the signed value of largest magnitude on the output grid, with its
//! time, as `summary.json`'s `peaks`). Beside them, the quantities of the
//! program's studies (`launcher::study`: the same observer in the same
//! launch, so the numbers of `launcher sweep` and `launcher dispersion`
//! for the same parameters, bit for bit). Every value of every set is
//! checked against the spec's bounds before the first launch; the first
//! launch that fails, in the order of the sets, raises with its set.

use launcher::core::{final_phase, Model as CoreModel};
use launcher::scenario::{self, results, Scenario};
use launcher::study::probe::{Plan, Probe};
use launcher::study::quantity::{catalogue, Measure, Quantity};
use launcher_embed::{Error, ErrorKind};
use numpy::PyArray1;
use pyo3::exceptions::{PyKeyError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;

use crate::{py_err, Options};

/// The parameter sets of `params`: a dict of `name: values` (a sequence,
/// or a number that every set shares; every sequence of one length) or a
/// list of dicts `name: number`.
fn parameter_sets(params: &Bound<'_, PyAny>) -> PyResult<Vec<Vec<(String, f64)>>> {
    if let Ok(list) = params.cast::<PyList>() {
        return list
            .iter()
            .enumerate()
            .map(|(k, d)| {
                let d = d.cast::<PyDict>().map_err(|_| {
                    PyValueError::new_err(format!(
                        "params[{k}]: expected a dict of parameter values, got {d}"
                    ))
                })?;
                d.iter()
                    .map(|(n, v)| {
                        let name: String = n.extract()?;
                        let value: f64 = v.extract().map_err(|_| {
                            PyValueError::new_err(format!(
                                "params[{k}]: parameter `{name}`: expected a number, got {v}"
                            ))
                        })?;
                        Ok((name, value))
                    })
                    .collect()
            })
            .collect();
    }
    let d = params.cast::<PyDict>().map_err(|_| {
        PyValueError::new_err(
            "params: expected a dict of parameter values (`{\"m_r\": [60, 66, 72]}`) or a list \
             of dicts",
        )
    })?;
    let mut columns: Vec<(String, Option<Vec<f64>>, f64)> = Vec::new();
    let mut len: Option<(usize, String)> = None;
    for (n, v) in d.iter() {
        let name: String = n.extract()?;
        if let Ok(x) = v.extract::<f64>() {
            columns.push((name, None, x));
            continue;
        }
        let values: Vec<f64> = v.extract().map_err(|_| {
            PyValueError::new_err(format!(
                "params[{name:?}]: expected a number or a sequence of numbers, got {v}"
            ))
        })?;
        match &len {
            Some((l, first)) if *l != values.len() => {
                return Err(PyValueError::new_err(format!(
                    "params[{name:?}]: {} values, but params[{first:?}] has {l}: every sequence \
                     gives one value per launch",
                    values.len()
                )))
            }
            Some(_) => {}
            None => len = Some((values.len(), name.clone())),
        }
        columns.push((name, Some(values), 0.0));
    }
    let n = len.map_or(1, |(l, _)| l);
    Ok((0..n)
        .map(|k| {
            columns
                .iter()
                .map(|(name, values, x)| (name.clone(), values.as_ref().map_or(*x, |v| v[k])))
                .collect()
        })
        .collect())
}

/// The numbers of one launch: the exit time and quantities (`None`
/// without the event into the last phase), and the peaks from rest of
/// every coordinate, rate and output with their times, in the order of
/// [`peak_keys`].
struct Numbers {
    t_exit: f64,
    exit: Option<Vec<(String, f64)>>,
    peaks: Vec<f64>,
    /// The studies' quantities: (value, time) of each.
    study: Vec<(f64, f64)>,
}

impl Numbers {
    fn of(run: &scenario::Run, probe: &Probe<'_>, quantities: &[Quantity]) -> Self {
        let exit = results::exit(run);
        let p = results::peaks(run);
        let mut peaks = Vec::new();
        for peak in p
            .coordinates_from_rest
            .iter()
            .chain(&p.rates)
            .chain(&p.outputs_from_rest)
        {
            let (value, t) = signed_peak(peak);
            peaks.push(value);
            peaks.push(t);
        }
        Self {
            t_exit: exit.as_ref().map_or(f64::NAN, |e| e.t),
            exit: exit.map(|e| {
                (e.speeds.iter().chain(&e.disturbances))
                    .map(|q| (format!("exit_{}", q.name), q.value))
                    .collect()
            }),
            peaks,
            study: quantities.iter().map(|q| probe.measure(q)).collect(),
        }
    }
}

/// The studies' quantities with `keys` (`None`: the sweep's defaults, every
/// quantity of the model's catalogue; an empty list: none), as
/// `--quantity` takes them.
fn study_quantities(model: &CoreModel, keys: Option<Vec<String>>) -> PyResult<Vec<Quantity>> {
    let info = model.info();
    let cat = catalogue(info);
    let chosen = match keys {
        Some(k) if k.is_empty() => return Ok(Vec::new()),
        Some(k) => cat.select(&k, &[], info, "quantities"),
        None => cat.select(&[], &cat.sweep, info, "quantities"),
    };
    chosen.map_err(|e| PyValueError::new_err(e.to_string()))
}

/// The signed value of largest magnitude of a peak, and its time.
fn signed_peak(p: &results::Peak) -> (f64, f64) {
    if p.max.abs() >= p.min.abs() {
        (p.max, p.t_max)
    } else {
        (p.min, p.t_min)
    }
}

/// `peak_NAME` and `t_peak_NAME` for every coordinate, rate (`NAME_rate`)
/// and output of the model (an output with a coordinate's name:
/// `peak_output_NAME`), in the order of [`Numbers::peaks`].
fn peak_keys(model: &CoreModel) -> Vec<String> {
    let info = model.info();
    let mut names: Vec<String> = info.coordinates.iter().map(|c| c.name.clone()).collect();
    names.extend(info.coordinates.iter().map(|c| format!("{}_rate", c.name)));
    for o in &info.outputs {
        if names.contains(&o.name) {
            names.push(format!("output_{}", o.name));
        } else {
            names.push(o.name.clone());
        }
    }
    names
        .into_iter()
        .flat_map(|n| [format!("peak_{n}"), format!("t_peak_{n}")])
        .collect()
}

/// Runs the launch scenario of `launcher simulate` once per parameter set,
/// in parallel on `threads` threads (default: every core) without holding
/// the GIL, and returns a dict of numpy arrays, one value per set: each
/// parameter of the sets, `t_exit`, `exit_NAME` (the exit quantities),
/// `peak_NAME` and `t_peak_NAME` of every coordinate, rate (`NAME_rate`)
/// and output, from rest; and the quantities of the program's studies
/// under their keys (`quantities`: the keys of `launcher sweep
/// --quantity`, `peak:NAME` and `entry:NAME` too; default: every quantity
/// of the model's catalogue, the sweep's; `[]`: none), each peak's time as
/// `KEY_t`, the numbers of the studies' CSV files bit for bit. A study's
/// key that the summary's numbers also use holds the study's number.
///
/// `params` is a dict of `name: values` (`{"b_cil": [1e5, 2e5], "m_r":
/// 66}`: a sequence gives one value per launch, a number is shared) or a
/// list of dicts. A value outside the spec's bounds raises ValueError
/// naming the set before anything runs; a launch that fails raises
/// RuntimeError naming its set.
#[pyfunction]
#[pyo3(signature = (model = "launcher", params = None, *, quantities = None, threads = None, free_time = None, rtol = None, atol = None, output_dt = None, max_time = None, max_steps = None))]
pub fn batch<'py>(
    py: Python<'py>,
    model: &str,
    params: Option<&Bound<'py, PyAny>>,
    quantities: Option<Vec<String>>,
    threads: Option<usize>,
    free_time: Option<f64>,
    rtol: Option<f64>,
    atol: Option<f64>,
    output_dt: Option<f64>,
    max_time: Option<f64>,
    max_steps: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let template = launcher_embed::open(model).map_err(py_err)?;
    let quantities = study_quantities(&template, quantities)?;
    // What the studies' probe follows: as `launcher sweep` (no traces).
    let plan = Plan::new(&quantities, final_phase(template.info()), Vec::new(), 2);
    let sets = match params {
        Some(p) => parameter_sets(p)?,
        None => vec![Vec::new()],
    };
    // Every value checked before the first launch.
    let mut scratch = template.clone();
    for (k, set) in sets.iter().enumerate() {
        scratch.clone_from(&template);
        scratch
            .set_params(set.iter().map(|(n, v)| (n.as_str(), *v)))
            .map_err(|e| {
                // As everywhere in the module: an unknown name is a KeyError.
                let e: Error = e.into();
                let text = format!("parameter set {k}: {e}");
                match e.kind() {
                    ErrorKind::UnknownName => PyKeyError::new_err(text),
                    _ => PyValueError::new_err(text),
                }
            })?;
    }
    let base = Options {
        free_time,
        max_time,
        rtol,
        atol,
        output_dt,
        max_rows: None,
        max_steps,
    }
    .scenario(Vec::new());
    base.validate()
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start the threads: {e}")))?;
    // A spec model's native code for a launch, made on the pool before
    // the first launch (as the program's studies do).
    if let Some(c) = launcher::spec_model::compiled(&template) {
        py.detach(|| pool.install(|| c.compile_launch()));
    }
    let runs: Vec<Result<Numbers, String>> = py.detach(|| {
        pool.install(|| {
            sets.par_iter()
                .map_init(
                    || template.clone(),
                    |m: &mut CoreModel, set| {
                        m.clone_from(&template);
                        let sc = Scenario {
                            settings: set.clone(),
                            ..base.clone()
                        };
                        let mut probe = Probe::new(&plan);
                        scenario::run(m, &sc, &mut probe)
                            .map(|run| Numbers::of(&run, &probe, &quantities))
                            .map_err(|e| e.to_string())
                    },
                )
                .collect()
        })
    });
    let mut numbers = Vec::with_capacity(runs.len());
    for (k, r) in runs.into_iter().enumerate() {
        numbers.push(r.map_err(|e| {
            let set: Vec<String> = sets[k].iter().map(|(n, v)| format!("{n} = {v}")).collect();
            PyRuntimeError::new_err(format!("launch {k} ({}): {e}", set.join(", ")))
        })?);
    }
    let out = PyDict::new(py);
    let mut names: Vec<String> = Vec::new();
    for set in &sets {
        for (n, _) in set {
            if !names.contains(n) {
                names.push(n.clone());
            }
        }
    }
    for n in names {
        let values: Vec<f64> = sets
            .iter()
            .map(|set| {
                set.iter()
                    .find(|(m, _)| *m == n)
                    .map_or_else(|| template.param(&n).unwrap_or(f64::NAN), |(_, v)| *v)
            })
            .collect();
        out.set_item(&n, PyArray1::from_vec(py, values))?;
    }
    let column =
        |f: &dyn Fn(&Numbers) -> f64| PyArray1::from_vec(py, numbers.iter().map(f).collect());
    out.set_item("t_exit", column(&|n| n.t_exit))?;
    // The exit quantities' names from the first launch that left; NaN for
    // a launch that did not.
    if let Some(exit) = numbers.iter().find_map(|n| n.exit.as_ref()) {
        for (j, (name, _)) in exit.iter().enumerate() {
            out.set_item(
                name,
                column(&|n| n.exit.as_ref().map_or(f64::NAN, |e| e[j].1)),
            )?;
        }
    }
    for (j, name) in peak_keys(&template).iter().enumerate() {
        out.set_item(name, column(&|n| n.peaks[j]))?;
    }
    // The studies' quantities last: on a shared key, the study's number.
    for (j, q) in quantities.iter().enumerate() {
        out.set_item(&q.key, column(&|n| n.study[j].0))?;
        if matches!(q.measure, Measure::Peak(_)) {
            out.set_item(format!("{}_t", q.key), column(&|n| n.study[j].1))?;
        }
    }
    Ok(out)
}
