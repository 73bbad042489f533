#include "app.h"

#include <locus/common/threads.h>

#include <pcl/console/print.h>

#include <omp.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <unistd.h>

namespace locus {
namespace app {

void
addCommonOptions(CLI::App& cmd, Common& common, bool reads_cloud)
{
  cmd.add_option("--threads", common.threads, "worker threads (0 = all cores)")
      ->check(CLI::NonNegativeNumber)
      ->default_val(0);
  cmd.add_option("--report", common.report, "write a machine-readable summary (JSON)");
  cmd.add_flag("--quiet,-q", common.quiet, "no progress on stderr");
  cmd.add_flag("--verbose", common.verbose, "also print PCL's own messages");
  if (!reads_cloud)
    return;
  auto* shift = cmd.add_option("--shift",
                               common.given_shift,
                               "global shift X Y Z: subtracted from the input's "
                               "coordinates, added back to .ply/.xyz outputs "
                               "(default: a round shift when a coordinate exceeds 1e5)")
                    ->expected(3);
  cmd.add_flag("--no-shift", common.no_shift, "no global shift (float coordinates)")
      ->excludes(shift);
  cmd.add_option("--memory-limit",
                 common.memory_limit_gb,
                 "refuse a cloud that would need more memory than this, in GB, "
                 "before working (default: the memory available)")
      ->check(CLI::NonNegativeNumber);
}

void
applyCommon(const Common& common)
{
  pcl::console::setVerbosityLevel(common.verbose ? pcl::console::L_INFO
                                                 : pcl::console::L_ALWAYS);
  if (common.threads > 0)
    omp_set_num_threads(common.threads);
  if (!common.report.empty()) {
    const std::filesystem::path p(common.report);
    const auto dir = p.has_parent_path() ? p.parent_path() : std::filesystem::path(".");
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec))
      throw Error("--report " + common.report + ": folder " + dir.string() +
                  " does not exist");
  }
}

void
writeReport(const Common& common, const nlohmann::json& report)
{
  if (common.report.empty())
    return;
  const std::string tmp = common.report + ".locus-tmp";
  {
    std::ofstream out(tmp);
    if (!out)
      throw Error(common.report + ": cannot write the report");
    nlohmann::json full = report;
    full["threads"] = resolveThreads(static_cast<unsigned int>(common.threads));
    full["shift"] = {common.shift.x(), common.shift.y(), common.shift.z()};
    out << full.dump(2) << "\n";
    if (!out)
      throw Error(common.report + ": cannot write the report");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, common.report, ec);
  if (ec)
    throw Error(common.report + ": cannot write the report (" + ec.message() + ")");
}

void
requireCloudOutput(const std::string& path)
{
  const io::Format format = io::formatFromPath(path);
  if (format != io::Format::Pcd && format != io::Format::Ply &&
      format != io::Format::Xyz)
    throw Error(path + ": unknown output extension (expected .pcd .ply .xyz)");
}

io::CloudData
readInput(const std::string& path, Common& common)
{
  io::ReadOptions options;
  if (common.no_shift)
    options.shift_mode = io::ShiftMode::None;
  if (common.given_shift.size() == 3) {
    options.shift_mode = io::ShiftMode::Given;
    options.shift = Eigen::Vector3d(
        common.given_shift[0], common.given_shift[1], common.given_shift[2]);
    if (!options.shift.allFinite())
      throw UsageError("--shift: the values must be finite");
  }
  io::CloudData data;
  std::string error;
  if (!io::readCloud(path, data, options, &error))
    throw Error(error);
  common.shift = data.shift;
  if (!data.shift.isZero() && !common.quiet)
    std::fprintf(stderr,
                 "locus: %s: global shift %.15g %.15g %.15g (computing in local "
                 "coordinates; .ply/.xyz outputs are in the original frame, .pcd "
                 "outputs local with the shift in OUT.pcd.json)\n",
                 path.c_str(),
                 data.shift.x(),
                 data.shift.y(),
                 data.shift.z());
  return data;
}

std::size_t
peakMemoryBytes()
{
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmHWM:", 0) == 0)
      return static_cast<std::size_t>(std::strtoull(line.c_str() + 6, nullptr, 10)) *
             1024;
  return 0;
}

bool
resetPeakMemory()
{
  std::ofstream clear("/proc/self/clear_refs");
  clear << "5";
  clear.flush();
  return static_cast<bool>(clear);
}

double
secondsSince(std::chrono::steady_clock::time_point start)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

Progress::Progress(const Common& common, std::string label) :
    enabled_(!common.quiet),
    tty_(::isatty(STDERR_FILENO) != 0),
    label_(std::move(label)),
    start_(std::chrono::steady_clock::now())
{}

Progress::~Progress()
{
  if (!finished_ && enabled_ && tty_ && last_percent_ >= 0)
    std::fprintf(stderr, "\n");
}

bool
Progress::operator()(double fraction)
{
  if (cancelRequested())
    return false; // the stage stops and reports it
  if (!enabled_ || !tty_)
    return true;
  const int percent = static_cast<int>(100.0 * std::min(std::max(fraction, 0.0), 1.0));
  if (percent == last_percent_)
    return true;
  last_percent_ = percent;
  constexpr int width = 30;
  const int fill = percent * width / 100;
  const double elapsed = secondsSince(start_);
  char left[32] = "";
  if (elapsed > 1.0 && fraction > 0.02 && fraction < 1.0)
    std::snprintf(
        left, sizeof left, "  %.0f s left", elapsed * (1.0 - fraction) / fraction);
  std::fprintf(stderr,
               "\r%-18s [%.*s%*s] %3d%%%-14s",
               label_.c_str(),
               fill,
               "##############################",
               width - fill,
               "",
               percent,
               left);
  std::fflush(stderr);
  return true;
}

void
Progress::next(std::string label)
{
  done();
  label_ = std::move(label);
  finished_ = false;
  last_percent_ = -1;
  start_ = std::chrono::steady_clock::now();
}

void
Progress::done()
{
  if (finished_)
    return;
  finished_ = true;
  if (!enabled_)
    return;
  if (tty_)
    (*this)(1.0), std::fprintf(stderr, "\n");
  std::fprintf(stderr, "%s: done in %.2f s\n", label_.c_str(), secondsSince(start_));
}

std::function<bool(double)>
Progress::callback()
{
  return [this](double f) { return (*this)(f); };
}

} // namespace app
} // namespace locus
