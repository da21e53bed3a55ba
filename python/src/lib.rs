//! `stresslet._stresslet`: the native half of the Python package. The pure-Python layer in
//! `stresslet/` wraps it into the documented API; nothing here is meant to be called directly.
//!
//! Long calls release the GIL and return to Python every 50 ms to check for signals, so
//! Ctrl-C raises `KeyboardInterrupt` with the state left at the last completed step.

use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use stresslet_run::{Driver, MemorySink, Pause, RunError, Sink, Status};
use stresslet_scene::Scene;

/// How long native code runs before it checks for Ctrl-C.
const SLICE: Duration = Duration::from_millis(50);

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn run_error(e: RunError) -> PyErr {
    if e.is_input_error() {
        PyValueError::new_err(e.to_string())
    } else {
        PyRuntimeError::new_err(e.to_string())
    }
}

/// A scene: its text, where it came from, and the overrides applied (validated on every change).
#[pyclass(module = "stresslet._stresslet", name = "Scene")]
#[derive(Clone)]
struct PyScene {
    text: String,
    origin: String,
    stem: String,
    overrides: Vec<String>,
    toml: String,
}

impl PyScene {
    fn parse(&self) -> PyResult<Scene> {
        stresslet_scene::parse(&self.text, &self.origin, &self.stem, &self.overrides)
            .map_err(value_error)
    }

    fn build(text: String, origin: String, stem: String, overrides: Vec<String>) -> PyResult<Self> {
        let mut s = PyScene {
            text,
            origin,
            stem,
            overrides,
            toml: String::new(),
        };
        s.toml = s.parse()?.toml;
        Ok(s)
    }
}

#[pymethods]
impl PyScene {
    /// A scene file or a bundled scene name, with `KEY=VALUE` overrides.
    #[staticmethod]
    fn load(path_or_name: &str, overrides: Vec<String>) -> PyResult<Self> {
        let p = std::path::Path::new(path_or_name);
        let (text, origin, stem) = if p.exists() {
            // a FIFO or a device is refused, not read (it would block forever)
            let text = stresslet_scene::read_text_file(p).map_err(value_error)?;
            let stem = p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            (text, p.display().to_string(), stem)
        } else {
            // bundled scenes (and the error for unknown names) come from the scene crate
            let s = stresslet_scene::load(path_or_name, &[]).map_err(value_error)?;
            let text = stresslet_scene::bundled(path_or_name)
                .map(str::to_string)
                .unwrap_or(s.toml);
            (
                text,
                format!("bundled scene `{path_or_name}`"),
                path_or_name.to_string(),
            )
        };
        Self::build(text, origin, stem, overrides)
    }

    /// Scene text (TOML).
    #[staticmethod]
    fn from_text(text: String, name: String) -> PyResult<Self> {
        Self::build(text, "scene text".into(), name, vec![])
    }

    /// Applies one override (`value` is TOML) and validates the result.
    fn set(&mut self, key: &str, value: &str) -> PyResult<()> {
        let mut next = self.clone();
        next.overrides.push(format!("{key}={value}"));
        next.toml = next.parse()?.toml;
        *self = next;
        Ok(())
    }

    /// The scene as TOML after overrides (what run files store).
    #[getter]
    fn toml(&self) -> String {
        self.toml.clone()
    }

    /// A summary of the parsed scene.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.parse()?;
        let d = PyDict::new(py);
        d.set_item("name", &s.name)?;
        d.set_item("model", s.model_name())?;
        d.set_item("fields", s.model.field_names().to_vec())?;
        // the domain as the scene gives it: n and L on a line; nx, ny, Lx, Ly on a plane; also
        // nz, Lz in a box
        let dom = &s.domain;
        d.set_item("dim", dom.dim())?;
        match *dom {
            stresslet_model::Domain::Plane { .. } | stresslet_model::Domain::Box { .. } => {
                for ((n, l), (kn, kl)) in dom.counts().into_iter().zip(dom.lengths()).zip([
                    ("nx", "Lx"),
                    ("ny", "Ly"),
                    ("nz", "Lz"),
                ]) {
                    d.set_item(kn, n)?;
                    d.set_item(kl, l)?;
                }
            }
            _ => {
                d.set_item("n", dom.nx())?;
                d.set_item("L", dom.x_length())?;
                d.set_item("boundary", dom.boundary().as_str())?;
            }
        }
        d.set_item("domain", dom.describe())?;
        d.set_item("t_end", s.t_end)?;
        d.set_item("every", s.every)?;
        d.set_item(
            "method",
            if matches!(s.method, stresslet_scene::Method::Spectral) {
                "spectral"
            } else {
                "fv"
            },
        )?;
        d.set_item("scheme", s.scheme_name())?;
        d.set_item("description", &s.description)?;
        Ok(d)
    }
}

