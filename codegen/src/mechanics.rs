//! Lagrangian mechanics of a planar tree: kinematics, D, C, G, B and the impact model.
//!
//! Everything is derived symbolically in one [`Pool`]; parameters stay symbols.

pub mod hzd;
mod lagrange;
mod relabel;

use crate::spec::{BinaryOp, Expr, Function, PointRef, RobotSpec, SpecError};
use crate::symbolic::{Poly, Pool, Symbol, SymbolKind};

/// A matrix of expressions, as rows.
pub type Matrix = Vec<Vec<Poly>>;

/// The symbols of one derivation.
#[derive(Debug, Clone)]
pub struct Symbols {
    /// One per model parameter, in file order.
    pub parameters: Vec<Symbol>,
    /// Generalized coordinates `q`.
    pub q: Vec<Symbol>,
    /// Generalized velocities `dq`.
    pub dq: Vec<Symbol>,
}

/// The derived model: every quantity the emitter and the evaluator need.
#[derive(Debug)]
pub struct Mechanics {
    /// The pool all expressions live in.
    pub pool: Pool,
    /// Parameter, coordinate and velocity symbols.
    pub symbols: Symbols,
    /// Kinetic energy `K(q, dq)`.
    pub kinetic_energy: Poly,
    /// Potential energy `V(q)`.
    pub potential_energy: Poly,
    /// `D(q) = d2K/ddq2`.
    pub mass_matrix: Matrix,
    /// `C(q, dq)` from the Christoffel symbols of `D` (paper eq. 19).
    pub coriolis_matrix: Matrix,
    /// `C(q, dq) dq`.
    pub coriolis_times_dq: Vec<Poly>,
    /// `G(q) = dV/dq`.
    pub gravity_vector: Vec<Poly>,
    /// `g d(sum m x)/dq = g M (d x_com / dq)^T`: on a slope `gamma` (positive downhill) gravity
    /// is `cos(gamma) G - sin(gamma)` times this, in the ground frame.
    pub along_ground_gravity: Vec<Poly>,
    /// `B(q)`, one column per actuator (paper eq. 21).
    pub input_matrix: Matrix,
    /// Swing-foot position `[x, y]`.
    pub swing_foot: Vec<Poly>,
    /// `d p_swing / dq`, 2 x n.
    pub swing_foot_jacobian: Matrix,
    /// `d/dt (d p_swing / dq) dq`: the swing foot's acceleration is `J_swing ddq + bias`.
    pub swing_foot_bias: Vec<Poly>,
    /// Position of the point named `[contact] hip` (the stance-leg hip), if any.
    pub hip: Option<Vec<Poly>>,
    /// Centre of mass `[x, y]`.
    pub center_of_mass: Vec<Poly>,
    /// `d com / dq`, 2 x n.
    pub center_of_mass_jacobian: Matrix,
    /// `d/dt (d com / dq) dq`, the part of the centre-of-mass acceleration that `ddq` does not
    /// give: `a_com = J_com ddq + bias`.
    pub center_of_mass_bias: Vec<Poly>,
    /// Angular momentum about the stance foot, `sum m (p x v) + sum I w`.
    pub angular_momentum: Poly,
    /// Total mass.
    pub total_mass: Poly,
    /// Magnitude of gravity.
    pub gravity: Poly,
    /// `De`, the mass matrix of the unpinned model `q_e = [q; p_stance]`, (n+2) x (n+2).
    pub extended_mass_matrix: Matrix,
    /// `E2 = d p_swing / d q_e`, 2 x (n+2) (paper eq. 29).
    pub extended_swing_foot_jacobian: Matrix,
    /// `R`, the relabeling `q+ = R q` at impact.
    pub relabel: Vec<Vec<f64>>,
    /// Phase variable, outputs and their Lie-derivative pieces, when the model has `[hzd]`.
    pub hzd: Option<hzd::HzdMechanics>,
    /// Every body's joint, points and masses in world coordinates, for drawing the robot.
    pub limbs: Vec<Limb>,
    /// The centre of mass of the upper body (the masses on neither leg) and its Jacobian
    /// `2 x n`, when it has mass: where a push "at the torso" acts.
    pub torso: Option<(Vec<Poly>, Matrix)>,
}

/// Which part of the walker a body belongs to, so a drawing can tell the legs apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimbRole {
    /// On the chain from the stance foot to the hip.
    Stance,
    /// On the chain from the hip to the swing foot.
    Swing,
    /// Anything else (the torso).
    Upper,
}

/// One rigid body, placed in the world: what a stick figure draws.
#[derive(Debug, Clone)]
pub struct Limb {
    /// The body's name in the model file.
    pub body: String,
    /// Its part of the walker.
    pub role: LimbRole,
    /// Where its joint sits.
    pub joint: [Poly; 2],
    /// Its named points.
    pub points: Vec<[Poly; 2]>,
    /// Its masses' positions.
    pub masses: Vec<[Poly; 2]>,
}

impl Mechanics {
    /// Number of generalized coordinates.
    pub fn dof(&self) -> usize {
        self.symbols.q.len()
    }

    /// The point that decides a fall: `[contact] hip`, or the centre of mass for a model that
    /// names none.
    pub fn hip_or_center_of_mass(&self) -> &[Poly] {
        self.hip.as_deref().unwrap_or(&self.center_of_mass)
    }

    /// `B`'s rows as numbers when every entry is one (it depends on neither `q` nor a
    /// parameter).
    pub fn constant_input_matrix(&self) -> Option<Vec<Vec<f64>>> {
        self.input_matrix.iter().map(|row| row.iter().map(|p| self.pool.as_constant(p)).collect()).collect()
    }

