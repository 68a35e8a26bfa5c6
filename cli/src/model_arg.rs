//! `--model <name or path.toml>`: a built-in robot or a model file.

use anyhow::{Context, Result, bail};
use biped_codegen::RobotSpec;
use biped_model::{MODEL_FILES, ModelFile, RobotVisitor};
use std::path::Path;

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

    /// Runs `visitor` with this robot: generated code for a built-in one, the symbolic
    /// expressions for a model file.
    pub(crate) fn visit<V: RobotVisitor>(&self, parameters: &[f64], visitor: V) -> Result<V::Output> {
        match &self.choice {
            ModelChoice::BuiltIn(file) => Ok(biped_model::visit(file.name, parameters, visitor)?),
            ModelChoice::File => {
                let mech = biped_codegen::mechanics::derive(&self.spec)?;
                crate::symbolic_robot::visit(mech, parameters, &self.spec.name, &self.spec.coordinates, visitor)
            }
        }
    }

    /// Refuses a model without an `[hzd]` section for the commands that need one.
    pub(crate) fn require_hzd(&self) -> Result<()> {
        if self.spec.hzd.is_none() {
            bail!(
                "model `{}` has no [hzd] section: it needs a phase variable and one output per actuator to walk under HZD",
                self.spec.name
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
