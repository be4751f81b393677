"""The add-on's work: Blender data in (main thread), the character path (any thread), vertex
groups and Armature modifiers out (main thread).

Conventions:
  * Handles: every bone with Deform on (bone.use_deform) is one bone handle, from its rest
    head to its rest tail in armature space (bone.head_local, bone.tail_local); bones whose
    joints coincide share the joint. Non-deforming bones get no weights, nor do bones left
    out by name or pattern, nor (with "selected bones only") unselected ones. What the
    library decides about the others (a root below the feet or an IK target with nothing
    inside the character: weight 0, reported) is the library's, as for every front end.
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

import fnmatch
import json
import threading
import time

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


def armature_handles(arm, exclude=(), selected_only=False):
    """The bound bones of armature object `arm` as bbw handles (armature space) and their
    names: Deform on, not matching a pattern of `exclude` (names or fnmatch patterns, each
    must match some bone), and selected when `selected_only`."""
    bones = [b for b in arm.data.bones if b.use_deform]
    if not bones:
        raise BindError(f"armature '{arm.name}' has no bone with Deform on (Bone Properties > "
                        "Deform): turn it on for the bones that should move the mesh")
    for pat in exclude:
        if not any(fnmatch.fnmatchcase(b.name, pat) for b in arm.data.bones):
            raise BindError(f"'{pat}' (bones to leave out) matches no bone of '{arm.name}'")
    bones = [b for b in bones if not any(fnmatch.fnmatchcase(b.name, p) for p in exclude)]
    if selected_only:
        bones = [b for b in bones if b.select]
    if not bones:
        raise BindError(f"armature '{arm.name}': no deforming bone is left to bind ("
                        + ("select bones in Pose or Edit Mode, or untick Selected bones only"
                           if selected_only else "every one is left out by name") + ")")
    if len(bones) == 1:
        raise BindError(f"armature '{arm.name}': only bone '{bones[0].name}' is left to bind, "
                        "and one bone would take every vertex: bind to two or more (or use "
                        "Parent > Bone)")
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


def parse_patterns(text):
    """Bone names or patterns from the panel's text: comma or space separated."""
    return [p for p in text.replace(",", " ").split() if p]


def bound_meshes(arm, exclude_objects=()):
    """Meshes of the scene already bound to `arm` (an Armature modifier on it): the rest of
    the character when one mesh is re-bound."""
    import bpy

    return [o for o in bpy.context.scene.objects
            if o.type == "MESH" and o not in exclude_objects
            and any(m.type == "ARMATURE" and m.object == arm for m in o.modifiers)]


# The library's progress stages, in the status bar's words.
_STAGES = {"meshing": "meshing the solid", "weights": "solving the weights"}


def status_line(stage, fraction, elapsed):
    """The status bar's text while computing: stage, share of it done, an estimate of the
    time left (from the stage's time so far, once a little is done; the library reports
    each stage from 0 to 1, and the solve is the last long one)."""
    pct = int(100 * max(0.0, min(1.0, fraction)))
    left = ""
    if 0.03 <= fraction < 1.0 and elapsed > 0.5:
        rest = elapsed * (1.0 - fraction) / fraction
        left = f", about {rest:.0f} s" if rest >= 1.5 else ", a second"
        left += " left" if stage == "weights" else " of this stage left"
    stage = _STAGES.get(stage, stage) or "starting"
    return f"bbw: {stage} {pct}%{left} (Esc cancels)"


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


def explain(message, strict):
    """The library's refusal, with what the user can do about it."""
    hint = ""
    if "no handle lies inside" in message:
        hint = (" Move the armature onto the character (its bones must lie inside the meshes; "
                "check the objects' transforms).")
    elif "strict" in message:
        hint = " Untick Strict to let bbw make this change and report it."
    elif "meshed domain" in message:
        hint = " Raise the domain resolution."
    return f"bbw: {message}.{hint}" if not message.endswith(".") else f"bbw: {message}{hint}"


# The report's order: what changes which bones move what first.
_KIND_ORDER = ("unbound_handle", "repeated_handle", "bridged_part", "inherited_part",
               "joint_clipped", "bone_clipped", "dropped_component")


def report_text(summary):
    """The text block's contents: what was bound, the bones left at weight 0, then every
    adaptation grouped by kind."""
    d = summary.details
    lines = ["bbw: " + summary.brief, ""]
    if d.get("weight_zero"):
        lines += ["Bones at weight 0 (nothing of them inside the meshes): "
                  + ", ".join(d["weight_zero"]), ""]
    ads = d.get("adaptation_list", [])
    if ads:
        kinds = sorted({a["kind"] for a in ads},
                       key=lambda k: (_KIND_ORDER.index(k) if k in _KIND_ORDER else 99, k))
        lines.append(f"What bbw adapted ({len(ads)}):")
        for k in kinds:
            mine = [a["message"] for a in ads if a["kind"] == k]
            lines.append(f"  {k} ({len(mine)}):")
            lines += ["    " + m for m in mine]
    else:
        lines.append("Nothing had to be adapted.")
    t = d.get("timings", {})
    if t:
        lines += ["", "Stages (s): " + ", ".join(f"{k} {v:.2f}" for k, v in t.items()
                                                  if isinstance(v, (int, float)))]
    return "\n".join(lines) + "\n"


