cmake_minimum_required(VERSION 3.25)
project(numfrac VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

option(NUMFRAC_TESTS "Build the GoogleTest suite" ON)
option(NUMFRAC_BENCH "Build the Google Benchmark microbenchmarks" ON)
option(NUMFRAC_NATIVE "Optimise for the build machine's CPU (-march=native)" OFF)

find_package(MPI REQUIRED COMPONENTS C)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
set(HDF5_PREFER_PARALLEL ON)
find_package(HDF5 REQUIRED COMPONENTS C)
if(NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "numfrac needs parallel HDF5 (Debian: libhdf5-openmpi-dev); found a serial one: ${HDF5_INCLUDE_DIRS}")
endif()
find_package(METIS REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 QUIET)
find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp REQUIRED)
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)

add_compile_options(-Wall -Wextra -Wno-unknown-pragmas)
# Math functions never set errno and no code enables floating-point traps: without these two the compiler
# keeps sqrt calls and branchy selects scalar, and the bond kernel's lanes do not vectorise. Results do not
# change (IEEE arithmetic as before).
add_compile_options(-fno-math-errno -fno-trapping-math)
# The C API only: keep the deprecated MPI C++ bindings out of every translation unit.
add_compile_definitions(OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
if(NUMFRAC_NATIVE)
  add_compile_options(-march=native)
endif()

# One library target per folder; dependencies point one way (ARCHITECTURE.md section 1).
add_library(numfrac_model INTERFACE)
target_include_directories(numfrac_model INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})

add_library(numfrac_scene src/scene/shape.cpp src/scene/builder.cpp src/scene/packing.cpp src/scene/packed_body.cpp
            src/scene/elastic_probe.cpp)
target_link_libraries(numfrac_scene PUBLIC numfrac_model numfrac_kernels OpenMP::OpenMP_CXX)
target_include_directories(numfrac_scene PRIVATE ${RANDOM123_INCLUDE_DIR})

add_library(numfrac_kernels kernels/beam_lanes.cpp)
target_link_libraries(numfrac_kernels PUBLIC numfrac_model OpenMP::OpenMP_CXX)

add_library(numfrac_integrate src/integrate/stability.cpp)
target_link_libraries(numfrac_integrate PUBLIC numfrac_kernels Eigen3::Eigen)

add_library(numfrac_partition partition/communicator.cpp partition/decomposition.cpp)
target_link_libraries(numfrac_partition PUBLIC numfrac_scene MPI::MPI_C METIS::METIS)

add_library(numfrac_io io/scene_reader.cpp io/snapshot_writer.cpp io/text_output.cpp io/particle_file.cpp)
target_include_directories(numfrac_io PUBLIC ${HDF5_INCLUDE_DIRS})
target_link_libraries(numfrac_io PUBLIC numfrac_scene tomlplusplus::tomlplusplus ${HDF5_C_LIBRARIES} MPI::MPI_C)
target_compile_definitions(numfrac_io PUBLIC ${HDF5_DEFINITIONS})

add_library(numfrac_run src/run/simulation.cpp src/run/parts/bond_pass.cpp src/run/parts/boundaries.cpp
            src/run/parts/contacts.cpp src/run/parts/fracture.cpp src/run/parts/integrator.cpp src/run/parts/step_bound.cpp
            src/run/distributed.cpp src/run/run_loop.cpp src/analysis/fragments.cpp)
target_link_libraries(numfrac_run PUBLIC numfrac_integrate numfrac_io numfrac_partition numfrac_scene)

add_executable(numfrac src/app/main.cpp)
target_include_directories(numfrac PRIVATE ${CLI11_INCLUDE_DIR})
target_link_libraries(numfrac PRIVATE numfrac_run)

if(NUMFRAC_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NUMFRAC_BENCH)
  add_subdirectory(bench)
endif()
