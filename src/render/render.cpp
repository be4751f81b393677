// Software rasteriser for pictures of weights: supersampled colour maps with isolines,
// contact sheets with captions and a colour bar. Plain CPU code, no GPU.
#include "bbw/render.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>

#include "bbw/error.hpp"
#include "render/font.hpp"

namespace bbw {
namespace {

using Rgb = std::array<float, 3>;  // 0..255

constexpr double kLevelStep = 0.1;        // isoline spacing in value
constexpr double kLineHalfWidth = 0.6;    // isoline half width in output pixels
constexpr float kLineDarken = 0.45f;      // isoline pixels keep this fraction of colour
constexpr double kAmbient = 0.3;          // shading floor, so faces turned away stay readable
constexpr double kCreaseCos = 0.766;      // cos 40 degrees: sharper creases shade flat
constexpr double kMarginFraction = 0.06;  // of the tile size, on every side
constexpr int kMaxSize = 4096;            // sample buffers take about 20 bytes per sample

// Samples per output pixel along each axis. Supersampling antialiases edges and isolines;
// big images use fewer so the buffers stay bounded (about 85 MB up to size 1024).
int supersampling(int size) {
  return size <= 512 ? 3 : size <= 1024 ? 2 : 1;
}

// Viridis (matplotlib), sampled at t = 0, 1/8, ..., 1; linear in between.
constexpr float kViridis[9][3] = {
    {68, 1, 84},    {72, 36, 117}, {59, 82, 139},  {44, 114, 142}, {33, 145, 140},
    {39, 173, 129}, {94, 201, 98}, {170, 220, 50}, {253, 231, 37},
};

Rgb colormap_float(double t) {
  if (!std::isfinite(t)) return {128, 128, 128};  // grey marks undefined values
  t = std::clamp(t, 0.0, 1.0) * 8.0;
  const int i = std::min(static_cast<int>(t), 7);
  const float f = static_cast<float>(t - i);
  Rgb c;
  for (int k = 0; k < 3; ++k) c[k] = kViridis[i][k] + f * (kViridis[i + 1][k] - kViridis[i][k]);
  return c;
}

std::uint8_t to_byte(float v) {
  return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0f, 255.0f)));
}

// Fixed view for 3D: turn 30 degrees about the vertical (y) axis, then tilt 20 degrees so
// the shape is seen a little from above. The camera looks along -z: larger z is nearer.
Eigen::Matrix3d view_rotation() {
  const double yaw = 30.0 * std::numbers::pi / 180.0;
  const double pitch = 20.0 * std::numbers::pi / 180.0;
  return (Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitY()))
      .toRotationMatrix();
}

// Smooth shading normals per face corner of triangles F on view-space positions P (#V by
// 3): the area-weighted normals of the faces around the corner's vertex that meet this
// face at less than the crease angle, so curved surfaces shade smoothly and sharp edges (a
// box's) stay crisp. #F by 9 (three corners' x y z). O(sum of degree^2).
Eigen::MatrixXd smooth_corner_normals(const Eigen::MatrixXd& P, const Eigen::MatrixXi& F) {
  Eigen::MatrixXd face_normals(F.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = P.row(F(f, 0)), b = P.row(F(f, 1)), c = P.row(F(f, 2));
    face_normals.row(f) = (b - a).cross(c - a).transpose();
  }
  std::vector<std::vector<Eigen::Index>> faces_at(P.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) faces_at[F(f, k)].push_back(f);
  Eigen::MatrixXd corner_normals = Eigen::MatrixXd::Zero(F.rows(), 9);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d nf = face_normals.row(f).normalized();
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (Eigen::Index g : faces_at[F(f, k)]) {
        const Eigen::Vector3d ng = face_normals.row(g);
        if (ng.dot(nf) > kCreaseCos * ng.norm()) sum += ng;
      }
      corner_normals.block<1, 3>(f, 3 * k) = sum.transpose();
    }
  }
  return corner_normals;
}

Eigen::Vector3d light_direction() {
  return Eigen::Vector3d(-0.3, 0.5, 1.0).normalized();
}

// View-space positions (#V by 3): 2D as is (z = 0), 3D turned into the fixed view.
Eigen::MatrixXd to_view_space(const Eigen::MatrixXd& V) {
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(V.rows(), 3);
  if (V.cols() == 3)
    P = V * view_rotation().transpose();
  else
    P.leftCols(2) = V;
  return P;
}

