//! `import launcher`: the generated models and the launch scenario for
//! Python, with numpy arrays.
//!
//! ```python
//! import launcher
//! launcher.models()                      # ['cart_pole', ..., 'launcher', ...]
//! run = launcher.launch("launcher", b_cil=2e5, m_r=60)
//! run.time, run["tip_deflection"]        # numpy arrays
//! run.summary["transition"]["t"]         # exit time [s]
//! m = launcher.Model("launcher")
//! A, S = m.mass_matrix_rhs(q, qd, t=0.0)
//! ```
//!
//! Everything goes through `launcher_embed`: the model as a
//! `DynModel`, the launch as `DynModel::launch`.

use launcher_embed::{builtin, builtin_names, DynModel, Error, Launch, LaunchOptions, Peak};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyKeyError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// A vector and a vector, as numpy arrays.
type Pair1<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);
/// A matrix and a vector, as numpy arrays.
type Pair2<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// The Python exception for an error of the model or the run.
fn py_err(e: Error) -> PyErr {
    match e {
        Error::UnknownModel { .. }
        | Error::UnknownParameter { .. }
        | Error::UnknownSeries { .. } => PyKeyError::new_err(e.to_string()),
        Error::Length { .. } | Error::Invalid { .. } | Error::Spec(_) => {
            PyValueError::new_err(e.to_string())
        }
        Error::Equilibrium { .. } | Error::Numeric(_) => PyRuntimeError::new_err(e.to_string()),
    }
}

/// Names of the built-in models.
#[pyfunction]
fn models() -> Vec<&'static str> {
    builtin_names().to_vec()
}

/// A model: parameters, phases, and its equations `A(q) q'' = S(q, q', t)`
/// evaluated at any state.
#[pyclass(module = "launcher")]
struct Model {
    inner: Box<dyn DynModel>,
}

impl Model {
    fn vec(&self, what: &'static str, v: Vec<f64>) -> PyResult<Vec<f64>> {
        if v.len() == self.inner.n() {
            Ok(v)
        } else {
            Err(py_err(Error::Length {
                what,
                expected: self.inner.n(),
                got: v.len(),
            }))
        }
    }
    fn set_all(&mut self, params: &[(String, f64)]) -> PyResult<()> {
        for (name, value) in params {
            self.inner.set_param(name, *value).map_err(py_err)?;
        }
        Ok(())
    }
}

/// The `(name, value)` items of a dict of parameters, in order.
fn pairs(d: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, f64)>> {
    let Some(d) = d else { return Ok(Vec::new()) };
    d.iter()
        .map(|(k, v)| {
            let name: String = k.extract()?;
            let value: f64 = v.extract().map_err(|_| {
                PyValueError::new_err(format!("parameter `{name}`: expected a number, got {v}"))
            })?;
            Ok((name, value))
        })
        .collect()
}

/// `{name: value}` of `names` and `values`.
fn named<'py>(
    py: Python<'py>,
    names: impl Iterator<Item = &'static str>,
    values: &[f64],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (n, v) in names.zip(values) {
        d.set_item(n, v)?;
    }
    Ok(d)
}

#[pymethods]
impl Model {
    /// A fresh built-in model (default parameters, first phase).
    #[new]
    #[pyo3(signature = (name = "launcher"))]
    fn new(name: &str) -> PyResult<Self> {
        Ok(Self {
            inner: builtin(name).map_err(py_err)?,
        })
    }

    /// The model of a spec file, derived in-process (no code generated or
    /// compiled; what the generated code of the same spec computes, bit for
    /// bit). A malformed spec raises ValueError with every error as
    /// `file:line:col: message`.
    #[staticmethod]
    fn from_spec(path: std::path::PathBuf) -> PyResult<Self> {
        let text = std::fs::read_to_string(&path)
            .map_err(|e| PyValueError::new_err(format!("cannot read `{}`: {e}", path.display())))?;
        Self::from_source(&text, &path.display().to_string())
    }

    /// The model of the spec `text`, derived in-process; `label` names the
    /// text in error messages (its file stem is the model's name unless
    /// the spec sets `[model] name`).
    #[staticmethod]
    #[pyo3(signature = (text, label = "spec.toml"))]
    fn from_source(text: &str, label: &str) -> PyResult<Self> {
        Ok(Self {
            inner: launcher_embed::spec::from_source(text, label).map_err(py_err)?,
        })
    }

