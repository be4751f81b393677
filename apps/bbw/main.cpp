// bbw: bounded biharmonic weights from the command line.
#include <unistd.h>
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <map>
#include <new>

#include "bbw/error.hpp"
#include "bbw/examples.hpp"
#include "cli_common.hpp"
#include "commands.hpp"
#include "huge_pages.hpp"
#include "resources.hpp"

using namespace bbw;
using namespace bbw::cli;

namespace {

// Help groups: the options a user decides come first (CLI11's "Options"), then what
// meshing a shape takes, then the solver's tuning knobs.
const char* const kMeshing = "Meshing (when the input is a shape to mesh)";
const char* const kAdvanced = "Advanced (the solver's tuning knobs; defaults chosen per mesh)";

// Solver options shared by `weights` and `bench weights`; `max_memory` is parsed after
// the command line (its default is the machine's available memory).
void add_solver_options(CLI::App* app, BbwOptions& opt, std::string& normalize,
                        std::string& max_memory) {
  app->add_option("--normalize", normalize, "partition of unity: divide | none | constraint")
      ->check(CLI::IsMember({"divide", "none", "constraint"}))
      ->capture_default_str();
  app->add_option("--accuracy", opt.accuracy,
                  "certified bound on max |W - W*| of the weights returned (after divide): each "
                  "handle stops once it holds "
                  "(0: off; docs/certificate.md)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app->add_option("--tol", opt.tol, "accepted KKT relative residual (0: off)")
      ->capture_default_str();
  app->add_option("--max-iter", opt.max_iter, "active-set iterations per handle")
      ->capture_default_str()
      ->group(kAdvanced);
  app->add_option("--threads", opt.threads, "worker threads (0: all cores)")->capture_default_str();
  app->add_option("--admm", opt.admm_iterations,
                  "ADMM iterations predicting the active sets (0: start from the unconstrained "
                  "solution)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str()
      ->group(kAdvanced);
  app->add_option("--admm-tol", opt.admm_tol,
                  "a handle leaves ADMM once max |x - z| is below this (0: 1e-7 on tets, 1e-5 on "
                  "triangles)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str()
      ->group(kAdvanced);
  app->add_option(
         "--admm-layout", opt.admm_layout,
         "groups (handles in batches, a worker each; the exact phase beside the last ones) "
         "| one (one batch of all handles)")
      ->transform(CLI::CheckedTransformer(
          std::map<std::string, BbwOptions::AdmmLayout>{
              {"one", BbwOptions::AdmmLayout::one_loop},
              {"groups", BbwOptions::AdmmLayout::thread_groups}},
          CLI::ignore_case))
      ->group(kAdvanced);
  app->add_option("--admm-rho-scale", opt.admm_rho_scale,
                  "ADMM penalty: this times the mean diagonal of Q_ff (0: 3e-3, less on tet "
                  "meshes over 8,000 free vertices)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str()
      ->group(kAdvanced);
  app->add_flag("--tight-bound", opt.tight_bounds,
                "certify every handle whose bound is above 1e-5 through a few exact steps, "
                "bringing the bound near the true error (up to 5 factorisations a handle)")
      ->group(kAdvanced);
  app->add_option("--local-rings", opt.local_rings,
                  "exact phase: iterations whose changes lie within this many rings of a small "
                  "region solve on it alone (0: every iteration on the whole free set)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str()
      ->group(kAdvanced);
  app->add_option("--max-memory", max_memory,
                  "refuse, before factorising, a solve estimated to need more memory than this "
                  "(e.g. 8G; 0: no limit; default: the memory available now)");
  app->add_option("--time-limit", opt.time_limit,
                  "stop after this many seconds (0: none); weights certified within 1/255 are "
                  "written with a warning, else exit 3")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

// The --max-memory value in bytes: as given, or what the machine has available.
double resolve_max_memory(const std::string& s) {
  return s.empty() ? available_memory() : parse_bytes(s);
}

void add_meshing_options(CLI::App* app, MeshingOptions& m, const char* group = kMeshing) {
  app->add_option("--min-angle", m.min_angle, "2D: smallest triangle angle in degrees")
      ->check(CLI::Range(0.0, 33.0))
      ->capture_default_str()
      ->group(group);
  app->add_option("--max-area", m.max_area, "2D: largest triangle area (0: from --elements)")
      ->check(CLI::NonNegativeNumber)
      ->group(group);
  app->add_option("--max-volume", m.max_volume, "3D: largest tet volume (0: from --elements)")
      ->check(CLI::NonNegativeNumber)
      ->group(group);
  app->add_option("--elements", m.target_elements,
                  "wanted element count (0: 5,000 triangles in 2D, 50,000 tets in 3D)")
      ->check(CLI::NonNegativeNumber)
      ->group(group);
  app->add_option("--radius-edge", m.radius_edge, "3D: TetGen's quality bound (q)")
      ->check(CLI::Range(1.0, 10.0))
      ->capture_default_str()
      ->group(group);
  app->add_flag("--robust", m.force_robust,
                "3D: always take the winding-number path (tetrahedralise the points, keep the "
                "tets inside)")
      ->group(group);
}

}  // namespace

int main(int argc, char** argv) {
  // `bbw view ...` is the viewer, bbw-view beside this binary (apps/view).
  if (argc > 1 && std::string(argv[1]) == "view") {
    std::error_code ec;
    const std::string viewer =
        (std::filesystem::read_symlink("/proc/self/exe", ec).parent_path() / "bbw-view").string();
    argv[1] = const_cast<char*>(viewer.c_str());
    execv(viewer.c_str(), argv + 1);
    std::fprintf(stderr, "bbw: error: cannot run the viewer %s\n", viewer.c_str());
    return kResources;
  }
  restart_with_huge_pages(argv);
  CLI::App app{"bbw: bounded biharmonic weights for real-time deformation"};
  app.footer(
      "Start with `bbw demo`; `bbw COMMAND --help` shows a command's inputs, outputs and "
      "options. Reference: docs/cli.md");
  app.require_subcommand(1);

  WeightsArgs wa;
  std::string w_normalize = "divide";
  CLI::App* weights = app.add_subcommand(
      "weights",
      "weights of a mesh or shape and its handles: DOMAIN HANDLES -> W (.dmat or .csv), one "
      "row per vertex, one column per handle (points, then bones)");
  weights->footer(
      "Examples:\n"
      "  bbw weights hand.mesh hand.tgf -o W.dmat --report report.json\n"
      "  bbw weights arm.obj arm.tgf -o W.dmat      (a surface: meshed first, rows = its "
      "vertices)\n"
      "  bbw weights puppet.svg puppet.json -o W.dmat --domain-out puppet.obj\n"
      "Exit codes: 0 ok, 2 bad input, 3 not certified (nothing written), 4 over memory, "
      "130 interrupted. Reference: docs/cli.md");
  weights
      ->add_option("DOMAIN", wa.domain,
                   "tet mesh (.mesh, .node/.ele) or planar triangle mesh, used as it is; or a "
                   "shape to mesh first: triangle surface, .svg, .png")
      ->required();
  weights->add_option("HANDLES", wa.handles, "handles (.tgf or .json)")->required();
  weights->add_option("-o,--output", wa.output, "weights file (.dmat or .csv)")->required();
  weights->add_flag("--binary", wa.binary, "binary .dmat");
  weights
      ->add_option("--domain-out", wa.domain_out,
                   "when DOMAIN is meshed: save the domain (.mesh 3D, .obj 2D)")
      ->group(kMeshing);
  weights
      ->add_flag("--remesh", wa.remesh,
                 "mesh a planar triangle mesh's outline instead of using the mesh as it is")
      ->group(kMeshing);
  add_meshing_options(weights, wa.meshing);
  weights
      ->add_flag("--strict", wa.strict,
                 "3D surfaces: refuse instead of adapting (flipped or floating parts, joints "
                 "outside the skin, duplicate vertices, ...)")
      ->group(kMeshing);
  weights->add_option("--report", wa.report, "write a JSON report (sizes, statuses, KKT, timings)");
  std::string w_max_memory;
  add_solver_options(weights, wa.options, w_normalize, w_max_memory);

  MeshArgs ma;
  CLI::App* mesh = app.add_subcommand(
      "mesh",
      "mesh a shape (3D surface, SVG, PNG, planar mesh) with its handles embedded: SHAPE "
      "HANDLES -> domain (.mesh or .obj), without solving");
  mesh->footer(
      "Example:\n"
      "  bbw mesh arm.obj arm.tgf -o arm.mesh --elements 100000 --report mesh.json\n"
      "Reference: docs/cli.md, docs/meshing.md");
  mesh->add_option("SHAPE", ma.shape, "triangle surface (.obj .off .ply .stl), .svg, .png")
      ->required();
  mesh->add_option("HANDLES", ma.handles, "handles (.tgf or .json)")->required();
  mesh->add_option("-o,--output", ma.output, "domain (.mesh for 3D, .obj for 2D)")->required();
  mesh->add_option("--report", ma.report, "write a JSON report (method, reason, sizes, time)");
  add_meshing_options(mesh, ma.meshing, "Meshing");

  DemoArgs da;
  std::vector<std::string> demo_examples = example_names();
  demo_examples.push_back("character");  // make_character (cmd_rig.cpp)
  CLI::App* demo = app.add_subcommand(
      "demo",
      "a bundled example's weights and its shape posed by them -> a folder of pictures "
      "(PNG), meshes (OBJ) and a glTF animation");
  demo->footer(
      "Writes into the folder: weights.dmat, report.json, weights.png (one map per handle), "
      "deform.png (rest and posed), posed_<pose>.obj, animation.glb (rigs with bones).\n"
      "Example:\n"
      "  bbw demo -o out/demo --example gingerbread");
  demo->add_option("-o,--output", da.out_dir, "output folder")->capture_default_str();
  demo->add_option("--example", da.example, "example name")
      ->check(CLI::IsMember(demo_examples))
      ->capture_default_str();
  demo->add_option("--threads", da.threads, "worker threads (0: all cores)");

  CLI::App* bench = app.add_subcommand("bench", "benchmarks");
  bench->require_subcommand(1);
  BenchWeightsArgs ba;
  std::string b_normalize = "none";
  CLI::App* bench_w = bench->add_subcommand(
      "weights",
      "time the full BBW solve against the unconstrained solve: DOMAIN HANDLES -> timings "
      "(last line: JSON)");
  bench_w->footer(
      "Example:\n"
      "  bbw bench weights hand.mesh hand.tgf --repeat 3\n"
      "Reference: docs/performance.md");
  bench_w->add_option("DOMAIN", ba.domain, "tet mesh or planar triangle mesh")->required();
  bench_w->add_option("HANDLES", ba.handles, "handles (.tgf or .json)")->required();
  bench_w->add_option("--repeat", ba.repeat, "runs (the best time of each is kept)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  std::string b_max_memory;
  add_solver_options(bench_w, ba.options, b_normalize, b_max_memory);

  DeformArgs dfa;
  CLI::App* deform = app.add_subcommand(
      "deform",
      "pose a shape by its weights (LBS or DQS): SHAPE W HANDLES and a pose -> posed mesh "
      "(.obj)");
  deform->footer(
      "Examples:\n"
      "  bbw deform arm.obj W.dmat arm.tgf --pose bend.json -o posed.obj\n"
      "  bbw deform hand.mesh W.dmat hand.tgf --pose walk.bvh -o posed_%04d.obj\n"
      "  bbw deform rigged.glb --pose joints.json -o posed.obj   (its stored influences)\n"
      "Pose files: docs/pose-files.md. Reference: docs/cli.md");
  deform
      ->add_option("SHAPE", dfa.shape,
                   "triangle mesh, tet mesh (.mesh, .node/.ele), or rigged glTF (.glb/.gltf)")
      ->required();
  deform->add_option("W", dfa.weights, "weights (.dmat), #vertices x #handles (not for a .glb)");
  deform->add_option("HANDLES", dfa.handles, "handles (.tgf or .json) (not for a .glb)");
  deform
      ->add_option("--pose", dfa.pose,
                   "pose file (.json), relative bone rotations (.dmat) or motion (.bvh)")
      ->required();
  deform
      ->add_option("-o,--output", dfa.output,
                   "posed mesh (.obj); for a .bvh a pattern, e.g. posed_%04d.obj")
      ->required();
  deform->add_flag("--dqs", dfa.dqs, "dual quaternion skinning (rigid transforms only)");
  deform
      ->add_option("--influences", dfa.influences,
                   "keep K influences per vertex (continuous top-k); default all")
      ->check(CLI::PositiveNumber);
  deform->add_option("--threads", dfa.threads, "worker threads (0: all cores)");

  BenchPoseArgs bpa;
  CLI::App* bench_p = bench->add_subcommand(
      "pose",
      "time LBS and DQS (4 influences) on a generated mesh (and the hand of --data) "
      "against a memory-streaming baseline -> timings (last line: JSON)");
  bench_p->footer(
      "Example:\n"
      "  bbw bench pose --repeat 15 --threads 2 --data ../shared/data\n"
      "Reference: docs/performance.md");
  bench_p->add_option("--vertices", bpa.vertices, "vertices of the generated mesh")
      ->capture_default_str();
  bench_p->add_option("--handles", bpa.handles, "handles of the generated mesh")
      ->capture_default_str();
  bench_p->add_option("--repeat", bpa.repeat, "runs (the best time of each is kept)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  bench_p->add_option("--threads", bpa.threads, "worker threads (0: all cores)");
  bench_p->add_option("--data", bpa.data, "shared data folder, for the hand ('' skips it)")
      ->capture_default_str();
  bench_p->add_option("--hand-weights", bpa.hand_weights,
                      "the hand's weights (.dmat); computed with bbw when not given");

  ExportArgs ea;
  CLI::App* exp = app.add_subcommand(
      "export",
      "a glTF 2.0 skinned mesh: SHAPE W HANDLES -> rig.glb or rig.gltf (skeleton, skin, "
      "optionally an animation)");
  exp->footer(
      "Example:\n"
      "  bbw export arm.obj W.dmat arm.tgf -o arm.glb --animation walk.bvh\n"
      "Layout: docs/formats.md. Reference: docs/cli.md");
  exp->add_option("SHAPE", ea.shape, "triangle mesh, or tet mesh (its boundary is exported)")
      ->required();
  exp->add_option("WEIGHTS", ea.weights, "weights (.dmat), one row per vertex of SHAPE")
      ->required();
  exp->add_option("HANDLES", ea.handles, "handles (.tgf or .json)")->required();
  exp->add_option("-o,--output", ea.output, "rig.glb or rig.gltf")->required();
  exp->add_option("--influences", ea.influences, "influences per vertex: 4 or 8")
      ->capture_default_str();
  exp->add_option("--weight-bits", ea.weight_bits, "stored weights: 8 or 16 bit")
      ->capture_default_str();
  exp->add_flag("--bin", ea.side_bin, ".gltf: write the buffer to a side .bin file");
  exp->add_option("--animation", ea.animation,
                  "a BVH motion, or pose .dmat files (relative bone rotations)");
  exp->add_option("--frame-time", ea.frame_time, "seconds between poses (pose files)")
      ->capture_default_str();

  // `bbw rig` and `bbw bench rig` (apps/bbw/cmd_rig.cpp, docs/gltf-rig.md).
  RigArgs ra;
  std::string r_normalize = "divide", r_max_memory;
  CLI::App* rig = app.add_subcommand(
      "rig",
      "rigged glTF in, rigged glTF out: IN.glb|IN.gltf -> OUT.glb|OUT.gltf with BBW "
      "skin weights (only JOINTS_n/WEIGHTS_n change)");
  rig->footer(
      "Joints map to weight functions as glTF skinning moves vertices (docs/gltf-rig.md).\n"
      "Example:\n"
      "  bbw rig character.glb -o rigged.glb --exclude-joints root --report r.json");
  rig->add_option("IN", ra.input, "rigged glTF (.glb or .gltf) with a skin")->required();
  rig->add_option("-o,--output", ra.output, "OUT.glb or OUT.gltf")->required();
  rig->add_option("--influences", ra.influences, "influences per vertex: 4 or 8")
      ->check(CLI::IsMember({4, 8}))
      ->capture_default_str();
  rig->add_option("--exclude-joints", ra.exclude_joints,
                  "joints that must not deform (weight 0): names or glob patterns, e.g. root "
                  "'IK_*'");
  rig->add_option("--report", ra.report, "write a JSON report (joints, adaptations, stages)");
  add_meshing_options(rig, ra.meshing);
  rig->add_flag("--strict", ra.strict,
                "refuse instead of adapting (unbound joints, flipped or floating parts, ...)")
      ->group(kMeshing);
  add_solver_options(rig, ra.options, r_normalize, r_max_memory);

  BenchRigArgs bra;
  std::string br_normalize = "divide", br_max_memory;
  CLI::App* bench_r = bench->add_subcommand(
      "rig",
      "time the whole rig command per stage (read, domain, boundary, solve, embed, "
      "write): INPUT [SKELETON] -> timings (last line: JSON)");
  bench_r->footer(
      "INPUT is a rigged glTF, or a surface (.obj .ply .off .stl) with a SKELETON "
      "(.tgf/.json).\nExample:\n  bbw bench rig ../shared/data/rigs/arm.obj "
      "../shared/data/rigs/arm.tgf");
  bench_r->add_option("INPUT", bra.input, "rigged glTF, or a triangle surface")->required();
  bench_r->add_option("SKELETON", bra.skeleton, "handles (.tgf or .json) for a surface");
  bench_r->add_option("--influences", bra.influences, "glTF: influences per vertex: 4 or 8")
      ->check(CLI::IsMember({4, 8}))
      ->capture_default_str();
  bench_r->add_option("--exclude-joints", bra.exclude_joints, "glTF: joints with weight 0");
  bench_r->add_flag("--quality", bra.quality,
                    "also weigh on a domain of 4x the elements: mean and max |dW| at the vertices");
  add_meshing_options(bench_r, bra.meshing);
  add_solver_options(bench_r, bra.options, br_normalize, br_max_memory);

  app.add_subcommand("view",
                     "the interactive viewer: bbw view [SHAPE [HANDLES [W]]] (see "
                     "docs/viewer.md; bbw view --help)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kOk : kUsage;
  }

  install_interrupt_handler();
  try {
    if (*weights) {
      wa.options.normalize = parse_normalize(w_normalize);
      wa.options.max_memory = resolve_max_memory(w_max_memory);
      return run_weights(wa);
    }
    if (*demo) return run_demo(da);
    if (*rig) {
      ra.options.normalize = parse_normalize(r_normalize);
      ra.options.max_memory = resolve_max_memory(r_max_memory);
      return run_rig(ra);
    }
    if (*bench_r) {
      bra.options.normalize = parse_normalize(br_normalize);
      bra.options.max_memory = resolve_max_memory(br_max_memory);
      return run_bench_rig(bra);
    }
    if (*mesh) return run_mesh(ma);
    if (*exp) return run_export(ea);
    if (*deform) return run_deform(dfa);
    if (*bench_p) return run_bench_pose(bpa);
    if (*bench_w) {
      ba.options.normalize = parse_normalize(b_normalize);
      ba.options.max_memory = resolve_max_memory(b_max_memory);
      return run_bench_weights(ba);
    }
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "bbw: error: out of memory\n");
    return kResources;
  } catch (const ResourceLimit& e) {
    std::fprintf(stderr, "bbw: error: %s\n", e.what());
    return kResources;
  } catch (const Cancelled& e) {
    std::fprintf(stderr, "bbw: %s\n", e.what());
    return interrupted() ? kInterrupted : kNotConverged;
  } catch (const Error& e) {
    std::fprintf(stderr, "bbw: error: %s\n", e.what());
    return kBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bbw: internal error: %s\n", e.what());
    return kResources;
  }
  return kUsage;
}
