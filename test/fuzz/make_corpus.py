#!/usr/bin/env python3
"""Writes the seed corpus of the fuzz targets (test/fuzz/corpus/<target>/):
small valid files of each format LOCUS reads, and a few near misses, so that
fuzzing starts from every branch of the readers. Run from anywhere; the
committed corpus is this script's output (plus regression inputs of findings,
named regress-*)."""
import math
import os
import struct

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")


def put(target, name, data):
    d = os.path.join(ROOT, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def sphere(n):
    pts = []
    for i in range(n):
        z = 1 - 2 * (i + 0.5) / n
        r = math.sqrt(max(0.0, 1 - z * z))
        a = i * 2.399963
        pts.append((r * math.cos(a), r * math.sin(a), z))
    return pts


P = sphere(12)

# PCD: ascii, binary, with normals, organized with NaN.
head = ("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\n"
        "SIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH %d\nHEIGHT 1\n"
        "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS %d\nDATA %s\n")
put("fuzz_read_pcd", "ascii.pcd", head % (len(P), len(P), "ascii") +
    "".join("%g %g %g\n" % p for p in P))
put("fuzz_read_pcd", "binary.pcd", (head % (len(P), len(P), "binary")).encode() +
    b"".join(struct.pack("<3f", *p) for p in P))
put("fuzz_read_pcd", "normals.pcd",
    "VERSION 0.7\nFIELDS x y z normal_x normal_y normal_z curvature\nSIZE 4 4 4 4 4 4 4\n"
    "TYPE F F F F F F F\nCOUNT 1 1 1 1 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA ascii\n"
    "0 0 0 0 0 1 0\n1 0 0 0 0 1 0\n0 1 0 0 0 1 0\n")
put("fuzz_read_pcd", "organized.pcd",
    "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
    "WIDTH 2\nHEIGHT 2\nPOINTS 4\nDATA ascii\n0 0 0 0\nnan nan nan 0\n1 1 0 0\n0 1 0 0\n")
put("fuzz_read_pcd", "lying.pcd", head % (50, 50, "binary"))

# PLY: ascii with faces, binary little endian with normals.
ply = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
       "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
       "0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n")
put("fuzz_read_ply", "ascii.ply", ply)
bply = ("ply\nformat binary_little_endian 1.0\nelement vertex %d\nproperty float x\n"
        "property float y\nproperty float z\nproperty float nx\nproperty float ny\n"
        "property float nz\nend_header\n" % len(P)).encode()
bply += b"".join(struct.pack("<6f", *(p + p)) for p in P)
put("fuzz_read_ply", "binary.ply", bply)
put("fuzz_read_ply", "double_be.ply",
    ("ply\nformat binary_big_endian 1.0\ncomment x\nelement vertex 2\nproperty double x\n"
     "property double y\nproperty double z\nproperty uchar red\nend_header\n").encode() +
    b"".join(struct.pack(">3dB", *p, 7) for p in P[:2]))

# Text: xyz, pts (count line, intensity), txt (commas). The first byte picks
# the extension: 0 .xyz, 1 .pts, 2 .txt.
put("fuzz_read_xyz", "xyz", b"\x00" + "".join("%g %g %g\n" % p for p in P).encode())
put("fuzz_read_xyz", "xyz_normals",
    b"\x00" + "".join("%g %g %g %g %g %g\n" % (p + p) for p in P).encode())
put("fuzz_read_xyz", "pts", b"\x01" + ("%d\n" % len(P) +
                                        "".join("%g %g %g 12 1 2 3\n" % p for p in P)).encode())
put("fuzz_read_xyz", "txt", b"\x02" + ("# comment\n" +
                                        "".join("%g,%g,%g\n" % p for p in P)).encode())

# OBJ: vertices, normals, faces, polylines with groups.
put("fuzz_read_obj", "mesh.obj",
    "# mesh\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 1 3 -1\n")
