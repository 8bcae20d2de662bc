//! radiant's Python module (`radiant._radiant`, re-exported by the `radiant` package): a thin layer
//! over the library, as the C API is.
//!
//! - `Scene.open(path_or_name)` and `Scene.from_arrays(...)` build a library `Scene` (from files,
//!   or through `radiant::scene::SceneArrays`, whose errors name the array and the index);
//! - `render(scene, ...)` runs `radiant::render::render` with the GIL released and returns the
//!   mean image as a `numpy.ndarray` of shape (height, width, 3), float32, linear RGB;
//! - every library error is raised as `radiant.Error` with the library's message.
//!
//! Progress and Ctrl-C: the render loop calls the observer between batches of passes (about four
//! times a second) on the calling thread. The observer takes the GIL back briefly to call the
//! `progress` callable and to run `PyErr_CheckSignals`, so a KeyboardInterrupt (or any exception
//! of the callable) cancels at the next batch and is raised from `render`; a truthy return value
//! of `progress` cancels and returns the image of the passes done.
//!
//! Array conversions (any array-like; floats to float32, integers checked to fit uint32) happen
//! here, so Python code may pass float64 arrays or lists; positions of shape (N, 3) or (3N,).

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyException, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use radiant::camera::CameraDesc;
use radiant::integrator::IntegratorKind;
use radiant::light::{PointLightDesc, SpotLightDesc};
use radiant::material::MaterialParams;
use radiant::render::{Progress, RenderObserver, RenderSettings};
use radiant::sampling::SamplerKind;
use radiant::scene::{MeshArrays, SceneArrays};
use std::cell::RefCell;
use std::path::PathBuf;
use std::time::Duration;

pyo3::create_exception!(
    radiant,
    Error,
    PyException,
    "A radiant error: the library's message names the file and line, or the array and index."
);

fn error(e: radiant::Error) -> PyErr {
    Error::new_err(e.to_string())
}

type Vec3 = (f32, f32, f32);

fn vec3(v: Vec3) -> glam::Vec3 {
    glam::Vec3::new(v.0, v.1, v.2)
}

/// A scene ready to render: opened from files, or built from arrays.
#[pyclass(frozen, module = "radiant")]
struct Scene(radiant::scene::Scene);

/// A surface material (MTL's parameters): `kind` "standard" (Lambertian `kd` plus a normalised
/// Phong lobe `ks`, `ns`), "mirror" (tinted by `ks`) or "dielectric" (index `ni`); `ke` > 0 makes
/// the triangles using it area lights.
#[pyclass(frozen, get_all, module = "radiant")]
#[derive(Clone)]
struct Material {
    kd: Vec3,
    ks: Vec3,
    ns: f32,
    ke: Vec3,
    ni: f32,
    kind: String,
    name: String,
}

#[pymethods]
impl Material {
    #[new]
    #[pyo3(signature = (kd=(0.8, 0.8, 0.8), ks=(0.0, 0.0, 0.0), ns=1.0, ke=(0.0, 0.0, 0.0), ni=1.5, kind="standard".to_string(), name=String::new()))]
    fn new(kd: Vec3, ks: Vec3, ns: f32, ke: Vec3, ni: f32, kind: String, name: String) -> Self {
        Material {
            kd,
            ks,
            ns,
            ke,
            ni,
            kind,
            name,
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Material(kd={:?}, ks={:?}, ns={}, ke={:?}, ni={}, kind={:?}, name={:?})",
            self.kd, self.ks, self.ns, self.ke, self.ni, self.kind, self.name
        )
    }
}

impl Material {
    fn params(&self) -> PyResult<MaterialParams> {
        let illum = match self.kind.as_str() {
            "standard" => 2,
            "mirror" => 3,
            "dielectric" => 7,
            k => {
                return Err(Error::new_err(format!(
                    "material \"{}\": kind \"{k}\"; expected \"standard\", \"mirror\" or \"dielectric\"",
                    self.name
                )))
            }
        };
        Ok(MaterialParams {
            name: self.name.clone(),
            kd: vec3(self.kd),
            ks: vec3(self.ks),
            ns: self.ns,
            ke: vec3(self.ke),
            ni: self.ni,
            illum,
            // No texture maps through this interface (yet): plain values.
            ..Default::default()
        })
    }
}

