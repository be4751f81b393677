// Pictures of weights and of posed shapes: a software rasteriser (plain CPU code, no GPU)
// writing PNG. Colour maps of one weight function, shapes coloured by their blended
// weights with the handles drawn over them, and sheets of captioned tiles.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "bbw/handles.hpp"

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
// labels[i] (built-in bitmap font; may be empty), with a colour bar for [0,1] below when
// `colour_bar` (the scale of render_scalar's tiles). Throws InvalidInput for no tiles,
// columns < 1 or a label count that does not match.
Image contact_sheet(const std::vector<Image>& tiles, const std::vector<std::string>& labels,
                    int columns, bool colour_bar = true);

// ---------------------------------------------------------------------------------------
// Posed shapes. Pictures that must line up (a shape at rest and posed, side by side) share
// a View: the rectangle [lo, hi] of view space shown in a width x height image, centred,
// at one scale for both axes. View space is the x-y plane for 2D shapes (y up) and, for 3D,
// render_scalar's fixed view (turned 30 degrees about y, tilted 20 degrees; looking along
// -z).
struct View {
  Eigen::Vector2d lo = Eigen::Vector2d::Zero();
  Eigen::Vector2d hi = Eigen::Vector2d::Ones();
  int width = 256;
  int height = 256;
};

// The view holding every vertex of every shape (each #V by dim, dim 2 or 3, all alike),
// with a margin of 6% of the image on every side. 1 <= width, height <= 4096. Throws
// InvalidInput for no shapes, mixed or bad dimensions, non-finite coordinates or a size
// out of range.
View fit_view(const std::vector<Eigen::MatrixXd>& shapes, int width, int height);

// One distinct colour per weight function: #count by 3, RGB in [0, 1] (a qualitative
// palette for the first ten, then hues spaced by the golden angle).
Eigen::MatrixXd handle_colors(int count);

// Per-vertex colours blended by the weights: rows of W (#V by #W) times palette (#W by 3),
// clamped to [0, 1]; with rows of W summing to 1, each vertex's colour is a convex
// combination of its handles' colours. Throws InvalidInput when the sizes disagree.
Eigen::MatrixXd blend_colors(const Eigen::MatrixXd& W, const Eigen::MatrixXd& palette);

// Triangles F (#F by 3) of V (#V by 2 or 3) filled with per-vertex colours C (#V by 3, RGB
// in [0, 1], interpolated), supersampled. 2D: drawn flat, in F's order, with the shape's
// outline (edges of one triangle) in dark grey. 3D: z-buffered and Lambert shaded as
// render_scalar shades. Background white. Throws InvalidInput for bad sizes or indices,
// non-finite values, or a view whose size is out of [1, 4096].
// Cost: O(#F + covered samples), about 9 samples a pixel up to 512 x 512.
Image render_colors(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::MatrixXd& C,
                    const View& view);

// Draws the handles of H over an image made with the same view, posed by T (one transform
// per weight function, acting on rest positions as in bbw::lbs; empty: the rest pose):
// point handle j as a dot at T[j] C(P(j)); bone i as a segment from T[#P + i] C(BE(i, 0))
// to T[#P + i] C(BE(i, 1)) with a dot at each joint. Weight function j is drawn in
// palette row j (#W by 3, RGB in [0, 1]) with a dark outline, on top of everything (3D:
// no depth test). Cage edges are drawn as thin dark lines. Throws InvalidInput when T or
// palette has fewer than #W entries or the image does not match the view's size.
void draw_handles(Image& image, const Handles& H, const std::vector<Eigen::Affine3d>& T,
                  const Eigen::MatrixXd& palette, const View& view);

// Writes a PNG atomically. Throws Error.
void write_png(const std::string& path, const Image& image);

// The colour of value t in [0,1] (perceptually ordered map, dark blue -> yellow).
void colormap(double t, std::uint8_t rgb[3]);

}  // namespace bbw
