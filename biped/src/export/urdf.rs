//! The model as a URDF: one link per body, continuous joints about `-y`, a transmission per
//! actuator, and simple geometry (a cylinder from the joint to each point, a sphere at each
//! point mass) to look at.

use super::{ExportError, Exported, Link, Tree, xml_number as num};
use crate::Model;
use std::fmt::Write;

/// Radius of the cylinders drawn along the bodies and of the spheres at point masses (m).
const CYLINDER_RADIUS: f64 = 0.02;
const SPHERE_RADIUS: f64 = 0.04;

/// Writes `model` at `parameters` as a URDF rooted at the stance foot's body.
pub fn urdf(model: &Model, parameters: &[f64]) -> Result<Exported, ExportError> {
    let tree = Tree::new(model, parameters)?;
    let mut text = String::new();
    writeln!(text, "<?xml version=\"1.0\"?>").ok();
    writeln!(
        text,
        "<!-- Model `{}` exported by `biped export`. The model's plane is this file's x-z plane (x forward,\n     z up, gravity {} m/s^2 along -z); every joint turns about -y, counter-clockwise in the model.\n     Rooted at the stance foot's body `{}`, whose frame origin is the stance foot; its absolute\n     angle `{}` is not a joint here (a URDF's root is its base). -->",
        tree.name,
        num(tree.gravity),
        tree.links[0].name,
        tree.root.name
    )
    .ok();
    writeln!(text, "<robot name=\"{}\">", tree.name).ok();
    for link in &tree.links {
        write_link(&mut text, link);
    }
    for link in &tree.links {
        let Some((parent, at)) = link.parent else { continue };
        let (kind, axis) = if link.joint.is_some() { ("continuous", "\n    <axis xyz=\"0 -1 0\"/>") } else { ("fixed", "") };
        let name = link.joint.as_ref().map_or_else(|| format!("{}_to_{}", tree.links[parent].name, link.name), |j| j.name.clone());
        writeln!(
            text,
            "  <joint name=\"{name}\" type=\"{kind}\">\n    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n    <origin xyz=\"{} 0 {}\" rpy=\"0 {} 0\"/>{axis}\n  </joint>",
            tree.links[parent].name,
            link.name,
            num(at[0]),
            num(at[1]),
            num(-link.rest_angle)
        )
        .ok();
    }
    let joints: Vec<&str> = tree.joint_order.iter().filter_map(|&l| tree.links[l].joint.as_ref().map(|j| j.name.as_str())).collect();
    for (name, coefficients) in &tree.actuators {
        let driven: Vec<(usize, f64)> = coefficients.iter().copied().enumerate().filter(|(_, c)| *c != 0.0).collect();
        let kind = if driven.len() > 1 { "DifferentialTransmission" } else { "SimpleTransmission" };
        writeln!(text, "  <transmission name=\"{name}_transmission\">\n    <type>transmission_interface/{kind}</type>").ok();
        for (j, c) in driven {
            // A joint's coefficient in the actuated angle, as biped's importer reads it.
            let reduction = if c == 1.0 { String::new() } else { format!("<mechanicalReduction>{}</mechanicalReduction>", num(c)) };
            writeln!(
                text,
                "    <joint name=\"{}\"><hardwareInterface>EffortJointInterface</hardwareInterface>{reduction}</joint>",
                joints[j]
            )
            .ok();
        }
        writeln!(text, "    <actuator name=\"{name}\"/>\n  </transmission>").ok();
    }
    writeln!(text, "</robot>").ok();
    Ok(Exported { text, joints: tree.joint_maps() })
}

fn write_link(text: &mut String, link: &Link) {
    writeln!(text, "  <link name=\"{}\">", link.name).ok();
    if let Some((mass, center, inertia)) = link.inertial() {
        // Only iyy (about the plane's normal) is the model's; the others repeat it, which keeps
        // the tensor physical (each moment at most the sum of the other two).
        let i = num(inertia);
        writeln!(
            text,
            "    <inertial>\n      <origin xyz=\"{} 0 {}\"/>\n      <mass value=\"{}\"/>\n      <inertia ixx=\"{i}\" ixy=\"0\" ixz=\"0\" iyy=\"{i}\" iyz=\"0\" izz=\"{i}\"/>\n    </inertial>",
            num(center[0]),
            num(center[1]),
            num(mass)
        )
        .ok();
    }
    let mut shapes = Vec::new();
    for (_, p) in &link.points {
        let length = p[0].hypot(p[1]);
        if length > 0.0 {
            // A cylinder's axis is its z: pitch it onto the segment from the joint to the point.
            let pitch = p[0].atan2(p[1]);
            shapes.push(format!(
                "<origin xyz=\"{} 0 {}\" rpy=\"0 {} 0\"/>\n      <geometry><cylinder radius=\"{CYLINDER_RADIUS}\" length=\"{}\"/></geometry>",
                num(p[0] / 2.0),
                num(p[1] / 2.0),
                num(pitch),
                num(length)
            ));
        }
    }
    for (_, p, _) in &link.masses {
        shapes.push(format!(
            "<origin xyz=\"{} 0 {}\"/>\n      <geometry><sphere radius=\"{SPHERE_RADIUS}\"/></geometry>",
            num(p[0]),
            num(p[1])
        ));
    }
    for shape in &shapes {
        writeln!(text, "    <visual>\n      {shape}\n    </visual>\n    <collision>\n      {shape}\n    </collision>").ok();
    }
    writeln!(text, "  </link>").ok();
}
