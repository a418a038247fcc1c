// Prints per-stage times of `map` and of the whole chain for the thesis's phalanx cases and a
// femur pair (a voxel template made on one femur, mapped onto another).
// Figures are wall-clock seconds on this machine, the median of several runs.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "hexmap/algorithms/pipeline.h"
#include "hexmap/algorithms/morph/mapping.h"
#include "hexmap/algorithms/quality/surface_check.h"
#include "hexmap/algorithms/templates/voxel_blocks.h"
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


// The whole chain (map, pillow, seeding, meshing, quality, improvement) as `hexmap run` does it.
void bench_pipeline(const std::string& name, const hexmap::BlockStructure& blocks, const hexmap::TriangleSurface& tsurf,
                    const hexmap::TriangleSurface& target, long long elements)
{
    hexmap::PipelineOptions o;
    o.elements = elements;
    const hexmap::PipelineResult r = hexmap::run_pipeline(blocks, &tsurf, target, o);
    std::printf("%-28s elements %6zu |", name.c_str(), r.mesh.mesh.elements.size());
    double total = 0;
    for (const auto& t : r.timings) {
        std::printf(" %s %.3f", t.stage.c_str(), t.seconds);
        total += t.seconds;
    }
    std::printf(" | total %.2f s | min SJ %.3f -> %.3f, SJ<=0 %zu -> %zu, surface->mesh mean %.3f max %.3f mm%s\n",
                total, r.quality_meshed.min_scaled_jacobian, r.quality_improved.min_scaled_jacobian,
                r.quality_meshed.sj_nonpositive.count, r.quality_improved.sj_nonpositive.count,
                r.fidelity.surface_to_mesh.mean, r.fidelity.surface_to_mesh.max,
                r.failed_stage == hexmap::PipelineStage::none ? "" : (" | FAILED: " + r.failure).c_str());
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
    std::vector<hexmap::BlockStructure> templates;
    std::vector<hexmap::TriangleSurface> template_surfaces;
    auto run_map = [&](const std::string& name, const hexmap::BlockStructure& b, const hexmap::TriangleSurface& ts,
                       const hexmap::TriangleSurface& target) {
        bench_map(name, b, ts, target, runs);
        mapped.emplace_back(name, hexmap::map_blocks(b, target, &ts, {}));
        templates.push_back(b);
        template_surfaces.push_back(ts);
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
        hexmap::VoxelOptions vo;
        vo.block_size = 8;
        std::vector<double> t;
        hexmap::VoxelBlocksResult v;
        for (int i = 0; i < runs; ++i) {
            const auto t0 = std::chrono::steady_clock::now();
            v = hexmap::make_voxel_blocks(femur_a, vo);
            t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        }
        std::printf("%-28s blocks %4zu  total %.3f s  | min SJ %.3f, inverted %d\n", "femur voxel template (8 mm)",
                    v.blocks.blocks.size(), median(t), v.min_scaled_jacobian, v.inverted_blocks);
        const hexmap::BlockStructure fitted = v.blocks; // template on its own bone
        run_map("femur TLEM2_MRI -> ICL_MRI", fitted, femur_a, targets.back());
    } else {
        std::printf("femur pair: not on this machine, skipped\n");
    }
    std::printf("\nrun (map, pillow + mesh, quality, improve; one run each, seconds per stage):\n");
    for (size_t i = 0; i < mapped.size(); ++i)
        bench_pipeline(mapped[i].first, templates[i], template_surfaces[i], targets[i],
                       mapped[i].first.rfind("femur", 0) == 0 ? 15000 : 5000);
    return 0;
}
