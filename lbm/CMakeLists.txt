add_library(yadelbm_lbm
  src/config.cpp
  src/units.cpp
  src/vtk.cpp
  src/lattice.cpp
  src/psc.cpp
  src/boundary/links.cpp
  src/detail/memory.cpp
)
add_library(yadelbm::lbm ALIAS yadelbm_lbm)
target_include_directories(yadelbm_lbm PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(yadelbm_lbm PRIVATE yadelbm_warnings)
if(YADELBM_OPENMP)
  find_package(OpenMP REQUIRED)
  target_link_libraries(yadelbm_lbm PUBLIC OpenMP::OpenMP_CXX)
endif()
if(YADELBM_NATIVE)
  target_compile_options(yadelbm_lbm PRIVATE -march=native)
endif()
target_compile_options(yadelbm_lbm PRIVATE $<$<CONFIG:Release>:-O3>)
# The core reads no errno of the math functions: without it, loops with a square root vectorise
# (the table build's fractions; the results are the same).
target_compile_options(yadelbm_lbm PRIVATE -fno-math-errno)

# The lattice in slabs over MPI ranks (lbm/slab.hpp): Debian's Open MPI, with -DYADELBM_MPI=ON.
if(YADELBM_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  add_library(yadelbm_slab src/slab.cpp)
  add_library(yadelbm::slab ALIAS yadelbm_slab)
  target_link_libraries(yadelbm_slab PUBLIC yadelbm_lbm MPI::MPI_CXX PRIVATE yadelbm_warnings)
endif()
