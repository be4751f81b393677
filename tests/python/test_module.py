"""The bbw module: 2D and 3D, points, bones, cages, meshing, skinning, poses, glTF, and
results equal to the CLI's on the shared circle and hand."""
import inspect
import json
import threading
import time

import numpy as np
import pytest

import bbw


def solve(ex, **kw):
    b, bc = bbw.boundary_conditions(ex["V"], ex["T"], ex["handles"])
    return bbw.weights(ex["V"], ex["T"], b, bc, handles=ex["handles"], **kw)


def test_defaults_are_the_library_options():
    sig = inspect.signature(bbw.weights)
    defaults = bbw.default_solver_options()
    for name, value in defaults.items():
        assert sig.parameters[name].default == value
    assert defaults["accuracy"] == 1e-5 and defaults["tol"] == 0.0
    assert defaults["normalize"] == "divide"
    assert set(bbw.default_meshing_options()) <= set(inspect.signature(bbw.mesh_surface_3d).parameters)


def test_accuracy_bounds_the_returned_weights_and_usable_shortfalls():
    ex = bbw.make_example("gingerbread")
    r = solve(ex)
    assert r.ok and r.usable and r.error_bound <= 1e-5
    short = solve(ex, accuracy=1e-14, max_iter=3, normalize="none")
    assert not short.ok and short.usable and 1e-14 < short.error_bound <= 1 / 255


def test_points_2d():
    ex = bbw.make_example("bar")
    r = solve(ex)
    assert r.ok and r.status == "converged" and r.kkt < 1e-5
    W = r.W
    assert W.shape == (451, 3) and W.dtype == np.float64
    assert not W.flags["OWNDATA"]  # a view of the result's storage, not a copy
    assert W.min() >= 0 and W.max() <= 1
    np.testing.assert_allclose(W.sum(axis=1), 1, atol=1e-12)
    rep = r.report()
    assert rep["status"] == "converged" and rep["dim"] == 2 and rep["point_handles"] == 3
    assert [h["name"] for h in rep["per_handle"]] == ["left", "middle", "right"]
    assert len(r.handles) == 3 and r.handles[0].status == "converged"
    assert r.brief().startswith("converged: 3 weights on 451 vertices")


def test_bones_3d_reduce_to_2d():
    # bar3d's vertical bones through the bar's point handles: the 3D weights are close to
    # the 2D ones (the tets' discretisation differs from the triangles': within 1e-2).
    w2 = solve(bbw.make_example("bar")).W
    r3 = solve(bbw.make_example("bar3d"))
    assert r3.ok and r3.report()["bones"] == 3
    W3 = r3.W.reshape(5, 451, 3)
    for k in range(5):
        np.testing.assert_allclose(W3[k], w2, atol=1e-2)


def test_cage_2d():
    ex = bbw.make_example("bar")
    C = np.array([[-2, -0.5], [2, -0.5], [2, 0.5], [-2, 0.5]], float)
    H = bbw.Handles(C, P=np.arange(4), CE=np.array([[0, 1], [1, 2], [2, 3], [3, 0]]))
    assert H.num_weights == 4 and H.dim == 2
    b, bc = bbw.boundary_conditions(ex["V"], ex["T"], H)
    # Every boundary vertex is on the cage, interpolated linearly along its edge.
    V = ex["V"]
    on = (np.abs(np.abs(V[:, 0]) - 2) < 1e-12) | (np.abs(np.abs(V[:, 1]) - 0.5) < 1e-12)
    assert set(b) == set(np.flatnonzero(on))
    r = bbw.weights(V, ex["T"], b, bc, normalize="constraint")
    assert r.ok and "coupled" in r.report()
    np.testing.assert_allclose(r.W[b], bc, atol=1e-12)
    np.testing.assert_allclose(r.W.sum(axis=1), 1, atol=1e-9)
    # the bottom edge's midpoint: half the two bottom corners'
    mid = np.flatnonzero((np.abs(V[:, 0]) < 1e-12) & (np.abs(V[:, 1] + 0.5) < 1e-12))[0]
    np.testing.assert_allclose(r.W[mid], [0.5, 0.5, 0, 0], atol=1e-12)


