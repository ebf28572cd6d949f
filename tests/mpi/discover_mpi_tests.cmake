# Run after each build of the MPI test binary (cmake -P): lists its gtest cases and writes OUTPUT, which ctest
# includes, with one test per case and per ranks x threads cell, named mpi_r<R>_t<T>.<Suite>.<Case> and run
# under mpiexec. gtest_discover_tests does this for the serial binaries but cannot put mpiexec in front.
# Inputs (-D): TEST_EXECUTABLE, MPIEXEC, NUMPROC_FLAG, RANKS and THREADS (comma-separated), ENVIRONMENT (the
# tests' environment, entries separated by '|'), TIMEOUT, OUTPUT.
foreach(input TEST_EXECUTABLE MPIEXEC NUMPROC_FLAG RANKS THREADS TIMEOUT OUTPUT)
  if(NOT DEFINED ${input})
    message(FATAL_ERROR "discover_mpi_tests.cmake: -D ${input}=... is missing")
  endif()
endforeach()

execute_process(COMMAND "${TEST_EXECUTABLE}" --gtest_list_tests
                OUTPUT_VARIABLE listing ERROR_VARIABLE errors RESULT_VARIABLE status TIMEOUT 60)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "${TEST_EXECUTABLE} --gtest_list_tests failed (${status}):\n${listing}${errors}")
endif()

# The listing: "Suite." lines, each followed by "  Case" lines (a "  # ..." comment may follow a name).
set(cases "")
string(REPLACE "\n" ";" lines "${listing}")
foreach(line IN LISTS lines)
  string(REGEX REPLACE " *#.*$" "" line "${line}")
  if(line MATCHES "^([A-Za-z0-9_/]+)\\.$")
    set(suite "${CMAKE_MATCH_1}")
  elseif(line MATCHES "^  ([A-Za-z0-9_/]+)$" AND DEFINED suite)
    set(case "${suite}.${CMAKE_MATCH_1}")
    if(NOT case MATCHES "(^|\\.)DISABLED_")
      list(APPEND cases "${case}")
    endif()
  endif()
endforeach()
if(NOT cases)
  message(FATAL_ERROR "${TEST_EXECUTABLE} --gtest_list_tests listed no test case:\n${listing}")
endif()

string(REPLACE "," ";" RANKS "${RANKS}")
string(REPLACE "," ";" THREADS "${THREADS}")
string(REPLACE "|" ";" ENVIRONMENT "${ENVIRONMENT}")
set(script "# Written by discover_mpi_tests.cmake from ${TEST_EXECUTABLE} --gtest_list_tests.\n")
foreach(ranks IN LISTS RANKS)
  foreach(threads IN LISTS THREADS)
    foreach(case IN LISTS cases)
      set(name "mpi_r${ranks}_t${threads}.${case}")
      string(APPEND script
        "add_test([==[${name}]==] [==[${MPIEXEC}]==] ${NUMPROC_FLAG} ${ranks} --oversubscribe --bind-to none "
        "[==[${TEST_EXECUTABLE}]==] [==[--gtest_filter=${case}]==])\n"
        "set_tests_properties([==[${name}]==] PROPERTIES TIMEOUT ${TIMEOUT} LABELS mpi SKIP_REGULAR_EXPRESSION [==[\\[  SKIPPED \\]]==] "
        "ENVIRONMENT [==[OMP_NUM_THREADS=${threads};${ENVIRONMENT}]==])\n")
    endforeach()
  endforeach()
endforeach()
file(WRITE "${OUTPUT}" "${script}")
