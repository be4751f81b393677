# libFuzzer targets, one per reader, built with ASan + UBSan (scripts/fuzz.sh builds and runs
# them). Configure with CC=clang CXX=clang++ -DBBW_FUZZ=ON; only the fuzz_* targets and the
# reader sources they need are instrumented.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "BBW_FUZZ needs clang: configure with CC=clang CXX=clang++")
endif()

# -O1 -gline-tables-only: fast to build, symbolised stacks (the last -O given wins).
set(BBW_FUZZ_FLAGS -O1 -gline-tables-only -fsanitize=address,undefined -fno-sanitize-recover=all
  -fno-omit-frame-pointer)

# The readers and the checks behind them (mesh validation, handle matching), instrumented
# for coverage; nothing from the solver.
file(GLOB BBW_FUZZ_LIB_SOURCES CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/src/io/*.cpp ${PROJECT_SOURCE_DIR}/src/mesh/*.cpp
  ${PROJECT_SOURCE_DIR}/src/fem/*.cpp ${PROJECT_SOURCE_DIR}/src/weights/boundary_conditions.cpp)
# Readers of the pose and meshing modules, when they exist: BVH and pose files
# (src/pose/), SVG and PNG shapes (src/meshing/shape2d*.cpp).
set(BBW_FUZZ_EXTRA_TARGETS)
file(GLOB BBW_FUZZ_POSE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/pose/*.cpp)
file(GLOB BBW_FUZZ_SHAPE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/meshing/shape2d*.cpp)
if(BBW_FUZZ_POSE_SOURCES)
  list(APPEND BBW_FUZZ_LIB_SOURCES ${BBW_FUZZ_POSE_SOURCES})
  list(APPEND BBW_FUZZ_EXTRA_TARGETS bvh pose)
endif()
if(BBW_FUZZ_SHAPE_SOURCES)
  list(APPEND BBW_FUZZ_LIB_SOURCES ${BBW_FUZZ_SHAPE_SOURCES})
  list(APPEND BBW_FUZZ_EXTRA_TARGETS svg png)
endif()
# The harness (fuzz_common.hpp) is compiled once; each target only names its reader.
list(APPEND BBW_FUZZ_LIB_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_harness.cpp)
add_library(bbw_fuzz_io STATIC ${BBW_FUZZ_LIB_SOURCES})
target_include_directories(bbw_fuzz_io PUBLIC ${PROJECT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR}
  PRIVATE ${PROJECT_SOURCE_DIR}/src ${STB_INCLUDE_DIR})
target_link_libraries(bbw_fuzz_io PUBLIC Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(bbw_fuzz_io PUBLIC ${BBW_FUZZ_FLAGS} PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(bbw_fuzz_io PUBLIC -fsanitize=address,undefined)
if(BBW_FUZZ_POSE_SOURCES)
  target_compile_definitions(bbw_fuzz_io PRIVATE BBW_FUZZ_POSE)
endif()
if(BBW_FUZZ_SHAPE_SOURCES)
  target_compile_definitions(bbw_fuzz_io PRIVATE BBW_FUZZ_SHAPES)
endif()

set(BBW_FUZZ_TARGETS obj off ply stl medit tetgen tgf json_handles dmat_ascii dmat_binary
  ${BBW_FUZZ_EXTRA_TARGETS})
foreach(t ${BBW_FUZZ_TARGETS})
  add_executable(fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE bbw_fuzz_io)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()
set(BBW_FUZZ_ALL)
foreach(t ${BBW_FUZZ_TARGETS})
  list(APPEND BBW_FUZZ_ALL fuzz_${t})
endforeach()
add_custom_target(fuzz_all DEPENDS ${BBW_FUZZ_ALL})
