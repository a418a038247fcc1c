#include "hexmap/algorithms/harmonic.h"

#include <algorithm>

#include "hexmap/core/hex.h"

namespace hexmap {

std::vector<std::vector<int>> hex_edge_neighbours(const std::vector<Hex>& hexes, int vertex_count)
{
    std::vector<std::vector<int>> nbr(static_cast<size_t>(vertex_count));
    for (const Hex& h : hexes)
        for (const auto& e : hex::edges) {
            nbr[static_cast<size_t>(h[e[0]])].push_back(h[e[1]]);
            nbr[static_cast<size_t>(h[e[1]])].push_back(h[e[0]]);
        }
    for (auto& v : nbr) {
        std::sort(v.begin(), v.end());
        v.erase(std::unique(v.begin(), v.end()), v.end());
    }
    return nbr;
}

void spread_harmonically(std::vector<Vec3>& d, const std::vector<std::vector<int>>& nbr, const std::vector<char>& fixed,
                         int max_sweeps)
{
    const size_t n = d.size();
    double dmax = 0;
    for (size_t i = 0; i < n; ++i)
        if (fixed[i])
            dmax = std::max(dmax, d[i].norm());
    const double settle = 1e-6 * std::max(dmax, 1e-300);
    for (int sweep = 0; sweep < max_sweeps; ++sweep) {
        double change = 0;
        for (size_t i = 0; i < n; ++i) {
            if (fixed[i] || nbr[i].empty())
                continue;
            Vec3 avg = Vec3::Zero();
            for (int j : nbr[i])
                avg += d[static_cast<size_t>(j)];
            avg /= static_cast<double>(nbr[i].size());
            const Vec3 next = d[i] + 1.6 * (avg - d[i]);
            change = std::max(change, (next - d[i]).norm());
            d[i] = next;
        }
        if (change < settle)
            break;
    }
}

} // namespace hexmap
