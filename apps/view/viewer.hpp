// bbw-view: the interactive viewer's state and behaviour, above GLFW and ImGui. Every input
// (mouse, keys, dropped files, the UI's buttons, --script actions) goes through the methods
// here, so a script drives the same code as a user.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "bbw/character.hpp"
#include "bbw/gltf_rig.hpp"
#include "bbw/handles.hpp"
#include "bbw/mesh.hpp"
#include "bbw/meshing.hpp"
#include "bbw/pose.hpp"
#include "bbw/skinning.hpp"
#include "gl_scene.hpp"

struct GLFWwindow;

namespace bbw::view {

// What the open shape is, which decides how weights are computed.
enum class ShapeKind {
  none,
  domain,   // a tet mesh or a planar triangle mesh: the domain as it is
  surface,  // a 3D triangle surface: tetrahedralised (with its handles), weights interpolated
  picture,  // a PNG: its alpha (or background) outline is meshed; drawn textured
  outline,  // an SVG: its outline is meshed
};

enum class Tool { select, add_point, add_bone, add_cage };

// What a drag on a handle does: the modifier keys held at the press (GLFW_MOD_* bits).
// Shift rotates; Ctrl or Alt scales (point handles, about their centre).
enum class DragMode { move, rotate, scale };
constexpr int kModShift = 0x1, kModCtrl = 0x2, kModAlt = 0x4;  // GLFW_MOD_SHIFT, _CONTROL, _ALT

// The result of a background computation, handed to the UI thread.
struct ComputeResult {
  bool ok = false;
  std::string error;                  // the library's message when !ok
  std::vector<std::string> messages;  // meshing and solver reports, as the CLI words them
  Eigen::MatrixXd W;                  // per display vertex
  // A meshed picture or outline replaces the display mesh by its domain.
  bool new_mesh = false;
  Eigen::MatrixXd V;  // #V by 3
  Eigen::MatrixXi F;
};

// A motion on the skeleton, frame by frame: the bones' forward-kinematics rotations and
// parent-joint moves (include/bbw/pose.hpp) at its times.
struct MotionFrames {
  std::vector<double> times;                        // #frames seconds, increasing
  std::vector<std::vector<Eigen::Quaterniond>> dq;  // #frames by #BE
  std::vector<std::vector<Eigen::Vector3d>> dt;     // #frames by #BE
  int num_frames() const { return static_cast<int>(times.size()); }
};

class Viewer {
 public:
  explicit Viewer(GLFWwindow* window);
  ~Viewer();

  // Files. Errors are shown in the UI (and returned false); headless runs print them.
  bool open(const std::string& shape, const std::string& handles = "",
            const std::string& weights = "");
  bool open_any(const std::string& path);  // by extension: shape, handles, weights or pose
  bool load_handles(const std::string& path);
  bool load_weights(const std::string& path);
  bool load_pose(const std::string& path);
  bool save_handles(const std::string& path);
  bool save_weights(const std::string& path);
  // Scenes (scene.cpp, format in docs/viewer.md): the shape (a path, or embedded), the
  // handles, the weights, the pose and the view, in one JSON file. embed_shape writes the
  // shape's mesh into the file instead of its path (not for pictures).
  bool save_scene(const std::string& path, bool embed_shape = false);
  bool load_scene(const std::string& path);
  // Exports through the library: the posed mesh as OBJ (write_obj: the surface drawn, in
  // the current pose), the rest mesh with its skeleton and weights as glTF
  // (write_gltf_skin), the bones' pose or the loaded motion as its animation.
  bool export_obj(const std::string& path);
  bool export_gltf(const std::string& path);

  // Weights in the background.
  void start_compute();
  void cancel_compute();
  bool computing() const { return worker_.joinable(); }
  // Takes a finished computation's result (call once a frame).
  void poll_compute();

  // Input, in window pixels (origin top-left), as GLFW reports it.
  // mods: GLFW_MOD_* bits (kModShift, kModCtrl, kModAlt).
  void mouse_button(int button, bool press, int mods, double x, double y);
  void mouse_move(double x, double y);
  void scroll(double dy);
  void key(int key, bool press);

  // Handles.
  void add_point(const Eigen::Vector3d& world);
  void delete_selected();
  int selected() const { return selected_; }
  void select(int j);
  void reset_pose();
  // Handle j's name (every handle gets one: "handle k" where none was given) and its 2D
  // depth value (the layer; kept in the scene and JSON handles, not in TGF).
  bool rename(int j, const std::string& name);
  bool set_depth(int j, double depth);