/// A simulation: the engine's run driver, recording in memory.
// `unsendable`: the stepper and observers are `Send`, not `Sync`; a simulation belongs to the
// Python thread that made it (it still releases the GIL while it computes)
#[pyclass(module = "stresslet._stresslet", name = "Simulation", unsendable)]
struct PySim {
    driver: Driver<'static>,
    sink: MemorySink,
}

/// One slice of native work: it is over after [`SLICE`], or when `stop` is set.
struct Slice {
    start: Instant,
    stop: AtomicBool,
}

impl Slice {
    /// Whether the slice should end (and mark it so, for loops that only see `stop`).
    fn over(&self) -> bool {
        if self.start.elapsed() >= SLICE {
            self.stop.store(true, Ordering::Relaxed);
        }
        self.stop.load(Ordering::Relaxed)
    }
}

/// Runs `work` without the GIL in slices of about 50 ms, checking for Ctrl-C between slices.
/// `work(slice)` must return once `slice.over()`; it returns whether it is done.
fn sliced<F>(py: Python<'_>, mut work: F) -> PyResult<()>
where
    F: FnMut(&Slice) -> Result<bool, RunError> + Send,
{
    loop {
        let slice = Slice {
            start: Instant::now(),
            stop: AtomicBool::new(false),
        };
        let done = py.allow_threads(|| work(&slice)).map_err(run_error)?;
        py.check_signals()?;
        if done {
            return Ok(());
        }
    }
}

impl PySim {
    /// The x and y axes of a plane or a box (`None` on a line).
    fn plane(&self) -> Option<(&[f64], &[f64])> {
        let g = self.driver.stepper().grid();
        (g.domain().dim() >= 2).then(|| (g.axis(0), g.axis(1)))
    }
}

/// The array shape of a grid's values, slowest axis first ((ny, nx) on a plane, (nz, ny, nx)
/// in a box), `None` on a line.
fn array_shape(g: &stresslet_model::Grid) -> Option<Vec<usize>> {
    (g.domain().dim() >= 2).then(|| g.axes().iter().rev().map(Vec::len).collect())
}

#[pymethods]
impl PySim {
    #[new]
    #[pyo3(signature = (scene, allow_ill_posed = false))]
    fn new(scene: &PyScene, allow_ill_posed: bool) -> PyResult<Self> {
        let s = scene.parse()?;
        let prepared = stresslet_run::prepare(s, allow_ill_posed)
            .map_err(|e| run_error(e.ill_posed_switch("allow_ill_posed=True")))?;
        let mut driver = Driver::new(prepared, vec![]);
        let mut sink = MemorySink::default();
        driver.start(&mut sink).map_err(run_error)?;
        Ok(PySim { driver, sink })
    }

    /// Takes `n` accepted steps (fewer if the run ends). Returns the steps taken.
    fn step(&mut self, py: Python<'_>, n: usize) -> PyResult<usize> {
        let mut taken = 0usize;
        let (driver, sink) = (&mut self.driver, &mut self.sink);
        let r = sliced(py, |slice| {
            while taken < n && !slice.over() {
                if !driver.step(sink)? {
                    return Ok(true);
                }
                taken += 1;
            }
            Ok(taken >= n)
        });
        r.map(|_| taken)
    }

    /// Runs to `t_end` (the scene's, or a new one) with output every `every`. With a
    /// `callback`, it is called after each snapshot with this simulation.
    #[pyo3(signature = (t_end = None, every = None, callback = None))]
    fn run(
        slf: &Bound<'_, Self>,
        t_end: Option<f64>,
        every: Option<f64>,
        callback: Option<PyObject>,
    ) -> PyResult<()> {
        let py = slf.py();
        {
            let mut me = slf.borrow_mut();
            // what a call leaves out is the scene's, not what an earlier call asked for
            let (te, ev) = (
                t_end.unwrap_or(me.driver.scene.t_end),
                every.unwrap_or(me.driver.scene.every),
            );
            if !(te.is_finite() && te > 0.0) {
                return Err(value_error(format!(
                    "t_end = {}: must be finite and > 0",
                    stresslet_model::show(te)
                )));
            }
            if !(ev.is_finite() && ev > 0.0) {
                return Err(value_error(format!(
                    "every = {}: must be finite and > 0",
                    stresslet_model::show(ev)
                )));
            }
            check_schedule(&me.driver, te, ev)?;
            if (te, ev) != me.driver.schedule() {
                me.driver.set_schedule(te, ev);
            }
        }
        loop {
            let (done, new_snapshots) = {
                let mut me = slf.borrow_mut();
                let me = &mut *me;
                let before = me.sink.t.len();
                let want_callback = callback.is_some();
                let (driver, sink) = (&mut me.driver, &mut me.sink);
                let mut finished = false;
                sliced(py, |slice| {
                    let target = driver.schedule().0;
                    let mut after = |_: &Driver, s: &dyn Sink| {
                        if want_callback && s.counts().0 > before {
                            slice.stop.store(true, Ordering::Relaxed);
                        }
                        slice.over();
                        Ok(())
                    };
                    let p = driver.advance(target, sink, Some(&slice.stop), &mut after)?;
                    finished = p != Pause::Interrupted;
                    Ok(true)
                })?;
                (finished, me.sink.t.len() > before)
            };
            if new_snapshots {
                if let Some(cb) = &callback {
                    cb.call1(py, (slf.clone(),))?;
                }
            }
            if done {
                return Ok(());
            }
        }
    }

    /// Time.
    #[getter]
    fn t(&self) -> f64 {
        self.driver.stepper().t()
    }

    /// The scene's end time (`time.t_end`).
    #[getter]
    fn scene_t_end(&self) -> f64 {
        self.driver.scene.t_end
    }

    /// Size of the next step.
    #[getter]
    fn dt(&self) -> f64 {
        self.driver.stepper().dt()
    }

    /// Grid (a copy).
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.driver.stepper().x().to_vec().into_pyarray(py)
    }

    /// The 2D grid's y axis (a copy), or `None` for a 1D run.
    #[getter]
    fn y<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.plane().map(|(_, ys)| ys.to_vec().into_pyarray(py))
    }

    /// The 3D grid's z axis (a copy), or `None` in 1D and 2D.
    #[getter]
    fn z<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        let g = self.driver.stepper().grid();
        (g.domain().dim() == 3).then(|| g.axis(2).to_vec().into_pyarray(py))
    }

    /// `(ny, nx)` of a 2D run's working grid, `(nz, ny, nx)` of a 3D one, `None` in 1D.
    #[getter]
    fn shape(&self) -> Option<Vec<usize>> {
        array_shape(self.driver.stepper().grid())
    }

    /// The shape of a run's snapshots (the starting grid, which an adaptive run's working
    /// grid refines): `(ny, nx)` in 2D, `(nz, ny, nx)` in 3D, `None` in 1D.
    #[getter]
    fn snapshot_shape(&self) -> Option<Vec<usize>> {
        array_shape(self.driver.stepper().output_grid())
    }

    /// x of the snapshots' grid (on a plane its x axis).
    #[getter]
    fn snapshot_x<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let g = self.driver.stepper().output_grid();
        g.axis(0).to_vec().into_pyarray(py)
    }

    /// Times the working grid has doubled (adaptive resolution, `domain.adaptive`).
    #[getter]
    fn refinements(&self) -> u32 {
        self.driver.stepper().refinements()
    }

    /// The x axis of a 2D run (a copy), or `None`.
    #[getter]
    fn x_axis<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.plane().map(|(xs, _)| xs.to_vec().into_pyarray(py))
    }

    /// Field names.
    #[getter]
    fn names(&self) -> Vec<&'static str> {
        self.driver.names().to_vec()
    }

    /// The current fields, by name (copies).
    #[getter]
    fn fields<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (n, f) in self.driver.names().iter().zip(self.driver.fields()) {
            d.set_item(n, f.clone().into_pyarray(py))?;
        }
        Ok(d)
    }

    /// Snapshot times so far.
    #[getter]
    fn times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.sink.t.clone().into_pyarray(py)
    }

    /// All snapshots of one field, nt × nx (a copy).
    fn snapshots<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let names = self.driver.names();
        let f = names.iter().position(|n| *n == name).ok_or_else(|| {
            value_error(format!("no field `{name}` (fields: {})", names.join(", ")))
        })?;
        let rows: Vec<Vec<f64>> = self.sink.snapshots.iter().map(|s| s[f].clone()).collect();
        PyArray2::from_vec2(py, &rows).map_err(value_error)
    }

    /// On a moving mesh (`space.method = "moving"`), every snapshot's node positions, nt × n
    /// (a copy: row k holds the nodes of snapshot k); `None` on a fixed grid.
    #[getter]
    fn mesh<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        if self.sink.mesh.is_empty() {
            return Ok(None);
        }
        PyArray2::from_vec2(py, &self.sink.mesh)
            .map(Some)
            .map_err(value_error)
    }

    /// Per-step diagnostics so far, by column (copies).
    #[getter]
    fn diagnostics<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.driver.flush(&mut self.sink).map_err(run_error)?;
        let d = PyDict::new(py);
        for (n, c) in self
            .driver
            .diagnostic_names()
            .iter()
            .zip(&self.sink.diagnostics)
        {
            d.set_item(n, c.clone().into_pyarray(py))?;
        }
        Ok(d)
    }

    /// `running`, or how the run ended.
    #[getter]
    fn status(&self) -> String {
        self.driver
            .end()
            .map_or_else(|| Status::Running.to_string(), |e| e.status.to_string())
    }

    /// The summary (as `summary.json` would hold it), as a dict.
    fn summary(&mut self, py: Python<'_>) -> PyResult<PyObject> {
        self.driver.flush(&mut self.sink).map_err(run_error)?;
        let cell = self.driver.cell_report();
        let mut s = self.driver.summary(None, self.sink.counts());
        if let Some(report) = cell {
            s.reports.insert("cell".into(), report);
        }
        to_py(py, &serde_json::to_value(&s).map_err(value_error)?)
    }

    /// Writes everything recorded into an HDF5 run file, the CLI's format.
    fn save(&mut self, path: &str) -> PyResult<()> {
        self.driver.flush(&mut self.sink).map_err(run_error)?;
        let final_fields = self.driver.output_fields().to_vec();
        // a free cell's displacement beside the last state, as the CLI writes it
        let extras = self.driver.final_extras();
        let extra: Vec<(&str, &[f64])> = extras.iter().map(|(n, v)| (*n, v.as_slice())).collect();
        let d = &self.driver;
        let io = |e: stresslet_io::IoError| PyRuntimeError::new_err(e.to_string());
        let mut w =
            stresslet_run::create_run_file(std::path::Path::new(path), d).map_err(run_error)?;
        for (k, (t, s)) in self.sink.t.iter().zip(&self.sink.snapshots).enumerate() {
            let mesh = self.sink.mesh.get(k).map(Vec::as_slice);
            w.append_snapshot_on(*t, s, mesh).map_err(io)?;
        }
        w.append_diagnostics(&self.sink.diagnostics).map_err(io)?;
        let status = d.end().map_or(Status::Running, |e| e.status);
        w.finish(d.stepper().t(), &final_fields, &extra, status)
            .map_err(io)?;
        Ok(())
    }
}

