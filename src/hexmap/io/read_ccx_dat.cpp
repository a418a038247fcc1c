// Reader of the print tables of CalculiX .dat files. The numbers are separated by blanks
// (CalculiX writes them with 1X before each E13.6 field), so rows are split at whitespace.
#include "hexmap/io/read_ccx_dat.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hexmap/core/errors.h"
#include "hexmap/io/io_detail.h"

namespace hexmap::io {

namespace {

std::string_view trim(std::string_view s)
{
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t'))
        s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t'))
        s.remove_suffix(1);
    return s;
}

/// A number as C or Fortran writes it; Fortran drops the E of a three-digit exponent
/// ("1.23456-100"). A value too small for a double reads as 0; one too large is refused.
bool parse_real(std::string_view s, double& out)
{
    if (!s.empty() && s.front() == '+')
        s.remove_prefix(1);
    if (s.empty())
        return false;
    const char* const end = s.data() + s.size();
    const auto [p, ec] = std::from_chars(s.data(), end, out, std::chars_format::general);
    if (p == end) {
        if (ec == std::errc())
            return std::isfinite(out);
        if (ec != std::errc::result_out_of_range)
            return false;
        // out of range: underflow when the exponent is negative
        const std::size_t e = s.find_first_of("eE");
        if (e == std::string_view::npos || e + 1 >= s.size() || s[e + 1] != '-')
            return false;
        out = s.front() == '-' ? -0.0 : 0.0;
        return true;
    }
    // Fortran's mantissa and signed exponent without E
    if (ec != std::errc() || (*p != '+' && *p != '-') || p == s.data() || p[-1] < '0' || p[-1] > '9')
        return false;
    const double mantissa = out;
    std::int64_t exponent = 0;
    const auto [q, ec2] = std::from_chars(p + (*p == '+' ? 1 : 0), end, exponent);
    if (ec2 != std::errc() || q != end || exponent < -400 || exponent > 400)
        return false;
    out = mantissa * std::pow(10.0, static_cast<double>(exponent));
    return std::isfinite(out);
}

std::vector<std::string_view> tokens(std::string_view line)
{
    std::vector<std::string_view> out;
    std::size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && (line[i] == ' ' || line[i] == '\t'))
            ++i;
        const std::size_t b = i;
        while (i < line.size() && line[i] != ' ' && line[i] != '\t')
            ++i;
        if (i > b)
            out.push_back(line.substr(b, i - b));
    }
    return out;
}

/// The numbers of a line, or nothing when a token is not a number.
std::optional<std::vector<double>> numbers(const std::vector<std::string_view>& t)
{
    std::vector<double> v(t.size());
    for (std::size_t k = 0; k < t.size(); ++k)
        if (!parse_real(t[k], v[k]))
            return std::nullopt;
    return v;
}

bool equal_nocase(std::string_view a, std::string_view b)
{
    return a.size() == b.size() && detail::lower(a) == detail::lower(b);
}

/// A table header: "<quantity> [(<names>)] for set <set> and time <t>".
struct Header {
    DatBlock block;
    std::size_t ids = 1; ///< leading integer columns of a row: id, and integration point
};

std::optional<Header> header_of(std::string_view line, std::size_t i, const std::string& name)
{
    const std::size_t for_set = line.find(" for set ");
    if (for_set == std::string_view::npos)
        return std::nullopt;
    const std::size_t and_time = line.find(" and time ", for_set);
    if (and_time == std::string_view::npos)
        return std::nullopt;
    Header h;
    DatBlock& b = h.block;
    b.line = static_cast<int>(i + 1);
    std::string_view what = trim(line.substr(0, for_set));
    if (const std::size_t open = what.find('('); open != std::string_view::npos) {
        const std::size_t close = what.find(')', open);
        if (close == std::string_view::npos)
            detail::fail(name, "line " + std::to_string(i + 1) + ": the header's list of columns has no ')'");
        std::string_view list = what.substr(open + 1, close - open - 1);
        what = trim(what.substr(0, open));
        bool leading = true;
        while (true) {
            const std::size_t comma = list.find(',');
            const std::string_view c = trim(list.substr(0, comma));
            const std::string lc = detail::lower(c);
            if (leading && (lc == "elem" || lc == "element" || lc == "node")) {
                // the id, which every row has anyway
            } else if (leading && lc.rfind("integ", 0) == 0) {
                h.ids = 2;
            } else if (!c.empty()) {
                leading = false;
                b.columns.emplace_back(c);
            }
            if (comma == std::string_view::npos)
                break;
            list = list.substr(comma + 1);
        }
    }
    b.quantity = std::string(what);
    b.set = std::string(trim(line.substr(for_set + 9, and_time - for_set - 9)));
    const std::string_view t = trim(line.substr(and_time + 10));
    if (!parse_real(t, b.time))
        detail::fail(name, "line " + std::to_string(i + 1) + ": the header's time " + detail::shown(t) +
                               " is not a number");
    b.totals = detail::lower(b.quantity).rfind("total", 0) == 0;
    if (b.totals)
        h.ids = 0;
    return h;
}

} // namespace