    /// Model name.
    #[getter]
    fn name(&self) -> &'static str {
        self.inner.info().name
    }

    /// One-line description.
    #[getter]
    fn description(&self) -> &'static str {
        self.inner.info().description
    }

    /// Number of generalized coordinates.
    #[getter]
    fn n(&self) -> usize {
        self.inner.n()
    }

    /// The coordinates: name, unit, description.
    #[getter]
    fn coordinates<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        for c in self.inner.info().coordinates {
            let d = PyDict::new(py);
            d.set_item("name", c.name)?;
            d.set_item("unit", c.unit)?;
            d.set_item("description", c.description)?;
            l.append(d)?;
        }
        Ok(l)
    }

    /// The outputs: name, unit, description.
    #[getter]
    fn outputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        for o in self.inner.info().outputs {
            let d = PyDict::new(py);
            d.set_item("name", o.name)?;
            d.set_item("unit", o.unit)?;
            d.set_item("description", o.description)?;
            l.append(d)?;
        }
        Ok(l)
    }

    /// The phases: name, description, frozen coordinates.
    #[getter]
    fn phases<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let info = self.inner.info();
        let l = PyList::empty(py);
        for p in info.phases {
            let d = PyDict::new(py);
            d.set_item("name", p.name)?;
            d.set_item("description", p.description)?;
            let frozen: Vec<&str> = p.frozen.iter().map(|&i| info.coordinates[i].name).collect();
            d.set_item("frozen", frozen)?;
            l.append(d)?;
        }
        Ok(l)
    }

    /// The parameters: name, value, default, unit, description.
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        for p in self.inner.info().params {
            let d = PyDict::new(py);
            d.set_item("name", p.name)?;
            d.set_item("value", self.inner.param(p.name))?;
            d.set_item("default", p.default)?;
            d.set_item("unit", p.unit)?;
            d.set_item("description", p.description)?;
            l.append(d)?;
        }
        Ok(l)
    }

    /// The value of parameter `name`.
    fn __getitem__(&self, name: &str) -> PyResult<f64> {
        self.inner.param(name).ok_or_else(|| {
            py_err(Error::UnknownParameter {
                model: self.inner.info().name,
                name: name.to_string(),
                known: self
                    .inner
                    .info()
                    .params
                    .iter()
                    .map(|p| p.name)
                    .collect::<Vec<_>>()
                    .join(", "),
            })
        })
    }

    /// Sets parameter `name`.
    fn __setitem__(&mut self, name: &str, value: f64) -> PyResult<()> {
        self.inner.set_param(name, value).map_err(py_err)
    }

    /// Sets parameters by keyword: `m.set(b_cil=2e5, m_r=60)`.
    #[pyo3(signature = (**params))]
    fn set(&mut self, params: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        self.set_all(&pairs(params)?)
    }

    /// The current phase (its name); set it by name or index.
    #[getter]
    fn get_phase(&self) -> &'static str {
        let info = self.inner.info();
        info.phases
            .get(self.inner.phase())
            .map_or("main", |p| p.name)
    }

    #[setter]
    fn set_phase(&mut self, phase: &Bound<'_, PyAny>) -> PyResult<()> {
        let info = self.inner.info();
        let index = if let Ok(i) = phase.extract::<usize>() {
            i
        } else {
            let name: String = phase.extract()?;
            info.phase_index(&name).ok_or_else(|| {
                let known: Vec<&str> = info.phases.iter().map(|p| p.name).collect();
                PyKeyError::new_err(format!(
                    "unknown phase `{name}` (the model has: {})",
                    known.join(", ")
                ))
            })?
        };
        self.inner.set_phase(index).map_err(py_err)
    }

    /// The spec's initial guess of the coordinates and its initial rates.
    fn initial_state<'py>(&self, py: Python<'py>) -> PyResult<Pair1<'py>> {
        let n = self.inner.n();
        let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
        self.inner.initial_state(&mut q, &mut qd).map_err(py_err)?;
        Ok((PyArray1::from_vec(py, q), PyArray1::from_vec(py, qd)))
    }

    /// Mass matrix `A` (n x n) and right-hand side `S` (n) at `(t, q, q')`
    /// in the current phase.
    #[pyo3(signature = (q, qd, t = 0.0))]
    fn mass_matrix_rhs<'py>(
        &self,
        py: Python<'py>,
        q: Vec<f64>,
        qd: Vec<f64>,
        t: f64,
    ) -> PyResult<Pair2<'py>> {
        let (q, qd) = (self.vec("q", q)?, self.vec("qd", qd)?);
        let n = self.inner.n();
        let (mut a, mut s) = (vec![0.0; n * n], vec![0.0; n]);
        self.inner
            .mass_matrix_rhs(t, &q, &qd, &mut a, &mut s)
            .map_err(py_err)?;
        Ok((
            PyArray1::from_vec(py, a).reshape([n, n])?,
            PyArray1::from_vec(py, s),
        ))
    }

    /// Accelerations `q''` from `A q'' = S`.
    #[pyo3(signature = (q, qd, t = 0.0))]
    fn accelerations<'py>(
        &self,
        py: Python<'py>,
        q: Vec<f64>,
        qd: Vec<f64>,
        t: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, qd) = (self.vec("q", q)?, self.vec("qd", qd)?);
        let mut x = vec![0.0; self.inner.n()];
        self.inner
            .accelerations(t, &q, &qd, &mut x)
            .map_err(py_err)?;
        Ok(PyArray1::from_vec(py, x))
    }

    /// The outputs at `(t, q, q')`, by name.
    #[pyo3(signature = (q, qd, t = 0.0))]
    fn outputs_at<'py>(
        &self,
        py: Python<'py>,
        q: Vec<f64>,
        qd: Vec<f64>,
        t: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (q, qd) = (self.vec("q", q)?, self.vec("qd", qd)?);
        let mut out = vec![0.0; self.inner.n_outputs()];
        self.inner.outputs(t, &q, &qd, &mut out).map_err(py_err)?;
        named(py, self.inner.info().outputs.iter().map(|o| o.name), &out)
    }

    /// The event functions at `(t, q, q')`, by name.
    #[pyo3(signature = (q, qd, t = 0.0))]
    fn events_at<'py>(
        &self,
        py: Python<'py>,
        q: Vec<f64>,
        qd: Vec<f64>,
        t: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (q, qd) = (self.vec("q", q)?, self.vec("qd", qd)?);
        let mut out = vec![0.0; self.inner.n_events()];
        self.inner.events(t, &q, &qd, &mut out).map_err(py_err)?;
        named(py, self.inner.info().events.iter().map(|e| e.name), &out)
    }

    /// Kinetic and potential energy `(T, V)`.
    #[pyo3(signature = (q, qd, t = 0.0))]
    fn energies(&self, q: Vec<f64>, qd: Vec<f64>, t: f64) -> PyResult<(f64, f64)> {
        let (q, qd) = (self.vec("q", q)?, self.vec("qd", qd)?);
        self.inner.energies(t, &q, &qd).map_err(py_err)
    }

    /// Static equilibrium in the current phase (from the spec's initial
    /// guess unless `q_guess` is given).
    #[pyo3(signature = (q_guess = None, t = 0.0))]
    fn equilibrium<'py>(
        &self,
        py: Python<'py>,
        q_guess: Option<Vec<f64>>,
        t: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.inner.n();
        let guess = match q_guess {
            Some(g) => self.vec("q_guess", g)?,
            None => {
                let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
                self.inner.initial_state(&mut q, &mut qd).map_err(py_err)?;
                q
            }
        };
        let mut q = vec![0.0; n];
        self.inner.equilibrium(t, &guess, &mut q).map_err(py_err)?;
        Ok(PyArray1::from_vec(py, q))
    }

    /// Runs the launch scenario with the current parameters (see
    /// `launcher.launch`).
    #[pyo3(signature = (*, free_time = 1.0, rtol = 1e-9, atol = 1e-12, output_dt = 1e-3, max_time = 60.0))]
    fn launch(
        &mut self,
        py: Python<'_>,
        free_time: f64,
        rtol: f64,
        atol: f64,
        output_dt: f64,
        max_time: f64,
    ) -> PyResult<Run> {
        let opts = LaunchOptions {
            rtol,
            atol,
            output_dt,
            free_time,
            max_time,
        };
        let run = py.detach(|| self.inner.launch(&opts)).map_err(py_err)?;
        Run::new(py, run)
    }

    fn __repr__(&self) -> String {
        let info = self.inner.info();
        format!(
            "launcher.Model({:?}: {} coordinates, {} parameters, phases {:?})",
            info.name,
            self.inner.n(),
            info.params.len(),
            info.phases.iter().map(|p| p.name).collect::<Vec<_>>()
        )
    }
}

