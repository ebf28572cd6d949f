find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per folder; each test case is its own ctest test (gtest_discover_tests).
function(numfrac_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE numfrac_run numfrac_version GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE NUMFRAC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             NUMFRAC_EXECUTABLE="$<TARGET_FILE:numfrac>")
  # ctest runs tests side by side; one OpenMP thread each keeps spinning threads from fighting over the cores
  # (tests that need two threads ask for them with omp_set_num_threads), and a passive wait policy makes those
  # two-thread phases sleep at barriers instead of spinning on a core the neighbouring test needs.
  # Label: the folder (unit, kernel, validation), so that a preset can pick folders (the asan test preset).
  string(REGEX REPLACE "^numfrac_(.*)_tests$" "\\1" label ${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS ${label}
                       ENVIRONMENT "OMP_NUM_THREADS=1" ENVIRONMENT_MODIFICATION "OMP_WAIT_POLICY=set:PASSIVE")
endfunction()

numfrac_test(numfrac_unit_tests
  unit/test_vec.cpp
  unit/test_scene_reader.cpp
  unit/test_bad_scenes.cpp
  unit/test_snapshot_roundtrip.cpp
  unit/test_cli.cpp
  unit/test_checkpoint.cpp
  unit/test_fragments.cpp
  unit/test_packing.cpp
  unit/test_parts.cpp
  unit/test_controls.cpp
  unit/test_probes.cpp
  unit/test_group_sets.cpp
  unit/test_absurd_input.cpp
  unit/test_disk_full.cpp)
add_dependencies(numfrac_unit_tests numfrac)
# The snapshot round trip reads the file back with the HDF5 C API.
target_link_libraries(numfrac_unit_tests PRIVATE numfrac_hdf5)
# The raster geometry's tests write their rasters with GDAL.
target_sources(numfrac_unit_tests PRIVATE unit/test_raster_geometry.cpp)
target_link_libraries(numfrac_unit_tests PRIVATE GDAL::GDAL)
# A periodic body's per-slot arrays (the image slots included).
target_sources(numfrac_unit_tests PRIVATE unit/test_periodic_body.cpp)

# The readers' tests on the libraries below run/ alone (scene, io), a small build: what tools/test.sh runs
# under CI in the asan preset. Built only when asked for (not part of `all`, not a ctest test: the unit tests
# run the same cases).
add_executable(numfrac_reader_tests EXCLUDE_FROM_ALL unit/test_scene_reader.cpp unit/test_bad_scenes.cpp
               unit/test_absurd_input.cpp unit/test_disk_full.cpp)
target_link_libraries(numfrac_reader_tests PRIVATE numfrac_io numfrac_hdf5 GTest::gtest GTest::gtest_main)
target_include_directories(numfrac_reader_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(numfrac_reader_tests PRIVATE NUMFRAC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

numfrac_test(numfrac_kernel_tests
  kernels/test_shear_beam.cpp
  kernels/test_beam.cpp
  kernels/test_determinism.cpp
  kernels/test_bond_kernels.cpp)

numfrac_test(numfrac_validation_tests
  validation/test_objectivity.cpp
  validation/test_energy.cpp
  validation/test_stability.cpp
  validation/test_calibration.cpp
  validation/test_cantilever.cpp
  validation/test_lattice_elasticity.cpp
  validation/test_periodic.cpp
  validation/test_laws.cpp
  validation/test_fracture.cpp
  validation/test_contacts.cpp
  validation/test_rigid_boundaries.cpp
  validation/test_fragmentation.cpp
  validation/test_group_controls.cpp
  validation/test_bodies.cpp
  validation/test_melting.cpp
  validation/test_plasticity.cpp
  validation/test_ocean.cpp
  validation/test_calving.cpp)
target_sources(numfrac_validation_tests PRIVATE validation/test_fretting.cpp)
target_sources(numfrac_validation_tests PRIVATE validation/test_freezing.cpp)

# The plotting module (python/numfrac_plot) on tiny CSV files, with the interpreter numfrac draws its figures
# with; skipped (exit status 77) where that interpreter has no matplotlib.
if(NUMFRAC_PYTHON)
  set(numfrac_plot_python ${NUMFRAC_PYTHON})
else()
  set(numfrac_plot_python python3)
endif()
add_test(NAME python_numfrac_plot COMMAND ${numfrac_plot_python} ${PROJECT_SOURCE_DIR}/python/tests/test_numfrac_plot.py)
set_tests_properties(python_numfrac_plot PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# Every shipped scene must stay valid: `numfrac check` reads, builds and times it.
file(GLOB shipped_scenes CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scenes/*.toml)
foreach(scene ${shipped_scenes})
  get_filename_component(scene_name ${scene} NAME_WE)
  add_test(NAME scene_check_${scene_name} COMMAND numfrac check ${scene})
  set_tests_properties(scene_check_${scene_name} PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1" TIMEOUT 300 LABELS scenes)
endforeach()

# The parallel contract under mpiexec: ranks {1, 2, 4} x threads {1, 2} (oversubscribed on a small machine),
# each gtest case its own ctest test in each cell, named mpi_r<R>_t<T>.<Suite>.<Case>. The cases are listed
# after each build of the binary (mpi/discover_mpi_tests.cmake); until it is built, ctest runs one failing
# numfrac_mpi_tests_NOT_BUILT test instead. OMPI_MCA_pml=ob1 is the messaging layer Open MPI picks here anyway;
# naming it skips the probe of the others, about 0.2 s of every mpiexec start.
add_executable(numfrac_mpi_tests mpi/test_distributed.cpp)
# The sub-communicator tests split the world themselves (MPI_Comm_split), so this binary sees <mpi.h>.
target_link_libraries(numfrac_mpi_tests PRIVATE numfrac_run GTest::gtest MPI::MPI_C)
target_include_directories(numfrac_mpi_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(numfrac_mpi_tests PRIVATE NUMFRAC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set(mpi_tests_file "${CMAKE_CURRENT_BINARY_DIR}/numfrac_mpi_tests_cases.cmake")
add_custom_command(TARGET numfrac_mpi_tests POST_BUILD
  COMMAND ${CMAKE_COMMAND} -D TEST_EXECUTABLE=$<TARGET_FILE:numfrac_mpi_tests> -D MPIEXEC=${MPIEXEC_EXECUTABLE}
          -D NUMPROC_FLAG=${MPIEXEC_NUMPROC_FLAG} -D RANKS=1,2,4 -D THREADS=1,2 -D TIMEOUT=300
          "-DENVIRONMENT=OMP_WAIT_POLICY=PASSIVE|OMPI_MCA_pml=ob1|OMPI_ALLOW_RUN_AS_ROOT=1|OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1|OMPI_MCA_rmaps_base_oversubscribe=1|OMPI_MCA_mpi_yield_when_idle=1"
          -D OUTPUT=${mpi_tests_file} -P ${CMAKE_CURRENT_SOURCE_DIR}/mpi/discover_mpi_tests.cmake
  BYPRODUCTS ${mpi_tests_file}
  VERBATIM)
file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/numfrac_mpi_tests_include.cmake"
  "if(EXISTS [==[${mpi_tests_file}]==])\n"
  "  include([==[${mpi_tests_file}]==])\n"
  "else()\n"
  "  add_test(numfrac_mpi_tests_NOT_BUILT numfrac_mpi_tests_NOT_BUILT)\n"
  "endif()\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${CMAKE_CURRENT_BINARY_DIR}/numfrac_mpi_tests_include.cmake")

# Every tracked C++ file follows .clang-format (tools/format-check.sh names the files that do not; fix them
# with `clang-format -i FILE`).
find_program(CLANG_FORMAT clang-format)
if(CLANG_FORMAT)
  add_test(NAME format_check COMMAND bash ${PROJECT_SOURCE_DIR}/tools/format-check.sh)
endif()

# The job scripts of jobscripts/ submitted to a real one-node Slurm (tools/slurm-local.sh, tests/batch): a
# single run, a checkpoint chain of three jobs against the run never stopped (signalled by the test), a chain
# signalled by Slurm at its time limit, bench/scaling/scaling.slurm as one allocation and as a job array, a
# job array; and the plain scaling driver (mpiexec). The fixture's
# batch_start starts this build's own Slurm (its directory and ports derived from the build directory, so that
# two build trees do not meet) and batch_stop stops it, also after a failed test; the tests take the node one
# at a time. Where Slurm is not installed, one skipped test says so.
find_program(NUMFRAC_SBATCH sbatch)
if(NUMFRAC_SBATCH)
  string(MD5 batch_build_hash "${CMAKE_BINARY_DIR}")
  string(SUBSTRING "${batch_build_hash}" 0 3 batch_port_hex)
  math(EXPR batch_slurm_port "20000 + 0x${batch_port_hex} * 2")
  string(SUBSTRING "${batch_build_hash}" 0 8 batch_build_tag)
  set(batch_environment "NUMFRAC_SOURCE_DIR=${PROJECT_SOURCE_DIR}" "BATCH_WORK=${CMAKE_CURRENT_BINARY_DIR}/batch"
      "NUMFRAC_SLURM_DIR=/tmp/numfrac-slurm-${batch_build_tag}" "NUMFRAC_SLURM_PORT=${batch_slurm_port}"
      "BATCH_PYTHON=${numfrac_plot_python}")
  foreach(mode start single chain chain_limit scaling array stop)
    add_test(NAME batch_${mode} COMMAND bash ${PROJECT_SOURCE_DIR}/tests/batch/batch_test.sh ${mode} $<TARGET_FILE:numfrac>)
    set_tests_properties(batch_${mode} PROPERTIES ENVIRONMENT "${batch_environment}" LABELS batch TIMEOUT 300
                         RESOURCE_LOCK numfrac_slurm SKIP_RETURN_CODE 77)
  endforeach()
  set_tests_properties(batch_start PROPERTIES FIXTURES_SETUP numfrac_slurm)
  set_tests_properties(batch_stop PROPERTIES FIXTURES_CLEANUP numfrac_slurm)
  set_tests_properties(batch_single batch_chain batch_chain_limit batch_scaling batch_array PROPERTIES FIXTURES_REQUIRED
                       numfrac_slurm)
  # The chain at Slurm's own time limit runs for minutes (its links are signalled at Slurm's 30-s checks).
  set_tests_properties(batch_chain_limit PROPERTIES TIMEOUT 600)
  # The two-rank chain slows with the load of the machine (about 4 minutes on 2 busy cores).
  set_tests_properties(batch_chain PROPERTIES TIMEOUT 600)
  # The plain scaling driver (mpiexec, no Slurm) beside the fixture's tests.
  add_test(NAME batch_scaling_local COMMAND bash ${PROJECT_SOURCE_DIR}/tests/batch/batch_test.sh scaling_local
                                            $<TARGET_FILE:numfrac>)
  set_tests_properties(batch_scaling_local PROPERTIES ENVIRONMENT "${batch_environment}" LABELS batch TIMEOUT 300)
else()
  add_test(NAME batch_slurm_not_installed COMMAND sh -c
           "echo 'batch tests skipped: sbatch not found (install slurm-wlm and munge: bash tools/install-deps.sh)'; exit 77")
  set_tests_properties(batch_slurm_not_installed PROPERTIES LABELS batch SKIP_RETURN_CODE 77)
endif()
# The fretting part's damage measures (cracks, platelets, wear) on hand-made lattices.
target_sources(numfrac_unit_tests PRIVATE unit/test_fretting_damage.cpp)
