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
option(NUMFRAC_FUZZ "Build the libFuzzer targets in tests/fuzz (clang; the fuzz preset)" OFF)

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

# The version's one source is project(VERSION): numfrac/version.hpp carries it to the code.
configure_file(cmake/version.hpp.in ${PROJECT_BINARY_DIR}/generated/numfrac/version.hpp @ONLY)
add_library(numfrac_version INTERFACE)
target_include_directories(numfrac_version INTERFACE ${PROJECT_BINARY_DIR}/generated)

# One library target per folder; dependencies point one way (docs/architecture.md): model <- physics <- kernels
# <- scene <- integrate / io / partition <- run <- app. The build enforces it: the folders sit side by side in
# src/ and the root, so each target's include path is a directory of links to its own folders only, and it sees
# the layers below through the targets it links. An include of a layer above (or beside) fails to compile.
function(numfrac_layer_folders target)
  set(view ${PROJECT_BINARY_DIR}/layers/${target})
  file(MAKE_DIRECTORY ${view})
  foreach(folder ${ARGN})
    get_filename_component(name ${folder} NAME)
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${folder} ${view}/${name} SYMBOLIC)
  endforeach()
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "INTERFACE_LIBRARY")
    target_include_directories(${target} INTERFACE ${view})
  else()
    target_include_directories(${target} PUBLIC ${view})
  endif()
endfunction()

add_library(numfrac_model INTERFACE)
numfrac_layer_folders(numfrac_model src/model)

add_library(numfrac_physics INTERFACE)
numfrac_layer_folders(numfrac_physics src/physics)
target_link_libraries(numfrac_physics INTERFACE numfrac_model)

