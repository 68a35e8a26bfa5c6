//! Physics invariants of every built-in model, through its generated code.

use biped_model::RobotVisitor;
use biped_model::three_link::ThreeLink;
use biped_runtime::Robot;
use biped_runtime::hzd::VirtualConstraints;
use biped_tests::{derived_models, directional_derivative, for_each_robot, random_vector, relative_error, seeded};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

const STATES: usize = 100;
const H: f64 = 1e-6;

#[derive(Clone, Copy)]
enum Invariant {
    MassMatrixSymmetricPositiveDefinite,
    SkewSymmetry,
    GravityIsGradient,
    KineticEnergyIsQuadraticForm,
    JacobiansMatchFiniteDifferences,
    AccelerationsMatchFiniteDifferences,
    ExtendedModelIsConsistent,
    RelabelingTwiceIsIdentity,
}

#[derive(Clone, Copy)]
struct Physics(Invariant);

impl RobotVisitor for Physics {
    type Output = ();

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) {
        let name = robot.name().to_owned();
        let mut rng = seeded(&format!("{name} {}", self.0 as u8));
        for _ in 0..STATES {
            let q = random_vector::<N>(&mut rng, std::f64::consts::PI);
            let dq = random_vector::<N>(&mut rng, 3.0);
            match self.0 {
                Invariant::MassMatrixSymmetricPositiveDefinite => {
                    let d = robot.mass_matrix(&q);
                    assert!(relative_error(&d, &d.transpose()) < 1e-15, "{name}: D is not symmetric");
                    let eigenvalues = nalgebra::DMatrix::from_fn(N, N, |i, j| d[(i, j)]).symmetric_eigenvalues();
                    assert!(eigenvalues.min() > 1e-9 * eigenvalues.max(), "{name}: D is not positive definite: {eigenvalues}");
                }
                Invariant::SkewSymmetry => {
                    // dD/dt = sum_i dD/dq_i dq_i, a directional derivative along dq.
                    let d_dot = directional_derivative(|x| robot.mass_matrix(x), &q, &dq, H);
                    let n = d_dot - robot.coriolis_matrix(&q, &dq) * 2.0;
                    assert!(
                        relative_error(&(n + n.transpose()), &SMatrix::<f64, N, N>::zeros()) < 1e-7,
                        "{name}: dD/dt - 2C is not skew-symmetric"
                    );
                }
                Invariant::GravityIsGradient => {
                    let g = robot.gravity_vector(&q);
                    for i in 0..N {
                        let e = SVector::<f64, N>::from_fn(|r, _| if r == i { 1.0 } else { 0.0 });
                        let fd = directional_derivative(|x| SMatrix::<f64, 1, 1>::new(robot.potential_energy(x)), &q, &e, H)[0];
                        assert!((fd - g[i]).abs() < 1e-6 * (1.0 + g.abs().max()), "{name}: G[{i}] = {} but dV/dq = {fd}", g[i]);
                    }
                }
                Invariant::KineticEnergyIsQuadraticForm => {
                    let k = robot.kinetic_energy(&q, &dq);
                    let quadratic = 0.5 * dq.dot(&(robot.mass_matrix(&q) * dq));
                    assert!((k - quadratic).abs() < 1e-12 * (1.0 + k.abs()), "{name}: K = {k} but dq'D dq/2 = {quadratic}");
                }
                Invariant::JacobiansMatchFiniteDifferences => {
                    let fd = directional_derivative(|x| robot.swing_foot(x), &q, &dq, H);
                    let exact = robot.swing_foot_jacobian(&q) * dq;
                    assert!(relative_error(&fd, &exact) < 1e-7, "{name}: swing-foot Jacobian");
                }
                Invariant::AccelerationsMatchFiniteDifferences => {
                    // Along q(t) = q + dq t + ddq t^2 / 2 a point's acceleration at t = 0 is
                    // J ddq + bias: the second central difference of its position.
                    let ddq = random_vector::<N>(&mut rng, 10.0);
                    let h = 1e-4;
                    let path = |t: f64| q + dq * t + ddq * (0.5 * t * t);
                    let second =
                        |p: &dyn Fn(&SVector<f64, N>) -> nalgebra::Vector2<f64>| (p(&path(h)) - p(&q) * 2.0 + p(&path(-h))) / (h * h);
                    let k = robot.step_kinematics(&q, &dq);
                    let swing = robot.swing_foot_jacobian(&q) * ddq + robot.swing_foot_bias(&q, &dq);
                    assert!(relative_error(&second(&|x| robot.swing_foot(x)), &swing) < 1e-5, "{name}: swing-foot acceleration");
                    let com = robot.center_of_mass_jacobian(&q) * ddq + robot.center_of_mass_bias(&q, &dq);
                    assert!(relative_error(&second(&|x| robot.center_of_mass(x)), &com) < 1e-5, "{name}: centre-of-mass acceleration");
                    let step_swing = k.swing_foot_jacobian * ddq + k.swing_foot_bias;
                    let step_com = k.center_of_mass_jacobian * ddq + k.center_of_mass_bias;
                    assert!(
                        relative_error(&step_swing, &swing) < 1e-13 && relative_error(&step_com, &com) < 1e-13,
                        "{name}: step kinematics"
                    );
                }
                Invariant::ExtendedModelIsConsistent => {
                    let de = robot.extended_mass_matrix(&q);
                    let d = robot.mass_matrix(&q);
                    let total = de[(N, N)];
                    assert!(relative_error(&de.fixed_view::<N, N>(0, 0).into_owned(), &d) < 1e-14, "{name}: De's pinned block is D");
                    assert!(
                        (de[(N + 1, N + 1)] - total).abs() < 1e-12 && de[(N, N + 1)].abs() < 1e-12,
                        "{name}: De's translation block is M I"
                    );
                    // The coupling block is M times the centre-of-mass Jacobian.
                    let com_velocity = directional_derivative(|x| robot.center_of_mass(x), &q, &dq, H) * total;
                    let coupling = de.fixed_view::<2, N>(N, 0) * dq;
                    assert!(relative_error(&coupling, &com_velocity) < 1e-7, "{name}: De's coupling block");
                    assert!(relative_error(&de, &de.transpose()) < 1e-15, "{name}: De is symmetric");
                    let e2 = robot.extended_swing_foot_jacobian(&q);
                    assert!(
                        relative_error(&e2.fixed_view::<2, N>(0, 0).into_owned(), &robot.swing_foot_jacobian(&q)) < 1e-15,
                        "{name}: E2 = [J, I]"
                    );
                    assert_eq!(e2.fixed_view::<2, 2>(0, N).into_owned(), nalgebra::Matrix2::identity(), "{name}: E2 = [J, I]");
                }
                Invariant::RelabelingTwiceIsIdentity => {
                    let r = robot.relabel_matrix();
                    assert_eq!(r * r, SMatrix::<f64, N, N>::identity(), "{name}: R R = I");
                    // The new swing foot is where the old stance foot was.
                    let p = robot.swing_foot(&q);
                    assert!(relative_error(&robot.swing_foot(&(r * q)), &(-p)) < 1e-12, "{name}: p2(Rq) = -p2(q)");
                }
            }
        }
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    for_each_robot(Physics(Invariant::MassMatrixSymmetricPositiveDefinite));
}

