//! Symbolic differentiation.

use super::{Graph, Id, Node, Var};

impl Graph {
    /// The derivative of `expr` with respect to the variable `var`, simplified and memoised.
    ///
    /// Works without recursion (an explicit stack), so deep expressions cannot overflow.
    pub fn derivative(&mut self, expr: Id, var: Var) -> Id {
        let mut stack = vec![(expr, false)];
        while let Some((id, children_done)) = stack.pop() {
            if self.derivatives.contains_key(&(id, var)) {
                continue;
            }
            let node = self.node(id);
            let children = node.children();
            if !children_done {
                let pending: Vec<Id> = children
                    .into_iter()
                    .flatten()
                    .filter(|c| !self.derivatives.contains_key(&(*c, var)))
                    .collect();
                if !pending.is_empty() {
                    stack.push((id, true));
                    stack.extend(pending.into_iter().map(|c| (c, false)));
                    continue;
                }
            }
            let d = self.derivative_of_node(node, var);
            self.derivatives.insert((id, var), d);
        }
        self.derivatives[&(expr, var)]
    }

    /// Derivative of one node, given that its children's derivatives are memoised.
    fn derivative_of_node(&mut self, node: Node, var: Var) -> Id {
        let d = |g: &Graph, x: Id| g.derivatives[&(x, var)];
        match node {
            Node::Const(_) => self.zero(),
            Node::Var(v) => {
                if v == var {
                    self.one()
                } else {
                    self.zero()
                }
            }
            Node::Add(x, y) => {
                let (dx, dy) = (d(self, x), d(self, y));
                self.add(dx, dy)
            }
            Node::Mul(x, y) => {
                let (dx, dy) = (d(self, x), d(self, y));
                let a = self.mul(dx, y);
                let b = self.mul(x, dy);
                self.add(a, b)
            }
            Node::Neg(x) => {
                let dx = d(self, x);
                self.neg(dx)
            }
            Node::Div(x, y) => {
                // (x / y)' = x' / y - x y' / y².
                let (dx, dy) = (d(self, x), d(self, y));
                let a = self.div(dx, y);
                let xy = self.mul(x, dy);
                let yy = self.mul(y, y);
                let b = self.div(xy, yy);
                self.sub(a, b)
            }
            Node::Sin(x) => {
                let dx = d(self, x);
                let c = self.cos(x);
                self.mul(c, dx)
            }
            Node::Sqrt(x) => {
                // (√x)' = x' / (2 √x).
                let dx = d(self, x);
                let root = self.sqrt(x);
                let two = self.constant(2.0);
                let den = self.mul(two, root);
                self.div(dx, den)
            }
            Node::InRange(..) => self.zero(),
            Node::Cos(x) => {
                let dx = d(self, x);
                let s = self.sin(x);
                let p = self.mul(s, dx);
                self.neg(p)
            }
        }
    }
}
