//! `radar_registration._core`: the native part of the Python package `radar_registration`.
//!
//! Thin bindings over `registration-app`: the same configuration, validation, survey,
//! estimators, outlier gate, results and messages as `radar-registration estimate`; arrays are
//! read in place (numpy views, no copy) and every row is checked with the rules the CSV readers
//! use. The Python layer (`python/radar_registration/__init__.py`) turns the dictionaries
//! returned here into result objects; see the package README for the API.
//!
//! Conventions are the project's: azimuth from true North, clockwise; elevation above the
//! horizontal; measured = true + bias; heights ellipsoidal (WGS 84); degrees at the edges,
//! metres and radians inside.

mod inputs;
mod outputs;

use inputs::{BadArgument, RadarArrays};
use numpy::PyReadonlyArray2;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};
use registration_app::Collect;
use registration_app::config::Config;
use registration_app::recording::{self, Survey};
use registration_app::{Error, InputError};
use std::path::Path;

pyo3::create_exception!(
    _core,
    RegistrationInputError,
    PyValueError,
    "Bad input: a file, line, column, key, array row or option, and what is allowed."
);
pyo3::create_exception!(
    _core,
    EstimationError,
    PyRuntimeError,
    "The estimator could not give an estimate for these data."
);

/// A CLI error as the Python exception of the same message.
fn raise(e: Error) -> PyErr {
    match e {
        Error::Input(i) => RegistrationInputError::new_err(inputs::describe(&i)),
        Error::Estimator(_) | Error::Failure(_) => {
            EstimationError::new_err(inputs::rows_named(&e.to_string()))
        }
    }
}

/// Raises the warnings `ui` kept as Python `RuntimeWarning`s (whether or not `result` is an
/// error: a warning such as a suspected unit mistake often explains the error), then returns
/// `result`.
fn warned<T>(py: Python<'_>, ui: &Collect, result: PyResult<T>) -> PyResult<T> {
    let category = py.get_type::<pyo3::exceptions::PyRuntimeWarning>();
    for m in ui.messages().into_iter().filter(|m| m.warning) {
        let text = std::ffi::CString::new(inputs::rows_named(&m.text).replace('\0', " "))
            .expect("no NUL left in the text");
        PyErr::warn(py, &category, &text, 2)?;
    }
    result
}

fn bad(e: BadArgument) -> PyErr {
    RegistrationInputError::new_err(e.0)
}

fn input_error(e: InputError) -> PyErr {
    raise(Error::Input(e))
}

/// The options dictionary as configuration keys.
fn options_table(options: &Bound<'_, PyDict>) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, v) in options.iter() {
        let key: String = k.extract()?;
        if v.is_none() {
            continue;
        }
        let value = if let Ok(s) = v.cast::<PyString>() {
            toml::Value::String(s.extract::<String>()?)
        } else if v.is_instance_of::<pyo3::types::PyBool>() {
            // Before numbers: a bool is an int in Python. The configuration says which keys
            // take one (`clock_offsets`).
            toml::Value::Boolean(v.extract::<bool>()?)
        } else if let Ok(x) = v.extract::<f64>() {
            toml::Value::Float(x)
        } else if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
            let mut items = Vec::new();
            for item in v.try_iter()? {
                let item = item?;
                let value = if let Ok(s) = item.extract::<String>() {
                    toml::Value::String(s)
                } else if let (false, Ok(x)) = (
                    item.is_instance_of::<pyo3::types::PyBool>(),
                    item.extract::<f64>(),
                ) {
                    toml::Value::Float(x)
                } else {
                    return Err(RegistrationInputError::new_err(format!(
                        "option `{key}`: a list of component keys (text) or of numbers is \
                         expected, got an item of type {}",
                        item.get_type().name()?
                    )));
                };
                items.push(value);
            }
            toml::Value::Array(items)
        } else {
            return Err(RegistrationInputError::new_err(format!(
                "option `{key}`: a number, text, bool or list is expected, got {}",
                v.get_type().name()?
            )));
        };
        t.insert(key, value);
    }
    Ok(t)
}

/// The radars' arrays from the Python arguments (already float64 arrays or `None`).
fn radar_arrays<'py>(
    plots: Vec<PyReadonlyArray2<'py, f64>>,
    navigation: Vec<Option<PyReadonlyArray2<'py, f64>>>,
    sites: Vec<Option<[f64; 3]>>,
    sigmas: Vec<[f64; 3]>,
    names: Option<Vec<String>>,
) -> PyResult<Vec<RadarArrays<'py>>> {
    let n = plots.len();
    for (what, len) in [
        ("navigation", navigation.len()),
        ("sites", sites.len()),
        ("sigmas", sigmas.len()),
    ] {
        if len != n {
            return Err(RegistrationInputError::new_err(format!(
                "{what} has {len} entries but plots has {n}: give one per radar"
            )));
        }
    }
    if let Some(names) = &names
        && names.len() != n
    {
        return Err(RegistrationInputError::new_err(format!(
            "names has {} entries but plots has {n}",
            names.len()
        )));
    }
    Ok(plots
        .into_iter()
        .zip(navigation)
        .zip(sites)
        .zip(sigmas)
        .enumerate()
        .map(|(k, (((plots, navigation), site), sigmas))| RadarArrays {
            plots,
            navigation,
            site,
            sigmas,
            name: names.as_ref().map(|v| v[k].clone()),
        })
        .collect())
}

/// A validated configuration and its surveyed recording (files or arrays): what every
/// operation below starts from.
#[pyclass(frozen, module = "radar_registration._core")]
struct Surveyed {
    cfg: Config,
    survey: Survey,
}

