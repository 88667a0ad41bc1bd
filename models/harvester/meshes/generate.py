#!/usr/bin/env python3
"""Writes the harvester's visual meshes (Wavefront OBJ, metres, each in its body's frame:
the visuals have no `xyz`): the rear frame (chassis, engine hood, rear axle), the front
frame (chassis) and the cabin, the bogies, a lugged tyre with its rim, the crane pedestal,
column, main boom, outer boom and extension, and the head's frame with its feed rollers, as
extruded profiles (helpers of models/excavator/meshes/generate.py). Drawn only: the head's
collision box and the tires' discs stay as they are. `models/harvester/generate.py` names
the files in the component XMLs.

Run from the repository root: python3 models/harvester/meshes/generate.py
"""
import importlib.util
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
_spec = importlib.util.spec_from_file_location(
    "excavator_meshes", os.path.join(ROOT, "..", "excavator", "meshes", "generate.py"))
em = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(em)
extrude, extrude_z, circle = em.extrude, em.extrude_z, em.circle


def write(rel, verts, tris, title):
    em.write(os.path.join(ROOT, rel), verts, tris, title, (0, 0, 0))


def rear_frame():
    # Boxes it replaces: chassis 3 x 1.8 x 0.8 about (-0.4, 0, 0.1), engine 1.2 x 1.4 x 1
    # about (-0.9, 0, 0.7). The rigid rear axle under it through the hubs (-0.7, z -0.35).
    v, t = [], []
    extrude([(-1.9, -0.1), (-1.7, -0.3), (1.0, -0.3), (1.1, -0.15), (1.1, 0.3), (-1.9, 0.3)],
            -0.9, 0.9, v, t)
    extrude([(-1.85, 0.3), (0.1, 0.3), (-0.15, 0.85), (-0.45, 1.2), (-1.55, 1.2), (-1.85, 0.95)],
            -0.7, 0.7, v, t)
    extrude(circle(-0.7, -0.35, 0.13, 10), -0.9, 0.9, v, t)
    write("carrier/rear_frame.obj", v, t, "Harvester rear frame: chassis, engine hood, rear axle")


def front_frame():
    # Boxes it replaces: chassis 3.2 x 1.6 x 0.7 about (1.5, 0, 0.1), cabin 1.6 x 1.5 x 1.9
    # about (2.6, 0, 1.3) (its own visual, glazed colour).
    v, t = [], []
    extrude([(-0.1, -0.1), (0.1, -0.25), (2.9, -0.25), (3.1, -0.05), (3.1, 0.35), (-0.1, 0.35)],
            -0.8, 0.8, v, t)
    write("carrier/front_frame.obj", v, t, "Harvester front frame")
    c, ct = [], []
    extrude([(1.8, 0.35), (3.4, 0.35), (3.4, 1.25), (3.22, 2.15), (3.1, 2.25), (1.95, 2.25),
             (1.8, 2.1)], -0.75, 0.75, c, ct)
    write("carrier/cabin.obj", c, ct, "Harvester cabin")


def bogie():
    # Box 1.9 x 0.3 x 0.4 about (0, 0, -0.05): a beam with tapered ends.
    v, t = [], []
    extrude([(-0.95, -0.15), (-0.75, -0.25), (0.75, -0.25), (0.95, -0.15), (0.95, 0.05),
             (0.75, 0.15), (-0.75, 0.15), (-0.95, 0.05)], -0.15, 0.15, v, t)
    write("carrier/bogie.obj", v, t, "Harvester bogie beam")


def wheel():
    # The tyre (the tire model's radius 0.65 m, width 0.7 m): 24 lugs on the tread (3 cm
    # deep, inside the radius), axis y; the rim a lighter disc 1 cm proud of the sidewalls.
    n = 24
    p = []
    for i in range(n):
        a = 2 * math.pi * i / n
        for da, r in ((0.0, 0.65), (0.5, 0.65), (0.5, 0.62), (1.0, 0.62)):
            b = a + da * 2 * math.pi / n
            p.append((r * math.cos(b), r * math.sin(b)))
    v, t = [], []
    extrude(p, -0.35, 0.35, v, t)
    write("carrier/tyre.obj", v, t, "Harvester tyre, 0.65 m radius, 0.7 m wide")
    r, rt = [], []
    extrude(circle(0, 0, 0.38, 16), -0.36, 0.36, r, rt)
    write("carrier/rim.obj", r, rt, "Harvester wheel rim")


