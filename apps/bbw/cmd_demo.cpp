// `bbw demo`: the bundled example's weights, and its shape posed by them.
#include <cstdio>
#include <filesystem>

#include "bbw/error.hpp"
#include "bbw/examples.hpp"
#include "bbw/render.hpp"
#include "cli_common.hpp"
#include "commands.hpp"

namespace bbw::cli {

int run_demo(const DemoArgs& a) {
  namespace fs = std::filesystem;
  // The output folder is checked before solving, like every command's outputs.
  if (fs::exists(a.out_dir) && !fs::is_directory(a.out_dir))
    throw InvalidInput(a.out_dir + ": exists and is not a folder (demo writes a folder)");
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
  std::printf("wrote %sdomain.obj, %sweights.dmat (%d x %d), %sreport.json, %sweights.png\n",
              dir.c_str(), dir.c_str(), static_cast<int>(res.W.rows()),
              static_cast<int>(res.W.cols()), dir.c_str(), dir.c_str());
  return kOk;
}

}  // namespace bbw::cli
