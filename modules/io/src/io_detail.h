// Internal helpers shared by the I/O sources: errors and atomic writes.
#pragma once

#include <pcl/console/print.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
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

/// \brief Writes `content` to `path`, whose folder checkWritableTarget() has
/// checked. A new or regular target goes through temporaryPath() and commit();
/// a target that exists and is not a regular file (`/dev/stdout`, `/dev/full`,
/// a FIFO) is written in place, since a rename would replace the device. The
/// stream is checked after flush and close: a full disk is an error, and the
/// temporary file is removed.
inline bool
writeContents(const std::string& path, const std::string& content, std::string* error)
{
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  const bool in_place = fs::exists(status) && !fs::is_regular_file(status);
  const std::string target = in_place ? path : temporaryPath(path);
  std::ofstream out(target, std::ios::binary | std::ios::trunc);
  if (!out) {
    const std::string reason = std::strerror(errno);
    if (!in_place)
      commit(target, path, false, error);
    return fail(error, path + ": cannot open for writing (" + reason + ")");
  }
  out.write(content.data(), static_cast<std::streamsize>(content.size()));
  out.flush();
  bool ok = static_cast<bool>(out);
  const std::string reason = ok ? std::string() : std::strerror(errno);
  out.close();
  ok = ok && !out.fail();
  if (!ok) {
    if (!in_place)
      commit(target, path, false, error);
    return fail(error,
                path + ": write error" + (reason.empty() ? "" : " (" + reason + ")"));
  }
  return in_place || commit(target, path, true, error);
}

} // namespace detail
} // namespace io
} // namespace locus
