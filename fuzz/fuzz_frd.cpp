// libFuzzer target for the CalculiX result readers (.frd results, .dat print tables).
// The first byte chooses the reader; the rest is the file.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "hexmap/core/errors.h"
#include "hexmap/io/read_ccx_dat.h"
#include "hexmap/io/read_frd.h"

namespace {

void check_frd(const hexmap::io::FrdResults& r)
{
    // What parses must be consistent: element nodes defined, one row of finite values per node
    // of a set, each row found again by its node id.
    for (const auto& [id, p] : r.nodes)
        if (!p.allFinite())
            __builtin_trap();
    for (const hexmap::io::FrdElement& e : r.elements)
        for (long long n : e.nodes)
            if (r.nodes.count(n) == 0)
                __builtin_trap();
    for (const hexmap::io::FrdResultSet& s : r.sets) {
        if (s.name.empty() || s.values.rows() != static_cast<Eigen::Index>(s.node_ids.size()) ||
            s.values.cols() != static_cast<Eigen::Index>(s.components.size()) || !s.values.allFinite() ||
            s.row_of.size() != s.node_ids.size())
            __builtin_trap();
        for (std::size_t k = 0; k < s.node_ids.size(); ++k)
            if (s.row_of.at(s.node_ids[k]) != static_cast<Eigen::Index>(k))
                __builtin_trap();
    }
}

void check_dat(const std::vector<hexmap::io::DatBlock>& blocks)
{
    for (const hexmap::io::DatBlock& b : blocks) {
        if (!std::isfinite(b.time))
            __builtin_trap();
        for (const hexmap::io::DatRow& r : b.rows) {
            if (r.values.empty() || r.values.size() != b.rows.front().values.size())
                __builtin_trap();
            for (double v : r.values)
                if (!std::isfinite(v))
                    __builtin_trap();
        }
    }
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    if (size == 0)
        return 0;
    const std::string_view bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
    try {
        if (data[0] % 2 == 0)
            check_frd(hexmap::io::parse_frd(bytes, "fuzz.frd"));
        else
            check_dat(hexmap::io::parse_ccx_dat(bytes, "fuzz.dat"));
    } catch (const hexmap::IoError&) {
    }
    return 0;
}
