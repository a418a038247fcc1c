#include "hexmap/workflow/manifest.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <set>
#include <sstream>

#include "hexmap/core/errors.h"

namespace hexmap::workflow {

namespace {

/// Splits one CSV record (quotes as in RFC 4180, within one line).
std::vector<std::string> split_csv(const std::string& line, const std::string& where)
{
    std::vector<std::string> fields(1);
    bool quoted = false;
    for (size_t i = 0; i < line.size(); ++i) {
        const char c = line[i];
        if (quoted) {
            if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
                fields.back() += '"';
                ++i;
            } else if (c == '"') {
                quoted = false;
            } else {
                fields.back() += c;
            }
        } else if (c == '"') {
            quoted = true;
        } else if (c == ',') {
            fields.emplace_back();
        } else {
            fields.back() += c;
        }
    }
    if (quoted)
        throw InvalidInput(where + ": a quote is not closed");
    for (std::string& f : fields) {
        const auto b = f.find_first_not_of(" \t\r");
        const auto e = f.find_last_not_of(" \t\r");
        f = b == std::string::npos ? std::string() : f.substr(b, e - b + 1);
    }
    return fields;
}

std::string lower(std::string s)
{
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return s;
}

} // namespace

Manifest read_manifest(const fs::path& file, const ManifestOptions& options)
{
    std::ifstream in(file);
    if (!in)
        throw IoError(file.string() + ": cannot read the manifest");
    Manifest m;
    m.file = fs::absolute(file).lexically_normal();
    const fs::path base = m.file.parent_path();
    if (!options.template_side.empty() && options.template_side != "left" && options.template_side != "right")
        throw InvalidInput("template side must be left or right, got '" + options.template_side + "'");
    std::string line;
    int number = 0;
    std::vector<std::string> header;
    int col_subject = -1, col_surface = -1, col_side = -1, col_mirror = -1, col_options = -1, col_ct = -1;
    std::set<std::string> seen;
    while (std::getline(in, line)) {
        ++number;
        if (number == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0)
            line.erase(0, 3); // the byte-order mark spreadsheets put before UTF-8 text
        const std::string where = file.string() + ":" + std::to_string(number);
        const auto first = line.find_first_not_of(" \t\r");
        if (first == std::string::npos || line[first] == '#')
            continue;
        std::vector<std::string> f = split_csv(line, where);
        if (header.empty()) {
            header = f;
            for (size_t i = 0; i < f.size(); ++i) {
                const std::string n = lower(f[i]);
                int* col = n == "subject" ? &col_subject
                           : n == "surface" ? &col_surface
                           : n == "side"    ? &col_side
                           : n == "mirror"  ? &col_mirror
                           : n == "options" ? &col_options
                           : n == "ct"      ? &col_ct
                                            : nullptr;
                if (!col)
                    throw InvalidInput(where + ": unknown column '" + f[i] +
                                       "' (the columns are subject, surface, side, mirror, options, ct)");
                if (*col >= 0)
                    throw InvalidInput(where + ": column '" + f[i] + "' given twice");
                *col = static_cast<int>(i);
            }
            if (col_subject < 0 || col_surface < 0)
                throw InvalidInput(where + ": the header must name the columns subject and surface (got '" + line + "')");
            continue;
        }
        if (f.size() > header.size())
            throw InvalidInput(where + ": " + std::to_string(f.size()) + " fields, the header has " +
                               std::to_string(header.size()));
        f.resize(header.size());
        ManifestEntry e;
        e.line = number;
        e.subject = f[static_cast<size_t>(col_subject)];
        if (e.subject.empty())
            throw InvalidInput(where + ": no subject");
        for (char c : e.subject)
            if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-'))
                throw InvalidInput(where + ": subject '" + e.subject +
                                   "' may hold only letters, digits, '.', '_' and '-' (it names a folder)");
        if (e.subject == "." || e.subject == "..")
            throw InvalidInput(where + ": subject '" + e.subject + "' cannot name a folder");
        if (!seen.insert(e.subject).second)
            throw InvalidInput(where + ": subject '" + e.subject + "' appears twice");
        const std::string surface = f[static_cast<size_t>(col_surface)];
        if (surface.empty())
            throw InvalidInput(where + ": subject '" + e.subject + "' has no surface");
        e.surface = (fs::path(surface).is_absolute() ? fs::path(surface) : base / surface).lexically_normal();
        if (col_side >= 0) {
            e.side = lower(f[static_cast<size_t>(col_side)]);
            if (e.side == "l")
                e.side = "left";
            if (e.side == "r")
                e.side = "right";
            if (!e.side.empty() && e.side != "left" && e.side != "right")
                throw InvalidInput(where + ": side '" + f[static_cast<size_t>(col_side)] + "' must be left or right");
            if (!e.side.empty() && options.template_side.empty())
                throw InvalidInput(where + ": subject '" + e.subject + "' has a side but the template's is not given "
                                   "(--template-side left|right)");
            if (!e.side.empty() && e.side != options.template_side)
                e.mirror_axis = options.side_mirror_axis;
        }
        if (col_mirror >= 0) {
            const std::string ax = lower(f[static_cast<size_t>(col_mirror)]);
            if (ax == "x" || ax == "y" || ax == "z")
                e.mirror_axis = ax[0] - 'x';
            else if (ax == "none" || ax == "no")
                e.mirror_axis = -1;
            else if (!ax.empty())
                throw InvalidInput(where + ": mirror '" + f[static_cast<size_t>(col_mirror)] + "' must be x, y or z");
        }
        if (col_ct >= 0 && !f[static_cast<size_t>(col_ct)].empty()) {
            const fs::path ct = f[static_cast<size_t>(col_ct)];
            e.ct = (ct.is_absolute() ? ct : base / ct).lexically_normal();
        }
        if (col_options >= 0) {
            std::istringstream words(f[static_cast<size_t>(col_options)]);
            for (std::string w; words >> w;)
                e.options.push_back(w);
        }
        m.subjects.push_back(std::move(e));
    }
    if (header.empty())
        throw InvalidInput(file.string() + ": empty manifest (a header naming subject and surface, then a line per subject)");
    if (m.subjects.empty())
        throw InvalidInput(file.string() + ": the manifest lists no subject");
    return m;
}

} // namespace hexmap::workflow