fn model_of(scene: &PyScene) -> PyResult<std::sync::Arc<dyn stresslet_model::Model>> {
    // in 2D the longitudinal reduction (B + mu, eta + eta_s), as `stresslet linear`
    scene.parse()?.build_linear_model().map_err(value_error)
}

/// The linear matrix M(q) of the scene's model (n × n).
#[pyfunction]
fn linear_matrix<'py>(
    py: Python<'py>,
    scene: &PyScene,
    q: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let m = model_of(scene)?;
    let n = m.n_fields();
    let a = m.linear_matrix(q);
    let rows: Vec<Vec<f64>> = (0..n).map(|i| a[i][..n].to_vec()).collect();
    PyArray2::from_vec2(py, &rows).map_err(value_error)
}

type Array2<'py> = Bound<'py, PyArray2<f64>>;

/// Eigenvalues of M(q) at each q, sorted by decreasing real part: (re, im), each nq × n.
#[pyfunction]
fn linear_dispersion<'py>(
    py: Python<'py>,
    scene: &PyScene,
    q: Vec<f64>,
) -> PyResult<(Array2<'py>, Array2<'py>)> {
    let m = model_of(scene)?;
    if let Some(bad) = q.iter().find(|v| !v.is_finite()) {
        return Err(value_error(format!("q = {bad}: must be finite")));
    }
    let (mut re, mut im) = (vec![], vec![]);
    for &qi in &q {
        let mut ev = stresslet_model::linear::eigenvalues_at(&*m, qi);
        ev.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
        re.push(ev.iter().map(|z| z.re).collect::<Vec<_>>());
        im.push(ev.iter().map(|z| z.im).collect::<Vec<_>>());
    }
    Ok((
        PyArray2::from_vec2(py, &re).map_err(value_error)?,
        PyArray2::from_vec2(py, &im).map_err(value_error)?,
    ))
}

