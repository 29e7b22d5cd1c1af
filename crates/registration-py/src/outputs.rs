//! What the bindings return: dictionaries of plain values and numpy arrays, which the Python
//! layer wraps. The estimate's values come from the same writers as `biases.toml` and
//! `biases.json` (their text is returned too), so the two cannot disagree.

use crate::{EstimationError, RegistrationInputError, input_error, raise};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use registration_app::Collect;
use registration_app::compare::Comparison;
use registration_app::config::Config;
use registration_app::estimate::{self, Outcome, RECTIFIED_HEADER, RECTIFIED_VALUES};
use registration_app::observe::Observability;
use registration_app::recording::{self, Survey};
use registration_app::{Error, results, simulate as sim};
use registration_estimators::{BiasModel, FisherInformation, TrueBiases};
use registration_recording::Event;
use registration_sim::Scenario;
use std::path::Path;

/// A flat row-major buffer as an `(rows, cols)` numpy array (moved, not copied).
fn matrix<'py>(py: Python<'py>, data: Vec<f64>, cols: usize) -> PyResult<Bound<'py, PyAny>> {
    let rows = data.len().checked_div(cols).unwrap_or(0);
    Ok(PyArray1::from_vec(py, data)
        .reshape([rows, cols])?
        .into_any())
}

fn messages<'py>(py: Python<'py>, ui: &Collect) -> PyResult<Bound<'py, PyAny>> {
    let list: Vec<(bool, String)> = ui
        .messages()
        .into_iter()
        .map(|m| (m.warning, m.text))
        .collect();
    Ok(list.into_pyobject(py)?.into_any())
}

/// The dictionary of an estimate (`rectify`: with every plot rectified).
pub fn estimate_result<'py>(
    py: Python<'py>,
    cfg: &Config,
    o: &Outcome,
    comparison: Option<&Comparison>,
    rectify: bool,
    ui: &Collect,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("biases_json", results::biases_json(cfg, o))?;
    d.set_item("biases_toml", results::biases_toml(cfg, o))?;
    d.set_item("history_csv", results::history_csv(o))?;
    let rectified = py
        .detach(|| -> Result<Vec<Vec<f64>>, Error> {
            if !rectify {
                return Ok(Vec::new());
            }
            let correction = o.correction()?;
            let centre = estimate::fusion_centre(cfg, &o.survey)?;
            (0..cfg.radars.len())
                .map(|i| {
                    let mut rows = Vec::with_capacity(o.survey.plots[i] as usize * 24);
                    estimate::for_each_rectified(
                        &o.survey,
                        i,
                        &correction,
                        &cfg.radars[i].noise,
                        &centre,
                        |p| {
                            rows.push(p.time_s);
                            rows.push(p.track as f64);
                            rows.push(p.line as f64);
                            rows.extend_from_slice(&p.values);
                            Ok(())
                        },
                    )?;
                    Ok(rows)
                })
                .collect()
        })
        .map_err(raise)?;
    let cols = 3 + RECTIFIED_VALUES;
    let arrays = rectified
        .into_iter()
        .map(|r| matrix(py, r, cols))
        .collect::<PyResult<Vec<_>>>()?;
    d.set_item("rectified", arrays)?;
    let mut names: Vec<&str> = RECTIFIED_HEADER.trim_end().split(',').collect();
    names.insert(2, "line");
    d.set_item("rectified_columns", names)?;
    let h = &o.history;
    d.set_item("history_time_s", PyArray1::from_slice(py, &h.time_s))?;
    d.set_item("history_values", h.values.clone())?;
    d.set_item("history_sigmas", h.sigmas.clone())?;
    // With every plot at its own time, each plot's NIS at the estimate (NaN for a track's
    // first plot), from one more pass.
    let nis = match &o.own_time {
        Some(own) => py
            .detach(|| -> Result<Vec<f64>, Error> {
                let mut v = Vec::new();
                registration_app::own_time::for_each_fit(cfg, o, ui, own, |_, _, nis| {
                    v.push(nis.unwrap_or(f64::NAN));
                    Ok(())
                })?;
                Ok(v)
            })
            .map_err(raise)?,
        None => h.nis.clone(),
    };
    d.set_item("nis", PyArray1::from_vec(py, nis))?;
    let rejected = PyDict::new(py);
    let mut time = Vec::new();
    let mut track = Vec::new();
    let mut plots = Vec::new();
    let mut chi2 = Vec::new();
    let mut dof = Vec::new();
    let mut threshold = Vec::new();
    for r in &o.rejected {
        time.push(r.time_s);
        track.push(r.track);
        plots.push(r.plots.clone());
        chi2.push(r.rejection.misfit.chi2);
        dof.push(r.rejection.misfit.dof);
        threshold.push(r.rejection.threshold * r.rejection.scale);
    }
    rejected.set_item("time_s", time)?;
    rejected.set_item("track", track)?;
    rejected.set_item("plots", plots)?;
    rejected.set_item("misfit", chi2)?;
    rejected.set_item("dof", dof)?;
    rejected.set_item("threshold", threshold)?;
    d.set_item("rejected", rejected)?;
    if let Some(c) = comparison {
        d.set_item("models_csv", registration_app::compare::csv(c))?;
        d.set_item("models_text", registration_app::compare::text(c))?;
    }
    d.set_item("summary", results::summary(o))?;
    d.set_item("messages", messages(py, ui)?)?;
    Ok(d)
}