/// A pinhole camera; `fov_y` is the vertical field of view in degrees.
#[pyclass(frozen, get_all, module = "radiant")]
#[derive(Clone)]
struct Camera {
    eye: Vec3,
    target: Vec3,
    up: Vec3,
    fov_y: f32,
}

#[pymethods]
impl Camera {
    #[new]
    #[pyo3(signature = (eye, target, up=(0.0, 1.0, 0.0), fov_y=45.0))]
    fn new(eye: Vec3, target: Vec3, up: Vec3, fov_y: f32) -> Self {
        Camera {
            eye,
            target,
            up,
            fov_y,
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Camera(eye={:?}, target={:?}, up={:?}, fov_y={})",
            self.eye, self.target, self.up, self.fov_y
        )
    }
}

/// An isotropic point light of radiant intensity `intensity` (W/sr per channel).
#[pyclass(frozen, get_all, module = "radiant")]
#[derive(Clone)]
struct PointLight {
    position: Vec3,
    intensity: Vec3,
}

#[pymethods]
impl PointLight {
    #[new]
    fn new(position: Vec3, intensity: Vec3) -> Self {
        PointLight {
            position,
            intensity,
        }
    }
}

/// A spot light aimed at `target`: full intensity within `falloff_start` degrees of the axis
/// (default: `cone_angle`), smoothly down to none at `cone_angle`.
#[pyclass(frozen, get_all, module = "radiant")]
#[derive(Clone)]
struct SpotLight {
    position: Vec3,
    target: Vec3,
    intensity: Vec3,
    cone_angle: f32,
    falloff_start: f32,
}

#[pymethods]
impl SpotLight {
    #[new]
    #[pyo3(signature = (position, target, intensity, cone_angle, falloff_start=None))]
    fn new(
        position: Vec3,
        target: Vec3,
        intensity: Vec3,
        cone_angle: f32,
        falloff_start: Option<f32>,
    ) -> Self {
        SpotLight {
            position,
            target,
            intensity,
            cone_angle,
            falloff_start: falloff_start.unwrap_or(cone_angle),
        }
    }
}

/// `a` as contiguous float32 values, flattened (any array-like numpy can read).
fn floats(py: Python<'_>, a: &Bound<'_, PyAny>) -> PyResult<Vec<f32>> {
    let np = py.import("numpy")?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", np.getattr("float32")?)?;
    let flat = np
        .call_method("ascontiguousarray", (a,), Some(&kwargs))?
        .call_method1("reshape", (-1,))?;
    let flat: PyReadonlyArray1<f32> = flat.extract()?;
    Ok(flat.as_slice()?.to_vec())
}

/// `a` as uint32 values, flattened; integers only, each in [0, 2^32), else an error naming
/// `name` and the index.
fn integers(py: Python<'_>, name: &str, a: &Bound<'_, PyAny>) -> PyResult<Vec<u32>> {
    let np = py.import("numpy")?;
    let flat = np
        .call_method1("asarray", (a,))?
        .call_method1("reshape", (-1,))?;
    let kind: String = flat.getattr("dtype")?.getattr("kind")?.extract()?;
    let len = flat.len()?;
    if !(kind == "i" || kind == "u" || len == 0) {
        return Err(PyTypeError::new_err(format!(
            "{name} has dtype {}; expected integers",
            flat.getattr("dtype")?
        )));
    }
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", np.getattr("int64")?)?;
    let wide: Bound<'_, PyArray1<i64>> = np
        .call_method("ascontiguousarray", (flat,), Some(&kwargs))?
        .extract()?;
    let wide = wide.readonly();
    wide.as_slice()?
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            u32::try_from(v).map_err(|_| {
                Error::new_err(format!("{name}[{i}] = {v}: expected a value in [0, 2^32)"))
            })
        })
        .collect()
}

