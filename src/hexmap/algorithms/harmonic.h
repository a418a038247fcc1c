#pragma once
/// \file harmonic.h
/// \brief Spreading a displacement given at some vertices of a graph into the others as a
/// discrete harmonic field (each free vertex the mean of its neighbours).

#include <vector>

#include "hexmap/core/types.h"

namespace hexmap {

/// Neighbour lists of the vertices of `hexes` over their edges (sorted, without repeats).
std::vector<std::vector<int>> hex_edge_neighbours(const std::vector<Hex>& hexes, int vertex_count);

/// Replaces `field` at the vertices that are not `fixed` by the harmonic field with the fixed
/// values as boundary condition: over-relaxed Gauss-Seidel (factor 1.6) for at most
/// `max_sweeps` sweeps, stopping when no value changes by more than 1e-6 of the largest fixed
/// value. Vertices without neighbours keep their value. Deterministic (vertex order).
void spread_harmonically(std::vector<Vec3>& field, const std::vector<std::vector<int>>& neighbours,
                         const std::vector<char>& fixed, int max_sweeps = 400);

} // namespace hexmap
