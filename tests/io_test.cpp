// Readers and writers of io.h: tiny in-code fixtures of every format and variant, round trips,
// cross-checks against VTK's own readers and writers, truncated and garbage input, and the real
// IA-FEMesh files.
#include "hexmap/io/io.h"

#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCellType.h>
#include <vtkDataArray.h>
#include <vtkDoubleArray.h>
#include <vtkIntArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataWriter.h>
#include <vtkUnstructuredGrid.h>
#include <vtkUnstructuredGridReader.h>
#include <vtkUnstructuredGridWriter.h>
#include <vtkXMLPolyDataWriter.h>
#include <vtkXMLUnstructuredGridReader.h>

#include "hexmap/core/errors.h"
#include "test_data.h"

namespace {

namespace fs = std::filesystem;
using hexmap::IoError;
using hexmap::TriangleSurface;
using hexmap::Vec3;
using hexmap::io::CellArray;
using hexmap::io::HexGrid;

/// A fresh temporary directory per test, removed afterwards.
class IoTest : public ::testing::Test {
protected:
    void SetUp() override
    {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = fs::temp_directory_path() /
               ("hexmap_io_test_" + std::string(info->test_suite_name()) + "_" + info->name() + "_" +
                std::to_string(::getpid()));
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    fs::path dir_;
};

std::string slurp(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void spit(const fs::path& p, const std::string& s)
{
    std::ofstream o(p, std::ios::binary);
    o << s;
}

/// Appends a value in little- or big-endian byte order.
template <class T>
void put(std::string& out, T v, bool big)
{
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if (big)
        for (std::size_t i = 0; i < sizeof(T); ++i)
            out += b[sizeof(T) - 1 - i];
    else
        out.append(b, sizeof(T));
}

/// Expects `f` to throw IoError whose message contains every one of `parts`.
void expect_io_error(const std::function<void()>& f, const std::vector<std::string>& parts)
{
    try {
        f();
        ADD_FAILURE() << "no IoError thrown (expected one containing '" << parts.front() << "')";
    } catch (const IoError& e) {
        for (const std::string& p : parts)
            EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << "message: " << e.what() << "\nmissing: " << p;
    }
}

/// Unit cube surface: 8 corners, 12 outward triangles (coordinates exact in float).
TriangleSurface cube_surface()
{
    TriangleSurface s;
    s.points = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
    s.triangles = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                   {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
    return s;
}

/// The set of triangles as coordinate triples, independent of point numbering.
std::multiset<std::vector<double>> geometry(const TriangleSurface& s)
{
    std::multiset<std::vector<double>> r;
    for (const auto& t : s.triangles) {
        std::vector<double> v;
        for (int k : t)
            for (int d = 0; d < 3; ++d)
                v.push_back(s.points[static_cast<std::size_t>(k)][d]);
        r.insert(v);
    }
    return r;
}

/// Two hexes sharing a face, with a double and an int cell array.
HexGrid two_hexes()
{
    HexGrid g;
    for (int z = 0; z < 2; ++z)
        for (int y = 0; y < 2; ++y)
            for (int x = 0; x < 3; ++x)
                g.points.emplace_back(0.1 * x + 1e-7, 0.3 * y - 2.5, z * 1.0 / 3.0);
    auto id = [](int x, int y, int z) { return x + 3 * y + 6 * z; };
    for (int x = 0; x < 2; ++x)
        g.cells.push_back({id(x, 0, 0), id(x + 1, 0, 0), id(x + 1, 1, 0), id(x, 1, 0), id(x, 0, 1), id(x + 1, 0, 1),
                           id(x + 1, 1, 1), id(x, 1, 1)});
    g.cell_data.push_back({"Mesh_Seed", 3, {5, 4, 8, 11, 4, 5}});
    g.cell_data.push_back({"scaled jacobian", 1, {0.987654321, -0.25}});
    g.cell_data.push_back({"block_id", 1, {0, 1}});
    return g;
}

void expect_same_grid(const HexGrid& a, const HexGrid& b)
{
    ASSERT_EQ(a.points.size(), b.points.size());
    for (std::size_t i = 0; i < a.points.size(); ++i)
        EXPECT_EQ(a.points[i], b.points[i]) << "point " << i;
    EXPECT_EQ(a.cells, b.cells);
    ASSERT_EQ(a.cell_data.size(), b.cell_data.size());
    for (std::size_t k = 0; k < a.cell_data.size(); ++k) {
        EXPECT_EQ(a.cell_data[k].name, b.cell_data[k].name);
        EXPECT_EQ(a.cell_data[k].components, b.cell_data[k].components);
        EXPECT_EQ(a.cell_data[k].values, b.cell_data[k].values) << a.cell_data[k].name;
    }
}

// ------------------------------------------------------------------------------- fixtures

const std::string ascii_stl_tetra = R"(solid tetra
  facet normal 0 0 -1
    outer loop
      vertex 0 0 0
      vertex 0 1 0
      vertex 1 0 0
    endloop
  endfacet
  facet normal 0 -1 0
    outer loop
      vertex 0 0 0
      vertex 1 0 0
      vertex 0 0 1
    endloop
  endfacet
  FACET NORMAL -1 0 0
    OUTER LOOP
      VERTEX 0 0 0
      VERTEX 0 0 1
      VERTEX 0 1 0
    ENDLOOP
  ENDFACET
  facet normal 1 1 1
    outer loop
      vertex 1 0 0
      vertex 0 1 0
      vertex 0 0 1.0e0
    endloop
  endfacet
endsolid tetra
)";

std::string binary_stl(const TriangleSurface& s, const std::string& header)
{
    std::string out = header;
    out.resize(80, ' ');
    put<std::uint32_t>(out, static_cast<std::uint32_t>(s.triangles.size()), false);
    for (const auto& t : s.triangles) {
        for (int k = 0; k < 3; ++k)
            put<float>(out, 0.0f, false);
        for (int c : t)
            for (int k = 0; k < 3; ++k)
                put<float>(out, static_cast<float>(s.points[static_cast<std::size_t>(c)][k]), false);
        put<std::uint16_t>(out, 0, false);
    }
    return out;
}

/// The cube as PLY: a vertex element with extra properties, a face element with a quad per
/// side and an extra list, plus an unrelated element in between.
std::string ply_cube(const std::string& format, const std::string& count_type, const std::string& index_type,
                     const std::string& face_prop = "vertex_indices")
{
    const TriangleSurface c = cube_surface();
    const std::vector<std::vector<int>> quads = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                                                 {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
    std::string out = "ply\nformat " + format + " 1.0\ncomment made in a test\n"
                      "element vertex 8\nproperty uchar red\nproperty double x\nproperty float y\n"
                      "property list uchar short extra\nproperty int z\n"
                      "element edge 2\nproperty int vertex1\nproperty list uint8 int32 stuff\n"
                      "element face 6\nproperty float quality\nproperty list " + count_type + " " + index_type + " " +
                      face_prop + "\nend_header\n";
    const bool ascii = format == "ascii";
    const bool big = format == "binary_big_endian";
    auto num = [&](auto v) {
        if (ascii)
            out += std::to_string(v) + " ";
        else
            put(out, v, big);
    };
    auto typed = [&](const std::string& type, double v) {
        if (ascii) {
            std::ostringstream os;
            os << v << " ";
            out += os.str();
        } else if (type == "uchar" || type == "uint8") {
            put<std::uint8_t>(out, static_cast<std::uint8_t>(v), big);
        } else if (type == "short") {
            put<std::int16_t>(out, static_cast<std::int16_t>(v), big);
        } else if (type == "ushort" || type == "uint16") {
            put<std::uint16_t>(out, static_cast<std::uint16_t>(v), big);
        } else if (type == "int" || type == "int32") {
            put<std::int32_t>(out, static_cast<std::int32_t>(v), big);
        } else if (type == "uint") {
            put<std::uint32_t>(out, static_cast<std::uint32_t>(v), big);
        } else {
            ADD_FAILURE() << "type " << type;
        }
    };
    for (const Vec3& p : c.points) {
        num(std::uint8_t{200});
        num(p.x());
        num(static_cast<float>(p.y()));
        num(std::uint8_t{2});
        num(std::int16_t{-7});
        num(std::int16_t{9});
        num(static_cast<std::int32_t>(p.z()));
        if (ascii)
            out += "\n";
    }
    for (int e = 0; e < 2; ++e) {
        num(std::int32_t{e});
        num(std::uint8_t{1});
        num(std::int32_t{42});
        if (ascii)
            out += "\n";
    }
    for (const auto& q : quads) {
        num(0.5f);
        typed(count_type, 4);
        for (int v : q)
            typed(index_type, v);
        if (ascii)
            out += "\n";
    }
    return out;
}

const std::string legacy_hex_header = "# vtk DataFile Version 3.0\nunit cube\n";
const std::string unit_cube_points = "0 0 0 1 0 0 1 1 0 0 1 0\n0 0 1 1 0 1 1 1 1 0 1 1\n";

/// A legacy ASCII unit hex with cell and point data of many kinds.
std::string legacy_ascii_hex(const std::string& version = "3.0")
{
    return "# vtk DataFile Version " + version + "\nunit cube\nASCII\nDATASET UNSTRUCTURED_GRID\n"
           "FIELD FieldData 1\nTIME 1 1 double\n2.5\n"
           "POINTS 8 float\n" + unit_cube_points +
           "CELLS 1 9\n8 0 1 2 3 4 5 6 7\n"
           "CELL_TYPES 1\n12\n"
           "POINT_DATA 8\nSCALARS temperature float\nLOOKUP_TABLE default\n0 1 2 3 4 5 6 7\n"
           "VECTORS disp double\n" + unit_cube_points +
           "LOOKUP_TABLE my_table 2\n0 0 0 1 1 1 1 1\n"
           "CELL_DATA 1\nSCALARS quality double 2\nLOOKUP_TABLE default\n0.5 0.25\n"
           "NORMALS n float\n0 0 1\n"
           "FIELD FieldData 2\nMesh_Seed 3 1 int\n5 4 8\nmy%20name 1 1 float\n-1.5e-3\n";
}

/// The 5.1 OFFSETS / CONNECTIVITY layout with METADATA blocks, as VTK 9 writes it.
const std::string legacy_51_hex = "# vtk DataFile Version 5.1\nvtk output\nASCII\nDATASET UNSTRUCTURED_GRID\n"
                                  "POINTS 8 float\n" + unit_cube_points +
                                  "METADATA\nINFORMATION 0\n\n"
                                  "CELLS 2 8\nOFFSETS vtktypeint64\n0 8\nCONNECTIVITY vtktypeint64\n0 1 2 3 4 5 6 7\n"
                                  "CELL_TYPES 1\n12\n\n"
                                  "CELL_DATA 1\nFIELD FieldData 1\nMesh_Seed 3 1 int\n5 4 8\n"
                                  "METADATA\nCOMPONENT_NAMES\na\nb\nc\nINFORMATION 1\nNAME L2_NORM_RANGE LOCATION vtkDataArray\n"
                                  "DATA 2 7.5 12.3\n\n";

/// A legacy BINARY (big-endian) unit hex with SCALARS + LOOKUP_TABLE and FIELD cell data.
std::string legacy_binary_hex()
{
    std::string s = legacy_hex_header + "BINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS 8 float\n";
    const double pts[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
    for (const auto& p : pts)
        for (double v : p)
            put<float>(s, static_cast<float>(v), true);
    s += "\nCELLS 1 9\n";
    put<std::int32_t>(s, 8, true);
    for (std::int32_t i = 0; i < 8; ++i)
        put<std::int32_t>(s, i, true);
    s += "\nCELL_TYPES 1\n";
    put<std::int32_t>(s, 12, true);
    s += "\nCELL_DATA 1\nSCALARS quality double 1\nLOOKUP_TABLE default\n";
    put<double>(s, 0.75, true);
    s += "\nFIELD FieldData 1\nMesh_Seed 3 1 int\n";
    for (std::int32_t v : {6, 7, 9})
        put<std::int32_t>(s, v, true);
    s += "\nPOINT_DATA 8\nSCALARS flags bit\nLOOKUP_TABLE default\n";
    s += static_cast<char>(0xa5);
    s += "\n";
    return s;
}

HexGrid unit_hex_grid() { return hexmap::io::parse_legacy_hex_grid(legacy_ascii_hex(), "u.vtk"); }

// ------------------------------------------------------------------------------- STL

TEST_F(IoTest, StlBinaryRoundTripWeldsCorners)
{
    const fs::path p = dir_ / "cube.stl";
    const TriangleSurface c = cube_surface();
    hexmap::io::write_stl(p, c);
    EXPECT_EQ(fs::file_size(p), 84u + 50u * 12u);
    const TriangleSurface r = hexmap::io::read_surface(p);
    EXPECT_EQ(r.points.size(), 8u); // 36 corners welded into 8 points
    ASSERT_EQ(r.triangles.size(), 12u);
    EXPECT_EQ(geometry(r), geometry(c));
}

TEST_F(IoTest, StlAsciiParsesMixedCase)
{
    const TriangleSurface s = hexmap::io::parse_surface(ascii_stl_tetra, "stl", "t.stl");
    EXPECT_EQ(s.points.size(), 4u);
    EXPECT_EQ(s.triangles.size(), 4u);
    EXPECT_EQ(s.points[3], Vec3(0, 0, 1));
}

TEST_F(IoTest, StlBinaryWhoseHeaderStartsWithSolid)
{
    const std::string b = binary_stl(cube_surface(), "solid looks like ascii");
    const TriangleSurface s = hexmap::io::parse_surface(b, "stl", "b.stl");
    EXPECT_EQ(s.points.size(), 8u);
    EXPECT_EQ(geometry(s), geometry(cube_surface()));
}

TEST_F(IoTest, StlTruncatedBinarySaysHowMany)
{
    std::string b = binary_stl(cube_surface(), "cube");
    b.resize(b.size() - 60);
    expect_io_error([&] { hexmap::io::parse_surface(b, "stl", "x.stl"); },
                    {"x.stl: truncated binary STL: header says 12 triangles, file holds 10"});
    // A text file that is no ASCII STL is called text, not a binary STL of millions of triangles.
    const std::string text = "This is a note, not a bone. It has more than eighty-four characters in it, "
                             "so it could be read as a binary STL header.\n";
    expect_io_error([&] { hexmap::io::parse_surface(text, "stl", "note.stl"); },
                    {"note.stl: not an STL file: it reads as text, but an ASCII STL starts with 'solid'"});
}

TEST_F(IoTest, StlNonFiniteAndEmpty)
{
    TriangleSurface c = cube_surface();
    std::string b = binary_stl(c, "cube");
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::memcpy(b.data() + 84 + 50 * 3 + 12, &nan, 4);
    expect_io_error([&] { hexmap::io::parse_surface(b, "stl", "n.stl"); }, {"n.stl: ", "triangle 3 has a non-finite"});
    expect_io_error([&] { hexmap::io::parse_surface(binary_stl({}, "empty"), "stl", "e.stl"); },
                    {"e.stl: holds no triangle"});
    expect_io_error([&] { hexmap::io::parse_surface("solid a\nendsolid a\n", "stl", "e2.stl"); },
                    {"e2.stl: holds no triangle"});
}

// ------------------------------------------------------------------------------- OBJ

struct ObjCase {
    const char* name;
    std::string text;
    std::size_t points;
    std::size_t triangles;
};

TEST_F(IoTest, ObjVariants)
{
    const std::string verts = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";
    const std::vector<ObjCase> cases = {
        {"plain triangle", verts + "f 1 2 3\n", 4, 1},
        {"quad fan", verts + "f 1 2 3 4\n", 4, 2},
        {"v/vt", verts + "vt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\n", 4, 1},
        {"v/vt/vn", verts + "vn 0 0 1\nf 1/1/1 2/2/1 3/3/1 4/1/1\n", 4, 2},
        {"v//vn", verts + "vn 0 0 1\nf 1//1 2//1 3//1\n", 4, 1},
        {"negative", verts + "f -4 -3 -2 -1\n", 4, 2},
        {"comments groups crlf", "# c\r\no obj\r\ng grp\r\n" + verts + "usemtl m\r\ns off\r\nf 1 2 3\r\n", 4, 1},
        {"pentagon and later vertex", "f 1 2 3 4 5\n" + verts + "v 0 0 1\n", 5, 3},
    };
    for (const ObjCase& c : cases) {
        SCOPED_TRACE(c.name);
        const TriangleSurface s = hexmap::io::parse_surface(c.text, "obj", "t.obj");
        EXPECT_EQ(s.points.size(), c.points);
        EXPECT_EQ(s.triangles.size(), c.triangles);
    }
    const TriangleSurface q = hexmap::io::parse_surface(verts + "f -4 -3 -2 -1\n", "obj", "q.obj");
    EXPECT_EQ(q.triangles[0], (hexmap::Tri{0, 1, 2}));
    EXPECT_EQ(q.triangles[1], (hexmap::Tri{0, 2, 3}));
}

TEST_F(IoTest, ObjRejectsBadFaces)
{
    const std::string verts = "v 0 0 0\nv 1 0 0\nv 1 1 0\n";
    const std::vector<std::pair<std::string, std::string>> cases = {
        {verts + "f 1 2 4\n", "out of range"},
        {verts + "f 1 2\n", "face with 2 vertices"},
        {verts + "f 0 1 2\n", "vertex index expected"},
        {verts + "f -4 1 2\n", "before the first vertex"},
        {verts + "f 1/x 2 3\n", "malformed face vertex"},
        {"v 0 0\n", "vertex with 2 coordinates"},
        {"v 0 0 nan\nv 1 0 0\nv 1 1 0\nf 1 2 3\n", "non-finite"},
        {verts, "holds no triangle"},
    };
    for (const auto& [text, msg] : cases)
        expect_io_error([&] { hexmap::io::parse_surface(text, "obj", "bad.obj"); }, {"bad.obj: ", msg});
}

// ------------------------------------------------------------------------------- PLY

TEST_F(IoTest, PlyFormatsAndTypes)
{
    struct Case {
        std::string format, count_type, index_type, prop;
    };
    const std::vector<Case> cases = {
        {"ascii", "uchar", "int", "vertex_indices"},
        {"binary_little_endian", "uchar", "int", "vertex_indices"},
        {"binary_big_endian", "uchar", "int", "vertex_indices"},
        {"binary_big_endian", "int", "uint", "vertex_index"},
        {"binary_little_endian", "ushort", "ushort", "vertex_index"},
        {"binary_big_endian", "uint8", "short", "vertex_indices"},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.format + " " + c.count_type + " " + c.index_type + " " + c.prop);
        const TriangleSurface s =
            hexmap::io::parse_surface(ply_cube(c.format, c.count_type, c.index_type, c.prop), "ply", "c.ply");
        EXPECT_EQ(s.points.size(), 8u);
        EXPECT_EQ(s.triangles.size(), 12u);
        EXPECT_EQ(s.points, cube_surface().points);
        EXPECT_DOUBLE_EQ(hexmap::signed_volume(s), 1.0);
    }
}

TEST_F(IoTest, PlyRejectsBadHeadersAndIndices)
{
    std::string bad_index = ply_cube("ascii", "uchar", "int");
    bad_index.replace(bad_index.rfind("4 3 0 4 7"), 9, "4 3 0 4 8");
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n", "lacks an x, y or z"},
        {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "no 'end_header'"},
        {"ply\nformat weird 1.0\nend_header\n", "unknown PLY format"},
        {"ply\nformat ascii 1.0\nelement vertex 99999999\nproperty float x\nend_header\n", "does not fit"},
        {"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n12345",
         "truncated"},
        {"plx\n", "not a PLY file"},
        {bad_index, "refers to vertex 8"},
    };
    for (const auto& [text, msg] : cases)
        expect_io_error([&] { hexmap::io::parse_surface(text, "ply", "bad.ply"); }, {"bad.ply: ", msg});
}

// ------------------------------------------------------------------------------- legacy VTK

TEST_F(IoTest, VtkLegacyAsciiKeepsEveryCellArray)
{
    const HexGrid g = unit_hex_grid();
    ASSERT_EQ(g.points.size(), 8u);
    ASSERT_EQ(g.cells.size(), 1u);
    EXPECT_EQ(g.cells[0], (hexmap::Hex{0, 1, 2, 3, 4, 5, 6, 7}));
    EXPECT_EQ(g.points[6], Vec3(1, 1, 1));
    ASSERT_EQ(g.cell_data.size(), 4u);
    EXPECT_EQ(g.cell_data[0].name, "quality");
    EXPECT_EQ(g.cell_data[0].components, 2);
    EXPECT_EQ(g.cell_data[0].values, (std::vector<double>{0.5, 0.25}));
    EXPECT_EQ(g.cell_data[1].name, "n");
    EXPECT_EQ(g.cell_data[1].components, 3);
    EXPECT_EQ(g.cell_data[2].name, "Mesh_Seed");
    EXPECT_EQ(g.cell_data[2].values, (std::vector<double>{5, 4, 8}));
    EXPECT_EQ(g.cell_data[3].name, "my name");
    EXPECT_EQ(g.cell_data[3].values, (std::vector<double>{-1.5e-3}));
}

TEST_F(IoTest, VtkLegacy51OffsetsConnectivity)
{
    const HexGrid g = hexmap::io::parse_legacy_hex_grid(legacy_51_hex, "v51.vtk");
    ASSERT_EQ(g.cells.size(), 1u);
    EXPECT_EQ(g.cells[0], (hexmap::Hex{0, 1, 2, 3, 4, 5, 6, 7}));
    ASSERT_EQ(g.cell_data.size(), 1u);
    EXPECT_EQ(g.cell_data[0].values, (std::vector<double>{5, 4, 8}));
}

TEST_F(IoTest, VtkLegacyBinaryBigEndian)
{
    const HexGrid g = hexmap::io::parse_legacy_hex_grid(legacy_binary_hex(), "bin.vtk");
    ASSERT_EQ(g.points.size(), 8u);
    EXPECT_EQ(g.points[5], Vec3(1, 0, 1));
    EXPECT_EQ(g.cells[0], (hexmap::Hex{0, 1, 2, 3, 4, 5, 6, 7}));
    ASSERT_EQ(g.cell_data.size(), 2u);
    EXPECT_EQ(g.cell_data[0].name, "quality");
    EXPECT_EQ(g.cell_data[0].values, (std::vector<double>{0.75}));
    EXPECT_EQ(g.cell_data[1].values, (std::vector<double>{6, 7, 9}));
}

/// Writes a unit hex with VTK's own legacy writer (all four flavours) and reads it back.
TEST_F(IoTest, VtkLegacyReadsWhatVtkWrites)
{
    vtkNew<vtkUnstructuredGrid> ug;
    vtkNew<vtkPoints> pts;
    const HexGrid ref = unit_hex_grid();
    for (const Vec3& p : ref.points)
        pts->InsertNextPoint(p.x(), p.y(), p.z());
    ug->SetPoints(pts);
    vtkIdType ids[8] = {0, 1, 2, 3, 4, 5, 6, 7};
    ug->InsertNextCell(VTK_HEXAHEDRON, 8, ids);
    ug->InsertNextCell(VTK_HEXAHEDRON, 8, ids);
    vtkNew<vtkIntArray> seed;
    seed->SetName("Mesh_Seed");
    seed->SetNumberOfComponents(3);
    seed->InsertNextTuple3(5, 4, 8);
    seed->InsertNextTuple3(2, 3, 4);
    ug->GetCellData()->AddArray(seed);
    vtkNew<vtkDoubleArray> q;
    q->SetName("q");
    q->InsertNextValue(0.125);
    q->InsertNextValue(-3);
    ug->GetCellData()->SetScalars(q);
    vtkNew<vtkDoubleArray> pd;
    pd->SetName("pd");
    pd->SetNumberOfComponents(3);
    for (int i = 0; i < 8; ++i)
        pd->InsertNextTuple3(i, 2 * i, 3 * i);
    ug->GetPointData()->SetVectors(pd);
    for (const int version : {42, 51})
        for (const bool binary : {false, true}) {
            SCOPED_TRACE("version " + std::to_string(version) + (binary ? " binary" : " ascii"));
            const fs::path p = dir_ / ("vtkwritten" + std::to_string(version) + (binary ? "b" : "a") + ".vtk");
            vtkNew<vtkUnstructuredGridWriter> w;
            w->SetInputData(ug);
            w->SetFileName(p.string().c_str());
            w->SetFileVersion(version);
            if (binary)
                w->SetFileTypeToBinary();
            ASSERT_EQ(w->Write(), 1);
            const hexmap::BlockStructure b = hexmap::io::read_blocks(p);
            EXPECT_EQ(b.points.size(), 8u);
            ASSERT_EQ(b.blocks.size(), 2u);
            EXPECT_EQ(b.blocks[1], (hexmap::Hex{0, 1, 2, 3, 4, 5, 6, 7}));
            ASSERT_EQ(b.seeds.size(), 2u);
            EXPECT_EQ(b.seeds[0], (hexmap::Seed{5, 4, 8}));
            EXPECT_EQ(b.seeds[1], (hexmap::Seed{2, 3, 4}));
            const HexGrid g = hexmap::io::read_hex_grid(p);
            ASSERT_EQ(g.cell_data.size(), 2u);
            for (const CellArray& a : g.cell_data) {
                if (a.name == "q") {
                    EXPECT_EQ(a.values, (std::vector<double>{0.125, -3}));
                }
            }
        }
}

/// Surfaces through VTK's legacy and XML polydata writers: polygons (a quad) and a strip.
TEST_F(IoTest, VtkPolyDataSurfaces)
{
    vtkNew<vtkPolyData> pd;
    vtkNew<vtkPoints> pts;
    for (const Vec3& p : cube_surface().points)
        pts->InsertNextPoint(p.x(), p.y(), p.z());
    pd->SetPoints(pts);
    vtkNew<vtkCellArray> polys;
    const vtkIdType quad[4] = {0, 3, 2, 1};
    polys->InsertNextCell(4, quad);
    const vtkIdType tri[3] = {4, 5, 6};
    polys->InsertNextCell(3, tri);
    pd->SetPolys(polys);
    vtkNew<vtkCellArray> strips;
    const vtkIdType strip[5] = {0, 1, 4, 5, 7};
    strips->InsertNextCell(5, strip);
    pd->SetStrips(strips);
    vtkNew<vtkCellArray> lines;
    const vtkIdType line[2] = {0, 6};
    lines->InsertNextCell(2, line);
    pd->SetLines(lines);
    for (const int version : {42, 51})
        for (const bool binary : {false, true}) {
            SCOPED_TRACE("version " + std::to_string(version) + (binary ? " binary" : " ascii"));
            const fs::path p = dir_ / ("pd" + std::to_string(version) + (binary ? "b" : "a") + ".VTK");
            vtkNew<vtkPolyDataWriter> w;
            w->SetInputData(pd);
            w->SetFileName(p.string().c_str());
            w->SetFileVersion(version);
            if (binary)
                w->SetFileTypeToBinary();
            ASSERT_EQ(w->Write(), 1);
            const TriangleSurface s = hexmap::io::read_surface(p);
            EXPECT_EQ(s.points.size(), 8u);
            ASSERT_EQ(s.triangles.size(), 6u); // 2 + 1 from polygons, 3 from the strip
            EXPECT_EQ(s.triangles[0], (hexmap::Tri{0, 3, 2}));
            EXPECT_EQ(s.triangles[4], (hexmap::Tri{4, 1, 5})); // odd strip triangle flipped
        }
    const fs::path vtp = dir_ / "pd.vtp";
    vtkNew<vtkXMLPolyDataWriter> xw;
    xw->SetInputData(pd);
    xw->SetFileName(vtp.string().c_str());
    ASSERT_EQ(xw->Write(), 1);
    const TriangleSurface s = hexmap::io::read_surface(vtp);
    EXPECT_EQ(s.points.size(), 8u);
    EXPECT_EQ(s.triangles.size(), 6u);
}

struct LegacyErrorCase {
    const char* name;
    std::string text;
    std::string message;
};

TEST_F(IoTest, VtkLegacyRejectsBadGrids)
{
    const std::string head = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 8 float\n";
    const std::string cells = "CELLS 1 9\n8 0 1 2 3 4 5 6 7\n";
    const std::vector<LegacyErrorCase> cases = {
        {"tetra", head + unit_cube_points + "CELLS 2 14\n8 0 1 2 3 4 5 6 7\n4 0 1 2 3\nCELL_TYPES 2\n12 10\n",
         "b.vtk: cell 1 is VTK type 10 (tetra), only hexahedra (12) are supported"},
        {"nan", head + "0 0 0 1 0 0 1 1 0 0 1 nan\n0 0 1 1 0 1 1 1 1 0 1 1\n" + cells + "CELL_TYPES 1\n12\n",
         "b.vtk: point 3 has a non-finite coordinate"},
        {"index", head + unit_cube_points + "CELLS 1 9\n8 0 1 2 3 4 5 6 8\nCELL_TYPES 1\n12\n",
         "b.vtk: cell 0 refers to point 8, the file has 8 points"},
        {"cells size", head + unit_cube_points + "CELLS 1 10\n8 0 1 2 3 4 5 6 7 7\nCELL_TYPES 1\n12\n", "CELLS size"},
        {"lying count", head.substr(0, head.size() - 14) + "POINTS 1000000000 float\n0 0 0\n", "b.vtk: "},
        {"seven points", head + unit_cube_points + "CELLS 1 8\n7 0 1 2 3 4 5 6\nCELL_TYPES 1\n12\n", "7 points, 8 expected"},
        {"no cell types", head + unit_cube_points + cells, "no CELL_TYPES"},
        {"cell data count", head + unit_cube_points + cells + "CELL_TYPES 1\n12\nCELL_DATA 2\n", "CELL_DATA has 2"},
        {"polydata", "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 0 float\n", "POLYDATA"},
        {"structured", "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\n", "not supported"},
        {"version", "# vtk DataFile Version 7.0\nt\nASCII\n", "version"},
        {"magic", "hello\n", "not a legacy VTK file"},
        {"keyword", head + unit_cube_points + "BLAH 3\n", "unexpected keyword 'BLAH'"},
        {"string array", head + unit_cube_points + cells + "CELL_TYPES 1\n12\nCELL_DATA 1\nFIELD f 1\ns 1 1 string\nabc\n",
         "not supported"},
    };
    for (const LegacyErrorCase& c : cases) {
        SCOPED_TRACE(c.name);
        expect_io_error([&] { hexmap::io::parse_legacy_hex_grid(c.text, "b.vtk"); }, {"b.vtk: ", c.message});
    }
}

TEST_F(IoTest, VtkBlocksValidateMeshSeed)
{
    const std::string base = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 8 float\n" +
                             unit_cube_points + "CELLS 1 9\n8 0 1 2 3 4 5 6 7\nCELL_TYPES 1\n12\nCELL_DATA 1\n";
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"FIELD f 1\nMesh_Seed 2 1 int\n5 4\n", "Mesh_Seed has 2 components, 3 expected"},
        {"FIELD f 1\nMesh_Seed 3 1 int\n5 1 4\n", "Mesh_Seed of block 0 is 1, node counts must be >= 2"},
        {"FIELD f 1\nMesh_Seed 3 1 double\n5 2.5 4\n", "Mesh_Seed of block 0 is 2.5, node counts must be integers"},
    };
    for (const auto& [tail, msg] : cases) {
        const fs::path p = dir_ / "b.vtk";
        spit(p, base + tail);
        expect_io_error([&] { hexmap::io::read_blocks(p); }, {p.string() + ": " + msg});
    }
    spit(dir_ / "ok.vtk", base + "SCALARS other int\nLOOKUP_TABLE default\n3\n");
    EXPECT_TRUE(hexmap::io::read_blocks(dir_ / "ok.vtk").seeds.empty());
}

// ------------------------------------------------------------------------------- writers

TEST_F(IoTest, HexGridRoundTrips)
{
    const HexGrid g = two_hexes();
    for (const char* ext : {"vtk", "vtu", "VTU"}) {
        SCOPED_TRACE(ext);
        const fs::path p = dir_ / (std::string("grid.") + ext);
        hexmap::io::write_hex_grid(p, g);
        expect_same_grid(hexmap::io::read_hex_grid(p), g);
        const hexmap::BlockStructure b = hexmap::io::read_blocks(p);
        ASSERT_EQ(b.seeds.size(), 2u);
        EXPECT_EQ(b.seeds[1], (hexmap::Seed{11, 4, 5}));
    }
    // No temporary is left beside the targets.
    std::size_t files = 0;
    for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_))
        ++files;
    EXPECT_EQ(files, 3u);
}

