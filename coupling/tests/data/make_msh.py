#!/usr/bin/env python3
"""Writes the Gmsh test meshes of coupling/tests/readers.rs (run from this directory).

square_hole: the square [0,3]^2 without the centre cell [1,2]^2, 8 unit quads, physical curves
"outer" (12 edges) and "hole" (4 edges), physical surface "soil". Written as msh 2.2 ASCII,
4.1 ASCII and 4.1 binary (little-endian, size_t = 8), node tags deliberately non-contiguous.
"""
import struct

pts = [(i, j) for j in range(4) for i in range(4)]
tag = lambda i, j: 101 + 7 * (i + 4 * j)          # non-contiguous node tags
quads = [(i, j) for j in range(3) for i in range(3) if (i, j) != (1, 1)]
quad_nodes = [[tag(i, j), tag(i + 1, j), tag(i + 1, j + 1), tag(i, j + 1)] for i, j in quads]
outer = []
for i in range(3):
    outer.append((tag(i, 0), tag(i + 1, 0)))
    outer.append((tag(3, i), tag(3, i + 1)))
    outer.append((tag(i + 1, 3), tag(i, 3)))
    outer.append((tag(0, i + 1), tag(0, i)))
hole = [(tag(1, 1), tag(1, 2)), (tag(1, 2), tag(2, 2)), (tag(2, 2), tag(2, 1)), (tag(2, 1), tag(1, 1))]
outer_pts = [(i, j) for (i, j) in pts if i in (0, 3) or j in (0, 3)]
hole_pts = [(i, j) for (i, j) in pts if (i, j) not in outer_pts]
names = '$PhysicalNames\n3\n1 1 "outer"\n1 2 "hole"\n2 3 "soil"\n$EndPhysicalNames\n'

# ---- 2.2 ASCII
s = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n" + names
s += "$Nodes\n%d\n" % len(pts) + "".join("%d %d %d 0\n" % (tag(i, j), i, j) for i, j in pts) + "$EndNodes\n"
els = [(15, [1, 1], [tag(0, 0)])]
els += [(1, [1, 1], list(e)) for e in outer] + [(1, [2, 2], list(e)) for e in hole]
els += [(3, [3, 3], q) for q in quad_nodes]
s += "$Elements\n%d\n" % len(els)
s += "".join("%d %d %d %s %s\n" % (k + 1, t, len(g), " ".join(map(str, g)), " ".join(map(str, n)))
             for k, (t, g, n) in enumerate(els))
s += "$EndElements\n"
open("square_hole_22.msh", "w").write(s)

# ---- 4.1: the same mesh, entity-based
def msh41(binary):
    b = bytearray()
    txt = lambda x: b.extend(x.encode())
    if binary:
        size = lambda v: b.extend(struct.pack("<Q", v))
        i32 = lambda v: b.extend(struct.pack("<i", v))
        real = lambda v: b.extend(struct.pack("<d", v))
        nl = lambda: None
    else:
        size = lambda v: txt("%d " % v)
        i32 = lambda v: txt("%d " % v)
        real = lambda v: txt("%.17g " % v)
        nl = lambda: txt("\n")
    txt("$MeshFormat\n4.1 %d 8\n" % (1 if binary else 0))
    if binary:
        i32(1)
        txt("\n")
    txt("$EndMeshFormat\n" + names)
    txt("$Entities\n")
    size(0); size(2); size(1); size(0); nl()
    for ctag, phys, box in [(1, 1, (0, 0, 0, 3, 3, 0)), (2, 2, (1, 1, 0, 2, 2, 0))]:
        i32(ctag)
        for v in box:
            real(v)
        size(1); i32(phys); size(0); nl()
    i32(3)
    for v in (0, 0, 0, 3, 3, 0):
        real(v)
    size(1); i32(3); size(2); i32(1); i32(-2); nl()
    txt("\n$EndEntities\n" if binary else "$EndEntities\n")
    txt("$Nodes\n")
    alltags = [tag(i, j) for i, j in pts]
    size(2); size(len(pts)); size(min(alltags)); size(max(alltags)); nl()
    for ctag, block in [(1, outer_pts), (2, hole_pts)]:
        i32(1); i32(ctag); i32(0); size(len(block)); nl()
        for i, j in block:
            size(tag(i, j)); nl()
        for i, j in block:
            real(i); real(j); real(0); nl()
    txt("\n$EndNodes\n" if binary else "$EndNodes\n")
    txt("$Elements\n")
    n_el = len(outer) + len(hole) + len(quads)
    size(3); size(n_el); size(1); size(n_el); nl()
    k = 1
    for dim, etag, ty, elems in [(1, 1, 1, outer), (1, 2, 1, hole), (2, 3, 3, quad_nodes)]:
        i32(dim); i32(etag); i32(ty); size(len(elems)); nl()
        for e in elems:
            size(k)
            for n in e:
                size(n)
            nl()
            k += 1
    txt("\n$EndElements\n" if binary else "$EndElements\n")
    return bytes(b)

open("square_hole_41.msh", "wb").write(msh41(False))
open("square_hole_41_binary.msh", "wb").write(msh41(True))