put("fuzz_read_obj", "lines.obj",
    "# LOCUS lines\ng d1_lines\nv 0 0 0\nv 1 0 0\nv 2 0 0\nl 1 2 3\ng d2_lines\nv 0 1 0\nl -1 1\n")

# OFF: plain, with normals (NOFF), with colours.
put("fuzz_read_off", "plain.off", "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n")
put("fuzz_read_off", "noff.off", "NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n")
put("fuzz_read_off", "coff.off", "COFF\n# c\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n"
    "0 1 0 0 0 255 255\n3 0 1 2 255 0 0\n")


def las(points, fmt, minor):
    rec = {0: 20, 1: 28, 2: 26, 3: 34}[fmt]
    hsize = 227 if minor < 3 else 235
    h = bytearray(hsize)
    h[0:4] = b"LASF"
    h[24] = 1
    h[25] = minor
    struct.pack_into("<H", h, 94, hsize)
    struct.pack_into("<I", h, 96, hsize)
    struct.pack_into("<I", h, 100, 0)
    h[104] = fmt
    struct.pack_into("<H", h, 105, rec)
    struct.pack_into("<I", h, 107, len(points))
    struct.pack_into("<3d", h, 131, 0.001, 0.001, 0.001)
    struct.pack_into("<3d", h, 155, 1000.0, 2000.0, 0.0)
    body = bytearray()
    for p in points:
        r = bytearray(rec)
        struct.pack_into("<3i", r, 0, *(int(v * 1000) for v in p))
        body += r
    return bytes(h) + bytes(body)


put("fuzz_read_las", "f0.las", las(P, 0, 2))
put("fuzz_read_las", "f2.las", las(P, 2, 2))
put("fuzz_read_las", "f1_14.las", las(P[:3], 1, 4))

# VTK polylines (legacy 4.2 and 5.1 layouts) with LOCUS's arrays.
put("fuzz_read_vtk", "lines42.vtk",
    "# vtk DataFile Version 4.2\nLOCUS lines\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n"
    "0 0 0 1 0 0 2 0 0\nLINES 1 4\n3 0 1 2\nPOINT_DATA 3\nSCALARS family int 1\n"
    "LOOKUP_TABLE default\n0 0 0\nSCALARS curvature float 1\nLOOKUP_TABLE default\n"
    "0.5 0.5 0.5\n")
put("fuzz_read_vtk", "lines51.vtk",
    "# vtk DataFile Version 5.1\nvtk output\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n"
    "0 0 0 1 0 0 2 0 0\nLINES 2 3\nOFFSETS vtktypeint64\n0 3\nCONNECTIVITY vtktypeint64\n"
    "0 1 2\n")
put("fuzz_read_vtk", "mesh.vtk",
    "# vtk DataFile Version 3.0\nmesh\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n"
    "0 0 0 1 0 0 0 1 0\nPOLYGONS 1 4\n3 0 1 2\n")


# The chain: flags, row, then int16 points on a 1/256 grid (a bumpy patch and
# a sphere), with and without normals.
def chain(flags, pts, normals=None):
    b = bytes([flags, 8])
    for i, p in enumerate(pts):
        b += struct.pack("<3h", *(max(-32768, min(32767, int(v * 256))) for v in p))
        if normals:
            b += struct.pack("<3b", *(int(v * 100) for v in normals[i]))
    return b


S = sphere(150)
put("fuzz_stage_chain", "sphere", chain(0x40, [tuple(4 * v for v in p) for p in S]))
put("fuzz_stage_chain", "sphere_normals",
    chain(0x41 | 0x06, [tuple(4 * v for v in p) for p in S], S))
patch = [(0.3 * i, 0.3 * j, 0.2 * math.sin(i) * math.cos(j)) for i in range(12) for j in range(12)]
put("fuzz_stage_chain", "patch_dup_nan", chain(0x40 | 0x18 | 0x02, patch))
put("fuzz_stage_chain", "tiny", chain(0x00, patch[:5]))
