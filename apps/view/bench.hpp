// --bench: frame times on a generated mesh, CPU skinning (the library's lbs) against the
// vertex shader's, printed as lines and a last JSON line.
#pragma once

struct GLFWwindow;

namespace bbw::view {

class Viewer;
int run_frame_benchmark(Viewer& viewer, GLFWwindow* window, long vertices);

}  // namespace bbw::view