/// A JSON value as the Python object it spells: dicts, lists, floats, ints, str, bool, None.
fn to_py(py: Python<'_>, v: &serde_json::Value) -> PyResult<PyObject> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None(),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any().unbind(),
        Value::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any().unbind(),
            (None, Some(f)) => f.into_pyobject(py)?.into_any().unbind(),
            _ => py.None(),
        },
        Value::String(t) => t.into_pyobject(py)?.into_any().unbind(),
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| to_py(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any().unbind()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any().unbind()
        }
    })
}

/// The linear report over the box modes (what `stresslet linear --json` prints), as a dict:
/// phase, B̃0, fastest mode, λ there, the dispersion (numpy arrays q, re, im),
/// well-posedness, exceptional points and the model's own numbers.
#[pyfunction]
fn linear_phase(py: Python<'_>, scene: &PyScene) -> PyResult<PyObject> {
    let s = scene.parse()?;
    let m = s.build_linear_model().map_err(value_error)?;
    let modes = s.linear_modes();
    let r = stresslet_model::linear::analyse(&*m, &modes);
    to_py(py, &serde_json::to_value(&r).map_err(value_error)?)
}

/// JSON (from a Python dict) to TOML text.
#[pyfunction]
fn json_to_toml(json: &str) -> PyResult<String> {
    let v: serde_json::Value = serde_json::from_str(json).map_err(value_error)?;
    let t: toml::Table = toml::Table::try_from(v).map_err(value_error)?;
    toml::to_string(&t).map_err(value_error)
}

