//! ofvision from Python: an estimator of `A|b` between two uint8 numpy images, and the
//! recorded-frame folders of `data/README.md`.

use crate::errors::{EstimateError, RecordedError};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2};
use ofvision::{AffineEstimator, EstimatorKind, GrayImage};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Register the vision classes in `m`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Estimator>()?;
    m.add_class::<Sequence>()?;
    m.add_function(wrap_pyfunction!(estimator_names, m)?)?;
    Ok(())
}

/// The estimators' names, the default first.
#[pyfunction]
fn estimator_names() -> Vec<&'static str> {
    let default = EstimatorKind::default();
    let mut names = vec![default.name()];
    names.extend(
        EstimatorKind::ALL
            .iter()
            .filter(|k| **k != default)
            .map(|k| k.name()),
    );
    names
}

/// A 2-D uint8 array as a grayscale image (copied, any strides).
fn gray(a: &PyReadonlyArray2<'_, u8>, what: &str) -> PyResult<GrayImage> {
    let v = a.as_array();
    let (h, w) = v.dim();
    let (Ok(w32), Ok(h32)) = (u32::try_from(w), u32::try_from(h)) else {
        return Err(PyValueError::new_err(format!(
            "{what}: {h} x {w} is too large"
        )));
    };
    let data: Vec<u8> = v.iter().copied().collect();
    GrayImage::from_raw(w32, h32, data).map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}

fn image_array<'py>(py: Python<'py>, img: GrayImage) -> PyResult<Bound<'py, PyArray2<u8>>> {
    let shape = (img.height as usize, img.width as usize);
    let a = Array2::from_shape_vec(shape, img.data)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py))
}

/// One of ofvision's estimators. `Estimator(name="klt", params={"max_corners": 120})`; `klt`
/// keeps its tracks from one pair to the next, so feed it consecutive frames. `params` sets
/// parameters over the estimator's defaults, in the dict's order (the names `flow-bench
/// --param` takes: ofvision's `estimators::tuning`); an unknown name or a value out of its
/// range is a `ValueError` naming it.
#[pyclass(module = "ofuav._ofuav", unsendable)]
pub struct Estimator {
    inner: Box<dyn AffineEstimator>,
}

#[pymethods]
impl Estimator {
    #[new]
    #[pyo3(signature = (name=None, params=None))]
    fn new(name: Option<&str>, params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let kind = match name {
            Some(n) => n
                .parse::<EstimatorKind>()
                .map_err(|e| PyValueError::new_err(e.to_string()))?,
            None => EstimatorKind::default(),
        };
        let mut tuning = ofvision::estimators::Tuning::new();
        for (k, v) in params.into_iter().flat_map(|d| d.iter()) {
            let (k, v): (String, f64) = (k.extract()?, v.extract()?);
            tuning = tuning
                .set(&k, v)
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
        }
        let inner = kind.build_tuned(&tuning).map_err(|e| match e {
            ofvision::EstimateError::BadParameter(p) => PyValueError::new_err(p.to_string()),
            e => EstimateError::new_err(e.to_string()),
        })?;
        Ok(Self { inner })
    }

    /// Its name.
    #[getter]
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    /// Its parameters, as JSON text.
    fn parameters_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner.parameters())
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// `A|b` from `prev` to `curr` (2-D uint8 arrays, same shape, at least 32 x 32): a dict
    /// with `a` (2 x 2), `b_px` (2, centred section coordinates), `quality` (0-255) and the
    /// counts behind it; `EstimateError` with what failed.
    fn estimate<'py>(
        &mut self,
        py: Python<'py>,
        prev: PyReadonlyArray2<'py, u8>,
        curr: PyReadonlyArray2<'py, u8>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (p, c) = (gray(&prev, "prev")?, gray(&curr, "curr")?);
        let est = self
            .inner
            .estimate(&p, &c)
            .map_err(|e| EstimateError::new_err(e.to_string()))?;
        let d = PyDict::new(py);
        let a = Array2::from_shape_fn((2, 2), |(i, j)| est.a[i][j]);
        d.set_item("a", a.into_pyarray(py))?;
        d.set_item("b_px", numpy::PyArray1::from_slice(py, &est.b_px))?;
        d.set_item("quality", est.quality)?;
        d.set_item("features", est.features)?;
        d.set_item("tracked", est.tracked)?;
        d.set_item("inliers", est.inliers)?;
        d.set_item("residual_px", est.residual_px)?;
        d.set_item("corner_sigma_px", est.corner_sigma_px)?;
        d.set_item("reused_tracks", est.reused_tracks)?;
        Ok(d)
    }
}

/// A recorded-frame folder (`camera.toml`, `frames.csv`, `frames/` or a video), validated
/// as `flow-bench` reads it.
#[pyclass(module = "ofuav._ofuav", unsendable)]
pub struct Sequence {
    inner: ofvision::recorded::Sequence,
}

#[pymethods]
impl Sequence {
    #[new]
    fn new(path: std::path::PathBuf) -> PyResult<Self> {
        let inner = ofvision::recorded::Sequence::open(&path)
            .map_err(|e| RecordedError::new_err(e.to_string()))?;
        Ok(Self { inner })
    }

    fn __len__(&self) -> usize {
        self.inner.rows.len()
    }

    /// `camera.toml` as JSON text.
    fn camera_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner.camera).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// `frames.csv`'s rows as JSON text (a list of objects; a missing cell is null).
    fn rows_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner.rows).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Frame `i` whole, a 2-D uint8 array (a video's frames are read in order).
    fn frame<'py>(&mut self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyArray2<u8>>> {
        let img = self
            .inner
            .frame(i)
            .map_err(|e| RecordedError::new_err(e.to_string()))?;
        image_array(py, img)
    }

    /// Frame `i`'s central section (`camera.section_px` square), what the estimators measure.
    fn section<'py>(&mut self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyArray2<u8>>> {
        let img = self
            .inner
            .section(i)
            .map_err(|e| RecordedError::new_err(e.to_string()))?;
        image_array(py, img)
    }
}