def test_circle_equals_cli(tmp_path, data, cli):
    dom, tgf = data("planar/circle.obj"), data("planar/circle-points.tgf")
    cli("weights", dom, tgf, "-o", tmp_path / "w.dmat", "--binary", "--report", tmp_path / "r.json")
    rig = bbw.read_rig(dom, tgf)
    r = bbw.weights(rig["V"], rig["T"], rig["b"], rig["bc"], handles=rig["handles"])
    W_cli = bbw.read_dmat(str(tmp_path / "w.dmat"))
    assert np.array_equal(r.W, W_cli)
    ours, theirs = r.report(), json.loads((tmp_path / "r.json").read_text())
    # One library function writes both: every key and value equal, but the timings.
    def untimed(rep):
        rep = {k: v for k, v in rep.items() if k != "timings"}
        rep["per_handle"] = [{k: v for k, v in h.items() if k != "seconds"} for h in rep["per_handle"]]
        return rep
    assert untimed(ours) == untimed(theirs)
    assert set(ours["timings"]) == set(theirs["timings"])
    # The certified bounds are on the result too, per handle and overall.
    assert r.error_bound == ours["error_bound"] and 0 < r.error_bound < 1
    assert [h.error_bound for h in r.handles] == [h["error_bound"] for h in ours["per_handle"]]
    assert [h.raw_error_bound for h in r.handles] == [h["raw_error_bound"] for h in ours["per_handle"]]
    assert [h.certificate_steps for h in r.handles] == [h["certificate_steps"] for h in ours["per_handle"]]
    assert r.lambda_min_bound == ours["lambda_min_bound"] > 0


def test_hand_equals_cli_and_poses_like_deform(tmp_path, data, cli):
    dom, tgf, pose = data("rigs/hand.mesh"), data("rigs/hand.tgf"), data("rigs/hand-pose.dmat")
    cli("weights", dom, tgf, "-o", tmp_path / "w.dmat", "--binary")
    rig = bbw.read_rig(dom, tgf)
    H = rig["handles"]
    r = bbw.weights(rig["V"], rig["T"], rig["b"], rig["bc"], handles=H)
    assert r.ok and r.report()["bones"] == H.BE.shape[0]
    assert np.array_equal(r.W, bbw.read_dmat(str(tmp_path / "w.dmat")))
    # LBS with forward kinematics from libigl's relative rotations, as `bbw deform` does.
    P = bbw.forward_kinematics(H, bbw.read_bone_rotations(pose, H))
    assert P.shape == (H.num_weights, 4, 4)
    for extra, fn in [([], bbw.lbs), (["--influences", "4"], lambda V, W, P: bbw.lbs(V, W, P, influences=4)),
                      (["--dqs"], bbw.dqs)]:
        out = tmp_path / "posed.obj"
        cli("deform", dom, tmp_path / "w.dmat", tgf, "--pose", pose, "-o", out, *extra)
        U_cli, _ = bbw.read_triangle_mesh(str(out))
        U = fn(rig["V"], r.W, P)
        scale = np.ptp(rig["V"], axis=0).max()
        assert np.abs(U - U_cli).max() <= 1e-9 * scale, extra


def test_meshing_2d_and_3d():
    ex = bbw.make_example("bar")
    F = ex["T"]
    V3 = np.c_[ex["V"], np.zeros(len(ex["V"]))]
    shape = bbw.mesh_outline(V3, F, "bar")
    assert len(shape.loops) == 1
    H = bbw.Handles(np.array([[-1.5, 0.0], [1.5, 0.0]]), P=np.array([0, 1]))
    md = bbw.mesh_shape_2d(shape, H, target_elements=800)
    assert md["report"]["method"] == "cdt2" and md["T"].shape[1] == 3
    assert 500 < md["T"].shape[0] < 1100
    assert solve(md).ok
    # 3D: the boundary of bar3d, tetrahedralised around two bones.
    ex3 = bbw.make_example("bar3d")
    S = bbw.boundary_faces(ex3["T"])
    used = np.unique(S)
    remap = -np.ones(len(ex3["V"]), int)
    remap[used] = np.arange(len(used))
    Vs, Fs = ex3["V"][used], remap[S]
    Hb = bbw.Handles(np.array([[-1.5, 0, -0.1], [-1.5, 0, 0.1], [1.5, 0, -0.1], [1.5, 0, 0.1]]),
                     BE=np.array([[0, 1], [2, 3]]))
    stages = []
    md3 = bbw.mesh_surface_3d(Vs, Fs, Hb, target_elements=3000,
                              progress=lambda f, s: stages.append(s))
    assert md3["T"].shape[1] == 4 and md3["report"]["method"] in ("tetgen", "winding-number")
    r = solve(md3)
    assert r.ok and r.W.shape[1] == 2
    wn = bbw.winding_number(Vs, Fs, np.array([[0.0, 0, 0], [0, 0, 5]]))
    np.testing.assert_allclose(wn, [1, 0], atol=1e-6)
    # (the robust path follows the surface up to one tet: snap that far)
    el, bary = bbw.embed_points(md3["V"], md3["T"], Vs, snap_tol=0.05)
    Ws = bbw.interpolate(md3["V"], md3["T"], el, bary, r.W)
    np.testing.assert_allclose(Ws.sum(axis=1), 1, atol=1e-9)