    /// Number of actuators.
    pub fn actuators(&self) -> usize {
        self.input_matrix.first().map_or(0, Vec::len)
    }

    /// The evaluation input for given parameter values and state (of any scalar: `f64`, or
    /// dual numbers for derivatives).
    pub fn point<T: nalgebra::RealField + Copy>(&self, parameters: &[f64], q: &[T], dq: &[T]) -> Vec<T> {
        let mut values = vec![T::zero(); self.pool.symbol_count()];
        for (s, v) in self.symbols.parameters.iter().zip(parameters) {
            values[s.index()] = nalgebra::convert(*v);
        }
        for (symbols, data) in [(&self.symbols.q, q), (&self.symbols.dq, dq)] {
            for (s, v) in symbols.iter().zip(data) {
                values[s.index()] = *v;
            }
        }
        values
    }
}

/// Derives the model of `spec`.
pub fn derive(spec: &RobotSpec) -> Result<Mechanics, SpecError> {
    let mut pool = Pool::new();
    let symbols = Symbols::new(&mut pool, spec);
    lagrange::derive(spec, pool, symbols)
}

impl Symbols {
    /// The parameters, coordinates and velocities of `spec`, interned in `pool` in that order.
    fn new(pool: &mut Pool, spec: &RobotSpec) -> Self {
        let parameters = spec.parameters.iter().map(|p| pool.symbol(&p.name, SymbolKind::Parameter)).collect();
        let q = spec.coordinates.iter().map(|c| pool.symbol(c, SymbolKind::Coordinate)).collect();
        let dq = spec.coordinates.iter().map(|c| pool.symbol(format!("d{c}"), SymbolKind::Velocity)).collect();
        Self { parameters, q, dq }
    }
}

/// `row . q + offset` of `p` when it is linear in `q` with numeric coefficients and a numeric
/// offset (a phase, an output). `+0.0` for a zero offset, never `-0.0`.
pub(crate) fn numeric_linear_form(pool: &Pool, p: &Poly, q: &[Symbol]) -> Option<(Vec<f64>, f64)> {
    let row = relabel::linear_coefficients(pool, p, q)?;
    let offset: Option<f64> = p
        .terms()
        .iter()
        .filter(|t| !pool.mono_dependence(t.mono).has(SymbolKind::Coordinate))
        .map(|t| (t.mono == Pool::ONE).then_some(t.coef))
        .sum();
    Some((row, offset? + 0.0))
}

/// `row . q + offset` when the expression `e` (in the parameters and coordinates of `spec`) is
/// linear in the coordinates with numeric coefficients, decided exactly on its canonical form;
/// `offset` is its coordinate-free part at `parameters`. `None` when it is not linear.
pub fn linear_in_coordinates(spec: &RobotSpec, e: &Expr, parameters: &[f64]) -> Option<(Vec<f64>, f64)> {
    let mut pool = Pool::new();
    let symbols = Symbols::new(&mut pool, spec);
    let p = lower(&mut pool, &symbols, e)?;
    let row = relabel::linear_coefficients(&pool, &p, &symbols.q)?;
    let mut point = vec![0.0; pool.symbol_count()];
    for (s, v) in symbols.parameters.iter().zip(parameters) {
        point[s.index()] = *v;
    }
    // At q = 0 only the coordinate-free part is left.
    let offset = crate::symbolic::Evaluator::new(&pool, &point).eval(&p);
    Some((row, offset))
}

/// The role of every body: ancestors of the hip are the stance leg, the other ancestors of
/// the swing foot the swing leg.
pub(crate) fn limb_roles(spec: &RobotSpec) -> Vec<LimbRole> {
    let ancestors = |point: PointRef| {
        let mut chain = vec![point.body];
        let mut parent = spec.bodies[point.body].parent;
        while let Some(p) = parent {
            chain.push(p.body);
            parent = spec.bodies[p.body].parent;
        }
        chain
    };
    let stance = spec.hip.map(ancestors).unwrap_or_default();
    let swing = ancestors(spec.swing_foot);
    (0..spec.bodies.len())
        .map(|b| {
            if stance.contains(&b) {
                LimbRole::Stance
            } else if swing.contains(&b) {
                LimbRole::Swing
            } else {
                LimbRole::Upper
            }
        })
        .collect()
}

/// `sum a_i b_i`.
pub(crate) fn dot(pool: &mut Pool, a: &[Poly], b: &[Poly]) -> Poly {
    let terms: Vec<Poly> = a.iter().zip(b).map(|(x, y)| pool.mul(x, y)).collect();
    Poly::sum(&terms)
}

/// Lowers a model-file expression into the pool; `None` on a division by zero.
pub(crate) fn lower(pool: &mut Pool, symbols: &Symbols, e: &Expr) -> Option<Poly> {
    Some(match e {
        Expr::Number(x) => pool.constant(*x),
        Expr::Parameter(i) => pool.var(symbols.parameters[*i]),
        Expr::Coordinate(i) => pool.var(symbols.q[*i]),
        Expr::Neg(a) => lower(pool, symbols, a)?.scale(-1.0),
        Expr::Binary(op, a, b) => {
            let (a, b) = (lower(pool, symbols, a)?, lower(pool, symbols, b)?);
            match op {
                BinaryOp::Add => a.add(&b),
                BinaryOp::Sub => a.sub(&b),
                BinaryOp::Mul => pool.mul(&a, &b),
                BinaryOp::Div => pool.div(&a, &b)?,
            }
        }
        Expr::Call(f, a) => {
            let a = lower(pool, symbols, a)?;
            match f {
                Function::Sin => pool.sin(&a),
                Function::Cos => pool.cos(&a),
                Function::Sqrt => pool.sqrt(&a),
            }
        }
    })
}
