#include "pliant/fem/blas_threads.h"

#include <dlfcn.h>

namespace pliant::fem {

int BlasThreads() {
  using GetThreads = int (*)();
  if (void* f = dlsym(RTLD_DEFAULT, "openblas_get_num_threads"))
    return reinterpret_cast<GetThreads>(f)();
  return 0;
}

void SetBlasThreads(int threads) {
  using SetThreads = void (*)(int);
  if (void* f = dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))
    reinterpret_cast<SetThreads>(f)(threads);
}

int OmpThreads() {
  using GetThreads = int (*)();
  if (void* f = dlsym(RTLD_DEFAULT, "omp_get_max_threads"))
    return reinterpret_cast<GetThreads>(f)();
  return 0;
}

void SetOmpThreads(int threads, bool dynamic) {
  using SetInt = void (*)(int);
  if (void* f = dlsym(RTLD_DEFAULT, "omp_set_num_threads")) reinterpret_cast<SetInt>(f)(threads);
  if (void* f = dlsym(RTLD_DEFAULT, "omp_set_dynamic")) reinterpret_cast<SetInt>(f)(dynamic);
}

}  // namespace pliant::fem
