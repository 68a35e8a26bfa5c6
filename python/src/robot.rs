//! `biped.Robot`: a built-in robot (generated code) or a model file (its symbolic derivation,
//! no compile step), with its parameters, and the quantities `biped eval` prints.

use crate::arrays::vector;
use crate::errors::{to_py, value_error};
use biped::Model;
use biped_model::RobotVisitor;
use biped_runtime::hzd::VirtualConstraints;
use biped_runtime::{forward_dynamics, impact_map};
use nalgebra::SVector;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyFileNotFoundError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::sync::Arc;

/// Where a robot's model comes from; what a pickled robot carries.
#[derive(Debug, Clone)]
pub(crate) enum Source {
    /// A built-in robot's name.
    BuiltIn(String),
    /// A model file's text and the name it goes by in messages.
    File { text: String, file: String },
}

/// A planar walking robot: a built-in one, ``Robot("three_link")`` (also ``"compass_gait"``,
/// ``"rabbit"``), run on its generated code, or a model file, ``Robot.from_file(path)``, run on
/// its symbolic derivation. Angles in rad, SI units; ``q`` and ``dq`` are 1-D arrays with one
/// value per coordinate (``robot.coordinates``). Every quantity takes ``slope`` (rad, positive
/// downhill), the ground's, as the command line's ``--slope``.
#[pyclass(module = "biped", name = "Robot")]
pub(crate) struct Robot {
    pub(crate) model: Arc<Model>,
    pub(crate) source: Source,
    pub(crate) parameters: Vec<f64>,
}

impl Robot {
    fn build(source: Source) -> PyResult<Self> {
        let model = match &source {
            Source::BuiltIn(name) => match Model::built_in(name) {
                Some(model) => model.map_err(to_py)?,
                None => {
                    let names: Vec<&str> = biped_model::MODEL_FILES.iter().map(|m| m.name).collect();
                    return Err(value_error(format!(
                        "`{name}` is not a built-in robot ({}); for a model file use Robot.from_file(path)",
                        names.join(", ")
                    )));
                }
            },
            Source::File { text, file } => Model::from_source(text, file).map_err(to_py)?,
        };
        let parameters = model.parameters(&[]).map_err(to_py)?;
        Ok(Self { model: Arc::new(model), source, parameters })
    }

    /// A copy for work without the GIL: the model is shared.
    pub(crate) fn snapshot(&self) -> (Arc<Model>, Vec<f64>) {
        (self.model.clone(), self.parameters.clone())
    }

    /// Checks a state vector against the model (`what` names it).
    pub(crate) fn state(&self, what: &str, value: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let values = vector(value).map_err(|e| value_error(format!("{what}: {e}")))?;
        self.model.check_state(what, &values).map_err(|e| to_py(e.into()))?;
        Ok(values)
    }

    fn velocities(&self, dq: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<f64>> {
        match dq {
            Some(dq) => self.state("dq", dq),
            None => Ok(vec![0.0; self.model.spec().coordinates.len()]),
        }
    }

    fn compute(&self, slope: f64, quantity: Quantity, q: Vec<f64>, dq: Vec<f64>, u: Vec<f64>) -> PyResult<Value> {
        self.model.visit(&self.parameters, slope, At { quantity, q, dq, u }).map_err(to_py)?
    }

    fn with_changes(&self, changes: &Bound<'_, PyDict>) -> PyResult<Vec<f64>> {
        let names: Vec<String> = self.model.spec().parameters.iter().map(|p| p.name.clone()).collect();
        let mut overrides: Vec<(String, f64)> = names.iter().cloned().zip(self.parameters.iter().copied()).collect();
        for (key, value) in changes.iter() {
            let name: String = key.extract()?;
            let value: f64 = value.extract().map_err(|_| value_error(format!("parameter `{name}` must be a number")))?;
            overrides.push((name, value));
        }
        self.model.parameters(&overrides).map_err(to_py)
    }
}

#[pymethods]
impl Robot {
    /// The built-in robot ``name``.
    #[new]
    fn new(name: &str) -> PyResult<Self> {
        Self::build(Source::BuiltIn(name.to_owned()))
    }

