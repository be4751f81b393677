"""The add-on on the procedural character, headless (Debian's Blender):
    blender -b --factory-startup --python-exit-code 1 --python tests/blender/test_addon_character.py
Builds, in Blender, the deliberately messy procedural humanoid of bbw.make_character (coarse:
about 14k vertices; y up in its data, turned to Blender's z up by its object transforms):
seven mesh objects (Body, Teeth inside the mouth, two eyes half sunk in the head, a hat
floating above it, open hair cards, a belt overlapping the waist with flipped faces; the hat
stored in its own object space) and an armature in the Mixamo manner (one bone per joint,
head at the joint, tail at its child: 42 deforming bones, the fingers and toes included, end
joints outside the skin, a non-deforming root). It shows what bone heat ("With Automatic
Weights") leaves unweighted, binds the character with the add-on (every vertex weighted,
at most 4 bones, summing to 1), poses it, and compares the evaluated vertices with
`bbw deform` (BBW_CLI) on the same weights and pose, within 1e-4 of the model's size."""
import os
import sys
import time

import bpy
import numpy as np
from mathutils import Matrix, Quaternion, Vector

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from blender_util import (check, clear_scene, compare_with_deform, fail,  # noqa: E402
                          install_addon, mesh_object, new_armature, select_for_parenting, undo_binding,
                          unweighted, weights_of)

ZIP, CLI = os.environ["BBW_ADDON_ZIP"], os.environ["BBW_CLI"]
t_start = time.time()
bbw_blender, core, bbw = install_addon(ZIP)
clear_scene()

ch = bbw.make_character(0.015)
names, parent, heads = ch["joint_names"], ch["joint_parent"], ch["joint_heads"]
children = [[k for k, p in enumerate(parent) if p == j] for j in range(len(names))]

# The character's frame (y up) to Blender's (z up), then moved and turned in the world.
to_world = (Matrix.Translation((0.3, -0.5, 0.2)) @ Matrix.Rotation(0.4, 4, "Z")
            @ Matrix.Rotation(np.pi / 2, 4, "X"))

rig, arm_data = new_armature("Skeleton", to_world)
bone_of = {}
for j, n in enumerate(names):
    if n.endswith("_End"):
        continue  # an end joint is its parent bone's tail
    if n == "root":  # a helper on the floor: a control bone, Deform off
        e = arm_data.edit_bones.new(n)
        e.head, e.tail = Vector(heads[j]), Vector(heads[j]) + Vector((0, 0.1, 0))
        e.use_deform = False
        bone_of[j] = e
        continue
    kids = children[j]
    tail = next((k for k in kids if "Middle1" in names[k]), kids[0])  # a hand: to the middle finger
    e = arm_data.edit_bones.new(n)
    e.head, e.tail = Vector(heads[j]), Vector(heads[tail])
    bone_of[j] = e
for j, e in bone_of.items():
    p = parent[j]
    if p >= 0 and p in bone_of:
        e.parent = bone_of[p]
        e.use_connect = (bone_of[p].tail - e.head).length < 1e-9
bpy.ops.object.mode_set(mode="OBJECT")
deform_names = [b.name for b in arm_data.bones if b.use_deform]
check(len(deform_names) == 42, f"{len(deform_names)} deforming bones (42), a non-deforming root")

parts = []
for p in ch["parts"]:
    V = p["V"]
    if p["name"] == "Hat":  # stored in its own space: the object transform places it
        local = Matrix.Translation((0.05, -0.1, 0.02)) @ Matrix.Rotation(0.2, 4, "Y")
        L = np.array(local.inverted())
        ob = mesh_object(p["name"], V @ L[:3, :3].T + L[:3, 3], p["F"])
        ob.matrix_world = to_world @ local
    else:
        ob = mesh_object(p["name"], V, p["F"])
        ob.matrix_world = to_world
    parts.append(ob)
V_all = np.vstack([p["V"] for p in ch["parts"]])
size = float(np.linalg.norm(np.ptp(V_all, axis=0)))
n_total = sum(len(o.data.vertices) for o in parts)
print(f"character: {len(parts)} mesh objects, {n_total} vertices, size {size:.3g}")

# --- bone heat ("With Automatic Weights") ------------------------------------------------------
t0 = time.time()
select_for_parenting(parts, rig)
bpy.ops.object.parent_set(type="ARMATURE_AUTO")
heat = {o.name: unweighted(o, deform_names) for o in parts}
print(f"bone heat ({time.time() - t0:.1f} s): vertices without any weight: {heat}")
check(sum(heat.values()) > 0, f"bone heat leaves {sum(heat.values())} of the character's "
      f"{n_total} vertices without any weight")
undo_binding(parts)

# --- the add-on, through its UI path ----------------------------------------------------------
# blender -b has no event loop (and calls execute, not invoke, for INVOKE_DEFAULT): the
# operator's modal path (bbw_blender.ModalBinding: the job in a thread, a real
# window-manager timer, the progress indicator, the status bar) is driven here with the
# events the window manager would deliver, TIMER every 50 ms and ESC.
class Event:  # what modal() reads of a wmEvent
    def __init__(self, type):
        self.type = type


