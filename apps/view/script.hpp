// --script FILE: a list of viewer actions, one a line, run through the viewer's own input
// and UI methods (docs/viewer.md lists them). Returns the exit code: 0, or 2 at the first
// action that fails (the line and the viewer's error are printed).
#pragma once

#include <string>

struct GLFWwindow;

namespace bbw::view {

class Viewer;
int run_script(Viewer& viewer, GLFWwindow* window, const std::string& path);

}  // namespace bbw::view
