#include "script.hpp"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <vector>

#include "viewer.hpp"

namespace bbw::view {

namespace {

void one_frame(Viewer& v, GLFWwindow* w) {
  glfwPollEvents();
  v.frame();
  glfwSwapBuffers(w);
}

bool on_off(const std::string& s, bool& out) {
  if (s == "on") return out = true, true;
  if (s == "off") return out = false, true;
  return false;
}

// Presses the left button at a, moves to b in steps (a frame each), releases.
void drag(Viewer& v, GLFWwindow* w, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
          int mods = 0) {
  v.mouse_move(a.x(), a.y());
  v.mouse_button(GLFW_MOUSE_BUTTON_LEFT, true, mods, a.x(), a.y());
  const int steps = 10;
  for (int s = 1; s <= steps; ++s) {
    const Eigen::Vector2d p = a + (b - a) * (double(s) / steps);
    v.mouse_move(p.x(), p.y());
    one_frame(v, w);
  }
  v.mouse_button(GLFW_MOUSE_BUTTON_LEFT, false, mods, b.x(), b.y());
}

}  // namespace

int run_script(Viewer& v, GLFWwindow* w, const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    std::fprintf(stderr, "bbw view: error: %s: cannot open the script\n", path.c_str());
    return 2;
  }
  one_frame(v, w);
  std::string line;
  int ln = 0;
  while (std::getline(in, line)) {
    ++ln;
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream ss(line);
    std::vector<std::string> t;
    for (std::string s; ss >> s;) t.push_back(s);
    if (t.empty()) continue;
    const std::string& a = t[0];
    auto num = [&](std::size_t i) { return i < t.size() ? std::stod(t[i]) : 0.0; };
    auto bad = [&](const std::string& why) {
      std::fprintf(stderr, "bbw view: error: %s:%d: %s: %s\n", path.c_str(), ln, a.c_str(),
                   why.c_str());
      return 2;
    };
    v.clear_error();
    bool ok = true;
    try {
      if (a == "open" && t.size() >= 2) {
        ok = v.open(t[1], t.size() > 2 ? t[2] : "", t.size() > 3 ? t[3] : "");
      } else if ((a == "handles" || a == "weights" || a == "pose") && t.size() == 2) {
        ok = a == "handles"   ? v.load_handles(t[1])
             : a == "weights" ? v.load_weights(t[1])
                              : v.load_pose(t[1]);
      } else if (a == "save-handles" && t.size() == 2) {
        ok = v.save_handles(t[1]);
      } else if (a == "save-weights" && t.size() == 2) {
        ok = v.save_weights(t[1]);
      } else if (a == "save-scene" && (t.size() == 2 || (t.size() == 3 && t[2] == "embed"))) {
        ok = v.save_scene(t[1], t.size() == 3);
      } else if (a == "scene" && t.size() == 2) {
        ok = v.load_scene(t[1]);
      } else if (a == "export-obj" && t.size() == 2) {
        ok = v.export_obj(t[1]);
      } else if (a == "export-gltf" && t.size() == 2) {
        ok = v.export_gltf(t[1]);
      } else if (a == "rename" && t.size() >= 3) {
        std::string name = t[2];
        for (std::size_t k = 3; k < t.size(); ++k) name += " " + t[k];
        ok = v.rename(std::stoi(t[1]), name);
      } else if (a == "depth" && t.size() == 3) {
        ok = v.set_depth(std::stoi(t[1]), num(2));
      } else if (a == "frame" && t.size() == 2) {
        ok = v.set_motion_frame(std::stoi(t[1]));
      } else if ((a == "play" || a == "pause") && t.size() == 1) {
        if (v.playing != (a == "play")) v.toggle_play();
      } else if (a == "tool" && t.size() == 2) {
        const std::string& n = t[1];
        if (n == "select")
          v.tool = Tool::select;
        else if (n == "point")
          v.tool = Tool::add_point;
        else if (n == "bone")
          v.tool = Tool::add_bone;
        else if (n == "cage")
          v.tool = Tool::add_cage;
        else
          return bad("expected select, point, bone or cage");
        v.key(GLFW_KEY_ENTER, true);  // a tool starts with no chain or cage open
      } else if ((a == "click" || a == "click-at") && t.size() >= 3) {
        Eigen::Vector2d p(num(1), num(2));
        if (a == "click-at") p = v.screen_of(Eigen::Vector3d(num(1), num(2), num(3)));
        drag(v, w, p, p);
      } else if (a == "drag-from" && t.size() == 5) {
        drag(v, w, {num(1), num(2)}, {num(3), num(4)});
      } else if (a == "drag-world" && t.size() == 7) {
        drag(v, w, v.screen_of({num(1), num(2), num(3)}), v.screen_of({num(4), num(5), num(6)}));
      } else if ((a == "drag" || a == "rotate" || a == "scale") && t.size() == 4) {
        const int j = std::stoi(t[1]);
        if (j < 0 || j >= v.handles().num_weights()) return bad("no handle " + t[1]);
        const auto s = v.handle_screen(j);
        // A bone is taken near its child joint, so the drag turns it about its parent.
        const Eigen::Vector2d p = s.size() == 1 ? s[0] : s[0] + 0.8 * (s[1] - s[0]);
        drag(v, w, p, p + Eigen::Vector2d(num(2), num(3)),
             a == "rotate"  ? kModShift
             : a == "scale" ? kModCtrl
                            : 0);
      } else if (a == "key" && t.size() == 2) {
        const std::string& k = t[1];
        const int code = k == "delete"   ? GLFW_KEY_DELETE
                         : k == "space"  ? GLFW_KEY_SPACE
                         : k == "left"   ? GLFW_KEY_LEFT
                         : k == "right"  ? GLFW_KEY_RIGHT
                         : k == "enter"  ? GLFW_KEY_ENTER
                         : k == "escape" ? GLFW_KEY_ESCAPE
                         : k == "tab"    ? GLFW_KEY_TAB
                         : k.size() == 1 ? std::toupper(static_cast<unsigned char>(k[0]))
                                         : -1;
        if (code < 0) return bad("unknown key " + k);
        v.key(code, true);
      } else if (a == "select" && t.size() == 2) {
        v.select(std::stoi(t[1]));
      } else if (a == "compute" || a == "compute-start" || a == "wait") {
        if (a != "wait") v.start_compute();
        // The window keeps drawing while the worker runs.
        while (a != "compute-start" && v.computing()) one_frame(v, w);
        ok = v.last_error().empty();
      } else if (a == "cancel") {
        v.cancel_compute();
      } else if (a == "colour" && t.size() == 2) {
        if (t[1] == "shape")
          v.colour = ColourMode::plain;
        else if (t[1] == "weight")
          v.colour = ColourMode::weight;
        else if (t[1] == "blend")
          v.colour = ColourMode::blend;
        else
          return bad("expected shape, weight or blend");
      } else if (a == "skinning" && t.size() == 2) {
        if (t[1] != "lbs" && t[1] != "dqs") return bad("expected lbs or dqs");
        v.skinning = t[1] == "dqs" ? Skinning::dqs : Skinning::lbs;
        v.reset_pose_cache();
      } else if ((a == "wireframe" || a == "gpu" || a == "auto-rotations" || a == "panel") &&
                 t.size() == 2) {
        bool b = false;
        if (!on_off(t[1], b)) return bad("expected on or off");
        if (a == "wireframe")
          v.wireframe = b;
        else if (a == "gpu")
          v.gpu = b;
        else if (a == "auto-rotations")
          v.pseudo_edges = b;
        else
          v.show_panel = b;
        v.reset_pose_cache();
      } else if (a == "view" && t.size() == 3) {
        v.orbit(num(1) * M_PI / 180.0, num(2) * M_PI / 180.0);
      } else if (a == "reset-pose") {
        v.reset_pose();
      } else if (a == "fit") {
        v.fit_view();
      } else if (a == "frames" && t.size() == 2) {
        for (int f = 0; f < std::stoi(t[1]); ++f) one_frame(v, w);
      } else if (a == "screenshot" && t.size() == 2) {
        one_frame(v, w);  // the UI's layout settles
        ok = v.screenshot(t[1]);
        glfwSwapBuffers(w);
        if (ok) std::printf("wrote %s\n", t[1].c_str());
      } else {
        return bad("unknown action or wrong number of arguments");
      }
    } catch (const std::exception& ex) {
      return bad(ex.what());
    }
    if (!ok || !v.last_error().empty())
      return bad(v.last_error().empty() ? "failed" : v.last_error());
    one_frame(v, w);
  }
  return 0;
}

}  // namespace bbw::view