void check_inputs(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::VectorXd& s,
                  int size, const std::string& who = "render_scalar") {
  if (V.cols() != 2 && V.cols() != 3)
    throw InvalidInput(who + ": V must have 2 or 3 columns, got " + std::to_string(V.cols()));
  if (F.cols() != 3 && F.rows() > 0)
    throw InvalidInput(who + ": F must have 3 columns, got " + std::to_string(F.cols()));
  if (s.size() != V.rows())
    throw InvalidInput(who + ": " + std::to_string(s.size()) + " values for " +
                       std::to_string(V.rows()) + " vertices");
  if (size < 1 || size > kMaxSize)
    throw InvalidInput(who + ": size must be in [1, " + std::to_string(kMaxSize) + "], got " +
                       std::to_string(size));
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (F(f, k) < 0 || F(f, k) >= V.rows())
        throw InvalidInput(who + ": triangle " + std::to_string(f) + " has vertex index " +
                           std::to_string(F(f, k)) + " out of range");
  if (!V.allFinite()) throw InvalidInput(who + ": V has non-finite coordinates");
}

// Where a mesh lands in a square tile of size pixels, ss samples per pixel along each
// axis: view-space positions and the map fitting the referenced vertices' bounding box
// into the tile, keeping the aspect ratio, with a margin on every side.
struct Framing {
  Eigen::MatrixXd P;  // view space, #V by 3: 2D as is (z = 0), 3D turned into the fixed view
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double half = 0.0;   // half the samples per side
  double scale = 1.0;  // samples per view-space unit

  // Sample space: x right, y down, one unit per sample; z is view-space depth.
  Eigen::Vector3d to_sample(Eigen::Index v) const {
    return Eigen::Vector3d(half + (P(v, 0) - centre.x()) * scale,
                           half - (P(v, 1) - centre.y()) * scale, P(v, 2));
  }
};

Framing frame_mesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, int size, int ss) {
  Framing frame;
  frame.P = to_view_space(V);
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      lo = lo.cwiseMin(frame.P.row(F(f, k)).head<2>().transpose());
      hi = hi.cwiseMax(frame.P.row(F(f, k)).head<2>().transpose());
    }
  if (F.rows() == 0) return frame;  // nothing to fit
  const int n = size * ss;
  const double margin = std::max(1.0, kMarginFraction * size) * ss;
  const double extent = (hi - lo).maxCoeff();
  frame.scale = extent > 0 ? std::max(1.0, n - 2.0 * margin) / extent : 1.0;
  frame.centre = 0.5 * (lo + hi);
  frame.half = 0.5 * n;
  return frame;
}

Image blank_image(int width, int height) {
  Image image;
  image.width = width;
  image.height = height;
  image.rgb.assign(static_cast<std::size_t>(width) * height * 3, 255);
  return image;
}

void put_pixel(Image& image, int x, int y, const std::uint8_t rgb[3]) {
  if (x < 0 || y < 0 || x >= image.width || y >= image.height) return;
  std::uint8_t* p = &image.rgb[(static_cast<std::size_t>(y) * image.width + x) * 3];
  p[0] = rgb[0];
  p[1] = rgb[1];
  p[2] = rgb[2];
}

void fill_rect(Image& image, int x0, int y0, int w, int h, const std::uint8_t rgb[3]) {
  for (int y = y0; y < y0 + h; ++y)
    for (int x = x0; x < x0 + w; ++x) put_pixel(image, x, y, rgb);
}

// One-pixel outline just outside the rectangle (x0, y0, w, h).
void frame_rect(Image& image, int x0, int y0, int w, int h, const std::uint8_t rgb[3]) {
  fill_rect(image, x0 - 1, y0 - 1, w + 2, 1, rgb);
  fill_rect(image, x0 - 1, y0 + h, w + 2, 1, rgb);
  fill_rect(image, x0 - 1, y0, 1, h, rgb);
  fill_rect(image, x0 + w, y0, 1, h, rgb);
}

constexpr int kGlyphAdvance = detail::kGlyphWidth + 1;  // one column of spacing

int text_width(const std::string& text, int scale) {
  return text.empty() ? 0 : (static_cast<int>(text.size()) * kGlyphAdvance - 1) * scale;
}

// Draws text with its line's top-left corner at (x, y), each font pixel a scale x scale
// block; the line is kLineHeight * scale tall.
void draw_text(Image& image, int x, int y, const std::string& text, int scale,
               const std::uint8_t rgb[3]) {
  for (char c : text) {
    const std::uint8_t* rows = detail::glyph(c);
    const int top = y + detail::glyph_offset(c) * scale;
    for (int r = 0; r < detail::kGlyphHeight; ++r)
      for (int col = 0; col < detail::kGlyphWidth; ++col)
        if (rows[r] & (0x10 >> col))
          fill_rect(image, x + col * scale, top + r * scale, scale, scale, rgb);
    x += kGlyphAdvance * scale;
  }
}

// Shortens text to at most max_chars characters, marking the cut with "..".
std::string fit_text(const std::string& text, int max_chars) {
  if (static_cast<int>(text.size()) <= max_chars) return text;
  if (max_chars <= 2) return text.substr(0, std::max(0, max_chars));
  return text.substr(0, max_chars - 2) + "..";
}

