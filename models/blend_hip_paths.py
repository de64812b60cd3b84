"""Write a kudo2seg variant whose lumped hip muscles are part of the way to kudo2seg_hip's paths.

Usage: python3 models/blend_hip_paths.py LAMBDA NAME   (from the repository root; Python 3.11+)
writes models/NAME.toml: GMAXI, GMEDI, GMINI and ADDMA (both sides) with every path point,
L_CEopt, L_slack and pennation (1 - LAMBDA) * kudo2seg.toml's + LAMBDA * kudo2seg_hip.toml's,
the rest kudo2seg's through `extends`. Then `cargo xtask codegen`. A homotopy from the thesis's
hip muscles to the corrected ones (models/README.md, "kudo2seg_hip"): kudo2seg_hip10 is LAMBDA 0.1.
"""
import os
import sys
import tomllib

HERE = os.path.dirname(os.path.abspath(__file__))
if len(sys.argv) != 3 or not 0.0 < float(sys.argv[1]) < 1.0:
    sys.exit("usage: python3 models/blend_hip_paths.py LAMBDA NAME   (0 < LAMBDA < 1)")
lam, name = float(sys.argv[1]), sys.argv[2]


def load(file):
    with open(os.path.join(HERE, file), 'rb') as f:
        return tomllib.load(f)


base = load('kudo2seg.toml')
hip = load('kudo2seg_hip.toml')
bm = {m['name']: m for m in base['muscles']}
out = []
pct = round(lam*100)
out.append(f"""# {name}: kudo2seg with its four lumped hip muscles (GMAXI, GMEDI, GMINI, ADDMA, both sides)
# {pct} % of the way from appendix F's paths (kudo2seg.toml) to the re-pathed ones of
# kudo2seg_hip.toml: every path point, L_CEopt, L_slack and pennation is
# (1 - {lam}) * kudo2seg's + {lam} * kudo2seg_hip's (the two files have the same points on the
# same bodies). A step of a homotopy from the thesis's model, on which the bundled gait walks,
# to the corrected hips, on which no gait has been found (models/README.md, "kudo2seg_hip").
# Written by models/blend_hip_paths.py from the two files; F_max, %FT and mass are the same in both.
extends = "kudo2seg.toml"

[model]
name = "{name}"
description = "kudo2seg with GMAXI, GMEDI, GMINI, ADDMA {pct} % of the way to kudo2seg_hip's paths"
""")
def f(x): return repr(round(x, 6))
for m in hip['muscles']:
    b = bm[m['name']]
    assert len(b['path']) == len(m['path'])
    for k in ('fmax','fast_twitch','mass'):
        assert b[k] == m[k], (m['name'], k)
    s = f"\n[[muscles]]\nname = \"{m['name']}\"\nfmax = {b['fmax']}\n"
    for k in ('optimal_fiber_length','tendon_slack_length','pennation_deg'):
        s += f"{k} = {f((1-lam)*b[k] + lam*m[k])}\n"
    s += f"fast_twitch = {b['fast_twitch']}\nmass = {b['mass']}\npath = [\n"
    for pb, ph in zip(b['path'], m['path']):
        assert pb['body'] == ph['body']
        pos = ', '.join(f((1-lam)*x + lam*y) for x, y in zip(pb['position'], ph['position']))
        s += f"  {{ body = \"{pb['body']}\", position = [{pos}] }},\n"
    s += "]\n"
    out.append(s)
with open(os.path.join(HERE, f'{name}.toml'), 'w') as f:
    f.write(''.join(out))
