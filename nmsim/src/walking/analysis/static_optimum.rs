//! What a walk's motion costs at the least activation: static optimisation of the muscle
//! activations along a simulated walk (`nmsim static-opt`), priced with the objective's energy
//! model.
//!
//! At every sample of the objective's energy window (right toe-off to the last step's toe-off)
//! the walk's muscles exert generalised forces `τ_k = Σ_m F_m r_mk(q)` about the joints (the
//! coordinates below the pelvis's six), with the walk's tendon forces `F_m` and its model's
//! moment arms. A model (the walk's own, or a variant with other muscle paths) produces the
//! same `τ` with the least `Σ a²`, `0.01 ≤ a ≤ 1`
//! ([`runtime::musculoskeletal::standing::bounded_least_norm`]), each muscle pulling
//! `a·F_max·F_isom(L_CE)·F_V(V_CE)·cos α` plus its passive force along its path, at the walk's
//! fibre length and speed where the muscle and its path are the walk's, and at rigid-tendon
//! ones (`L_CE cos α = L_MTU − L_slack`, `V_CE = L̇_MTU / cos α`) where the model changed them.
//! Both the walk's own activations and the optimum are priced the same way (Umberger et al.
//! 2003, [`muscle_power`], the stimulation equal to the activation, the fibre state as above),
//! over the same window and distance as the objective's energy term, by its trapezoid
//! ([`runtime::walking::objective::window_trapezoid`]) on the output rows (the objective
//! itself integrates over the integrator's steps as well; the rows suffice for a comparison
//! of two activation patterns priced alike, and the walk's own row-sampled figure is printed
//! beside the objective's), so their difference is what co-contraction costs that the motion
//! does not need.
//!
//! A floor, not a stimulation: static optimisation ignores activation dynamics (55/65 ms) and
//! the tendons' elasticity over time, and the thesis's rectangular pulses cannot follow the
//! optimum's activation patterns.

use super::plot::{draw_panels, Curve, Panel, REFERENCE, SIMULATION, SMALL_PANEL};
use crate::walking::WalkRecord;
use runtime::muscle::energy::{energy_per_metre, muscle_power, with_energy_masses, EnergyParams};
use runtime::muscle::hill::{
    ce_force_from_velocity, isometric_force_factor, parallel_elastic_force, Contraction,
};
use runtime::muscle::{evaluate_at, MuscleParams, MuscleState};
use runtime::musculoskeletal::standing::bounded_least_norm;
use runtime::system::System;
use runtime::walking::objective::window_trapezoid;
use std::path::Path;

/// A sample counts as met when every joint's moment is within this (N·m).
pub const MET_TOLERANCE_NM: f64 = 1.0;
/// Bounds of the activations.
const A_MIN: f64 = runtime::muscle::ACTIVATION_MIN;

/// Energy per metre of one set of activations, J/(kg·m), and its mean `Σa²` over the window.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Cost {
    pub activation_maintenance: f64,
    pub muscles: f64,
    pub gross: f64,
    pub mean_sum_a2: f64,
}

/// The static optimum of one model along a walk.
#[derive(Clone, Debug)]
pub struct StaticOptimum {
    pub model: String,
    /// The samples of the window (s).
    pub times: Vec<f64>,
    /// Optimal activations per sample, per muscle.
    pub activations: Vec<Vec<f64>>,
    /// The walk's own activations per sample, per muscle.
    pub walk_activations: Vec<Vec<f64>>,
    /// Muscles on rigid tendons (their path or parameters differ from the walk's model).
    pub rigid_tendon: Vec<String>,
    /// Samples where some joint's moment was missed by more than [`MET_TOLERANCE_NM`].
    pub samples_missed: usize,
    /// The largest miss of any joint at any sample (N·m).
    pub largest_miss_nm: f64,
    /// How well the force model reproduces the walk: RMS over samples and joints of the
    /// moments of the walk's own activations in it minus the walk's joint moments (N·m), and
    /// the RMS of those joint moments. On the walk's own model the difference is the model's
    /// linearisation (force proportional to activation at the walk's fibre state, the
    /// force-velocity curve of full activation).
    pub walk_moment_error_rms_nm: f64,
    pub joint_moment_rms_nm: f64,
    pub walk: Cost,
    pub optimum: Cost,
    /// Per muscle: the walk's and the optimum's energy (J/(kg·m)).
    pub per_muscle: Vec<(String, f64, f64)>,
    pub window_end_s: f64,
    pub distance_m: f64,
}

