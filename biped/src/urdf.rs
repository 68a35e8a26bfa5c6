//! A planar robot's URDF as a model file: the tree re-rooted at the stance foot.
//!
//! The URDF is read by `urdf-rs` (its links, joints, inertials and poses, with the format's
//! defaults) and by `roxmltree` (the positions that errors quote, and the `<transmission>`s
//! that `urdf-rs` does not read). The mapping is documented in `model/robots/README.md`:
//!
//! - every non-fixed joint must turn about one common axis `n` (the first such joint's axis,
//!   in the world frame at the zero configuration, where the root link's frame is the world);
//!   the model's plane is normal to `n`, its `y` is the URDF's `+z` (gravity along `-z`) and
//!   its `x` is `z x n`, so that the model's counter-clockwise angles turn right-handed about `n`;
//! - links joined by fixed joints are one body, their inertials merged;
//! - the first coordinate is the stance-foot link's absolute angle from its zero-configuration
//!   pose, the others the URDF joint angles with the URDF's sign and names.

mod names;
mod planar;
mod source;
mod writer;

use std::fmt;

/// A point on a link: the link's name and a point in its frame (URDF coordinates, metres).
#[derive(Debug, Clone, PartialEq)]
pub struct LinkPoint {
    /// The link.
    pub link: String,
    /// The point in the link's frame.
    pub point: [f64; 3],
}

impl LinkPoint {
    /// `LINK` or `LINK:x,y,z` (the link frame's origin when no point is given).
    pub fn parse(text: &str) -> Result<Self, String> {
        let (link, point) = match text.split_once(':') {
            None => (text, [0.0; 3]),
            Some((link, xyz)) => {
                let values: Vec<f64> = xyz
                    .split(',')
                    .map(|v| v.trim().parse::<f64>().map_err(|_| format!("`{v}` in `{text}` is not a number")))
                    .collect::<Result<_, _>>()?;
                match values[..] {
                    [x, y, z] if values.iter().all(|v| v.is_finite()) => (link, [x, y, z]),
                    _ => return Err(format!("`{text}`: expected LINK or LINK:x,y,z with three finite numbers")),
                }
            }
        };
        if link.is_empty() {
            return Err(format!("`{text}`: the link's name is empty"));
        }
        Ok(Self { link: link.to_owned(), point })
    }
}

/// What the URDF does not say: which feet touch the ground, and which links swap at impact.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportOptions {
    /// The pinned foot, where the model is rooted.
    pub stance_foot: LinkPoint,
    /// The foot that strikes the ground.
    pub swing_foot: LinkPoint,
    /// The link whose frame origin is the hip (the point whose height decides a fall); the
    /// URDF's root link when `None`.
    pub hip: Option<String>,
    /// Link pairs that exchange roles at impact; inferred from `left_`/`right_` or `l_`/`r_`
    /// prefixes when `None`.
    pub swap: Option<Vec<(String, String)>>,
}

/// An imported robot: the model file's text and what the import decided on its own.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The model's name.
    pub name: String,
    /// The model file.
    pub model_file: String,
    /// The coordinates, in order.
    pub coordinates: Vec<String>,
    /// The actuators, in order.
    pub actuators: Vec<String>,
    /// The body pairs swapped at impact.
    pub swap: Vec<(String, String)>,
    /// Choices the user should check (no transmissions, the inferred swap, the hip).
    pub notes: Vec<String>,
}

/// A URDF that cannot be imported, located in its file where a place is known.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UrdfError {
    /// The URDF file as named by the caller.
    pub file: String,
    /// Line and column (1-based) of the element or text at fault.
    pub position: Option<(u32, u32)>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for UrdfError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.position {
            Some((line, column)) => write!(f, "{}:{line}:{column}: {}", self.file, self.message),
            None => write!(f, "{}: {}", self.file, self.message),
        }
    }
}

impl std::error::Error for UrdfError {}

/// Imports the URDF `text` (`file` names it in errors) as a model file. The model is checked
/// by the model-file checks before it is returned.
pub fn import_urdf(text: &str, file: &str, options: &ImportOptions) -> Result<Imported, UrdfError> {
    let source = source::Source::read(text, file)?;
    let robot = planar::PlanarRobot::build(&source, options)?;
    let imported = writer::write(&source, robot, options)?;
    crate::Model::from_source(&imported.model_file, &format!("{file} (imported)"))
        .and_then(|model| model.mechanics().map(|_| ()))
        .map_err(|e| source.error(None, format!("the imported model does not pass the model-file checks: {e}")))?;
    Ok(imported)
}
