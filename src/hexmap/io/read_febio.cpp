// Reader of the mesh of FEBio files (hexahedra only): a small scanner of the few tags it needs.
#include <string>
#include <string_view>
#include <vector>

#include "hexmap/io/fe_import.h"
#include "hexmap/io/fe_import_detail.h"
#include "hexmap/io/io_detail.h"

namespace hexmap::io {

namespace {

struct Tag {
    std::string name; // lower case
    std::vector<std::pair<std::string, std::string>> attributes;
    bool closing = false;     // </name>
    bool self_closing = false; // <name ... />

    [[nodiscard]] std::string attribute(const std::string& key) const
    {
        for (const auto& [k, v] : attributes)
            if (k == key)
                return v;
        return {};
    }
};

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

class Scanner {
public:
    Scanner(std::string_view text, const std::string& name) : s_(text), name_(name) {}

    /// The next tag (comments, declarations and processing instructions skipped), its text
    /// before it in `text`; false at the end.
    bool next(Tag& tag, std::string_view& text)
    {
        while (true) {
            const std::size_t lt = s_.find('<', pos_);
            if (lt == std::string_view::npos) {
                pos_ = s_.size();
                return false;
            }
            text = s_.substr(pos_, lt - pos_);
            at_ = lt;
            if (s_.compare(lt, 4, "<!--") == 0) {
                pos_ = skip_past(lt, "-->");
                continue;
            }
            if (s_.compare(lt, 2, "<?") == 0 || s_.compare(lt, 2, "<!") == 0) {
                pos_ = skip_past(lt, ">");
                continue;
            }
            parse_tag(lt + 1, tag);
            return true;
        }
    }

    /// Byte offset of the last tag.
    [[nodiscard]] std::size_t at() const { return at_; }

    [[noreturn]] void fail(const std::string& what) const
    {
        detail::fail(name_, fe_detail::line_of(s_, at_) + what);
    }

private:
    std::size_t skip_past(std::size_t from, std::string_view end) const
    {
        const std::size_t e = s_.find(end, from);
        if (e == std::string_view::npos)
            fail("unterminated markup (" + std::string(end) + " expected)");
        return e + end.size();
    }

    void parse_tag(std::size_t p, Tag& tag)
    {
        tag = Tag{};
        if (p < s_.size() && s_[p] == '/') {
            tag.closing = true;
            ++p;
        }
        const std::size_t b = p;
        while (p < s_.size() && !is_space(s_[p]) && s_[p] != '>' && s_[p] != '/')
            ++p;
        tag.name = detail::lower(s_.substr(b, p - b));
        while (true) {
            while (p < s_.size() && is_space(s_[p]))
                ++p;
            if (p >= s_.size())
                fail("unterminated tag <" + tag.name);
            if (s_[p] == '>') {
                pos_ = p + 1;
                return;
            }
            if (s_[p] == '/') {
                tag.self_closing = true;
                ++p;
                continue;
            }
            const std::size_t kb = p;
            while (p < s_.size() && !is_space(s_[p]) && s_[p] != '=' && s_[p] != '>')
                ++p;
            std::string key = detail::lower(s_.substr(kb, p - kb));
            while (p < s_.size() && is_space(s_[p]))
                ++p;
            std::string value;
            if (p < s_.size() && s_[p] == '=') {
                ++p;
                while (p < s_.size() && is_space(s_[p]))
                    ++p;
                if (p >= s_.size() || (s_[p] != '"' && s_[p] != '\''))
                    fail("attribute " + key + " of <" + tag.name + "> has no quoted value");
                const char q = s_[p];
                const std::size_t e = s_.find(q, p + 1);
                if (e == std::string_view::npos)
                    fail("unterminated attribute " + key + " of <" + tag.name + ">");
                value = std::string(s_.substr(p + 1, e - p - 1));
                p = e + 1;
            }
            if (key.empty())
                fail("malformed tag <" + tag.name + ">");
            tag.attributes.emplace_back(std::move(key), std::move(value));
        }
    }

