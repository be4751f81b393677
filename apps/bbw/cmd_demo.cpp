// `bbw demo`: a bundled example's weights, and its shape posed by them (pictures of the
// weights and of the poses, the posed meshes, a glTF animation of the bones).
#include <cstdio>
#include <filesystem>

#include <string>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/examples.hpp"
#include "bbw/gltf.hpp"
#include "bbw/mesh.hpp"
#include "bbw/render.hpp"
#include "bbw/skinning.hpp"
#include "cli_common.hpp"
#include "commands.hpp"

namespace bbw::cli {

int run_demo(const DemoArgs& a) {
  namespace fs = std::filesystem;
  // The output folder is checked before solving, like every command's outputs.
  if (fs::exists(a.out_dir) && !fs::is_directory(a.out_dir))
    throw InvalidInput(a.out_dir + ": exists and is not a folder (demo writes a folder)");
  if (a.example == "character") return run_demo_character(a);  // cmd_rig.cpp
  const Example ex = make_example(a.example);
  std::fprintf(stderr, "bbw demo: example '%s': %s\n", ex.name.c_str(), ex.description.c_str());
  const BoundaryConditions bc = boundary_conditions(ex.V, ex.T, ex.H);
  BbwOptions opt;
  opt.threads = a.threads;
  const BbwResult res = solve_with_progress(ex.V, ex.T, bc, opt);
  std::fprintf(stderr, "bbw demo: %s\n", res.brief_report().c_str());
  if (!res.ok()) return kNotConverged;
  std::error_code ec;
  fs::create_directories(a.out_dir, ec);
  if (ec) throw InvalidInput(a.out_dir + ": cannot create the folder: " + ec.message());
  const std::string dir = a.out_dir + "/";
  Eigen::MatrixXd V3 = Eigen::MatrixXd::Zero(ex.V.rows(), 3);
  V3.leftCols(ex.V.cols()) = ex.V;
  if (ex.T.cols() == 3) write_obj(dir + "domain.obj", V3, ex.T);
  write_dmat(dir + "weights.dmat", res.W);
  write_file_atomic(dir + "report.json",
                    report_json(ex.V, ex.T, ex.H, bc, opt, res).dump(2) + "\n");
  // A contact sheet: one colour map per handle.
  const Eigen::MatrixXi F = ex.T.cols() == 3 ? ex.T : boundary_faces(ex.T);
  std::vector<Image> tiles;
  std::vector<std::string> labels;
  for (int j = 0; j < res.W.cols(); ++j) {
    tiles.push_back(render_scalar(ex.V, F, res.W.col(j), 256));
    labels.push_back(weight_name(ex.H, j));
  }
  write_png(dir + "weights.png", contact_sheet(tiles, labels, 4));
  std::vector<std::string> wrote = {"domain.obj", "weights.dmat", "report.json", "weights.png"};
  if (ex.T.cols() != 3) wrote.erase(wrote.begin());

  // The deformation: the rest shape and each of the example's poses, posed by linear blend
  // skinning with these weights, coloured by the blended handle colours, handles drawn.
  std::vector<Eigen::MatrixXd> shapes = {ex.V};
  for (const ExamplePose& pose : ex.poses) shapes.push_back(lbs(ex.V, res.W, pose.T, a.threads));
  const View view = fit_view(shapes, 320, 320);
  const Eigen::MatrixXd palette = handle_colors(static_cast<int>(res.W.cols()));
  const Eigen::MatrixXd colours = blend_colors(res.W, palette);
  std::vector<Image> frames;
  std::vector<std::string> names = {"rest"};
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    Image frame = render_colors(shapes[i], F, colours, view);
    draw_handles(frame, ex.H, i == 0 ? Pose{} : ex.poses[i - 1].T, palette, view);
    frames.push_back(std::move(frame));
    if (i == 0) continue;
    const std::string& name = ex.poses[i - 1].name;
    names.push_back(name);
    Eigen::MatrixXd P3 = Eigen::MatrixXd::Zero(shapes[i].rows(), 3);
    P3.leftCols(shapes[i].cols()) = shapes[i];
    write_obj(dir + "posed_" + name + ".obj", P3, F);
    wrote.push_back("posed_" + name + ".obj");
  }
  write_png(dir + "deform.png",
            contact_sheet(frames, names, static_cast<int>(frames.size()), false));
  wrote.push_back("deform.png");

  // The same poses as a glTF animation (rest, each pose, rest; a second apart) where the
  // rig has bones: glTF animates the bone joints' rotations.
  bool bone_poses = ex.H.BE.rows() > 0 && !ex.poses.empty();
  for (const ExamplePose& pose : ex.poses)
    bone_poses =
        bone_poses && pose.bone_rotations.size() == static_cast<std::size_t>(ex.H.BE.rows());
  if (bone_poses) {
    GltfAnimation anim;
    anim.name = "poses";
    const std::vector<Eigen::Quaterniond> rest(ex.H.BE.rows(), Eigen::Quaterniond::Identity());
    anim.rotations.push_back(rest);
    for (const ExamplePose& pose : ex.poses) anim.rotations.push_back(pose.bone_rotations);
    anim.rotations.push_back(rest);
    for (std::size_t k = 0; k < anim.rotations.size(); ++k) anim.times.push_back(double(k));
    GltfExportOptions gopt;
    gopt.animations.push_back(anim);
    gopt.mesh_name = ex.name;
    if (ex.T.cols() == 3) {
      write_gltf_skin(dir + "animation.glb", ex.V, F, res.W, ex.H, gopt);
    } else {
      const BoundarySurface S = boundary_surface(ex.T);
      write_gltf_skin(dir + "animation.glb", ex.V(S.vertices, Eigen::all), S.F,
                      res.W(S.vertices, Eigen::all), ex.H, gopt);
    }
    wrote.push_back("animation.glb");
    if (ex.H.P.size() > 0)
      std::fprintf(stderr,
                   "bbw demo: animation.glb animates the bones; its point handles stay at rest "
                   "(the pictures move them too)\n");
  }
  std::string list;
  for (const std::string& f : wrote) list += (list.empty() ? "" : ", ") + dir + f;
  std::printf("wrote %s\n", list.c_str());
  return kOk;
}

}  // namespace bbw::cli
