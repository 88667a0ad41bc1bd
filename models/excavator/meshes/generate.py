#!/usr/bin/env python3
"""Writes the excavator's visual meshes (Wavefront OBJ, metres): the upper structure, the
cab (shell and glass), the car body, the crawler tracks (loop; frame, idler, sprocket and
rollers), the boom, the arm and the three buckets as extruded profiles, in each body's frame less the visual's `xyz` (the
`<visual shape="mesh" ... xyz=...>` puts them back), so the visual's origin stays the
centre of the box it replaces. Drawn only: the collision shapes stay the boxes.

Run from the repository root: python3 models/excavator/meshes/generate.py
"""
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def area(p):
    return 0.5 * sum(p[i][0] * p[(i + 1) % len(p)][1] - p[(i + 1) % len(p)][0] * p[i][1]
                     for i in range(len(p)))


def ears(p):
    """Triangles of a simple polygon (x, z) by ear clipping, as index triples."""
    idx = list(range(len(p)))
    if area(p) < 0:
        idx.reverse()
    out = []

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def inside(q, a, b, c):
        return cross(a, b, q) >= 0 and cross(b, c, q) >= 0 and cross(c, a, q) >= 0

    guard = 0
    while len(idx) > 3 and guard < 10000:
        guard += 1
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            a, b, c = p[i0], p[i1], p[i2]
            if cross(a, b, c) <= 1e-12:
                continue
            if any(inside(p[j], a, b, c) for j in idx if j not in (i0, i1, i2)):
                continue
            out.append((i0, i1, i2))
            del idx[k]
            break
    out.append(tuple(idx))
    return out


def extrude(profile, y0, y1, verts, tris):
    """A prism of `profile` ((x, z), a simple polygon) between y0 and y1, triangles wound
    outwards."""
    n = len(profile)
    base = len(verts)
    for y in (y0, y1):
        for x, z in profile:
            verts.append((x, y, z))
    ccw = area(profile) > 0  # counter-clockwise in (x, z)

    def add(a, b, c, normal):
        va, vb, vc = verts[a], verts[b], verts[c]
        u = [vb[k] - va[k] for k in range(3)]
        v = [vc[k] - va[k] for k in range(3)]
        nn = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
        if sum(nn[k] * normal[k] for k in range(3)) < 0:
            b, c = c, b
        tris.append((a, b, c))

    for (i, j, k) in ears(profile):
        add(base + i, base + j, base + k, (0, -1, 0))
        add(base + n + i, base + n + j, base + n + k, (0, 1, 0))
    for i in range(n):
        j = (i + 1) % n
        (x0, z0), (x1, z1) = profile[i], profile[j]
        # Outward in (x, z): the edge turned right for a counter-clockwise polygon.
        ex, ez = x1 - x0, z1 - z0
        out = (ez, 0, -ex) if ccw else (-ez, 0, ex)
        a, b, c, d = base + i, base + j, base + n + j, base + n + i
        add(a, b, c, out)
        add(a, c, d, out)


def extrude_z(profile, z0, z1, verts, tris):
    """A prism of `profile` ((x, y), a simple polygon) between z0 and z1: extruded along y
    in (x, z) and turned by (x, y, z) -> (x, -z, y), a proper rotation (windings kept)."""
    v, t = [], []
    extrude([(x, -y) for x, y in profile], z0, z1, v, t)
    base = len(verts)
    verts.extend((x, -z, y) for x, y, z in v)
    tris.extend((a + base, b + base, c + base) for a, b, c in t)


def circle(cx, cz, r, n, phase=0.0):
    return [(cx + r * math.cos(phase + 2 * math.pi * i / n), cz + r * math.sin(phase + 2 * math.pi * i / n))
            for i in range(n)]


def stadium(x0, x1, z, r, n):
    """A track's loop: two half circles of radius r about (x0, z) and (x1, z), x0 < x1."""
    p = [(x1 + r * math.cos(-math.pi / 2 + math.pi * i / n), z + r * math.sin(-math.pi / 2 + math.pi * i / n))
         for i in range(n + 1)]
    p += [(x0 + r * math.cos(math.pi / 2 + math.pi * i / n), z + r * math.sin(math.pi / 2 + math.pi * i / n))
          for i in range(n + 1)]
    return p


def bbox(verts):
    return [(min(v[k] for v in verts), max(v[k] for v in verts)) for k in range(3)]


