// Shared harness of the reader fuzz targets (and of the tests that replay their corpora).
// Readers with an in-memory entry point (io/readers_text.hpp) get the bytes directly;
// readers that only take paths get a scratch file (write_scratch).
// A reader may return or throw bbw::Error (ParseError / InvalidInput / ResourceLimit); any
// other exception, a crash, a leak or undefined behaviour is a finding.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "bbw/boundary_conditions.hpp"
#include "bbw/error.hpp"
#include "bbw/io.hpp"
#include "bbw/mesh.hpp"
#include "io/readers_text.hpp"
#ifdef BBW_FUZZ_POSE
#include "bbw/pose.hpp"
#endif
#ifdef BBW_FUZZ_SHAPES
#include "bbw/meshing.hpp"
#endif

// What a finding does: abort, so libFuzzer saves the input. The regression tests define it
// to throw instead, before including this header.
#ifndef BBW_FUZZ_FINDING
#define BBW_FUZZ_FINDING(message)                             \
  do {                                                        \
    std::fprintf(stderr, "finding: %s\n", (message).c_str()); \
    std::abort();                                             \
  } while (0)
#endif

namespace bbw::fuzz {

// A scratch directory for this process, removed at exit.
inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    // A memory file system when there is one: a write per input on disk is slow.
    const char* tmp = std::getenv("TMPDIR");
    const std::filesystem::path base = tmp && *tmp                                 ? tmp
                                       : std::filesystem::is_directory("/dev/shm") ? "/dev/shm"
                                                                                   : "/tmp";
    std::filesystem::path d = base / ("bbw-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(scratch_dir(), ec);
    });
    return d;
  }();
  return dir;
}

// Writes bytes to scratch_dir()/name and returns the path.
inline std::string write_scratch(const std::string& name, std::string_view bytes) {
  const std::string path = (scratch_dir() / name).string();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) {
    BBW_FUZZ_FINDING("harness: cannot write " + path);
  }
  return path;
}

// Runs fn and returns true when it returned. bbw::Error is an accepted outcome (false), but
// its message must contain `must_name` (the file, when reading; "" for checks that name an
// element or a handle instead); anything else aborts so libFuzzer records the input.
template <class Fn>
bool run_step(const std::string& must_name, Fn&& fn) {
  try {
    fn();
    return true;
  } catch (const bbw::Error& e) {
    if (!must_name.empty() &&
        std::string_view(e.what()).find(must_name) == std::string_view::npos) {
      BBW_FUZZ_FINDING("error message does not name " + must_name + ": " + e.what());
    }
    return false;
  } catch (const std::exception& e) {
    BBW_FUZZ_FINDING(std::string("unexpected exception (not bbw::Error): ") + e.what());
  }
  return false;
}

// The readers run on the bytes in memory (io/readers_text.hpp): `name` stands for the
// file in messages, and every error while reading must name it.

// A domain as the CLI reads it (read_domain, then validate_domain) from a mesh already
// read; returns false when reading failed.
template <class Read>
bool fuzz_domain(const std::string& name, Read&& read) {
  DomainFile f;
  if (!run_step(name, [&] { f = read(); })) return false;
  if (!run_step(name, [&] { validate_domain(f.domain, name); })) return true;
  // Then what the CLI does next: match handles on it (a point at the last vertex, a bone
  // from the first to the middle vertex), which walks a grid over the fuzzed geometry.
  Handles H;
  H.C.resize(3, f.domain.dim());
  H.C.row(0) = f.domain.V.row(f.domain.V.rows() - 1);
  H.C.row(1) = f.domain.V.row(0);
  H.C.row(2) = f.domain.V.row(f.domain.V.rows() / 2);
  H.P.resize(1);
  H.P << 0;
  H.BE.resize(1, 2);
  H.BE << 1, 2;
  run_step("", [&] { (void)boundary_conditions(f.domain.V, f.domain.T, H); });
  return true;
}

inline DomainFile tet_domain(TetMesh m) {
  DomainFile f;
  f.domain.V = m.V;
  f.domain.T = m.T;
  f.tets = std::move(m);
  return f;
}

