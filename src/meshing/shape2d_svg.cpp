// read_svg_shape: a small SVG reader for outlines. It understands the XML needed for
// geometry (elements, attributes, comments, CDATA, processing instructions, DOCTYPE), the
// shape elements and transforms; paint, CSS and text are ignored: every shape is a set of
// loops whatever its fill or stroke.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/meshing.hpp"
#include "meshing/segment_distance.hpp"

namespace bbw {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Vec2 {
  double x = 0, y = 0;
};
Vec2 operator+(Vec2 a, Vec2 b) {
  return {a.x + b.x, a.y + b.y};
}
Vec2 operator-(Vec2 a, Vec2 b) {
  return {a.x - b.x, a.y - b.y};
}
Vec2 operator*(double s, Vec2 a) {
  return {s * a.x, s * a.y};
}

// x' = a x + c y + e, y' = b x + d y + f (SVG's matrix(a b c d e f)).
struct Affine {
  double a = 1, b = 0, c = 0, d = 1, e = 0, f = 0;
  Vec2 operator()(Vec2 p) const { return {a * p.x + c * p.y + e, b * p.x + d * p.y + f}; }
  Affine operator*(const Affine& o) const {
    return {a * o.a + c * o.b, b * o.a + d * o.b,     a * o.c + c * o.d,
            b * o.c + d * o.d, a * o.e + c * o.f + e, b * o.e + d * o.f + f};
  }
  // Largest stretch of the linear part: bounds how much a local error grows.
  double max_stretch() const {
    const double p = a * a + b * b, q = c * c + d * d, r = a * c + b * d;
    const double m = 0.5 * (p + q), h = std::sqrt(0.25 * (p - q) * (p - q) + r * r);
    return std::sqrt(m + h);
  }
};

struct Attr {
  std::string name, value;
};

struct Element {
  std::string name;
  long line = 0;
  Affine transform;
  bool hidden = false;  // inside <defs>, <clipPath>, ...: not drawn
};

class SvgReader {
 public:
  SvgReader(std::string file, std::string text, double tol)
      : file_(std::move(file)), text_(std::move(text)), tol_(tol) {}

  std::vector<Eigen::MatrixXd> run() {
    std::vector<Element> stack;
    bool saw_svg = false;
    size_t p = 0;
    while (true) {
      p = text_.find('<', p);
      if (p == std::string::npos) break;
      const long line = line_at(p);
      if (starts(p, "<!--")) {
        p = skip_past(p, "-->", "comment");
      } else if (starts(p, "<![CDATA[")) {
        p = skip_past(p, "]]>", "CDATA section");
      } else if (starts(p, "<?")) {
        p = skip_past(p, "?>", "processing instruction");
      } else if (starts(p, "<!")) {
        p = skip_doctype(p);
      } else if (starts(p, "</")) {
        size_t q = p + 2;
        const std::string name = read_name(q);
        skip_space(q);
        if (name.empty() || q >= text_.size() || text_[q] != '>')
          fail(line, "malformed closing tag");
        if (stack.empty()) fail(line, "closing tag </" + name + "> without an open element");
        if (stack.back().name != name)
          fail(line, "closing tag </" + name + "> does not match <" + stack.back().name +
                         "> opened on line " + std::to_string(stack.back().line));
        stack.pop_back();
        p = q + 1;
      } else {
        size_t q = p + 1;
        Element el;
        el.name = read_name(q);
        el.line = line;
        if (el.name.empty()) fail(line, "malformed tag");
        std::vector<Attr> attrs;
        bool self_closing = false;
        while (true) {
          skip_space(q);
          if (q >= text_.size()) fail(line, "tag <" + el.name + "> is never finished");
          if (text_[q] == '>') {
            ++q;
            break;
          }
          if (text_[q] == '/' && q + 1 < text_.size() && text_[q + 1] == '>') {
            self_closing = true;
            q += 2;
            break;
          }
          Attr at;
          at.name = read_name(q);
          if (at.name.empty()) fail(line_at(q), "malformed attribute in <" + el.name + ">");
          skip_space(q);
          if (q >= text_.size() || text_[q] != '=')
            fail(line_at(q), "attribute '" + at.name + "' has no value");
          ++q;
          skip_space(q);
          if (q >= text_.size() || (text_[q] != '"' && text_[q] != '\''))
            fail(line_at(q), "attribute '" + at.name + "' value is not quoted");
          const char quote = text_[q];
          const size_t end = text_.find(quote, q + 1);
          if (end == std::string::npos)
            fail(line_at(q), "attribute '" + at.name + "' value is never closed");
          at.value = text_.substr(q + 1, end - q - 1);
          q = end + 1;
          attrs.push_back(std::move(at));
        }
        p = q;
        if (el.name == "svg") saw_svg = true;
        const Element* parent = stack.empty() ? nullptr : &stack.back();
        el.hidden = (parent && parent->hidden) || is_hidden_container(el.name);
        el.transform = parent ? parent->transform : Affine{};
        if (const std::string* t = find(attrs, "transform"))
          el.transform = el.transform * parse_transform(*t, line);
        if (!el.hidden) emit_shape(el, attrs);
        if (!self_closing) stack.push_back(std::move(el));
      }
    }
    if (!stack.empty())
      fail(stack.back().line, "element <" + stack.back().name + "> is never closed");
    if (!saw_svg) fail(0, "no <svg> element: not an SVG file");
    if (loops_.empty())
      fail(0, "no shape (path, polygon, polyline, rect, circle, ellipse) with area");
    return std::move(loops_);
  }

