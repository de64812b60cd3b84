//! The force-element tables of the format (`docs/model-format-force-elements.md`):
//! `[[muscles]]` with their paths, `[[contacts]]` and `[[passive_moments]]`. Decoding reads
//! each table with the shared field readers; resolution checks the names they refer to.

use super::diagnostics::{did_you_mean, list, Report, Span};
use super::syntax::{self, Fields, Node, NodeKind, Table};
use super::validate::{positive, reference, Decls, Name, Names};
use model_ir::tree::Vec3;

/// One `[[muscles]]` entry.
pub struct MuscleDecl {
    pub span: Span,
    pub name: Option<Name>,
    pub fmax: Option<f64>,
    pub optimal_fiber_length: Option<f64>,
    pub tendon_slack_length: Option<f64>,
    /// `Some(None)` when the field is absent (then `tendon_slack_length` is used), `None`
    /// when it was given but invalid (reported).
    pub tendon_reference_length: Option<Option<f64>>,
    pub pennation_deg: Option<f64>,
    pub fast_twitch: Option<f64>,
    pub mass: Option<f64>,
    pub path: Option<Vec<PathPointDecl>>,
}

/// One point of a muscle path.
pub struct PathPointDecl {
    pub span: Span,
    pub body: Option<Name>,
    pub position: Option<Vec3>,
    /// Coordinate and range (degrees).
    pub active_when: Option<Option<(Name, [f64; 2])>>,
}

/// One `[[contacts]]` entry.
pub struct ContactDecl {
    pub point: Option<Name>,
}

/// One `[[passive_moments]]` entry.
pub struct PassiveDecl {
    pub coordinate: Option<Name>,
    /// k0, k1, k2, k3, k4, theta, phi, damping.
    pub constants: Option<[f64; 8]>,
}

/// A muscle with its names resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Muscle {
    pub name: String,
    pub fmax: f64,
    pub optimal_fiber_length: f64,
    pub tendon_slack_length: f64,
    /// The length the tendon's 4 % strain at `F_max` refers to (m); `None` (absent) for
    /// `tendon_slack_length`.
    pub tendon_reference_length: Option<f64>,
    pub pennation_deg: f64,
    pub fast_twitch: f64,
    pub mass: f64,
    pub path: Vec<PathPoint>,
}

/// A path point with its body and condition resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct PathPoint {
    /// Index into the model's bodies.
    pub body: usize,
    pub position: Vec3,
    /// Coordinate index and range in degrees.
    pub active_when: Option<(usize, [f64; 2])>,
}

/// A passive moment with its coordinate resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Passive {
    pub coordinate: usize,
    pub k0: f64,
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    pub k4: f64,
    pub theta: f64,
    pub phi: f64,
    pub damping: f64,
}

fn finite(node: &Node, what: &str, report: &mut Report) -> Option<f64> {
    syntax::number(node, what, report)
}

fn in_range(
    lo: f64,
    hi: f64,
    closed_hi: bool,
    unit: &'static str,
) -> impl Fn(&Node, &str, &mut Report) -> Option<f64> {
    move |node, what, report| {
        let v = syntax::number(node, what, report)?;
        let ok = v >= lo && if closed_hi { v <= hi } else { v < hi };
        if ok {
            Some(v)
        } else {
            let bracket = if closed_hi { "]" } else { ")" };
            report.error(
                node.span,
                format!("{what} must be in [{lo}, {hi}{bracket}{unit}, found {v}"),
            );
            None
        }
    }
}

pub(super) fn decode_muscle(
    table: &Table,
    span: Span,
    index: usize,
    decls: &mut Decls,
    report: &mut Report,
) {
    let mut fields = Fields::new(table, span, format!("[[muscles]] entry {}", index + 1));
    let name = fields.read_required("name", "a string", report, reference);
    if let Some(n) = &name {
        fields.set_context(format!("muscle `{}`", n.text));
    }
    let fmax = fields.read_required("fmax", "a positive number (N)", report, positive);
    let optimal_fiber_length = fields.read_required(
        "optimal_fiber_length",
        "a positive number (m)",
        report,
        positive,
    );
    let tendon_slack_length = fields.read_required(
        "tendon_slack_length",
        "a positive number (m)",
        report,
        positive,
    );
    let tendon_reference_length = fields.read("tendon_reference_length", report, positive);
    let pennation_deg = fields.read_required(
        "pennation_deg",
        "a number of degrees in [0, 90)",
        report,
        in_range(0.0, 90.0, false, "°"),
    );
    let fast_twitch = fields.read_required(
        "fast_twitch",
        "a fraction in [0, 1]",
        report,
        in_range(0.0, 1.0, true, ""),
    );
    let mass = fields
        .read("mass", report, in_range(0.0, f64::INFINITY, false, " kg"))
        .map(|m| m.unwrap_or(0.0));
    let context = fields.context().to_string();
    let path = fields.read_required(
        "path",
        "an array of at least 2 path points ([[muscles.path]])",
        report,
        |node, what, report| decode_path(node, what, &context, report),
    );
    fields.finish(report, |_| None);
    decls.muscles.push(MuscleDecl {
        span,
        name,
        fmax,
        optimal_fiber_length,
        tendon_slack_length,
        tendon_reference_length,
        pennation_deg,
        fast_twitch,
        mass,
        path,
    });
}