/// One muscle's fibre at a sample: length, speed, active capacity at full activation and
/// passive force, both along the path.
struct Fibre {
    l_ce: f64,
    v_ce: f64,
    capacity: f64,
    passive: f64,
}

fn fibre(p: &MuscleParams, l_ce: f64, v_ce: f64) -> Fibre {
    let cos = p.pennation.cos();
    Fibre {
        l_ce,
        v_ce,
        capacity: ce_force_from_velocity(p, 1.0, l_ce, v_ce).max(0.0) * cos,
        passive: parallel_elastic_force(p, l_ce) * cos,
    }
}

/// Muscle power (W) at activation `a` (stimulation `a`) on `fibres`: per muscle into `out`,
/// and the activation-maintenance heat summed over the muscles as the return value.
fn powers(
    params: &[MuscleParams],
    e: &EnergyParams,
    fibres: &[Fibre],
    a: &[f64],
    out: &mut [f64],
) -> f64 {
    let mut activation_maintenance = 0.0;
    for (((p, f), &a), o) in params.iter().zip(fibres).zip(a).zip(out.iter_mut()) {
        let c = Contraction {
            v_ce: f.v_ce,
            tendon_force: a * f.capacity + f.passive,
            ce_force: a * f.capacity / p.pennation.cos(),
            pee_force: f.passive / p.pennation.cos(),
            f_isom: isometric_force_factor(p, f.l_ce),
        };
        let w = muscle_power(p, e, a, a, f.l_ce, &c);
        activation_maintenance += w.activation_maintenance;
        *o = w.total();
    }
    activation_maintenance
}