/// The dictionary of an observability report.
pub fn observability_result<'py>(
    py: Python<'py>,
    cfg: &Config,
    o: &Observability,
    ui: &Collect,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let r = &o.report;
    let keys: Vec<String> = r.components.iter().map(|c| c.key()).collect();
    d.set_item("order", keys.clone())?;
    d.set_item("model", r.model.clone())?;
    d.set_item("rank", r.rank)?;
    d.set_item("full_rank", r.is_full_rank())?;
    d.set_item("eigenvalues", PyArray1::from_slice(py, &r.eigenvalues))?;
    d.set_item("condition_number", r.condition_number)?;
    d.set_item("tolerance", r.tolerance)?;
    d.set_item("pairs", o.survey.pairs)?;
    d.set_item("first_full_rank_at", o.first_full_rank_at)?;
    let null: Vec<(String, Vec<(String, f64)>)> = r
        .null_space
        .iter()
        .map(|n| {
            (
                n.label.clone(),
                n.coefficients.iter().map(|(c, v)| (c.key(), *v)).collect(),
            )
        })
        .collect();
    d.set_item("null_directions", null)?;
    let expected = PyDict::new(py);
    let prior = PyDict::new(py);
    for (k, key) in keys.iter().enumerate() {
        expected.set_item(key, o.expected_sigma[k])?;
        prior.set_item(key, o.prior_sigma[k])?;
    }
    d.set_item("expected_sigma", expected)?;
    d.set_item("prior_sigma", prior)?;
    d.set_item("weakest", o.weakest.clone())?;
    let n = keys.len();
    d.set_item("gramian", matrix(py, o.gramian.clone(), n)?)?;
    d.set_item("text", registration_app::observe::text(cfg, o))?;
    d.set_item("messages", messages(py, ui)?)?;
    Ok(d)
}

/// The model's state (m, 1, rad) from `at` (key → value in the key's unit; missing keys are 0).
fn state_at(model: &BiasModel, at: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<f64>> {
    let comps = model.components();
    let mut state = vec![0.0; comps.len()];
    let Some(at) = at else {
        return Ok(state);
    };
    let keys: Vec<String> = comps.iter().map(|c| c.key()).collect();
    for (k, v) in at.iter() {
        let key: String = k.extract()?;
        let Some(i) = keys.iter().position(|x| *x == key) else {
            return Err(RegistrationInputError::new_err(format!(
                "at: `{key}` is not a component of the model; its components are {}",
                keys.join(", ")
            )));
        };
        let x: f64 = v.extract().map_err(|_| {
            RegistrationInputError::new_err(format!("at[`{key}`]: a number is expected"))
        })?;
        if !x.is_finite() {
            return Err(RegistrationInputError::new_err(format!(
                "at[`{key}`]: a finite number is expected, got {x}"
            )));
        }
        state[i] = comps[i].unit().internal(x);
    }
    Ok(state)
}

/// The dictionary of the Cramér–Rao bound of `cfg`'s model over a recording, at `at`.
pub fn crlb_result<'py>(
    py: Python<'py>,
    cfg: &Config,
    survey: &Survey,
    at: Option<&Bound<'py, PyDict>>,
    ui: &Collect,
) -> PyResult<Bound<'py, PyDict>> {
    let state = state_at(&cfg.model, at)?;
    let radars = cfg.radars.len();
    let fail = |e: registration_estimators::FilterError| Error::Failure(format!("bound: {e}"));
    let (info, skipped) = py
        .detach(|| -> Result<_, Error> {
            let mut info = FisherInformation::new(&cfg.model, radars).map_err(fail)?;
            let mut skipped = 0u64;
            recording::for_each_epoch(cfg, survey, ui, "bound", |_, event| {
                if let Event::Epoch { epoch, .. } = event
                    && !info.add_fitted(epoch, &state).map_err(fail)?
                {
                    skipped += 1;
                }
                Ok(())
            })?;
            Ok((info, skipped))
        })
        .map_err(raise)?;
    let comps = cfg.model.components();
    let n = comps.len();
    let scale: Vec<f64> = comps.iter().map(|c| c.unit().display(1.0)).collect();
    let in_keys = |m: &nalgebra::DMatrix<f64>| -> Vec<f64> {
        let mut v = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                v.push(m[(i, j)] * scale[i] * scale[j]);
            }
        }
        v
    };
    let d = PyDict::new(py);
    d.set_item("order", comps.iter().map(|c| c.key()).collect::<Vec<_>>())?;
    d.set_item("epochs", info.epochs())?;
    d.set_item("skipped", skipped)?;
    let raw: Vec<f64> = info.information().iter().copied().collect();
    // nalgebra is column-major; the information is symmetric, so the order does not matter.
    d.set_item("information", matrix(py, raw, n)?)?;
    match info.crlb() {
        Some(c) => d.set_item("crlb", matrix(py, in_keys(&c), n)?)?,
        None => d.set_item("crlb", py.None())?,
    }
    let bayes = info
        .bayesian_bound(&cfg.prior)
        .map_err(|e| EstimationError::new_err(format!("bound: {e}")))?;
    d.set_item("bayesian", matrix(py, in_keys(&bayes), n)?)?;
    d.set_item("messages", messages(py, ui)?)?;
    Ok(d)
}

