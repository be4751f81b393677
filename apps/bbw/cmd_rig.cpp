// `bbw rig` (rigged glTF in, rigged glTF out) and `bbw bench rig` (the whole command timed
// per stage). The work is the library's: read_gltf_rig, character_weights, write_gltf_rig.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>

#include "bbw/character.hpp"
#include "bbw/error.hpp"
#include "bbw/examples.hpp"
#include "bbw/gltf_rig.hpp"
#include "bbw/io.hpp"
#include "bbw/render.hpp"
#include "bbw/skinning.hpp"
#include "cli_common.hpp"
#include "commands.hpp"

namespace bbw::cli {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::string ext_lower(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}
bool is_gltf(const std::string& path) {
  const std::string e = ext_lower(path);
  return e == ".glb" || e == ".gltf";
}

CharacterWeights bind_character(const std::vector<SurfacePart>& parts, const Handles& H,
                                const Eigen::VectorXi& groups, const MeshingOptions& meshing,
                                const BbwOptions& solve, bool strict, const std::string& who,
                                bool progress) {
  CharacterOptions co;
  co.meshing = meshing;
  co.solve = solve;
  co.groups = groups;
  co.strict = strict;
  ProgressBar bar;
  if (progress) {
    co.meshing.progress = bar.fn();
    co.solve.progress = bar.fn();
  }
  try {
    CharacterWeights cw = character_weights(parts, H, co);
    bar.finish();
    return cw;
  } catch (const InvalidInput& e) {
    throw InvalidInput(who + ": " + e.what());
  }
}

// A part's domain (the tets whose centroid is inside it, their vertices and mean edge) as
// the report's fields, added to its entry.
void add_part_domain(nlohmann::json& part, const PartDomain& pd) {
  part["domain_vertices"] = pd.vertices;
  part["domain_tets"] = pd.tets;
  part["domain_mean_edge"] = pd.mean_edge;
}

nlohmann::json part_domain_json(const std::vector<SurfacePart>& parts, const CharacterWeights& cw) {
  nlohmann::json js = nlohmann::json::array();
  for (size_t i = 0; i < parts.size() && i < cw.part_domain.size(); ++i) {
    nlohmann::json pj = {{"name", parts[i].name}, {"vertices", parts[i].V.rows()}};
    add_part_domain(pj, cw.part_domain[i]);
    js.push_back(pj);
  }
  return js;
}

void print_adaptations(const char* cmd, const std::vector<std::string>& notes,
                       const std::vector<Adaptation>& ads) {
  constexpr size_t kShown = 20;
  size_t shown = 0;
  for (const std::string& n : notes)
    if (shown++ < kShown) std::fprintf(stderr, "bbw %s: joint mapping: %s\n", cmd, n.c_str());
  for (const Adaptation& x : ads)
    if (shown++ < kShown)
      std::fprintf(stderr, "bbw %s: adapted (%s): %s\n", cmd, x.kind.c_str(), x.message.c_str());
  if (shown > kShown)
    std::fprintf(stderr, "bbw %s: ... and %zu more (all in --report)\n", cmd, shown - kShown);
  if (!ads.empty() || !notes.empty())
    std::fprintf(stderr,
                 "bbw %s: %zu joint-mapping notes, %zu adaptations (--strict refuses them "
                 "instead)\n",
                 cmd, notes.size(), ads.size());
}

nlohmann::json joints_json(const GltfRig& rig) {
  nlohmann::json js = nlohmann::json::array();
  for (const GltfJoint& j : rig.joints)
    js.push_back({{"name", j.name},
                  {"node", j.node},
                  {"binding", to_string(j.binding)},
                  {"weight_function", j.group},
                  {"head", {j.head.x(), j.head.y(), j.head.z()}}});
  return js;
}

}  // namespace

