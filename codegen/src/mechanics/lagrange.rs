//! Kinematics of every point, then the Lagrange formalism: D, C, G, B, De, E2.

use super::{Limb, Matrix, Mechanics, Symbols, dot, limb_roles, lower, relabel};
use crate::spec::{Expr, RobotSpec, SpecError};
use crate::symbolic::{Poly, Pool, SymbolKind};

/// A point mass (with rotational inertia) in world coordinates.
struct MassPoint {
    mass: Poly,
    position: [Poly; 2],
    inertia: Option<Poly>,
    angle: Poly,
}

pub(super) fn derive(spec: &RobotSpec, mut pool: Pool, symbols: Symbols) -> Result<Mechanics, SpecError> {
    let n = symbols.q.len();
    let source = &spec.source;
    let lower_at = |pool: &mut Pool, e: &Expr, span: &std::ops::Range<usize>| {
        lower(pool, &symbols, e).ok_or_else(|| source.error(span, "division by zero in an expression"))
    };

    // Kinematics: each body's joint sits on its parent's point; a local point (x, y) is at
    // joint + [x cos a - y sin a, x sin a + y cos a].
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
        let angle = lower_at(&mut pool, &body.angle, span)?;
        let moved = |pool: &Pool, p: &Poly| pool.dependence(p).has(SymbolKind::Coordinate);
        if !moved(&pool, &angle) && !moved(&pool, &joint[0]) && !moved(&pool, &joint[1]) {
            return Err(source.error(span, format!("body `{}` is not moved by any coordinate", body.name)));
        }
        let (c, s) = (pool.cos(&angle), pool.sin(&angle));
        let place = |pool: &mut Pool, at: &[Expr; 2]| -> Result<[Poly; 2], SpecError> {
            let x = lower_at(pool, &at[0], span)?;
            let y = lower_at(pool, &at[1], span)?;
            let (xc, ys, xs, yc) = (pool.mul(&x, &c), pool.mul(&y, &s), pool.mul(&x, &s), pool.mul(&y, &c));
            Ok([joint[0].add(&xc).sub(&ys), joint[1].add(&xs).add(&yc)])
        };
        let mut body_points = Vec::with_capacity(body.points.len());
        for p in &body.points {
            body_points.push(place(&mut pool, &p.at)?);
        }
        let mut limb =
            Limb { body: body.name.clone(), role: roles[b], joint: joint.clone(), points: body_points.clone(), masses: Vec::new() };
        for (m, mass) in body.masses.iter().enumerate() {
            let mspan = &spec.spans.masses[b][m];
            let position = place(&mut pool, &mass.at)?;
            limb.masses.push(position.clone());
            let inertia = match &mass.inertia {
                Some(i) => Some(lower_at(&mut pool, i, mspan)?),
                None => None,
            };
            masses.push(MassPoint { mass: lower_at(&mut pool, &mass.mass, mspan)?, position, inertia, angle: angle.clone() });
        }
        points.push(body_points);
        angles.push(angle);
        limbs.push(limb);
    }
    let point = |p: crate::spec::PointRef| points[p.body][p.point].clone();
    if !point(spec.stance_foot).iter().all(Poly::is_zero) {
        return Err(source
            .error(&spec.spans.stance_foot, "the stance foot must be at the root of the tree (the world origin) for every configuration"));
    }

    let q = &symbols.q;
    let dq = &symbols.dq;
    let dq_polys: Vec<Poly> = dq.iter().map(|&s| pool.var(s)).collect();
    let gravity = lower_at(&mut pool, &spec.gravity, &spec.spans.gravity)?;

    // D = sum m J^T J + I Jw^T Jw, built from Jacobians (equal to d2K/ddq2, which a test checks).
    let mut mass_matrix: Matrix = vec![vec![Poly::zero(); n]; n];
    let mut kinetic = Vec::new();
    let mut potential = Vec::new();
    let mut translation: Matrix = vec![vec![Poly::zero(); n]; 2]; // sum m J, for De
    let mut total_mass = Poly::zero();
    let mut moment = [Poly::zero(), Poly::zero()];
    let mut angular = Vec::new();
    for mp in &masses {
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
                sum.push(mass_matrix[j][k].clone());
                mass_matrix[j][k] = Poly::sum(&sum);
            }
        }
        for a in 0..2 {
            for k in 0..n {
                let t = pool.mul(&mp.mass, &jacobian[a][k]);
                translation[a][k] = translation[a][k].add(&t);
            }
            let t = pool.mul(&mp.mass, &mp.position[a]);
            moment[a] = moment[a].add(&t);
        }
        total_mass = total_mass.add(&mp.mass);
        // K = 1/2 m |v|^2 + 1/2 I w^2 with v = J dq, w = Jw dq.
        let velocity: Vec<Poly> = jacobian.iter().map(|row| dot(&mut pool, row, &dq_polys)).collect();
        let speed_sq = {
            let a = pool.mul(&velocity[0], &velocity[0]);
            let b = pool.mul(&velocity[1], &velocity[1]);
            a.add(&b)
        };
        kinetic.push(pool.mul(&mp.mass, &speed_sq).scale(0.5));
        // L = m (p x v) + I w about the stance foot.
        let cross = {
            let a = pool.mul(&mp.position[0], &velocity[1]);
            let b = pool.mul(&mp.position[1], &velocity[0]);
            a.sub(&b)
        };
        angular.push(pool.mul(&mp.mass, &cross));
        if let Some(i) = &mp.inertia {
            let w = dot(&mut pool, &spin, &dq_polys);
            angular.push(pool.mul(i, &w));
            let w2 = pool.mul(&w, &w);
            kinetic.push(pool.mul(i, &w2).scale(0.5));
        }
        let mg = pool.mul(&mp.mass, &gravity);
        potential.push(pool.mul(&mg, &mp.position[1]));
    }
    for j in 0..n {
        for k in 0..j {
            mass_matrix[j][k] = mass_matrix[k][j].clone();
        }
    }
    for (i, column) in (0..n).map(|i| (i, mass_matrix.iter().map(|r| r[i].clone()).collect::<Vec<_>>())) {
        if column.iter().all(Poly::is_zero) {
            return Err(source.error(
                &spec.spans.coordinates,
                format!("coordinate `{}` moves no mass: the mass matrix is singular", spec.coordinates[i]),
            ));
        }
    }
    let kinetic_energy = Poly::sum(&kinetic);
    let potential_energy = Poly::sum(&potential);
    let gravity_vector: Vec<Poly> = q.iter().map(|&s| pool.diff(&potential_energy, s)).collect();
    let along_potential = pool.mul(&gravity, &moment[0]);
    let along_ground_gravity: Vec<Poly> = q.iter().map(|&s| pool.diff(&along_potential, s)).collect();

    // Christoffel symbols: C_kj = sum_i 1/2 (dD_kj/dq_i + dD_ki/dq_j - dD_ij/dq_k) dq_i.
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
                terms.push(pool.mul(&christoffel, &dq_polys[i]));
            }
            coriolis_matrix[k][j] = Poly::sum(&terms);
        }
    }
    let coriolis_times_dq: Vec<Poly> = coriolis_matrix.iter().map(|row| dot(&mut pool, row, &dq_polys)).collect();

    // B = (d theta_act / dq)^T.
    let mut input_matrix: Matrix = vec![Vec::with_capacity(spec.actuators.len()); n];
    for (a, actuator) in spec.actuators.iter().enumerate() {
        let angle = lower_at(&mut pool, &actuator.angle, &spec.spans.actuators[a])?;
        for (k, &s) in q.iter().enumerate() {
            input_matrix[k].push(pool.diff(&angle, s));
        }
    }

    let swing_foot = point(spec.swing_foot).to_vec();
    let swing_foot_jacobian = pool.jacobian(&swing_foot, q);

    // Unpinned model with q_e = [q; p], p the stance-foot position: every point moves by p,
    // so De = [[D, (sum m J)^T], [sum m J, M I]] and E2 = [J_swing, I].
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
    let inverse_mass =
        pool.div(&pool.constant(1.0), &total_mass).ok_or_else(|| source.error(&spec.spans.bodies[0], "the robot has no mass"))?;
    let center_of_mass: Vec<Poly> = moment.iter().map(|m| pool.mul(m, &inverse_mass)).collect();
    let center_of_mass_jacobian = pool.jacobian(&center_of_mass, q);
    let center_of_mass_bias = center_of_mass_jacobian
        .iter()
        .map(|row| {
            let velocity = dot(&mut pool, row, &dq_polys);
            let gradient: Vec<Poly> = q.iter().map(|&s| pool.diff(&velocity, s)).collect();
            dot(&mut pool, &gradient, &dq_polys)
        })
        .collect();
    let angular_momentum = Poly::sum(&angular);

    let hip = spec.hip.map(|p| point(p).to_vec());
    let hzd = match &spec.hzd {
        None => None,
        Some(h) => {
            let (phase_span, output_spans) = spec.spans.hzd.clone().unwrap_or_default();
            let phase = lower_at(&mut pool, &h.phase, &phase_span)?;
            let mut outputs = Vec::new();
            for (o, span) in h.outputs.iter().zip(&output_spans) {
                outputs.push(lower_at(&mut pool, o, span)?);
            }
            let actuators = spec.actuators.len();
            Some(super::hzd::derive(spec, &mut pool, &symbols, &phase, &outputs, actuators)?)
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
    };
    mechanics.relabel = relabel::relabel_matrix(spec, &mut mechanics, &angles)?;
    Ok(mechanics)
}
