//! `--model <name or path.toml>`: a built-in robot or a model file.

use anyhow::{Context, Result, bail};
use biped_codegen::RobotSpec;
use biped_codegen::symbolic::Evaluator;
use biped_model::{MODEL_FILES, ModelFile, RobotVisitor};
use biped_runtime::hzd::VirtualConstraints;
use biped_runtime::{OnSlope, SlopeError};
use nalgebra::DMatrix;
use std::path::Path;

/// A visitor that sees the robot on a slope.
struct Sloped<V> {
    slope: f64,
    inner: V,
}

impl<V: RobotVisitor> RobotVisitor for Sloped<V> {
    type Output = Result<V::Output, SlopeError>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Self::Output {
        Ok(self.inner.visit(&OnSlope::new(robot, self.slope)?))
    }
}

/// `--slope`: the ground's slope in rad, positive downhill; checked against
/// [`biped_runtime::ground::MAX_SLOPE`].
pub(crate) fn parse_slope(text: &str) -> Result<f64, String> {
    let slope: f64 = text.trim().parse().map_err(|_| format!("`{text}` is not a number of radians"))?;
    OnSlope::new(&(), slope).map(|_| slope).map_err(|e| e.to_string())
}

/// What `--model` named.
pub(crate) enum ModelChoice {
    /// A built-in robot, evaluated through its generated code.
    BuiltIn(ModelFile),
    /// A model file, evaluated through its symbolic expressions.
    File,
}

/// A resolved model: its validated spec and where it came from.
pub(crate) struct Model {
    pub(crate) choice: ModelChoice,
    pub(crate) spec: RobotSpec,
}

impl Model {
    /// Resolves a built-in name or a path to a model file.
    pub(crate) fn resolve(arg: &str) -> Result<Self> {
        if let Some(file) = MODEL_FILES.iter().find(|m| m.name == arg) {
            let spec = RobotSpec::parse(file.source, file.path)?;
            return Ok(Self { choice: ModelChoice::BuiltIn(*file), spec });
        }
        let path = Path::new(arg);
        if !path.exists() {
            let names: Vec<_> = MODEL_FILES.iter().map(|m| m.name).collect();
            bail!("`{arg}` is neither a built-in model ({}) nor a model file", names.join(", "));
        }
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {arg}"))?;
        let spec = RobotSpec::parse(&text, arg)?;
        Ok(Self { choice: ModelChoice::File, spec })
    }

    /// Parameter values: the model's defaults with `--param name=value` overrides.
    pub(crate) fn parameters(&self, overrides: &[(String, f64)]) -> Result<Vec<f64>> {
        let mut values = self.spec.default_parameters();
        for (name, value) in overrides {
            let Some(i) = self.spec.parameters.iter().position(|p| p.name == *name) else {
                let names: Vec<_> = self.spec.parameters.iter().map(|p| p.name.as_str()).collect();
                bail!("model `{}` has no parameter `{name}` (it has {})", self.spec.name, names.join(", "));
            };
            values[i] = *value;
        }
        self.spec.check_parameters(&values).map_err(|e| anyhow::anyhow!("{e}"))?;
        Ok(values)
    }

    /// Runs `visitor` with this robot on ground of slope `slope` (rad, positive downhill):
    /// generated code for a built-in one, the symbolic expressions for a model file.
    pub(crate) fn visit<V: RobotVisitor>(&self, parameters: &[f64], slope: f64, visitor: V) -> Result<V::Output> {
        let visitor = Sloped { slope, inner: visitor };
        let output = match &self.choice {
            ModelChoice::BuiltIn(file) => biped_model::visit(file.name, parameters, visitor)?,
            ModelChoice::File => {
                let mech = biped_codegen::mechanics::derive(&self.spec)?;
                crate::symbolic_robot::visit(mech, parameters, &self.spec.name, &self.spec.coordinates, visitor)?
            }
        };
        Ok(output?)
    }

