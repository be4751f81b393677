"""Every error path of the module: the library's exceptions with its messages."""
import numpy as np
import pytest

import bbw


@pytest.fixture
def bar():
    ex = bbw.make_example("bar")
    b, bc = bbw.boundary_conditions(ex["V"], ex["T"], ex["handles"])
    return ex, b, bc


def test_hierarchy():
    assert issubclass(bbw.ParseError, bbw.Error) and issubclass(bbw.ParseError, ValueError)
    assert issubclass(bbw.InvalidInput, bbw.Error) and issubclass(bbw.InvalidInput, ValueError)
    assert issubclass(bbw.ResourceLimit, MemoryError) and issubclass(bbw.Cancelled, bbw.Error)
    assert issubclass(bbw.Error, RuntimeError)


def test_parse_errors(tmp_path):
    with pytest.raises(bbw.ParseError, match="cannot open") as e:
        bbw.read_triangle_mesh(str(tmp_path / "missing.obj"))
    assert e.value.file.endswith("missing.obj") and e.value.line == 0
    bad = tmp_path / "bad.tgf"
    bad.write_text("1 0 0 0\n2 1 0 0\n#\n1 7\n#\n")
    with pytest.raises(bbw.Error):
        bbw.read_tgf(str(bad))
    d = tmp_path / "bad.dmat"
    d.write_text("2 2\n1 2 x\n")
    with pytest.raises(bbw.ParseError) as e:
        bbw.read_dmat(str(d))
    assert str(e.value).startswith(str(d)) and e.value.reason
    o = tmp_path / "bad.obj"
    o.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    with pytest.raises(bbw.ParseError) as e:
        bbw.read_triangle_mesh(str(o))
    assert e.value.line == 4 and str(e.value).startswith(f"{o}:4:")
    j = tmp_path / "bad.json"
    j.write_text("{")
    with pytest.raises(bbw.ParseError):
        bbw.read_handles_json(str(j))


def test_invalid_input(bar, tmp_path):
    ex, b, bc = bar
    V, T = ex["V"], ex["T"]
    with pytest.raises(bbw.InvalidInput):
        bbw.weights(V, T, b, bc[:, :2][:-1])  # sizes disagree
    with pytest.raises(bbw.InvalidInput, match="tol"):
        bbw.weights(V, T, b, bc, tol=-1)
    with pytest.raises(bbw.Error, match="normalize|divide"):
        bbw.weights(V, T, b, bc, normalize="sideways")
    with pytest.raises(TypeError, match="unexpected keyword 'tolerance'"):
        bbw.weights(V, T, b, bc, tolerance=1)
    off = bbw.Handles(np.array([[10.0, 10.0]]), P=np.array([0]))
    with pytest.raises(bbw.InvalidInput, match="point handle 0"):
        bbw.boundary_conditions(V, T, off)
    with pytest.raises(bbw.InvalidInput):
        bbw.Handles(np.zeros((2, 2)), BE=np.array([[0, 5]])).validate("rig")
    with pytest.raises(bbw.InvalidInput):
        bbw.validate_domain(V, np.array([[0, 1, 99999]]))
    with pytest.raises(bbw.InvalidInput):
        bbw.top_k(np.ones((2, 3)) / 3, 0)
    with pytest.raises(bbw.InvalidInput, match="pose"):
        bbw.lbs(V, np.ones((len(V), 1)), np.zeros((1, 2, 2)))
    scaled = np.array([np.diag([2.0, 2.0, 2.0, 1.0])] * 3)
    with pytest.raises(bbw.InvalidInput):
        bbw.dqs(V, np.full((len(V), 3), 1 / 3), scaled)
    with pytest.raises(bbw.InvalidInput):
        bbw.forward_kinematics(ex["handles"], np.zeros((2, 4)))
    with pytest.raises(bbw.InvalidInput):
        bbw.make_example("nonesuch")
    with pytest.raises(bbw.InvalidInput, match="weight_bits"):
        bbw.write_gltf(str(tmp_path / "x.glb"), np.zeros((3, 3)), np.array([[0, 1, 2]]),
                       np.ones((3, 1)), bbw.Handles(np.zeros((1, 3)), P=np.array([0])), weight_bits=12)
    with pytest.raises(bbw.Error):
        bbw.write_dmat(str(tmp_path / "no" / "such" / "dir.dmat"), np.ones((2, 2)))


def test_resource_limit_and_cancel(bar):
    ex, b, bc = bar
    with pytest.raises(bbw.ResourceLimit):
        bbw.weights(ex["V"], ex["T"], b, bc, max_memory=1000)
    shape = bbw.Shape2D([np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])], "square")
    H = bbw.Handles(np.array([[0.5, 0.5]]), P=np.array([0]))
    with pytest.raises(bbw.Cancelled):
        bbw.mesh_shape_2d(shape, H, progress=lambda f, s: False)
    with pytest.raises(bbw.InvalidInput, match="point handle 0"):
        bbw.mesh_shape_2d(shape, bbw.Handles(np.array([[5.0, 5.0]]), P=np.array([0])))
