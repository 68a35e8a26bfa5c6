//! Direct numeric evaluation of symbolic expressions: the reference that generated code is
//! checked against.

use super::{Atom, AtomId, Poly, Pool};

/// Evaluates expressions of one pool at one point, caching each atom's value.
pub struct Evaluator<'a> {
    pool: &'a Pool,
    values: &'a [f64],
    atoms: Vec<Option<f64>>,
}

impl<'a> Evaluator<'a> {
    /// An evaluator at `values`, indexed by [`super::Symbol::index`].
    pub fn new(pool: &'a Pool, values: &'a [f64]) -> Self {
        assert_eq!(values.len(), pool.symbol_count(), "one value per symbol");
        Self { pool, values, atoms: vec![None; pool.atoms.len()] }
    }

    /// The value of `p`.
    pub fn eval(&mut self, p: &Poly) -> f64 {
        p.terms()
            .iter()
            .map(|t| {
                let factors = self.pool.mono(t.mono).factors();
                t.coef * factors.iter().map(|&(a, e)| self.atom(a).powi(e)).product::<f64>()
            })
            .sum()
    }

    fn atom(&mut self, id: AtomId) -> f64 {
        if let Some(v) = self.atoms[id.index()] {
            return v;
        }
        let angle = |a| self.pool.angle(a).terms().map(|(s, c)| c * self.values[s.index()]).sum::<f64>();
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