std::vector<DatBlock> parse_ccx_dat(std::string_view text, const std::string& name)
{
    std::vector<DatBlock> out;
    bool open = false;      // a table is open: rows go to `current`
    Header current;
    std::size_t width = 0;  // values per row of the open table; 0 before its first row
    auto close = [&]() {
        if (open)
            out.push_back(std::move(current.block));
        open = false;
        width = 0;
    };
    std::size_t b = 0;
    for (std::size_t i = 0; b < text.size(); ++i) {
        std::size_t e = text.find('\n', b);
        if (e == std::string_view::npos)
            e = text.size();
        std::string_view line = text.substr(b, e - b);
        b = e + 1;
        if (!line.empty() && line.back() == '\r')
            line.remove_suffix(1);
        for (char c : line)
            if (static_cast<unsigned char>(c) < 0x20 && c != '\t')
                detail::fail(name, "line " + std::to_string(i + 1) + ": binary data in a .dat file");
        const auto t = tokens(line);
        if (t.empty())
            continue;
        if (auto h = header_of(line, i, name)) {
            close();
            current = std::move(*h);
            open = true;
            continue;
        }
        const auto v = numbers(t);
        if (!v) {
            close(); // text that is not a table of the prints ends the open one
            continue;
        }
        if (!open)
            continue;
        const std::size_t ids = current.ids;
        if (v->size() <= ids)
            detail::fail(name, "line " + std::to_string(i + 1) + ": a row of " + std::to_string(v->size()) +
                                   " numbers in the table of line " + std::to_string(current.block.line) +
                                   ", which has " + std::to_string(ids) + " id column(s) before its values");
        DatRow r;
        for (std::size_t k = 0; k < ids; ++k) {
            std::int64_t id = 0;
            if (!detail::parse_int(t[k], id) || id < 0 || (k == 1 && id > 1000000))
                detail::fail(name, "line " + std::to_string(i + 1) + ": " + detail::shown(t[k]) +
                                       " is not an id (a non-negative integer)");
            if (k == 0)
                r.id = id;
            else
                r.integration_point = static_cast<int>(id);
        }
        r.values.assign(v->begin() + static_cast<std::ptrdiff_t>(ids), v->end());
        if (width == 0)
            width = r.values.size();
        else if (r.values.size() != width)
            detail::fail(name, "line " + std::to_string(i + 1) + ": a row of " + std::to_string(r.values.size()) +
                                   " values in the table of line " + std::to_string(current.block.line) +
                                   " whose rows have " + std::to_string(width));
        current.block.rows.push_back(std::move(r));
    }
    close();
    return out;
}

std::vector<DatBlock> read_ccx_dat(const std::filesystem::path& path)
{
    const std::string text = detail::read_file(path);
    return parse_ccx_dat(text, path.string());
}

const DatBlock* last_dat_block(const std::vector<DatBlock>& blocks, std::string_view quantity, std::string_view set)
{
    for (auto it = blocks.rbegin(); it != blocks.rend(); ++it)
        if (equal_nocase(it->quantity, quantity) && equal_nocase(it->set, set))
            return &*it;
    return nullptr;
}

} // namespace hexmap::io
