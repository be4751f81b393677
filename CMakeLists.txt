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
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig REQUIRED)
find_library(OPENBLAS_LIBRARY NAMES openblas REQUIRED)
find_path(STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb REQUIRED)

# -Wno-restrict: GCC 12 false positive on std::string concatenation (GCC bug 105329).
set(BBW_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter -Wno-restrict)

# Core library: mesh, io, fem, qp, weights, render. No global state, no printing.
file(GLOB BBW_CORE_SOURCES CONFIGURE_DEPENDS src/*/*.cpp)
add_library(bbw_core STATIC ${BBW_CORE_SOURCES})
target_include_directories(bbw_core PUBLIC include PRIVATE src ${CHOLMOD_INCLUDE_DIR} ${STB_INCLUDE_DIR})
target_link_libraries(bbw_core PUBLIC Eigen3::Eigen Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json ${CHOLMOD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY} ${OPENBLAS_LIBRARY} ${CMAKE_DL_LIBS})
target_compile_options(bbw_core PRIVATE ${BBW_WARNINGS})

# The command line.
file(GLOB BBW_CLI_SOURCES CONFIGURE_DEPENDS apps/bbw/*.cpp)
add_executable(bbw ${BBW_CLI_SOURCES})
target_link_libraries(bbw PRIVATE bbw_core CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(bbw PRIVATE ${BBW_WARNINGS})

if(BBW_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB BBW_TEST_SOURCES CONFIGURE_DEPENDS tests/*/*.cpp)
  add_executable(bbw_tests ${BBW_TEST_SOURCES})
  target_include_directories(bbw_tests PRIVATE src tests)
  target_link_libraries(bbw_tests PRIVATE bbw_core GTest::gtest_main nlohmann_json::nlohmann_json)
  target_compile_options(bbw_tests PRIVATE ${BBW_WARNINGS})
  target_compile_definitions(bbw_tests PRIVATE
    BBW_SHARED_DATA="${CMAKE_CURRENT_SOURCE_DIR}/../shared/data"
    BBW_CLI="$<TARGET_FILE:bbw>")
  add_dependencies(bbw_tests bbw)
  # Heavy cases (real meshes, the armadillo) are tests named Heavy*; the sanitizer
  # build skips them (see scripts/test.sh).
  gtest_discover_tests(bbw_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 1800)
endif()
