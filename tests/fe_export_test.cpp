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
#include "hexmap/algorithms/meshing/quadratic.h"
#include "hexmap/io/fe_export_detail.h"

namespace {

namespace fs = std::filesystem;
using hexmap::HexMesh;
using hexmap::IoError;
using hexmap::Vec3;
using hexmap::io::FeElementType;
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
    std::vector<std::pair<long long, std::string>> surface; ///< (element, label) of OUTER
    std::map<std::string, std::vector<std::pair<long long, std::string>>> surfaces; ///< every *SURFACE by name
    std::map<long long, std::vector<long long>> nodes_of_element; ///< all nodes (8 or 20) of each element
    std::map<std::string, std::vector<double>> elastic, density;  ///< by material name
    std::map<std::string, std::string> section_material;          ///< *SOLID SECTION: elset -> material
    std::size_t max_entries = 0;                            ///< most entries on a data line
    std::size_t max_length = 0;                             ///< longest data line
};

/// A small Abaqus keyword reader for the subset the writer emits.
InpDeck parse_inp(const std::string& text)
{
    InpDeck d;
    std::string keyword, material;
    std::map<std::string, std::string> params;
    std::string pending; // an element line going on over the next line
    for (const std::string& raw : lines_of(text)) {
        std::string line = trim(raw);
        if (line.empty() || line.rfind("**", 0) == 0)
            continue;
        if (line[0] != '*' && keyword == "ELEMENT" && line.back() == ',') {
            d.max_entries = std::max(d.max_entries, split(line.substr(0, line.size() - 1), ',').size());
            d.max_length = std::max(d.max_length, raw.size());
            pending += line + ' ';
            continue;
        }
        const bool joined = !pending.empty();
        if (joined) {
            d.max_entries = std::max(d.max_entries, split(line, ',').size());
            d.max_length = std::max(d.max_length, raw.size());
            line = pending + line;
            pending.clear();
        }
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
            if (keyword == "MATERIAL")
                material = params["NAME"];
            if (keyword == "SOLID SECTION")
                d.section_material[params["ELSET"]] = params["MATERIAL"];
            continue;
        }
        const auto f = split(line, ',');
        if (keyword == "HEADING")
            continue;
        if (!joined) {
            d.max_entries = std::max(d.max_entries, f.size());
            d.max_length = std::max(d.max_length, raw.size());
        }
        if (keyword == "NODE") {
            EXPECT_EQ(f.size(), 4u) << line;
            d.nodes[std::stoll(f[0])] = Vec3(std::strtod(f[1].c_str(), nullptr), std::strtod(f[2].c_str(), nullptr),
                                             std::strtod(f[3].c_str(), nullptr));
        } else if (keyword == "ELEMENT") {
            const std::size_t n = d.element_type.rfind("C3D20", 0) == 0 ? 21 : 9;
            EXPECT_EQ(f.size(), n) << line;
            if (f.size() < 9)
                continue;
            std::array<long long, 8> h{};
            for (std::size_t k = 0; k < 8; ++k)
                h[k] = std::stoll(f[k + 1]);
            d.elements[std::stoll(f[0])] = h;
            for (std::size_t k = 1; k < f.size(); ++k)
                d.nodes_of_element[std::stoll(f[0])].push_back(std::stoll(f[k]));
        } else if (keyword == "ELASTIC" || keyword == "DENSITY") {
            auto& v = keyword == "ELASTIC" ? d.elastic[material] : d.density[material];
            for (const auto& x : f)
                v.push_back(std::strtod(x.c_str(), nullptr));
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
            EXPECT_EQ(f.size(), 2u) << line;
            if (params["NAME"] == "OUTER")
                d.surface.emplace_back(std::stoll(f[0]), f[1]);
            d.surfaces[params["NAME"]].emplace_back(std::stoll(f[0]), f[1]);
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
    std::map<long long, std::vector<long long>> nodes_of_element; ///< all nodes (8 or 20)
    std::map<long long, std::string> part_of;                    ///< element -> <Elements> name
    std::vector<std::array<long long, 4>> quads;                 ///< corners of surface "outer"
    std::map<std::string, std::vector<std::vector<long long>>> surfaces; ///< facets by surface name
    std::map<std::string, std::vector<long long>> element_sets, node_sets;
    std::vector<long long> surface_nodes;
    std::string elements_tag, nodes_tag, surface_tag;
    std::vector<std::string> domains; ///< <SolidDomain .../> lines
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
    const std::regex facet(R"re(<(quad[48]) id="(\d+)">([^<]*)</quad[48]>)re");
    const std::regex elset(R"re(<ElementSet name="([^"]*)">([^<]*)</ElementSet>)re");
    const std::regex nodeset(R"re(<NodeSet name="([^"]*)">([^<]*)</NodeSet>)re");
    const std::regex elements(R"re(<Elements type="([^"]*)" name="([^"]*)">)re"), nodes(R"re(<Nodes [^>]*>)re"),
        surface(R"re(<Surface name="([^"]*)">)re"), domain(R"re(<SolidDomain [^>]*/>)re");
    std::smatch m;
    std::string part, part_type, surface_name;
    for (const std::string& line : lines_of(text)) {
        if (std::regex_search(line, m, node)) {
            const auto c = split(m[2], ',');
            EXPECT_EQ(c.size(), 3u) << line;
            f.nodes[std::stoll(m[1])] = Vec3(std::strtod(c[0].c_str(), nullptr), std::strtod(c[1].c_str(), nullptr),
                                             std::strtod(c[2].c_str(), nullptr));
        } else if (std::regex_search(line, m, elem)) {
            const auto ids = id_list(m[2]);
            EXPECT_EQ(ids.size(), part_type == "hex20" ? 20u : 8u) << line;
            std::array<long long, 8> h{};
            std::copy_n(ids.begin(), std::min<std::size_t>(8, ids.size()), h.begin());
            const long long id = std::stoll(m[1]);
            EXPECT_EQ(f.elements.count(id), 0u) << "element " << id << " twice";
            f.elements[id] = h;
            f.nodes_of_element[id] = ids;
            f.part_of[id] = part;
        } else if (std::regex_search(line, m, facet)) {
            const auto ids = id_list(m[3]);
            auto& list = f.surfaces[surface_name];
            EXPECT_EQ(ids.size(), m[1] == "quad8" ? 8u : 4u) << line;
            EXPECT_EQ(std::stoll(m[2]), static_cast<long long>(list.size()) + 1);
            list.push_back(ids);
            if (surface_name == "outer") {
                std::array<long long, 4> q{};
                std::copy_n(ids.begin(), std::min<std::size_t>(4, ids.size()), q.begin());
                f.quads.push_back(q);
            }
        } else if (std::regex_search(line, m, elset)) {
            f.element_sets[m[1]] = id_list(m[2]);
        } else if (std::regex_search(line, m, nodeset)) {
            f.node_sets[m[1]] = id_list(m[2]);
            if (m[1] == "surface")
                f.surface_nodes = f.node_sets[m[1]];
        } else if (std::regex_search(line, m, elements)) {
            if (f.elements_tag.empty())
                f.elements_tag = m[0];
            part_type = m[1];
            part = m[2];
        } else if (std::regex_search(line, m, nodes)) {
            f.nodes_tag = m[0];
        } else if (std::regex_search(line, m, surface)) {
            if (f.surface_tag.empty())
                f.surface_tag = m[0];
            surface_name = m[1];
        } else if (std::regex_search(line, m, domain)) {
            f.domains.push_back(m[0]);
        }
    }
    return f;
}

/// What the test reads back from a Gmsh 2.2 file.
struct MshFile {
    std::string format;
    std::map<int, std::string> physical_names;               ///< of dimension 3, by tag
    std::map<std::pair<int, int>, std::string> all_names;    ///< (dimension, tag) -> name
    std::map<long long, std::pair<long long, std::vector<long long>>> cells; ///< id -> (type, nodes)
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
                if (dim == 3)
                    f.physical_names[tag] = name;
                f.all_names[{dim, tag}] = name;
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
                const std::map<long long, std::size_t> count{{5, 8}, {17, 20}, {3, 4}, {16, 8}, {15, 1}};
                EXPECT_TRUE(count.count(type)) << "element type " << type;
                std::vector<long long> v(count.count(type) ? count.at(type) : 0);
                for (auto& x : v)
                    in >> x;
                f.cells[id] = {type, v};
                f.tags[id] = {phys, elem};
                if (type == 5 || type == 17) {
                    std::array<long long, 8> h{};
                    std::copy_n(v.begin(), 8, h.begin());
                    f.elements[id] = h;
                }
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

// ------------------------------------------------------------------ element types, regions, materials

/// Options for `type` on `m`, with the mid-edge nodes a quadratic type needs.
FeExportOptions typed(const HexMesh& m, FeElementType type, bool reduced = false)
{
    FeExportOptions o;
    o.element_type = type;
    o.reduced_integration = reduced;
    if (hexmap::io::is_quadratic(type))
        o.mid_edge = hexmap::make_mid_edge_nodes(m).nodes;
    return o;
}

TEST_F(FeExport, ElementTypeIsNamedInEveryFormat)
{
    const HexMesh m = small_mesh();
    struct Case {
        FeElementType type;
        bool reduced;
        const char* abaqus;
        const char* febio;
        long long gmsh;
    };
    const std::vector<Case> cases{
        {FeElementType::c3d8, false, "C3D8", "hex8", 5},     {FeElementType::c3d8, true, "C3D8R", "hex8", 5},
        {FeElementType::c3d8r, false, "C3D8R", "hex8", 5},   {FeElementType::c3d8i, false, "C3D8I", "hex8", 5},
        {FeElementType::c3d20, false, "C3D20", "hex20", 17}, {FeElementType::c3d20, true, "C3D20R", "hex20", 17},
        {FeElementType::c3d20r, false, "C3D20R", "hex20", 17},
    };
    for (const Case& c : cases) {
        const FeExportOptions o = typed(m, c.type, c.reduced);
        const std::string what = std::string(c.abaqus) + (c.reduced ? " (reduced_integration)" : "");
        hexmap::io::write_fe_mesh(dir_ / "t.inp", m, o);
        hexmap::io::write_fe_mesh(dir_ / "t.feb", m, o);
        hexmap::io::write_fe_mesh(dir_ / "t.msh", m, o);
        const std::string inp = slurp(dir_ / "t.inp");
        EXPECT_NE(inp.find(std::string("\n*ELEMENT, TYPE=") + c.abaqus + "\n"), std::string::npos) << what;
        const InpDeck d = parse_inp(inp);
        EXPECT_EQ(d.element_type, c.abaqus);
        EXPECT_EQ(d.elements.size(), m.elements.size()) << what;
        EXPECT_LE(d.max_entries, 16u) << what;
        EXPECT_LE(d.max_length, 132u) << what;
        const std::size_t nodes = m.points.size() + (hexmap::io::is_quadratic(c.type) ? o.mid_edge.points.size() : 0);
        EXPECT_EQ(d.nodes.size(), nodes) << what;
        const FebFile f = parse_feb(slurp(dir_ / "t.feb"));
        EXPECT_EQ(f.elements_tag, std::string("<Elements type=\"") + c.febio + "\" name=\"Part1\">") << what;
        EXPECT_EQ(f.nodes.size(), nodes) << what;
        // quad8 facets on the outer surface of quadratic elements
        ASSERT_EQ(f.surfaces.at("outer").size(), 32u);
        EXPECT_EQ(f.surfaces.at("outer")[0].size(), hexmap::io::is_quadratic(c.type) ? 8u : 4u) << what;
        const MshFile g = parse_msh(slurp(dir_ / "t.msh"));
        EXPECT_EQ(g.types, std::set<long long>{c.gmsh}) << what;
        EXPECT_EQ(g.nodes.size(), nodes) << what;
        EXPECT_EQ(hexmap::io::parse_fe_element_type(hexmap::io::abaqus_element_name(c.type)), c.type);
    }
    EXPECT_EQ(hexmap::io::parse_fe_element_type("c3d20r"), FeElementType::c3d20r);
    EXPECT_THROW(hexmap::io::parse_fe_element_type("c3d27"), hexmap::InvalidInput);
    // One mid-edge node per edge of the 3 x 2 x 2 grid: 3 * 3 * 3 along x, 4 * 2 * 3 along y and
    // 4 * 3 * 2 along z.
    EXPECT_EQ(hexmap::make_mid_edge_nodes(m).nodes.points.size(), 27u + 24u + 24u);
}

/// Abaqus C3D20 (and FEBio hex20) nodes 9..20 as midpoints of 1-based corner pairs (Abaqus
/// element library: "midside nodes 9-12 on the face 1-2-3-4, 13-16 on 5-6-7-8, 17-20 on the
/// edges 1-5, 2-6, 3-7, 4-8").
const std::array<std::array<int, 2>, 12> abaqus_c3d20_edges{{
    {1, 2}, {2, 3}, {3, 4}, {4, 1}, {5, 6}, {6, 7}, {7, 8}, {8, 5}, {1, 5}, {2, 6}, {3, 7}, {4, 8},
}};
/// Gmsh's 20-node hexahedron (reference manual, node ordering), 1-based corners.
const std::array<std::array<int, 2>, 12> gmsh_hex20_edges{{
    {1, 2}, {1, 4}, {1, 5}, {2, 3}, {2, 6}, {3, 4}, {3, 7}, {4, 8}, {5, 6}, {5, 8}, {6, 7}, {7, 8},
}};

/// Checks that nodes 9..20 of `nodes_of` lie at the midpoints of `edges` and are new nodes
/// numbered after the 8 corners.
void expect_mid_edge_order(const std::map<long long, Vec3>& nodes, const std::vector<long long>& n,
                           const std::array<std::array<int, 2>, 12>& edges, const std::string& what)
{
    ASSERT_EQ(n.size(), 20u) << what;
    std::set<long long> mids;
    for (std::size_t k = 0; k < 12; ++k) {
        const Vec3 expected = 0.5 * (nodes.at(n[static_cast<std::size_t>(edges[k][0] - 1)]) +
                                     nodes.at(n[static_cast<std::size_t>(edges[k][1] - 1)]));
        EXPECT_LT((nodes.at(n[8 + k]) - expected).norm(), 1e-15) << what << ": node " << 9 + k;
        mids.insert(n[8 + k]);
    }
    EXPECT_EQ(mids, (std::set<long long>{9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20})) << what;
}

TEST_F(FeExport, C3D20NodeOrderIsEachFormatsOwn)
{
    // A unit hex with distinct coordinates along each axis, so no two midpoints coincide.
    const HexMesh m = hexmap::test::make_grid_mesh(1, 1, 1, Vec3(1, 2, 3), Vec3(2, 3.5, 5));
    const FeExportOptions o = typed(m, FeElementType::c3d20);
    hexmap::io::write_abaqus(dir_ / "one.inp", m, o);
    hexmap::io::write_febio(dir_ / "one.feb", m, o);
    hexmap::io::write_gmsh(dir_ / "one.msh", m, o);
    const InpDeck d = parse_inp(slurp(dir_ / "one.inp"));
    ASSERT_EQ(d.nodes_of_element.size(), 1u);
    EXPECT_EQ(d.nodes.size(), 20u);
    expect_mid_edge_order(d.nodes, d.nodes_of_element.at(1), abaqus_c3d20_edges, "Abaqus C3D20");
    EXPECT_LE(d.max_entries, 16u);
    for (double v : volumes(d.nodes, d.elements))
        EXPECT_NEAR(v, 3.0, 1e-12);
    const FebFile f = parse_feb(slurp(dir_ / "one.feb"));
    expect_mid_edge_order(f.nodes, f.nodes_of_element.at(1), abaqus_c3d20_edges, "FEBio hex20");
    const MshFile g = parse_msh(slurp(dir_ / "one.msh"));
    ASSERT_EQ(g.cells.size(), 1u);
    expect_mid_edge_order(g.nodes, g.cells.at(1).second, gmsh_hex20_edges, "Gmsh 17");

    // The element line goes on over a second line: 16 entries (id and 15 nodes), then 5.
    const std::string text = slurp(dir_ / "one.inp");
    const auto at = text.find("*ELEMENT, TYPE=C3D20\n");
    ASSERT_NE(at, std::string::npos);
    const auto lines = lines_of(text.substr(at));
    ASSERT_GE(lines.size(), 3u);
    EXPECT_EQ(split(lines[1], ',').size(), 16u) << lines[1];
    EXPECT_EQ(lines[1].back(), ',');
    EXPECT_EQ(split(lines[2], ',').size(), 5u) << lines[2];

    // The outer surface's quad8 facets: corners counter-clockwise from outside, then side midpoints.
    ASSERT_EQ(f.surfaces.at("outer").size(), 6u);
    for (const auto& q : f.surfaces.at("outer"))
        for (std::size_t k = 0; k < 4; ++k)
            EXPECT_LT((f.nodes.at(q[4 + k]) - 0.5 * (f.nodes.at(q[k]) + f.nodes.at(q[(k + 1) % 4]))).norm(), 1e-15);
}

TEST_F(FeExport, MeshioReadsQuadraticAbaqusAndGmshAsHexahedron20)
{
    int status = 0;
    const std::string probe = hexmap::test::run_command("/usr/bin/python3 -c 'import meshio' 2>&1", status);
    if (status != 0)
        GTEST_SKIP() << "python3-meshio is not importable (" << probe << "): skipped";
    const HexMesh m = small_mesh();
    const FeExportOptions o = typed(m, FeElementType::c3d20);
    // meshio keeps VTK's node order for hexahedron20: the corners, then the edges 0-1, 1-2, 2-3,
    // 3-0, 4-5, 5-6, 6-7, 7-4, 0-4, 1-5, 2-6, 3-7.
    const std::array<std::array<int, 2>, 12> vtk_edges{{
        {0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6}, {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7},
    }};
    const std::size_t last = m.elements.size() - 1;
    std::vector<Vec3> expected;
    for (int c : m.elements[last])
        expected.push_back(m.points[static_cast<std::size_t>(c)]);
    for (const auto& e : vtk_edges)
        expected.push_back(0.5 * (expected[static_cast<std::size_t>(e[0])] + expected[static_cast<std::size_t>(e[1])]));
    for (const char* name : {"q.inp", "q.msh"}) {
        const fs::path p = dir_ / name;
        hexmap::io::write_fe_mesh(p, m, o);
        const std::string out = hexmap::test::run_command(
            "/usr/bin/python3 -c \"import sys, meshio; m = meshio.read(sys.argv[1]); "
            "c = [b for b in m.cells if b.type == 'hexahedron20']; "
            "print(len(m.points), ','.join(sorted({b.type for b in m.cells})), sum(len(b.data) for b in c)); "
            "print(' '.join(repr(float(v)) for i in c[-1].data[-1] for v in m.points[i]))\" '" +
                p.string() + "' 2>&1",
            status);
        ASSERT_EQ(status, 0) << out;
        const auto lines = lines_of(out);
        ASSERT_GE(lines.size(), 2u) << out;
        const std::string counts = lines[lines.size() - 2];
        std::cout << "[ MESHIO   ] " << name << ": " << counts << "\n";
        EXPECT_EQ(counts, std::to_string(m.points.size() + o.mid_edge.points.size()) + " hexahedron20 12") << out;
        std::stringstream in(lines.back());
        for (std::size_t k = 0; k < 20; ++k) {
            Vec3 q;
            in >> q[0] >> q[1] >> q[2];
            EXPECT_LT((q - expected[k]).norm(), 1e-12) << name << ": node " << k << " of the last element";
        }
    }
}

/// A region of each kind and two materials on small_mesh(): the face x = lo.x (nodes and faces),
/// the top layer of elements; block 0 in BONE_A, block 3 in BONE_B.
FeExportOptions with_regions_and_materials(const HexMesh& m)
{
    FeExportOptions o;
    hexmap::io::FeRegion fixed{"Fixed", {}, {}, {}};
    for (std::size_t i = 0; i < m.points.size(); ++i)
        if (m.points[i].x() == grid_lo.x())
            fixed.nodes.push_back(static_cast<int>(i));
    for (std::size_t e = 0; e < m.elements.size(); ++e)
        if (e % 3 == 0)
            fixed.faces.emplace_back(static_cast<int>(e), 0); // local face 0 is r = 0: x = lo.x
    hexmap::io::FeRegion top{"top_layer", {}, {}, {}};
    for (int e = 11; e >= 6; --e) // unsorted on purpose, and one repeat
        top.elements.push_back(e);
    top.elements.push_back(8);
    o.regions = {fixed, top};
    hexmap::io::FeMaterial a{"BONE_A", 17000, 0.3, 1.9e-9, {}};
    hexmap::io::FeMaterial b{"bone_b", 500, 0.25, 0, {}};
    for (std::size_t e = 0; e < m.elements.size(); ++e)
        (m.block_of[e] == 0 ? a : b).elements.push_back(static_cast<int>(e));
    o.materials = {a, b};
    return o;
}

TEST_F(FeExport, RegionsAndMaterialsInEveryFormat)
{
    const HexMesh m = small_mesh();
    const FeExportOptions o = with_regions_and_materials(m);
    std::vector<long long> fixed_nodes, fixed_elements, top{7, 8, 9, 10, 11, 12}, a, b;
    for (int v : o.regions[0].nodes)
        fixed_nodes.push_back(v + 1);
    for (const auto& [e, face] : o.regions[0].faces)
        fixed_elements.push_back(e + 1);
    for (int e : o.materials[0].elements)
        a.push_back(e + 1);
    for (int e : o.materials[1].elements)
        b.push_back(e + 1);
    ASSERT_EQ(fixed_nodes.size(), 9u);
    ASSERT_EQ(fixed_elements.size(), 4u);

    hexmap::io::write_abaqus(dir_ / "r.inp", m, o);
    const std::string text = slurp(dir_ / "r.inp");
    const InpDeck d = parse_inp(text);
    EXPECT_EQ(d.nsets.at("Fixed"), fixed_nodes);
    EXPECT_EQ(d.elsets.at("top_layer"), top);
    ASSERT_TRUE(d.surfaces.count("Fixed"));
    for (const auto& [e, label] : d.surfaces.at("Fixed"))
        EXPECT_EQ(label, "S6") << "element " << e; // r = 0 is Abaqus face 6 (4-8-5-1)
    EXPECT_EQ(d.surfaces.at("Fixed").size(), 4u);
    EXPECT_EQ(d.elsets.at("BONE_A"), a);
    EXPECT_EQ(d.elsets.at("bone_b"), b);
    EXPECT_EQ(d.elastic.at("BONE_A"), (std::vector<double>{17000, 0.3}));
    EXPECT_EQ(d.elastic.at("bone_b"), (std::vector<double>{500, 0.25}));
    EXPECT_EQ(d.density.at("BONE_A"), std::vector<double>{1.9e-9});
    EXPECT_EQ(d.density.count("bone_b"), 0u); // density 0: not written
    EXPECT_EQ(d.section_material, (std::map<std::string, std::string>{{"BONE_A", "BONE_A"}, {"bone_b", "bone_b"}}));
    EXPECT_EQ(text.find("*STEP"), std::string::npos);
    // abaqus_text is the same text, for a caller that adds a step.
    EXPECT_EQ(hexmap::io::abaqus_text(m, o), text);

    hexmap::io::write_febio(dir_ / "r.feb", m, o);
    const std::string feb = slurp(dir_ / "r.feb");
    const FebFile f = parse_feb(feb);
    EXPECT_EQ(f.node_sets.at("Fixed"), fixed_nodes);
    EXPECT_EQ(f.element_sets.at("top_layer"), top);
    EXPECT_EQ(f.surfaces.at("Fixed").size(), 4u);
    EXPECT_EQ(f.elements.size(), m.elements.size());
    for (std::size_t e = 0; e < m.elements.size(); ++e) // ids kept, one part per material
        EXPECT_EQ(f.part_of.at(static_cast<long long>(e) + 1), m.block_of[e] == 0 ? "BONE_A" : "bone_b");
    EXPECT_EQ(f.domains, (std::vector<std::string>{"<SolidDomain name=\"BONE_A\" mat=\"BONE_A\"/>",
                                                   "<SolidDomain name=\"bone_b\" mat=\"bone_b\"/>"}));
    EXPECT_NE(feb.find("<material id=\"1\" name=\"BONE_A\" type=\"isotropic elastic\">\n\t\t\t<density>1.9e-09</density>"
                       "\n\t\t\t<E>17000</E>\n\t\t\t<v>0.3</v>"),
              std::string::npos);
    EXPECT_LT(feb.find("<Material>"), feb.find("<Mesh>"));
    EXPECT_LT(feb.find("</Mesh>"), feb.find("<MeshDomains>"));
    int status = 0;
    const std::string xml = hexmap::test::run_command(
        "/usr/bin/python3 -c \"import sys, xml.etree.ElementTree as E; r = E.parse(sys.argv[1]).getroot(); "
        "print(len(r.find('Material')), len(r.find('MeshDomains')), len(r.find('Mesh').findall('Elements')))\" '" +
            (dir_ / "r.feb").string() + "' 2>&1",
        status);
    if (status == 0) {
        EXPECT_EQ(xml, "2 2 2\n");
    }

    hexmap::io::write_gmsh(dir_ / "r.msh", m, o);
    const MshFile g = parse_msh(slurp(dir_ / "r.msh"));
    // Blocks 0 and 3 take tags 1 and 4; the regions 5 and 6 (top_layer has elements only: not carried).
    EXPECT_EQ(g.all_names, (std::map<std::pair<int, int>, std::string>{{{3, 1}, "\"BLOCK_0\""},
                                                                        {{3, 4}, "\"BLOCK_3\""},
                                                                        {{2, 5}, "\"Fixed\""},
                                                                        {{0, 5}, "\"Fixed\""}}));
    EXPECT_EQ(g.cells.size(), m.elements.size() + 4 + 9);
    std::vector<long long> points;
    std::set<NodeSet> quads;
    for (const auto& [id, cell] : g.cells) {
        if (cell.first == 15) {
            points.push_back(cell.second[0]);
            EXPECT_EQ(g.tags.at(id), std::make_pair(5LL, 5LL));
        }
        if (cell.first == 3)
            quads.insert(NodeSet(cell.second.begin(), cell.second.end()));
        if (cell.first == 5) {
            EXPECT_LE(id, static_cast<long long>(m.elements.size())); // the hexes first
        }
    }
    EXPECT_EQ(points, fixed_nodes);
    std::set<NodeSet> expected_quads;
    for (const auto& [e, face] : o.regions[0].faces) {
        NodeSet q;
        for (int c : hexmap::hex::faces[0])
            q.insert(m.elements[static_cast<std::size_t>(e)][static_cast<std::size_t>(c)] + 1);
        expected_quads.insert(q);
    }
    EXPECT_EQ(quads, expected_quads);
}

TEST_F(FeExport, QuadraticNodeSetsHoldTheMidEdgeNodesOfTheirEdges)
{
    // The face x = lo.x of the 3 x 2 x 2 grid: 9 corner nodes and 12 edges between them.
    const HexMesh m = small_mesh();
    FeExportOptions o = with_regions_and_materials(m);
    const FeExportOptions q = typed(m, FeElementType::c3d20);
    o.element_type = q.element_type;
    o.mid_edge = q.mid_edge;
    hexmap::io::write_abaqus(dir_ / "q.inp", m, o);
    const InpDeck d = parse_inp(slurp(dir_ / "q.inp"));
    const auto& fixed = d.nsets.at("Fixed");
    EXPECT_EQ(fixed.size(), 9u + 12u);
    for (long long id : fixed)
        EXPECT_EQ(d.nodes.at(id).x(), grid_lo.x()) << "node " << id;
    // SURFACE: every corner and mid-edge node on the boundary of the grid's box.
    std::size_t on_box = 0;
    const hexmap::BoundingBox box = hexmap::bounding_box(m.points);
    for (const auto& [id, p] : d.nodes)
        on_box += ((p - box.min).cwiseAbs().minCoeff() < 1e-9 || (p - box.max).cwiseAbs().minCoeff() < 1e-9) ? 1 : 0;
    EXPECT_EQ(d.nsets.at("SURFACE").size(), on_box);
    EXPECT_LE(d.max_entries, 16u);
    EXPECT_LE(d.max_length, 132u);
}

TEST_F(FeExport, BadRegionsMaterialsOrMidEdgeNodesThrowAndLeaveNoFile)
{
    const HexMesh good = small_mesh();
    struct Case {
        const char* what;
        std::function<void(FeExportOptions&)> spoil;
        const char* message;
    };
    const std::vector<Case> cases{
        {"region name", [](FeExportOptions& o) { o.regions[0].name = "fixed end"; }, "region name 'fixed end'"},
        {"region name digit", [](FeExportOptions& o) { o.regions[0].name = "1fixed"; }, "region name '1fixed'"},
        {"reserved name", [](FeExportOptions& o) { o.regions[1].name = "outer"; }, "'outer' is one the writer uses"},
        {"block name", [](FeExportOptions& o) { o.regions[1].name = "BLOCK_7"; }, "'BLOCK_7' is one the writer uses"},
        {"same name", [](FeExportOptions& o) { o.materials[1].name = "FIXED"; }, "'FIXED' is used twice"},
        {"empty region", [](FeExportOptions& o) { o.regions.push_back({"nothing", {}, {}, {}}); }, "'nothing' is empty"},
        {"region node", [](FeExportOptions& o) { o.regions[0].nodes.push_back(36); }, "has node 36"},
        {"region element", [](FeExportOptions& o) { o.regions[1].elements.push_back(-1); }, "has element -1"},
        {"region face", [](FeExportOptions& o) { o.regions[0].faces.emplace_back(2, 6); }, "has face (2, 6)"},
        {"uncovered element", [](FeExportOptions& o) { o.materials[1].elements.pop_back(); }, "element 11 is in no material"},
        {"two materials", [](FeExportOptions& o) { o.materials[1].elements.push_back(0); }, "element 0 is in two materials"},
        {"material element", [](FeExportOptions& o) { o.materials[0].elements.push_back(12); }, "has element 12"},
        {"modulus", [](FeExportOptions& o) { o.materials[0].youngs_modulus = 0; }, "Young's modulus"},
        {"poisson", [](FeExportOptions& o) { o.materials[0].poisson_ratio = 0.5; }, "Poisson's ratio"},
        {"density", [](FeExportOptions& o) { o.materials[0].density = -1; }, "density"},
        {"no mid-edge nodes", [](FeExportOptions& o) { o.element_type = FeElementType::c3d20r; }, "mid_edge"},
        {"short mid-edge nodes",
         [&good](FeExportOptions& o) {
             o.element_type = FeElementType::c3d20;
             o.mid_edge = hexmap::make_mid_edge_nodes(good).nodes;
             o.mid_edge.of_element.pop_back();
         },
         "mid_edge has nodes for 11 elements"},
        {"bad mid-edge index",
         [&good](FeExportOptions& o) {
             o.element_type = FeElementType::c3d20;
             o.mid_edge = hexmap::make_mid_edge_nodes(good).nodes;
             o.mid_edge.points.pop_back();
         },
         "refers to mid-edge node"},
        {"reduced C3D8I", [](FeExportOptions& o) { o.element_type = FeElementType::c3d8i; o.reduced_integration = true; }, "C3D8I"},
    };
    for (const char* ext : {".inp", ".feb", ".msh"}) {
        const fs::path kept = dir_ / (std::string("kept") + ext);
        hexmap::io::write_fe_mesh(kept, good, with_regions_and_materials(good));
        const std::string before = slurp(kept);
        for (const Case& c : cases) {
            FeExportOptions o = with_regions_and_materials(good);
            c.spoil(o);
            for (const fs::path& p : {dir_ / (std::string("new") + ext), kept}) {
                try {
                    hexmap::io::write_fe_mesh(p, good, o);
                    ADD_FAILURE() << c.what << " " << ext << ": no exception";
                } catch (const IoError& e) {
                    EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
                    EXPECT_NE(std::string(e.what()).find(c.message), std::string::npos) << c.what << ": " << e.what();
                }
            }
        }
        EXPECT_FALSE(fs::exists(dir_ / (std::string("new") + ext)));
        EXPECT_EQ(slurp(kept), before);
    }
    EXPECT_EQ(files_in_dir(), 3u);
    FeExportOptions o = with_regions_and_materials(good);
    o.regions[0].name = "x y";
    try {
        (void)hexmap::io::abaqus_text(good, o, "deck_name.inp");
        ADD_FAILURE() << "abaqus_text: no exception";
    } catch (const IoError& e) {
        EXPECT_EQ(std::string(e.what()).rfind("deck_name.inp: cannot write: region name 'x y'", 0), 0u) << e.what();
    }
}

} // namespace
