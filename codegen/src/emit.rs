//! Emission: tape nodes to flat Rust through `quote!`, `syn` and `prettyplease`.

mod model;

pub use model::{FunctionReport, Generated, function_specs, generate};

use crate::symbolic::{Poly, Pool, Symbol};
use crate::tape::lower::{Hoisted, Lowerer};
use crate::tape::{Input, Node, NodeId, OpCount, Tape};
use proc_macro2::{Ident, Literal, Span, TokenStream};

/// An index or dimension as an unsuffixed literal (`3`, not `3usize`).
pub(crate) fn index(i: usize) -> Literal {
    Literal::usize_unsuffixed(i)
}
use quote::{format_ident, quote};
use rustc_hash::FxHashMap;

/// The shape of a generated function's result.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Shape {
    /// `f64`.
    Scalar,
    /// `SVector<f64, n>`.
    Vector(usize),
    /// `SMatrix<f64, rows, cols>`, outputs given row by row.
    Matrix(usize, usize),
    /// A tuple of the shapes, outputs concatenated.
    Tuple(Vec<Shape>),
}

impl Shape {
    /// Number of scalar outputs.
    pub fn len(&self) -> usize {
        match self {
            Shape::Scalar => 1,
            Shape::Vector(n) => *n,
            Shape::Matrix(r, c) => r * c,
            Shape::Tuple(parts) => parts.iter().map(Shape::len).sum(),
        }
    }

