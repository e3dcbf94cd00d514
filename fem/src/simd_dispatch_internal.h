// Function multi-versioning for the hot loops: GCC/Clang compile the function for the baseline
// ISA and for x86-64-v3 (AVX2, FMA) and pick at load time, so the library stays portable (no
// global -march) and uses the wider units where the CPU has them.
#pragma once

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(PLIANT_NO_CLONES)
#define PLIANT_FEM_HOT __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define PLIANT_FEM_HOT
#endif
