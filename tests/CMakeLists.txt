find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per suite; each test carries its suite's ctest label.
function(mps_test_suite name label)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${label}/*.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(${name} ${sources} ${ARGN})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/src)
  target_compile_options(${name} PRIVATE ${MPS_WARNINGS})
  target_link_libraries(${name} PRIVATE mps_app GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    MPS_SOURCE_DIR="${CMAKE_SOURCE_DIR}" MPS_BINARY_DIR="${CMAKE_BINARY_DIR}")
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 120)
endfunction()

mps_test_suite(mps_tests_cpu cpu)
mps_test_suite(mps_tests_gpu gpu)
if(MPS_HAVE_MPI AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/mpi/CMakeLists.txt)
  add_subdirectory(mpi)
endif()
