cmake_minimum_required(VERSION 3.18)
project(sph VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# -fno-math-errno lets sqrt vectorise (PERFORMANCE.md); no -ffast-math: results must be
# reproducible and rank-count independent.
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG -fno-math-errno")
# One instruction set for every machine: x86-64-v3 (AVX2 and FMA; Intel since 2013, AMD since 2015)
# unless the build machine lacks it, so a Zen 3 and a Zen 5 run the same code and give the same
# results. The pair-selection kernels (src/core/simd.cpp) add AVX-512 at run time where the CPU has it,
# with identical results (-sph_simd). SPH_ARCH=native tunes the whole code for the build machine: a
# little faster there, but its results then differ from other machines' in round-off, which the
# noise-driven scenes amplify.
set(SPH_ARCH "" CACHE STRING "-march of the build (empty: x86-64-v3 if the build machine runs it)")
if(NOT SPH_ARCH AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  foreach(level x86-64-v3 x86-64-v2)
    try_run(sph_runs sph_compiles ${CMAKE_BINARY_DIR}/arch_${level} ${CMAKE_SOURCE_DIR}/cmake/cpu_level.c
            COMPILE_DEFINITIONS -DSPH_LEVEL="${level}")
    if(sph_compiles AND sph_runs EQUAL 0)
      set(SPH_ARCH ${level})
      break()
    endif()
  endforeach()
  if(NOT SPH_ARCH)
    set(SPH_ARCH x86-64)
  endif()
  message(STATUS "sph: building for -march=${SPH_ARCH}")
endif()
set(SPH_ARCH_LABEL "${SPH_ARCH}") # for -version, the banner and summary.json
if(NOT SPH_ARCH)
  set(SPH_ARCH_LABEL "compiler default")
endif()
if(SPH_ARCH)
  add_compile_options(-march=${SPH_ARCH})
  if(SPH_ARCH STREQUAL "native")
    add_compile_options(-mprefer-vector-width=256)
  endif()
endif()
# An installed sph finds the libraries it was linked against outside the system's default paths
# (PETSc's, Open MPI's and HDF5's directories on Debian) through its RUNPATH, as the build tree's does.
set(CMAKE_INSTALL_RPATH_USE_LINK_PATH TRUE)
add_compile_options(-Wall -Wextra -Wno-unused-parameter -fopenmp-simd)

# MPI must be found before SUNDIALS: its imported targets reference MPI::MPI_C (DESIGN §12).
find_package(MPI REQUIRED COMPONENTS C CXX)

set(PETSC_DIR "$ENV{PETSC_DIR}" CACHE PATH "PETSc installation (default: Debian's petsc3.18 real build)")
if(NOT PETSC_DIR)
  set(PETSC_DIR /usr/lib/petscdir/petsc3.18/x86_64-linux-gnu-real)
endif()
set(ENV{PKG_CONFIG_PATH} "${PETSC_DIR}/lib/pkgconfig:$ENV{PKG_CONFIG_PATH}")
find_package(PkgConfig REQUIRED)
pkg_check_modules(PETSC REQUIRED IMPORTED_TARGET PETSc>=3.18)

set(HDF5_PREFER_PARALLEL TRUE)
find_package(HDF5 REQUIRED COMPONENTS C)
if(NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "sph needs a parallel HDF5 (Debian: libhdf5-openmpi-dev)")
endif()

find_package(SUNDIALS 6.4 REQUIRED COMPONENTS arkode cvode nvecpetsc sunnonlinsolpetscsnes)
pkg_check_modules(HWY REQUIRED IMPORTED_TARGET libhwy>=1.0) # Highway: the SIMD layer (src/core/simd.cpp)

find_package(Git QUIET)
set(SPH_GIT_HASH "unknown")
if(GIT_FOUND AND EXISTS ${CMAKE_SOURCE_DIR}/.git)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short=12 HEAD
                  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} OUTPUT_VARIABLE SPH_GIT_HASH
                  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  # Re-configure when HEAD moves (a commit, a checkout), so summaries and snapshots name the commit
  # that was built rather than the one that was configured.
  if(IS_DIRECTORY ${CMAKE_SOURCE_DIR}/.git)
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/.git/HEAD)
    file(READ ${CMAKE_SOURCE_DIR}/.git/HEAD SPH_GIT_HEAD)
    if(SPH_GIT_HEAD MATCHES "^ref: ([^\n]+)" AND EXISTS ${CMAKE_SOURCE_DIR}/.git/${CMAKE_MATCH_1})
      string(STRIP ${CMAKE_MATCH_1} SPH_GIT_REF)
      set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/.git/${SPH_GIT_REF})
    endif()
  endif()
