#!/usr/bin/env python3
"""Scale the amplitudes of a thesis-form stimulation and walk each variant.

The experiment of docs/optimize.md ("The bundled runs", "Less co-contraction"): the bundled
best with the amplitudes of a muscle group multiplied by a factor (rounded to the form's
resolution, 0.001), each simulated by `nmsim walk` with the bundled run's configuration.

    cargo build --release -p nmsim
    python3 optimizations/scale_amplitudes.py [--out /tmp/scale]

Prints one line per variant: steps, fall, J, RMS_ang, gross energy, speed, lowest pelvis.
"""
import argparse
import csv
import json
import pathlib
import subprocess

RUN = "optimizations/kudo2seg-thesis-fast4"
GROUPS = {
    "hip": ["GMAXI", "GMEDI", "ADDMA", "ADDBR", "ADDLO"],
    "hip+soleus": ["GMAXI", "GMEDI", "ADDMA", "ADDBR", "ADDLO", "SOLEU"],
    "all": None,
}
FACTORS = [0.95, 0.9, 0.8, 0.7, 0.6]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="/tmp/scale-amplitudes")
    ap.add_argument("--nmsim", default="target/release/nmsim")
    args = ap.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    lines = pathlib.Path(f"{RUN}/run/best_stimulation.csv").read_text().splitlines()
    comments = [l for l in lines if l.startswith("#")]
    rows = list(csv.reader(l for l in lines if not l.startswith("#")))
    header, body = rows[0], rows[1:]
    for name, group in GROUPS.items():
        for factor in FACTORS:
            tag = f"{name}-{factor}"
            stim = out / f"{tag}.csv"
            with stim.open("w", newline="") as f:
                f.write("\n".join(comments) + "\n")
                w = csv.writer(f, lineterminator="\n")
                w.writerow(header)
                for muscle, onset, offset, amplitude in body:
                    base = muscle[:-2] if muscle.endswith("_r") else muscle
                    a = float(amplitude)
                    if group is None or base in group:
                        a = round(a * factor, 3)
                    w.writerow([muscle, onset, offset, f"{a:.3f}"])
            walk = out / tag
            subprocess.run(
                [args.nmsim, "walk", "--stim", str(stim), "--config", f"{RUN}/config.toml",
                 "--out", str(walk)],
                check=True, capture_output=True,
            )
            s = json.loads((walk / "summary.json").read_text())
            print(
                f"{tag:16} steps {s['n_steps']} fell {s['fell']!s:5} J {s['objective']:8.3f} "
                f"RMS_ang {s['rms_ang_deg']:5.2f} gross {s['energy_j_per_kg_m']:5.2f} "
                f"speed {s['speed_m_s']:.2f} min pelvis {s['min_pelvis_height_m']:.3f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
