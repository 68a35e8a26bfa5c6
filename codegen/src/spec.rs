//! Model files: the TOML description of a robot, parsed and validated into a [`RobotSpec`].
//!
//! Every error names the file, line and column of the offending text. The schema is
//! documented in `model/robots/README.md`.

mod error;
mod expr;
mod raw;
mod suggest;
mod validate;

pub use error::{SourceMap, SpecError};
pub use expr::{BinaryOp, Expr, Function};
pub use suggest::did_you_mean;

use std::ops::Range;

/// A validated robot description.
#[derive(Debug, Clone)]
pub struct RobotSpec {
    /// The robot's name, a Rust identifier.
    pub name: String,
    /// Names of the generalized coordinates, in the order of `q`.
    pub coordinates: Vec<String>,
    /// Physical parameters with their default values.
    pub parameters: Vec<Parameter>,
    /// Rigid bodies, parents before children.
    pub bodies: Vec<Body>,
    /// Magnitude of gravity, acting along `-y`.
    pub gravity: Expr,
    /// The pinned foot at the world origin.
    pub stance_foot: PointRef,
    /// The foot that strikes the ground at impact.
    pub swing_foot: PointRef,
    /// The point whose height decides a fall, if named.
    pub hip: Option<PointRef>,
    /// Torque inputs, each acting on a joint angle.
    pub actuators: Vec<Actuator>,
    /// How coordinates are relabeled when the legs swap roles at impact.
    pub impact: Impact,
    /// Phase variable and controlled outputs for hybrid zero dynamics.
    pub hzd: Option<Hzd>,
    /// The source text, for errors found after parsing.
    pub source: SourceMap,
    /// Where each part was written, for errors found after parsing.
    pub spans: Spans,
}

/// A named parameter with its default value (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// A Rust identifier.
    pub name: String,
    /// The value in the model file.
    pub default: f64,
}

/// A point of a body, by indices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PointRef {
    /// Index in [`RobotSpec::bodies`].
    pub body: usize,
    /// Index in that body's [`Body::points`].
    pub point: usize,
}

/// One rigid body of the planar tree.
#[derive(Debug, Clone)]
pub struct Body {
    /// The body's name.
    pub name: String,
    /// The point the body's joint sits on; `None` is the world origin.
    pub parent: Option<PointRef>,
    /// Absolute angle, counter-clockwise positive.
    pub angle: Expr,
    /// Named points in body coordinates.
    pub points: Vec<Point>,
    /// Point masses with optional rotational inertia.
    pub masses: Vec<Mass>,
}

/// A named point in body coordinates.
#[derive(Debug, Clone)]
pub struct Point {
    /// The point's name.
    pub name: String,
    /// Local `(x, y)`.
    pub at: [Expr; 2],
}

/// A mass at a local point, with rotational inertia about its own centre of mass.
#[derive(Debug, Clone)]
pub struct Mass {
    /// Mass in kg.
    pub mass: Expr,
    /// Local `(x, y)` of the centre of mass.
    pub at: [Expr; 2],
    /// Rotational inertia in kg m^2 about the centre of mass; `None` is a point mass.
    pub inertia: Option<Expr>,
}

/// A torque input acting on a joint angle.
#[derive(Debug, Clone)]
pub struct Actuator {
    /// The actuator's name.
    pub name: String,
    /// The angle the torque acts on; `B = (d angle / dq)^T`.
    pub angle: Expr,
}

/// The leg swap at impact.
#[derive(Debug, Clone, PartialEq)]
pub enum Impact {
    /// Pairs of bodies (by index) that exchange roles; the relabeling is derived.
    Swap(Vec<(usize, usize)>),
    /// An explicit relabeling matrix `q+ = R q-`, as rows.
    Relabel(Vec<Vec<f64>>),
}

/// The hybrid-zero-dynamics section.
#[derive(Debug, Clone)]
pub struct Hzd {
    /// The phase variable `theta(q)`.
    pub phase: Expr,
    /// The controlled outputs `H0 q`.
    pub outputs: Vec<Expr>,
}

/// Source spans of the parts that later checks report on.
#[derive(Debug, Clone, Default)]
pub struct Spans {
    /// Each body's `name`.
    pub bodies: Vec<Range<usize>>,
    /// Each body's masses.
    pub masses: Vec<Vec<Range<usize>>>,
    /// `[contact] stance_foot`.
    pub stance_foot: Range<usize>,
    /// `[contact] swing_foot`.
    pub swing_foot: Range<usize>,
    /// `[impact]`.
    pub impact: Range<usize>,
    /// Each actuator's `angle`.
    pub actuators: Vec<Range<usize>>,
    /// `coordinates`.
    pub coordinates: Range<usize>,
    /// `[gravity] g`.
    pub gravity: Range<usize>,
    /// `[hzd] phase` and each output.
    pub hzd: Option<(Range<usize>, Vec<Range<usize>>)>,
}

impl RobotSpec {
    /// Parses and validates a model file. `file` names it in error messages.
    pub fn parse(text: &str, file: &str) -> Result<Self, SpecError> {
        validate::validate(text, file)
    }

    /// Parses an expression in this robot's parameters and coordinates written in another file
    /// (a gait-design problem, say): `file_text` is that file and `span` the TOML string value's
    /// place in it, quotes included, so that errors point into it.
    pub fn parse_expression(&self, text: &str, file: &str, file_text: &str, span: Range<usize>) -> Result<Expr, SpecError> {
        let parameters: Vec<String> = self.parameters.iter().map(|p| p.name.clone()).collect();
        let scope = expr::Scope { parameters: &parameters, coordinates: &self.coordinates };
        expr::parse_expr(text, &span, &scope, &SourceMap::new(file, file_text))
    }

    /// The default parameter values, in order.
    pub fn default_parameters(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.default).collect()
    }

    /// Checks parameter values other than the defaults: every value finite, every mass
    /// positive and every inertia non-negative with them. The message names the culprit.
    pub fn check_parameters(&self, values: &[f64]) -> Result<(), String> {
        if values.len() != self.parameters.len() {
            return Err(format!("expected {} parameter values, got {}", self.parameters.len(), values.len()));
        }
        if let Some((p, v)) = self.parameters.iter().zip(values).find(|(_, v)| !v.is_finite()) {
            return Err(format!("parameter `{}` = {v} is not a finite number", p.name));
        }
        for body in &self.bodies {
            for mass in &body.masses {
                let m = mass.mass.eval(values, &[]);
                if m.is_nan() || m <= 0.0 {
                    return Err(format!("a mass of body `{}` is {m} with these parameters; masses must be positive", body.name));
                }
                if let Some(i) = &mass.inertia {
                    let i = i.eval(values, &[]);
                    if i.is_nan() || i < 0.0 {
                        return Err(format!(
                            "an inertia of body `{}` is {i} with these parameters; inertias must not be negative",
                            body.name
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// `body.point` as written in a model file.
    pub fn point_name(&self, p: PointRef) -> String {
        let body = &self.bodies[p.body];
        format!("{}.{}", body.name, body.points[p.point].name)
    }
}
