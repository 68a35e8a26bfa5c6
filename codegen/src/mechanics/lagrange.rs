//! Kinematics of every point, then the Lagrange formalism: D, C, G, B, De, E2. Each step is a
//! function named for the equation it implements; [`derive`] chains them.

use super::{Limb, LimbRole, Matrix, Mechanics, Symbols, dot, limb_roles, lower, relabel};
use crate::spec::{Expr, RobotSpec, SpecError};
use crate::symbolic::{Poly, Pool, Symbol, SymbolKind};
use std::ops::Range;

/// A point mass (with rotational inertia) in world coordinates.
struct MassPoint {
    /// The body it belongs to.
    body: usize,
    mass: Poly,
    position: [Poly; 2],
    inertia: Option<Poly>,
    angle: Poly,
}

/// Lowers model-file expressions, with errors at their place in the file.
struct Lowering<'a> {
    spec: &'a RobotSpec,
    symbols: &'a Symbols,
}

impl Lowering<'_> {
    fn at(&self, pool: &mut Pool, e: &Expr, span: &Range<usize>) -> Result<Poly, SpecError> {
        lower(pool, self.symbols, e).ok_or_else(|| self.spec.source.error(span, "division by zero in an expression"))
    }
}

/// Every body placed in the world.
struct Kinematics {
    /// Each body's named points.
    points: Vec<Vec<[Poly; 2]>>,
    /// Every mass.
    masses: Vec<MassPoint>,
    /// Each body's absolute angle.
    angles: Vec<Poly>,
    /// Each body, for drawing.
    limbs: Vec<Limb>,
}

/// Sums over the masses: what D, K, V, De, the centre of mass and the momentum are made of.
struct MassSums {
    /// `D = sum m J^T J + I Jw^T Jw` (symmetric).
    mass_matrix: Matrix,
    /// `K` term by term.
    kinetic: Vec<Poly>,
    /// `V` term by term.
    potential: Vec<Poly>,
    /// `sum m J`, the coupling of `q` and the stance foot's position in `De`.
    translation: Matrix,
    /// `M = sum m`.
    total_mass: Poly,
    /// `sum m p`.
    moment: [Poly; 2],
    /// The angular momentum about the stance foot, term by term.
    angular: Vec<Poly>,
}

pub(super) fn derive(spec: &RobotSpec, mut pool: Pool, symbols: Symbols) -> Result<Mechanics, SpecError> {
    let lowering = Lowering { spec, symbols: &symbols };
    let Kinematics { points, masses, angles, limbs } = kinematics(spec, &mut pool, &lowering)?;
    let point = |p: crate::spec::PointRef| points[p.body][p.point].clone();
    if !point(spec.stance_foot).iter().all(Poly::is_zero) {
        return Err(spec
            .source
            .error(&spec.spans.stance_foot, "the stance foot must be at the root of the tree (the world origin) for every configuration"));
    }
    let q = &symbols.q;
    let dq: Vec<Poly> = symbols.dq.iter().map(|&s| pool.var(s)).collect();
    let gravity = lowering.at(&mut pool, &spec.gravity, &spec.spans.gravity)?;
    let sums = mass_sums(&mut pool, &masses, q, &dq, &gravity);
    check_every_coordinate_moves_a_mass(spec, &sums.mass_matrix)?;
    let MassSums { mass_matrix, kinetic, potential, translation, total_mass, moment, angular } = sums;

    let kinetic_energy = Poly::sum(&kinetic);
    let potential_energy = Poly::sum(&potential);
    let gravity_vector: Vec<Poly> = q.iter().map(|&s| pool.diff(&potential_energy, s)).collect();
    let along_potential = pool.mul(&gravity, &moment[0]);
    let along_ground_gravity: Vec<Poly> = q.iter().map(|&s| pool.diff(&along_potential, s)).collect();
    let coriolis_matrix = christoffel_coriolis(&mut pool, &mass_matrix, q, &dq);
    let coriolis_times_dq: Vec<Poly> = coriolis_matrix.iter().map(|row| dot(&mut pool, row, &dq)).collect();
    let input_matrix = input_matrix(spec, &mut pool, &lowering, q)?;
    let swing_foot = point(spec.swing_foot).to_vec();
    let swing_foot_jacobian = pool.jacobian(&swing_foot, q);
    let swing_foot_bias = velocity_bias(&mut pool, &swing_foot_jacobian, q, &dq);
    let (extended_mass_matrix, extended_swing_foot_jacobian) =
        extended_model(&pool, &mass_matrix, &translation, &total_mass, &swing_foot_jacobian);
    let inverse_mass =
        pool.div(&pool.constant(1.0), &total_mass).ok_or_else(|| spec.source.error(&spec.spans.bodies[0], "the robot has no mass"))?;
    let center_of_mass: Vec<Poly> = moment.iter().map(|m| pool.mul(m, &inverse_mass)).collect();
    let center_of_mass_jacobian = pool.jacobian(&center_of_mass, q);
    let center_of_mass_bias = velocity_bias(&mut pool, &center_of_mass_jacobian, q, &dq);
    let angular_momentum = Poly::sum(&angular);
    let torso = torso_center_of_mass(&mut pool, &masses, &limbs, q);
    let hip = spec.hip.map(|p| point(p).to_vec());
    let hzd = match &spec.hzd {
        None => None,
        Some(h) => {
            let (phase_span, output_spans) = spec.spans.hzd.clone().unwrap_or_default();
            let phase = lowering.at(&mut pool, &h.phase, &phase_span)?;
            let mut outputs = Vec::new();
            for (o, span) in h.outputs.iter().zip(&output_spans) {
                outputs.push(lowering.at(&mut pool, o, span)?);
            }
            Some(super::hzd::derive(spec, &mut pool, &symbols, &phase, &outputs, spec.actuators.len())?)
        }
    };

    let mut mechanics = Mechanics {
        pool,
        symbols,
        kinetic_energy,
        potential_energy,
        mass_matrix,
        coriolis_matrix,
        coriolis_times_dq,
        gravity_vector,
        along_ground_gravity,
        input_matrix,
        swing_foot,
        swing_foot_jacobian,
        swing_foot_bias,
        hip,
        center_of_mass,
        center_of_mass_jacobian,
        center_of_mass_bias,
        angular_momentum,
        total_mass,
        gravity,
        extended_mass_matrix,
        extended_swing_foot_jacobian,
        relabel: Vec::new(),
        hzd,
        limbs,
        torso,
    };
    mechanics.relabel = relabel::relabel_matrix(spec, &mut mechanics, &angles)?;
    Ok(mechanics)
}