#[test]
fn mass_matrix_derivative_minus_twice_coriolis_is_skew_symmetric() {
    for_each_robot(Physics(Invariant::SkewSymmetry));
}

#[test]
fn gravity_vector_is_the_gradient_of_potential_energy() {
    for_each_robot(Physics(Invariant::GravityIsGradient));
}

#[test]
fn kinetic_energy_is_half_the_mass_matrix_quadratic_form() {
    for_each_robot(Physics(Invariant::KineticEnergyIsQuadraticForm));
}

#[test]
fn swing_foot_jacobian_matches_central_differences() {
    for_each_robot(Physics(Invariant::JacobiansMatchFiniteDifferences));
}

#[test]
fn swing_foot_and_centre_of_mass_accelerations_match_second_differences() {
    for_each_robot(Physics(Invariant::AccelerationsMatchFiniteDifferences));
}

#[test]
fn extended_model_is_the_pinned_model_plus_translation() {
    for_each_robot(Physics(Invariant::ExtendedModelIsConsistent));
}

#[test]
fn relabeling_twice_is_the_identity_and_swaps_the_feet() {
    for_each_robot(Physics(Invariant::RelabelingTwiceIsIdentity));
}

#[test]
fn mass_matrix_is_the_hessian_of_kinetic_energy_symbolically() {
    for mut derived in derived_models() {
        let mech = &mut derived.mechanics;
        let n = mech.dof();
        for j in 0..n {
            let dk = mech.pool.diff(&mech.kinetic_energy.clone(), mech.symbols.dq[j]);
            for k in 0..n {
                let hessian = mech.pool.diff(&dk, mech.symbols.dq[k]);
                let difference = hessian.sub(&mech.mass_matrix[j][k]);
                assert!(
                    difference.is_zero(),
                    "{}: d2K/ddq{j}ddq{k} differs from D[{j}][{k}]: {} terms left",
                    derived.file.name,
                    difference.terms().len()
                );
            }
        }
    }
}

/// The three-link mass matrix worked out by hand from the paper's kinematics (eqs. 3-6,
/// with the velocity of eq. 11 corrected as in the errata).
fn three_link_mass_matrix_by_hand(q: &Vector3<f64>) -> Matrix3<f64> {
    let (m, mh, mt, r, l) = (5.0, 15.0, 10.0, 1.0, 0.5);
    let (c2, c3) = (q[1].cos(), q[2].cos());
    let d11 = (1.5 * m + mh + mt) * r * r + mt * l * l - m * r * r * c2 - 2.0 * mt * r * l * c3;
    let d12 = m * r * r / 4.0 - m * r * r * c2 / 2.0;
    let d13 = mt * l * l - mt * r * l * c3;
    Matrix3::new(d11, d12, d13, d12, m * r * r / 4.0, 0.0, d13, 0.0, mt * l * l)
}

#[test]
fn three_link_mass_matrix_equals_the_closed_form_from_the_paper_kinematics() {
    let robot = ThreeLink::default();
    let mut rng = seeded("three-link closed form");
    for _ in 0..STATES {
        let q = random_vector::<3>(&mut rng, std::f64::consts::PI);
        let error = relative_error(&robot.mass_matrix(&q), &three_link_mass_matrix_by_hand(&q));
        assert!(error < 1e-14, "D differs from the closed form by {error:e}");
    }
}

#[test]
fn three_link_relabeling_is_the_errata_matrix() {
    let r = ThreeLink::default().relabel_matrix();
    assert_eq!(r, Matrix3::new(1.0, 1.0, 0.0, 0.0, -1.0, 0.0, 0.0, -1.0, 1.0));
}
