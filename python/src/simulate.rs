//! `simulate(scenario, overrides)`: the `iivs simulate` run, returning its summary and its
//! trajectory instead of writing files.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use iivs::sim::scenario::AnyScenario;
use iivs::sim::{self, RunControl, Scenario};
use numpy::PyArray1;
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use crate::errors;

/// A Python value as a TOML value: bool, int, float, str, list/tuple (and NumPy arrays, through
/// `tolist()`), dict with str keys.
pub fn toml_value(x: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if x.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(x.extract()?));
    }
    if x.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(x.extract()?));
    }
    if x.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(x.extract()?));
    }
    if x.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(x.extract()?));
    }
    if let Ok(d) = x.cast::<PyDict>() {
        let mut t = toml::map::Map::new();
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| errors::value(format!("dict keys must be str, got {k}")))?;
            t.insert(key, toml_value(&v)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if x.is_instance_of::<PyList>() || x.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = x.try_iter()?.collect::<PyResult<_>>()?;
        return Ok(toml::Value::Array(
            items.iter().map(toml_value).collect::<PyResult<_>>()?,
        ));
    }
    // NumPy arrays and scalars.
    if x.hasattr("tolist")? {
        let plain = x.call_method0("tolist")?;
        if !plain.is(x) {
            return toml_value(&plain);
        }
    }
    Err(errors::value(format!(
        "cannot express {} as a TOML value (bool, int, float, str, list, dict)",
        x.repr()?
    )))
}

/// `overrides` as the CLI's `--set KEY=VALUE` strings.
fn sets(overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<String>> {
    let mut out = Vec::new();
    if let Some(d) = overrides {
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| errors::value(format!("override keys must be str, got {k}")))?;
            out.push(format!("{key}={}", toml_value(&v)?));
        }
    }
    Ok(out)
}

/// The scenario: None (the embedded Section V scenario), a path (str or os.PathLike) to a TOML
/// file, or TOML text: a str that is not an existing file and holds a newline, a `=` or a `[`
/// (which no scenario file name needs) is text, and its TOML errors are `ScenarioError`s (a
/// one-line text was taken for a path: FileNotFoundError).
pub fn load_scenario(
    scenario: Option<&Bound<'_, PyAny>>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<Scenario> {
    let sets = sets(overrides)?;
    let Some(x) = scenario else {
        return Scenario::load(None, &sets).map_err(errors::scenario);
    };
    if let Ok(text) = x.cast::<PyString>() {
        let text = text.to_str()?;
        let path = PathBuf::from(text);
        if text.contains(['\n', '=', '[']) && !path.is_file() {
            return Scenario::parse(text, "scenario text", &sets).map_err(errors::scenario);
        }
        return Scenario::load(Some(&path), &sets).map_err(errors::scenario);
    }
    let path: PathBuf = x.extract().map_err(|_| {
        errors::value("scenario must be None, a path (str or os.PathLike) or TOML text")
    })?;
    Scenario::load(Some(&path), &sets).map_err(errors::scenario)
}

/// [`load_scenario`] of either path: two joints, or three or more (a k-joint scenario).
pub(crate) fn load_any_scenario(
    scenario: Option<&Bound<'_, PyAny>>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<AnyScenario> {
    let sets = sets(overrides)?;
    let Some(x) = scenario else {
        return AnyScenario::load(None, &sets).map_err(errors::scenario);
    };
    if let Ok(text) = x.cast::<PyString>() {
        let text = text.to_str()?;
        let path = PathBuf::from(text);
        if text.contains(['\n', '=', '[']) && !path.is_file() {
            return AnyScenario::parse(text, "scenario text", &sets).map_err(errors::scenario);
        }
        return AnyScenario::load(Some(&path), &sets).map_err(errors::scenario);
    }
    let path: PathBuf = x.extract().map_err(|_| {
        errors::value("scenario must be None, a path (str or os.PathLike) or TOML text")
    })?;
    AnyScenario::load(Some(&path), &sets).map_err(errors::scenario)
}

/// A run's summary (serialised) and its records, of either path.
type Ran = (
    serde_json::Result<serde_json::Value>,
    iivs::records::Records,
);

/// Runs `any` under `control`.
fn run_any(any: &AnyScenario, control: &RunControl) -> Result<Ran, sim::ScenarioError> {
    match any {
        AnyScenario::Planar(s) => {
            let o = sim::simulate(s, control)?;
            Ok((serde_json::to_value(&o.summary), o.records))
        }
        AnyScenario::Redundant(r) => {
            let plan = sim::RedundantPlan::new(r)?;
            let o = sim::simulate_redundant(&plan, control, sim::Rows::in_memory())?;
            Ok((serde_json::to_value(&o.summary), o.records))
        }
    }
}

/// A serde_json value as a Python object (the summary).
fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| json_to_py(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// simulate(scenario=None, overrides=None) -> (summary, trajectory)
///
/// Runs a scenario as `iivs simulate` does, without writing files: `scenario` is None (the
/// paper's Section V), a path to a TOML file, or TOML text, of two joints or of three or more
/// (the k-joint path: its summary and its columns, q1 ... qk); `overrides` is a dict of the CLI's
/// `--set` keys with Python values ({"sim.duration": 5.0, "robot.q0": [0.19, 1.67]}).
///
/// Returns the summary.json fields as a dict and the trajectory.csv columns as a dict of NumPy
/// arrays (pandas.DataFrame(trajectory) is a table). A run that stops early (a fault, a
/// singularity) still returns, with summary["status"] saying why. Raises iivs.ScenarioError
/// (or FileNotFoundError) for a scenario that cannot start, and KeyboardInterrupt on Ctrl-C.
/// The GIL is released while it runs.
#[pyfunction]
#[pyo3(signature = (scenario=None, overrides=None))]
pub fn simulate<'py>(
    py: Python<'py>,
    scenario: Option<&Bound<'py, PyAny>>,
    overrides: Option<&Bound<'py, PyDict>>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
    let s = load_any_scenario(scenario, overrides)?;
    let interrupted = AtomicBool::new(false);
    let outcome = py.detach(|| {
        // Every 100 ms of a run the progress hook looks for a pending Ctrl-C.
        let progress = |_f: f64| {
            if Python::attach(|py| py.check_signals()).is_err() {
                interrupted.store(true, Ordering::SeqCst);
            }
        };
        let control = RunControl {
            progress: Some(&progress),
            cancel: Some(&interrupted),
        };
        run_any(&s, &control)
    });
    if interrupted.load(Ordering::SeqCst) {
        return Err(PyKeyboardInterrupt::new_err("simulate() interrupted"));
    }
    let (summary, records) = outcome.map_err(errors::scenario)?;
    let summary = summary.map_err(|e| errors::value(format!("summary: {e}")))?;
    let summary = json_to_py(py, &summary)?;
    let trajectory = PyDict::new(py);
    for name in &records.columns {
        let col = records.column(name).unwrap_or_default();
        trajectory.set_item(name, PyArray1::from_vec(py, col))?;
    }
    Ok((summary, trajectory))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    Ok(())
}