 private:
  [[noreturn]] void fail(long line, const std::string& why) const {
    throw ParseError(file_, line, why);
  }
  long line_at(size_t pos) {
    // Lines are counted incrementally: positions only move forward.
    for (; counted_ < pos && counted_ < text_.size(); ++counted_)
      if (text_[counted_] == '\n') ++line_;
    return line_;
  }
  bool starts(size_t p, std::string_view s) const { return text_.compare(p, s.size(), s) == 0; }
  size_t skip_past(size_t p, std::string_view end, const char* what) {
    const size_t q = text_.find(end, p);
    if (q == std::string::npos) fail(line_at(p), std::string(what) + " is never closed");
    return q + end.size();
  }
  size_t skip_doctype(size_t p) {
    int depth = 0;
    for (size_t q = p + 2; q < text_.size(); ++q) {
      if (text_[q] == '[') ++depth;
      if (text_[q] == ']') --depth;
      if (text_[q] == '>' && depth <= 0) return q + 1;
    }
    fail(line_at(p), "declaration <! is never closed");
  }
  static bool name_char(char ch) {
    return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == ':' || ch == '-' ||
           ch == '.';
  }
  std::string read_name(size_t& q) const {
    const size_t s = q;
    while (q < text_.size() && name_char(text_[q])) ++q;
    return text_.substr(s, q - s);
  }
  void skip_space(size_t& q) const {
    while (q < text_.size() && std::isspace(static_cast<unsigned char>(text_[q]))) ++q;
  }
  static bool is_hidden_container(const std::string& n) {
    static const char* kHidden[] = {"defs",   "clipPath", "mask",           "pattern",
                                    "symbol", "marker",   "linearGradient", "radialGradient",
                                    "filter", "style",    "script",         "metadata"};
    for (const char* h : kHidden)
      if (n == h) return true;
    return false;
  }
  static const std::string* find(const std::vector<Attr>& attrs, const char* name) {
    for (const auto& a : attrs)
      if (a.name == name) return &a.value;
    return nullptr;
  }

  // Numbers in path data, points lists and transforms: separated by spaces and/or one
  // comma, or by nothing when the next starts with a sign or a second '.'.
  static void skip_sep(const char*& s, const char* e) {
    while (s < e && (std::isspace(static_cast<unsigned char>(*s)) || *s == ',')) ++s;
  }
  static bool number_start(char ch) {
    return (ch >= '0' && ch <= '9') || ch == '-' || ch == '+' || ch == '.';
  }
  static bool read_number(const char*& s, const char* e, double& v) {
    skip_sep(s, e);
    if (s >= e || !number_start(*s)) return false;
    // Copy the lexeme so strtod never reads past e, and never accepts inf/nan/hex.
    const char* q = s;
    if (*q == '+' || *q == '-') ++q;
    bool digits = false;
    while (q < e && std::isdigit(static_cast<unsigned char>(*q))) ++q, digits = true;
    if (q < e && *q == '.') {
      ++q;
      while (q < e && std::isdigit(static_cast<unsigned char>(*q))) ++q, digits = true;
    }
    if (!digits) return false;
    if (q < e && (*q == 'e' || *q == 'E')) {
      const char* r = q + 1;
      if (r < e && (*r == '+' || *r == '-')) ++r;
      if (r < e && std::isdigit(static_cast<unsigned char>(*r))) {
        while (r < e && std::isdigit(static_cast<unsigned char>(*r))) ++r;
        q = r;
      }
    }
    const std::string lex(s, q);
    v = std::strtod(lex.c_str(), nullptr);
    if (!std::isfinite(v)) return false;
    s = q;
    return true;
  }