add_library(numfrac_kernels kernels/beam_lanes.cpp kernels/beam_lanes_2d.cpp)
# The 2D lanes give the reference law's bits: no FMA contraction in their clones (kernels/beam_lanes_2d.hpp).
set_source_files_properties(kernels/beam_lanes_2d.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
numfrac_layer_folders(numfrac_kernels kernels)
target_link_libraries(numfrac_kernels PUBLIC numfrac_physics OpenMP::OpenMP_CXX)

add_library(numfrac_scene src/scene/shape.cpp src/scene/builder.cpp src/scene/packing.cpp src/scene/packed_body.cpp src/scene/bodies.cpp
            src/scene/elastic_probe.cpp src/scene/periodic.cpp src/scene/sizing.cpp)
numfrac_layer_folders(numfrac_scene src/scene)
target_link_libraries(numfrac_scene PUBLIC numfrac_kernels OpenMP::OpenMP_CXX)
target_include_directories(numfrac_scene PRIVATE ${RANDOM123_INCLUDE_DIR})

add_library(numfrac_integrate src/integrate/stability.cpp src/integrate/leapfrog_lanes.cpp)
# The leapfrog's lanes give the scalar loop's bits: no FMA contraction in their clones (leapfrog_lanes.hpp).
set_source_files_properties(src/integrate/leapfrog_lanes.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
numfrac_layer_folders(numfrac_integrate src/integrate)
target_link_libraries(numfrac_integrate PUBLIC numfrac_kernels PRIVATE Eigen3::Eigen)

# The only targets that see <mpi.h> are partition (the communicator) and io (parallel HDF5); no header of
# theirs includes it, so MPI, METIS, HDF5 and toml++ stay private (their libraries still reach the link).
add_library(numfrac_partition partition/communicator.cpp partition/decomposition.cpp)
numfrac_layer_folders(numfrac_partition partition)
target_link_libraries(numfrac_partition PUBLIC numfrac_scene PRIVATE MPI::MPI_C METIS::METIS)
# Zoltan (Debian's libtrilinos-zoltan-dev) repartitions a running body in parallel (partition/repartition.cpp);
# private like METIS.
find_path(ZOLTAN_INCLUDE_DIR zoltan.h PATH_SUFFIXES trilinos REQUIRED)
find_library(ZOLTAN_LIBRARY NAMES trilinos_zoltan zoltan REQUIRED)
target_sources(numfrac_partition PRIVATE partition/repartition.cpp)
target_include_directories(numfrac_partition PRIVATE ${ZOLTAN_INCLUDE_DIR})
target_link_libraries(numfrac_partition PRIVATE ${ZOLTAN_LIBRARY})
# PT-Scotch (Debian's libptscotch-dev, 32-bit numbers) as the second distributed repartitioner
# (partition/scotch_repartition.cpp); private like Zoltan.
find_library(PTSCOTCH_LIBRARY NAMES ptscotch REQUIRED)
find_library(PTSCOTCHERR_LIBRARY NAMES ptscotcherr REQUIRED)
find_library(SCOTCH_LIBRARY NAMES scotch REQUIRED)
target_sources(numfrac_partition PRIVATE partition/scotch_repartition.cpp)
target_link_libraries(numfrac_partition PRIVATE ${PTSCOTCH_LIBRARY} ${SCOTCH_LIBRARY} ${PTSCOTCHERR_LIBRARY})

add_library(numfrac_hdf5 INTERFACE)
target_include_directories(numfrac_hdf5 INTERFACE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(numfrac_hdf5 INTERFACE ${HDF5_DEFINITIONS})
target_link_libraries(numfrac_hdf5 INTERFACE ${HDF5_C_LIBRARIES} MPI::MPI_C)

add_library(numfrac_io io/scene_reader.cpp io/snapshot_writer.cpp io/text_output.cpp io/particle_file.cpp io/figure.cpp
            io/checkpoint_file.cpp)
numfrac_layer_folders(numfrac_io io)
target_link_libraries(numfrac_io PUBLIC numfrac_scene PRIVATE tomlplusplus::tomlplusplus numfrac_hdf5)

# Raster geometry ([geometry] raster / profile, docs/models/raster-geometry.md): the columns are scene code; GDAL
# reads the rasters in io, and its headers stay private there (io/raster_reader.hpp shows none of its types).
find_package(GDAL CONFIG REQUIRED)
target_sources(numfrac_scene PRIVATE src/scene/raster_geometry.cpp)
target_sources(numfrac_io PRIVATE io/raster_reader.cpp)
target_link_libraries(numfrac_io PRIVATE GDAL::GDAL)

add_library(numfrac_run src/run/simulation.cpp src/run/parts/bond_pass.cpp src/run/parts/boundaries.cpp
            src/run/parts/contacts.cpp src/run/parts/rigid_boundaries.cpp src/run/parts/fracture.cpp src/run/parts/integrator.cpp src/run/parts/step_bound.cpp
            src/run/parts/probes.cpp src/run/parts/melting.cpp src/run/parts/ocean_forces.cpp
            src/run/parts/calving.cpp src/analysis/calving.cpp
            src/run/distributed.cpp src/run/checkpoint.cpp src/run/run_loop.cpp src/analysis/fragments.cpp)
target_sources(numfrac_run PRIVATE src/run/parts/plasticity.cpp)
target_sources(numfrac_run PRIVATE src/run/parts/freezing.cpp)
# Fretting: the indenter contact diagnostics and the fretting part (docs/fretting.md).
target_sources(numfrac_run PRIVATE src/run/parts/fretting.cpp src/analysis/fretting.cpp)
numfrac_layer_folders(numfrac_run src/run src/analysis)
target_link_libraries(numfrac_run PUBLIC numfrac_integrate numfrac_io numfrac_partition numfrac_scene
                      PRIVATE numfrac_version)
target_include_directories(numfrac_run PRIVATE ${RANDOM123_INCLUDE_DIR})

add_executable(numfrac src/app/main.cpp)
target_include_directories(numfrac PRIVATE ${CLI11_INCLUDE_DIR})
target_link_libraries(numfrac PRIVATE numfrac_run numfrac_version)

include(GNUInstallDirs)
install(TARGETS numfrac RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY scenes/ DESTINATION ${CMAKE_INSTALL_DATADIR}/numfrac/scenes)
install(DIRECTORY jobscripts/ DESTINATION ${CMAKE_INSTALL_DATADIR}/numfrac/jobscripts USE_SOURCE_PERMISSIONS)
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR})

# Figures are drawn by python/numfrac_plot (matplotlib) in a child process. The binary looks for the module in
# $NUMFRAC_PLOT, then in the installed copy (share/numfrac/python, found from the executable's folder), then in
# this source tree. The interpreter: $NUMFRAC_PYTHON at run time, else NUMFRAC_PYTHON below (the first python3
# that imports matplotlib, PATH's then the system's), else python3 on PATH. Without one, `numfrac fragments`
# writes its CSV files and warns that the PNG is not drawn.
include(GNUInstallDirs)
set(NUMFRAC_PYTHON "" CACHE FILEPATH "Python 3 interpreter with matplotlib for the figures (empty: probe at configure time)")
if(NOT NUMFRAC_PYTHON)
  find_program(NUMFRAC_PYTHON3_ON_PATH python3)
  foreach(candidate ${NUMFRAC_PYTHON3_ON_PATH} /usr/bin/python3)
    execute_process(COMMAND ${candidate} -c "import matplotlib" RESULT_VARIABLE no_matplotlib OUTPUT_QUIET ERROR_QUIET)
    if(no_matplotlib EQUAL 0)
      set(NUMFRAC_PYTHON ${candidate} CACHE FILEPATH "Python 3 interpreter with matplotlib for the figures" FORCE)
      break()
    endif()
  endforeach()
  if(NOT NUMFRAC_PYTHON)
    message(STATUS "numfrac: no python3 with matplotlib found: figures are drawn only if python3 on PATH has it at run time")
  endif()
endif()
file(RELATIVE_PATH numfrac_plot_installed_relative ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_DATADIR}/numfrac/python)
set_property(SOURCE io/figure.cpp APPEND PROPERTY COMPILE_DEFINITIONS
             NUMFRAC_PLOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}/python"
             NUMFRAC_PLOT_INSTALLED_RELATIVE="${numfrac_plot_installed_relative}"
             NUMFRAC_PYTHON_CONFIGURED="${NUMFRAC_PYTHON}")
install(TARGETS numfrac RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY python/numfrac_plot DESTINATION ${CMAKE_INSTALL_DATADIR}/numfrac/python PATTERN __pycache__ EXCLUDE)

if(NUMFRAC_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NUMFRAC_BENCH)
  add_subdirectory(bench)
endif()
if(NUMFRAC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "NUMFRAC_FUZZ=ON needs clang (libFuzzer): use the fuzz preset")
  endif()
  add_subdirectory(tests/fuzz)
endif()