def write(path, verts, tris, title, offset):
    ox, oy, oz = offset
    with open(path, "w") as f:
        f.write(f"# {title}\n# Written by models/excavator/meshes/generate.py; metres, the body's "
                f"frame less the visual's xyz ({ox} {oy} {oz}).\n")
        for x, y, z in verts:
            f.write(f"v {x - ox:.4f} {y - oy:.4f} {z - oz:.4f}\n")
        for a, b, c in tris:
            f.write(f"f {a + 1} {b + 1} {c + 1}\n")
    lo_hi = " ".join(f"{a - o:.2f}..{b - o:.2f}" for (a, b), o in zip(bbox(verts), offset))
    print(f"{os.path.relpath(path, os.getcwd())}: {len(verts)} vertices, {len(tris)} triangles, "
          f"extent x y z {lo_hi}")


def boom():
    # A bent (banana) mono boom, foot pin at 0, tip pin at 5.7 m, the knee over the boom
    # cylinders' eyes (2.2 m, z -0.35) and under the arm cylinder's foot (2.27 m, z 0.74).
    p = [(-0.25, -0.2), (1.0, -0.3), (2.2, -0.42), (3.4, -0.3), (5.85, -0.22), (5.95, 0.12),
         (3.4, 0.55), (2.3, 0.82), (1.0, 0.55), (-0.25, 0.28)]
    v, t = [], []
    extrude(p, -0.3, 0.3, v, t)
    write(os.path.join(ROOT, "boom", "boom.obj"), v, t, "Excavator boom", (2.85, 0, 0.2))


def arm():
    # The arm (stick): the cylinder eye behind the boom pin (-0.457, -0.143), the bucket
    # cylinder's foot on top (0.71, 0.7), tapering to the bucket pin at 2.9 m.
    p = [(-0.6, -0.25), (0.2, -0.3), (2.95, -0.13), (3.02, 0.0), (2.95, 0.13), (1.0, 0.62),
         (0.6, 0.8), (0.2, 0.5), (-0.6, 0.02)]
    v, t = [], []
    extrude(p, -0.2, 0.2, v, t)
    write(os.path.join(ROOT, "arm", "arm.obj"), v, t, "Excavator arm", (1.45, 0, 0.05))


def bucket(name, breadth):
    # Side profile: from the cutting edge (1.35, -0.55) up the back plate, over the top past
    # the link pin (0.256, 0.281) and the arm pin (0, 0), down the rear to the heel; the
    # opening between the heel and the edge faces down and back (the model's mouth normal
    # -0.3 0 -1).
    outer = [(1.35, -0.55), (1.38, -0.2), (1.3, 0.1), (1.05, 0.3), (0.65, 0.38), (0.3, 0.34),
             (0.0, 0.15), (-0.08, -0.1), (-0.02, -0.35), (0.12, -0.5)]
    cx, cz = 0.62, -0.08
    t = 0.06
    inner = []
    for x, z in outer:
        dx, dz = x - cx, z - cz
        r = (dx * dx + dz * dz) ** 0.5
        s = (r - t) / r
        inner.append((cx + dx * s, cz + dz * s))
    shell = outer + inner[::-1]
    v, tr = [], []
    h = breadth / 2
    extrude(shell, -h, h, v, tr)
    side = 0.03
    extrude(outer, -h - side, -h, v, tr)
    extrude(outer, h, h + side, v, tr)
    # Teeth along the edge: four (small), five (medium), seven (large).
    n = {"small": 4, "medium": 5, "large": 7}[name]
    for i in range(n):
        y = -h + (i + 0.5) * breadth / n
        tooth = [(1.28, -0.5), (1.5, -0.62), (1.36, -0.45)]
        extrude(tooth, y - 0.04, y + 0.04, v, tr)
    write(os.path.join(ROOT, "bucket", name, "bucket.obj"), v, tr,
          f"Excavator bucket, {name}: breadth {breadth} m", (0.7, 0, -0.2))


