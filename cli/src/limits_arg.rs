//! The design limits a problem file may set, as flags of `optimize` and `walk` (a flag
//! overrides the file).

use anyhow::{Result, bail};
use biped::Problem;
use biped_runtime::hzd::design::{Interval, JointSpeedLimit};

/// `--max-joint-speed`, `--max-impact-foot-speed`, `--step-length`, `--period`,
/// `--min-hip-height`.
#[derive(clap::Args, Debug, Clone, Default)]
pub(crate) struct LimitArgs {
    /// Largest speed of every coordinate on the orbit (rad/s); a problem file can set one per
    /// coordinate (`joint_speed = { q4 = 12.0 }`).
    #[arg(long)]
    max_joint_speed: Option<f64>,
    /// Largest speed of the swing foot at impact (m/s).
    #[arg(long)]
    max_impact_foot_speed: Option<f64>,
    /// Step length (m): a value `0.3` or a range `0.25:0.35`.
    #[arg(long, value_parser = parse_interval)]
    step_length: Option<Interval>,
    /// Step period (s): a value or a range `LOW:HIGH`.
    #[arg(long, value_parser = parse_interval)]
    period: Option<Interval>,
    /// Smallest hip height above the ground along the step (m).
    #[arg(long)]
    min_hip_height: Option<f64>,
}

impl LimitArgs {
    /// Sets the limits given on `problem`.
    pub(crate) fn apply(&self, problem: &mut Problem, coordinates: &[String]) -> Result<()> {
        let positive = |flag: &str, v: f64| if v > 0.0 && v.is_finite() { Ok(v) } else { bail!("{flag} must be positive, got {v}") };
        let p = &mut problem.problem;
        if let Some(v) = self.max_joint_speed {
            let limit = positive("--max-joint-speed", v)?;
            p.joint_speed_limits = coordinates
                .iter()
                .enumerate()
                .map(|(coordinate, name)| JointSpeedLimit { name: name.clone(), coordinate, limit })
                .collect();
        }
        if let Some(v) = self.max_impact_foot_speed {
            p.max_impact_foot_speed = Some(positive("--max-impact-foot-speed", v)?);
        }
        if let Some(v) = self.min_hip_height {
            p.min_hip_height = Some(positive("--min-hip-height", v)?);
        }
        if self.step_length.is_some() {
            p.step_length = self.step_length;
        }
        if self.period.is_some() {
            p.period = self.period;
        }
        Ok(())
    }
}

/// `V` or `LOW:HIGH`, positive, `LOW <= HIGH`.
fn parse_interval(text: &str) -> Result<Interval, String> {
    let number = |t: &str| t.trim().parse::<f64>().map_err(|_| format!("`{t}` is not a number (expected V or LOW:HIGH)"));
    let (lower, upper) = match text.split_once(':') {
        Some((a, b)) => (number(a)?, number(b)?),
        None => {
            let v = number(text)?;
            (v, v)
        }
    };
    if !(lower > 0.0 && lower <= upper && upper.is_finite()) {
        return Err(format!("`{text}` needs 0 < LOW <= HIGH"));
    }
    Ok(Interval { lower, upper })
}
