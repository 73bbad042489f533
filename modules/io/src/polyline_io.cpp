// Polylines (lines of curvature) as .vtk, .obj and .dxf (polyline_io.h).
#include <locus/io/cloud_io.h>
#include <locus/io/polyline_io.h>

#include "io_detail.h"
#include "readers.h"

#include <Eigen/Geometry>

#include <dl_codes.h>
#include <dl_writer_ascii.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <set>
#include <sstream>

namespace locus {
namespace io {

namespace {

using detail::checkWritableTarget;
using detail::fail;
using detail::writeContents;

/// The title (second line) of the VTK files LOCUS writes; a file with it must
/// hold every array.
const char* const kVtkTitle = "LOCUS polylines (family curvature confidence line_id)";
/// The first line of the OBJ files LOCUS writes, followed by the counts.
const char* const kObjHeader = "# LOCUS polylines:";

/// Lines of fewer than two points are left out of every file.
bool
drawn(const Polyline& line)
{
  return line.points.size() >= 2;
}

/// The indices of a line's points in its file, the first repeated when closed.
std::size_t
drawnSize(const Polyline& line)
{
  return line.points.size() + (line.closed ? 1 : 0);
}

/// The first non-finite value of `values` (its index), or `values.size()`.
std::size_t
firstNonFinite(const std::vector<float>& values)
{
  std::size_t i = 0;
  while (i < values.size() && std::isfinite(values[i]))
    ++i;
  return i;
}

/// Finite coordinates and per-point arrays of the right size; finite array
/// values too when `finite_values` (VTK: its ASCII reader cannot read `nan`).
bool
checkLines(const std::string& path,
           const std::vector<Polyline>& lines,
           bool finite_values,
           std::string* error)
{
  for (std::size_t k = 0; k < lines.size(); ++k) {
    const Polyline& l = lines[k];
    const std::string which = path + ": polyline " + std::to_string(k);
    if (!l.curvature.empty() && l.curvature.size() != l.points.size())
      return fail(error,
                  which + " has " + std::to_string(l.curvature.size()) +
                      " curvatures for " + std::to_string(l.points.size()) + " points");
    if (!l.confidence.empty() && l.confidence.size() != l.points.size())
      return fail(error,
                  which + " has " + std::to_string(l.confidence.size()) +
                      " confidences for " + std::to_string(l.points.size()) +
                      " points");
    for (const auto& p : l.points)
      if (!p.allFinite())
        return fail(error, which + " has a non-finite point");
    if (!finite_values)
      continue;
    const std::string vtk = " (VTK's ASCII reader cannot read nan)";
    if (const std::size_t i = firstNonFinite(l.curvature); i < l.curvature.size())
      return fail(error,
                  which + " has a non-finite curvature at point " + std::to_string(i) +
                      vtk);
    if (const std::size_t i = firstNonFinite(l.confidence); i < l.confidence.size())
      return fail(error,
                  which + " has a non-finite confidence at point " + std::to_string(i) +
                      vtk);
  }
  return true;
}

/// Appends the shortest text that reads back as `value` (`nan` when not finite:
/// the OBJ and DXF writers never give one, the VTK writer refuses them).
void
appendFloat(std::string& out, float value)
{
  if (!std::isfinite(value)) {
    out += "nan";
    return;
  }
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), value);
  out.append(buf, r.ptr);
}

void
appendPoint(std::string& out, const char* prefix, const Eigen::Vector3f& p)
{
  out += prefix;
  appendFloat(out, p.x());
  out += ' ';
  appendFloat(out, p.y());
  out += ' ';
  appendFloat(out, p.z());
  out += '\n';
}

/// Appends one POINT_DATA array of every drawn point after its `header` line
/// (`SCALARS ...` and its LOOKUP_TABLE, or a FIELD array's line), one
/// `value(out, line, i)` a line.
template <typename Value>
void
appendVtkArray(std::string& out,
               const std::string& header,
               const std::vector<Polyline>& lines,
               Value value)
{
  out += header;
  out += '\n';
  for (const auto& l : lines)
    if (drawn(l))
      for (std::size_t i = 0; i < l.points.size(); ++i) {
        value(out, l, i);
        out += '\n';
      }
}

/// ASCII legacy VTK 4.2 POLYDATA: POINTS, LINES, POINT_DATA arrays.
std::string
vtkText(const std::vector<Polyline>& lines)
{
  std::size_t n_points = 0, n_cells = 0, n_indices = 0;
  for (const auto& l : lines)
    if (drawn(l)) {
      n_points += l.points.size();
      n_indices += drawnSize(l) + 1;
      ++n_cells;
    }
  std::string out = std::string("# vtk DataFile Version 4.2\n") + kVtkTitle +
                    "\nASCII\nDATASET POLYDATA\n";
  out += "POINTS " + std::to_string(n_points) + " float\n";
  for (const auto& l : lines)
    if (drawn(l))
      for (const auto& p : l.points)
        appendPoint(out, "", p);
  out += "LINES " + std::to_string(n_cells) + " " + std::to_string(n_indices) + "\n";
  std::size_t base = 0;
  for (const auto& l : lines) {
    if (!drawn(l))
      continue;
    out += std::to_string(drawnSize(l));
    for (std::size_t i = 0; i < drawnSize(l); ++i)
      out += " " + std::to_string(base + i % l.points.size());
    out += '\n';
    base += l.points.size();
  }
  out += "POINT_DATA " + std::to_string(n_points) + "\n";
  // `family` is the active scalars (the colour viewers start with); the others
  // are FIELD arrays, which vtkPolyDataReader keeps by default (it keeps only
  // the first SCALARS unless ReadAllScalarsOn()).
  const std::string n = " 1 " + std::to_string(n_points);
  appendVtkArray(out,
                 "SCALARS family int 1\nLOOKUP_TABLE default",
                 lines,
                 [](std::string& o, const Polyline& l, std::size_t) {
                   o += std::to_string(l.family);
                 });
  appendVtkArray(out,
                 "FIELD FieldData 3\ncurvature" + n + " float",
                 lines,
                 [](std::string& o, const Polyline& l, std::size_t i) {
                   appendFloat(o, l.curvature.empty() ? 0.f : l.curvature[i]);
                 });
  appendVtkArray(out,
                 "confidence" + n + " float",
                 lines,
                 [](std::string& o, const Polyline& l, std::size_t i) {
                   appendFloat(o, l.confidence.empty() ? 0.f : l.confidence[i]);
                 });
  appendVtkArray(out,
                 "line_id" + n + " unsigned_int",
                 lines,
                 [](std::string& o, const Polyline& l, std::size_t) {
                   o += std::to_string(l.id);
                 });
  return out;
}

/// OBJ: the counts in a comment, every `v`, then the `l` elements grouped by
/// family.
std::string
objText(const std::vector<Polyline>& lines)
{
  std::size_t n_points = 0, n_cells = 0;
  for (const auto& l : lines)
    if (drawn(l)) {
      n_points += l.points.size();
      ++n_cells;
    }
  std::string out = std::string(kObjHeader) + " " + std::to_string(n_cells) +
                    " lines, " + std::to_string(n_points) + " vertices\n";
  for (const auto& l : lines)
    if (drawn(l))
      for (const auto& p : l.points)
        appendPoint(out, "v ", p);
  std::size_t base = 1;
  bool first = true;
  int family = 0;
  for (const auto& l : lines) {
    if (!drawn(l))
      continue;
    if (first || l.family != family)
      out += "g " + polylineLayerName(l.family) + "\n";
    first = false;
    family = l.family;
    out += "l";
    for (std::size_t i = 0; i < drawnSize(l); ++i)
      out += " " + std::to_string(base + i % l.points.size());
    out += '\n';
    base += l.points.size();
  }
  return out;
}

/// dxflib's ASCII writer into a string instead of a file: the same group
/// layout as DL_WriterA, so that the caller can check the final write.
/// DL_WriterA opens its own stream on the name given; "" opens nothing.
class DxfStringWriter : public DL_WriterA
{
public:
  explicit DxfStringWriter(std::string& out) : DL_WriterA("", DL_VERSION_R12), out_(out)
  {}

