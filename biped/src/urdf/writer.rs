//! The model file of a planar robot: parameters named after links, one body per link (with
//! the links fixed to it), comments that name the URDF's links and joints.

use super::names::number;
use super::planar::{Body, PlanarRobot};
use super::source::Source;
use super::{ImportOptions, Imported, UrdfError};
use std::fmt::Write;

/// Coefficients smaller than this in the suggested phase are dropped.
const PHASE_ROUNDING: f64 = 1e-6;

struct Parameter {
    name: String,
    value: f64,
    comment: String,
}

/// What a value becomes in the model file: a parameter's name, or `0` for zero.
fn value(parameters: &mut Vec<Parameter>, robot: &mut PlanarRobot, name: &str, value: f64, comment: &str) -> String {
    if number(value) == "0.0" {
        return "0".to_owned();
    }
    let name = robot.expression_names.unique(name);
    parameters.push(Parameter { name: name.clone(), value, comment: comment.to_owned() });
    name
}

/// `a * x + b * y ...` from coefficients, with unit coefficients written plainly.
fn linear(coefficients: &[f64], names: &[String]) -> String {
    let mut text = String::new();
    for (c, name) in coefficients.iter().zip(names) {
        if *c == 0.0 {
            continue;
        }
        let sign = if *c < 0.0 { "-" } else { "+" };
        let magnitude = if (c.abs() - 1.0).abs() < 1e-15 { name.clone() } else { format!("{} * {name}", number(c.abs())) };
        if text.is_empty() {
            text = if *c < 0.0 { format!("-{magnitude}") } else { magnitude };
        } else {
            write!(text, " {sign} {magnitude}").ok();
        }
    }
    if text.is_empty() { "0".to_owned() } else { text }
}

