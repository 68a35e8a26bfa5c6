//! The URDF's tree in the plane: the planar check, fixed links merged into bodies, and the
//! tree re-rooted at the stance foot.

use super::names::Names;
use super::source::Source;
use super::{ImportOptions, UrdfError};
use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};
use std::collections::{HashMap, VecDeque};
use urdf_rs::JointType;

/// How far from parallel two joint axes (unit vectors) may be, and from horizontal the common
/// axis: the cross product's norm.
const PARALLEL: f64 = 1e-9;

/// A coordinate of the model.
#[derive(Debug, Clone)]
pub(super) struct Coordinate {
    /// Its model-file name.
    pub name: String,
}

/// A body's mass: the merged inertial of its links, in body coordinates.
#[derive(Debug, Clone, Copy)]
pub(super) struct BodyMass {
    pub mass: f64,
    pub center: [f64; 2],
    /// About the centre of mass and the plane's normal.
    pub inertia: f64,
}

/// One body of the model: a link and the links fixed to it.
#[derive(Debug, Clone)]
pub(super) struct Body {
    pub name: String,
    /// The URDF links, the one the others are fixed to first.
    pub links: Vec<String>,
    /// The parent body and the index of the joint's point among its points.
    pub parent: Option<(usize, usize)>,
    /// The URDF joint to the parent, and whether the URDF has it the other way round.
    pub joint: Option<(String, bool)>,
    /// The absolute angle's coefficient of each coordinate.
    pub angle: Vec<f64>,
    /// Named points, in body coordinates (from the joint, at the zero configuration's angle).
    pub points: Vec<(String, [f64; 2])>,
    pub mass: Option<BodyMass>,
}

/// The robot in the plane, rooted at the stance foot.
#[derive(Debug)]
pub(super) struct PlanarRobot {
    pub name: String,
    /// The plane's normal in URDF coordinates.
    pub normal: [f64; 3],
    pub coordinates: Vec<Coordinate>,
    /// Parents before children; the stance foot's body first.
    pub bodies: Vec<Body>,
    /// `(body, point)` of each.
    pub stance_foot: (usize, usize),
    pub swing_foot: (usize, usize),
    pub hip: (usize, usize),
    /// The body of every URDF link.
    pub body_of_link: HashMap<String, usize>,
    /// The coordinate of every non-fixed URDF joint.
    pub coordinate_of_joint: HashMap<String, usize>,
    /// The hip is the root link's origin because none was named.
    pub hip_by_default: bool,
    /// Names used in expressions (coordinates so far; the writer adds parameters).
    pub expression_names: Names,
}

/// A link's place in the URDF tree.
struct Links<'a> {
    source: &'a Source,
    index: HashMap<&'a str, usize>,
    parent_joint: Vec<Option<usize>>,
    /// Each link's frame in the world at the zero configuration (the root's frame is the world).
    world: Vec<Isometry3<f64>>,
    /// Links in breadth-first order from the root.
    order: Vec<usize>,
}

impl<'a> Links<'a> {
    fn new(source: &'a Source) -> Result<Self, UrdfError> {
        let robot = &source.robot;
        let index: HashMap<&str, usize> = robot.links.iter().enumerate().map(|(i, l)| (l.name.as_str(), i)).collect();
        let list = || link_list(source);
        let mut parent_joint = vec![None; robot.links.len()];
        let mut children = vec![Vec::new(); robot.links.len()];
        for (j, joint) in robot.joints.iter().enumerate() {
            let find = |role: &str, name: &str| {
                index.get(name).copied().ok_or_else(|| {
                    source.joint_error(
                        &joint.name,
                        format!("joint `{}` names {role} link `{name}`, which is not a link; links: {}", joint.name, list()),
                    )
                })
            };
            let (parent, child) = (find("parent", &joint.parent.link)?, find("child", &joint.child.link)?);
            if parent == child {
                return Err(source.joint_error(&joint.name, format!("joint `{}` joins link `{}` to itself", joint.name, joint.parent.link)));
            }
            if let Some(other) = parent_joint[child] {
                let other: usize = other;
                return Err(source.joint_error(
                    &joint.name,
                    format!(
                        "a closed chain: link `{}` is the child of joint `{}` and of joint `{}`; biped's robots are trees",
                        joint.child.link, robot.joints[other].name, joint.name
                    ),
                ));
            }
            parent_joint[child] = Some(j);
            children[parent].push(j);
        }
        let roots: Vec<usize> = (0..robot.links.len()).filter(|&l| parent_joint[l].is_none()).collect();
        let root = match roots[..] {
            [root] => root,
            [] if robot.links.is_empty() => return Err(source.error(None, "the URDF has no links")),
            [] => return Err(source.error(None, "every link is some joint's child: the joints form a closed chain")),
            [a, b, ..] => {
                return Err(source.link_error(
                    &robot.links[b].name,
                    format!(
                        "links `{}` and `{}` are not connected by joints: a URDF is one tree",
                        robot.links[a].name, robot.links[b].name
                    ),
                ));
            }
        };
        let mut world = vec![Isometry3::identity(); robot.links.len()];
        let mut order = vec![root];
        let mut next = 0;
        while next < order.len() {
            let link = order[next];
            next += 1;
            for &j in &children[link] {
                let joint = &robot.joints[j];
                let child = index[joint.child.link.as_str()];
                world[child] = world[link] * pose(&joint.origin);
                order.push(child);
            }
        }
        if order.len() < robot.links.len() {
            let stray = (0..robot.links.len()).find(|l| !order.contains(l)).unwrap_or(root);
            return Err(source.link_error(
                &robot.links[stray].name,
                format!("link `{}` is on a closed chain of joints, not in the tree", robot.links[stray].name),
            ));
        }
        Ok(Self { source, index, parent_joint, world, order })
    }

