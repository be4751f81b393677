#include "copyleft/tetgen/tetgen.hpp"

#include <tetgen.h>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <new>
#include <vector>

namespace bbw::tetgen {

namespace {

const char* code_message(int code) {
  switch (code) {
    case 1:
      return "TetGen ran out of memory";
    case 2:
      return "TetGen hit an internal error";
    case 3:
      return "TetGen found a self-intersection in the surface";
    case 4:
      return "TetGen found a very small input feature (nearly coincident vertices or edges)";
    case 5:
      return "TetGen found two very close input facets";
    case 10:
      return "TetGen rejected the input";
    default:
      return "TetGen failed";
  }
}

// TetGen itself, in this process.
TetgenResult run_tetgen(const Eigen::MatrixXd& points, const Eigen::MatrixXi& faces,
                        const std::string& switches) {
  TetgenResult res;
  tetgenio in, out;
  in.firstnumber = 0;
  in.numberofpoints = static_cast<int>(points.rows());
  // tetgenio's destructor releases these with delete[].
  in.pointlist = new REAL[3 * points.rows()];
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    for (int c = 0; c < 3; ++c) in.pointlist[3 * i + c] = points(i, c);
  in.numberoffacets = static_cast<int>(faces.rows());
  if (faces.rows() > 0) {
    in.facetlist = new tetgenio::facet[faces.rows()];
    for (Eigen::Index f = 0; f < faces.rows(); ++f) {
      tetgenio::facet& fa = in.facetlist[f];
      fa.numberofpolygons = 1;
      fa.polygonlist = new tetgenio::polygon[1];
      fa.numberofholes = 0;
      fa.holelist = nullptr;
      tetgenio::polygon& p = fa.polygonlist[0];
      p.numberofvertices = 3;
      p.vertexlist = new int[3];
      for (int c = 0; c < 3; ++c) p.vertexlist[c] = faces(f, c);
    }
  }
  std::vector<char> sw(switches.begin(), switches.end());
  sw.push_back('z');
  sw.push_back('\0');
  try {
    ::tetrahedralize(sw.data(), &in, &out);
  } catch (int code) {
    res.code = code == 0 ? 2 : code;
    res.message = code_message(res.code);
    return res;
  } catch (const std::bad_alloc&) {
    res.code = 1;
    res.message = code_message(1);
    return res;
  }
  if (out.numberoftetrahedra <= 0 || out.numberofcorners < 4) {
    res.code = 10;
    res.message = "TetGen produced no tetrahedra";
    return res;
  }
  res.V.resize(out.numberofpoints, 3);
  for (int i = 0; i < out.numberofpoints; ++i)
    for (int c = 0; c < 3; ++c) res.V(i, c) = out.pointlist[3 * i + c];
  res.T.resize(out.numberoftetrahedra, 4);
  const int nc = out.numberofcorners;  // 10 with second-order output; corners come first
  for (int t = 0; t < out.numberoftetrahedra; ++t)
    for (int c = 0; c < 4; ++c) res.T(t, c) = out.tetrahedronlist[nc * t + c] - out.firstnumber;
  return res;
}

bool write_all(int fd, const void* data, size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= static_cast<size_t>(w);
  }
  return true;
}

bool read_all(int fd, void* data, size_t n) {
  char* p = static_cast<char*>(data);
  while (n > 0) {
    const ssize_t r = ::read(fd, p, n);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    p += r;
    n -= static_cast<size_t>(r);
  }
  return true;
}

}  // namespace

// TetGen 1.5 frees its memory twice on its own error paths (terminatetetgen, then the mesh's
// destructor) and crashes, e.g. on a self-intersecting surface; it can also print. So it
// runs in a child process with its output discarded, and the mesh comes back through a pipe.
TetgenResult tetrahedralize(const Eigen::MatrixXd& points, const Eigen::MatrixXi& faces,
                            const std::string& switches) {
  int fd[2];
  if (::pipe(fd) != 0) return run_tetgen(points, faces, switches);
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fd[0]);
    ::close(fd[1]);
    return run_tetgen(points, faces, switches);
  }
  if (pid == 0) {
    ::close(fd[0]);
    const int null = ::open("/dev/null", O_WRONLY);
    if (null >= 0) {
      ::dup2(null, STDOUT_FILENO);
      ::dup2(null, STDERR_FILENO);
    }
    const TetgenResult r = run_tetgen(points, faces, switches);
    const long head[3] = {r.code, static_cast<long>(r.V.rows()), static_cast<long>(r.T.rows())};
    bool ok = write_all(fd[1], head, sizeof head);
    if (ok && r.code == 0)
      ok = write_all(fd[1], r.V.data(), sizeof(double) * static_cast<size_t>(r.V.size())) &&
           write_all(fd[1], r.T.data(), sizeof(int) * static_cast<size_t>(r.T.size()));
    ::close(fd[1]);
    ::_exit(ok ? 0 : 1);
  }
  ::close(fd[1]);
  TetgenResult res;
  long head[3] = {0, 0, 0};
  bool ok = read_all(fd[0], head, sizeof head);
  if (ok && head[0] == 0) {
    res.V.resize(head[1], 3);
    res.T.resize(head[2], 4);
    ok = read_all(fd[0], res.V.data(), sizeof(double) * static_cast<size_t>(res.V.size())) &&
         read_all(fd[0], res.T.data(), sizeof(int) * static_cast<size_t>(res.T.size()));
  }
  ::close(fd[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!ok) {
    res = TetgenResult{};
    res.code = 2;
    res.message = WIFSIGNALED(status) ? std::string("TetGen crashed (signal ") +
                                            std::to_string(WTERMSIG(status)) + ")"
                                      : std::string("TetGen failed");
    return res;
  }
  res.code = static_cast<int>(head[0]);
  if (res.code != 0) {
    res.V.resize(0, 3);
    res.T.resize(0, 4);
    res.message = code_message(res.code);
  }
  return res;
}

}  // namespace bbw::tetgen
