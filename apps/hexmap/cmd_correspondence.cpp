// hexmap correspondence: how well node i of two meshes of one template lands on the same
// anatomical point, measured on two surfaces with the same triangles.
#include <cstdio>

#include "cli.h"
#include "hexmap/algorithms/quality/correspondence.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/mesh_io.h"

namespace hexmap::cli {

namespace {

struct CorrespondenceArgs {
    fs::path mesh_a, surface_a, mesh_b, surface_b, output, report;
    std::string baseline;
    bool json_out = false, force = false;
};

/// A surface as its file has it: no triangle dropped, flipped or reordered, since the two
/// surfaces' triangles are matched by their index.
TriangleSurface read_raw_surface(const fs::path& p)
{
    TriangleSurface s = io::read_surface(p);
    if (s.triangles.empty())
        throw InvalidInput(p.string() + ": the surface has no triangle");
    return s;
}

int run_correspondence(const CorrespondenceArgs& a, const Console& con)
{
    if (!a.output.empty() && !io::is_hex_grid_format(a.output))
        throw IoError(a.output.string() + ": the error field is written as .vtu or .vtk");
    check_outputs({a.output, a.report}, a.force);
    con(MessageKind::stage, "read");
    const HexMesh ma = io::read_hex_mesh(a.mesh_a), mb = io::read_hex_mesh(a.mesh_b);
    const TriangleSurface sa = read_raw_surface(a.surface_a), sb = read_raw_surface(a.surface_b);
    con(MessageKind::stage, "correspondence");
    CorrespondenceResult r;
    try {
        r = measure_correspondence(ma, sa, mb, sb);
    } catch (const InvalidInput& e) {
        throw InvalidInput(a.mesh_a.string() + ", " + a.mesh_b.string() + " on " + a.surface_a.string() + ", " +
                           a.surface_b.string() + ": " + e.what());
    }
    // A mesh off its surface is not of that bone (or the surfaces were given the wrong way
    // round): a mesh from `run` has its boundary nodes on the surface.
    const double diag = bounding_box(sa.points).diagonal();
    const std::pair<const fs::path*, double> located[2] = {{&a.mesh_a, r.max_locate_distance},
                                                           {&a.mesh_b, r.max_locate_distance_b}};
    for (size_t k = 0; k < 2; ++k)
        if (located[k].second > 1e-3 * diag)
            con(MessageKind::warning, located[k].first->string() + ": a boundary node is " +
                                          format_mm(located[k].second) + " from " +
                                          (k == 0 ? a.surface_a : a.surface_b).string() +
                                          ": is that mesh of this surface (and are the surfaces in order)?");
    json out = {{"mesh_a", a.mesh_a.string()},       {"surface_a", a.surface_a.string()},
                {"mesh_b", a.mesh_b.string()},       {"surface_b", a.surface_b.string()},
                {"units", "mm"},                     {"error", distance_json(r.stats)},
                {"max_locate_distance_a_mm", r.max_locate_distance},
                {"max_locate_distance_b_mm", r.max_locate_distance_b}};
    DistanceStats base;
    if (!a.baseline.empty()) {
        con(MessageKind::stage, "baseline");
        RegistrationOptions ro;
        ro.mode = registration_mode(a.baseline);
        HexMesh mbase;
        try {
            mbase = closest_point_baseline(ma, sa, sb, ro, con.callback());
        } catch (const InvalidInput& e) {
            throw InvalidInput("baseline registration of " + a.surface_a.string() + " onto " + a.surface_b.string() +
                               ": " + e.what());
        }
        base = measure_correspondence(ma, sa, mbase, sb).stats;
        out["baseline"] = {{"method", a.baseline + " ICP of surface A onto surface B, then the closest point"},
                           {"error", distance_json(base)}};
    }
    if (!a.output.empty()) {
        io::MeshWriteOptions wo;
        io::CellArray e{"correspondence_error", 1, r.error};
        wo.point_data.push_back(std::move(e));
        io::CellArray v{"correspondence_offset", 3, {}};
        for (const Vec3& o : r.offset)
            v.values.insert(v.values.end(), {o.x(), o.y(), o.z()});
        wo.point_data.push_back(std::move(v));
        io::write_hex_mesh(a.output, mb, wo);
    }
    if (!a.report.empty())
        write_json(a.report, out);
    if (a.json_out) {
        std::printf("%s\n", out.dump(2).c_str());
    } else {
        std::printf("correspondence of %s to %s (%d boundary nodes), mm:\n", a.mesh_b.string().c_str(),
                    a.mesh_a.string().c_str(), r.stats.samples);
        std::printf("  %-34s %8s %8s %8s\n", "", "mean", "95%", "max");
        std::printf("  %-34s %8.3f %8.3f %8.3f\n", "node i of B to A's point on B", r.stats.mean, r.stats.p95, r.stats.max);
        if (!a.baseline.empty())
            std::printf("  %-34s %8.3f %8.3f %8.3f\n", (a.baseline + " ICP + closest point").c_str(), base.mean, base.p95,
                        base.max);
        if (!a.output.empty())
            std::printf("per-node error (point data `correspondence_error`, -1 off the boundary, and "
                        "`correspondence_offset`, node minus its right place): %s\n",
                        a.output.string().c_str());
    }
    return ok;
}

} // namespace

void add_correspondence_command(CLI::App& app, const Console& con, std::vector<Command>& out)
{
    auto a = std::make_shared<CorrespondenceArgs>();
    CLI::App* c = app.add_subcommand(
        "correspondence",
        "how far node i of mesh B is from the point of surface B that corresponds to node i of mesh A; "
        "the surfaces must have the same triangles (shape-model instances, a deformed copy); from STL files, whose "
        "vertices are merged on reading, also in the same order");
    c->add_option("mesh_a", a->mesh_a, "hex mesh on surface A (.vtu .vtk .inp .msh .feb)")->required();
    c->add_option("surface_a", a->surface_a, "surface A, mm")->required();
    c->add_option("mesh_b", a->mesh_b, "hex mesh on surface B, same nodes and elements as mesh A")->required();
    c->add_option("surface_b", a->surface_b, "surface B, mm, with the same triangles as surface A")->required();
    c->add_option("--baseline", a->baseline,
                  "also measure a baseline: surface A registered onto B by ICP (rigid, similarity or affine), "
                  "mesh A's boundary nodes moved by it, then to their closest points of B")
        ->check(CLI::IsMember({"rigid", "similarity", "affine"}));
    c->add_option("-o,--output", a->output,
                  "mesh B with point data: correspondence_error (mm; -1 at nodes not measured, inside the mesh: "
                  "threshold at 0 in ParaView) and correspondence_offset (node minus its right place, mm) (.vtu or .vtk)");
    c->add_option("--report", a->report, "JSON report");
    c->add_flag("--json", a->json_out, "print JSON instead of a table");
    c->add_flag("-f,--force", a->force, "overwrite existing output files");
    out.push_back({c, [a, &con] { return run_correspondence(*a, con); }});
}

} // namespace hexmap::cli
