#pragma once
/// \file seeding.h
/// \brief Node counts per block axis (IA-FEMesh's `Mesh_Seed`) that agree along every chord:
/// a chord is a maximal set of topologically parallel block edges (edges that neighbouring
/// blocks share, continued across each block to its opposite edges).

#include <string>
#include <vector>

#include "hexmap/core/blocks.h"

namespace hexmap {

/// The chords of a block structure.
struct Chords {
    /// chord_of[b][axis]: chord id of block b's edges along local axis (0 = r, 1 = s, 2 = t).
    std::vector<std::array<int, 3>> chord_of;
    int count = 0; ///< number of chords
};

/// Finds the chords of `blocks` (union-find over shared edges).
Chords block_chords(const std::vector<Hex>& blocks);

/// IA-FEMesh's default seed, made consistent: along each chord, floor(longest edge of the
/// chord / element_size) + 1 nodes, at least 2. `element_size` in mm, > 0.
/// \throw InvalidInput if element_size is not positive.
std::vector<Seed> seeds_from_element_size(const BlockStructure& blocks, double element_size);

/// Seeds giving about `elements` elements in total: the element size is found by bisection.
std::vector<Seed> seeds_for_element_count(const BlockStructure& blocks, long long elements);

/// A seed disagreement along a chord.
struct SeedConflict {
    int chord = -1;
    int block_a = -1, block_b = -1; ///< two blocks of the chord with different counts
    int count_a = 0, count_b = 0;
};

/// Conflicts of `seeds` with the chords of `blocks` (empty when the seeds are consistent).
std::vector<SeedConflict> seed_conflicts(const std::vector<Hex>& blocks, const std::vector<Seed>& seeds);

/// Makes `seeds` consistent: each chord takes the largest count any of its blocks asks for.
std::vector<Seed> make_seeds_consistent(const std::vector<Hex>& blocks, const std::vector<Seed>& seeds);

/// Number of elements the seeds give: sum over blocks of the product of (count - 1).
long long element_count(const std::vector<Seed>& seeds);

} // namespace hexmap
