"""Blender's own glTF importer on `bbw rig` output, headless (Debian's Blender):
    blender -b --factory-startup --python-exit-code 1 --python tests/blender/test_gltf_import.py
Writes the procedural character (bbw.write_character_gltf, the writer `bbw demo --example
character` uses; coarse: about 14k vertices), rigs it with the CLI (`bbw rig`, BBW_CLI),
imports the output with bpy.ops.import_scene.gltf (its default +Y-up to +Z-up conversion),
checks every vertex came in weighted, poses several bones in Blender, evaluates the meshes
(Armature modifiers), and compares them with `bbw deform rigged.glb --pose` (BBW_CLI: the
glb's stored influences) on the same pose (Blender's pose-bone transforms taken into glTF's
frame, one per joint by name), within 1e-4 of the model's size. The comparison is in
glTF's frame: Blender's vertices are taken back with the inverse of the importer's axis
conversion (x, y, z)_blender = (x, -z, y)_glTF.
Needs PYTHONPATH to hold the built module (ctest sets it), BBW_CLI."""
import json
import os
import subprocess
import sys
import tempfile
import time

import bpy
import numpy as np
from mathutils import Quaternion

for p in reversed([p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]):
    if p not in sys.path:  # Blender ignores PYTHONPATH unless --python-use-system-env
        sys.path.insert(0, p)
import bbw  # noqa: E402

CLI = os.environ["BBW_CLI"]
t_start = time.time()


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)
    print("ok:", msg)


def run(*args):
    r = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    check(r.returncode == 0, f"bbw {args[0]} ran" + ("" if r.returncode == 0 else ": " + r.stderr))
    return r


# glTF (+Y up) to Blender (+Z up), as the importer converts: (x, y, z) -> (x, -z, y).
C = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
C4 = np.eye(4)
C4[:3, :3] = C

tmp = tempfile.mkdtemp(prefix="bbw-gltf-import-")
src, out = os.path.join(tmp, "character.glb"), os.path.join(tmp, "rigged.glb")
rep = bbw.write_character_gltf(src, spacing=0.015)
print("character:", rep)
r = run("rig", src, "-o", out, "--exclude-joints", "root", "--elements", 4000)
print(r.stderr.strip().splitlines()[-1])

# What bbw wrote: bind-pose parts (glTF frame), in the order `bbw deform` concatenates them.
rig = bbw.read_gltf_rig(out)
names = [j["name"] for j in rig.joints]
nj = len(names)
V = np.vstack([p["V"] for p in rig.parts])
size = float(np.linalg.norm(np.ptp(V, axis=0)))

# --- Blender's importer ------------------------------------------------------------------------
for o in list(bpy.data.objects):
    bpy.data.objects.remove(o)
# Shading "SMOOTH": the importer's default ("NORMALS") calls np.bool, which Debian's numpy
# 1.24 no longer has (Blender 3.4's io_scene_gltf2, gltf2_blender_mesh.py set_poly_smoothing);
# shading does not touch positions, weights or bones.
res = bpy.ops.import_scene.gltf(filepath=out, import_shading="SMOOTH")
check(res == {"FINISHED"}, f"Blender's glTF importer read {os.path.basename(out)}")
arms = [o for o in bpy.data.objects if o.type == "ARMATURE"]
meshes = [o for o in bpy.data.objects if o.type == "MESH"]
check(len(arms) == 1 and len(arms[0].data.bones) == nj, f"one armature with the {nj} joints as bones")
arm = arms[0]
check({m.name for m in meshes} == {"Body", "Eyes", "Hat", "Hair", "Belt"},
      "the five meshes: " + ", ".join(sorted(m.name for m in meshes)))

# Every imported vertex is weighted (its groups sum to 1 up to the 16-bit quantisation).
n_blender = 0
for o in meshes:
    n = len(o.data.vertices)
    n_blender += n
    groups = {g.index: g.name for g in o.vertex_groups}
    sums = np.zeros(n)
    for v in o.data.vertices:
        sums[v.index] = sum(g.weight for g in v.groups if groups[g.group] in arm.data.bones)
    check(sums.min() > 0.999 and sums.max() < 1.001,
          f"{o.name}: all {n} vertices weighted, groups summing to 1 "
          f"(min {sums.min():.6f}, max {sums.max():.6f})")
    check(any(m.type == "ARMATURE" and m.object == arm for m in o.modifiers),
          f"{o.name}: an Armature modifier on the imported armature")

