"""The add-on's work: Blender data in (main thread), the character path (any thread), vertex
groups and Armature modifiers out (main thread).

Conventions:
  * Handles: every bone with Deform on (bone.use_deform) is one bone handle, from its rest
    head to its rest tail in armature space (bone.head_local, bone.tail_local); bones whose
    joints coincide share the joint. Non-deforming bones get no weights.
  * Meshes: the mesh's own vertices (obj.data), modifiers NOT evaluated: the vertex groups
    and the Armature modifier index these vertices. They are taken into the armature's
    space (armature.matrix_world^-1 @ obj.matrix_world), where the Armature modifier
    deforms. Faces are triangulated (loop triangles); any orientation, open or closed,
    separate or overlapping meshes are fine (the character path adapts and says how).
  * Output: one vertex group per deforming bone, named like it (its previous weights are
    replaced), holding the vertex's weight when it is non-zero after the top-k truncation;
    an Armature modifier on the armature (added unless one is there); the mesh is parented
    to the armature keeping its world transform.
"""

import json
import threading

import numpy as np

try:  # the module bundled in the add-on's zip
    from . import bbw as _bbw
    _ORIGIN = "bundled"
except ImportError:  # a development checkout: `bbw` on sys.path (PYTHONPATH, installed)
    import bbw as _bbw
    _ORIGIN = "sys.path"


class BindError(Exception):
    """Something the user must fix (the message says what); nothing was changed."""


def module_origin():
    return f"{_ORIGIN} ({_bbw.__file__})"


# The solver setting the panel's Accuracy sets: the certified error bound `accuracy` where
# the library has it, else the KKT tolerance `tol` (libraries before the bound).
ACCURACY_KEY = "accuracy" if "accuracy" in _bbw.SOLVER_DEFAULTS else "tol"


def default_accuracy():
    return float(_bbw.SOLVER_DEFAULTS[ACCURACY_KEY])


def armature_handles(arm):
    """The deforming bones of armature object `arm` as bbw handles (armature space)."""
    bones = [b for b in arm.data.bones if b.use_deform]
    if not bones:
        raise BindError(f"armature '{arm.name}' has no bone with Deform on")
    joints, index = [], {}

    def joint(p):
        key = (round(p[0], 9), round(p[1], 9), round(p[2], 9))
        if key not in index:
            index[key] = len(joints)
            joints.append(tuple(p))
        return index[key]

    BE = [(joint(b.head_local), joint(b.tail_local)) for b in bones]
    H = _bbw.Handles(np.array(joints, dtype=float), BE=np.array(BE, dtype=np.int64),
                     names=[b.name for b in bones])
    return H, [b.name for b in bones]


def mesh_part(obj, arm):
    """(name, V in armature space (#V, 3), F (#F, 3)) of a mesh object's own data."""
    me = obj.data
    n = len(me.vertices)
    co = np.empty(n * 3, dtype=np.float64)
    me.vertices.foreach_get("co", co)
    co = co.reshape(n, 3)
    me.calc_loop_triangles()
    nt = len(me.loop_triangles)
    F = np.empty(nt * 3, dtype=np.int64)
    me.loop_triangles.foreach_get("vertices", F)
    M = np.array(arm.matrix_world.inverted() @ obj.matrix_world)
    V = co @ M[:3, :3].T + M[:3, 3]
    if nt == 0:
        raise BindError(f"mesh '{obj.name}' has no faces")
    return (obj.name, V, F.reshape(nt, 3))  # the library's messages say "part 'NAME'"


class Summary:
    def __init__(self, brief, adaptations, details):
        self.brief, self.adaptations, self.details = brief, adaptations, details

    def to_json(self):
        return json.dumps({"brief": self.brief, "adaptations": self.adaptations, **self.details})


