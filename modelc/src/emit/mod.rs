//! Code generation: [`Equations`] to one formatted Rust module per model.
//!
//! Each generated function is straight-line code over fixed-size arrays (no allocation, no
//! loops, constant indices so no bounds checks), computing only the expressions its outputs
//! reach. The module also implements [`runtime::system::System`] so that generic code (the
//! CLI, integrators, tests) can drive any model.

mod straight_line;

use crate::expr::{Graph, Id, Var};
use crate::kane::Equations;
use model_ir::tree::Tree;
use proc_macro2::Literal;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};
use straight_line::{
    float, ident, invariant_frontier, shared_frontier, straight_line, straight_line_given,
    Bindings, StraightLine,
};

/// What the header of a generated file says about its origin.
#[derive(Clone, Debug)]
pub struct Origin {
    /// Model name, the module name.
    pub name: String,
    /// Model file, relative to the workspace root (e.g. `models/pendulum.toml`).
    pub source_file: String,
    /// One-line description.
    pub description: Option<String>,
}

/// Statistics of one generated module.
#[derive(Clone, Debug, Default)]
pub struct EmitStats {
    /// Arithmetic operations per generated function.
    pub operations: Vec<(&'static str, usize)>,
}

/// The generated module's source text, formatted, and its statistics.
pub fn emit(tree: &Tree, eqs: &Equations, origin: &Origin) -> (String, EmitStats) {
    let n = eqs.n_q;
    let names = InputNames::new(tree, eqs);
    let mut stats = EmitStats::default();
    let mut section = |label: &'static str, roots: &[Id]| {
        let sl = straight_line(&eqs.graph, roots, &names);
        stats.operations.push((label, sl.operations));
        sl
    };

    let mass = section("mass_matrix", &eqs.mass_matrix);
    let forcing = section("forcing", &eqs.forcing);
    let pose_roots: Vec<Id> = eqs
        .body_rotation
        .iter()
        .zip(&eqs.body_origin)
        .flat_map(|(r, o)| {
            r.iter()
                .flatten()
                .chain(o.iter())
                .copied()
                .collect::<Vec<_>>()
        })
        .collect();
    let poses = section("body_poses", &pose_roots);
    let pos_roots: Vec<Id> = eqs.point_position.iter().flatten().copied().collect();
    let positions = section("point_positions", &pos_roots);
    let vel_roots: Vec<Id> = eqs.point_velocity.iter().flatten().copied().collect();
    let velocities = section("point_velocities", &vel_roots);
    let energy = section("energy", &[eqs.kinetic_energy, eqs.potential_energy]);
    let com = section("center_of_mass", &eqs.center_of_mass);
    let path_roots: Vec<Id> = eqs
        .muscle_length
        .iter()
        .chain(&eqs.muscle_speed)
        .chain(eqs.muscle_segments.iter().flat_map(|s| &s.line))
        .copied()
        .collect();
    let contact_roots: Vec<Id> = eqs
        .contact_position
        .iter()
        .chain(&eqs.contact_velocity)
        .flatten()
        .copied()
        .collect();
    let contacts = section("contact_kinematics", &contact_roots);
    // The staged derivative: `kinematics` computes the muscle paths and the contact
    // kinematics in one pass and stores what `accelerations_from_kinematics` needs of the
    // work they share with it (sin/cos of the joint angles, rotation chains, twists), so one
    // derivative computes those once. `accelerations` = `shared_kinematics` + that stage.
    let kinematics_roots: Vec<Id> = path_roots.iter().chain(&contact_roots).copied().collect();
    let shared = shared_frontier(&eqs.graph, &kinematics_roots, &eqs.accelerations);
    let kinematics_and_shared: Vec<Id> = kinematics_roots.iter().chain(&shared).copied().collect();
    let kinematics = section("kinematics", &kinematics_and_shared);
    let shared_kinematics = section("shared_kinematics", &shared);
    // The Jacobian's probes of the muscle speeds and contact velocities at one `q` and several
    // unit `u`: the part that does not depend on `u` once (`velocity_basis`), then per probe
    // only the rest, of the speeds or of the contact velocities, as the probe needs
    // (`muscle_speeds_from_basis`, `contact_velocities_from_basis`): the same arithmetic as
    // `kinematics`.
    let contact_velocity_roots: Vec<Id> = eqs.contact_velocity.iter().flatten().copied().collect();
    let probe_roots: Vec<Id> = eqs
        .muscle_speed
        .iter()
        .chain(&contact_velocity_roots)
        .copied()
        .collect();
    let basis = invariant_frontier(&eqs.graph, &probe_roots, &eqs.inputs.u);
    let velocity_basis = section("velocity_basis", &basis);
    let accelerations = straight_line_given(
        &eqs.graph,
        &eqs.accelerations,
        &names,
        &shared,
        &quote!(shared),
    );
    stats
        .operations
        .push(("accelerations_from_kinematics", accelerations.operations));
    let speeds_from_basis = straight_line_given(
        &eqs.graph,
        &eqs.muscle_speed,
        &names,
        &basis,
        &quote!(basis),
    );
    stats
        .operations
        .push(("muscle_speeds_from_basis", speeds_from_basis.operations));
    let contact_from_basis = straight_line_given(
        &eqs.graph,
        &contact_velocity_roots,
        &names,
        &basis,
        &quote!(basis),
    );
    stats.operations.push((
        "contact_velocities_from_basis",
        contact_from_basis.operations,
    ));