/// Forward kinematics of the tree: each body's joint sits on its parent's point, and a local
/// point `(x, y)` is at `joint + [x cos a - y sin a, x sin a + y cos a]`.
fn kinematics(spec: &RobotSpec, pool: &mut Pool, lowering: &Lowering<'_>) -> Result<Kinematics, SpecError> {
    let mut points: Vec<Vec<[Poly; 2]>> = Vec::with_capacity(spec.bodies.len());
    let mut masses = Vec::new();
    let mut angles = Vec::with_capacity(spec.bodies.len());
    let mut limbs = Vec::with_capacity(spec.bodies.len());
    let roles = limb_roles(spec);
    for (b, body) in spec.bodies.iter().enumerate() {
        let span = &spec.spans.bodies[b];
        let joint = match body.parent {
            None => [Poly::zero(), Poly::zero()],
            Some(p) => points[p.body][p.point].clone(),
        };
        let angle = lowering.at(pool, &body.angle, span)?;
        let moved = |pool: &Pool, p: &Poly| pool.dependence(p).has(SymbolKind::Coordinate);
        if !moved(pool, &angle) && !moved(pool, &joint[0]) && !moved(pool, &joint[1]) {
            return Err(spec.source.error(span, format!("body `{}` is not moved by any coordinate", body.name)));
        }
        let (c, s) = (pool.cos(&angle), pool.sin(&angle));
        let place = |pool: &mut Pool, at: &[Expr; 2]| -> Result<[Poly; 2], SpecError> {
            let x = lowering.at(pool, &at[0], span)?;
            let y = lowering.at(pool, &at[1], span)?;
            let (xc, ys, xs, yc) = (pool.mul(&x, &c), pool.mul(&y, &s), pool.mul(&x, &s), pool.mul(&y, &c));
            Ok([joint[0].add(&xc).sub(&ys), joint[1].add(&xs).add(&yc)])
        };
        let mut body_points = Vec::with_capacity(body.points.len());
        for p in &body.points {
            body_points.push(place(pool, &p.at)?);
        }
        let mut limb =
            Limb { body: body.name.clone(), role: roles[b], joint: joint.clone(), points: body_points.clone(), masses: Vec::new() };
        for (m, mass) in body.masses.iter().enumerate() {
            let mspan = &spec.spans.masses[b][m];
            let position = place(pool, &mass.at)?;
            limb.masses.push(position.clone());
            let inertia = match &mass.inertia {
                Some(i) => Some(lowering.at(pool, i, mspan)?),
                None => None,
            };
            masses.push(MassPoint { body: b, mass: lowering.at(pool, &mass.mass, mspan)?, position, inertia, angle: angle.clone() });
        }
        points.push(body_points);
        angles.push(angle);
        limbs.push(limb);
    }
    Ok(Kinematics { points, masses, angles, limbs })
}

