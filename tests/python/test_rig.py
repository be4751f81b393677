"""The character path of `bbw rig` from Python: read_gltf_rig / write_gltf_rig, the whole
command as bbw.rig(), the procedural character, skinning transforms, the certified
per-handle bounds, and every error path (a missing file, a glb without a skin, ...)."""
import json
import os
import struct

import numpy as np
import pytest

import bbw

# A coarse procedural character and domain: the tests check the plumbing, not the weights'
# resolution (about 14k surface vertices, 56 joints, a 2-3k vertex domain: ~1 s).
SPACING, ELEMENTS = 0.015, 4000


@pytest.fixture(scope="module")
def character(tmp_path_factory):
    d = tmp_path_factory.mktemp("character")
    path = str(d / "character.glb")
    rep = bbw.write_character_gltf(path, spacing=SPACING)
    assert rep["joints"] == 56 and rep["parts"] == 7
    return path


@pytest.fixture(scope="module")
def rigged(character, tmp_path_factory):
    out = str(tmp_path_factory.mktemp("rigged") / "out.glb")
    stages = []
    r = bbw.rig(character, out, exclude_joints=["root"], target_elements=ELEMENTS,
                progress=lambda f, s: stages.append(s))
    assert stages
    return r, out


def test_defaults_come_from_the_library():
    import inspect
    sig = inspect.signature(bbw.rig)
    assert bbw.RIG_DEFAULTS == {"influences": 4, "weight_bits": 16}
    for d in (bbw.RIG_DEFAULTS, bbw.MESHING_DEFAULTS, bbw.SOLVER_DEFAULTS):
        for k, v in d.items():
            assert sig.parameters[k].default == v, k
    assert sig.parameters["exclude_joints"].default == ()
    # rig(): the library's default (2% of the size), as every front end
    assert sig.parameters["bridge_distance"].default == bbw.BRIDGE_DEFAULT < 0
    # One default for every front end: the library's (2% of the size).
    assert inspect.signature(bbw.character_weights).parameters["bridge_distance"].default == \
        bbw.BRIDGE_DEFAULT


def test_rig_the_character(rigged):
    r, out = rigged
    assert r["ok"] and r["status"] == "converged" and r["output"] == out
    assert os.path.getsize(out) > 0 and r["written"]["files"] == [out]
    rig = r["rig"]
    assert isinstance(rig, bbw.GltfRig) and len(rig.joints) == 56
    assert [j["binding"] for j in rig.joints if j["name"] == "root"] == ["excluded"]
    G = len(rig.group_joint)
    parts = rig.parts
    assert len(r["W"]) == len(parts)
    for p, W in zip(parts, r["W"]):
        assert W.shape == (len(p["V"]), G)
        assert W.min() >= 0 and W.max() <= 1
        np.testing.assert_allclose(W.sum(axis=1), 1, atol=1e-9)
    kinds = {a["kind"] for a in r["adaptations"]}
    assert {"flipped_part", "open_part", "joint_clipped"} <= kinds, kinds
    assert "bridged_part" in kinds, kinds  # the floating hat, as `bbw rig` does
    # The certified bounds: the result's is the largest per-handle one of the report.
    rep = r["report"]
    assert rep["status"] == "converged" and rep["handles"] >= G  # the clipped domain handles
    per = rep["per_handle"]
    assert len(per) == G and all(h["error_bound"] is not None for h in per)
    # one entry per weight function, named by its joint
    assert [h["name"] for h in per] == [rig.joints[j]["name"] for j in rig.group_joint]
    assert r["error_bound"] == rep["error_bound"] == max(h["error_bound"] for h in per)
    assert r["timings"]["total_s"] > 0 and r["meshing"]["elements"] > 0


def test_the_written_asset_holds_the_weights(rigged):
    r, out = rigged
    back = bbw.read_gltf_rig(out)
    rig = r["rig"]
    assert [j["name"] for j in back.joints] == [j["name"] for j in rig.joints]
    for p, q, W in zip(rig.parts, back.parts, r["W"]):
        np.testing.assert_array_equal(p["V"], q["V"])
        np.testing.assert_array_equal(p["F"], q["F"])
        assert q["J"].shape[1] == 4
        # Dense stored weights by joint vs the computed ones by weight function: the top 4,
        # renormalised, quantised to 1/65535.
        dense = np.zeros((len(q["V"]), len(back.joints)))
        for s in range(4):
            ok = q["J"][:, s] >= 0
            np.add.at(dense, (np.flatnonzero(ok), q["J"][ok, s]), q["W"][ok, s])
        np.testing.assert_allclose(dense.sum(axis=1), 1, atol=1e-6)
        full = np.zeros_like(dense)
        full[:, rig.group_joint] = W
        assert np.abs(dense - full).max() <= r["written"]["max_deviation"] + 1e-4
        assert (dense[:, [j["name"] == "root" for j in back.joints]] == 0).all()


def test_equals_the_cli(character, rigged, tmp_path, cli):
    r, out = rigged
    cli_out = tmp_path / "cli.glb"
    cli("rig", character, "-o", cli_out, "--exclude-joints", "root", "--elements", ELEMENTS,
        "--report", tmp_path / "r.json")
    ours, theirs = bbw.read_gltf_rig(out), bbw.read_gltf_rig(str(cli_out))
    for p, q in zip(ours.parts, theirs.parts):
        np.testing.assert_array_equal(p["J"], q["J"])
        np.testing.assert_array_equal(p["W"], q["W"])
    rep = json.loads((tmp_path / "r.json").read_text())
    # The weights report is one library function: the same keys and values, but timings.
    for k, v in r["report"].items():
        if k not in ("timings", "per_handle"):
            assert rep[k] == v, k
    # (names aside: the CLI's rig report names entries by handle, not by joint)
    for a, c in zip(r["report"]["per_handle"], rep["per_handle"]):
        assert {k: v for k, v in a.items() if k not in ("seconds", "name")} == \
            {k: v for k, v in c.items() if k not in ("seconds", "name")}


