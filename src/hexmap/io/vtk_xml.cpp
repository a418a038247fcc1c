#include <cmath>
#include <limits>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCellType.h>
#include <vtkCommand.h>
#include <vtkDataArray.h>
#include <vtkDoubleArray.h>
#include <vtkIdList.h>
#include <vtkPointData.h>
#include <vtkIntArray.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLPolyDataReader.h>
#include <vtkXMLUnstructuredGridReader.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include "hexmap/io/io_detail.h"
#include "hexmap/io/vtk_messages.h"

namespace hexmap::io::detail {
namespace {

template <class Reader>
void run_reader(Reader* reader, const std::filesystem::path& path, const std::string& name)
{
    silence_vtk();
    std::error_code ec;
    if (!std::filesystem::exists(path, ec))
        fail(name, "cannot open: no such file");
    if (std::filesystem::is_directory(path, ec))
        fail(name, "cannot open: is a directory");
    vtkNew<VtkMessages> obs;
    reader->AddObserver(vtkCommand::ErrorEvent, obs);
    reader->AddObserver(vtkCommand::WarningEvent, obs);
    reader->SetFileName(path.string().c_str());
    {
        const ScopedVtkMessages scope(obs);
        reader->Update();
    }
    if (!obs->error.empty())
        fail(name, obs->error);
    if (reader->GetErrorCode() != 0)
        fail(name, "VTK XML reader failed (error code " + std::to_string(reader->GetErrorCode()) + ")");
}

std::vector<Vec3> points_of(vtkPoints* pts, const std::string& name)
{
    std::vector<Vec3> r;
    if (!pts)
        return r;
    const vtkIdType n = pts->GetNumberOfPoints();
    if (n > std::numeric_limits<int>::max())
        fail(name, "too many points");
    r.resize(static_cast<std::size_t>(n));
    for (vtkIdType i = 0; i < n; ++i) {
        double p[3];
        pts->GetPoint(i, p);
        r[static_cast<std::size_t>(i)] = Vec3(p[0], p[1], p[2]);
        if (!r[static_cast<std::size_t>(i)].allFinite())
            fail(name, "point " + std::to_string(i) + " has a non-finite coordinate");
    }
    return r;
}

void check_id(vtkIdType v, std::size_t npoints, const std::string& name, const char* what, vtkIdType cell)
{
    if (v < 0 || static_cast<std::size_t>(v) >= npoints)
        fail(name, std::string(what) + " " + std::to_string(cell) + " refers to point " + std::to_string(v) +
                       ", the file has " + std::to_string(npoints) + " points");
}

} // namespace

TriangleSurface read_vtp(const std::filesystem::path& path)
{
    const std::string name = path.string();
    vtkNew<vtkXMLPolyDataReader> reader;
    run_reader(reader.Get(), path, name);
    vtkPolyData* pd = reader->GetOutput();
    if (!pd)
        fail(name, "VTK XML reader produced no poly data");
    TriangleSurface s;
    s.points = points_of(pd->GetPoints(), name);
    vtkNew<vtkIdList> ids;
    if (vtkCellArray* polys = pd->GetPolys()) {
        const vtkIdType n = polys->GetNumberOfCells();
        for (vtkIdType c = 0; c < n; ++c) {
            polys->GetCellAtId(c, ids);
            const vtkIdType m = ids->GetNumberOfIds();
            if (m < 3)
                fail(name, "polygon " + std::to_string(c) + " has " + std::to_string(m) + " points, at least 3 expected");
            for (vtkIdType k = 0; k < m; ++k)
                check_id(ids->GetId(k), s.points.size(), name, "polygon", c);
            for (vtkIdType k = 1; k + 1 < m; ++k)
                s.triangles.push_back({static_cast<int>(ids->GetId(0)), static_cast<int>(ids->GetId(k)),
                                       static_cast<int>(ids->GetId(k + 1))});
        }
    }
    if (vtkCellArray* strips = pd->GetStrips()) {
        const vtkIdType n = strips->GetNumberOfCells();
        for (vtkIdType c = 0; c < n; ++c) {
            strips->GetCellAtId(c, ids);
            const vtkIdType m = ids->GetNumberOfIds();
            for (vtkIdType k = 0; k < m; ++k)
                check_id(ids->GetId(k), s.points.size(), name, "triangle strip", c);
            for (vtkIdType k = 0; k + 2 < m; ++k) {
                const int a = static_cast<int>(ids->GetId(k)), b = static_cast<int>(ids->GetId(k + 1)),
                          d = static_cast<int>(ids->GetId(k + 2));
                if (k % 2 == 0)
                    s.triangles.push_back({a, b, d});
                else
                    s.triangles.push_back({b, a, d});
            }
        }
    }
    return s;
}

HexGrid read_vtu(const std::filesystem::path& path)
{
    const std::string name = path.string();
    vtkNew<vtkXMLUnstructuredGridReader> reader;
    run_reader(reader.Get(), path, name);
    vtkUnstructuredGrid* ug = reader->GetOutput();
    if (!ug)
        fail(name, "VTK XML reader produced no unstructured grid");
    HexGrid g;
    g.points = points_of(ug->GetPoints(), name);
    const vtkIdType n = ug->GetNumberOfCells();
    if (n == 0)
        fail(name, "holds no hexahedron");
    if (n > std::numeric_limits<int>::max())
        fail(name, "too many cells");
    g.cells.resize(static_cast<std::size_t>(n));
    vtkNew<vtkIdList> ids;
    for (vtkIdType c = 0; c < n; ++c) {
        const int type = ug->GetCellType(c);
        if (type != VTK_HEXAHEDRON)
            fail(name, "cell " + std::to_string(c) + " is VTK type " + std::to_string(type) + " (" +
                           vtk_cell_type_name(type) + "), only hexahedra (12) are supported");
        ug->GetCellPoints(c, ids);
        if (ids->GetNumberOfIds() != 8)
            fail(name, "cell " + std::to_string(c) + " is a hexahedron with " + std::to_string(ids->GetNumberOfIds()) +
                           " points, 8 expected");
        for (vtkIdType k = 0; k < 8; ++k) {
            check_id(ids->GetId(k), g.points.size(), name, "cell", c);
            g.cells[static_cast<std::size_t>(c)][static_cast<std::size_t>(k)] = static_cast<int>(ids->GetId(k));
        }
    }
    vtkCellData* cd = ug->GetCellData();
    for (int a = 0; cd && a < cd->GetNumberOfArrays(); ++a) {
        vtkDataArray* arr = cd->GetArray(a);
        if (!arr) // not numeric (string arrays)
            continue;
        if (arr->GetNumberOfTuples() != n)
            fail(name, "cell array " + shown(arr->GetName() ? arr->GetName() : "") + " has " +
                           std::to_string(arr->GetNumberOfTuples()) + " tuples for " + std::to_string(n) + " cells");
        CellArray out;
        out.name = arr->GetName() ? arr->GetName() : "";
        out.components = arr->GetNumberOfComponents();
        out.values.resize(static_cast<std::size_t>(n) * static_cast<std::size_t>(out.components));
        std::size_t k = 0;
        for (vtkIdType t = 0; t < n; ++t)
            for (int comp = 0; comp < out.components; ++comp)
                out.values[k++] = arr->GetComponent(t, comp);
        g.cell_data.push_back(std::move(out));
    }
    vtkPointData* pd = ug->GetPointData();
    const vtkIdType np = static_cast<vtkIdType>(g.points.size());
    for (int a = 0; pd && a < pd->GetNumberOfArrays(); ++a) {
        vtkDataArray* arr = pd->GetArray(a);
        if (!arr)
            continue;
        if (arr->GetNumberOfTuples() != np)
            fail(name, "point array " + shown(arr->GetName() ? arr->GetName() : "") + " has " +
                           std::to_string(arr->GetNumberOfTuples()) + " tuples for " + std::to_string(np) + " points");
        CellArray out;
        out.name = arr->GetName() ? arr->GetName() : "";
        out.components = arr->GetNumberOfComponents();
        out.values.resize(static_cast<std::size_t>(np) * static_cast<std::size_t>(out.components));
        std::size_t k = 0;
        for (vtkIdType t = 0; t < np; ++t)
            for (int comp = 0; comp < out.components; ++comp)
                out.values[k++] = arr->GetComponent(t, comp);
        g.point_data.push_back(std::move(out));
    }
    return g;
}

namespace {

/// Adds `arrays` (`tuples` each) to cell or point data.
void add_arrays(vtkDataSetAttributes* data, const std::vector<CellArray>& arrays, std::size_t tuples)
{
    for (std::size_t k = 0; k < arrays.size(); ++k) {
        const CellArray& a = arrays[k];
        vtkSmartPointer<vtkDataArray> arr;
        if (write_as_int(a))
            arr = vtkSmartPointer<vtkIntArray>::New();
        else
            arr = vtkSmartPointer<vtkDoubleArray>::New();
        arr->SetName(a.name.empty() ? ("unnamed_" + std::to_string(k)).c_str() : a.name.c_str());
        arr->SetNumberOfComponents(a.components);
        arr->SetNumberOfTuples(static_cast<vtkIdType>(tuples));
        std::size_t v = 0;
        for (vtkIdType t = 0; t < static_cast<vtkIdType>(tuples); ++t)
            for (int comp = 0; comp < a.components; ++comp)
                arr->SetComponent(t, comp, a.values[v++]);
        data->AddArray(arr);
    }
}

} // namespace

void write_vtu_to(const std::filesystem::path& path, const HexGrid& grid, const std::string& name)
{
    silence_vtk();
    vtkNew<vtkUnstructuredGrid> ug;
    vtkNew<vtkPoints> pts;
    pts->SetDataTypeToDouble();
    pts->SetNumberOfPoints(static_cast<vtkIdType>(grid.points.size()));
    for (std::size_t i = 0; i < grid.points.size(); ++i)
        pts->SetPoint(static_cast<vtkIdType>(i), grid.points[i][0], grid.points[i][1], grid.points[i][2]);
    ug->SetPoints(pts);
    ug->Allocate(static_cast<vtkIdType>(grid.cells.size()));
    for (const Hex& h : grid.cells) {
        vtkIdType ids[8];
        for (std::size_t k = 0; k < 8; ++k)
            ids[k] = h[k];
        ug->InsertNextCell(VTK_HEXAHEDRON, 8, ids);
    }
    add_arrays(ug->GetCellData(), grid.cell_data, grid.cells.size());
    add_arrays(ug->GetPointData(), grid.point_data, grid.points.size());
    vtkNew<vtkXMLUnstructuredGridWriter> writer;
    vtkNew<VtkMessages> obs;
    writer->AddObserver(vtkCommand::ErrorEvent, obs);
    writer->AddObserver(vtkCommand::WarningEvent, obs);
    writer->SetInputData(ug);
    writer->SetFileName(path.string().c_str());
    writer->SetDataModeToBinary();
    int ok = 0;
    {
        const ScopedVtkMessages scope(obs);
        ok = writer->Write();
    }
    if (!obs->error.empty())
        fail(name, "cannot write: " + obs->error);
    if (ok != 1 || writer->GetErrorCode() != 0)
        fail(name, "cannot write: VTK XML writer failed");
}

} // namespace hexmap::io::detail
