cmake_minimum_required(VERSION 3.20)
project(bbw VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(BBW_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(BBW_BUILD_TESTS "Build the tests" ON)

if(BBW_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(TinyGLTF REQUIRED)
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig REQUIRED)
find_library(OPENBLAS_LIBRARY NAMES openblas REQUIRED)
find_path(STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb REQUIRED)

# -Wno-restrict: GCC 12 false positive on std::string concatenation (GCC bug 105329).
set(BBW_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  list(APPEND BBW_WARNINGS -Wno-restrict)  # clang has no such warning
endif()

# Core library: mesh, io, fem, qp, weights, render. No global state, no printing.
file(GLOB BBW_CORE_SOURCES CONFIGURE_DEPENDS src/*/*.cpp)
list(FILTER BBW_CORE_SOURCES EXCLUDE REGEX "/src/(meshing|copyleft|character)/")
add_library(bbw_core STATIC ${BBW_CORE_SOURCES})
target_include_directories(bbw_core PUBLIC include PRIVATE src ${CHOLMOD_INCLUDE_DIR} ${STB_INCLUDE_DIR})
target_link_libraries(bbw_core PUBLIC Eigen3::Eigen Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json TinyGLTF::TinyGLTF ${CHOLMOD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY} ${OPENBLAS_LIBRARY} ${CMAKE_DL_LIBS})
target_compile_options(bbw_core PRIVATE ${BBW_WARNINGS})

# Copyleft back-ends, each behind one function in its own target (licences in README):
# bbw_cdt2 wraps CGAL's 2D constrained Delaunay triangulation and Mesh_2 refinement (GPL-3.0+),
# bbw_tetgen wraps TetGen (AGPL-3.0).
find_package(CGAL REQUIRED)
find_library(TETGEN_LIBRARY tet REQUIRED)
find_path(TETGEN_INCLUDE_DIR tetgen.h REQUIRED)
file(GLOB BBW_CDT2_SOURCES CONFIGURE_DEPENDS src/copyleft/cdt2/*.cpp)
file(GLOB BBW_TETGEN_SOURCES CONFIGURE_DEPENDS src/copyleft/tetgen/*.cpp)
file(GLOB BBW_MESHING_SOURCES CONFIGURE_DEPENDS src/meshing/*.cpp src/character/*.cpp)
set(BBW_MESHING_TARGETS)
if(BBW_CDT2_SOURCES)
  add_library(bbw_cdt2 STATIC ${BBW_CDT2_SOURCES})
  target_include_directories(bbw_cdt2 PUBLIC src)
  target_link_libraries(bbw_cdt2 PUBLIC Eigen3::Eigen PRIVATE CGAL::CGAL)
  target_compile_options(bbw_cdt2 PRIVATE ${BBW_WARNINGS})
  list(APPEND BBW_MESHING_TARGETS bbw_cdt2)
endif()
if(BBW_TETGEN_SOURCES)
  add_library(bbw_tetgen STATIC ${BBW_TETGEN_SOURCES})
  target_include_directories(bbw_tetgen PUBLIC src PRIVATE ${TETGEN_INCLUDE_DIR})
  target_compile_definitions(bbw_tetgen PRIVATE TETLIBRARY)
  target_link_libraries(bbw_tetgen PUBLIC Eigen3::Eigen PRIVATE ${TETGEN_LIBRARY})
  target_compile_options(bbw_tetgen PRIVATE ${BBW_WARNINGS})
  list(APPEND BBW_MESHING_TARGETS bbw_tetgen)
endif()
# Meshing (shapes, PSLGs, winding numbers, embedding) on top of the core and the back-ends.
if(BBW_MESHING_SOURCES)
  add_library(bbw_meshing STATIC ${BBW_MESHING_SOURCES})
  target_include_directories(bbw_meshing PUBLIC include PRIVATE src ${STB_INCLUDE_DIR})
  target_link_libraries(bbw_meshing PUBLIC bbw_core PRIVATE ${BBW_MESHING_TARGETS} nlohmann_json::nlohmann_json)
  target_compile_options(bbw_meshing PRIVATE ${BBW_WARNINGS})
  set(BBW_MESHING_TARGETS bbw_meshing)
endif()

# The command line.
file(GLOB BBW_CLI_SOURCES CONFIGURE_DEPENDS apps/bbw/*.cpp)
add_executable(bbw ${BBW_CLI_SOURCES})
target_link_libraries(bbw PRIVATE bbw_core ${BBW_MESHING_TARGETS} CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(bbw PRIVATE ${BBW_WARNINGS})

# The viewer `bbw-view` (apps/view, docs/viewer.md): GLFW, OpenGL 3.3 core and Dear ImGui
# (Debian's libimgui-dev ships the GLFW and OpenGL 3 back-ends in libimgui.a). `bbw view`
# runs it from beside the bbw binary.
find_package(OpenGL REQUIRED COMPONENTS OpenGL)
find_library(GLFW_LIBRARY glfw REQUIRED)
find_library(IMGUI_LIBRARY imgui REQUIRED)
find_library(STB_LIBRARY stb REQUIRED)
find_path(IMGUI_INCLUDE_DIR imgui.h PATH_SUFFIXES imgui REQUIRED)
file(GLOB BBW_VIEW_SOURCES CONFIGURE_DEPENDS apps/view/*.cpp)
add_executable(bbw-view ${BBW_VIEW_SOURCES})
target_include_directories(bbw-view PRIVATE ${IMGUI_INCLUDE_DIR} ${IMGUI_INCLUDE_DIR}/backends ${STB_INCLUDE_DIR})
target_link_libraries(bbw-view PRIVATE bbw_core ${BBW_MESHING_TARGETS} CLI11::CLI11
  nlohmann_json::nlohmann_json ${IMGUI_LIBRARY} ${STB_LIBRARY} ${GLFW_LIBRARY} OpenGL::OpenGL
  ${CMAKE_DL_LIBS})
target_compile_options(bbw-view PRIVATE ${BBW_WARNINGS})
add_dependencies(bbw bbw-view)

# Benchmarks of the solver's kernels (Google Benchmark; bench/bench_solve.cpp says what each
# measures). `bbw bench weights` times the whole solve.
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(bbw_bench bench/bench_solve.cpp)
  target_include_directories(bbw_bench PRIVATE src)
  target_link_libraries(bbw_bench PRIVATE bbw_core benchmark::benchmark)
  target_compile_options(bbw_bench PRIVATE ${BBW_WARNINGS})
  target_compile_definitions(bbw_bench PRIVATE
    BBW_SHARED_DATA="${CMAKE_CURRENT_SOURCE_DIR}/../shared/data")
endif()

if(BBW_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB BBW_TEST_SOURCES CONFIGURE_DEPENDS tests/*/*.cpp)
  add_executable(bbw_tests ${BBW_TEST_SOURCES})
  target_include_directories(bbw_tests PRIVATE src tests)
  target_link_libraries(bbw_tests PRIVATE bbw_core ${BBW_MESHING_TARGETS} GTest::gtest_main nlohmann_json::nlohmann_json)
  target_compile_options(bbw_tests PRIVATE ${BBW_WARNINGS})
  target_compile_definitions(bbw_tests PRIVATE
    BBW_SHARED_DATA="${CMAKE_CURRENT_SOURCE_DIR}/../shared/data"
    BBW_CLI="$<TARGET_FILE:bbw>")
  add_dependencies(bbw_tests bbw)
  # The viewer's tests (tests/view) run bbw-view under xvfb-run.
  target_compile_definitions(bbw_tests PRIVATE BBW_VIEW="$<TARGET_FILE:bbw-view>")
  target_include_directories(bbw_tests PRIVATE ${STB_INCLUDE_DIR})
  target_link_libraries(bbw_tests PRIVATE ${STB_LIBRARY})
  # Heavy cases (real meshes, the armadillo) are tests named Heavy*; the sanitizer
  # build skips them (see scripts/test.sh).
  gtest_discover_tests(bbw_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 1800)
  # The benchmark runs (briefly, on a bundled example) and its solves check out; its
  # timings are not tested.
  if(TARGET bbw_bench)
    add_test(NAME BenchSolveChecksOut COMMAND bbw_bench --example bar --benchmark_min_time=0.001)
  endif()
endif()

# The Python module and the Blender add-on (python/bbw.cmake); not in the sanitizer build.
if(NOT BBW_SANITIZE)
  include(python/bbw.cmake)
endif()

option(BBW_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
if(BBW_FUZZ AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/CMakeLists.txt)
  add_subdirectory(fuzz)
endif()
