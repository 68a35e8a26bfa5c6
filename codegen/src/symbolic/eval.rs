//! Direct numeric evaluation of symbolic expressions: the reference that generated code is
//! checked against. Generic over the scalar, so that dual numbers evaluate derivatives too.

use super::{Atom, AtomId, Poly, Pool};
use nalgebra::RealField;

/// Evaluates expressions of one pool at one point, caching each atom's value.
pub struct Evaluator<'a, T = f64> {
    pool: &'a Pool,
    values: &'a [T],
    atoms: Vec<Option<T>>,
}

impl<'a, T: RealField + Copy> Evaluator<'a, T> {
    /// An evaluator at `values`, indexed by [`super::Symbol::index`].
    pub fn new(pool: &'a Pool, values: &'a [T]) -> Self {
        assert_eq!(values.len(), pool.symbol_count(), "one value per symbol");
        Self { pool, values, atoms: vec![None; pool.atoms.len()] }
    }

    /// The value of `p`.
    pub fn eval(&mut self, p: &Poly) -> T {
        let mut sum = T::zero();
        for t in p.terms() {
            let mut product = nalgebra::convert::<f64, T>(t.coef);
            for &(a, e) in self.pool.mono(t.mono).factors() {
                product *= self.atom(a).powi(e);
            }
            sum += product;
        }
        sum
    }

    fn atom(&mut self, id: AtomId) -> T {
        if let Some(v) = self.atoms[id.index()] {
            return v;
        }
        let angle =
            |a| self.pool.angle(a).terms().fold(T::zero(), |sum, (s, c)| sum + self.values[s.index()] * nalgebra::convert::<f64, T>(c));
        let v = match *self.pool.atom(id) {
            Atom::Symbol(s) => self.values[s.index()],
            Atom::Cos(a) => angle(a).cos(),
            Atom::Sin(a) => angle(a).sin(),
            Atom::Sqrt(e) => self.eval(self.pool.expr(e)).sqrt(),
            Atom::SinOf(e) => self.eval(self.pool.expr(e)).sin(),
            Atom::CosOf(e) => self.eval(self.pool.expr(e)).cos(),
            Atom::Value(e) => self.eval(self.pool.expr(e)),
        };
        self.atoms[id.index()] = Some(v);
        v
    }
}
