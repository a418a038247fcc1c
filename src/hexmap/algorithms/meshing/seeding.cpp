#include "hexmap/algorithms/meshing/seeding.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include "hexmap/core/errors.h"

namespace hexmap {

namespace {

struct UnionFind {
    std::vector<int> parent;
    explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
    int find(int x)
    {
        while (parent[x] != x)
            x = parent[x] = parent[parent[x]];
        return x;
    }
    void unite(int a, int b)
    {
        a = find(a);
        b = find(b);
        if (a != b)
            parent[std::max(a, b)] = std::min(a, b);
    }
};

} // namespace

Chords block_chords(const std::vector<Hex>& blocks)
{
    // Every distinct edge gets an id; each block unites its 4 parallel edges per axis.
    std::unordered_map<long long, int> edge_id;
    std::vector<std::array<std::array<int, 4>, 3>> block_edges(blocks.size());
    for (size_t b = 0; b < blocks.size(); ++b) {
        std::array<int, 3> filled{0, 0, 0};
        for (int e = 0; e < 12; ++e) {
            int a = blocks[b][hex::edges[e][0]], c = blocks[b][hex::edges[e][1]];
            if (a > c)
                std::swap(a, c);
            const long long key = (static_cast<long long>(a) << 32) | static_cast<unsigned>(c);
            auto it = edge_id.emplace(key, static_cast<int>(edge_id.size())).first;
            const int axis = hex::edge_axis[e];
            block_edges[b][axis][filled[axis]++] = it->second;
        }
    }
    UnionFind uf(static_cast<int>(edge_id.size()));
    for (const auto& be : block_edges)
        for (const auto& par : be)
            for (int k = 1; k < 4; ++k)
                uf.unite(par[0], par[k]);
    Chords ch;
    std::unordered_map<int, int> compact;
    ch.chord_of.resize(blocks.size());
    for (size_t b = 0; b < blocks.size(); ++b)
        for (int axis = 0; axis < 3; ++axis) {
            const int root = uf.find(block_edges[b][axis][0]);
            auto it = compact.emplace(root, static_cast<int>(compact.size())).first;
            ch.chord_of[b][axis] = it->second;
        }
    ch.count = static_cast<int>(compact.size());
    return ch;
}

std::vector<Seed> seeds_from_element_size(const BlockStructure& blocks, double element_size)
{
    if (!(element_size > 0) || !std::isfinite(element_size))
        throw InvalidInput("element size must be a positive number of mm, got " + std::to_string(element_size));
    const Chords ch = block_chords(blocks.blocks);
    std::vector<double> longest(ch.count, 0.0);
    for (size_t b = 0; b < blocks.blocks.size(); ++b)
        for (int e = 0; e < 12; ++e) {
            const double l =
                (blocks.points[blocks.blocks[b][hex::edges[e][0]]] - blocks.points[blocks.blocks[b][hex::edges[e][1]]])
                    .norm();
            const int c = ch.chord_of[b][hex::edge_axis[e]];
            longest[c] = std::max(longest[c], l);
        }
    std::vector<Seed> seeds(blocks.blocks.size());
    for (size_t b = 0; b < blocks.blocks.size(); ++b)
        for (int axis = 0; axis < 3; ++axis) {
            const double n = std::floor(longest[ch.chord_of[b][axis]] / element_size) + 1;
            seeds[b][hex::seed_component_of_axis[axis]] = static_cast<int>(std::clamp(n, 2.0, 1e6));
        }
    return seeds;
}

long long element_count(const std::vector<Seed>& seeds)
{
    long long n = 0;
    for (const Seed& s : seeds)
        n += static_cast<long long>(s[0] - 1) * (s[1] - 1) * (s[2] - 1);
    return n;
}

std::vector<Seed> seeds_for_element_count(const BlockStructure& blocks, long long elements)
{
    if (elements < static_cast<long long>(blocks.blocks.size()))
        throw InvalidInput("asked for " + std::to_string(elements) + " elements, but the structure has " +
                           std::to_string(blocks.blocks.size()) + " blocks (one element each at least)");
    const double diag = bounding_box(blocks.points).diagonal();
    double lo = diag * 1e-4, hi = diag; // element count falls as the size grows
    for (int it = 0; it < 60; ++it) {
        const double mid = std::sqrt(lo * hi);
        if (element_count(seeds_from_element_size(blocks, mid)) > elements)
            lo = mid;
        else
            hi = mid;
    }
    // Take whichever bracket is closer to the request.
    const auto a = seeds_from_element_size(blocks, lo), b = seeds_from_element_size(blocks, hi);
    return std::llabs(element_count(a) - elements) < std::llabs(element_count(b) - elements) ? a : b;
}

std::vector<SeedConflict> seed_conflicts(const std::vector<Hex>& blocks, const std::vector<Seed>& seeds)
{
    const Chords ch = block_chords(blocks);
    std::vector<int> first_block(ch.count, -1), first_count(ch.count, 0);
    std::vector<char> reported(ch.count, 0);
    std::vector<SeedConflict> out;
    for (size_t b = 0; b < blocks.size(); ++b)
        for (int axis = 0; axis < 3; ++axis) {
            const int c = ch.chord_of[b][axis];
            const int n = hex::nodes_along(seeds[b], axis);
            if (first_block[c] < 0) {
                first_block[c] = static_cast<int>(b);
                first_count[c] = n;
            } else if (n != first_count[c] && !reported[c]) {
                reported[c] = 1;
                out.push_back({c, first_block[c], static_cast<int>(b), first_count[c], n});
            }
        }
    return out;
}

std::vector<Seed> make_seeds_consistent(const std::vector<Hex>& blocks, const std::vector<Seed>& seeds)
{
    const Chords ch = block_chords(blocks);
    std::vector<int> best(ch.count, 2);
    for (size_t b = 0; b < blocks.size(); ++b)
        for (int axis = 0; axis < 3; ++axis)
            best[ch.chord_of[b][axis]] = std::max(best[ch.chord_of[b][axis]], hex::nodes_along(seeds[b], axis));
    std::vector<Seed> out(blocks.size());
    for (size_t b = 0; b < blocks.size(); ++b)
        for (int axis = 0; axis < 3; ++axis)
            out[b][hex::seed_component_of_axis[axis]] = best[ch.chord_of[b][axis]];
    return out;
}

} // namespace hexmap
