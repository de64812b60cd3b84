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

/// An operation with its operands after emission-level rewriting: `a + (-b)` is `a - b`, and
/// a sum with a product among its terms is one fused multiply-add (`f64::mul_add`, rounded
/// once), read from the product's operands. The rewriting depends on the node alone, not on
/// which function emits it, so every stage that computes a node computes the same bits.
#[derive(Clone, Copy)]
enum Op {
    Add(Id, Id),
    Sub(Id, Id),
    /// `a·b + c`.
    MulAdd(Id, Id, Id),
    /// `a·b − c`.
    MulSub(Id, Id, Id),
    /// `c − a·b`.
    NegMulAdd(Id, Id, Id),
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
        Node::Add(a, b) => {
            let product = |x: Id| match graph.node(x) {
                Node::Mul(p, q) => Some((p, q)),
                _ => None,
            };
            // `x − z`: `c − p·q` if the subtrahend is a product, else `p·q − z` if the
            // minuend is one.
            let difference = |x: Id, z: Id| match (product(z), product(x)) {
                (Some((p, q)), _) => Op::NegMulAdd(p, q, x),
                (None, Some((p, q))) => Op::MulSub(p, q, z),
                (None, None) => Op::Sub(x, z),
            };
            match (graph.node(a), graph.node(b)) {
                (_, Node::Neg(x)) => difference(a, x),
                (Node::Neg(x), _) => difference(b, x),
                // The later product first (operands are ordered by id).
                _ => match (product(b), product(a)) {
                    (Some((p, q)), _) => Op::MulAdd(p, q, a),
                    (None, Some((p, q))) => Op::MulAdd(p, q, b),
                    (None, None) => Op::Add(a, b),
                },
            }
        }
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
        Op::MulAdd(a, b, c) | Op::MulSub(a, b, c) | Op::NegMulAdd(a, b, c) => {
            [Some(a), Some(b), Some(c)]
        }
        Op::InRange(x, lo, hi) => [Some(x), Some(lo), Some(hi)],
    }
}

