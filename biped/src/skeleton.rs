//! The robot's stick figure: every body's joint, points and masses at a configuration,
//! evaluated from the model's symbolic kinematics (drawing needs no generated code).

use crate::{Error, Model};
use biped_codegen::mechanics::{Limb, LimbRole, Mechanics};
use biped_codegen::symbolic::{Evaluator, Poly};
use std::sync::Arc;

/// A model's kinematics with parameter values.
#[derive(Debug, Clone)]
pub struct Skeleton {
    mechanics: Arc<Mechanics>,
    parameters: Vec<f64>,
}

/// One body placed in the world, relative to the stance foot.
#[derive(Debug, Clone, PartialEq)]
pub struct LimbPose {
    /// Stance leg, swing leg or torso.
    pub role: LimbRole,
    /// Where the body's joint sits.
    pub joint: [f64; 2],
    /// The segments drawn from the joint: its points, or its masses when it names none.
    pub ends: Vec<[f64; 2]>,
    /// Its masses.
    pub masses: Vec<[f64; 2]>,
}

impl Skeleton {
    /// The kinematics of `model` (its derivation, shared) with parameter values.
    pub fn new(model: &Model, parameters: &[f64]) -> Result<Self, Error> {
        Ok(Self { mechanics: model.mechanics()?, parameters: parameters.to_vec() })
    }

    /// Every body at `q`.
    pub fn pose(&self, q: &[f64]) -> Vec<LimbPose> {
        let values = self.mechanics.point(&self.parameters, q, &vec![0.0; q.len()]);
        let mut ev = Evaluator::new(&self.mechanics.pool, &values);
        let mut place = |p: &[Poly; 2]| [ev.eval(&p[0]), ev.eval(&p[1])];
        self.mechanics
            .limbs
            .iter()
            .map(|limb: &Limb| {
                let masses: Vec<[f64; 2]> = limb.masses.iter().map(&mut place).collect();
                let points: Vec<[f64; 2]> = limb.points.iter().map(&mut place).collect();
                let ends = if points.is_empty() { masses.clone() } else { points };
                LimbPose { role: limb.role, joint: place(&limb.joint), ends, masses }
            })
            .collect()
    }

    /// The swing foot at `q`.
    pub fn swing_foot(&self, q: &[f64]) -> [f64; 2] {
        self.place(q, &self.mechanics.swing_foot)
    }

    /// The hip at `q` (the centre of mass for a model that names no hip).
    pub fn hip(&self, q: &[f64]) -> [f64; 2] {
        self.place(q, self.mechanics.hip_or_center_of_mass())
    }

    /// The upper body (the masses on neither leg: the torso), or `None` for a robot whose upper
    /// body has no mass.
    pub fn torso(&self) -> Option<Torso<'_>> {
        let (center, jacobian) = self.mechanics.torso.as_ref()?;
        Some(Torso { skeleton: self, center, jacobian })
    }

    fn place(&self, q: &[f64], p: &[Poly]) -> [f64; 2] {
        let values = self.mechanics.point(&self.parameters, q, &vec![0.0; q.len()]);
        let mut ev = Evaluator::new(&self.mechanics.pool, &values);
        [ev.eval(&p[0]), ev.eval(&p[1])]
    }

    /// The torso's lean from the upward vertical (rad, positive leaning forward, towards +x):
    /// the direction from the first upper body's joint to its first end.
    pub fn torso_lean(&self, q: &[f64]) -> Option<f64> {
        let pose = self.pose(q);
        let torso = pose.iter().find(|l| l.role == LimbRole::Upper)?;
        let end = torso.ends.first()?;
        Some((end[0] - torso.joint[0]).atan2(end[1] - torso.joint[1]))
    }
}

/// The torso's centre of mass: where a push "at the torso" acts.
#[derive(Debug, Clone, Copy)]
pub struct Torso<'a> {
    skeleton: &'a Skeleton,
    center: &'a [Poly],
    jacobian: &'a [Vec<Poly>],
}

impl Torso<'_> {
    /// Its centre of mass at `q`, relative to the stance foot.
    pub fn center_of_mass(&self, q: &[f64]) -> [f64; 2] {
        self.skeleton.place(q, self.center)
    }

    /// `d center_of_mass / dq` at `q`, two rows of `n`: how an impulse on the torso enters the
    /// generalized coordinates (`J^T P`).
    pub fn center_of_mass_jacobian(&self, q: &[f64]) -> [Vec<f64>; 2] {
        let mechanics = &self.skeleton.mechanics;
        let values = mechanics.point(&self.skeleton.parameters, q, &vec![0.0; q.len()]);
        let mut ev = Evaluator::new(&mechanics.pool, &values);
        [0, 1].map(|r| self.jacobian[r].iter().map(|p| ev.eval(p)).collect())
    }
}
