// hexmap material: bone material properties from a CT, integrated over each element (Bonemat's
// method), binned into a few materials and written with the FE mesh.
#include <cstdio>

#include "cli.h"
#include "hexmap/algorithms/material/bone_material.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/image.h"
#include "hexmap/io/mesh_io.h"
#include "hexmap/version.h"

namespace hexmap::cli {

namespace {

struct MaterialArgs {
    fs::path mesh, ct, report;
    std::vector<fs::path> outputs;
    std::vector<double> calibration, power;
    std::string integrate = "E";
    BoneMaterialOptions options;
    bool force = false;
};

int run_material(MaterialArgs& a, const Console& con)
{
    for (const fs::path& p : a.outputs)
        if (!io::is_mesh_format(p))
            throw IoError(p.string() + ": unknown mesh format (use .inp, .feb, .msh, .vtu or .vtk)");
    std::vector<fs::path> all = a.outputs;
    all.push_back(a.report);
    check_outputs(all, a.force);
    BoneMaterialOptions o = a.options;
    if (!a.calibration.empty()) {
        o.calibration_a = a.calibration[0];
        o.calibration_b = a.calibration[1];
    }
    if (!a.power.empty()) {
        o.power_c = a.power[0];
        o.power_d = a.power[1];
    }
    o.integrate = a.integrate == "HU" ? MaterialIntegration::hounsfield : MaterialIntegration::youngs_modulus;

    con(MessageKind::stage, "read");
    const HexMesh mesh = io::read_hex_mesh(a.mesh);
    const io::ScalarImage ct = io::read_image(a.ct);
    con(MessageKind::info, "CT " + std::to_string(ct.dims[0]) + " x " + std::to_string(ct.dims[1]) + " x " +
                               std::to_string(ct.dims[2]) + " voxels; mesh " + std::to_string(mesh.elements.size()) +
                               " elements");
    con(MessageKind::stage, "material");
    BoneMaterialResult r;
    try {
        r = assign_bone_material(mesh, ct, o);
    } catch (const InvalidInput& e) {
        throw InvalidInput(a.mesh.string() + " in " + a.ct.string() + ": " + e.what());
    }

    io::MeshWriteOptions wo;
    wo.fe.materials = r.materials;
    wo.cell_data.push_back({"youngs_modulus", 1, r.youngs_modulus});
    wo.cell_data.push_back({"density", 1, r.density});
    wo.cell_data.push_back({"hounsfield", 1, r.hounsfield});
    std::vector<double> bin(r.bin_of.begin(), r.bin_of.end());
    for (double& b : bin)
        b += 1;
    wo.cell_data.push_back({"material", 1, bin});
    for (const fs::path& p : a.outputs)
        io::write_hex_mesh(p, mesh, wo);

    if (!a.report.empty()) {
        json j = {{"hexmap_version", hexmap::version},
                  {"mesh", a.mesh.string()},
                  {"ct", a.ct.string()},
                  {"units", {{"youngs_modulus", "MPa"}, {"density", "g/cm^3"}, {"length", "mm"}}},
                  {"calibration", {{"a", o.calibration_a}, {"b", o.calibration_b}}},
                  {"power_law", {{"c", o.power_c}, {"d", o.power_d}}},
                  {"min_youngs_modulus", o.min_youngs_modulus},
                  {"poisson_ratio", o.poisson_ratio},
                  {"gauss_points", o.gauss_points},
                  {"integrate", a.integrate},
                  {"inside_fraction", r.inside_fraction},
                  {"elements", mesh.elements.size()}};
        json bins = json::array();
        for (std::size_t b = 0; b < r.bins.size(); ++b)
            bins.push_back({{"name", r.materials[b].name},
                            {"youngs_modulus", r.bins[b].youngs_modulus},
                            {"density", r.bins[b].density},
                            {"elements", r.bins[b].elements.size()}});
        j["materials"] = bins;
        write_json(a.report, j);
    }
    std::printf("%zu elements in %zu materials (%.2f%% of the integration points in the CT):\n",
                mesh.elements.size(), r.bins.size(), 100 * r.inside_fraction);
    std::printf("  %-8s %12s %12s %10s\n", "bin", "E MPa", "rho g/cm3", "elements");
    for (std::size_t b = 0; b < r.bins.size(); ++b)
        std::printf("  %-8s %12.1f %12.4f %10zu\n", r.materials[b].name.c_str(), r.bins[b].youngs_modulus,
                    r.bins[b].density, r.bins[b].elements.size());
    return ok;
}

} // namespace

void add_material_command(CLI::App& app, const Console& con, std::vector<Command>& out)
{
    auto a = std::make_shared<MaterialArgs>();
    CLI::App* c = app.add_subcommand(
        "material",
        "bone material from a CT (HU), integrated over each element as in Bonemat: rho = A + B HU (g/cm^3), "
        "E = C rho^D (MPa), binned into materials written with the mesh; the CT must be in the mesh's frame (mm)");
    c->add_option("mesh", a->mesh, "hex mesh (.vtu .vtk .inp .msh .feb)")->required();
    c->add_option("--ct", a->ct,
                  "CT volume: .nii .nii.gz (RAS, by its sform/qform) .mha .mhd .nrrd .nhdr .vti .vtk, or a DICOM "
                  "series directory (HU by rescale slope and intercept)")
        ->required();
    c->add_option("--calibration", a->calibration, "A,B: rho = A + B HU in g/cm^3 (default 0,0.0008)")
        ->expected(2)
        ->delimiter(',');
    c->add_option("--power", a->power,
                  "C,D: E = C rho^D in MPa (default 6850,1.49: Morgan et al. 2003, femoral neck)")
        ->expected(2)
        ->delimiter(',');
    c->add_option("--bins", a->options.bins, "number of materials (equal-width bins in E; empty ones dropped)")
        ->check(CLI::Range(1, 1000))
        ->capture_default_str();
    c->add_option("--gauss", a->options.gauss_points, "Gauss points per axis of each element")
        ->check(CLI::Range(1, 10))
        ->capture_default_str();
    c->add_option("--integrate", a->integrate,
                  "E: the modulus integrated over each element (Bonemat's E integration); HU: the HU, then converted")
        ->check(CLI::IsMember({"E", "HU"}))
        ->capture_default_str();
    c->add_option("--min-modulus", a->options.min_youngs_modulus, "smallest element modulus, MPa")
        ->check(positive())
        ->capture_default_str();
    c->add_option("--poisson", a->options.poisson_ratio, "Poisson ratio of every material")
        ->check(CLI::Range(-0.99, 0.49))
        ->capture_default_str();
    c->add_option("--max-outside", a->options.max_outside_fraction,
                  "largest share of integration points allowed outside the CT (0 to 1)")
        ->check(CLI::Range(0.0, 1.0))
        ->capture_default_str();
    c->add_option("-o,--output", a->outputs,
                  "mesh with its materials (.inp .feb .msh; .vtu/.vtk get cell data youngs_modulus, density, "
                  "hounsfield, material)")
        ->required();
    c->add_option("--report", a->report, "JSON report of the materials");
    c->add_flag("-f,--force", a->force, "overwrite existing output files");
    out.push_back({c, [a, &con] { return run_material(*a, con); }});
}

} // namespace hexmap::cli