#[pymethods]
impl Scene {
    /// Opens a scene file (scene.toml), a folder holding one, or an embedded scene by name.
    #[staticmethod]
    fn open(py: Python<'_>, path_or_name: PathBuf) -> PyResult<Scene> {
        let s = path_or_name
            .to_str()
            .ok_or_else(|| Error::new_err(format!("{}: not UTF-8", path_or_name.display())))?
            .to_string();
        py.allow_threads(|| radiant::scene::Scene::open(&s))
            .map(Scene)
            .map_err(error)
    }

    /// Builds a scene from one triangle mesh given as arrays (concatenate several meshes,
    /// offsetting their indices), its materials, lights and camera.
    #[staticmethod]
    #[pyo3(signature = (positions, indices, material_ids, materials, camera, *, normals=None, uvs=None, lights=Vec::new(), resolution=(256, 256), name="memory"))]
    #[allow(clippy::too_many_arguments)]
    fn from_arrays(
        py: Python<'_>,
        positions: &Bound<'_, PyAny>,
        indices: &Bound<'_, PyAny>,
        material_ids: &Bound<'_, PyAny>,
        materials: Vec<Material>,
        camera: Camera,
        normals: Option<&Bound<'_, PyAny>>,
        uvs: Option<&Bound<'_, PyAny>>,
        lights: Vec<Bound<'_, PyAny>>,
        resolution: (u32, u32),
        name: &str,
    ) -> PyResult<Scene> {
        let mut b = SceneArrays::new(name);
        for m in &materials {
            b.add_material(m.params()?).map_err(error)?;
        }
        for (i, l) in lights.iter().enumerate() {
            let added = if let Ok(p) = l.downcast::<PointLight>() {
                let p = p.get();
                b.add_point_light(PointLightDesc {
                    position: vec3(p.position),
                    intensity: vec3(p.intensity),
                })
            } else if let Ok(s) = l.downcast::<SpotLight>() {
                let s = s.get();
                b.add_spot_light(SpotLightDesc {
                    position: vec3(s.position),
                    target: vec3(s.target),
                    intensity: vec3(s.intensity),
                    cone_angle_degrees: s.cone_angle,
                    falloff_start_degrees: s.falloff_start,
                })
            } else {
                return Err(PyTypeError::new_err(format!(
                    "lights[{i}] is a {}; expected radiant.PointLight or radiant.SpotLight",
                    l.get_type().name()?
                )));
            };
            added.map_err(error)?;
        }
        b.set_camera(CameraDesc {
            eye: vec3(camera.eye),
            target: vec3(camera.target),
            up: vec3(camera.up),
            fov_y_degrees: camera.fov_y,
        })
        .map_err(error)?;
        b.set_resolution(resolution.0, resolution.1)
            .map_err(error)?;
        let positions = floats(py, positions)?;
        let triangle_indices = integers(py, "indices", indices)?;
        let material_ids = integers(py, "material_ids", material_ids)?;
        let normals = normals.map(|n| floats(py, n)).transpose()?;
        let uvs = uvs.map(|u| floats(py, u)).transpose()?;
        b.add_mesh(&MeshArrays {
            positions: &positions,
            indices: &triangle_indices,
            normals: normals.as_deref(),
            uvs: uvs.as_deref(),
            material_ids: &material_ids,
        })
        .map_err(error)?;
        py.allow_threads(|| b.commit()).map(Scene).map_err(error)
    }

    /// The scene's name.
    #[getter]
    fn name(&self) -> String {
        self.0.name().to_string()
    }

    /// The film size (width, height) the scene asks for.
    #[getter]
    fn resolution(&self) -> (u32, u32) {
        self.0.resolution()
    }

    /// Number of triangles.
    #[getter]
    fn triangles(&self) -> usize {
        self.0.mesh().triangles.len()
    }

    fn __repr__(&self) -> String {
        let (w, h) = self.0.resolution();
        format!(
            "<radiant.Scene {:?}: {} triangles, {} lights, {w}x{h}>",
            self.0.name(),
            self.0.mesh().triangles.len(),
            self.0.lights().lights().len()
        )
    }
}

