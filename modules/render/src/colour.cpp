// The colour fields, their maps and their robust ranges (render.h).
#include <locus/common/point_types.h>
#include <locus/common/stage.h>
#include <locus/io/cloud_io.h>
#include <locus/render/render.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace locus {
namespace render {

namespace {

struct Named
{
  const char* name;
  ColorField field;
};

constexpr Named kFields[] = {{"none", ColorField::None},
                             {"k1", ColorField::K1},
                             {"k2", ColorField::K2},
                             {"mean", ColorField::Mean},
                             {"gauss", ColorField::Gauss},
                             {"confidence", ColorField::Confidence},
                             {"flags", ColorField::Flags}};

using Rgb = std::array<std::uint8_t, 3>;

/// Piecewise-linear interpolation of `stops` (evenly spaced over [0, 1]).
template <std::size_t N>
Rgb
ramp(const std::array<Rgb, N>& stops, double t)
{
  t = std::clamp(std::isfinite(t) ? t : 0.5, 0.0, 1.0) * (N - 1);
  const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(t), N - 2);
  const double f = t - static_cast<double>(i);
  Rgb c;
  for (int k = 0; k < 3; ++k)
    c[k] = static_cast<std::uint8_t>(
        std::lround((1.0 - f) * stops[i][k] + f * stops[i + 1][k]));
  return c;
}

/// Moreland's cool-to-warm end points and mid grey, interpolated in RGB.
constexpr std::array<Rgb, 3> kCoolWarm = {
    {{59, 76, 192}, {221, 221, 221}, {180, 4, 38}}};
/// Five stops of viridis (dark purple to yellow).
constexpr std::array<Rgb, 5> kViridis = {
    {{68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}}};

Rgb
flagColour(std::uint32_t flags)
{
  if (flags & FLAG_NOT_ESTIMATED)
    return {40, 40, 40};
  if (flags & FLAG_OUTLIER)
    return {220, 30, 30};
  if (flags & FLAG_BOUNDARY)
    return {140, 60, 170};
  if (flags & FLAG_FLAT)
    return {80, 170, 80};
  if (flags & FLAG_UMBILIC)
    return {240, 150, 30};
  return {200, 200, 200};
}

} // namespace

const char*
colorFieldName(ColorField field)
{
  for (const auto& f : kFields)
    if (f.field == field)
      return f.name;
  return "none";
}

bool
parseColorField(const std::string& name, ColorField& field)
{
  for (const auto& f : kFields)
    if (name == f.name) {
      field = f.field;
      return true;
    }
  return false;
}

const char*
viewName(View view)
{
  return view == View::Top ? "top" : view == View::Front ? "front" : "iso";
}

bool
parseView(const std::string& name, View& view)
{
  if (name == "iso" || name == "top" || name == "front") {
    view = name == "top" ? View::Top : name == "front" ? View::Front : View::Iso;
    return true;
  }
  return false;
}

bool
validate(const RenderOptions& o, std::string* message)
{
  detail::OptionCheck check("render");
  check.inRange("width", o.width, 16, 8192);
  check.inRange("height", o.height, 16, 8192);
  check.inRange("low_percentile", o.low_percentile, 0.0, 100.0, true);
  check.inRange("high_percentile", o.high_percentile, 0.0, 100.0);
  check.require(o.low_percentile < o.high_percentile,
                "high_percentile",
                o.high_percentile,
                "greater than low_percentile");
  check.nonNegative("point_size", o.point_size);
  check.inRange("up_axis", o.up_axis, 0, 2);
  check.positive("line_width", o.line_width);
  return check.result(message);
}

std::array<std::uint8_t, 3>
lineColour(int family)
{
  if (family == 0)
    return {20, 90, 220};
  if (family == 1)
    return {235, 110, 0};
  return {90, 90, 90};
}

std::array<std::uint8_t, 3>
fieldColour(ColorField field, double value, double low, double high)
{
  if (field == ColorField::None)
    return {190, 190, 190};
  if (field == ColorField::Flags)
    return flagColour(static_cast<std::uint32_t>(value));
  if (!std::isfinite(value))
    return {40, 40, 40}; // no estimate
  const double t = high > low ? (value - low) / (high - low) : 0.5;
  return field == ColorField::Confidence ? ramp(kViridis, t) : ramp(kCoolWarm, t);
}

bool
robustRange(const std::vector<double>& values,
            const RenderOptions& options,
            double& low,
            double& high)
{
  std::vector<double> v;
  v.reserve(values.size());
  for (const double x : values)
    if (std::isfinite(x))
      v.push_back(x);
  if (v.empty())
    return false;
  const auto at = [&v](double percentile) {
    const std::size_t k = static_cast<std::size_t>(
        std::lround(percentile / 100.0 * static_cast<double>(v.size() - 1)));
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    return v[k];
  };
  low = at(options.low_percentile);
  high = at(options.high_percentile);
  if (low < 0.0 && high > 0.0) {
    const double m = std::max(-low, high);
    low = -m;
    high = m;
  }
  if (!(high > low)) { // a constant field
    const double pad = std::max(1e-12, 1e-3 * std::abs(low));
    low -= pad;
    high += pad;
  }
  return true;
}

bool
fieldValues(const pcl::PCLPointCloud2& fields,
            ColorField field,
            std::vector<double>& values,
            std::string* error)
{
  values.clear();
  if (field == ColorField::None)
    return true;
  const auto need = [&](const char* name, std::vector<double>& out) {
    if (io::readField(fields, name, out))
      return true;
    if (error)
      *error = std::string("no '") + name + "' field to colour by " +
               colorFieldName(field) + " (a LOCUS curvature cloud has it)";
    return false;
  };
  if (field == ColorField::Flags) {
    if (!io::hasLocusFlags(fields)) {
      if (error)
        *error = "no LOCUS 'flags' field (uint32) to colour by flags";
      return false;
    }
    return need("flags", values);
  }
  if (field == ColorField::Confidence)
    return need("confidence", values);
  std::vector<double> k1, k2;
  if ((field != ColorField::K2 && !need("k1", k1)) ||
      (field != ColorField::K1 && !need("k2", k2)))
    return false;
  if (field == ColorField::K1 || field == ColorField::K2) {
    values = field == ColorField::K1 ? std::move(k1) : std::move(k2);
    return true;
  }
  values.resize(k1.size());
  for (std::size_t i = 0; i < k1.size(); ++i)
    values[i] = field == ColorField::Mean ? 0.5 * (k1[i] + k2[i]) : k1[i] * k2[i];
  return true;
}

} // namespace render
} // namespace locus
