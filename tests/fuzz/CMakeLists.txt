# libFuzzer targets (NUMFRAC_FUZZ=ON, clang only: the fuzz preset). The libraries are built with
# -fsanitize=fuzzer-no-link (coverage for the fuzzer) plus ASan and UBSan; only these executables link libFuzzer's
# main. Run them as docs/reliability.md shows, on a seed corpus from tools/fuzz-corpus.sh.
function(numfrac_fuzzer name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE numfrac_io numfrac_hdf5)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

numfrac_fuzzer(fuzz_scene_reader fuzz_scene_reader.cpp)
numfrac_fuzzer(fuzz_particle_file fuzz_particle_file.cpp)
numfrac_fuzzer(fuzz_particle_h5 fuzz_particle_file.cpp)
target_compile_definitions(fuzz_particle_h5 PRIVATE NUMFRAC_FUZZ_HDF5)
numfrac_fuzzer(fuzz_snapshot_reader fuzz_snapshot_reader.cpp)
# The checkpoint reader and restore (a simulation of a small scene is set up to restore into).
numfrac_fuzzer(fuzz_checkpoint_reader fuzz_checkpoint_reader.cpp)
target_link_libraries(fuzz_checkpoint_reader PRIVATE numfrac_run)