  /// Reals as the shortest fixed-point text of the float they hold (every
  /// value LOCUS writes is a float), with at least one decimal.
  void dxfReal(int gc, double value) const override
  {
    char buf[96];
    const auto r = std::to_chars(
        buf, buf + sizeof(buf), static_cast<float>(value), std::chars_format::fixed);
    std::string text(buf, r.ptr);
    if (text.find('.') == std::string::npos)
      text += ".0";
    dxfString(gc, text);
  }
  void dxfInt(int gc, int value) const override
  {
    dxfString(gc, std::to_string(value));
  }
  void dxfHex(int gc, int value) const override
  {
    char buf[16];
    std::snprintf(buf, sizeof(buf), "%0X", static_cast<unsigned>(value));
    dxfString(gc, buf);
  }
  void dxfString(int gc, const char* value) const override
  {
    dxfString(gc, std::string(value));
  }
  void dxfString(int gc, const std::string& value) const override
  {
    out_ += (gc < 10 ? "  " : (gc < 100 ? " " : "")) + std::to_string(gc) + "\n" +
            value + "\n";
  }

private:
  std::string& out_;
};

/// DXF layer colours (AutoCAD colour index): d1 red, d2 blue, others white.
int
layerColor(int family)
{
  return family == 0 ? 1 : (family == 1 ? 5 : 7);
}

/// The HEADER and TABLES sections: the version, the extents, the CONTINUOUS
/// line type and one layer per family (after layer "0").
void
writeDxfTables(const DxfStringWriter& dw,
               const std::vector<Polyline>& lines,
               const std::set<int>& families)
{
  dw.comment("LOCUS polylines (dxflib)");
  dw.sectionHeader();
  dw.dxfString(9, "$ACADVER");
  dw.dxfString(1, "AC1009");
  Eigen::AlignedBox3f box;
  for (const auto& l : lines)
    if (drawn(l))
      for (const auto& p : l.points)
        box.extend(p);
  if (!box.isEmpty()) {
    dw.dxfString(9, "$EXTMIN");
    dw.coord(10, box.min().x(), box.min().y(), box.min().z());
    dw.dxfString(9, "$EXTMAX");
    dw.coord(10, box.max().x(), box.max().y(), box.max().z());
  }
  dw.sectionEnd();
  dw.sectionTables();
  dw.tableLinetypes(1);
  dw.tableLinetypeEntry();
  dw.dxfString(2, "CONTINUOUS");
  dw.dxfInt(70, 0);
  dw.dxfString(3, "Solid line");
  dw.dxfInt(72, 65);
  dw.dxfInt(73, 0);
  dw.dxfReal(40, 0.0);
  dw.tableEnd();
  dw.tableLayers(static_cast<int>(families.size()) + 1);
  auto layer = [&dw](const std::string& name, int color) {
    dw.tableLayerEntry();
    dw.dxfString(2, name);
    dw.dxfInt(70, 0);
    dw.dxfInt(62, color);
    dw.dxfString(6, "CONTINUOUS");
  };
  layer("0", 7);
  for (int f : families)
    layer(polylineLayerName(f), layerColor(f));
  dw.tableEnd();
  dw.sectionEnd();
}

/// DXF R12: every drawn line a 3D POLYLINE (flag 8, and 1 when closed) of
/// VERTEX entities (flag 32) on its family's layer, closed by SEQEND.
std::string
dxfText(const std::vector<Polyline>& lines)
{
  std::string out;
  const DxfStringWriter dw(out);
  std::set<int> families;
  for (const auto& l : lines)
    if (drawn(l))
      families.insert(l.family);
  writeDxfTables(dw, lines, families);
  dw.sectionBlocks();
  dw.sectionEnd();
  dw.sectionEntities();
  for (const auto& l : lines) {
    if (!drawn(l))
      continue;
    const std::string layer = polylineLayerName(l.family);
    dw.entity("POLYLINE");
    dw.entityAttributes(DL_Attributes(layer, 256, 0, "BYLAYER", 1.0));
    dw.dxfInt(66, 1);
    dw.dxfInt(70, 8 | (l.closed ? 1 : 0));
    dw.coord(10, 0.0, 0.0, 0.0);
    for (std::size_t i = 0; i < drawnSize(l); ++i) {
      const Eigen::Vector3f& p = l.points[i % l.points.size()];
      dw.entity("VERTEX");
      dw.dxfString(8, layer);
      dw.coord(10, p.x(), p.y(), p.z());
      dw.dxfInt(70, 32);
    }
    dw.entity("SEQEND");
    dw.dxfString(8, layer);
  }
  dw.sectionEnd();
  dw.dxfEOF();
  return out;
}

// --- reading ----------------------------------------------------------------

/// Whitespace-separated tokens of a text, with their line numbers.
class Tokens
{
public:
  explicit Tokens(const std::string& text) : text_(text) {}

