"""The robot rig of tests/blender/test_addon_rig.py, built in Blender (also used by
scripts/blender_screenshots.py): closed parts joined into one mesh object "Robot",
overlapping, with an antenna ball floating above the head; an armature "RobotRig" whose
bones all have Deform on (root below the feet, IK pole targets behind the knees) except
the IK foot controls, with IK constraints on the shins. build() returns a dict."""
import math

import bpy
import numpy as np
from mathutils import Matrix, Vector

from blender_util import mesh_object, new_armature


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


def build():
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
    rig, arm_data = new_armature("RobotRig", world)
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
    return {"robot": robot, "rig": rig, "V": V, "F": F, "pieces": pieces, "world": world,
            "size": size}