/// The result of a launch: time series as numpy arrays and a summary dict.
#[pyclass(module = "launcher")]
struct Run {
    /// Time of each row [s].
    #[pyo3(get)]
    time: Py<PyArray1<f64>>,
    /// Coordinates (raw), rows x n.
    #[pyo3(get)]
    q: Py<PyArray2<f64>>,
    /// Rates, rows x n.
    #[pyo3(get)]
    qd: Py<PyArray2<f64>>,
    /// Phase index of each row.
    #[pyo3(get)]
    phase: Py<PyArray1<usize>>,
    /// `{name: array}` of the coordinates (raw).
    #[pyo3(get)]
    coordinates: Py<PyDict>,
    /// `{name: array}` of the rates.
    #[pyo3(get)]
    rates: Py<PyDict>,
    /// `{name: array}` of the outputs.
    #[pyo3(get)]
    outputs: Py<PyDict>,
    /// Events, end, rest state, frequencies, peaks, counters.
    #[pyo3(get)]
    summary: Py<PyDict>,
    launch: Launch,
}

fn peak_dict<'py>(py: Python<'py>, p: &Peak) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("peak_abs", p.peak_abs)?;
    d.set_item("t_peak", p.t_peak)?;
    d.set_item("min", p.min)?;
    d.set_item("t_min", p.t_min)?;
    d.set_item("max", p.max)?;
    d.set_item("t_max", p.t_max)?;
    d.set_item("rest", p.rest)?;
    Ok(d)
}

