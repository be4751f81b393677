"""bbw: bounded biharmonic weights (Jacobson et al. 2011) from Python.

A thin layer over the C++ library (the compiled extension ``bbw._bbw``); see docs/python.md.
Arrays are numpy. Errors are ``bbw.Error`` and its subclasses (``ParseError``,
``InvalidInput``, ``Cancelled``, ``ResourceLimit``) with the library's messages.
"""

import inspect as _inspect

from . import _bbw
from ._bbw import *  # noqa: F401,F403  the bindings
from ._bbw import (Error, ParseError, InvalidInput, Cancelled, ResourceLimit,  # noqa: F401
                   Handles, Shape2D, WeightsResult, HandleReport, GltfRig)

__all__ = [n for n in dir(_bbw) if not n.startswith("_")] + [
    "weights", "mesh_shape_2d", "mesh_surface_3d", "character_weights", "rig"]

# The solver's and the mesher's keywords, with the defaults of default-constructed
# bbw::BbwOptions and bbw::MeshingOptions (read now, from the compiled library).
SOLVER_DEFAULTS = _bbw.default_solver_options()
MESHING_DEFAULTS = _bbw.default_meshing_options()
# write_gltf_rig's and rig()'s writing keywords (bbw::GltfRigWriteOptions).
RIG_DEFAULTS = _bbw.default_rig_options()


def _with_defaults(fn, positional, extra, defaults):
    """Gives fn a signature listing every keyword with its library default."""
    params = [_inspect.Parameter(n, _inspect.Parameter.POSITIONAL_OR_KEYWORD) for n in positional]
    params += [_inspect.Parameter(n, _inspect.Parameter.KEYWORD_ONLY, default=d) for n, d in extra]
    params += [_inspect.Parameter(n, _inspect.Parameter.KEYWORD_ONLY, default=d)
               for n, d in defaults.items()]
    fn.__signature__ = _inspect.Signature(params)
    return fn


def _split(options, *known):
    """Splits keywords among the given default dicts; unknown names raise TypeError."""
    parts = [dict() for _ in known]
    for k, v in options.items():
        for i, d in enumerate(known):
            if k in d:
                parts[i][k] = v
                break
        else:
            names = sorted(set().union(*known))
            raise TypeError(f"unexpected keyword '{k}' (known: {', '.join(names)})")
    return parts


def weights(V, T, b, bc, *, handles=None, progress=None, **options):
    """Bounded biharmonic weights on a domain (2D triangles or 3D tets).

    V (#V, dim) float, T (#T, dim+1) int, b (#b,) constrained vertices, bc (#b, #W) their
    values (see ``boundary_conditions``). Keywords are the solver settings of
    ``bbw weights`` (``SOLVER_DEFAULTS``: normalize, tol, max_iter, threads, ...);
    ``handles`` (optional) names the weights in the report; ``progress(fraction, stage)``
    is called now and then (at most every 50 ms) and cancels by returning False (the
    result then has status 'cancelled'). The GIL is released while solving.

    Returns a ``WeightsResult``: W, status, ok, error_bound (the certified max |W - W*|,
    None where none could be certified), kkt, handles (per handle: status, iterations,
    error_bound, raw_error_bound, ...), report() (the dict ``bbw weights --report`` writes,
    from the same library function), brief().
    Raises InvalidInput for inconsistent sizes, an unconstrained component or bad options.
    """
    (solver,) = _split(options, SOLVER_DEFAULTS)
    return _bbw._weights(V, T, b, bc, handles, progress, solver)


_with_defaults(weights, ["V", "T", "b", "bc"], [("handles", None), ("progress", None)],
               SOLVER_DEFAULTS)


def mesh_shape_2d(shape, handles, *, progress=None, **options):
    """Meshes a 2D shape (``Shape2D``, e.g. from ``read_shape_2d``) with its handles.

    Keywords: ``MESHING_DEFAULTS`` (min_angle, max_area, target_elements, ...). Returns a
    dict: V (#V, 2), T (#T, 3), handles (in 2D, every handle on the mesh), report.
    """
    (meshing,) = _split(options, MESHING_DEFAULTS)
    return _bbw._mesh_shape_2d(shape, handles, progress, meshing)


_with_defaults(mesh_shape_2d, ["shape", "handles"], [("progress", None)], MESHING_DEFAULTS)


def mesh_surface_3d(V, F, handles, *, progress=None, **options):
    """Tetrahedralises the inside of a triangle surface (closed or not) with its handles.

    Keywords: ``MESHING_DEFAULTS`` (radius_edge, max_volume, target_elements,
    force_robust, ...). Returns a dict: V (#V, 3), T (#T, 4), handles, report (which path
    ran, and why).
    """
    (meshing,) = _split(options, MESHING_DEFAULTS)
    return _bbw._mesh_surface_3d(V, F, handles, progress, meshing)


