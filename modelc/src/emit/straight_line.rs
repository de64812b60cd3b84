//! Lowering a set of expressions to straight-line Rust: one `let` per operation, in arena order.

use crate::expr::{Graph, Id, Node, Var};
use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};

/// How the generated code reads each input variable.
pub trait Bindings {
    /// The expression reading variable `v` (for example `q[3]`).
    fn read(&self, v: Var) -> TokenStream;
    /// A readable local name for `v` (for example `q_knee_angle_r`).
    fn local_name(&self, v: Var) -> String;
}

/// The `let` statements computing `roots`, and the expression of each root.
pub struct StraightLine {
    pub statements: Vec<TokenStream>,
    pub roots: Vec<TokenStream>,
    /// For each root, the number of statements before its value is available.
    pub ready: Vec<usize>,
    /// Number of arithmetic `let`s.
    pub operations: usize,
}

impl StraightLine {
    /// The statements with each of `writes` (`(statement count, tokens)`, e.g. from
    /// [`StraightLine::ready`]) placed as soon as that many statements have run, in the given
    /// order for equal counts. Writing outputs as soon as they are computed keeps them from
    /// living in registers (or spilled to the stack) until the end of a long function.
    pub fn interleaved(&self, mut writes: Vec<(usize, TokenStream)>) -> TokenStream {
        writes.sort_by_key(|w| w.0);
        let mut out = Vec::with_capacity(self.statements.len() + writes.len());
        let mut pending = writes.into_iter().peekable();
        for (i, statement) in self.statements.iter().enumerate() {
            while let Some(w) = pending.next_if(|w| w.0 <= i) {
                out.push(w.1);
            }
            out.push(statement.clone());
        }
        out.extend(pending.map(|w| w.1));
        quote!(#(#out)*)
    }
}

/// An operation with its operands after emission-level rewriting (`a + (-b)` is `a - b`).
#[derive(Clone, Copy)]
enum Op {
    Add(Id, Id),
    Sub(Id, Id),
    Mul(Id, Id),
    Div(Id, Id),
    Neg(Id),
    Sin(Id),
    Cos(Id),
    Sqrt(Id),
    InRange(Id, Id, Id),
}

fn op(graph: &Graph, id: Id) -> Option<Op> {
    Some(match graph.node(id) {
        Node::Const(_) | Node::Var(_) => return None,
        Node::Add(a, b) => match (graph.node(a), graph.node(b)) {
            (_, Node::Neg(x)) => Op::Sub(a, x),
            (Node::Neg(x), _) => Op::Sub(b, x),
            _ => Op::Add(a, b),
        },
        Node::Mul(a, b) => Op::Mul(a, b),
        Node::Div(a, b) => Op::Div(a, b),
        Node::Neg(a) => Op::Neg(a),
        Node::Sin(a) => Op::Sin(a),
        Node::Cos(a) => Op::Cos(a),
        Node::Sqrt(a) => Op::Sqrt(a),
        Node::InRange(x, lo, hi) => Op::InRange(x, lo, hi),
    })
}

fn operands(o: Op) -> [Option<Id>; 3] {
    match o {
        Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b) => [Some(a), Some(b), None],
        Op::Neg(a) | Op::Sin(a) | Op::Cos(a) | Op::Sqrt(a) => [Some(a), None, None],
        Op::InRange(x, lo, hi) => [Some(x), Some(lo), Some(hi)],
    }
}

/// A float literal that round-trips exactly, in parentheses when negative.
pub fn float(value: f64) -> TokenStream {
    let lit = Literal::f64_unsuffixed(value.abs());
    if value < 0.0 {
        quote!((-#lit))
    } else {
        quote!(#lit)
    }
}

/// Emits the computation of `roots`.
pub fn straight_line(graph: &Graph, roots: &[Id], bindings: &dyn Bindings) -> StraightLine {
    let n = graph.len();
    // Liveness through the rewritten operands, from the roots down (parents have larger ids).
    let mut live = vec![false; n];
    for r in roots {
        live[r.index()] = true;
    }
    for i in (0..n).rev() {
        if !live[i] {
            continue;
        }
        if let Some(o) = op(graph, Id::from_index(i)) {
            for c in operands(o).into_iter().flatten() {
                live[c.index()] = true;
            }
        }
    }
    let mut names: Vec<Option<TokenStream>> = vec![None; n];
    let mut ready = vec![0usize; n];
    let mut statements = Vec::new();
    let mut operations = 0;
    let mut counter = 0usize;
    for i in 0..n {
        if !live[i] {
            continue;
        }
        let id = Id::from_index(i);
        match graph.node(id) {
            Node::Const(bits) => {
                names[i] = Some(float(f64::from_bits(bits)));
                continue;
            }
            Node::Var(v) => {
                let local = ident(&bindings.local_name(v));
                let read = bindings.read(v);
                statements.push(quote!(let #local = #read;));
                names[i] = Some(quote!(#local));
                ready[i] = statements.len();
                continue;
            }
            _ => {}
        }
        let Some(o) = op(graph, id) else { continue };
        let get = |x: Id| names[x.index()].clone().unwrap_or_default();
        let (name, value) = match o {
            Op::Add(a, b) => (None, {
                let (a, b) = (get(a), get(b));
                quote!(#a + #b)
            }),
            Op::Sub(a, b) => (None, {
                let (a, b) = (get(a), get(b));
                quote!(#a - #b)
            }),
            Op::Mul(a, b) => (None, {
                let (a, b) = (get(a), get(b));
                quote!(#a * #b)
            }),
            Op::Div(a, b) => (None, {
                let (a, b) = (get(a), get(b));
                quote!(#a / #b)
            }),
            Op::Neg(a) => (None, {
                let a = get(a);
                quote!(-#a)
            }),
            Op::Sin(a) => (
                graph
                    .as_var(a)
                    .map(|v| format!("sin_{}", bindings.local_name(v))),
                {
                    let a = get(a);
                    quote!(#a.sin())
                },
            ),
            Op::Sqrt(a) => (None, {
                let a = get(a);
                quote!(#a.sqrt())
            }),
            Op::InRange(x, lo, hi) => (None, {
                let (x, lo, hi) = (get(x), get(lo), get(hi));
                quote!(if #lo <= #x && #x <= #hi { 1.0 } else { 0.0 })
            }),
            Op::Cos(a) => (
                graph
                    .as_var(a)
                    .map(|v| format!("cos_{}", bindings.local_name(v))),
                {
                    let a = get(a);
                    quote!(#a.cos())
                },
            ),
        };
        let name = match name {
            Some(n) => ident(&n),
            None => {
                counter += 1;
                format_ident!("t{}", counter)
            }
        };
        statements.push(quote!(let #name = #value;));
        names[i] = Some(quote!(#name));
        ready[i] = statements.len();
        operations += 1;
    }
    let ready = roots.iter().map(|r| ready[r.index()]).collect();
    let roots = roots
        .iter()
        .map(|r| names[r.index()].clone().unwrap_or_default())
        .collect();
    StraightLine {
        statements,
        roots,
        ready,
        operations,
    }
}

/// An identifier, raw if it is a keyword.
pub fn ident(name: &str) -> Ident {
    syn::parse_str::<Ident>(name).unwrap_or_else(|_| Ident::new_raw(name, Span::call_site()))
}