/// Over the masses: `D = sum m J^T J + I Jw^T Jw` (from Jacobians; equal to `d2K/ddq2`, which a
/// test checks), `K = sum 1/2 m |J dq|^2 + 1/2 I (Jw dq)^2`, `V = sum m g y`, the angular
/// momentum `sum m (p x v) + I w` about the stance foot, and the sums `De` and the centre of
/// mass need.
fn mass_sums(pool: &mut Pool, masses: &[MassPoint], q: &[Symbol], dq: &[Poly], gravity: &Poly) -> MassSums {
    let n = q.len();
    let mut sums = MassSums {
        mass_matrix: vec![vec![Poly::zero(); n]; n],
        kinetic: Vec::new(),
        potential: Vec::new(),
        translation: vec![vec![Poly::zero(); n]; 2],
        total_mass: Poly::zero(),
        moment: [Poly::zero(), Poly::zero()],
        angular: Vec::new(),
    };
    for mp in masses {
        let jacobian = pool.jacobian(&mp.position, q);
        let spin = pool.jacobian(std::slice::from_ref(&mp.angle), q).remove(0);
        for j in 0..n {
            for k in j..n {
                let mut sum = Vec::with_capacity(3);
                for row in &jacobian {
                    let t = pool.mul(&row[j], &row[k]);
                    sum.push(pool.mul(&mp.mass, &t));
                }
                if let Some(i) = &mp.inertia {
                    let t = pool.mul(&spin[j], &spin[k]);
                    sum.push(pool.mul(i, &t));
                }
                sum.push(sums.mass_matrix[j][k].clone());
                sums.mass_matrix[j][k] = Poly::sum(&sum);
            }
        }
        for a in 0..2 {
            for k in 0..n {
                let t = pool.mul(&mp.mass, &jacobian[a][k]);
                sums.translation[a][k] = sums.translation[a][k].add(&t);
            }
            let t = pool.mul(&mp.mass, &mp.position[a]);
            sums.moment[a] = sums.moment[a].add(&t);
        }
        sums.total_mass = sums.total_mass.add(&mp.mass);
        let velocity: Vec<Poly> = jacobian.iter().map(|row| dot(pool, row, dq)).collect();
        let speed_sq = {
            let a = pool.mul(&velocity[0], &velocity[0]);
            let b = pool.mul(&velocity[1], &velocity[1]);
            a.add(&b)
        };
        sums.kinetic.push(pool.mul(&mp.mass, &speed_sq).scale(0.5));
        let cross = {
            let a = pool.mul(&mp.position[0], &velocity[1]);
            let b = pool.mul(&mp.position[1], &velocity[0]);
            a.sub(&b)
        };
        sums.angular.push(pool.mul(&mp.mass, &cross));
        if let Some(i) = &mp.inertia {
            let w = dot(pool, &spin, dq);
            sums.angular.push(pool.mul(i, &w));
            let w2 = pool.mul(&w, &w);
            sums.kinetic.push(pool.mul(i, &w2).scale(0.5));
        }
        let mg = pool.mul(&mp.mass, gravity);
        sums.potential.push(pool.mul(&mg, &mp.position[1]));
    }
    for j in 0..n {
        for k in 0..j {
            sums.mass_matrix[j][k] = sums.mass_matrix[k][j].clone();
        }
    }
    sums
}

/// The centre of mass of the masses on bodies of neither leg, and its Jacobian; `None` when
/// those bodies carry no mass.
fn torso_center_of_mass(pool: &mut Pool, masses: &[MassPoint], limbs: &[Limb], q: &[Symbol]) -> Option<(Vec<Poly>, Matrix)> {
    let upper: Vec<&MassPoint> = masses.iter().filter(|m| limbs[m.body].role == LimbRole::Upper).collect();
    let mass = Poly::sum(upper.iter().map(|m| &m.mass));
    let inverse = pool.div(&pool.constant(1.0), &mass)?;
    let center: Vec<Poly> = (0..2)
        .map(|a| {
            let terms: Vec<Poly> = upper.iter().map(|m| pool.mul(&m.mass, &m.position[a])).collect();
            pool.mul(&Poly::sum(&terms), &inverse)
        })
        .collect();
    let jacobian = pool.jacobian(&center, q);
    Some((center, jacobian))
}

