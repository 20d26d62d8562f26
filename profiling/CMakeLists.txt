add_executable(mpsflow-bench bench.cpp)
target_compile_options(mpsflow-bench PRIVATE ${MPS_WARNINGS})
target_link_libraries(mpsflow-bench PRIVATE mps_app)

add_executable(mpsflow-generate-bench generate_bench.cpp)
target_compile_options(mpsflow-generate-bench PRIVATE ${MPS_WARNINGS})
target_link_libraries(mpsflow-generate-bench PRIVATE mps_core)

# Serial: the decomposition alone, no MPI needed (docs/scaling.md).
add_executable(mpsflow-halo-volume halo_volume.cpp ${CMAKE_SOURCE_DIR}/src/mpi/decomposition.cpp)
target_include_directories(mpsflow-halo-volume PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_compile_options(mpsflow-halo-volume PRIVATE ${MPS_WARNINGS})
target_link_libraries(mpsflow-halo-volume PRIVATE mps_core)

# The launch structures' own cost on the GPU (cuda/step_loop.hpp says what it decided).
if(MPS_HAVE_CUDA)
  add_executable(graph-loop-cost graph_loop_cost.cu)
  target_include_directories(graph-loop-cost PRIVATE ${CMAKE_SOURCE_DIR}/cuda)
  target_link_libraries(graph-loop-cost PRIVATE CUDA::cudart)
endif()
