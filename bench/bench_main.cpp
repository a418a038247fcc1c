// Prints per-stage times of `map` for the thesis's phalanx cases and a femur pair.
// Figures are wall-clock seconds on this machine, the median of several runs.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "hexmap/algorithms/block_templates.h"
#include "hexmap/algorithms/mapping.h"
#include "hexmap/algorithms/surface_check.h"
#include "hexmap/io/io.h"

namespace fs = std::filesystem;

namespace {

const fs::path shared = fs::path(HEXMAP_SHARED_DIR) / "data/anatomy";
const fs::path example = fs::path(HEXMAP_SOURCE_DIR) / "examples/phalanx";

hexmap::TriangleSurface load(const fs::path& p)
{
    auto s = hexmap::io::read_surface(p);
    hexmap::prepare_surface(s, p.string());
    return s;
}

double median(std::vector<double> v)
{
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

void bench_map(const std::string& name, const hexmap::BlockStructure& blocks, const hexmap::TriangleSurface& tsurf,
               const hexmap::TriangleSurface& target, int runs)
{
    std::map<std::string, std::vector<double>> stages;
    std::vector<double> totals;
    hexmap::MapResult last;
    for (int i = 0; i < runs; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        last = hexmap::map_blocks(blocks, target, &tsurf, {});
        totals.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        for (const auto& st : last.timings)
            stages[st.stage].push_back(st.seconds);
    }
    std::printf("%-28s blocks %4zu  total %.3f s  |", name.c_str(), blocks.blocks.size(), median(totals));
    for (const auto& st : last.timings)
        std::printf(" %s %.3f", st.stage.c_str(), median(stages[st.stage]));
    std::printf(" | min SJ %.3f, inverted %zu, max ext. dist %.1e mm\n", last.min_scaled_jacobian,
                last.inverted_blocks.size(), last.max_exterior_distance);
}

} // namespace

int main()
{
    const int runs = 5;
    std::printf("hexmap map benchmark: median of %d runs, seconds\n", runs);
    const auto blocks = hexmap::io::read_blocks(example / "1P_4Box_Gaus05Hypercube.vtk");
    const auto tsurf = load(example / "iafemesh_1P-SC05030303R_hexmesh_boundary.stl");
    for (const char* t : {"phalanx/opensim_mobl_r_index_proximal.stl", "phalanx/opensim_mobl_r_index_distal.stl"}) {
        if (!fs::exists(shared / t)) {
            std::printf("%s: not on this machine, skipped\n", t);
            continue;
        }
        bench_map(std::string("IA-FEMesh -> ") + fs::path(t).stem().string(), blocks, tsurf, load(shared / t), runs);
    }
    const fs::path fa = shared / "femur/staple_TLEM2_MRI_femur_r.stl", fb = shared / "femur/staple_ICL_MRI_femur_r.stl";
    if (fs::exists(fa) && fs::exists(fb)) {
        const auto femur_a = load(fa), femur_b = load(fb);
        const auto raw = hexmap::make_ogrid_blocks(femur_a, {});
        const auto fitted = hexmap::map_blocks(raw, femur_a, &femur_a, {}).blocks; // template on its own bone
        bench_map("femur TLEM2_MRI -> ICL_MRI", fitted, femur_a, femur_b, runs);
    } else {
        std::printf("femur pair: not on this machine, skipped\n");
    }
    return 0;
}