  // A length attribute in user units ("12", "12px"); other units are refused.
  double length(const std::vector<Attr>& attrs, const char* name, double def, long line) const {
    const std::string* v = find(attrs, name);
    if (!v) return def;
    const char* s = v->data();
    const char* e = s + v->size();
    double x = 0;
    if (!read_number(s, e, x)) fail(line, std::string("attribute '") + name + "' is not a number");
    std::string unit(s, e);
    unit.erase(std::remove_if(unit.begin(), unit.end(),
                              [](char ch) { return std::isspace(static_cast<unsigned char>(ch)); }),
               unit.end());
    if (!unit.empty() && unit != "px")
      fail(line, std::string("attribute '") + name + "' has unit '" + unit +
                     "': give lengths in user units");
    return x;
  }

  Affine parse_transform(const std::string& t, long line) const {
    Affine m;
    const char* s = t.data();
    const char* e = s + t.size();
    while (true) {
      skip_sep(s, e);
      if (s >= e) break;
      const char* n0 = s;
      while (s < e && std::isalpha(static_cast<unsigned char>(*s))) ++s;
      const std::string name(n0, s);
      while (s < e && std::isspace(static_cast<unsigned char>(*s))) ++s;
      if (name.empty() || s >= e || *s != '(') fail(line, "malformed transform '" + t + "'");
      ++s;
      std::vector<double> a;
      double v;
      while (read_number(s, e, v)) a.push_back(v);
      skip_sep(s, e);
      if (s >= e || *s != ')') fail(line, "malformed transform '" + t + "'");
      ++s;
      const size_t k = a.size();
      Affine o;
      auto bad = [&] {
        fail(line, "transform " + name + " with " + std::to_string(k) + " numbers");
      };
      if (name == "matrix") {
        if (k != 6) bad();
        o = {a[0], a[1], a[2], a[3], a[4], a[5]};
      } else if (name == "translate") {
        if (k < 1 || k > 2) bad();
        o.e = a[0];
        o.f = k > 1 ? a[1] : 0.0;
      } else if (name == "scale") {
        if (k < 1 || k > 2) bad();
        o.a = a[0];
        o.d = k > 1 ? a[1] : a[0];
      } else if (name == "rotate") {
        if (k != 1 && k != 3) bad();
        const double r = a[0] * kPi / 180.0, cs = std::cos(r), sn = std::sin(r);
        o = {cs, sn, -sn, cs, 0, 0};
        if (k == 3) o = Affine{1, 0, 0, 1, a[1], a[2]} * o * Affine{1, 0, 0, 1, -a[1], -a[2]};
      } else if (name == "skewX") {
        if (k != 1) bad();
        o.c = std::tan(a[0] * kPi / 180.0);
      } else if (name == "skewY") {
        if (k != 1) bad();
        o.b = std::tan(a[0] * kPi / 180.0);
      } else {
        fail(line, "unknown transform '" + name + "'");
      }
      m = m * o;
    }
    return m;
  }

  // --- output: loops in document coordinates -------------------------------------------
  void flush(std::vector<Vec2>& pts) {
    std::vector<Vec2> q;
    for (const Vec2& p : pts)
      if (q.empty() || p.x != q.back().x || p.y != q.back().y) q.push_back(p);
    while (q.size() > 1 && q.front().x == q.back().x && q.front().y == q.back().y) q.pop_back();
    pts.clear();
    if (q.size() < 3) return;
    double area = 0;
    for (size_t i = 0; i < q.size(); ++i) {
      const Vec2 a = q[i], b = q[(i + 1) % q.size()];
      area += a.x * b.y - a.y * b.x;
    }
    if (area == 0.0) return;  // collinear: encloses nothing
    Eigen::MatrixXd L(static_cast<Eigen::Index>(q.size()), 2);
    for (size_t i = 0; i < q.size(); ++i) L(i, 0) = q[i].x, L(i, 1) = q[i].y;
    loops_.push_back(std::move(L));
  }

