//! A model file evaluated through its symbolic expressions, as a [`Robot`]: what a program
//! runs a model file on with no code generated or compiled (slower than generated code by
//! one to two orders of magnitude, and the same numbers).

use crate::error::Error;
use biped_codegen::RobotSpec;
use biped_codegen::mechanics::{Matrix, Mechanics};
use biped_codegen::symbolic::{Evaluator, Poly};
use biped_model::{FleetVisitor, PassiveVisitor, RobotVisitor};
use biped_runtime::hzd::VirtualConstraints;
use biped_runtime::{DynamicsTerms, Real, Robot};
use nalgebra::{SMatrix, SVector, Vector2};
use std::sync::Arc;

/// A derived model with parameter values; every call evaluates the polynomials directly.
/// `N` coordinates, `M` actuators, `NE = N + 2` (checked when it is built).
#[derive(Debug, Clone)]
pub struct SymbolicRobot<const N: usize, const M: usize, const NE: usize> {
    mech: Arc<Mechanics>,
    parameters: Vec<f64>,
    name: String,
    coordinates: Vec<String>,
    /// The parameter whose derivative jets carry in direction 0 ([`SymbolicRobot::differentiated`]).
    seeded: Option<usize>,
}

impl<const N: usize, const M: usize, const NE: usize> SymbolicRobot<N, M, NE> {
    /// The robot of a derivation with parameter values (in model-file order); the shape must
    /// be `N` coordinates and `M` actuators.
    pub fn new(mechanics: Arc<Mechanics>, spec: &RobotSpec, parameters: &[f64]) -> Result<Self, Error> {
        const { assert!(NE == N + 2, "NE is the extended model's dimension, N + 2") };
        let (coordinates, actuators) = (mechanics.dof(), mechanics.actuators());
        if (coordinates, actuators) != (N, M) {
            return Err(Error::UnsupportedShape { coordinates, actuators, supported: "the shape the robot type names" });
        }
        if parameters.len() != spec.parameters.len() {
            return Err(Error::InvalidParameters {
                model: spec.name.clone(),
                message: format!("expected {} parameter values, got {}", spec.parameters.len(), parameters.len()),
            });
        }
        Ok(Self {
            mech: mechanics,
            parameters: parameters.to_vec(),
            name: spec.name.clone(),
            coordinates: spec.coordinates.clone(),
            seeded: None,
        })
    }

    /// The same robot, its jets carrying the derivative with respect to parameter `parameter`
    /// (in model-file order) in direction 0; its values are the robot's, bit for bit. `None`
    /// past the last parameter.
    pub fn differentiated(&self, parameter: usize) -> Option<Self> {
        (parameter < self.parameters.len()).then(|| Self { seeded: Some(parameter), ..self.clone() })
    }

    /// The values of every symbol at `(q, dq)`, the seeded parameter as a jet.
    fn point<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> Vec<T> {
        let mut point = self.mech.point(&self.parameters, q.as_slice(), dq.as_slice());
        if let Some(j) = self.seeded {
            point[self.mech.symbols.parameters[j].index()] = T::with_derivative(self.parameters[j], 1.0, 0);
        }
        point
    }

    fn at<T: Real, O>(&self, q: &SVector<T, N>, dq: &SVector<T, N>, f: impl FnOnce(&mut Evaluator<'_, T>, &Mechanics) -> O) -> O {
        let point = self.point(q, dq);
        let mut ev = Evaluator::new(&self.mech.pool, &point);
        f(&mut ev, &self.mech)
    }

    fn matrix<T: Real, const R: usize, const C: usize>(
        &self,
        q: &SVector<T, N>,
        dq: &SVector<T, N>,
        m: impl Fn(&Mechanics) -> &Matrix,
    ) -> SMatrix<T, R, C> {
        self.at(q, dq, |ev, mech| {
            let rows = m(mech);
            SMatrix::from_fn(|i, j| ev.eval(&rows[i][j]))
        })
    }

    fn vector<T: Real, const R: usize>(&self, q: &SVector<T, N>, dq: &SVector<T, N>, v: impl Fn(&Mechanics) -> &[Poly]) -> SVector<T, R> {
        self.at(q, dq, |ev, mech| {
            let items = v(mech);
            SVector::from_fn(|i, _| ev.eval(&items[i]))
        })
    }

    fn scalar<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>, p: impl Fn(&Mechanics) -> &Poly) -> T {
        self.at(q, dq, |ev, mech| ev.eval(p(mech)))
    }
}

