//! Scenarios and flights from Python: a scenario from a file, from TOML text or from a dict
//! (as JSON), with `--set` overrides; a flight's summary (the bytes of `summary.json`), its log
//! as numpy columns (the columns of `log.csv`), its vision log; campaigns (the JSON of
//! `ofsim campaign --out`). The GIL is released while a flight or a campaign flies.

use crate::errors;
use numpy::PyArray1;
use ofsim::campaign::{Plan, Profile};
use ofsim::log::{LogRow, COLUMNS};
use ofsim::metrics::Summary;
use ofsim::provenance::Provenance;
use ofsim::scenario::{parse_set_args, Scenario as Sc};
use ofsim::sweep::Shard;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Register the scenario and flight classes and functions in `m`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add_class::<Flown>()?;
    m.add_function(wrap_pyfunction!(fly, m)?)?;
    m.add_function(wrap_pyfunction!(campaign, m)?)?;
    Ok(())
}

/// A scenario, parsed and checked as `ofsim` does it.
#[pyclass(module = "ofuav._ofuav", frozen)]
#[derive(Clone)]
pub struct Scenario {
    pub sc: Sc,
    /// What it was read from, as the replay commands of a campaign name it.
    source: String,
    /// The overrides, as `--set` flags would give them.
    set: Vec<String>,
}

impl Scenario {
    fn replay_prefix(&self) -> String {
        let tool = if self.sc.needs_vision() {
            "ofvision"
        } else {
            "ofsim"
        };
        let sets: String = self.set.iter().map(|o| format!(" --set '{o}'")).collect();
        format!("{tool} campaign {}{sets}", self.source)
    }
}

#[pymethods]
impl Scenario {
    /// Read a scenario file, with `overrides` (`KEY=VALUE`, as `--set` takes them).
    #[staticmethod]
    #[pyo3(signature = (path, overrides=Vec::new()))]
    fn load(path: std::path::PathBuf, overrides: Vec<String>) -> PyResult<Self> {
        let set = parse_set_args(&overrides).map_err(errors::scenario)?;
        let sc = Sc::load(&path, &set).map_err(errors::scenario)?;
        Ok(Self {
            sc,
            source: path.display().to_string(),
            set: overrides,
        })
    }

    /// Parse TOML text; `name` names it in errors.
    #[staticmethod]
    #[pyo3(signature = (text, name="<string>".to_owned(), overrides=Vec::new()))]
    fn from_toml(text: &str, name: String, overrides: Vec<String>) -> PyResult<Self> {
        let set = parse_set_args(&overrides).map_err(errors::scenario)?;
        let sc = Sc::from_toml(text, &name, &set).map_err(errors::scenario)?;
        Ok(Self {
            sc,
            source: name,
            set: overrides,
        })
    }

    /// Parse a scenario given as JSON text of its tables (a dict in Python): turned into TOML
    /// and read as a file is, so that errors name its keys.
    #[staticmethod]
    #[pyo3(signature = (json, name="<dict>".to_owned(), overrides=Vec::new()))]
    fn from_json(json: &str, name: String, overrides: Vec<String>) -> PyResult<Self> {
        let value: toml::Value = serde_json::from_str(json)
            .map_err(|e| errors::scenario(format!("{name}: not a table of tables: {e}")))?;
        let text = toml::to_string(&value)
            .map_err(|e| errors::scenario(format!("{name}: cannot be written as TOML: {e}")))?;
        Self::from_toml(&text, name, overrides)
    }

    /// The same scenario with `seed` (every random draw's: the ground texture, the noise).
    fn with_seed(&self, seed: u64) -> Self {
        let mut s = self.clone();
        s.sc.seed = seed;
        s.set.push(format!("seed={seed}"));
        s
    }

    /// Its name.
    #[getter]
    fn name(&self) -> &str {
        &self.sc.name
    }

