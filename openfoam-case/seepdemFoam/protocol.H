/*---------------------------------------------------------------------------*\
    seepdemFoam: the exchange with the seepdem coupler (files and socket).
    The byte layout is documented in openfoam-case/README.md and mirrored by
    coupling/src/backends/openfoam_persistent.rs; change both together (and the version).
\*---------------------------------------------------------------------------*/

#ifndef seepdemProtocol_H
#define seepdemProtocol_H

#include <cstdint>

namespace seepdem
{

// "SDFM" read as a little-endian u32
static const uint32_t magic = 0x4d464453u;
// 2: RESULT carries all three components of dh and U (3D cases); 1 carried x and y only
static const uint32_t version = 2;

enum Kind : uint32_t
{
    HELLO = 1,      // solver -> coupler, once after connecting: n_cells, n_patches
    SOLVE = 2,      // coupler -> solver: patch table, then K, Ss, q, h
    RESULT = 3,     // solver -> coupler: h, dh/dx, dh/dy, dh/dz, Ux, Uy, Uz, then outflow per patch
    SHUTDOWN = 4    // coupler -> solver: exit cleanly
};

// 48 bytes, little-endian, no padding
struct Header
{
    uint32_t magic;
    uint32_t version;
    uint32_t kind;
    uint32_t nPatches;  // non-empty patches, in constant/polyMesh/boundary order
    uint64_t step;      // coupling step (the reply repeats it)
    uint64_t nCells;
    uint64_t nArrays;   // arrays of nCells f64 that follow the patch table
    double dt;          // transient Euler step [s]; 0: steady
};

// one entry of the SOLVE message's patch table (16 bytes)
struct PatchEntry
{
    uint32_t kind;      // 0: fixed head [m]; 1: fixed Darcy flux into the domain [m/s]
    uint32_t reserved;
    double value;
};

static_assert(sizeof(Header) == 48, "header layout");
static_assert(sizeof(PatchEntry) == 16, "patch entry layout");

} // namespace seepdem

#endif
