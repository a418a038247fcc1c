#include "hexmap/io/mesh_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/fe_import.h"

namespace hexmap::io {

namespace {

std::string lower_extension(const std::filesystem::path& p)
{
    std::string e = p.extension().string();
    std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return e;
}

} // namespace

HexMesh read_hex_mesh(const std::filesystem::path& path)
{
    const std::string e = lower_extension(path);
    if (e == ".inp" || e == ".msh" || e == ".feb")
        return read_fe_mesh(path);
    if (e != ".vtk" && e != ".vtu")
        throw IoError(path.string() + ": unknown hex mesh file extension '" + path.extension().string() +
                      "' (expected .vtk, .vtu, .inp, .msh or .feb)");
    HexGrid g = read_hex_grid(path);
    HexMesh m;
    m.points = std::move(g.points);
    m.elements = std::move(g.cells);
    for (const CellArray& a : g.cell_data)
        if (a.name == "block_id" && a.components == 1 && a.values.size() == m.elements.size()) {
            m.block_of.reserve(a.values.size());
            for (double v : a.values)
                m.block_of.push_back(static_cast<int>(std::lround(v)));
        }
    return m;
}

bool is_mesh_format(const std::filesystem::path& path)
{
    const std::string e = lower_extension(path);
    return e == ".vtu" || e == ".vtk" || e == ".inp" || e == ".feb" || e == ".msh";
}

void write_hex_mesh(const std::filesystem::path& path, const HexMesh& mesh, const MeshWriteOptions& options)
{
    const std::string e = lower_extension(path);
    if (e == ".inp" || e == ".feb" || e == ".msh") {
        write_fe_mesh(path, mesh, options.fe);
        return;
    }
    if (e != ".vtu" && e != ".vtk")
        throw IoError(path.string() + ": unknown mesh format '" + e + "' (use .vtu, .vtk, .inp, .feb or .msh)");
    HexGrid g;
    g.points = mesh.points;
    g.cells = mesh.elements;
    if (!mesh.block_of.empty()) {
        CellArray b{"block_id", 1, {}};
        b.values.assign(mesh.block_of.begin(), mesh.block_of.end());
        g.cell_data.push_back(std::move(b));
    }
    if (options.quality_arrays) {
        CellArray q{"scaled_jacobian", 1, {}};
        q.values.reserve(mesh.elements.size());
        for (const Hex& h : mesh.elements)
            q.values.push_back(hex_scaled_jacobian(hex::corners_of(mesh.points, h)));
        g.cell_data.push_back(std::move(q));
    }
    for (const CellArray& a : options.cell_data)
        g.cell_data.push_back(a);
    g.point_data = options.point_data;
    write_hex_grid(path, g);
}

} // namespace hexmap::io
