//! The model format: parse, validate and lower a TOML model file (see `docs/model-format.md`).
//!
//! The pipeline has three stages, one module each:
//!
//! * `syntax`: TOML text to a tree of values with byte spans, and typed readers of tables;
//! * `validate`: the tree to a validated [`Model`], collecting every error it finds
//!   (unknown keys, wrong types, unknown or duplicate names, a joint graph that is not a tree
//!   listed parents first, mass properties that are not physical);
//! * [`lower`]: the [`Model`] to the kinematic tree of single-axis links,
//!   [`model_ir::tree::Tree`].
//!
//! Adding a top-level table (for example `[[muscles]]`) means one entry in
//! `validate::SECTIONS` with its decode function, one semantic check in `validate::check`,
//! one field in [`Model`] and, if it reaches the tree, a few lines in [`lower`].

mod compose;
pub mod diagnostics;
pub mod force_elements;
mod linalg;
pub mod lower;
pub mod segmentation;
mod syntax;
mod validate;

pub use diagnostics::{Diagnostic, Diagnostics};
use model_ir::tree::{Mat3, Vec3};

/// Reads and validates the model file at `path`. A read error is reported as a diagnostic
/// without a position.
pub fn load(path: &std::path::Path) -> Result<Model, Diagnostics> {
    let file_name = path.display().to_string();
    match std::fs::read_to_string(path) {
        Ok(source) => parse(&source, &file_name),
        Err(error) => Err(Diagnostics {
            errors: vec![Diagnostic {
                file: file_name,
                line: 0,
                column: 0,
                message: format!("cannot read the model file: {error}"),
            }],
        }),
    }
}

/// Parses and validates a model from `source`; `file_name` names it in diagnostics, and a base
/// file it extends is found relative to it (from the current directory).
pub fn parse(source: &str, file_name: &str) -> Result<Model, Diagnostics> {
    validate::validate(source, file_name, std::path::Path::new(""))
}

/// [`parse`] for a `file_name` relative to `root` (not to the current directory): diagnostics
/// name the files as given, base files are read under `root`.
pub fn parse_in(
    source: &str,
    file_name: &str,
    root: &std::path::Path,
) -> Result<Model, Diagnostics> {
    validate::validate(source, file_name, root)
}

/// A validated model: names are unique and resolved, the joints form a tree listed parents
/// first, every body is the child of exactly one joint, axes are unit vectors and mass
/// properties are physical.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub name: String,
    pub description: Option<String>,
    /// Gravitational acceleration in the ground frame (m/s²).
    pub gravity: Vec3,
    /// The `file_name` the model was parsed from.
    pub source_file: String,
    /// Bodies in declaration order.
    pub bodies: Vec<Body>,
    /// Joints in declaration order (parents before children).
    pub joints: Vec<Joint>,
    /// Named points in declaration order.
    pub points: Vec<Point>,
    /// Muscles in declaration order (`[[muscles]]`).
    pub muscles: Vec<force_elements::Muscle>,
    /// Ground-contact points: indices into `points` (`[[contacts]]`).
    pub contacts: Vec<usize>,
    /// Passive joint moments (`[[passive_moments]]`).
    pub passive_moments: Vec<force_elements::Passive>,
    /// What a `[segmentation]` declaration produced, if the model has one.
    pub segments: Vec<segmentation::Segment>,
}

impl Model {
    /// Model name (`[a-z][a-z0-9_]*`), also the generated module name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The one-line description, if given.
    pub fn description(&self) -> Option<&str> {
        self.description.as_deref()
    }

    /// The file name given to [`parse`] (or the path given to [`load`]).
    pub fn source_file(&self) -> &str {
        &self.source_file
    }

    /// Coordinate names in index order: file order, joint by joint.
    pub fn coordinate_names(&self) -> Vec<&str> {
        self.joints
            .iter()
            .flat_map(|joint| joint.coordinates())
            .collect()
    }