void blit(Image& dst, const Image& src, int x0, int y0) {
  for (int y = 0; y < src.height; ++y)
    for (int x = 0; x < src.width; ++x)
      put_pixel(dst, x0 + x, y0 + y, &src.rgb[(static_cast<std::size_t>(y) * src.width + x) * 3]);
}

void check_image(const Image& image, const char* what, std::size_t index) {
  if (image.width < 0 || image.height < 0 ||
      image.rgb.size() != static_cast<std::size_t>(image.width) * image.height * 3)
    throw InvalidInput(std::string(what) + " " + std::to_string(index) +
                       ": pixel buffer does not match its size");
}

// Twice the signed area of triangle (a, b, c) in the sample plane.
double signed_area2(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

// Face f of the view-space mesh P lit from both sides: its unit normal turned towards the
// viewer (+z) and the sign that turned it (2D: +z and 1).
struct FacingNormal {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double facing = 1.0;
};
FacingNormal facing_normal(const Eigen::MatrixXd& P, const Eigen::MatrixXi& F, Eigen::Index f,
                           bool is_3d) {
  FacingNormal out;
  if (!is_3d) return out;
  const Eigen::Vector3d pa = P.row(F(f, 0)), pb = P.row(F(f, 1)), pc = P.row(F(f, 2));
  const Eigen::Vector3d n = (pb - pa).cross(pc - pa);
  if (n.z() < 0) out.facing = -1.0;
  out.normal = out.facing * n.normalized();
  return out;
}

// The Lambert gain at barycentric (wa, wb, wc) of face f: its corner normals interpolated
// (turned as the face is; the face normal where they cancel).
double lambert_gain(const Eigen::MatrixXd& corner_normals, Eigen::Index f, const FacingNormal& fn,
                    const Eigen::Vector3d& light, double wa, double wb, double wc) {
  Eigen::Vector3d normal =
      fn.facing * (wa * corner_normals.block<1, 3>(f, 0) + wb * corner_normals.block<1, 3>(f, 3) +
                   wc * corner_normals.block<1, 3>(f, 6))
                      .transpose();
  const double norm = normal.norm();
  normal = norm > 0 ? Eigen::Vector3d(normal / norm) : fn.normal;
  return kAmbient + (1.0 - kAmbient) * std::max(0.0, normal.dot(light));
}

// Calls shade(k, wa, wb, wc) for every sample (index k = y nx + x of an nx by ny grid, at
// sample centres) that triangle (a, b, c) covers, with its barycentric coordinates; edges
// are inclusive (no cracks between neighbours), either winding. With a depth buffer (3D)
// only samples nearer (larger z) than what is there pass, and their depth is kept.
template <class Shade>
void rasterise(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c, int nx,
               int ny, std::vector<double>* depth, Shade&& shade) {
  const double area2 = signed_area2(a, b, c);
  if (!(std::abs(area2) > 1e-12)) return;  // edge-on or degenerate: covers no samples
  const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
  const int x1 = std::min(nx - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
  const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
  const int y1 = std::min(ny - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
  for (int y = y0; y <= y1; ++y) {
    const double py = y + 0.5;
    for (int x = x0; x <= x1; ++x) {
      const double px = x + 0.5;
      // Barycentric coordinates from edge functions.
      const double wa = ((c.x() - b.x()) * (py - b.y()) - (c.y() - b.y()) * (px - b.x())) / area2;
      const double wb = ((a.x() - c.x()) * (py - c.y()) - (a.y() - c.y()) * (px - c.x())) / area2;
      const double wc = 1.0 - wa - wb;
      constexpr double eps = -1e-9;
      if (wa < eps || wb < eps || wc < eps) continue;
      const std::size_t k = static_cast<std::size_t>(y) * nx + x;
      if (depth) {
        const double z = wa * a.z() + wb * b.z() + wc * c.z();
        if (z <= (*depth)[k]) continue;
        (*depth)[k] = z;
      }
      shade(k, wa, wb, wc);
    }
  }
}

}  // namespace

void colormap(double t, std::uint8_t rgb[3]) {
  const Rgb c = colormap_float(t);
  for (int k = 0; k < 3; ++k) rgb[k] = to_byte(c[k]);
}

Image render_scalar(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::VectorXd& s,
                    int size) {
  check_inputs(V, F, s, size);
  const bool is_3d = V.cols() == 3;
  const int ss = supersampling(size);
  const int n = size * ss;  // samples per side
  const Framing frame = frame_mesh(V, F, size, ss);
  const Eigen::MatrixXd& P = frame.P;
  Image image = blank_image(size, size);
  if (F.rows() == 0) return image;

  // Smooth shading normals per face corner (view space).
  const Eigen::MatrixXd corner_normals = is_3d ? smooth_corner_normals(P, F) : Eigen::MatrixXd();
  const Eigen::Vector3d light = light_direction();

  std::vector<float> samples(static_cast<std::size_t>(n) * n * 3, 255.0f);
  std::vector<double> depth(is_3d ? static_cast<std::size_t>(n) * n : 0,
                            -std::numeric_limits<double>::infinity());
  const double line_half_width = kLineHalfWidth * ss;

  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int ia = F(f, 0), ib = F(f, 1), ic = F(f, 2);
    const Eigen::Vector3d a = frame.to_sample(ia), b = frame.to_sample(ib), c = frame.to_sample(ic);
    const double area2 = signed_area2(a, b, c);
    if (!(std::abs(area2) > 1e-12)) continue;  // edge-on or degenerate: covers no samples

    // s is linear on the triangle, so its screen-space gradient is constant: the distance
    // in samples to the nearest level set is |s - level| / |grad s|.
    const double dsb = s(ib) - s(ia), dsc = s(ic) - s(ia);
    const double gx = (dsb * (c.y() - a.y()) - dsc * (b.y() - a.y())) / area2;
    const double gy = (dsc * (b.x() - a.x()) - dsb * (c.x() - a.x())) / area2;
    const double grad = std::hypot(gx, gy);
    const FacingNormal fn = facing_normal(P, F, f, is_3d);
    rasterise(a, b, c, n, n, is_3d ? &depth : nullptr,
              [&](std::size_t k, double wa, double wb, double wc) {
                const double value = wa * s(ia) + wb * s(ib) + wc * s(ic);
                Rgb colour = colormap_float(value);
                float gain = 1.0f;
                if (is_3d)
                  gain = static_cast<float>(lambert_gain(corner_normals, f, fn, light, wa, wb, wc));
                if (std::isfinite(value) && grad > 0) {
                  const double level = std::round(value / kLevelStep);
                  // Interior levels only: 0 and 1 fill whole regions of typical weights.
                  if (level >= 1 && level <= std::round(1.0 / kLevelStep) - 1 &&
                      std::abs(value - level * kLevelStep) / grad < line_half_width)
                    gain *= kLineDarken;
                }
                for (int q = 0; q < 3; ++q) samples[k * 3 + q] = gain * colour[q];
              });
  }

  // Box filter the samples down to pixels.
  const float inv = 1.0f / static_cast<float>(ss * ss);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      float sum[3] = {0, 0, 0};
      for (int dy = 0; dy < ss; ++dy)
        for (int dx = 0; dx < ss; ++dx) {
          const std::size_t k = (static_cast<std::size_t>(y * ss + dy) * n + (x * ss + dx)) * 3;
          for (int q = 0; q < 3; ++q) sum[q] += samples[k + q];
        }
      std::uint8_t* p = &image.rgb[(static_cast<std::size_t>(y) * size + x) * 3];
      for (int q = 0; q < 3; ++q) p[q] = to_byte(sum[q] * inv);
    }
  return image;
}

