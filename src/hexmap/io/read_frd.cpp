// Reader of CalculiX ASCII result files (.frd). The format is column-based (Fortran edit
// descriptors in the CalculiX GraphiX manual), so every field is cut at its columns.
#include "hexmap/io/read_frd.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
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

/// Columns [begin, begin + width) of a line, shorter (or empty) past its end.
std::string_view columns(std::string_view line, std::size_t begin, std::size_t width)
{
    if (begin >= line.size())
        return {};
    return line.substr(begin, width);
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

/// The lines of the file (without line breaks) and the helpers that cut their fields.
class Lines {
public:
    Lines(std::string_view text, const std::string& name) : name_(name)
    {
        std::size_t b = 0;
        while (b < text.size()) {
            std::size_t e = text.find('\n', b);
            if (e == std::string_view::npos)
                e = text.size();
            std::string_view l = text.substr(b, e - b);
            if (!l.empty() && l.back() == '\r')
                l.remove_suffix(1);
            lines_.push_back(l);
            b = e + 1;
        }
    }

    [[nodiscard]] std::size_t size() const { return lines_.size(); }

    /// Line `i` (0-based), refused when it holds bytes no text file has.
    [[nodiscard]] std::string_view at(std::size_t i) const
    {
        const std::string_view l = lines_[i];
        for (char c : l) {
            const auto u = static_cast<unsigned char>(c);
            if (u < 0x20 && c != '\t')
                fail(i, "binary data: only ASCII frd files are read (write the results as ASCII)");
        }
        return l;
    }

    [[noreturn]] void fail(std::size_t i, const std::string& what) const
    {
        detail::fail(name_, "line " + std::to_string(i + 1) + ": " + what);
    }

    long long integer(std::size_t i, std::size_t begin, std::size_t width, const char* what) const
    {
        const std::string_view f = trim(columns(lines_[i], begin, width));
        std::int64_t v = 0;
        if (f.empty() || !detail::parse_int(f, v))
            fail(i, std::string(what) + " (an integer in columns " + std::to_string(begin + 1) + "-" +
                        std::to_string(begin + width) + ") expected, found " + detail::shown(f));
        return v;
    }

    /// An integer field that may be left blank (0).
    long long integer_or_zero(std::size_t i, std::size_t begin, std::size_t width, const char* what) const
    {
        if (trim(columns(lines_[i], begin, width)).empty())
            return 0;
        return integer(i, begin, width, what);
    }

    /// An integer that must fit an int and lie in [lo, hi].
    int small(std::size_t i, std::size_t begin, std::size_t width, const char* what, long long lo, long long hi,
              bool blank_is_zero = false) const
    {
        const long long v = blank_is_zero ? integer_or_zero(i, begin, width, what) : integer(i, begin, width, what);
        if (v < lo || v > hi)
            fail(i, std::string(what) + " " + std::to_string(v) + " is out of range");
        return static_cast<int>(v);
    }

    double real(std::size_t i, std::size_t begin, const char* what) const
    {
        const std::string_view raw = columns(lines_[i], begin, 12);
        const std::string_view f = trim(raw);
        double v = 0;
        if (raw.size() < 12 || f.empty() || !parse_real(f, v))
            fail(i, std::string(what) + " (a number in columns " + std::to_string(begin + 1) + "-" +
                        std::to_string(begin + 12) + ") expected, found " + detail::shown(raw));
        return v;
    }

private:
    std::vector<std::string_view> lines_;
    const std::string& name_;
};

/// Key of a line inside a block: columns 2-3 ("-1", "-2", "-3", "-4", "-5", "-6"), 0 if none.
int block_key(std::string_view line)
{
    const std::string_view k = columns(line, 1, 2);
    if (k.size() == 2 && k[0] == '-' && k[1] >= '1' && k[1] <= '9')
        return -(k[1] - '0');
    return 0;
}

/// Width of node and element ids: 5 (short format, 0) or 10 (long format, 1); binary refused.
std::size_t id_width(const Lines& lines, std::size_t i, std::size_t col, std::size_t width)
{
    const int format = lines.small(i, col, width, "format indicator", 0, 9);
    if (format == 2 || format == 3)
        lines.fail(i, "binary frd (format indicator " + std::to_string(format) +
                          "): only ASCII frd files are read (write the results as ASCII)");
    if (format != 0 && format != 1)
        lines.fail(i, "unknown format indicator " + std::to_string(format));
    return format == 0 ? 5 : 10;
}

/// Nodes per frd element type (0: a type this reader does not know).
std::size_t nodes_of_type(int type)
{
    switch (type) {
    case 1: return 8;   // he8
    case 2: return 6;   // pe6
    case 3: return 4;   // te4
    case 4: return 20;  // he20
    case 5: return 15;  // pe15
    case 6: return 10;  // te10
    case 7: return 3;   // tr3
    case 8: return 6;   // tr6
    case 9: return 4;   // qu4
    case 10: return 8;  // qu8
    case 11: return 2;  // be2
    case 12: return 3;  // be3
    default: return 0;
    }
}

class Parser {
public:
    Parser(std::string_view text, const std::string& name) : lines_(text, name) {}

    FrdResults run()
    {
        bool ended = false;
        while (i_ < lines_.size()) {
            const std::string_view line = lines_.at(i_);
            const std::string_view t = trim(line);
            if (t.empty()) {
                ++i_;
                continue;
            }
            if (t == "9999") {
                ended = true;
                break;
            }
            const std::string_view key = trim(columns(line, 0, 5));
            const char code = line.size() > 5 ? line[5] : ' ';
            if (key == "1" && (code == 'C' || code == 'U')) {
                ++i_;
            } else if (key == "1" && code == 'P') {
                parameter(line);
                ++i_;
            } else if (key == "2" && code == 'C') {
                nodes();
            } else if (key == "3" && code == 'C') {
                elements();
            } else if (key == "100" && code == 'C') {
                result_block();
            } else {
                lines_.fail(i_, "unknown record " + detail::shown(t) + " (not a CalculiX frd file?)");
            }
        }
        if (!ended)
            lines_.fail(lines_.size() == 0 ? 0 : lines_.size() - 1,
                        "the file ends without its 9999 record (truncated?)");
        return std::move(out_);
    }

private:
    /// `1PSTEP`: dataset counter, increment, step; they belong to the next result block.
    void parameter(std::string_view line)
    {
        if (columns(line, 6, 4) != "STEP")
            return;
        long long v[3] = {0, 0, 0};
        std::size_t n = 0;
        std::string_view rest = line.substr(10);
        while (n < 3) {
            rest = trim(rest);
            if (rest.empty())
                break;
            const std::size_t e = std::min(rest.find(' '), rest.size());
            std::int64_t x = 0;
            if (!detail::parse_int(rest.substr(0, e), x) || x < 0 || x > 1000000000)
                lines_.fail(i_, "PSTEP: three integers expected");
            v[n++] = x;
            rest = rest.substr(e);
        }
        if (n != 3)
            lines_.fail(i_, "PSTEP: three integers expected");
        pending_increment_ = static_cast<int>(v[1]);
        pending_step_ = static_cast<int>(v[2]);
        has_pending_ = true;
    }

    /// Reads lines of a block after its header until `-3`; calls `row(key, line index)` for the
    /// others.
    template <class Row> void block_body(const char* what, std::size_t header, Row&& row)
    {
        for (++i_;; ++i_) {
            if (i_ >= lines_.size())
                lines_.fail(lines_.size() - 1, std::string("the ") + what + " block of line " +
                                                   std::to_string(header + 1) + " ends without -3 (truncated?)");
            const std::string_view line = lines_.at(i_);
            const int key = block_key(line);
            if (key == -3) {
                ++i_;
                return;
            }
            if (key == 0)
                lines_.fail(i_, std::string("the ") + what + " block of line " + std::to_string(header + 1) +
                                    " ends without -3 before " + detail::shown(trim(line)));
            row(key, i_, line);
        }
    }

    void nodes()
    {
        const std::size_t header = i_;
        const std::size_t w = id_width(lines_, i_, 73, 1);
        const long long expected = lines_.integer_or_zero(i_, 24, 12, "number of nodes");
        long long count = 0;
        block_body("nodes", header, [&](int key, std::size_t i, std::string_view) {
            if (key != -1)
                lines_.fail(i, "a node line (-1) expected in the nodes block");
            const long long id = lines_.integer(i, 3, w, "node number");
            const Vec3 p(lines_.real(i, 3 + w, "x"), lines_.real(i, 3 + w + 12, "y"),
                         lines_.real(i, 3 + w + 24, "z"));
            if (!out_.nodes.emplace(id, p).second)
                lines_.fail(i, "node " + std::to_string(id) + " is defined twice");
            ++count;
        });
        if (expected > 0 && count != expected)
            lines_.fail(header, "the nodes block announces " + std::to_string(expected) + " nodes and has " +
                                    std::to_string(count));
    }

    void elements()
    {
        const std::size_t header = i_;
        const std::size_t w = id_width(lines_, i_, 73, 1);
        const long long expected = lines_.integer_or_zero(i_, 24, 12, "number of elements");
        const std::size_t first = out_.elements.size();
        std::size_t element_line = 0;
        auto check_last = [&]() {
            if (out_.elements.size() == first)
                return;
            const FrdElement& e = out_.elements.back();
            const std::size_t n = nodes_of_type(e.type);
            if (n != 0 && e.nodes.size() != n)
                lines_.fail(element_line, "element " + std::to_string(e.id) + " of type " + std::to_string(e.type) +
                                              " has " + std::to_string(e.nodes.size()) + " nodes, " +
                                              std::to_string(n) + " expected");
        };
        block_body("elements", header, [&](int key, std::size_t i, std::string_view line) {
            if (key == -1) {
                check_last();
                FrdElement e;
                e.id = lines_.integer(i, 3, w, "element number");
                e.type = lines_.small(i, 3 + w, 5, "element type", 0, 99999);
                e.group = lines_.small(i, 8 + w, 5, "element group", -99999, 99999, true);
                e.material = lines_.small(i, 13 + w, 5, "material", -99999, 99999, true);
                out_.elements.push_back(std::move(e));
                element_line = i;
            } else if (key == -2) {
                if (out_.elements.size() == first)
                    lines_.fail(i, "element nodes (-2) before any element (-1)");
                FrdElement& e = out_.elements.back();
                for (std::size_t c = 3; c < line.size(); c += w) {
                    if (trim(columns(line, c, w)).empty())
                        continue;
                    const long long n = lines_.integer(i, c, w, "node number");
                    if (out_.nodes.count(n) == 0)
                        lines_.fail(i, "element " + std::to_string(e.id) + " refers to node " + std::to_string(n) +
                                           ", which the nodes block does not define");
                    e.nodes.push_back(n);
                }
            } else {
                lines_.fail(i, "an element line (-1 or -2) expected in the elements block");
            }
        });
        check_last();
        const auto count = static_cast<long long>(out_.elements.size() - first);
        if (expected > 0 && count != expected)
            lines_.fail(header, "the elements block announces " + std::to_string(expected) + " elements and has " +
                                    std::to_string(count));
    }

    void result_block()
    {
        const std::size_t header = i_;
        FrdResultSet s;
        s.line = static_cast<int>(header + 1);
        s.value = lines_.real(i_, 12, "value (time or frequency)");
        const long long expected = lines_.integer_or_zero(i_, 24, 12, "number of nodes");
        s.analysis_type = lines_.small(i_, 56, 2, "analysis type", 0, 99, true);
        s.output = lines_.small(i_, 58, 5, "step number", 0, 99999, true);
        const std::size_t w = id_width(lines_, i_, 73, 2);
        s.step = has_pending_ ? pending_step_ : s.output;
        s.increment = has_pending_ ? pending_increment_ : 0;
        has_pending_ = false;

        std::size_t announced = 0; // components of the -4 line
        std::size_t described = 0; // -5 lines
        bool data_started = false;
        std::vector<double> values;
        std::size_t filled = 0; // values of the current node
        std::size_t node_line = 0;
        auto check_row = [&]() {
            if (!s.node_ids.empty() && filled != s.components.size())
                lines_.fail(node_line, "node " + std::to_string(s.node_ids.back()) + " has " + std::to_string(filled) +
                                           " values, " + std::to_string(s.components.size()) + " expected");
        };
        auto read_values = [&](std::size_t i, std::string_view line) {
            const std::size_t n = std::min<std::size_t>(6, s.components.size() - filled);
            for (std::size_t k = 0; k < n; ++k)
                values.push_back(lines_.real(i, 3 + w + 12 * k, "value"));
            filled += n;
            if (n == 0 && !trim(columns(line, 3 + w, std::string_view::npos)).empty())
                lines_.fail(i, "more values than the block's " + std::to_string(s.components.size()) + " components");
        };
        block_body("result", header, [&](int key, std::size_t i, std::string_view line) {
            if (key == -4) {
                if (!s.name.empty())
                    lines_.fail(i, "a second dataset line (-4) in one result block");
                s.name = std::string(trim(columns(line, 5, 8)));
                if (s.name.empty())
                    lines_.fail(i, "the dataset line (-4) has no name");
                announced = static_cast<std::size_t>(lines_.small(i, 13, 5, "number of components", 0, 99999));
            } else if (key == -5) {
                if (s.name.empty() || data_started)
                    lines_.fail(i, "a component line (-5) outside the block's header");
                ++described;
                if (described > announced)
                    lines_.fail(i, "more component lines (-5) than the " + std::to_string(announced) +
                                       " of the dataset line");
                const int exist = lines_.small(i, 33, 5, "IEXIST", 0, 9, true);
                if (exist != 1)
                    s.components.emplace_back(trim(columns(line, 5, 8)));
            } else if (key == -6) {
                // component variants for predefined calculations: nothing to read
            } else if (key == -1) {
                if (s.name.empty())
                    lines_.fail(i, "node values before the dataset line (-4)");
                if (described != announced)
                    lines_.fail(i, "the dataset line announces " + std::to_string(announced) +
                                       " components and the block describes " + std::to_string(described));
                data_started = true;
                check_row();
                const long long id = lines_.integer(i, 3, w, "node number");
                if (!s.row_of.emplace(id, static_cast<Eigen::Index>(s.node_ids.size())).second)
                    lines_.fail(i, "node " + std::to_string(id) + " appears twice in the " + s.name + " block");
                s.node_ids.push_back(id);
                node_line = i;
                filled = 0;
                read_values(i, line);
            } else if (key == -2) {
                if (!data_started)
                    lines_.fail(i, "a continuation line (-2) before any node line (-1)");
                if (filled >= s.components.size())
                    lines_.fail(i, "a continuation line (-2) after all " + std::to_string(s.components.size()) +
                                       " values of node " + std::to_string(s.node_ids.back()));
                read_values(i, line);
            } else {
                lines_.fail(i, "unexpected line in a result block");
            }
        });
        if (s.name.empty())
            lines_.fail(header, "the result block has no dataset line (-4)");
        check_row();
        if (expected > 0 && static_cast<long long>(s.node_ids.size()) != expected)
            lines_.fail(header, "the " + s.name + " block announces " + std::to_string(expected) + " nodes and has " +
                                    std::to_string(s.node_ids.size()));
        const auto rows = static_cast<Eigen::Index>(s.node_ids.size());
        const auto cols = static_cast<Eigen::Index>(s.components.size());
        s.values = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
            values.data(), rows, cols);
        out_.sets.push_back(std::move(s));
    }

    Lines lines_;
    std::size_t i_ = 0;
    FrdResults out_;
    bool has_pending_ = false;
    int pending_step_ = 0, pending_increment_ = 0;
};

} // namespace