/// A text file's contents, refusing what is not a regular file (a FIFO would block forever).
#[pyfunction]
fn read_text(path: &str) -> PyResult<String> {
    stresslet_scene::read_text_file(std::path::Path::new(path)).map_err(value_error)
}

/// A sweep's shape: (points, axis keys, kind, result columns).
#[pyfunction]
fn sweep_info(text: &str) -> PyResult<(usize, Vec<String>, String, Vec<String>)> {
    let spec = stresslet_sweep::SweepSpec::parse(text).map_err(value_error)?;
    let header = stresslet_sweep::header(&spec);
    let kind = match spec.kind {
        stresslet_sweep::Kind::Linear => "linear",
        stresslet_sweep::Kind::Nonlinear => "nonlinear",
    };
    Ok((
        spec.len(),
        spec.axes.iter().map(|a| a.key.clone()).collect(),
        kind.into(),
        header.split(',').map(str::to_string).collect(),
    ))
}

/// Computes the sweep points `ids` (in parallel, without the GIL); each result is the row of
/// the CLI's `points.csv` as a dict of typed values by column (ints, floats, None for a
/// missing number, str for class and status).
#[pyfunction]
fn sweep_points(py: Python<'_>, text: &str, ids: Vec<usize>) -> PyResult<Vec<PyObject>> {
    let spec = stresslet_sweep::SweepSpec::parse(text).map_err(value_error)?;
    if let Some(bad) = ids.iter().find(|i| **i >= spec.len()) {
        return Err(value_error(format!(
            "point {bad} out of range (the sweep has {} points)",
            spec.len()
        )));
    }
    let mut out = Vec::with_capacity(ids.len());
    let mut next = 0usize;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    while next < ids.len() {
        let block: Vec<usize> = ids[next..(next + threads).min(ids.len())].to_vec();
        let rows: Vec<Option<serde_json::Value>> = py.allow_threads(|| {
            std::thread::scope(|s| {
                let handles: Vec<_> = block
                    .iter()
                    .map(|id| {
                        let spec = &spec;
                        s.spawn(move || {
                            let r = stresslet_sweep::run_point(spec, *id);
                            serde_json::Value::Object(stresslet_sweep::row_values(spec, &r))
                        })
                    })
                    .collect();
                handles.into_iter().map(|h| h.join().ok()).collect()
            })
        });
        for r in rows {
            let r = r.ok_or_else(|| PyRuntimeError::new_err("a sweep point panicked"))?;
            out.push(to_py(py, &r)?);
        }
        next += block.len();
        py.check_signals()?;
    }
    Ok(out)
}

/// Runs a sweep into a directory as `stresslet sweep` does (points.csv appended as each point
/// finishes, sweep.h5, phase_diagram.png; `resume` skips the points already there). The sweep
/// runs on its own threads; every 100 ms this checks for Ctrl-C (the points in flight finish,
/// then `KeyboardInterrupt`: the directory resumes) and calls `progress(done, total)` when
/// given. Returns the points computed by this call.
#[pyfunction]
#[pyo3(signature = (text, dir, resume, threads, progress = None))]
fn sweep_dir(
    py: Python<'_>,
    text: &str,
    dir: &str,
    resume: bool,
    threads: usize,
    progress: Option<PyObject>,
) -> PyResult<usize> {
    use std::sync::atomic::AtomicUsize;
    use std::sync::Arc;
    let spec = stresslet_sweep::SweepSpec::parse(text).map_err(value_error)?;
    let interrupt = Arc::new(AtomicBool::new(false));
    let done = Arc::new(AtomicUsize::new(0));
    let total = Arc::new(AtomicUsize::new(spec.len()));
    let worker = {
        let (interrupt, done, total) = (interrupt.clone(), done.clone(), total.clone());
        let dir = std::path::PathBuf::from(dir);
        std::thread::spawn(move || {
            let report = move |d: usize, t: usize, _failed: usize| {
                done.store(d, Ordering::Relaxed);
                total.store(t, Ordering::Relaxed);
            };
            let opts = stresslet_sweep::SweepOptions {
                threads,
                resume,
                shard: None,
                progress: Some(&report),
                interrupt: Some(interrupt),
            };
            stresslet_sweep::run_sweep(&spec, &dir, &opts)
                .map_err(|e| (e.is_input_error(), e.to_string()))
        })
    };
    let mut shown = usize::MAX;
    loop {
        let finished = py.allow_threads(|| {
            let until = Instant::now() + Duration::from_millis(100);
            while Instant::now() < until && !worker.is_finished() {
                std::thread::sleep(Duration::from_millis(5));
            }
            worker.is_finished()
        });
        let d = done.load(Ordering::Relaxed);
        if let Some(cb) = &progress {
            if d != shown {
                shown = d;
                cb.call1(py, (d, total.load(Ordering::Relaxed)))?;
            }
        }
        if let Err(e) = py.check_signals() {
            interrupt.store(true, Ordering::Relaxed);
            let _ = py.allow_threads(|| worker.join());
            return Err(e);
        }
        if finished {
            break;
        }
    }
    let result = worker
        .join()
        .map_err(|_| PyRuntimeError::new_err("the sweep panicked"))?;
    result.map_err(|(input, message)| {
        if input {
            PyValueError::new_err(message)
        } else {
            PyRuntimeError::new_err(message)
        }
    })
}