  /// The next token; false at the end of the text.
  bool next(std::string& token)
  {
    while (pos_ < text_.size() &&
           std::isspace(static_cast<unsigned char>(text_[pos_]))) {
      if (text_[pos_] == '\n')
        ++line_;
      ++pos_;
    }
    if (pos_ >= text_.size())
      return false;
    const std::size_t start = pos_;
    while (pos_ < text_.size() &&
           !std::isspace(static_cast<unsigned char>(text_[pos_])))
      ++pos_;
    token.assign(text_, start, pos_ - start);
    return true;
  }
  /// The next token without taking it ("" at the end).
  std::string peek()
  {
    const std::size_t pos = pos_, line = line_;
    std::string token;
    next(token);
    pos_ = pos;
    line_ = line;
    return token;
  }
  /// The rest of the current line (for VTK's header lines), newline dropped.
  bool line(std::string& text)
  {
    if (pos_ >= text_.size())
      return false;
    const std::size_t end = std::min(text_.find('\n', pos_), text_.size());
    text.assign(text_, pos_, end - pos_);
    if (!text.empty() && text.back() == '\r')
      text.pop_back();
    pos_ = end < text_.size() ? end + 1 : end;
    ++line_;
    return true;
  }
  /// Line number (1-based) of the last token.
  std::size_t lineNumber() const { return line_; }
  /// Characters not read yet.
  std::size_t remaining() const { return text_.size() - pos_; }

private:
  const std::string& text_;
  std::size_t pos_{0};
  std::size_t line_{1};
};

bool
parseDouble(const std::string& token, double& value)
{
  const char* first = token.data();
  const char* last = first + token.size();
  if (first != last && *first == '+')
    ++first;
  const auto r = std::from_chars(first, last, value);
  return r.ec == std::errc() && r.ptr == last;
}

bool
parseInt(const std::string& token, long long& value)
{
  const auto r = std::from_chars(token.data(), token.data() + token.size(), value);
  return r.ec == std::errc() && r.ptr == token.data() + token.size();
}

/// What a VTK or OBJ file holds before it becomes Polylines.
struct RawPolylines
{
  std::vector<Eigen::Vector3f> points;
  std::vector<std::vector<std::size_t>> cells;
  std::vector<int> cell_family;                      ///< OBJ: per cell; VTK: empty
  std::map<std::string, std::vector<double>> arrays; ///< VTK POINT_DATA
};

/// A VTK reader's error at the current line.
bool
vtkFail(const std::string& path, Tokens& t, const std::string& what, std::string* error)
{
  return fail(error, path + ": line " + std::to_string(t.lineNumber()) + ": " + what);
}

/// Reads `count` numbers into `values`; `what` names them in errors.
/// a * b, or the largest size when it overflows (no file holds that many).
std::size_t
product(std::size_t a, std::size_t b)
{
  return b != 0 && a > std::numeric_limits<std::size_t>::max() / b
             ? std::numeric_limits<std::size_t>::max()
             : a * b;
}

/// `count` values cannot fit in what is left of the text (each takes a
/// character and a separator): refused before anything is allocated.
bool
fits(const std::string& path,
     const Tokens& t,
     std::size_t count,
     const std::string& what,
     std::string* error)
{
  if (count <= t.remaining() / 2 + 1)
    return true;
  return fail(error,
              path + ": truncated: " + what + " states " + std::to_string(count) +
                  " values, more than the rest of the file can hold");
}

bool
readNumbers(const std::string& path,
            Tokens& t,
            std::size_t count,
            const std::string& what,
            std::vector<double>& values,
            std::string* error)
{
  if (!fits(path, t, count, what, error))
    return false;
  values.resize(count);
  std::string token;
  for (std::size_t i = 0; i < count; ++i) {
    if (!t.next(token))
      return fail(error,
                  path + ": truncated: " + what + " ends after " + std::to_string(i) +
                      " of " + std::to_string(count) + " values");
    if (!parseDouble(token, values[i]))
      return vtkFail(path, t, "'" + token + "' is not a number (" + what + ")", error);
  }
  return true;
}

/// Reads a count (a non-negative integer) named `what`.
bool
readCount(const std::string& path,
          Tokens& t,
          const std::string& what,
          std::size_t& count,
          std::string* error)
{
  std::string token;
  long long v = -1;
  if (!t.next(token))
    return fail(error, path + ": truncated: no " + what);
  if (!parseInt(token, v) || v < 0)
    return vtkFail(path, t, "bad " + what + " '" + token + "'", error);
  count = static_cast<std::size_t>(v);
  return true;
}

/// Reads `count` non-negative integers (indices, sizes) named `what`.
bool
readIndices(const std::string& path,
            Tokens& t,
            std::size_t count,
            const std::string& what,
            std::vector<std::size_t>& values,
            std::string* error)
{
  if (!fits(path, t, count, what, error))
    return false;
  values.resize(count);
  std::string token;
  for (std::size_t i = 0; i < count; ++i) {
    long long v = -1;
    if (!t.next(token))
      return fail(error,
                  path + ": truncated: " + what + " ends after " + std::to_string(i) +
                      " of " + std::to_string(count) + " values");
    if (!parseInt(token, v) || v < 0)
      return vtkFail(path, t, "'" + token + "' is not an index (" + what + ")", error);
    values[i] = static_cast<std::size_t>(v);
  }
  return true;
}

/// `LINES n size` (or `POLYGONS`: `kw`) and its cells, in the legacy (4.2) or
/// the 5.1 layout (OFFSETS and CONNECTIVITY).
bool
readVtkCells(const std::string& path,
             Tokens& t,
             const std::string& kw,
             RawPolylines& raw,
             std::string* error)
{
  std::size_t n = 0, size = 0;
  if (!readCount(path, t, kw + " count", n, error) ||
      !readCount(path, t, kw + " size", size, error))
    return false;
  std::vector<std::size_t> v;
  std::string token;
  const std::string mismatch =
      kw + " size " + std::to_string(size) + " does not match its cells";
  if (t.peek() == "OFFSETS") {
    std::vector<std::size_t> offsets;
    t.next(token);
    if (!t.next(token))
      return fail(error, path + ": truncated: no type after OFFSETS");
    if (!readIndices(path, t, n, "OFFSETS", offsets, error))
      return false;
    if (!t.next(token) || token != "CONNECTIVITY" || !t.next(token))
      return vtkFail(path, t, "CONNECTIVITY expected", error);
    if (!readIndices(path, t, size, "CONNECTIVITY", v, error))
      return false;
    for (std::size_t c = 0; c + 1 < offsets.size(); ++c) {
      if (offsets[c + 1] < offsets[c] || offsets[c + 1] > v.size())
        return vtkFail(path, t, "bad OFFSETS", error);
      raw.cells.emplace_back(v.begin() + static_cast<std::ptrdiff_t>(offsets[c]),
                             v.begin() + static_cast<std::ptrdiff_t>(offsets[c + 1]));
    }
  } else {
    if (!readIndices(path, t, size, kw, v, error))
      return false;
    std::size_t at = 0;
    for (std::size_t c = 0; c < n; ++c) {
      if (at >= v.size() || v[at] > v.size() - at - 1)
        return vtkFail(path, t, mismatch, error);
      const auto first = v.begin() + static_cast<std::ptrdiff_t>(at + 1);
      raw.cells.emplace_back(first, first + static_cast<std::ptrdiff_t>(v[at]));
      at += 1 + v[at];
    }
    if (at != v.size())
      return vtkFail(path, t, mismatch, error);
  }
  for (const auto& c : raw.cells)
    for (std::size_t i : c)
      if (i >= raw.points.size())
        return vtkFail(path,
                       t,
                       kw + " index " + std::to_string(i) + " out of range (" +
                           std::to_string(raw.points.size()) + " points)",
                       error);
  return true;
}

/// One attribute of POINT_DATA / CELL_DATA (`n` tuples; a FIELD of the dataset
/// when `n` is npos): SCALARS, FIELD, VECTORS or NORMALS. Arrays of one
/// component go into `arrays` (when given).
bool
readVtkAttribute(const std::string& path,
                 Tokens& t,
                 const std::string& keyword,
                 std::size_t n,
                 std::map<std::string, std::vector<double>>* arrays,
                 std::string* error)
{
  std::string name, type, token;
  std::vector<double> values;
  if (keyword == "SCALARS") {
    if (!t.next(name) || !t.next(type))
      return fail(error, path + ": truncated SCALARS");
    std::size_t comps = 1;
    if (t.peek() != "LOOKUP_TABLE" &&
        !readCount(path, t, "SCALARS components", comps, error))
      return false;
    if (!t.next(token) || token != "LOOKUP_TABLE" || !t.next(token))
      return vtkFail(path, t, "LOOKUP_TABLE expected after SCALARS " + name, error);
    if (!readNumbers(path, t, product(n, comps), "SCALARS " + name, values, error))
      return false;
    if (arrays && comps == 1)
      (*arrays)[name] = std::move(values);
    return true;
  }
  if (keyword == "COLOR_SCALARS") { // name, components, then values in [0, 1]
    std::size_t comps = 0;
    if (!t.next(name))
      return fail(error, path + ": truncated COLOR_SCALARS");
    if (!readCount(path, t, "COLOR_SCALARS components", comps, error))
      return false;
    return readNumbers(path, t, product(comps, n), keyword + " " + name, values, error);
  }
  if (keyword == "VECTORS" || keyword == "NORMALS") {
    if (!t.next(name) || !t.next(type))
      return fail(error, path + ": truncated " + keyword);
    return readNumbers(path, t, product(3, n), keyword + " " + name, values, error);
  }
  // FIELD name k, then k arrays: name components tuples type values.
  std::size_t k = 0;
  if (!t.next(name))
    return fail(error, path + ": truncated FIELD");
  if (!readCount(path, t, "FIELD array count", k, error))
    return false;
  const std::string field = name;
  for (std::size_t a = 0; a < k; ++a) {
    std::size_t comps = 0, tuples = 0;
    if (!t.next(name))
      return fail(error,
                  path + ": truncated: FIELD " + field + " ends after " +
                      std::to_string(a) + " of " + std::to_string(k) + " arrays");
    if (!readCount(path, t, name + " components", comps, error) ||
        !readCount(path, t, name + " tuples", tuples, error))
      return false;
    if (!t.next(type))
      return fail(error, path + ": truncated: no type of FIELD array " + name);
    if (n != std::string::npos && tuples != n)
      return vtkFail(path,
                     t,
                     "FIELD array " + name + " has " + std::to_string(tuples) +
                         " tuples for " + std::to_string(n),
                     error);
    if (!readNumbers(path, t, product(comps, tuples), "FIELD " + name, values, error))
      return false;
    if (arrays && comps == 1)
      (*arrays)[name] = std::move(values);
  }
  return true;
}

/// The header lines and the sections of an ASCII legacy VTK POLYDATA file.
bool
parseVtk(const std::string& path,
         const std::string& text,
         const std::string& cells,
         RawPolylines& raw,
         bool& locus_file,
         std::string* error)
{
  Tokens t(text);
  std::string magic, title, format, token, type;
  if (!t.line(magic) || magic.rfind("# vtk DataFile Version", 0) != 0)
    return fail(error, path + ": not a legacy VTK file (no '# vtk DataFile' line)");
  if (!t.line(title) || !t.next(format))
    return fail(error, path + ": truncated VTK header");
  locus_file = title == kVtkTitle;
  if (format == "BINARY")
    return fail(error, path + ": binary VTK is not supported (write it as ASCII)");
  if (format != "ASCII")
    return vtkFail(path, t, "ASCII expected, not '" + format + "'", error);
  if (!t.next(token) || token != "DATASET" || !t.next(type))
    return vtkFail(path, t, "DATASET expected", error);
  if (type != "POLYDATA")
    return vtkFail(path, t, "DATASET " + type + " is not POLYDATA", error);
  std::map<std::string, std::vector<double>>* arrays = nullptr;
  std::size_t n_attr = std::string::npos; // npos: no POINT_DATA / CELL_DATA yet
  bool have_points = false;
  while (t.next(token)) {
    if (token == "POINTS") {
      std::size_t n = 0;
      std::vector<double> xyz;
      if (!readCount(path, t, "POINTS count", n, error))
        return false;
      if (!t.next(type))
        return fail(error, path + ": truncated POINTS");
      if (!readNumbers(path, t, product(3, n), "POINTS", xyz, error))
        return false;
      for (const double v : xyz) // stored as float: within its range
        if (!(std::abs(v) <= std::numeric_limits<float>::max()))
          return vtkFail(path, t, "a POINTS coordinate is not a finite float", error);
      raw.points.resize(n);
      for (std::size_t i = 0; i < n; ++i)
        raw.points[i] =
            Eigen::Vector3d(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]).cast<float>();
      have_points = true;
    } else if (token == cells) {
      if (!have_points)
        return vtkFail(path, t, token + " before POINTS", error);
      if (!readVtkCells(path, t, token, raw, error))
        return false;
    } else if (token == "VERTICES" && cells == "POLYGONS") {
      RawPolylines vertices; // a mesh's vertex cells (PCL writes them): skipped
      vertices.points = raw.points;
      if (!readVtkCells(path, t, token, vertices, error))
        return false;
    } else if (token == "VERTICES" || token == "POLYGONS" || token == "LINES" ||
               token == "TRIANGLE_STRIPS") {
      std::size_t n = 0, size = 0;
      if (!readCount(path, t, token + " count", n, error) ||
          !readCount(path, t, token + " size", size, error))
        return false;
      if (n != 0)
        return vtkFail(path, t, "holds " + token + ", not only " + cells, error);
    } else if (token == "POINT_DATA" || token == "CELL_DATA") {
      if (!readCount(path, t, token + " count", n_attr, error))
        return false;
      const std::size_t expected =
          token == "POINT_DATA" ? raw.points.size() : raw.cells.size();
      if (n_attr != expected)
        return vtkFail(path,
                       t,
                       token + " " + std::to_string(n_attr) + " for " +
                           std::to_string(expected) +
                           (token == "POINT_DATA" ? " points" : " cells"),
                       error);
      arrays = token == "POINT_DATA" ? &raw.arrays : nullptr;
    } else if (token == "SCALARS" || token == "FIELD" || token == "VECTORS" ||
               token == "NORMALS" || token == "COLOR_SCALARS") {
      if (token != "FIELD" && n_attr == std::string::npos)
        return vtkFail(path, t, token + " before POINT_DATA", error);
      if (!readVtkAttribute(path, t, token, n_attr, arrays, error))
        return false;
    } else {
      return vtkFail(path, t, "unexpected '" + token + "'", error);
    }
  }
  return true;
}

