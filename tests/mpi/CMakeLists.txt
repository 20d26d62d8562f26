# The MPI suite: one executable, run under mpirun with 2, 3 and 4 ranks (label mpi).
add_executable(mps_tests_mpi test_main.cpp test_decomposition.cpp test_rank_equivalence.cpp
                             test_distributed_run.cpp test_restart_ranks.cpp
                             test_bisection.cpp test_bisection_equivalence.cpp
                             test_halo_kept.cpp test_parallel_output.cpp test_gpu_sharing.cpp)
target_include_directories(mps_tests_mpi PRIVATE ${CMAKE_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(mps_tests_mpi PRIVATE ${MPS_WARNINGS})
target_link_libraries(mps_tests_mpi PRIVATE mps_app GTest::gtest)
target_compile_definitions(mps_tests_mpi PRIVATE MPS_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

foreach(ranks 2 3 4)
  add_test(NAME mpi_${ranks}
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${ranks} --oversubscribe
                   --allow-run-as-root ${MPIEXEC_PREFLAGS} $<TARGET_FILE:mps_tests_mpi>
                   ${MPIEXEC_POSTFLAGS})
  set_tests_properties(mpi_${ranks} PROPERTIES LABELS mpi ENVIRONMENT OMP_NUM_THREADS=1
                                               PROCESSORS ${ranks} TIMEOUT 900)
endforeach()
