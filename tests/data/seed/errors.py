#!/usr/bin/env python3
"""Pose error of the seed's trajectory rows against their targets.

Usage: python3 errors.py [full_path4_100.trj ...]   (standard library only)

Forward kinematics is written from SPEC section 2 (standard DH table plus the
tool frame), independently of the MATLAB mgd_tot.m. Targets follow SPEC section
5 with the seed's layout: 4 turns x 4 edges x N rows; row j (0-based) of an edge
targets corner + j*step*direction, step = 0.25/N, projected onto the sphere,
with Qf = [vx vy vz] built from x0 = (0, -1, 0).

Row j = 0 of each edge is not solved by the seed: on edge 1 it is the guess t0,
on edges 2-4 it repeats the last row of the previous edge while its target is
the corner. Those rows are reported apart from the solved ones (j >= 1).

Position error: |p - pf| (m). Orientation error: asin(|Q vect(Q^T Qf)|) (rad).
"""
import math
import sys

# SPEC section 2: a, d, alpha per joint.
DH = [
    (0.15, 0.525, -math.pi / 2),
    (0.770, 0.0, 0.0),
    (0.10, 0.0, math.pi / 2),
    (0.0, 0.740, -math.pi / 2),
    (0.0, 0.0, math.pi / 2),
    (0.0, 0.100, 0.0),
]
BETA = -25.2 * math.pi / 180
T_TOOL = [
    [math.cos(BETA), 0.0, -math.sin(BETA), -0.0785],
    [0.0, 1.0, 0.0, 0.0],
    [math.sin(BETA), 0.0, math.cos(BETA), 0.154],
    [0.0, 0.0, 0.0, 1.0],
]
CENTRE = (0.0, 1.0, 0.3)
RADIUS = 0.25
X0 = (0.0, -1.0, 0.0)
# Corners 1..4 (x, y) and the ground direction of the edge leaving each.
CORNERS = [(-0.125, 1.125), (-0.125, 0.875), (0.125, 0.875), (0.125, 1.125)]
DIRS = [(0.0, -1.0), (1.0, 0.0), (0.0, 1.0), (-1.0, 0.0)]
TURNS = 4


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def dh(theta, a, d, alpha):
    c, s = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    return [
        [c, -ca * s, sa * s, a * c],
        [s, ca * c, -sa * c, a * s],
        [0.0, sa, ca, d],
        [0.0, 0.0, 0.0, 1.0],
    ]


def fk(q):
    m = [[float(i == j) for j in range(4)] for i in range(4)]
    for theta, (a, d, alpha) in zip(q, DH):
        m = matmul(m, dh(theta, a, d, alpha))
    m = matmul(m, T_TOOL)
    return [m[i][3] for i in range(3)], [row[:3] for row in m[:3]]


def cross(u, v):
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])


def norm(u):
    return math.sqrt(sum(x * x for x in u))


def target(x, y):
    z = CENTRE[2] + math.sqrt(RADIUS ** 2 - (x - CENTRE[0]) ** 2 - (y - CENTRE[1]) ** 2)
    p = (x, y, z)
    vz = tuple((c - pi) / RADIUS for c, pi in zip(CENTRE, p))
    vx = cross(X0, vz)
    vx = tuple(-v / norm(vx) for v in vx)
    vy = cross(vz, vx)
    vy = tuple(v / norm(vy) for v in vy)
    qf = [[vx[i], vy[i], vz[i]] for i in range(3)]  # columns vx, vy, vz
    return p, qf


def errors(q, pf, qf):
    p, Q = fk(q)
    ep = norm([p[i] - pf[i] for i in range(3)])
    # R = Q^T Qf, w = Q vect(R)
    R = [[sum(Q[k][i] * qf[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    v = (0.5 * (R[2][1] - R[1][2]), 0.5 * (R[0][2] - R[2][0]), 0.5 * (R[1][0] - R[0][1]))
    w = [sum(Q[i][k] * v[k] for k in range(3)) for i in range(3)]
    return ep, math.asin(min(1.0, norm(w)))


def read_trj(path):
    with open(path) as f:
        head = f.readline().split()
        count = int(float(head[0]))
        rows = [[float(x) for x in line.split()] for line in f if line.strip()]
    if len(rows) != count or any(len(r) != 6 for r in rows):
        raise SystemExit(f"{path}: header says {count} rows, file has {len(rows)}")
    return rows


def report(path):
    rows = read_trj(path)
    if len(rows) % (4 * TURNS):
        raise SystemExit(f"{path}: {len(rows)} rows is not 4 turns x 4 edges")
    n = len(rows) // (4 * TURNS)
    step = 0.25 / n
    groups = {"solved": [], "t0": [], "corner": []}
    worst = {}
    for idx, q in enumerate(rows):
        edge = (idx // n) % 4
        j = idx % n
        x = CORNERS[edge][0] + j * step * DIRS[edge][0]
        y = CORNERS[edge][1] + j * step * DIRS[edge][1]
        ep, ee = errors(q, *target(x, y))
        kind = "solved" if j else ("t0" if edge == 0 else "corner")
        groups[kind].append((ep, ee, idx + 1))
    print(f"{path}: {len(rows)} rows, {n} per edge")
    for kind, label in (("solved", "solved rows (j>=1)"),
                        ("t0", "t0 rows (first of each turn)"),
                        ("corner", "corner rows (edges 2-4, j=0)")):
        g = groups[kind]
        ep_max = max(g, key=lambda r: r[0])  # first row of a tie
        ee_max = max(g, key=lambda r: r[1])
        print(f"  {label:32s} n={len(g):5d}  max pos {ep_max[0] * 1e3:.6f} mm (row {ep_max[2]})"
              f"  max orient {ee_max[1]:.6e} rad (row {ee_max[2]})")
    allg = [r for g in groups.values() for r in g]
    print(f"  {'all rows':32s} n={len(allg):5d}  max pos {max(r[0] for r in allg) * 1e3:.6f} mm"
          f"  max orient {max(r[1] for r in allg):.6e} rad")


if __name__ == "__main__":
    for p in sys.argv[1:] or ["full_path4_100.trj"]:
        report(p)