/// Static optimisation of `sys` (the walk's model or one with the same coordinates and
/// muscles) along `rec`'s energy window.
pub fn analyse(rec: &WalkRecord, sys: &'static dyn System) -> anyhow::Result<StaticOptimum> {
    let walk_sys = rec.sys;
    if sys.coordinate_names() != walk_sys.coordinate_names()
        || sys.muscle_names() != walk_sys.muscle_names()
    {
        anyhow::bail!(
            "model `{}` has other coordinates or muscles than the walk's `{}`",
            sys.name(),
            walk_sys.name()
        );
    }
    let (n, m) = (rec.layout.n_q, rec.layout.n_muscle);
    let (t_end, distance) = (rec.terms.t_end, rec.terms.distance);
    if rec.len() < 2 || distance.is_nan() || distance <= 0.0 {
        anyhow::bail!(
            "the walk has no energy window (no forward travel over {} samples)",
            rec.len()
        );
    }
    let times = &rec.times;
    let k_end = times.partition_point(|&t| t < t_end).min(times.len() - 1);
    let params = with_energy_masses(sys.muscle_params());
    let walk_params = with_energy_masses(walk_sys.muscle_params());
    let walk_cos: Vec<f64> = walk_params.iter().map(|p| p.pennation.cos()).collect();
    let energy = EnergyParams::default();
    let joints: Vec<usize> = (6..n).collect();
    let rows = joints.len();
    // A variant needs its own paths and arms beside the walk's; the walk's own model does not.
    let variant = sys.name() != walk_sys.name();
    let segments = sys.muscle_segments().max(walk_sys.muscle_segments());
    let (mut arms_walk, mut arms) = (vec![0.0; m * n], vec![0.0; m * n]);
    let (mut len, mut spd) = (vec![0.0; m], vec![0.0; m]);
    let (mut len_walk, mut spd_walk) = (vec![0.0; m], vec![0.0; m]);
    let mut lines = vec![[0.0; 6]; segments];
    let same: Vec<bool> = (0..m).map(|i| params[i] == walk_params[i]).collect();
    let mut rigid = vec![false; m];
    let mut out = StaticOptimum {
        model: sys.name().to_string(),
        times: Vec::new(),
        activations: Vec::new(),
        walk_activations: Vec::new(),
        rigid_tendon: Vec::new(),
        samples_missed: 0,
        largest_miss_nm: 0.0,
        walk_moment_error_rms_nm: 0.0,
        joint_moment_rms_nm: 0.0,
        walk: Cost::default(),
        optimum: Cost::default(),
        per_muscle: Vec::new(),
        window_end_s: t_end,
        distance_m: distance,
    };
    let (mut err_sq, mut tau_sq, mut count) = (0.0, 0.0, 0usize);
    // Per sample: the fibres, the optimum and both sets' powers, in sample order (the
    // trapezoid asks for each sample once, in order).
    let mut rate = |k: usize, rates: &mut [f64]| {
        let x = &rec.states[k];
        let (q, u) = (&x[..n], &x[n..2 * n]);
        walk_sys.moment_arms(q, &mut arms_walk);
        walk_sys.muscle_paths(
            q,
            u,
            &mut len_walk,
            &mut spd_walk,
            &mut lines[..walk_sys.muscle_segments()],
        );
        if variant {
            sys.moment_arms(q, &mut arms);
            sys.muscle_paths(
                q,
                u,
                &mut len,
                &mut spd,
                &mut lines[..sys.muscle_segments()],
            );
        } else {
            arms.copy_from_slice(&arms_walk);
            len.copy_from_slice(&len_walk);
            spd.copy_from_slice(&spd_walk);
        }
        let fibres: Vec<Fibre> = (0..m)
            .map(|i| {
                if same[i] && (len[i] - len_walk[i]).abs() < 1e-9 {
                    let state = MuscleState {
                        activation: x[2 * n + i],
                        l_ce: x[2 * n + m + i],
                    };
                    let o = evaluate_at(&params[i], walk_cos[i], &state, rec.stim[k][i], len[i]);
                    fibre(&params[i], state.l_ce, o.contraction.v_ce)
                } else {
                    rigid[i] = true;
                    let cos = params[i].pennation.cos();
                    let l_ce = ((len[i] - params[i].l_slack) / cos).max(1e-3 * params[i].l_ce_opt);
                    fibre(&params[i], l_ce, spd[i] / cos)
                }
            })
            .collect();
        // The walk's joint moments τ; C a = d = τ − the passive forces' moments.
        let mut c = vec![0.0; rows * m];
        let mut tau = vec![0.0; rows];
        let mut d = vec![0.0; rows];
        for (r, &j) in joints.iter().enumerate() {
            for i in 0..m {
                tau[r] += rec.tensions[k][i] * arms_walk[i * n + j];
                d[r] -= fibres[i].passive * arms[i * n + j];
                c[r * m + i] = fibres[i].capacity * arms[i * n + j];
            }
            d[r] += tau[r];
        }
        let a = bounded_least_norm(&c, &d, rows, A_MIN, 1.0);
        let miss = (0..rows)
            .map(|r| ((0..m).map(|i| c[r * m + i] * a[i]).sum::<f64>() - d[r]).abs())
            .fold(0.0f64, f64::max);
        out.largest_miss_nm = out.largest_miss_nm.max(miss);
        if miss > MET_TOLERANCE_NM {
            out.samples_missed += 1;
        }
        let walk_a = &x[2 * n..2 * n + m];
        for (r, tau) in tau.iter().enumerate() {
            let linear: f64 = (0..m).map(|i| c[r * m + i] * walk_a[i]).sum::<f64>() - d[r];
            err_sq += linear * linear;
            tau_sq += tau * tau;
            count += 1;
        }
        let (walk_p, rest) = rates.split_at_mut(m);
        let (opt_p, rest) = rest.split_at_mut(m);
        rest[2] = powers(&params, &energy, &fibres, walk_a, walk_p);
        rest[3] = powers(&params, &energy, &fibres, &a, opt_p);
        rest[0] = walk_a.iter().map(|v| v * v).sum();
        rest[1] = a.iter().map(|v| v * v).sum();
        out.times.push(times[k]);
        out.activations.push(a);
        out.walk_activations.push(walk_a.to_vec());
    };
    let mut joules = vec![0.0; 2 * m + 4];
    window_trapezoid(times, k_end, t_end, &mut rate, &mut joules);
    out.walk_moment_error_rms_nm = (err_sq / count.max(1) as f64).sqrt();
    out.joint_moment_rms_nm = (tau_sq / count.max(1) as f64).sqrt();
    let body_mass = rec.trajectory.body_mass;
    let per_metre = |j: f64| energy_per_metre(j, body_mass, distance).unwrap_or(f64::NAN);
    let basal = per_metre(rec.terms.energy.basal);
    let span = t_end - times[0];
    let cost = |muscles: &[f64], a2: f64, am: f64| {
        let total = per_metre(muscles.iter().sum());
        Cost {
            activation_maintenance: per_metre(am),
            muscles: total,
            gross: total + basal,
            mean_sum_a2: a2 / span,
        }
    };
    out.walk = cost(&joules[..m], joules[2 * m], joules[2 * m + 2]);
    out.optimum = cost(&joules[m..2 * m], joules[2 * m + 1], joules[2 * m + 3]);
    out.per_muscle = sys
        .muscle_names()
        .iter()
        .enumerate()
        .map(|(i, name)| {
            (
                name.to_string(),
                per_metre(joules[i]),
                per_metre(joules[m + i]),
            )
        })
        .collect();
    out.rigid_tendon = (0..m)
        .filter(|&i| rigid[i])
        .map(|i| sys.muscle_names()[i].to_string())
        .collect();
    Ok(out)
}