def test_the_pieces_equal_the_whole(character, rigged, tmp_path):
    r, _ = rigged
    rig = bbw.read_gltf_rig(character, exclude_joints=["ro?t"])
    assert "GltfRig" in repr(rig) and rig.handles.num_weights == len(rig.groups)
    cw = bbw.character_weights(rig.surface_parts(), rig.handles, groups=rig.groups,
                               bridge_distance=bbw.BRIDGE_DEFAULT, target_elements=ELEMENTS)
    for a, b in zip(cw["W"], r["W"]):
        np.testing.assert_array_equal(a, b)
    assert cw["error_bound"] == r["error_bound"]
    out = str(tmp_path / "pieces.gltf")
    wr = bbw.write_gltf_rig(out, rig, cw["W"], influences=8, weight_bits=8)
    assert wr["influence_sets"] == 2 and wr["files"][0] == out
    back = bbw.read_gltf_rig(out)
    assert back.parts[0]["J"].shape[1] == 8


def test_skinning_transforms(rigged):
    r, _ = rigged
    rig = r["rig"]
    rest = bbw.gltf_skinning_transforms(rig)
    assert rest.shape == (56, 4, 4)
    np.testing.assert_allclose(rest, np.broadcast_to(np.eye(4), rest.shape), atol=1e-6)  # float32 in the file
    s, c = np.sin(0.25), np.cos(0.25)  # half of 0.5 rad about z
    T = bbw.gltf_skinning_transforms(rig, {"LeftArm": (0, 0, s, c)})
    names = [j["name"] for j in rig.joints]
    moved = {names[j] for j in range(56) if np.abs(T[j] - np.eye(4)).max() > 1e-6}
    assert "LeftArm" in moved and "LeftHand" in moved and "RightArm" not in moved
    # by index, as pairs: the same
    T2 = bbw.gltf_skinning_transforms(rig, [(names.index("LeftArm"), [0, 0, s, c])])
    np.testing.assert_allclose(T, T2)
    with pytest.raises(bbw.InvalidInput, match="no joint named 'Tail'"):
        bbw.gltf_skinning_transforms(rig, {"Tail": (0, 0, 0, 1)})
    with pytest.raises(bbw.InvalidInput, match="out of range"):
        bbw.gltf_skinning_transforms(rig, {99: (0, 0, 0, 1)})


def glb_without_skin(path):
    """A valid one-triangle glTF without a skin."""
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32).tobytes()
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"mesh": 0}], "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
           "buffers": [{"byteLength": len(pos)}],
           "bufferViews": [{"buffer": 0, "byteLength": len(pos)}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                          "min": [0, 0, 0], "max": [1, 1, 0]}]}
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(pos), 0x004E4942) + pos
    with open(path, "wb") as f:
        f.write(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)


def test_errors(character, rigged, tmp_path):
    r, _ = rigged
    missing = str(tmp_path / "missing.glb")
    with pytest.raises(bbw.ParseError) as e:
        bbw.read_gltf_rig(missing)
    assert "missing.glb" in str(e.value)
    with pytest.raises(bbw.ParseError, match="missing.glb"):
        bbw.rig(missing, str(tmp_path / "o.glb"))
    plain = str(tmp_path / "plain.glb")
    glb_without_skin(plain)
    with pytest.raises(bbw.InvalidInput, match="plain.glb.*skin"):
        bbw.read_gltf_rig(plain)
    with pytest.raises(bbw.InvalidInput, match="plain.glb"):
        bbw.rig(plain, str(tmp_path / "o.glb"))
    garbage = tmp_path / "garbage.glb"
    garbage.write_bytes(b"glTF not really")
    with pytest.raises(bbw.ParseError, match="garbage.glb"):
        bbw.read_gltf_rig(str(garbage))
    with pytest.raises(bbw.InvalidInput, match="Tail_\\*"):
        bbw.read_gltf_rig(character, exclude_joints=["Tail_*"])
    rig = r["rig"]
    with pytest.raises(bbw.InvalidInput):
        bbw.write_gltf_rig(str(tmp_path / "x.glb"), rig, r["W"][:-1])  # a part missing
    with pytest.raises(bbw.InvalidInput):
        bbw.write_gltf_rig(str(tmp_path / "x.glb"), rig, r["W"], influences=5)
    with pytest.raises(bbw.InvalidInput, match="weight_bits"):
        bbw.write_gltf_rig(str(tmp_path / "x.glb"), rig, r["W"], weight_bits=12)
    assert not (tmp_path / "x.glb").exists()
    with pytest.raises(TypeError, match="unexpected keyword 'resolution'"):
        bbw.rig(character, str(tmp_path / "o.glb"), resolution=5)
    with pytest.raises(bbw.InvalidInput, match="influences"):
        bbw.rig(character, str(tmp_path / "o.glb"), influences=6)
    # Strict: the first adaptation (or unbound joint) is refused, naming the file.
    with pytest.raises(bbw.InvalidInput, match="character.glb"):
        bbw.rig(character, str(tmp_path / "o.glb"), exclude_joints="root", strict=True,
                target_elements=ELEMENTS)
    # Cancelled by the callback: nothing written.
    with pytest.raises(bbw.Cancelled):
        bbw.rig(character, str(tmp_path / "o.glb"), exclude_joints="root",
                target_elements=ELEMENTS, progress=lambda f, s: False)
    assert not (tmp_path / "o.glb").exists()
