find_package(GTest REQUIRED)
include(GoogleTest)

add_library(yadelbm_validation STATIC validation/cases.cpp)
target_include_directories(yadelbm_validation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(yadelbm_validation PUBLIC yadelbm::lbm PRIVATE yadelbm_warnings)

add_executable(lbm_validate validation/validate_main.cpp)
target_link_libraries(lbm_validate PRIVATE yadelbm_validation yadelbm_warnings)

foreach(t units vtk lattice validation psc psc_collision in_place analysis)
  add_executable(test_${t} test_${t}.cpp)
  target_link_libraries(test_${t} PRIVATE yadelbm::lbm yadelbm_validation GTest::gtest_main
    yadelbm_warnings)
  gtest_discover_tests(test_${t} TEST_PREFIX "${t}." DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2")
endforeach()
# The lattice in slabs over MPI ranks against one lattice (YADELBM_MPI): 1 to 4 ranks, more ranks
# than cores allowed, as root too (the CI machine runs as root); waiting ranks and threads yield
# the cores (with more ranks and threads than cores, spinning made each step wait for a time slice).
if(YADELBM_MPI)
  add_executable(test_slab test_slab.cpp)
  target_link_libraries(test_slab PRIVATE yadelbm::slab GTest::gtest yadelbm_warnings)
  foreach(np 1 2 3 4)
    add_test(NAME mpi.slab_np${np}
      COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} --oversubscribe --bind-to none
        ${MPIEXEC_PREFLAGS} $<TARGET_FILE:test_slab> ${MPIEXEC_POSTFLAGS})
    set_tests_properties(mpi.slab_np${np} PROPERTIES TIMEOUT 120
      ENVIRONMENT "OMP_NUM_THREADS=2;OMP_WAIT_POLICY=PASSIVE;OMPI_MCA_mpi_yield_when_idle=1;OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
  endforeach()
  if(YADELBM_PYTHON)
    foreach(np 2 3)
      add_test(NAME mpi.python_np${np}
        COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} --oversubscribe --bind-to none
          ${MPIEXEC_PREFLAGS} ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/python_mpi/test_slab.py)
      set_tests_properties(mpi.python_np${np} PROPERTIES TIMEOUT 120
        ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;OMP_NUM_THREADS=2;OMP_WAIT_POLICY=PASSIVE;OMPI_MCA_mpi_yield_when_idle=1;OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
    endforeach()
    # LBMEngine(slabs=True): YADE on rank 0, the lattice alone on the others (python3 -m yadelbm.slab)
    find_program(YADE_EXECUTABLE yade)
    if(YADE_EXECUTABLE)
      foreach(serving 2 3)
        math(EXPR np "${serving} + 1")
        add_test(NAME mpi.yade_np${np}
          COMMAND ${MPIEXEC_EXECUTABLE} --oversubscribe --bind-to none
            ${MPIEXEC_NUMPROC_FLAG} 1 ${YADE_EXECUTABLE} -j1 -n -x ${CMAKE_CURRENT_SOURCE_DIR}/yade_mpi/test_slab_engine.py :
            ${MPIEXEC_NUMPROC_FLAG} ${serving} ${Python3_EXECUTABLE} -m yadelbm.slab)
        set_tests_properties(mpi.yade_np${np} PROPERTIES TIMEOUT 300
          ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;OMP_NUM_THREADS=1;OMP_WAIT_POLICY=PASSIVE;OMPI_MCA_mpi_yield_when_idle=1;OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
      endforeach()
    endif()
  endif()
endif()
# The detachment indicators are compiled into their test directly (no library of their own).
target_sources(test_analysis PRIVATE ${CMAKE_SOURCE_DIR}/pkg/src/analysis.cpp)
target_include_directories(test_analysis PRIVATE ${CMAKE_SOURCE_DIR}/pkg/src)

if(YADELBM_PYTHON)
  add_test(NAME python.core
    COMMAND ${Python3_EXECUTABLE} -m unittest discover -s ${CMAKE_CURRENT_SOURCE_DIR}/python -v)
  set_tests_properties(python.core PROPERTIES
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;OMP_NUM_THREADS=2")
endif()

# YADE-level tests, run headless inside YADE's own interpreter.
find_program(YADE_EXECUTABLE yade)
if(YADELBM_PYTHON AND YADE_EXECUTABLE)
  # scenes: the components of yadelbm.scenes; example_cyclic: scripts/examples/cyclic_after_erosion.py.
  foreach(t engine settling detachment hard_cases scenes example_cyclic faults battery)
    add_test(NAME yade.${t}
      COMMAND ${YADE_EXECUTABLE} -n -x ${CMAKE_CURRENT_SOURCE_DIR}/yade/test_${t}.py)
    set_tests_properties(yade.${t} PROPERTIES TIMEOUT 1200
      ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python:${CMAKE_SOURCE_DIR}/scripts;OMP_NUM_THREADS=2")
  endforeach()
  # Suffusion scenes, detachment analyzers and yade-batch at the tiny scale (starts YADE itself).
  add_test(NAME yade.suffusion
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/yade/test_suffusion.py ${CMAKE_BINARY_DIR}/python)
  set_tests_properties(yade.suffusion PROPERTIES TIMEOUT 1500 ENVIRONMENT "OMP_NUM_THREADS=2")
  # Checkpoint, SIGKILL and bitwise restart (starts YADE itself).
  add_test(NAME yade.checkpoint
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/yade/test_checkpoint.py ${CMAKE_BINARY_DIR}/python)
  set_tests_properties(yade.checkpoint PROPERTIES TIMEOUT 600 ENVIRONMENT "OMP_NUM_THREADS=2")
endif()
