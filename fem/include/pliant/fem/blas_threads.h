// The threads of the libraries under CHOLMOD: the BLAS, when it is OpenBLAS (looked up at run
// time: the BLAS is whichever library the system's libblas alternative points at), and OpenMP,
// which CHOLMOD uses in its supernodal factorisation. Both spin-wait between calls, so code that
// runs solves on several threads of its own sets them to 1 meanwhile (BlasThreadsScope for
// OpenBLAS, which is process-wide; SetOmpThreads on each of its threads, as OpenMP's count is a
// per-thread setting).
#pragma once

namespace pliant::fem {

/// OpenBLAS's thread count, or 0 when the BLAS is not OpenBLAS.
int BlasThreads();
/// Sets OpenBLAS's thread count; no effect on another BLAS.
void SetBlasThreads(int threads);

/// OpenMP's thread count for parallel regions started by the calling thread (0: no OpenMP loaded).
int OmpThreads();
/// Sets it for the calling thread; no effect without OpenMP. CHOLMOD's loops ask for their
/// own team size (4) and ignore this count: `dynamic` lets OpenMP shrink those teams to the
/// idle cores (omp_set_dynamic), so they do not spin against the caller's threads.
void SetOmpThreads(int threads, bool dynamic = true);

/// Sets the BLAS thread count for its lifetime, then restores the previous one.
class BlasThreadsScope {
 public:
  explicit BlasThreadsScope(int threads) : previous_(BlasThreads()) {
    if (previous_ > 0) SetBlasThreads(threads);
  }
  ~BlasThreadsScope() {
    if (previous_ > 0) SetBlasThreads(previous_);
  }
  BlasThreadsScope(const BlasThreadsScope&) = delete;
  BlasThreadsScope& operator=(const BlasThreadsScope&) = delete;

 private:
  int previous_;
};

}  // namespace pliant::fem