TEST_F(IoTest, WrittenVtkIsLegacy42WithIntSeeds)
{
    const fs::path p = dir_ / "blocks.vtk";
    hexmap::BlockStructure b;
    const HexGrid g = two_hexes();
    b.points = g.points;
    b.blocks = g.cells;
    b.seeds = {{5, 4, 8}, {11, 4, 5}};
    hexmap::io::write_blocks(p, b);
    const std::string text = slurp(p);
    EXPECT_EQ(text.rfind("# vtk DataFile Version 4.2\n", 0), 0u);
    EXPECT_NE(text.find("POINTS 12 double\n"), std::string::npos);
    EXPECT_NE(text.find("Mesh_Seed 3 2 int\n5 4 8\n11 4 5\n"), std::string::npos);
    const hexmap::BlockStructure r = hexmap::io::read_blocks(p);
    EXPECT_EQ(r.seeds, b.seeds);
    EXPECT_EQ(r.blocks, b.blocks);
}

/// Files hexmap writes, read by VTK's own readers.
TEST_F(IoTest, VtkReadsWhatHexmapWrites)
{
    HexGrid g = two_hexes();
    CellArray along{"distance", 1, {}}, offset{"offset", 3, {}};
    for (size_t i = 0; i < g.points.size(); ++i) {
        along.values.push_back(0.5 * static_cast<double>(i));
        offset.values.insert(offset.values.end(), {1.0, -2.0, static_cast<double>(i)});
    }
    g.point_data = {along, offset};
    const fs::path legacy = dir_ / "g.vtk";
    const fs::path xml = dir_ / "g.vtu";
    hexmap::io::write_hex_grid(legacy, g);
    hexmap::io::write_hex_grid(xml, g);
    vtkNew<vtkUnstructuredGridReader> lr;
    lr->SetFileName(legacy.string().c_str());
    lr->Update();
    vtkNew<vtkXMLUnstructuredGridReader> xr;
    xr->SetFileName(xml.string().c_str());
    xr->Update();
    for (vtkUnstructuredGrid* ug : {lr->GetOutput(), xr->GetOutput()}) {
        ASSERT_NE(ug, nullptr);
        EXPECT_EQ(ug->GetNumberOfPoints(), 12);
        ASSERT_EQ(ug->GetNumberOfCells(), 2);
        EXPECT_EQ(ug->GetCellType(1), VTK_HEXAHEDRON);
        EXPECT_EQ(ug->GetPoints()->GetDataType(), VTK_DOUBLE);
        double p[3];
        ug->GetPoint(7, p);
        EXPECT_EQ(Vec3(p[0], p[1], p[2]), g.points[7]);
        vtkDataArray* seed = ug->GetCellData()->GetArray("Mesh_Seed");
        ASSERT_NE(seed, nullptr);
        EXPECT_EQ(seed->GetDataType(), VTK_INT);
        EXPECT_EQ(seed->GetNumberOfComponents(), 3);
        EXPECT_EQ(seed->GetComponent(1, 0), 11);
        vtkDataArray* sj = ug->GetCellData()->GetArray("scaled jacobian");
        ASSERT_NE(sj, nullptr);
        EXPECT_EQ(sj->GetDataType(), VTK_DOUBLE);
        EXPECT_EQ(sj->GetComponent(0, 0), 0.987654321);
        vtkDataArray* bid = ug->GetCellData()->GetArray("block_id");
        ASSERT_NE(bid, nullptr);
        EXPECT_EQ(bid->GetDataType(), VTK_INT);
        vtkDataArray* d = ug->GetPointData()->GetArray("distance");
        ASSERT_NE(d, nullptr);
        EXPECT_EQ(d->GetNumberOfTuples(), 12);
        EXPECT_EQ(d->GetComponent(7, 0), 3.5);
        vtkDataArray* o = ug->GetPointData()->GetArray("offset");
        ASSERT_NE(o, nullptr);
        EXPECT_EQ(o->GetNumberOfComponents(), 3);
        EXPECT_EQ(o->GetComponent(5, 2), 5.0);
    }
    // hexmap reads its own legacy file back (point data and all).
    EXPECT_EQ(hexmap::io::read_hex_grid(legacy).points.size(), 12u);
    // and the point data of its .vtu.
    const HexGrid back = hexmap::io::read_hex_grid(xml);
    ASSERT_EQ(back.point_data.size(), 2u);
    EXPECT_EQ(back.point_data[0].name, "distance");
    EXPECT_EQ(back.point_data[0].values, along.values);
    EXPECT_EQ(back.point_data[1].name, "offset");
    EXPECT_EQ(back.point_data[1].components, 3);
    EXPECT_EQ(back.point_data[1].values, offset.values);
}