  // Cubic Bezier in document space: subdivide until both inner control points lie within
  // tol of the chord (the curve is in their convex hull, so it is within tol too).
  // Every flattened point is counted against one budget for the document, so a curve with
  // huge coordinates (2^24 points per cubic at the tolerance) is an error, not minutes.
  void spend(size_t n) {
    if (n > points_left_)
      fail(element_line_,
           "curves need more than " + std::to_string(kMaxPoints) +
               " points at the flattening tolerance (coordinates far larger than the "
               "drawing?)");
    points_left_ -= n;
  }

  void cubic(std::vector<Vec2>& out, Vec2 p0, Vec2 p1, Vec2 p2, Vec2 p3, int depth) {
    if (depth >= 24 || std::max(detail::segment_distance(p1, p0, p3),
                                detail::segment_distance(p2, p0, p3)) <= tol_) {
      spend(1);
      out.push_back(p3);
      return;
    }
    const Vec2 a = 0.5 * (p0 + p1), b = 0.5 * (p1 + p2), c = 0.5 * (p2 + p3);
    const Vec2 d = 0.5 * (a + b), f = 0.5 * (b + c), m = 0.5 * (d + f);
    cubic(out, p0, a, d, m, depth + 1);
    cubic(out, m, f, c, p3, depth + 1);
  }

  // Elliptical arc: centre (cx, cy), radii, x-axis rotation phi, from angle t0 by dt, in
  // local coordinates, mapped by m. Chord count from the sagitta of the largest radius.
  void arc(std::vector<Vec2>& out, const Affine& m, double cx, double cy, double rx, double ry,
           double phi, double t0, double dt, bool include_start) {
    const double r = std::max(rx, ry) * m.max_stretch();
    double step = kPi / 2;
    if (r > tol_) step = std::min(step, 2.0 * std::acos(1.0 - tol_ / r));
    // In double first: a huge radius makes the chord step 0 and the count infinite.
    const double want = std::ceil(std::abs(dt) / step);
    const int n = want >= 1.0 && want < 100000.0 ? static_cast<int>(want)
                  : want >= 1.0                  ? 100000
                                                 : 1;
    const double cp = std::cos(phi), sp = std::sin(phi);
    spend(static_cast<size_t>(n) + 1);
    for (int i = include_start ? 0 : 1; i <= n; ++i) {
      const double t = t0 + dt * i / n;
      const double x = rx * std::cos(t), y = ry * std::sin(t);
      out.push_back(m({cx + cp * x - sp * y, cy + sp * x + cp * y}));
    }
  }

  void emit_shape(const Element& el, const std::vector<Attr>& attrs) {
    const Affine& m = el.transform;
    const long line = el.line;
    element_line_ = line;
    std::vector<Vec2> pts;
    if (el.name == "path") {
      if (const std::string* d = find(attrs, "d")) path(*d, m, line);
    } else if (el.name == "polygon" || el.name == "polyline") {
      const std::string* s = find(attrs, "points");
      if (!s) return;
      const char* c = s->data();
      const char* e = c + s->size();
      std::vector<double> v;
      double x;
      while (read_number(c, e, x)) v.push_back(x);
      skip_sep(c, e);
      if (c != e) fail(line, "<" + el.name + "> points: not a number list");
      if (v.size() % 2) fail(line, "<" + el.name + "> points: odd number of coordinates");
      for (size_t i = 0; i + 1 < v.size(); i += 2) pts.push_back(m({v[i], v[i + 1]}));
      flush(pts);
    } else if (el.name == "rect") {
      const double x = length(attrs, "x", 0, line), y = length(attrs, "y", 0, line);
      const double w = length(attrs, "width", 0, line), h = length(attrs, "height", 0, line);
      if (!(w > 0 && h > 0)) return;  // SVG: not rendered
      double rx = length(attrs, "rx", -1, line), ry = length(attrs, "ry", -1, line);
      if (rx < 0) rx = ry;
      if (ry < 0) ry = rx;
      rx = std::clamp(rx, 0.0, w / 2);
      ry = std::clamp(ry, 0.0, h / 2);
      if (rx > 0 && ry > 0) {
        arc(pts, m, x + w - rx, y + ry, rx, ry, 0, -kPi / 2, kPi / 2, true);
        arc(pts, m, x + w - rx, y + h - ry, rx, ry, 0, 0, kPi / 2, true);
        arc(pts, m, x + rx, y + h - ry, rx, ry, 0, kPi / 2, kPi / 2, true);
        arc(pts, m, x + rx, y + ry, rx, ry, 0, kPi, kPi / 2, true);
      } else {
        pts = {m({x, y}), m({x + w, y}), m({x + w, y + h}), m({x, y + h})};
      }
      flush(pts);
    } else if (el.name == "circle" || el.name == "ellipse") {
      const double cx = length(attrs, "cx", 0, line), cy = length(attrs, "cy", 0, line);
      double rx, ry;
      if (el.name == "circle") {
        rx = ry = length(attrs, "r", 0, line);
      } else {
        rx = length(attrs, "rx", 0, line);
        ry = length(attrs, "ry", 0, line);
      }
      if (!(rx > 0 && ry > 0)) return;
      arc(pts, m, cx, cy, rx, ry, 0, 0, 2 * kPi, false);
      flush(pts);
    }
  }