_with_defaults(mesh_surface_3d, ["V", "F", "handles"], [("progress", None)], MESHING_DEFAULTS)


# CharacterOptions::bridge_distance: the library's default, BRIDGE_DEFAULT (2% of the
# size: a part no bone reaches within it is joined to the body's solid), what every front
# end uses; 0 never bridges. None where there is no character path.
BRIDGE_DISTANCE = getattr(_bbw, "CHARACTER_BRIDGE_DISTANCE", None)
BRIDGE_DEFAULT = getattr(_bbw, "BRIDGE_DEFAULT", None)


def character_weights(parts, handles, *, groups=None, strict=False,
                      bridge_distance=BRIDGE_DISTANCE, progress=None, **options):
    """Weights at every vertex of every part of a character (include/bbw/character.hpp).

    parts: a list of (name, V, F) (or (V, F), or dicts with V, F and name), triangle
    surfaces in the skeleton's space, any orientation, open or closed, separate or
    overlapping. handles: the skeleton (``Handles``). Keywords: the meshing settings
    (``MESHING_DEFAULTS``, e.g. target_elements: the domain resolution) and the solver's
    (``SOLVER_DEFAULTS``). groups: optional (#W,) group of each weight function.
    strict: every adaptation raises InvalidInput instead. bridge_distance: a part no bone
    reaches within this gap (model units) of the bound solid is joined to it
    ("bridged_part"); farther ones inherit ("inherited_part"); 0 never bridges, BRIDGE_DEFAULT
    (the default) is 2% of the size. A bone with nothing inside the character (a root below
    the feet, an IK target) gets weight 0 and is reported ("unbound_handle").

    Returns a dict: W (per part, (#V_part, G)), adaptations (kind, message: what was
    changed so the input could be bound), status, ok, kkt, error_bound (certified, None
    where none could be), brief, report (the weights report of the solve on the domain,
    per-handle bounds included), domain, timings.
    """
    if not _bbw.has_character:
        raise Error("this build of bbw has no character path (src/character is missing)")
    meshing, solver = _split(options, MESHING_DEFAULTS, SOLVER_DEFAULTS)
    return _bbw._character_weights(parts, handles, groups, strict, float(bridge_distance),
                                   progress, meshing, solver)


_with_defaults(character_weights, ["parts", "handles"],
               [("groups", None), ("strict", False), ("bridge_distance", BRIDGE_DISTANCE),
                ("progress", None)],
               {**MESHING_DEFAULTS, **SOLVER_DEFAULTS})


def rig(input, output, *, exclude_joints=(), strict=False, bridge_distance=BRIDGE_DISTANCE,
        progress=None, **options):
    """`bbw rig`: a rigged glTF in, the same asset with BBW skin weights out.

    Reads ``input`` (.glb / .gltf with a skin; read_gltf_rig), binds every skinned part on
    one domain (character_weights, each joint one weight function: include/bbw/gltf_rig.hpp)
    and, when the solve is certified, writes ``output`` (.glb / .gltf) with only
    JOINTS_n / WEIGHTS_n replaced (write_gltf_rig). Keywords: ``RIG_DEFAULTS`` (influences
    4 or 8, weight_bits 8 or 16), the meshing settings (``MESHING_DEFAULTS``) and the
    solver's (``SOLVER_DEFAULTS``). exclude_joints: names or glob patterns of joints that
    must not deform. strict: every adaptation (a joint that cannot be bound included) raises
    InvalidInput instead. bridge_distance: as character_weights'. The GIL is released
    throughout; ``progress(fraction, stage)`` returning False raises Cancelled (nothing written).

    Returns a dict: output (None when the solve did not certify: nothing written), rig
    (the GltfRig read), W (per part, (#V_part, #G)), adaptations, joint_mapping_notes,
    status, ok, kkt, error_bound, brief, report (the weights report, per-handle bounds
    included), meshing, written (write_gltf_rig's report), timings.
    Raises ParseError / InvalidInput with the library's messages (naming the file).
    """
    if not _bbw.has_character:
        raise Error("this build of bbw has no character path (src/character is missing)")
    writing, meshing, solver = _split(options, RIG_DEFAULTS, MESHING_DEFAULTS, SOLVER_DEFAULTS)
    writing = {**RIG_DEFAULTS, **writing}
    if isinstance(exclude_joints, str):
        exclude_joints = [exclude_joints]
    return _bbw._rig(str(input), str(output), list(exclude_joints), int(writing["influences"]),
                     int(writing["weight_bits"]), bool(strict), float(bridge_distance), progress,
                     meshing, solver)


_with_defaults(rig, ["input", "output"],
               [("exclude_joints", ()), ("strict", False), ("bridge_distance", BRIDGE_DISTANCE),
                ("progress", None)],
               {**RIG_DEFAULTS, **MESHING_DEFAULTS, **SOLVER_DEFAULTS})