TEST_F(IoTest, WritersRejectBadInputAndLeaveNoFile)
{
    HexGrid g = two_hexes();
    g.cells[1][3] = 99;
    expect_io_error([&] { hexmap::io::write_hex_grid(dir_ / "bad.vtk", g); }, {"bad.vtk: cannot write: cell 1 refers to point 99"});
    g = two_hexes();
    g.cell_data[1].values.pop_back();
    expect_io_error([&] { hexmap::io::write_hex_grid(dir_ / "bad.vtu", g); }, {"bad.vtu: cannot write: cell array"});
    g = two_hexes();
    g.point_data.push_back({"short", 1, std::vector<double>(5, 1.0)});
    expect_io_error([&] { hexmap::io::write_hex_grid(dir_ / "short.vtu", g); }, {"short.vtu: cannot write: point array 'short' has 5 values, 12 expected"});
    expect_io_error([&] { hexmap::io::write_hex_grid(dir_ / "short.vtk", g); }, {"short.vtk: cannot write: point array"});
    g.point_data.back() = {"none", 0, {}};
    expect_io_error([&] { hexmap::io::write_hex_grid(dir_ / "zero.vtk", g); }, {"zero.vtk: cannot write: point array 'none' has 0 components"});
    g = two_hexes();
    g.cell_data[1].values[0] = std::numeric_limits<double>::infinity();
    expect_io_error([&] { hexmap::io::write_hex_grid(dir_ / "inf.vtk", g); }, {"inf.vtk: cannot write:", "non-finite"});
    expect_io_error([&] { hexmap::io::write_hex_grid(dir_ / "bad.msh", two_hexes()); }, {"bad.msh: unknown"});
    expect_io_error([&] { hexmap::io::write_stl(dir_ / "no_such_dir" / "x.stl", cube_surface()); }, {"x.stl", "does not exist"});
    TriangleSurface s = cube_surface();
    s.triangles[2][1] = 8;
    expect_io_error([&] { hexmap::io::write_stl(dir_ / "bad.stl", s); }, {"bad.stl: cannot write: triangle 2"});
    EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(IoTest, ReadersRejectUnknownAndMissingFiles)
{
    expect_io_error([&] { hexmap::io::read_surface(dir_ / "a.xyz"); }, {"a.xyz: unknown surface file extension '.xyz'"});
    expect_io_error([&] { hexmap::io::read_hex_grid(dir_ / "a.stl"); }, {"a.stl: unknown hex grid file extension"});
    expect_io_error([&] { hexmap::io::read_surface(dir_ / "missing.STL"); }, {"missing.STL: cannot open"});
    expect_io_error([&] { hexmap::io::read_hex_grid(dir_ / "missing.vtu"); }, {"missing.vtu: cannot open"});
    expect_io_error([&] { hexmap::io::parse_surface("x", "dxf", "a.dxf"); }, {"a.dxf: unknown surface format"});
    spit(dir_ / "garbage.vtu", "<VTKFile type=\"UnstructuredGrid\"><oops");
    expect_io_error([&] { hexmap::io::read_hex_grid(dir_ / "garbage.vtu"); }, {"garbage.vtu: ", "XML", "unclosed token"});
    spit(dir_ / "garbage.vtp", std::string(100, 'z'));
    expect_io_error([&] { hexmap::io::read_surface(dir_ / "garbage.vtp"); }, {"garbage.vtp: ", "syntax error"});
    hexmap::io::write_hex_grid(dir_ / "grid.vtu", two_hexes());
    fs::rename(dir_ / "grid.vtu", dir_ / "grid.vtp");
    expect_io_error([&] { hexmap::io::read_surface(dir_ / "grid.vtp"); }, {"grid.vtp: ", "PolyData"});
}

// ------------------------------------------------------------------------------- truncation and garbage

struct TruncationCase {
    const char* name;
    std::string format; // parse_surface format, or "grid" for parse_legacy_hex_grid
    std::string bytes;
    /// Truncations at or after this length may parse (the rest is optional or the cut falls
    /// inside the last number); every shorter one must be rejected.
    std::size_t must_fail_below;
};

void parse_any(const std::string& format, std::string_view bytes, const std::string& name)
{
    if (format == "grid")
        hexmap::io::parse_legacy_hex_grid(bytes, name);
    else
        hexmap::io::parse_surface(bytes, format, name);
}

TEST_F(IoTest, EveryReaderRejectsTruncatedFiles)
{
    const std::string ascii_grid = legacy_ascii_hex();
    const std::string binary_grid = legacy_binary_hex();
    const std::string ply_a = ply_cube("ascii", "uchar", "int");
    const std::vector<TruncationCase> cases = {
        {"binary stl", "stl", binary_stl(cube_surface(), "cube"), 84 + 50 * 12},
        {"ascii stl", "stl", ascii_stl_tetra, ascii_stl_tetra.rfind("endsolid") + 8},
        {"obj", "obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n", 0},
        {"ply ascii", "ply", ply_a, ply_a.rfind(' ', ply_a.size() - 3)},
        {"ply little", "ply", ply_cube("binary_little_endian", "uchar", "int"), 0},
        {"ply big", "ply", ply_cube("binary_big_endian", "int", "uint"), 0},
        // The POINT_DATA and CELL_DATA sections are optional, but a cut inside them is not.
        {"legacy ascii", "grid", ascii_grid, ascii_grid.find("POINT_DATA")},
        {"legacy 5.1", "grid", legacy_51_hex, legacy_51_hex.find("CELL_DATA")},
        {"legacy binary", "grid", binary_grid, binary_grid.find("CELL_DATA")},
        {"legacy polydata", "vtk",
         "# vtk DataFile Version 4.2\nt\nASCII\nDATASET POLYDATA\nPOINTS 3 double\n0 0 0 1 0 0 0 1 0\nPOLYGONS 1 4\n3 0 1 2\n",
         0},
    };
    for (TruncationCase c : cases) {
        SCOPED_TRACE(c.name);
        // A cut right after the last number before an optional section gives a valid file.
        if (c.format == "grid")
            c.must_fail_below = c.bytes.find_last_not_of(" \n", c.must_fail_below - 1) + 1;
        if (c.must_fail_below == 0)
            c.must_fail_below = c.bytes.size() - 1; // everything but the final line break matters
        ASSERT_NO_THROW(parse_any(c.format, c.bytes, "full"));
        for (std::size_t len = 0; len < c.bytes.size(); ++len) {
            const std::string cut = c.bytes.substr(0, len); // a copy, so ASan sees reads past the end
            const std::string name = "cut" + std::to_string(len) + "." + c.format;
            try {
                parse_any(c.format, cut, name);
                EXPECT_GE(len, c.must_fail_below) << "truncation to " << len << " of " << c.bytes.size() << " bytes parsed";
            } catch (const IoError& e) {
                EXPECT_EQ(std::string(e.what()).rfind(name + ": ", 0), 0u) << e.what();
            }
        }
    }
    // Parts of the grid that survive a cut in the optional tail are intact.
    const HexGrid full = unit_hex_grid();
    const HexGrid cut = hexmap::io::parse_legacy_hex_grid(ascii_grid.substr(0, ascii_grid.find("CELL_DATA")), "c.vtk");
    EXPECT_EQ(cut.points, full.points);
    EXPECT_EQ(cut.cells, full.cells);
    EXPECT_TRUE(cut.cell_data.empty());
}

TEST_F(IoTest, EveryReaderRejectsGarbage)
{
    std::mt19937 rng(12345);
    std::vector<std::string> inputs = {"", " ", "\n\n\n", "solid", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 1 2\n",
                                       "ply\nformat ascii 1.0\nelement vertex 18446744073709551615\n",
                                       "# vtk DataFile Version 2.0\n", std::string(1000, '\0'), std::string(83, 'a')};
    for (int i = 0; i < 40; ++i) {
        std::string s(static_cast<std::size_t>(rng() % 2000), '\0');
        for (char& ch : s)
            ch = static_cast<char>(rng() % 256);
        inputs.push_back(s);
    }
    // Printable garbage after a valid legacy header line.
    for (int i = 0; i < 20; ++i) {
        std::string s = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\n";
        for (int k = 0; k < 200; ++k)
            s += static_cast<char>(' ' + rng() % 95);
        inputs.push_back(s);
    }
    for (const std::string& in : inputs)
        for (const std::string f : {"stl", "obj", "ply", "vtk", "grid"}) {
            const std::string name = "garbage." + f;
            try {
                parse_any(f, in, name);
                ADD_FAILURE() << f << " accepted " << in.size() << " bytes of garbage";
            } catch (const IoError& e) {
                EXPECT_EQ(std::string(e.what()).rfind(name + ": ", 0), 0u) << e.what();
            }
        }
}

// ------------------------------------------------------------------------------- real files

TEST_F(IoTest, RealIaFemeshBlocks)
{
    const fs::path p = hexmap::test::example_dir() / "1P_4Box_Gaus05Hypercube.vtk";
    const hexmap::BlockStructure b = hexmap::io::read_blocks(p);
    EXPECT_EQ(b.blocks.size(), 28u);
    EXPECT_EQ(b.points.size(), 52u);
    ASSERT_EQ(b.seeds.size(), 28u);
    EXPECT_EQ(b.seeds[0], (hexmap::Seed{5, 4, 8}));
    EXPECT_EQ(b.seeds[27], (hexmap::Seed{11, 6, 8}));
    EXPECT_NEAR(b.points[0].x(), 55.2786, 1e-4);
    // Through a round trip to legacy 4.2 and VTU.
    for (const char* ext : {".vtk", ".vtu"}) {
        const fs::path out = dir_ / (std::string("blocks") + ext);
        hexmap::io::write_blocks(out, b);
        const hexmap::BlockStructure r = hexmap::io::read_blocks(out);
        EXPECT_EQ(r.points, b.points);
        EXPECT_EQ(r.blocks, b.blocks);
        EXPECT_EQ(r.seeds, b.seeds);
    }
    // IA-FEMesh's file does not say which surface it was made on.
    EXPECT_TRUE(b.surface_checksum.empty());
}

// A template remembers the checksum of its surface in the legacy file's title.
TEST_F(IoTest, BlocksKeepTheirSurfaceChecksumInTheLegacyTitle)
{
    hexmap::BlockStructure b = hexmap::io::read_blocks(hexmap::test::example_dir() / "1P_4Box_Gaus05Hypercube.vtk");
    b.surface_checksum = "fnv1a64:0123456789abcdef";
    const fs::path out = dir_ / "t.vtk";
    hexmap::io::write_blocks(out, b);
    EXPECT_NE(slurp(out).find("\nhexmap template; surface fnv1a64:0123456789abcdef\n"), std::string::npos);
    EXPECT_EQ(hexmap::io::read_blocks(out).surface_checksum, b.surface_checksum);
    b.surface_checksum.clear();
    hexmap::io::write_blocks(out, b);
    EXPECT_TRUE(hexmap::io::read_blocks(out).surface_checksum.empty());
    EXPECT_NE(slurp(out).find("\nhexmap\nASCII"), std::string::npos);
}

TEST_F(IoTest, RealIaFemeshFullMesh)
{
    HEXMAP_REQUIRE_SHARED(p, "phalanx/iafemesh_reference/FullMesh.vtk");
    const HexGrid g = hexmap::io::read_hex_grid(p);
    EXPECT_EQ(g.cells.size(), 3500u);
    EXPECT_EQ(g.points.size(), 4356u);
}

TEST_F(IoTest, RealIaFemeshFingerWithEmptyDataSections)
{
    HEXMAP_REQUIRE_SHARED(p, "phalanx/iafemesh_reference/finger_hex.vtk");
    const HexGrid g = hexmap::io::read_hex_grid(p);
    EXPECT_EQ(g.cells.size(), 980u);
    EXPECT_EQ(g.points.size(), 1344u);
    EXPECT_TRUE(g.cell_data.empty());
}

TEST_F(IoTest, RealBundledStlsAreClosedAfterWelding)
{
    for (const char* f : {"iafemesh_1P-SC05030303R_hexmesh_boundary.stl", "opensim_mobl_r_index_proximal.stl"}) {
        SCOPED_TRACE(f);
        const fs::path p = hexmap::test::example_dir() / f;
        const TriangleSurface s = hexmap::io::read_surface(p);
        EXPECT_EQ(84 + 50 * s.triangles.size(), fs::file_size(p));
        // A closed genus-0 triangulation has F = 2V - 4 once the corners are welded.
        EXPECT_EQ(s.triangles.size(), 2 * s.points.size() - 4);
        // STL -> STL keeps the geometry exactly (float coordinates).
        const fs::path out = dir_ / "copy.stl";
        hexmap::io::write_stl(out, s);
        const TriangleSurface r = hexmap::io::read_surface(out);
        EXPECT_EQ(r.points, s.points);
        EXPECT_EQ(r.triangles, s.triangles);
    }
}

} // namespace
