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
#include "hexmap/algorithms/improvement.h"
#include "hexmap/algorithms/meshing.h"
#include "hexmap/algorithms/quality.h"
#include "hexmap/algorithms/seeding.h"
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

double seconds(std::chrono::steady_clock::time_point t0)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Seeding + meshing + quality of mapped blocks, then improvement.
void bench_mesh(const std::string& name, const hexmap::BlockStructure& mapped, const hexmap::TriangleSurface& target,
                long long elements, int runs)
{
    std::vector<double> t_seed, t_mesh, t_quality, t_improve;
    hexmap::QualitySummary q0, q1;
    const hexmap::SurfaceIndex index(target);
    for (int i = 0; i < runs; ++i) {
        hexmap::BlockStructure b = mapped;
        auto t0 = std::chrono::steady_clock::now();
        b.seeds = hexmap::seeds_for_element_count(b, elements);
        t_seed.push_back(seconds(t0));
        t0 = std::chrono::steady_clock::now();
        hexmap::MeshingResult m = hexmap::mesh_blocks(b, &index, {});
        t_mesh.push_back(seconds(t0));
        t0 = std::chrono::steady_clock::now();
        q0 = hexmap::summarize_quality(m.mesh);
        t_quality.push_back(seconds(t0));
        if (i == 0) { // improvement is slow: once
            t0 = std::chrono::steady_clock::now();
            hexmap::improve_mesh(m.mesh, index, m.surface_node, {});
            t_improve.push_back(seconds(t0));
            q1 = hexmap::summarize_quality(m.mesh);
        }
    }
    std::printf("%-28s elements %6zu  seeding %.3f  meshing %.3f  quality %.3f  (sum %.3f s) | improvement %.2f s"
                " | min SJ %.3f -> %.3f, SJ<=0 %zu -> %zu\n",
                name.c_str(), q0.elements, median(t_seed), median(t_mesh), median(t_quality),
                median(t_seed) + median(t_mesh) + median(t_quality), t_improve[0], q0.min_scaled_jacobian,
                q1.min_scaled_jacobian, q0.sj_nonpositive.count, q1.sj_nonpositive.count);
}

} // namespace

int main()
{
    const int runs = 5;
    std::printf("hexmap benchmark: wall-clock seconds on this machine, median of %d runs\n\n", runs);
    std::printf("map (registration surface to surface, affine):\n");
    const auto blocks = hexmap::io::read_blocks(example / "1P_4Box_Gaus05Hypercube.vtk");
    const auto tsurf = load(example / "iafemesh_1P-SC05030303R_hexmesh_boundary.stl");
    std::vector<std::pair<std::string, hexmap::MapResult>> mapped;
    auto run_map = [&](const std::string& name, const hexmap::BlockStructure& b, const hexmap::TriangleSurface& ts,
                       const hexmap::TriangleSurface& target) {
        bench_map(name, b, ts, target, runs);
        mapped.emplace_back(name, hexmap::map_blocks(b, target, &ts, {}));
    };
    std::vector<hexmap::TriangleSurface> targets;
    for (const char* t : {"phalanx/opensim_mobl_r_index_proximal.stl", "phalanx/opensim_mobl_r_index_distal.stl"}) {
        if (!fs::exists(shared / t)) {
            std::printf("%s: not on this machine, skipped\n", t);
            continue;
        }
        targets.push_back(load(shared / t));
        run_map(std::string("IA-FEMesh -> ") + fs::path(t).stem().string(), blocks, tsurf, targets.back());
    }
    const fs::path fa = shared / "femur/staple_TLEM2_MRI_femur_r.stl", fb = shared / "femur/staple_ICL_MRI_femur_r.stl";
    if (fs::exists(fa) && fs::exists(fb)) {
        const auto femur_a = load(fa);
        targets.push_back(load(fb));
        const auto raw = hexmap::make_ogrid_blocks(femur_a, {});
        hexmap::MapOptions fit_only;
        fit_only.register_first = false;
        const auto fitted = hexmap::map_blocks(raw, femur_a, nullptr, fit_only).blocks; // template on its own bone
        run_map("femur TLEM2_MRI -> ICL_MRI", fitted, femur_a, targets.back());
    } else {
        std::printf("femur pair: not on this machine, skipped\n");
    }
    std::printf("\nmesh (mapped blocks above; seeding for a target element count, meshing, quality; then improvement):\n");
    for (size_t i = 0; i < mapped.size(); ++i)
        bench_mesh(mapped[i].first, mapped[i].second.blocks, targets[i], i + 1 == mapped.size() ? 15000 : 4000, runs);
    return 0;
}
