//! `--kp/--kd/--eps` and `--alpha`: the controller gains and Bezier coefficients given on the
//! command line.

use anyhow::{Result, anyhow, bail};
use biped_runtime::hzd::Gains;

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
