// The viewer's OpenGL 3.3 core drawing of the shape: one mesh, skinned in the vertex shader
// (top-k influences as vertex attributes, handle transforms in a buffer texture) or posed
// on the CPU and uploaded; coloured plain, by a texture (a picture), by one handle's weight
// with isolines, or by all handles' blended colours. Needs a current GL context.
#pragma once

#define GL_GLEXT_PROTOTYPES
#include <GL/glcorearb.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "bbw/pose.hpp"
#include "bbw/skinning.hpp"

namespace bbw::view {

enum class ColourMode { plain, weight, blend };
enum class Skinning { lbs, dqs };

// Top-k influences per vertex on the GPU: two ivec4 / vec4 attribute pairs.
constexpr int kGpuInfluences = 8;

class GlScene {
 public:
  GlScene();
  ~GlScene();
  GlScene(const GlScene&) = delete;
  GlScene& operator=(const GlScene&) = delete;

  // The rest mesh: V #V by 3, F #F by 3. uv (#V by 2) may be empty.
  void set_mesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::MatrixXd& uv);
  // The same triangles in another draw order (2D layering), #F by 3.
  void set_triangles(const Eigen::MatrixXi& F);
  // Per-vertex influences (kGpuInfluences slots, empty slots index 0 weight 0).
  void set_influences(const FixedInfluences<float>& I);
  void clear_influences();
  // Per-vertex scalar (the selected handle's weight) and colour (blended handles' colours).
  void set_scalar(const Eigen::VectorXf& s);
  void set_colours(const Eigen::MatrixXf& rgb);  // #V by 3
  // Posed positions from the CPU path (#V by 3, row-major floats); used when gpu is false.
  void set_positions(const float* xyz, Eigen::Index n);
  // Picture: RGBA8, width x height.
  void set_texture(const std::vector<std::uint8_t>& rgba, int width, int height);
  void clear_texture();
  // Transforms for the GPU path: one per handle.
  void set_pose(const Pose& T);

  struct DrawParams {
    Eigen::Matrix4f mvp = Eigen::Matrix4f::Identity();
    ColourMode colour = ColourMode::plain;
    Skinning skinning = Skinning::lbs;
    bool gpu = true;         // skin in the vertex shader (else positions from set_positions)
    bool posed = false;      // false: the rest shape
    bool shaded = false;     // 3D: light from the derivatives of the position
    bool wireframe = false;  // overlay the triangles' edges
    bool textured = false;
    Eigen::Vector3f base_colour{0.85f, 0.78f, 0.62f};
  };
  void draw(const DrawParams& p);
  // A textured quad (the picture before it is meshed): corners in world space, x right,
  // the image's top row at y0.
  void draw_picture_quad(const Eigen::Matrix4f& mvp, float x0, float y0, float x1, float y1);

  Eigen::Index vertices() const { return n_vertices_; }
  bool has_influences() const { return has_influences_; }
  std::string renderer() const;

 private:
  GLuint program_ = 0, vao_ = 0, ibo_ = 0;
  GLuint vbo_rest_ = 0, vbo_posed_ = 0, vbo_uv_ = 0, vbo_j_ = 0, vbo_w_ = 0, vbo_s_ = 0, vbo_c_ = 0;
  GLuint tbo_ = 0, tbo_tex_ = 0, colormap_tex_ = 0, picture_tex_ = 0;
  GLuint quad_program_ = 0, quad_vao_ = 0, quad_vbo_ = 0;
  Eigen::Index n_vertices_ = 0, n_indices_ = 0;
  bool has_influences_ = false, has_texture_ = false;
  int n_handles_ = 0;
};

// Reads the current framebuffer (the back buffer) region as RGB, top row first.
std::vector<std::uint8_t> read_pixels(int x, int y, int width, int height);

}  // namespace bbw::view