impl<const N: usize, const M: usize, const NE: usize> Robot<N, M, NE> for SymbolicRobot<N, M, NE> {
    fn name(&self) -> &str {
        &self.name
    }
    fn coordinate_names(&self) -> Vec<&str> {
        self.coordinates.iter().map(String::as_str).collect()
    }
    fn mass_matrix<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, N, N> {
        self.matrix(q, &SVector::zeros(), |m| &m.mass_matrix)
    }
    fn coriolis_matrix<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> SMatrix<T, N, N> {
        self.matrix(q, dq, |m| &m.coriolis_matrix)
    }
    fn gravity_vector<T: Real>(&self, q: &SVector<T, N>) -> SVector<T, N> {
        self.vector(q, &SVector::zeros(), |m| &m.gravity_vector)
    }
    /// The weight `g M` evaluated on jets, so that a differentiated mass or `g` reaches the
    /// slope's term too.
    fn dynamics_terms_for_slope<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> (DynamicsTerms<N, T>, SVector<T, N>) {
        let weight = self.scalar::<T>(q, dq, |m| &m.gravity) * self.scalar::<T>(q, dq, |m| &m.total_mass);
        (self.dynamics_terms(q, dq), self.center_of_mass_jacobian(q).row(0).transpose() * weight)
    }
    fn input_matrix<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, N, M> {
        self.matrix(q, &SVector::zeros(), |m| &m.input_matrix)
    }
    fn constant_input_matrix(&self) -> Option<SMatrix<f64, N, M>> {
        self.mech.constant_input_matrix().map(|rows| SMatrix::from_fn(|i, j| rows[i][j]))
    }
    fn kinetic_energy<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> T {
        self.scalar(q, dq, |m| &m.kinetic_energy)
    }
    fn potential_energy<T: Real>(&self, q: &SVector<T, N>) -> T {
        self.scalar(q, &SVector::zeros(), |m| &m.potential_energy)
    }
    fn swing_foot<T: Real>(&self, q: &SVector<T, N>) -> Vector2<T> {
        self.vector(q, &SVector::zeros(), |m| &m.swing_foot)
    }
    fn swing_foot_jacobian<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, 2, N> {
        self.matrix(q, &SVector::zeros(), |m| &m.swing_foot_jacobian)
    }
    fn center_of_mass<T: Real>(&self, q: &SVector<T, N>) -> Vector2<T> {
        self.vector(q, &SVector::zeros(), |m| &m.center_of_mass)
    }
    fn center_of_mass_jacobian<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, 2, N> {
        self.matrix(q, &SVector::zeros(), |m| &m.center_of_mass_jacobian)
    }
    fn swing_foot_bias<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> Vector2<T> {
        self.vector(q, dq, |m| &m.swing_foot_bias)
    }
    fn center_of_mass_bias<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> Vector2<T> {
        self.vector(q, dq, |m| &m.center_of_mass_bias)
    }
    fn angular_momentum<T: Real>(&self, q: &SVector<T, N>, dq: &SVector<T, N>) -> T {
        self.scalar(q, dq, |m| &m.angular_momentum)
    }
    fn total_mass(&self) -> f64 {
        self.scalar::<f64>(&SVector::zeros(), &SVector::zeros(), |m| &m.total_mass)
    }
    fn gravity(&self) -> f64 {
        self.scalar::<f64>(&SVector::zeros(), &SVector::zeros(), |m| &m.gravity)
    }
    fn hip_position<T: Real>(&self, q: &SVector<T, N>) -> Vector2<T> {
        self.vector(q, &SVector::zeros(), Mechanics::hip_or_center_of_mass)
    }
    fn extended_mass_matrix<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, NE, NE> {
        self.matrix(q, &SVector::zeros(), |m| &m.extended_mass_matrix)
    }
    fn extended_swing_foot_jacobian<T: Real>(&self, q: &SVector<T, N>) -> SMatrix<T, 2, NE> {
        self.matrix(q, &SVector::zeros(), |m| &m.extended_swing_foot_jacobian)
    }
    fn relabel_matrix(&self) -> SMatrix<f64, N, N> {
        SMatrix::from_fn(|i, j| self.mech.relabel[i][j])
    }
}

