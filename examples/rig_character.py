#!/usr/bin/env python3
"""`bbw rig` from Python on the procedural character, and a picture of it posed.

    PYTHONPATH=build/release/python /usr/bin/python3 examples/rig_character.py \
        [--spacing 0.0095] [--elements 0] [-o character.png] [--glb rigged.glb]

Writes the procedural test character (a messy humanoid: 56 joints, separate eyes, teeth,
a floating hat, open hair cards, a flipped overlapping belt) as a glb, rigs it with
bbw.rig (the whole `bbw rig` command: read, domain, solve, write; progress printed), lists
the adaptations, reads the written glb back, poses it through glTF's own skinning
(bbw.gltf_skinning_transforms + linear blend skinning with the stored 4 influences), and
writes a picture: rest and posed, coloured by the blended joint colours.
"""
import argparse
import os
import sys
import tempfile

import numpy as np

import bbw

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--spacing", type=float, default=0.0095, help="the body's grid spacing")
ap.add_argument("--elements", type=int, default=0, help="domain tets (0: the library's default)")
ap.add_argument("-o", "--output", default="character.png")
ap.add_argument("--glb", default="", help="keep the rigged glb here")
a = ap.parse_args()

tmp = tempfile.mkdtemp(prefix="bbw-rig-example-")
src = os.path.join(tmp, "character.glb")
out = a.glb or os.path.join(tmp, "rigged.glb")
print(bbw.write_character_gltf(src, spacing=a.spacing))
last = [-1.0]


def progress(fraction, stage):
    if abs(fraction - last[0]) >= 0.25 or fraction == 1.0:
        last[0] = fraction
        print(f"  {100 * fraction:3.0f}% {stage}", file=sys.stderr)


r = bbw.rig(src, out, exclude_joints=["root"], target_elements=a.elements, progress=progress)
print(r["brief"])
kinds = {}
for x in r["adaptations"]:
    kinds[x["kind"]] = kinds.get(x["kind"], 0) + 1
print("adaptations:", ", ".join(f"{k} x{n}" for k, n in sorted(kinds.items())))
if not r["ok"]:
    sys.exit(f"not certified: {r['status']}")

# Posed as a glTF viewer would: the stored influences, the joints' skinning transforms.
rig = bbw.read_gltf_rig(out)
s = lambda t: (np.sin(t / 2), np.cos(t / 2))  # noqa: E731  half angles
rot = {"LeftArm": (0, 0, *s(0.9)), "RightForeArm": (0, s(1.2)[0], 0, s(1.2)[1]),
       "Head": (0, s(0.5)[0], 0, s(0.5)[1]), "LeftUpLeg": (s(-0.6)[0], 0, 0, s(-0.6)[1]),
       "LeftLeg": (s(0.8)[0], 0, 0, s(0.8)[1])}
T = bbw.gltf_skinning_transforms(rig, rot)
palette = bbw.handle_colors(len(rig.joints))
Vs, Us, Cs, Fs, n = [], [], [], [], 0
for p in rig.parts:
    W = np.zeros((len(p["V"]), len(rig.joints)))
    for k in range(p["J"].shape[1]):
        ok = p["J"][:, k] >= 0
        np.add.at(W, (np.flatnonzero(ok), p["J"][ok, k]), p["W"][ok, k])
    Vs.append(p["V"])
    Us.append(bbw.lbs(p["V"], W, T))
    Cs.append(bbw.blend_colors(W, palette))
    Fs.append(p["F"] + n)
    n += len(p["V"])
V, U, C, F = np.vstack(Vs), np.vstack(Us), np.vstack(Cs), np.vstack(Fs)
view = bbw.fit_view([V, U], 480, 480)
sheet = bbw.contact_sheet([bbw.render_colors(V, F, C, view), bbw.render_colors(U, F, C, view)],
                          ["rest", "posed (glTF skinning)"], 2, False)
bbw.write_png(a.output, sheet)
print(f"wrote {a.output}" + (f" and {out}" if a.glb else ""))
