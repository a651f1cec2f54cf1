//! `stallflutter._native`: the thin layer between Python and the library facade
//! (`stallflutter::api`, `stallflutter::study`). It parses, calls and converts; results cross
//! as the same JSON text the CLI prints (`api::Output::to_json`), so `.to_dict()` equals
//! `--json` by construction. The typed Python classes live in the pure-Python package.
//!
//! Every analysis runs on its own thread under a `stallflutter::api::Control` while the
//! calling thread waits with the GIL released, waking every 50 ms to run the Python signal
//! handlers (Ctrl-C) and the progress callback. Ctrl-C sets the control's cancel flag; the
//! analysis stops at its next check and the call then raises KeyboardInterrupt.

use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use stallflutter::api::Control;
use stallflutter::api::{self, Analysis, RunError};
use stallflutter::case::{self, Case, CaseError};
use stallflutter::study::{self, Study, StudyError};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;

fn errors_module(py: Python<'_>) -> PyResult<Bound<'_, PyModule>> {
    py.import("stallflutter.errors")
}

fn case_error(py: Python<'_>, e: &CaseError) -> PyErr {
    let (key, value, reason): (Option<String>, Option<String>, String) = match e {
        CaseError::Io { path, reason } => (None, Some(path.clone()), reason.clone()),
        CaseError::Syntax { origin, reason } => (None, Some(origin.clone()), reason.clone()),
        CaseError::UnknownKey { key, hint } => {
            (Some(key.clone()), None, format!("unknown key{hint}"))
        }
        CaseError::WrongType {
            key,
            expected,
            value,
        } => (
            Some(key.clone()),
            Some(value.clone()),
            format!("expected {expected}"),
        ),
        CaseError::Invalid { key, value, reason } => {
            (Some(key.clone()), Some(value.clone()), reason.clone())
        }
        CaseError::BadOverride { text, key, reason } => {
            (Some(key.clone()), Some(text.clone()), reason.clone())
        }
        CaseError::MissingKey { origin, key } => (
            Some(key.clone()),
            None,
            format!("missing in case `{origin}` (a case file is complete or extends a built-in)"),
        ),
        CaseError::Internal { reason } => (None, None, reason.clone()),
        CaseError::UnknownCase { name, known } => (
            None,
            Some(name.clone()),
            format!("not a built-in case ({known})"),
        ),
    };
    raise(py, "CaseError", (e.to_string(), key, value, reason))
}

fn raise<'py, A>(py: Python<'py>, class: &str, args: A) -> PyErr
where
    A: pyo3::call::PyCallArgs<'py>,
{
    match errors_module(py)
        .and_then(|m| m.getattr(class))
        .and_then(|c| c.call1(args))
    {
        Ok(exc) => PyErr::from_value(exc),
        Err(e) => e,
    }
}

fn setting_error(py: Python<'_>, e: &api::SettingError) -> PyErr {
    raise(
        py,
        "SettingError",
        (
            e.to_string(),
            e.key.clone(),
            e.value.clone(),
            e.reason.clone(),
        ),
    )
}

fn run_error(py: Python<'_>, e: &RunError) -> PyErr {
    match e {
        RunError::Case(c) => case_error(py, c),
        RunError::Setting(s) => setting_error(py, s),
        other => raise(
            py,
            "SolverError",
            (other.to_string(), other.speed(), other.residual()),
        ),
    }
}

fn study_error(py: Python<'_>, e: &StudyError) -> PyErr {
    match e {
        StudyError::Case(c) => case_error(py, c),
        StudyError::Point { source, .. } => {
            let err = case_error(py, source);
            // Keep the point in the message.
            let _ = err.value(py).setattr("args", (e.to_string(),));
            err
        }
        StudyError::Setting(s) => setting_error(py, s),
        other => raise(py, "StudyError", (other.to_string(),)),
    }
}

fn resolve(py: Python<'_>, text: &str, sets: Vec<String>) -> PyResult<Case> {
    case::resolve(Some(("<python case>", text)), &sets).map_err(|e| case_error(py, &e))
}

/// Load a built-in case by name or a case file by path, with `KEY=VALUE` overrides; returns
/// the resolved case as TOML.
#[pyfunction]
#[pyo3(signature = (spec, sets=Vec::new()))]
fn case_load(py: Python<'_>, spec: &str, sets: Vec<String>) -> PyResult<String> {
    case::load(Some(spec), &sets)
        .map(|c| c.to_toml())
        .map_err(|e| case_error(py, &e))
}

