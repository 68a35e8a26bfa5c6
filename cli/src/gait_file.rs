//! Gait files (JSON): at least `model`, `alpha` (rows = outputs), `theta_plus`, `theta_minus`.
//! Tools write more keys; readers take only these.

use anyhow::{Context, Result, anyhow, bail};
use biped_runtime::hzd::{Gains, Gait};
use serde::Deserialize;
use std::path::Path;

/// The keys every gait file has.
#[derive(Debug, Clone, Deserialize, PartialEq)]
pub(crate) struct GaitFile {
    /// The robot the gait is for.
    pub(crate) model: String,
    /// Bezier coefficients, one row per output.
    pub(crate) alpha: Vec<Vec<f64>>,
    /// Phase at the start of a step.
    pub(crate) theta_plus: f64,
    /// Phase at the end of a step.
    pub(crate) theta_minus: f64,
    /// The ground slope the gait was designed for (rad, positive downhill); 0 when absent.
    #[serde(default)]
    pub(crate) slope: Option<f64>,
}

impl GaitFile {
    /// Reads a gait file.
    pub(crate) fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        serde_json::from_str(&text)
            .with_context(|| format!("{} is not a gait file (needs model, alpha, theta_plus, theta_minus)", path.display()))
    }

    /// The gait for a robot with `M` outputs.
    pub(crate) fn gait<const M: usize>(&self) -> Result<Gait<M>> {
        Ok(Gait::from_rows(&self.alpha, self.theta_plus, self.theta_minus)?)
    }

    /// The slope to walk the gait on: `flag` when given, else the gait's own, else level.
    pub(crate) fn slope_or(&self, flag: Option<f64>) -> f64 {
        flag.or(self.slope).unwrap_or(0.0)
    }

    /// Checks the gait is meant for `model`.
    pub(crate) fn check_model(&self, model: &str) -> Result<()> {
        if self.model != model {
            bail!("the gait is for `{}`, not `{model}`", self.model);
        }
        Ok(())
    }
}

/// Bezier coefficients given on the command line, one row per output.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Alpha(pub(crate) Vec<Vec<f64>>);

/// `"a00,a01,...;a10,..."`: rows separated by `;`.
pub(crate) fn parse_alpha(text: &str) -> Result<Alpha, String> {
    text.split(';')
        .map(|row| row.split(',').map(|x| x.trim().parse::<f64>().map_err(|_| format!("`{x}` is not a number"))).collect())
        .collect::<Result<_, _>>()
        .map(Alpha)
}

/// `--kp/--kd` or `--eps` (KP = 1/eps^2, KD = 2/eps); eps = 0.1 s by default.
#[derive(clap::Args, Debug, Clone)]
pub(crate) struct GainArgs {
    /// Proportional gain of the output dynamics (1/s^2); needs --kd.
    #[arg(long, requires = "kd", conflicts_with = "eps")]
    kp: Option<f64>,
    /// Derivative gain of the output dynamics (1/s); needs --kp.
    #[arg(long, requires = "kp", conflicts_with = "eps")]
    kd: Option<f64>,
    /// Time constant of the output dynamics (s): KP = 1/eps^2, KD = 2/eps.
    #[arg(long)]
    eps: Option<f64>,
}

impl GainArgs {
    /// The gains asked for.
    pub(crate) fn gains(&self) -> Result<Gains> {
        let gains = match (self.kp, self.kd, self.eps) {
            (Some(kp), Some(kd), _) => Gains { kp, kd },
            (_, _, Some(eps)) if eps > 0.0 => Gains::from_epsilon(eps),
            (_, _, Some(eps)) => return Err(anyhow!("--eps must be positive, got {eps}")),
            _ => Gains::default(),
        };
        if !(gains.kp > 0.0 && gains.kd > 0.0) {
            bail!("the gains must be positive (kp = {}, kd = {})", gains.kp, gains.kd);
        }
        Ok(gains)
    }
}