/// Without an `[hzd]` section every virtual-constraint quantity is NaN, which the HZD code
/// reports as a non-finite error; the commands that need `[hzd]` refuse such models first.
impl<const N: usize, const M: usize, const NE: usize> VirtualConstraints<N, M, NE> for SymbolicRobot<N, M, NE> {
    fn output_matrix(&self) -> SMatrix<f64, M, N> {
        self.mech.hzd.as_ref().map_or(SMatrix::repeat(f64::NAN), |h| SMatrix::from_fn(|i, j| h.output_matrix[i][j]))
    }
    fn output_offset(&self) -> SVector<f64, M> {
        self.mech.hzd.as_ref().map_or(SVector::repeat(f64::NAN), |h| SVector::from_fn(|i, _| h.output_offset[i]))
    }
    fn phase_row(&self) -> SMatrix<f64, 1, N> {
        self.mech.hzd.as_ref().map_or(SMatrix::repeat(f64::NAN), |h| SMatrix::from_fn(|_, j| h.phase_row[j]))
    }
    fn phase_offset(&self) -> f64 {
        self.mech.hzd.as_ref().map_or(f64::NAN, |h| h.phase_offset)
    }
    fn output_jacobian<T: Real>(&self, q: &SVector<T, N>, db: &SVector<T, M>, inv_span: T) -> SMatrix<T, M, N> {
        let Some(h) = &self.mech.hzd else { return SMatrix::repeat(T::from(f64::NAN)) };
        let mut point = self.point(q, &SVector::zeros());
        set_bezier(&mut point, &h.inputs, db, &SVector::zeros(), inv_span);
        let mut ev = Evaluator::new(&self.mech.pool, &point);
        SMatrix::from_fn(|i, j| ev.eval(&h.output_jacobian[i][j]))
    }
    fn output_velocity_term<T: Real>(
        &self,
        q: &SVector<T, N>,
        dq: &SVector<T, N>,
        db: &SVector<T, M>,
        ddb: &SVector<T, M>,
        inv_span: T,
    ) -> SVector<T, M> {
        let Some(h) = &self.mech.hzd else { return SVector::repeat(T::from(f64::NAN)) };
        let mut point = self.point(q, dq);
        set_bezier(&mut point, &h.inputs, db, ddb, inv_span);
        let mut ev = Evaluator::new(&self.mech.pool, &point);
        SVector::from_fn(|i, _| ev.eval(&h.output_velocity_term[i]))
    }
}

fn set_bezier<T: Real, const M: usize>(
    point: &mut [T],
    inputs: &[biped_codegen::symbolic::Symbol],
    db: &SVector<T, M>,
    ddb: &SVector<T, M>,
    inv_span: T,
) {
    let mut packed = vec![T::zero(); 2 * M + 1];
    biped_runtime::hzd::pack_inputs(db.as_slice(), ddb.as_slice(), inv_span, &mut packed);
    for (symbol, value) in inputs.iter().zip(packed) {
        point[symbol.index()] = value;
    }
}