/// Resolve case TOML (missing keys from the built-in case) with overrides; returns TOML.
#[pyfunction]
#[pyo3(signature = (text, sets=Vec::new()))]
fn case_from_toml(py: Python<'_>, text: &str, sets: Vec<String>) -> PyResult<String> {
    resolve(py, text, sets).map(|c| c.to_toml())
}

/// Names of the built-in cases.
#[pyfunction]
fn builtin_cases() -> Vec<&'static str> {
    case::builtin_cases().iter().map(|(n, _)| *n).collect()
}

/// How long an interrupted call waits for the analysis to see its cancel flag before it
/// raises anyway (every long analysis checks the flag at least once per speed, step or
/// candidate, so this is a bound for the rare long step, not the usual wait).
const STOP_WAIT: Duration = Duration::from_secs(5);

/// Run `work` on its own thread under a [`Control`]; wait with the GIL released, waking every
/// 50 ms to run the Python signal handlers and to report progress `(done, total, label)` to
/// `progress` as it changes. When a signal handler raises (Ctrl-C: KeyboardInterrupt), the
/// cancel flag is set, the analysis stops at its next check (its `Cancelled` error is
/// dropped), and then the handler's exception is raised: nothing keeps running behind it.
fn supervised<T: Send + 'static>(
    py: Python<'_>,
    progress: Option<&Bound<'_, PyAny>>,
    work: impl FnOnce(&Control) -> T + Send + 'static,
) -> PyResult<T> {
    let flag = Arc::new(AtomicBool::new(false));
    let state = Arc::new(Mutex::new((0usize, 0usize, String::new())));
    let shared = state.clone();
    let mut control = Control::with_flag(flag.clone());
    if progress.is_some() {
        control = control.with_progress(Arc::new(move |done: usize, total: usize, label: &str| {
            if let Ok(mut s) = shared.lock() {
                *s = (done, total, label.to_string());
            }
        }));
    }
    let (tx, rx) = mpsc::channel();
    std::thread::Builder::new()
        .name("stallflutter-analysis".into())
        .spawn(move || {
            let _ = tx.send(work(&control));
        })
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start the analysis thread: {e}")))?;
    let mut last = (usize::MAX, usize::MAX, String::new());
    let mut rx = rx;
    loop {
        // The receiver moves into the detached closure and back (it is Send, not Sync).
        let (got, back) = py.detach(move || (rx.recv_timeout(Duration::from_millis(50)), rx));
        rx = back;
        let finished = match got {
            Ok(v) => Some(v),
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(PyRuntimeError::new_err(
                    "the analysis thread ended without a result (panic)",
                ))
            }
            Err(mpsc::RecvTimeoutError::Timeout) => None,
        };
        // Python code (the progress callback, the signal handlers) may raise: a pending
        // Ctrl-C is raised by whichever runs first, so both stop the analysis.
        let mut report = || -> PyResult<()> {
            if let Some(cb) = progress {
                let now = state.lock().map(|s| s.clone()).unwrap_or_default();
                if now != last && now.1 > 0 {
                    cb.call1((now.0, now.1, now.2.as_str()))?;
                    last = now;
                }
            }
            Ok(())
        };
        if let Some(v) = finished {
            // The last counts, then the result.
            report()?;
            return Ok(v);
        }
        if let Err(raised) = report().and_then(|()| py.check_signals()) {
            flag.store(true, Ordering::Relaxed);
            // Wait (GIL released) for the analysis to stop; its result is dropped.
            let _ = py.detach(move || rx.recv_timeout(STOP_WAIT));
            return Err(raised);
        }
    }
}

fn settings_table(py: Python<'_>, settings_json: &str) -> PyResult<toml::Table> {
    let _ = py;
    serde_json::from_str::<toml::Table>(settings_json)
        .map_err(|e| PyValueError::new_err(format!("settings: {e}")))
}

