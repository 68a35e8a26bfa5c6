//! `--terrain`: a list of step heights or seeded rough ground.

use biped_runtime::{FlatGround, RoughGround, StepHeights, Terrain};

/// The terrain a command walks on.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) enum TerrainArg {
    /// Level ground.
    #[default]
    Flat,
    /// The listed step heights, then level ground.
    Steps(StepHeights),
    /// Seeded rough ground.
    Rough(RoughGround),
}

impl TerrainArg {
    /// The runtime's terrain.
    pub(crate) fn terrain(&self) -> &dyn Terrain {
        match self {
            Self::Flat => &FlatGround,
            Self::Steps(steps) => steps,
            Self::Rough(rough) => rough,
        }
    }

    /// A JSON-ready description: `"flat"`, the list of heights, or `{sigma, seed}`.
    pub(crate) fn describe(&self) -> serde_json::Value {
        match self {
            Self::Flat => "flat".into(),
            Self::Steps(steps) => steps.heights().into(),
            Self::Rough(rough) => serde_json::json!({ "sigma": rough.sigma(), "seed": rough.seed() }),
        }
    }
}

/// Largest step height accepted (m): a step of a metre is a wall, not terrain.
const MAX_STEP_HEIGHT: f64 = 0.5;

/// Parses `0.01,-0.02` or `random:sigma=0.01,seed=7` (the seed defaults to 0).
pub(crate) fn parse_terrain(text: &str) -> Result<TerrainArg, String> {
    let text = text.trim();
    if text == "flat" {
        return Ok(TerrainArg::Flat);
    }
    if let Some(rest) = text.strip_prefix("random:") {
        let (mut sigma, mut seed) = (None, 0_u64);
        for item in rest.split(',') {
            match item.trim().split_once('=') {
                Some(("sigma", v)) => sigma = Some(v.trim().parse::<f64>().map_err(|_| format!("sigma `{v}` is not a number"))?),
                Some(("seed", v)) => seed = v.trim().parse().map_err(|_| format!("seed `{v}` is not a whole number >= 0"))?,
                _ => return Err(format!("`{item}` is neither sigma=<m> nor seed=<n> (as in random:sigma=0.01,seed=7)")),
            }
        }
        let sigma = sigma.ok_or("random terrain needs sigma=<m>, as in random:sigma=0.01,seed=7")?;
        if sigma > MAX_STEP_HEIGHT / 5.0 {
            return Err(format!("sigma {sigma} m is more than the {} m rough ground biped accepts", MAX_STEP_HEIGHT / 5.0));
        }
        return RoughGround::new(sigma, seed).map(TerrainArg::Rough).map_err(|e| e.to_string());
    }
    let heights: Vec<f64> = text
        .split(',')
        .map(|h| h.trim().parse::<f64>().map_err(|_| format!("`{h}` is not a step height in m (or use random:sigma=..,seed=..)")))
        .collect::<Result<_, _>>()?;
    if let Some((k, h)) = heights.iter().enumerate().find(|(_, h)| h.abs() > MAX_STEP_HEIGHT) {
        return Err(format!("step height {k} is {h} m; biped accepts steps up to {MAX_STEP_HEIGHT} m up or down"));
    }
    StepHeights::new(heights).map(TerrainArg::Steps).map_err(|e| e.to_string())
}
