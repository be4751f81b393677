// Pictures (include/bbw/render.hpp): images are numpy arrays (height, width, 3) of uint8.
#include "bbw/render.hpp"

#include <cstring>

#include "common.hpp"

namespace bbw::py_bind {

namespace {

using ImageArray = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>;

ImageArray to_array(const Image& im) {
  ImageArray a({py::ssize_t(im.height), py::ssize_t(im.width), py::ssize_t(3)});
  if (!im.rgb.empty()) std::memcpy(a.mutable_data(), im.rgb.data(), im.rgb.size());
  return a;
}

Image from_array(const ImageArray& a) {
  if (a.ndim() != 3 || a.shape(2) != 3)
    throw InvalidInput("image: expected a (height, width, 3) uint8 array");
  Image im;
  im.height = static_cast<int>(a.shape(0));
  im.width = static_cast<int>(a.shape(1));
  im.rgb.assign(a.data(), a.data() + a.size());
  return im;
}

View view_from(const py::dict& d) {
  View v;
  v.lo = d["lo"].cast<Eigen::Vector2d>();
  v.hi = d["hi"].cast<Eigen::Vector2d>();
  v.width = d["width"].cast<int>();
  v.height = d["height"].cast<int>();
  return v;
}

}  // namespace

void bind_render(py::module_& m) {
  using namespace pybind11::literals;
  m.def(
      "render_scalar",
      [](const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::VectorXd& s, int size) {
        return to_array(render_scalar(V, F, s, size));
      },
      "V"_a, "F"_a, "s"_a, "size"_a = 256,
      "Colour map of a per-vertex scalar in [0, 1] with isolines: (size, size, 3) uint8.");
  m.def(
      "contact_sheet",
      [](const std::vector<ImageArray>& tiles, const std::vector<std::string>& labels, int columns,
         bool colour_bar) {
        std::vector<Image> t;
        for (const auto& a : tiles) t.push_back(from_array(a));
        return to_array(contact_sheet(t, labels, columns, colour_bar));
      },
      "tiles"_a, "labels"_a, "columns"_a = 4, "colour_bar"_a = true,
      "Captioned tiles, `columns` per row, with a colour bar.");
  m.def(
      "fit_view",
      [](const std::vector<Eigen::MatrixXd>& shapes, int width, int height) {
        const View v = fit_view(shapes, width, height);
        py::dict d;
        d["lo"] = Eigen::Vector2d(v.lo);
        d["hi"] = Eigen::Vector2d(v.hi);
        d["width"] = v.width;
        d["height"] = v.height;
        return d;
      },
      "shapes"_a, "width"_a = 512, "height"_a = 512, "A view holding every shape (a dict).");
  m.def("handle_colors", &handle_colors, "count"_a, "One distinct RGB colour per weight.");
  m.def("blend_colors", &blend_colors, "W"_a, "palette"_a, "Per-vertex colours W @ palette.");
  m.def(
      "render_colors",
      [](const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::MatrixXd& C,
         const py::dict& view) { return to_array(render_colors(V, F, C, view_from(view))); },
      "V"_a, "F"_a, "C"_a, "view"_a, "Triangles filled with per-vertex colours.");
  m.def(
      "draw_handles",
      [](const ImageArray& image, const Handles& H, const py::object& pose,
         const Eigen::MatrixXd& palette, const py::dict& view) {
        Image im = from_array(image);
        Pose T;
        if (!pose.is_none())
          T = pose_from_array(
              pose.cast<py::array_t<double, py::array::c_style | py::array::forcecast>>());
        draw_handles(im, H, T, palette, view_from(view));
        return to_array(im);
      },
      "image"_a, "handles"_a, "pose"_a, "palette"_a, "view"_a,
      "The handles drawn over an image of the same view (pose None: rest); a new image.");
  m.def(
      "write_png",
      [](const std::string& path, const ImageArray& a) { write_png(path, from_array(a)); },
      "path"_a, "image"_a, "Writes a PNG atomically.");
}

}  // namespace bbw::py_bind