/// Run analysis `name` ("modes", "static", "flutter", "hb", "march") on the case TOML with
/// `settings` (JSON object of CLI flags); returns the `--json` text.
#[pyfunction]
#[pyo3(signature = (name, case_toml, settings_json, progress=None))]
fn run(
    py: Python<'_>,
    name: &str,
    case_toml: &str,
    settings_json: &str,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<String> {
    let case = resolve(py, case_toml, Vec::new())?;
    let analysis = Analysis::from_parts(name, settings_table(py, settings_json)?)
        .map_err(|e| setting_error(py, &e))?;
    analysis.check().map_err(|e| setting_error(py, &e))?;
    let out = supervised(py, progress.as_ref(), move |c| analysis.run(&case, c))?;
    out.map(|o| o.to_json()).map_err(|e| run_error(py, &e))
}

/// One time history at `speed` for `duration` s (march settings as JSON): the record's JSON
/// and the sampled signals as NumPy arrays (SI units, radians).
#[pyfunction]
#[pyo3(signature = (case_toml, settings_json, progress=None))]
fn history<'py>(
    py: Python<'py>,
    case_toml: &str,
    settings_json: &str,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let case = resolve(py, case_toml, Vec::new())?;
    let args: api::MarchArgs = toml::Value::Table(settings_table(py, settings_json)?)
        .try_into()
        .map_err(|e: toml::de::Error| {
            setting_error(
                py,
                &api::SettingError {
                    key: "march settings".into(),
                    value: String::new(),
                    reason: e.message().trim().to_string(),
                },
            )
        })?;
    if args.speed.is_none() {
        return Err(PyValueError::new_err("history needs a speed"));
    }
    let out = supervised(py, progress.as_ref(), move |c| {
        api::run_march(&case, &args, None, false, &|_, _| {}, c)
    })?
    .map_err(|e| run_error(py, &e))?;
    let json = api::Output::March(out.clone()).to_json();
    let api::MarchOutput::Single(_, run) = out else {
        return Err(PyRuntimeError::new_err(
            "a run at one speed gave no single record",
        ));
    };
    let s = run.signals;
    let d = PyDict::new(py);
    let put = |name: &str, v: Vec<f64>| -> PyResult<()> {
        let a: Bound<'py, PyArray1<f64>> = v.into_pyarray(py);
        d.set_item(name, a)
    };
    put("t", s.t)?;
    put("midspan", s.midspan)?;
    put("midspan_velocity", s.midspan_velocity)?;
    put("tip", s.tip)?;
    put("tip_twist", s.tip_twist)?;
    put("peak_alpha", s.peak_alpha)?;
    d.set_item("steps", run.steps)?;
    d.set_item("rejected", run.rejected)?;
    Ok((json, d))
}

