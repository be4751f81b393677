"""bbw for Blender: Object > Parent > With Bounded Biharmonic Weights.

Binds the selected meshes to the active armature with bounded biharmonic weights computed
by the bbw library's character path (separate, overlapping, open parts are fine), writes
one vertex group per deforming bone and an Armature modifier on each mesh. See
docs/blender.md.
"""

bl_info = {
    "name": "bbw",
    "description": "Bounded biharmonic weights: Parent > With Bounded Biharmonic Weights",
    "author": "the bbw authors",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Object > Parent; View3D > Sidebar > bbw",
    "category": "Rigging",
}

if "bpy" in locals():  # Blender's add-on reload
    import importlib

    importlib.reload(core)  # noqa: F821
else:
    from . import core

import bpy


def _props(default_accuracy):
    """The binding's options: the operator's (its redo panel) and the scene's (the sidebar:
    what the next binding starts from). Defaults are the library's."""
    return {
        "resolution": bpy.props.IntProperty(
            name="Domain resolution",
            description="Tetrahedra of the solid the weights are solved on (0: the library's "
            "default, 2,500 per bone, 10,000 to 50,000); more resolves thin parts and close "
            "fingers better, and takes longer",
            default=0, min=0, soft_max=400000),
        "influences": bpy.props.IntProperty(
            name="Influences per vertex",
            description="Bones kept per vertex (continuous top-k truncation, renormalised; 0: "
            "every non-zero weight)",
            default=4, min=0, soft_max=8),
        "accuracy": bpy.props.FloatProperty(
            name="Accuracy",
            description="What the solver certifies: the bound on the weights' error (the "
            "library's accuracy; with an older library, its KKT tolerance tol)",
            default=default_accuracy, min=0.0, max=1e-1, precision=10),
        "exclude": bpy.props.StringProperty(
            name="Leave out bones",
            description="Bones that get no weights: names or patterns (* and ?), separated by "
            "commas or spaces, e.g. root, IK_*, *_pole. Bones with Deform off get none anyway",
            default=""),
        "selected_only": bpy.props.BoolProperty(
            name="Selected bones only",
            description="Bind to the selected bones only (their vertex groups are replaced, "
            "the other bones' are kept)",
            default=False),
        "strict": bpy.props.BoolProperty(
            name="Strict",
            description="Refuse, naming it, whatever bbw would otherwise adapt (a bone outside "
            "the meshes, a floating or flipped part, ...)",
            default=False),
    }


_OPTIONS = ("resolution", "influences", "accuracy", "exclude", "selected_only", "strict")


class BBW_Settings(bpy.types.PropertyGroup):
    __annotations__ = {
        **_props(core.default_accuracy()),
        "last_report": bpy.props.StringProperty(
            name="Last report", description="What the last binding did (JSON)", default=""),
    }


REPORT_TEXT = "bbw report"


def _draw_options(col, data):
    for k in _OPTIONS:
        if k == "exclude":  # a text field: its label above it, where the sidebar is narrow
            col.label(text="Leave out bones (names, * ?):")
            col.prop(data, k, text="")
        else:
            col.prop(data, k)


def _deform_bones_note(arm):
    n = sum(1 for b in arm.data.bones if b.use_deform)
    return f"{n} deforming bone{'s' if n != 1 else ''}"


def finish(context, job, report):
    """Writes a computed job's result into the scene (main thread) and reports it with
    report(kind, message) (an operator's self.report): every adaptation in the Info area,
    and all of it in the text block "bbw report"; returns the operator's result."""
    s = context.scene.bbw_settings
    try:
        summary = job.apply()
    except core.BindError as e:
        report({"ERROR"}, str(e))
        return {"CANCELLED"}
    s.last_report = summary.to_json()
    text = bpy.data.texts.get(REPORT_TEXT) or bpy.data.texts.new(REPORT_TEXT)
    text.from_string(core.report_text(summary))
    for line in summary.adaptations:
        report({"WARNING"}, "bbw: " + line)
    report({"INFO"}, "bbw: " + summary.brief + f" (all of it: Text Editor > {REPORT_TEXT})")
    return {"FINISHED"}