def upper():
    # Revolving frame (collision box x -2.3..0.7, y +-1.25, z -0.1..1.1): the deck in front,
    # the engine hood and the rounded counterweight behind, the boom foot's bracket round
    # the pin (0.3, 0.9).
    deck = [(0.7, -0.1), (0.7, 0.45), (-0.9, 0.45), (-1.05, 1.0), (-2.05, 1.1), (-2.3, 0.85),
            (-2.3, 0.1), (-2.1, -0.1)]
    v, t = [], []
    extrude(deck, -1.25, 1.25, v, t)
    bracket = [(-0.3, 0.45), (0.65, 0.45), (0.55, 0.8), (0.4, 1.05), (0.2, 1.05), (0.0, 0.8)]
    extrude(bracket, -0.35, 0.35, v, t)
    extrude_z(circle(0, 0, 0.7, 16), -0.1, 0.05, v, t)  # the slewing ring's housing
    write(os.path.join(ROOT, "upper", "upper.obj"), v, t, "Excavator upper structure",
          (-0.8, 0, 0.5))


def cabin():
    # The cab (box 1.0 x 1.0 x 1.6 from its floor): a sloping windscreen at the front (+x),
    # the roof over it; the glass as thin panes just outside the shell (a second visual).
    shell = [(-0.5, 0.0), (0.5, 0.0), (0.5, 0.85), (0.38, 1.6), (-0.45, 1.6), (-0.5, 1.5)]
    v, t = [], []
    extrude(shell, -0.5, 0.5, v, t)
    write(os.path.join(ROOT, "upper", "cabin.obj"), v, t, "Excavator cab", (0, 0, 0.8))
    g, gt = [], []
    front = [(0.5, 0.9), (0.52, 0.9), (0.41, 1.55), (0.39, 1.55)]
    extrude(front, -0.45, 0.45, g, gt)
    side = [(-0.4, 0.8), (0.42, 0.8), (0.33, 1.5), (-0.4, 1.5)]
    extrude(side, 0.5, 0.515, g, gt)
    extrude(side, -0.515, -0.5, g, gt)
    write(os.path.join(ROOT, "upper", "cabin_glass.obj"), g, gt, "Excavator cab glass",
          (0, 0, 0.8))


def carriage():
    # Car body (collision box 2.8 x 2.0 x 0.7 about its centre): the centre frame, the cross
    # beams out to the track frames and the slewing ring under the upper (z 0.35..0.5).
    frame = [(-1.4, -0.2), (1.4, -0.2), (1.4, 0.1), (0.9, 0.35), (-0.9, 0.35), (-1.4, 0.1)]
    v, t = [], []
    extrude(frame, -0.7, 0.7, v, t)
    for x in (-0.9, 0.9):
        beam = [(x - 0.35, -0.15), (x + 0.35, -0.15), (x + 0.35, 0.2), (x - 0.35, 0.2)]
        extrude(beam, -1.0, 1.0, v, t)
    extrude_z(circle(0, 0, 0.9, 16), 0.35, 0.5, v, t)
    write(os.path.join(ROOT, "carriage", "carriage.obj"), v, t, "Excavator car body", (0, 0, 0))


def track():
    # A crawler track (collision shoes 4.5 x 0.6 x 0.8 together): the chain's loop round the
    # idler and the sprocket (half circles of 0.4 m at x +-1.85); the track frame, the idler,
    # the sprocket and five rollers, 1 cm proud of the chain's sides, in a second mesh.
    loop = stadium(-1.85, 1.85, 0.0, 0.4, 8)
    v, t = [], []
    extrude(loop, -0.3, 0.3, v, t)
    write(os.path.join(ROOT, "carriage", "track.obj"), v, t, "Excavator crawler track", (0, 0, 0))
    w, wt = [], []
    for x in (-1.85, 1.85):
        extrude(circle(x, 0.0, 0.3, 12, math.pi / 12), -0.31, 0.31, w, wt)
    for i in range(5):
        extrude(circle(-1.2 + 0.6 * i, -0.22, 0.12, 8), -0.31, 0.31, w, wt)
    extrude([(-1.6, -0.1), (1.6, -0.1), (1.6, 0.2), (-1.6, 0.2)], -0.31, 0.31, w, wt)  # track frame
    write(os.path.join(ROOT, "carriage", "track_wheels.obj"), w, wt,
          "Excavator track frame, idler, sprocket and rollers", (0, 0, 0))


if __name__ == "__main__":
    upper()
    cabin()
    carriage()
    track()
    boom()
    arm()
    for name, b in (("small", 0.45), ("medium", 0.75), ("large", 1.05)):
        bucket(name, b)