/// Everything the paper shows into `out` (report.html, figures); returns the comparison
/// table rows (quantity, paper, ours, difference).
#[pyfunction]
#[pyo3(signature = (case_toml, out, quick=false, progress=None))]
fn reproduce(
    py: Python<'_>,
    case_toml: &str,
    out: std::path::PathBuf,
    quick: bool,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<Vec<(String, String, String, String)>> {
    let case = resolve(py, case_toml, Vec::new())?;
    let res = supervised(py, progress.as_ref(), move |c| {
        let r = api::run_reproduce(&case, quick, &|_| {}, c)?;
        let table = stallflutter::report::write(&out, &r, stallflutter::report::DEVIATIONS_HTML)
            .map_err(|e| e.to_string());
        Ok::<_, RunError>(table.map(|t| {
            t.into_iter()
                .map(|c| (c.quantity, c.paper, c.ours, c.difference))
                .collect()
        }))
    })?;
    res.map_err(|e| run_error(py, &e))?
        .map_err(|e| raise(py, "SolverError", (e, None::<f64>, None::<f64>)))
}

/// The calibration of the unknown data (spec §9); returns calibration.json's text.
#[pyfunction]
#[pyo3(signature = (case_toml, quick=false, progress=None))]
fn calibrate(
    py: Python<'_>,
    case_toml: &str,
    quick: bool,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<String> {
    let case = resolve(py, case_toml, Vec::new())?;
    let res = supervised(py, progress.as_ref(), move |c| {
        api::run_calibrate(&case, quick, c)
            .map(|r| serde_json::to_string_pretty(&r).expect("serialises"))
    })?;
    res.map_err(|e| run_error(py, &e))
}

// ---------------------------------------------------------------- studies

fn parse_study(py: Python<'_>, json: &str) -> PyResult<Study> {
    Study::from_json(json).map_err(|e| study_error(py, &e))
}

/// Read a study file; returns the canonical study JSON.
#[pyfunction]
fn study_from_file(py: Python<'_>, path: std::path::PathBuf) -> PyResult<String> {
    Study::from_file(&path)
        .map(|s| s.to_json())
        .map_err(|e| study_error(py, &e))
}

/// A study from a JSON object of the file's form (relative case paths from `base_dir`).
#[pyfunction]
fn study_from_table(
    py: Python<'_>,
    table_json: &str,
    base_dir: std::path::PathBuf,
) -> PyResult<String> {
    let table: toml::Table = serde_json::from_str(table_json)
        .map_err(|e| PyValueError::new_err(format!("study: {e}")))?;
    Study::from_table("<python study>", table, &base_dir)
        .map(|s| s.to_json())
        .map_err(|e| study_error(py, &e))
}

/// The number of points, keys, CSV columns, fingerprint and analysis of a study.
type StudyInfo = (usize, Vec<String>, Vec<String>, String, String);

/// (number of points, keys, CSV columns, fingerprint, analysis) of a canonical study.
#[pyfunction]
fn study_info(py: Python<'_>, json: &str) -> PyResult<StudyInfo> {
    let s = parse_study(py, json)?;
    let columns = s.columns().map_err(|e| study_error(py, &e))?;
    Ok((
        s.len(),
        s.keys.clone(),
        columns,
        s.fingerprint(),
        s.analysis.clone(),
    ))
}

/// Make `out` the study's directory (or check it is); returns the indices still to compute.
#[pyfunction]
fn study_prepare(py: Python<'_>, out: std::path::PathBuf, json: &str) -> PyResult<Vec<usize>> {
    let s = parse_study(py, json)?;
    study::prepare(&out, &s).map_err(|e| study_error(py, &e))
}

/// Run point `index` of the study (GIL released; Ctrl-C checked); returns the point file text.
/// A numerical failure is recorded in the point, not raised.
#[pyfunction]
fn study_run_point(py: Python<'_>, json: &str, index: usize) -> PyResult<String> {
    let s = parse_study(py, json)?;
    if index >= s.len() {
        return Err(PyValueError::new_err(format!(
            "point {index} is outside the study's {} points",
            s.len()
        )));
    }
    let r = supervised(py, None, move |c| {
        s.run_point(index, c).map(|p| p.to_json())
    })?;
    r.map_err(|e| study_error(py, &e))
}

/// Write a point file (text from `study_run_point`) into `out` atomically; returns its index.
#[pyfunction]
fn study_write_point(
    py: Python<'_>,
    out: std::path::PathBuf,
    json: &str,
    text: &str,
) -> PyResult<usize> {
    let s = parse_study(py, json)?;
    study::write_point(&out, &s, text)
        .map(|p| p.index)
        .map_err(|e| study_error(py, &e))
}

/// Write `results.csv` from the point files; returns its number of rows.
#[pyfunction]
fn study_write_results(py: Python<'_>, out: std::path::PathBuf, json: &str) -> PyResult<usize> {
    let s = parse_study(py, json)?;
    study::write_results(&out, &s).map_err(|e| study_error(py, &e))
}

/// The case at a study point, as TOML.
#[pyfunction]
fn study_case(py: Python<'_>, json: &str, index: usize) -> PyResult<String> {
    let s = parse_study(py, json)?;
    if index >= s.len() {
        return Err(PyValueError::new_err(format!(
            "point {index} is outside the study's {} points",
            s.len()
        )));
    }
    s.case_at(index)
        .map(|c| c.to_toml())
        .map_err(|e| study_error(py, &e))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // faer's own threads make it slower on few cores; parallelism comes from rayon and Dask.
    faer::set_global_parallelism(faer::Par::Seq);
    m.add_function(wrap_pyfunction!(case_load, m)?)?;
    m.add_function(wrap_pyfunction!(case_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_cases, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(history, m)?)?;
    m.add_function(wrap_pyfunction!(reproduce, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(study_from_file, m)?)?;
    m.add_function(wrap_pyfunction!(study_from_table, m)?)?;
    m.add_function(wrap_pyfunction!(study_info, m)?)?;
    m.add_function(wrap_pyfunction!(study_prepare, m)?)?;
    m.add_function(wrap_pyfunction!(study_run_point, m)?)?;
    m.add_function(wrap_pyfunction!(study_write_point, m)?)?;
    m.add_function(wrap_pyfunction!(study_write_results, m)?)?;
    m.add_function(wrap_pyfunction!(study_case, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