    /// Runs a passive `visitor` with this robot on level ground (it applies slopes itself).
    pub(crate) fn visit_passive<V: crate::symbolic_robot::PassiveVisitor>(&self, parameters: &[f64], visitor: V) -> Result<V::Output> {
        match &self.choice {
            ModelChoice::BuiltIn(file) => Ok(biped_model::visit(file.name, parameters, crate::symbolic_robot::Passively(visitor))?),
            ModelChoice::File => {
                let mech = biped_codegen::mechanics::derive(&self.spec)?;
                crate::symbolic_robot::visit_passive(mech, parameters, &self.spec.name, &self.spec.coordinates, visitor)
            }
        }
    }

    /// Refuses, saying why, a model that cannot walk under HZD: no `[hzd]` section, more than
    /// one unactuated degree of freedom, motors that do not act independently, or outputs
    /// whose decoupling matrix `H0 D^-1 B` is singular at every configuration tried.
    pub(crate) fn require_hzd(&self) -> Result<()> {
        let name = &self.spec.name;
        if self.spec.hzd.is_none() {
            bail!("model `{name}` has no [hzd] section: it needs a phase variable and one output per actuator to walk under HZD");
        }
        let (n, m) = (self.spec.coordinates.len(), self.spec.actuators.len());
        if n != m + 1 {
            bail!(
                "model `{name}` has {n} coordinates and {m} motors: HZD needs exactly one unactuated degree of freedom, this model has {}",
                n.saturating_sub(m)
            );
        }
        let mech = biped_codegen::mechanics::derive(&self.spec)?;
        let Some(hzd) = &mech.hzd else { bail!("model `{name}` has no [hzd] section") };
        let parameters = self.spec.default_parameters();
        let h0 = DMatrix::from_fn(m, n, |i, j| hzd.output_matrix[i][j]);
        // Seeded configurations spread over the joint space.
        let mut singular = 0;
        const TRIES: usize = 8;
        for k in 0..TRIES {
            let q: Vec<f64> = (0..n).map(|i| ((k * n + i) as f64 * 2.399_963).sin() * 1.2 + if k % 2 == 0 { 0.0 } else { 0.3 }).collect();
            let point = mech.point(&parameters, &q, &vec![0.0; n]);
            let mut ev = Evaluator::new(&mech.pool, &point);
            let d = DMatrix::from_fn(n, n, |i, j| ev.eval(&mech.mass_matrix[i][j]));
            let b = DMatrix::from_fn(n, m, |i, j| ev.eval(&mech.input_matrix[i][j]));
            if b.clone().svd(false, false).singular_values.iter().filter(|s| **s > 1e-9).count() < m {
                bail!(
                    "model `{name}`: its {m} motors do not act in {m} independent directions (B has lower rank), so more than one degree of freedom is unactuated"
                );
            }
            let Some(d_inv) = d.try_inverse() else { continue };
            let decoupling = &h0 * d_inv * b;
            let sv = decoupling.svd(false, false).singular_values;
            let (lo, hi) = (sv.min(), sv.max());
            // NaN (a non-finite D^-1) counts as singular too.
            if lo.is_nan() || lo <= 1e-9 * hi.max(1e-300) {
                singular += 1;
            }
        }
        if singular == TRIES {
            bail!(
                "model `{name}`: the decoupling matrix H0 D^-1 B of its outputs is singular at every configuration tried, so no torque can steer them (an output that the motors cannot move independently?)"
            );
        }
        Ok(())
    }

    /// Checks that a state vector has one value per coordinate.
    pub(crate) fn check_len(&self, flag: &str, values: &[f64]) -> Result<()> {
        let n = self.spec.coordinates.len();
        if values.len() != n {
            bail!("{flag} needs {n} values ({}), got {}", self.spec.coordinates.join(", "), values.len());
        }
        if let Some(bad) = values.iter().find(|v| !v.is_finite()) {
            bail!("{flag} holds a non-finite value ({bad})");
        }
        Ok(())
    }
}
