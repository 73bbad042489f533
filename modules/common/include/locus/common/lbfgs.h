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