impl Run {
    fn new(py: Python<'_>, run: Launch) -> PyResult<Self> {
        let info = run.info;
        let (rows, n) = (run.rows(), run.n());
        let array = |v: Vec<f64>| PyArray1::from_vec(py, v);
        let series = |names: Vec<&'static str>, f: &dyn Fn(usize) -> Vec<f64>| {
            let d = PyDict::new(py);
            for (i, name) in names.into_iter().enumerate() {
                d.set_item(name, array(f(i)))?;
            }
            Ok::<_, PyErr>(d.unbind())
        };
        let coord_names: Vec<&str> = info.coordinates.iter().map(|c| c.name).collect();
        let output_names: Vec<&str> = info.outputs.iter().map(|o| o.name).collect();
        let coordinates = series(coord_names.clone(), &|i| run.coordinate(i).collect())?;
        let rates = series(coord_names.clone(), &|i| run.rate(i).collect())?;
        let outputs = series(output_names.clone(), &|j| run.output(j).collect())?;

        let s = PyDict::new(py);
        s.set_item("model", info.name)?;
        s.set_item("t_end", run.t_end)?;
        s.set_item("end_rule", &run.end_rule)?;
        s.set_item("warnings", &run.warnings)?;
        let params = PyDict::new(py);
        for (name, v) in &run.params {
            params.set_item(name, v)?;
        }
        s.set_item("params", params)?;
        s.set_item("rest", named(py, coord_names.iter().copied(), &run.rest)?)?;
        s.set_item("rest_residual", run.rest_residual)?;
        s.set_item(
            "rest_outputs",
            named(py, output_names.iter().copied(), &run.rest_outputs)?,
        )?;
        match &run.frequencies_hz {
            Ok(f) => s.set_item("frequencies_hz", f)?,
            Err(e) => s.set_item("frequencies_hz", format!("not available: {e}"))?,
        }
        let phase_name = |p: usize| info.phases.get(p).map_or("main", |p| p.name);
        let events = PyList::empty(py);
        for e in &run.events {
            let d = PyDict::new(py);
            d.set_item("name", e.name)?;
            d.set_item("t", e.t)?;
            d.set_item("from", phase_name(e.phase_before))?;
            d.set_item("to", phase_name(e.phase_after))?;
            d.set_item(
                "outputs",
                named(py, output_names.iter().copied(), &e.outputs_before)?,
            )?;
            events.append(d)?;
        }
        s.set_item("events", events)?;
        match run.transition_event() {
            Some(e) => {
                let d = PyDict::new(py);
                d.set_item("event", e.name)?;
                d.set_item("t", e.t)?;
                d.set_item("phase", phase_name(e.phase_after))?;
                d.set_item(
                    "outputs",
                    named(py, output_names.iter().copied(), &e.outputs_before)?,
                )?;
                s.set_item("transition", d)?;
            }
            None => s.set_item("transition", py.None())?,
        }
        let peaks = run.peaks();
        let pd = PyDict::new(py);
        for (key, list, names) in [
            (
                "coordinates_from_rest",
                &peaks.coordinates_from_rest,
                &coord_names,
            ),
            ("rates", &peaks.rates, &coord_names),
            ("outputs", &peaks.outputs, &output_names),
            ("outputs_from_rest", &peaks.outputs_from_rest, &output_names),
        ] {
            let d = PyDict::new(py);
            for (name, p) in names.iter().zip(list) {
                d.set_item(name, peak_dict(py, p)?)?;
            }
            pd.set_item(key, d)?;
        }
        s.set_item("peaks", pd)?;
        let st = PyDict::new(py);
        st.set_item("steps", run.stats.steps)?;
        st.set_item("rejected_steps", run.stats.rejected_steps)?;
        st.set_item("rhs_evaluations", run.stats.rhs_evaluations)?;
        st.set_item("rows", rows)?;
        s.set_item("stats", st)?;

