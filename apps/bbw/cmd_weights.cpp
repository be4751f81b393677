// `bbw weights` and `bbw bench weights`.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "bbw/character.hpp"
#include "bbw/error.hpp"
#include "bbw/report.hpp"
#include "bbw/rig.hpp"
#include "cli_common.hpp"
#include "commands.hpp"
#include "huge_pages.hpp"
#include "resources.hpp"

namespace bbw::cli {

// The library's report (include/bbw/report.hpp), as JSON the commands extend.
nlohmann::json report_json(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, const Handles& H,
                           const BoundaryConditions& bc, const BbwOptions& opt,
                           const BbwResult& res, std::vector<std::string> names) {
  WeightsReportInput in;
  in.dim = V.cols();
  in.vertices = V.rows();
  in.elements = T.rows();
  in.constrained_vertices = bc.b.size();
  in.handles = &H;
  in.names = std::move(names);
  return nlohmann::json::parse(weights_report_json(in, opt, res, -1));
}

BbwResult solve_with_progress(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
                              const BoundaryConditions& bc, BbwOptions opt) {
  ProgressBar bar;
  opt.progress = bar.fn();
  BbwResult res = bbw(V, T, bc.b, bc.bc, opt);
  bar.finish();
  return res;
}

namespace {

// True (and says so) when the user's interrupt stopped the solve: output is not written.
bool stopped_by_user(const BbwResult& res, const std::string& output) {
  if (res.status != SolveStatus::cancelled || !interrupted()) return false;
  std::fprintf(stderr, "bbw weights: interrupted; %s not written\n", output.c_str());
  return true;
}

// Prints the solve's summary; false (and says why the output is not written) when the
// solver did not certify the weights.
bool certified(const BbwResult& res, const WeightsArgs& a) {
  std::fprintf(stderr, "bbw weights: %s\n", res.brief_report().c_str());
  if (res.ok()) return true;
  const std::string why = res.shortfall(a.options.accuracy, a.options.tol);
  if (res.usable()) {
    std::fprintf(stderr, "bbw weights: warning: %s; writing them to %s\n", why.c_str(),
                 a.output.c_str());
    return true;
  }
  std::fprintf(stderr, "bbw weights: error: %s; %s not written\n", why.c_str(), a.output.c_str());
  return false;
}

}  // namespace

// DOMAIN is a 3D triangle surface: the character path (bbw::character_weights) binds it,
// adapting what it must and saying so; one row per vertex of the surface.
static int run_weights_character(const WeightsArgs& a) {
  const TriMesh m = read_triangle_mesh(a.domain);
  const Handles H = read_handles(a.handles);
  validate_handles(H, a.handles);
  std::vector<SurfacePart> parts(1);
  parts[0].name = std::filesystem::path(a.domain).filename().string();
  parts[0].V = m.V;
  parts[0].F = m.F;
  CharacterOptions co;
  co.meshing = a.meshing;
  co.solve = a.options;
  co.strict = a.strict;
  CharacterWeights cw;
  {
    ProgressBar bar;
    co.meshing.progress = bar.fn();
    co.solve.progress = bar.fn();
    try {
      cw = character_weights(parts, H, co);
    } catch (const InvalidInput& err) {
      throw InvalidInput(a.handles + " in " + a.domain + ": " + err.what());
    }
  }
  const Domain& D = cw.domain.domain;
  std::fprintf(stderr, "bbw weights: %s\n", meshing_brief(cw.domain.report, 3).c_str());
  constexpr size_t kShown = 20;
  for (size_t i = 0; i < cw.adaptations.size() && i < kShown; ++i)
    std::fprintf(stderr, "bbw weights: adapted (%s): %s\n", cw.adaptations[i].kind.c_str(),
                 cw.adaptations[i].message.c_str());
  if (cw.adaptations.size() > kShown)
    std::fprintf(stderr, "bbw weights: ... and %zu more adaptations (all in --report)\n",
                 cw.adaptations.size() - kShown);
  if (!cw.adaptations.empty())
    std::fprintf(stderr, "bbw weights: %zu adaptations made (--strict refuses them instead)\n",
                 cw.adaptations.size());
  const CharacterTimings& t = cw.timings;
  std::fprintf(stderr,
               "bbw weights: stages: domain %.2f s, boundary %.2f s, solve %.2f s, embed %.2f s, "
               "total %.2f s\n",
               t.domain, t.boundary, t.solve, t.embed, t.total);
  if (!a.domain_out.empty()) write_domain(a.domain_out, D, 0.0);
  const BbwResult& res = cw.result;
  const Eigen::MatrixXd& W = cw.W[0];
  if (!a.report.empty()) {
    nlohmann::json j = report_json(D.V, D.T, H, cw.bc, a.options, res);
    j["meshing"] = meshing_json(cw.domain.report);
    nlohmann::json ads = nlohmann::json::array();
    for (const Adaptation& x : cw.adaptations)
      ads.push_back({{"kind", x.kind}, {"message", x.message}});
    j["adaptations"] = ads;
    j["stages"] = {{"domain_s", t.domain},
                   {"boundary_s", t.boundary},
                   {"solve_s", t.solve},
                   {"embed_s", t.embed},
                   {"total_s", t.total}};
    j["output_rows"] = W.rows();
    j["output_rows_are"] = "the shape's vertices";
    write_file_atomic(a.report, j.dump(2) + "\n");
  }
  if (!certified(res, a)) return kNotConverged;
  write_weights(a.output, W, a.binary);
  std::fprintf(stderr, "bbw weights: wrote %ld x %ld weights (one row per vertex of the shape)\n",
               static_cast<long>(W.rows()), static_cast<long>(W.cols()));
  return kOk;
}

// DOMAIN is a 2D shape: mesh it, solve on the domain, write one row per vertex of the
// user's shape (interpolated from the domain element containing it).
static int run_weights_meshed(const WeightsArgs& a) {
  if (is_surface_3d(a.domain)) return run_weights_character(a);
  MeshingOptions mo = a.meshing;
  MeshedRig rig;
  {
    ProgressBar bar;
    mo.progress = bar.fn();
    rig = mesh_rig(a.domain, a.handles, mo);
  }
  const Domain& D = rig.meshed.domain;
  std::fprintf(stderr, "bbw weights: %s\n", meshing_brief(rig.meshed.report, D.dim()).c_str());
  // Embed before solving, so a vertex off the domain fails fast.
  Embedding E;
  if (rig.user_points.rows() > 0) {
    try {
      E = embed_points(D, rig.user_points, rig.snap_tol);
    } catch (const InvalidInput& e) {
      throw InvalidInput(a.domain + ": " + e.what());
    }
  }
  if (!a.domain_out.empty()) write_domain(a.domain_out, D, rig.plane_z);
  const BbwResult res = solve_with_progress(D.V, D.T, rig.bc, a.options);
  if (stopped_by_user(res, a.output)) return kInterrupted;
  // Convex combinations of weights in [0, 1]; the clamp only removes rounding (1e-16).
  const Eigen::MatrixXd W =
      rig.user_points.rows() > 0
          ? Eigen::MatrixXd(interpolate(D, E, res.W).cwiseMax(0.0).cwiseMin(1.0))
          : res.W;
  if (!a.report.empty()) {
    nlohmann::json j = report_json(D.V, D.T, rig.meshed.handles, rig.bc, a.options, res);
    j["meshing"] = meshing_json(rig.meshed.report);
    j["output_rows"] = W.rows();
    j["output_rows_are"] =
        rig.user_points.rows() > 0 ? "the shape's vertices" : "the domain's vertices";
    write_file_atomic(a.report, j.dump(2) + "\n");
  }
  if (!certified(res, a)) return kNotConverged;
  write_weights(a.output, W, a.binary);
  std::fprintf(
      stderr, "bbw weights: wrote %ld x %ld weights (%s)\n", static_cast<long>(W.rows()),
      static_cast<long>(W.cols()),
      rig.user_points.rows() > 0 ? "one row per vertex of the shape" : "one row per domain vertex");
  return kOk;
}

int run_weights(const WeightsArgs& a) {
  refuse_overwrite_inputs({a.output, a.report, a.domain_out}, {a.domain, a.handles});
  refuse_same_output(a.output, a.report);
  refuse_same_output(a.output, a.domain_out);
  refuse_same_output(a.report, a.domain_out);
  check_weights_format(a.output);  // before minutes of solving, not after
  if (needs_meshing(a.domain, a.remesh)) return run_weights_meshed(a);
  if (!a.domain_out.empty())
    throw Error("--domain-out: " + a.domain +
                " is used as the domain as it is (nothing is "
                "meshed; --remesh meshes a planar mesh's outline)");
  const Rig rig = read_rig(a.domain, a.handles);
  const Domain& D = rig.file.domain;
  const BbwResult res = solve_with_progress(D.V, D.T, rig.bc, a.options);
  if (stopped_by_user(res, a.output)) return kInterrupted;
  if (!a.report.empty())
    write_file_atomic(a.report,
                      report_json(D.V, D.T, rig.handles, rig.bc, a.options, res).dump(2) + "\n");
  if (!certified(res, a)) return kNotConverged;
  write_weights(a.output, res.W, a.binary);
  return kOk;
}

int run_bench_weights(const BenchWeightsArgs& a) {
  const Rig rig = read_rig(a.domain, a.handles);
  const Domain& D = rig.file.domain;
  double best_unc = INFINITY, best_bbw = INFINITY, max_kkt = 0.0, max_bound = 0.0;
  int max_iter = 0, threads = 1;
  long total_iter = 0, local_iter = 0;
  double warm = 0.0, active = 0.0, certify = 0.0, analyse = 0.0;
  int admm_run = 0;
  SolveStatus status = SolveStatus::converged;
  for (int r = 0; r < a.repeat; ++r) {
    const UnconstrainedResult u =
        biharmonic_unconstrained(D.V, D.T, rig.bc.b, rig.bc.bc, a.options.threads);
    best_unc = std::min(best_unc, u.seconds_solve);
    BbwOptions opt = a.options;
    const BbwResult res = bbw(D.V, D.T, rig.bc.b, rig.bc.bc, opt);
    const double t = res.timings.analyse + res.timings.solve;
    best_bbw = std::min(best_bbw, t);
    max_kkt = std::max(max_kkt, res.kkt);
    max_bound = std::max(max_bound, res.error_bound);
    status = res.status;
    threads = res.threads;
    total_iter = local_iter = 0;
    for (const auto& h : res.handles) {
      max_iter = std::max(max_iter, h.iterations);
      total_iter += h.iterations;
      local_iter += h.local_iterations;
    }
    warm = res.timings.warm_start;
    admm_run = res.admm_iterations;
    active = res.timings.active_set;
    certify = res.timings.certify;
    analyse = res.timings.analyse;
    std::fprintf(stderr, "run %d: unconstrained %.4f s, bbw %.4f s (%s)\n", r + 1, u.seconds_solve,
                 t, res.brief_report().c_str());
  }
  nlohmann::json j = {{"domain", a.domain},
                      {"handles", a.handles},
                      {"vertices", D.V.rows()},
                      {"elements", D.T.rows()},
                      {"weights", rig.bc.bc.cols()},
                      {"normalize", to_string(a.options.normalize)},
                      {"threads", threads},
                      {"status", to_string(status)},
                      {"max_kkt", max_kkt},
                      {"accuracy", a.options.accuracy},
                      {"tol", a.options.tol},
                      {"error_bound", std::isfinite(max_bound) ? nlohmann::json(max_bound)
                                                               : nlohmann::json(nullptr)},
                      {"max_iterations", max_iter},
                      {"unconstrained_s", best_unc},
                      {"bbw_s", best_bbw},
                      {"ratio", best_bbw / best_unc},
                      {"total_iterations", total_iter},
                      {"local_iterations", local_iter},
                      {"admm_iterations", admm_run},
                      {"analyse_s", analyse},
                      {"warm_start_s", warm},
                      {"active_set_s", active},
                      {"certify_s", certify},
                      {"malloc_huge_pages", malloc_uses_huge_pages()}};
  std::printf("%s\n", j.dump().c_str());
  return status == SolveStatus::converged ? kOk : kNotConverged;
}

}  // namespace bbw::cli