/// Calls `$visitor.visit` with the [`SymbolicRobot`] of `$mech` at the first of the listed
/// `(N, M, NE)` shapes that fits it; the dimensions must be known at compile time.
macro_rules! visit_shapes {
    ($mech:ident, $parameters:ident, $spec:ident, $visitor:ident, $what:literal, $(($n:literal, $m:literal, $ne:literal)),*) => {
        match ($mech.dof(), $mech.actuators()) {
            $(($n, $m) => Ok($visitor.visit(&SymbolicRobot::<$n, $m, $ne>::new($mech, $spec, $parameters)?)),)*
            (coordinates, actuators) => Err(Error::UnsupportedShape { coordinates, actuators, supported: $what }),
        }
    };
}

/// Calls `$visitor.visit` with one [`SymbolicRobot`] per parameter set, at the first listed
/// shape that fits.
macro_rules! fleet_shapes {
    ($mech:ident, $robots:tt, $visitor:ident, $what:literal, $(($n:literal, $m:literal, $ne:literal)),*) => {
        match ($mech.dof(), $mech.actuators()) {
            $(($n, $m) => {
                let robots: Vec<SymbolicRobot<$n, $m, $ne>> = $robots?;
                Ok($visitor.visit(&robots))
            })*
            (coordinates, actuators) => Err(Error::UnsupportedShape { coordinates, actuators, supported: $what }),
        }
    };
}

/// Calls the shape-dispatching macro `$callee` with the shapes HZD walking supports: two to
/// seven coordinates with one fewer actuator.
macro_rules! hzd_shapes {
    ($callee:ident, $($args:tt),*) => {
        $callee!($($args),*, "2 to 7 coordinates with one fewer actuator", (2, 1, 4), (3, 2, 5), (4, 3, 6), (5, 4, 7), (6, 5, 8), (7, 6, 9))
    };
}

/// [`visit`] with one robot per parameter set.
pub(crate) fn visit_fleet<V: FleetVisitor>(
    mech: Arc<Mechanics>,
    sets: &[Vec<f64>],
    spec: &RobotSpec,
    visitor: V,
) -> Result<V::Output, Error> {
    hzd_shapes!(
        fleet_shapes,
        mech,
        (sets.iter().map(|values| SymbolicRobot::new(mech.clone(), spec, values)).collect::<Result<Vec<_>, _>>()),
        visitor
    )
}

/// [`visit_fleet`] with the robot at `parameters` first, then the same robot differentiated in
/// each parameter in turn ([`SymbolicRobot::differentiated`]).
pub(crate) fn visit_differentiated<V: FleetVisitor>(
    mech: Arc<Mechanics>,
    parameters: &[f64],
    spec: &RobotSpec,
    visitor: V,
) -> Result<V::Output, Error> {
    hzd_shapes!(
        fleet_shapes,
        mech,
        (SymbolicRobot::new(mech.clone(), spec, parameters)
            .map(|robot| std::iter::once(robot.clone()).chain((0..parameters.len()).filter_map(|j| robot.differentiated(j))).collect())),
        visitor
    )
}

/// Visits the model of `mech` as a [`SymbolicRobot`]: robots of two to seven coordinates with
/// one unactuated degree of freedom (what HZD walking needs); generate code for other shapes.
pub(crate) fn visit<V: RobotVisitor>(mech: Arc<Mechanics>, parameters: &[f64], spec: &RobotSpec, visitor: V) -> Result<V::Output, Error> {
    hzd_shapes!(visit_shapes, mech, parameters, spec, visitor)
}

/// [`visit`] for a [`PassiveVisitor`]: also robots of two to five coordinates with no motor.
pub(crate) fn visit_passive<V: PassiveVisitor>(
    mech: Arc<Mechanics>,
    parameters: &[f64],
    spec: &RobotSpec,
    visitor: V,
) -> Result<V::Output, Error> {
    visit_shapes!(
        mech,
        parameters,
        spec,
        visitor,
        "passive walking with 2 to 7 coordinates and one fewer actuator, or 2 to 5 and none",
        (2, 1, 4),
        (3, 2, 5),
        (4, 3, 6),
        (5, 4, 7),
        (6, 5, 8),
        (7, 6, 9),
        (2, 0, 4),
        (3, 0, 5),
        (4, 0, 6),
        (5, 0, 7)
    )
}
