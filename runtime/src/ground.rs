//! The ground the robot walks on: a uniform slope, and the height of each foothold.
//!
//! One convention, used by the library, the CLI and every file biped writes: the model is
//! evaluated in the **ground frame**, `x` along the ground in the walking direction and `y`
//! normal to it. The slope `gamma` (rad) is positive when the ground descends in the walking
//! direction (downhill). So angles are measured from the ground's normal, step lengths along
//! the ground, ground forces as `[tangential, normal]` to it, and gravity is
//! `g [sin gamma, -cos gamma]` in that frame. Only gravity changes with the slope: the mass
//! matrix, the impact map and the guard do not, so no code is regenerated per slope.

mod slope;
mod terrain;

pub use slope::{MAX_SLOPE, OnSlope, SlopeError, check_slope};
pub use terrain::{FlatGround, RoughGround, StepHeights, Terrain, TerrainError};
