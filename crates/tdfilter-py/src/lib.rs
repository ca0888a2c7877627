//! `tdfilter` for Python: scenarios, simulation, filtering of NumPy records and delay
//! identification, on the Rust library's run layer (one loop, the CLI's columns).
//!
//! Long calls run on a worker thread with the GIL released; the calling thread checks for
//! signals (Ctrl-C raises `KeyboardInterrupt`) every 50 ms and cancels the work.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyKeyError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use tdfilter::estimators::{EstimatorOption, EstimatorOptions};
use tdfilter::io::scenario::{Scenario as Toml, Validated};
use tdfilter::run::Record;
use tdfilter::run::{Cancellable, Row, Sink, Source, TableLayout, run};
use tdfilter::studies::fit::{DelayKind, FittedConstant, Problem};
use tdfilter::{Estimator, EstimatorSpec};

pyo3::create_exception!(
    tdfilter,
    ScenarioError,
    PyValueError,
    "An invalid scenario, record or option; the message names the field (as the CLI's)."
);
pyo3::create_exception!(
    tdfilter,
    EstimatorError,
    PyRuntimeError,
    "An estimator that could not run (e.g. it diverged at every candidate)."
);
pyo3::create_exception!(
    tdfilter,
    DivergenceError,
    EstimatorError,
    "The estimator diverged during a run. ``run`` holds the rows up to its divergence (a simulation's truth to the end, the estimates NaN after), ``step`` and ``time`` say where."
);

fn scenario_error(e: impl std::fmt::Display) -> PyErr {
    ScenarioError::new_err(python_words(&e.to_string()))
}
/// An I/O error on `path` as the `OSError` subclass of its cause.
fn os_error(path: &std::path::Path, e: std::io::Error) -> PyErr {
    let message = format!("{}: {e}", path.display());
    match e.kind() {
        std::io::ErrorKind::NotFound => pyo3::exceptions::PyFileNotFoundError::new_err(message),
        std::io::ErrorKind::PermissionDenied => {
            pyo3::exceptions::PyPermissionError::new_err(message)
        }
        _ => pyo3::exceptions::PyOSError::new_err(message),
    }
}

/// A message of the core library in Python's words: the core names the command line's
/// flags (`--delay`, `tdfilter fit --fit NAME`, `--estimator ekf`, `--max-memory`), which
/// a Python call spells as arguments (`delay=`, `fit=["NAME"]`, `estimator="ekf"`, the
/// scenario's `[run] max_memory`). Every message a Python call surfaces from the core goes
/// through it (errors and `fit`'s warnings).
pub(crate) fn python_words(message: &str) -> String {
    if !message.contains("--") {
        return message.to_owned();
    }
    let mut s = message.to_owned();
    for (from, to) in [
        (
            "(fit --without-delay compares the model without the delayed term)",
            "(the command line's `tdfilter fit --without-delay` compares the model without the delayed term; Python's fit has no such test)",
        ),
        (" or `simulate --input FILE`", ""),
        ("(--max-memory, [run] max_memory)", "([run] max_memory)"),
    ] {
        s = s.replace(from, to);
    }
    // `--fit a,b` is the list `fit=["a", "b"]`
    let names = |v: &str| format!("fit={:?}", v.split(',').collect::<Vec<_>>());
    s = with_values(&s, "tdfilter fit --fit ", ",", names);
    s = with_values(&s, "--fit ", ",", names);
    s = with_values(&s, "--estimator ", "", |v| format!("estimator=\"{v}\""));
    for (from, to) in [
        ("--input-delay:", "input_delay:"),
        ("--input-delay", "input_delay="),
        ("--delay", "delay="),
        ("--stages", "stages="),
        ("--particles", "particles="),
        ("--set", "set="),
        ("--horizon", "horizon="),
        ("--max-memory", "[run] max_memory"),
        ("--observations", "the record (t, y)"),
    ] {
        s = s.replace(from, to);
    }
    s
}

