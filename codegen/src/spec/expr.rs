//! Arithmetic expressions in model files, parsed with `syn` as Rust expressions.

use super::SourceMap;
use super::error::SpecError;
use std::ops::Range;

/// A validated arithmetic expression over parameters and coordinates.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    /// A literal (or `pi`).
    Number(f64),
    /// A parameter, by index in [`super::RobotSpec::parameters`].
    Parameter(usize),
    /// A coordinate, by index in [`super::RobotSpec::coordinates`].
    Coordinate(usize),
    /// `-e`.
    Neg(Box<Expr>),
    /// `a op b`.
    Binary(BinaryOp, Box<Expr>, Box<Expr>),
    /// `f(e)`.
    Call(Function, Box<Expr>),
}

/// The four arithmetic operators.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BinaryOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
}

/// The functions an expression may call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Function {
    /// `sin`
    Sin,
    /// `cos`
    Cos,
    /// `sqrt`
    Sqrt,
}

impl Expr {
    /// Whether any coordinate occurs in the expression.
    pub fn mentions_coordinates(&self) -> bool {
        match self {
            Expr::Number(_) | Expr::Parameter(_) => false,
            Expr::Coordinate(_) => true,
            Expr::Neg(e) | Expr::Call(_, e) => e.mentions_coordinates(),
            Expr::Binary(_, a, b) => a.mentions_coordinates() || b.mentions_coordinates(),
        }
    }

    /// The value with the given parameter and coordinate values.
    pub fn eval(&self, parameters: &[f64], coordinates: &[f64]) -> f64 {
        match self {
            Expr::Number(x) => *x,
            Expr::Parameter(i) => parameters[*i],
            Expr::Coordinate(i) => coordinates[*i],
            Expr::Neg(e) => -e.eval(parameters, coordinates),
            Expr::Binary(op, a, b) => {
                let (a, b) = (a.eval(parameters, coordinates), b.eval(parameters, coordinates));
                match op {
                    BinaryOp::Add => a + b,
                    BinaryOp::Sub => a - b,
                    BinaryOp::Mul => a * b,
                    BinaryOp::Div => a / b,
                }
            }
            Expr::Call(f, e) => {
                let x = e.eval(parameters, coordinates);
                match f {
                    Function::Sin => x.sin(),
                    Function::Cos => x.cos(),
                    Function::Sqrt => x.sqrt(),
                }
            }
        }
    }
}

/// Names an expression may refer to.
pub(crate) struct Scope<'a> {
    pub(crate) parameters: &'a [String],
    pub(crate) coordinates: &'a [String],
}

/// Parses `text`, whose TOML string value starts at `span` in the file.
pub(crate) fn parse_expr(text: &str, span: &Range<usize>, scope: &Scope<'_>, source: &SourceMap) -> Result<Expr, SpecError> {
    let locate = |column: usize| {
        // The value's span covers the opening quote; columns count characters.
        let byte = text.char_indices().nth(column).map_or(text.len(), |(i, _)| i);
        span.start + 1 + byte
    };
    if text.trim().is_empty() {
        return Err(source.error(span, "empty expression"));
    }
    let parsed: syn::Expr = syn::parse_str(text).map_err(|e| {
        let at = e.span().start();
        let offset = if at.line == 1 { locate(at.column) } else { span.start };
        source.error_at(offset, format!("cannot parse expression `{text}`: {e}"))
    })?;
    let fail = |node: &dyn syn::spanned::Spanned, message: String| {
        let at = node.span().start();
        let offset = if at.line == 1 { locate(at.column) } else { span.start };
        source.error_at(offset, message)
    };
    convert(&parsed, scope, &fail)
}

type Fail<'a> = dyn Fn(&dyn syn::spanned::Spanned, String) -> SpecError + 'a;

fn convert(e: &syn::Expr, scope: &Scope<'_>, fail: &Fail<'_>) -> Result<Expr, SpecError> {
    match e {
        syn::Expr::Lit(lit) => match &lit.lit {
            syn::Lit::Int(i) => {
                i.base10_parse::<u64>().map(|v| Expr::Number(v as f64)).map_err(|err| fail(i, format!("bad number: {err}")))
            }
            syn::Lit::Float(f) => f.base10_parse::<f64>().map(Expr::Number).map_err(|err| fail(f, format!("bad number: {err}"))),
            other => Err(fail(other, "only numbers are allowed as literals".into())),
        },
        syn::Expr::Path(path) => {
            let Some(ident) = path.path.get_ident() else {
                return Err(fail(path, "expected a name".into()));
            };
            let name = ident.to_string();
            if name == "pi" || name == "PI" {
                return Ok(Expr::Number(std::f64::consts::PI));
            }
            if let Some(i) = scope.parameters.iter().position(|p| *p == name) {
                return Ok(Expr::Parameter(i));
            }
            if let Some(i) = scope.coordinates.iter().position(|c| *c == name) {
                return Ok(Expr::Coordinate(i));
            }
            Err(fail(
                ident,
                format!(
                    "unknown name `{name}` (parameters: {}; coordinates: {}){}",
                    list(scope.parameters),
                    list(scope.coordinates),
                    super::did_you_mean(&name, scope.parameters.iter().chain(scope.coordinates).map(|s| s.as_ref()))
                ),
            ))
        }
        syn::Expr::Paren(p) => convert(&p.expr, scope, fail),
        syn::Expr::Group(g) => convert(&g.expr, scope, fail),
        syn::Expr::Unary(u) => match u.op {
            syn::UnOp::Neg(_) => Ok(Expr::Neg(Box::new(convert(&u.expr, scope, fail)?))),
            _ => Err(fail(u, "only unary minus is allowed".into())),
        },
        syn::Expr::Binary(b) => {
            let op = match b.op {
                syn::BinOp::Add(_) => BinaryOp::Add,
                syn::BinOp::Sub(_) => BinaryOp::Sub,
                syn::BinOp::Mul(_) => BinaryOp::Mul,
                syn::BinOp::Div(_) => BinaryOp::Div,
                _ => return Err(fail(&b.op, "only + - * / are allowed".into())),
            };
            let left = convert(&b.left, scope, fail)?;
            let right = convert(&b.right, scope, fail)?;
            Ok(Expr::Binary(op, Box::new(left), Box::new(right)))
        }
        syn::Expr::Call(call) => {
            let function = match &*call.func {
                syn::Expr::Path(p) => p.path.get_ident().map(ToString::to_string),
                _ => None,
            };
            let function = match function.as_deref() {
                Some("sin") => Function::Sin,
                Some("cos") => Function::Cos,
                Some("sqrt") => Function::Sqrt,
                _ => return Err(fail(&call.func, "unknown function (allowed: sin, cos, sqrt)".into())),
            };
            if call.args.len() != 1 {
                return Err(fail(call, "functions take exactly one argument".into()));
            }
            let arg = convert(&call.args[0], scope, fail)?;
            Ok(Expr::Call(function, Box::new(arg)))
        }
        other => Err(fail(other, "unsupported expression: use numbers, names, + - * /, sin, cos, sqrt".into())),
    }
}

fn list(names: &[String]) -> String {
    if names.is_empty() { "none".into() } else { names.join(", ") }
}