class Job:
    """One binding: construct on the main thread (reads Blender data), run() anywhere
    (start() runs it in a thread), apply() on the main thread."""

    def __init__(self, arm, meshes, resolution=0, influences=4, accuracy=None):
        if not meshes:
            raise BindError("select the meshes to bind, and the armature last (active)")
        self.arm, self.meshes = arm, list(meshes)
        self.handles, self.bone_names = armature_handles(arm)
        self.parts = [mesh_part(o, arm) for o in self.meshes]
        self.resolution, self.influences = int(resolution), int(influences)
        self.accuracy = default_accuracy() if accuracy is None else float(accuracy)
        self.fraction, self.stage = 0.0, ""
        self.result, self.error, self.cancelled = None, None, False
        self._cancel = threading.Event()
        self._thread = None

    def _progress(self, fraction, stage):
        self.fraction, self.stage = fraction, stage
        return not self._cancel.is_set()

    def run(self):
        try:
            r = _bbw.character_weights(self.parts, self.handles,
                                       target_elements=self.resolution,
                                       # parts near the body joined, as `bbw rig` does
                                       bridge_distance=_bbw.BRIDGE_DEFAULT,
                                       **{ACCURACY_KEY: self.accuracy},
                                       progress=self._progress)
            if not r["ok"]:
                raise BindError(f"bbw: the solver did not certify the weights: {r['brief']}")
            W = r["W"]
            if self.influences > 0:
                dev = 0.0
                Wt = []
                for w in W:
                    J, Wk, d = _bbw.top_k(w, self.influences)
                    dense = np.zeros_like(w)
                    rows = np.repeat(np.arange(len(w)), J.shape[1])
                    keep = J.ravel() >= 0
                    dense[rows[keep], J.ravel()[keep]] = Wk.ravel()[keep]
                    Wt.append(dense)
                    dev = max(dev, d)
                r["top_k_deviation"] = dev
                W = Wt
            r["W_final"] = W
            self.result = r
        except _bbw.Cancelled as e:
            self.cancelled, self.error = True, BindError(f"bbw: cancelled ({e})")
        except (_bbw.Error, BindError) as e:
            self.error = e if isinstance(e, BindError) else BindError(f"bbw: {e}")
        if self.error is not None and self._thread is None:
            raise self.error

    def start(self):
        self._thread = threading.Thread(target=self.run, name="bbw", daemon=True)
        self._thread.start()

    def cancel(self):
        self._cancel.set()

    def done(self):
        return self._thread is None or not self._thread.is_alive()

    def apply(self):
        """Writes the vertex groups, Armature modifiers and parenting. Main thread."""
        if self.result is None:
            raise self.error or BindError("bbw: nothing computed")
        arm = self.arm
        counts = []
        for obj, W in zip(self.meshes, self.result["W_final"]):
            n = len(obj.data.vertices)
            if W.shape != (n, len(self.bone_names)):
                raise BindError(f"mesh '{obj.name}' changed while its weights were computed")
            for j, name in enumerate(self.bone_names):
                vg = obj.vertex_groups.get(name) or obj.vertex_groups.new(name=name)
                vg.remove(list(range(n)))
                col = W[:, j]
                for i in np.flatnonzero(col > 0):
                    vg.add([int(i)], float(col[i]), "REPLACE")
            mod = next((m for m in obj.modifiers if m.type == "ARMATURE" and m.object == arm), None)
            if mod is None:
                mod = obj.modifiers.new(name="Armature", type="ARMATURE")
                mod.object = arm
            mod.use_vertex_groups = True
            if obj.parent != arm:
                world = obj.matrix_world.copy()
                obj.parent = arm
                obj.parent_type = "OBJECT"
                obj.matrix_parent_inverse = arm.matrix_world.inverted()
                obj.matrix_world = world
            counts.append(int((W > 0).any(axis=1).sum()))
        r = self.result
        adaptations = [f"{a['kind']}: {a['message']}" for a in r["adaptations"]]
        total = sum(len(o.data.vertices) for o in self.meshes)
        brief = (f"bound {len(self.meshes)} mesh{'es' if len(self.meshes) != 1 else ''} "
                 f"({sum(counts)} of {total} vertices weighted) to {len(self.bone_names)} bones; "
                 f"{r['brief']}")
        details = {"meshes": [o.name for o in self.meshes], "weighted": counts,
                   "vertices": [len(o.data.vertices) for o in self.meshes],
                   "bones": self.bone_names, "status": r["status"], "kkt": r["kkt"],
                   "domain": r["domain"]["report"], "timings": r["timings"],
                   "top_k_deviation": r.get("top_k_deviation", 0.0)}
        return Summary(brief, adaptations, details)
