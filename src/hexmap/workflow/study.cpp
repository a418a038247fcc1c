#include "hexmap/workflow/study.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <initializer_list>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "hexmap/core/errors.h"
#include "hexmap/core/hex.h"
#include "hexmap/io/atomic_file.h"
#include "hexmap/io/image.h"
#include "hexmap/io/mesh_io.h"
#include "hexmap/io/read_ccx_dat.h"
#include "hexmap/io/read_frd.h"
#include "hexmap/workflow/calculix.h"
#include "hexmap/workflow/report.h"
#include "hexmap/workflow/run_subject.h"

namespace hexmap::workflow {

namespace {

using nlohmann::json;

[[noreturn]] void bad(const std::string& file, const std::string& key, const std::string& what)
{
    throw InvalidInput(file + ": " + key + ": " + what);
}

double number(const json& j, const std::string& file, const std::string& key)
{
    if (!j.is_number())
        bad(file, key, "must be a number");
    const double v = j.get<double>();
    if (!std::isfinite(v))
        bad(file, key, "must be finite");
    return v;
}

Vec3 vec3(const json& j, const std::string& file, const std::string& key)
{
    if (!j.is_array() || j.size() != 3)
        bad(file, key, "must be a list of three numbers");
    return {number(j[0], file, key), number(j[1], file, key), number(j[2], file, key)};
}

const json& member(const json& j, const char* name, const std::string& file, const std::string& key)
{
    if (!j.is_object() || !j.contains(name))
        bad(file, key, std::string("needs '") + name + "'");
    return j.at(name);
}

/// Refuses a key of `j` that is not in `known` (a typo would otherwise be ignored silently).
void only_keys(const json& j, std::initializer_list<const char*> known, const std::string& file, const std::string& key)
{
    if (!j.is_object())
        bad(file, key, "must be an object");
    for (const auto& [k, v] : j.items()) {
        (void)v;
        if (std::none_of(known.begin(), known.end(), [&](const char* n) { return k == n; })) {
            std::string list;
            for (const char* n : known)
                list += (list.empty() ? "" : ", ") + std::string(n);
            bad(file, key + "." + k, "is not a key here (" + list + ")");
        }
    }
}

/// Names the deck uses itself: ALL, SURFACE, OUTER, BLOCK_<n> (the mesh's sets), BONE and MAT_<n>
/// (materials), STUDY_HELD (every held node, whose reaction is printed).
bool reserved_name(const std::string& name)
{
    std::string up = name;
    std::transform(up.begin(), up.end(), up.begin(), [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
    auto numbered = [&](const std::string& prefix) {
        return up.size() > prefix.size() && up.compare(0, prefix.size(), prefix) == 0 &&
               std::all_of(up.begin() + static_cast<std::ptrdiff_t>(prefix.size()), up.end(),
                           [](unsigned char c) { return std::isdigit(c) != 0; });
    };
    return up == "ALL" || up == "SURFACE" || up == "OUTER" || up == "BONE" || up == "STUDY_HELD" ||
           numbered("BLOCK_") || numbered("MAT_");
}

io::FeElementType element_type_of(const std::string& s, const std::string& file)
{
    static const std::map<std::string, io::FeElementType> types{
        {"c3d8", io::FeElementType::c3d8},   {"c3d8r", io::FeElementType::c3d8r},
        {"c3d8i", io::FeElementType::c3d8i}, {"c3d20", io::FeElementType::c3d20},
        {"c3d20r", io::FeElementType::c3d20r}};
    std::string low = s;
    std::transform(low.begin(), low.end(), low.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    const auto it = types.find(low);
    if (it == types.end())
        bad(file, "element_type", "'" + s + "' is not one of c3d8, c3d8r, c3d8i, c3d20, c3d20r");
    return it->second;
}

RegionShape shape_of(const json& j, const std::string& file, const std::string& key)
{
    RegionShape s;
    int kinds = 0;
    if (j.contains("box")) {
        ++kinds;
        s.kind = RegionShape::Kind::box;
        s.min = vec3(member(j["box"], "min", file, key + ".box"), file, key + ".box.min");
        s.max = vec3(member(j["box"], "max", file, key + ".box"), file, key + ".box.max");
    }
    if (j.contains("sphere")) {
        ++kinds;
        s.kind = RegionShape::Kind::sphere;
        s.center = vec3(member(j["sphere"], "center", file, key + ".sphere"), file, key + ".sphere.center");
        s.radius = number(member(j["sphere"], "radius", file, key + ".sphere"), file, key + ".sphere.radius");
    }
    if (j.contains("half_space")) {
        ++kinds;
        s.kind = RegionShape::Kind::half_space;
        s.point = vec3(member(j["half_space"], "point", file, key + ".half_space"), file, key + ".half_space.point");
        s.normal = vec3(member(j["half_space"], "normal", file, key + ".half_space"), file, key + ".half_space.normal");
    }
    if (j.contains("end")) {
        ++kinds;
        s.kind = RegionShape::Kind::end;
        const json& e = j["end"];
        s.axis = vec3(member(e, "axis", file, key + ".end"), file, key + ".end.axis");
        s.length = number(member(e, "length", file, key + ".end"), file, key + ".end.length");
        const json& side = member(e, "side", file, key + ".end");
        if (!side.is_string() || (side != "min" && side != "max"))
            bad(file, key + ".end.side", "must be \"min\" or \"max\"");
        s.at_max = side == "max";
    }
    if (kinds != 1)
        bad(file, key, "needs exactly one shape: box, sphere, half_space or end");
    return s;
}

std::string real(double v)
{
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.10g", v);
    return buf;
}

double percentile(std::vector<double> v, double q)
{
    if (v.empty())
        return 0;
    std::sort(v.begin(), v.end());
    const double pos = q * static_cast<double>(v.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(pos));
    const std::size_t hi = std::min(lo + 1, v.size() - 1);
    return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

} // namespace

Study parse_study(const json& j, const std::string& file)
{
    if (!j.is_object())
        bad(file, "the study", "must be a JSON object");
    static const char* known[] = {"name", "element_type", "material", "regions", "boundary", "loads", "description"};
    for (const auto& [k, v] : j.items()) {
        (void)v;
        if (std::find(std::begin(known), std::end(known), k) == std::end(known))
            bad(file, k, "is not a key of a study (name, element_type, material, regions, boundary, loads)");
    }
    Study s;
    if (j.contains("name")) {
        if (!j["name"].is_string())
            bad(file, "name", "must be a string");
        s.name = j["name"].get<std::string>();
    }
    if (j.contains("element_type")) {
        if (!j["element_type"].is_string())
            bad(file, "element_type", "must be a string");
        s.element_type = element_type_of(j["element_type"].get<std::string>(), file);
        if (io::is_quadratic(s.element_type))
            bad(file, "element_type", "studies solve linear elements (c3d8, c3d8r, c3d8i) for now; c3d8i bends as "
                                      "well as the quadratic types (`mesh` and `run` write c3d20, c3d20r)");
    }
    if (j.contains("material") && j["material"].is_object() && j["material"].contains("ct")) {
        only_keys(j["material"], {"ct"}, file, "material");
        const json& c = j["material"]["ct"];
        if (!c.is_object())
            bad(file, "material.ct", "must be an object (calibration, power, bins, poisson_ratio, min_youngs_modulus)");
        BoneMaterialOptions bo;
        for (const auto& [k, v] : c.items()) {
            const std::string key = "material.ct." + k;
            if (k == "calibration" || k == "power") {
                if (!v.is_array() || v.size() != 2)
                    bad(file, key, "must be a list of two numbers");
                const double a = number(v[0], file, key), b = number(v[1], file, key);
                if (k == "calibration") {
                    bo.calibration_a = a;
                    bo.calibration_b = b;
                } else {
                    bo.power_c = a;
                    bo.power_d = b;
                    if (!(a > 0) || !(b > 0))
                        bad(file, key, "needs c > 0 MPa and d > 0");
                }
            } else if (k == "bins") {
                if (!v.is_number_integer() || v.get<int>() < 1 || v.get<int>() > 1000)
                    bad(file, key, "must be an integer from 1 to 1000");
                bo.bins = v.get<int>();
            } else if (k == "poisson_ratio") {
                bo.poisson_ratio = number(v, file, key);
                if (!(bo.poisson_ratio > -1 && bo.poisson_ratio < 0.5))
                    bad(file, key, "must lie in (-1, 0.5)");
            } else if (k == "min_youngs_modulus") {
                bo.min_youngs_modulus = number(v, file, key);
                if (!(bo.min_youngs_modulus > 0))
                    bad(file, key, "must be > 0 MPa");
            } else {
                bad(file, key, "is not a key of a CT material (calibration, power, bins, poisson_ratio, min_youngs_modulus)");
            }
        }
        s.ct_material = bo;
    } else if (j.contains("material")) {
        const json& m = j["material"];
        only_keys(m, {"youngs_modulus", "poisson_ratio", "density", "ct"}, file, "material");
        s.youngs_modulus = number(member(m, "youngs_modulus", file, "material"), file, "material.youngs_modulus");
        if (m.contains("poisson_ratio"))
            s.poisson_ratio = number(m["poisson_ratio"], file, "material.poisson_ratio");
        if (m.contains("density"))
            s.density = number(m["density"], file, "material.density");
        if (!(s.youngs_modulus > 0))
            bad(file, "material.youngs_modulus", "must be > 0 MPa");
        if (!(s.poisson_ratio > -1 && s.poisson_ratio < 0.5))
            bad(file, "material.poisson_ratio", "must lie in (-1, 0.5)");
        if (s.density < 0)
            bad(file, "material.density", "must be >= 0");
    }
    const json& regions = member(j, "regions", file, "the study");
    if (!regions.is_object() || regions.empty())
        bad(file, "regions", "must be an object of named regions");
    for (const auto& [name, r] : regions.items()) {
        const std::string key = "regions." + name;
        if (!r.is_object())
            bad(file, key, "must be an object");
        StudyRegion sr;
        sr.name = name;
        if (reserved_name(name))
            bad(file, key, "'" + name + "' is a name the deck uses itself (ALL, SURFACE, OUTER, BLOCK_n, BONE, MAT_n, "
                           "STUDY_HELD): choose another");
        sr.shape = shape_of(r, file, key);
        if (r.contains("nodes")) {
            if (r["nodes"] != "all" && r["nodes"] != "surface")
                bad(file, key + ".nodes", "must be \"all\" or \"surface\"");
            sr.nodes = r["nodes"] == "surface" ? RegionNodes::surface : RegionNodes::all;
        }
        for (const auto& [k, v] : r.items()) {
            (void)v;
            if (k != "box" && k != "sphere" && k != "half_space" && k != "end" && k != "nodes")
                bad(file, key + "." + k, "is not a key of a region (box, sphere, half_space, end, nodes)");
        }
        s.regions.push_back(sr);
    }
    auto known_region = [&](const std::string& name, const std::string& key) {
        if (std::none_of(s.regions.begin(), s.regions.end(), [&](const StudyRegion& r) { return r.name == name; }))
            bad(file, key, "region '" + name + "' is not defined under regions");
    };
    const json& boundary = member(j, "boundary", file, "the study");
    if (!boundary.is_array() || boundary.empty())
        bad(file, "boundary", "must list at least one held region (a free body has no static solution)");
    for (std::size_t i = 0; i < boundary.size(); ++i) {
        const std::string key = "boundary[" + std::to_string(i) + "]";
        const json& b = boundary[i];
        only_keys(b, {"region", "fix"}, file, key);
        StudyBoundary sb;
        const json& region = member(b, "region", file, key);
        if (!region.is_string())
            bad(file, key + ".region", "must be a string");
        sb.region = region.get<std::string>();
        known_region(sb.region, key + ".region");
        if (b.contains("fix")) {
            if (!b["fix"].is_string() || b["fix"].get<std::string>().empty())
                bad(file, key + ".fix", "must name directions, e.g. \"xyz\"");
            sb.fix[0] = sb.fix[1] = sb.fix[2] = false;
            for (char c : b["fix"].get<std::string>()) {
                if (c < 'x' || c > 'z' || sb.fix[c - 'x'])
                    bad(file, key + ".fix", "must name directions among x, y, z, each once");
                sb.fix[c - 'x'] = true;
            }
        }
        s.boundary.push_back(sb);
    }
    if (j.contains("loads")) {
        const json& loads = j["loads"];
        if (!loads.is_array())
            bad(file, "loads", "must be a list");
        for (std::size_t i = 0; i < loads.size(); ++i) {
            const std::string key = "loads[" + std::to_string(i) + "]";
            StudyLoad sl;
            only_keys(loads[i], {"region", "force"}, file, key);
            const json& region = member(loads[i], "region", file, key);
            if (!region.is_string())
                bad(file, key + ".region", "must be a string");
            sl.region = region.get<std::string>();
            known_region(sl.region, key + ".region");
            sl.force = vec3(member(loads[i], "force", file, key), file, key + ".force");
            s.loads.push_back(sl);
        }
    }
    return s;
}

Study read_study(const fs::path& path)
{
    std::ifstream in(path, std::ios::binary);
    if (!in)
        throw IoError(path.string() + ": cannot open the study file");
    json j;
    try {
        j = json::parse(in);
    } catch (const json::parse_error& e) {
        throw IoError(path.string() + ": not JSON: " + e.what());
    }
    return parse_study(j, path.string());
}

std::vector<io::FeRegion> pick_regions(const Study& study, const HexMesh& reference)
{
    std::vector<io::FeRegion> out;
    for (const StudyRegion& r : study.regions) {
        io::FeRegion fr = select_region(reference, r.name, r.shape, r.nodes);
        if (fr.nodes.empty())
            throw InvalidInput("region " + r.name + " holds no node of the reference mesh (check its shape against "
                               "the template's coordinates)");
        out.push_back(std::move(fr));
    }
    return out;
}

std::vector<io::FeRegion> carry_regions(const std::vector<io::FeRegion>& regions, const HexMesh& reference,
                                        const HexMesh& subject)
{
    auto differ = [](const std::string& what) {
        throw InvalidInput("the mesh does not have the reference's numbering: " + what +
                           " (mesh every subject with the template's own seeds)");
    };
    if (reference.points.size() != subject.points.size())
        differ(std::to_string(subject.points.size()) + " nodes, the reference " + std::to_string(reference.points.size()));
    if (reference.elements.size() != subject.elements.size())
        differ(std::to_string(subject.elements.size()) + " elements, the reference " +
               std::to_string(reference.elements.size()));
    for (std::size_t e = 0; e < subject.elements.size(); ++e) {
        Hex a = reference.elements[e], b = subject.elements[e];
        std::sort(a.begin(), a.end());
        std::sort(b.begin(), b.end());
        if (a != b)
            differ("element " + std::to_string(e + 1) + " has other nodes");
    }
    auto face_nodes = [](const HexMesh& m, int e, int f) {
        std::array<int, 4> q{};
        for (std::size_t k = 0; k < 4; ++k)
            q[k] = m.elements[static_cast<std::size_t>(e)][static_cast<std::size_t>(hex::faces[static_cast<std::size_t>(f)][k])];
        std::sort(q.begin(), q.end());
        return q;
    };
    std::vector<io::FeRegion> out = regions;
    for (io::FeRegion& r : out)
        for (auto& [e, f] : r.faces) {
            const auto want = face_nodes(reference, e, f);
            int found = -1;
            for (int g = 0; g < 6 && found < 0; ++g)
                if (face_nodes(subject, e, g) == want)
                    found = g;
            if (found < 0)
                differ("element " + std::to_string(e + 1) + " has no face with the nodes of region " + r.name + "'s face");
            f = found;
        }
    return out;
}

std::vector<std::pair<int, Vec3>> nodal_forces(const StudyLoad& load, const io::FeRegion& region,
                                               const HexMesh& subject, const SubjectFrame& frame)
{
    const Vec3 f = frame.direction(load.force);
    std::map<int, double> weight;
    double total = 0;
    for (const auto& [e, lf] : region.faces) {
        const Hex& h = subject.elements.at(static_cast<std::size_t>(e));
        const auto& q = hex::faces.at(static_cast<std::size_t>(lf));
        const Vec3 a = subject.points.at(static_cast<std::size_t>(h[static_cast<std::size_t>(q[0])]));
        const Vec3 b = subject.points.at(static_cast<std::size_t>(h[static_cast<std::size_t>(q[1])]));
        const Vec3 c = subject.points.at(static_cast<std::size_t>(h[static_cast<std::size_t>(q[2])]));
        const Vec3 d = subject.points.at(static_cast<std::size_t>(h[static_cast<std::size_t>(q[3])]));
        const double area = 0.5 * (c - a).cross(d - b).norm();
        for (int k : q)
            weight[h[static_cast<std::size_t>(k)]] += area / 4.0;
        total += area;
    }
    if (!(total > 0)) {
        weight.clear();
        for (int n : region.nodes)
            weight[n] = 1.0;
        total = static_cast<double>(region.nodes.size());
    }
    std::vector<std::pair<int, Vec3>> out;
    for (const auto& [n, w] : weight)
        out.emplace_back(n, f * (w / total));
    return out;
}

std::string study_deck(const Study& study, const std::vector<io::FeRegion>& regions, const HexMesh& subject,
                       const SubjectFrame& frame, const std::vector<io::FeMaterial>& materials)
{
    io::FeExportOptions o;
    o.element_type = study.element_type;
    o.regions = regions;
    io::FeMaterial m;
    m.name = "BONE";
    m.youngs_modulus = study.youngs_modulus;
    m.poisson_ratio = study.poisson_ratio;
    m.density = study.density;
    m.elements.resize(subject.elements.size());
    for (std::size_t e = 0; e < m.elements.size(); ++e)
        m.elements[e] = static_cast<int>(e);
    o.materials = materials.empty() ? std::vector<io::FeMaterial>{m} : materials;
    for (const io::FeRegion& r : regions) {
        for (int n : r.nodes)
            if (n < 0 || static_cast<std::size_t>(n) >= subject.points.size())
                throw InvalidInput("study " + study.name + ": region " + r.name + " names node " + std::to_string(n + 1) +
                                   " but the mesh has " + std::to_string(subject.points.size()) +
                                   " (not the reference's numbering)");
        for (int e : r.elements)
            if (e < 0 || static_cast<std::size_t>(e) >= subject.elements.size())
                throw InvalidInput("study " + study.name + ": region " + r.name + " names element " +
                                   std::to_string(e + 1) + " but the mesh has " +
                                   std::to_string(subject.elements.size()) + " (not the reference's numbering)");
    }
    std::string out = io::abaqus_text(subject, o, "study.inp");

    out += "** Study " + study.name + ": the template's frame on this subject, x_subject = " + real(frame.scale) +
           " R x_template + t";
    out += frame.mirrored ? " (a mirror image of the template)\n" : "\n";
    for (int r = 0; r < 3; ++r)
        out += "** R row " + std::to_string(r + 1) + ": " + real(frame.rotation(r, 0)) + ", " + real(frame.rotation(r, 1)) +
               ", " + real(frame.rotation(r, 2)) + "\n";
    out += "** t: " + real(frame.translation.x()) + ", " + real(frame.translation.y()) + ", " +
           real(frame.translation.z()) + " mm\n";

    // Every held node once, in one set whose reaction is printed: regions held twice, or that
    // overlap, would otherwise have their reactions counted twice.
    std::vector<char> held(subject.points.size(), 0);
    for (const StudyBoundary& b : study.boundary) {
        const auto region = std::find_if(regions.begin(), regions.end(), [&](const io::FeRegion& r) { return r.name == b.region; });
        if (region == regions.end())
            throw InvalidInput("study " + study.name + ": boundary condition on region '" + b.region + "', which is not picked");
        for (int n : region->nodes)
            held[static_cast<std::size_t>(n)] = 1;
    }
    out += "*NSET, NSET=STUDY_HELD\n";
    {
        int on_line = 0;
        for (std::size_t n = 0; n < held.size(); ++n)
            if (held[n] != 0) {
                out += (on_line > 0 ? ", " : "") + std::to_string(n + 1);
                if (++on_line == 16) {
                    out += "\n";
                    on_line = 0;
                }
            }
        if (on_line > 0)
            out += "\n";
    }
    out += "*STEP\n*STATIC\n*BOUNDARY\n";
    for (const StudyBoundary& b : study.boundary)
        for (int k = 0; k < 3; ++k)
            if (b.fix[k])
                out += b.region + ", " + std::to_string(k + 1) + ", " + std::to_string(k + 1) + "\n";
    bool any_load = false;
    for (const StudyLoad& l : study.loads) {
        const auto region = std::find_if(regions.begin(), regions.end(), [&](const io::FeRegion& r) { return r.name == l.region; });
        if (region == regions.end())
            throw InvalidInput("study " + study.name + ": load on region '" + l.region + "', which is not picked");
        const Vec3 f = frame.direction(l.force);
        out += "** load on " + l.region + ": " + real(l.force.x()) + ", " + real(l.force.y()) + ", " + real(l.force.z()) +
               " N in the template's frame = " + real(f.x()) + ", " + real(f.y()) + ", " + real(f.z()) + " N here\n";
        out += "*CLOAD\n";
        for (const auto& [n, fn] : nodal_forces(l, *region, subject, frame))
            for (int k = 0; k < 3; ++k)
                if (fn[k] != 0)
                    out += std::to_string(n + 1) + ", " + std::to_string(k + 1) + ", " + real(fn[k]) + "\n";
        any_load = true;
    }
    (void)any_load;
    out += "*NODE PRINT, NSET=STUDY_HELD, TOTALS=ONLY\nRF\n";
    // ELSE with TOTALS=ONLY prints the total strain energy of the set (ENER would print densities).
    out += "*EL PRINT, ELSET=ALL, TOTALS=ONLY\nELSE\n";
    out += "*NODE FILE\nU\n*EL FILE\nS\n*END STEP\n";
    return out;
}

nlohmann::json to_json(const StudyResult& r)
{
    json j;
    j["converged"] = r.converged;
    if (!r.message.empty())
        j["message"] = r.message;
    // A run that did not converge has no figures: null, never a zero that reads as a result.
    auto figure = [&](double v) { return r.converged ? json(v) : json(nullptr); };
    j["max_displacement_mm"] = figure(r.max_displacement);
    j["von_mises_MPa"] = {{"p50", figure(r.von_mises_p50)}, {"p95", figure(r.von_mises_p95)}, {"max", figure(r.von_mises_max)}};
    j["strain_energy_mJ"] = figure(r.strain_energy);
    j["applied_force_N"] = {r.applied_force.x(), r.applied_force.y(), r.applied_force.z()};
    j["reaction_N"] = r.converged ? json{r.reaction.x(), r.reaction.y(), r.reaction.z()} : json(nullptr);
    j["balance"] = figure(r.balance);
    json f;
    f["rotation"] = json::array();
    for (int i = 0; i < 3; ++i)
        f["rotation"].push_back({r.frame.rotation(i, 0), r.frame.rotation(i, 1), r.frame.rotation(i, 2)});
    f["translation_mm"] = {r.frame.translation.x(), r.frame.translation.y(), r.frame.translation.z()};
    f["scale"] = r.frame.scale;
    f["mirrored"] = r.frame.mirrored;
    f["rms_residual_mm"] = r.frame.rms_residual;
    j["frame"] = f;
    j["regions"] = json::array();
    for (const auto& g : r.regions)
        j["regions"].push_back({{"name", g.name},
                                {"nodes", g.nodes},
                                {"elements", g.elements},
                                {"faces", g.faces},
                                {"von_mises_p95_MPa", figure(g.von_mises_p95)},
                                {"max_displacement_mm", figure(g.max_displacement)}});
    j["ccx_seconds"] = r.seconds;
    j["materials"] = r.materials;
    j["ct_inside_fraction"] = r.ct_inside_fraction;
    return j;
}

StudyResult solve_study(const Study& study, const HexMesh& reference, const HexMesh& subject, const fs::path& outdir,
                        const SolveStudyOptions& options, const ProgressCallback& progress)
{
    if (io::is_quadratic(study.element_type))
        throw InvalidInput("study " + study.name + ": studies solve linear elements (c3d8, c3d8r, c3d8i) for now");
    const std::vector<io::FeRegion> picked = pick_regions(study, reference);
    const std::vector<io::FeRegion> regions = carry_regions(picked, reference, subject);
    StudyResult r;
    r.frame = fit_subject_frame(reference.points, subject.points);
    for (const StudyLoad& l : study.loads)
        r.applied_force += r.frame.direction(l.force);

    const std::vector<fs::path> outputs = {outdir / "study.inp", outdir / "results.json", outdir / "results.vtu",
                                           outdir / "von_mises.png"};
    // results.json is written last: without it, what the folder holds is an unfinished run
    // (interrupted, say), replaced without asking.
    if (!options.force && fs::exists(outputs[1]))
        throw IoError(outputs[1].string() + ": exists; use --force to replace the study's results");
    CalculixOptions co;
    co.executable = options.ccx;
    co.threads = options.threads;
    co.timeout = options.timeout;
    if (find_calculix(co).empty())
        throw IoError((options.ccx.empty() ? std::string("ccx") : options.ccx.string()) +
                      ": CalculiX not found (install calculix-ccx, or give --ccx PATH or HEXMAP_CCX); nothing written");
    // Everything that can fail before the solve (the CT, the deck) comes before the folder is
    // touched: a study that cannot be set up leaves earlier results as they were.
    report(progress, MessageKind::stage, "study " + study.name + ": deck");
    std::vector<io::FeMaterial> materials;
    if (study.ct_material) {
        if (options.ct.empty())
            throw InvalidInput("study " + study.name + " takes the bone material from each subject's CT: give the CT "
                               "(--ct, or the manifest's ct column)");
        report(progress, MessageKind::stage, "study " + study.name + ": material from " + options.ct.string());
        const io::ScalarImage ct = io::read_image(options.ct);
        BoneMaterialResult bm;
        try {
            bm = assign_bone_material(subject, ct, *study.ct_material);
        } catch (const InvalidInput& e) {
            throw InvalidInput(options.ct.string() + ": " + e.what());
        }
        materials = bm.materials;
        r.materials = static_cast<int>(materials.size());
        r.ct_inside_fraction = bm.inside_fraction;
        for (const auto& b : bm.bins)
            report(progress, MessageKind::info,
                   "  material E " + real(b.youngs_modulus) + " MPa: " + std::to_string(b.elements.size()) + " elements");
    }
    const std::string deck = study_deck(study, regions, subject, r.frame, materials);
    std::error_code ec;
    fs::create_directories(outdir, ec);
    if (ec)
        throw IoError(outdir.string() + ": cannot create: " + ec.message());
    for (const fs::path& p : outputs)
        fs::remove(p, ec);
    io::write_atomically(outputs[0], [&](const fs::path& tmp) {
        std::ofstream out(tmp, std::ios::binary);
        out << deck;
        if (!out.flush())
            throw IoError(outputs[0].string() + ": cannot write");
    });

    report(progress, MessageKind::stage, "study " + study.name + ": CalculiX");
    const CalculixRun run = run_calculix(outputs[0], co);
    r.seconds = run.seconds;
    r.converged = run.converged;
    r.message = run.error;

    std::vector<double> vm_of_node(subject.points.size(), 0.0), u_of_node(subject.points.size(), 0.0);
    std::vector<Vec3> u(subject.points.size(), Vec3::Zero());
    if (r.converged) {
        const io::FrdResults frd = io::read_frd(run.frd);
        const io::FrdResultSet* disp = io::last_frd_set(frd, "DISP");
        const io::FrdResultSet* stress = io::last_frd_set(frd, "STRESS");
        if (!disp || !stress) {
            r.converged = false;
            r.message = run.frd.string() + ": no DISP or STRESS results";
        } else {
            const Eigen::VectorXd vm = io::von_mises(*stress);
            for (std::size_t row = 0; row < stress->node_ids.size(); ++row) {
                const long long id = stress->node_ids[row];
                if (id >= 1 && static_cast<std::size_t>(id) <= subject.points.size())
                    vm_of_node[static_cast<std::size_t>(id - 1)] = vm(static_cast<Eigen::Index>(row));
            }
            for (std::size_t row = 0; row < disp->node_ids.size(); ++row) {
                const long long id = disp->node_ids[row];
                if (id < 1 || static_cast<std::size_t>(id) > subject.points.size())
                    continue;
                const auto i = static_cast<std::size_t>(id - 1);
                const auto k = static_cast<Eigen::Index>(row);
                u[i] = Vec3(disp->values(k, 0), disp->values(k, 1), disp->values(k, 2));
                u_of_node[i] = u[i].norm();
            }
            r.max_displacement = *std::max_element(u_of_node.begin(), u_of_node.end());
            r.von_mises_p50 = percentile(vm_of_node, 0.50);
            r.von_mises_p95 = percentile(vm_of_node, 0.95);
            r.von_mises_max = *std::max_element(vm_of_node.begin(), vm_of_node.end());

            const std::vector<io::DatBlock> dat = io::read_ccx_dat(run.dat);
            const io::DatBlock* rf = io::last_dat_block(dat, "total force", "STUDY_HELD");
            if (rf && !rf->rows.empty() && rf->rows.back().values.size() >= 3)
                r.reaction = Vec3(rf->rows.back().values[0], rf->rows.back().values[1], rf->rows.back().values[2]);
            else {
                r.converged = false;
                r.message = run.dat.string() + ": no total reaction of the held nodes";
            }
            if (const io::DatBlock* en = io::last_dat_block(dat, "total internal energy", "ALL");
                en && !en->rows.empty() && !en->rows.back().values.empty())
                r.strain_energy = en->rows.back().values[0];
            const double applied = r.applied_force.norm();
            r.balance = applied > 0 ? (r.reaction + r.applied_force).norm() / applied : r.reaction.norm();
        }
    }
    for (const io::FeRegion& g : regions) {
        StudyResult::Region out{g.name, static_cast<int>(g.nodes.size()), static_cast<int>(g.elements.size()),
                                static_cast<int>(g.faces.size()), 0.0, 0.0};
        std::vector<double> v;
        for (int n : g.nodes) {
            v.push_back(vm_of_node[static_cast<std::size_t>(n)]);
            out.max_displacement = std::max(out.max_displacement, u_of_node[static_cast<std::size_t>(n)]);
        }
        out.von_mises_p95 = percentile(v, 0.95);
        r.regions.push_back(out);
    }

    if (r.converged) {
        io::MeshWriteOptions wo;
        io::CellArray d{"displacement", 3, {}}, vm{"von_mises", 1, vm_of_node};
        for (const Vec3& x : u)
            d.values.insert(d.values.end(), {x.x(), x.y(), x.z()});
        wo.point_data = {d, vm};
        io::write_hex_mesh(outputs[2], subject, wo);
        if (options.picture && !options.picture(outputs[2], outputs[3]))
            report(progress, MessageKind::warning, "study " + study.name + ": the results picture could not be drawn");
    }
    json j = to_json(r);
    j["study"] = study.name;
    j["element_type"] = std::string(study.element_type == io::FeElementType::c3d8    ? "C3D8"
                                    : study.element_type == io::FeElementType::c3d8r ? "C3D8R"
                                                                                     : "C3D8I");
    write_json(outputs[1], j);
    return r;
}

namespace {

constexpr double balance_tolerance = 1e-3;

/// The template meshed on its own surface: the study's frame and the numbering of every subject.
fs::path make_reference(const json& plan, const fs::path& dir, const ProgressCallback& progress)
{
    const fs::path refdir = dir / "study" / "reference";
    const fs::path mesh = refdir / "mesh.vtu";
    if (fs::exists(mesh))
        return mesh;
    if (!plan.contains("template") || !plan.contains("template_surface"))
        throw InvalidInput((dir / "plan.json").string() + ": no template or template_surface to make the study's reference from");
    RunOptions o;
    o.template_blocks = plan["template"].get<std::string>();
    o.template_surface = plan["template_surface"].get<std::string>();
    o.target = o.template_surface;
    o.outdir = refdir;
    report(progress, MessageKind::stage, "study reference: the template meshed on its own surface");
    const RunOutcome out = run_subject(o, progress);
    if (out.status != RunStatus::pass && out.status != RunStatus::goals_missed)
        throw InvalidInput("the study's reference (the template " + o.template_blocks.string() +
                           " meshed on its own surface) failed: " + out.message);
    return mesh;
}

} // namespace

CohortStudyResult run_cohort_study(const Study& study, const fs::path& dir, const CohortStudyOptions& options,
                                   const ProgressCallback& progress)
{
    const auto t0 = std::chrono::steady_clock::now();
    const json plan = read_json(dir / "plan.json");
    if (!plan.contains("subjects") || !plan["subjects"].is_array())
        throw InvalidInput((dir / "plan.json").string() + ": not a plan (no subjects)");
    std::vector<std::string> ids;
    std::map<std::string, fs::path> ct_of;
    for (const json& s : plan["subjects"]) {
        ids.push_back(s.at("subject").get<std::string>());
        if (s.contains("ct") && s["ct"].is_string())
            ct_of[ids.back()] = s["ct"].get<std::string>();
    }
    for (const std::string& want : options.subjects)
        if (std::find(ids.begin(), ids.end(), want) == ids.end())
            throw InvalidInput("subject " + want + " is not in " + (dir / "plan.json").string());

    CohortStudyResult r;
    r.reference = options.reference_mesh.empty() ? make_reference(plan, dir, progress) : options.reference_mesh;
    const HexMesh reference = io::read_hex_mesh(r.reference);
    const auto picked = pick_regions(study, reference);
    for (const io::FeRegion& g : picked)
        report(progress, MessageKind::info,
               "region " + g.name + ": " + std::to_string(g.nodes.size()) + " nodes, " +
                   std::to_string(g.elements.size()) + " elements, " + std::to_string(g.faces.size()) +
                   " boundary faces on the reference");

    for (const std::string& id : ids) {
        if (options.reference_only)
            break;
        if (!options.subjects.empty() &&
            std::find(options.subjects.begin(), options.subjects.end(), id) == options.subjects.end())
            continue;
        CohortStudySubject cs;
        cs.subject = id;
        const fs::path sdir = dir / "subjects" / id;
        int code = -1;
        {
            std::ifstream in(sdir / "exit_code");
            in >> code;
        }
        if ((code != 0 && code != 7) || !fs::exists(sdir / "mesh.vtu")) {
            cs.status = "no_mesh";
            cs.message = code < 0 ? "not run" : "its run failed (exit " + std::to_string(code) + ")";
            ++r.no_mesh;
        } else {
            try {
                const HexMesh subject = io::read_hex_mesh(sdir / "mesh.vtu");
                SolveStudyOptions so = options.solve;
                if (const auto it = ct_of.find(id); it != ct_of.end())
                    so.ct = it->second;
                cs.result = solve_study(study, reference, subject, sdir / "study", so);
                cs.status = cs.result.converged ? "converged" : "not_converged";
                cs.message = cs.result.message;
                ++(cs.result.converged ? r.converged : r.not_converged);
            } catch (const Error& e) {
                cs.status = "failed";
                cs.message = (sdir / "mesh.vtu").string() + ": " + e.what();
                ++r.failed;
            }
        }
        char line[320];
        if (cs.status == "converged")
            std::snprintf(line, sizeof line,
                          "  %s: converged in %.1f s: max displacement %.3f mm, von Mises p95 %.2f MPa, reaction "
                          "balances the load to %.1e%s",
                          id.c_str(), cs.result.seconds, cs.result.max_displacement, cs.result.von_mises_p95,
                          cs.result.balance, cs.result.frame.mirrored ? " (mirror image of the template)" : "");
        else
            std::snprintf(line, sizeof line, "  %s: %s: %s", id.c_str(), cs.status.c_str(), cs.message.c_str());
        report(progress, MessageKind::info, line);
        r.subjects.push_back(std::move(cs));
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
}

int study_exit_code(const CohortStudyResult& r)
{
    for (const CohortStudySubject& s : r.subjects)
        if (s.status != "converged" || !(s.result.balance <= balance_tolerance))
            return 8;
    return 0;
}

} // namespace hexmap::workflow