/// Calls `progress` and polls for signals, with the GIL taken back for the moment of the call.
struct PythonObserver {
    progress: Option<Py<PyAny>>,
    /// The exception that stopped the render (KeyboardInterrupt, or one the callable raised).
    raised: RefCell<Option<PyErr>>,
    cancel: bool,
}

impl RenderObserver for PythonObserver {
    fn progress(&mut self, p: &Progress) {
        let Some(f) = &self.progress else { return };
        if self.cancel || self.raised.borrow().is_some() {
            return;
        }
        Python::with_gil(|py| {
            match f
                .call1(py, (p.passes, p.elapsed.as_secs_f64()))
                .and_then(|r| r.is_truthy(py))
            {
                Ok(stop) => self.cancel |= stop,
                Err(e) => *self.raised.borrow_mut() = Some(e),
            }
        });
    }

    fn cancelled(&self) -> bool {
        if self.cancel || self.raised.borrow().is_some() {
            return true;
        }
        // Runs the Python signal handlers: Ctrl-C raises KeyboardInterrupt here.
        if let Err(e) = Python::with_gil(|py| py.check_signals()) {
            *self.raised.borrow_mut() = Some(e);
            return true;
        }
        false
    }
}

/// Renders `scene`; returns the mean image, shape (height, width, 3), float32, linear RGB.
#[pyfunction]
#[pyo3(signature = (scene, integrator="ir", passes=None, seconds=None, resolution=None, progress=None, *, sampler="sobol", seed=0, threads=None))]
#[allow(clippy::too_many_arguments)]
fn render<'py>(
    py: Python<'py>,
    scene: &Scene,
    integrator: &str,
    passes: Option<u32>,
    seconds: Option<f64>,
    resolution: Option<(u32, u32)>,
    progress: Option<Py<PyAny>>,
    sampler: &str,
    seed: u64,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let integrator = IntegratorKind::from_name(integrator).ok_or_else(|| {
        let names: Vec<_> = IntegratorKind::ALL.iter().map(|k| k.name()).collect();
        Error::new_err(format!(
            "integrator \"{integrator}\"; expected one of {}",
            names.join(", ")
        ))
    })?;
    let sampler = SamplerKind::from_name(sampler).ok_or_else(|| {
        let names: Vec<_> = SamplerKind::ALL.iter().map(|k| k.name()).collect();
        Error::new_err(format!(
            "sampler \"{sampler}\"; expected one of {}",
            names.join(", ")
        ))
    })?;
    let time_limit = seconds
        .map(|t| {
            Duration::try_from_secs_f64(t)
                .ok()
                .filter(|d| !d.is_zero())
                .ok_or_else(|| Error::new_err(format!("seconds = {t}: expected a positive number")))
        })
        .transpose()?;
    let settings = RenderSettings {
        integrator,
        sampler,
        seed,
        spp: passes,
        time_limit,
        resolution,
        threads,
        ..Default::default()
    };
    let mut observer = PythonObserver {
        progress,
        raised: RefCell::new(None),
        cancel: false,
    };
    let scene = &scene.0;
    let result = py.allow_threads(|| radiant::render::render(scene, &settings, &mut observer));
    if let Some(e) = observer.raised.into_inner() {
        return Err(e);
    }
    let output = result.map_err(error)?;
    let image = output.film.mean();
    let (w, h) = (image.width() as usize, image.height() as usize);
    let flat: Vec<f32> = image.pixels().iter().flat_map(|p| p.to_array()).collect();
    Ok(PyArray1::from_vec(py, flat).reshape([h, w, 3])?.into_any())
}

/// The names of the scenes built into radiant (for `Scene.open`).
#[pyfunction]
fn embedded_scenes() -> Vec<&'static str> {
    radiant::scene::load::embedded_names().to_vec()
}

#[pymodule]
fn _radiant(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("Error", m.py().get_type::<Error>())?;
    m.add_class::<Scene>()?;
    m.add_class::<Material>()?;
    m.add_class::<Camera>()?;
    m.add_class::<PointLight>()?;
    m.add_class::<SpotLight>()?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(embedded_scenes, m)?)?;
    Ok(())
}