// A small valid domain to match fuzzed handles against: the unit square (2D, 8 triangles)
// or the unit cube (3D, 6 tets around the diagonal), both with a centre vertex or edge.
inline Domain small_domain(int dim) {
  Domain d;
  if (dim == 2) {
    d.V.resize(5, 2);
    d.V << 0, 0, 1, 0, 1, 1, 0, 1, 0.5, 0.5;
    d.T.resize(4, 3);
    d.T << 0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4;
  } else {
    d.V.resize(8, 3);
    d.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 0, 0, 1, 1, 0, 1, 0, 1, 1, 1, 1, 1;
    d.T.resize(6, 4);
    d.T << 0, 1, 3, 7, 0, 1, 5, 7, 0, 2, 3, 7, 0, 2, 6, 7, 0, 4, 5, 7, 0, 4, 6, 7;
  }
  return d;
}

// Handles as the CLI reads them (read_handles, validate_handles), then matched against a
// small 2D and 3D domain (errors there name a handle, not the file).
template <class Read>
bool fuzz_handles(const std::string& name, Read&& read) {
  Handles H;
  if (!run_step(name, [&] { H = read(); })) return false;
  if (!run_step(name, [&] { validate_handles(H, name); })) return true;
  for (int dim : {2, 3}) {
    Handles Hd;
    if (!run_step("", [&] { Hd = handles_for_dim(H, dim, 0.0); })) continue;
    const Domain d = small_domain(dim);
    run_step("", [&] { (void)boundary_conditions(d.V, d.T, Hd); });
  }
  return true;
}

// The fuzz targets, by name (the folders of fuzz/corpus/ and tests/corpus/): feeds one input
// to that reader; returns whether the reader accepted it. An unknown name is a finding.
inline bool run_target(std::string_view target, std::string_view bytes) {
  for (const char* ext : {"obj", "off", "ply", "stl"}) {
    if (target == ext) {
      const std::string name = std::string("input.") + ext;
      TriMesh m;
      if (!run_step(name, [&] { m = io::read_triangle_mesh(name, bytes); })) return false;
      fuzz_domain(name, [&] { return io::domain_from_triangles(name, m); });
      return true;
    }
  }
  if (target == "medit") {
    return fuzz_domain("input.mesh",
                       [&] { return tet_domain(io::read_medit("input.mesh", bytes)); });
  }
  if (target == "tetgen") {
    // Both files in one input, the .node first, split at the first line "=ele=" (none: the
    // whole input is the .node and the .ele is empty). Errors must name one of them.
    constexpr std::string_view sep = "\n=ele=\n";
    const std::size_t at = bytes.find(sep);
    const bool split = at != std::string_view::npos;
    const std::string_view node = split ? bytes.substr(0, at + 1) : bytes;
    const std::string_view ele = split ? bytes.substr(at + sep.size()) : std::string_view();
    return fuzz_domain("input.", [&] {
      return tet_domain(io::read_tetgen("input.node", node, "input.ele", ele));
    });
  }
  if (target == "tgf")
    return fuzz_handles("input.tgf", [&] { return io::read_tgf("input.tgf", bytes); });
  if (target == "json_handles") {
    return fuzz_handles("input.json", [&] { return io::read_handles_json("input.json", bytes); });
  }
  if (target == "dmat_ascii" || target == "dmat_binary") {
    // The binary target's inputs follow the header line "0 0", so they take the binary path.
    std::string data = target == "dmat_binary" ? "0 0\n" : "";
    data.append(bytes);
    return run_step("input.dmat", [&] { (void)io::read_dmat("input.dmat", data); });
  }
#ifdef BBW_FUZZ_POSE
  // Path-only readers: a scratch file.
  if (target == "bvh") {
    const std::string path = write_scratch("input.bvh", bytes);
    return run_step(path, [&] { (void)read_bvh(path); });
  }
  if (target == "pose") {
    // A 3D rig of two point handles (with a pseudo-edge) and a chain of two bones.
    Handles H;
    H.C.resize(5, 3);
    H.C << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0;
    H.P.resize(2);
    H.P << 0, 1;
    H.BE.resize(2, 2);
    H.BE << 2, 3, 3, 4;
    H.PE.resize(1, 2);
    H.PE << 0, 1;
    H.names = {"a", "b", "upper", "lower"};
    const std::string path = write_scratch("input.json", bytes);
    return run_step(path, [&] { (void)read_pose(path, H); });
  }
#endif
#ifdef BBW_FUZZ_SHAPES
  if (target == "svg" || target == "png") {
    const std::string path = write_scratch("input." + std::string(target), bytes);
    return run_step(path,
                    [&] { (void)(target == "svg" ? read_svg_shape(path) : read_png_shape(path)); });
  }
#endif
  BBW_FUZZ_FINDING("harness: unknown fuzz target " + std::string(target));
  return false;
}

}  // namespace bbw::fuzz