/// A run file's contents: `(x, y or None, t, [(name, nt × n snapshots)], [(column, values)],
/// scene TOML, status, z or None)`; 2D and 3D snapshots are flattened row-major per snapshot.
/// With `snapshots = False` every field comes with no snapshots (0 × 0): read them with
/// `read_frames`.
#[pyfunction]
#[pyo3(signature = (path, snapshots = true))]
#[allow(clippy::type_complexity)]
fn read_run<'py>(
    py: Python<'py>,
    path: &str,
    snapshots: bool,
) -> PyResult<(
    Bound<'py, PyArray1<f64>>,
    Option<Bound<'py, PyArray1<f64>>>,
    Bound<'py, PyArray1<f64>>,
    Vec<(String, Bound<'py, PyArray2<f64>>)>,
    Vec<(String, Bound<'py, PyArray1<f64>>)>,
    String,
    String,
    Option<Bound<'py, PyArray1<f64>>>,
)> {
    let p = std::path::Path::new(path);
    let data = py
        .allow_threads(|| {
            if snapshots {
                stresslet_io::read_run(p)
            } else {
                stresslet_io::read_run_header(p)
            }
        })
        .map_err(value_error)?;
    let solid = !data.z.is_empty();
    let plane = data.is_plane() || solid;
    let mut fields = vec![];
    for (name, snaps) in data.fields {
        let width = snaps.first().map_or(0, Vec::len);
        let flat: Vec<f64> = snaps.into_iter().flatten().collect();
        let nt = flat.len().checked_div(width).unwrap_or(0);
        let arr = numpy::ndarray::Array2::from_shape_vec((nt, width), flat).map_err(value_error)?;
        fields.push((name, arr.into_pyarray(py)));
    }
    Ok((
        data.x.into_pyarray(py),
        plane.then(|| data.y.into_pyarray(py)),
        data.t.into_pyarray(py),
        fields,
        data.diagnostics
            .into_iter()
            .map(|(n, v)| (n, v.into_pyarray(py)))
            .collect(),
        data.scene,
        data.status,
        solid.then(|| data.z.into_pyarray(py)),
    ))
}

/// Snapshots `ks` (all, without) of one field of a run file, one read each: `(len(ks), n)`,
/// flattened row-major per snapshot. A box run's series need not fit in memory.
#[pyfunction]
#[pyo3(signature = (path, name, ks = None))]
fn read_frames<'py>(
    py: Python<'py>,
    path: &str,
    name: &str,
    ks: Option<Vec<usize>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let p = std::path::Path::new(path);
    let (flat, rows) = py
        .allow_threads(|| {
            let frames = stresslet_io::RunFrames::open(p)?;
            let ks = ks.unwrap_or_else(|| (0..frames.t.len()).collect());
            let mut flat = vec![];
            for &k in &ks {
                flat.extend(frames.frame(name, k)?);
            }
            Ok::<_, stresslet_io::IoError>((flat, ks.len()))
        })
        .map_err(value_error)?;
    let width = flat.len().checked_div(rows).unwrap_or(0);
    let arr = numpy::ndarray::Array2::from_shape_vec((rows, width), flat).map_err(value_error)?;
    Ok(arr.into_pyarray(py))
}

/// The node positions of every snapshot of a moving-mesh run (`/mesh/x`, nt × n), or `None`
/// for a run on a fixed grid.
#[pyfunction]
fn read_nodes<'py>(py: Python<'py>, path: &str) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
    let p = std::path::Path::new(path);
    let rows = py
        .allow_threads(|| {
            let frames = stresslet_io::RunFrames::open(p)?;
            if !frames.moving {
                return Ok(None);
            }
            (0..frames.t.len())
                .map(|k| frames.nodes(k))
                .collect::<Result<Vec<_>, _>>()
                .map(Some)
        })
        .map_err(value_error)?;
    rows.map(|r| PyArray2::from_vec2(py, &r).map_err(value_error))
        .transpose()
}

