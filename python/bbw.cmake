# The Python module `bbw` (python/) and the Blender add-on zip (blender/), with their tests.
# Included from the top-level CMakeLists.txt outside the sanitizer build (an ASan runtime
# cannot be loaded into a Python interpreter that was not started with it).
#
# Debian's interpreter by default (/usr/bin/python3: its numpy and pytest, and the Python
# Debian's Blender runs on, so the same extension loads in both); -DPython3_EXECUTABLE=...
# picks another.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
if(Python3_FOUND)
  find_package(pybind11 CONFIG QUIET)
endif()
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(STATUS "bbw: pybind11 or Python 3 not found: the Python module and the Blender add-on "
                 "are not built (scripts/deps.sh installs them)")
  return()
endif()

# The static libraries end up in a shared object: position-independent code, without
# semantic interposition so calls inside the library are still inlined as before.
foreach(t bbw_core bbw_meshing bbw_cdt2 bbw_tetgen)
  if(TARGET ${t})
    set_target_properties(${t} PROPERTIES POSITION_INDEPENDENT_CODE ON)
    target_compile_options(${t} PRIVATE -fno-semantic-interposition)
  endif()
endforeach()

set(BBW_PY_DIR ${CMAKE_BINARY_DIR}/python)
file(GLOB BBW_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/src/*.cpp)
# NO_EXTRAS: no link-time optimisation (it only lengthens the build of a thin layer).
pybind11_add_module(_bbw NO_EXTRAS ${BBW_PY_SOURCES})
target_link_libraries(_bbw PRIVATE bbw_core ${BBW_MESHING_TARGETS})
target_compile_options(_bbw PRIVATE ${BBW_WARNINGS})
file(GLOB BBW_CHARACTER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/character/*.cpp)
if(BBW_CHARACTER_SOURCES)
  target_compile_definitions(_bbw PRIVATE BBW_PY_CHARACTER)
endif()
set_target_properties(_bbw PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${BBW_PY_DIR}/bbw)
configure_file(python/bbw/__init__.py ${BBW_PY_DIR}/bbw/__init__.py COPYONLY)

# `cmake --install`: the package into Python's site directory under the prefix (Debian's
# interpreter reads /usr/local/lib/python3.X/dist-packages).
if(EXISTS /etc/debian_version)
  set(_bbw_site dist-packages)
else()
  set(_bbw_site site-packages)
endif()
set(BBW_PYTHON_INSTALL_DIR
    "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/${_bbw_site}"
    CACHE STRING "where `cmake --install` puts the bbw Python package (relative to the prefix)")
install(TARGETS _bbw LIBRARY DESTINATION ${BBW_PYTHON_INSTALL_DIR}/bbw)
install(FILES python/bbw/__init__.py DESTINATION ${BBW_PYTHON_INSTALL_DIR}/bbw)

# The Blender add-on as a zip for Edit > Preferences > Add-ons > Install: the add-on
# package bbw_blender with the compiled module inside it (bbw_blender/bbw/).
file(GLOB BBW_ADDON_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/blender/bbw_blender/*.py)
if(BBW_ADDON_FILES)
set(BBW_ADDON_STAGE ${CMAKE_BINARY_DIR}/blender)
set(BBW_ADDON_ZIP ${CMAKE_BINARY_DIR}/bbw_blender.zip)
add_custom_command(
  OUTPUT ${BBW_ADDON_ZIP}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${BBW_ADDON_STAGE}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${BBW_ADDON_STAGE}/bbw_blender/bbw
  COMMAND ${CMAKE_COMMAND} -E copy ${BBW_ADDON_FILES} ${BBW_ADDON_STAGE}/bbw_blender/
  COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:_bbw> ${BBW_PY_DIR}/bbw/__init__.py
          ${BBW_ADDON_STAGE}/bbw_blender/bbw/
  COMMAND ${CMAKE_COMMAND} -E chdir ${BBW_ADDON_STAGE} ${CMAKE_COMMAND} -E tar cf
          ${BBW_ADDON_ZIP} --format=zip bbw_blender
  DEPENDS _bbw ${BBW_ADDON_FILES} ${BBW_PY_DIR}/bbw/__init__.py
  COMMENT "Packing the Blender add-on ${BBW_ADDON_ZIP}")
# The same add-on as a Blender 4.2+ extension: blender_manifest.toml at the zip's root,
# next to __init__.py (no enclosing folder), the module in bbw/.
set(BBW_EXTENSION_STAGE ${CMAKE_BINARY_DIR}/blender-extension)
set(BBW_EXTENSION_ZIP ${CMAKE_BINARY_DIR}/bbw_blender_extension.zip)
set(BBW_MANIFEST ${CMAKE_CURRENT_SOURCE_DIR}/blender/bbw_blender/blender_manifest.toml)
set(_bbw_ext_names)
foreach(f ${BBW_ADDON_FILES})
  get_filename_component(n ${f} NAME)
  list(APPEND _bbw_ext_names ${n})
endforeach()
add_custom_command(
  OUTPUT ${BBW_EXTENSION_ZIP}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${BBW_EXTENSION_STAGE}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${BBW_EXTENSION_STAGE}/bbw
  COMMAND ${CMAKE_COMMAND} -E copy ${BBW_ADDON_FILES} ${BBW_MANIFEST} ${BBW_EXTENSION_STAGE}/
  COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:_bbw> ${BBW_PY_DIR}/bbw/__init__.py
          ${BBW_EXTENSION_STAGE}/bbw/
  COMMAND ${CMAKE_COMMAND} -E rm -f ${BBW_EXTENSION_ZIP}
  COMMAND ${CMAKE_COMMAND} -E chdir ${BBW_EXTENSION_STAGE} ${CMAKE_COMMAND} -E tar cf
          ${BBW_EXTENSION_ZIP} --format=zip blender_manifest.toml ${_bbw_ext_names} bbw
  DEPENDS _bbw ${BBW_ADDON_FILES} ${BBW_MANIFEST} ${BBW_PY_DIR}/bbw/__init__.py
  COMMENT "Packing the Blender extension ${BBW_EXTENSION_ZIP}")
add_custom_target(bbw_blender_zip ALL DEPENDS ${BBW_ADDON_ZIP} ${BBW_EXTENSION_ZIP})
endif()

if(BBW_BUILD_TESTS)
  set(BBW_PY_TEST_ENV
      "PYTHONPATH=${BBW_PY_DIR}" "BBW_CLI=$<TARGET_FILE:bbw>"
      "BBW_SHARED_DATA=${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" "PYTHONDONTWRITEBYTECODE=1"
      "BBW_ADDON_ZIP=${BBW_ADDON_ZIP}" "BBW_EXTENSION_ZIP=${BBW_EXTENSION_ZIP}")
  # -p no:cacheprovider: nothing written into the source tree.
  add_test(NAME Python.module
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/tests/python)
  set_tests_properties(Python.module PROPERTIES ENVIRONMENT "${BBW_PY_TEST_ENV}" TIMEOUT 600)
  find_program(BLENDER_EXECUTABLE blender)
  if(BLENDER_EXECUTABLE AND BBW_ADDON_FILES)
    file(GLOB BBW_BLENDER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/blender/test_*.py)
    foreach(t ${BBW_BLENDER_TESTS})
      get_filename_component(n ${t} NAME_WE)
      add_test(NAME Blender.${n}
               COMMAND ${BLENDER_EXECUTABLE} -b --factory-startup --python-exit-code 1
                       --python ${t})
      set_tests_properties(Blender.${n} PROPERTIES
        ENVIRONMENT "${BBW_PY_TEST_ENV};BBW_ADDON_ZIP=${BBW_ADDON_ZIP};BLENDER_USER_SCRIPTS=${CMAKE_BINARY_DIR}/blender-user-scripts"
        TIMEOUT 600)
    endforeach()
  else()
    message(STATUS "bbw: blender not found: the add-on's tests are not registered")
  endif()
endif()
