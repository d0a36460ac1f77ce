# Unit tests (GoogleTest) and regression runs of the sph executable (tests/regression/*.sh).
find_package(GTest REQUIRED)
find_program(MPIEXEC_PROGRAM NAMES mpiexec REQUIRED)
set(SPH_MPIEXEC ${MPIEXEC_PROGRAM} --allow-run-as-root --oversubscribe)

file(GLOB UNIT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cpp)
add_executable(sph_unit ${UNIT_SOURCES})
target_link_libraries(sph_unit PRIVATE sphcore GTest::gtest)

add_test(NAME unit COMMAND sph_unit)
add_test(NAME unit_mpi2 COMMAND ${SPH_MPIEXEC} -n 2 $<TARGET_FILE:sph_unit> --gtest_filter=*BruteForce*:Halo*:Torque*:II*:Switches.MatrixCorrected*)
add_test(NAME unit_mpi3 COMMAND ${SPH_MPIEXEC} -n 3 $<TARGET_FILE:sph_unit> --gtest_filter=*BruteForce*:Halo*:Torque*:II*)

# Regression runs: each script runs sph on a scene and asserts physics numbers from its outputs.
function(sph_regression name script)
  add_test(NAME ${name} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/regression/${script}.sh ${ARGN})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "SPH=$<TARGET_FILE:sph>")
endfunction()
foreach(t sod3d_peer sod1d_convergence sound1d_order uniform_rest bad_input mpi_ranks mpi_stress ic_file
          formulations sedov blob_contact integrator_order energy_kdk gravity_scenes
          restart ii ambient gradient viscosity h_predict realisations reconstruct simd_paths options_doc
          readme_tutorial snapshot_units snapshot_yt units study glass regularise extremes block_steps)
  sph_regression(${t} ${t})
endforeach()
# The reader's install and cmake --install of this build tree.
sph_regression(sphio_package sphio_package ${CMAKE_BINARY_DIR})
# switches in two parts (the Gresho and shear runs; the Sod runs), so that two lanes share them.
sph_regression(switches_gresho switches gresho)
sph_regression(switches_sod switches sod)
# integrators_sod in two halves: its 1-rank runs (one core most of the time) and its 2-rank runs.
sph_regression(integrators_sod_1 integrators_sod 1)
sph_regression(integrators_sod_2 integrators_sod 2)
set_tests_properties(mpi_ranks mpi_stress ic_file unit_mpi2 unit_mpi3 integrators_sod_2 gravity_scenes restart ii ambient gradient
                     viscosity reconstruct block_steps PROPERTIES PROCESSORS 2)
# The longest tests first (ctest -j runs tests in descending COST where it has no timings of its own,
# as on a clean clone), so that the two lanes finish together: their seconds alone on a Zen 5 machine.
set_tests_properties(formulations PROPERTIES COST 170)
set_tests_properties(switches_gresho PROPERTIES COST 140)
set_tests_properties(switches_sod PROPERTIES COST 110)
set_tests_properties(sedov PROPERTIES COST 90)
set_tests_properties(ii PROPERTIES COST 50)
# The trade-study engine's fronts, fits and study files on synthetic data (issue 30).
add_test(NAME study_unit COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tests/unit_study.py)
# Code shape (issue 28): no function over 150 lines outside the SIMD pair kernels.
add_test(NAME function_lengths COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/scripts/function_lengths)