/// Integral values of a VTK array (`family`, `line_id`) in [lo, hi].
bool
checkIntegral(const std::string& path,
              const std::vector<double>& values,
              const std::string& name,
              double lo,
              double hi,
              std::string* error)
{
  for (std::size_t i = 0; i < values.size(); ++i)
    if (!(values[i] >= lo && values[i] <= hi) || std::floor(values[i]) != values[i])
      return fail(error,
                  path + ": " + name + " of point " + std::to_string(i) +
                      " is not an integer in range");
  return true;
}

/// Polylines from cells: a cell whose last index is its first (and that has
/// three or more) is closed; families and ids from the arrays (VTK), the cells'
/// families (OBJ) or 0, and the position.
bool
assemble(const std::string& path,
         const RawPolylines& raw,
         std::vector<Polyline>& lines,
         std::string* error)
{
  auto array = [&raw](const char* name) -> const std::vector<double>* {
    const auto it = raw.arrays.find(name);
    return it == raw.arrays.end() ? nullptr : &it->second;
  };
  const auto* family = array("family");
  const auto* ids = array("line_id");
  const auto* curvature = array("curvature");
  const auto* confidence = array("confidence");
  if ((family && !checkIntegral(path,
                                *family,
                                "family",
                                std::numeric_limits<int>::lowest(),
                                std::numeric_limits<int>::max(),
                                error)) ||
      (ids &&
       !checkIntegral(
           path, *ids, "line_id", 0, std::numeric_limits<std::uint32_t>::max(), error)))
    return false;
  lines.clear();
  lines.reserve(raw.cells.size());
  for (std::size_t c = 0; c < raw.cells.size(); ++c) {
    std::vector<std::size_t> cell = raw.cells[c];
    Polyline l;
    l.closed = cell.size() >= 3 && cell.front() == cell.back();
    if (l.closed)
      cell.pop_back();
    l.id = static_cast<std::uint32_t>(c);
    if (!raw.cell_family.empty())
      l.family = raw.cell_family[c];
    if (!cell.empty()) {
      if (family)
        l.family = static_cast<int>((*family)[cell[0]]);
      if (ids)
        l.id = static_cast<std::uint32_t>((*ids)[cell[0]]);
    }
    for (std::size_t i : cell) {
      l.points.push_back(raw.points[i]);
      if (curvature)
        l.curvature.push_back(static_cast<float>((*curvature)[i]));
      if (confidence)
        l.confidence.push_back(static_cast<float>((*confidence)[i]));
    }
    lines.push_back(std::move(l));
  }
  return true;
}