Image render_wireframe(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, int size) {
  check_inputs(V, F, Eigen::VectorXd::Zero(V.rows()), size, "render_wireframe");
  // The same framing as render_scalar, at one sample per pixel.
  const Framing frame = frame_mesh(V, F, size, 1);
  Image image = blank_image(size, size);
  if (F.rows() == 0) return image;
  auto to_pixel = [&](Eigen::Index v) -> Eigen::Vector2d { return frame.to_sample(v).head<2>(); };
  const std::uint8_t fill[3] = {225, 225, 225}, ink[3] = {40, 40, 40};
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector2d a = to_pixel(F(f, 0)), b = to_pixel(F(f, 1)), c = to_pixel(F(f, 2));
    const double area2 = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
    if (!(std::abs(area2) > 1e-12)) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
    const int x1 = std::min(size - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
    const int y1 = std::min(size - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        const double wa = ((c.x() - b.x()) * (py - b.y()) - (c.y() - b.y()) * (px - b.x())) / area2;
        const double wb = ((a.x() - c.x()) * (py - c.y()) - (a.y() - c.y()) * (px - c.x())) / area2;
        if (wa >= 0 && wb >= 0 && wa + wb <= 1) put_pixel(image, x, y, fill);
      }
  }
  // Edges: one-pixel lines, sampled every half pixel.
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector2d a = to_pixel(F(f, k)), b = to_pixel(F(f, (k + 1) % 3));
      const int steps = std::max(1, static_cast<int>(std::ceil(2.0 * (b - a).norm())));
      for (int i = 0; i <= steps; ++i) {
        const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(i) / steps);
        put_pixel(image, static_cast<int>(std::floor(p.x())), static_cast<int>(std::floor(p.y())),
                  ink);
      }
    }
  return image;
}