/// `s` with each `flag VALUE` (the value a run of name characters and of `extra`) as
/// `to(VALUE)`.
fn with_values(s: &str, flag: &str, extra: &str, to: impl Fn(&str) -> String) -> String {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find(flag) {
        out.push_str(&rest[..i]);
        let after = &rest[i + flag.len()..];
        let end = after
            .find(|c: char| !(c.is_alphanumeric() || "_.-".contains(c) || extra.contains(c)))
            .unwrap_or(after.len());
        // a sentence's full stop is not part of the name
        let end = after[..end].trim_end_matches('.').len();
        if end == 0 {
            out.push_str(&rest[i..i + flag.len()]);
        } else {
            out.push_str(&to(&after[..end]));
        }
        rest = &after[end..];
    }
    out.push_str(rest);
    out
}

/// Calls whose work is under way (for a test that interrupts once the work has started).
static RUNNING: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// This process's thread pool for parallel work (profiles, Monte Carlo, particles), built
/// on first use and again in a forked child: a child of `fork` has none of its parent's
/// pool threads, so the parent's pool (and rayon's global one) would wait forever there.
fn pool() -> PyResult<Arc<rayon::ThreadPool>> {
    static POOL: std::sync::Mutex<Option<(u32, Arc<rayon::ThreadPool>)>> =
        std::sync::Mutex::new(None);
    let pid = std::process::id();
    let mut slot = POOL.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((owner, pool)) = slot.as_ref()
        && *owner == pid
    {
        return Ok(pool.clone());
    }
    if let Some((_, stale)) = slot.take() {
        // The parent's pool: its threads are not in this process; dropping it would
        // signal them, so it is left as it is.
        std::mem::forget(stale);
    }
    let pool = Arc::new(
        rayon::ThreadPoolBuilder::new()
            .thread_name(|i| format!("tdfilter-{i}"))
            .build()
            .map_err(|e| PyRuntimeError::new_err(format!("cannot start worker threads: {e}")))?,
    );
    *slot = Some((pid, pool.clone()));
    Ok(pool)
}

/// The work below which a call runs on the calling thread ([`sized`]): in the estimators'
/// own unit ([`EstimatorSpec::work_per_step`] times the steps), about a millisecond.
const SHORT_WORK: f64 = 1e6;

/// `work` of about `operations` ([`EstimatorSpec::work_per_step`] times the steps) with
/// the GIL released: short work that uses no worker threads (`parallel` false: not the
/// particle filter) on the calling thread — no thread spawned, over before a signal could
/// be looked for —, anything else through [`interruptible`].
fn sized<T: Send>(
    py: Python<'_>,
    cancel: &Arc<AtomicBool>,
    operations: f64,
    parallel: bool,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    if operations < SHORT_WORK && !parallel {
        return Ok(py.detach(work));
    }
    interruptible(py, cancel, work)
}

/// Run `work` in this process's pool ([`pool`]) with the GIL released, checking for
/// signals every 50 ms; on a signal, set `cancel`, wait for the work to stop and raise the
/// signal's exception.
fn interruptible<T: Send>(
    py: Python<'_>,
    cancel: &Arc<AtomicBool>,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    interruptible_with(py, cancel, work, |_| Ok(()))
}

