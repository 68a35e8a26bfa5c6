//! How large a disturbance a gait survives, beyond what its eigenvalues say (Hobbelen and
//! Wisse 2007): starts classified by walking them, and slices of the basin of attraction.

mod basin;

pub use basin::{Basin, BasinCell, BasinConfig, BasinError, Class, FixedPoint, MAX_CELLS, Verdict, basin_slice, classify};