    /// Index of the body called `name`.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|body| body.name == name)
    }

    /// The kinematic tree of single-axis links (see [`lower`]).
    pub fn tree(&self) -> model_ir::tree::Tree {
        lower::lower(self)
    }

    /// The muscles, contacts and passive moments as plain numbers on the links of `tree`
    /// (which must be this model's [`Model::tree`]). Angles become radians.
    pub fn force_elements(&self, tree: &model_ir::tree::Tree) -> model_ir::elements::ForceElements {
        use model_ir::elements::{ActiveRange, ForceElements, MusclePath, PassiveElement};
        let coordinates = self.coordinate_names();
        let muscles = self
            .muscles
            .iter()
            .map(|m| MusclePath {
                name: m.name.clone(),
                params: model_ir::elements::MuscleParameters {
                    fmax: m.fmax,
                    l_ce_opt: m.optimal_fiber_length,
                    l_slack: m.tendon_slack_length,
                    see_reference_length: m.tendon_reference_length,
                    pennation: m.pennation_deg.to_radians(),
                    fast_twitch_fraction: m.fast_twitch,
                    mass: m.mass,
                },
                points: m
                    .path
                    .iter()
                    .map(|p| model_ir::elements::PathPoint {
                        link: tree.bodies[p.body].link,
                        position: p.position,
                        active_when: p.active_when.map(|(coordinate, [lo, hi])| ActiveRange {
                            coordinate,
                            min: lo.to_radians(),
                            max: hi.to_radians(),
                        }),
                    })
                    .collect(),
            })
            .collect();
        let passive = self
            .passive_moments
            .iter()
            .map(|p| PassiveElement {
                coordinate: p.coordinate,
                moment: model_ir::elements::PassiveParameters {
                    k0: p.k0,
                    k1: p.k1,
                    k2: p.k2,
                    k3: p.k3,
                    k4: p.k4,
                    theta: p.theta,
                    phi: p.phi,
                    damping: p.damping,
                },
            })
            .collect();
        let _ = coordinates;
        ForceElements {
            muscles,
            contacts: self.contacts.clone(),
            passive,
        }
    }
}

/// A rigid body with its own frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    pub name: String,
    /// kg, positive.
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub com: Vec3,
    /// Inertia tensor about the centre of mass in the body frame (kg·m²), symmetric, positive
    /// definite, satisfying the triangle inequality.
    pub inertia: Mat3,
}

/// What a joint's parent is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Parent {
    Ground,
    /// Index into [`Model::bodies`].
    Body(usize),
}

/// A joint connecting a parent to a child body.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    pub name: String,
    pub parent: Parent,
    /// Index into [`Model::bodies`].
    pub child: usize,
    /// Joint centre in the parent frame (m).
    pub parent_point: Vec3,
    /// Joint centre in the child frame (m).
    pub child_point: Vec3,
    /// Fixed rotation of the joint frame in the parent frame: body-fixed X, Y, Z (degrees).
    pub orientation_deg: Vec3,
    pub kind: JointKind,
}

impl Joint {
    /// The joint type as written in the file.
    pub fn type_name(&self) -> &'static str {
        match self.kind {
            JointKind::Free { .. } => "free",
            JointKind::Ball { .. } => "ball",
            JointKind::Revolute { .. } => "revolute",
            JointKind::Prismatic { .. } => "prismatic",
            JointKind::Weld => "weld",
            JointKind::Sequence { .. } => "sequence",
        }
    }

    /// The joint's coordinate names in order.
    pub fn coordinates(&self) -> Vec<&str> {
        match &self.kind {
            JointKind::Free { coordinates, .. } => coordinates.iter().map(String::as_str).collect(),
            JointKind::Ball { coordinates, .. } => coordinates.iter().map(String::as_str).collect(),
            JointKind::Revolute { coordinate, .. } | JointKind::Prismatic { coordinate, .. } => {
                vec![coordinate.as_str()]
            }
            JointKind::Weld => Vec::new(),
            JointKind::Sequence { steps } => steps
                .iter()
                .filter_map(|step| match step {
                    Step::Rotate { coordinate, .. } | Step::Translate { coordinate, .. } => {
                        Some(coordinate.as_str())
                    }
                    Step::Offset(_) | Step::RotateFixed { .. } => None,
                })
                .collect(),
        }
    }
}

/// The motion a joint allows. Axes are unit vectors in the joint frame.
#[derive(Clone, Debug, PartialEq)]
pub enum JointKind {
    /// Translations along the joint frame's x, y, z (coordinates 0–2), then rotations about
    /// `rotation_axes` in the moving frame (coordinates 3–5).
    Free {
        coordinates: [String; 6],
        rotation_axes: [Vec3; 3],
    },
    /// Three successive rotations about `axes` in the moving frame.
    Ball {
        coordinates: [String; 3],
        axes: [Vec3; 3],
    },
    Revolute {
        axis: Vec3,
        coordinate: String,
    },
    Prismatic {
        axis: Vec3,
        coordinate: String,
    },
    Weld,
    /// Steps applied in order, each in the current (moving) frame.
    Sequence {
        steps: Vec<Step>,
    },
}

/// One step of a `sequence` joint.
#[derive(Clone, Debug, PartialEq)]
pub enum Step {
    /// Rotation about a unit axis by a coordinate.
    Rotate { axis: Vec3, coordinate: String },
    /// Translation along a unit axis by a coordinate.
    Translate { axis: Vec3, coordinate: String },
    /// Constant translation in the current frame (m).
    Offset(Vec3),
    /// Constant rotation about a unit axis (degrees).
    RotateFixed { axis: Vec3, angle_deg: f64 },
}

/// A named point fixed in a body.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub name: String,
    /// Index into [`Model::bodies`].
    pub body: usize,
    /// Position in the body frame (m).
    pub position: Vec3,
    /// Whether the generated forcing takes an applied force at this point.
    pub force: bool,
}
