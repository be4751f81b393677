// bbw-view (also `bbw view`): the interactive viewer. See docs/viewer.md.
//   bbw view [SHAPE [HANDLES [W.dmat]]] [--pose POSE] [--screenshot out.png] [--size WxH]
//            [--script FILE] [--bench] [--make-puppet PREFIX]
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_opengl3.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>

#include "bench.hpp"
#include "puppet.hpp"
#include "script.hpp"
#include "viewer.hpp"

using namespace bbw::view;

namespace {

Viewer* g_viewer = nullptr;  // the one window's viewer, for GLFW's C callbacks

void on_mouse_button(GLFWwindow* w, int button, int action, int mods) {
  double x, y;
  glfwGetCursorPos(w, &x, &y);
  // A release always reaches the viewer (a drag that ends over the panel still ends).
  if (action == GLFW_PRESS && ImGui::GetIO().WantCaptureMouse) return;
  g_viewer->mouse_button(button, action == GLFW_PRESS, mods, x, y);
}
void on_cursor(GLFWwindow*, double x, double y) {
  g_viewer->mouse_move(x, y);
}
void on_scroll(GLFWwindow*, double, double dy) {
  if (!ImGui::GetIO().WantCaptureMouse) g_viewer->scroll(dy);
}
void on_key(GLFWwindow*, int key, int, int action, int) {
  if (!ImGui::GetIO().WantCaptureKeyboard) g_viewer->key(key, action == GLFW_PRESS);
}
void on_drop(GLFWwindow*, int count, const char** paths) {
  for (int i = 0; i < count; ++i) g_viewer->open_any(paths[i]);
}

bool parse_size(const std::string& s, int& w, int& h) {
  return std::sscanf(s.c_str(), "%dx%d", &w, &h) == 2 && w >= 64 && h >= 64 && w <= 8192 &&
         h <= 8192;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bbw view: place handles, compute weights, drag and see the shape deform"};
  std::string shape, handles, weights, pose, shot, script, size = "1280x800", puppet;
  bool bench = false;
  long bench_vertices = 1000000;
  app.add_option("SHAPE", shape,
                 "shape: triangle mesh (.obj .off .ply .stl), tet mesh (.mesh .node .ele), "
                 ".svg, .png, example:NAME, or a scene (.json saved by the viewer)");
  app.add_option("HANDLES", handles, "handles (.tgf or .json)");
  app.add_option("W", weights, "weights (.dmat), one row per vertex of SHAPE");
  app.add_option(
      "--pose", pose,
      "pose: .json, relative bone rotations (.dmat), or a motion: .bvh or a glTF animation "
      "(.glb .gltf; frame 0, play it in the UI)");
  app.add_option("--screenshot", shot, "render one frame to this PNG and exit");
  app.add_option("--size", size, "window size WxH")->capture_default_str();
  app.add_option("--script", script, "run the actions in FILE (docs/viewer.md), then exit");
  app.add_flag("--bench", bench, "time frames on a generated mesh (CPU and GPU skinning)");
  app.add_option("--bench-vertices", bench_vertices, "vertices of the benchmark mesh")
      ->capture_default_str();
  app.add_option("--make-puppet", puppet,
                 "write PREFIX.png (a figure on a transparent background, from the bundled "
                 "gingerbread) and PREFIX.tgf (its handles), and exit");
  CLI11_PARSE(app, argc, argv);
  int width = 0, height = 0;
  if (!parse_size(size, width, height)) {
    std::fprintf(stderr, "bbw view: error: --size %s: expected WxH, e.g. 1280x800\n", size.c_str());
    return 1;
  }
  if (!puppet.empty()) return make_puppet(puppet);

  glfwSetErrorCallback([](int code, const char* what) {
    std::fprintf(stderr, "bbw view: GLFW %d: %s\n", code, what);
  });
  if (!glfwInit()) {
    std::fprintf(stderr,
                 "bbw view: error: cannot open a window (no display? run under xvfb-run)\n");
    return 4;
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_SAMPLES, 4);
  GLFWwindow* window = glfwCreateWindow(width, height, "bbw view", nullptr, nullptr);
  if (!window) {
    std::fprintf(stderr, "bbw view: error: cannot create an OpenGL 3.3 core window\n");
    glfwTerminate();
    return 4;
  }
  glfwMakeContextCurrent(window);
  glfwSwapInterval(shot.empty() && script.empty() && !bench ? 1 : 0);
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;
  ImGui::StyleColorsDark();
  int rc = 0;
  {
    Viewer viewer(window);
    g_viewer = &viewer;
    // Ours first: ImGui's back-end chains to the callbacks installed before it.
    glfwSetMouseButtonCallback(window, on_mouse_button);
    glfwSetCursorPosCallback(window, on_cursor);
    glfwSetScrollCallback(window, on_scroll);
    glfwSetKeyCallback(window, on_key);
    glfwSetDropCallback(window, on_drop);
    ImGui_ImplGlfw_InitForOpenGL(window, true);
    ImGui_ImplOpenGL3_Init("#version 330 core");
    std::fprintf(stderr, "bbw view: %s\n", viewer.scene().renderer().c_str());

    if (bench) {
      rc = run_frame_benchmark(viewer, window, bench_vertices);
    } else {
      bool ok = true;
      if (!shape.empty()) ok = viewer.open(shape, handles, weights);
      if (ok && !pose.empty()) ok = viewer.load_pose(pose);
      if (!script.empty()) {
        rc = run_script(viewer, window, script);
      } else if (!shot.empty()) {
        // One frame (the ImGui layout settles on the second).
        viewer.frame();
        glfwSwapBuffers(window);
        rc = (ok && viewer.screenshot(shot)) ? 0 : 2;
      } else {
        while (!glfwWindowShouldClose(window)) {
          glfwPollEvents();
          viewer.frame();
          glfwSwapBuffers(window);
        }
      }
    }
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    g_viewer = nullptr;
  }
  ImGui::DestroyContext();
  glfwDestroyWindow(window);
  glfwTerminate();
  return rc;
}
