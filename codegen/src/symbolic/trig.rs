//! Canonical trigonometry: `sin`/`cos` of linear angles and their products as sums.

use super::{Angle, AngleId, Atom, AtomId, Poly, Pool, Symbol, SymbolKind};

/// Rounding leaves `sin(pi) = 1.2e-16`; values this close to 0 or +-1 are snapped so that
/// an angle offset of `pi` gives exact sign flips.
const SNAP: f64 = 4.0 * f64::EPSILON;

fn snap(x: f64) -> f64 {
    if x.abs() < SNAP {
        0.0
    } else if (x.abs() - 1.0).abs() < SNAP {
        x.signum()
    } else {
        x
    }
}

/// A trigonometric factor as it comes out of a product: `None` is the constant 1.
type TrigTerm = (Option<AtomId>, f64);

impl Pool {
    /// `sin(p)`.
    pub fn sin(&mut self, p: &Poly) -> Poly {
        self.trig(p, false)
    }

    /// `cos(p)`.
    pub fn cos(&mut self, p: &Poly) -> Poly {
        self.trig(p, true)
    }

    /// Splits `p = L + r` with `L` linear in the coordinates and `r` free of them, and
    /// expands `sin/cos(L + r)` by the addition formulas; anything else is opaque.
    fn trig(&mut self, p: &Poly, cosine: bool) -> Poly {
        let mut linear = Vec::new();
        let mut offset = Vec::new();
        for t in p.terms() {
            match self.mono(t.mono).factors() {
                &[(atom, 1)] if matches!(self.atom(atom), Atom::Symbol(s) if self.symbol_kind(*s) == SymbolKind::Coordinate) => {
                    let Atom::Symbol(s) = *self.atom(atom) else { unreachable!() };
                    linear.push((s, t.coef));
                }
                _ if !self.mono_dependence(t.mono).has(SymbolKind::Coordinate) => offset.push(*t),
                _ => return self.opaque_trig(p, cosine),
            }
        }
        let offset = Poly::collect(offset);
        let Some((angle, sign)) = self.intern_angle(linear) else {
            return match self.as_constant(&offset) {
                Some(c) => self.constant(snap(if cosine { c.cos() } else { c.sin() })),
                None => self.opaque_trig(&offset, cosine),
            };
        };
        let sin_l = self.trig_atom_poly(angle, false).scale(sign);
        let cos_l = self.trig_atom_poly(angle, true);
        if offset.is_zero() {
            return if cosine { cos_l } else { sin_l };
        }
        let (sin_r, cos_r) = match self.as_constant(&offset) {
            Some(c) => (self.constant(snap(c.sin())), self.constant(snap(c.cos()))),
            None => (self.opaque_trig(&offset, false), self.opaque_trig(&offset, true)),
        };
        if cosine {
            // cos(L + r) = cos L cos r - sin L sin r
            let a = self.mul(&cos_l, &cos_r);
            let b = self.mul(&sin_l, &sin_r);
            a.sub(&b)
        } else {
            // sin(L + r) = sin L cos r + cos L sin r
            let a = self.mul(&sin_l, &cos_r);
            let b = self.mul(&cos_l, &sin_r);
            a.add(&b)
        }
    }

    fn opaque_trig(&mut self, p: &Poly, cosine: bool) -> Poly {
        let e = self.intern_expr(p.clone());
        let atom = self.intern_atom(if cosine { Atom::CosOf(e) } else { Atom::SinOf(e) });
        self.atom_power(atom, 1)
    }

    pub(super) fn trig_atom_poly(&mut self, angle: AngleId, cosine: bool) -> Poly {
        let atom = self.intern_atom(if cosine { Atom::Cos(angle) } else { Atom::Sin(angle) });
        self.atom_power(atom, 1)
    }

    /// Canonicalizes a linear combination: sorted, merged, first coefficient positive.
    /// Returns the angle and the sign that was factored out, or `None` for zero.
    fn intern_angle(&mut self, mut terms: Vec<(Symbol, f64)>) -> Option<(AngleId, f64)> {
        terms.sort_by_key(|&(s, _)| s);
        let mut merged: Vec<(Symbol, f64)> = Vec::with_capacity(terms.len());
        for (s, c) in terms {
            match merged.last_mut() {
                Some(last) if last.0 == s => last.1 += c,
                _ => merged.push((s, c)),
            }
        }
        merged.retain(|&(_, c)| c != 0.0);
        let sign = merged.first()?.1.signum();
        let terms = merged.into_iter().map(|(s, c)| (s, (c * sign + 0.0).to_bits())).collect();
        Some((AngleId(self.angles.intern(Angle { terms })), sign))
    }

    fn angle_terms(&self, id: AngleId) -> Vec<(Symbol, f64)> {
        self.angle(id).terms().collect()
    }

    /// `sin` or `cos` of `a + sign * b` as a factor with its coefficient.
    fn combined(&mut self, a: AngleId, b: AngleId, sign: f64, cosine: bool) -> TrigTerm {
        let mut terms = self.angle_terms(a);
        terms.extend(self.angle_terms(b).into_iter().map(|(s, c)| (s, sign * c)));
        match self.intern_angle(terms) {
            None => (None, if cosine { 1.0 } else { 0.0 }),
            Some((angle, s)) => {
                let atom = self.intern_atom(if cosine { Atom::Cos(angle) } else { Atom::Sin(angle) });
                (Some(atom), if cosine { 1.0 } else { s })
            }
        }
    }

    /// Product-to-sum for two trigonometric atoms.
    pub(super) fn trig_product(&mut self, x: AtomId, y: AtomId) -> [Option<TrigTerm>; 2] {
        let (cos_x, a) = match *self.atom(x) {
            Atom::Cos(a) => (true, a),
            Atom::Sin(a) => (false, a),
            _ => unreachable!("trig_product on a non-trigonometric atom"),
        };
        let (cos_y, b) = match *self.atom(y) {
            Atom::Cos(b) => (true, b),
            Atom::Sin(b) => (false, b),
            _ => unreachable!("trig_product on a non-trigonometric atom"),
        };
        // cos a cos b = (cos(a-b) + cos(a+b))/2      sin a sin b = (cos(a-b) - cos(a+b))/2
        // sin a cos b = (sin(a+b) + sin(a-b))/2      cos a sin b = (sin(a+b) - sin(a-b))/2
        let (cosine, diff_weight, sum_weight) = match (cos_x, cos_y) {
            (true, true) => (true, 0.5, 0.5),
            (false, false) => (true, 0.5, -0.5),
            (false, true) => (false, 0.5, 0.5),
            (true, false) => (false, -0.5, 0.5),
        };
        let (t_diff, c_diff) = self.combined(a, b, -1.0, cosine);
        let (t_sum, c_sum) = self.combined(a, b, 1.0, cosine);
        let first = (c_diff != 0.0).then_some((t_diff, c_diff * diff_weight));
        let second = (c_sum != 0.0).then_some((t_sum, c_sum * sum_weight));
        [first, second]
    }
}
