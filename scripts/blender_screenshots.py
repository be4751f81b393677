"""The screenshots of docs/blender.md, taken in Blender's own UI under Xvfb:
    BBW_ADDON_ZIP=build/release/bbw_blender.zip xvfb-run -a -s "-screen 0 1600x1000x24" \
        blender --factory-startup --enable-event-simulate \
        --python scripts/blender_screenshots.py -- docs/blender
Builds the robot of tests/blender/test_addon_rig.py, binds it with the add-on (the
operator), binds it again from the sidebar's button (clicked, so Blender offers the redo
panel, opened by a click too), then captures the window with the redo panel, the bbw
sidebar tab and the "bbw report" text block, and the robot posed (an arm, the spine, the
head turned; a leg bent by its IK control), as Blender's screen.screenshot writes them.
The clicks go where the regions are in a 1600x1000 window of Blender 3.4's default layout."""
import os
import sys

import bpy

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests", "blender"))
from blender_util import clear_scene, install_addon, select_for_parenting  # noqa: E402

OUT = sys.argv[sys.argv.index("--") + 1] if "--" in sys.argv else "docs/blender"
bpy.context.preferences.view.show_splash = False
os.makedirs(OUT, exist_ok=True)
install_addon(os.environ["BBW_ADDON_ZIP"])
import robot_rig  # noqa: E402

clear_scene()
built = robot_rig.build()
robot, rig = built["robot"], built["rig"]


def view3d():
    win = bpy.context.window_manager.windows[0]
    for area in win.screen.areas:
        if area.type == "VIEW_3D":
            region = next(r for r in area.regions if r.type == "WINDOW")
            return win, area, region
    raise RuntimeError("no 3D view")


def shoot(name):
    win, area, region = view3d()
    with bpy.context.temp_override(window=win, area=area, region=region):
        bpy.ops.screen.screenshot(filepath=os.path.join(OUT, name))
    img = bpy.data.images.load(os.path.join(OUT, name))  # three quarters: smaller files
    img.scale(img.size[0] * 3 // 4, img.size[1] * 3 // 4)
    img.save()
    print("wrote", os.path.join(OUT, name))


def frame(area, target):
    space = area.spaces.active
    space.shading.type = "SOLID"
    space.shading.color_type = "OBJECT"
    space.overlay.show_floor = True
    r3d = space.region_3d
    r3d.view_perspective = "PERSP"
    r3d.view_location = target
    r3d.view_distance = 3.4
    from mathutils import Euler

    r3d.view_rotation = Euler((1.35, 0.0, 0.55 + 0.4), "XYZ").to_quaternion()


def step(n=[0]):
    n[0] += 1
    win, area, region = view3d()
    if n[0] == 1:  # bind, show the sidebar's bbw tab
        robot.color = (0.75, 0.72, 0.65, 1.0)
        select_for_parenting([robot], rig)
        s = bpy.context.scene.bbw_settings
        s.resolution, s.exclude = 8000, ""
        with bpy.context.temp_override(window=win, area=area, region=region):
            bpy.ops.object.bbw_parent_set()
        space = area.spaces.active
        space.show_region_ui = True
        # The properties editor shows the report's text block instead.
        props = next(a for a in win.screen.areas if a.type == "PROPERTIES")
        props.type = "TEXT_EDITOR"
        props.spaces.active.text = bpy.data.texts["bbw report"]
        props.spaces.active.show_word_wrap = True
        props.spaces.active.top = 0
        frame(area, robot.matrix_world @ rig.data.bones["spine"].head_local)
        return 1.0
    if n[0] == 2:  # the sidebar's bbw tab: clicked, as a user does (--enable-event-simulate)
        ui = next(r for r in area.regions if r.type == "UI")
        print("UI region", ui.x, ui.y, ui.width, ui.height)
        x, y = ui.x + ui.width - 12, ui.y + ui.height - 155
        win.event_simulate(type="MOUSEMOVE", value="NOTHING", x=x, y=y)
        win.event_simulate(type="LEFTMOUSE", value="PRESS", x=x, y=y)
        win.event_simulate(type="LEFTMOUSE", value="RELEASE", x=x, y=y)
        return 1.0
    if n[0] == 3:
        # The redo panel: the operator started from the UI (the sidebar's button, clicked),
        # so Blender keeps it as the last operation to adjust.
        ui = next(r for r in area.regions if r.type == "UI")
        x, y = ui.x + ui.width // 2, ui.y + ui.height - 227
        win.event_simulate(type="MOUSEMOVE", value="NOTHING", x=x, y=y)
        win.event_simulate(type="LEFTMOUSE", value="PRESS", x=x, y=y)
        win.event_simulate(type="LEFTMOUSE", value="RELEASE", x=x, y=y)
        return 8.0
    if n[0] == 4:  # open the (collapsed) Adjust Last Operation panel
        # (its region reports no size from Python: its header's place, found on the picture,
        # 18 px above the bottom of the view's regions, at its left)
        ui = next(r for r in area.regions if r.type == "UI")  # its bottom: the view's
        x, y = area.x + 110, ui.y + 18
        win.event_simulate(type="MOUSEMOVE", value="NOTHING", x=x, y=y)
        win.event_simulate(type="LEFTMOUSE", value="PRESS", x=x, y=y)
        win.event_simulate(type="LEFTMOUSE", value="RELEASE", x=x, y=y)
        return 1.0
    if n[0] == 5:
        shoot("panel.png")
        # Posed: FK bones turned, a leg bent by moving its IK control.
        for name, rot in (("upper_arm.L", (0.0, 0.5, 0.7)), ("forearm.L", (0.0, 0.0, 0.8)),
                          ("upper_arm.R", (0.0, -0.3, -0.5)), ("spine", (0.25, 0.0, 0.25)),
                          ("head", (0.0, 0.35, 0.2))):
            pb = rig.pose.bones[name]
            pb.rotation_mode = "XYZ"
            pb.rotation_euler = rot
        rig.pose.bones["foot_ik.L"].location = (0.0, 0.12, 0.35)
        area.spaces.active.show_region_ui = False
        bpy.context.view_layer.update()
        return 1.0
    shoot("posed.png")
    bpy.ops.wm.quit_blender()
    return None


bpy.app.timers.register(step, first_interval=2.0)
