"""The character path from Python (parts + skeleton), pictures, and the example script."""
import os
import subprocess
import sys

import numpy as np
import pytest

import bbw

HERE = os.path.dirname(os.path.abspath(__file__))


@pytest.fixture
def arm(data):
    V, F = bbw.read_triangle_mesh(data("rigs/arm.obj"))
    return V, F, bbw.read_tgf(data("rigs/arm.tgf"))


def test_arm_with_a_floating_part(arm):
    V, F, H = arm
    ball = V * 0.1 + [0.3, 0.0, 0.45]  # a small copy floating above the forearm
    stages = []
    r = bbw.character_weights([("arm", V, F), {"name": "ball", "V": ball, "F": F[:, ::-1]}], H,
                              target_elements=6000, progress=lambda f, s: stages.append(s))
    assert r["ok"] and r["status"] == "converged" and stages
    assert [w.shape for w in r["W"]] == [(len(V), 4), (len(V), 4)]
    for w in r["W"]:
        assert w.min() >= 0 and w.max() <= 1
        np.testing.assert_allclose(w.sum(axis=1), 1, atol=1e-9)
    kinds = [a["kind"] for a in r["adaptations"]]
    assert "inherited_part" in kinds, r["adaptations"]
    assert any("ball" in a["message"] for a in r["adaptations"])
    assert r["domain"]["T"].shape[1] == 4 and r["timings"]["total_s"] > 0
    with pytest.raises(bbw.InvalidInput, match="ball"):
        bbw.character_weights([("arm", V, F), ("ball", ball, F)], H, target_elements=6000,
                              strict=True)
    with pytest.raises(bbw.Cancelled):
        bbw.character_weights([("arm", V, F)], H, target_elements=6000,
                              progress=lambda f, s: False)
    with pytest.raises(TypeError, match="unexpected keyword"):
        bbw.character_weights([("arm", V, F)], H, resolution=5)
    with pytest.raises(TypeError, match="parts"):
        bbw.character_weights([("arm", V, F, 1, 2)], H)


def test_pictures(tmp_path):
    ex = bbw.make_example("bar")
    b, bc = bbw.boundary_conditions(ex["V"], ex["T"], ex["handles"])
    W = bbw.weights(ex["V"], ex["T"], b, bc).W
    im = bbw.render_scalar(ex["V"], ex["T"], W[:, 0], 64)
    assert im.shape == (64, 64, 3) and im.dtype == np.uint8 and im.min() < 255
    sheet = bbw.contact_sheet([im, im], ["a", "b"], 2)
    assert sheet.shape[1] >= 128
    view = bbw.fit_view([ex["V"]], 128, 64)
    pal = bbw.handle_colors(3)
    col = bbw.render_colors(ex["V"], ex["T"], bbw.blend_colors(W, pal), view)
    col = bbw.draw_handles(col, ex["handles"], None, pal, view)
    assert col.shape == (64, 128, 3)
    bbw.write_png(str(tmp_path / "x.png"), col)
    assert (tmp_path / "x.png").read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(bbw.InvalidInput):
        bbw.render_scalar(ex["V"], ex["T"], W[:, 0], 0)


def test_example_script(tmp_path, data):
    data("rigs/hand.mesh")
    out = tmp_path / "hand.png"
    r = subprocess.run([sys.executable, os.path.join(HERE, "..", "..", "examples", "hand_weights.py"),
                        "--data", os.path.dirname(os.path.dirname(data("rigs/hand.mesh"))), "-o", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "converged" in r.stdout and out.read_bytes()[:4] == b"\x89PNG"


def test_rig_example_script(tmp_path):
    out = tmp_path / "character.png"
    r = subprocess.run([sys.executable, os.path.join(HERE, "..", "..", "examples", "rig_character.py"),
                        "--spacing", "0.015", "--elements", "4000", "-o", str(out),
                        "--glb", str(tmp_path / "rigged.glb")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "converged" in r.stdout and "flipped_part" in r.stdout
    assert out.read_bytes()[:4] == b"\x89PNG" and (tmp_path / "rigged.glb").stat().st_size > 0