class Summary:
    def __init__(self, brief, adaptations, details):
        self.brief, self.adaptations, self.details = brief, adaptations, details

    def to_json(self):
        return json.dumps({"brief": self.brief, "adaptations": self.adaptations, **self.details})


class Job:
    """One binding: construct on the main thread (reads Blender data), run() anywhere
    (start() runs it in a thread), apply() on the main thread."""

    def __init__(self, arm, meshes, resolution=0, influences=4, accuracy=None, exclude=(),
                 strict=False, selected_only=False, context_meshes=()):
        """meshes: those to bind (written); context_meshes: the rest of the character, part
        of the solid the weights are computed on but left untouched (re-binding one mesh
        gives it the weights a binding of all of them gives it)."""
        if not meshes:
            raise BindError("select the meshes to bind, and the armature last (active)")
        self.arm, self.meshes = arm, list(meshes)
        self.context_meshes = [o for o in context_meshes if o not in self.meshes]
        self.handles, self.bone_names = armature_handles(arm, exclude, selected_only)
        self.selected_only = bool(selected_only)
        # Every mesh of the character in one order, by name, whatever the selection's: the
        # domain, hence the weights, then do not depend on which mesh is re-bound.
        self._objects = sorted(self.meshes + self.context_meshes, key=lambda o: o.name)
        self.parts = [mesh_part(o, arm) for o in self._objects]
        self.resolution, self.influences = int(resolution), int(influences)
        self.accuracy = default_accuracy() if accuracy is None else float(accuracy)
        self.strict = bool(strict)
        self.fraction, self.stage = 0.0, ""
        self.started = self.stage_started = None
        self.result, self.error, self.cancelled = None, None, False
        self._cancel = threading.Event()
        self._thread = None

    def elapsed(self):
        return 0.0 if self.started is None else time.monotonic() - self.started

    def status(self):
        t = self.stage_started or self.started
        return status_line(self.stage, self.fraction, 0.0 if t is None else time.monotonic() - t)

    def _progress(self, fraction, stage):
        if stage != self.stage:
            self.stage_started = time.monotonic()
        self.fraction, self.stage = fraction, stage
        return not self._cancel.is_set()

    def run(self):
        self.started = time.monotonic()
        try:
            try:
                r = _bbw.character_weights(self.parts, self.handles,
                                           target_elements=self.resolution, strict=self.strict,
                                           **{ACCURACY_KEY: self.accuracy},
                                           progress=self._progress)
            except _bbw.InvalidInput as e:
                raise BindError(explain(str(e), self.strict)) from None
            # Bones whose weight is 0 on the whole character (the library did not bind them).
            r["weight_zero"] = [self.bone_names[j] for j in range(len(self.bone_names))
                                if not any((W[:, j] > 0).any() for W in r["W"])]
            # The meshes to write, in self.meshes' order (the context meshes are not written).
            r["W"] = [r["W"][self._objects.index(o)] for o in self.meshes]
            if not r["usable"]:
                raise BindError(f"bbw: {r['shortfall']}; nothing was bound")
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
            if not self.selected_only:  # a full binding: no weights of other bones stay
                bound = set(self.bone_names)
                for vg in list(obj.vertex_groups):
                    b = arm.data.bones.get(vg.name)
                    if b is not None and b.use_deform and vg.name not in bound:
                        obj.vertex_groups.remove(vg)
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
        unbound = r["weight_zero"]
        total = sum(len(o.data.vertices) for o in self.meshes)
        brief = (f"bound {len(self.meshes)} mesh{'es' if len(self.meshes) != 1 else ''} "
                 f"({sum(counts)} of {total} vertices weighted) to {len(self.bone_names)} bones"
                 + (f" ({len(unbound)} with weight 0: {', '.join(unbound[:6])}"
                    + (", ..." if len(unbound) > 6 else "") + ")" if unbound else "")
                 + (f", {len(self.context_meshes)} other bound mesh"
                    f"{'es' if len(self.context_meshes) != 1 else ''} as context"
                    if self.context_meshes else "")
                 + f" in {self.elapsed():.1f} s; {r['brief']}"
                 + ("" if r["ok"] else f"; {r['shortfall']}, bound anyway"))
        details = {"meshes": [o.name for o in self.meshes], "weighted": counts,
                   "vertices": [len(o.data.vertices) for o in self.meshes],
                   "bones": self.bone_names, "weight_zero": unbound,
                   "context_meshes": [o.name for o in self.context_meshes],
                   "adaptation_list": r["adaptations"], "seconds": self.elapsed(),
                   "status": r["status"], "kkt": r["kkt"],
                   "domain": r["domain"]["report"], "timings": r["timings"],
                   "top_k_deviation": r.get("top_k_deviation", 0.0)}
        return Summary(brief, adaptations, details)
