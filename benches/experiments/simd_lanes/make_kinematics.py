#!/usr/bin/env python3
"""Writes src/kin.rs: generated kudo2seg `kinematics` and `accelerations_from_kinematics` (the
derivative's two generated stages) with every f64 replaced by `Lanes`.

The generated function is straight-line code: `let t = a op b;`, float literals, `.sqrt()`,
`runtime::trig::sin_cos([...])` and in-range tests `if lo <= x && x <= hi { 1.0 } else { 0.0 }`.
Each becomes its lane form; nothing else changes, so the lanes compute what the scalar function
computes, candidate by candidate.
"""
import pathlib, re

here = pathlib.Path(__file__).resolve().parent
source = (here / "../../../generated/src/kudo2seg.rs").read_text()


def function(name):
    start = source.index(f"pub fn {name}(")
    end = source.index("\n}\n", start) + 3
    return source[start:end]


def lanes(body, name):
    # The signature: every f64 array becomes a Lanes array, and the function gets a new name.
    head, rest = body.split(") {", 1)
    head = head.replace(f"pub fn {name}(", f"#[inline(never)]\npub fn {name}_lanes(")
    head = head.replace("f64", "Lanes")
    body = head + ") {" + rest
    body = body.replace("runtime::trig::sin_cos(", "sin_cos_lanes(")
    in_range = re.compile(
        r"if (\(?-?[\d.e+-]+\)?) <= (\w+)\s*&&\s*(\w+) <= (\(?-?[\d.e+-]+\)?)\s*"
        r"\{\s*1\.0\s*\}\s*else\s*\{\s*0\.0\s*\}", re.S)
    body = in_range.sub(lambda m: f"in_range({m.group(2)}, {m.group(1)}, {m.group(4)})", body)
    literal = re.compile(r"(?<![\w.\[])(\d+\.\d+(?:e[-+]?\d+)?|\d+e[-+]?\d+)(?![\w.])")
    return literal.sub(lambda m: f"Lanes::splat({m.group(1)})", body)


body = "\n".join(lanes(function(n), n) for n in ["kinematics", "accelerations_from_kinematics"])
consts = "".join(
    re.search(rf"pub const {name}: usize = \d+;", source).group(0) + "\n"
    for name in [
        "N_Q", "N_MUSCLES", "N_MUSCLE_SEGMENTS", "N_CONTACTS", "N_SHARED", "N_FORCE_POINTS"])
header = ("//! Written by make_kinematics.py from generated/src/kudo2seg.rs. Do not edit.\n"
          "#![allow(clippy::all, unused_variables, non_snake_case, unused_parens)]\n"
          "use crate::lanes::{in_range, sin_cos_lanes, Lanes};\n" + consts)
(here / "src/kin.rs").write_text(header + body)
print("wrote", here / "src/kin.rs")
