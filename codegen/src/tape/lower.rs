//! From polynomials to tape nodes: hoisting parameter-only coefficients, multivariate Horner
//! factoring, and `sin`/`cos` of angle sums by the addition formulas.

use super::{Input, NodeId, Tape};
use crate::symbolic::{Atom, AtomId, ExprId, Poly, Pool, Symbol, Term};
use rustc_hash::FxHashMap;

/// Parameter-only coefficients hoisted out of the state-dependent functions; the generated
/// `prepare` computes them once per parameter set.
#[derive(Debug, Default, Clone)]
pub struct Hoisted {
    polys: Vec<Poly>,
    index: FxHashMap<Poly, usize>,
}

impl Hoisted {
    /// The hoisted expressions, in order of `k[i]`.
    pub fn polys(&self) -> &[Poly] {
        &self.polys
    }

    /// The slot of `p` (or of `-p`, reported by the flag), adding it if new.
    fn slot(&mut self, p: Poly) -> (usize, bool) {
        let negated = p.terms().first().is_some_and(|t| t.coef < 0.0);
        let p = if negated { p.scale(-1.0) } else { p };
        if let Some(&i) = self.index.get(&p) {
            return (i, negated);
        }
        self.polys.push(p.clone());
        self.index.insert(p, self.polys.len() - 1);
        (self.polys.len() - 1, negated)
    }
}

type Factors = Vec<(AtomId, i32)>;

/// A node with a pending sign, so that `a + (-b)` is emitted as `a - b`.
#[derive(Copy, Clone, Debug)]
struct Signed {
    node: NodeId,
    negative: bool,
}

impl Signed {
    fn plus(node: NodeId) -> Self {
        Self { node, negative: false }
    }
}

/// A factor the Horner scheme may pull out: an atom, or a coefficient (literal or hoisted
/// constant) so that `k a + k b` becomes `k (a + b)`.
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
enum Factor {
    Atom(AtomId),
    Coefficient(NodeId),
}

/// One term on its way into the Horner scheme: `(-1)^negative * prod factor^power`.
#[derive(Clone, Debug)]
struct HornerTerm {
    negative: bool,
    factors: Vec<(Factor, i32)>,
}

/// Lowers polynomials of one pool onto one tape.
pub struct Lowerer<'a> {
    pool: &'a mut Pool,
    tape: &'a mut Tape,
    hoisted: Option<&'a mut Hoisted>,
    inputs: &'a FxHashMap<Symbol, Input>,
    atoms: FxHashMap<AtomId, Signed>,
    exprs: FxHashMap<ExprId, NodeId>,
    trig: FxHashMap<(Vec<(Symbol, u64)>, bool), Signed>,
}

impl<'a> Lowerer<'a> {
    /// A lowerer that hoists parameter-only coefficients into `hoisted`; with `None`, every
    /// symbol must be an input (that is how `prepare` itself is lowered).
    pub fn new(pool: &'a mut Pool, tape: &'a mut Tape, hoisted: Option<&'a mut Hoisted>, inputs: &'a FxHashMap<Symbol, Input>) -> Self {
        Self { pool, tape, hoisted, inputs, atoms: FxHashMap::default(), exprs: FxHashMap::default(), trig: FxHashMap::default() }
    }

    /// The node computing `p`.
    pub fn lower(&mut self, p: &Poly) -> NodeId {
        let terms = self.horner_terms(p);
        let s = self.horner(terms);
        self.resolve(s)
    }

    fn resolve(&mut self, s: Signed) -> NodeId {
        if s.negative { self.tape.neg(s.node) } else { s.node }
    }

    /// Groups terms by their state-dependent factors; each group's parameter-only
    /// coefficient becomes a literal or a hoisted constant.
    fn horner_terms(&mut self, p: &Poly) -> Vec<HornerTerm> {
        let mut groups: Vec<(Factors, Vec<Term>)> = Vec::new();
        let mut where_is: FxHashMap<Vec<(AtomId, i32)>, usize> = FxHashMap::default();
        for t in p.terms() {
            let mut state = Vec::new();
            let mut parameter = Vec::new();
            for &(atom, e) in self.pool.mono(t.mono).factors() {
                if self.hoisted.is_some() && self.pool.atom_dependence(atom).is_parameter_only() {
                    parameter.push((atom, e));
                } else {
                    state.push((atom, e));
                }
            }
            let mono = self.pool.intern_factors(parameter);
            let term = Term { mono, coef: t.coef };
            match where_is.get(&state) {
                Some(&g) => groups[g].1.push(term),
                None => {
                    where_is.insert(state.clone(), groups.len());
                    groups.push((state, vec![term]));
                }
            }
        }
        groups
            .into_iter()
            .map(|(atoms, coefficient)| {
                let coefficient = Poly::collect(coefficient);
                let mut factors: Vec<(Factor, i32)> = atoms.into_iter().map(|(a, e)| (Factor::Atom(a), e)).collect();
                let (coef, negative) = match self.pool.as_constant(&coefficient) {
                    Some(c) => ((c.abs() != 1.0).then(|| self.tape.literal(c.abs())), c < 0.0),
                    None => {
                        let hoisted = self.hoisted.as_deref_mut().expect("parameters are hoisted");
                        let (slot, negative) = hoisted.slot(coefficient);
                        (Some(self.tape.input(Input::Constant(slot))), negative)
                    }
                };
                if let Some(c) = coef {
                    factors.push((Factor::Coefficient(c), 1));
                }
                HornerTerm { negative, factors }
            })
            .collect()
    }

