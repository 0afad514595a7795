# Python binding of the lattice Boltzmann core: the extension module yadelbm._core and the
# pure-Python package around it, assembled under ${CMAKE_BINARY_DIR}/python/yadelbm so that
# PYTHONPATH=<build>/python makes `import yadelbm` work without installing anything.

# The module must be built for the interpreter that will import it. On this project that is
# Debian's /usr/bin/python3 (the one with numpy and pybind11-dev), not whatever python3 comes
# first on PATH. It is a cache entry so that the rest of the project (e.g. the Python tests
# registered in tests/) sees the same interpreter.
if(NOT DEFINED Python3_EXECUTABLE)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH
    "Python interpreter the yadelbm module is built for")
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter Development)
find_package(pybind11 CONFIG REQUIRED)

# A pybind11 extension module of the yadelbm package, placed in build/python/yadelbm.
# NO_EXTRAS: no link-time optimisation (it would only cover the binding, since the core library
# is built without it, and GCC's lto-wrapper warns about serial LTRANS jobs) and no stripping.
# The pybind11 and Python headers are third-party code: included as system headers so the
# project's strict warnings (and -Werror) apply to the project's sources only.
function(yadelbm_python_module target output)
  pybind11_add_module(${target} NO_EXTRAS ${ARGN})
  set_target_properties(${target} PROPERTIES
    OUTPUT_NAME ${output}
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/yadelbm)
  # Multi-config generators append the configuration to LIBRARY_OUTPUT_DIRECTORY; keep one place.
  foreach(config IN LISTS CMAKE_CONFIGURATION_TYPES)
    string(TOUPPER ${config} config_upper)
    set_target_properties(${target} PROPERTIES
      LIBRARY_OUTPUT_DIRECTORY_${config_upper} ${CMAKE_BINARY_DIR}/python/yadelbm)
  endforeach()
  target_include_directories(${target} SYSTEM PRIVATE ${pybind11_INCLUDE_DIRS} ${Python3_INCLUDE_DIRS})
  target_link_libraries(${target} PRIVATE yadelbm_warnings)
endfunction()

yadelbm_python_module(yadelbm_core _core src/module.cpp src/convert.cpp src/bind_errors.cpp
  src/bind_threads.cpp src/bind_d3q19.cpp src/bind_lattice.cpp src/bind_fields.cpp
  src/bind_particles.cpp src/bind_units.cpp)
target_link_libraries(yadelbm_core PRIVATE yadelbm::lbm)

# Copy the pure-Python sources next to the extension on every build, so that edits to
# pkg/yadelbm/*.py show up in the build tree without re-running CMake.
add_custom_target(yadelbm_python_sources ALL
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/python/yadelbm
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/yadelbm
          ${CMAKE_BINARY_DIR}/python/yadelbm
  COMMENT "Copying the yadelbm Python package into ${CMAKE_BINARY_DIR}/python/yadelbm"
  VERBATIM)
add_dependencies(yadelbm_core yadelbm_python_sources)

# The detachment indicators (Eqs. 13-16) as a second extension module, yadelbm._analysis: plain
# C++ (src/analysis.cpp, no Python or YADE headers) plus its binding, next to _core.
yadelbm_python_module(yadelbm_analysis _analysis src/analysis_module.cpp src/analysis.cpp)
# The number formatter of the messages is the core's header (lbm/format.hpp); nothing is linked.
target_include_directories(yadelbm_analysis PRIVATE ${CMAKE_SOURCE_DIR}/lbm/include)
if(YADELBM_OPENMP)
  find_package(OpenMP REQUIRED)
  target_link_libraries(yadelbm_analysis PRIVATE OpenMP::OpenMP_CXX)
endif()
target_compile_options(yadelbm_analysis PRIVATE $<$<CONFIG:Release>:-O3>)
add_dependencies(yadelbm_analysis yadelbm_python_sources)

# The lattice in slabs over MPI ranks from Python (yadelbm._slab, used by yadelbm.slab; with
# YADELBM_MPI): the configuration, the spheres and the diagnostics as for yadelbm.Lattice.
if(YADELBM_MPI)
  yadelbm_python_module(yadelbm_slab_module _slab src/slab_module.cpp src/convert.cpp src/bind_lattice.cpp src/bind_fields.cpp
    src/bind_particles.cpp)
  target_link_libraries(yadelbm_slab_module PRIVATE yadelbm::slab)
  add_dependencies(yadelbm_slab_module yadelbm_python_sources)
endif()
