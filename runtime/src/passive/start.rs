//! A start for the passive gait search when the user gives none: a robot in mid-stride,
//! rotating forward about its stance foot, simulated until its steps repeat.

use super::{ContinuationConfig, PassiveConfig, PassiveError, continue_in_slope, passive_step, state_vector};
use crate::Robot;
use crate::ground::OnSlope;
use crate::impact::impact_map;
use crate::linalg::solve_general;
use nalgebra::{DVector, SMatrix, SVector, Vector2};

/// How the default start is searched for.
#[derive(Debug, Clone, PartialEq)]
pub struct StartSearch {
    /// Step lengths tried, as fractions of the hip's height in the zero configuration.
    pub step_fractions: Vec<f64>,
    /// Pre-impact hip speeds tried, as fractions of `sqrt(g h)` (`h` that hip height).
    pub speed_fractions: Vec<f64>,
    /// Steps simulated from each start before giving up on it.
    pub max_steps: usize,
    /// A start is taken once consecutive post-impact states differ by less than this.
    pub settled: f64,
}

impl Default for StartSearch {
    /// Steps of 0.2 to 0.6 hip heights at 0.15 to 0.55 `sqrt(g h)`, nearest the passive gaits
    /// of the compass-gait literature first (0.4 m steps at about 1 m/s for a 1 m leg).
    fn default() -> Self {
        Self {
            step_fractions: vec![0.4, 0.5, 0.3, 0.6, 0.2],
            speed_fractions: vec![0.35, 0.25, 0.45, 0.55, 0.15],
            max_steps: 200,
            settled: 1e-4,
        }
    }
}

/// A post-impact state `[q; dq]` near the passive gait of `robot` (level; the slope is applied
/// here) on `slope`. For each step length and speed of `search`: the configuration nearest zero
/// with the swing foot on the ground that far ahead, the whole robot rotating rigidly about the
/// stance foot at that hip speed, through the impact map, then walked until its steps repeat.
/// Where no such walk settles (steeper slopes have smaller basins), the search is made on a
/// gentler slope (a half, a quarter, an eighth of it) and the gait found there is followed up
/// to `slope` by continuation.
pub fn find_start<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    slope: f64,
    search: &StartSearch,
    config: &PassiveConfig,
) -> Result<DVector<f64>, PassiveError>
where
    R: Robot<N, M, NE>,
{
    let direct = walk_until_settled(&OnSlope::new(robot, slope)?, search, config);
    let Err(first_error) = direct else { return direct };
    if slope <= 0.0 {
        return Err(first_error);
    }
    for fraction in [0.5, 0.25, 0.125] {
        let gentle = slope * fraction;
        let Ok(x) = walk_until_settled(&OnSlope::new(robot, gentle)?, search, config) else { continue };
        let grid: Vec<f64> = (0..=CONTINUATION_STEPS).map(|k| gentle + (slope - gentle) * k as f64 / CONTINUATION_STEPS as f64).collect();
        let continuation = ContinuationConfig { passive: *config, max_period: 1, ..ContinuationConfig::default() };
        let Ok(result) = continue_in_slope(robot, &grid, &x, &continuation, &mut |_, _| {}) else { continue };
        if let Some(last) = result.branches.first().and_then(|b| b.points.last()).filter(|p| p.slope == slope) {
            return Ok(last.gait.fixed_point_vector());
        }
    }
    Err(first_error)
}

/// Steps of the continuation from a gentler slope.
const CONTINUATION_STEPS: usize = 16;

/// The start search on one slope.
fn walk_until_settled<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    search: &StartSearch,
    config: &PassiveConfig,
) -> Result<DVector<f64>, PassiveError>
where
    R: Robot<N, M, NE>,
{
    let gravity_along = robot.gravity_in_ground_frame()[0];
    if gravity_along <= 0.0 {
        return Err(PassiveError::NotDownhill { gravity_along });
    }
    let height = robot.hip_position(&SVector::<f64, N>::zeros())[1].abs().max(1e-3);
    let mut tried = 0;
    let mut last = String::from("no start could be built");
    for &step in &search.step_fractions {
        let Some(q) = stance_with_foot_at(robot, Vector2::new(step * height, 0.0)) else { continue };
        for &speed in &search.speed_fractions {
            tried += 1;
            let dq = rigid_rotation(robot, &q, speed * (robot.gravity() * height).sqrt());
            let Ok(impact) = impact_map(robot, &q, &dq, f64::INFINITY) else { continue };
            let mut x = state_vector(&impact.q_plus, &impact.dq_plus);
            last = format!("did not settle in {} steps", search.max_steps);
            for k in 0..search.max_steps {
                match passive_step(robot, &x, config) {
                    Ok((next, _)) => {
                        let change = (&next - &x).norm();
                        x = next;
                        if change < search.settled {
                            return Ok(x);
                        }
                    }
                    Err(e) => {
                        last = format!("failed in step {}: {e}", k + 1);
                        break;
                    }
                }
            }
        }
    }
    Err(PassiveError::NoStart { tried, last })
}

/// The configuration nearest `q = 0` with the swing foot at `target`, by damped Gauss-Newton
/// (minimum-norm steps).
fn stance_with_foot_at<R, const N: usize, const M: usize, const NE: usize>(robot: &R, target: Vector2<f64>) -> Option<SVector<f64, N>>
where
    R: Robot<N, M, NE>,
{
    let mut q = SVector::<f64, N>::zeros();
    for _ in 0..100 {
        let error = target - robot.swing_foot(&q);
        if error.norm() < 1e-12 {
            return Some(q);
        }
        let j: SMatrix<f64, 2, N> = robot.swing_foot_jacobian(&q);
        // Levenberg-Marquardt in its minimum-norm form: dq = J^T (J J^T + lambda I)^-1 e.
        let normal = j * j.transpose() + nalgebra::Matrix2::identity() * 1e-6;
        let step = j.transpose() * solve_general(&normal, &error)?;
        q += step;
    }
    None
}

/// Velocities that turn the whole robot rigidly about the stance foot with the hip moving at
/// `speed` along the ground: the minimum-norm `dq` with hip velocity `[speed, *]` and every
/// relative angle fixed is the rigid rotation when the first coordinate is an absolute angle;
/// in general it is the minimum-norm `dq` that moves the hip forward at that speed.
fn rigid_rotation<R, const N: usize, const M: usize, const NE: usize>(robot: &R, q: &SVector<f64, N>, speed: f64) -> SVector<f64, N>
where
    R: Robot<N, M, NE>,
{
    // d hip_x / dq by central differences (hip_position is cheap, and any model has it).
    let h = 1e-7;
    let row = SVector::<f64, N>::from_fn(|i, _| {
        let mut plus = *q;
        plus[i] += h;
        let mut minus = *q;
        minus[i] -= h;
        (robot.hip_position(&plus)[0] - robot.hip_position(&minus)[0]) / (2.0 * h)
    });
    // The robot pivots about the stance foot: move the unactuated (stance) coordinate alone
    // when it moves the hip, which keeps every joint angle fixed.
    let stance = (0..N).find(|&i| robot.input_matrix(q).row(i).iter().all(|b| *b == 0.0) && row[i].abs() > 1e-9);
    match stance {
        Some(i) => SVector::from_fn(|k, _| if k == i { speed / row[i] } else { 0.0 }),
        None => row * (speed / row.norm_squared().max(1e-300)),
    }
}