int run_rig(const RigArgs& a) {
  refuse_overwrite_inputs({a.output, a.report}, {a.input});
  refuse_same_output(a.output, a.report);
  if (!is_gltf(a.output)) throw Error(a.output + ": the output must be .glb or .gltf");
  if (a.influences != 4 && a.influences != 8) throw Error("--influences must be 4 or 8");
  const Clock::time_point t0 = Clock::now();
  GltfRigOptions ro;
  ro.exclude_joints = a.exclude_joints;
  const GltfRig rig = read_gltf_rig(a.input, ro);
  const double t_read = since(t0);
  long nv = 0;
  for (const GltfPart& p : rig.parts) nv += p.V.rows();
  std::fprintf(stderr, "bbw rig: %s: %zu parts, %ld vertices, %zu joints, %zu weight functions\n",
               a.input.c_str(), rig.parts.size(), nv, rig.joints.size(), rig.group_joint.size());
  const CharacterWeights cw = bind_character(rig.surface_parts(), rig.handles, rig.groups,
                                             a.meshing, a.options, a.strict, a.input, true);
  std::fprintf(stderr, "bbw rig: %s\n", meshing_brief(cw.domain.report, 3).c_str());
  print_adaptations("rig", rig.notes, cw.adaptations);
  const CharacterTimings& t = cw.timings;
  const BbwResult& res = cw.result;
  std::fprintf(stderr, "bbw rig: %s\n", res.brief_report().c_str());
  GltfRigWriteReport wr;
  double t_write = 0.0;
  if (res.usable()) {
    const Clock::time_point tw = Clock::now();
    GltfRigWriteOptions wo;
    wo.influences = a.influences;
    wr = write_gltf_rig(a.output, rig, cw.W, wo);
    t_write = since(tw);
  }
  const double total = since(t0);
  std::fprintf(stderr,
               "bbw rig: stages: read %.2f s, domain %.2f s, boundary %.2f s, solve %.2f s, "
               "embed %.2f s, write %.2f s, total %.2f s\n",
               t_read, t.domain, t.boundary, t.solve, t.embed, t_write, total);
  if (!a.report.empty()) {
    const Domain& D = cw.domain.domain;
    std::vector<std::string> names;  // one weight function per joint group
    for (int q : rig.group_joint) names.push_back(rig.joints[q].name);
    nlohmann::json j =
        report_json(D.V, D.T, cw.domain.handles, cw.bc, a.options, res, std::move(names));
    j["input"] = a.input;
    j["output"] = res.usable() ? a.output : "";
    j["meshing"] = meshing_json(cw.domain.report);
    j["joints"] = joints_json(rig);
    j["joint_mapping_notes"] = rig.notes;
    nlohmann::json ads = nlohmann::json::array();
    for (const Adaptation& x : cw.adaptations)
      ads.push_back({{"kind", x.kind}, {"message", x.message}});
    j["adaptations"] = ads;
    nlohmann::json parts = nlohmann::json::array();
    for (size_t i = 0; i < rig.parts.size(); ++i) {
      const GltfPart& p = rig.parts[i];
      nlohmann::json pj = {{"name", p.name}, {"vertices", p.V.rows()}, {"triangles", p.F.rows()}};
      if (i < cw.part_domain.size()) add_part_domain(pj, cw.part_domain[i]);
      parts.push_back(pj);
    }
    j["parts"] = parts;
    j["influences"] = a.influences;
    j["max_truncation_deviation"] = wr.max_deviation;
    j["max_quantisation"] = wr.max_quantisation;
    j["write_notes"] = wr.notes;
    j["stages"] = {{"read_s", t_read},   {"domain_s", t.domain}, {"boundary_s", t.boundary},
                   {"solve_s", t.solve}, {"embed_s", t.embed},   {"write_s", t_write},
                   {"total_s", total}};
    write_file_atomic(a.report, j.dump(2) + "\n");
  }
  if (!res.ok()) {
    const std::string why = res.shortfall(a.options.accuracy, a.options.tol);
    if (!res.usable()) {
      std::fprintf(stderr, "bbw rig: error: %s; %s not written\n", why.c_str(), a.output.c_str());
      return kNotConverged;
    }
    std::fprintf(stderr, "bbw rig: warning: %s; writing them\n", why.c_str());
  }
  for (const std::string& n : wr.notes) std::fprintf(stderr, "bbw rig: %s\n", n.c_str());
  std::fprintf(stderr, "bbw rig: wrote %s (%d influences per vertex, %ld vertices)\n",
               a.output.c_str(), a.influences, wr.vertices);
  return kOk;
}

