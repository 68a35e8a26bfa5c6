//! `--kp/--kd/--eps` and `--alpha`: the controller gains and Bezier coefficients given on the
//! command line.

use anyhow::{Result, anyhow, bail};
use biped::GaitFile;
use biped::design::GainChoice;
use biped_runtime::hzd::{GainSearch, Gains};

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

/// `--kp/--kd` or `--eps` (KP = 1/eps^2, KD = 2/eps); else the gait file's gains, else
/// eps = 0.1 s.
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
    /// The gains asked for, else [`Gains::default`].
    pub(crate) fn gains(&self) -> Result<Gains> {
        Ok(self.given()?.unwrap_or_default())
    }

    /// The gains asked for, else the gait file's (those its design chose), else the default.
    pub(crate) fn gains_for(&self, file: &GaitFile) -> Result<Gains> {
        Ok(self.given()?.or_else(|| file.gains.map(Gains::from)).unwrap_or_default())
    }

    /// How a design chooses its gains: these, when given; else the search `search`.
    pub(crate) fn choice(&self, search: GainSearch) -> Result<GainChoice> {
        Ok(self.given()?.map_or(GainChoice::Search(search), GainChoice::Fixed))
    }

    /// The gains given on the command line, if any.
    fn given(&self) -> Result<Option<Gains>> {
        let gains = match (self.kp, self.kd, self.eps) {
            (Some(kp), Some(kd), _) => Gains { kp, kd },
            (_, _, Some(eps)) if eps > 0.0 && eps.is_finite() => Gains::from_epsilon(eps),
            (_, _, Some(eps)) => return Err(anyhow!("--eps must be positive, got {eps}")),
            _ => return Ok(None),
        };
        if !(gains.kp > 0.0 && gains.kd > 0.0 && gains.kp.is_finite() && gains.kd.is_finite()) {
            bail!("the gains must be positive (kp = {}, kd = {})", gains.kp, gains.kd);
        }
        Ok(Some(gains))
    }
}
