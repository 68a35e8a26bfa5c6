//! How large a disturbance a gait survives, beyond what its eigenvalues say (Hobbelen and
//! Wisse 2007): starts classified by walking them, and slices of the basin of attraction.

mod basin;
mod fixed_point;
mod push;
mod rough;
mod sensitivity;

pub use basin::{Basin, BasinCell, BasinConfig, BasinError, Class, MAX_CELLS, Verdict, basin_cells, basin_slice, classify, step_config};
pub use fixed_point::{FixedPoint, FixedPointError};
pub use push::{
    FootLoss, PointJacobian, PushConfig, PushError, PushLimit, PushSetup, PushVerdict, apply_impulse, hip_jacobian, horizontal,
    push_limits, push_setup, push_trial,
};
pub use rough::{
    FirstPassage, PassageEstimate, PlantTrial, TorquesOnly, draw_parameters, estimate_passage, first_passages, plant_trials, trial_seed,
    walk_until_failure,
};
pub use sensitivity::{LinearizedStep, SensitivityNorm, linearize_step, sensitivity_norm};
