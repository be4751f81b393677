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
import os
import subprocess
import sys
import tempfile
import time

import bpy
import numpy as np
from mathutils import Vector

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from blender_util import (check, clear_scene, compare_with_deform, install_addon,  # noqa: E402
                          mesh_object, select_for_parenting, undo_binding, weights_of)

ZIP = os.environ["BBW_ADDON_ZIP"]
CLI = os.environ["BBW_CLI"]
ELEMENTS = 8000  # the domain resolution (the default would be 2,500 per bone)

bbw_blender, core, bbw = install_addon(ZIP)
clear_scene()
import robot_rig  # noqa: E402

built = robot_rig.build()
robot, rig, V, F, pieces, world, size = (built[k] for k in
                                         ("robot", "rig", "V", "F", "pieces", "world", "size"))
arm_data = rig.data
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
check(core.status_line("weights", 0.5, 10.0) ==
      "bbw: solving the weights 50%, about 10 s left (Esc cancels)"
      and core.status_line("meshing", 0.01, 0.2) == "bbw: meshing the solid 1% (Esc cancels)"
      and core.status_line("meshing", 0.25, 1.0) ==
      "bbw: meshing the solid 25%, about 3 s of this stage left (Esc cancels)",
      "the status bar's line: stage, share done, time left once a little is done")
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
# Strict: the first adaptation is refused, saying what to do; nothing is changed.
before = weights_of(head_ob, deforming)
try:
    bpy.ops.object.bbw_parent_set(resolution=ELEMENTS, strict=True)
    msg = ""
except RuntimeError as e:
    msg = str(e)
check("(strict: this adaptation is an error" in msg and "Untick Strict" in msg,
      "strict refuses the first adaptation, saying what to do: " + msg.strip()[:160])
check(np.array_equal(weights_of(head_ob, deforming), before), "a refused binding changes nothing")
bpy.context.scene.bbw_settings.strict = False
print(f"SUMMARY: {len(V)} vertices, bone heat {heat_unweighted} unweighted in {t_heat:.2f} s, "
      f"bbw all weighted in {t_bbw:.2f} s")
print("PASS")