/// [`interruptible`], calling `tick` with the GIL about twice a second while the work runs
/// (a progress callback); an exception it raises cancels the work and is raised.
fn interruptible_with<T: Send>(
    py: Python<'_>,
    cancel: &Arc<AtomicBool>,
    work: impl FnOnce() -> T + Send,
    mut tick: impl FnMut(Python<'_>) -> PyResult<()> + Send,
) -> PyResult<T> {
    let pool = pool()?;
    let mut ticked = std::time::Instant::now();
    let mut interrupted: Option<PyErr> = None;
    let out = py.detach(|| {
        std::thread::scope(|s| {
            let (done, finished) = std::sync::mpsc::channel::<()>();
            let handle = s.spawn(move || {
                /// Counts the work as under way until it ends, a panic included.
                struct Running;
                impl Drop for Running {
                    fn drop(&mut self) {
                        RUNNING.fetch_sub(1, Ordering::SeqCst);
                    }
                }
                RUNNING.fetch_add(1, Ordering::SeqCst);
                let running = Running;
                let out = pool.install(work);
                drop(running);
                let _ = done.send(());
                out
            });
            // Wake at once when the work ends; otherwise every 50 ms, to look for signals.
            while let Err(std::sync::mpsc::RecvTimeoutError::Timeout) =
                finished.recv_timeout(std::time::Duration::from_millis(50))
            {
                if interrupted.is_some() {
                    continue;
                }
                let due = ticked.elapsed() >= std::time::Duration::from_millis(500);
                let checked = Python::attach(|py| {
                    py.check_signals()?;
                    if due {
                        tick(py)?;
                    }
                    Ok::<(), PyErr>(())
                });
                if due {
                    ticked = std::time::Instant::now();
                }
                if let Err(e) = checked {
                    cancel.store(true, Ordering::Relaxed);
                    interrupted = Some(e);
                }
            }
            handle.join()
        })
    });
    if let Some(e) = interrupted {
        return Err(e);
    }
    out.map_err(|_| PyRuntimeError::new_err("the computation panicked"))
}

/// How many calls have work under way in this process (a test's "it has started").
#[pyfunction]
fn _running() -> usize {
    RUNNING.load(Ordering::SeqCst)
}

/// `obj` as float64 numbers, through `numpy.asarray(obj, dtype=float64)`: lists, integer
/// and float32 arrays, pandas Series and DataFrame columns, anything NumPy takes.
fn float_array<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<Bound<'py, numpy::PyArrayDyn<f64>>> {
    // already a float64 array (the common case, a run's column): taken as it is
    if let Ok(array) = obj.cast::<numpy::PyArrayDyn<f64>>() {
        return Ok(array.clone());
    }
    let np = py.import("numpy")?;
    // NumPy would drop an imaginary part with only a warning: a complex value is refused
    if np
        .call_method1("iscomplexobj", (obj,))
        .and_then(|b| b.is_truthy())
        .unwrap_or(false)
    {
        return Err(ScenarioError::new_err(format!(
            "{what}: complex numbers, expected real ones"
        )));
    }
    let kwargs = pyo3::types::PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let array = np
        .call_method("asarray", (obj,), Some(&kwargs))
        .map_err(|e| {
            ScenarioError::new_err(format!(
                "{what}: cannot be read as float64 numbers ({})",
                e.value(py)
            ))
        })?;
    array
        .cast_into::<numpy::PyArrayDyn<f64>>()
        .map_err(|e| ScenarioError::new_err(format!("{what}: not a float64 array ({e})")))
}

/// A non-negative integer below 2⁶⁴ (a seed, a count), or a `ValueError` saying so.
fn whole(obj: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<Option<u64>> {
    let Some(obj) = obj else { return Ok(None) };
    match obj.extract::<u64>() {
        Ok(v) => Ok(Some(v)),
        Err(_) => Err(ScenarioError::new_err(format!(
            "{what}: expected a whole number from 0 to 2**64 - 1, got {}",
            obj.repr().map_or_else(|_| "?".into(), |r| r.to_string())
        ))),
    }
}

/// A count (`particles`, `stages`): a whole number, or a `ValueError` saying so.
fn count(obj: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<Option<usize>> {
    whole(obj, what)?
        .map(|v| {
            usize::try_from(v)
                .map_err(|_| ScenarioError::new_err(format!("{what}: {v} is too large")))
        })
        .transpose()
}

/// A list of names (`["theta", "model.b"]`); a bare string is refused rather than read
/// as its characters.
fn names(obj: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<Option<Vec<String>>> {
    let Some(obj) = obj else { return Ok(None) };
    if let Ok(text) = obj.cast::<pyo3::types::PyString>() {
        // a str is a sequence of one-letter names: a type error, as the stubs say
        return Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "{what}: expected a list of names such as [{text:?}], not the string {text:?}"
        )));
    }
    obj.extract::<Vec<String>>()
        .map(Some)
        .map_err(|_| ScenarioError::new_err(format!("{what}: expected a list of names (strings)")))
}