    let (n_bodies, n_points) = (tree.bodies.len(), tree.points.len());
    let (n_bodies_lit, n_points_lit, n_lit) = (int(n_bodies), int(n_points), int(n));
    let force_points = tree.force_points();
    let n_force = int(force_points.len());
    let nn = int(n * n);
    let force_points = force_points.iter().map(|&i| int(i));

    let coordinate_names = tree.coordinates.iter().map(|s| s.as_str());
    let body_names = tree.bodies.iter().map(|b| b.name.as_str());
    let point_names = tree.points.iter().map(|p| p.name.as_str());
    let parents = eqs.coordinate_parents.iter().map(|p| match *p {
        Some(i) => {
            let i = int(i);
            quote!(Some(#i))
        }
        None => quote!(None),
    });
    let total_mass = float(tree.total_mass());
    let struct_name = format_ident!("{}", camel_case(&origin.name));
    let model_name = &origin.name;
    let source_file = &origin.source_file;

    let mass_body = assign_flat(&mass, quote!(m));
    let forcing_body = assign_flat(&forcing, quote!(f));
    let accelerations_body = assign_flat(&accelerations, quote!(udot));
    let poses_body = {
        let StraightLine {
            statements, roots, ..
        } = &poses;
        let writes = (0..n_bodies).map(|b| {
            let r = &roots[b * 12..b * 12 + 9];
            let o = &roots[b * 12 + 9..b * 12 + 12];
            let (r0, r1, r2) = (&r[0..3], &r[3..6], &r[6..9]);
            let b = int(b);
            quote! {
                poses[#b] = Pose {
                    rotation: [[#(#r0),*], [#(#r1),*], [#(#r2),*]],
                    origin: [#(#o),*],
                };
            }
        });
        quote!(#(#statements)* #(#writes)*)
    };
    let positions_body = assign_vec3(&positions, quote!(out), n_points);
    let velocities_body = assign_vec3(&velocities, quote!(out), n_points);
    let energy_body = {
        let StraightLine {
            statements, roots, ..
        } = &energy;
        let (k, p) = (&roots[0], &roots[1]);
        quote!(#(#statements)* Energy { kinetic: #k, potential: #p })
    };
    let n_muscles = eqs.elements.muscles.len();
    let n_contacts = eqs.elements.contacts.len();
    let n_passive = eqs.elements.passive.len();
    let (n_muscles_lit, n_contacts_lit, n_passive_lit) =
        (int(n_muscles), int(n_contacts), int(n_passive));
    let muscle_names = eqs.elements.muscles.iter().map(|m| m.name.as_str());
    let n_segments_lit = int(eqs.muscle_segments.len());
    let segments = eqs.muscle_segments.iter().map(|s| {
        let (m, i, j) = (int(s.muscle), int(s.points.0), int(s.points.1));
        quote!((#m, #i, #j))
    });
    let muscle_params = eqs.elements.muscles.iter().map(|m| {
        let p = &m.params;
        let (fmax, l_ce_opt, l_slack) = (float(p.fmax), float(p.l_ce_opt), float(p.l_slack));
        let see_reference_length = match p.see_reference_length {
            Some(l) => {
                let l = float(l);
                quote!(Some(#l))
            }
            None => quote!(None),
        };
        let (pennation, ft, mass) = (
            float(p.pennation),
            float(p.fast_twitch_fraction),
            float(p.mass),
        );
        quote!(MuscleParams {
            fmax: #fmax,
            l_ce_opt: #l_ce_opt,
            l_slack: #l_slack,
            see_reference_length: #see_reference_length,
            pennation: #pennation,
            fast_twitch_fraction: #ft,
            mass: #mass,
        })
    });
    let all_force_points = tree.force_points();
    let contact_slots = eqs.elements.contacts.iter().map(|c| {
        int(all_force_points
            .iter()
            .position(|p| p == c)
            .unwrap_or(usize::MAX))
    });
    let passive = eqs.elements.passive.iter().map(|e| {
        let m = &e.moment;
        let c = int(e.coordinate);
        let ks = [m.k0, m.k1, m.k2, m.k3, m.k4, m.theta, m.phi, m.damping].map(float);
        let [k0, k1, k2, k3, k4, theta, phi, damping] = ks;
        quote!((#c, PassiveMoment {
            k0: #k0,
            k1: #k1,
            k2: #k2,
            k3: #k3,
            k4: #k4,
            theta: #theta,
            phi: #phi,
            damping: #damping,
        }))
    });
    // Each output is written as soon as it is computed: the 6 numbers of each of the ~100
    // lines would otherwise stay live to the end of the function.
    let n_shared = shared.len();
    let n_shared_lit = int(n_shared);
    let kinematics_body = {
        let StraightLine { roots, ready, .. } = &kinematics;
        let mut writes = Vec::with_capacity(2 * n_muscles + eqs.muscle_segments.len());
        for m in 0..n_muscles {
            let (l, s, i) = (&roots[m], &roots[n_muscles + m], int(m));
            writes.push((ready[m], quote!(length[#i] = #l;)));
            writes.push((ready[n_muscles + m], quote!(speed[#i] = #s;)));
        }
        let first_line = 2 * n_muscles;
        for s in 0..eqs.muscle_segments.len() {
            let range = first_line + 6 * s..first_line + 6 * s + 6;
            let line = &roots[range.clone()];
            let at = ready[range].iter().copied().max().unwrap_or(0);
            let s = int(s);
            writes.push((at, quote!(lines[#s] = [#(#line),*];)));
        }
        let first_contact = path_roots.len();
        for c in 0..n_contacts {
            let i = int(c);
            for (offset, target) in [(c, quote!(positions)), (n_contacts + c, quote!(velocities))] {
                let range = first_contact + 3 * offset..first_contact + 3 * offset + 3;
                let v = &roots[range.clone()];
                let at = ready[range].iter().copied().max().unwrap_or(0);
                writes.push((at, quote!(#target[#i] = [#(#v),*];)));
            }
        }
        for j in 0..n_shared {
            let r = first_contact + contact_roots.len() + j;
            let (v, lit) = (&roots[r], int(j));
            writes.push((ready[r], quote!(shared[#lit] = #v;)));
        }
        kinematics.interleaved(writes)
    };
    let shared_body = {
        let StraightLine { roots, ready, .. } = &shared_kinematics;
        let writes = (0..n_shared)
            .map(|j| {
                let (v, lit) = (&roots[j], int(j));
                (ready[j], quote!(shared[#lit] = #v;))
            })
            .collect();
        shared_kinematics.interleaved(writes)
    };
    let n_basis_lit = int(basis.len());
    let basis_body = assign_flat(&velocity_basis, quote!(basis));
    let speeds_from_basis_body = assign_flat(&speeds_from_basis, quote!(speed));
    let contact_from_basis_body = assign_vec3(&contact_from_basis, quote!(velocities), n_contacts);
    let contacts_body = {
        let StraightLine {
            statements, roots, ..
        } = &contacts;
        let writes = (0..n_contacts).map(|c| {
            let p = &roots[c * 3..c * 3 + 3];
            let v = &roots[(n_contacts + c) * 3..(n_contacts + c) * 3 + 3];
            let i = int(c);
            quote!(positions[#i] = [#(#p),*]; velocities[#i] = [#(#v),*];)
        });
        quote!(#(#statements)* #(#writes)*)
    };

    let com_body = {
        let StraightLine {
            statements, roots, ..
        } = &com;
        quote!(#(#statements)* [#(#roots),*])
    };

    let tokens = quote! {
        use runtime::muscle::MuscleParams;
        use runtime::passive::PassiveMoment;
        use runtime::system::{Energy, Pose};

        /// Number of coordinates (and of generalised speeds).
        pub const N_Q: usize = #n_lit;
        /// Number of bodies.
        pub const N_BODIES: usize = #n_bodies_lit;
        /// Number of named points.
        pub const N_POINTS: usize = #n_points_lit;
        /// Number of points that take applied forces.
        pub const N_FORCE_POINTS: usize = #n_force;
        /// Coordinate names, in state order.
        pub const COORDINATES: [&str; N_Q] = [#(#coordinate_names),*];
        /// Nearest ancestor coordinate of each coordinate (Featherstone's λ).
        pub const COORDINATE_PARENTS: [Option<usize>; N_Q] = [#(#parents),*];
        /// Body names.
        pub const BODIES: [&str; N_BODIES] = [#(#body_names),*];
        /// Named points.
        pub const POINTS: [&str; N_POINTS] = [#(#point_names),*];
        /// Indices into [`POINTS`] of the points that take applied forces.
        pub const FORCE_POINTS: [usize; N_FORCE_POINTS] = [#(#force_points),*];
        /// Total mass (kg).
        pub const TOTAL_MASS: f64 = #total_mass;
        /// Number of muscles.
        pub const N_MUSCLES: usize = #n_muscles_lit;
        /// Muscle names.
        pub const MUSCLES: [&str; N_MUSCLES] = [#(#muscle_names),*];
        /// Muscle parameters (appendix F units converted to SI: pennation in rad).
        pub const MUSCLE_PARAMS: [MuscleParams; N_MUSCLES] = [#(#muscle_params),*];
        /// Number of muscle path segments that can join two different links.
        pub const N_MUSCLE_SEGMENTS: usize = #n_segments_lit;
        /// The muscle path segments, in the order of the `lines` of [`muscle_paths`] and
        /// [`accelerations`]: (muscle, first path point, last path point), the points
        /// indexing the muscle's path points.
        pub const MUSCLE_SEGMENTS: [(usize, usize, usize); N_MUSCLE_SEGMENTS] = [#(#segments),*];
        /// Number of ground-contact points.
        pub const N_CONTACTS: usize = #n_contacts_lit;
        /// Contact points, as indices into the `point_forces` argument of [`forcing`].
        pub const CONTACT_POINTS: [usize; N_CONTACTS] = [#(#contact_slots),*];
        /// Number of values [`kinematics`] shares with [`accelerations_from_kinematics`].
        pub const N_SHARED: usize = #n_shared_lit;
        /// Number of passive joint moments.
        pub const N_PASSIVE: usize = #n_passive_lit;
        /// Passive joint moments: (coordinate, moment law).
        pub const PASSIVE_MOMENTS: [(usize, PassiveMoment); N_PASSIVE] = [#(#passive),*];

        /// Generalised mass matrix `M(q)`, row-major.
        pub fn mass_matrix(q: &[f64; N_Q], m: &mut [f64; #nn]) {
            #mass_body
        }

        /// Forcing `F(q, u, τ, f, T)` of `M u' = F`: gravity, velocity products, generalised
        /// forces `tau`, ground-frame forces at the force points and muscle tensions.
        pub fn forcing(
            q: &[f64; N_Q],
            u: &[f64; N_Q],
            tau: &[f64; N_Q],
            point_forces: &[[f64; 3]; N_FORCE_POINTS],
            tensions: &[f64; N_MUSCLES],
            f: &mut [f64; N_Q],
        ) {
            #forcing_body
        }

        /// Forward dynamics `u' = M⁻¹ F(q, u, τ, f, T)` in one pass: mass matrix, forcing
        /// and the tree-sparse `LᵀDL` solve, unrolled. The tensions act along `lines`, the
        /// segments' lines of action that [`muscle_paths`] returned at the same `q` (the path
        /// geometry is not recomputed). A mass matrix that is not positive definite (a
        /// singular configuration) shows as non-finite accelerations.
        pub fn accelerations(
            q: &[f64; N_Q],
            u: &[f64; N_Q],
            tau: &[f64; N_Q],
            point_forces: &[[f64; 3]; N_FORCE_POINTS],
            tensions: &[f64; N_MUSCLES],
            lines: &[[f64; 6]; N_MUSCLE_SEGMENTS],
            udot: &mut [f64; N_Q],
        ) {
            let mut shared = [0.0; N_SHARED];
            shared_kinematics(q, u, &mut shared);
            accelerations_from_kinematics(&shared, q, u, tau, point_forces, tensions, lines, udot);
        }

        /// [`accelerations`] after [`kinematics`] at the same `(q, u)`: `shared` is what that
        /// stage stored, so the work both need (sin/cos of the joint angles, rotation chains,
        /// twists) is not repeated.
        #[allow(clippy::too_many_arguments)]
        pub fn accelerations_from_kinematics(
            shared: &[f64; N_SHARED],
            q: &[f64; N_Q],
            u: &[f64; N_Q],
            tau: &[f64; N_Q],
            point_forces: &[[f64; 3]; N_FORCE_POINTS],
            tensions: &[f64; N_MUSCLES],
            lines: &[[f64; 6]; N_MUSCLE_SEGMENTS],
            udot: &mut [f64; N_Q],
        ) {
            #accelerations_body
        }

        /// The values of [`kinematics`]'s `shared` alone, for [`accelerations`].
        pub fn shared_kinematics(q: &[f64; N_Q], u: &[f64; N_Q], shared: &mut [f64; N_SHARED]) {
            #shared_body
        }

        /// The first stage of the state derivative, in one pass: what [`muscle_paths`] and
        /// [`contact_kinematics`] compute, and in `shared` the values
        /// [`accelerations_from_kinematics`] needs of the work they have in common with it.
        #[allow(clippy::too_many_arguments)]
        pub fn kinematics(
            q: &[f64; N_Q],
            u: &[f64; N_Q],
            length: &mut [f64; N_MUSCLES],
            speed: &mut [f64; N_MUSCLES],
            lines: &mut [[f64; 6]; N_MUSCLE_SEGMENTS],
            positions: &mut [[f64; 3]; N_CONTACTS],
            velocities: &mut [[f64; 3]; N_CONTACTS],
            shared: &mut [f64; N_SHARED],
        ) {
            #kinematics_body
        }

        /// Musculotendon length and lengthening speed of every muscle, and the line of
        /// action per unit tension of every segment of [`MUSCLE_SEGMENTS`], ground frame:
        /// `(w e, p × w e)` with `e` the unit vector from the first point `p` to the last and
        /// `w` 1 while the segment is part of the path, else 0 (through [`kinematics`]).
        pub fn muscle_paths(
            q: &[f64; N_Q],
            u: &[f64; N_Q],
            length: &mut [f64; N_MUSCLES],
            speed: &mut [f64; N_MUSCLES],
            lines: &mut [[f64; 6]; N_MUSCLE_SEGMENTS],
        ) {
            let mut positions = [[0.0; 3]; N_CONTACTS];
            let mut velocities = [[0.0; 3]; N_CONTACTS];
            let mut shared = [0.0; N_SHARED];
            kinematics(q, u, length, speed, lines, &mut positions, &mut velocities, &mut shared);
        }

        /// Length of [`velocity_basis`]'s `basis`.
        pub const N_VELOCITY_BASIS: usize = #n_basis_lit;

        /// What the muscle speeds and contact velocities need of `q` alone, for
        /// [`muscle_speeds_from_basis`] and [`contact_velocities_from_basis`] at the same `q`
        /// and any `u`.
        pub fn velocity_basis(q: &[f64; N_Q], basis: &mut [f64; N_VELOCITY_BASIS]) {
            #basis_body
        }

        /// The muscles' lengthening speeds at speeds `u`, from [`velocity_basis`] at `q`: the
        /// same values, bit for bit, as [`kinematics`] at `(q, u)` (the same arithmetic, with
        /// its `q`-only part read from `basis`).
        pub fn muscle_speeds_from_basis(
            basis: &[f64; N_VELOCITY_BASIS],
            u: &[f64; N_Q],
            speed: &mut [f64; N_MUSCLES],
        ) {
            #speeds_from_basis_body
        }

        /// The contact points' velocities at speeds `u`, from [`velocity_basis`] at `q`: the
        /// same values, bit for bit, as [`kinematics`] at `(q, u)`.
        pub fn contact_velocities_from_basis(
            basis: &[f64; N_VELOCITY_BASIS],
            u: &[f64; N_Q],
            velocities: &mut [[f64; 3]; N_CONTACTS],
        ) {
            #contact_from_basis_body
        }

        /// Ground-frame position and velocity of every contact point.
        pub fn contact_kinematics(
            q: &[f64; N_Q],
            u: &[f64; N_Q],
            positions: &mut [[f64; 3]; N_CONTACTS],
            velocities: &mut [[f64; 3]; N_CONTACTS],
        ) {
            #contacts_body
        }

        /// Pose of every body frame in the ground frame.
        pub fn body_poses(q: &[f64; N_Q], poses: &mut [Pose; N_BODIES]) {
            #poses_body
        }

        /// Ground-frame position of every named point.
        pub fn point_positions(q: &[f64; N_Q], out: &mut [[f64; 3]; N_POINTS]) {
            #positions_body
        }

        /// Ground-frame velocity of every named point.
        pub fn point_velocities(q: &[f64; N_Q], u: &[f64; N_Q], out: &mut [[f64; 3]; N_POINTS]) {
            #velocities_body
        }

        /// Kinetic and potential energy.
        pub fn energy(q: &[f64; N_Q], u: &[f64; N_Q]) -> Energy {
            #energy_body
        }

        /// Whole-body centre of mass, ground frame.
        pub fn center_of_mass(q: &[f64; N_Q]) -> [f64; 3] {
            #com_body
        }

        /// The model as a [`runtime::system::System`].
        #[derive(Clone, Copy, Debug, Default)]
        pub struct #struct_name;

        runtime::impl_generated_system!(#struct_name, #model_name, #source_file);
    };

    let file: syn::File = match syn::parse2(tokens) {
        Ok(f) => f,
        Err(e) => panic!("modelc emitted unparsable Rust for {}: {e}", origin.name),
    };
    let body = prettyplease::unparse(&file);
    let mut header = format!(
        "//! Generated by `cargo xtask codegen` from {}. Do not edit.\n",
        origin.source_file
    );
    if let Some(d) = &origin.description {
        header.push_str(&format!("//!\n//! {}\n", d.trim()));
    }
    let total_ops: usize = stats.operations.iter().map(|(_, c)| c).sum();
    header.push_str(&format!(
        "//!\n//! {} coordinates, {} bodies, {} points ({} take forces). Equations of motion by \
         Kane's method:\n//! `M(q) u' = F(q, u, tau, point_forces)`, `q' = u`. {} operations in all.\n",
        n, n_bodies, n_points, tree.force_points().len(), total_ops
    ));
    header.push_str(
        "#![allow(clippy::all, clippy::pedantic, unused_variables, unused_imports, non_snake_case)]\n\n",
    );
    (header + &body, stats)
}

/// An unsuffixed integer literal (`3`, not `3usize`).
fn int(i: usize) -> Literal {
    Literal::usize_unsuffixed(i)
}

fn assign_flat(sl: &StraightLine, target: TokenStream) -> TokenStream {
    let StraightLine {
        statements, roots, ..
    } = sl;
    let writes = roots.iter().enumerate().map(|(i, r)| {
        let i = int(i);
        quote!(#target[#i] = #r;)
    });
    quote!(#(#statements)* #(#writes)*)
}

fn assign_vec3(sl: &StraightLine, target: TokenStream, count: usize) -> TokenStream {
    let StraightLine {
        statements, roots, ..
    } = sl;
    let writes = (0..count).map(|p| {
        let v = &roots[p * 3..p * 3 + 3];
        let p = int(p);
        quote!(#target[#p] = [#(#v),*];)
    });
    quote!(#(#statements)* #(#writes)*)
}

/// `kudo_skeleton` → `KudoSkeleton`.
pub fn camel_case(name: &str) -> String {
    name.split(|c: char| !c.is_ascii_alphanumeric())
        .filter(|s| !s.is_empty())
        .map(|s| {
            let mut c = s.chars();
            match c.next() {
                Some(f) => f.to_ascii_uppercase().to_string() + c.as_str(),
                None => String::new(),
            }
        })
        .collect()
}

/// Names and reads of the input variables of [`crate::kane::derive`].
struct InputNames {
    /// Per variable: (read expression, local name).
    vars: Vec<(TokenStream, String)>,
}

impl InputNames {
    fn new(tree: &Tree, eqs: &Equations) -> Self {
        let graph: &Graph = &eqs.graph;
        let mut vars = vec![(quote!(0.0), String::new()); graph.n_vars()];
        let sanitize = |s: &str| {
            s.chars()
                .map(|c| {
                    if c.is_ascii_alphanumeric() {
                        c.to_ascii_lowercase()
                    } else {
                        '_'
                    }
                })
                .collect::<String>()
        };
        let mut set = |id: Id, read: TokenStream, name: String| {
            if let Some(Var(v)) = graph.as_var(id) {
                vars[v as usize] = (read, name);
            }
        };
        for (k, name) in tree.coordinates.iter().enumerate() {
            let k_lit = int(k);
            set(
                eqs.inputs.q[k],
                quote!(q[#k_lit]),
                format!("q_{}", sanitize(name)),
            );
            set(
                eqs.inputs.u[k],
                quote!(u[#k_lit]),
                format!("u_{}", sanitize(name)),
            );
            set(
                eqs.inputs.tau[k],
                quote!(tau[#k_lit]),
                format!("tau_{}", sanitize(name)),
            );
        }
        let force_points = tree.force_points();
        for (j, f) in eqs.inputs.point_forces.iter().enumerate() {
            let pname = sanitize(&tree.points[force_points[j]].name);
            let j_lit = int(j);
            for (c, axis) in ["x", "y", "z"].iter().enumerate() {
                let c_lit = int(c);
                set(
                    f[c],
                    quote!(point_forces[#j_lit][#c_lit]),
                    format!("f_{pname}_{axis}"),
                );
            }
        }
        for (m, &t) in eqs.inputs.tensions.iter().enumerate() {
            let name = sanitize(&eqs.elements.muscles[m].name);
            let m_lit = int(m);
            set(t, quote!(tensions[#m_lit]), format!("tension_{name}"));
        }
        let components = ["fx", "fy", "fz", "mx", "my", "mz"];
        for (s, line) in eqs.inputs.lines.iter().enumerate() {
            let s_lit = int(s);
            for (c, component) in components.iter().enumerate() {
                let c_lit = int(c);
                set(
                    line[c],
                    quote!(lines[#s_lit][#c_lit]),
                    format!("line{s}_{component}"),
                );
            }
        }
        InputNames { vars }
    }
}

impl Bindings for InputNames {
    fn read(&self, v: Var) -> TokenStream {
        self.vars[v.0 as usize].0.clone()
    }
    fn local_name(&self, v: Var) -> String {
        let name = &self.vars[v.0 as usize].1;
        ident(name).to_string()
    }
}
