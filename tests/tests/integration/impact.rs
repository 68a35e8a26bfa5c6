//! The impact map against the conservation laws of a rigid, instantaneous impact.

use biped_model::RobotVisitor;
use biped_runtime::hzd::VirtualConstraints;
use biped_runtime::{InvalidImpact, impact_map};
use biped_tests::{for_each_robot, random_vector, seeded};
use nalgebra::{SVector, Vector2};

fn cross(a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

#[derive(Clone, Copy)]
enum Law {
    AngularMomentumAboutContact,
    LinearMomentumChangesByImpulse,
    ContactAtRest,
    EnergyDoesNotIncrease,
    AngularMomentumIsUnactuatedMomentum,
}

#[derive(Clone, Copy)]
struct Conserves(Law);

impl RobotVisitor for Conserves {
    type Output = ();

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) {
        let name = robot.name().to_owned();
        let mut rng = seeded(&format!("impact {name} {}", self.0 as u8));
        let mass = robot.total_mass();
        for _ in 0..200 {
            let q = random_vector::<N>(&mut rng, 1.2);
            let dq = random_vector::<N>(&mut rng, 3.0);
            let impact = impact_map(robot, &q, &dq, 0.7).expect("the impact map evaluates");
            let (dq_e, v_stance) = (impact.dq_extended, impact.old_stance_foot_velocity);
            let com = robot.center_of_mass(&q);
            let j_com = robot.center_of_mass_jacobian(&q);
            let momentum_before = j_com * dq * mass;
            let momentum_after = (j_com * dq_e + v_stance) * mass;
            let contact = robot.swing_foot(&q);
            let scale = 1.0 + momentum_before.norm() * (1.0 + contact.norm()) + robot.angular_momentum(&q, &dq).abs();
            match self.0 {
                Law::AngularMomentumAboutContact => {
                    // About a point c: L_c = L_stance - c x P; after impact every point also
                    // moves with the old stance foot's velocity, adding M com x v.
                    let before = robot.angular_momentum(&q, &dq) - cross(&contact, &momentum_before);
                    let after = robot.angular_momentum(&q, &dq_e) + mass * cross(&com, &v_stance) - cross(&contact, &momentum_after);
                    assert!((before - after).abs() < 1e-11 * scale, "{name}: angular momentum about the contact {before} -> {after}");
                }
                Law::LinearMomentumChangesByImpulse => {
                    let change = momentum_after - momentum_before;
                    assert!(
                        (change - impact.impulse).norm() < 1e-11 * scale,
                        "{name}: momentum change {change} vs impulse {}",
                        impact.impulse
                    );
                }
                Law::ContactAtRest => {
                    let velocity = robot.swing_foot_jacobian(&q) * dq_e + v_stance;
                    assert!(velocity.norm() < 1e-12 * (1.0 + dq.norm()), "{name}: contact point moves at {velocity} after impact");
                }
                Law::EnergyDoesNotIncrease => {
                    let before = robot.kinetic_energy(&q, &dq);
                    let mut extended = SVector::<f64, NE>::zeros();
                    for i in 0..N {
                        extended[i] = dq_e[i];
                    }
                    extended[N] = v_stance[0];
                    extended[N + 1] = v_stance[1];
                    let after = 0.5 * extended.dot(&(robot.extended_mass_matrix(&q) * extended));
                    assert!(after <= before * (1.0 + 1e-12), "{name}: kinetic energy rose from {before} to {after}");
                    // After the swap the robot pivots on its new stance foot: the same energy.
                    let pinned = robot.kinetic_energy(&impact.q_plus, &impact.dq_plus);
                    assert!((pinned - after).abs() < 1e-10 * (1.0 + after), "{name}: {pinned} pinned vs {after} unpinned");
                }
                Law::AngularMomentumIsUnactuatedMomentum => {
                    // The coordinate no motor acts on rotates the whole robot about the stance
                    // foot, so its conjugate momentum (D dq)_c is the angular momentum.
                    let b = robot.input_matrix(&q);
                    let c = (0..N).find(|&i| b.row(i).iter().all(|x| *x == 0.0)).expect("one unactuated coordinate");
                    let conjugate = (robot.mass_matrix(&q) * dq)[c];
                    let l = robot.angular_momentum(&q, &dq);
                    assert!((conjugate - l).abs() < 1e-12 * (1.0 + l.abs()), "{name}: (D dq)_{c} = {conjugate}, L = {l}");
                }
            }
        }
    }
}

#[test]
fn impact_conserves_angular_momentum_about_the_contact_point() {
    for_each_robot(Conserves(Law::AngularMomentumAboutContact));
}

#[test]
fn impact_changes_linear_momentum_by_exactly_the_impulse() {
    for_each_robot(Conserves(Law::LinearMomentumChangesByImpulse));
}

#[test]
fn contact_point_is_at_rest_after_impact() {
    for_each_robot(Conserves(Law::ContactAtRest));
}

#[test]
fn impact_does_not_increase_kinetic_energy() {
    for_each_robot(Conserves(Law::EnergyDoesNotIncrease));
}

#[test]
fn angular_momentum_about_the_stance_foot_is_the_unactuated_momentum() {
    for_each_robot(Conserves(Law::AngularMomentumIsUnactuatedMomentum));
}

#[test]
fn an_impact_of_a_rising_foot_is_invalid() {
    let robot = biped_model::three_link::ThreeLink::default();
    // Legs apart, swing foot on the ground ahead, but the robot rotating backwards: the ground
    // would have to pull the foot down or the old stance foot would not lift off.
    let q = nalgebra::Vector3::new(-0.3, 0.6, 3.3);
    let dq = nalgebra::Vector3::new(1.5, -1.0, 0.0);
    let impact = impact_map(&robot, &q, &dq, 0.7).expect("evaluates");
    assert!(
        matches!(impact.validity, Err(InvalidImpact::ImpulseNotUpward { .. } | InvalidImpact::NoLiftOff { .. })),
        "expected an invalid impact, got {:?} with impulse {}",
        impact.validity,
        impact.impulse
    );
}
