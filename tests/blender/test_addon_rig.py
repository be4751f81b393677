"""The add-on on a rig as artists make them, headless (Debian's Blender):
    blender -b --factory-startup --python-exit-code 1 --python tests/blender/test_addon_rig.py
A robot built here in Blender: its parts (torso, pelvis, head, neck, arms, hands, legs,
feet, an antenna ball floating above the head) joined into one mesh object, overlapping; an armature whose bones all have Deform on,
as new bones do, including a root bone below the feet and two IK pole targets floating
behind the knees, plus non-deforming IK foot controls (Deform off) inside the feet driving
IK constraints. Bone heat ("With Automatic Weights") is run and its unweighted count and
time printed; then Parent > With Bounded Biharmonic Weights (the operator, options as the
redo panel sets them). Checks: every vertex weighted; the root and the pole targets
reported (Info and the "bbw report" text block) and weighted 0; the controls get no vertex
group; posed (FK and IK), Blender's evaluated vertices equal `bbw deform`'s within 1e-4 of
the size; the same rig through `bbw weights SURFACE SKELETON` (BBW_CLI) and Python's
`character_weights` gives the add-on's weights to 1e-9 and the same adaptation list. Then
re-binding one mesh of a two-mesh character leaves the other untouched and gives the
re-bound mesh the weights of the full binding, and "selected bones only" replaces only the
selected bones' groups."""
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import bpy
import numpy as np
from mathutils import Matrix, Vector

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from blender_util import (check, clear_scene, compare_with_deform, install_addon,  # noqa: E402
                          mesh_object, select_for_parenting, undo_binding, weights_of)

ZIP = os.environ["BBW_ADDON_ZIP"]
CLI = os.environ["BBW_CLI"]
ELEMENTS = 8000  # the domain resolution (the default would be 2,500 per bone)

bbw_blender, core, bbw = install_addon(ZIP)
clear_scene()


# --- the robot's mesh: closed parts joined into one object ---------------------------------
def ellipsoid(c, r, nu=16, nv=10):
    V = [(c[0], c[1], c[2] - r[2])]
    for i in range(1, nv):
        t = math.pi * i / nv
        for j in range(nu):
            p = 2 * math.pi * j / nu
            V.append((c[0] + r[0] * math.sin(t) * math.cos(p), c[1] + r[1] * math.sin(t) *
                      math.sin(p), c[2] - r[2] * math.cos(t)))
    V.append((c[0], c[1], c[2] + r[2]))
    F, top = [], len(V) - 1
    for j in range(nu):
        F.append((0, 1 + (j + 1) % nu, 1 + j))
        F.append((top, 1 + (nv - 2) * nu + j, 1 + (nv - 2) * nu + (j + 1) % nu))
    for i in range(nv - 2):
        for j in range(nu):
            a, b = 1 + i * nu + j, 1 + i * nu + (j + 1) % nu
            F += [(a, b, b + nu), (a, b + nu, a + nu)]
    return np.array(V), np.array(F)


def tube(a, b, r, rings=10, seg=14):
    """A closed cylinder from a to b (rings along it, fan caps)."""
    a, b = np.array(a, float), np.array(b, float)
    d = (b - a) / np.linalg.norm(b - a)
    u = np.cross(d, [0, 0, 1] if abs(d[2]) < 0.9 else [1, 0, 0])
    u /= np.linalg.norm(u)
    w = np.cross(d, u)
    V = [a, b]
    for i in range(rings + 1):
        c = a + (b - a) * i / rings
        for j in range(seg):
            p = 2 * math.pi * j / seg
            V.append(c + r * (math.cos(p) * u + math.sin(p) * w))
    F = []
    for j in range(seg):
        F.append((0, 2 + (j + 1) % seg, 2 + j))
        o = 2 + rings * seg
        F.append((1, o + j, o + (j + 1) % seg))
    for i in range(rings):
        for j in range(seg):
            p, q = 2 + i * seg + j, 2 + i * seg + (j + 1) % seg
            F += [(p, q, q + seg), (p, q + seg, p + seg)]
    return np.array(V), np.array(F)