/// The dictionary of a simulated run: arrays, sigmas, sites and the true biases.
pub fn simulate_result<'py>(
    py: Python<'py>,
    scenario: &str,
    seed: Option<u64>,
    out: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let path = Path::new(scenario);
    let mut sc = Scenario::load(path).map_err(input_error)?;
    if let Some(s) = seed {
        sc.seed = s;
    }
    let rows = py
        .detach(|| -> Result<_, Error> {
            if let Some(dir) = out {
                sim::run(path, Path::new(dir), seed, "obem", &registration_app::Quiet)?;
            }
            sim::recording_rows(&sc, scenario)
        })
        .map_err(raise)?;
    let d = PyDict::new(py);
    let cols = if rows.tracks > 1 { 5 } else { 4 };
    let plots = rows
        .plots
        .iter()
        .map(|p| {
            matrix(
                py,
                p.iter().flat_map(|r| r[..cols].to_vec()).collect(),
                cols,
            )
        })
        .collect::<PyResult<Vec<_>>>()?;
    d.set_item("plots", plots)?;
    let nav = rows
        .navigation
        .iter()
        .map(|p| matrix(py, p.iter().flatten().copied().collect(), 4))
        .collect::<PyResult<Vec<_>>>()?;
    d.set_item("navigation", nav)?;
    let mut sigmas = Vec::new();
    let mut names = Vec::new();
    let mut truth = Vec::new();
    for ship in &sc.ships {
        let r = &ship.radar;
        let u = r.angle_noise_unit.degrees();
        sigmas.push((r.sigma_range_m, r.sigma_azimuth * u, r.sigma_elevation * u));
        names.push(ship.name.clone());
        let radar = r
            .radar()
            .map_err(|e| EstimationError::new_err(format!("{scenario}: {e}")))?;
        truth.push(TrueBiases {
            offset: radar.offset,
            attitude: radar.attitude,
        });
    }
    d.set_item("sigmas", sigmas)?;
    d.set_item("names", names)?;
    let n = sc.ships.len();
    // truth.toml's [radarN] tables as they are written: one spelling of every key.
    let truth_toml = sim::truth_toml(&sc);
    let fields = PyDict::new(py);
    let parsed: toml::Table = truth_toml
        .parse()
        .map_err(|e| EstimationError::new_err(format!("truth.toml: {e}")))?;
    for i in 0..n {
        if let Some(table) = parsed
            .get(&format!("radar{}", i + 1))
            .and_then(|t| t.as_table())
        {
            for (k, v) in table {
                if let Some(x) = v.as_float() {
                    fields.set_item(k, x)?;
                }
            }
        }
    }
    d.set_item("truth_fields", fields)?;
    let models = PyDict::new(py);
    for name in ["offsets", "obem", "merged", "aam"] {
        let model = if name == "offsets" {
            registration_recording::candidate_models(n)
                .into_iter()
                .next()
        } else {
            BiasModel::by_name_for(name, n)
        };
        let Some(model) = model else { continue };
        let values = PyDict::new(py);
        for (c, x) in model.components().iter().zip(model.true_state(&truth)) {
            values.set_item(c.key(), c.unit().display(x))?;
        }
        models.set_item(name, values)?;
    }
    d.set_item("true_values", models)?;
    d.set_item("pairing_tolerance_s", sc.period_s / 4.0)?;
    let e = &sc.estimator;
    d.set_item("prior_range_m", e.prior_range_m)?;
    d.set_item("prior_range_gain", e.prior_range_gain)?;
    d.set_item("prior_angle_deg", e.prior_angle_deg)?;
    d.set_item("seed", sc.seed)?;
    d.set_item("scenario", sc.name.clone())?;
    d.set_item("truth_toml", truth_toml)?;
    d.set_item("estimate_toml", sim::estimate_toml(&sc, "obem"))?;
    Ok(d)
}
