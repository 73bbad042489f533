/// \file lbfgs.cpp
/// \brief The shared Ceres L-BFGS driver (see lbfgs.h).
#include <locus/common/lbfgs.h>

#include <ceres/gradient_problem.h>
#include <ceres/gradient_problem_solver.h>
#include <ceres/iteration_callback.h>

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <limits>
#include <memory>
#include <mutex>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace locus {

namespace {
std::atomic<bool> g_heap_tuning{true};
} // namespace

void
setLargeSolveHeapTuning(bool on)
{
  g_heap_tuning.store(on);
}

namespace detail {

namespace {

class Energy final : public ceres::FirstOrderFunction
{
public:
  Energy(int parameters, const EnergyFunction& evaluate) :
      parameters_(parameters), evaluate_(evaluate)
  {}
  bool Evaluate(const double* x, double* cost, double* gradient) const override
  {
    return evaluate_(x, cost, gradient);
  }
  int NumParameters() const override { return parameters_; }

private:
  int parameters_;
  const EnergyFunction& evaluate_;
};

class ProgressForwarder final : public ceres::IterationCallback
{
public:
  ProgressForwarder(const std::function<bool(double)>& progress, int cap) :
      progress_(progress), cap_(std::max(cap, 1))
  {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override
  {
    const double fraction = std::min(
        1.0, static_cast<double>(summary.iteration) / static_cast<double>(cap_));
    if (!progress_(fraction)) {
      cancelled = true;
      return ceres::SOLVER_ABORT;
    }
    return ceres::SOLVER_CONTINUE;
  }
  bool cancelled{false};

private:
  const std::function<bool(double)>& progress_;
  int cap_;
};

/// glibc's heap during one large solve (lbfgs.h, setLargeSolveHeapTuning):
/// Ceres allocates its line search's vectors (8 bytes per parameter each)
/// afresh in every iteration; with glibc's default thresholds they are
/// mapped, or trimmed from the top of the heap once freed, and faulted in
/// again each time (bench/lbfgs_heap: a bare 3M-parameter solve 31.6 s,
/// 9.3 s without). During the solve every block comes from the heap and nothing is
/// trimmed (the peak is the solve's own either way: freed blocks are reused);
/// after it the free memory goes back to the system (malloc_trim) and the
/// thresholds are left where glibc's own adjustment ends (32 MB and 64 MB).
class LargeSolveHeap
{
public:
  explicit LargeSolveHeap(int parameters)
  {
#if defined(__GLIBC__)
    const std::size_t bytes = sizeof(double) * static_cast<std::size_t>(parameters);
    if (!g_heap_tuning.load() || bytes < kMinBytes)
      return;
    active_ = true;
    const std::lock_guard<std::mutex> lock(mutex());
    if (count()++ == 0) {
      mallopt(M_MMAP_THRESHOLD, kDuringSolve);
      mallopt(M_TRIM_THRESHOLD, kDuringSolve);
    }
#else
    (void)parameters;
#endif
  }
  ~LargeSolveHeap()
  {
#if defined(__GLIBC__)
    if (!active_)
      return;
    // The last of concurrent solves ends the tuning.
    const std::lock_guard<std::mutex> lock(mutex());
    if (--count() > 0)
      return;
    malloc_trim(0);
    mallopt(M_MMAP_THRESHOLD, static_cast<int>(kMmapCeiling));
    mallopt(M_TRIM_THRESHOLD, static_cast<int>(kTrimCeiling));
#endif
  }
  LargeSolveHeap(const LargeSolveHeap&) = delete;
  LargeSolveHeap& operator=(const LargeSolveHeap&) = delete;

private:
  static std::mutex& mutex()
  {
    static std::mutex m;
    return m;
  }
  static int& count()
  {
    static int running = 0;
    return running;
  }
  static constexpr std::size_t kMinBytes = std::size_t{1} << 20;
  static constexpr std::size_t kMmapCeiling = std::size_t{32} << 20;
  static constexpr std::size_t kTrimCeiling = std::size_t{64} << 20;
  static constexpr int kDuringSolve = std::numeric_limits<int>::max();
  bool active_{false};
};

} // namespace

LbfgsResult
minimizeLbfgs(int parameters,
              const EnergyFunction& evaluate,
              const LbfgsSettings& settings,
              std::vector<double>& x,
              const std::function<bool(double)>& progress)
{
  LbfgsResult result;
  x.resize(static_cast<std::size_t>(std::max(parameters, 0)), 0.0);
  double e0 = 0.0;
  evaluate(x.data(), &e0, nullptr);
  result.initial_energy = result.final_energy = e0;
  if (parameters <= 0 || settings.max_iterations <= 0) {
    result.usable = true;
    result.summary = "no variables or no iterations: nothing solved";
    return result;
  }
  ceres::GradientProblemSolver::Options o;
  o.line_search_direction_type = ceres::LBFGS;
  o.max_lbfgs_rank = std::max(settings.lbfgs_rank, 1);
  o.max_num_iterations = settings.max_iterations;
  o.function_tolerance = settings.function_tolerance;
  o.gradient_tolerance = settings.gradient_tolerance;
  o.parameter_tolerance = settings.parameter_tolerance;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  std::unique_ptr<ProgressForwarder> forwarder;
  if (progress) {
    forwarder = std::make_unique<ProgressForwarder>(progress, settings.max_iterations);
    o.callbacks.push_back(forwarder.get());
  }
  ceres::GradientProblem problem(new Energy(parameters, evaluate));
  ceres::GradientProblemSolver::Summary summary;
  const std::vector<double> x0 = x;
  {
    const LargeSolveHeap heap(parameters);
    ceres::Solve(o, problem, x.data(), &summary);
  }
  result.cancelled = forwarder && forwarder->cancelled;
  result.usable = summary.IsSolutionUsable() && !result.cancelled;
  if (!result.usable && !(result.cancelled && settings.keep_partial_on_cancel))
    x = x0;
  result.iterations =
      static_cast<int>(summary.iterations.empty() ? 0 : summary.iterations.size() - 1);
  double e1 = e0;
  evaluate(x.data(), &e1, nullptr);
  result.final_energy = e1;
  result.summary = summary.BriefReport();
  return result;
}

} // namespace detail
} // namespace locus
