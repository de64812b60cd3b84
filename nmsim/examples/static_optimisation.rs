//! What a walk's motion costs at the least activation: static optimisation of the muscle
//! activations along a simulated walk, and the energy per metre they would spend. `cargo run
//! --release -p nmsim --example static_optimisation -- DIR [MODEL ...]` with `DIR` the output
//! folder of `nmsim walk` (its `states.sto`, `forces.sto`, `activations.sto`, `summary.json`).
//! Each MODEL's optimal activations are written to `DIR/static_optimum_<MODEL>.csv` (time, then
//! one column per muscle).
//!
//! At every sample of the analysis window (right toe-off to the third step's toe-off, as the
//! walk's energy figure) the muscles' generalised forces about the joints (the 18 coordinates
//! below the pelvis's six) of the simulated walk, `τ = Σ_m F_m r_m(q)` with the walk's own tendon
//! forces and moment arms, are produced again by each MODEL (default: the walk's model) with
//! the least `Σ a²` (`runtime::musculoskeletal::standing::bounded_least_norm`, `0.01 ≤ a ≤ 1`),
//! every muscle with force `a·F_max·F_isom(L_CE)·F_V(V_CE)·cos α` plus its passive force along
//! the path, at the walk's own fibre length and speed (`<muscle>.fiber_length` of
//! `states.sto`, its speed by central differences) where the muscle and its path are the
//! walk's, and at rigid-tendon ones (`L_CE cos α = L_MTU − L_slack`, `V_CE = L̇_MTU / cos α`)
//! where MODEL changed them.
//! The same energy model as the objective (Umberger et al. 2003, `muscle_power` with the
//! stimulation equal to the activation) prices both the walk's own activations and the
//! optimal ones on that kinematics, so the ratio says how much of the walk's energy is
//! co-contraction the motion does not need. A model other than the walk's (e.g. `kudo2seg_hip`
//! for a `kudo2seg` walk) asks what the same motion would cost with its muscles.
//!
//! A diagnostic for the energy target of the walking optimisation (BENCHMARKS.md and the
//! closing notes quote it), not part of the objective: static optimisation ignores activation
//! dynamics and the tendons' elasticity, and `Σ a²` is not the energy.

use runtime::muscle::energy::{muscle_power, EnergyParams};
use runtime::muscle::hill::{
    ce_force_from_velocity, isometric_force_factor, parallel_elastic_force, Contraction,
};
use runtime::musculoskeletal::standing::bounded_least_norm;
use runtime::system::System;

/// Columns of an OpenSim storage file after its header: names and rows.
fn read_storage(path: &std::path::Path) -> Result<(Vec<String>, Vec<Vec<f64>>), String> {
    let name = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{name}: {e}"))?;
    let mut lines = text.lines();
    for line in lines.by_ref() {
        if line.trim() == "endheader" {
            break;
        }
    }
    let names: Vec<String> = lines
        .next()
        .ok_or(format!("{name}: no column names after `endheader`"))?
        .split('\t')
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let row: Result<Vec<f64>, _> = line.split('\t').map(str::parse::<f64>).collect();
        let row = row.map_err(|e| format!("{name}: data row {}: {e}", i + 1))?;
        if row.len() != names.len() {
            return Err(format!(
                "{name}: data row {} has {} values",
                i + 1,
                row.len()
            ));
        }
        rows.push(row);
    }
    Ok((names, rows))
}

fn columns(names: &[String], wanted: &[String], file: &str) -> Result<Vec<usize>, String> {
    wanted
        .iter()
        .map(|w| {
            names
                .iter()
                .position(|n| n == w)
                .ok_or(format!("{file}: no column `{w}`"))
        })
        .collect()
}

/// One muscle's fibre state: CE length and speed, its active capacity along the path at full
/// activation and its passive force along the path.
struct Fibre {
    l_ce: f64,
    v_ce: f64,
    capacity: f64,
    passive: f64,
}

fn fibre(p: &runtime::muscle::MuscleParams, l_ce: f64, v_ce: f64) -> Fibre {
    let cos = p.pennation.cos();
    let capacity = ce_force_from_velocity(p, 1.0, l_ce, v_ce).max(0.0) * cos;
    let passive = parallel_elastic_force(p, l_ce) * cos;
    Fibre {
        l_ce,
        v_ce,
        capacity,
        passive,
    }
}