    fn link(&self, name: &str) -> Result<usize, UrdfError> {
        self.index
            .get(name)
            .copied()
            .ok_or_else(|| self.source.error(None, format!("there is no link `{name}`; links: {}", link_list(self.source))))
    }
}

fn link_list(source: &Source) -> String {
    source.robot.links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>().join(", ")
}

/// A URDF `<origin>` as a transform: `xyz`, then the fixed-axis roll, pitch, yaw.
pub(super) fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]), UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]))
}

impl PlanarRobot {
    pub(super) fn build(source: &Source, options: &ImportOptions) -> Result<Self, UrdfError> {
        let robot = &source.robot;
        let links = Links::new(source)?;
        let normal = common_axis(source, &links)?;
        // The plane's basis: y up (the URDF's z), x = y x n.
        let up = Vector3::z();
        let forward = up.cross(&normal);
        let plane = |p: &Point3<f64>| [p.coords.dot(&forward), p.coords.dot(&up)];

        // Bodies: a link whose parent joint moves starts one; fixed children join their parent's.
        let mut group = vec![usize::MAX; robot.links.len()];
        let mut members: Vec<Vec<usize>> = Vec::new();
        for &l in &links.order {
            match links.parent_joint[l].map(|j| &robot.joints[j]) {
                Some(joint) if joint.joint_type == JointType::Fixed => {
                    group[l] = group[links.index[joint.parent.link.as_str()]];
                    members[group[l]].push(l);
                }
                _ => {
                    group[l] = members.len();
                    members.push(vec![l]);
                }
            }
        }
        let movable: Vec<usize> = (0..robot.joints.len()).filter(|&j| robot.joints[j].joint_type != JointType::Fixed).collect();

        let stance_link = links.link(&options.stance_foot.link)?;
        let swing_link = links.link(&options.swing_foot.link)?;
        let (hip_link, hip_by_default) = match &options.hip {
            Some(name) => (links.link(name)?, false),
            None => (links.order[0], true),
        };
        if group[stance_link] == group[swing_link] {
            return Err(source.link_error(
                &options.swing_foot.link,
                format!(
                    "the stance foot's link `{}` and the swing foot's `{}` are one rigid body",
                    options.stance_foot.link, options.swing_foot.link
                ),
            ));
        }

        // Coordinates: the stance link's absolute angle, then the joints in file order.
        let mut expression_names = Names::default();
        let stance_name = &robot.links[members[group[stance_link]][0]].name;
        let mut coordinates = vec![Coordinate { name: expression_names.unique(&format!("{stance_name}_angle")) }];
        let mut coordinate_of_joint = HashMap::new();
        for &j in &movable {
            coordinate_of_joint.insert(robot.joints[j].name.clone(), coordinates.len());
            coordinates.push(Coordinate { name: expression_names.unique(&robot.joints[j].name) });
        }
        let n = coordinates.len();

        // Re-root: breadth-first over the movable joints from the stance foot's body.
        let mut body_of_group = vec![usize::MAX; members.len()];
        let mut bodies: Vec<Body> = Vec::new();
        let mut body_names = Names::default();
        let mut origin: Vec<[f64; 2]> = Vec::new();
        let stance_foot_world = plane(&(links.world[stance_link] * Point3::from(options.stance_foot.point)));
        let mut queue = VecDeque::from([(group[stance_link], None::<(usize, usize, bool)>)]);
        while let Some((g, via)) = queue.pop_front() {
            let b = bodies.len();
            body_of_group[g] = b;
            let (parent, joint, angle, joint_point) = match via {
                None => {
                    let mut angle = vec![0.0; n];
                    angle[0] = 1.0;
                    (None, None, angle, stance_foot_world)
                }
                Some((parent, j, reversed)) => {
                    let joint = &robot.joints[j];
                    let at = plane(&Point3::from(links.world[links.index[joint.child.link.as_str()]].translation.vector));
                    let axis =
                        links.world[links.index[joint.parent.link.as_str()]].rotation * pose(&joint.origin).rotation * axis_of(joint);
                    let sign = axis.dot(&normal).signum() * if reversed { -1.0 } else { 1.0 };
                    let mut angle = bodies[parent].angle.clone();
                    angle[coordinate_of_joint[&joint.name]] += sign;
                    let point = bodies[parent].points.len();
                    let local = sub(at, origin[parent]);
                    let name = unique_point(&bodies[parent].points, &joint.name);
                    bodies[parent].points.push((name, local));
                    (Some((parent, point)), Some((joint.name.clone(), reversed)), angle, at)
                }
            };
            let group_links: Vec<String> = members[g].iter().map(|&l| robot.links[l].name.clone()).collect();
            let mass = merged_mass(source, &links, &members[g], &normal, &plane, joint_point)?;
            bodies.push(Body {
                name: body_names.unique(&group_links[0]),
                links: group_links,
                parent,
                joint,
                angle,
                points: Vec::new(),
                mass,
            });
            origin.push(joint_point);
            for &j in &movable {
                let joint = &robot.joints[j];
                let (p, c) = (group[links.index[joint.parent.link.as_str()]], group[links.index[joint.child.link.as_str()]]);
                let other = if p == g {
                    c
                } else if c == g {
                    p
                } else {
                    continue;
                };
                if body_of_group[other] == usize::MAX && !queue.iter().any(|(q, _)| *q == other) {
                    queue.push_back((other, Some((b, j, c == g))));
                }
            }
        }

        let mut place = |link: usize, point: [f64; 3], name: &str| {
            let b = body_of_group[group[link]];
            let local = sub(plane(&(links.world[link] * Point3::from(point))), origin[b]);
            let name = unique_point(&bodies[b].points, name);
            bodies[b].points.push((name, local));
            (b, bodies[b].points.len() - 1)
        };
        let stance_foot = place(stance_link, options.stance_foot.point, "foot");
        let swing_foot = place(swing_link, options.swing_foot.point, "foot");
        let hip = place(hip_link, [0.0; 3], "hip");
        let finite = |v: &[f64; 2]| v.iter().all(|x| x.is_finite());
        for body in &bodies {
            let masses = body.mass.iter().all(|m| finite(&m.center) && m.mass.is_finite() && m.inertia.is_finite());
            if !(masses && body.points.iter().all(|(_, p)| finite(p))) {
                return Err(source.link_error(&body.links[0], format!("link `{}`: its geometry overflows f64's range", body.links[0])));
            }
        }
        let body_of_link = robot.links.iter().enumerate().map(|(l, link)| (link.name.clone(), body_of_group[group[l]])).collect();
        Ok(Self {
            name: Names::default().unique(if robot.name.is_empty() { "robot" } else { &robot.name }),
            normal: [normal.x, normal.y, normal.z],
            coordinates,
            bodies,
            stance_foot,
            swing_foot,
            hip,
            body_of_link,
            coordinate_of_joint,
            hip_by_default,
            expression_names,
        })
    }