int run_bench_rig(const BenchRigArgs& a) {
  namespace fs = std::filesystem;
  const bool gltf = is_gltf(a.input);
  if (!gltf && a.skeleton.empty())
    throw Error(a.input + ": a surface needs a SKELETON (.tgf or .json); a glTF brings its own");
  std::random_device rd;
  const fs::path tmp =
      fs::temp_directory_path() / ("bbw-bench-rig-" + std::to_string(rd()) + std::to_string(rd()));
  fs::create_directories(tmp);
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(p, ec);
    }
  } cleanup{tmp};

  const Clock::time_point t0 = Clock::now();
  GltfRig rig;
  std::vector<SurfacePart> parts;
  Handles H;
  Eigen::VectorXi groups;
  if (gltf) {
    GltfRigOptions ro;
    ro.exclude_joints = a.exclude_joints;
    rig = read_gltf_rig(a.input, ro);
    parts = rig.surface_parts();
    H = rig.handles;
    groups = rig.groups;
  } else {
    const TriMesh m = read_triangle_mesh(a.input);
    H = read_handles(a.skeleton);
    validate_handles(H, a.skeleton);
    parts.push_back({fs::path(a.input).filename().string(), m.V, m.F});
  }
  const double t_read = since(t0);
  const CharacterWeights cw =
      bind_character(parts, H, groups, a.meshing, a.options, false, a.input, false);
  const Clock::time_point tw = Clock::now();
  if (cw.result.ok()) {
    if (gltf) {
      GltfRigWriteOptions wo;
      wo.influences = a.influences;
      write_gltf_rig((tmp / ("out" + ext_lower(a.input))).string(), rig, cw.W, wo);
    } else {
      write_weights((tmp / "weights.dmat").string(), cw.W[0], false);
    }
  }
  const double t_write = since(tw), total = since(t0);
  const CharacterTimings& t = cw.timings;
  long nv = 0;
  for (const SurfacePart& p : parts) nv += p.V.rows();
  std::fprintf(stderr, "bench rig: %s%s%s: %zu parts, %ld vertices, %d weight functions\n",
               a.input.c_str(), gltf ? "" : " + ", gltf ? "" : a.skeleton.c_str(), parts.size(), nv,
               static_cast<int>(cw.W.empty() ? 0 : cw.W[0].cols()));
  std::fprintf(stderr, "bench rig: domain %ld vertices, %ld tets (%s)\n",
               static_cast<long>(cw.domain.domain.V.rows()),
               static_cast<long>(cw.domain.domain.T.rows()), cw.domain.report.method.c_str());
  for (size_t i = 0; i < parts.size() && i < cw.part_domain.size(); ++i)
    std::fprintf(stderr, "bench rig:   part %s: %ld domain vertices, %ld tets, mean edge %.3g\n",
                 parts[i].name.c_str(), cw.part_domain[i].vertices, cw.part_domain[i].tets,
                 cw.part_domain[i].mean_edge);
  std::fprintf(stderr, "bench rig: %s; %zu adaptations\n", cw.result.brief_report().c_str(),
               cw.adaptations.size());
  const std::pair<const char*, double> stages[] = {
      {"read", t_read},   {"domain", t.domain}, {"boundary", t.boundary}, {"solve", t.solve},
      {"embed", t.embed}, {"write", t_write},   {"total", total}};
  for (const auto& [name, s] : stages)
    std::fprintf(
        stderr, "bench rig: %-9s %8.3f s%s\n", name, s,
        std::string(name) == "total"
            ? ""
            : ("  (" + std::to_string(static_cast<int>(100.0 * s / total + 0.5)) + "%)").c_str());
  nlohmann::json j = {{"input", a.input},
                      {"skeleton", a.skeleton},
                      {"parts", parts.size()},
                      {"vertices", nv},
                      {"weight_functions", cw.W.empty() ? 0 : cw.W[0].cols()},
                      {"domain_vertices", cw.domain.domain.V.rows()},
                      {"domain_elements", cw.domain.domain.T.rows()},
                      {"status", to_string(cw.result.status)},
                      {"max_kkt", cw.result.kkt},
                      {"threads", cw.result.threads},
                      {"adaptations", cw.adaptations.size()}};
  for (const auto& [name, s] : stages) j[std::string(name) + "_s"] = s;
  j["part_domain"] = part_domain_json(parts, cw);
  j["embed_fraction"] = total > 0 ? t.embed / total : 0.0;
  if (a.quality && cw.result.ok()) {
    // The same command on a domain of 4x the elements: |dW| at every input vertex.
    MeshingOptions fine = a.meshing;
    if (fine.max_volume > 0.0)
      fine.max_volume /= 4.0;
    else
      fine.target_elements =
          4 * (fine.target_elements > 0 ? fine.target_elements
                                        : static_cast<int>(cw.domain.domain.T.rows()));
    const Clock::time_point tq = Clock::now();
    const CharacterWeights ref =
        bind_character(parts, H, groups, fine, a.options, false, a.input, false);
    const double t_ref = since(tq);
    double sum = 0.0, sum_vmax = 0.0, worst = -1.0;
    long count = 0, rows = 0, over = 0;
    size_t worst_part = 0;
    Eigen::Index worst_v = 0, worst_g = 0;
    // The mean over the weight functions the character path bound (a joint it left at
    // weight 0, e.g. an end marker outside the skin, would only add zeros).
    const Eigen::Index G = cw.W.empty() ? 0 : cw.W[0].cols();
    Eigen::Index bound_functions = 0;
    for (Eigen::Index g = 0; g < G; ++g) {
      bool any = false;
      for (size_t p = 0; p < cw.W.size() && !any; ++p)
        any = cw.W[p].col(g).maxCoeff() > 0.0 || ref.W[p].col(g).maxCoeff() > 0.0;
      bound_functions += any;
    }
    // Per part: the share of its vertices over 0.05 and its largest difference; the worst
    // part is the one with the largest share (then the largest difference).
    std::vector<long> part_over(cw.W.size(), 0);
    std::vector<double> part_max(cw.W.size(), 0.0);
    for (size_t p = 0; p < cw.W.size(); ++p) {
      const Eigen::MatrixXd D = (cw.W[p] - ref.W[p]).cwiseAbs();
      sum += D.sum();
      count += D.rows() * bound_functions;
      for (Eigen::Index v = 0; v < D.rows(); ++v) {
        Eigen::Index g = 0;
        const double m = D.row(v).maxCoeff(&g);
        sum_vmax += m;
        ++rows;
        over += m > 0.05;
        part_over[p] += m > 0.05;
        part_max[p] = std::max(part_max[p], m);
        if (m > worst) worst = m, worst_part = p, worst_v = v, worst_g = g;
      }
    }
    nlohmann::json per_part = nlohmann::json::array();
    size_t bad = 0;
    auto share = [&](size_t p) {
      return static_cast<double>(part_over[p]) /
             static_cast<double>(std::max<Eigen::Index>(1, cw.W[p].rows()));
    };
    for (size_t p = 0; p < cw.W.size(); ++p) {
      per_part.push_back({{"name", parts[p].name},
                          {"vertices", cw.W[p].rows()},
                          {"fraction_over_0_05", share(p)},
                          {"max_dw", part_max[p]}});
      if (share(p) > share(bad) || (share(p) == share(bad) && part_max[p] > part_max[bad])) bad = p;
    }
    const Eigen::Vector3d x = parts[worst_part].V.row(worst_v).transpose();
    std::string func =
        gltf ? "joint '" +
                   rig.joints[static_cast<size_t>(rig.group_joint[static_cast<size_t>(worst_g)])]
                       .name +
                   "'"
             : H.describe(static_cast<int>(worst_g));
    // The nearest joint to the worst vertex (where on the skeleton it is).
    Eigen::Index nearest = 0;
    (H.C.rowwise() - x.transpose()).rowwise().squaredNorm().minCoeff(&nearest);
    const double to_joint = (H.C.row(nearest).transpose() - x).norm();
    const double mean = count > 0 ? sum / static_cast<double>(count) : 0.0;
    const double mean_vmax = rows > 0 ? sum_vmax / static_cast<double>(rows) : 0.0;
    char where[512];
    std::snprintf(where, sizeof where,
                  "%s vertex %ld at (%.3g, %.3g, %.3g), weight of %s, %.3g from the joint at "
                  "(%.3g, %.3g, %.3g)",
                  parts[worst_part].name.c_str(), static_cast<long>(worst_v), x(0), x(1), x(2),
                  func.c_str(), to_joint, H.C(nearest, 0), H.C(nearest, 1), H.C(nearest, 2));
    std::fprintf(stderr,
                 "bench rig: quality against %ld tets (%.1fx, %.1f s): mean |dW| %.4f, mean "
                 "per-vertex max %.4f, %.1f%% of the vertices over 0.05, max %.3f at %s\n",
                 static_cast<long>(ref.domain.domain.T.rows()),
                 static_cast<double>(ref.domain.domain.T.rows()) /
                     static_cast<double>(std::max<Eigen::Index>(1, cw.domain.domain.T.rows())),
                 t_ref, mean, mean_vmax, 100.0 * static_cast<double>(over) / std::max(1L, rows),
                 worst, where);
    if (!cw.W.empty())
      std::fprintf(stderr, "bench rig: worst part %s (%ld vertices): %.1f%% over 0.05, max %.3f\n",
                   parts[bad].name.c_str(), static_cast<long>(cw.W[bad].rows()), 100.0 * share(bad),
                   part_max[bad]);
    j["quality"] = {{"reference_elements", ref.domain.domain.T.rows()},
                    {"reference_s", t_ref},
                    {"mean_abs_dw", mean},
                    {"bound_functions", bound_functions},
                    {"mean_vertex_max_dw", mean_vmax},
                    {"fraction_over_0_05", static_cast<double>(over) / std::max(1L, rows)},
                    {"max_dw", worst},
                    {"max_where", where},
                    {"worst_part", cw.W.empty() ? "" : parts[bad].name},
                    {"parts", per_part}};
  }
  std::printf("%s\n", j.dump().c_str());
  return cw.result.ok() ? kOk : kNotConverged;
}