/// [`fibre`] with a rigid tendon: `L_CE cos α = L_MTU − L_slack`, `V_CE = L̇_MTU / cos α`.
fn rigid_tendon(p: &runtime::muscle::MuscleParams, l_mtu: f64, v_mtu: f64) -> Fibre {
    let cos = p.pennation.cos();
    fibre(
        p,
        ((l_mtu - p.l_slack) / cos).max(1e-3 * p.l_ce_opt),
        v_mtu / cos,
    )
}

/// Muscle energy (J) of one sample interval `dt` with activations `a` on rigid-tendon states.
fn energy(
    params: &[runtime::muscle::MuscleParams],
    e: &EnergyParams,
    states: &[Fibre],
    a: &[f64],
    dt: f64,
) -> [f64; 3] {
    let mut out = [0.0; 3];
    for ((p, s), &a) in params.iter().zip(states).zip(a) {
        let c = Contraction {
            v_ce: s.v_ce,
            tendon_force: 0.0,
            ce_force: a * s.capacity / p.pennation.cos(),
            pee_force: s.passive,
            f_isom: isometric_force_factor(p, s.l_ce),
        };
        let w = muscle_power(p, e, a, a, s.l_ce, &c);
        out[0] += w.activation_maintenance * dt;
        out[1] += w.total() * dt;
        out[2] += a * a * dt;
    }
    out
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(dir) = args.first().map(std::path::PathBuf::from) else {
        return Err("usage: static_optimisation WALK_DIR [MODEL ...]".into());
    };
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("summary.json"))
            .map_err(|e| format!("{}: {e}", dir.join("summary.json").display()))?,
    )
    .map_err(|e| format!("summary.json: {e}"))?;
    let walk_model = summary["model"]
        .as_str()
        .ok_or("summary.json: no `model`")?;
    let energy_block = &summary["energy_by_muscle"];
    let window_end = energy_block["window_end_s"]
        .as_f64()
        .ok_or("summary.json: no energy window")?;
    let distance = energy_block["distance_m"]
        .as_f64()
        .ok_or("summary.json: no energy distance")?;
    let walk_sys = generated::find(walk_model).ok_or(format!("no model `{walk_model}`"))?;
    let models: Vec<&'static dyn System> = if args.len() > 1 {
        args[1..]
            .iter()
            .map(|m| generated::find(m).ok_or(format!("no generated model `{m}`")))
            .collect::<Result<_, _>>()?
    } else {
        vec![walk_sys]
    };
    let (n, muscles) = (walk_sys.n_q(), walk_sys.muscle_names());
    let n_m = muscles.len();
    let coords: Vec<String> = walk_sys
        .coordinate_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    let speeds: Vec<String> = coords.iter().map(|c| format!("{c}_u")).collect();
    let force_names: Vec<String> = muscles
        .iter()
        .map(|m| format!("{m}.tendon_force"))
        .collect();
    let act_names: Vec<String> = muscles.iter().map(|m| format!("{m}.activation")).collect();
    let fibre_names: Vec<String> = muscles
        .iter()
        .map(|m| format!("{m}.fiber_length"))
        .collect();
    let (sn, states) = read_storage(&dir.join("states.sto"))?;
    let (fnames, forces) = read_storage(&dir.join("forces.sto"))?;
    let (an, activations) = read_storage(&dir.join("activations.sto"))?;
    let (qc, uc) = (
        columns(&sn, &coords, "states.sto")?,
        columns(&sn, &speeds, "states.sto")?,
    );
    let fc = columns(&fnames, &force_names, "forces.sto")?;
    let lc = columns(&sn, &fibre_names, "states.sto")?;
    let ac = columns(&an, &act_names, "activations.sto")?;
    let e = EnergyParams::default();
    let joints: Vec<usize> = (6..n).collect();
    let rows = joints.len();
    let body_mass = walk_sys.total_mass();
    let per_metre = |j: f64| j / (body_mass * distance);

    println!(
        "walk: `{}` on {walk_model}, window 0 to {window_end:.3} s, {distance:.3} m, {body_mass:.1} kg",
        dir.display()
    );
    for sys in models {
        if sys.coordinate_names() != walk_sys.coordinate_names() || sys.muscle_names() != muscles {
            return Err(format!("`{}` has other coordinates or muscles", sys.name()));
        }
        let params = sys.muscle_params();
        let segs = sys.muscle_segments();
        let (mut arms_walk, mut arms) = (vec![0.0; n_m * n], vec![0.0; n_m * n]);
        let (mut len, mut spd, mut lines) = (vec![0.0; n_m], vec![0.0; n_m], vec![[0.0; 6]; segs]);
        let (mut len_walk, mut spd_walk) = (vec![0.0; n_m], vec![0.0; n_m]);
        let walk_params = walk_sys.muscle_params();
        let (mut rigid, mut changed) = (0, Vec::new());
        let (mut own, mut optimal) = ([0.0; 3], [0.0; 3]);
        let (mut samples, mut infeasible, mut worst) = (0, 0, 0.0f64);
        let mut table = format!("time,{}\n", muscles.join(","));
        for (row, ((s, f), act)) in states.iter().zip(&forces).zip(&activations).enumerate() {
            let t = s[0];
            if t >= window_end {
                break;
            }
            let dt = (window_end - t).min(states[1][0] - states[0][0]);
            let q: Vec<f64> = qc.iter().map(|&c| s[c]).collect();
            let u: Vec<f64> = uc.iter().map(|&c| s[c]).collect();
            walk_sys.moment_arms(&q, &mut arms_walk);
            sys.moment_arms(&q, &mut arms);
            sys.muscle_paths(&q, &u, &mut len, &mut spd, &mut lines);
            walk_sys.muscle_paths(&q, &u, &mut len_walk, &mut spd_walk, &mut lines);
            let (prev, next) = (row.saturating_sub(1), (row + 1).min(states.len() - 1));
            let span = states[next][0] - states[prev][0];
            let rt: Vec<Fibre> = (0..n_m)
                .map(|m| {
                    let same = params[m] == walk_params[m] && (len[m] - len_walk[m]).abs() < 1e-9;
                    if same {
                        let l = s[lc[m]];
                        let v = (states[next][lc[m]] - states[prev][lc[m]]) / span;
                        fibre(&params[m], l, v)
                    } else {
                        if row == 0 {
                            rigid += 1;
                            changed.push(muscles[m]);
                        }
                        rigid_tendon(&params[m], len[m], spd[m])
                    }
                })
                .collect();
            // τ of the walk; C a = τ − passive with C = r·capacity.
            let mut c = vec![0.0; rows * n_m];
            let mut d = vec![0.0; rows];
            for (r, &k) in joints.iter().enumerate() {
                for m in 0..n_m {
                    d[r] += f[fc[m]] * arms_walk[m * n + k] - rt[m].passive * arms[m * n + k];
                    c[r * n_m + m] = rt[m].capacity * arms[m * n + k];
                }
            }
            let a = bounded_least_norm(&c, &d, rows, 0.01, 1.0);
            let residual = (0..rows)
                .map(|r| (0..n_m).map(|m| c[r * n_m + m] * a[m]).sum::<f64>() - d[r])
                .fold(0.0f64, |w, x| w.max(x.abs()));
            worst = worst.max(residual);
            if residual > 1.0 {
                infeasible += 1;
            }
            samples += 1;
            table.push_str(&format!("{t}"));
            for v in &a {
                table.push_str(&format!(",{v}"));
            }
            table.push('\n');
            let walk_a: Vec<f64> = ac.iter().map(|&i| act[i]).collect();
            let o = energy(params, &e, &rt, &walk_a, dt);
            let p = energy(params, &e, &rt, &a, dt);
            for i in 0..3 {
                own[i] += o[i];
                optimal[i] += p[i];
            }
        }
        let basal = per_metre(e.basal_rate * body_mass * window_end);
        let out = dir.join(format!("static_optimum_{}.csv", sys.name()));
        std::fs::write(&out, table).map_err(|e| format!("{}: {e}", out.display()))?;
        println!(
            "{}: {samples} samples, {infeasible} where the joint moments could not be met within 1 N·m (largest miss {worst:.1} N·m); {rigid} muscles on rigid tendons {changed:?}",
            sys.name()
        );
        println!(
            "  the walk's own activations:                     activation heat {:.2}, muscles {:.2}, gross {:.2} J/(kg·m); mean Σa² {:.2}",
            per_metre(own[0]),
            per_metre(own[1]),
            per_metre(own[1]) + basal,
            own[2] / window_end
        );
        println!(
            "  static optimum (least Σa²):                   activation heat {:.2}, muscles {:.2}, gross {:.2} J/(kg·m); mean Σa² {:.2}",
            per_metre(optimal[0]),
            per_metre(optimal[1]),
            per_metre(optimal[1]) + basal,
            optimal[2] / window_end
        );
    }
    Ok(())
}
