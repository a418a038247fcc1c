#pragma once
/// \file harmonic.h
/// \brief Spreading a displacement given at some vertices of a graph into the others as a
/// discrete harmonic field (each free vertex the mean of its neighbours).

#include <vector>

#include "hexmap/core/types.h"

namespace hexmap {

/// Neighbour lists of the vertices of `hexes` over their edges (sorted, without repeats).
std::vector<std::vector<int>> hex_edge_neighbours(const std::vector<Hex>& hexes, int vertex_count);

/// Neighbours and weights of the finite-element Laplacian of trilinear hexes on `points`
/// (stiffness K_ab = integral of grad N_a . grad N_b, 2x2x2 Gauss): `neighbours[i]` are the
/// vertices sharing an element with i, `weights[i][k]` = -K_ij. Each row's weights sum to
/// K_ii > 0, so the weighted mean of spread_harmonically solves the discrete Laplace equation
/// in space: a node across a thin layer follows the nodes close to it. An element with
/// non-positive Jacobian at a Gauss point contributes there with |det J|.
struct WeightedNeighbours {
    std::vector<std::vector<int>> neighbours;
    std::vector<std::vector<double>> weights;
};
WeightedNeighbours hex_laplacian_neighbours(const std::vector<Vec3>& points, const std::vector<Hex>& hexes);

/// Replaces `field` at the vertices that are not `fixed` by the harmonic field with the fixed
/// values as boundary condition: over-relaxed Gauss-Seidel (factor 1.6) for at most
/// `max_sweeps` sweeps, stopping when no value changes by more than 1e-6 of the largest fixed
/// value. Vertices without neighbours keep their value. Deterministic (vertex order).
void spread_harmonically(std::vector<Vec3>& field, const std::vector<std::vector<int>>& neighbours,
                         const std::vector<char>& fixed, int max_sweeps = 400);

/// The same with a weight per neighbour (`weights[i][k]` for `neighbours[i][k]`; a weight may
/// be negative, each row's sum must be positive): each free vertex becomes the weighted mean
/// of its neighbours.
void spread_harmonically(std::vector<Vec3>& field, const std::vector<std::vector<int>>& neighbours,
                         const std::vector<std::vector<double>>& weights, const std::vector<char>& fixed,
                         int max_sweeps = 400);

} // namespace hexmap
