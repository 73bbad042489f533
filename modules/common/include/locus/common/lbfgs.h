/// \file lbfgs.h
/// \brief The one Ceres L-BFGS driver of the filters' global energies
/// (NormalDrivenDenoising, PrincipalDirectionField).
/// \ingroup filters
#pragma once

#include <locus/common/export.h>

#include <functional>
#include <string>
#include <vector>

namespace locus {

/// \brief Whether a large L-BFGS solve (at least 2^17 parameters) tunes
/// glibc's heap while it runs (default on; process-wide, thread-safe).
///
/// Ceres allocates the line search's vectors afresh in every iteration; with
/// glibc's default thresholds each one is mapped (or trimmed) and faulted in again:
/// a bare 3M-parameter solve (the denoiser's on 1M points) took 31.6 s instead of
/// 9.3 s (bench/lbfgs_heap). While such a solve runs, `mallopt` keeps every block
/// in the heap and trims nothing (`M_MMAP_THRESHOLD` and `M_TRIM_THRESHOLD` at
/// INT_MAX; freed blocks are reused, so the peak stays the solve's own); after it,
/// `malloc_trim(0)` returns the free memory and the two thresholds are left at 32
/// MB and 64 MB, where glibc's own adjustment ends (with concurrent solves, once
/// the last one ends). Turn it off when the host program sets its own allocator
/// policy. Nothing happens without glibc.
LOCUS_EXPORTS void setLargeSolveHeapTuning(bool on);

namespace detail {

/// Solver settings (Ceres GradientProblemSolver names).
struct LbfgsSettings
{
  int max_iterations{50};
  int lbfgs_rank{20};
  double function_tolerance{1e-6};
  double gradient_tolerance{1e-10};
  double parameter_tolerance{1e-8};
  /// On cancellation keep the partial solution (true) or restore the start.
  bool keep_partial_on_cancel{false};
};

/// What a solve did.
struct LbfgsResult
{
  double initial_energy{0.0};
  double final_energy{0.0};
  int iterations{0};
  bool usable{false};
  bool cancelled{false};
  std::string summary;
};

/// `evaluate(x, cost, gradient)`: the energy and (when `gradient` is not null)
/// its gradient; false when it cannot be evaluated at `x`.
using EnergyFunction = std::function<bool(const double*, double*, double*)>;

/// \brief Minimises the energy from `x` (resized to `parameters`, updated in
/// place) with Ceres' GradientProblemSolver (L-BFGS, Wolfe line search).
/// `progress` (may be empty) receives the fraction of the iteration cap done;
/// false aborts. An unusable solution restores the start.
LOCUS_EXPORTS LbfgsResult minimizeLbfgs(int parameters,
                                        const EnergyFunction& evaluate,
                                        const LbfgsSettings& settings,
                                        std::vector<double>& x,
                                        const std::function<bool(double)>& progress);

/// \brief minimizeLbfgs on an energy object (`numParameters()`, `evaluate(x,
/// cost, gradient)`) with the solver fields of an options struct
/// (`max_iterations`, `lbfgs_rank`, the three tolerances).
template <typename Energy, typename Options>
LbfgsResult
minimizeEnergy(const Energy& energy,
               const Options& options,
               bool keep_partial_on_cancel,
               std::vector<double>& x,
               const std::function<bool(double)>& progress)
{
  LbfgsSettings settings;
  settings.max_iterations = options.max_iterations;
  settings.lbfgs_rank = options.lbfgs_rank;
  settings.function_tolerance = options.function_tolerance;
  settings.gradient_tolerance = options.gradient_tolerance;
  settings.parameter_tolerance = options.parameter_tolerance;
  settings.keep_partial_on_cancel = keep_partial_on_cancel;
  return minimizeLbfgs(
      energy.numParameters(),
      [&energy](const double* p, double* cost, double* gradient) {
        return energy.evaluate(p, cost, gradient);
      },
      settings,
      x,
      progress);
}

} // namespace detail
} // namespace locus
