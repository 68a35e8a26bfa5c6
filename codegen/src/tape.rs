//! The evaluation tape: a hash-consed DAG of scalar operations in topological order.
//!
//! Lowering ([`lower`]) turns symbolic polynomials into tape nodes, sharing every common
//! subexpression; the emitter prints the nodes an output needs as numbered temporaries.

pub mod lower;

use rustc_hash::FxHashMap;

/// Handle of a tape node; children always have smaller ids than their parents.
#[derive(Copy, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct NodeId(pub(crate) u32);

impl NodeId {
    /// The node's position on the tape.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A value the generated function reads rather than computes.
#[derive(Copy, Clone, PartialEq, Eq, Hash, Debug)]
pub enum Input {
    /// `q[i]`.
    Coordinate(usize),
    /// `dq[i]`.
    Velocity(usize),
    /// A hoisted parameter-only constant, `k[i]`.
    Constant(usize),
    /// A physical parameter (only inside `prepare`).
    Parameter(usize),
    /// Any other input, by position in the function's extra argument.
    Extra(usize),
}

/// One tape entry.
#[derive(Copy, Clone, PartialEq, Eq, Hash, Debug)]
pub enum Node {
    /// A literal, as `f64` bits.
    Literal(u64),
    /// An input.
    Input(Input),
    /// `a + b`.
    Add(NodeId, NodeId),
    /// `a - b`.
    Sub(NodeId, NodeId),
    /// `a * b`.
    Mul(NodeId, NodeId),
    /// `a / b`.
    Div(NodeId, NodeId),
    /// `-a`.
    Neg(NodeId),
    /// `sin(a)`.
    Sin(NodeId),
    /// `cos(a)`.
    Cos(NodeId),
    /// `sqrt(a)`.
    Sqrt(NodeId),
}

impl Node {
    /// The node's operands.
    pub fn children(&self) -> impl Iterator<Item = NodeId> {
        let (a, b) = match *self {
            Node::Literal(_) | Node::Input(_) => (None, None),
            Node::Add(a, b) | Node::Sub(a, b) | Node::Mul(a, b) | Node::Div(a, b) => (Some(a), Some(b)),
            Node::Neg(a) | Node::Sin(a) | Node::Cos(a) | Node::Sqrt(a) => (Some(a), None),
        };
        a.into_iter().chain(b)
    }

    /// Whether the node is a function call rather than arithmetic.
    pub fn is_call(&self) -> bool {
        matches!(self, Node::Sin(_) | Node::Cos(_) | Node::Sqrt(_))
    }

    /// Whether the node costs an operation at run time.
    pub fn is_op(&self) -> bool {
        !matches!(self, Node::Literal(_) | Node::Input(_))
    }
}

/// Operation counts of a set of outputs.
#[derive(Copy, Clone, PartialEq, Eq, Debug, Default)]
pub struct OpCount {
    /// Additions, subtractions, multiplications, divisions and negations.
    pub arithmetic: usize,
    /// Calls of `sin`, `cos` and `sqrt`.
    pub calls: usize,
}

impl OpCount {
    /// All operations.
    pub fn total(self) -> usize {
        self.arithmetic + self.calls
    }
}

/// An append-only, hash-consed list of nodes.
#[derive(Debug, Default, Clone)]
pub struct Tape {
    nodes: Vec<Node>,
    memo: FxHashMap<Node, NodeId>,
}

impl Tape {
    /// An empty tape.
    pub fn new() -> Self {
        Self::default()
    }

    /// The node behind a handle.
    pub fn node(&self, id: NodeId) -> Node {
        self.nodes[id.index()]
    }

    /// All nodes, children first.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// The handle of `node` if it is on the tape.
    pub fn find(&self, node: Node) -> Option<NodeId> {
        self.memo.get(&node).copied()
    }

    fn push(&mut self, node: Node) -> NodeId {
        if let Some(&id) = self.memo.get(&node) {
            return id;
        }
        let id = NodeId(u32::try_from(self.nodes.len()).expect("tape too long"));
        self.nodes.push(node);
        self.memo.insert(node, id);
        id
    }

    fn literal_value(&self, id: NodeId) -> Option<f64> {
        match self.node(id) {
            Node::Literal(bits) => Some(f64::from_bits(bits)),
            _ => None,
        }
    }

    /// A literal.
    pub fn literal(&mut self, x: f64) -> NodeId {
        self.push(Node::Literal((x + 0.0).to_bits()))
    }

    /// An input.
    pub fn input(&mut self, input: Input) -> NodeId {
        self.push(Node::Input(input))
    }

    /// `a + b`, folded and ordered so that `a + b` and `b + a` share a node.
    pub fn add(&mut self, a: NodeId, b: NodeId) -> NodeId {
        match (self.literal_value(a), self.literal_value(b)) {
            (Some(x), Some(y)) => return self.literal(x + y),
            (Some(0.0), _) => return b,
            (_, Some(0.0)) => return a,
            _ => {}
        }
        if let Node::Neg(nb) = self.node(b) {
            return self.sub(a, nb);
        }
        if let Node::Neg(na) = self.node(a) {
            return self.sub(b, na);
        }
        self.push(Node::Add(a.min(b), a.max(b)))
    }

