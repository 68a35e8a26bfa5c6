//! What robustness analyses share between their callers (the CLI, the Python package, the web
//! app): a basin slice's default ranges, a push search's configuration, one push walked, a slice
//! computed in parts, and the records of their results.

mod pushed;
mod record;
mod slice;

pub use pushed::{Push, PushedWalk};
pub use record::{cell_record, class_name, push_verdict_record};
pub use slice::{SlicePart, SliceRequest};

use biped_runtime::robustness::{BasinConfig, FixedPoint, PushConfig, PushError, PushSetup, push_setup};
use biped_runtime::{Controller, Robot};

/// The post-impact fixed point's values along `axes` (entries of `[q; dq]`; NaN past its end),
/// and the ranges a slice takes by default: each value +- 20 %, at least +- 0.1.
pub fn basin_ranges<const N: usize>(fixed: &FixedPoint<N>, axes: [usize; 2]) -> ((f64, f64), [(f64, f64); 2]) {
    let (q, dq) = &fixed.post_impact;
    let value = |k: usize| {
        if k < N {
            q[k]
        } else if k < 2 * N {
            dq[k - N]
        } else {
            f64::NAN
        }
    };
    let centre = (value(axes[0]), value(axes[1]));
    let around = |v: f64| {
        let half = (0.2 * v.abs()).max(0.1);
        (v - half, v + half)
    };
    (centre, [around(centre.0), around(centre.1)])
}

/// A push search's configuration (recovery as `recovery`, impulses up to `max_impulse`, else
/// the robot's mass times 2 m/s) and the nominal step's states at `phases`.
pub fn push_search<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    fixed: &FixedPoint<N>,
    phases: &[f64],
    recovery: BasinConfig,
    max_impulse: Option<f64>,
) -> Result<(PushConfig, PushSetup<N>), PushError>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let mut config = PushConfig::for_mass(robot.total_mass());
    config.recovery = recovery;
    if let Some(max) = max_impulse {
        config.max_impulse = max;
    }
    let setup = push_setup(robot, controller, fixed, phases, &config)?;
    Ok((config, setup))
}