  void path(const std::string& d, const Affine& m, long line) {
    const char* s = d.data();
    const char* e = s + d.size();
    std::vector<Vec2> pts;  // current subpath, document coordinates
    Vec2 cur, start, ctrl;  // local coordinates
    char prev = 0;          // previous command (for S/T reflection)
    char cmd = 0;
    auto need = [&](double& v) {
      if (!read_number(s, e, v))
        fail(line, std::string("path data: expected a number for '") + cmd + "' at offset " +
                       std::to_string(s - d.data()));
    };
    auto flag = [&](bool& f) {
      skip_sep(s, e);
      if (s >= e || (*s != '0' && *s != '1'))
        fail(line, std::string("path data: expected an arc flag (0 or 1) at offset ") +
                       std::to_string(s - d.data()));
      f = *s++ == '1';
    };
    auto begin_if_empty = [&] {
      if (pts.empty()) pts.push_back(m(cur));
    };
    while (true) {
      skip_sep(s, e);
      if (s >= e) break;
      if (std::isalpha(static_cast<unsigned char>(*s))) {
        cmd = *s++;
        if (!std::strchr("MmLlHhVvCcSsQqTtAaZz", cmd))
          fail(line, std::string("path data: unknown command '") + cmd + "'");
      } else if (cmd == 0) {
        fail(line, "path data must start with a moveto (M or m)");
      } else if (cmd == 'Z' || cmd == 'z') {
        fail(line, "path data: number after closepath at offset " + std::to_string(s - d.data()));
      }
      // (after a moveto, further pairs are implicit linetos)
      const bool rel = std::islower(static_cast<unsigned char>(cmd));
      const Vec2 o = rel ? cur : Vec2{0, 0};
      const char up = static_cast<char>(std::toupper(static_cast<unsigned char>(cmd)));
      switch (up) {
        case 'M': {
          double x, y;
          need(x), need(y);
          flush(pts);
          cur = start = o + Vec2{x, y};
          pts.push_back(m(cur));
          cmd = rel ? 'l' : 'L';
          break;
        }
        case 'Z':
          flush(pts);
          cur = start;
          break;
        case 'L': {
          double x, y;
          need(x), need(y);
          begin_if_empty();
          cur = o + Vec2{x, y};
          pts.push_back(m(cur));
          break;
        }
        case 'H': {
          double x;
          need(x);
          begin_if_empty();
          cur = Vec2{rel ? cur.x + x : x, cur.y};
          pts.push_back(m(cur));
          break;
        }
        case 'V': {
          double y;
          need(y);
          begin_if_empty();
          cur = Vec2{cur.x, rel ? cur.y + y : y};
          pts.push_back(m(cur));
          break;
        }
        case 'C':
        case 'S': {
          double x1 = 0, y1 = 0, x2, y2, x, y;
          Vec2 c1;
          if (up == 'C') {
            need(x1), need(y1);
            c1 = o + Vec2{x1, y1};
          } else {
            c1 = (prev == 'C' || prev == 'S') ? cur + (cur - ctrl) : cur;
          }
          need(x2), need(y2), need(x), need(y);
          const Vec2 c2 = o + Vec2{x2, y2}, p = o + Vec2{x, y};
          begin_if_empty();
          cubic(pts, m(cur), m(c1), m(c2), m(p), 0);
          ctrl = c2;
          cur = p;
          break;
        }
        case 'Q':
        case 'T': {
          double x1, y1, x, y;
          Vec2 q;
          if (up == 'Q') {
            need(x1), need(y1);
            q = o + Vec2{x1, y1};
          } else {
            q = (prev == 'Q' || prev == 'T') ? cur + (cur - ctrl) : cur;
          }
          need(x), need(y);
          const Vec2 p = o + Vec2{x, y};
          begin_if_empty();
          cubic(pts, m(cur), m(cur + (2.0 / 3.0) * (q - cur)), m(p + (2.0 / 3.0) * (q - p)), m(p),
                0);
          ctrl = q;
          cur = p;
          break;
        }
        case 'A': {
          double rx, ry, rot, x, y;
          bool large, sweep;
          need(rx), need(ry), need(rot);
          flag(large), flag(sweep);
          need(x), need(y);
          const Vec2 p = o + Vec2{x, y};
          begin_if_empty();
          arc_to(pts, m, cur, p, std::abs(rx), std::abs(ry), rot * kPi / 180.0, large, sweep);
          cur = p;
          break;
        }
        default:
          break;
      }
      prev = up;
    }
    flush(pts);
  }

