#pragma once
/// \file block_topology.h
/// \brief Faces, exterior and neighbours of a building-block structure, and its validation.

#include <array>
#include <string>
#include <vector>

#include "hexmap/core/blocks.h"

namespace hexmap {

/// A face of a block: the block, which of its 6 faces (hex::faces), and the 4 vertex ids
/// counter-clockwise seen from outside the block.
struct BlockFace {
    int block = -1;
    int local_face = -1;
    std::array<int, 4> v{};
};

/// The face structure of a set of hexes.
struct HexTopology {
    std::vector<BlockFace> exterior_faces; ///< faces used by one hex, oriented outward
    std::vector<int> exterior_vertices;    ///< ids of the vertices on exterior faces, ascending
    std::vector<char> is_exterior;         ///< per vertex: 1 on an exterior face
    /// Pairs of hexes sharing a face, with the face (as seen from the first).
    std::vector<std::array<int, 2>> neighbour_pairs;
};

/// Builds the face structure of `hexes` over `point_count` vertices.
/// \throw InvalidInput if a face is shared by more than two hexes, or if two hexes touch in a
/// way that is not a whole shared face, edge or vertex (the message names both).
HexTopology hex_topology(const std::vector<Hex>& hexes, int point_count);

/// Area-weighted outward normals (unit) at every vertex over the exterior faces given; zero for
/// vertices not on any of them. `points` is #V by 3, mm.
std::vector<Vec3> exterior_vertex_normals(const std::vector<Vec3>& points, const HexTopology& topology);

/// Options of check_blocks.
struct BlockCheckOptions {
    /// Reorder blocks that are inside out as a whole (every corner Jacobian negative) into VTK
    /// order, instead of reporting them as inverted.
    bool reorder_inside_out = false;
};

/// What check_blocks found.
struct BlockCheckResult {
    std::vector<int> inverted_blocks;  ///< blocks with a corner scaled Jacobian <= 0
    std::vector<int> reordered_blocks; ///< blocks turned right side out (reorder_inside_out)
    double min_scaled_jacobian = 1;    ///< worst block
    std::vector<std::string> warnings;
};

/// Validates a block structure in place: finite coordinates, indices in range, no repeated
/// vertex in a block, conforming blocks (hex_topology), and the corner Jacobians of each block.
/// `name` (a file name) starts every message.
/// \throw InvalidInput for structural problems (not for inverted blocks: those are reported).
BlockCheckResult check_blocks(BlockStructure& blocks, const std::string& name, const BlockCheckOptions& options = {});

/// Ids of the blocks whose scaled Jacobian is <= `threshold`.
std::vector<int> blocks_below(const std::vector<Vec3>& points, const std::vector<Hex>& hexes, double threshold);

/// Minimum scaled Jacobian over the blocks (1 for none).
double min_scaled_jacobian(const std::vector<Vec3>& points, const std::vector<Hex>& hexes);

} // namespace hexmap
