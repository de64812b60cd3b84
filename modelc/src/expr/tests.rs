//! Property tests: simplification and differentiation agree with direct evaluation and with
//! finite differences.

use super::*;
use proptest::prelude::*;

/// A random expression tree, built once through the simplifying constructors (into the graph)
/// and evaluated directly without simplification (the reference).
#[derive(Clone, Debug)]
enum Tree {
    Const(f64),
    Var(usize),
    Add(Box<Tree>, Box<Tree>),
    Sub(Box<Tree>, Box<Tree>),
    Mul(Box<Tree>, Box<Tree>),
    Neg(Box<Tree>),
    Div(Box<Tree>, Box<Tree>),
    Sin(Box<Tree>),
    Cos(Box<Tree>),
    /// `sqrt(1 + a²)`, kept away from the branch point.
    Hypot(Box<Tree>),
}

const N_VARS: usize = 3;

fn tree() -> impl Strategy<Value = Tree> {
    let leaf = prop_oneof![
        prop_oneof![Just(0.0), Just(1.0), Just(-1.0), -3.0..3.0f64].prop_map(Tree::Const),
        (0..N_VARS).prop_map(Tree::Var),
    ];
    leaf.prop_recursive(6, 48, 2, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Tree::Add(a.into(), b.into())),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Tree::Sub(a.into(), b.into())),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Tree::Mul(a.into(), b.into())),
            inner.clone().prop_map(|a| Tree::Neg(a.into())),
            // Denominators kept away from zero: 2 + sin(x) ∈ [1, 3].
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Tree::Div(
                a.into(),
                Tree::Add(Tree::Const(2.0).into(), Tree::Sin(b.into()).into()).into()
            )),
            inner.clone().prop_map(|a| Tree::Sin(a.into())),
            inner.clone().prop_map(|a| Tree::Cos(a.into())),
            inner.prop_map(|a| Tree::Hypot(a.into())),
        ]
    })
}

fn direct(t: &Tree, x: &[f64]) -> f64 {
    match t {
        Tree::Const(c) => *c,
        Tree::Var(i) => x[*i],
        Tree::Add(a, b) => direct(a, x) + direct(b, x),
        Tree::Sub(a, b) => direct(a, x) - direct(b, x),
        Tree::Mul(a, b) => direct(a, x) * direct(b, x),
        Tree::Neg(a) => -direct(a, x),
        Tree::Div(a, b) => direct(a, x) / direct(b, x),
        Tree::Sin(a) => direct(a, x).sin(),
        Tree::Cos(a) => direct(a, x).cos(),
        Tree::Hypot(a) => (1.0 + direct(a, x) * direct(a, x)).sqrt(),
    }
}