int run_demo_character(const DemoArgs& a) {
  namespace fs = std::filesystem;
  if (fs::exists(a.out_dir) && !fs::is_directory(a.out_dir))
    throw InvalidInput(a.out_dir + ": exists and is not a folder (demo writes a folder)");
  std::error_code ec;
  fs::create_directories(a.out_dir, ec);
  if (ec) throw InvalidInput(a.out_dir + ": cannot create the folder: " + ec.message());
  const std::string dir = a.out_dir + "/";
  const Character ch = make_character();
  const CharacterGltfReport cr = write_character_gltf(dir + "character.glb", ch);
  std::fprintf(stderr,
               "bbw demo: example 'character': a messy procedural humanoid, %d joints, %d "
               "parts, %ld vertices (%scharacter.glb)\n",
               cr.joints, cr.parts, cr.vertices, dir.c_str());
  RigArgs ra;
  ra.input = dir + "character.glb";
  ra.output = dir + "character_rigged.glb";
  ra.report = dir + "report.json";
  ra.exclude_joints = {"root"};
  ra.options.threads = a.threads;
  const int rc = run_rig(ra);
  if (rc != kOk) return rc;

  // A pose: the left arm raised, the right forearm bent, the head turned, a step.
  const GltfRig rig = read_gltf_rig(ra.output);
  auto joint = [&](const std::string& n) {
    for (size_t j = 0; j < rig.joints.size(); ++j)
      if (rig.joints[j].name == n) return static_cast<int>(j);
    throw InvalidInput("demo: the character has no joint " + n);
  };
  using Q = Eigen::Quaterniond;
  using A = Eigen::AngleAxisd;
  const std::vector<std::pair<int, Q>> rot = {
      {joint("LeftArm"), Q(A(0.8, Eigen::Vector3d::UnitZ()))},
      {joint("RightForeArm"), Q(A(1.2, Eigen::Vector3d::UnitY()))},
      {joint("Head"), Q(A(0.5, Eigen::Vector3d::UnitY()))},
      {joint("Spine1"), Q(A(0.25, Eigen::Vector3d::UnitX()))},
      {joint("LeftUpLeg"), Q(A(-0.6, Eigen::Vector3d::UnitX()))},
      {joint("LeftLeg"), Q(A(0.7, Eigen::Vector3d::UnitX()))},
      {joint("LeftHandIndex1"), Q(A(-0.8, Eigen::Vector3d::UnitZ()))},
      {joint("LeftHandMiddle1"), Q(A(-0.8, Eigen::Vector3d::UnitZ()))}};
  const std::vector<Eigen::Affine3d> T = gltf_skinning_transforms(rig, rot);
  const Pose rest(rig.joints.size(), Eigen::Affine3d::Identity());
  const Eigen::MatrixXd palette = handle_colors(static_cast<int>(rig.joints.size()));
  std::vector<Eigen::MatrixXd> Vs[2];
  std::vector<Eigen::MatrixXd> Cs;
  std::vector<Eigen::MatrixXi> Fs;
  for (const GltfPart& p : rig.parts) {
    // The stored influences as a dense #V by #joints matrix.
    Eigen::MatrixXd W =
        Eigen::MatrixXd::Zero(p.V.rows(), static_cast<Eigen::Index>(rig.joints.size()));
    for (Eigen::Index v = 0; v < p.V.rows(); ++v)
      for (Eigen::Index s = 0; s < p.J.cols(); ++s)
        if (p.J(v, s) >= 0) W(v, p.J(v, s)) += p.W(v, s);
    Vs[0].push_back(p.V);
    Vs[1].push_back(lbs(p.V, W, T, a.threads));
    Cs.push_back(blend_colors(W, palette));
    Fs.push_back(p.F);
  }
  // One mesh of all parts, rest and posed side by side in one view.
  auto concat = [&](const std::vector<Eigen::MatrixXd>& parts, Eigen::MatrixXi* F) {
    Eigen::Index n = 0, nf = 0;
    for (size_t i = 0; i < parts.size(); ++i) n += parts[i].rows(), nf += Fs[i].rows();
    Eigen::MatrixXd out(n, parts[0].cols());
    if (F) F->resize(nf, 3);
    n = nf = 0;
    for (size_t i = 0; i < parts.size(); ++i) {
      out.middleRows(n, parts[i].rows()) = parts[i];
      if (F) F->middleRows(nf, Fs[i].rows()) = Fs[i].array() + static_cast<int>(n);
      n += parts[i].rows();
      nf += Fs[i].rows();
    }
    return out;
  };
  Eigen::MatrixXi F;
  const Eigen::MatrixXd V0 = concat(Vs[0], &F), V1 = concat(Vs[1], nullptr),
                        C = concat(Cs, nullptr);
  const View view = fit_view({V0, V1}, 480, 480);
  const Image im0 = render_colors(V0, F, C, view), im1 = render_colors(V1, F, C, view);
  write_png(dir + "character.png", contact_sheet({im0, im1}, {"rest", "posed"}, 2, false));
  write_obj(dir + "character_posed.obj", V1, F);
  std::printf(
      "wrote %scharacter.glb, %scharacter_rigged.glb, %sreport.json, %scharacter.png, "
      "%scharacter_posed.obj\n",
      dir.c_str(), dir.c_str(), dir.c_str(), dir.c_str(), dir.c_str());
  return kOk;
}

}  // namespace bbw::cli
