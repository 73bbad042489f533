// Shared plumbing of the `locus` subcommands: options every subcommand has,
// errors, reports, progress. No algorithm lives in apps/.
#pragma once

#include <locus/io/cloud_io.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace locus {
namespace synth {
struct GroundTruth;
} // namespace synth
namespace app {

/// A user-facing failure: printed as one line, exit code 1.
class Error : public std::runtime_error
{
public:
  using std::runtime_error::runtime_error;
};

/// A bad option value found by a stage's checks: printed as one line, exit
/// code 2 (as CLI11's own usage errors).
class UsageError : public Error
{
public:
  using Error::Error;
};

/// \brief Ctrl-C, SIGTERM and SIGHUP cancel a run cleanly: call first in
/// main(), before any thread starts. The signals are blocked in every thread
/// and taken by a watcher thread: the first one asks the running stage to stop
/// (Progress returns false, cancelRequested() is true), its error unwinds and
/// removes what the run had started (registerCleanup()); the tool exits 128 +
/// the signal number. If the run has not stopped 10 s later, or on a second
/// signal, the watcher removes the registered paths itself and exits at once.
void installSignalHandling();
/// True once a cancelling signal has arrived.
bool cancelRequested();
/// The signal that cancelled the run (0: none).
int cancelSignal();
/// True for the first caller only: who prints the one "cancelled" line (main's
/// error path, or the watcher when it stops the run itself; under a slow exit,
/// as with sanitizers, both can get there).
bool claimCancelMessage();
/// Throws Error("cancelled") when a signal has asked to stop (between steps
/// that take no progress callback).
void throwIfCancelled();
/// \brief Paths (files or folders) the watcher removes when it has to stop the
/// run itself: the run folder while it is being written. The owner removes
/// its own on the normal error path and unregisters it when done.
void registerCleanup(const std::string& path);
void unregisterCleanup(const std::string& path);

/// \brief While alive, the temporary sibling that the writers write `output`
/// through (locus::io's `.NAME.locus-tmp-PID.EXT`, the renderer's
/// `OUTPUT.partial.png`) is removed if the watcher has to stop the run
/// mid-write; `output` itself is never removed (it may be an older complete
/// file).
class OutputGuard
{
public:
  explicit OutputGuard(const std::string& output);
  ~OutputGuard();
  OutputGuard(const OutputGuard&) = delete;
  OutputGuard& operator=(const OutputGuard&) = delete;

private:
  std::vector<std::string> temporaries_;
};

/// Options every subcommand has.
struct Common
{
  int threads{0};                  ///< 0 = all cores
  std::string report;              ///< --report FILE.json
  bool quiet{false};               ///< no progress
  bool verbose{false};             ///< let PCL print its own messages
  std::vector<double> given_shift; ///< --shift X Y Z
  bool no_shift{false};            ///< --no-shift
  /// --memory-limit GB: a stage refuses a cloud it would need more for (0:
  /// the memory the system has available; requireMemory in tiles.h).
  double memory_limit_gb{0.0};
  /// --manifest FILE (the stages that take a tiled scan's values; tiles.h).
  std::string manifest;
  /// The global shift of the input (set by readInput): outputs add it back,
  /// every report states it.
  Eigen::Vector3d shift{Eigen::Vector3d::Zero()};
};

/// Adds --threads, --report, --quiet, --verbose to a subcommand, and
/// --shift X Y Z / --no-shift to one that reads a cloud.
void addCommonOptions(CLI::App& cmd, Common& common, bool reads_cloud = true);

/// Applies the common options (thread count, PCL verbosity).
void applyCommon(const Common& common);

/// Writes the JSON report when --report was given (atomically).
void writeReport(const Common& common, const nlohmann::json& report);

/// Reads a cloud with the shift of --shift / --no-shift (else automatic), or
/// throws Error with the reader's one-line message. Records the shift in
/// `common` and says on stderr when the cloud was shifted.
io::CloudData readInput(const std::string& path, Common& common);
/// Throws Error unless `path` ends in a cloud format LOCUS writes (.pcd .ply
/// .xyz), before any work is done.
void requireCloudOutput(const std::string& path);

/// A progress bar on stderr when it is a terminal (the label, the percentage
/// and, after a second, an estimate of the time left); otherwise one line at
/// the end of each stage. Silent with --quiet. Usable as a library callback
/// (`std::function<bool(double)>`, true = go on).
class Progress
{
public:
  Progress(const Common& common, std::string label);
  ~Progress();
  bool operator()(double fraction);
  /// Ends the stage: its "LABEL: done in S s" line.
  void done();
  /// Ends this stage (done()) and starts the next one under `label`.
  void next(std::string label);
  std::function<bool(double)> callback();

private:
  bool enabled_;
  bool tty_;
  bool finished_{false};
  std::string label_;
  int last_percent_{-1};
  std::chrono::steady_clock::time_point start_;
};

/// The peak resident memory (bytes) of the process since the last
/// resetPeakMemory() (Linux: VmHWM); 0 when unknown.
std::size_t peakMemoryBytes();
/// Restarts the peak of peakMemoryBytes() at the current resident size (Linux:
/// /proc/self/clear_refs); false when the system cannot.
bool resetPeakMemory();

/// Seconds since `start`.
double secondsSince(std::chrono::steady_clock::time_point start);

/// Registers a subcommand: `setup` declares its options and returns the action.
using Action = std::function<void()>;
void registerInfo(CLI::App& root, Action& action);
void registerSynth(CLI::App& root, Action& action);
void registerEval(CLI::App& root, Action& action);
void registerNormals(CLI::App& root, Action& action);
void registerCurvature(CLI::App& root, Action& action);
void registerOutliers(CLI::App& root, Action& action);
void registerDenoise(CLI::App& root, Action& action);
void registerDirections(CLI::App& root, Action& action);
void registerLines(CLI::App& root, Action& action);
void registerMesh(CLI::App& root, Action& action);
void registerRun(CLI::App& root, Action& action);
void registerRender(CLI::App& root, Action& action);
void registerTile(CLI::App& root, Action& action);
void registerMerge(CLI::App& root, Action& action);

/// \brief Scores a lines file (.vtk or .obj with polylines) against `gt`:
/// prints QUALITY.md's line metrics and adds them to `report["lines"]`.
/// Returns false (nothing printed) when `path` holds no polylines.
bool evaluateLinesFile(const std::string& path,
                       const synth::GroundTruth& gt,
                       const Eigen::Vector3d& shift,
                       nlohmann::json& report);

/// \brief Scores a mesh file (.ply, .obj or .vtk with faces) against `gt`:
/// prints QUALITY.md's mesh metrics and adds them to `report["mesh"]`.
/// Returns false (nothing printed) when `path` holds no faces.
bool evaluateMeshFile(const std::string& path,
                      const synth::GroundTruth& gt,
                      const Eigen::Vector3d& shift,
                      nlohmann::json& report);

/// Gives a cloud without normals oriented PCA normals (and says so on stderr).
void ensureNormals(io::CloudData& data, const Common& common, const std::string& input);

} // namespace app
} // namespace locus