bool
readVtkPolylines(const std::string& path,
                 const std::string& text,
                 std::vector<Polyline>& lines,
                 std::string* error)
{
  RawPolylines raw;
  bool locus_file = false;
  if (!parseVtk(path, text, "LINES", raw, locus_file, error))
    return false;
  if (locus_file) {
    for (const char* name : {"family", "curvature", "confidence", "line_id"})
      if (!raw.arrays.count(name))
        return fail(error,
                    path + ": truncated: the array '" + std::string(name) +
                        "' is missing");
    if (text.back() != '\n')
      return fail(error, path + ": truncated: the last line is incomplete");
  }
  return assemble(path, raw, lines, error);
}

/// One `l` element: 1-based or negative (relative) indices, `i/vt` forms.
bool
parseObjElement(const std::string& where,
                std::istringstream& in,
                std::size_t n_points,
                std::vector<std::size_t>& cell,
                std::string* error)
{
  std::string token;
  while (in >> token) {
    long long i = 0;
    const std::string index = token.substr(0, token.find('/'));
    if (!parseInt(index, i) || i == 0)
      return fail(error, where + "'" + token + "' is not a vertex index");
    const long long resolved = i > 0 ? i - 1 : static_cast<long long>(n_points) + i;
    if (resolved < 0 || resolved >= static_cast<long long>(n_points))
      return fail(error,
                  where + "vertex index " + token + " out of range (" +
                      std::to_string(n_points) + " vertices so far)");
    cell.push_back(static_cast<std::size_t>(resolved));
  }
  if (cell.size() < 2)
    return fail(error, where + "a line element needs two vertices");
  return true;
}

