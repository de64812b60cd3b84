//! Numeric evaluation of expressions, for tests and compile-time checks.

use super::{Graph, Id, Node};

impl Graph {
    /// Values of every node for the given variable values (indexed by variable), in arena order.
    pub fn eval_all(&self, vars: &[f64]) -> Vec<f64> {
        let mut values: Vec<f64> = Vec::with_capacity(self.len());
        for node in self.nodes() {
            let value = match *node {
                Node::Const(bits) => f64::from_bits(bits),
                Node::Var(v) => vars[v.0 as usize],
                Node::Add(a, b) => values[a.index()] + values[b.index()],
                Node::Mul(a, b) => values[a.index()] * values[b.index()],
                Node::Neg(a) => -values[a.index()],
                Node::Div(a, b) => values[a.index()] / values[b.index()],
                Node::Sin(a) => f64::sin(values[a.index()]),
                Node::Cos(a) => f64::cos(values[a.index()]),
                Node::Sqrt(a) => f64::sqrt(values[a.index()]),
                Node::InRange(x, lo, hi) => {
                    let v = values[x.index()];
                    f64::from(values[lo.index()] <= v && v <= values[hi.index()])
                }
            };
            values.push(value);
        }
        values
    }

    /// Value of one expression.
    pub fn eval(&self, id: Id, vars: &[f64]) -> f64 {
        self.eval_all(vars)[id.index()]
    }
}
