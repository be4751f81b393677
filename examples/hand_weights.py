#!/usr/bin/env python3
"""Bounded biharmonic weights for the shared hand rig, from Python, and a picture of them.

    PYTHONPATH=build/release/python /usr/bin/python3 examples/hand_weights.py \
        [--data ../shared/data] [-o hand.png]

Reads rigs/hand.mesh (a tet mesh) and rigs/hand.tgf (a skeleton), solves with the
library's default settings (printing progress), checks the KKT certificate, and writes a
picture: the hand's surface coloured by its blended bone colours at rest and posed by
rigs/hand-pose.dmat (linear blend skinning), with the bones drawn, above a sheet of the
first eight weight functions.
"""
import argparse
import os
import sys

import numpy as np

import bbw

here = os.path.dirname(os.path.abspath(__file__))
ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--data", default=os.path.join(here, "..", "..", "shared", "data"))
ap.add_argument("-o", "--output", default="hand.png")
a = ap.parse_args()

rig = bbw.read_rig(os.path.join(a.data, "rigs/hand.mesh"), os.path.join(a.data, "rigs/hand.tgf"))
V, T, H = rig["V"], rig["T"], rig["handles"]
last = [-1.0]


def progress(fraction, stage):
    if fraction - last[0] >= 0.1 or fraction == 1.0:
        last[0] = fraction
        print(f"  {100 * fraction:3.0f}% {stage}", file=sys.stderr)


r = bbw.weights(V, T, rig["b"], rig["bc"], handles=H, progress=progress)
print(r.brief())
if not r.ok:
    sys.exit(f"not certified: {r.status}")
W = r.W

# The boundary surface, at rest and posed.
F = bbw.boundary_faces(T)
pose = bbw.forward_kinematics(H, bbw.read_bone_rotations(os.path.join(a.data, "rigs/hand-pose.dmat"), H))
U = bbw.lbs(V, W, pose)
palette = bbw.handle_colors(W.shape[1])
C = bbw.blend_colors(W, palette)
view = bbw.fit_view([V, U], 512, 512)
rest = bbw.draw_handles(bbw.render_colors(V, F, C, view), H, None, palette, view)
posed = bbw.draw_handles(bbw.render_colors(U, F, C, view), H, pose, palette, view)
top = bbw.contact_sheet([rest, posed], ["rest", "posed (hand-pose.dmat)"], 2, False)
k = min(8, W.shape[1])
tiles = [bbw.render_scalar(V, F, W[:, j], 256) for j in range(k)]
sheet = bbw.contact_sheet(tiles, [H.describe(j) for j in range(k)], 4)
width = max(top.shape[1], sheet.shape[1])
pad = lambda im: np.pad(im, ((0, 0), (0, width - im.shape[1]), (0, 0)), constant_values=255)
bbw.write_png(a.output, np.vstack([pad(top), pad(sheet)]))
print(f"wrote {a.output}")
