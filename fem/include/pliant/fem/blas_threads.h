// The threads of the libraries under CHOLMOD: the BLAS, when it is OpenBLAS (looked up at run
// time: the BLAS is whichever library the system's libblas alternative points at), and OpenMP,
// which CHOLMOD's supernodal factorisation uses with a fixed team of 4 threads for every
// supernode (PCL's FLANN searches open a parallel region per query too). Both spin-wait
// between calls: on a machine with few cores, code that runs its own threads (or many small
// calls) makes the libraries serial for the duration with SerialLibrariesScope.
#pragma once

namespace pliant::fem {

/// OpenBLAS's thread count, or 0 when the BLAS is not OpenBLAS.
int BlasThreads();
/// Sets OpenBLAS's thread count; no effect on another BLAS.
void SetBlasThreads(int threads);

/// OpenMP's max-active-levels (process-wide; 0: every parallel region runs on one thread), or
/// -1 when no OpenMP runtime is loaded.
int OmpMaxActiveLevels();
/// Sets it; no effect without OpenMP.
void SetOmpMaxActiveLevels(int levels);

/// OpenBLAS on one thread and every OpenMP parallel region inactive (one thread, no team to
/// wake) for its lifetime; then both as they were.
class SerialLibrariesScope {
 public:
  SerialLibrariesScope() : blas_(BlasThreads()), omp_levels_(OmpMaxActiveLevels()) {
    if (blas_ > 0) SetBlasThreads(1);
    if (omp_levels_ >= 0) SetOmpMaxActiveLevels(0);
  }
  ~SerialLibrariesScope() {
    if (blas_ > 0) SetBlasThreads(blas_);
    if (omp_levels_ >= 0) SetOmpMaxActiveLevels(omp_levels_);
  }
  SerialLibrariesScope(const SerialLibrariesScope&) = delete;
  SerialLibrariesScope& operator=(const SerialLibrariesScope&) = delete;

 private:
  int blas_, omp_levels_;
};

}  // namespace pliant::fem
