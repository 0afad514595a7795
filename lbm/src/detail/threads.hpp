// OpenMP's thread queries, and their values without OpenMP (one thread).
#pragma once

#ifdef _OPENMP
#include <omp.h>
#endif

namespace lbm::detail {

inline int max_threads() {
#ifdef _OPENMP
    return omp_get_max_threads();
#else
    return 1;
#endif
}
inline int thread_num() {
#ifdef _OPENMP
    return omp_get_thread_num();
#else
    return 0;
#endif
}
inline int team_size() {
#ifdef _OPENMP
    return omp_get_num_threads();
#else
    return 1;
#endif
}

}  // namespace lbm::detail