def crane():
    v, t = [], []
    # Pedestal, box 0.8 x 0.8 x 0.6 from its foot: an octagonal housing.
    extrude_z(circle(0, 0, 0.4 / math.cos(math.pi / 8), 8, math.pi / 8), 0.0, 0.6, v, t)
    write("crane/pedestal.obj", v, t, "Harvester crane pedestal")
    # Column, box 0.5 x 0.5 x 1.7 about (0.1, 0, 0.85): the lift cylinder's bracket at the
    # foot (0.45, 0.25), the boom pin's head (0.25, 1.5).
    v, t = [], []
    extrude([(-0.15, 0.0), (0.5, 0.0), (0.5, 0.4), (0.33, 0.55), (0.35, 1.4), (0.38, 1.55),
             (0.2, 1.72), (-0.1, 1.72), (-0.15, 1.6)], -0.25, 0.25, v, t)
    write("crane/column.obj", v, t, "Harvester crane column")
    # Main boom, box 4.8 x 0.35 x 0.45 about (2.3, 0, 0.05): tapering to the tip, the lift
    # cylinder's eye below (1.2, -0.3), the fold cylinder's foot (2.5, 0.45) and the rocker
    # pivot (4.45, 0.35) above.
    v, t = [], []
    extrude([(-0.15, -0.1), (0.2, -0.17), (1.0, -0.2), (1.2, -0.36), (1.4, -0.19), (4.6, -0.12),
             (4.72, 0.0), (4.6, 0.15), (4.5, 0.42), (4.35, 0.42), (4.2, 0.17), (2.65, 0.25),
             (2.5, 0.5), (2.35, 0.26), (0.2, 0.22), (-0.15, 0.12)], -0.175, 0.175, v, t)
    write("crane/boom.obj", v, t, "Harvester main boom")
    # Outer boom, box 3.5 x 0.3 x 0.35 from its pin: the link's lug (0.45, 0.3) on top.
    v, t = [], []
    extrude([(-0.1, -0.1), (0.15, -0.175), (3.5, -0.175), (3.5, 0.175), (0.6, 0.175),
             (0.5, 0.35), (0.38, 0.35), (0.25, 0.175), (-0.1, 0.1)], -0.15, 0.15, v, t)
    write("crane/outer_boom.obj", v, t, "Harvester outer boom")
    # Extension, box 2 x 0.22 x 0.25 behind its tip: the hanger's lug at the tip.
    v, t = [], []
    extrude([(-2.0, -0.1), (-1.95, -0.125), (-0.05, -0.125), (0.08, -0.06), (0.08, 0.06),
             (-0.05, 0.125), (-2.0, 0.125)], -0.11, 0.11, v, t)
    write("crane/extension.obj", v, t, "Harvester crane extension")


def head():
    # Head, collision box 0.9 x 0.9 x 1.2 about (0.05, 0, -0.45): the frame (tilt eye at
    # (0.3, -0.15)), two vertical feed rollers on its sides, the saw box at the butt.
    v, t = [], []
    extrude([(-0.35, -1.05), (0.35, -1.05), (0.5, -0.85), (0.5, -0.25), (0.38, 0.15),
             (-0.3, 0.15), (-0.4, -0.05), (-0.4, -0.85)], -0.25, 0.25, v, t)
    for y in (-0.26, 0.26):
        extrude_z(circle(0.12, y, 0.18, 12), -0.9, -0.3, v, t)
    extrude_z([(-0.4, -0.2), (0.45, -0.2), (0.45, 0.2), (-0.4, 0.2)], -1.05, -0.95, v, t)
    write("head/head.obj", v, t, "Harvester head: frame, feed rollers, saw box")


if __name__ == "__main__":
    rear_frame()
    front_frame()
    bogie()
    wheel()
    crane()
    head()