class ModalBinding:
    """The operator's UI path, apart from the operator so it can be driven without
    Blender's event loop (blender -b has none; tests/blender/test_addon_character.py feeds
    it TIMER and ESC events): the job computes in a thread (the library releases the GIL),
    a window-manager timer polls it, Blender's progress indicator and the status bar show
    it, Esc cancels (nothing is changed)."""

    def __init__(self, job, report):
        self.job, self.report, self.timer = job, report, None

    def begin(self, context):
        self.job.start()
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self.timer = wm.event_timer_add(0.1, window=context.window)
        context.workspace.status_text_set(self.job.status())

    def end(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self.timer)
        self.timer = None
        wm.progress_end()
        context.workspace.status_text_set(None)

    def step(self, context, event_type):
        """One event (its type): the operator's modal()."""
        job = self.job
        if event_type == "ESC":
            job.cancel()
        elif event_type != "TIMER":
            return {"PASS_THROUGH"}
        context.window_manager.progress_update(int(100 * job.fraction))
        if not job.done():
            context.workspace.status_text_set(job.status())
            return {"RUNNING_MODAL"}
        self.end(context)
        if job.error is not None:
            self.report({"WARNING"} if job.cancelled else {"ERROR"}, str(job.error))
            return {"CANCELLED"}
        return finish(context, job, self.report)


class OBJECT_OT_bbw_parent_set(bpy.types.Operator):
    """Parent the selected meshes to the active armature with bounded biharmonic weights"""

    bl_idname = "object.bbw_parent_set"
    bl_label = "With Bounded Biharmonic Weights"
    bl_options = {"REGISTER", "UNDO"}
    __annotations__ = _props(core.default_accuracy())

    _binding = None

    @classmethod
    def poll(cls, context):
        arm = context.active_object
        return (arm is not None and arm.type == "ARMATURE" and context.mode == "OBJECT"
                and any(o.type == "MESH" for o in context.selected_objects))

    def _options_from_scene(self, context):
        # Unset options start from the sidebar's; the redo panel then changes the operator's.
        s = context.scene.bbw_settings
        for k in _OPTIONS:
            if not self.properties.is_property_set(k):
                setattr(self, k, getattr(s, k))

    def _start(self, context):
        arm = context.active_object
        meshes = [o for o in context.selected_objects if o.type == "MESH"]
        s = context.scene.bbw_settings
        for k in _OPTIONS:  # remembered for the next binding
            setattr(s, k, getattr(self, k))
        return core.Job(arm, meshes, resolution=self.resolution, influences=self.influences,
                        accuracy=self.accuracy, exclude=core.parse_patterns(self.exclude),
                        strict=self.strict, selected_only=self.selected_only,
                        context_meshes=core.bound_meshes(arm, meshes))

    def draw(self, context):
        _draw_options(self.layout.column(), self)

    def execute(self, context):
        # Scripts, the redo panel, and blender -b (which calls execute, not invoke, having no
        # events): compute here, blocking.
        self._options_from_scene(context)
        try:
            job = self._start(context)
            job.run()
        except core.BindError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        return finish(context, job, self.report)

    def invoke(self, context, event):
        # The UI: compute in the background (ModalBinding). Without a window, compute here.
        if context.window is None:
            return self.execute(context)
        self._options_from_scene(context)
        try:
            job = self._start(context)
        except core.BindError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self._binding = ModalBinding(job, self.report)
        self._binding.begin(context)
        context.window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        return self._binding.step(context, event.type)


class VIEW3D_PT_bbw(bpy.types.Panel):
    bl_label = "Bounded Biharmonic Weights"
    bl_idname = "VIEW3D_PT_bbw"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "bbw"
    bl_context = "objectmode"

    def draw(self, context):
        s = context.scene.bbw_settings
        col = self.layout.column()
        _draw_options(col, s)
        arm = context.active_object
        if arm is not None and arm.type == "ARMATURE":
            col.label(text=_deform_bones_note(arm))
        col.operator(OBJECT_OT_bbw_parent_set.bl_idname, text="Bind selected meshes")
        col.label(text="module: " + core.module_origin())


def menu_parent(self, context):
    self.layout.separator()
    self.layout.operator(OBJECT_OT_bbw_parent_set.bl_idname)


_classes = (BBW_Settings, OBJECT_OT_bbw_parent_set, VIEW3D_PT_bbw)


def register():
    for c in _classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.bbw_settings = bpy.props.PointerProperty(type=BBW_Settings)
    bpy.types.VIEW3D_MT_object_parent.append(menu_parent)


def unregister():
    bpy.types.VIEW3D_MT_object_parent.remove(menu_parent)
    del bpy.types.Scene.bbw_settings
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