impl StaticOptimum {
    /// The figures as JSON (J/(kg·m), N·m, s).
    pub fn to_json(&self) -> serde_json::Value {
        let cost = |c: &Cost| {
            serde_json::json!({
                "activation_maintenance_heat_j_per_kg_m": c.activation_maintenance,
                "muscles_j_per_kg_m": c.muscles,
                "gross_j_per_kg_m": c.gross,
                "mean_sum_of_squared_activations": c.mean_sum_a2,
            })
        };
        serde_json::json!({
            "model": self.model,
            "samples": self.times.len(),
            "samples_missed": self.samples_missed,
            "met_tolerance_nm": MET_TOLERANCE_NM,
            "largest_miss_nm": self.largest_miss_nm,
            "walk_moment_error_rms_nm": self.walk_moment_error_rms_nm,
            "joint_moment_rms_nm": self.joint_moment_rms_nm,
            "rigid_tendon_muscles": self.rigid_tendon,
            "window_end_s": self.window_end_s,
            "distance_m": self.distance_m,
            "walk": cost(&self.walk),
            "static_optimum": cost(&self.optimum),
            "per_muscle_j_per_kg_m": self.per_muscle.iter().map(|(name, w, o)| {
                serde_json::json!({"muscle": name, "walk": w, "static_optimum": o})
            }).collect::<Vec<_>>(),
        })
    }

    /// `static_optimum_<model>.png` in `dir`: the `shown` muscles that spend the most in the
    /// walk, their activation in the walk against the static optimum's.
    pub fn draw(&self, shown: usize, dir: &Path) -> anyhow::Result<()> {
        let mut ranked: Vec<usize> = (0..self.per_muscle.len()).collect();
        ranked.sort_by(|&a, &b| self.per_muscle[b].1.total_cmp(&self.per_muscle[a].1));
        let panels: Vec<Panel> = ranked
            .iter()
            .take(shown)
            .map(|&i| {
                let (name, walk, optimum) = &self.per_muscle[i];
                let series = |rows: &[Vec<f64>]| rows.iter().map(|r| r[i]).collect::<Vec<_>>();
                Panel {
                    title: format!("{name}: {walk:.2} → {optimum:.2} J/(kg·m)"),
                    x_label: "time (s)".into(),
                    y_label: "activation".into(),
                    curves: vec![
                        Curve::line(
                            "walk",
                            self.times.clone(),
                            series(&self.walk_activations),
                            SIMULATION,
                        ),
                        Curve::line(
                            "static optimum",
                            self.times.clone(),
                            series(&self.activations),
                            REFERENCE,
                        ),
                    ],
                }
            })
            .collect();
        let path = dir.join(format!("static_optimum_{}.png", self.model));
        draw_panels(
            &path,
            &format!(
                "{}: the walk's activations (red) and the least Σa² producing its joint moments (blue)",
                self.model
            ),
            &format!(
                "gross {:.2} → {:.2} J/(kg·m), activation heat {:.2} → {:.2}; window 0–{:.3} s; {} of {} samples missed by over {MET_TOLERANCE_NM} N·m",
                self.walk.gross,
                self.optimum.gross,
                self.walk.activation_maintenance,
                self.optimum.activation_maintenance,
                self.window_end_s,
                self.samples_missed,
                self.times.len()
            ),
            &panels,
            4,
            SMALL_PANEL,
        )
    }
}