    /// A robot from a model file (TOML), evaluated on its symbolic derivation.
    #[staticmethod]
    fn from_file(path: std::path::PathBuf) -> PyResult<Self> {
        let text = std::fs::read_to_string(&path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                PyFileNotFoundError::new_err(format!("reading {}: {e}", path.display()))
            } else {
                pyo3::exceptions::PyOSError::new_err(format!("reading {}: {e}", path.display()))
            }
        })?;
        Self::build(Source::File { text, file: path.display().to_string() })
    }

    /// A robot from a model file's text; ``file`` names it in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, file = "<string>"))]
    fn from_source(text: String, file: &str) -> PyResult<Self> {
        Self::build(Source::File { text, file: file.to_owned() })
    }

    /// The robot's name.
    #[getter]
    fn name(&self) -> &str {
        self.model.name()
    }

    /// Whether it runs on generated code.
    #[getter]
    fn is_built_in(&self) -> bool {
        self.model.is_built_in()
    }

    /// The generalized coordinates' names, in order.
    #[getter]
    fn coordinates(&self) -> Vec<String> {
        self.model.spec().coordinates.clone()
    }

    /// The motors' names, in order (the columns of ``input_matrix``).
    #[getter]
    fn actuators(&self) -> Vec<String> {
        self.model.spec().actuators.iter().map(|a| a.name.clone()).collect()
    }

    /// The parameters by name (a copy). Assign a dict of some of them to change those; the
    /// values are checked (finite, masses positive) and nothing changes if one is wrong.
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        for (p, v) in self.model.spec().parameters.iter().zip(&self.parameters) {
            dict.set_item(&p.name, v)?;
        }
        Ok(dict)
    }

    #[setter]
    fn set_parameters(&mut self, changes: &Bound<'_, PyDict>) -> PyResult<()> {
        self.parameters = self.with_changes(changes)?;
        Ok(())
    }

    /// A copy of the robot with some parameters changed: ``robot.with_parameters(m=6.0)``.
    #[pyo3(signature = (**changes))]
    fn with_parameters(&self, changes: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let parameters = match changes {
            Some(changes) => self.with_changes(changes)?,
            None => self.parameters.clone(),
        };
        Ok(Self { model: self.model.clone(), source: self.source.clone(), parameters })
    }

    /// The mass matrix ``D(q)``.
    #[pyo3(signature = (q, *, slope = 0.0))]
    fn mass_matrix(&self, py: Python<'_>, q: &Bound<'_, PyAny>, slope: f64) -> PyResult<Py<PyAny>> {
        let q = self.state("q", q)?;
        self.compute(slope, Quantity::MassMatrix, q, Vec::new(), Vec::new())?.into_py(py)
    }

    /// The Coriolis matrix ``C(q, dq)`` (Christoffel symbols: ``dD/dt - 2C`` is skew).
    #[pyo3(signature = (q, dq, *, slope = 0.0))]
    fn coriolis(&self, py: Python<'_>, q: &Bound<'_, PyAny>, dq: &Bound<'_, PyAny>, slope: f64) -> PyResult<Py<PyAny>> {
        let (q, dq) = (self.state("q", q)?, self.state("dq", dq)?);
        self.compute(slope, Quantity::Coriolis, q, dq, Vec::new())?.into_py(py)
    }

    /// ``C(q, dq) dq``.
    #[pyo3(signature = (q, dq, *, slope = 0.0))]
    fn coriolis_times_dq(&self, py: Python<'_>, q: &Bound<'_, PyAny>, dq: &Bound<'_, PyAny>, slope: f64) -> PyResult<Py<PyAny>> {
        let (q, dq) = (self.state("q", q)?, self.state("dq", dq)?);
        self.compute(slope, Quantity::CoriolisTimesDq, q, dq, Vec::new())?.into_py(py)
    }

    /// The gravity vector ``G(q)`` on ground of slope ``slope``.
    #[pyo3(signature = (q, *, slope = 0.0))]
    fn gravity(&self, py: Python<'_>, q: &Bound<'_, PyAny>, slope: f64) -> PyResult<Py<PyAny>> {
        let q = self.state("q", q)?;
        self.compute(slope, Quantity::Gravity, q, Vec::new(), Vec::new())?.into_py(py)
    }

    /// The input matrix ``B(q)``: one column per motor.
    #[pyo3(signature = (q, *, slope = 0.0))]
    fn input_matrix(&self, py: Python<'_>, q: &Bound<'_, PyAny>, slope: f64) -> PyResult<Py<PyAny>> {
        let q = self.state("q", q)?;
        self.compute(slope, Quantity::InputMatrix, q, Vec::new(), Vec::new())?.into_py(py)
    }

    /// ``ddq = D^-1 (B u - C dq - G)``, the stance foot pinned; ``u`` one torque per motor.
    #[pyo3(signature = (q, dq, u, *, slope = 0.0))]
    fn forward_dynamics(
        &self,
        py: Python<'_>,
        q: &Bound<'_, PyAny>,
        dq: &Bound<'_, PyAny>,
        u: &Bound<'_, PyAny>,
        slope: f64,
    ) -> PyResult<Py<PyAny>> {
        let (q, dq) = (self.state("q", q)?, self.state("dq", dq)?);
        let u = vector(u).map_err(|e| value_error(format!("u: {e}")))?;
        let motors = self.model.spec().actuators.len();
        if u.len() != motors || u.iter().any(|x| !x.is_finite()) {
            return Err(value_error(format!(
                "u needs {motors} finite torques (one per motor: {}), got {u:?}",
                self.actuators().join(", ")
            )));
        }
        self.compute(slope, Quantity::ForwardDynamics, q, dq, u)?.into_py(py)
    }

    /// The kinetic energy (J).
    fn kinetic_energy(&self, q: &Bound<'_, PyAny>, dq: &Bound<'_, PyAny>) -> PyResult<f64> {
        let (q, dq) = (self.state("q", q)?, self.state("dq", dq)?);
        self.compute(0.0, Quantity::KineticEnergy, q, dq, Vec::new())?.scalar()
    }

    /// The potential energy (J), measured on ground of slope ``slope``.
    #[pyo3(signature = (q, *, slope = 0.0))]
    fn potential_energy(&self, q: &Bound<'_, PyAny>, slope: f64) -> PyResult<f64> {
        let q = self.state("q", q)?;
        self.compute(slope, Quantity::PotentialEnergy, q, Vec::new(), Vec::new())?.scalar()
    }

    /// The swing foot's position ``[x, y]`` relative to the stance foot (m).
    #[pyo3(signature = (q, *, slope = 0.0))]
    fn swing_foot(&self, py: Python<'_>, q: &Bound<'_, PyAny>, slope: f64) -> PyResult<Py<PyAny>> {
        let q = self.state("q", q)?;
        self.compute(slope, Quantity::SwingFoot, q, Vec::new(), Vec::new())?.into_py(py)
    }

    /// The swing foot's Jacobian ``d[x, y]/dq`` (2 x N).
    #[pyo3(signature = (q, *, slope = 0.0))]
    fn swing_foot_jacobian(&self, py: Python<'_>, q: &Bound<'_, PyAny>, slope: f64) -> PyResult<Py<PyAny>> {
        let q = self.state("q", q)?;
        self.compute(slope, Quantity::SwingFootJacobian, q, Vec::new(), Vec::new())?.into_py(py)
    }

    /// The unpinned robot's mass matrix ``De`` ((N + 2) x (N + 2)), for the impact.
    #[pyo3(signature = (q, *, slope = 0.0))]
    fn extended_mass_matrix(&self, py: Python<'_>, q: &Bound<'_, PyAny>, slope: f64) -> PyResult<Py<PyAny>> {
        let q = self.state("q", q)?;
        self.compute(slope, Quantity::ExtendedMassMatrix, q, Vec::new(), Vec::new())?.into_py(py)
    }

    /// The unpinned swing foot's Jacobian ``E2`` (2 x (N + 2)).
    #[pyo3(signature = (q, *, slope = 0.0))]
    fn extended_swing_foot_jacobian(&self, py: Python<'_>, q: &Bound<'_, PyAny>, slope: f64) -> PyResult<Py<PyAny>> {
        let q = self.state("q", q)?;
        self.compute(slope, Quantity::ExtendedSwingFootJacobian, q, Vec::new(), Vec::new())?.into_py(py)
    }

    /// The rigid impact map at ``(q, dq)`` as if the swing foot were on the ground: a dict with
    /// ``q_plus``, ``dq_plus``, ``F2`` (the impulse ``[tangential, normal]``, N s), ``valid`` and
    /// ``invalid_because`` (the friction check uses ``mu``).
    #[pyo3(signature = (q, dq, *, mu = biped_runtime::DEFAULT_FRICTION, slope = 0.0))]
    fn impact<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        dq: &Bound<'_, PyAny>,
        mu: f64,
        slope: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (q, dq) = (self.state("q", q)?, self.state("dq", dq)?);
        let Value::Impact { q_plus, dq_plus, impulse, invalid_because } = self.compute(slope, Quantity::Impact(mu), q, dq, Vec::new())?
        else {
            unreachable!("the impact quantity gives an impact")
        };
        let dict = PyDict::new(py);
        dict.set_item("q_plus", PyArray1::from_vec(py, q_plus))?;
        dict.set_item("dq_plus", PyArray1::from_vec(py, dq_plus))?;
        dict.set_item("F2", PyArray1::from_vec(py, impulse))?;
        dict.set_item("valid", invalid_because.is_none())?;
        dict.set_item("invalid_because", invalid_because)?;
        Ok(dict)
    }

    /// Everything ``biped eval --json`` prints, under its keys (``D``, ``C``, ``Cdq``, ``G``,
    /// ``B``, ``kinetic_energy``, ``potential_energy``, ``swing_foot``, ``swing_foot_jacobian``,
    /// ``De``, ``E2``, ``impact``), as numpy arrays.
    #[pyo3(signature = (q, dq = None, *, mu = biped_runtime::DEFAULT_FRICTION, slope = 0.0))]
    fn eval<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        dq: Option<&Bound<'py, PyAny>>,
        mu: f64,
        slope: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let dq_values = self.velocities(dq)?;
        let dq = PyArray1::from_vec(py, dq_values).into_any();
        let dict = PyDict::new(py);
        dict.set_item("model", self.name())?;
        dict.set_item("slope", slope)?;
        dict.set_item("q", PyArray1::from_vec(py, self.state("q", q)?))?;
        dict.set_item("dq", &dq)?;
        dict.set_item("D", self.mass_matrix(py, q, slope)?)?;
        dict.set_item("C", self.coriolis(py, q, &dq, slope)?)?;
        dict.set_item("Cdq", self.coriolis_times_dq(py, q, &dq, slope)?)?;
        dict.set_item("G", self.gravity(py, q, slope)?)?;
        dict.set_item("B", self.input_matrix(py, q, slope)?)?;
        dict.set_item("kinetic_energy", self.kinetic_energy(q, &dq)?)?;
        dict.set_item("potential_energy", self.potential_energy(q, slope)?)?;
        dict.set_item("swing_foot", self.swing_foot(py, q, slope)?)?;
        dict.set_item("swing_foot_jacobian", self.swing_foot_jacobian(py, q, slope)?)?;
        dict.set_item("De", self.extended_mass_matrix(py, q, slope)?)?;
        dict.set_item("E2", self.extended_swing_foot_jacobian(py, q, slope)?)?;
        dict.set_item("impact", self.impact(py, q, &dq, mu, slope)?)?;
        Ok(dict)
    }

    fn __repr__(&self) -> String {
        match &self.source {
            Source::BuiltIn(name) => format!("Robot({name:?})"),
            Source::File { file, .. } => format!("Robot.from_file({file:?})  # {}", self.model.name()),
        }
    }

    /// Pickles as its source (a built-in's name or a model file's text) and its parameters.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let this = slf.borrow();
        let restore = py.get_type::<Self>().getattr("_restore")?;
        let (name, text, file) = match &this.source {
            Source::BuiltIn(name) => (Some(name.clone()), None, None),
            Source::File { text, file } => (None, Some(text.clone()), Some(file.clone())),
        };
        let args = PyTuple::new(
            py,
            [
                name.into_pyobject(py)?.into_any(),
                text.into_pyobject(py)?.into_any(),
                file.into_pyobject(py)?.into_any(),
                this.parameters.clone().into_pyobject(py)?.into_any(),
            ],
        )?;
        Ok((restore, args))
    }

    /// What ``__reduce__`` gives, back as a robot.
    #[staticmethod]
    fn _restore(name: Option<String>, text: Option<String>, file: Option<String>, parameters: Vec<f64>) -> PyResult<Self> {
        let source = match (name, text) {
            (Some(name), _) => Source::BuiltIn(name),
            (None, Some(text)) => Source::File { text, file: file.unwrap_or_default() },
            (None, None) => return Err(value_error("a pickled robot needs its name or its model file's text")),
        };
        let mut robot = Self::build(source)?;
        if parameters.len() != robot.parameters.len() {
            return Err(value_error("a pickled robot's parameters do not fit its model"));
        }
        robot.model.spec().check_parameters(&parameters).map_err(value_error)?;
        robot.parameters = parameters;
        Ok(robot)
    }
}