    /// `a - b`, folded.
    pub fn sub(&mut self, a: NodeId, b: NodeId) -> NodeId {
        match (self.literal_value(a), self.literal_value(b)) {
            (Some(x), Some(y)) => return self.literal(x - y),
            (_, Some(0.0)) => return a,
            (Some(0.0), _) => return self.neg(b),
            _ => {}
        }
        if a == b {
            return self.literal(0.0);
        }
        if let Node::Neg(nb) = self.node(b) {
            return self.add(a, nb);
        }
        self.push(Node::Sub(a, b))
    }

    /// `a * b`, folded and ordered.
    pub fn mul(&mut self, a: NodeId, b: NodeId) -> NodeId {
        match (self.literal_value(a), self.literal_value(b)) {
            (Some(x), Some(y)) => return self.literal(x * y),
            (Some(0.0), _) | (_, Some(0.0)) => return self.literal(0.0),
            (Some(1.0), _) => return b,
            (_, Some(1.0)) => return a,
            (Some(-1.0), _) => return self.neg(b),
            (_, Some(-1.0)) => return self.neg(a),
            _ => {}
        }
        self.push(Node::Mul(a.min(b), a.max(b)))
    }

    /// `a / b`, folded.
    pub fn div(&mut self, a: NodeId, b: NodeId) -> NodeId {
        match (self.literal_value(a), self.literal_value(b)) {
            (Some(x), Some(y)) => return self.literal(x / y),
            (_, Some(1.0)) => return a,
            _ => {}
        }
        self.push(Node::Div(a, b))
    }

    /// `-a`, folded.
    pub fn neg(&mut self, a: NodeId) -> NodeId {
        match self.node(a) {
            Node::Literal(bits) => self.literal(-f64::from_bits(bits)),
            Node::Neg(inner) => inner,
            Node::Sub(x, y) => self.sub(y, x),
            _ => self.push(Node::Neg(a)),
        }
    }

    /// `sin(a)`.
    pub fn sin(&mut self, a: NodeId) -> NodeId {
        match self.literal_value(a) {
            Some(x) => self.literal(x.sin()),
            None => self.push(Node::Sin(a)),
        }
    }

    /// `cos(a)`.
    pub fn cos(&mut self, a: NodeId) -> NodeId {
        match self.literal_value(a) {
            Some(x) => self.literal(x.cos()),
            None => self.push(Node::Cos(a)),
        }
    }

    /// `sqrt(a)`.
    pub fn sqrt(&mut self, a: NodeId) -> NodeId {
        match self.literal_value(a) {
            Some(x) => self.literal(x.sqrt()),
            None => self.push(Node::Sqrt(a)),
        }
    }

    /// Marks the nodes that `outputs` depend on.
    pub fn reachable(&self, outputs: &[NodeId]) -> Vec<bool> {
        let mut live = vec![false; self.nodes.len()];
        for o in outputs {
            live[o.index()] = true;
        }
        for i in (0..self.nodes.len()).rev() {
            if live[i] {
                for c in self.nodes[i].children() {
                    live[c.index()] = true;
                }
            }
        }
        live
    }

    /// Operation counts of what `outputs` need.
    pub fn op_count(&self, outputs: &[NodeId]) -> OpCount {
        let live = self.reachable(outputs);
        let mut count = OpCount::default();
        for (node, _) in self.nodes.iter().zip(&live).filter(|(_, l)| **l) {
            if node.is_call() {
                count.calls += 1;
            } else if node.is_op() {
                count.arithmetic += 1;
            }
        }
        count
    }

    /// Evaluates the tape; `input` gives each input's value.
    pub fn eval(&self, outputs: &[NodeId], input: impl Fn(Input) -> f64) -> Vec<f64> {
        let live = self.reachable(outputs);
        let mut values = vec![0.0; self.nodes.len()];
        for (i, node) in self.nodes.iter().enumerate() {
            if !live[i] {
                continue;
            }
            let v = |id: NodeId| values[id.index()];
            values[i] = match *node {
                Node::Literal(bits) => f64::from_bits(bits),
                Node::Input(x) => input(x),
                Node::Add(a, b) => v(a) + v(b),
                Node::Sub(a, b) => v(a) - v(b),
                Node::Mul(a, b) => v(a) * v(b),
                Node::Div(a, b) => v(a) / v(b),
                Node::Neg(a) => -v(a),
                Node::Sin(a) => v(a).sin(),
                Node::Cos(a) => v(a).cos(),
                Node::Sqrt(a) => v(a).sqrt(),
            };
        }
        outputs.iter().map(|o| values[o.index()]).collect()
    }
}