  // A motion on the skeleton: a BVH (its joints drive the bones of the same name:
  // motion_frame_rotations, root moves included) or a glTF animation (read_gltf_bone_motion:
  // rotations at its keys). A frame sets the bones' pose; point handles keep theirs. Playing
  // follows the motion's clock.
  bool load_motion(const std::string& path);
  int motion_frames() const { return motion_ ? motion_->num_frames() : 0; }
  int motion_frame() const { return frame_; }
  bool set_motion_frame(int f);
  void toggle_play();
  bool playing = false;

  // One frame: the scene and the UI.
  void frame();
  // Writes the current frame's scene as PNG (and FILE.json: the handles' pixel positions).
  bool screenshot(const std::string& path);

  // Settings the UI and scripts change.
  ColourMode colour = ColourMode::plain;
  Skinning skinning = Skinning::lbs;
  bool gpu = true;
  bool wireframe = false;
  bool pseudo_edges = false;
  bool show_panel = true;
  Tool tool = Tool::select;

  // Diagnostics.
  const std::string& last_error() const { return error_; }
  const std::vector<std::string>& messages() const { return messages_; }
  double skin_ms() const { return skin_ms_; }
  double frame_ms() const { return frame_ms_; }
  const Handles& handles() const { return H_; }
  int dim() const { return dim_; }
  bool has_weights() const { return W_.rows() > 0; }
  // Handle j's posed screen position(s): a point handle's centre, a bone's two joints.
  std::vector<Eigen::Vector2d> handle_screen(int j) const;
  // The world point under a window pixel: 2D the plane; 3D midway between where the ray
  // enters and leaves the surface (false when it misses).
  bool pick_world(double x, double y, Eigen::Vector3d& world) const;
  GlScene& scene() { return *scene_; }
  void clear_error() { error_.clear(); }
  // The window pixel where world point x (rest space) is drawn.
  Eigen::Vector2d screen_of(const Eigen::Vector3d& x) const { return project(x); }
  // 3D: the camera's yaw and pitch (radians) about the shape.
  void orbit(double yaw, double pitch) { yaw_ = yaw, pitch_ = pitch; }
  void reset_pose_cache() { pose_dirty_ = true; }
  // Runs the skinning on the CPU or uploads the pose (what a frame does), for the benchmark.
  void update_pose();
  void set_mesh_for_benchmark(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                              const Eigen::MatrixXd& W, const Handles& H);
  // A pose (one transform per handle, e.g. a JSON pose file): point handles take their
  // transforms, bones the forward-kinematics rotations and joint moves that give theirs, so
  // later drags compose onto it. A bone transform that scales or shears keeps only its
  // rotation (said in the panel's messages).
  void set_pose(const Pose& T);
  void fit_view();

 private:
  void clear();
  void set_display(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);
  // The shape is a domain used as it is (2D: V #V by 2, triangles; 3D: tets) or a triangle
  // mesh (planar: a 2D domain in its plane; else a surface, computed by the character path).
  void show_domain(const Domain& d);
  void show_triangles(const TriMesh& m, const std::string& source);
  // A rigged glTF: its skinned parts as one surface in the bind pose, its joints' handles
  // (GltfRig::handles) and its stored influences as the weights.
  void show_rig(const GltfRig& rig);
  void set_weights(const Eigen::MatrixXd& W);
  void update_colours();
  void handles_changed();  // handle edits: the weights no longer match
  void compute_pose();     // T_ from the edit state
  void draw_ui();
  void draw_handles();
  void fail(const std::string& message);
  // Runs f; an exception it throws becomes the error shown (and false).
  template <class F>
  bool guarded(F&& f) {
    try {
      f();
      return true;
    } catch (const std::exception& ex) {
      fail(ex.what());
      return false;
    }
  }
  // H_ becomes R, the same handles numbered as order says (order[k]: the old number of new
  // handle k); the weights, pose, motion and selection follow.
  void adopt_order(const Handles& R, const std::vector<int>& order);
  void ensure_names();  // every handle named, so a rename keeps the others' labels
  // The drawn surface's vertices (ascending indices into V_) and its triangles renumbered
  // into them: what is exported (a tet mesh's interior vertices are left out).
  void drawn_surface(Eigen::VectorXi& used, Eigen::MatrixXi& F) const;
  // The triangles in draw order: 2D with depth values, back to front by the weights' blend
  // of the handles' depths (depth_sorted_faces: larger depth on top); else F_.
  Eigen::MatrixXi drawn_faces() const;
  void update_draw_order() { scene_->set_triangles(drawn_faces()); }
  Eigen::Matrix4f view_projection() const;
  Eigen::Vector2d project(const Eigen::Vector3d& x) const;
  void ray(double x, double y, Eigen::Vector3d& origin, Eigen::Vector3d& dir) const;
  // The world point on the plane through `through` facing the camera, under pixel (x, y).
  Eigen::Vector3d on_view_plane(double x, double y, const Eigen::Vector3d& through) const;
  int pick_handle(double x, double y) const;
  int pick_joint(double x, double y) const;  // an index into C of a bone joint
  Eigen::Vector3d snap(const Eigen::Vector3d& world) const;
  Eigen::Vector3d rest_centre(int j) const;  // handle j's rest position (3D)
  Eigen::Vector3d posed(int j, const Eigen::Vector3d& rest) const;
  void scene_viewport(int& x, int& y, int& w, int& h) const;  // in framebuffer pixels

