//! The symbolic engine: expressions as polynomials over hash-consed atoms.
//!
//! Every expression is kept in one canonical form as it is built: a sum of
//! `coefficient * monomial` terms with like terms collected, where a monomial is a product
//! of interned atoms with integer powers. Atoms are symbols (parameters, coordinates,
//! velocities, inputs), `sin` and `cos` of a linear combination of coordinates, and opaque
//! functions (`sqrt(e)`, `1/e`, `sin(e)` of a non-linear `e`) that refer to other interned
//! expressions, so the whole is a DAG.
//!
//! Planar kinematics are trigonometric polynomials in the joint angles. Products of `sin`
//! and `cos` are turned into sums as they are formed (`cos a cos b = (cos(a-b) + cos(a+b))/2`),
//! so a monomial carries at most one trigonometric factor and the canonical form is unique:
//! `cos q1 cos(q1+q2) + sin q1 sin(q1+q2)` collapses to `cos q2` without any simplifier pass.

mod calculus;
mod eval;
mod intern;
mod poly;
mod trig;

pub use eval::Evaluator;
pub use poly::{Poly, Term};

use intern::Interner;
use rustc_hash::FxHashMap;

/// A named scalar: a parameter, coordinate, velocity or external input.
#[derive(Copy, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct Symbol(pub(crate) u32);

impl Symbol {
    /// The symbol's index in its pool, which is also its slot in evaluation inputs.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// What a symbol stands for; it decides what may be hoisted and what is state.
#[derive(Copy, Clone, PartialEq, Eq, Hash, Debug)]
pub enum SymbolKind {
    /// A physical parameter, constant during a run.
    Parameter,
    /// A generalized coordinate `q_i`.
    Coordinate,
    /// A generalized velocity `dq_i`.
    Velocity,
    /// Any other run-time input (for example Bezier values of the virtual constraints).
    Input,
}

/// The kinds of symbol an expression depends on, as bit flags.
#[derive(Copy, Clone, PartialEq, Eq, Hash, Debug, Default)]
pub struct Dependence(u8);

impl Dependence {
    const fn of(kind: SymbolKind) -> Self {
        Self(match kind {
            SymbolKind::Parameter => 1,
            SymbolKind::Coordinate => 2,
            SymbolKind::Velocity => 4,
            SymbolKind::Input => 8,
        })
    }

    fn union(self, other: Self) -> Self {
        Self(self.0 | other.0)
    }

    /// Depends on symbols of this kind.
    pub fn has(self, kind: SymbolKind) -> bool {
        self.0 & Self::of(kind).0 != 0
    }

    /// Depends on nothing but parameters (or nothing at all): a constant once the
    /// parameters are fixed.
    pub fn is_parameter_only(self) -> bool {
        self.0 & !Self::of(SymbolKind::Parameter).0 == 0
    }
}

/// A linear combination of coordinates, the argument of a canonical `sin` or `cos`,
/// sorted by symbol with a positive first coefficient (`cos(-a) = cos a`, `sin(-a) = -sin a`).
#[derive(Clone, PartialEq, Eq, Hash, Debug)]
pub struct Angle {
    terms: Vec<(Symbol, u64)>,
}

impl Angle {
    /// `(coordinate, coefficient)` pairs.
    pub fn terms(&self) -> impl Iterator<Item = (Symbol, f64)> + '_ {
        self.terms.iter().map(|&(s, c)| (s, f64::from_bits(c)))
    }

    /// The coefficient of `s` (zero when absent).
    pub fn coefficient(&self, s: Symbol) -> f64 {
        self.terms.iter().find(|(t, _)| *t == s).map_or(0.0, |&(_, c)| f64::from_bits(c))
    }
}

