//! Sparse polynomials over interned monomials: the canonical value of every expression.

use super::MonoId;
use std::hash::{Hash, Hasher};

/// One term `coef * monomial`.
#[derive(Debug, Clone, Copy)]
pub struct Term {
    /// The monomial, a product of atoms with integer powers.
    pub mono: MonoId,
    /// Its numeric coefficient; never zero in a collected polynomial.
    pub coef: f64,
}

/// A sum of terms with distinct monomials, sorted by monomial id.
///
/// Like terms are collected as a polynomial is built, so two polynomials are equal exactly
/// when their term lists are; this is what makes hash-consing and cancellation work.
#[derive(Debug, Clone, Default)]
pub struct Poly {
    terms: Vec<Term>,
}

/// Sums whose magnitude falls below this fraction of their largest addend are exact
/// cancellations that rounding has blurred (for example `0.24 * x - 0.24 * x` reached by two
/// routes); they are dropped so that cancelled terms do not survive as `1e-17 * cos(q2)`.
const CANCELLATION: f64 = 16.0 * f64::EPSILON;

impl Poly {
    /// The zero polynomial.
    pub fn zero() -> Self {
        Self { terms: Vec::new() }
    }

    /// A single term; `coef == 0` gives zero.
    pub(crate) fn term(mono: MonoId, coef: f64) -> Self {
        if coef == 0.0 { Self::zero() } else { Self { terms: vec![Term { mono, coef }] } }
    }

    /// Sorts by monomial and adds up like terms, dropping the ones that cancel.
    pub(crate) fn collect(mut terms: Vec<Term>) -> Self {
        terms.sort_by_key(|t| t.mono);
        let mut out: Vec<Term> = Vec::with_capacity(terms.len());
        let mut largest = 0.0_f64;
        for t in terms {
            match out.last_mut() {
                Some(last) if last.mono == t.mono => {
                    last.coef += t.coef;
                    largest = largest.max(t.coef.abs());
                }
                _ => {
                    Self::drop_cancelled(&mut out, largest);
                    largest = t.coef.abs();
                    out.push(t);
                }
            }
        }
        Self::drop_cancelled(&mut out, largest);
        Self { terms: out }
    }

    fn drop_cancelled(out: &mut Vec<Term>, largest: f64) {
        if let Some(last) = out.last() {
            if last.coef == 0.0 || last.coef.abs() <= CANCELLATION * largest {
                out.pop();
            }
        }
    }

    /// The terms, sorted by monomial id.
    pub fn terms(&self) -> &[Term] {
        &self.terms
    }

    /// Whether this is the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }

    /// `self + other`.
    pub fn add(&self, other: &Poly) -> Poly {
        let mut terms = Vec::with_capacity(self.terms.len() + other.terms.len());
        terms.extend_from_slice(&self.terms);
        terms.extend_from_slice(&other.terms);
        Self::collect(terms)
    }

    /// `self - other`.
    pub fn sub(&self, other: &Poly) -> Poly {
        self.add(&other.scale(-1.0))
    }

    /// `c * self`.
    pub fn scale(&self, c: f64) -> Poly {
        if c == 0.0 {
            return Self::zero();
        }
        Self { terms: self.terms.iter().map(|t| Term { mono: t.mono, coef: t.coef * c }).collect() }
    }

    /// Adds up many polynomials at once (cheaper than repeated `add`).
    pub fn sum<'a>(items: impl IntoIterator<Item = &'a Poly>) -> Poly {
        let mut terms = Vec::new();
        for p in items {
            terms.extend_from_slice(&p.terms);
        }
        Self::collect(terms)
    }
}

impl PartialEq for Poly {
    fn eq(&self, other: &Self) -> bool {
        self.terms.len() == other.terms.len()
            && self.terms.iter().zip(&other.terms).all(|(a, b)| a.mono == b.mono && a.coef.to_bits() == b.coef.to_bits())
    }
}

impl Eq for Poly {}

impl Hash for Poly {
    fn hash<H: Hasher>(&self, state: &mut H) {
        for t in &self.terms {
            t.mono.hash(state);
            t.coef.to_bits().hash(state);
        }
    }
}
