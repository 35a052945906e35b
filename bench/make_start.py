#!/usr/bin/env python3
"""Write a seepdem-style start state (LAMMPS/LIGGGHTS data file) for the peer benchmarks.

Stand-in for `seepdem bench CASE --write-data FILE`.  Columns of the Atoms section:
    id type diameter density x y z
(LIGGGHTS atom_style granular == LAMMPS atom_style sphere).  Density is the
material density (2500 kg/m^3) in both 3D and 2D; the LIGGGHTS 2D input rescales it.

Lattice centres: (i+0.5)*spacing per axis, plus a seeded uniform jitter in
[-0.2 mm, +0.2 mm] per coordinate (z stays 0 in 2D).  id = 1 + i + nx*(j + ny*k),
i.e. x fastest.

usage: make_start.py settle3d|settle2d FILE [--seed N]
"""
import random
import sys

SPACING = 2.5e-3
JITTER = 0.2e-3
DIAM = 2.0e-3
RHO = 2500.0

CASES = {
    # nx, ny, nz, box (xlo xhi ylo yhi zlo zhi)
    "settle3d": ((40, 25, 20), (0.0, 0.1, 0.0, 0.0625, 0.0, 0.06)),
    "settle2d": ((400, 50, 1), (0.0, 1.0, 0.0, 0.15, -0.5e-3, 0.5e-3)),
}


def main(argv):
    args = list(argv[1:])
    seed = 12345
    if "--seed" in args:
        k = args.index("--seed")
        seed = int(args[k + 1])
        del args[k:k + 2]
    if len(args) != 2 or args[0] not in CASES:
        sys.exit(__doc__)
    case, path = args
    (nx, ny, nz), box = CASES[case]
    two_d = case.endswith("2d")
    rng = random.Random(seed)
    lines = []
    pid = 0
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                pid += 1
                x = (i + 0.5) * SPACING + rng.uniform(-JITTER, JITTER)
                y = (j + 0.5) * SPACING + rng.uniform(-JITTER, JITTER)
                if two_d:
                    z = 0.0
                else:
                    z = (k + 0.5) * SPACING + rng.uniform(-JITTER, JITTER)
                lines.append("%d 1 %r %r %r %r %r" % (pid, DIAM, RHO, x, y, z))
    with open(path, "w") as f:
        f.write("seepdem %s start state\n\n" % case)
        f.write("%d atoms\n1 atom types\n\n" % pid)
        f.write("%r %r xlo xhi\n" % box[0:2])
        f.write("%r %r ylo yhi\n" % box[2:4])
        f.write("%r %r zlo zhi\n\n" % box[4:6])
        f.write("Atoms\n\n")
        f.write("\n".join(lines))
        f.write("\n")


if __name__ == "__main__":
    main(sys.argv)
