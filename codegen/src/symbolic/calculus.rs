//! Differentiation: the product rule over monomials, memoized per (monomial, symbol).

use super::{Atom, AtomId, MonoId, Monomial, Poly, Pool, Symbol, Term};

impl Pool {
    /// `dp/ds`.
    pub fn diff(&mut self, p: &Poly, s: Symbol) -> Poly {
        let mut terms = Vec::new();
        for t in p.terms() {
            let d = self.mono_diff(t.mono, s);
            terms.extend(d.terms().iter().map(|dt| Term { mono: dt.mono, coef: dt.coef * t.coef }));
        }
        Poly::collect(terms)
    }

    /// The Jacobian `d exprs[i] / d wrt[j]`.
    pub fn jacobian(&mut self, exprs: &[Poly], wrt: &[Symbol]) -> Vec<Vec<Poly>> {
        exprs.iter().map(|e| wrt.iter().map(|&s| self.diff(e, s)).collect()).collect()
    }

    fn mono_diff(&mut self, m: MonoId, s: Symbol) -> Poly {
        if m == Self::ONE {
            return Poly::zero();
        }
        if let Some(d) = self.mono_derivatives.get(&(m, s)) {
            return d.clone();
        }
        let factors = self.mono(m).factors().to_vec();
        let mut parts = Vec::new();
        for (i, &(atom, power)) in factors.iter().enumerate() {
            let d_atom = self.atom_diff(atom, s);
            if d_atom.is_zero() {
                continue;
            }
            let mut rest = factors.clone();
            if power == 1 {
                rest.remove(i);
            } else {
                rest[i].1 -= 1;
            }
            let rest = self.intern_mono(Monomial { factors: rest });
            let part = self.mul(&Poly::term(rest, f64::from(power)), &d_atom);
            parts.push(part);
        }
        let d = Poly::sum(&parts);
        self.mono_derivatives.insert((m, s), d.clone());
        d
    }

    fn atom_diff(&mut self, atom: AtomId, s: Symbol) -> Poly {
        match *self.atom(atom) {
            Atom::Symbol(t) => self.constant(if t == s { 1.0 } else { 0.0 }),
            Atom::Cos(a) => {
                let c = self.angle(a).coefficient(s);
                if c == 0.0 { Poly::zero() } else { self.trig_atom_poly(a, false).scale(-c) }
            }
            Atom::Sin(a) => {
                let c = self.angle(a).coefficient(s);
                if c == 0.0 { Poly::zero() } else { self.trig_atom_poly(a, true).scale(c) }
            }
            Atom::Sqrt(e) => {
                // d sqrt(e) = de / (2 sqrt(e))
                let inner = self.expr(e).clone();
                let de = self.diff(&inner, s);
                if de.is_zero() {
                    return de;
                }
                let inv = self.atom_power(atom, -1);
                self.mul(&de, &inv).scale(0.5)
            }
            Atom::SinOf(e) => {
                let inner = self.expr(e).clone();
                let de = self.diff(&inner, s);
                let cos = self.intern_atom(Atom::CosOf(e));
                let cos = self.atom_power(cos, 1);
                self.mul(&de, &cos)
            }
            Atom::CosOf(e) => {
                let inner = self.expr(e).clone();
                let de = self.diff(&inner, s);
                let sin = self.intern_atom(Atom::SinOf(e));
                let sin = self.atom_power(sin, 1);
                self.mul(&de, &sin).scale(-1.0)
            }
            Atom::Value(e) => {
                let inner = self.expr(e).clone();
                self.diff(&inner, s)
            }
        }
    }
}
