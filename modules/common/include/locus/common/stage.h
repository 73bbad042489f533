/// \file stage.h
/// \brief What every LOCUS stage shares: the progress callback, the status
/// every report starts with, and the option checks of `validate()`.
/// \ingroup common
#pragma once

#include <locus/common/export.h>

#include <chrono>
#include <functional>
#include <string>
#include <vector>

namespace locus {

/// \brief Progress in [0, 1] of a long computation; return false to cancel
/// (as CGAL's callbacks). Every long-running stage takes one.
using ProgressCallback = std::function<bool(double)>;

/// \brief The part every stage report starts with (each report derives from
/// it): whether the last run succeeded, and why not.
/// \details `success` is the one way every stage says its output is valid. A
/// stage that failed leaves `message` with the reason (the text of its
/// `PCL_ERROR`), and its output as its documentation says (NaN records, the
/// input unchanged, or empty).
struct StageStatus
{
  /// The last run finished and its output is valid.
  bool success{false};
  /// The progress callback stopped the last run.
  bool cancelled{false};
  /// Why the last run failed (empty on success).
  std::string message;
  /// Wall-clock seconds of the last run.
  double seconds{0.0};
};

namespace detail {

/// Wall-clock seconds since `start` (the reports' `seconds`).
inline double
secondsSince(std::chrono::steady_clock::time_point start)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

/// \brief The checks of a stage's `validate()`: each failed check prints one
/// `PCL_ERROR` naming the option and its bad value, and the first failure is
/// kept as the message.
/// \code
/// detail::OptionCheck check("RobustCurvatureEstimation");
/// check.positive("region_factor", options.region_factor);
/// check.atLeast("passes", options.passes, 1);
/// if (!check.ok()) report.message = check.message();
/// \endcode
class LOCUS_EXPORTS OptionCheck
{
public:
  /// \param[in] stage the class name, as in the messages `[locus::stage::validate]`
  explicit OptionCheck(std::string stage);

  /// Finite and > 0.
  OptionCheck& positive(const char* name, double value);
  /// Finite and >= 0.
  OptionCheck& nonNegative(const char* name, double value);
  /// Finite and >= `low`.
  OptionCheck& atLeast(const char* name, double value, double low);
  /// Finite and in [low, high] (or [low, high) when `open_high`).
  OptionCheck& inRange(
      const char* name, double value, double low, double high, bool open_high = false);
  /// A rule of its own: `ok`, else "option NAME = VALUE: must be RULE".
  OptionCheck& require(bool ok, const char* name, double value, const char* rule);
  /// A failure that is not one option's (the input, the model): `what` as it is.
  OptionCheck& fail(const std::string& what);
  /// \brief The indices given with setIndices() address a cloud of `n` points:
  /// each in [0, n) and, unless `allow_duplicates`, each at most once. The
  /// first bad one is named ("setIndices(): index 12 is outside the cloud (10
  /// points)"). A null `indices` passes.
  OptionCheck&
  indices(const std::vector<int>* indices, std::size_t n, bool allow_duplicates);
  /// \brief Names the options checked from now on `prefix` + name (a nested
  /// struct: "curvature_options."); returns the previous prefix, which
  /// setPrefix(previous) restores.
  std::string setPrefix(std::string prefix);
  /// The prefix of the names now.
  const std::string& prefix() const { return prefix_; }

  /// True when every check so far passed.
  bool ok() const { return message_.empty(); }
  /// The first failure (empty when ok()).
  const std::string& message() const { return message_; }
  /// What validate() returns: ok(), with the message copied to `message`
  /// (when given).
  bool result(std::string* message) const
  {
    if (message)
      *message = message_;
    return ok();
  }

private:
  std::string stage_;
  std::string prefix_;
  std::string message_;
};

} // namespace detail
} // namespace locus