/// The OBJ statements LOCUS reads: `v`, `l` and `g` (others are ignored).
bool
readObjPolylines(const std::string& path,
                 const std::string& text,
                 std::vector<Polyline>& lines,
                 std::string* error)
{
  RawPolylines raw;
  std::istringstream file(text);
  std::string row, keyword;
  std::size_t number = 0;
  long long stated_lines = -1, stated_points = -1;
  int family = 0;
  while (std::getline(file, row)) {
    ++number;
    const std::string where = path + ": line " + std::to_string(number) + ": ";
    if (number == 1 && row.rfind(kObjHeader, 0) == 0 &&
        std::sscanf(row.c_str() + std::string(kObjHeader).size(),
                    " %lld lines, %lld",
                    &stated_lines,
                    &stated_points) != 2)
      return fail(error, where + "truncated LOCUS header");
    std::istringstream in(row.substr(0, row.find('#')));
    if (!(in >> keyword))
      continue;
    if (keyword == "v") {
      std::string x[3];
      double c[3];
      for (int k = 0; k < 3; ++k)
        if (!(in >> x[k]) || !parseDouble(x[k], c[k]) ||
            !(std::abs(c[k]) <= std::numeric_limits<float>::max())) // finite as float
          return fail(error, where + "a vertex needs three finite coordinates");
      raw.points.emplace_back(Eigen::Vector3d(c[0], c[1], c[2]).cast<float>());
    } else if (keyword == "l") {
      raw.cells.emplace_back();
      if (!parseObjElement(where, in, raw.points.size(), raw.cells.back(), error))
        return false;
      raw.cell_family.push_back(family);
    } else if (keyword == "g") {
      std::string name;
      family = 0;
      if (in >> name)
        polylineFamilyFromName(name, family);
    }
  }
  if (stated_lines >= 0 &&
      (static_cast<std::size_t>(stated_lines) != raw.cells.size() ||
       static_cast<std::size_t>(stated_points) != raw.points.size() ||
       text.back() != '\n'))
    return fail(error,
                path + ": truncated: the header states " +
                    std::to_string(stated_lines) + " lines and " +
                    std::to_string(stated_points) + " vertices, the file has " +
                    std::to_string(raw.cells.size()) + " and " +
                    std::to_string(raw.points.size()) +
                    (text.back() != '\n' ? " and ends mid-line" : ""));
  return assemble(path, raw, lines, error);
}

} // namespace

