"""The Blender add-on, headless (Debian's Blender):
    blender -b --factory-startup --python-exit-code 1 --python tests/blender/test_addon.py
Installs the add-on from the zip the build makes (BBW_ADDON_ZIP) with Blender's own
installer, builds a multi-part character (the shared arm with a sphere floating above its
forearm in the same mesh object, and an open sleeve overlapping the upper arm in another)
with an armature from the arm's TGF (plus a non-deforming bone), shows that bone heat
("With Automatic Weights") leaves the floating sphere's vertices unweighted, binds it with the add-on
(every vertex weighted), poses it, and compares the evaluated vertices with `bbw deform`
(BBW_CLI) on the same weights and pose, within 1e-4 of the model's size.
Skips (exit 0, saying so) when the shared data is absent."""
import json
import math
import os
import sys

import bmesh
import bpy
import numpy as np
from mathutils import Matrix, Quaternion, Vector

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from blender_util import (check, clear_scene, compare_with_deform, install_addon,  # noqa: E402
                          mesh_object, new_armature, select_for_parenting, undo_binding, weights_of)

DATA = os.environ.get("BBW_SHARED_DATA", "")
ZIP = os.environ["BBW_ADDON_ZIP"]
CLI = os.environ["BBW_CLI"]


arm_obj, arm_tgf = os.path.join(DATA, "rigs/arm.obj"), os.path.join(DATA, "rigs/arm.tgf")
if not (os.path.exists(arm_obj) and os.path.exists(arm_tgf)):
    print(f"SKIP: shared data absent ({arm_obj})")
    sys.exit(0)

# --- the add-on, installed as a user would (Install from disk) --------------------------
bbw_blender, core, bbw = install_addon(ZIP)
check(bbw_blender.bl_info["name"] == "bbw", "the add-on is called bbw")
check(any(getattr(f, "__name__", "") == "menu_parent"
          for f in getattr(bpy.types.VIEW3D_MT_object_parent.draw, "_draw_funcs", [])),
      "Object > Parent lists With Bounded Biharmonic Weights")

# --- the scene ---------------------------------------------------------------------------
clear_scene()


def bmesh_object(name, build, matrix):
    bm = bmesh.new()
    build(bm)
    bmesh.ops.transform(bm, matrix=matrix, verts=bm.verts)
    me = bpy.data.meshes.new(name)
    bm.to_mesh(me)
    bm.free()
    ob = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(ob)
    return ob


V, F = bbw.read_triangle_mesh(arm_obj)
H = bbw.read_tgf(arm_tgf)
size = float(np.linalg.norm(np.ptp(V, axis=0)))
# The armature object is moved and turned, and so is the arm: world transforms matter.
rig, arm_data = new_armature(
    "Rig", Matrix.Translation((0.5, -0.2, 0.1)) @ Matrix.Rotation(0.3, 4, "Z"))
parents = bbw.bone_parents(H)
ebones = []
for i, (a, b) in enumerate(H.BE):
    e = arm_data.edit_bones.new(f"bone{i}")
    e.head, e.tail = Vector(H.C[a]), Vector(H.C[b])
    ebones.append(e)
for i, p in enumerate(parents):
    if p >= 0:
        ebones[i].parent = ebones[p]
        ebones[i].use_connect = True
# A control bone that does not deform: it gets no vertex group.
ctl = arm_data.edit_bones.new("control")
ctl.head, ctl.tail = Vector((0, 0, 0.5)), Vector((0, 0, 0.6))
ctl.use_deform = False
bpy.ops.object.mode_set(mode="OBJECT")

# The character: one mesh object holding the arm and a sphere floating above the forearm
# (touching no bone: an eye, a button), and a separate open sleeve (no caps) overlapping the
# upper arm, given through its object transform.
bm = bmesh.new()
bmesh.ops.create_uvsphere(bm, u_segments=16, v_segments=10, radius=0.08)
bmesh.ops.translate(bm, vec=(0.45, 0.0, 0.32), verts=bm.verts)
bm.verts.ensure_lookup_table()
ball_V = np.array([v.co for v in bm.verts])
bmesh.ops.triangulate(bm, faces=bm.faces[:])
ball_F = np.array([[v.index for v in f.verts] for f in bm.faces])
bm.free()
n_arm = len(V)
arm = mesh_object("Arm", np.vstack([V, ball_V]), np.vstack([F, ball_F + n_arm]))
arm.matrix_world = rig.matrix_world.copy()  # in the rig's space: V as the TGF has it
sleeve = bmesh_object("Sleeve", lambda bm: bmesh.ops.create_cone(
    bm, cap_ends=False, cap_tris=False, segments=24, radius1=0.2, radius2=0.2, depth=0.25),
    Matrix.Rotation(math.pi / 2, 4, "Y"))