  GLFWwindow* window_;
  std::unique_ptr<GlScene> scene_;

  // The document.
  ShapeKind kind_ = ShapeKind::none;
  std::string shape_path_, handles_path_, weights_path_;
  int dim_ = 2;
  double plane_z_ = 0.0;
  bool y_down_ = false;  // pictures and SVGs: image coordinates
  Eigen::MatrixXd V_;    // display vertices, #V by 3 (2D: z = 0)
  Eigen::MatrixXi F_;    // display triangles
  Domain domain_;        // kind_ == domain: the domain as read
  TriMesh surface_;      // kind_ == surface
  // A rigged glTF's parts (surface_ is their union) and the group of each handle (the
  // joint's weight function, GltfRig::groups); empty for other shapes.
  std::vector<SurfacePart> rig_parts_;
  Eigen::VectorXi rig_groups_;
  Shape2D shape2d_;                    // picture / outline
  std::vector<std::uint8_t> picture_;  // RGBA
  int picture_w_ = 0, picture_h_ = 0;
  Handles H_;          // in the display's dimension (C #C by dim)
  Eigen::MatrixXd W_;  // #V by #W, empty until computed or loaded
  FixedInfluences<float> influences_;
  PointsT<float> Vrest_f_, Vposed_f_;
  double top_k_deviation_ = 0.0;

  // The pose: per point handle its transform (drags compose onto it); per bone a rotation
  // relative to its parent and its parent joint's move in the parent's frame (forward
  // kinematics, include/bbw/pose.hpp).
  std::vector<Eigen::Affine3d> point_T_;
  std::vector<Eigen::Quaterniond> bone_dq_;
  std::vector<Eigen::Vector3d> bone_dt_;
  Pose T_;
  // The loaded motion, its path and frame; the time played into the current frame.
  std::optional<MotionFrames> motion_;
  std::string motion_path_;
  int frame_ = 0;
  double play_time_ = 0.0;  // the motion's clock while playing
  bool pose_dirty_ = true;

  // Interaction.
  int selected_ = -1;
  int dragging_ = -1;
  DragMode drag_mode_ = DragMode::move;
  bool orbiting_ = false, panning_ = false;
  Eigen::Vector2d last_mouse_{0, 0}, press_mouse_{0, 0};
  int chain_joint_ = -1;            // bone tool: the joint the next bone starts from
  bool new_chain_ = false;          // bone tool: the press made chain_joint_
  std::vector<int> cage_vertices_;  // cage tool: the open cage being drawn (indices into C)

  // Camera: 2D a centre and scale (pixels per unit); 3D an orbit about a target.
  Eigen::Vector3d target_{0, 0, 0};
  double scale_ = 1.0, distance_ = 1.0, yaw_ = 0.0, pitch_ = 0.3, radius_ = 1.0;

  // Background computation.
  std::thread worker_;
  std::atomic<bool> cancel_{false};
  std::atomic<double> progress_{0.0};
  std::mutex mutex_;
  std::string stage_;
  bool done_ = false;
  ComputeResult result_;

  std::string error_;
  std::vector<std::string> messages_;
  char path_buffer_[1024] = {0};
  char name_buffer_[128] = {0};  // the selected handle's name field, for handle name_of_
  int name_of_ = -1;
  double skin_ms_ = 0.0, frame_ms_ = 0.0;
  int width_ = 0, height_ = 0;  // framebuffer
};

// A JSON file whose "format" is "bbw-view-scene" (it is near the file's start).
bool is_scene_file(const std::string& path);

// The panel's width in pixels (the scene is drawn to its right).
constexpr int kPanelWidth = 330;

}  // namespace bbw::view
