//! The URDF as read: `urdf-rs`'s robot, the position of every element errors may quote, and
//! the transmissions.

use super::UrdfError;
use std::collections::HashMap;

/// A `<transmission>`: the joints one actuator drives, each with its coefficient.
#[derive(Debug, Clone)]
pub(super) struct Transmission {
    /// The `<actuator name>`, else the transmission's name.
    pub actuator: String,
    /// `(joint, coefficient)`: the actuator's torque acts on `sum coefficient * joint angle`.
    /// The coefficient is the `<mechanicalReduction>` inside the `<joint>` element (as a
    /// differential transmission writes it), 1 when absent; the one inside `<actuator>` is the
    /// gearbox's, between motor and joint, and outside the model.
    pub joints: Vec<(String, f64)>,
    /// Where it is written.
    pub position: (u32, u32),
}

/// A parsed URDF.
pub(super) struct Source {
    /// The robot as `urdf-rs` reads it.
    pub robot: urdf_rs::Robot,
    /// The transmissions, in file order.
    pub transmissions: Vec<Transmission>,
    file: String,
    links: HashMap<String, (u32, u32)>,
    joints: HashMap<String, (u32, u32)>,
}

impl Source {
    /// Parses `text`: well-formed XML first (for the position of a syntax error), then the URDF.
    pub(super) fn read(text: &str, file: &str) -> Result<Self, UrdfError> {
        let error = |position, message: String| UrdfError { file: file.to_owned(), position, message };
        let document = roxmltree::Document::parse(text).map_err(|e| {
            let p = e.pos();
            error(Some((p.row, p.col)), format!("not well-formed XML: {e}"))
        })?;
        let root = document.root_element();
        let at = |node: roxmltree::Node<'_, '_>| {
            let p = document.text_pos_at(node.range().start);
            (p.row, p.col)
        };
        if !root.has_tag_name("robot") {
            return Err(error(Some(at(root)), format!("the root element is <{}>, not <robot>", root.tag_name().name())));
        }
        let mut links = HashMap::new();
        let mut joints = HashMap::new();
        for node in root.children().filter(roxmltree::Node::is_element) {
            let table = match node.tag_name().name() {
                "link" => &mut links,
                "joint" => &mut joints,
                _ => continue,
            };
            let kind = node.tag_name().name();
            let Some(name) = node.attribute("name") else {
                return Err(error(Some(at(node)), format!("a <{kind}> without a name")));
            };
            if table.insert(name.to_owned(), at(node)).is_some() {
                return Err(error(Some(at(node)), format!("a second <{kind}> named `{name}`")));
            }
        }
        let transmissions = root
            .children()
            .filter(|n| n.has_tag_name("transmission"))
            .map(|node| transmission(node, at(node)).map_err(|m| error(Some(at(node)), m)))
            .collect::<Result<_, _>>()?;
        let robot = urdf_rs::read_from_string(text).map_err(|e| error(Some(at(root)), format!("not a valid URDF: {e}")))?;
        let source = Self { robot, transmissions, file: file.to_owned(), links, joints };
        source.check_finite()?;
        Ok(source)
    }

    /// Every pose, axis, mass and inertia a finite number (a value past f64's range reads as
    /// infinite).
    fn check_finite(&self) -> Result<(), UrdfError> {
        let finite = |values: &[f64]| values.iter().all(|v| v.is_finite());
        for joint in &self.robot.joints {
            if !finite(&[&joint.origin.xyz[..], &joint.origin.rpy[..], &joint.axis.xyz[..]].concat()) {
                return Err(self.joint_error(&joint.name, format!("joint `{}` has an origin or axis that is not finite", joint.name)));
            }
        }
        for link in &self.robot.links {
            let i = &link.inertial;
            let tensor = [i.inertia.ixx, i.inertia.ixy, i.inertia.ixz, i.inertia.iyy, i.inertia.iyz, i.inertia.izz, i.mass.value];
            if !finite(&[&i.origin.xyz[..], &i.origin.rpy[..], &tensor[..]].concat()) {
                return Err(self.link_error(&link.name, format!("link `{}` has an inertial that is not finite", link.name)));
            }
        }
        Ok(())
    }

    /// An error at `position`.
    pub(super) fn error(&self, position: Option<(u32, u32)>, message: impl Into<String>) -> UrdfError {
        UrdfError { file: self.file.clone(), position, message: message.into() }
    }

    /// An error at the `<joint>` named `name`.
    pub(super) fn joint_error(&self, name: &str, message: impl Into<String>) -> UrdfError {
        self.error(self.joints.get(name).copied(), message)
    }

    /// An error at the `<link>` named `name`.
    pub(super) fn link_error(&self, name: &str, message: impl Into<String>) -> UrdfError {
        self.error(self.links.get(name).copied(), message)
    }
}

fn transmission(node: roxmltree::Node<'_, '_>, position: (u32, u32)) -> Result<Transmission, String> {
    let name = node.attribute("name").unwrap_or("transmission");
    let actuator = node.children().find(|n| n.has_tag_name("actuator")).and_then(|a| a.attribute("name")).unwrap_or(name);
    let joint_nodes: Vec<_> = node.children().filter(|n| n.has_tag_name("joint")).collect();
    if joint_nodes.is_empty() {
        return Err(format!("transmission `{name}` names no joint"));
    }
    let joints = joint_nodes
        .iter()
        .map(|j| {
            let joint = j.attribute("name").ok_or_else(|| format!("a <joint> of transmission `{name}` without a name"))?;
            let reduction = j.children().find(|n| n.has_tag_name("mechanicalReduction")).and_then(|r| r.text());
            let coefficient = match reduction {
                Some(text) => text.trim().parse::<f64>().ok().filter(|c| c.is_finite() && *c != 0.0).ok_or_else(|| {
                    format!("transmission `{name}`: the reduction `{}` of joint `{joint}` is not a non-zero number", text.trim())
                })?,
                None => 1.0,
            };
            Ok((joint.to_owned(), coefficient))
        })
        .collect::<Result<_, String>>()?;
    Ok(Transmission { actuator: actuator.to_owned(), joints, position })
}