macro_rules! id_type {
    ($($(#[$doc:meta])* $name:ident;)*) => {$(
        $(#[$doc])*
        #[derive(Copy, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
        pub struct $name(pub(crate) u32);
        impl $name {
            /// The handle's index in its interner.
            pub fn index(self) -> usize { self.0 as usize }
        }
    )*};
}

id_type! {
    /// Handle of an interned [`Angle`].
    AngleId;
    /// Handle of an interned [`Atom`].
    AtomId;
    /// Handle of an interned [`Monomial`].
    MonoId;
    /// Handle of an interned expression, referenced by opaque atoms.
    ExprId;
}

/// An indivisible factor of a monomial.
#[derive(Clone, PartialEq, Eq, Hash, Debug)]
pub enum Atom {
    /// A symbol.
    Symbol(Symbol),
    /// `cos` of a linear angle.
    Cos(AngleId),
    /// `sin` of a linear angle.
    Sin(AngleId),
    /// `sqrt(e)`.
    Sqrt(ExprId),
    /// `sin(e)` of an expression that is not a linear angle.
    SinOf(ExprId),
    /// `cos(e)` of an expression that is not a linear angle.
    CosOf(ExprId),
    /// `e` itself as one factor; it appears only with negative powers (division by a sum).
    Value(ExprId),
}

impl Atom {
    fn is_trig(&self) -> bool {
        matches!(self, Atom::Cos(_) | Atom::Sin(_))
    }
}

/// A product of atoms with non-zero integer powers, sorted by atom id. Holds at most one
/// trigonometric atom, with power one.
#[derive(Clone, PartialEq, Eq, Hash, Debug, Default)]
pub struct Monomial {
    factors: Vec<(AtomId, i32)>,
}

impl Monomial {
    /// `(atom, power)` pairs.
    pub fn factors(&self) -> &[(AtomId, i32)] {
        &self.factors
    }
}

/// The product of two monomials: one or two terms (product-to-sum gives two).
type Product = ([(MonoId, f64); 2], u8);

/// Owns every symbol, angle, atom, monomial and interned expression of one derivation.
#[derive(Debug)]
pub struct Pool {
    symbols: Vec<(String, SymbolKind)>,
    angles: Interner<Angle>,
    atoms: Interner<Atom>,
    atom_dependence: Vec<Dependence>,
    monos: Interner<Monomial>,
    mono_dependence: Vec<Dependence>,
    exprs: Interner<Poly>,
    products: FxHashMap<(MonoId, MonoId), Product>,
    mono_derivatives: FxHashMap<(MonoId, Symbol), Poly>,
}

impl Default for Pool {
    fn default() -> Self {
        Self::new()
    }
}

impl Pool {
    /// An empty pool.
    pub fn new() -> Self {
        let mut pool = Self {
            symbols: Vec::new(),
            angles: Interner::new(),
            atoms: Interner::new(),
            atom_dependence: Vec::new(),
            monos: Interner::new(),
            mono_dependence: Vec::new(),
            exprs: Interner::new(),
            products: FxHashMap::default(),
            mono_derivatives: FxHashMap::default(),
        };
        let one = pool.intern_mono(Monomial::default());
        debug_assert_eq!(one, Self::ONE);
        pool
    }

    /// The empty monomial, `1`.
    pub const ONE: MonoId = MonoId(0);

    /// Declares a new symbol.
    pub fn symbol(&mut self, name: impl Into<String>, kind: SymbolKind) -> Symbol {
        let s = Symbol(u32::try_from(self.symbols.len()).expect("too many symbols"));
        self.symbols.push((name.into(), kind));
        s
    }

    /// The number of declared symbols: the length of an evaluation input.
    pub fn symbol_count(&self) -> usize {
        self.symbols.len()
    }

    /// A symbol's name.
    pub fn symbol_name(&self, s: Symbol) -> &str {
        &self.symbols[s.index()].0
    }

    /// A symbol's kind.
    pub fn symbol_kind(&self, s: Symbol) -> SymbolKind {
        self.symbols[s.index()].1
    }

    /// An interned angle.
    pub fn angle(&self, id: AngleId) -> &Angle {
        self.angles.get(id.0)
    }

    /// An interned atom.
    pub fn atom(&self, id: AtomId) -> &Atom {
        self.atoms.get(id.0)
    }

    /// What an atom depends on.
    pub fn atom_dependence(&self, id: AtomId) -> Dependence {
        self.atom_dependence[id.index()]
    }

    /// An interned monomial.
    pub fn mono(&self, id: MonoId) -> &Monomial {
        self.monos.get(id.0)
    }

    /// What a monomial depends on.
    pub fn mono_dependence(&self, id: MonoId) -> Dependence {
        self.mono_dependence[id.index()]
    }

    /// An interned expression.
    pub fn expr(&self, id: ExprId) -> &Poly {
        self.exprs.get(id.0)
    }

    /// What a polynomial depends on.
    pub fn dependence(&self, p: &Poly) -> Dependence {
        p.terms().iter().fold(Dependence::default(), |d, t| d.union(self.mono_dependence(t.mono)))
    }

    /// Number of distinct monomials created so far (a measure of expression swell).
    pub fn mono_count(&self) -> usize {
        self.monos.len()
    }

    /// The constant `c`.
    pub fn constant(&self, c: f64) -> Poly {
        Poly::term(Self::ONE, c)
    }

    /// The symbol `s` as an expression.
    pub fn var(&mut self, s: Symbol) -> Poly {
        let atom = self.intern_atom(Atom::Symbol(s));
        self.atom_power(atom, 1)
    }

    /// The value of `p` if it is a number.
    pub fn as_constant(&self, p: &Poly) -> Option<f64> {
        match p.terms() {
            [] => Some(0.0),
            [t] if t.mono == Self::ONE => Some(t.coef),
            _ => None,
        }
    }

    /// `a * b`, with products of `sin` and `cos` turned into sums.
    pub fn mul(&mut self, a: &Poly, b: &Poly) -> Poly {
        let mut terms = Vec::with_capacity(a.terms().len() * b.terms().len());
        for ta in a.terms() {
            for tb in b.terms() {
                let (product, len) = self.mono_product(ta.mono, tb.mono);
                for &(mono, c) in &product[..len as usize] {
                    terms.push(Term { mono, coef: ta.coef * tb.coef * c });
                }
            }
        }
        Poly::collect(terms)
    }

    /// `a / b`; `None` when `b` is identically zero.
    pub fn div(&mut self, a: &Poly, b: &Poly) -> Option<Poly> {
        if b.is_zero() {
            return None;
        }
        if let Some(c) = self.as_constant(b) {
            return Some(a.scale(1.0 / c));
        }
        let inverse = match b.terms() {
            [t] if !self.mono(t.mono).factors.iter().any(|&(f, _)| self.atom(f).is_trig()) => {
                let factors = self.mono(t.mono).factors.iter().map(|&(f, e)| (f, -e)).collect();
                let mono = self.intern_mono(Monomial { factors });
                Poly::term(mono, 1.0 / t.coef)
            }
            _ => {
                let e = self.intern_expr(b.clone());
                let atom = self.intern_atom(Atom::Value(e));
                self.atom_power(atom, -1)
            }
        };
        Some(self.mul(a, &inverse))
    }

    /// `sqrt(p)`: folded for a non-negative number, opaque otherwise.
    pub fn sqrt(&mut self, p: &Poly) -> Poly {
        match self.as_constant(p) {
            Some(c) => self.constant(c.sqrt()),
            None => {
                let e = self.intern_expr(p.clone());
                let atom = self.intern_atom(Atom::Sqrt(e));
                self.atom_power(atom, 1)
            }
        }
    }

    fn atom_power(&mut self, atom: AtomId, power: i32) -> Poly {
        let mono = self.intern_mono(Monomial { factors: vec![(atom, power)] });
        Poly::term(mono, 1.0)
    }

    pub(crate) fn intern_expr(&mut self, p: Poly) -> ExprId {
        ExprId(self.exprs.intern(p))
    }

    fn intern_atom(&mut self, atom: Atom) -> AtomId {
        let id = AtomId(self.atoms.intern(atom));
        if id.index() == self.atom_dependence.len() {
            let dependence = match self.atom(id).clone() {
                Atom::Symbol(s) => Dependence::of(self.symbol_kind(s)),
                Atom::Cos(_) | Atom::Sin(_) => Dependence::of(SymbolKind::Coordinate),
                Atom::Sqrt(e) | Atom::SinOf(e) | Atom::CosOf(e) | Atom::Value(e) => {
                    let p = self.expr(e).clone();
                    self.dependence(&p)
                }
            };
            self.atom_dependence.push(dependence);
        }
        id
    }

    /// Interns a sorted list of non-trigonometric factors (or at most one trigonometric one).
    pub(crate) fn intern_factors(&mut self, factors: Vec<(AtomId, i32)>) -> MonoId {
        self.intern_mono(Monomial { factors })
    }

    fn intern_mono(&mut self, mono: Monomial) -> MonoId {
        let id = MonoId(self.monos.intern(mono));
        if id.index() == self.mono_dependence.len() {
            let dependence = self.mono(id).factors.iter().fold(Dependence::default(), |d, &(a, _)| d.union(self.atom_dependence(a)));
            self.mono_dependence.push(dependence);
        }
        id
    }

    /// The product of two monomials, memoized: one term, or two when both carry a
    /// trigonometric factor.
    fn mono_product(&mut self, a: MonoId, b: MonoId) -> Product {
        if a == Self::ONE {
            return ([(b, 1.0), (b, 0.0)], 1);
        }
        if b == Self::ONE {
            return ([(a, 1.0), (a, 0.0)], 1);
        }
        let key = if a <= b { (a, b) } else { (b, a) };
        if let Some(&p) = self.products.get(&key) {
            return p;
        }
        let (trig_a, rest_a) = self.split_trig(a);
        let (trig_b, rest_b) = self.split_trig(b);
        let rest = merge_factors(&rest_a, &rest_b);
        let product = match (trig_a, trig_b) {
            (None, None) => ([(self.intern_mono(Monomial { factors: rest }), 1.0); 2], 1),
            (Some(t), None) | (None, Some(t)) => {
                let factors = merge_factors(&rest, &[(t, 1)]);
                ([(self.intern_mono(Monomial { factors }), 1.0); 2], 1)
            }
            (Some(ta), Some(tb)) => {
                let pair = self.trig_product(ta, tb);
                let mut out = [(Self::ONE, 0.0); 2];
                let mut len = 0u8;
                for (trig, c) in pair.into_iter().flatten() {
                    let factors = match trig {
                        Some(t) => merge_factors(&rest, &[(t, 1)]),
                        None => rest.clone(),
                    };
                    out[len as usize] = (self.intern_mono(Monomial { factors }), c);
                    len += 1;
                }
                if len == 0 {
                    // sin a * sin b terms cannot both vanish, but keep the invariant total.
                    out[0] = (Self::ONE, 0.0);
                    len = 1;
                }
                (out, len)
            }
        };
        self.products.insert(key, product);
        product
    }

    fn split_trig(&self, m: MonoId) -> (Option<AtomId>, Vec<(AtomId, i32)>) {
        let mut trig = None;
        let mut rest = Vec::with_capacity(self.mono(m).factors.len());
        for &(atom, e) in &self.mono(m).factors {
            if self.atom(atom).is_trig() {
                debug_assert_eq!(e, 1);
                trig = Some(atom);
            } else {
                rest.push((atom, e));
            }
        }
        (trig, rest)
    }
}

/// Merges two sorted factor lists, adding powers and dropping the ones that reach zero.
fn merge_factors(a: &[(AtomId, i32)], b: &[(AtomId, i32)]) -> Vec<(AtomId, i32)> {
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        let next = match (a.get(i), b.get(j)) {
            (Some(&x), Some(&y)) if x.0 == y.0 => {
                i += 1;
                j += 1;
                (x.0, x.1 + y.1)
            }
            (Some(&x), Some(&y)) if x.0 < y.0 => {
                i += 1;
                x
            }
            (Some(_), Some(&y)) | (None, Some(&y)) => {
                j += 1;
                y
            }
            (Some(&x), None) => {
                i += 1;
                x
            }
            (None, None) => unreachable!(),
        };
        if next.1 != 0 {
            out.push(next);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{Evaluator, Pool, SymbolKind};

    /// A pool with coordinates `x`, `y` and a parameter `a`.
    fn pool() -> (Pool, [super::Symbol; 3]) {
        let mut pool = Pool::new();
        let x = pool.symbol("x", SymbolKind::Coordinate);
        let y = pool.symbol("y", SymbolKind::Coordinate);
        let a = pool.symbol("a", SymbolKind::Parameter);
        (pool, [x, y, a])
    }

    #[test]
    fn equal_expressions_built_differently_are_equal_and_intern_to_one_id() {
        let (mut pool, [x, y, a]) = pool();
        let (x, y, a) = (pool.var(x), pool.var(y), pool.var(a));
        // a (x + y) and y a + a x.
        let sum = x.add(&y);
        let left = pool.mul(&a, &sum);
        let ya = pool.mul(&y, &a);
        let ax = pool.mul(&a, &x);
        let right = ya.add(&ax);
        assert_eq!(left, right);
        assert_eq!(pool.intern_expr(left.clone()), pool.intern_expr(right));
        // sin(x + y) built from either order of the sum is one atom.
        let yx = y.add(&x);
        let (s1, s2) = (pool.sin(&sum), pool.sin(&yx));
        assert_eq!(s1, s2);
        // Cancellation happens as expressions are built.
        assert!(left.sub(&ya).sub(&ax).is_zero());
    }

    #[test]
    fn sin_squared_plus_cos_squared_collapses_to_one() {
        let (mut pool, [x, y, _]) = pool();
        let angle = pool.var(x).add(&pool.var(y).scale(2.0));
        let (s, c) = (pool.sin(&angle), pool.cos(&angle));
        let one = pool.mul(&s, &s).add(&pool.mul(&c, &c));
        assert_eq!(pool.as_constant(&one), Some(1.0), "sin^2 + cos^2 of x + 2y");
        // And the product-to-sum form: 2 sin cos = sin(2 angle).
        let double = pool.mul(&s, &c).scale(2.0);
        let twice = angle.scale(2.0);
        assert_eq!(double, pool.sin(&twice));
    }

    #[test]
    fn derivatives_follow_the_product_chain_and_quotient_rules() {
        let (mut pool, [xs, ys, as_]) = pool();
        let (x, y, a) = (pool.var(xs), pool.var(ys), pool.var(as_));
        // d/dx [a x^2 sin(y) + cos(x y)] = 2 a x sin(y) - y sin(x y).
        let x2 = pool.mul(&x, &x);
        let sin_y = pool.sin(&y);
        let term = pool.mul(&a, &x2);
        let first = pool.mul(&term, &sin_y);
        let xy = pool.mul(&x, &y);
        let f = first.add(&pool.cos(&xy));
        let df = pool.diff(&f, xs);
        let ax = pool.mul(&a, &x);
        let expected_first = pool.mul(&ax, &sin_y).scale(2.0);
        let sin_xy = pool.sin(&xy);
        let expected = expected_first.sub(&pool.mul(&y, &sin_xy));
        assert_eq!(df, expected);
        // The derivative of a parameter-only expression with respect to a coordinate is zero,
        // and d/dx (1 / x) = -1 / x^2 (checked by evaluation).
        assert!(pool.diff(&a, xs).is_zero());
        let one = pool.constant(1.0);
        let inverse = pool.div(&one, &x).expect("x is not zero");
        let d_inverse = pool.diff(&inverse, xs);
        let values = [0.7_f64, -1.3, 2.0];
        let mut ev: Evaluator<'_, f64> = Evaluator::new(&pool, &values);
        assert!((ev.eval(&d_inverse) + 1.0 / (0.7_f64 * 0.7)).abs() < 1e-14);
        assert!((ev.eval(&df) - (2.0 * 2.0 * 0.7 * (-1.3_f64).sin() + 1.3 * (0.7 * -1.3_f64).sin())).abs() < 1e-13);
    }

    #[test]
    fn division_by_an_identically_zero_expression_is_refused() {
        let (mut pool, [x, _, _]) = pool();
        let x = pool.var(x);
        let zero = x.sub(&x);
        assert!(pool.div(&x, &zero).is_none());
    }
}