    /// Whether the shape holds no outputs.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The Rust type, with scalar `scalar` (`f64`, or the generic `T`).
    fn ty(&self, scalar: &TokenStream) -> TokenStream {
        match self {
            Shape::Scalar => scalar.clone(),
            Shape::Vector(n) => {
                let n = index(*n);
                quote!(SVector<#scalar, #n>)
            }
            Shape::Matrix(r, c) => {
                let (r, c) = (index(*r), index(*c));
                quote!(SMatrix<#scalar, #r, #c>)
            }
            Shape::Tuple(parts) => {
                let parts = parts.iter().map(|p| p.ty(scalar));
                quote!((#(#parts),*))
            }
        }
    }

    /// The value expression from the output expressions, consuming them in order.
    fn value(&self, outputs: &mut std::slice::Iter<'_, TokenStream>) -> TokenStream {
        match self {
            Shape::Scalar => outputs.next().expect("enough outputs").clone(),
            Shape::Vector(n) => {
                let items: Vec<_> = outputs.take(*n).cloned().collect();
                quote!(SVector::from_data(ArrayStorage([[#(#items),*]])))
            }
            Shape::Matrix(r, c) => {
                let rows: Vec<TokenStream> = outputs.take(r * c).cloned().collect();
                let columns = (0..*c).map(|j| {
                    let column = (0..*r).map(|i| &rows[i * c + j]);
                    quote!([#(#column),*])
                });
                quote!(SMatrix::from_data(ArrayStorage([#(#columns),*])))
            }
            Shape::Tuple(parts) => {
                let parts: Vec<_> = parts.iter().map(|p| p.value(outputs)).collect();
                quote!((#(#parts),*))
            }
        }
    }
}

/// An argument of a generated function.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arg {
    /// `k: &Constants`, the hoisted parameter expressions.
    Constants,
    /// `q: &SVector<T, n>`.
    Coordinates,
    /// `dq: &SVector<T, n>`.
    Velocities,
    /// `bezier: &SVector<T, len>`: the virtual constraints' `b'`, `b''` and `1 / span`.
    Bezier(usize),
}

/// One function to generate: its name, documentation, arguments and outputs.
#[derive(Debug, Clone)]
pub struct FunctionSpec {
    /// The Rust name.
    pub name: String,
    /// Documentation lines (the op count is appended).
    pub doc: Vec<String>,
    /// Arguments in order.
    pub args: Vec<Arg>,
    /// The result's shape.
    pub shape: Shape,
    /// The outputs in shape order.
    pub outputs: Vec<Poly>,
}

/// A lowered function: its tape and output nodes.
pub struct LoweredFunction {
    spec: FunctionSpec,
    tape: Tape,
    outputs: Vec<NodeId>,
}

impl LoweredFunction {
    /// Lowers `spec` onto a fresh tape, hoisting parameter-only coefficients into `hoisted`.
    pub fn new(pool: &mut Pool, spec: FunctionSpec, inputs: &FxHashMap<Symbol, Input>, hoisted: &mut Hoisted) -> Self {
        let mut tape = Tape::new();
        let mut lowerer = Lowerer::new(pool, &mut tape, Some(hoisted), inputs);
        let outputs = spec.outputs.iter().map(|p| lowerer.lower(p)).collect();
        Self { spec, tape, outputs }
    }

    /// The function's operation count.
    pub fn ops(&self) -> OpCount {
        self.tape.op_count(&self.outputs)
    }

    /// The function's name.
    pub fn name(&self) -> &str {
        &self.spec.name
    }

    /// Evaluates the lowered tape (used to check lowering against the polynomials).
    pub fn eval(&self, input: impl Fn(Input) -> f64) -> Vec<f64> {
        self.tape.eval(&self.outputs, input)
    }

    /// The function's tokens: generic over the scalar `T: biped_runtime::Real` when it takes
    /// the state, so that the same code runs on `f64` and on dual numbers.
    pub fn emit(&self, n: usize, parameters: &[String]) -> TokenStream {
        let n = index(n);
        let generic = self.spec.args.iter().any(|a| *a != Arg::Constants);
        let body = Body::emit(&self.tape, &self.outputs, parameters, generic);
        let name = format_ident!("{}", self.spec.name);
        let ops = self.ops();
        let mut doc = self.spec.doc.clone();
        doc.push(String::new());
        doc.push(format!("Total ops: {} ({} arithmetic, {} calls).", ops.total(), ops.arithmetic, ops.calls));
        let doc = doc.iter().map(|line| {
            let line = format!(" {line}");
            quote!(#[doc = #line])
        });
        let args = self.spec.args.iter().map(|a| match a {
            Arg::Constants => {
                let id = if body.uses_constants { quote!(k) } else { quote!(_k) };
                quote!(#id: &Constants)
            }
            Arg::Coordinates => {
                let id = if body.uses_q { quote!(q) } else { quote!(_q) };
                quote!(#id: &SVector<T, #n>)
            }
            Arg::Velocities => {
                let id = if body.uses_dq { quote!(dq) } else { quote!(_dq) };
                quote!(#id: &SVector<T, #n>)
            }
            Arg::Bezier(len) => {
                let id = if body.uses_extra { quote!(bezier) } else { quote!(_bezier) };
                let len = index(*len);
                quote!(#id: &SVector<T, #len>)
            }
        });
        let mut prelude = Vec::new();
        if body.uses_constants {
            prelude.push(quote!(let k = &k.0;));
        }
        if body.uses_q {
            prelude.push(quote!(let q = &q.data.0[0];));
        }
        if body.uses_dq {
            prelude.push(quote!(let dq = &dq.data.0[0];));
        }
        if body.uses_extra {
            prelude.push(quote!(let extra = &bezier.data.0[0];));
        }
        let (scalar, bound) = if generic { (quote!(T), quote!(<T: biped_runtime::Real>)) } else { (quote!(f64), quote!()) };
        let ty = self.spec.shape.ty(&scalar);
        let value = self.spec.shape.value(&mut body.outputs.iter());
        let lets = &body.lets;
        quote! {
            #(#doc)*
            pub fn #name #bound(#(#args),*) -> #ty {
                #(#prelude)*
                #(#lets)*
                #value
            }
        }
    }
}

/// The statements and output expressions of one function body.
pub(crate) struct Body {
    pub(crate) lets: Vec<TokenStream>,
    pub(crate) outputs: Vec<TokenStream>,
    uses_constants: bool,
    uses_q: bool,
    uses_dq: bool,
    uses_extra: bool,
    pub(crate) uses_parameters: bool,
}

impl Body {
    /// Numbered single-assignment temporaries for every live operation, in tape order.
    ///
    /// When `generic`, the state inputs are of the scalar `T` and everything else `f64`: an
    /// operation keeps the `T` operand on the left (`T op f64` is what `Real` provides; the
    /// swaps are exact in IEEE arithmetic, `a - b` being `-b + a`), and `f64` outputs are
    /// converted with `T::from`.
    pub(crate) fn emit(tape: &Tape, outputs: &[NodeId], parameters: &[String], generic: bool) -> Self {
        let live = tape.reachable(outputs);
        let mut emitter = Emitter {
            tape,
            live: &live,
            parameters,
            names: vec![None; tape.nodes().len()],
            varying: vec![false; tape.nodes().len()],
            next: 0,
            body: Body {
                lets: Vec::new(),
                outputs: Vec::new(),
                uses_constants: false,
                uses_q: false,
                uses_dq: false,
                uses_extra: false,
                uses_parameters: false,
            },
        };
        for (i, node) in tape.nodes().iter().enumerate() {
            if live[i] {
                emitter.varying[i] = generic && emitter.is_varying(node);
                emitter.node(i, *node);
            }
        }
        let Emitter { names, varying, mut body, .. } = emitter;
        body.outputs = outputs
            .iter()
            .map(|o| {
                let name = names[o.index()].clone().expect("outputs are live");
                if generic && !varying[o.index()] { quote!(T::from(#name)) } else { name }
            })
            .collect();
        body
    }
}

/// Walks a tape once, naming every live node.
struct Emitter<'a> {
    tape: &'a Tape,
    live: &'a [bool],
    parameters: &'a [String],
    /// The expression each emitted node is known by (a temporary, an input, a literal).
    names: Vec<Option<TokenStream>>,
    /// Whether a node depends on the state (is of the scalar `T` in generic code).
    varying: Vec<bool>,
    /// The next temporary's number.
    next: usize,
    body: Body,
}

impl Emitter<'_> {
    /// Whether `node` depends on the state, from its operands' (already known).
    fn is_varying(&self, node: &Node) -> bool {
        let v = |id: NodeId| self.varying[id.index()];
        match *node {
            Node::Literal(_) => false,
            Node::Input(input) => matches!(input, Input::Coordinate(_) | Input::Velocity(_) | Input::Extra(_)),
            Node::Add(a, b) | Node::Sub(a, b) | Node::Mul(a, b) | Node::Div(a, b) => v(a) || v(b),
            Node::Neg(a) | Node::Sin(a) | Node::Cos(a) | Node::Sqrt(a) => v(a),
        }
    }

    fn operand(&self, id: NodeId) -> TokenStream {
        self.names[id.index()].clone().expect("operands come first")
    }

    /// A fresh temporary bound to node `id`.
    fn bind(&mut self, id: usize) -> Ident {
        let t = format_ident!("t{}", self.next);
        self.next += 1;
        self.names[id] = Some(quote!(#t));
        t
    }

    /// Names node `i`: inputs and literals by themselves, operations by a `let`.
    fn node(&mut self, i: usize, node: Node) {
        let expr = match node {
            Node::Literal(bits) => {
                self.names[i] = Some(literal(f64::from_bits(bits)));
                return;
            }
            Node::Input(input) => {
                self.names[i] = Some(self.input(input));
                return;
            }
            Node::Sin(x) | Node::Cos(x) => {
                // Bound together with its partner when that came first.
                if self.names[i].is_none() {
                    self.sincos(x);
                }
                return;
            }
            Node::Add(a, b) | Node::Sub(a, b) | Node::Mul(a, b) | Node::Div(a, b) => self.binary(node, a, b),
            Node::Neg(a) => {
                let a = self.operand(a);
                quote!(-#a)
            }
            Node::Sqrt(a) => {
                let root = if self.varying[a.index()] { quote!(biped_runtime::scalar::sqrt) } else { quote!(f64::sqrt) };
                let a = self.operand(a);
                quote!(#root(#a))
            }
        };
        let t = self.bind(i);
        self.body.lets.push(quote!(let #t = #expr;));
    }

    /// An input by its place in the function's arguments.
    fn input(&mut self, input: Input) -> TokenStream {
        match input {
            Input::Coordinate(j) => {
                let j = index(j);
                self.body.uses_q = true;
                quote!(q[#j])
            }
            Input::Velocity(j) => {
                let j = index(j);
                self.body.uses_dq = true;
                quote!(dq[#j])
            }
            Input::Constant(j) => {
                let j = index(j);
                self.body.uses_constants = true;
                quote!(k[#j])
            }
            Input::Parameter(j) => {
                self.body.uses_parameters = true;
                let field = Ident::new(&self.parameters[j], Span::call_site());
                quote!(p.#field)
            }
            Input::Extra(j) => {
                let j = index(j);
                self.body.uses_extra = true;
                quote!(extra[#j])
            }
        }
    }

    /// `a op b`, written with the `T` operand first when only `b` is of `T` (`f64 op T` has
    /// no impl).
    fn binary(&self, node: Node, a: NodeId, b: NodeId) -> TokenStream {
        let swap = !self.varying[a.index()] && self.varying[b.index()];
        let (a, b) = (self.operand(a), self.operand(b));
        match (node, swap) {
            (Node::Add(..), false) => quote!(#a + #b),
            (Node::Add(..), true) => quote!(#b + #a),
            (Node::Sub(..), false) => quote!(#a - #b),
            (Node::Sub(..), true) => quote!(-#b + #a),
            (Node::Mul(..), false) => quote!(#a * #b),
            (Node::Mul(..), true) => quote!(#b * #a),
            (_, false) => quote!(#a / #b),
            (_, true) => quote!(T::from(#a) / #b),
        }
    }

    /// `sin x` and `cos x` of one argument, bound by one `sincos` call (one argument
    /// reduction) when both are live, else by `sin` or `cos` alone.
    fn sincos(&mut self, x: NodeId) {
        let live = |id: &NodeId| self.live[id.index()];
        let sin = self.tape.find(Node::Sin(x)).filter(live);
        let cos = self.tape.find(Node::Cos(x)).filter(live);
        let arg = self.operand(x);
        let (sincos_fn, sin_fn, cos_fn) = if self.varying[x.index()] {
            (quote!(biped_runtime::scalar::sincos), quote!(biped_runtime::scalar::sin), quote!(biped_runtime::scalar::cos))
        } else {
            (quote!(libm::sincos), quote!(libm::sin), quote!(libm::cos))
        };
        let statement = match (sin, cos) {
            (Some(s), Some(c)) => {
                let (s, c) = (self.bind(s.index()), self.bind(c.index()));
                quote!(let (#s, #c) = #sincos_fn(#arg);)
            }
            (Some(s), None) => {
                let s = self.bind(s.index());
                quote!(let #s = #sin_fn(#arg);)
            }
            (None, Some(c)) => {
                let c = self.bind(c.index());
                quote!(let #c = #cos_fn(#arg);)
            }
            (None, None) => return,
        };
        self.body.lets.push(statement);
    }
}

/// A float literal that round-trips exactly and reads as a float (`0.5`, `2.0`, `-1.5`).
pub(crate) fn literal(x: f64) -> TokenStream {
    if x.abs() == std::f64::consts::PI {
        let pi = quote!(::core::f64::consts::PI);
        return if x < 0.0 { quote!(-#pi) } else { pi };
    }
    let magnitude = Literal::f64_unsuffixed(x.abs());
    if x.is_sign_negative() { quote!(-#magnitude) } else { quote!(#magnitude) }
}
