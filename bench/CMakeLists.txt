add_executable(lbm_bench lbm_bench.cpp)
target_link_libraries(lbm_bench PRIVATE yadelbm::lbm yadelbm_warnings)
target_compile_options(lbm_bench PRIVATE -O3)
if(YADELBM_NATIVE)
  target_compile_options(lbm_bench PRIVATE -march=native)  # streaming stores in the triad
endif()

add_executable(psc_bench psc_bench.cpp)
target_link_libraries(psc_bench PRIVATE yadelbm::lbm yadelbm_warnings)
target_compile_options(psc_bench PRIVATE -O3)

add_executable(geometry_bench geometry_bench.cpp)
target_link_libraries(geometry_bench PRIVATE yadelbm::lbm yadelbm_warnings)
target_compile_options(geometry_bench PRIVATE -O3)

# The slabs over MPI ranks against one lattice (YADELBM_MPI): mpirun -np P build/bench/slab_bench
if(YADELBM_MPI)
  add_executable(slab_bench slab_bench.cpp)
  target_link_libraries(slab_bench PRIVATE yadelbm::slab yadelbm_warnings)
  target_compile_options(slab_bench PRIVATE -O3)
endif()