/// The CLI's bounds on a run's output and work, for a schedule set from Python: at most
/// `MAX_SNAPSHOTS` regular snapshots from now to `t_end`, at least `t_end / time.dt_max` steps
/// within `MAX_STEPS`, and the snapshots a `Simulation` holds in memory within half of what
/// the process can allocate (`1e300` and `1e-300` were accepted, and the snapshots piled up
/// until the process aborted).
fn check_schedule(driver: &Driver, te: f64, ev: f64) -> PyResult<()> {
    use stresslet_model::show;
    let left = (te - driver.stepper().t()).max(0.0);
    let snaps = left / ev;
    if snaps > stresslet_scene::MAX_SNAPSHOTS {
        return Err(value_error(format!(
            "every = {}: (t_end - t) / every = {snaps:.3e} snapshots, more than {:e} (raise every)",
            show(ev),
            stresslet_scene::MAX_SNAPSHOTS
        )));
    }
    let dt_max = driver.scene.time.dt_max;
    if left / dt_max > stresslet_scene::MAX_STEPS {
        return Err(value_error(format!(
            "t_end = {}: (t_end - t) / time.dt_max = {:.3e} steps at least, more than {:e}",
            show(te),
            left / dt_max,
            stresslet_scene::MAX_STEPS
        )));
    }
    let st = driver.stepper();
    let per = (st.output_grid().len() * st.model().n_fields() * 8) as f64;
    let bytes = (snaps + 1.0) * per;
    let room = stresslet_io::memory::available_memory().unwrap_or(f64::INFINITY);
    if bytes > 0.5 * room {
        return Err(value_error(format!(
            "every = {}: {:.3e} snapshots held in memory need about {:.1} GiB, more than half the {:.1} GiB this process can allocate (raise every, or run it to a file with `stresslet run`)",
            show(ev),
            snaps,
            bytes / 2f64.powi(30),
            room / 2f64.powi(30)
        )));
    }
    Ok(())
}

/// A branch of travelling waves or periodic orbits (`stresslet continue`): a dict of its
/// columns, states and spectra; with `out`, the CLI's branch files are written there too.
#[pyfunction]
#[pyo3(signature = (scene, param, to, hopf = None, file = None, point = -1, orbit = false,
                    period = None, dt = 0.01, ds = 0.01, ds_max = 0.1, max_points = 200, out = None,
                    steady = false, force = false))]
