// Refuses, in one line, to run on a CPU without the instruction set the build was compiled for
// (CMakeLists.txt, SPH_ARCH). This file is compiled for the x86-64 baseline and the check runs as
// the program's first static initialiser (priority 101), before any code that could use the build's
// instructions, so such a machine sees a sentence instead of an illegal-instruction signal.
#include <cstdio>
#include <unistd.h>

#if defined(__x86_64__)
#define SPH_LEVEL_CHECK(level)                                                                               \
  if (!__builtin_cpu_supports(level)) {                                                                      \
    std::fprintf(stderr,                                                                                     \
                 "sph: error: this build is for -march=%s, which this CPU does not run; rebuild on it "      \
                 "(rm -rf build && scripts/setup)\n",                                                        \
                 level);                                                                                     \
    _exit(1);                                                                                                \
  }
__attribute__((constructor(101))) static void sph_check_cpu() {
  __builtin_cpu_init();
#if defined(SPH_LEVEL) // an x86-64-vN level (CMakeLists.txt); none for native or the plain baseline
  SPH_LEVEL_CHECK(SPH_LEVEL)
#endif
}
#endif
