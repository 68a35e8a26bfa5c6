//! The pinned robot as a MuJoCo model: the stance body hinged to the world at the stance foot,
//! nested bodies with the model's masses, centres and inertias, no armature, damping or contact.

use super::{ExportError, Exported, JointMap, Tree, xml_number as num};
use crate::Model;
use std::fmt::Write;

/// The capsules' radius (m); geometry is for looking at only (no contact, no inertia).
const CAPSULE_RADIUS: f64 = 0.02;

/// The least moment of inertia a body gets (kg m^2): MuJoCo refuses a moving body with a
/// moment under 1e-15 (`mjMINVAL`), and a point mass has none. At this floor a point mass's
/// share of `D` moves by 1e-12 kg m^2, far below what a comparison resolves.
const LEAST_INERTIA: f64 = 1e-12;

/// Writes `model` at `parameters` as MJCF. The integrator is RK4 at 0.5 ms, a choice for
/// comparing flows; MuJoCo's own default (Euler at 2 ms) would do for viewing.
pub fn mjcf(model: &Model, parameters: &[f64]) -> Result<Exported, ExportError> {
    let tree = Tree::new(model, parameters)?;
    let mut text = String::new();
    writeln!(
        text,
        "<!-- Model `{}` exported by `biped export`, pinned at the stance foot. The model's plane is the\n     x-z plane (x forward, z up); every hinge turns about -y, counter-clockwise in the model. -->",
        tree.name
    )
    .ok();
    writeln!(text, "<mujoco model=\"{}\">", tree.name).ok();
    writeln!(text, "  <compiler angle=\"radian\" inertiafromgeom=\"false\"/>").ok();
    writeln!(text, "  <option gravity=\"0 0 {}\" timestep=\"0.0005\" integrator=\"RK4\"/>", num(-tree.gravity)).ok();
    writeln!(text, "  <default>\n    <geom contype=\"0\" conaffinity=\"0\" rgba=\"0.45 0.55 0.75 1\"/>\n  </default>").ok();
    writeln!(text, "  <worldbody>").ok();
    let mut qpos = Vec::new();
    write_body(&mut text, &tree, 0, 2, &mut qpos);
    writeln!(text, "  </worldbody>").ok();

    let joints: Vec<&str> = tree.joint_order.iter().filter_map(|&l| tree.links[l].joint.as_ref().map(|j| j.name.as_str())).collect();
    let mut tendons = String::new();
    let mut motors = String::new();
    for (name, coefficients) in &tree.actuators {
        let driven: Vec<(usize, f64)> = coefficients.iter().copied().enumerate().filter(|(_, c)| *c != 0.0).collect();
        match driven[..] {
            [(j, gear)] => writeln!(motors, "    <motor name=\"{name}\" joint=\"{}\" gear=\"{}\"/>", joints[j], num(gear)).ok(),
            _ => {
                writeln!(tendons, "    <fixed name=\"{name}\">").ok();
                for (j, c) in driven {
                    writeln!(tendons, "      <joint joint=\"{}\" coef=\"{}\"/>", joints[j], num(c)).ok();
                }
                writeln!(tendons, "    </fixed>").ok();
                writeln!(motors, "    <motor name=\"{name}\" tendon=\"{name}\"/>").ok()
            }
        };
    }
    if !tendons.is_empty() {
        writeln!(text, "  <tendon>\n{tendons}  </tendon>").ok();
    }
    if !motors.is_empty() {
        writeln!(text, "  <actuator>\n{motors}  </actuator>").ok();
    }
    writeln!(text, "</mujoco>").ok();
    Ok(Exported { text, joints: qpos })
}

/// Writes link `l` and its subtree; `qpos` gathers the hinges in MuJoCo's order (depth first).
fn write_body(text: &mut String, tree: &Tree, l: usize, depth: usize, qpos: &mut Vec<JointMap>) {
    let link = &tree.links[l];
    let pad = "  ".repeat(depth);
    let (at, rest) = link.parent.map_or(([0.0; 2], 0.0), |(_, at)| (at, link.rest_angle));
    // A rotation about -y by `rest` is one about y by `-rest`.
    writeln!(text, "{pad}<body name=\"{}\" pos=\"{} 0 {}\" euler=\"0 {} 0\">", link.name, num(at[0]), num(at[1]), num(-rest)).ok();
    let joint = if l == 0 { Some(&tree.root) } else { link.joint.as_ref() };
    if let Some(joint) = joint {
        writeln!(text, "{pad}  <joint name=\"{}\" type=\"hinge\" axis=\"0 -1 0\"/>", joint.name).ok();
        qpos.push(joint.clone());
    }
    if let Some((mass, center, inertia)) = link.inertial() {
        // The moment about y is the model's; the other two act on no hinge, and are those of a
        // rod of the capsules' radius, which keeps MuJoCo's checks (each moment positive and
        // at most the sum of the others).
        let about_y = inertia.max(LEAST_INERTIA);
        let across = num(about_y + mass * CAPSULE_RADIUS * CAPSULE_RADIUS);
        writeln!(
            text,
            "{pad}  <inertial pos=\"{} 0 {}\" mass=\"{}\" diaginertia=\"{across} {} {across}\"/>",
            num(center[0]),
            num(center[1]),
            num(mass),
            num(about_y)
        )
        .ok();
    }
    for (name, p) in &link.points {
        if p[0] != 0.0 || p[1] != 0.0 {
            writeln!(
                text,
                "{pad}  <geom name=\"{}_{name}\" type=\"capsule\" fromto=\"0 0 0 {} 0 {}\" size=\"{CAPSULE_RADIUS}\"/>",
                link.name,
                num(p[0]),
                num(p[1])
            )
            .ok();
        }
    }
    for child in (0..tree.links.len()).filter(|&c| tree.links[c].parent.is_some_and(|(p, _)| p == l)) {
        write_body(text, tree, child, depth + 1, qpos);
    }
    writeln!(text, "{pad}</body>").ok();
}