    /// The hip's position at the zero configuration (the stance foot at the origin) and its
    /// derivative in each coordinate there.
    pub(super) fn hip_and_jacobian(&self) -> ([f64; 2], Vec<[f64; 2]>) {
        let n = self.coordinates.len();
        // Walk from the hip's body to the stance foot's, adding each body's segment.
        let (mut b, mut point) = self.hip;
        let mut position = [0.0; 2];
        let mut jacobian = vec![[0.0; 2]; n];
        loop {
            let segment = self.bodies[b].points[point].1;
            position = [position[0] + segment[0], position[1] + segment[1]];
            for (i, c) in self.bodies[b].angle.iter().enumerate() {
                // d/dphi of R(phi) v at phi = 0 is (-v_y, v_x).
                jacobian[i] = [jacobian[i][0] - c * segment[1], jacobian[i][1] + c * segment[0]];
            }
            match self.bodies[b].parent {
                Some((parent, p)) => (b, point) = (parent, p),
                None => break,
            }
        }
        // The stance body's segment was measured from the foot, so `position` is from the foot.
        let foot = self.bodies[self.stance_foot.0].points[self.stance_foot.1].1;
        ([position[0] - foot[0], position[1] - foot[1]], jacobian)
    }
}

/// The joints' common axis: the first non-fixed joint's, in the world; every other must be
/// parallel to it, and it must be horizontal (gravity in the plane).
fn common_axis(source: &Source, links: &Links<'_>) -> Result<Vector3<f64>, UrdfError> {
    let robot = &source.robot;
    let mut normal: Option<(Vector3<f64>, &str)> = None;
    for joint in &robot.joints {
        let refuse = |why: &str| source.joint_error(&joint.name, format!("joint `{}` {why}; biped's robots are planar", joint.name));
        match joint.joint_type {
            JointType::Fixed => continue,
            JointType::Revolute | JointType::Continuous => {}
            JointType::Prismatic => return Err(refuse("is prismatic")),
            JointType::Floating => return Err(refuse("is floating")),
            JointType::Planar => return Err(refuse("is a planar joint (a free body in the plane, not a hinge)")),
            JointType::Spherical => return Err(refuse("is spherical")),
        }
        if joint.mimic.is_some() {
            return Err(refuse("mimics another joint (a mimic joint is a constraint the model cannot carry)"));
        }
        let local = Vector3::from(*joint.axis.xyz);
        if !(local.norm() > 0.0 && local.iter().all(|v| v.is_finite())) {
            return Err(source.joint_error(&joint.name, format!("joint `{}` has no axis direction ({:?})", joint.name, *joint.axis.xyz)));
        }
        let parent = links.index[joint.parent.link.as_str()];
        let axis = links.world[parent].rotation * pose(&joint.origin).rotation * axis_of(joint);
        match normal {
            None => {
                if axis.z.abs() > PARALLEL {
                    return Err(source.joint_error(
                        &joint.name,
                        format!(
                            "joint `{}` turns about {} in the world frame, which is not horizontal: gravity (along -z) would leave the plane",
                            joint.name,
                            vector(&axis)
                        ),
                    ));
                }
                normal = Some((axis, &joint.name));
            }
            Some((n, first)) => {
                if axis.cross(&n).norm() > PARALLEL {
                    return Err(refuse(&format!(
                        "turns about {} in the world frame, not about {} like joint `{first}` (up to sign)",
                        vector(&axis),
                        vector(&n)
                    )));
                }
            }
        }
    }
    // Exactly horizontal, so that the plane's basis is orthonormal.
    normal
        .map(|(n, _)| Vector3::new(n.x, n.y, 0.0).normalize())
        .ok_or_else(|| source.error(None, "the URDF has no revolute or continuous joint: nothing moves"))
}

