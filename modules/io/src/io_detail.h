// Internal helpers shared by the I/O sources: errors and atomic writes.
#pragma once

#include <pcl/console/print.h>

#include <filesystem>
#include <string>
#include <unistd.h>

namespace locus {
namespace io {
namespace detail {

/// Reports through PCL_ERROR and `error`; returns false.
inline bool
fail(std::string* error, const std::string& message)
{
  PCL_ERROR("[locus::io] %s\n", message.c_str());
  if (error)
    *error = message;
  return false;
}

/// A temporary sibling of `path` with the same extension.
inline std::string
temporaryPath(const std::string& path)
{
  namespace fs = std::filesystem;
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  return (dir / ("." + p.stem().string() + ".locus-tmp-" + std::to_string(::getpid()) +
                 p.extension().string()))
      .string();
}

/// The target's folder exists and the target is not a folder.
inline bool
checkWritableTarget(const std::string& path, std::string* error)
{
  namespace fs = std::filesystem;
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    return fail(error, path + ": folder " + dir.string() + " does not exist");
  if (fs::is_directory(p, ec))
    return fail(error, path + ": is a folder");
  return true;
}

/// Renames the temporary file onto `path`, or removes it when `ok` is false.
inline bool
commit(const std::string& tmp, const std::string& path, bool ok, std::string* error)
{
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!ok) {
    fs::remove(tmp, ec);
    return false;
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    return fail(error, path + ": cannot write (" + ec.message() + ")");
  }
  return true;
}

} // namespace detail
} // namespace io
} // namespace locus