/// A coordinate that moves no mass leaves a zero column in `D`, which is then singular.
fn check_every_coordinate_moves_a_mass(spec: &RobotSpec, mass_matrix: &Matrix) -> Result<(), SpecError> {
    for i in 0..mass_matrix.len() {
        if mass_matrix.iter().all(|row| row[i].is_zero()) {
            return Err(spec.source.error(
                &spec.spans.coordinates,
                format!("coordinate `{}` moves no mass: the mass matrix is singular", spec.coordinates[i]),
            ));
        }
    }
    Ok(())
}

/// `C` from the Christoffel symbols of `D` (paper eq. 19):
/// `C_kj = sum_i 1/2 (dD_kj/dq_i + dD_ki/dq_j - dD_ij/dq_k) dq_i`.
fn christoffel_coriolis(pool: &mut Pool, mass_matrix: &Matrix, q: &[Symbol], dq: &[Poly]) -> Matrix {
    let n = q.len();
    let d_mass: Vec<Matrix> = q
        .iter()
        .map(|&s| {
            let mut m: Matrix = vec![vec![Poly::zero(); n]; n];
            for j in 0..n {
                for k in j..n {
                    m[j][k] = pool.diff(&mass_matrix[j][k], s);
                    m[k][j] = m[j][k].clone();
                }
            }
            m
        })
        .collect();
    let mut coriolis_matrix: Matrix = vec![vec![Poly::zero(); n]; n];
    for k in 0..n {
        for j in 0..n {
            let mut terms = Vec::with_capacity(n);
            for i in 0..n {
                let christoffel = d_mass[i][k][j].add(&d_mass[j][k][i]).sub(&d_mass[k][i][j]).scale(0.5);
                terms.push(pool.mul(&christoffel, &dq[i]));
            }
            coriolis_matrix[k][j] = Poly::sum(&terms);
        }
    }
    coriolis_matrix
}

/// `B = (d theta_act / dq)^T` (paper eq. 21), one column per actuator.
fn input_matrix(spec: &RobotSpec, pool: &mut Pool, lowering: &Lowering<'_>, q: &[Symbol]) -> Result<Matrix, SpecError> {
    let mut input_matrix: Matrix = vec![Vec::with_capacity(spec.actuators.len()); q.len()];
    for (a, actuator) in spec.actuators.iter().enumerate() {
        let angle = lowering.at(pool, &actuator.angle, &spec.spans.actuators[a])?;
        for (k, &s) in q.iter().enumerate() {
            input_matrix[k].push(pool.diff(&angle, s));
        }
    }
    Ok(input_matrix)
}

/// The unpinned model with `q_e = [q; p]`, `p` the stance foot's position (paper eq. 29):
/// every point moves by `p`, so `De = [[D, (sum m J)^T], [sum m J, M I]]` and `E2 = [J_swing, I]`.
fn extended_model(
    pool: &Pool,
    mass_matrix: &Matrix,
    translation: &Matrix,
    total_mass: &Poly,
    swing_foot_jacobian: &Matrix,
) -> (Matrix, Matrix) {
    let n = mass_matrix.len();
    let ne = n + 2;
    let mut extended_mass_matrix: Matrix = vec![vec![Poly::zero(); ne]; ne];
    for j in 0..n {
        for k in 0..n {
            extended_mass_matrix[j][k] = mass_matrix[j][k].clone();
        }
        for a in 0..2 {
            extended_mass_matrix[j][n + a] = translation[a][j].clone();
            extended_mass_matrix[n + a][j] = translation[a][j].clone();
        }
    }
    extended_mass_matrix[n][n] = total_mass.clone();
    extended_mass_matrix[n + 1][n + 1] = total_mass.clone();
    let mut extended_swing_foot_jacobian = swing_foot_jacobian.clone();
    for (a, row) in extended_swing_foot_jacobian.iter_mut().enumerate() {
        row.push(pool.constant(if a == 0 { 1.0 } else { 0.0 }));
        row.push(pool.constant(if a == 1 { 1.0 } else { 0.0 }));
    }
    (extended_mass_matrix, extended_swing_foot_jacobian)
}

/// `d/dt (J) dq = (d (J dq) / dq) dq` per row of a Jacobian `J`: the part of an acceleration
/// `J ddq + bias` that `ddq` does not give.
fn velocity_bias(pool: &mut Pool, jacobian: &Matrix, q: &[Symbol], dq: &[Poly]) -> Vec<Poly> {
    jacobian
        .iter()
        .map(|row| {
            let velocity = dot(pool, row, dq);
            let gradient: Vec<Poly> = q.iter().map(|&s| pool.diff(&velocity, s)).collect();
            dot(pool, &gradient, dq)
        })
        .collect()
}