    /// Multivariate Horner: factor out the atom shared by most terms, recursively.
    fn horner(&mut self, terms: Vec<HornerTerm>) -> Signed {
        if terms.is_empty() {
            return Signed::plus(self.tape.literal(0.0));
        }
        let mut counts: Vec<(Factor, usize)> = Vec::new();
        for t in &terms {
            for &(atom, e) in &t.factors {
                if e > 0 {
                    match counts.binary_search_by_key(&atom, |c| c.0) {
                        Ok(i) => counts[i].1 += 1,
                        Err(i) => counts.insert(i, (atom, 1)),
                    }
                }
            }
        }
        let best = counts.iter().fold(None, |best: Option<(Factor, usize)>, &(a, c)| match best {
            Some((_, bc)) if bc >= c => best,
            _ => Some((a, c)),
        });
        match best {
            Some((atom, count)) if count >= 2 => {
                let (mut with, without): (Vec<_>, Vec<_>) =
                    terms.into_iter().partition(|t| t.factors.iter().any(|&(a, e)| a == atom && e > 0));
                for t in &mut with {
                    let i = t.factors.iter().position(|&(a, _)| a == atom).expect("partitioned on atom");
                    t.factors[i].1 -= 1;
                    if t.factors[i].1 == 0 {
                        t.factors.remove(i);
                    }
                }
                let inner = self.horner(with);
                let factor = self.factor(atom);
                let product = self.mul(factor, inner);
                if without.is_empty() {
                    product
                } else {
                    let rest = self.horner(without);
                    self.add(product, rest)
                }
            }
            _ => {
                let mut sum: Option<Signed> = None;
                for t in terms {
                    let value = self.term(t);
                    sum = Some(match sum {
                        None => value,
                        Some(s) => self.add(s, value),
                    });
                }
                sum.expect("at least one term")
            }
        }
    }

    fn term(&mut self, t: HornerTerm) -> Signed {
        let mut numerator: Option<Signed> = None;
        let mut denominator: Option<Signed> = None;
        for &(factor, e) in &t.factors {
            let a = self.factor(factor);
            for _ in 0..e.unsigned_abs() {
                let slot = if e > 0 { &mut numerator } else { &mut denominator };
                let current = *slot;
                *slot = Some(match current {
                    None => a,
                    Some(x) => self.mul(x, a),
                });
            }
        }
        let mut value = numerator.unwrap_or_else(|| Signed::plus(self.tape.literal(1.0)));
        if let Some(d) = denominator {
            let node = self.tape.div(value.node, d.node);
            value = Signed { node, negative: value.negative ^ d.negative };
        }
        value.negative ^= t.negative;
        value
    }

    fn factor(&mut self, f: Factor) -> Signed {
        match f {
            Factor::Atom(a) => self.atom(a),
            Factor::Coefficient(node) => Signed::plus(node),
        }
    }

    fn mul(&mut self, a: Signed, b: Signed) -> Signed {
        Signed { node: self.tape.mul(a.node, b.node), negative: a.negative ^ b.negative }
    }

    fn add(&mut self, a: Signed, b: Signed) -> Signed {
        match (a.negative, b.negative) {
            (false, false) => Signed::plus(self.tape.add(a.node, b.node)),
            (true, true) => Signed { node: self.tape.add(a.node, b.node), negative: true },
            (false, true) => Signed::plus(self.tape.sub(a.node, b.node)),
            (true, false) => Signed::plus(self.tape.sub(b.node, a.node)),
        }
    }

    fn atom(&mut self, atom: AtomId) -> Signed {
        if let Some(&s) = self.atoms.get(&atom) {
            return s;
        }
        let s = match self.pool.atom(atom).clone() {
            Atom::Symbol(sym) => {
                let input = *self.inputs.get(&sym).unwrap_or_else(|| panic!("symbol `{}` has no input", self.pool.symbol_name(sym)));
                Signed::plus(self.tape.input(input))
            }
            Atom::Cos(angle) => {
                let terms = self.pool.angle(angle).terms().collect();
                self.trig(terms, true)
            }
            Atom::Sin(angle) => {
                let terms = self.pool.angle(angle).terms().collect();
                self.trig(terms, false)
            }
            Atom::Sqrt(e) => {
                let x = self.expr(e);
                Signed::plus(self.tape.sqrt(x))
            }
            Atom::SinOf(e) => {
                let x = self.expr(e);
                Signed::plus(self.tape.sin(x))
            }
            Atom::CosOf(e) => {
                let x = self.expr(e);
                Signed::plus(self.tape.cos(x))
            }
            Atom::Value(e) => Signed::plus(self.expr(e)),
        };
        self.atoms.insert(atom, s);
        s
    }

