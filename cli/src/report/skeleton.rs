//! The robot's stick figure: every body's joint, points and masses at a configuration,
//! evaluated from the model's symbolic kinematics (drawing needs no generated code).

use anyhow::Result;
use biped_codegen::RobotSpec;
use biped_codegen::mechanics::{Limb, LimbRole, Mechanics, derive};
use biped_codegen::symbolic::{Evaluator, Poly};

/// A model's kinematics with parameter values.
pub(crate) struct Skeleton {
    mechanics: Mechanics,
    parameters: Vec<f64>,
}

/// One body placed in the world, relative to the stance foot.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LimbPose {
    /// Stance leg, swing leg or torso.
    pub(crate) role: LimbRole,
    /// Where the body's joint sits.
    pub(crate) joint: [f64; 2],
    /// The segments drawn from the joint: its points, or its masses when it names none.
    pub(crate) ends: Vec<[f64; 2]>,
    /// Its masses.
    pub(crate) masses: Vec<[f64; 2]>,
}

impl Skeleton {
    /// Derives the kinematics of `spec`.
    pub(crate) fn new(spec: &RobotSpec, parameters: &[f64]) -> Result<Self> {
        Ok(Self { mechanics: derive(spec)?, parameters: parameters.to_vec() })
    }

    /// Every body at `q`.
    pub(crate) fn pose(&self, q: &[f64]) -> Vec<LimbPose> {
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

    /// The one coordinate no motor acts on (a zero row of `B`), if there is exactly one.
    pub(crate) fn unactuated(&self) -> Option<usize> {
        let rows: Vec<usize> = (0..self.mechanics.dof()).filter(|&i| self.mechanics.input_matrix[i].iter().all(Poly::is_zero)).collect();
        (rows.len() == 1).then(|| rows[0])
    }

    /// The swing foot at `q`.
    pub(crate) fn swing_foot(&self, q: &[f64]) -> [f64; 2] {
        self.place(q, &self.mechanics.swing_foot)
    }

    /// The hip at `q` (the centre of mass for a model that names no hip).
    pub(crate) fn hip(&self, q: &[f64]) -> [f64; 2] {
        self.place(q, self.mechanics.hip.as_deref().unwrap_or(&self.mechanics.center_of_mass))
    }

    fn place(&self, q: &[f64], p: &[Poly]) -> [f64; 2] {
        let values = self.mechanics.point(&self.parameters, q, &vec![0.0; q.len()]);
        let mut ev = Evaluator::new(&self.mechanics.pool, &values);
        [ev.eval(&p[0]), ev.eval(&p[1])]
    }

    /// The torso's lean from the upward vertical (rad, positive leaning forward, towards +x):
    /// the direction from the first upper body's joint to its first end.
    pub(crate) fn torso_lean(&self, q: &[f64]) -> Option<f64> {
        let pose = self.pose(q);
        let torso = pose.iter().find(|l| l.role == LimbRole::Upper)?;
        let end = torso.ends.first()?;
        Some((end[0] - torso.joint[0]).atan2(end[1] - torso.joint[1]))
    }
}