fn build(g: &mut Graph, vars: &[Id], t: &Tree) -> Id {
    match t {
        Tree::Const(c) => g.constant(*c),
        Tree::Var(i) => vars[*i],
        Tree::Add(a, b) => {
            let (a, b) = (build(g, vars, a), build(g, vars, b));
            g.add(a, b)
        }
        Tree::Sub(a, b) => {
            let (a, b) = (build(g, vars, a), build(g, vars, b));
            g.sub(a, b)
        }
        Tree::Mul(a, b) => {
            let (a, b) = (build(g, vars, a), build(g, vars, b));
            g.mul(a, b)
        }
        Tree::Neg(a) => {
            let a = build(g, vars, a);
            g.neg(a)
        }
        Tree::Div(a, b) => {
            let (a, b) = (build(g, vars, a), build(g, vars, b));
            g.div(a, b)
        }
        Tree::Sin(a) => {
            let a = build(g, vars, a);
            g.sin(a)
        }
        Tree::Cos(a) => {
            let a = build(g, vars, a);
            g.cos(a)
        }
        Tree::Hypot(a) => {
            let a = build(g, vars, a);
            let aa = g.mul(a, a);
            let one = g.one();
            let s = g.add(one, aa);
            g.sqrt(s)
        }
    }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

proptest! {
    #[test]
    fn simplified_graph_evaluates_like_the_expression(
        t in tree(),
        x in proptest::array::uniform3(-2.0..2.0f64),
    ) {
        let mut g = Graph::new();
        let vars: Vec<Id> = (0..N_VARS).map(|i| g.var(format!("x{i}"))).collect();
        let e = build(&mut g, &vars, &t);
        let reference = direct(&t, &x);
        prop_assume!(reference.is_finite() && reference.abs() < 1e6);
        prop_assert!(close(g.eval(e, &x), reference, 1e-12), "{} vs {}", g.eval(e, &x), reference);
    }

    #[test]
    fn derivative_matches_central_finite_difference(
        t in tree(),
        x in proptest::array::uniform3(-2.0..2.0f64),
        k in 0..N_VARS,
    ) {
        let mut g = Graph::new();
        let vars: Vec<Id> = (0..N_VARS).map(|i| g.var(format!("x{i}"))).collect();
        let e = build(&mut g, &vars, &t);
        let de = g.derivative(e, Var(k as u32));
        let h = 1e-6;
        let (mut xp, mut xm) = (x, x);
        xp[k] += h;
        xm[k] -= h;
        let (fp, fm) = (direct(&t, &xp), direct(&t, &xm));
        prop_assume!(fp.is_finite() && fm.is_finite() && fp.abs() < 1e4 && fm.abs() < 1e4);
        let fd = (fp - fm) / (2.0 * h);
        let exact = g.eval(de, &x);
        // Central differences of smooth functions with moderate magnitude: error ~ h² f''' + ε/h.
        prop_assert!(close(exact, fd, 1e-5), "d/dx{k}: symbolic {exact} vs fd {fd}");
    }

    #[test]
    fn construction_is_deterministic(t in tree()) {
        let mut g1 = Graph::new();
        let mut g2 = Graph::new();
        let v1: Vec<Id> = (0..N_VARS).map(|i| g1.var(format!("x{i}"))).collect();
        let v2: Vec<Id> = (0..N_VARS).map(|i| g2.var(format!("x{i}"))).collect();
        let e1 = build(&mut g1, &v1, &t);
        let e2 = build(&mut g2, &v2, &t);
        prop_assert_eq!(e1, e2);
        prop_assert_eq!(g1.nodes(), g2.nodes());
    }
}

#[test]
fn hash_consing_shares_equal_subexpressions() {
    let mut g = Graph::new();
    let x = g.var("x");
    let y = g.var("y");
    let a = g.mul(x, y);
    let b = g.mul(y, x);
    assert_eq!(a, b, "commutative operands are ordered");
    let s1 = g.sin(a);
    let s2 = g.sin(b);
    assert_eq!(s1, s2);
}

#[test]
fn identities_fold() {
    let mut g = Graph::new();
    let x = g.var("x");
    let zero = g.zero();
    let one = g.one();
    assert_eq!(g.add(x, zero), x);
    assert_eq!(g.mul(x, one), x);
    let x0 = g.mul(x, zero);
    assert!(g.is_zero(x0));
    let nx = g.neg(x);
    assert_eq!(g.neg(nx), x);
    let s = g.add(x, nx);
    assert!(g.is_zero(s));
    let d = g.sub(x, x);
    assert!(g.is_zero(d));
    let two = g.constant(2.0);
    let three = g.constant(3.0);
    let p = g.mul(two, x);
    let q = g.mul(three, p);
    assert_eq!(q, {
        let six = g.constant(6.0);
        g.mul(six, x)
    });
    let five = g.add(two, three);
    assert_eq!(g.as_const(five), Some(5.0));
}

#[test]
fn children_precede_parents() {
    let mut g = Graph::new();
    let x = g.var("x");
    let s = g.sin(x);
    let c = g.cos(x);
    let p = g.mul(s, c);
    let _ = g.derivative(p, Var(0));
    for (i, node) in g.nodes().iter().enumerate() {
        for child in node.children().into_iter().flatten() {
            assert!(child.index() < i);
        }
    }
}

#[test]
fn in_range_switches_and_has_zero_derivative() {
    let mut g = Graph::new();
    let x = g.var("x");
    let s = g.in_range(x, -1.0, 0.5);
    assert_eq!(g.eval(s, &[0.0]), 1.0);
    assert_eq!(g.eval(s, &[-1.0]), 1.0);
    assert_eq!(g.eval(s, &[0.5]), 1.0);
    assert_eq!(g.eval(s, &[0.500001]), 0.0);
    assert_eq!(g.eval(s, &[-1.1]), 0.0);
    let d = g.derivative(s, Var(0));
    assert!(g.is_zero(d));
}
