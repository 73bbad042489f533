#include <locus/common/stage.h>

#include <pcl/console/print.h>

#include <cmath>
#include <cstdio>
#include <utility>

namespace locus {
namespace detail {

OptionCheck::OptionCheck(std::string stage) : stage_(std::move(stage)) {}

OptionCheck&
OptionCheck::require(bool ok, const char* name, double value, const char* rule)
{
  if (ok)
    return *this;
  char text[320];
  std::snprintf(text,
                sizeof text,
                "option %s%s = %g: must be %s",
                prefix_.c_str(),
                name,
                value,
                rule);
  return fail(text);
}

std::string
OptionCheck::setPrefix(std::string prefix)
{
  std::swap(prefix, prefix_);
  return prefix;
}

OptionCheck&
OptionCheck::fail(const std::string& what)
{
  PCL_ERROR("[locus::%s::validate] %s\n", stage_.c_str(), what.c_str());
  if (message_.empty())
    message_ = what;
  return *this;
}

OptionCheck&
OptionCheck::indices(const std::vector<int>* indices,
                     std::size_t n,
                     bool allow_duplicates)
{
  if (!indices)
    return *this;
  std::vector<bool> seen(allow_duplicates ? 0 : n, false);
  for (const int i : *indices) {
    if (i < 0 || static_cast<std::size_t>(i) >= n)
      return fail("setIndices(): index " + std::to_string(i) +
                  " is outside the cloud (" + std::to_string(n) + " points)");
    if (!allow_duplicates) {
      if (seen[static_cast<std::size_t>(i)])
        return fail("setIndices(): index " + std::to_string(i) +
                    " is given twice (each point at most once)");
      seen[static_cast<std::size_t>(i)] = true;
    }
  }
  return *this;
}

OptionCheck&
OptionCheck::positive(const char* name, double value)
{
  return require(std::isfinite(value) && value > 0.0, name, value, "finite and > 0");
}

OptionCheck&
OptionCheck::nonNegative(const char* name, double value)
{
  return require(std::isfinite(value) && value >= 0.0, name, value, "finite and >= 0");
}

OptionCheck&
OptionCheck::atLeast(const char* name, double value, double low)
{
  char rule[64];
  std::snprintf(rule, sizeof rule, ">= %g", low);
  return require(std::isfinite(value) && value >= low, name, value, rule);
}

OptionCheck&
OptionCheck::inRange(
    const char* name, double value, double low, double high, bool open_high)
{
  char rule[96];
  std::snprintf(rule, sizeof rule, "in [%g, %g%s", low, high, open_high ? ")" : "]");
  const bool ok = std::isfinite(value) && value >= low &&
                  (open_high ? value < high : value <= high);
  return require(ok, name, value, rule);
}

} // namespace detail
} // namespace locus