/// The joint's axis in its own frame, as a unit vector.
fn axis_of(joint: &urdf_rs::Joint) -> Vector3<f64> {
    Vector3::from(*joint.axis.xyz).normalize()
}

fn vector(v: &Vector3<f64>) -> String {
    format!("({:.4}, {:.4}, {:.4})", v.x + 0.0, v.y + 0.0, v.z + 0.0)
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

/// `wanted`, or `wanted_2`, ... when the body already has a point of that name.
fn unique_point(points: &[(String, [f64; 2])], wanted: &str) -> String {
    let base = Names::default().unique(wanted);
    let mut name = base.clone();
    let mut k = 2;
    while points.iter().any(|(p, _)| *p == name) {
        name = format!("{base}_{k}");
        k += 1;
    }
    name
}

/// The links' inertials as one: total mass, centre of mass, and inertia about it and the
/// normal (each link's tensor rotated into the world, then the parallel-axis term in the plane).
fn merged_mass(
    source: &Source,
    links: &Links<'_>,
    members: &[usize],
    normal: &Vector3<f64>,
    plane: &dyn Fn(&Point3<f64>) -> [f64; 2],
    origin: [f64; 2],
) -> Result<Option<BodyMass>, UrdfError> {
    let mut parts = Vec::new();
    for &l in members {
        let link = &source.robot.links[l];
        let inertial = &link.inertial;
        let m = inertial.mass.value;
        let i = &inertial.inertia;
        let tensor = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
        if !(m.is_finite() && tensor.iter().all(|v| v.is_finite())) {
            return Err(source.link_error(&link.name, format!("link `{}` has a mass or inertia that is not a finite number", link.name)));
        }
        if m < 0.0 {
            return Err(source.link_error(&link.name, format!("link `{}` has a negative mass ({m} kg)", link.name)));
        }
        let frame = links.world[l] * pose(&inertial.origin);
        let local_normal = frame.rotation.inverse() * normal;
        let about_normal = local_normal.dot(&(tensor * local_normal));
        if about_normal < 0.0 {
            return Err(source.link_error(
                &link.name,
                format!("link `{}` has a negative moment of inertia about the plane's normal ({about_normal} kg m^2)", link.name),
            ));
        }
        if m == 0.0 && about_normal > 0.0 {
            return Err(source.link_error(&link.name, format!("link `{}` has inertia but no mass", link.name)));
        }
        if m > 0.0 {
            parts.push((m, plane(&Point3::from(frame.translation.vector)), about_normal));
        }
    }
    Ok(crate::inertia::merged(&parts).map(|(mass, center, inertia)| BodyMass { mass, center: sub(center, origin), inertia }))
}