    /// Its seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.sc.seed
    }

    /// Whether something is measured from rendered frames (vision in the loop).
    #[getter]
    fn needs_vision(&self) -> bool {
        self.sc.needs_vision()
    }

    /// The controller's parameters this scenario flies (its `[controller]` with what the
    /// vehicle, camera and obstacles set), as JSON text.
    fn controller_params_json(&self) -> PyResult<String> {
        let p = self
            .sc
            .controller_params()
            .map_err(|e| errors::scenario(format!("{}: {e}", self.sc.name)))?;
        serde_json::to_string(&p).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The controller's mode (ofcore's name) and rate, Hz.
    #[getter]
    fn controller_mode(&self) -> PyResult<String> {
        match serde_json::to_value(self.sc.controller.mode) {
            Ok(serde_json::Value::String(s)) => Ok(s),
            _ => Err(PyValueError::new_err("the mode has no name")),
        }
    }

    /// The controller's rate, Hz.
    #[getter]
    fn controller_rate_hz(&self) -> f64 {
        self.sc.controller.rate_hz
    }

    /// The target, NED, m.
    #[getter]
    fn target_ned_m(&self) -> (f64, f64, f64) {
        let t = self.sc.target.position_ned_m;
        (t[0], t[1], t[2])
    }

    /// The scenario as flown (every default filled in), as JSON text.
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.sc).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    fn __repr__(&self) -> String {
        format!("Scenario({:?}, seed={})", self.sc.name, self.sc.seed)
    }
}

/// A flight: the bytes of its `summary.json`, its log columns, its vision log.
#[pyclass(module = "ofuav._ofuav", frozen)]
pub struct Flown {
    summary_json: String,
    rows: Vec<LogRow>,
    vision_rows: Vec<Vec<String>>,
}

#[pymethods]
impl Flown {
    /// `summary.json` as `ofsim fly` / `ofvision fly` write it (the summary, then its
    /// provenance).
    #[getter]
    fn summary_json(&self) -> &str {
        &self.summary_json
    }

    /// The log's columns (`log.csv`'s), each a float64 array; an empty cell is NaN.
    fn log<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, value) in COLUMNS {
            let col: Vec<f64> = self
                .rows
                .iter()
                .map(|r| value(r).unwrap_or(f64::NAN))
                .collect();
            d.set_item(*name, PyArray1::from_vec(py, col))?;
        }
        Ok(d)
    }

    /// The vision log (`vision.csv`'s columns and rows, as text), empty without vision.
    fn vision_log(&self) -> (Vec<&'static str>, Vec<Vec<String>>) {
        let cols = if self.vision_rows.is_empty() {
            Vec::new()
        } else {
            ofsim::frames::VISION_COLUMNS.to_vec()
        };
        (cols, self.vision_rows.clone())
    }
}

/// `summary.json`'s text, as ofsim writes it ([`ofsim::log::summary_json`]).
pub fn stamped_json(summary: &Summary, provenance: &Provenance) -> Result<String, String> {
    let bytes = ofsim::log::summary_json(summary, provenance).map_err(|e| e.to_string())?;
    String::from_utf8(bytes).map_err(|e| e.to_string())
}

/// Fly a scenario as `ofvision fly` does (one OpenCV thread), `estimator` the flow's (default:
/// the scenario's).
fn fly_vision(
    sc: &Sc,
    estimator: Option<ofvision::EstimatorKind>,
    log: bool,
) -> Result<
    (
        Summary,
        Vec<LogRow>,
        Vec<ofsim::frames::VisionRow>,
        Provenance,
    ),
    String,
> {
    ofvision::set_opencv_threads(1).map_err(|e| e.to_string())?;
    let (mut rows, mut vision) = (Vec::new(), Vec::new());
    let (summary, layer) = ofloop::fly(
        sc,
        estimator,
        log.then_some(&mut rows),
        log.then_some(&mut vision),
    )
    .map_err(|e| e.to_string())?;
    let provenance = ofloop::provenance(sc, layer.estimator.as_ref());
    Ok((summary, rows, vision, provenance))
}