pub(super) fn write(source: &Source, mut robot: PlanarRobot, options: &ImportOptions) -> Result<Imported, UrdfError> {
    let coordinate_names: Vec<String> = robot.coordinates.iter().map(|c| c.name.clone()).collect();
    let mut notes = Vec::new();
    // A built-in robot's name would let its gait and problem files pass for this model's,
    // whose coordinates differ.
    if biped_model::MODEL_FILES.iter().any(|m| m.name == robot.name) {
        let renamed = format!("{}_urdf", robot.name);
        notes.push(format!("the model is named `{renamed}`: `{}` is a built-in robot's name", robot.name));
        robot.name = renamed;
    }

    // Parameters and the bodies' text.
    let mut parameters = Vec::new();
    let mut bodies_text = String::new();
    for b in 0..robot.bodies.len() {
        let body: Body = robot.bodies[b].clone();
        let links = match &body.links[..] {
            [one] => format!("link `{one}`"),
            [first, rest @ ..] => {
                format!("link `{first}` with {} (fixed joints)", rest.iter().map(|l| format!("`{l}`")).collect::<Vec<_>>().join(", "))
            }
            [] => String::new(),
        };
        let joint = match (&body.joint, body.parent) {
            (Some((joint, reversed)), Some((parent, _))) => {
                let way = if *reversed { ", reversed (in the URDF this body is its parent)" } else { "" };
                format!("; joint `{joint}` to `{}`{way}", robot.bodies[parent].name)
            }
            _ => "; pinned at the stance foot".to_owned(),
        };
        writeln!(bodies_text, "\n# URDF {links}{joint}.").ok();
        writeln!(bodies_text, "[[bodies]]\nname = \"{}\"", body.name).ok();
        let parent = match body.parent {
            Some((p, point)) => format!("{}.{}", robot.bodies[p].name, robot.bodies[p].points[point].0),
            None => "ground".to_owned(),
        };
        writeln!(bodies_text, "parent = \"{parent}\"\nangle = \"{}\"", linear(&body.angle, &coordinate_names)).ok();

        let moving: Vec<usize> = (0..body.points.len()).filter(|&p| body.points[p].1.iter().any(|v| number(*v) != "0.0")).collect();
        let along_one_axis = |p: usize| body.points[p].1.iter().filter(|v| number(**v) != "0.0").count() == 1;
        let mut points = Vec::new();
        for (p, (point, at)) in body.points.iter().enumerate() {
            let coordinates: Vec<String> = if moving.len() == 1 && along_one_axis(p) {
                let k = usize::from(number(at[0]) == "0.0");
                let length = value(&mut parameters, &mut robot, &format!("{}_length", body.name), at[k].abs(), &format!("to `{point}`"));
                let signed = if at[k] < 0.0 { format!("-{length}") } else { length };
                if k == 0 { vec![signed, "0".to_owned()] } else { vec!["0".to_owned(), signed] }
            } else {
                ["x", "y"]
                    .iter()
                    .zip(at)
                    .map(|(axis, v)| {
                        value(&mut parameters, &mut robot, &format!("{}_{point}_{axis}", body.name), *v, &format!("`{point}`, {axis}"))
                    })
                    .collect()
            };
            points.push(format!("{point} = [\"{}\", \"{}\"]", coordinates[0], coordinates[1]));
        }
        if !points.is_empty() {
            writeln!(bodies_text, "points = {{ {} }}", points.join(", ")).ok();
        }
        if let Some(mass) = body.mass {
            let m = value(&mut parameters, &mut robot, &format!("{}_mass", body.name), mass.mass, "kg");
            let at: Vec<String> = ["x", "y"]
                .iter()
                .zip(mass.center)
                .map(|(axis, v)| {
                    value(&mut parameters, &mut robot, &format!("{}_com_{axis}", body.name), v, &format!("centre of mass, {axis}"))
                })
                .collect();
            let inertia =
                value(&mut parameters, &mut robot, &format!("{}_inertia", body.name), mass.inertia, "kg m^2, about the centre of mass");
            let inertia = if inertia == "0" { String::new() } else { format!(", inertia = \"{inertia}\"") };
            writeln!(bodies_text, "masses = [{{ mass = \"{m}\", at = [\"{}\", \"{}\"]{inertia} }}]", at[0], at[1]).ok();
        }
    }

    let actuators = actuators(source, &robot, &coordinate_names, &mut notes)?;
    let swap = swap(source, &robot, options, &mut notes)?;
    if robot.hip_by_default {
        notes.push(format!(
            "the hip (the point whose height decides a fall) is the origin of the URDF's root link `{}`; --hip LINK names another",
            robot.bodies[robot.hip.0].links.first().map_or("", String::as_str)
        ));
    }

    let mut text = String::new();
    let n = robot.normal;
    writeln!(text, "# Imported from a URDF by `biped import-urdf`: robot `{}`.", source.robot.name).ok();
    writeln!(
        text,
        "# The plane is normal to the joints' common axis n = ({}, {}, {}) of the URDF's frame; the model's y\n# is the URDF's +z (gravity along -z), its x is z x n, and angles turn right-handed about n.",
        number(n[0]),
        number(n[1]),
        number(n[2])
    )
    .ok();
    writeln!(
        text,
        "# All-zero coordinates are the URDF's zero configuration standing on the stance foot. The first\n# coordinate is the absolute angle of link `{}` from that pose; the others are the URDF's joint\n# angles, with its names and signs.",
        robot.bodies[0].links[0]
    )
    .ok();
    writeln!(text, "name = \"{}\"", robot.name).ok();
    writeln!(text, "coordinates = [{}]", coordinate_names.iter().map(|c| format!("\"{c}\"")).collect::<Vec<_>>().join(", ")).ok();
    writeln!(text, "\n# Lengths in the bodies' frames at the zero configuration; inertias about the plane's normal.\n[parameters]").ok();
    let width = parameters.iter().map(|p| p.name.len()).max().unwrap_or(0);
    for p in &parameters {
        writeln!(text, "{:<width$} = {:<22} # {}", p.name, number(p.value), p.comment).ok();
    }
    writeln!(text, "g = 9.81  # m/s^2, along the URDF's -z").ok();
    text.push_str(&bodies_text);
    writeln!(text, "\n[gravity]\ng = \"g\"").ok();
    let point = |(b, p): (usize, usize)| format!("{}.{}", robot.bodies[b].name, robot.bodies[b].points[p].0);
    writeln!(
        text,
        "\n[contact]\nstance_foot = \"{}\"\nswing_foot = \"{}\"\nhip = \"{}\"",
        point(robot.stance_foot),
        point(robot.swing_foot),
        point(robot.hip)
    )
    .ok();
    for (name, row) in &actuators {
        writeln!(text, "\n[[actuators]]\nname = \"{name}\"\nangle = \"{}\"", linear(row, &coordinate_names)).ok();
    }
    let pairs: Vec<String> = swap.iter().map(|(a, b)| format!("[\"{a}\", \"{b}\"]")).collect();
    writeln!(text, "\n[impact]\nswap = [{}]", pairs.join(", ")).ok();
    text.push_str(&hzd_suggestion(&robot, &actuators, &coordinate_names));

    Ok(Imported {
        name: robot.name.clone(),
        model_file: text,
        coordinates: coordinate_names,
        actuators: actuators.into_iter().map(|(name, _)| name).collect(),
        swap,
        notes,
    })
}

/// `(name, angle)` of each actuator: one per transmission, or one per joint without any.
fn actuators(
    source: &Source,
    robot: &PlanarRobot,
    coordinates: &[String],
    notes: &mut Vec<String>,
) -> Result<Vec<(String, Vec<f64>)>, UrdfError> {
    let n = coordinates.len();
    if source.transmissions.is_empty() {
        notes.push("the URDF has no <transmission>: every non-fixed joint is actuated".to_owned());
        let unit = |i: usize| (0..n).map(|k| if k == i { 1.0 } else { 0.0 }).collect();
        return Ok((1..n).map(|i| (coordinates[i].clone(), unit(i))).collect());
    }
    let mut names = super::names::Names::default();
    source
        .transmissions
        .iter()
        .map(|t| {
            let mut row = vec![0.0; coordinates.len()];
            for (joint, coefficient) in &t.joints {
                let Some(&c) = robot.coordinate_of_joint.get(joint) else {
                    let why = if source.robot.joints.iter().any(|j| &j.name == joint) { "is fixed" } else { "is not a joint of the URDF" };
                    return Err(source.error(Some(t.position), format!("a transmission drives joint `{joint}`, which {why}")));
                };
                row[c] += coefficient;
            }
            let name = match &t.joints[..] {
                [(joint, _)] => robot.coordinates[robot.coordinate_of_joint[joint]].name.clone(),
                _ => t.actuator.clone(),
            };
            Ok((names.unique(&name), row))
        })
        .collect()
}