    fn expr(&mut self, e: ExprId) -> NodeId {
        if let Some(&n) = self.exprs.get(&e) {
            return n;
        }
        let p = self.pool.expr(e).clone();
        let n = self.lower(&p);
        self.exprs.insert(e, n);
        n
    }

    /// `cos` or `sin` of a linear angle. Integer combinations are built from the sines and
    /// cosines of single coordinates by the addition formulas (three flops instead of a call).
    fn trig(&mut self, terms: Vec<(Symbol, f64)>, cosine: bool) -> Signed {
        let mut terms: Vec<(Symbol, f64)> = terms.into_iter().filter(|t| t.1 != 0.0).collect();
        terms.sort_by_key(|t| t.0);
        let Some(&(_, first)) = terms.first() else {
            return Signed::plus(self.tape.literal(if cosine { 1.0 } else { 0.0 }));
        };
        let sign = first.signum();
        for t in &mut terms {
            t.1 *= sign;
        }
        let flip = !cosine && sign < 0.0;
        let key = (terms.iter().map(|&(s, c)| (s, c.to_bits())).collect::<Vec<_>>(), cosine);
        if let Some(&s) = self.trig.get(&key) {
            return Signed { node: s.node, negative: s.negative ^ flip };
        }
        let value = self.trig_canonical(&terms, cosine);
        self.trig.insert(key, value);
        Signed { node: value.node, negative: value.negative ^ flip }
    }

    fn trig_canonical(&mut self, terms: &[(Symbol, f64)], cosine: bool) -> Signed {
        if let &[(s, c)] = terms {
            if c == 1.0 {
                let x = self.atom_of_symbol(s);
                return Signed::plus(if cosine { self.tape.cos(x) } else { self.tape.sin(x) });
            }
        }
        if terms.iter().any(|t| t.1.fract() != 0.0) {
            let mut angle = self.tape.literal(0.0);
            for &(s, c) in terms {
                let x = self.atom_of_symbol(s);
                let l = self.tape.literal(c);
                let cx = self.tape.mul(l, x);
                angle = self.tape.add(angle, cx);
            }
            return Signed::plus(if cosine { self.tape.cos(angle) } else { self.tape.sin(angle) });
        }
        // Peel one coordinate off: prefer a split whose remainder is already on the tape.
        let rest_of = |j: usize| {
            let mut rest = terms.to_vec();
            rest[j].1 -= rest[j].1.signum();
            rest
        };
        let known = |this: &Self, rest: &[(Symbol, f64)]| {
            let mut canon: Vec<(Symbol, f64)> = rest.iter().copied().filter(|t| t.1 != 0.0).collect();
            let sign = canon.first().map_or(1.0, |t| t.1.signum());
            for t in &mut canon {
                t.1 *= sign;
            }
            let key: Vec<(Symbol, u64)> = canon.iter().map(|&(s, c)| (s, c.to_bits())).collect();
            this.trig.contains_key(&(key.clone(), true)) || this.trig.contains_key(&(key, false))
        };
        let j = (0..terms.len()).rev().find(|&j| known(self, &rest_of(j))).unwrap_or(terms.len() - 1);
        let step = terms[j].1.signum();
        let rest = rest_of(j);
        let (sa, ca) = (self.trig(rest.clone(), false), self.trig(rest, true));
        let base = self.atom_of_symbol(terms[j].0);
        let (sj, cj) = (Signed::plus(self.tape.sin(base)), Signed::plus(self.tape.cos(base)));
        let sj = Signed { node: sj.node, negative: step < 0.0 };
        if cosine {
            // cos(A + s x) = cos A cos x - s sin A sin x
            let a = self.mul(ca, cj);
            let b = self.mul(sa, sj);
            let b = Signed { node: b.node, negative: !b.negative };
            self.add(a, b)
        } else {
            // sin(A + s x) = sin A cos x + s cos A sin x
            let a = self.mul(sa, cj);
            let b = self.mul(ca, sj);
            self.add(a, b)
        }
    }

    fn atom_of_symbol(&mut self, s: Symbol) -> NodeId {
        let input = *self.inputs.get(&s).unwrap_or_else(|| panic!("symbol `{}` has no input", self.pool.symbol_name(s)));
        self.tape.input(input)
    }
}
