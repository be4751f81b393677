// Pictures of weights: software rasterised colour maps written as PNG. No GPU needed.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace bbw {

// An 8-bit RGB image, row-major, top row first.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  // width*height*3
};

// Colour map of a per-vertex scalar s (#V, values in [0,1]) on triangles F (#F by 3):
// V #V by 2 (drawn as is, y up) or #V by 3 (orthographic view along -z after a fixed
// tilt, z-buffered, Lambert shaded). Isolines at 0.1 ... 0.9; non-finite values are drawn
// grey. The shape fills a size x size tile (1 <= size <= 4096, else InvalidInput) with a
// margin; background white.
Image render_scalar(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::VectorXd& s,
                    int size = 256);

// The edges of triangles F (#F by 3) in dark grey over a light grey fill, framed exactly
// as render_scalar frames the same (V, F) (2D as is, y up; 3D in its fixed view, no hidden
// line removal), so the two tiles can be compared side by side.
Image render_wireframe(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, int size = 256);

// Tiles images left to right, top to bottom, `columns` per row, each captioned with
// labels[i] (built-in bitmap font; may be empty), with a colour bar for [0,1] below.
// Throws InvalidInput for no tiles, columns < 1 or a label count that does not match.
Image contact_sheet(const std::vector<Image>& tiles, const std::vector<std::string>& labels,
                    int columns);

// Writes a PNG atomically. Throws Error.
void write_png(const std::string& path, const Image& image);

// The colour of value t in [0,1] (perceptually ordered map, dark blue -> yellow).
void colormap(double t, std::uint8_t rgb[3]);

}  // namespace bbw
