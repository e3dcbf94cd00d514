#include "pliant/fem/blas_threads.h"

#include <dlfcn.h>

namespace pliant::fem {
namespace {

int CallGet(const char* name, int missing) {
  using Get = int (*)();
  void* f = dlsym(RTLD_DEFAULT, name);
  return f != nullptr ? reinterpret_cast<Get>(f)() : missing;
}

void CallSet(const char* name, int value) {
  using Set = void (*)(int);
  if (void* f = dlsym(RTLD_DEFAULT, name)) reinterpret_cast<Set>(f)(value);
}

}  // namespace

int BlasThreads() { return CallGet("openblas_get_num_threads", 0); }
void SetBlasThreads(int threads) { CallSet("openblas_set_num_threads", threads); }
int OmpMaxActiveLevels() { return CallGet("omp_get_max_active_levels", -1); }
void SetOmpMaxActiveLevels(int levels) { CallSet("omp_set_max_active_levels", levels); }

}  // namespace pliant::fem
