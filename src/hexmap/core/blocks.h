#pragma once
/// \file blocks.h
/// \brief A building-block structure (coarse conforming hex mesh) and a fine hex mesh.

#include <string>
#include <vector>

#include "hexmap/core/hex.h"
#include "hexmap/core/types.h"

namespace hexmap {

/// A building-block structure: hexahedral blocks sharing vertices, as IA-FEMesh stores it.
struct BlockStructure {
    std::vector<Vec3> points; ///< #V block vertices, mm
    std::vector<Hex> blocks;  ///< #B blocks, VTK vertex order (hex.h)
    /// IA-FEMesh `Mesh_Seed`: node counts per block (#B entries), or empty when none is known.
    std::vector<Seed> seeds;
    /// Of a template: the checksum of the bone surface it was made on (as written by
    /// workflow::file_checksum, "fnv1a64:..."), or empty when unknown.
    std::string surface_checksum;
};

/// An all-hexahedral finite-element mesh.
struct HexMesh {
    std::vector<Vec3> points;   ///< #N nodes, mm
    std::vector<Hex> elements;  ///< #E hexahedra, VTK vertex order (hex.h)
    std::vector<int> block_of;  ///< #E block id of each element, or empty
};

} // namespace hexmap