def drive(binding, events, esc_in_stage=None):
    """Feeds events (then TIMER until it ends; with esc_in_stage, ESC once the job reports
    that stage); returns (result, steps while running)."""
    binding.begin(bpy.context)
    steps = 0
    while esc_in_stage and binding.job.stage != esc_in_stage and not binding.job.done():
        steps += binding.step(bpy.context, "TIMER") == {"RUNNING_MODAL"}
        time.sleep(0.02)
    for e in events:
        r = binding.step(bpy.context, e.type)
        if r == {"PASS_THROUGH"}:
            continue
        steps += r == {"RUNNING_MODAL"}
    t0 = time.time()
    while True:
        r = binding.step(bpy.context, "TIMER")
        if r != {"RUNNING_MODAL"}:
            return r, steps
        steps += 1
        if time.time() - t0 > 120:
            fail("the modal binding did not end in 120 s")
        time.sleep(0.05)


select_for_parenting(parts, rig)
s = bpy.context.scene.bbw_settings
s.resolution, s.influences = 4000, 4
check(bpy.ops.object.bbw_parent_set.poll(), "the operator is available with meshes and an armature")
reports = []
job = core.Job(rig, parts, resolution=s.resolution, influences=s.influences)
res, _ = drive(bbw_blender.ModalBinding(job, lambda k, m: reports.append((k, m))),
               [Event("MOUSEMOVE"), Event("ESC")])
print("Esc:", res, reports)
check(res == {"CANCELLED"} and job.cancelled and reports and "WARNING" in reports[-1][0]
      and "cancelled" in reports[-1][1], "Esc cancels the binding, with a warning")
check(all(not o.vertex_groups and not o.modifiers and o.parent is None for o in parts),
      "cancelled: nothing changed (no vertex groups, modifiers or parenting)")
reports = []
job = core.Job(rig, parts, resolution=s.resolution, influences=s.influences)
res, steps = drive(bbw_blender.ModalBinding(job, lambda k, m: reports.append((k, m))),
                   [Event("ESC")], esc_in_stage="weights")
print("Esc while solving:", res, steps, reports)
check(res == {"CANCELLED"} and job.cancelled and "WARNING" in reports[-1][0],
      f"Esc while solving (after {steps} timer steps) cancels it too: {reports[-1][1]}")
check(all(not o.vertex_groups and not o.modifiers and o.parent is None for o in parts),
      "cancelled: nothing changed")

t0 = time.time()
reports = []
job = core.Job(rig, parts, resolution=s.resolution, influences=s.influences)
res, steps = drive(bbw_blender.ModalBinding(job, lambda k, m: reports.append((k, m))),
                   [Event("MOUSEMOVE")])
for k, m in reports:
    print(" ", k, m[:160])
check(res == {"FINISHED"} and steps >= 2 and job.fraction > 0.9,
      f"the modal binding finished ({res}) after {steps} timer steps while the job ran in its "
      f"thread, {time.time() - t0:.1f} s")
check(any("INFO" in k and "13967 of 13967 vertices weighted" in m for k, m in reports),
      "the info report says every vertex is weighted")
import json  # noqa: E402

report = json.loads(s.last_report)
print("bbw report:", report["brief"])
kinds = {a.split(":")[0] for a in report["adaptations"]}
print("adaptations:", sorted(kinds))
check({"bridged_part", "flipped_part", "open_part"} <= kinds,
      "the floating (hair cards, bridged as bbw rig does), flipped and open parts are reported")
Ws = []
for o in parts:
    W = weights_of(o, deform_names)
    Ws.append(W)
    nz = (W > 0).sum(axis=1)
    check(nz.min() >= 1 and nz.max() <= 4 and np.abs(W.sum(axis=1) - 1).max() < 1e-5,
          f"{o.name}: all {len(W)} vertices weighted, at most 4 bones, summing to 1")
    check(o.parent == rig and any(m.type == "ARMATURE" and m.object == rig for m in o.modifiers),
          f"{o.name}: parented to the armature, with an Armature modifier")
hat = parts[[o.name for o in parts].index("Hat")]
Wh = weights_of(hat, deform_names)
check(Wh[:, deform_names.index("Head")].mean() > 0.9, "the floating hat moves with the head")

# --- posed as bbw deform predicts --------------------------------------------------------------
rots = {"LeftArm": ((0, 0, 1), 0.8), "RightForeArm": ((1, 0, 0), 1.1), "Head": ((1, 0, 0), 0.5),
        "Spine1": ((0, 1, 0), 0.3), "LeftUpLeg": ((1, 0, 0), -0.6), "LeftLeg": ((1, 0, 0), 0.7),
        "LeftHandIndex1": ((0, 0, 1), -0.8), "RightHand": ((1, 0, 0), 0.6)}
for n, (axis, angle) in rots.items():
    pb = rig.pose.bones[n]
    pb.rotation_mode = "QUATERNION"
    pb.rotation_quaternion = Quaternion(axis, angle)
err = compare_with_deform(bbw, core, CLI, rig, parts, deform_names, Ws, size)
print(f"max |Blender - bbw deform| = {err:.3g} ({err / size:.3g} of the size {size:.3g})")
check(err <= 1e-4 * size, "Blender's evaluated vertices are bbw deform's within 1e-4 of the size")
print(f"PASS ({time.time() - t_start:.1f} s)")