Image contact_sheet(const std::vector<Image>& tiles, const std::vector<std::string>& labels,
                    int columns, bool colour_bar) {
  if (tiles.empty()) throw InvalidInput("contact_sheet: no tiles");
  if (columns < 1)
    throw InvalidInput("contact_sheet: columns must be positive, got " + std::to_string(columns));
  if (!labels.empty() && labels.size() != tiles.size())
    throw InvalidInput("contact_sheet: " + std::to_string(labels.size()) + " labels for " +
                       std::to_string(tiles.size()) + " tiles");
  int cell_w = 1, cell_h = 1;
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    check_image(tiles[i], "contact_sheet: tile", i);
    cell_w = std::max(cell_w, tiles[i].width);
    cell_h = std::max(cell_h, tiles[i].height);
  }
  const int count = static_cast<int>(tiles.size());
  const int cols = std::min(columns, count);
  const int rows = (count + cols - 1) / cols;
  const int font = cell_w >= 200 ? 2 : 1;  // font pixel size
  const int gap = 8;
  const bool any_label =
      std::any_of(labels.begin(), labels.end(), [](const std::string& l) { return !l.empty(); });
  const int label_h = any_label ? detail::kLineHeight * font + 6 : 0;

  const int width = cols * cell_w + (cols + 1) * gap;
  // Legend: a colour bar for values 0..1 with ticks every 0.1 and numbers under it.
  const int bar_w = std::max(1, std::min(width - 2 * gap, 256 * font));
  const int bar_h = 6 * font + 4;
  const int tick_h = 2 * font + 1;
  const int legend_h = colour_bar ? bar_h + tick_h + 2 + detail::kLineHeight * font + gap : 0;
  const int grid_h = rows * (cell_h + label_h) + (rows + 1) * gap;
  Image sheet = blank_image(width, grid_h + legend_h);

  const std::uint8_t frame[3] = {210, 210, 210};
  const std::uint8_t ink[3] = {0, 0, 0};
  for (int i = 0; i < count; ++i) {
    const int cx = gap + (i % cols) * (cell_w + gap);
    const int cy = gap + (i / cols) * (cell_h + label_h + gap);
    const Image& tile = tiles[i];
    const int tx = cx + (cell_w - tile.width) / 2, ty = cy + (cell_h - tile.height) / 2;
    blit(sheet, tile, tx, ty);
    frame_rect(sheet, cx, cy, cell_w, cell_h, frame);
    if (!labels.empty() && !labels[i].empty()) {
      const std::string text = fit_text(labels[i], (cell_w + font) / (kGlyphAdvance * font));
      draw_text(sheet, cx + (cell_w - text_width(text, font)) / 2, cy + cell_h + 4, text, font,
                ink);
    }
  }

  if (!colour_bar) return sheet;
  const int bx = (width - bar_w) / 2, by = grid_h;
  for (int x = 0; x < bar_w; ++x) {
    std::uint8_t c[3];
    colormap(bar_w > 1 ? static_cast<double>(x) / (bar_w - 1) : 0.0, c);
    fill_rect(sheet, bx + x, by, 1, bar_h, c);
  }
  frame_rect(sheet, bx, by, bar_w, bar_h, frame);
  for (int t = 0; t <= 10; ++t) {
    const int x = bx + static_cast<int>(std::lround(t * (bar_w - 1) / 10.0));
    fill_rect(sheet, x, by + bar_h + 1, 1, t % 5 == 0 ? tick_h : tick_h / 2 + 1, ink);
  }
  const int ty = by + bar_h + tick_h + 2;
  const char* numbers[3] = {"0", "0.5", "1"};
  for (int t = 0; t < 3; ++t) {
    const int x = bx + static_cast<int>(std::lround(t * (bar_w - 1) / 2.0));
    const int w = text_width(numbers[t], font);
    draw_text(sheet, std::clamp(x - w / 2, 0, std::max(0, width - w)), ty, numbers[t], font, ink);
  }
  return sheet;
}

// ---------------------------------------------------------------------------------------
// Posed shapes.