# --- a pose, in Blender ----------------------------------------------------------------------
rots = {"LeftArm": ((0, 0, 1), 0.8), "RightForeArm": ((0, 1, 0), 1.1), "Head": ((1, 0, 0), 0.5),
        "Spine1": ((0, 1, 0), 0.3), "LeftUpLeg": ((1, 0, 0), -0.6), "LeftLeg": ((1, 0, 0), 0.7),
        "LeftHandIndex1": ((0, 0, 1), -0.8), "RightHand": ((1, 0, 0), 0.6),
        "RightUpLeg": ((0, 0, 1), 0.3)}
for n, (axis, angle) in rots.items():
    pb = arm.pose.bones[n]
    pb.rotation_mode = "QUATERNION"
    pb.rotation_quaternion = Quaternion(axis, angle)
bpy.context.view_layer.update()
Mw, Mw_inv = np.array(arm.matrix_world), np.array(arm.matrix_world.inverted())
pose = []  # per joint, the skinning transform in glTF's frame
for n in names:
    P = Mw @ np.array(arm.pose.bones[n].matrix @ arm.data.bones[n].matrix_local.inverted()) @ Mw_inv
    pose.append(C4.T @ P @ C4)

# The same pose as glTF node rotations gives the same transforms through the library's
# glTF skinning (gltf_skinning_transforms, what `bbw demo` poses with): each joint's posed
# global in glTF's frame is pose_j @ bind_j; its local rotation is the parent's inverse times
# it (every joint's parent node is a joint here, and only rotations change).
from mathutils import Matrix  # noqa: E402

G = [pose[j] @ rig.joints[j]["bind"] for j in range(nj)]
local = {}
for j, jt in enumerate(rig.joints):
    L = G[j] if jt["parent"] < 0 else np.linalg.inv(G[jt["parent"]]) @ G[j]
    q = Matrix(L[:3, :3].tolist()).to_quaternion()
    local[j] = (q.x, q.y, q.z, q.w)
T = bbw.gltf_skinning_transforms(rig, local)
dev = float(np.abs(T - np.array(pose)).max())
check(dev <= 1e-5 * size, f"Blender's pose = glTF node rotations through gltf_skinning_transforms "
      f"(max deviation {dev:.2g})")

dg = bpy.context.evaluated_depsgraph_get()
rest_b, posed_b = [], []
for o in meshes:
    n = len(o.data.vertices)
    co = np.empty(n * 3)
    o.data.vertices.foreach_get("co", co)
    ev = o.evaluated_get(dg).data
    check(len(ev.vertices) == n, f"{o.name}: the evaluated mesh has its {n} vertices")
    eco = np.empty(n * 3)
    ev.vertices.foreach_get("co", eco)
    M = np.array(o.matrix_world)
    to_gltf = lambda X: ((X.reshape(-1, 3) @ M[:3, :3].T + M[:3, 3]) @ C)  # noqa: E731
    rest_b.append(to_gltf(co))
    posed_b.append(to_gltf(eco))
rest_b, posed_b = np.vstack(rest_b), np.vstack(posed_b)
check(np.abs(posed_b - rest_b).max() > 0.05 * size, "the pose moves the character")

# --- bbw deform on the same glb and pose ---------------------------------------------------------
# `bbw deform rigged.glb`: the glb's stored influences, one transform per joint by name.
with open(f"{tmp}/pose.json", "w") as f:
    json.dump({"handles": [{"handle": n, "matrix": P[:3, :].tolist()} for n, P in zip(names, pose)]}, f)
run("deform", out, "--pose", f"{tmp}/pose.json", "-o", f"{tmp}/posed.obj")
U, _ = bbw.read_triangle_mesh(f"{tmp}/posed.obj")
check(U.shape == V.shape, f"bbw deform posed all {len(V)} vertices")

# Match Blender's vertices to the glb's by their (exact, float32) rest position: the importer
# may reorder or share vertices between primitives. Each must match one with the same pose.
index = {}
for i, x in enumerate(V.astype(np.float32)):
    index.setdefault(x.tobytes(), []).append(i)
err, unmatched = 0.0, 0
for x, y in zip(rest_b.astype(np.float32), posed_b):
    cand = index.get(x.tobytes())
    if cand is None:
        unmatched += 1
        continue
    err = max(err, float(np.abs(U[cand] - y).max(axis=1).min()))
check(unmatched == 0, f"every one of Blender's {len(rest_b)} vertices is a vertex of the glb "
      f"({len(V)}); {unmatched} not")
print(f"max |Blender (imported, posed) - bbw deform| = {err:.3g} ({err / size:.3g} of the size "
      f"{size:.3g})")
check(err <= 1e-4 * size, "the re-imported character poses as bbw deform, within 1e-4 of the size")
print(f"PASS ({time.time() - t_start:.1f} s)")
