//! The model file as written: serde structures with source spans, before validation.

use serde::Deserialize;
use std::collections::BTreeMap;
use toml::Spanned;

pub(crate) type Text = Spanned<String>;
pub(crate) type Pair = Spanned<Vec<Text>>;
pub(crate) type Rows = Spanned<Vec<Spanned<Vec<Spanned<f64>>>>>;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawModel {
    pub(crate) name: Text,
    pub(crate) coordinates: Spanned<Vec<Text>>,
    #[serde(default)]
    pub(crate) parameters: BTreeMap<Text, Spanned<f64>>,
    pub(crate) bodies: Spanned<Vec<RawBody>>,
    pub(crate) gravity: Spanned<RawGravity>,
    pub(crate) contact: Spanned<RawContact>,
    #[serde(default)]
    pub(crate) actuators: Vec<RawActuator>,
    pub(crate) impact: Spanned<RawImpact>,
    pub(crate) hzd: Option<Spanned<RawHzd>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawBody {
    pub(crate) name: Text,
    pub(crate) parent: Text,
    pub(crate) angle: Text,
    #[serde(default)]
    pub(crate) points: BTreeMap<Text, Pair>,
    #[serde(default)]
    pub(crate) masses: Vec<Spanned<RawMass>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawMass {
    pub(crate) mass: Text,
    pub(crate) at: Pair,
    pub(crate) inertia: Option<Text>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawGravity {
    pub(crate) g: Text,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawContact {
    pub(crate) stance_foot: Text,
    pub(crate) swing_foot: Text,
    pub(crate) hip: Option<Text>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawActuator {
    pub(crate) name: Text,
    pub(crate) angle: Text,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawImpact {
    pub(crate) swap: Option<Spanned<Vec<Spanned<Vec<Text>>>>>,
    pub(crate) relabel: Option<Rows>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawHzd {
    pub(crate) phase: Text,
    pub(crate) outputs: Spanned<Vec<Text>>,
}