// ---------------------------------------------------------------------------

std::string
polylineLayerName(int family)
{
  if (family == 0)
    return "d1_lines";
  if (family == 1)
    return "d2_lines";
  return "family_" + std::to_string(family);
}

bool
polylineFamilyFromName(const std::string& name, int& family)
{
  if (name == "d1_lines" || name == "d2_lines") {
    family = name[1] - '1';
    return true;
  }
  const std::string prefix = "family_";
  long long f = 0;
  if (name.rfind(prefix, 0) != 0 || !parseInt(name.substr(prefix.size()), f) ||
      f < std::numeric_limits<int>::lowest() || f > std::numeric_limits<int>::max())
    return false;
  family = static_cast<int>(f);
  return true;
}

bool
writePolylines(const std::string& path,
               const std::vector<Polyline>& lines,
               std::string* error)
{
  const Format format = formatFromPath(path);
  if (format != Format::Vtk && format != Format::Obj && format != Format::Dxf)
    return fail(error, path + ": polylines are written as .vtk, .obj or .dxf");
  if (!checkLines(path, lines, format == Format::Vtk, error) ||
      !checkWritableTarget(path, error))
    return false;
  try {
    const std::string text = format == Format::Vtk   ? vtkText(lines)
                             : format == Format::Obj ? objText(lines)
                                                     : dxfText(lines);
    return writeContents(path, text, error);
  } catch (const std::exception& e) {
    return fail(error, path + ": " + e.what());
  }
}

