#include "hexmap/io/atomic_file.h"

#include <atomic>
#include <string>
#include <system_error>

#include <unistd.h>

#include "hexmap/core/errors.h"

namespace hexmap::io {

void write_atomically(const std::filesystem::path& target,
                      const std::function<void(const std::filesystem::path& tmp)>& write)
{
    static std::atomic<int> counter{0};
    std::filesystem::path dir = target.parent_path();
    if (dir.empty())
        dir = ".";
    if (!std::filesystem::is_directory(dir))
        throw IoError(target.string() + ": cannot write: directory " + dir.string() + " does not exist");
    std::string tmp_name = ".";
    tmp_name.append(target.filename().string());
    tmp_name.append(".tmp");
    tmp_name.append(std::to_string(::getpid()));
    tmp_name.push_back('_');
    tmp_name.append(std::to_string(counter++));
    const std::filesystem::path tmp = dir / tmp_name;
    try {
        write(tmp);
    } catch (...) {
        std::error_code ec;
        std::filesystem::remove(tmp, ec);
        throw;
    }
    std::error_code ec;
    std::filesystem::rename(tmp, target, ec);
    if (ec) {
        std::filesystem::remove(tmp, ec);
        throw IoError(target.string() + ": cannot write: " + ec.message());
    }
}

} // namespace hexmap::io