/// The estimators' options given as keywords (`particles=`, `stages=`: one per line of the
/// library's table, [`EstimatorOption`]), each a whole number in its range; `None` is the
/// default. An unknown keyword is a `TypeError`, as Python's own.
fn options_from_keywords(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<EstimatorOptions> {
    let mut options = EstimatorOptions::default();
    for (key, value) in kwargs.into_iter().flatten() {
        let name: String = key.extract()?;
        let option: EstimatorOption = name.parse().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "unexpected keyword argument '{name}' (the estimators' options are {})",
                EstimatorOption::ALL
                    .iter()
                    .map(|o| o.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
        if let Some(v) = count(Some(&value).filter(|v| !v.is_none()), &name)? {
            options.set(option, v).map_err(scenario_error)?;
        }
    }
    Ok(options)
}

mod filter;
mod fit;
mod predictive;
mod records;
mod reused;
mod run;
mod scenario;
mod summary;
mod text;

use run::{_run_from_state, Columns, Run, Table, run_error};
use scenario::{_scenario_from_state, Scenario};
use summary::{_summary_from_state, Summary};

/// What `__reduce__` returns: the constructor and its arguments.
type Reduced<'py, T> = (Bound<'py, PyAny>, T);

/// The likelihood-ratio interval of a profiled delay at `level` (the core's
/// `lr_interval`): what `FitResult.conf_int(alpha)` gives a delay; `None` at an open end.
#[pyfunction]
fn _lr_interval(
    grid: Vec<f64>,
    loglik: Vec<f64>,
    level: f64,
    dead_time: bool,
) -> PyResult<(Option<f64>, Option<f64>)> {
    use tdfilter::studies::fit::{DelayKind, lr_interval};
    let kind = if dead_time {
        DelayKind::Input
    } else {
        DelayKind::State
    };
    lr_interval(&grid, &loglik, level, kind).map_err(scenario_error)
}

/// The estimators' names, as ``estimator=`` takes them (model.md §8).
///
/// Returns
/// -------
/// list of str
///
/// Examples
/// --------
/// >>> "gaussian-closure" in tdfilter.estimators()
/// True
#[pyfunction]
fn estimators() -> Vec<&'static str> {
    Estimator::ALL.iter().map(|e| e.name()).collect()
}

/// One line of the options table: the estimator, the default, the range and the help.
type OptionLine = (String, usize, (usize, usize), &'static str);

/// The estimators' options: the keywords of ``simulate``, ``filter``, ``fit`` and
/// ``compare``.
///
/// Returns
/// -------
/// dict
///     ``{name: (estimator, default, (lo, hi), help)}``.
///
/// Examples
/// --------
/// >>> tdfilter.estimator_options()["particles"][0]
/// 'pf'
#[pyfunction]
fn estimator_options() -> std::collections::BTreeMap<&'static str, OptionLine> {
    EstimatorOption::ALL
        .iter()
        .map(|o| {
            (
                o.name(),
                (
                    // the estimators that take it (one today), by name
                    o.estimators()
                        .map(|e| e.name())
                        .collect::<Vec<_>>()
                        .join(","),
                    o.default_value(),
                    o.range(),
                    o.help(),
                ),
            )
        })
        .collect()
}

#[pymodule]
fn _tdfilter(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add_class::<Run>()?;
    m.add_class::<Summary>()?;
    m.add_function(wrap_pyfunction!(_scenario_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(_summary_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(_run_from_state, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(estimators, m)?)?;
    m.add_function(wrap_pyfunction!(estimator_options, m)?)?;
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("EstimatorError", m.py().get_type::<EstimatorError>())?;
    m.add("DivergenceError", m.py().get_type::<DivergenceError>())?;
    m.add_function(wrap_pyfunction!(_running, m)?)?;
    m.add_function(wrap_pyfunction!(_lr_interval, m)?)?;
    Ok(())
}