/// Runs `f` with a collecting [`Collect`] and the GIL released, then raises its warnings.
fn with_ui<'py, T: Send>(
    py: Python<'py>,
    f: impl FnOnce(&Collect) -> Result<T, PyErr> + Send,
) -> PyResult<T> {
    let ui = Collect::new();
    let result = py.detach(|| f(&ui));
    warned(py, &ui, result)
}

/// The survey of a configuration file (what `estimate` and `observability` read).
#[pyfunction]
fn survey_config(py: Python<'_>, config: &str) -> PyResult<Surveyed> {
    with_ui(py, |ui| {
        let cfg = Config::from_file(Path::new(config)).map_err(input_error)?;
        let survey = recording::survey(&cfg, ui).map_err(input_error)?;
        Ok(Surveyed { cfg, survey })
    })
}

/// The survey of arrays: plots, navigation or sites and sigmas per radar, and the options
/// (configuration keys).
#[pyfunction]
#[pyo3(signature = (plots, navigation, sites, sigmas, options, names=None))]
fn survey_arrays<'py>(
    py: Python<'py>,
    plots: Vec<PyReadonlyArray2<'py, f64>>,
    navigation: Vec<Option<PyReadonlyArray2<'py, f64>>>,
    sites: Vec<Option<[f64; 3]>>,
    sigmas: Vec<[f64; 3]>,
    options: &Bound<'py, PyDict>,
    names: Option<Vec<String>>,
) -> PyResult<Surveyed> {
    let radars = radar_arrays(plots, navigation, sites, sigmas, names)?;
    let (cfg, recorded) = inputs::recording(&radars, options_table(options)?).map_err(bad)?;
    drop(radars);
    with_ui(py, |ui| {
        let survey = recording::survey_memory(&cfg, recorded, ui).map_err(input_error)?;
        Ok(Surveyed { cfg, survey })
    })
}

/// The estimate of a surveyed recording (`estimate_arrays`, or `estimate` without `out`).
#[pyfunction]
#[pyo3(signature = (surveyed, compare=false, rectify=true))]
fn estimate<'py>(
    py: Python<'py>,
    surveyed: &Surveyed,
    compare: bool,
    rectify: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let Surveyed { cfg, survey } = surveyed;
    let ui = Collect::new();
    let result = py
        .detach(|| -> Result<_, Error> {
            let o = registration_app::estimate::estimate(cfg, survey, &ui)?;
            let c = if compare {
                Some(registration_app::compare::compare(cfg, survey, &ui, &o)?)
            } else {
                None
            };
            Ok((o, c))
        })
        .map_err(raise)
        .and_then(|(o, c)| outputs::estimate_result(py, cfg, &o, c.as_ref(), rectify, &ui));
    warned(py, &ui, result)
}

/// `estimate(config_path, out=...)`: `radar-registration estimate --config CONFIG --out OUT`,
/// its output folder written, and its result.
#[pyfunction]
#[pyo3(signature = (config, out, compare=false, rectify=true))]
fn estimate_into<'py>(
    py: Python<'py>,
    config: &str,
    out: &str,
    compare: bool,
    rectify: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let ui = Collect::new();
    let result = py
        .detach(|| -> Result<_, Error> {
            let (o, c) =
                registration_app::estimate::run(Path::new(config), Path::new(out), &ui, compare)?;
            Ok((Config::from_file(Path::new(config))?, o, c))
        })
        .map_err(raise)
        .and_then(|(cfg, o, c)| outputs::estimate_result(py, &cfg, &o, c.as_ref(), rectify, &ui));
    warned(py, &ui, result)
}

/// The observability report of a surveyed recording.
#[pyfunction]
fn observability<'py>(py: Python<'py>, surveyed: &Surveyed) -> PyResult<Bound<'py, PyDict>> {
    let Surveyed { cfg, survey } = surveyed;
    let ui = Collect::new();
    let result = py
        .detach(|| registration_app::observe::observe(cfg, survey.clone(), &ui))
        .map_err(raise)
        .and_then(|o| outputs::observability_result(py, cfg, &o, &ui));
    warned(py, &ui, result)
}

/// The Cramér–Rao bound of a surveyed recording's model at the biases `at`.
#[pyfunction]
#[pyo3(signature = (surveyed, at=None))]
fn crlb<'py>(
    py: Python<'py>,
    surveyed: &Surveyed,
    at: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let ui = Collect::new();
    let result = outputs::crlb_result(py, &surveyed.cfg, &surveyed.survey, at, &ui);
    warned(py, &ui, result)
}

/// `simulate(scenario_path, seed=None)`: run 0 of a scenario as arrays, with the true biases.
#[pyfunction]
#[pyo3(signature = (scenario, seed=None, out=None))]
fn simulate<'py>(
    py: Python<'py>,
    scenario: &str,
    seed: Option<u64>,
    out: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    outputs::simulate_result(py, scenario, seed, out)
}

/// The native module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // The estimators' names as the configuration spells them: the one catalogue's.
    m.add(
        "ESTIMATORS",
        registration_estimators::Method::NAMES.to_vec(),
    )?;
    m.add(
        "RegistrationInputError",
        m.py().get_type::<RegistrationInputError>(),
    )?;
    m.add("EstimationError", m.py().get_type::<EstimationError>())?;
    m.add_class::<Surveyed>()?;
    m.add_function(wrap_pyfunction!(survey_config, m)?)?;
    m.add_function(wrap_pyfunction!(survey_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(estimate, m)?)?;
    m.add_function(wrap_pyfunction!(estimate_into, m)?)?;
    m.add_function(wrap_pyfunction!(observability, m)?)?;
    m.add_function(wrap_pyfunction!(crlb, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    Ok(())
}
