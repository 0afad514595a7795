add_executable(lbm_bench lbm_bench.cpp)
target_link_libraries(lbm_bench PRIVATE yadelbm::lbm yadelbm_warnings)
target_compile_options(lbm_bench PRIVATE -O3)
