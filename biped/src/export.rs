//! A model as a tree of hinges, written as a URDF (to view it, or use it elsewhere) or as a
//! MuJoCo model of the pinned robot (to compare its dynamics in a physics engine).
//!
//! One convention for both: the model's plane is the file's `x`-`z` plane (`x` forward, `z`
//! up, gravity along `-z`) and every hinge turns about `-y`, which is the model's
//! counter-clockwise. The tree is rooted at the stance foot's body. Each joint's angle is the
//! model's relative angle of its body to the parent's (less the constant part, which becomes
//! the joint frame's rotation), so the file's zero configuration is the model's `q = 0`, and
//! [`Exported::joints`] says what each joint's angle is in `q`.

mod mjcf;
mod urdf;

use crate::Model;
use biped_codegen::mechanics::linear_in_coordinates;
use biped_codegen::spec::Expr;
use nalgebra::DMatrix;

pub use mjcf::mjcf;
pub use urdf::urdf;

/// What a file's joint angle is in the model's coordinates: `coefficients . q + offset`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct JointMap {
    /// The joint's name in the file.
    pub name: String,
    /// The angle's coefficient of each coordinate.
    pub coefficients: Vec<f64>,
    /// Its constant part (rad).
    pub offset: f64,
}

/// An exported file and the map from the model's coordinates to its joints'.
#[derive(Debug, Clone)]
pub struct Exported {
    /// The file's text.
    pub text: String,
    /// The joints with a degree of freedom, in the file's order (MuJoCo's `qpos` order; for the
    /// URDF, the stance body's absolute angle first, which the URDF leaves to its user).
    pub joints: Vec<JointMap>,
}

/// A model that cannot be written as a tree of hinges.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("model `{model}` cannot be exported: {reason}")]
pub struct ExportError {
    /// The model.
    pub model: String,
    /// Why not.
    pub reason: String,
}

/// A body of the tree, in its own frame (the model's body coordinates).
#[derive(Debug, Clone)]
pub(crate) struct Link {
    pub name: String,
    /// The parent link and where the joint sits in its frame.
    pub parent: Option<(usize, [f64; 2])>,
    /// The joint frame's constant rotation from the parent's (rad, counter-clockwise).
    pub rest_angle: f64,
    /// The joint's degree of freedom (`None`: welded to the parent, or the root's own).
    pub joint: Option<JointMap>,
    /// Named points.
    pub points: Vec<(String, [f64; 2])>,
    /// Point masses `(mass, position, inertia about it)`.
    pub masses: Vec<(f64, [f64; 2], f64)>,
}

impl Link {
    /// The merged inertial: mass, centre of mass, inertia about it.
    pub(crate) fn inertial(&self) -> Option<(f64, [f64; 2], f64)> {
        crate::inertia::merged(&self.masses)
    }
}

/// The model as links and hinges, with its actuators as coefficients of the joints' angles.
#[derive(Debug, Clone)]
pub(crate) struct Tree {
    pub name: String,
    /// Parents before children; the stance foot's body first.
    pub links: Vec<Link>,
    /// The root's degree of freedom against the world.
    pub root: JointMap,
    /// `(name, coefficient of each joint angle)`, joints numbered as in `joint_order`.
    pub actuators: Vec<(String, Vec<f64>)>,
    /// The links with a joint, in link order.
    pub joint_order: Vec<usize>,
    pub gravity: f64,
}

