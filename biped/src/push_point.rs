//! Where a push acts: the hip, the whole robot's centre of mass, or the torso's (the bodies on
//! neither leg, from the model's kinematics).

use crate::{Error, Model, Skeleton};
use biped_runtime::Robot;
use biped_runtime::robustness::hip_jacobian;
use nalgebra::{SMatrix, SVector};

/// The point an impulse is applied at.
#[derive(Debug)]
pub enum PushPoint {
    /// The hip (the centre of mass for a model that names no hip).
    Hip,
    /// The whole robot's centre of mass.
    CenterOfMass,
    /// The torso's centre of mass (checked to exist).
    Torso(Skeleton),
}

/// A push point the model cannot take.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PushPointError {
    /// Not one of the names.
    #[error("a push acts at `hip`, `com` or `torso`, not `{0}`")]
    Unknown(String),
    /// `torso` on a robot whose every mass is on a leg.
    #[error("{0} has no mass on a body other than its legs, so it has no torso to push")]
    NoTorso(String),
}

impl PushPoint {
    /// `hip`, `com` or `torso` on `model` with `parameters`.
    pub fn parse(name: &str, model: &Model, parameters: &[f64]) -> Result<Self, Error> {
        match name {
            "hip" => Ok(Self::Hip),
            "com" => Ok(Self::CenterOfMass),
            "torso" => {
                let skeleton = Skeleton::new(model, parameters)?;
                if skeleton.torso().is_none() {
                    return Err(PushPointError::NoTorso(model.name().to_owned()).into());
                }
                Ok(Self::Torso(skeleton))
            }
            other => Err(PushPointError::Unknown(other.to_owned()).into()),
        }
    }

    /// Its name in files.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Hip => "hip",
            Self::CenterOfMass => "com",
            Self::Torso(_) => "torso",
        }
    }

    /// The point's Jacobian `d[x, y]/dq` at `q`.
    pub fn jacobian<R: Robot<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        &self,
        robot: &R,
        q: &SVector<f64, N>,
    ) -> SMatrix<f64, 2, N> {
        match self {
            Self::Hip => hip_jacobian(robot, q),
            Self::CenterOfMass => robot.center_of_mass_jacobian(q),
            Self::Torso(skeleton) => match skeleton.torso() {
                Some(torso) => {
                    let rows = torso.center_of_mass_jacobian(q.as_slice());
                    SMatrix::<f64, 2, N>::from_fn(|r, c| rows[r][c])
                }
                None => unreachable!("a torso push point is made only for a skeleton with a torso"),
            },
        }
    }
}