namespace {

void check_view(const View& view, const char* who) {
  if (view.width < 1 || view.width > kMaxSize || view.height < 1 || view.height > kMaxSize)
    throw InvalidInput(std::string(who) + ": image size must be in [1, " +
                       std::to_string(kMaxSize) + "], got " + std::to_string(view.width) + " x " +
                       std::to_string(view.height));
  if (!view.lo.allFinite() || !view.hi.allFinite() || !(view.hi.x() > view.lo.x()) ||
      !(view.hi.y() > view.lo.y()))
    throw InvalidInput(std::string(who) + ": the view's rectangle is empty or not finite");
}

// Maps view space to sample space (x right, y down, ss samples per pixel) for a View.
struct ViewMap {
  Eigen::Vector2d centre;
  double scale;  // samples per view-space unit
  double half_w, half_h;
  ViewMap(const View& view, int ss)
      : centre(0.5 * (view.lo + view.hi)),
        scale(ss * std::min(view.width / (view.hi.x() - view.lo.x()),
                            view.height / (view.hi.y() - view.lo.y()))),
        half_w(0.5 * view.width * ss),
        half_h(0.5 * view.height * ss) {}
  Eigen::Vector2d operator()(const Eigen::Vector3d& p) const {
    return {half_w + (p.x() - centre.x()) * scale, half_h - (p.y() - centre.y()) * scale};
  }
};

// Distance from p to the segment [a, b].
double segment_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                        const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

// Blends rgb into the pixel by coverage alpha in [0, 1].
void blend_pixel(Image& image, int x, int y, const Rgb& rgb, double alpha) {
  if (x < 0 || y < 0 || x >= image.width || y >= image.height || alpha <= 0) return;
  std::uint8_t* p = &image.rgb[(static_cast<std::size_t>(y) * image.width + x) * 3];
  const float a = static_cast<float>(std::min(alpha, 1.0));
  for (int k = 0; k < 3; ++k) p[k] = to_byte((1 - a) * p[k] + a * rgb[k]);
}

// An antialiased capsule of radius r around the segment [a, b] (a dot when a == b), in
// pixel coordinates (pixel centres at +0.5).
void draw_capsule(Image& image, const Eigen::Vector2d& a, const Eigen::Vector2d& b, double r,
                  const Rgb& rgb) {
  const int x0 = static_cast<int>(std::floor(std::min(a.x(), b.x()) - r - 1));
  const int x1 = static_cast<int>(std::ceil(std::max(a.x(), b.x()) + r + 1));
  const int y0 = static_cast<int>(std::floor(std::min(a.y(), b.y()) - r - 1));
  const int y1 = static_cast<int>(std::ceil(std::max(a.y(), b.y()) + r + 1));
  for (int y = std::max(0, y0); y <= std::min(image.height - 1, y1); ++y)
    for (int x = std::max(0, x0); x <= std::min(image.width - 1, x1); ++x) {
      const double d = segment_distance(Eigen::Vector2d(x + 0.5, y + 0.5), a, b);
      blend_pixel(image, x, y, rgb, r + 0.5 - d);
    }
}

}  // namespace

View fit_view(const std::vector<Eigen::MatrixXd>& shapes, int width, int height) {
  if (shapes.empty()) throw InvalidInput("fit_view: no shapes");
  View view;
  view.width = width;
  view.height = height;
  if (width < 1 || width > kMaxSize || height < 1 || height > kMaxSize)
    check_view(view, "fit_view");
  const Eigen::Index dim = shapes[0].cols();
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    const Eigen::MatrixXd& V = shapes[i];
    if ((V.cols() != 2 && V.cols() != 3) || V.cols() != dim)
      throw InvalidInput("fit_view: shape " + std::to_string(i) + " has " +
                         std::to_string(V.cols()) + " columns (every shape 2 or, alike, 3)");
    if (!V.allFinite())
      throw InvalidInput("fit_view: shape " + std::to_string(i) + " has non-finite coordinates");
    if (V.rows() == 0) continue;
    const Eigen::MatrixXd P = to_view_space(V);
    lo = lo.cwiseMin(P.leftCols(2).colwise().minCoeff().transpose());
    hi = hi.cwiseMax(P.leftCols(2).colwise().maxCoeff().transpose());
  }
  if (!lo.allFinite()) lo = hi = Eigen::Vector2d::Zero();  // no vertices
  const Eigen::Vector2d centre = 0.5 * (lo + hi);
  const double margin = std::max(1.0, kMarginFraction * std::min(width, height));
  const Eigen::Vector2d extent = (hi - lo).cwiseMax(1e-12);
  const double scale = std::min(std::max(1.0, width - 2 * margin) / extent.x(),
                                std::max(1.0, height - 2 * margin) / extent.y());
  const Eigen::Vector2d half(0.5 * width / scale, 0.5 * height / scale);
  view.lo = centre - half;
  view.hi = centre + half;
  return view;
}