fn decode_path(
    node: &Node,
    what: &str,
    context: &str,
    report: &mut Report,
) -> Option<Vec<PathPointDecl>> {
    let items = syntax::array(node, what, report)?;
    if items.len() < 2 {
        report.error(
            node.span,
            format!(
                "{what} must have at least 2 points (origin and insertion), found {}",
                items.len()
            ),
        );
        return None;
    }
    let mut points = Vec::with_capacity(items.len());
    for (i, item) in items.iter().enumerate() {
        let NodeKind::Table(table) = &item.kind else {
            report.error(
                item.span,
                format!(
                    "{what}[{i}] must be a table {{ body, position }}, found {}",
                    item.describe()
                ),
            );
            continue;
        };
        let mut fields = Fields::new(table, item.span, format!("{context}: path point {}", i + 1));
        let body = fields.read_required("body", "a body name", report, reference);
        let position = fields.read_required(
            "position",
            "[x, y, z] in the body frame (m)",
            report,
            syntax::vec3,
        );
        let active_when = fields.read("active_when", report, |node, what, report| {
            let table = syntax::table(node, what, report)?;
            let mut f = Fields::new(table, node.span, what.to_string());
            let coordinate = f.read_required("coordinate", "a coordinate name", report, reference);
            let range = f.read_required(
                "range_deg",
                "[min, max] in degrees",
                report,
                |node, what, report| {
                    let v = syntax::numbers(node, what, report)?;
                    if v.len() != 2 || v[0] > v[1] {
                        report.error(
                            node.span,
                            format!(
                                "{what} must be [min, max] with min ≤ max (degrees), found {v:?}"
                            ),
                        );
                        return None;
                    }
                    Some([v[0], v[1]])
                },
            );
            f.finish(report, |_| None);
            Some((coordinate?, range?))
        });
        fields.finish(report, |_| None);
        if active_when.as_ref().is_some_and(|a| a.is_some()) && (i == 0 || i + 1 == items.len()) {
            report.error(item.span, format!("{context}: the {} of a path cannot be conditional (`active_when` is for via points)", if i == 0 { "origin" } else { "insertion" }));
        }
        points.push(PathPointDecl {
            span: item.span,
            body,
            position,
            active_when,
        });
    }
    (points.len() == items.len()).then_some(points)
}

pub(super) fn decode_contact(
    table: &Table,
    span: Span,
    index: usize,
    decls: &mut Decls,
    report: &mut Report,
) {
    let mut fields = Fields::new(table, span, format!("[[contacts]] entry {}", index + 1));
    let point = fields.read_required(
        "point",
        "the name of a point with `force = true`",
        report,
        reference,
    );
    fields.finish(report, |_| None);
    decls.contacts.push(ContactDecl { point });
}

pub(super) fn decode_passive(
    table: &Table,
    span: Span,
    index: usize,
    decls: &mut Decls,
    report: &mut Report,
) {
    let mut fields = Fields::new(
        table,
        span,
        format!("[[passive_moments]] entry {}", index + 1),
    );
    let coordinate = fields.read_required("coordinate", "a coordinate name", report, reference);
    if let Some(c) = &coordinate {
        fields.set_context(format!("passive moment on `{}`", c.text));
    }
    let k0 = fields.read("k0", report, finite).map(|k| k.unwrap_or(0.0));
    let k1 = fields.read_required("k1", "a number (N·m)", report, finite);
    let k2 = fields.read_required("k2", "a number (1/rad)", report, finite);
    let k3 = fields.read_required("k3", "a number (N·m)", report, finite);
    let k4 = fields.read_required("k4", "a number (1/rad)", report, finite);
    let theta = fields.read_required("theta", "a number (rad)", report, finite);
    let phi = fields.read_required("phi", "a number (rad)", report, finite);
    let damping = fields
        .read(
            "damping",
            report,
            in_range(0.0, f64::INFINITY, false, " N·m·s/rad"),
        )
        .map(|d| d.unwrap_or(0.0));
    fields.finish(report, |_| None);
    let constants = (|| Some([k0?, k1?, k2?, k3?, k4?, theta?, phi?, damping?]))();
    decls.passive.push(PassiveDecl {
        coordinate,
        constants,
    });
}

