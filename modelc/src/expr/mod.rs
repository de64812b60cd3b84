//! Hash-consed symbolic expression graph.
//!
//! Expressions live in one arena ([`Graph`]) as [`Node`]s addressed by small typed ids
//! ([`Id`]). Every node's children have smaller ids than the node itself, so the arena is a
//! topological order: emitting the reachable nodes in id order gives straight-line code whose
//! every `let` comes after the lets it uses. Constructors hash-cons (an equal node is never
//! stored twice, so common subexpressions are shared for free) and simplify locally (constant
//! folding, identities such as `x + 0`, `x * 1`, `x * 0`, `-(-x)`, `sin(-x) = -sin(x)`), so
//! the graph never holds a node that a rule would have removed.
//!
//! Nothing here iterates a `HashMap` in a way that reaches the output: ids are assigned in
//! construction order, so the same sequence of constructor calls always builds the same graph.

mod diff;
mod eval;
mod vector;

pub use vector::{transpose, Mat3, Vec3};

use std::collections::HashMap;

/// Index of a node in a [`Graph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Id(u32);

impl Id {
    /// Position in the arena.
    pub fn index(self) -> usize {
        self.0 as usize
    }

    /// The id at position `index` of the arena.
    pub fn from_index(index: usize) -> Self {
        Id(index as u32)
    }
}

/// Index of an input variable of a [`Graph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Var(pub u32);

/// One node of the expression graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A constant, stored by its bit pattern so that nodes can be hashed. Never `-0.0` or NaN.
    Const(u64),
    /// An input variable (a coordinate, a speed, a load component, ...).
    Var(Var),
    /// Sum; operands ordered by id.
    Add(Id, Id),
    /// Product; operands ordered by id.
    Mul(Id, Id),
    /// Negation.
    Neg(Id),
    /// Quotient.
    Div(Id, Id),
    /// Sine.
    Sin(Id),
    /// Cosine.
    Cos(Id),
    /// Square root.
    Sqrt(Id),
    /// `1` if `lo ≤ x ≤ hi`, else `0` (operands `x, lo, hi`; `lo`, `hi` constants). Its
    /// derivative is taken as zero: it switches conditional muscle via points.
    InRange(Id, Id, Id),
}

impl Node {
    /// The operands of this node (at most three).
    pub fn children(self) -> [Option<Id>; 3] {
        match self {
            Node::Const(_) | Node::Var(_) => [None, None, None],
            Node::Neg(x) | Node::Sin(x) | Node::Cos(x) | Node::Sqrt(x) => [Some(x), None, None],
            Node::Add(x, y) | Node::Mul(x, y) | Node::Div(x, y) => [Some(x), Some(y), None],
            Node::InRange(x, lo, hi) => [Some(x), Some(lo), Some(hi)],
        }
    }
}

/// The arena of expressions with its hash-consing table and input variables.
#[derive(Clone, Debug, Default)]
pub struct Graph {
    /// The nodes; children always precede parents.
    nodes: Vec<Node>,
    /// Hash-consing table: node to its id.
    lookup: HashMap<Node, Id>,
    /// Names of the input variables, indexed by [`Var`].
    var_names: Vec<String>,
    /// Memo of derivatives, keyed by (expression, variable).
    derivatives: HashMap<(Id, Var), Id>,
}

impl Graph {
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of nodes in the arena.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The node behind `id`.
    pub fn node(&self, id: Id) -> Node {
        self.nodes[id.index()]
    }

    /// All nodes, in topological (id) order.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// Declares a new input variable and returns its expression.
    pub fn var(&mut self, name: impl Into<String>) -> Id {
        let v = Var(self.var_names.len() as u32);
        self.var_names.push(name.into());
        self.intern(Node::Var(v))
    }

    /// Number of input variables.
    pub fn n_vars(&self) -> usize {
        self.var_names.len()
    }

    /// Name of an input variable.
    pub fn var_name(&self, v: Var) -> &str {
        &self.var_names[v.0 as usize]
    }

    /// The variable of a `Node::Var` expression.
    pub fn as_var(&self, id: Id) -> Option<Var> {
        match self.node(id) {
            Node::Var(v) => Some(v),
            _ => None,
        }
    }

    fn intern(&mut self, node: Node) -> Id {
        if let Some(&id) = self.lookup.get(&node) {
            return id;
        }
        let id = Id(u32::try_from(self.nodes.len()).expect("expression graph exceeds 2^32 nodes"));
        self.nodes.push(node);
        self.lookup.insert(node, id);
        id
    }

    /// The constant `value` (folded to `0.0` for `-0.0`).
    ///
    /// # Panics
    /// On NaN: a constant computed by the compiler is never NaN for a validated model.
    pub fn constant(&mut self, value: f64) -> Id {
        assert!(!value.is_nan(), "NaN constant in the expression graph");
        let value = if value == 0.0 { 0.0 } else { value };
        self.intern(Node::Const(value.to_bits()))
    }

    /// The value of a constant node.
    pub fn as_const(&self, id: Id) -> Option<f64> {
        match self.node(id) {
            Node::Const(bits) => Some(f64::from_bits(bits)),
            _ => None,
        }
    }

    pub fn zero(&mut self) -> Id {
        self.constant(0.0)
    }

    pub fn one(&mut self) -> Id {
        self.constant(1.0)
    }

    /// `true` if `id` is the constant zero.
    pub fn is_zero(&self, id: Id) -> bool {
        self.as_const(id) == Some(0.0)
    }