def box(c, h):
    x, y, z = h
    V = np.array([[c[0] + sx * x, c[1] + sy * y, c[2] + sz * z]
                  for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    F = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1), (2, 3, 7), (2, 7, 6),
         (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    return V, np.array(F)


pieces = [ellipsoid((0, 0, 1.22), (0.22, 0.14, 0.32)), ellipsoid((0, 0, 0.95), (0.19, 0.12, 0.13)),
          ellipsoid((0, 0, 1.72), (0.12, 0.12, 0.13)), tube((0, 0, 1.45), (0, 0, 1.64), 0.05, 4)]
for s in (1, -1):
    pieces += [tube((s * 0.15, 0, 1.45), (s * 0.74, 0, 1.45), 0.05, 16),
               ellipsoid((s * 0.79, 0, 1.45), (0.07, 0.04, 0.06), 10, 6),
               tube((s * 0.1, 0, 0.98), (s * 0.1, 0, 0.05), 0.07, 18),
               box((s * 0.1, -0.05, 0.03), (0.06, 0.12, 0.03))]
# An antenna ball floating 1.5 cm above the head, in the same mesh (no bone inside).
pieces.append(ellipsoid((0, 0, 1.895), (0.03, 0.03, 0.03), 10, 6))
V, F, n = [], [], 0
for pv, pf in pieces:
    V.append(pv)
    F.append(pf + n)
    n += len(pv)
V, F = np.vstack(V), np.vstack(F)
world = Matrix.Translation((1.5, -0.5, 0.2)) @ Matrix.Rotation(0.4, 4, "Z")
robot = mesh_object("Robot", V, F)
robot.matrix_world = world
size = float(np.linalg.norm(np.ptp(V, axis=0)))

# --- the armature: every bone Deform on (Blender's default), root and pole targets outside --
arm_data = bpy.data.armatures.new("RobotRig")
rig = bpy.data.objects.new("RobotRig", arm_data)
bpy.context.scene.collection.objects.link(rig)
rig.matrix_world = world
bpy.context.view_layer.objects.active = rig
bpy.ops.object.mode_set(mode="EDIT")
eb = {}


def bone(name, head, tail, parent=None, connect=False):
    e = arm_data.edit_bones.new(name)
    e.head, e.tail = Vector(head), Vector(tail)
    if parent:
        e.parent = eb[parent]
        e.use_connect = connect
    eb[name] = e
    return e


bone("root", (0, 0.05, -0.03), (0, 0.4, -0.03))  # on the floor, below the feet
bone("hips", (0, 0, 0.9), (0, 0, 1.05), "root")
bone("spine", (0, 0, 1.05), (0, 0, 1.3), "hips", True)
bone("chest", (0, 0, 1.3), (0, 0, 1.5), "spine", True)
bone("neck", (0, 0, 1.5), (0, 0, 1.63), "chest", True)
bone("head", (0, 0, 1.63), (0, 0, 1.82), "neck", True)
for side, s in (("L", 1), ("R", -1)):
    bone(f"upper_arm.{side}", (s * 0.2, 0, 1.45), (s * 0.46, 0, 1.45), "chest")
    bone(f"forearm.{side}", (s * 0.46, 0, 1.45), (s * 0.72, 0, 1.45), f"upper_arm.{side}", True)
    bone(f"hand.{side}", (s * 0.72, 0, 1.45), (s * 0.83, 0, 1.45), f"forearm.{side}", True)
    bone(f"thigh.{side}", (s * 0.1, 0, 0.92), (s * 0.1, -0.01, 0.5), "hips")
    bone(f"shin.{side}", (s * 0.1, -0.01, 0.5), (s * 0.1, 0, 0.08), f"thigh.{side}", True)
    bone(f"foot.{side}", (s * 0.1, 0, 0.08), (s * 0.1, -0.14, 0.03), f"shin.{side}", True)
    bone(f"pole.{side}", (s * 0.1, 0.5, 0.5), (s * 0.1, 0.6, 0.5), "root")  # behind the knee
    bone(f"foot_ik.{side}", (s * 0.1, 0.0, 0.08), (s * 0.1, -0.12, 0.08), "root").use_deform = \
        False  # a control inside the foot: no weights
bpy.ops.object.mode_set(mode="OBJECT")
for side in "LR":
    ik = rig.pose.bones[f"shin.{side}"].constraints.new("IK")
    ik.target, ik.subtarget = rig, f"foot_ik.{side}"
    ik.pole_target, ik.pole_subtarget = rig, f"pole.{side}"
    ik.pole_angle, ik.chain_count = -math.pi / 2, 2
deforming = [b.name for b in arm_data.bones if b.use_deform]
outside = ["root", "pole.L", "pole.R"]
print(f"robot: {len(V)} vertices, {len(F)} triangles, {len(pieces)} parts in one mesh; "
      f"{len(arm_data.bones)} bones ({len(deforming)} deforming)")

# --- bone heat ------------------------------------------------------------------------------
select_for_parenting([robot], rig)
t0 = time.perf_counter()
bpy.ops.object.parent_set(type="ARMATURE_AUTO")
t_heat = time.perf_counter() - t0
heat_unweighted = int(((weights_of(robot, deforming) > 0).sum(axis=1) == 0).sum())
print(f"bone heat (With Automatic Weights): {heat_unweighted} of {len(V)} vertices without any "
      f"weight, {t_heat:.2f} s")
undo_binding([robot])

# --- the add-on ---------------------------------------------------------------------------
select_for_parenting([robot], rig)
reports = []
t0 = time.perf_counter()
res = bpy.ops.object.bbw_parent_set(resolution=ELEMENTS, influences=4)
t_bbw = time.perf_counter() - t0
check(res == {"FINISHED"}, f"With Bounded Biharmonic Weights finished ({res})")
print(f"bbw (With Bounded Biharmonic Weights): {t_bbw:.2f} s")
s = bpy.context.scene.bbw_settings
check(s.resolution == ELEMENTS, "the operator's options are remembered for the next binding")
report = json.loads(s.last_report)
print("bbw:", report["brief"])
for a in report["adaptations"]:
    print("  adaptation:", a)
W4 = weights_of(robot, deforming)
check(((W4 > 0).sum(axis=1) >= 1).all(), f"every one of the {len(V)} vertices is weighted "
      f"(bone heat left {heat_unweighted})")
check(((W4 > 0).sum(axis=1) <= 4).all(), "at most 4 influences per vertex")
check(np.abs(W4.sum(axis=1) - 1).max() < 1e-5, "weights sum to 1")
for b in outside:
    col = W4[:, deforming.index(b)]
    check(col.max() == 0.0, f"'{b}' (nothing of it inside) is weighted 0")
    check(any(a.startswith("unbound_handle") and f"'{b}'" in a for a in report["adaptations"]),
          f"'{b}' is reported as not bound")
check(sorted(report["weight_zero"]) == sorted(outside), "the summary names the bones at weight 0")
check(not any(g.name.startswith("foot_ik") for g in robot.vertex_groups),
      "the non-deforming controls get no vertex group")
text = bpy.data.texts.get("bbw report")
check(text is not None and "unbound_handle" in text.as_string() and "'pole.L'" in text.as_string(),
      "the text block 'bbw report' lists the adaptations")

# --- posed: FK bones turned and the IK controls moved, against bbw deform ------------------
rig.pose.bones["upper_arm.L"].rotation_mode = "XYZ"
rig.pose.bones["upper_arm.L"].rotation_euler = (0.0, 0.5, 0.6)
rig.pose.bones["forearm.R"].rotation_mode = "XYZ"
rig.pose.bones["forearm.R"].rotation_euler = (0.0, 0.0, 0.9)
rig.pose.bones["spine"].rotation_mode = "XYZ"
rig.pose.bones["spine"].rotation_euler = (0.3, 0.0, 0.2)
rig.pose.bones["head"].rotation_mode = "XYZ"
rig.pose.bones["head"].rotation_euler = (0.0, 0.4, 0.0)
rig.pose.bones["foot_ik.L"].location = (0.0, 0.15, -0.2)  # the knee bends, towards its pole
bpy.context.view_layer.update()
bent = (rig.pose.bones["shin.L"].matrix.to_translation() -
        Vector(arm_data.bones["shin.L"].head_local)).length
check(bent > 0.02, f"the IK control bends the leg (knee moved {bent:.3f})")
err = compare_with_deform(bbw, core, CLI, rig, [robot], deforming, [W4], size)
print(f"max |Blender - bbw deform| = {err:.3g} ({err / size:.3g} of the size {size:.3g})")
check(err <= 1e-4 * size, "Blender's evaluated vertices are bbw deform's within 1e-4 of the size")
for pb in rig.pose.bones:
    pb.rotation_euler = (0, 0, 0)
    pb.location = (0, 0, 0)

# --- the same rig through bbw weights SURFACE SKELETON and Python's character_weights ----------
job = core.Job(rig, [robot], resolution=ELEMENTS, influences=0)
job.run()
W_addon = job.result["W"][0]
ads_addon = [(a["kind"], a["message"]) for a in job.result["adaptations"]]
top = np.zeros_like(W_addon)
J, Wk, _ = bbw.top_k(W_addon, 4)
for c in range(J.shape[1]):
    keep = J[:, c] >= 0
    top[np.flatnonzero(keep), J[keep, c]] = Wk[keep, c]
check(np.abs(top - W4).max() < 1e-6, "the vertex groups hold the add-on's weights (float32)")
name, Vr, Fr = core.mesh_part(robot, rig)
H, names = core.armature_handles(rig)
r = bbw.character_weights([(name, Vr, Fr)], H, target_elements=ELEMENTS)
d_py = float(np.abs(r["W"][0] - W_addon).max())
print(f"Python character_weights vs the add-on: max |dW| = {d_py:.3g}")
check(d_py <= 1e-9, "Python's character_weights gives the add-on's weights (1e-9)")
check([(a["kind"], a["message"]) for a in r["adaptations"]] == ads_addon,
      "Python's character_weights reports the add-on's adaptations")
with tempfile.TemporaryDirectory() as tmp:
    bbw.write_obj(f"{tmp}/Robot.obj", Vr, Fr)
    joints = [{"name": f"j{k}", "position": [float(x) for x in c]} for k, c in enumerate(H.C)]
    bones = [{"joints": [int(a), int(b)], "name": nm} for (a, b), nm in zip(H.BE, names)]
    with open(f"{tmp}/robot.json", "w") as f:
        json.dump({"skeletons": [{"name": "RobotRig", "joints": joints, "bones": bones}]}, f)
    p = subprocess.run([CLI, "weights", f"{tmp}/Robot.obj", f"{tmp}/robot.json", "-o",
                        f"{tmp}/W.dmat", "--binary", "--elements", str(ELEMENTS), "--report",
                        f"{tmp}/r.json"], capture_output=True, text=True)
    check(p.returncode == 0, "bbw weights SURFACE SKELETON ran: " + p.stderr.strip()[-400:])
    W_cli = bbw.read_dmat(f"{tmp}/W.dmat")
    with open(f"{tmp}/r.json") as f:
        rep_cli = json.load(f)
    ads_cli = [(a["kind"], a["message"].replace("'Robot.obj'", "'Robot'"))
               for a in rep_cli["adaptations"]]
    print("meshing: CLI", json.dumps(rep_cli.get("meshing"))[:600])
    print("meshing: add-on", json.dumps(job.result["domain"]["report"])[:600])
d_cli = float(np.abs(W_cli - W_addon).max())
print(f"bbw weights vs the add-on: max |dW| = {d_cli:.3g}")
check(W_cli.shape == W_addon.shape and d_cli <= 1e-9,
      "bbw weights SURFACE SKELETON gives the add-on's weights (1e-9)")
check(ads_cli == ads_addon, "bbw weights reports the add-on's adaptations (the part named by "
      "its file): " + "; ".join(k for k, _ in ads_cli))

# --- re-binding one mesh of two, and selected bones only ------------------------------------
undo_binding([robot])
is_head = np.zeros(len(V), bool)
head_piece = sum(len(pv) for pv, _ in pieces[:2]), sum(len(pv) for pv, _ in pieces[:3])
is_head[head_piece[0]:head_piece[1]] = True
keep = np.flatnonzero(~is_head)
remap = -np.ones(len(V), int)
remap[keep] = np.arange(len(keep))
body_F = remap[F[np.all(~is_head[F], axis=1)]]
hpv, hpf = pieces[2]
body = mesh_object("Body", V[keep], body_F)
head_ob = mesh_object("Head", hpv, hpf)
for o in (body, head_ob):
    o.matrix_world = world
bpy.data.objects.remove(robot)
select_for_parenting([body, head_ob], rig)
check(bpy.ops.object.bbw_parent_set(resolution=ELEMENTS, influences=0) == {"FINISHED"},
      "both meshes bound")
# Bound again as they now are: parenting re-expresses the meshes' world transforms (float32),
# moving their vertices in the rig's space by about 1e-8, which the domain feels.
check(bpy.ops.object.bbw_parent_set(resolution=ELEMENTS, influences=0) == {"FINISHED"},
      "both meshes bound again, parented")
W_body, W_head = weights_of(body, deforming), weights_of(head_ob, deforming)
body.vertex_groups["chest"].add([0], 0.123, "REPLACE")  # a hand-painted change to keep
for g in list(head_ob.vertex_groups):
    head_ob.vertex_groups.remove(g)
select_for_parenting([head_ob], rig)
check(bpy.ops.object.bbw_parent_set(resolution=ELEMENTS, influences=0) == {"FINISHED"},
      "the head re-bound alone")
rep = json.loads(bpy.context.scene.bbw_settings.last_report)
check(rep["context_meshes"] == ["Body"], "the other bound mesh is the re-binding's context")
d_head = float(np.abs(weights_of(head_ob, deforming) - W_head).max())
check(d_head < 1e-6, f"the re-bound head has the full binding's weights (max |dW| {d_head:.2g})")
check(abs(body.vertex_groups["chest"].weight(0) - 0.123) < 1e-6, "the body is left untouched")

# Selected bones only: only the selected bones' groups of the head are replaced.
head_ob.vertex_groups["spine"].add([0], 0.5, "REPLACE")
for b in arm_data.bones:
    b.select = b.name in ("neck", "head")
select_for_parenting([head_ob], rig)
check(bpy.ops.object.bbw_parent_set(resolution=ELEMENTS, influences=0, selected_only=True)
      == {"FINISHED"}, "bound to the selected bones only")
rep = json.loads(bpy.context.scene.bbw_settings.last_report)
check(rep["bones"] == ["neck", "head"], "selected bones only: just 'neck' and 'head' are handles")
Wh = weights_of(head_ob, ["neck", "head"])
check(np.abs(Wh.sum(axis=1) - 1).max() < 1e-5, "the selected bones' weights sum to 1")
check(abs(head_ob.vertex_groups["spine"].weight(0) - 0.5) < 1e-6,
      "the unselected bones' groups are kept")
for b in arm_data.bones:
    b.select = b.name == "head"
try:
    core.Job(rig, [head_ob], selected_only=True)
    msgs = []
except core.BindError as e:
    msgs = [str(e)]
check(msgs and "two or more" in msgs[0], "one selected bone is refused, saying what to do: "
      + (msgs[0] if msgs else ""))
bpy.context.scene.bbw_settings.selected_only = False

# A clear message for what the user must fix: a pattern matching no bone.
select_for_parenting([head_ob], rig)
msgs = []
try:
    core.Job(rig, [head_ob], exclude=core.parse_patterns("IK_*"))
except core.BindError as e:
    msgs.append(str(e))
check(msgs and "matches no bone" in msgs[0], "a leave-out pattern matching no bone is refused: "
      + (msgs[0] if msgs else ""))
check(bpy.ops.object.bbw_parent_set(resolution=ELEMENTS, exclude="pole.*, root") == {"FINISHED"},
      "leaving bones out by pattern")
rep = json.loads(bpy.context.scene.bbw_settings.last_report)
check(not any(b in rep["bones"] for b in outside), "the left-out bones are not handles")
print(f"SUMMARY: {len(V)} vertices, bone heat {heat_unweighted} unweighted in {t_heat:.2f} s, "
      f"bbw all weighted in {t_bbw:.2f} s")
print("PASS")