/// A float literal that round-trips exactly, in parentheses when negative.
pub fn float(value: f64) -> TokenStream {
    let lit = signed_literal(value);
    if value < 0.0 {
        quote!((#lit))
    } else {
        lit
    }
}

/// The constant `sign·x` as a method argument (`-0.5`, no parentheses), or `None` if `x` is
/// not a constant.
fn argument(graph: &Graph, x: Id, sign: f64) -> Option<TokenStream> {
    let Node::Const(bits) = graph.node(x) else {
        return None;
    };
    Some(signed_literal(sign * f64::from_bits(bits)))
}

/// `value` as a literal that round-trips exactly, with its sign and without parentheses.
fn signed_literal(value: f64) -> TokenStream {
    let lit = Literal::f64_unsuffixed(value.abs());
    if value < 0.0 {
        quote!(-#lit)
    } else {
        quote!(#lit)
    }
}

/// Which nodes the straight-line computation of `roots` evaluates (through the operands as
/// emitted), not descending below the nodes marked in `given` (read, not computed).
pub fn live_nodes(graph: &Graph, roots: &[Id], given: &[bool]) -> Vec<bool> {
    let n = graph.len();
    // From the roots down (parents have larger ids).
    let mut live = vec![false; n];
    for r in roots {
        live[r.index()] = true;
    }
    for i in (0..n).rev() {
        if !live[i] || given.get(i).copied().unwrap_or(false) {
            continue;
        }
        if let Some(o) = op(graph, Id::from_index(i)) {
            for c in operands(o).into_iter().flatten() {
                live[c.index()] = true;
            }
        }
    }
    live
}

/// The nodes that the computations of `first` and `second` share and that `second` needs
/// from them: operations live in both, used by an operation only `second` computes or
/// being one of `second`'s roots. Computed once with `first` and stored, they spare `second`
/// the whole shared part (sin/cos, rotation chains); in arena order.
pub fn shared_frontier(graph: &Graph, first: &[Id], second: &[Id]) -> Vec<Id> {
    let (a, b) = (
        live_nodes(graph, first, &[]),
        live_nodes(graph, second, &[]),
    );
    let shared = |i: usize| a[i] && b[i] && op(graph, Id::from_index(i)).is_some();
    frontier(graph, second, |i| b[i] && !shared(i), shared)
}

/// The operations `roots` need that do not depend on the inputs `varying` and that an
/// operation depending on them reads (or that are roots themselves): computed once and
/// stored, they leave to a second stage ([`straight_line_given`]) only the part of `roots`
/// that changes with `varying`. The muscle speeds and contact velocities are linear in the
/// speeds `u`; the Jacobian probes them at one `q` with several unit `u`, and with this cut
/// each probe computes only the `u`-dependent arithmetic. In arena order.
pub fn invariant_frontier(graph: &Graph, roots: &[Id], varying: &[Id]) -> Vec<Id> {
    let n = graph.len();
    let live = live_nodes(graph, roots, &[]);
    // Operands come before the operations that read them (arena order).
    let mut varies = vec![false; n];
    for v in varying {
        varies[v.index()] = true;
    }
    for i in 0..n {
        if let Some(o) = op(graph, Id::from_index(i)) {
            if operands(o).into_iter().flatten().any(|c| varies[c.index()]) {
                varies[i] = true;
            }
        }
    }
    // Operations and the other inputs (`q`); constants are written in place.
    let invariant = |i: usize| {
        let id = Id::from_index(i);
        live[i] && !varies[i] && (op(graph, id).is_some() || graph.as_var(id).is_some())
    };
    frontier(graph, roots, |i| live[i] && varies[i], invariant)
}

/// The nodes a second stage reads from a store: those of its `roots` that are `stored`, and
/// the `stored` operands of the operations it computes itself (`computed`); in arena order.
fn frontier(
    graph: &Graph,
    roots: &[Id],
    computed: impl Fn(usize) -> bool,
    stored: impl Fn(usize) -> bool,
) -> Vec<Id> {
    let mut frontier = vec![false; graph.len()];
    for r in roots {
        if stored(r.index()) {
            frontier[r.index()] = true;
        }
    }
    for i in (0..graph.len()).filter(|&i| computed(i)) {
        if let Some(o) = op(graph, Id::from_index(i)) {
            for c in operands(o).into_iter().flatten() {
                if stored(c.index()) {
                    frontier[c.index()] = true;
                }
            }
        }
    }
    (0..graph.len())
        .filter(|&i| frontier[i])
        .map(Id::from_index)
        .collect()
}

/// Emits the computation of `roots`.
pub fn straight_line(graph: &Graph, roots: &[Id], bindings: &dyn Bindings) -> StraightLine {
    straight_line_given(graph, roots, bindings, &[], &quote!())
}

/// Emits the computation of `roots` where the nodes `given[j]` are read from `store[j]`
/// (computed by an earlier stage, see [`shared_frontier`]) instead of being computed.
pub fn straight_line_given(
    graph: &Graph,
    roots: &[Id],
    bindings: &dyn Bindings,
    given: &[Id],
    store: &TokenStream,
) -> StraightLine {
    let n = graph.len();
    let mut given_slot = vec![None; n];
    for (j, g) in given.iter().enumerate() {
        given_slot[g.index()] = Some(j);
    }
    let is_given: Vec<bool> = given_slot.iter().map(Option::is_some).collect();
    let live = live_nodes(graph, roots, &is_given);
    let mut names: Vec<Option<TokenStream>> = vec![None; n];
    let mut ready = vec![0usize; n];
    let mut statements = Vec::new();
    let mut operations = 0;
    let mut counter = 0usize;
    operations += trig_batch(
        graph,
        &live,
        &is_given,
        bindings,
        &mut names,
        &mut statements,
    );
    let batch_ready = statements.len();
    // The variables something other than the batch reads (the roots, or an operand of an
    // operation it does not compute): only those get a local.
    let mut read_elsewhere = vec![false; n];
    for r in roots {
        read_elsewhere[r.index()] = true;
    }
    for i in (0..n).filter(|&i| live[i] && names[i].is_none() && !is_given[i]) {
        if let Some(o) = op(graph, Id::from_index(i)) {
            for c in operands(o).into_iter().flatten() {
                read_elsewhere[c.index()] = true;
            }
        }
    }
    for i in 0..n {
        if !live[i] {
            continue;
        }
        if names[i].is_some() {
            // Computed by the trigonometry batch at the top.
            ready[i] = batch_ready;
            continue;
        }
        let id = Id::from_index(i);
        match graph.node(id) {
            Node::Const(bits) => {
                names[i] = Some(float(f64::from_bits(bits)));
                continue;
            }
            Node::Var(_) if !read_elsewhere[i] => continue,
            Node::Var(v) => {
                let local = ident(&bindings.local_name(v));
                // A given input (see `invariant_frontier`) comes from the store too.
                let read = match given_slot[i] {
                    Some(j) => {
                        let j = Literal::usize_unsuffixed(j);
                        quote!(#store[#j])
                    }
                    None => bindings.read(v),
                };
                statements.push(quote!(let #local = #read;));
                names[i] = Some(quote!(#local));
                ready[i] = statements.len();
                continue;
            }
            _ => {}
        }
        let Some(o) = op(graph, id) else { continue };
        if let Some(j) = given_slot[i] {
            let local = trig_name(graph, id, bindings).unwrap_or_else(|| format!("k{j}"));
            let local = ident(&local);
            let j = Literal::usize_unsuffixed(j);
            statements.push(quote!(let #local = #store[#j];));
            names[i] = Some(quote!(#local));
            ready[i] = statements.len();
            continue;
        }
        let get = |x: Id| names[x.index()].clone().unwrap_or_default();
        // A literal cannot take the method call (`0.5.mul_add` has no type): the other factor
        // does (constants are folded, so at most one factor is one).
        let factors = |a: Id, b: Id| match graph.node(a) {
            Node::Const(_) => (get(b), argument(graph, a, 1.0).unwrap_or_default()),
            _ => (get(a), argument(graph, b, 1.0).unwrap_or_else(|| get(b))),
        };
        // The addend `sign·c` as a method argument: a literal with its sign, no parentheses.
        let addend = |c: Id, sign: f64| {
            argument(graph, c, sign).unwrap_or_else(|| {
                let c = get(c);
                if sign < 0.0 {
                    quote!(-#c)
                } else {
                    c
                }
            })
        };
        let (name, value) = match o {
            Op::Add(a, b) => (None, {
                let (a, b) = (get(a), get(b));
                quote!(#a + #b)
            }),
            Op::Sub(a, b) => (None, {
                let (a, b) = (get(a), get(b));
                quote!(#a - #b)
            }),
            Op::MulAdd(a, b, c) => (None, {
                let ((a, b), c) = (factors(a, b), addend(c, 1.0));
                quote!(#a.mul_add(#b, #c))
            }),
            Op::MulSub(a, b, c) => (None, {
                let ((a, b), c) = (factors(a, b), addend(c, -1.0));
                quote!(#a.mul_add(#b, #c))
            }),
            Op::NegMulAdd(a, b, c) => (None, {
                let ((a, b), c) = (factors(a, b), addend(c, 1.0));
                quote!((-#a).mul_add(#b, #c))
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
            Op::Sin(a) => (trig_name(graph, id, bindings), {
                let a = get(a);
                quote!(#a.sin())
            }),
            Op::Sqrt(a) => (None, {
                let a = get(a);
                quote!(#a.sqrt())
            }),
            Op::InRange(x, lo, hi) => (None, {
                let (x, lo, hi) = (get(x), get(lo), get(hi));
                quote!(if #lo <= #x && #x <= #hi { 1.0_f64 } else { 0.0 })
            }),
            Op::Cos(a) => (trig_name(graph, id, bindings), {
                let a = get(a);
                quote!(#a.cos())
            }),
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

/// An angle variable of the trigonometry batch with its sine and cosine nodes, where needed.
type Angle = (Var, Option<Id>, Option<Id>);

/// The sines and cosines of input variables that the computation needs, all in one call of
/// `runtime::trig::sin_cos` at the top of the function (vectorised, instead of one libm call
/// each), named as [`trig_name`] names them:
///
/// ```text
/// let (sines, cosines) = runtime::trig::sin_cos([q[3], q[4]]);
/// let [sin_q_pelvis_tilt, sin_q_pelvis_list] = sines;
/// let [cos_q_pelvis_tilt, _] = cosines;
/// ```
///
/// Fills `names` for the nodes it computes; returns their number (operations, as each
/// `sin` or `cos` counted before).
fn trig_batch(
    graph: &Graph,
    live: &[bool],
    is_given: &[bool],
    bindings: &dyn Bindings,
    names: &mut [Option<TokenStream>],
    statements: &mut Vec<TokenStream>,
) -> usize {
    // Per angle variable, in order of first use: its sine and cosine nodes, where needed.
    let mut angles: Vec<Angle> = Vec::new();
    for i in (0..graph.len()).filter(|&i| live[i] && !is_given[i]) {
        let id = Id::from_index(i);
        let (is_sin, a) = match graph.node(id) {
            Node::Sin(a) => (true, a),
            Node::Cos(a) => (false, a),
            _ => continue,
        };
        let Some(v) = graph.as_var(a) else { continue };
        let slot = match angles.iter().position(|e| e.0 == v) {
            Some(p) => p,
            None => {
                angles.push((v, None, None));
                angles.len() - 1
            }
        };
        if is_sin {
            angles[slot].1 = Some(id);
        } else {
            angles[slot].2 = Some(id);
        }
    }
    if angles.is_empty() {
        return 0;
    }
    let mut count = 0;
    // `[sin_q_a, _, sin_q_c]`, or `None` when none of that kind is needed.
    let mut pattern = |pick: fn(&Angle) -> Option<Id>| {
        let mut any = false;
        let names_here: Vec<TokenStream> = angles
            .iter()
            .map(|e| match pick(e) {
                Some(id) => {
                    let local = ident(&trig_name(graph, id, bindings).unwrap_or_default());
                    names[id.index()] = Some(quote!(#local));
                    count += 1;
                    any = true;
                    quote!(#local)
                }
                None => quote!(_),
            })
            .collect();
        any.then(|| quote!([#(#names_here),*]))
    };
    let (sines, cosines) = (pattern(|e| e.1), pattern(|e| e.2));
    let reads = angles.iter().map(|e| bindings.read(e.0));
    let bind = |p: &Option<TokenStream>, name: TokenStream| match p {
        Some(_) => name,
        None => quote!(_),
    };
    let (sin_local, cos_local) = (bind(&sines, quote!(sines)), bind(&cosines, quote!(cosines)));
    statements.push(quote!(let (#sin_local, #cos_local) = runtime::trig::sin_cos([#(#reads),*]);));
    for (p, local) in [(sines, sin_local), (cosines, cos_local)] {
        if let Some(p) = p {
            statements.push(quote!(let #p = #local;));
        }
    }
    count
}

/// `sin_q_hip_flexion_r` for the sine of an input variable (likewise `cos_`), else `None`.
fn trig_name(graph: &Graph, id: Id, bindings: &dyn Bindings) -> Option<String> {
    let (prefix, a) = match graph.node(id) {
        Node::Sin(a) => ("sin", a),
        Node::Cos(a) => ("cos", a),
        _ => return None,
    };
    graph
        .as_var(a)
        .map(|v| format!("{prefix}_{}", bindings.local_name(v)))
}

/// An identifier, raw if it is a keyword.
pub fn ident(name: &str) -> Ident {
    syn::parse_str::<Ident>(name).unwrap_or_else(|_| Ident::new_raw(name, Span::call_site()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reads variable `v` as `q[v]` and names it `q_<name>`.
    struct Q<'g>(&'g Graph);

    impl Bindings for Q<'_> {
        fn read(&self, v: Var) -> TokenStream {
            let i = Literal::usize_unsuffixed(v.0 as usize);
            quote!(q[#i])
        }
        fn local_name(&self, v: Var) -> String {
            format!("q_{}", self.0.var_name(v))
        }
    }

    fn emitted(graph: &Graph, roots: &[Id]) -> (String, StraightLine) {
        let sl = straight_line(graph, roots, &Q(graph));
        let text = sl
            .statements
            .iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
            .join("\n");
        (text, sl)
    }

    #[test]
    fn the_angles_trigonometry_is_one_batch_at_the_top() {
        let mut g = Graph::new();
        let (a, b, c) = (g.var("a"), g.var("b"), g.var("c"));
        // sin a · cos b + cos a, and sin(c + 1): a compound argument stays a scalar call.
        let (sa, cb, ca) = (g.sin(a), g.cos(b), g.cos(a));
        let p = g.mul(sa, cb);
        let r0 = g.add(p, ca);
        let one = g.one();
        let c1 = g.add(c, one);
        let r1 = g.sin(c1);
        let (text, sl) = emitted(&g, &[r0, r1]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "let (sines , cosines) = runtime :: trig :: sin_cos ([q [0] , q [1]]) ;"
        );
        assert_eq!(lines[1], "let [sin_q_a , _] = sines ;");
        assert_eq!(lines[2], "let [cos_q_a , cos_q_b] = cosines ;");
        // a and b are read only by the batch: no locals for them; c is read by the sum.
        assert!(!text.contains("let q_a"), "{text}");
        assert!(!text.contains("let q_b"), "{text}");
        assert!(text.contains("let q_c = q [2] ;"), "{text}");
        assert!(text.contains(". sin ()"), "the compound argument: {text}");
        assert_eq!(text.matches("sin_cos").count(), 1, "{text}");
        // Each sine and cosine still counts as one operation (3 batched, the product and
        // sum fused into one, c + 1 and its sine).
        assert!(
            text.contains("sin_q_a . mul_add (cos_q_b , cos_q_a)"),
            "{text}"
        );
        assert_eq!(sl.operations, 6);
        assert_eq!(sl.roots.len(), 2);
    }

    #[test]
    fn sums_with_a_product_term_are_fused_multiply_adds() {
        let mut g = Graph::new();
        let (a, b, c, d) = (g.var("a"), g.var("b"), g.var("c"), g.var("d"));
        let ab = g.mul(a, b);
        let half = g.constant(0.5);
        let c_half = g.mul(c, half);
        let sum = g.add(ab, c); // a·b + c
        let neg_c = g.neg(c);
        let minus = g.add(ab, neg_c); // a·b − c
        let neg_ab = g.neg(ab);
        let from = g.add(d, neg_ab); // d − a·b
        let scaled = g.add(c_half, d); // c·0.5 + d: the literal is the argument
        let both = g.add(ab, c_half); // two products: one fused, the later one
        let roots = [sum, minus, from, scaled, both];
        let (text, sl) = emitted(&g, &roots);
        let lines: Vec<&str> = text.lines().filter(|l| l.starts_with("let t")).collect();
        // a·b itself only for the sum of the two products, which fuses the later one, c·0.5.
        let expected = [
            "let t1 = q_a * q_b ;",
            "let t2 = q_a . mul_add (q_b , q_c) ;",
            "let t3 = q_a . mul_add (q_b , - q_c) ;",
            "let t4 = (- q_a) . mul_add (q_b , q_d) ;",
            "let t5 = q_c . mul_add (0.5 , q_d) ;",
            "let t6 = q_c . mul_add (0.5 , t1) ;",
        ];
        assert_eq!(lines, expected, "{text}");
        assert_eq!(sl.operations, 6, "{text}");
    }

    #[test]
    fn a_batch_without_sines_binds_only_the_cosines() {
        let mut g = Graph::new();
        let a = g.var("a");
        let r = g.cos(a);
        let (text, _) = emitted(&g, &[r]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines,
            [
                "let (_ , cosines) = runtime :: trig :: sin_cos ([q [0]]) ;",
                "let [cos_q_a] = cosines ;",
            ]
        );
    }

    #[test]
    fn trigonometry_read_from_an_earlier_stage_is_not_recomputed() {
        let mut g = Graph::new();
        let a = g.var("a");
        let (s, c) = (g.sin(a), g.cos(a));
        let r = g.mul(s, c);
        let sl = straight_line_given(&g, &[r], &Q(&g), &[s, c], &quote!(shared));
        let text: String = sl.statements.iter().map(|t| t.to_string() + "\n").collect();
        assert!(!text.contains("sin_cos"), "{text}");
        assert!(text.contains("let sin_q_a = shared [0] ;"), "{text}");
        assert!(text.contains("let cos_q_a = shared [1] ;"), "{text}");
    }
}