#[allow(clippy::too_many_arguments)] // the keyword arguments of `stresslet.continuation`
fn continuation(
    py: Python<'_>,
    scene: &PyScene,
    param: String,
    to: f64,
    hopf: Option<usize>,
    file: Option<String>,
    point: i64,
    orbit: bool,
    period: Option<f64>,
    dt: f64,
    ds: f64,
    ds_max: f64,
    max_points: usize,
    out: Option<String>,
    steady: bool,
    force: bool,
) -> PyResult<PyObject> {
    use stresslet_continuation::front::{self, Begin, FrontError, Request};
    let begin = match (hopf, file) {
        (Some(m), None) if steady => Begin::Steady(Some(m)),
        (Some(m), None) => Begin::Hopf(Some(m)),
        (None, Some(f)) => Begin::File(std::path::PathBuf::from(f), point),
        _ => {
            return Err(PyValueError::new_err(
                "give exactly one start: hopf=N (0: the first met) or file=PATH",
            ))
        }
    };
    let (text, origin, stem, overrides) = (
        scene.text.clone(),
        scene.origin.clone(),
        scene.stem.clone(),
        scene.overrides.clone(),
    );
    let load: std::sync::Arc<front::SceneLoader> =
        std::sync::Arc::new(move |extra: &[String]| {
            let mut over = overrides.clone();
            over.extend_from_slice(extra);
            stresslet_scene::parse(&text, &origin, &stem, &over)
        });
    let req = Request {
        param,
        to,
        begin,
        orbit,
        period,
        dt,
        settings: stresslet_continuation::Settings {
            ds,
            ds_max,
            max_points,
            ..Default::default()
        },
    };
    let label = scene.stem.clone();
    let outcome = py
        .allow_threads(|| front::compute(load, &label, &req, &mut |_, _| {}))
        .map_err(|e| match e {
            FrontError::Input(m) => PyValueError::new_err(front::python_names(&m)),
            e @ FrontError::Write(_) => PyRuntimeError::new_err(e.to_string()),
        })?;
    if let Some(dir) = out {
        let dir = std::path::PathBuf::from(dir);
        std::fs::create_dir_all(&dir)
            .map_err(|e| PyValueError::new_err(format!("out {}: {e}", dir.display())))?;
        let _lock = stresslet_io::DirLock::acquire(&dir)
            .map_err(|e| PyValueError::new_err(format!("out {}: {e}", dir.display())))?;
        let old = front::existing_branch(&dir);
        if !force && !old.is_empty() {
            return Err(PyValueError::new_err(format!(
                "out {}: holds a branch ({}); pass force=True to replace it, or choose another directory",
                dir.display(),
                old.join(", ")
            )));
        }
        front::write(&dir, &outcome).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    }
    let o = &outcome;
    let d = PyDict::new(py);
    let col = |f: &dyn Fn(&front::Row) -> f64| -> Vec<f64> { o.rows.iter().map(f).collect() };
    d.set_item("param", &o.key)?;
    d.set_item("kind", o.what)?;
    d.set_item(o.key.as_str(), col(&|r| r.p).into_pyarray(py))?;
    d.set_item("c", col(&|r| r.c).into_pyarray(py))?;
    d.set_item(
        "period",
        col(&|r| r.period.unwrap_or(f64::NAN)).into_pyarray(py),
    )?;
    d.set_item("amplitude", col(&|r| r.amplitude).into_pyarray(py))?;
    d.set_item(
        "stable",
        o.rows.iter().map(|r| r.stable).collect::<Vec<bool>>(),
    )?;
    d.set_item(
        "bifurcation",
        o.rows
            .iter()
            .map(|r| {
                r.bifurcation
                    .as_ref()
                    .map_or(String::new(), |b| b.0.clone())
            })
            .collect::<Vec<String>>(),
    )?;
    d.set_item(
        "mode",
        o.rows.iter().map(|r| r.mode).collect::<Vec<usize>>(),
    )?;
    d.set_item(
        "unstable",
        o.rows.iter().map(|r| r.unstable).collect::<Vec<usize>>(),
    )?;
    d.set_item(
        o.spectrum.to_string() + "s",
        o.rows
            .iter()
            .map(|r| r.spectrum.iter().map(|z| (z.re, z.im)).collect::<Vec<_>>())
            .collect::<Vec<_>>(),
    )?;
    let x: Vec<f64> = (0..o.sys.n)
        .map(|j| j as f64 * o.sys.l / o.sys.n as f64)
        .collect();
    d.set_item("x", x.into_pyarray(py))?;
    let fields = PyDict::new(py);
    let grids: Vec<Vec<Vec<f64>>> = o.rows.iter().map(|r| o.sys.to_grid(&r.x)).collect();
    for (f, name) in o.sys.names.iter().enumerate() {
        let flat: Vec<f64> = grids.iter().flat_map(|g| g[f].iter().copied()).collect();
        let arr = numpy::ndarray::Array2::from_shape_vec((grids.len(), o.sys.n), flat)
            .map_err(value_error)?;
        fields.set_item(*name, arr.into_pyarray(py))?;
    }
    d.set_item("fields", fields)?;
    d.set_item("stop", o.stop.code())?;
    d.set_item("stop_reason", o.stop.to_string())?;
    d.set_item("report", &o.report)?;
    match &o.hopf {
        Some(h) => {
            let hd = PyDict::new(py);
            hd.set_item("p", h.p)?;
            hd.set_item("mode", h.mode)?;
            hd.set_item("omega", h.omega)?;
            hd.set_item("c", h.c)?;
            d.set_item("hopf", hd)?;
        }
        None => d.set_item("hopf", py.None())?,
    }
    Ok(d.into_any().unbind())
}

/// The engine version.
#[pyfunction]
fn version() -> &'static str {
    stresslet_run::VERSION
}

#[pymodule]
fn _stresslet(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScene>()?;
    m.add_class::<PySim>()?;
    m.add_function(wrap_pyfunction!(linear_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(linear_dispersion, m)?)?;
    m.add_function(wrap_pyfunction!(linear_phase, m)?)?;
    m.add_function(wrap_pyfunction!(json_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_info, m)?)?;
    m.add_function(wrap_pyfunction!(read_text, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_points, m)?)?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    m.add_function(wrap_pyfunction!(continuation, m)?)?;
    m.add_function(wrap_pyfunction!(read_run, m)?)?;
    m.add_function(wrap_pyfunction!(read_frames, m)?)?;
    m.add_function(wrap_pyfunction!(read_nodes, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_dir, m)?)?;
    Ok(())
}