def test_top_k_pose_files_and_pseudo_edges(tmp_path):
    W = np.array([[0.5, 0.3, 0.2], [0.1, 0.1, 0.8]])
    J, Wk, dev = bbw.top_k(W, 2)
    assert J.tolist() == [[0, 1], [2, 0]] or J.tolist() == [[0, 1], [2, -1]]
    np.testing.assert_allclose(Wk.sum(axis=1), 1)
    assert dev > 0
    H = bbw.Handles(np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), P=np.arange(3),
                    PE=np.array([[0, 1], [0, 2]]), names=["a", "b", "c"])
    (tmp_path / "p.json").write_text(json.dumps(
        {"handles": [{"handle": "b", "translate": [-1, 1, 0]}, {"handle": "c", "translate": [-1, -1, 0]}]}))
    P = bbw.read_pose(str(tmp_path / "p.json"), H)
    assert P.shape == (3, 4, 4)
    np.testing.assert_allclose(P[1][:3, 3], [-1, 1, 0])
    R = bbw.pseudo_edge_rotations(H, P)
    # b and c turned a quarter turn about z around a: a is rotated by 90 degrees.
    np.testing.assert_allclose(R[0][:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)


def test_gltf_round_trip(tmp_path):
    ex = bbw.make_example("bar3d")
    r = solve(ex)
    S = bbw.boundary_faces(ex["T"])
    out = str(tmp_path / "bar.glb")
    rep = bbw.write_gltf(out, ex["V"], S, r.W, ex["handles"])
    assert rep["vertices"] == len(ex["V"]) and rep["joints"] == 4 and rep["files"] == [out]
    back = bbw.read_gltf_skin(out)
    np.testing.assert_allclose(back["V"], ex["V"], atol=1e-6)
    assert back["weight_scale"] == 65535
    assert (back["Wq"].sum(axis=1) == 65535).all()


def test_progress_and_gil():
    ex = bbw.make_example("gingerbread", 2)
    b, bc = bbw.boundary_conditions(ex["V"], ex["T"], ex["handles"])
    seen = []
    r = bbw.weights(ex["V"], ex["T"], b, bc, progress=lambda f, s: seen.append((f, s)))
    assert r.ok and seen and all(0 <= f <= 1 for f, _ in seen)
    # Returning False cancels: the result says so.
    r = bbw.weights(ex["V"], ex["T"], b, bc, progress=lambda f, s: False)
    assert r.status == "cancelled" and not r.ok
    # An exception in the callback cancels and comes back out.
    def boom(f, s):
        raise KeyError("from the callback")
    with pytest.raises(KeyError, match="from the callback"):
        bbw.weights(ex["V"], ex["T"], b, bc, progress=boom)
    # The GIL is released while solving: another Python thread keeps running.
    counts = {"during": 0}
    done = threading.Event()

    def spin():
        while not done.is_set():
            counts["during"] += 1
    t0 = time.perf_counter()
    n0 = 0
    while time.perf_counter() - t0 < 0.2:
        n0 += 1
    alone_rate = n0 / 0.2
    th = threading.Thread(target=spin)
    th.start()
    t1 = time.perf_counter()
    r = bbw.weights(ex["V"], ex["T"], b, bc, threads=1)
    dt = time.perf_counter() - t1
    done.set()
    th.join()
    assert r.ok
    assert counts["during"] > 0.2 * alone_rate * dt, (counts, alone_rate, dt)