Eigen::MatrixXd handle_colors(int count) {
  if (count < 0) throw InvalidInput("handle_colors: negative count " + std::to_string(count));
  // Tableau 10: distinct at a glance and readable when blended.
  static constexpr int kTableau[10][3] = {
      {78, 121, 167}, {242, 142, 43},  {225, 87, 89},   {118, 183, 178}, {89, 161, 79},
      {237, 201, 72}, {176, 122, 161}, {255, 157, 167}, {156, 117, 95},  {186, 176, 172}};
  Eigen::MatrixXd palette(count, 3);
  for (int j = 0; j < count; ++j) {
    if (j < 10) {
      for (int k = 0; k < 3; ++k) palette(j, k) = kTableau[j][k] / 255.0;
      continue;
    }
    // HSV with s = 0.6, v = 0.85, hues spaced by the golden angle.
    const double hue = std::fmod(j * 137.50776405, 360.0) / 60.0;
    const double c = 0.85 * 0.6, x = c * (1 - std::abs(std::fmod(hue, 2.0) - 1)), m = 0.85 - c;
    const int sector = static_cast<int>(hue) % 6;
    const double rgb[6][3] = {{c, x, 0}, {x, c, 0}, {0, c, x}, {0, x, c}, {x, 0, c}, {c, 0, x}};
    for (int k = 0; k < 3; ++k) palette(j, k) = rgb[sector][k] + m;
  }
  return palette;
}

Eigen::MatrixXd blend_colors(const Eigen::MatrixXd& W, const Eigen::MatrixXd& palette) {
  if (palette.cols() != 3 || palette.rows() != W.cols())
    throw InvalidInput("blend_colors: the palette is " + std::to_string(palette.rows()) + " x " +
                       std::to_string(palette.cols()) + ", expected " + std::to_string(W.cols()) +
                       " x 3 (one colour per column of W)");
  return (W * palette).cwiseMax(0.0).cwiseMin(1.0);
}

Image render_colors(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::MatrixXd& C,
                    const View& view) {
  check_inputs(V, F, Eigen::VectorXd::Zero(V.rows()), 1, "render_colors");
  check_view(view, "render_colors");
  if (C.rows() != V.rows() || C.cols() != 3)
    throw InvalidInput("render_colors: colours are " + std::to_string(C.rows()) + " x " +
                       std::to_string(C.cols()) + ", expected " + std::to_string(V.rows()) +
                       " x 3");
  if (!C.allFinite()) throw InvalidInput("render_colors: non-finite colours");
  const bool is_3d = V.cols() == 3;
  const int ss = supersampling(std::max(view.width, view.height));
  const int nx = view.width * ss, ny = view.height * ss;
  const ViewMap map(view, ss);
  const Eigen::MatrixXd P = to_view_space(V);
  const Eigen::MatrixXd corner_normals = is_3d ? smooth_corner_normals(P, F) : Eigen::MatrixXd();
  const Eigen::Vector3d light = light_direction();
  std::vector<float> samples(static_cast<std::size_t>(nx) * ny * 3, 255.0f);
  std::vector<double> depth(is_3d ? static_cast<std::size_t>(nx) * ny : 0,
                            -std::numeric_limits<double>::infinity());
  auto sample = [&](Eigen::Index v) {
    const Eigen::Vector2d q = map(P.row(v).transpose());
    return Eigen::Vector3d(q.x(), q.y(), P(v, 2));
  };
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int ia = F(f, 0), ib = F(f, 1), ic = F(f, 2);
    const FacingNormal fn = facing_normal(P, F, f, is_3d);
    rasterise(
        sample(ia), sample(ib), sample(ic), nx, ny, is_3d ? &depth : nullptr,
        [&](std::size_t k, double wa, double wb, double wc) {
          const double gain = is_3d ? lambert_gain(corner_normals, f, fn, light, wa, wb, wc) : 1.0;
          for (int q = 0; q < 3; ++q)
            samples[k * 3 + q] =
                static_cast<float>(255.0 * gain * (wa * C(ia, q) + wb * C(ib, q) + wc * C(ic, q)));
        });
  }
  // 2D: the outline (edges of exactly one triangle), about a pixel wide.
  if (!is_3d) {
    std::map<std::pair<int, int>, int> edge_count;
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int k = 0; k < 3; ++k) {
        const int u = F(f, k), v = F(f, (k + 1) % 3);
        ++edge_count[{std::min(u, v), std::max(u, v)}];
      }
    const double half_width = 0.6 * ss;
    for (const auto& [edge, count] : edge_count) {
      if (count != 1) continue;
      const Eigen::Vector2d a = sample(edge.first).head<2>(), b = sample(edge.second).head<2>();
      const int x0 = std::max(0, static_cast<int>(std::floor(std::min(a.x(), b.x()) - half_width)));
      const int x1 =
          std::min(nx - 1, static_cast<int>(std::ceil(std::max(a.x(), b.x()) + half_width)));
      const int y0 = std::max(0, static_cast<int>(std::floor(std::min(a.y(), b.y()) - half_width)));
      const int y1 =
          std::min(ny - 1, static_cast<int>(std::ceil(std::max(a.y(), b.y()) + half_width)));
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x)
          if (segment_distance(Eigen::Vector2d(x + 0.5, y + 0.5), a, b) <= half_width)
            for (int q = 0; q < 3; ++q)
              samples[(static_cast<std::size_t>(y) * nx + x) * 3 + q] = 60.0f;
    }
  }
  Image image = blank_image(view.width, view.height);
  const float inv = 1.0f / static_cast<float>(ss * ss);
  for (int y = 0; y < view.height; ++y)
    for (int x = 0; x < view.width; ++x) {
      float sum[3] = {0, 0, 0};
      for (int dy = 0; dy < ss; ++dy)
        for (int dx = 0; dx < ss; ++dx) {
          const std::size_t k = (static_cast<std::size_t>(y * ss + dy) * nx + (x * ss + dx)) * 3;
          for (int q = 0; q < 3; ++q) sum[q] += samples[k + q];
        }
      std::uint8_t* p = &image.rgb[(static_cast<std::size_t>(y) * view.width + x) * 3];
      for (int q = 0; q < 3; ++q) p[q] = to_byte(sum[q] * inv);
    }
  return image;
}

