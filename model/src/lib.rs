//! `biped-model`: the built-in robots, each a model file in `robots/` and the code
//! `cargo xtask gen` generated from it in `src/<robot>/generated.rs`.
//!
//! Each robot module holds its generated functions and a struct that implements
//! [`biped_runtime::Robot`] by calling them. The [`generated_robot!`] macro writes that
//! struct for any generated module, built-in or a user's own (see the README).

/// A built-in robot module: its generated code (`src/<robot>/generated.rs`), its model file
/// and its robot struct.
macro_rules! built_in_robot {
    ($(#[$doc:meta])* $module:ident, $robot:ident) => {
        $(#[$doc])*
        ///
        #[doc = concat!("Generated from `model/robots/", stringify!($module), ".toml` by `cargo xtask gen`.")]
        pub mod $module {
            /// The generated functions (flat straight-line code; do not edit by hand).
            #[rustfmt::skip]
            #[deny(warnings)]
            #[allow(clippy::let_and_return, clippy::approx_constant, clippy::type_complexity)]
            #[path = "generated.rs"]
            pub mod generated;

            pub use generated::{Constants, Params};

            /// The model file this module is generated from.
            pub const MODEL_FILE: crate::ModelFile = crate::ModelFile {
                name: generated::NAME,
                path: concat!("model/robots/", stringify!($module), ".toml"),
                source: include_str!(concat!("../robots/", stringify!($module), ".toml")),
            };

            crate::generated_robot!($(#[$doc])* $robot, generated, hzd);
        }
    };
}

built_in_robot!(
    /// The paper's planar three-link biped: two straight legs with point feet, a hip mass and
    /// a torso, with two hip motors.
    three_link,
    ThreeLink
);

built_in_robot!(
    /// The compass gait: two straight legs and a hip mass, with one hip motor.
    compass_gait,
    CompassGait
);

built_in_robot!(
    /// RABBIT, the five-link biped with knees: torso, femurs, tibias and point feet, with
    /// motors at hips and knees.
    rabbit,
    Rabbit
);
mod visit;

pub use visit::{FleetVisitor, PassiveVisitor, Passively, RobotVisitor, VisitError, visit, visit_fleet};

/// A built-in model: its name and the text of its model file.
#[derive(Debug, Clone, Copy)]
pub struct ModelFile {
    /// The robot's name, as in `--model <name>`.
    pub name: &'static str,
    /// The model file's path in this repository.
    pub path: &'static str,
    /// The model file's text.
    pub source: &'static str,
}

/// A built-in gait-design problem (TOML: bounds, clearance, initial guess), as data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProblemFile {
    /// The robot it is for.
    pub model: &'static str,
    /// Its path in the repository.
    pub path: &'static str,
    /// Its text.
    pub source: &'static str,
}

/// The design problems of the built-in robots.
pub const PROBLEM_FILES: [ProblemFile; 3] = [
    ProblemFile { model: "three_link", path: "model/problems/three_link.toml", source: include_str!("../problems/three_link.toml") },
    ProblemFile { model: "compass_gait", path: "model/problems/compass_gait.toml", source: include_str!("../problems/compass_gait.toml") },
    ProblemFile { model: "rabbit", path: "model/problems/rabbit.toml", source: include_str!("../problems/rabbit.toml") },
];

/// Every built-in model.
pub const MODEL_FILES: [ModelFile; 3] = [three_link::MODEL_FILE, compass_gait::MODEL_FILE, rabbit::MODEL_FILE];

/// Defines a robot struct over a generated module and implements [`biped_runtime::Robot`]
/// for it (and, with `hzd`, [`biped_runtime::hzd::VirtualConstraints`]).
///
/// The struct keeps the parameters and the constants that the generated `prepare` hoisted
/// out of every function, so a call pays only for what depends on the state. A user's crate
/// includes the code its `build.rs` generated and writes one line; here a built-in module
/// stands in for it:
///
/// ```
/// use biped_model::three_link::generated;
/// use biped_runtime::Robot;
///
/// biped_model::generated_robot!(
///     /// My robot, from my model file.
///     MyRobot,
///     generated,
///     hzd
/// );
///
/// let robot = MyRobot::new(generated::Params { mh: 20.0, ..generated::Params::default() });
/// assert_eq!(robot.coordinate_names(), ["q1", "q2", "q3"]);
/// assert_eq!(robot.total_mass(), 5.0 + 5.0 + 20.0 + 10.0);
/// ```
#[macro_export]
macro_rules! generated_robot {
    ($(#[$doc:meta])* $robot:ident, $generated:ident, hzd) => {
        $crate::generated_robot!($(#[$doc])* $robot, $generated);

        impl $crate::__private::VirtualConstraints<{ $generated::DOF }, { $generated::ACTUATORS }, { $generated::EXTENDED_DOF }> for $robot {
            fn output_matrix(&self) -> $crate::__private::SMatrix<f64, { $generated::ACTUATORS }, { $generated::DOF }> {
                $crate::__private::SMatrix::from_fn(|i, j| $generated::OUTPUT_MATRIX[i][j])
            }

            fn output_offset(&self) -> $crate::__private::SVector<f64, { $generated::ACTUATORS }> {
                $crate::__private::SVector::from_fn(|i, _| $generated::OUTPUT_OFFSET[i])
            }

            fn phase_row(&self) -> $crate::__private::SMatrix<f64, 1, { $generated::DOF }> {
                $crate::__private::SMatrix::from_fn(|_, j| $generated::PHASE_ROW[j])
            }

            fn phase_offset(&self) -> f64 {
                $generated::PHASE_OFFSET
            }

            #[inline]
            fn output_jacobian<T: $crate::__private::Real>(
                &self,
                q: &$crate::__private::SVector<T, { $generated::DOF }>,
                db: &$crate::__private::SVector<T, { $generated::ACTUATORS }>,
                inv_span: T,
            ) -> $crate::__private::SMatrix<T, { $generated::ACTUATORS }, { $generated::DOF }> {
                let bezier = $crate::bezier_inputs!($generated, db, &$crate::__private::SVector::<T, { $generated::ACTUATORS }>::zeros(), inv_span);
                $generated::output_jacobian(&self.constants, q, &bezier)
            }

            #[inline]
            fn output_velocity_term<T: $crate::__private::Real>(
                &self,
                q: &$crate::__private::SVector<T, { $generated::DOF }>,
                dq: &$crate::__private::SVector<T, { $generated::DOF }>,
                db: &$crate::__private::SVector<T, { $generated::ACTUATORS }>,
                ddb: &$crate::__private::SVector<T, { $generated::ACTUATORS }>,
                inv_span: T,
            ) -> $crate::__private::SVector<T, { $generated::ACTUATORS }> {
                let bezier = $crate::bezier_inputs!($generated, db, ddb, inv_span);
                $generated::output_velocity_term(&self.constants, q, dq, &bezier)
            }
        }
    };
    ($(#[$doc:meta])* $robot:ident, $generated:ident) => {
        $(#[$doc])*
        #[derive(Debug, Clone, PartialEq)]
        pub struct $robot {
            params: $generated::Params,
            constants: $generated::Constants,
        }

        // The runtime's third dimension is the extended model's, N + 2.
        const _: () = assert!($generated::EXTENDED_DOF == $generated::DOF + 2);

        impl $robot {
            /// The robot with the given parameters.
            pub fn new(params: $generated::Params) -> Self {
                Self { params, constants: $generated::prepare(&params) }
            }

            /// The robot's parameters.
            pub fn params(&self) -> &$generated::Params {
                &self.params
            }

            /// The robot with parameter values given in the order of `PARAMETER_NAMES`.
            pub fn from_parameter_values(values: [f64; $generated::PARAMETER_COUNT]) -> Self {
                Self::new($generated::Params::from_array(values))
            }
        }

        impl Default for $robot {
            fn default() -> Self {
                Self::new($generated::Params::default())
            }
        }

        impl $crate::__private::Robot<{ $generated::DOF }, { $generated::ACTUATORS }, { $generated::EXTENDED_DOF }> for $robot {
            fn name(&self) -> &str {
                $generated::NAME
            }

            fn coordinate_names(&self) -> Vec<&str> {
                $generated::COORDINATE_NAMES.to_vec()
            }

            #[inline]
            fn mass_matrix<T: $crate::__private::Real>(&self, q: &$crate::__private::SVector<T, { $generated::DOF }>) -> $crate::__private::SMatrix<T, { $generated::DOF }, { $generated::DOF }> {
                $generated::mass_matrix(&self.constants, q)
            }

            #[inline]
            fn coriolis_matrix<T: $crate::__private::Real>(
                &self,
                q: &$crate::__private::SVector<T, { $generated::DOF }>,
                dq: &$crate::__private::SVector<T, { $generated::DOF }>,
            ) -> $crate::__private::SMatrix<T, { $generated::DOF }, { $generated::DOF }> {
                $generated::coriolis_matrix(&self.constants, q, dq)
            }

            #[inline]
            fn gravity_vector<T: $crate::__private::Real>(&self, q: &$crate::__private::SVector<T, { $generated::DOF }>) -> $crate::__private::SVector<T, { $generated::DOF }> {
                $generated::gravity_vector(&self.constants, q)
            }

            #[inline]
            fn input_matrix<T: $crate::__private::Real>(&self, q: &$crate::__private::SVector<T, { $generated::DOF }>) -> $crate::__private::SMatrix<T, { $generated::DOF }, { $generated::ACTUATORS }> {
                $generated::input_matrix(&self.constants, q)
            }

            fn constant_input_matrix(&self) -> Option<$crate::__private::SMatrix<f64, { $generated::DOF }, { $generated::ACTUATORS }>> {
                $generated::CONSTANT_INPUT_MATRIX.map(|rows| $crate::__private::SMatrix::from_fn(|i, j| rows[i][j]))
            }

            #[inline]
            fn dynamics_terms<T: $crate::__private::Real>(
                &self,
                q: &$crate::__private::SVector<T, { $generated::DOF }>,
                dq: &$crate::__private::SVector<T, { $generated::DOF }>,
            ) -> $crate::__private::DynamicsTerms<{ $generated::DOF }, T> {
                let (mass_matrix, coriolis_times_dq, gravity_vector) = $generated::dynamics_terms(&self.constants, q, dq);
                $crate::__private::DynamicsTerms { mass_matrix, coriolis_times_dq, gravity_vector }
            }

            #[inline]
            fn dynamics_terms_for_slope<T: $crate::__private::Real>(
                &self,
                q: &$crate::__private::SVector<T, { $generated::DOF }>,
                dq: &$crate::__private::SVector<T, { $generated::DOF }>,
            ) -> ($crate::__private::DynamicsTerms<{ $generated::DOF }, T>, $crate::__private::SVector<T, { $generated::DOF }>) {
                let (mass_matrix, coriolis_times_dq, gravity_vector, along) = $generated::dynamics_terms_for_slope(&self.constants, q, dq);
                ($crate::__private::DynamicsTerms { mass_matrix, coriolis_times_dq, gravity_vector }, along)
            }

            #[inline]
            fn kinetic_energy<T: $crate::__private::Real>(
                &self,
                q: &$crate::__private::SVector<T, { $generated::DOF }>,
                dq: &$crate::__private::SVector<T, { $generated::DOF }>,
            ) -> T {
                $generated::kinetic_energy(&self.constants, q, dq)
            }

            #[inline]
            fn potential_energy<T: $crate::__private::Real>(&self, q: &$crate::__private::SVector<T, { $generated::DOF }>) -> T {
                $generated::potential_energy(&self.constants, q)
            }

            #[inline]
            fn swing_foot<T: $crate::__private::Real>(&self, q: &$crate::__private::SVector<T, { $generated::DOF }>) -> $crate::__private::SVector<T, 2> {
                $generated::swing_foot(&self.constants, q)
            }

            #[inline]
            fn swing_foot_jacobian<T: $crate::__private::Real>(&self, q: &$crate::__private::SVector<T, { $generated::DOF }>) -> $crate::__private::SMatrix<T, 2, { $generated::DOF }> {
                $generated::swing_foot_jacobian(&self.constants, q)
            }

            #[inline]
            fn swing_foot_bias<T: $crate::__private::Real>(
                &self,
                q: &$crate::__private::SVector<T, { $generated::DOF }>,
                dq: &$crate::__private::SVector<T, { $generated::DOF }>,
            ) -> $crate::__private::SVector<T, 2> {
                $generated::swing_foot_bias(&self.constants, q, dq)
            }

            #[inline]
            fn step_kinematics<T: $crate::__private::Real>(
                &self,
                q: &$crate::__private::SVector<T, { $generated::DOF }>,
                dq: &$crate::__private::SVector<T, { $generated::DOF }>,
            ) -> $crate::__private::StepKinematics<{ $generated::DOF }, T> {
                let (swing_foot, swing_foot_jacobian, swing_foot_bias, hip, center_of_mass_jacobian, center_of_mass_bias) =
                    $generated::step_kinematics(&self.constants, q, dq);
                $crate::__private::StepKinematics { swing_foot, swing_foot_jacobian, swing_foot_bias, hip, center_of_mass_jacobian, center_of_mass_bias }
            }

            #[inline]
            fn center_of_mass<T: $crate::__private::Real>(&self, q: &$crate::__private::SVector<T, { $generated::DOF }>) -> $crate::__private::SVector<T, 2> {
                $generated::center_of_mass(&self.constants, q)
            }

            #[inline]
            fn center_of_mass_jacobian<T: $crate::__private::Real>(&self, q: &$crate::__private::SVector<T, { $generated::DOF }>) -> $crate::__private::SMatrix<T, 2, { $generated::DOF }> {
                $generated::center_of_mass_jacobian(&self.constants, q)
            }

            #[inline]
            fn center_of_mass_bias<T: $crate::__private::Real>(
                &self,
                q: &$crate::__private::SVector<T, { $generated::DOF }>,
                dq: &$crate::__private::SVector<T, { $generated::DOF }>,
            ) -> $crate::__private::SVector<T, 2> {
                $generated::center_of_mass_bias(&self.constants, q, dq)
            }

            #[inline]
            fn angular_momentum<T: $crate::__private::Real>(
                &self,
                q: &$crate::__private::SVector<T, { $generated::DOF }>,
                dq: &$crate::__private::SVector<T, { $generated::DOF }>,
            ) -> T {
                $generated::angular_momentum(&self.constants, q, dq)
            }

            fn total_mass(&self) -> f64 {
                $generated::total_mass(&self.constants)
            }

            fn gravity(&self) -> f64 {
                $generated::gravity(&self.constants)
            }

            #[inline]
            fn hip_position<T: $crate::__private::Real>(&self, q: &$crate::__private::SVector<T, { $generated::DOF }>) -> $crate::__private::SVector<T, 2> {
                $generated::hip_position(&self.constants, q)
            }

            #[inline]
            fn extended_mass_matrix<T: $crate::__private::Real>(
                &self,
                q: &$crate::__private::SVector<T, { $generated::DOF }>,
            ) -> $crate::__private::SMatrix<T, { $generated::EXTENDED_DOF }, { $generated::EXTENDED_DOF }> {
                $generated::extended_mass_matrix(&self.constants, q)
            }

            #[inline]
            fn extended_swing_foot_jacobian<T: $crate::__private::Real>(
                &self,
                q: &$crate::__private::SVector<T, { $generated::DOF }>,
            ) -> $crate::__private::SMatrix<T, 2, { $generated::EXTENDED_DOF }> {
                $generated::extended_swing_foot_jacobian(&self.constants, q)
            }

            fn relabel_matrix(&self) -> $crate::__private::SMatrix<f64, { $generated::DOF }, { $generated::DOF }> {
                $crate::__private::SMatrix::from_fn(|i, j| $generated::RELABEL[i][j])
            }
        }
    };
}

/// Packs `b'`, `b''` and `1 / span` into the generated functions' `bezier` argument.
#[doc(hidden)]
#[macro_export]
macro_rules! bezier_inputs {
    ($generated:ident, $db:expr, $ddb:expr, $inv_span:expr) => {{
        let mut bezier = $crate::__private::SVector::<_, { 2 * $generated::ACTUATORS + 1 }>::zeros();
        $crate::__private::pack_inputs($db.as_slice(), $ddb.as_slice(), $inv_span, bezier.as_mut_slice());
        bezier
    }};
}

#[doc(hidden)]
pub mod __private {
    pub use biped_runtime::hzd::{VirtualConstraints, pack_inputs};
    pub use biped_runtime::{DynamicsTerms, Real, Robot, StepKinematics};
    pub use nalgebra::{SMatrix, SVector};
}