    std::string_view s_;
    const std::string& name_;
    std::size_t pos_ = 0, at_ = 0;
};

/// Numbers of a text separated by commas and/or white space.
template <class T, class Parse>
std::vector<T> list_of(std::string_view text, const Scanner& sc, const char* what, Parse parse)
{
    std::vector<T> out;
    std::size_t p = 0;
    while (p < text.size()) {
        while (p < text.size() && (is_space(text[p]) || text[p] == ','))
            ++p;
        const std::size_t b = p;
        while (p < text.size() && !is_space(text[p]) && text[p] != ',')
            ++p;
        if (p == b)
            break;
        T v{};
        if (!parse(text.substr(b, p - b), v))
            sc.fail(std::string(what) + " expected, found " + detail::shown(text.substr(b, p - b)));
        out.push_back(v);
    }
    return out;
}

std::vector<std::int64_t> integers(std::string_view text, const Scanner& sc, const char* what)
{
    return list_of<std::int64_t>(text, sc, what, [](std::string_view t, std::int64_t& v) { return detail::parse_int(t, v); });
}

std::int64_t id_of(const Tag& tag, const Scanner& sc)
{
    std::int64_t id = 0;
    if (!detail::parse_int(tag.attribute("id"), id))
        sc.fail("<" + tag.name + "> needs an integer id attribute");
    return id;
}

} // namespace

HexMesh parse_febio(std::string_view text, const std::string& name)
{
    Scanner sc(text, name);
    fe_detail::IdMesh m;
    enum class In { none, nodes, elements, element_set } in = In::none;
    int set_block = -1;
    bool febio = false;
    Tag tag, open;          // the <node> or <elem> whose content is being read
    std::size_t open_at = 0; // its byte offset
    std::string_view content;
    while (sc.next(tag, content)) {
        if (tag.name == "febio_spec" && !tag.closing)
            febio = true;
        if (!tag.closing) {
            if (tag.name == "nodes") {
                in = In::nodes;
            } else if (tag.name == "elements") {
                // FEBio 2.0 and older give no type here and name each element by its type.
                const std::string type = detail::lower(tag.attribute("type"));
                if (!type.empty() && type != "hex8")
                    sc.fail("<Elements type=" + detail::shown(type) + "> is not of 8-node hexahedra (hex8)");
                in = In::elements;
            } else if (tag.name == "elementset") {
                in = In::element_set;
                set_block = fe_detail::block_of_set_name(tag.attribute("name"));
            } else if (in == In::element_set && (tag.name == "e" || tag.name == "elem")) {
                if (set_block >= 0) // FEBio 3: <e id="..."/>, FEBio 2.5: <elem id="..."/>
                    m.block_of_id[id_of(tag, sc)] = set_block;
            } else if ((in == In::nodes && tag.name == "node") ||
                       (in == In::elements && (tag.name == "elem" || tag.name == "hex8"))) {
                open = tag;
                open_at = sc.at();
            } else if (in == In::elements) {
                sc.fail("<" + tag.name + "> inside <Elements> is not an 8-node hexahedron");
            }
            continue;
        }
        // A closing tag: the text before it is the content of the element it closes.
        if (tag.name == "node" && in == In::nodes && open.name == "node") {
            const auto v = list_of<double>(content, sc, "coordinate",
                                           [](std::string_view t, double& x) { return detail::parse_double(t, x); });
            if (v.size() != 3)
                sc.fail("node " + detail::shown(open.attribute("id")) + " has " + std::to_string(v.size()) + " coordinates, 3 expected");
            m.node_id.push_back(id_of(open, sc));
            m.points.emplace_back(v[0], v[1], v[2]);
            m.node_at.push_back(open_at);
            open = Tag{};
        } else if ((tag.name == "elem" || tag.name == "hex8") && in == In::elements && open.name == tag.name) {
            const auto v = integers(content, sc, "node id");
            if (v.size() != 8)
                sc.fail("element " + detail::shown(open.attribute("id")) + " has " + std::to_string(v.size()) + " nodes, 8 expected");
            m.element_id.push_back(id_of(open, sc));
            std::array<std::int64_t, 8> nodes{};
            std::copy(v.begin(), v.end(), nodes.begin());
            m.elements.push_back(nodes);
            m.element_at.push_back(open_at);
            open = Tag{};
        } else if (tag.name == "elementset" && in == In::element_set) {
            if (set_block >= 0)
                for (std::int64_t id : integers(content, sc, "element id"))
                    m.block_of_id[id] = set_block;
            in = In::none;
        } else if (tag.name == "nodes" || tag.name == "elements") {
            in = In::none;
        }
    }
    if (!febio)
        detail::fail(name, "no <febio_spec>: not an FEBio file");
    return fe_detail::resolve(m, text, name);
}

} // namespace hexmap::io