FrdResults parse_frd(std::string_view text, const std::string& name) { return Parser(text, name).run(); }

FrdResults read_frd(const std::filesystem::path& path)
{
    const std::string text = detail::read_file(path);
    return parse_frd(text, path.string());
}

const FrdResultSet* last_frd_set(const FrdResults& results, std::string_view name)
{
    for (auto it = results.sets.rbegin(); it != results.sets.rend(); ++it)
        if (it->name == name)
            return &*it;
    return nullptr;
}

Eigen::VectorXd von_mises(const FrdResultSet& stress)
{
    static const char* const order[6] = {"SXX", "SYY", "SZZ", "SXY", "SYZ", "SZX"};
    bool ok = stress.components.size() == 6;
    for (std::size_t k = 0; ok && k < 6; ++k)
        ok = stress.components[k] == order[k];
    if (!ok)
        throw InvalidInput("von_mises: the set " + stress.name +
                           " does not have the components SXX, SYY, SZZ, SXY, SYZ, SZX of a CalculiX STRESS set");
    const Eigen::MatrixXd& s = stress.values;
    Eigen::VectorXd vm(s.rows());
    for (Eigen::Index r = 0; r < s.rows(); ++r) {
        const double dxy = s(r, 0) - s(r, 1), dyz = s(r, 1) - s(r, 2), dzx = s(r, 2) - s(r, 0);
        const double shear = s(r, 3) * s(r, 3) + s(r, 4) * s(r, 4) + s(r, 5) * s(r, 5);
        vm(r) = std::sqrt(0.5 * (dxy * dxy + dyz * dyz + dzx * dzx) + 3 * shear);
    }
    return vm;
}

MaxDisplacement max_displacement(const FrdResultSet& disp)
{
    if (disp.values.cols() < 3)
        throw InvalidInput("max_displacement: the set " + disp.name + " has " + std::to_string(disp.values.cols()) +
                           " components, 3 expected");
    MaxDisplacement m;
    for (Eigen::Index r = 0; r < disp.values.rows(); ++r) {
        const double u = disp.values.row(r).head<3>().norm();
        if (r == 0 || u > m.magnitude) {
            m.magnitude = u;
            m.node = disp.node_ids[static_cast<std::size_t>(r)];
        }
    }
    return m;
}

} // namespace hexmap::io