        Ok(Self {
            time: array(run.times.clone()).unbind(),
            q: array(run.q.clone()).reshape([rows, n])?.unbind(),
            qd: array(run.qd.clone()).reshape([rows, n])?.unbind(),
            phase: PyArray1::from_vec(py, run.phases.clone()).unbind(),
            coordinates,
            rates,
            outputs,
            summary: s.unbind(),
            launch: run,
        })
    }
}

#[pymethods]
impl Run {
    /// The series `name`: a coordinate (raw), `der(NAME)` for a rate, or an
    /// output.
    fn __getitem__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_vec(
            py,
            self.launch.series(name).map_err(py_err)?,
        ))
    }

    /// Number of rows.
    fn __len__(&self) -> usize {
        self.launch.rows()
    }

    fn __repr__(&self) -> String {
        let l = &self.launch;
        format!(
            "launcher.Run({:?}: {} rows to t = {} s, events {:?})",
            l.info.name,
            l.rows(),
            l.t_end,
            l.events.iter().map(|e| (e.name, e.t)).collect::<Vec<_>>()
        )
    }
}

/// Runs the launch scenario of `model`: the parameters given (in `params`
/// or as keywords), the static equilibrium in the first phase, a run from
/// rest that ends `free_time` after the model enters its last phase.
#[pyfunction]
#[pyo3(signature = (model = "launcher", params = None, *, free_time = 1.0, rtol = 1e-9, atol = 1e-12, output_dt = 1e-3, max_time = 60.0, **kwargs))]
fn launch(
    py: Python<'_>,
    model: &str,
    params: Option<&Bound<'_, PyDict>>,
    free_time: f64,
    rtol: f64,
    atol: f64,
    output_dt: f64,
    max_time: f64,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Run> {
    let mut m = Model::new(model)?;
    m.set_all(&pairs(params)?)?;
    m.set_all(&pairs(kwargs)?)?;
    m.launch(py, free_time, rtol, atol, output_dt, max_time)
}

/// Launch dynamics of a rocket launcher on a vehicle: the generated models
/// and the launch scenario.
#[pymodule]
#[pyo3(name = "launcher")]
fn launcher_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(models, m)?)?;
    m.add_function(wrap_pyfunction!(launch, m)?)?;
    m.add_class::<Model>()?;
    m.add_class::<Run>()?;
    Ok(())
}