bool
readPolylines(const std::string& path, std::vector<Polyline>& lines, std::string* error)
{
  lines.clear();
  const Format format = formatFromPath(path);
  if (format != Format::Vtk && format != Format::Obj)
    return fail(error, path + ": polylines are read from .vtk or .obj");
  try {
    std::ifstream in(path, std::ios::binary);
    if (!in)
      return fail(error, path + ": cannot open");
    const std::string text((std::istreambuf_iterator<char>(in)),
                           std::istreambuf_iterator<char>());
    if (in.bad())
      return fail(error, path + ": read error");
    if (text.empty())
      return fail(error, path + ": empty file");
    return format == Format::Vtk ? readVtkPolylines(path, text, lines, error)
                                 : readObjPolylines(path, text, lines, error);
  } catch (const std::exception& e) {
    lines.clear();
    return fail(error, path + ": " + e.what());
  }
}

namespace detail {

bool
readVtkMesh(const std::string& path,
            std::vector<Eigen::Vector3f>& points,
            std::vector<pcl::Vertices>& faces,
            std::string* error)
{
  points.clear();
  faces.clear();
  try {
    std::ifstream in(path, std::ios::binary);
    if (!in)
      return fail(error, path + ": cannot open");
    const std::string text((std::istreambuf_iterator<char>(in)),
                           std::istreambuf_iterator<char>());
    if (in.bad() || text.empty())
      return fail(error, path + (text.empty() ? ": empty file" : ": read error"));
    RawPolylines raw;
    bool locus_file = false;
    if (!parseVtk(path, text, "POLYGONS", raw, locus_file, error))
      return false;
    for (const auto& cell : raw.cells) {
      if (cell.size() < 3)
        return fail(error, path + ": a polygon has fewer than three vertices");
      pcl::Vertices f;
      for (const std::size_t v : cell)
        f.vertices.push_back(static_cast<pcl::index_t>(v));
      faces.push_back(std::move(f));
    }
    points = std::move(raw.points);
    return true;
  } catch (const std::exception& e) {
    points.clear();
    faces.clear();
    return fail(error, path + ": " + e.what());
  }
}

} // namespace detail

} // namespace io
} // namespace locus