impl Tree {
    pub(crate) fn new(model: &Model, parameters: &[f64]) -> Result<Self, ExportError> {
        let spec = model.spec();
        let fail = |reason: String| ExportError { model: spec.name.clone(), reason };
        let n = spec.coordinates.len();
        let zero = vec![0.0; n];
        let number = |e: &Expr, what: &str| {
            if e.mentions_coordinates() {
                return Err(fail(format!("{what} depends on the coordinates")));
            }
            Ok(e.eval(parameters, &zero))
        };
        let root = spec.stance_foot.body;
        if spec.bodies[root].parent.is_some() {
            return Err(fail("the stance foot's body is not pinned to the ground".into()));
        }
        let angles = spec
            .bodies
            .iter()
            .map(|b| {
                linear_in_coordinates(spec, &b.angle, parameters)
                    .ok_or_else(|| fail(format!("body `{}`'s angle is not linear in the coordinates, so no hinge carries it", b.name)))
            })
            .collect::<Result<Vec<_>, _>>()?;

        // Links in the spec's order (parents first), the root moved to the front.
        let order: Vec<usize> = std::iter::once(root).chain((0..spec.bodies.len()).filter(|&b| b != root)).collect();
        let position = |b: usize| order.iter().position(|&o| o == b).unwrap_or(0);
        let mut links: Vec<Link> = Vec::new();
        let mut joint_order = Vec::new();
        let coordinate_joint = |row: &[f64]| {
            let unit = row.iter().filter(|c| **c != 0.0).count() == 1 && row.contains(&1.0);
            unit.then(|| spec.coordinates[row.iter().position(|c| *c == 1.0).unwrap_or(0)].clone())
        };
        let root_name = coordinate_joint(&angles[root].0).unwrap_or_else(|| format!("{}_angle", spec.bodies[root].name));
        for (k, &b) in order.iter().enumerate() {
            let body = &spec.bodies[b];
            let points = body
                .points
                .iter()
                .map(|p| Ok((p.name.clone(), [number(&p.at[0], "a point")?, number(&p.at[1], "a point")?])))
                .collect::<Result<Vec<_>, ExportError>>()?;
            let masses = body
                .masses
                .iter()
                .map(|m| {
                    let inertia = m.inertia.as_ref().map_or(Ok(0.0), |i| number(i, "an inertia"))?;
                    Ok((number(&m.mass, "a mass")?, [number(&m.at[0], "a mass")?, number(&m.at[1], "a mass")?], inertia))
                })
                .collect::<Result<Vec<_>, ExportError>>()?;
            let (parent, rest_angle, joint) = match body.parent {
                // Another body on the ground hangs on the root at the stance foot (the origin).
                None if b != root => {
                    let foot = links[0].points[spec.stance_foot.point].1;
                    (Some((0, foot)), angles[b].1 - angles[root].1, relative(&angles[b].0, &angles[root].0))
                }
                None => (None, angles[b].1, None),
                Some(p) => {
                    let parent_link = position(p.body);
                    let at = links[parent_link].points[p.point].1;
                    (Some((parent_link, at)), angles[b].1 - angles[p.body].1, relative(&angles[b].0, &angles[p.body].0))
                }
            };
            let joint = joint.map(|row| JointMap {
                name: coordinate_joint(&row).unwrap_or_else(|| format!("{}_to_{}", links[parent.map_or(0, |p| p.0)].name, body.name)),
                coefficients: row,
                offset: 0.0,
            });
            if joint.is_some() {
                joint_order.push(k);
            }
            links.push(Link { name: body.name.clone(), parent, rest_angle, joint, points, masses });
        }
        // The joints' angles must be the coordinates, changed: [root; joints] = A q, A invertible.
        let rows: Vec<&Vec<f64>> = std::iter::once(&angles[root].0)
            .chain(joint_order.iter().filter_map(|&l| links[l].joint.as_ref().map(|j| &j.coefficients)))
            .collect();
        if rows.len() != n {
            return Err(fail(format!(
                "its bodies turn by {} independent joints and the stance body, not by its {n} coordinates",
                rows.len() - 1
            )));
        }
        let a = DMatrix::from_fn(n, n, |i, j| rows[i][j]);
        let finite = a.iter().all(|v| v.is_finite());
        let inverse = a
            .clone()
            .try_inverse()
            .filter(|_| finite && a.rank(1e-9) == n)
            .ok_or_else(|| fail("its joints' angles do not determine q".into()))?;
        let actuators = spec
            .actuators
            .iter()
            .map(|act| {
                let (row, _) = linear_in_coordinates(spec, &act.angle, parameters)
                    .ok_or_else(|| fail(format!("actuator `{}`'s angle is not linear in the coordinates", act.name)))?;
                // The angle in the joints' angles: row . q = row . A^-1 [root; joints].
                let in_joints: Vec<f64> = (0..n).map(|k| (0..n).map(|i| row[i] * inverse[(i, k)]).sum::<f64>()).map(clean).collect();
                if in_joints[0] != 0.0 {
                    return Err(fail(format!("actuator `{}` acts on the stance body's absolute angle, which no joint carries", act.name)));
                }
                Ok((act.name.clone(), in_joints[1..].to_vec()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let gravity = number(&spec.gravity, "gravity")?;
        Ok(Self {
            name: spec.name.clone(),
            links,
            root: JointMap { name: root_name, coefficients: angles[root].0.clone(), offset: angles[root].1 },
            actuators,
            joint_order,
            gravity,
        })
    }

    /// The joints with a degree of freedom: the root's, then the others in link order.
    pub(crate) fn joint_maps(&self) -> Vec<JointMap> {
        std::iter::once(self.root.clone()).chain(self.joint_order.iter().filter_map(|&l| self.links[l].joint.clone())).collect()
    }
}

/// `child - parent`, `None` when the bodies turn together.
fn relative(child: &[f64], parent: &[f64]) -> Option<Vec<f64>> {
    let row: Vec<f64> = child.iter().zip(parent).map(|(c, p)| c - p).collect();
    row.iter().any(|c| *c != 0.0).then_some(row)
}

/// Rounds off what an inverse leaves of an integer coefficient.
fn clean(x: f64) -> f64 {
    let r = x.round();
    if (x - r).abs() < 1e-12 { r } else { x }
}

/// A number for XML: shortest round trip, `0` for zero.
pub(crate) fn xml_number(x: f64) -> String {
    if x == 0.0 { "0".to_owned() } else { format!("{x}") }
}