/// The resolved force elements.
pub struct Resolved {
    pub muscles: Vec<Muscle>,
    pub contacts: Vec<usize>,
    pub passive: Vec<Passive>,
}

/// Resolves the names the force elements refer to; `point_force[i]` tells whether point `i`
/// takes forces. Returns `None` if anything was reported.
pub(super) fn resolve(
    decls: &Decls,
    bodies: &Names,
    coordinate_names: &[&str],
    points: &Names,
    point_force: &[Option<bool>],
    report: &mut Report,
) -> Option<Resolved> {
    let coordinate_index = |name: &str| coordinate_names.iter().position(|c| *c == name);
    let coordinate_hint = |name: &str| {
        format!(
            "{}coordinates: {}",
            did_you_mean(name, coordinate_names.iter().copied()),
            list(coordinate_names.iter().copied())
        )
    };
    // Incomplete declarations were reported while decoding; they are left out here.
    let fail = |report: &mut Report, span: Span, message: String| report.error(span, message);
    let mut muscle_names = std::collections::HashMap::new();
    let mut muscles = Vec::new();
    for decl in &decls.muscles {
        let label = decl
            .name
            .as_ref()
            .map_or("muscle".to_string(), |n| format!("muscle `{}`", n.text));
        if let Some(name) = &decl.name {
            if let Some(first) = muscle_names.insert(name.text.clone(), name.span) {
                let _ = first;
                fail(
                    report,
                    name.span,
                    format!("duplicate muscle name `{}`", name.text),
                );
            }
        }
        let mut path = Vec::new();
        for (i, p) in decl.path.iter().flatten().enumerate() {
            let body = p.body.as_ref().and_then(|b| {
                let found = bodies.get(&b.text);
                if found.is_none() {
                    fail(
                        report,
                        b.span,
                        format!(
                            "{label}: path point {}: unknown body `{}` ({})",
                            i + 1,
                            b.text,
                            bodies.hint(&b.text, "bodies")
                        ),
                    );
                }
                found
            });
            let active_when = match &p.active_when {
                Some(Some((c, range))) => match coordinate_index(&c.text) {
                    Some(k) => Some(Some((k, *range))),
                    None => {
                        fail(
                            report,
                            c.span,
                            format!(
                                "{label}: path point {}: unknown coordinate `{}` ({})",
                                i + 1,
                                c.text,
                                coordinate_hint(&c.text)
                            ),
                        );
                        None
                    }
                },
                Some(None) | None => Some(None),
            };
            if let (Some(body), Some(position), Some(active_when)) = (body, p.position, active_when)
            {
                path.push(PathPoint {
                    body,
                    position,
                    active_when,
                });
            }
        }
        let complete = (|| {
            Some(Muscle {
                name: decl.name.as_ref()?.text.clone(),
                fmax: decl.fmax?,
                optimal_fiber_length: decl.optimal_fiber_length?,
                tendon_slack_length: decl.tendon_slack_length?,
                tendon_reference_length: decl.tendon_reference_length?,
                pennation_deg: decl.pennation_deg?,
                fast_twitch: decl.fast_twitch?,
                mass: decl.mass?,
                path: path.clone(),
            })
        })();
        match complete {
            Some(m) if decl.path.as_ref().is_some_and(|p| p.len() == m.path.len()) => {
                muscles.push(m)
            }
            _ => {}
        }
    }

    let mut contacts = Vec::new();
    for decl in &decls.contacts {
        let Some(point) = &decl.point else { continue };
        match points.get(&point.text) {
            None => fail(report, point.span, format!("contact: unknown point `{}` ({})", point.text, points.hint(&point.text, "points"))),
            Some(p) if point_force.get(p).copied().flatten() != Some(true) => fail(
                report,
                point.span,
                format!("contact: point `{}` must have `force = true` so that the contact force can be applied there", point.text),
            ),
            Some(p) if contacts.contains(&p) => fail(report, point.span, format!("contact: point `{}` is listed twice", point.text)),
            Some(p) => contacts.push(p),
        }
    }

    let mut passive = Vec::new();
    for decl in &decls.passive {
        let coordinate = decl.coordinate.as_ref().and_then(|c| {
            let found = coordinate_index(&c.text);
            if found.is_none() {
                fail(
                    report,
                    c.span,
                    format!(
                        "passive moment: unknown coordinate `{}` ({})",
                        c.text,
                        coordinate_hint(&c.text)
                    ),
                );
            }
            found
        });
        if let (Some(coordinate), Some([k0, k1, k2, k3, k4, theta, phi, damping])) =
            (coordinate, decl.constants)
        {
            passive.push(Passive {
                coordinate,
                k0,
                k1,
                k2,
                k3,
                k4,
                theta,
                phi,
                damping,
            })
        }
    }
    Some(Resolved {
        muscles,
        contacts,
        passive,
    })
}