endif()
configure_file(include/sph/version.hpp.in ${CMAKE_BINARY_DIR}/generated/sph/version.hpp @ONLY)

# The library: every source under src/ (core, physics, integrators, ii, scenes, io, run); the executables
# are src/app/.
file(GLOB SPH_LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*/*.cpp ${CMAKE_SOURCE_DIR}/src/*/*/*.cpp)
list(FILTER SPH_LIB_SOURCES EXCLUDE REGEX "/src/app/")
add_library(sphcore STATIC ${SPH_LIB_SOURCES})
target_include_directories(sphcore PUBLIC ${CMAKE_SOURCE_DIR}/include ${CMAKE_BINARY_DIR}/generated
                                          ${HDF5_INCLUDE_DIRS})
target_include_directories(sphcore PRIVATE ${CMAKE_SOURCE_DIR}/src) # Highway re-includes core/simd.cpp
target_link_libraries(sphcore PUBLIC PkgConfig::PETSC MPI::MPI_CXX MPI::MPI_C ${HDF5_C_LIBRARIES}
  SUNDIALS::arkode SUNDIALS::cvode SUNDIALS::nvecpetsc SUNDIALS::sunnonlinsolpetscsnes PkgConfig::HWY)

# cpu_check.cpp is compiled for the x86-64 baseline: it tells a CPU without the build's instruction
# set so in one line, before any code of the build's instruction set runs.
add_executable(sph src/app/main.cpp src/app/cpu_check.cpp)
set_source_files_properties(src/app/cpu_check.cpp PROPERTIES COMPILE_OPTIONS "-march=x86-64")
if(SPH_ARCH MATCHES "^x86-64-v[234]$")
  set_source_files_properties(src/app/cpu_check.cpp PROPERTIES COMPILE_DEFINITIONS SPH_LEVEL="${SPH_ARCH}")
endif()
target_link_libraries(sph PRIVATE sphcore)
add_executable(sph_riemann src/app/riemann_main.cpp src/scenes/riemann.cpp src/app/cpu_check.cpp)
target_include_directories(sph_riemann PRIVATE ${CMAKE_SOURCE_DIR}/include)

# Install (cmake --install build [--prefix DIR]): the executables, the Python reader, the options files,
# the documentation and the man page in the GNU layout. The Python package goes where the prefix's
# python3 finds it (Debian: PREFIX/lib/python3.X/dist-packages, on sys.path for /usr/local).
# libsphcore is the executables' internal library, not an interface with a stable API: it is not
# installed, so there is no package config for it.
include(GNUInstallDirs)
install(TARGETS sph sph_riemann RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND)
  set(sph_python_default ${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages)
else()
  set(sph_python_default ${CMAKE_INSTALL_LIBDIR}/python3/dist-packages)
endif()
set(SPH_PYTHON_INSTALL_DIR ${sph_python_default} CACHE STRING "where cmake --install puts the sphio package")
install(DIRECTORY python/sphio DESTINATION ${SPH_PYTHON_INSTALL_DIR} PATTERN __pycache__ EXCLUDE)
install(DIRECTORY options/ DESTINATION ${CMAKE_INSTALL_DATADIR}/sph/options FILES_MATCHING PATTERN "*.opts")
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR} FILES_MATCHING PATTERN "*.md")
install(FILES README.md LICENSE DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES docs/sph.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