sleeve.matrix_world = rig.matrix_world @ Matrix.Translation((-0.35, 0.2, -0.03))
parts = [arm, sleeve]
deform_names = [f"bone{i}" for i in range(len(H.BE))]

# --- bone heat ("With Automatic Weights") leaves vertices unweighted -------------------------
select_for_parenting(parts, rig)
bpy.ops.object.parent_set(type="ARMATURE_AUTO")
heat_unweighted = {o.name: int(((weights_of(o, deform_names) > 0).sum(axis=1) == 0).sum())
                   for o in parts}
heat_ball = int(((weights_of(arm, deform_names)[n_arm:] > 0).sum(axis=1) == 0).sum())
print("bone heat: vertices without any weight:", heat_unweighted, "of which on the sphere:",
      heat_ball, "of", len(ball_V))
check(heat_ball > 0, f"bone heat leaves {heat_ball} of the floating sphere's {len(ball_V)} "
      "vertices without any weight")
undo_binding(parts)

# --- the add-on binds every vertex -----------------------------------------------------------
select_for_parenting(parts, rig)
s = bpy.context.scene.bbw_settings
s.resolution, s.influences = 12000, 4
check(bpy.ops.object.bbw_parent_set.poll(), "the operator is available with meshes and an armature")
res = bpy.ops.object.bbw_parent_set("INVOKE_DEFAULT")  # as the menu calls it
check(res == {"FINISHED"}, f"With Bounded Biharmonic Weights finished ({res})")
report = json.loads(s.last_report)
print("bbw report:", report["brief"])
for a in report["adaptations"]:
    print("  adaptation:", a)
check(any(a.startswith("inherited_part") for a in report["adaptations"]),
      "the floating part's adaptation is reported")
Ws = []
for o in parts:
    W = weights_of(o, deform_names)
    Ws.append(W)
    check(set(g.name for g in o.vertex_groups) == set(deform_names),
          f"{o.name}: one vertex group per deforming bone (none for 'control')")
    check(((W > 0).sum(axis=1) >= 1).all(), f"{o.name}: every vertex weighted")
    check(((W > 0).sum(axis=1) <= 4).all(), f"{o.name}: at most 4 influences per vertex")
    check(np.abs(W.sum(axis=1) - 1).max() < 1e-5, f"{o.name}: weights sum to 1")
    mods = [m for m in o.modifiers if m.type == "ARMATURE"]
    check(len(mods) == 1 and mods[0].object == rig and o.parent == rig,
          f"{o.name}: an Armature modifier on the rig, parented to it")

# --- the UI's path: the solve in a thread, cancelled as Esc does ---------------------------------
import time  # noqa: E402

job = core.Job(rig, parts, resolution=12000, influences=4)
job.start()
job.cancel()
t0 = time.time()
while not job.done() and time.time() - t0 < 60:
    time.sleep(0.05)
check(job.done() and job.cancelled and job.result is None,
      f"a threaded job stops when cancelled ({job.error})")

# --- posed as bbw deform predicts --------------------------------------------------------------
rots = [Quaternion((0, 0, 1), 0.4), Quaternion((1, 0, 0), -0.5), Quaternion((0, 1, 0), 0.7),
        Quaternion((0, 0, 1), -0.6)]
for i, q in enumerate(rots):
    pb = rig.pose.bones[f"bone{i}"]
    pb.rotation_mode = "QUATERNION"
    pb.rotation_quaternion = q
err = compare_with_deform(bbw, core, CLI, rig, parts, deform_names, Ws, size)
print(f"max |Blender - bbw deform| = {err:.3g} ({err / size:.3g} of the size {size:.3g})")
check(err <= 1e-4 * size, "Blender's evaluated vertices are bbw deform's within 1e-4 of the size")
print("PASS")
