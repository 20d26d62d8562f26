add_executable(mpsflow-bench bench.cpp)
target_compile_options(mpsflow-bench PRIVATE ${MPS_WARNINGS})
target_link_libraries(mpsflow-bench PRIVATE mps_app)