/// What one call computes.
#[derive(Debug, Clone, Copy)]
enum Quantity {
    MassMatrix,
    Coriolis,
    CoriolisTimesDq,
    Gravity,
    InputMatrix,
    ForwardDynamics,
    KineticEnergy,
    PotentialEnergy,
    SwingFoot,
    SwingFootJacobian,
    ExtendedMassMatrix,
    ExtendedSwingFootJacobian,
    Impact(f64),
}

/// A computed quantity, before it becomes a Python object.
enum Value {
    Scalar(f64),
    Vector(Vec<f64>),
    /// Row-major values and the column count.
    Matrix(Vec<f64>, usize),
    Impact {
        q_plus: Vec<f64>,
        dq_plus: Vec<f64>,
        impulse: Vec<f64>,
        invalid_because: Option<String>,
    },
}

impl Value {
    fn into_py(self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        Ok(match self {
            Self::Scalar(x) => x.into_pyobject(py)?.into_any().unbind(),
            // Copied into a fresh array: cheaper for these few values than lending the Vec.
            Self::Vector(v) => PyArray1::from_slice(py, &v).into_any().unbind(),
            Self::Matrix(values, columns) => {
                PyArray1::from_slice(py, &values).reshape([values.len() / columns, columns])?.into_any().unbind()
            }
            Self::Impact { .. } => unreachable!("an impact is turned into a dict by Robot.impact"),
        })
    }