    /// `a + b`.
    pub fn add(&mut self, a: Id, b: Id) -> Id {
        match (self.as_const(a), self.as_const(b)) {
            (Some(x), Some(y)) => return self.constant(x + y),
            (Some(0.0), None) => return b,
            (None, Some(0.0)) => return a,
            _ => {}
        }
        // x + (-x) = 0.
        if self.node(a) == Node::Neg(b) || self.node(b) == Node::Neg(a) {
            return self.zero();
        }
        // (-x) + (-y) = -(x + y).
        if let (Node::Neg(x), Node::Neg(y)) = (self.node(a), self.node(b)) {
            let s = self.add(x, y);
            return self.neg(s);
        }
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        self.intern(Node::Add(a, b))
    }

    /// `a - b`.
    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        if a == b {
            return self.zero();
        }
        let nb = self.neg(b);
        self.add(a, nb)
    }

    /// `a * b`.
    pub fn mul(&mut self, a: Id, b: Id) -> Id {
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        match (self.as_const(a), self.as_const(b)) {
            (Some(x), Some(y)) => return self.constant(x * y),
            (Some(c), None) | (None, Some(c)) => {
                let other = if self.as_const(a).is_some() { b } else { a };
                return self.scale(c, other);
            }
            _ => {}
        }
        // Pull negations out: (-x) * y = -(x * y).
        match (self.node(a), self.node(b)) {
            (Node::Neg(x), Node::Neg(y)) => self.mul(x, y),
            (Node::Neg(x), _) => {
                let p = self.mul(x, b);
                self.neg(p)
            }
            (_, Node::Neg(y)) => {
                let p = self.mul(a, y);
                self.neg(p)
            }
            _ => self.intern(Node::Mul(a, b)),
        }
    }

    /// `c * x` for a constant `c`, keeping a single constant factor in front.
    fn scale(&mut self, c: f64, x: Id) -> Id {
        if c == 0.0 {
            return self.zero();
        }
        if c == 1.0 {
            return x;
        }
        if c == -1.0 {
            return self.neg(x);
        }
        if c < 0.0 {
            let p = self.scale(-c, x);
            return self.neg(p);
        }
        match self.node(x) {
            Node::Neg(y) => {
                let p = self.scale(c, y);
                self.neg(p)
            }
            Node::Mul(a, b) if self.as_const(a).is_some() || self.as_const(b).is_some() => {
                let (k, y) = match self.as_const(a) {
                    Some(k) => (k, b),
                    None => (self.as_const(b).unwrap_or(1.0), a),
                };
                self.scale(c * k, y)
            }
            _ => {
                let k = self.constant(c);
                let (a, b) = if k <= x { (k, x) } else { (x, k) };
                self.intern(Node::Mul(a, b))
            }
        }
    }

    /// `-a`.
    pub fn neg(&mut self, a: Id) -> Id {
        match self.node(a) {
            Node::Const(bits) => self.constant(-f64::from_bits(bits)),
            Node::Neg(x) => x,
            _ => self.intern(Node::Neg(a)),
        }
    }

    /// `a / b`.
    pub fn div(&mut self, a: Id, b: Id) -> Id {
        if self.is_zero(a) {
            return a;
        }
        match (self.as_const(a), self.as_const(b)) {
            (Some(x), Some(y)) if y != 0.0 => return self.constant(x / y),
            (_, Some(1.0)) => return a,
            (_, Some(-1.0)) => return self.neg(a),
            _ => {}
        }
        if a == b {
            return self.one();
        }
        self.intern(Node::Div(a, b))
    }

    /// `sin(a)`.
    pub fn sin(&mut self, a: Id) -> Id {
        match self.node(a) {
            Node::Const(bits) => self.constant(f64::from_bits(bits).sin()),
            Node::Neg(x) => {
                let s = self.sin(x);
                self.neg(s)
            }
            _ => self.intern(Node::Sin(a)),
        }
    }

    /// `cos(a)`.
    pub fn cos(&mut self, a: Id) -> Id {
        match self.node(a) {
            Node::Const(bits) => self.constant(f64::from_bits(bits).cos()),
            Node::Neg(x) => self.cos(x),
            _ => self.intern(Node::Cos(a)),
        }
    }

    /// `sqrt(a)`.
    pub fn sqrt(&mut self, a: Id) -> Id {
        match self.as_const(a) {
            Some(x) if x >= 0.0 => self.constant(x.sqrt()),
            _ => self.intern(Node::Sqrt(a)),
        }
    }

    /// `1` if `lo ≤ x ≤ hi`, else `0`.
    pub fn in_range(&mut self, x: Id, lo: f64, hi: f64) -> Id {
        if let Some(v) = self.as_const(x) {
            return self.constant(if lo <= v && v <= hi { 1.0 } else { 0.0 });
        }
        let lo = self.constant(lo);
        let hi = self.constant(hi);
        self.intern(Node::InRange(x, lo, hi))
    }

    /// Sum of many terms, left to right.
    pub fn sum(&mut self, terms: impl IntoIterator<Item = Id>) -> Id {
        let mut acc = self.zero();
        for t in terms {
            acc = self.add(acc, t);
        }
        acc
    }

    /// Marks, for every node, whether it is reachable from `roots`.
    pub fn reachable(&self, roots: &[Id]) -> Vec<bool> {
        let mut seen = vec![false; self.nodes.len()];
        let mut stack: Vec<Id> = roots.to_vec();
        while let Some(id) = stack.pop() {
            if std::mem::replace(&mut seen[id.index()], true) {
                continue;
            }
            stack.extend(self.node(id).children().into_iter().flatten());
        }
        seen
    }

    /// Number of arithmetic operations (non-leaf nodes) needed to evaluate `roots`.
    pub fn operation_count(&self, roots: &[Id]) -> usize {
        self.reachable(roots)
            .iter()
            .enumerate()
            .filter(|&(i, &r)| r && !matches!(self.nodes[i], Node::Const(_) | Node::Var(_)))
            .count()
    }
}

#[cfg(test)]
mod tests;