void draw_handles(Image& image, const Handles& H, const std::vector<Eigen::Affine3d>& T,
                  const Eigen::MatrixXd& palette, const View& view) {
  check_view(view, "draw_handles");
  const int m = H.num_weights();
  if (image.width != view.width || image.height != view.height ||
      image.rgb.size() != static_cast<std::size_t>(image.width) * image.height * 3)
    throw InvalidInput("draw_handles: the image is " + std::to_string(image.width) + " x " +
                       std::to_string(image.height) + ", the view " + std::to_string(view.width) +
                       " x " + std::to_string(view.height));
  if (!T.empty() && static_cast<int>(T.size()) < m)
    throw InvalidInput("draw_handles: " + std::to_string(T.size()) + " transforms for " +
                       std::to_string(m) + " weight functions");
  if (palette.rows() < m || palette.cols() != 3)
    throw InvalidInput("draw_handles: the palette has " + std::to_string(palette.rows()) +
                       " colours for " + std::to_string(m) + " weight functions");
  if (H.dim() != 2 && H.dim() != 3)
    throw InvalidInput("draw_handles: handles must be 2D or 3D, got " + std::to_string(H.dim()));
  const ViewMap map(view, 1);
  const Eigen::Matrix3d R = H.dim() == 3 ? view_rotation() : Eigen::Matrix3d::Identity();
  // Handle vertex c posed by weight function j's transform, in pixels.
  auto pixel_of = [&](int c, int j) {
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    x.head(H.dim()) = H.C.row(c).transpose();
    if (!T.empty()) x = T[j] * x;
    if (H.dim() == 2) x.z() = 0;
    return map(R * x);
  };
  auto colour = [&](int j) {
    return Rgb{static_cast<float>(255 * palette(j, 0)), static_cast<float>(255 * palette(j, 1)),
               static_cast<float>(255 * palette(j, 2))};
  };
  const double unit = std::max(1.0, std::min(view.width, view.height) / 256.0);
  const double dot = 3.5 * unit, bone = 2.0 * unit, outline = 1.2 * unit;
  const Rgb dark{30, 30, 30};
  const int np = static_cast<int>(H.P.size());
  // Cage edges: the posed positions of their point handles.
  std::vector<int> weight_of_point(H.C.rows(), -1);
  for (int j = 0; j < np; ++j) weight_of_point[H.P(j)] = j;
  for (Eigen::Index e = 0; e < H.CE.rows(); ++e) {
    const int u = H.CE(e, 0), v = H.CE(e, 1);
    if (weight_of_point[u] < 0 || weight_of_point[v] < 0) continue;
    draw_capsule(image, pixel_of(u, weight_of_point[u]), pixel_of(v, weight_of_point[v]),
                 0.6 * unit, dark);
  }
  for (Eigen::Index i = 0; i < H.BE.rows(); ++i) {
    const int j = np + static_cast<int>(i);
    const Eigen::Vector2d a = pixel_of(H.BE(i, 0), j), b = pixel_of(H.BE(i, 1), j);
    draw_capsule(image, a, b, bone + outline, dark);
    draw_capsule(image, a, b, bone, colour(j));
  }
  for (Eigen::Index i = 0; i < H.BE.rows(); ++i) {
    const int j = np + static_cast<int>(i);
    for (int end = 0; end < 2; ++end) {
      const Eigen::Vector2d a = pixel_of(H.BE(i, end), j);
      draw_capsule(image, a, a, 0.8 * dot + outline, dark);
      draw_capsule(image, a, a, 0.8 * dot, Rgb{245, 245, 245});
    }
  }
  for (int j = 0; j < np; ++j) {
    const Eigen::Vector2d a = pixel_of(H.P(j), j);
    draw_capsule(image, a, a, dot + outline, dark);
    draw_capsule(image, a, a, dot, colour(j));
  }
}

}  // namespace bbw