    fn scalar(self) -> PyResult<f64> {
        match self {
            Self::Scalar(x) => Ok(x),
            _ => unreachable!("an energy is a scalar"),
        }
    }
}

/// A matrix as `Value::Matrix`, row by row.
fn rows<const R: usize, const C: usize>(m: nalgebra::SMatrix<f64, R, C>) -> Value {
    Value::Matrix(m.transpose().iter().copied().collect(), C)
}

struct At {
    quantity: Quantity,
    q: Vec<f64>,
    dq: Vec<f64>,
    u: Vec<f64>,
}

impl RobotVisitor for At {
    type Output = PyResult<Value>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Self::Output {
        let q = SVector::<f64, N>::from_column_slice(&self.q);
        let dq = || SVector::<f64, N>::from_column_slice(&self.dq);
        Ok(match self.quantity {
            Quantity::MassMatrix => rows(robot.mass_matrix(&q)),
            Quantity::Coriolis => rows(robot.coriolis_matrix(&q, &dq())),
            Quantity::CoriolisTimesDq => Value::Vector(robot.dynamics_terms(&q, &dq()).coriolis_times_dq.iter().copied().collect()),
            Quantity::Gravity => Value::Vector(robot.gravity_vector(&q).iter().copied().collect()),
            Quantity::InputMatrix => rows(robot.input_matrix(&q)),
            Quantity::ForwardDynamics => {
                let u = SVector::<f64, M>::from_column_slice(&self.u);
                let ddq = forward_dynamics(robot, &q, &dq(), &u).map_err(|e| value_error(e.to_string()))?;
                Value::Vector(ddq.iter().copied().collect())
            }
            Quantity::KineticEnergy => Value::Scalar(robot.kinetic_energy(&q, &dq())),
            Quantity::PotentialEnergy => Value::Scalar(robot.potential_energy(&q)),
            Quantity::SwingFoot => Value::Vector(robot.swing_foot(&q).iter().copied().collect()),
            Quantity::SwingFootJacobian => rows(robot.swing_foot_jacobian(&q)),
            Quantity::ExtendedMassMatrix => rows(robot.extended_mass_matrix(&q)),
            Quantity::ExtendedSwingFootJacobian => rows(robot.extended_swing_foot_jacobian(&q)),
            Quantity::Impact(mu) => {
                let impact = impact_map(robot, &q, &dq(), mu).map_err(|e| value_error(e.to_string()))?;
                Value::Impact {
                    q_plus: impact.q_plus.iter().copied().collect(),
                    dq_plus: impact.dq_plus.iter().copied().collect(),
                    impulse: impact.impulse.iter().copied().collect(),
                    invalid_because: impact.validity.err().map(|e| e.to_string()),
                }
            }
        })
    }
}
