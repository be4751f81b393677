#!/usr/bin/env python3
"""Point handles for benchmarks: K vertices of a mesh by farthest point sampling, as a TGF.

    python3 bench/point_handles.py MESH K [--inward F] > handles.tgf

MESH is a Medit .mesh, an .off or an .obj (only its vertices are read). Sampling starts at
vertex 0 and adds, each time, the vertex farthest (Euclidean) from those taken, so the
handles spread over the shape like the armadillo-120k ones in ../shared/data. --inward F
(surfaces only) moves each handle F times the bounding box's diagonal against its vertex
normal (area-weighted, oriented outward by the sign of the enclosed volume): `bbw mesh`
wants handles strictly inside a surface, and surface vertices lie on it. Pure Python.
"""
import argparse
import math
import sys


def read_mesh(path):
    """Vertices and triangles (fans of larger polygons; none for .mesh)."""
    with open(path) as f:
        text = f.read()
    if path.endswith(".mesh"):
        lines = text.split("\n")
        at = next((i for i, l in enumerate(lines) if l.strip() == "Vertices"), None)
        if at is None:
            sys.exit(f"{path}: no Vertices section")
        n = int(lines[at + 1])
        return [tuple(map(float, lines[at + 2 + a].split()[:3])) for a in range(n)], []
    polygons = []
    if path.endswith(".off"):
        tok = text.split()
        i = 1 if tok[0] == "OFF" else 0
        n, m = int(tok[i]), int(tok[i + 1])
        i += 3
        V = [tuple(map(float, tok[i + 3 * a : i + 3 * a + 3])) for a in range(n)]
        i += 3 * n
        for _ in range(m):
            c = int(tok[i])
            polygons.append([int(t) for t in tok[i + 1 : i + 1 + c]])
            i += 1 + c
    elif path.endswith(".obj"):
        V = []
        for l in text.split("\n"):
            if l.startswith("v "):
                V.append(tuple(map(float, l.split()[1:4])))
            elif l.startswith("f "):
                polygons.append([int(t.split("/")[0]) - 1 for t in l.split()[1:]])
    else:
        sys.exit(f"{path}: expected .mesh, .off or .obj")
    F = [(p[0], p[j], p[j + 1]) for p in polygons for j in range(1, len(p) - 1)]
    return V, F


def outward_normals(V, F):
    N = [[0.0, 0.0, 0.0] for _ in V]
    volume = 0.0
    for a, b, c in F:
        u = [V[b][d] - V[a][d] for d in range(3)]
        w = [V[c][d] - V[a][d] for d in range(3)]
        n = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]]
        volume += sum(V[a][d] * n[d] for d in range(3))
        for i in (a, b, c):
            for d in range(3):
                N[i][d] += n[d]
    sign = 1.0 if volume >= 0.0 else -1.0
    for n in N:
        length = math.sqrt(sum(x * x for x in n)) or 1.0
        for d in range(3):
            n[d] *= sign / length
    return N


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mesh")
    ap.add_argument("k", type=int)
    ap.add_argument("--inward", type=float, default=0.0)
    a = ap.parse_args()
    V, F = read_mesh(a.mesh)
    if a.inward and not F:
        sys.exit(f"{a.mesh}: --inward needs a surface (.off or .obj)")
    if not 1 <= a.k <= len(V):
        sys.exit(f"{a.mesh}: K must be between 1 and {len(V)} (its vertex count)")
    dist = [math.inf] * len(V)
    picked = [0]
    for _ in range(a.k - 1):
        c = V[picked[-1]]
        for j, p in enumerate(V):
            dist[j] = min(dist[j], (p[0] - c[0]) ** 2 + (p[1] - c[1]) ** 2 + (p[2] - c[2]) ** 2)
        picked.append(max(range(len(V)), key=dist.__getitem__))
    N = outward_normals(V, F) if a.inward else None
    diagonal = math.sqrt(sum((max(v[d] for v in V) - min(v[d] for v in V)) ** 2 for d in range(3)))
    out = sys.stdout
    for n, i in enumerate(picked):
        p = [V[i][d] - (a.inward * diagonal * N[i][d] if N else 0.0) for d in range(3)]
        out.write("%d %.17g %.17g %.17g\n" % (n + 1, *p))
    out.write("#\n#\n")


if __name__ == "__main__":
    main()