  // SVG's endpoint parameterisation to centre parameterisation (SVG 1.1, F.6.5-F.6.6).
  void arc_to(std::vector<Vec2>& pts, const Affine& m, Vec2 p0, Vec2 p1, double rx, double ry,
              double phi, bool large, bool sweep) {
    if (p0.x == p1.x && p0.y == p1.y) return;
    if (rx == 0 || ry == 0) {
      pts.push_back(m(p1));
      return;
    }
    const double cp = std::cos(phi), sp = std::sin(phi);
    const double dx = 0.5 * (p0.x - p1.x), dy = 0.5 * (p0.y - p1.y);
    const double x1 = cp * dx + sp * dy, y1 = -sp * dx + cp * dy;
    const double lambda = x1 * x1 / (rx * rx) + y1 * y1 / (ry * ry);
    if (lambda > 1) rx *= std::sqrt(lambda), ry *= std::sqrt(lambda);
    const double num = rx * rx * ry * ry - rx * rx * y1 * y1 - ry * ry * x1 * x1;
    const double den = rx * rx * y1 * y1 + ry * ry * x1 * x1;
    double k = den > 0 ? std::sqrt(std::max(0.0, num / den)) : 0.0;
    if (large == sweep) k = -k;
    const double cx1 = k * rx * y1 / ry, cy1 = -k * ry * x1 / rx;
    const double cx = cp * cx1 - sp * cy1 + 0.5 * (p0.x + p1.x);
    const double cy = sp * cx1 + cp * cy1 + 0.5 * (p0.y + p1.y);
    const double t0 = std::atan2((y1 - cy1) / ry, (x1 - cx1) / rx);
    const double t1 = std::atan2((-y1 - cy1) / ry, (-x1 - cx1) / rx);
    double dt = t1 - t0;
    if (sweep && dt < 0) dt += 2 * kPi;
    if (!sweep && dt > 0) dt -= 2 * kPi;
    arc(pts, m, cx, cy, rx, ry, phi, t0, dt, false);
    pts.back() = m(p1);  // land exactly on the endpoint
  }

  std::string file_, text_;
  double tol_;
  static constexpr size_t kMaxPoints = 2000000;
  size_t points_left_ = kMaxPoints;
  long element_line_ = 0;  // of the element being flattened, for errors
  size_t counted_ = 0;
  long line_ = 1;
  std::vector<Eigen::MatrixXd> loops_;
};

}  // namespace

Shape2D read_svg_shape(const std::string& path, double flatten_tol) {
  if (!(flatten_tol > 0)) throw InvalidInput("read_svg_shape: flatten_tol must be > 0");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ParseError(path, 0, "cannot open file");
  std::stringstream ss;
  ss << in.rdbuf();
  SvgReader r(path, ss.str(), flatten_tol);
  Shape2D s;
  s.loops = r.run();
  s.source = path;
  return s;
}

}  // namespace bbw
