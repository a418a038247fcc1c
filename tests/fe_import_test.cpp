// Finite-element readers of fe_import.h: every file hexmap writes reads back as written; files
// written by hand in other writers' styles read; meshio, an independent writer, gives files that
// read as the mesh they came from; and bad files fail with the file, the line and the problem.
#include "hexmap/io/fe_import.h"

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>

#include "fe_test_util.h"
#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/fe_export.h"
#include "hexmap/io/mesh_io.h"
#include "test_data.h"

namespace {

namespace fs = std::filesystem;
using hexmap::HexMesh;
using hexmap::IoError;
using hexmap::Vec3;

class FeImport : public ::testing::Test {
protected:
    void SetUp() override
    {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = fs::temp_directory_path() /
               ("hexmap_fe_import_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }

    fs::path write(const std::string& file, const std::string& text) const
    {
        const fs::path p = dir_ / file;
        std::ofstream(p, std::ios::binary) << text;
        return p;
    }
    fs::path dir_;
};

/// A 3 x 2 x 2 grid with coordinates that need every digit, in blocks 0 and 3.
HexMesh grid()
{
    const Vec3 lo(100.0 / 3, -2.0 / 7, 1.0 / 7);
    HexMesh m = hexmap::test::make_grid_mesh(3, 2, 2, lo, lo + Vec3(3, 2, 2));
    for (std::size_t e = 0; e < m.elements.size(); ++e)
        m.block_of.push_back(e % 3 < 2 ? 0 : 3);
    return m;
}

TEST_F(FeImport, EveryWrittenFormatReadsBackAsWritten)
{
    const HexMesh m = grid();
    for (const char* name : {"m.inp", "m.msh", "m.feb", "m.vtu"}) {
        const fs::path p = dir_ / name;
        hexmap::io::write_hex_mesh(p, m);
        const HexMesh r = hexmap::io::read_hex_mesh(p);
        ASSERT_EQ(r.points.size(), m.points.size()) << name;
        for (std::size_t i = 0; i < m.points.size(); ++i)
            EXPECT_LT((r.points[i] - m.points[i]).norm(), 1e-12) << name << " node " << i;
        EXPECT_EQ(r.elements, m.elements) << name;
        EXPECT_EQ(r.block_of, m.block_of) << name;
    }
}

TEST_F(FeImport, AMeshWithoutBlocksReadsBackWithoutBlocks)
{
    HexMesh m = grid();
    m.block_of.clear();
    for (const char* name : {"m.inp", "m.msh", "m.feb"}) {
        const fs::path p = dir_ / name;
        hexmap::io::write_hex_mesh(p, m);
        const HexMesh r = hexmap::io::read_hex_mesh(p);
        EXPECT_EQ(r.elements, m.elements) << name;
        EXPECT_TRUE(r.block_of.empty()) << name;
    }
}

TEST_F(FeImport, AbaqusDeckInAnotherWritersStyle)
{
    // Lower-case keywords, sparse ids, a continuation line, extra keywords with data, sets by
    // GENERATE and by list, a set of another name, and comments.
    const fs::path p = write("other.inp", R"(** written by hand
*Heading
two hexes
*Node, nset=all_nodes
 101, 0., 0., 0.
 102, 1., 0., 0.
 103, 1., 1., 0.
 104, 0., 1., 0.
 105, 0., 0., 1.
 106, 1., 0., 1.
 107, 1., 1., 1.
 108, 0., 1., 1.
 109, 0., 0., 2.
 110, 1., 0., 2.
 111, 1., 1., 2.
 112, 0., 1., 2.
*Element, type=c3d8r, elset=bone
 7, 101, 102, 103, 104,
    105, 106, 107, 108
*Element, type=S4R, elset=skin
 20, 101, 102, 103, 104
*Element,
  type="C3D8I", elset="BLOCK_4"
 9, 105, 106, 107, 108, 109, 110, 111, 112
*Elset, elset=Block_2, generate
 7, 7, 1
*Elset, elset=Block_8, generate
 -9223372036854775807, 9223372036854775806, 9223372036854775806
*Elset, elset=cortex
 7, 9
*Material, name=bone
*Elastic
 17000., 0.3
)");
    const HexMesh r = hexmap::io::read_hex_mesh(p);
    ASSERT_EQ(r.points.size(), 12u);
    ASSERT_EQ(r.elements.size(), 2u);
    EXPECT_EQ(r.elements[0], (hexmap::Hex{0, 1, 2, 3, 4, 5, 6, 7}));
    EXPECT_EQ(r.elements[1], (hexmap::Hex{4, 5, 6, 7, 8, 9, 10, 11}));
    // Block 2 by GENERATE; block 4 from the ELSET of its *ELEMENT line (a keyword line going on
    // on the next, with quoted values); the huge range of BLOCK_8 holds neither id; the S4R
    // shell element is skipped.
    EXPECT_EQ(r.block_of, (std::vector<int>{2, 4}));
    EXPECT_EQ(r.points[10], Vec3(1, 1, 2));
    for (const hexmap::Hex& h : r.elements)
        EXPECT_NEAR(hexmap::hex_scaled_jacobian(hexmap::hex::corners_of(r.points, h)), 1.0, 1e-12);
}

TEST_F(FeImport, GmshFileWithBoundaryEntitiesAndFewerTags)
{
    // Points, lines and quadrangles of the boundary are skipped; physical tags 4 and 1 are named
    // BLOCK_3 and BLOCK_0.
    const fs::path p = write("other.msh", R"($MeshFormat
2.2 0 8
$EndMeshFormat
$PhysicalNames
3
2 7 "skin"
3 4 "BLOCK_3"
3 1 "BLOCK_0"
$EndPhysicalNames
$Nodes
12
11 0 0 0
12 1 0 0
13 1 1 0
14 0 1 0
15 0 0 1
16 1 0 1
17 1 1 1
18 0 1 1
19 0 0 2
20 1 0 2
21 1 1 2
22 0 1 2
$EndNodes
$Elements
5
1 15 2 0 1 11
2 1 2 0 1 11 12
3 3 2 0 1 11 12 13 14
4 5 2 4 1 11 12 13 14 15 16 17 18
5 5 3 1 1 0 15 16 17 18 19 20 21 22
$EndElements
$NodeData
1
"temperature"
1
0.0
3
0
1
1
11 37.0
$EndNodeData
)");
    const HexMesh r = hexmap::io::read_hex_mesh(p);
    ASSERT_EQ(r.points.size(), 12u);
    ASSERT_EQ(r.elements.size(), 2u);
    EXPECT_EQ(r.elements[1], (hexmap::Hex{4, 5, 6, 7, 8, 9, 10, 11}));
    EXPECT_EQ(r.block_of, (std::vector<int>{3, 0}));
}

TEST_F(FeImport, FebioFileInTheOlderGeometryStyle)
{
    const fs::path p = write("other.feb", R"(<?xml version="1.0" encoding="ISO-8859-1"?>
<febio_spec version="2.5">
  <!-- <Elements type="tet4"> in a comment is not read -->
  <Geometry>
    <Nodes>
      <node id="1"> 0, 0, 0</node>
      <node id="2"> 1, 0, 0</node>
      <node id="3"> 1, 1, 0</node>
      <node id="4"> 0, 1, 0</node>
      <node id="5"> 0, 0, 1</node>
      <node id="6"> 1, 0, 1</node>
      <node id="7"> 1, 1, 1</node>
      <node id="8"> 0, 1, 1</node>
    </Nodes>
    <Elements type="hex8" mat="1" elset="bone">
      <elem id="4">1,2,3,4,5,6,7,8</elem>
    </Elements>
    <ElementSet name="Block_6">
      <elem id="4"/>
    </ElementSet>
  </Geometry>
</febio_spec>
)");
    const HexMesh r = hexmap::io::read_hex_mesh(p);
    ASSERT_EQ(r.points.size(), 8u);
    ASSERT_EQ(r.elements.size(), 1u);
    EXPECT_EQ(r.elements[0], (hexmap::Hex{0, 1, 2, 3, 4, 5, 6, 7}));
    EXPECT_EQ(r.block_of, (std::vector<int>{6}));
}

TEST_F(FeImport, FebioFilesOfVersions3And1)
{
    const std::string nodes = R"(<Nodes><node id="1">0,0,0</node><node id="2">1,0,0</node><node id="3">1,1,0</node>
<node id="4">0,1,0</node><node id="5">0,0,1</node><node id="6">1,0,1</node><node id="7">1,1,1</node>
<node id="8">0,1,1</node></Nodes>)";
    const HexMesh v3 = hexmap::io::read_hex_mesh(write(
        "v3.feb", "<febio_spec version=\"3.0\"><Mesh>" + nodes +
                      R"(<Elements type="hex8" name="p"><elem id="1">1,2,3,4,5,6,7,8</elem></Elements>
<ElementSet name="BLOCK_2"><e id="1"/></ElementSet></Mesh></febio_spec>)"));
    EXPECT_EQ(v3.block_of, (std::vector<int>{2}));
    // Version 1: no type on <Elements>, each element named by its type.
    const HexMesh v1 = hexmap::io::read_hex_mesh(write(
        "v1.feb", "<febio_spec version=\"1.2\"><Geometry>" + nodes +
                      R"(<Elements><hex8 id="1" mat="1">1,2,3,4,5,6,7,8</hex8></Elements></Geometry></febio_spec>)"));
    ASSERT_EQ(v1.elements.size(), 1u);
    EXPECT_EQ(v1.elements[0], (hexmap::Hex{0, 1, 2, 3, 4, 5, 6, 7}));
    EXPECT_THROW((void)hexmap::io::read_hex_mesh(write(
                     "v1tet.feb", "<febio_spec version=\"1.2\"><Geometry>" + nodes +
                                      R"(<Elements><tet4 id="1">1,2,3,4</tet4></Elements></Geometry></febio_spec>)")),
                 IoError);
}

TEST_F(FeImport, BadFilesNameTheFileTheLineAndTheProblem)
{
    const std::string node8 = "1, 0, 0, 0\n2, 1, 0, 0\n3, 1, 1, 0\n4, 0, 1, 0\n"
                              "5, 0, 0, 1\n6, 1, 0, 1\n7, 1, 1, 1\n8, 0, 1, 1\n";
    const std::string gnodes = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n8\n1 0 0 0\n2 1 0 0\n3 1 1 0\n"
                               "4 0 1 0\n5 0 0 1\n6 1 0 1\n7 1 1 1\n8 0 1 1\n$EndNodes\n";
    struct Case {
        const char* name;
        std::string file, text;
        std::vector<std::string> message;
    };
    const std::vector<Case> cases{
        {"abaqus_tetrahedra", "tet.inp", "*NODE\n" + node8 + "*ELEMENT, TYPE=C3D4\n1, 1, 2, 3, 5\n",
         {"tet.inp", "line 10", "C3D4", "not an 8-node hexahedron"}},
        {"abaqus_missing_node", "miss.inp", "*NODE\n" + node8 + "*ELEMENT, TYPE=C3D8\n1, 1, 2, 3, 4, 5, 6, 7, 99\n",
         {"miss.inp", "line 11", "element 1 refers to node 99"}},
        {"abaqus_short_element", "short.inp", "*NODE\n" + node8 + "*ELEMENT, TYPE=C3D8\n1, 1, 2, 3, 4\n2, 5, 6\n",
         {"short.inp", "line 11", "element 1 has 4 nodes, 8 expected"}},
        {"abaqus_repeated_node", "twice.inp", "*NODE\n" + node8 + "3, 5, 5, 5\n*ELEMENT, TYPE=C3D8\n1, 1, 2, 3, 4, 5, 6, 7, 8\n",
         {"twice.inp", "line 10", "node 3 is defined twice"}},
        {"abaqus_part", "part.inp", "*PART, NAME=BONE\n*NODE\n" + node8, {"part.inp", "line 1", "flat input file"}},
        {"abaqus_no_element", "nodes.inp", "*NODE\n" + node8, {"nodes.inp", "no 8-node hexahedron"}},
        {"abaqus_bad_coordinate", "coord.inp", "*NODE\n1, 0, zero, 0\n", {"coord.inp", "line 2", "coordinate expected"}},
        {"gmsh_version_4", "v4.msh", "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n", {"v4.msh", "4.1", "version 2.2"}},
        {"gmsh_binary", "bin.msh", "$MeshFormat\n2.2 1 8\n$EndMeshFormat\n", {"bin.msh", "binary"}},
        {"gmsh_tetrahedron", "tet.msh", gnodes + "$Elements\n1\n1 4 2 1 1 1 2 3 5\n$EndElements\n",
         {"tet.msh", "line 17", "Gmsh type 4", "not an 8-node hexahedron"}},
        {"gmsh_truncated", "cut.msh", gnodes + "$Elements\n1\n1 5 2 1 1 1 2 3 4",
         {"cut.msh", "unexpected end of file", "node id"}},
        {"gmsh_no_format", "bare.msh", "$Nodes\n0\n$EndNodes\n", {"bare.msh", "$Nodes before $MeshFormat"}},
        {"febio_tetrahedra", "tet.feb", "<febio_spec><Mesh><Elements type=\"tet4\">\n</Elements></Mesh></febio_spec>",
         {"tet.feb", "line 1", "tet4", "hex8"}},
        {"febio_short_element", "short.feb",
         "<febio_spec>\n<Nodes><node id=\"1\">0,0,0</node></Nodes>\n<Elements type=\"hex8\">\n<elem id=\"3\">1,1,1</elem>\n</Elements></febio_spec>",
         {"short.feb", "line 4", "element '3' has 3 nodes, 8 expected"}},
        {"abaqus_generated_nodes", "ngen.inp", "*NODE\n1, 0, 0, 0\n2, 4, 0, 0\n*NGEN\n1, 2, 1\n",
         {"ngen.inp", "line 4", "*NGEN", "not supported"}},
        {"abaqus_generate_backwards", "gen.inp", "*ELSET, ELSET=BLOCK_1, GENERATE\n9, 1, 1\n",
         {"gen.inp", "line 2", "GENERATE range 9, 1, 1 is not usable"}},
        {"gmsh_high_order_tetrahedron", "tet2.msh", gnodes + "$Elements\n1\n1 71 2 1 1 1 2 3 5\n$EndElements\n",
         {"tet2.msh", "Gmsh type 71"}},
        {"febio_not_febio", "x.feb", "<html></html>", {"x.feb", "not an FEBio file"}},
        {"unknown_extension", "m.dat", "", {"m.dat", ".dat"}},
    };
    for (const Case& c : cases) {
        const fs::path p = write(c.file, c.text);
        try {
            (void)hexmap::io::read_fe_mesh(p);
            ADD_FAILURE() << c.name << ": no error";
        } catch (const IoError& e) {
            const std::string what = e.what();
            for (const std::string& part : c.message)
                EXPECT_NE(what.find(part), std::string::npos) << c.name << ": \"" << part << "\" not in: " << what;
        }
    }
}

// meshio, an independent writer, turns IA-FEMesh's FullMesh.vtk into Abaqus and Gmsh 2.2
// files; hexmap reads them as the same mesh (same nodes, elements and scaled Jacobians).
TEST_F(FeImport, FilesWrittenByMeshioReadAsTheMeshTheyCameFrom)
{
    HEXMAP_REQUIRE_SHARED(full, "phalanx/iafemesh_reference/FullMesh.vtk");
    int status = 0;
    const std::string probe = hexmap::test::run_command("/usr/bin/python3 -c 'import meshio' 2>&1", status);
    if (status != 0)
        GTEST_SKIP() << "python3-meshio is not importable (" << probe << "): skipped";
    const HexMesh original = hexmap::io::read_hex_mesh(full);
    const hexmap::QualitySummary q0 = hexmap::summarize_quality(original);
    for (const auto& [file, format] : {std::pair{"full.inp", "abaqus"}, std::pair{"full.msh", "gmsh22"}}) {
        const fs::path out = dir_ / file;
        const std::string log = hexmap::test::run_command(
            "/usr/bin/python3 -c \"import sys, meshio; m = meshio.read(sys.argv[1]); "
            "meshio.write(sys.argv[2], m, file_format=sys.argv[3]" +
                std::string(std::string(format) == "gmsh22" ? ", binary=False" : "") + ")\" '" + full.string() + "' '" +
                out.string() + "' " + format + " 2>&1",
            status);
        ASSERT_EQ(status, 0) << log;
        const HexMesh r = hexmap::io::read_hex_mesh(out);
        ASSERT_EQ(r.points.size(), original.points.size()) << file;
        ASSERT_EQ(r.elements, original.elements) << file;
        double worst = 0;
        for (std::size_t i = 0; i < r.points.size(); ++i)
            worst = std::max(worst, (r.points[i] - original.points[i]).norm());
        // FullMesh.vtk stores float32; meshio writes them with about 7 significant digits
        // (coordinates up to ~110 mm).
        EXPECT_LT(worst, 2e-5) << file;
        const hexmap::QualitySummary q = hexmap::summarize_quality(r);
        EXPECT_EQ(q.sj_nonpositive.count, q0.sj_nonpositive.count) << file;
        EXPECT_NEAR(q.min_scaled_jacobian, q0.min_scaled_jacobian, 1e-4) << file;
        EXPECT_NEAR(q.mean_scaled_jacobian, q0.mean_scaled_jacobian, 1e-5) << file;
    }
}

} // namespace
