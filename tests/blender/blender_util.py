"""Helpers shared by the headless Blender tests (not a test itself: ctest runs test_*.py)."""
import json
import os
import subprocess
import sys
import tempfile

import bpy
import numpy as np


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)
    print("ok:", msg)


def install_addon(zip_path):
    """Installs and enables the add-on from the build's zip, as Install from disk does;
    returns (bbw_blender, core, the bundled bbw module)."""
    import addon_utils

    bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
    bpy.ops.preferences.addon_enable(module="bbw_blender")
    check(addon_utils.check("bbw_blender")[1], "the add-on is enabled")
    import bbw_blender
    from bbw_blender import core

    check(core.module_origin().startswith("bundled"),
          "the zip bundles the module: " + core.module_origin())
    return bbw_blender, core, core._bbw


def clear_scene():
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)


def mesh_object(name, V, F):
    me = bpy.data.meshes.new(name)
    me.from_pydata([tuple(v) for v in V], [], [tuple(int(i) for i in f) for f in F])
    me.update()
    ob = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(ob)
    return ob


def new_armature(name, world):
    """An armature object `name` at the matrix `world`, active and in Edit Mode (for
    edit_bones); returns (object, armature data)."""
    data = bpy.data.armatures.new(name)
    rig = bpy.data.objects.new(name, data)
    bpy.context.scene.collection.objects.link(rig)
    rig.matrix_world = world
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    return rig, data


def select_for_parenting(parts, rig):
    bpy.ops.object.select_all(action="DESELECT")
    for o in parts:
        o.select_set(True)
    rig.select_set(True)
    bpy.context.view_layer.objects.active = rig


def weights_of(ob, names):
    """Dense (#V, #bones) weights read back from the vertex groups."""
    W = np.zeros((len(ob.data.vertices), len(names)))
    col = {ob.vertex_groups[n].index: j for j, n in enumerate(names) if n in ob.vertex_groups}
    for v in ob.data.vertices:
        for g in v.groups:
            if g.group in col:
                W[v.index, col[g.group]] = g.weight
    return W


def unweighted(ob, names):
    """How many vertices of ob have no weight on any of the bones `names`."""
    return int(((weights_of(ob, names) > 0).sum(axis=1) == 0).sum())


def undo_binding(parts):
    for o in parts:
        o.modifiers.clear()
        o.vertex_groups.clear()
        mw = o.matrix_world.copy()
        o.parent = None
        o.matrix_world = mw


def compare_with_deform(bbw, core, cli, rig, parts, deform_names, Ws, size):
    """Blender's evaluated vertices of `parts` (posed by `rig`'s current pose) against
    `bbw deform` (cli) on the same weights Ws (per part, dense over deform_names) and pose
    (pose_bone.matrix @ bone.matrix_local^-1 per deforming bone), in the rig's space.
    Returns the max deviation; checks that the pose moves the parts."""
    bpy.context.view_layer.update()
    pose = [np.array(rig.pose.bones[n].matrix @ rig.data.bones[n].matrix_local.inverted())
            for n in deform_names]
    dg = bpy.context.evaluated_depsgraph_get()
    to_rig = rig.matrix_world.inverted()
    rest, faces, posed, offset = [], [], [], 0
    for o in parts:
        M = np.array(to_rig @ o.matrix_world)
        n = len(o.data.vertices)
        co = np.empty(n * 3)
        o.data.vertices.foreach_get("co", co)
        rest.append(co.reshape(n, 3) @ M[:3, :3].T + M[:3, 3])
        ev = o.evaluated_get(dg).data
        eco = np.empty(len(ev.vertices) * 3)
        ev.vertices.foreach_get("co", eco)
        posed.append(eco.reshape(-1, 3) @ M[:3, :3].T + M[:3, 3])
        o.data.calc_loop_triangles()
        nt = len(o.data.loop_triangles)
        F = np.empty(nt * 3, dtype=np.int64)
        o.data.loop_triangles.foreach_get("vertices", F)
        faces.append(F.reshape(nt, 3) + offset)
        offset += n
    rest, posed, faces, W = np.vstack(rest), np.vstack(posed), np.vstack(faces), np.vstack(Ws)
    check(np.abs(posed - rest).max() > 0.05 * size, "the pose moves the character")
    with tempfile.TemporaryDirectory() as tmp:
        bbw.write_obj(f"{tmp}/rest.obj", rest, faces)
        bbw.write_dmat(f"{tmp}/W.dmat", W, True)
        # The deforming bones as a TGF (joints shared by connected bones) and the pose as
        # per-handle matrices.
        Hd, _ = core.armature_handles(rig)
        with open(f"{tmp}/rig.tgf", "w") as f:
            for k, c in enumerate(Hd.C):
                f.write(f"{k + 1} {c[0]!r} {c[1]!r} {c[2]!r}\n")
            f.write("#\n")
            for a, b in Hd.BE:
                f.write(f"{a + 1} {b + 1}\n")
            f.write("#\n")
        with open(f"{tmp}/pose.json", "w") as f:
            json.dump({"handles": [{"handle": j, "matrix": P[:3, :].tolist()}
                                   for j, P in enumerate(pose)]}, f)
        r = subprocess.run([cli, "deform", f"{tmp}/rest.obj", f"{tmp}/W.dmat", f"{tmp}/rig.tgf",
                            "--pose", f"{tmp}/pose.json", "-o", f"{tmp}/posed.obj"],
                           capture_output=True, text=True)
        check(r.returncode == 0, "bbw deform ran: " + r.stdout.strip() + r.stderr.strip())
        U, _ = bbw.read_triangle_mesh(f"{tmp}/posed.obj")
    check(U.shape == posed.shape, f"bbw deform posed all {len(posed)} vertices")
    return float(np.abs(U - posed).max())

