// Finite-element writers of fe_export.h: boundary faces, the Abaqus face labels, the text of each
// format parsed back (counts, node order, sets, face labels, orientation), meshio read-back, and
// failures that leave no file behind.
#include "hexmap/io/fe_export.h"
#include "hexmap/io/mesh_io.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>

#include "fe_test_util.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/fe_export_detail.h"

namespace {

namespace fs = std::filesystem;
using hexmap::HexMesh;
using hexmap::IoError;
using hexmap::Vec3;
using hexmap::io::FeExportOptions;
using NodeSet = std::set<long long>;

/// Abaqus C3D8 faces, 1-based element nodes, from the Abaqus element library: S1 = 1-2-3-4,
/// S2 = 5-8-7-6, S3 = 1-5-6-2, S4 = 2-6-7-3, S5 = 3-7-8-4, S6 = 4-8-5-1.
const std::map<std::string, std::array<int, 4>> abaqus_face_nodes{
    {"S1", {1, 2, 3, 4}}, {"S2", {5, 8, 7, 6}}, {"S3", {1, 5, 6, 2}},
    {"S4", {2, 6, 7, 3}}, {"S5", {3, 7, 8, 4}}, {"S6", {4, 8, 5, 1}},
};

const Vec3 grid_lo(100.0 / 3, -2.0 / 7, 1.0 / 7);

/// A 3 x 2 x 2 grid of unit hexes whose coordinates need 16-17 significant digits, in two
/// blocks: id 0 for x < lo.x + 2 (8 elements), id 3 for the rest (4 elements).
HexMesh small_mesh()
{
    HexMesh m = hexmap::test::make_grid_mesh(3, 2, 2, grid_lo, grid_lo + Vec3(3, 2, 2));
    for (std::size_t e = 0; e < m.elements.size(); ++e)
        m.block_of.push_back(e % 3 < 2 ? 0 : 3);
    return m;
}

/// 1-based node ids of the faces on the boundary of the grid's box, found from the geometry.
std::set<NodeSet> geometric_boundary_faces(const HexMesh& m, const std::map<long long, Vec3>& nodes)
{
    const hexmap::BoundingBox box = hexmap::bounding_box(m.points);
    std::set<NodeSet> out;
    for (const auto& h : m.elements) {
        for (const auto& f : abaqus_face_nodes) {
            NodeSet s;
            for (int k : f.second)
                s.insert(h[static_cast<std::size_t>(k - 1)] + 1);
            for (int axis = 0; axis < 3; ++axis)
                for (double plane : {box.min[axis], box.max[axis]}) {
                    bool all = true;
                    for (long long id : s)
                        all = all && std::abs(nodes.at(id)[axis] - plane) < 1e-9;
                    if (all)
                        out.insert(s);
                }
        }
    }
    return out;
}

std::map<long long, Vec3> nodes_of(const HexMesh& m)
{
    std::map<long long, Vec3> n;
    for (std::size_t i = 0; i < m.points.size(); ++i)
        n[static_cast<long long>(i) + 1] = m.points[i];
    return n;
}

std::string trim(const std::string& s)
{
    const auto a = s.find_first_not_of(" \t\r");
    if (a == std::string::npos)
        return {};
    return s.substr(a, s.find_last_not_of(" \t\r") - a + 1);
}

std::vector<std::string> split(const std::string& s, char sep)
{
    std::vector<std::string> out;
    std::stringstream in(s);
    std::string item;
    while (std::getline(in, item, sep))
        out.push_back(trim(item));
    return out;
}

std::string slurp(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::vector<std::string> lines_of(const std::string& text)
{
    std::vector<std::string> out;
    std::stringstream in(text);
    std::string line;
    while (std::getline(in, line))
        out.push_back(line);
    return out;
}

/// What the test reads back from an Abaqus deck.
struct InpDeck {
    std::vector<std::string> keywords; ///< keyword lines, in order
    std::map<long long, Vec3> nodes;
    std::map<long long, std::array<long long, 8>> elements;
    std::string element_type;
    std::map<std::string, std::vector<long long>> elsets, nsets;
    std::vector<std::pair<long long, std::string>> surface; ///< (element, label)
    std::size_t max_entries = 0;                            ///< most entries on a data line
    std::size_t max_length = 0;                             ///< longest data line
};

/// A small Abaqus keyword reader for the subset the writer emits.
InpDeck parse_inp(const std::string& text)
{
    InpDeck d;
    std::string keyword;
    std::map<std::string, std::string> params;
    for (const std::string& raw : lines_of(text)) {
        const std::string line = trim(raw);
        if (line.empty() || line.rfind("**", 0) == 0)
            continue;
        if (line[0] == '*') {
            d.keywords.push_back(line);
            const auto parts = split(line.substr(1), ',');
            keyword = parts[0];
            params.clear();
            for (std::size_t i = 1; i < parts.size(); ++i) {
                const auto eq = parts[i].find('=');
                params[parts[i].substr(0, eq)] = eq == std::string::npos ? "" : parts[i].substr(eq + 1);
            }
            if (keyword == "ELEMENT")
                d.element_type = params["TYPE"];
            continue;
        }
        const auto f = split(line, ',');
        if (keyword == "HEADING")
            continue;
        d.max_entries = std::max(d.max_entries, f.size());
        d.max_length = std::max(d.max_length, raw.size());
        if (keyword == "NODE") {
            EXPECT_EQ(f.size(), 4u) << line;
            d.nodes[std::stoll(f[0])] = Vec3(std::strtod(f[1].c_str(), nullptr), std::strtod(f[2].c_str(), nullptr),
                                             std::strtod(f[3].c_str(), nullptr));
        } else if (keyword == "ELEMENT") {
            EXPECT_EQ(f.size(), 9u) << line;
            std::array<long long, 8> h{};
            for (std::size_t k = 0; k < 8; ++k)
                h[k] = std::stoll(f[k + 1]);
            d.elements[std::stoll(f[0])] = h;
        } else if (keyword == "ELSET" || keyword == "NSET") {
            auto& set = keyword == "ELSET" ? d.elsets[params["ELSET"]] : d.nsets[params["NSET"]];
            if (params.count("GENERATE")) {
                for (long long i = std::stoll(f[0]); i <= std::stoll(f[1]); i += std::stoll(f[2]))
                    set.push_back(i);
            } else {
                for (const auto& s : f)
                    set.push_back(std::stoll(s));
            }
        } else if (keyword == "SURFACE") {
            EXPECT_EQ(params["TYPE"], "ELEMENT");
            EXPECT_EQ(params["NAME"], "OUTER");
            EXPECT_EQ(f.size(), 2u) << line;
            d.surface.emplace_back(std::stoll(f[0]), f[1]);
        } else {
            ADD_FAILURE() << "data line under unexpected keyword " << keyword << ": " << line;
        }
    }
    return d;
}

/// Isoparametric volumes of the elements read back from a file.
template <class Elements>
std::vector<double> volumes(const std::map<long long, Vec3>& nodes, const Elements& elements)
{
    std::vector<double> v;
    for (const auto& [id, h] : elements) {
        std::array<Vec3, 8> x;
        for (std::size_t k = 0; k < 8; ++k)
            x[k] = nodes.at(h[k]);
        v.push_back(hexmap::test::isoparametric_volume(x));
    }
    return v;
}

/// What the test reads back from an FEBio file.
struct FebFile {
    std::map<long long, Vec3> nodes;
    std::map<long long, std::array<long long, 8>> elements;
    std::vector<std::array<long long, 4>> quads;
    std::map<std::string, std::vector<long long>> element_sets;
    std::vector<long long> surface_nodes;
    std::string elements_tag, nodes_tag, surface_tag;
};

std::vector<long long> id_list(const std::string& s)
{
    std::vector<long long> out;
    for (const auto& t : split(s, ','))
        if (!t.empty())
            out.push_back(std::stoll(t));
    return out;
}

FebFile parse_feb(const std::string& text)
{
    FebFile f;
    const std::regex node(R"re(<node id="(\d+)">([^<]*)</node>)re");
    const std::regex elem(R"re(<elem id="(\d+)">([^<]*)</elem>)re");
    const std::regex quad(R"re(<quad4 id="(\d+)">([^<]*)</quad4>)re");
    const std::regex elset(R"re(<ElementSet name="([^"]*)">([^<]*)</ElementSet>)re");
    const std::regex nodeset(R"re(<NodeSet name="surface">([^<]*)</NodeSet>)re");
    const std::regex elements(R"re(<Elements [^>]*>)re"), nodes(R"re(<Nodes [^>]*>)re"), surface(R"re(<Surface [^>]*>)re");
    std::smatch m;
    for (const std::string& line : lines_of(text)) {
        if (std::regex_search(line, m, node)) {
            const auto c = split(m[2], ',');
            EXPECT_EQ(c.size(), 3u) << line;
            f.nodes[std::stoll(m[1])] = Vec3(std::strtod(c[0].c_str(), nullptr), std::strtod(c[1].c_str(), nullptr),
                                             std::strtod(c[2].c_str(), nullptr));
        } else if (std::regex_search(line, m, elem)) {
            const auto ids = id_list(m[2]);
            EXPECT_EQ(ids.size(), 8u) << line;
            std::array<long long, 8> h{};
            std::copy_n(ids.begin(), std::min<std::size_t>(8, ids.size()), h.begin());
            f.elements[std::stoll(m[1])] = h;
        } else if (std::regex_search(line, m, quad)) {
            const auto ids = id_list(m[2]);
            EXPECT_EQ(ids.size(), 4u) << line;
            EXPECT_EQ(std::stoll(m[1]), static_cast<long long>(f.quads.size()) + 1);
            std::array<long long, 4> q{};
            std::copy_n(ids.begin(), std::min<std::size_t>(4, ids.size()), q.begin());
            f.quads.push_back(q);
        } else if (std::regex_search(line, m, elset)) {
            f.element_sets[m[1]] = id_list(m[2]);
        } else if (std::regex_search(line, m, nodeset)) {
            f.surface_nodes = id_list(m[1]);
        } else if (std::regex_search(line, m, elements)) {
            f.elements_tag = m[0];
        } else if (std::regex_search(line, m, nodes)) {
            f.nodes_tag = m[0];
        } else if (std::regex_search(line, m, surface)) {
            f.surface_tag = m[0];
        }
    }
    return f;
}

/// What the test reads back from a Gmsh 2.2 file.
struct MshFile {
    std::string format;
    std::map<int, std::string> physical_names;
    std::map<long long, Vec3> nodes;
    std::map<long long, std::array<long long, 8>> elements;
    std::map<long long, std::pair<long long, long long>> tags; ///< (physical, elementary)
    std::set<long long> types;
};

MshFile parse_msh(const std::string& text)
{
    MshFile f;
    std::stringstream in(text);
    std::string tok;
    while (in >> tok) {
        if (tok == "$MeshFormat") {
            std::string a, b, c;
            in >> a >> b >> c;
            f.format = a + " " + b + " " + c;
        } else if (tok == "$PhysicalNames") {
            int n = 0;
            in >> n;
            for (int i = 0; i < n; ++i) {
                int dim = 0, tag = 0;
                std::string name;
                in >> dim >> tag >> name;
                EXPECT_EQ(dim, 3);
                f.physical_names[tag] = name;
            }
        } else if (tok == "$Nodes") {
            long long n = 0;
            in >> n;
            for (long long i = 0; i < n; ++i) {
                long long id = 0;
                Vec3 p;
                in >> id >> p[0] >> p[1] >> p[2];
                f.nodes[id] = p;
            }
        } else if (tok == "$Elements") {
            long long n = 0;
            in >> n;
            for (long long i = 0; i < n; ++i) {
                long long id = 0, type = 0, ntags = 0, phys = 0, elem = 0;
                in >> id >> type >> ntags;
                EXPECT_EQ(ntags, 2);
                in >> phys >> elem;
                f.types.insert(type);
                std::array<long long, 8> h{};
                for (auto& v : h)
                    in >> v;
                f.elements[id] = h;
                f.tags[id] = {phys, elem};
            }
        }
    }
    EXPECT_FALSE(in.bad());
    return f;
}

/// A fresh temporary directory per test, removed afterwards.
class FeExport : public ::testing::Test {
protected:
    void SetUp() override
    {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = fs::temp_directory_path() /
               ("hexmap_fe_test_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }

    [[nodiscard]] std::size_t files_in_dir() const
    {
        return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()));
    }
    fs::path dir_;
};

// ------------------------------------------------------------------ boundary faces and labels

TEST_F(FeExport, BoundaryFacesOfOneHexAreItsSixFaces)
{
    const HexMesh m = hexmap::test::make_grid_mesh(1, 1, 1, Vec3::Zero(), Vec3::Ones());
    const auto f = hexmap::io::boundary_faces(m);
    ASSERT_EQ(f.size(), 6u);
    for (int k = 0; k < 6; ++k)
        EXPECT_EQ(f[static_cast<std::size_t>(k)], std::make_pair(0, k));
}

TEST_F(FeExport, BoundaryFacesOfGridExcludeSharedFaces)
{
    const HexMesh m = small_mesh();
    const auto f = hexmap::io::boundary_faces(m);
    EXPECT_EQ(f.size(), 2u * (3 * 2 + 3 * 2 + 2 * 2));
    EXPECT_TRUE(std::is_sorted(f.begin(), f.end()));
    std::set<NodeSet> got;
    for (const auto& [e, k] : f) {
        NodeSet s;
        for (int c : hexmap::hex::faces[static_cast<std::size_t>(k)])
            s.insert(m.elements[static_cast<std::size_t>(e)][static_cast<std::size_t>(c)] + 1);
        got.insert(s);
    }
    EXPECT_EQ(got, geometric_boundary_faces(m, nodes_of(m)));

    HexMesh bad = m;
    bad.elements[4][2] = 1000;
    EXPECT_THROW(hexmap::io::boundary_faces(bad), hexmap::InvalidInput);
}

TEST_F(FeExport, AbaqusFaceLabelsMatchTheC3D8NodeSets)
{
    // r = 0, r = 1, s = 0, s = 1, t = 0, t = 1 are S6, S4, S3, S5, S1, S2.
    const std::array<int, 6> expected{6, 4, 3, 5, 1, 2};
    for (int f = 0; f < 6; ++f) {
        const int label = hexmap::io::abaqus_face_label(f);
        EXPECT_EQ(label, expected[static_cast<std::size_t>(f)]) << "face " << f;
        std::set<int> ours, theirs;
        for (int k : hexmap::hex::faces[static_cast<std::size_t>(f)])
            ours.insert(k + 1);
        std::string key = "S";
        key += std::to_string(label);
        for (int k : abaqus_face_nodes.at(key))
            theirs.insert(k);
        EXPECT_EQ(ours, theirs) << "face " << f;
    }
    EXPECT_THROW(hexmap::io::abaqus_face_label(6), hexmap::InvalidInput);
    EXPECT_THROW(hexmap::io::abaqus_face_label(-1), hexmap::InvalidInput);
}

// ------------------------------------------------------------------ Abaqus

TEST_F(FeExport, AbaqusDeckHasNodesElementsSetsAndOuterSurface)
{
    const HexMesh m = small_mesh();
    const fs::path p = dir_ / "grid.inp";
    hexmap::io::write_abaqus(p, m);
    const std::string text = slurp(p);
    ASSERT_EQ(text.rfind("*HEADING\n", 0), 0u);
    EXPECT_NE(text.find("units: mm"), std::string::npos);
    EXPECT_EQ(text.find("*MATERIAL"), std::string::npos);
    EXPECT_EQ(text.find("*STEP"), std::string::npos);
    EXPECT_EQ(text.find("*PART"), std::string::npos);

    const InpDeck d = parse_inp(text);
    EXPECT_EQ(d.element_type, "C3D8");
    ASSERT_EQ(d.nodes.size(), m.points.size());
    for (std::size_t i = 0; i < m.points.size(); ++i) // full precision: exactly the same doubles
        EXPECT_EQ(d.nodes.at(static_cast<long long>(i) + 1), m.points[i]) << "node " << i + 1;
    ASSERT_EQ(d.elements.size(), m.elements.size());
    for (std::size_t e = 0; e < m.elements.size(); ++e)
        for (std::size_t k = 0; k < 8; ++k)
            EXPECT_EQ(d.elements.at(static_cast<long long>(e) + 1)[k], m.elements[e][k] + 1);

    std::vector<long long> all(m.elements.size()), b0, b3;
    for (std::size_t e = 0; e < m.elements.size(); ++e) {
        all[e] = static_cast<long long>(e) + 1;
        (m.block_of[e] == 0 ? b0 : b3).push_back(static_cast<long long>(e) + 1);
    }
    EXPECT_EQ(d.elsets.at("ALL"), all);
    EXPECT_EQ(d.elsets.at("BLOCK_0"), b0);
    EXPECT_EQ(d.elsets.at("BLOCK_3"), b3);
    EXPECT_EQ(d.elsets.size(), 3u);
    EXPECT_EQ(b0.size(), 8u);

    // Every node but the two inside the 3 x 2 x 2 grid is on the surface.
    const auto& surface = d.nsets.at("SURFACE");
    EXPECT_EQ(surface.size(), m.points.size() - 2);
    EXPECT_TRUE(std::is_sorted(surface.begin(), surface.end()));
    const auto on_boundary = [&](long long id) {
        const Vec3& q = d.nodes.at(id);
        const hexmap::BoundingBox box = hexmap::bounding_box(m.points);
        return ((q - box.min).cwiseAbs().minCoeff() < 1e-9) || ((q - box.max).cwiseAbs().minCoeff() < 1e-9);
    };
    for (long long id : surface)
        EXPECT_TRUE(on_boundary(id)) << "node " << id;

    // Each *SURFACE entry, looked up in its element with Abaqus's face table, is a boundary face,
    // and every boundary face is listed once.
    std::set<NodeSet> listed;
    for (const auto& [e, label] : d.surface) {
        ASSERT_TRUE(abaqus_face_nodes.count(label)) << label;
        NodeSet s;
        for (int k : abaqus_face_nodes.at(label))
            s.insert(d.elements.at(e)[static_cast<std::size_t>(k - 1)]);
        EXPECT_TRUE(listed.insert(s).second) << "face listed twice: element " << e << ", " << label;
    }
    EXPECT_EQ(d.surface.size(), 32u);
    EXPECT_EQ(listed, geometric_boundary_faces(m, d.nodes));

    EXPECT_LE(d.max_entries, 16u);
    EXPECT_LE(d.max_length, 132u);
    for (double v : volumes(d.nodes, d.elements))
        EXPECT_NEAR(v, 1.0, 1e-12);
}

TEST_F(FeExport, AbaqusReducedIntegrationAndLongSetsWrapAtSixteen)
{
    HexMesh m = hexmap::test::make_grid_mesh(10, 4, 3, Vec3::Zero(), Vec3(10, 4, 3));
    FeExportOptions o;
    o.reduced_integration = true;
    o.part_name = "Femur_2";
    const fs::path p = dir_ / "long.inp";
    hexmap::io::write_abaqus(p, m, o);
    const std::string text = slurp(p);
    EXPECT_NE(text.find("\nFemur_2: "), std::string::npos);
    const InpDeck d = parse_inp(text);
    EXPECT_EQ(d.element_type, "C3D8R");
    EXPECT_EQ(d.max_entries, 16u);
    EXPECT_EQ(d.nsets.at("SURFACE").size(), m.points.size() - 9 * 3 * 2);
    EXPECT_EQ(d.elsets.count("BLOCK_0"), 0u); // no block_of, no block sets
    EXPECT_EQ(d.surface.size(), 2u * (10 * 4 + 10 * 3 + 4 * 3));
}

TEST_F(FeExport, AbaqusCoordinatesFitCalculixFields)
{
    for (double v : {1.2345678901234567e-05, -1.2345678901234567e-05, -9.876543210987654e-300, 1e300,
                     33.333333333333336, -0.2857142857142857, 0.0, -0.0, 123456789.12345679, -1234.5678901234567}) {
        std::string s;
        hexmap::io::fe_detail::append_real_within(s, v, 20);
        EXPECT_LE(s.size(), 20u) << s;
        const double back = std::strtod(s.c_str(), nullptr);
        EXPECT_LE(std::abs(back - v), 1e-12 * std::abs(v)) << s;
        std::string shortest;
        hexmap::io::fe_detail::append_real(shortest, v);
        if (shortest.size() <= 20) {
            EXPECT_EQ(s, shortest);
        }
        EXPECT_EQ(std::strtod(shortest.c_str(), nullptr), v) << shortest;
    }
}

TEST_F(FeExport, AbaqusSurfaceNodesFromOptions)
{
    const HexMesh m = small_mesh();
    FeExportOptions o;
    o.surface_nodes.assign(m.points.size(), 0);
    std::vector<long long> bottom;
    for (std::size_t i = 0; i < m.points.size(); ++i)
        if (m.points[i].z() == grid_lo.z()) {
            o.surface_nodes[i] = 1;
            bottom.push_back(static_cast<long long>(i) + 1);
        }
    const fs::path p = dir_ / "s.inp";
    hexmap::io::write_abaqus(p, m, o);
    EXPECT_EQ(parse_inp(slurp(p)).nsets.at("SURFACE"), bottom);
    EXPECT_EQ(bottom.size(), 12u);
}

// ------------------------------------------------------------------ FEBio

TEST_F(FeExport, FebioFileHasMeshSetsAndOutwardSurface)
{
    const HexMesh m = small_mesh();
    const fs::path p = dir_ / "grid.feb";
    hexmap::io::write_febio(p, m);
    const std::string text = slurp(p);
    EXPECT_EQ(text.rfind("<?xml", 0), 0u);
    EXPECT_NE(text.find("<febio_spec version=\"4.0\">"), std::string::npos);
    EXPECT_NE(text.find("</Mesh>\n</febio_spec>\n"), std::string::npos);

    const FebFile f = parse_feb(text);
    EXPECT_EQ(f.nodes_tag, "<Nodes name=\"AllNodes\">");
    EXPECT_EQ(f.elements_tag, "<Elements type=\"hex8\" name=\"Part1\">");
    EXPECT_EQ(f.surface_tag, "<Surface name=\"outer\">");
    ASSERT_EQ(f.nodes.size(), m.points.size());
    for (std::size_t i = 0; i < m.points.size(); ++i)
        EXPECT_EQ(f.nodes.at(static_cast<long long>(i) + 1), m.points[i]);
    ASSERT_EQ(f.elements.size(), m.elements.size());
    for (std::size_t e = 0; e < m.elements.size(); ++e)
        for (std::size_t k = 0; k < 8; ++k)
            EXPECT_EQ(f.elements.at(static_cast<long long>(e) + 1)[k], m.elements[e][k] + 1);
    for (double v : volumes(f.nodes, f.elements))
        EXPECT_NEAR(v, 1.0, 1e-12);

    EXPECT_EQ(f.element_sets.size(), 2u);
    EXPECT_EQ(f.element_sets.at("BLOCK_0").size(), 8u);
    EXPECT_EQ(f.element_sets.at("BLOCK_3"), (std::vector<long long>{3, 6, 9, 12}));
    EXPECT_EQ(f.surface_nodes.size(), m.points.size() - 2);

    // The grid is convex: an outward facet normal points away from its centre.
    ASSERT_EQ(f.quads.size(), 32u);
    const Vec3 centre = hexmap::bounding_box(m.points).center();
    std::set<NodeSet> listed;
    for (const auto& q : f.quads) {
        const Vec3 a = f.nodes.at(q[0]), b = f.nodes.at(q[1]), c = f.nodes.at(q[2]), d = f.nodes.at(q[3]);
        const Vec3 n = (c - a).cross(d - b);
        EXPECT_GT(n.dot(0.25 * (a + b + c + d) - centre), 0.0);
        listed.insert(NodeSet(q.begin(), q.end()));
    }
    EXPECT_EQ(listed, geometric_boundary_faces(m, f.nodes));

    int status = 0;
    const std::string out = hexmap::test::run_command(
        "/usr/bin/python3 -c \"import sys, xml.etree.ElementTree as E; r = E.parse(sys.argv[1]).getroot(); "
        "print(r.tag, r.get('version'), len(r.find('Mesh').find('Nodes')), len(r.find('Mesh').find('Elements')))\" '" +
            p.string() + "' 2>&1",
        status);
    if (status == 0)
        EXPECT_EQ(out, "febio_spec 4.0 36 12\n");
    else
        std::cout << "[ NOTE     ] python3 unavailable, FEBio XML not checked by a parser: " << out;
}

// ------------------------------------------------------------------ Gmsh

TEST_F(FeExport, GmshFileHasHexesWithBlockTags)
{
    const HexMesh m = small_mesh();
    const fs::path p = dir_ / "grid.msh";
    hexmap::io::write_gmsh(p, m);
    const MshFile f = parse_msh(slurp(p));
    EXPECT_EQ(f.format, "2.2 0 8");
    EXPECT_EQ(f.physical_names, (std::map<int, std::string>{{1, "\"BLOCK_0\""}, {4, "\"BLOCK_3\""}}));
    ASSERT_EQ(f.nodes.size(), m.points.size());
    for (std::size_t i = 0; i < m.points.size(); ++i)
        EXPECT_EQ(f.nodes.at(static_cast<long long>(i) + 1), m.points[i]);
    ASSERT_EQ(f.elements.size(), m.elements.size());
    EXPECT_EQ(f.types, std::set<long long>{5});
    for (std::size_t e = 0; e < m.elements.size(); ++e) {
        const long long id = static_cast<long long>(e) + 1;
        for (std::size_t k = 0; k < 8; ++k)
            EXPECT_EQ(f.elements.at(id)[k], m.elements[e][k] + 1);
        EXPECT_EQ(f.tags.at(id).first, m.block_of[e] + 1);
        EXPECT_EQ(f.tags.at(id).second, m.block_of[e] + 1);
    }
    for (double v : volumes(f.nodes, f.elements))
        EXPECT_NEAR(v, 1.0, 1e-12);

    HexMesh single = m;
    single.block_of.clear();
    hexmap::io::write_gmsh(p, single);
    const MshFile g = parse_msh(slurp(p));
    EXPECT_EQ(g.physical_names, (std::map<int, std::string>{{1, "\"BONE\""}}));
    for (const auto& [id, t] : g.tags)
        EXPECT_EQ(t, std::make_pair(1LL, 1LL));
}

// ------------------------------------------------------------------ all formats

TEST_F(FeExport, MirroredMeshReadsBackWithNegativeVolumes)
{
    // The orientation check of the tests above can fail: a mirror image keeps the connectivity
    // and turns every element inside out.
    HexMesh m = small_mesh();
    for (Vec3& q : m.points)
        q.x() = -q.x();
    hexmap::io::write_abaqus(dir_ / "m.inp", m);
    hexmap::io::write_febio(dir_ / "m.feb", m);
    hexmap::io::write_gmsh(dir_ / "m.msh", m);
    const InpDeck d = parse_inp(slurp(dir_ / "m.inp"));
    const FebFile f = parse_feb(slurp(dir_ / "m.feb"));
    const MshFile g = parse_msh(slurp(dir_ / "m.msh"));
    for (const auto& v : {volumes(d.nodes, d.elements), volumes(f.nodes, f.elements), volumes(g.nodes, g.elements)}) {
        ASSERT_EQ(v.size(), m.elements.size());
        for (double x : v)
            EXPECT_NEAR(x, -1.0, 1e-12);
    }
}

TEST_F(FeExport, MeshioReadsAbaqusGmshAndVtuWithTheSameCounts)
{
    int status = 0;
    const std::string probe = hexmap::test::run_command("/usr/bin/python3 -c 'import meshio' 2>&1", status);
    if (status != 0)
        GTEST_SKIP() << "python3-meshio is not importable (" << probe << "): skipped";
    const HexMesh m = small_mesh();
    for (const char* name : {"grid.inp", "grid.msh", "grid.vtu"}) {
        const fs::path p = dir_ / name;
        hexmap::io::write_hex_mesh(p, m);
        const std::string out = hexmap::test::run_command(
            "/usr/bin/python3 -c \"import sys, meshio; m = meshio.read(sys.argv[1]); "
            "print(len(m.points), sum(len(c.data) for c in m.cells), ','.join(sorted({c.type for c in m.cells})))\" '" +
                p.string() + "' 2>&1",
            status);
        EXPECT_EQ(status, 0) << out;
        // meshio may print notes before the result: compare the last line.
        const auto lines = lines_of(out);
        const std::string last = lines.empty() ? std::string() : lines.back();
        EXPECT_EQ(last, "36 12 hexahedron") << name << ": " << out;
        std::cout << "[ MESHIO   ] " << name << ": " << last << "\n";
    }
}

TEST_F(FeExport, WriteFeMeshDispatchesByExtension)
{
    const HexMesh m = small_mesh();
    hexmap::io::write_fe_mesh(dir_ / "a.INP", m);
    hexmap::io::write_fe_mesh(dir_ / "a.feb", m);
    hexmap::io::write_fe_mesh(dir_ / "a.Msh", m);
    EXPECT_EQ(slurp(dir_ / "a.INP").rfind("*HEADING", 0), 0u);
    EXPECT_EQ(slurp(dir_ / "a.feb").rfind("<?xml", 0), 0u);
    EXPECT_EQ(slurp(dir_ / "a.Msh").rfind("$MeshFormat", 0), 0u);
    EXPECT_THROW(hexmap::io::write_fe_mesh(dir_ / "a.vtk", m), IoError);
    EXPECT_THROW(hexmap::io::write_fe_mesh(dir_ / "noext", m), IoError);
    EXPECT_EQ(files_in_dir(), 3u);
}

TEST_F(FeExport, BadMeshOrOptionsThrowAndLeaveNoFile)
{
    const HexMesh good = small_mesh();
    struct Case {
        const char* what;
        std::function<void(HexMesh&, FeExportOptions&)> spoil;
        const char* message;
    };
    const std::vector<Case> cases{
        {"bad index", [](HexMesh& m, FeExportOptions&) { m.elements[2][5] = 36; }, "element 2 refers to node 36"},
        {"negative index", [](HexMesh& m, FeExportOptions&) { m.elements[0][0] = -1; }, "element 0"},
        {"nan", [](HexMesh& m, FeExportOptions&) { m.points[7].y() = std::nan(""); }, "node 7"},
        {"no element", [](HexMesh& m, FeExportOptions&) { m.elements.clear(); m.block_of.clear(); }, "no element"},
        {"block_of size", [](HexMesh& m, FeExportOptions&) { m.block_of.pop_back(); }, "block_of"},
        {"negative block", [](HexMesh& m, FeExportOptions&) { m.block_of[3] = -2; }, "block id -2"},
        {"surface size", [](HexMesh&, FeExportOptions& o) { o.surface_nodes.assign(5, 1); }, "surface_nodes"},
        {"part name", [](HexMesh&, FeExportOptions& o) { o.part_name = "my part"; }, "part name"},
        {"empty part name", [](HexMesh&, FeExportOptions& o) { o.part_name.clear(); }, "part name"},
    };
    for (const char* ext : {".inp", ".feb", ".msh"}) {
        const fs::path kept = dir_ / (std::string("kept") + ext);
        hexmap::io::write_fe_mesh(kept, good);
        const std::string before = slurp(kept);
        for (const Case& c : cases) {
            HexMesh m = good;
            FeExportOptions o;
            c.spoil(m, o);
            for (const fs::path& p : {dir_ / (std::string("new") + ext), kept}) {
                try {
                    hexmap::io::write_fe_mesh(p, m, o);
                    ADD_FAILURE() << c.what << " " << ext << ": no exception";
                } catch (const IoError& e) {
                    EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
                    EXPECT_NE(std::string(e.what()).find(c.message), std::string::npos) << e.what();
                }
            }
        }
        EXPECT_FALSE(fs::exists(dir_ / (std::string("new") + ext)));
        EXPECT_EQ(slurp(kept), before);
    }
    EXPECT_EQ(files_in_dir(), 3u);
    EXPECT_THROW(hexmap::io::write_abaqus(dir_ / "missing_dir" / "a.inp", good), IoError);
}

} // namespace