/// The bodies swapped at impact: as given, or paired by `left_`/`right_` or `l_`/`r_`.
fn swap(
    source: &Source,
    robot: &PlanarRobot,
    options: &ImportOptions,
    notes: &mut Vec<String>,
) -> Result<Vec<(String, String)>, UrdfError> {
    let body = |link: &str| {
        robot.body_of_link.get(link).copied().ok_or_else(|| {
            let links: Vec<&str> = source.robot.links.iter().map(|l| l.name.as_str()).collect();
            source.error(None, format!("--swap names `{link}`, which is not a link; links: {}", links.join(", ")))
        })
    };
    let pairs: Vec<(usize, usize)> = match &options.swap {
        Some(pairs) => pairs.iter().map(|(a, b)| Ok((body(a)?, body(b)?))).collect::<Result<_, UrdfError>>()?,
        None => {
            let mut found = Vec::new();
            for (a, left) in robot.bodies.iter().enumerate() {
                let link = &left.links[0];
                let partners: Vec<usize> = [("left_", "right_"), ("l_", "r_"), ("Left", "Right"), ("L_", "R_")]
                    .iter()
                    .filter_map(|(l, r)| link.strip_prefix(l).map(|rest| format!("{r}{rest}")))
                    .filter_map(|right| robot.bodies.iter().position(|b| b.links[0] == right))
                    .collect();
                match partners[..] {
                    [] => {}
                    [b] => found.push((a, b)),
                    _ => return Err(source.link_error(link, format!("link `{link}` pairs with several links by its prefix; give --swap"))),
                }
            }
            if found.is_empty() {
                return Err(
                    source.error(None, "no link pairs by a left_/right_ or l_/r_ prefix: give the leg swap with --swap LEFT:RIGHT,...")
                );
            }
            let text: Vec<String> =
                found.iter().map(|&(a, b)| format!("{}:{}", robot.bodies[a].links[0], robot.bodies[b].links[0])).collect();
            notes.push(format!("the leg swap is inferred from the links' prefixes: {}", text.join(", ")));
            found
        }
    };
    pairs
        .into_iter()
        .map(|(a, b)| {
            if a == b {
                let name = &robot.bodies[a].links[0];
                return Err(source.link_error(name, format!("the swap pairs body `{name}` with itself (the links are fixed together)")));
            }
            Ok((robot.bodies[a].name.clone(), robot.bodies[b].name.clone()))
        })
        .collect()
}

/// The `[hzd]` section: the virtual leg's angle (stance foot to hip, clockwise from the
/// vertical, so that it grows as the hip moves to +x) linearized at the zero configuration,
/// and the actuated angles as outputs; commented out when those cannot be a valid section.
fn hzd_suggestion(robot: &PlanarRobot, actuators: &[(String, Vec<f64>)], coordinates: &[String]) -> String {
    let (hip, jacobian) = robot.hip_and_jacobian();
    let r2 = hip[0] * hip[0] + hip[1] * hip[1];
    let mut text = String::from(
        "\n# A suggestion, for you to check: the phase is the virtual leg's angle (stance foot to hip,\n# clockwise from the vertical) linearized at the zero configuration; it must grow or shrink\n# monotonically over a step. The outputs are the actuated angles.\n",
    );
    let row: Vec<f64> = jacobian
        .iter()
        .map(|d| (hip[1] * d[0] - hip[0] * d[1]) / r2)
        .map(|c| if c.abs() < PHASE_ROUNDING { 0.0 } else { (c / PHASE_ROUNDING).round() * PHASE_ROUNDING })
        .collect();
    let n = coordinates.len();
    let stacked = nalgebra::DMatrix::from_fn(n, n, |i, j| if i < actuators.len() { actuators[i].1[j] } else { row[j] });
    if !(r2 > 0.0 && stacked.iter().all(|v| v.is_finite())) || actuators.len() + 1 != n || stacked.rank(1e-9) < n {
        text.push_str("# (none: the hip is at the stance foot, the robot is not underactuated by one, or the outputs\n# and this phase do not determine q)\n");
        return text;
    }
    let offset = hip[0].atan2(hip[1]);
    let mut phase = linear(&row, coordinates);
    match number(offset) {
        zero if zero == "0.0" => {}
        negative if offset < 0.0 => write!(phase, " - {}", &negative[1..]).unwrap_or_default(),
        positive => write!(phase, " + {positive}").unwrap_or_default(),
    }
    let outputs: Vec<String> = actuators.iter().map(|(_, row)| format!("\"{}\"", linear(row, coordinates))).collect();
    write!(text, "[hzd]\nphase = \"{phase}\"\noutputs = [{}]\n", outputs.join(", ")).ok();
    text
}