/// Fly `scenario` once (the GIL released). `estimator` (a name of ofvision's) applies to
/// scenarios with vision in the loop. The log is kept when `log`.
#[pyfunction]
#[pyo3(signature = (scenario, log=true, estimator=None))]
fn fly(py: Python<'_>, scenario: &Scenario, log: bool, estimator: Option<&str>) -> PyResult<Flown> {
    let sc = scenario.sc.clone();
    let estimator = estimator
        .map(|e| e.parse::<ofvision::EstimatorKind>())
        .transpose()
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let flown = py.detach(move || {
        if sc.needs_vision() {
            let (summary, rows, vision, prov) = fly_vision(&sc, estimator, log)?;
            let cells = vision.iter().enumerate().map(|(k, r)| r.cells(k)).collect();
            Ok::<_, String>((summary, rows, cells, prov))
        } else if estimator.is_some() {
            Err(format!(
                "{}: nothing is measured from frames: an estimator does not apply",
                sc.name
            ))
        } else {
            let mut rows = Vec::new();
            let summary = ofsim::sim::run(&sc, log.then_some(&mut rows));
            Ok((summary, rows, Vec::new(), Provenance::of(&sc)))
        }
    });
    let (summary, rows, vision_rows, provenance) = flown.map_err(errors::scenario)?;
    Ok(Flown {
        summary_json: stamped_json(&summary, &provenance).map_err(PyValueError::new_err)?,
        rows,
        vision_rows,
    })
}

/// A campaign (the GIL released): `runs` seeded runs of `scenario` for each profile at each
/// of `levels` (default: each profile's own level; the nominal profile has none and is flown
/// at 0), on every core. Returns the JSON that
/// `ofsim campaign --out` (or `ofvision campaign`) writes.
#[pyfunction]
#[pyo3(signature = (scenario, profiles, runs, levels=None))]
fn campaign(
    py: Python<'_>,
    scenario: &Scenario,
    profiles: Vec<String>,
    runs: u64,
    levels: Option<Vec<f64>>,
) -> PyResult<String> {
    let profiles = profiles
        .iter()
        .map(|p| p.parse::<Profile>())
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let sc = scenario.sc.clone();
    let prefix = scenario.replay_prefix();
    let rows = py.detach(move || {
        if sc.needs_vision() {
            // Runs in parallel, each estimator on one OpenCV thread (as `ofvision campaign`).
            ofvision::set_opencv_threads(1).map_err(|e| e.to_string())?;
        }
        let plan = Plan {
            base: &sc,
            replay_prefix: prefix,
            runs,
            shard: Shard::ALL,
        };
        let fly_one = |run_sc: &Sc| -> Summary {
            if run_sc.needs_vision() {
                match ofloop::fly(run_sc, None, None, None) {
                    Ok((s, _)) => s,
                    Err(e) => Summary::refused(run_sc, &e.to_string()),
                }
            } else {
                ofsim::sim::run(run_sc, None)
            }
        };
        let mut rows = Vec::new();
        for p in &profiles {
            let lv = p.levels(levels.as_deref().unwrap_or_default());
            for level in lv.map_err(|e| e.to_string())? {
                let row = ofsim::campaign::campaign(&plan, *p, level, &fly_one, &|| ());
                rows.push(row.map_err(|e| e.to_string())?);
            }
        }
        Ok::<_, String>((rows, campaign_provenance(&sc)?))
    });
    let (rows, provenance) = rows.map_err(crate::errors::CampaignError::new_err)?;
    let json = ofsim::campaign::to_json(&rows, &provenance)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    String::from_utf8(json).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// A campaign's provenance: the scenario, and with vision the estimator that measured it.
fn campaign_provenance(sc: &Sc) -> Result<Provenance, String> {
    if !sc.needs_vision() {
        return Ok(Provenance::of(sc));
    }
    let kind = ofloop::estimator_of(sc).map_err(|e| e.to_string())?;
    let built = ofloop::build_estimator(sc, kind).map_err(|e| e.to_string())?;
    Ok(ofloop::provenance(sc, built.as_ref()))
}
