cmake_minimum_required(VERSION 3.25...4.4)
project(mpsflow VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MPS_ENABLE_CUDA "Build the CUDA backend (needs nvcc)" ON)
option(MPS_ENABLE_OPENMP "Build the CPU path with OpenMP" ON)
option(MPS_ENABLE_MPI "Build the Open MPI domain decomposition" ON)
option(MPS_ENABLE_TESTS "Build the GoogleTest suites" ON)
option(MPS_DOUBLE "Double precision particle data" OFF)
option(MPS_NATIVE "Compile the CPU path for this machine's vector units (-march=native)" ON)

# --- CUDA: optional language, on when nvcc is found -------------------------------
set(MPS_HAVE_CUDA OFF)
if(MPS_ENABLE_CUDA)
  if(NOT CMAKE_CUDA_COMPILER AND EXISTS /usr/local/cuda/bin/nvcc)
    set(CMAKE_CUDA_COMPILER /usr/local/cuda/bin/nvcc)
  endif()
  include(CheckLanguage)
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      set(CMAKE_CUDA_ARCHITECTURES 90)
    endif()
    enable_language(CUDA)
    set(CMAKE_CUDA_STANDARD 17)  # CMake 3.25 knows no CUDA20 flags for nvcc
    set(CMAKE_CUDA_STANDARD_REQUIRED ON)
    find_package(CUDAToolkit REQUIRED)
    set(MPS_HAVE_CUDA ON)
  else()
    message(STATUS "mpsflow: nvcc not found, CUDA backend disabled (MPS_ENABLE_CUDA)")
  endif()
endif()

# --- OpenMP -------------------------------------------------------------------------
set(MPS_HAVE_OPENMP OFF)
if(MPS_ENABLE_OPENMP)
  find_package(OpenMP)
  if(OpenMP_CXX_FOUND)
    set(MPS_HAVE_OPENMP ON)
  else()
    message(WARNING "mpsflow: OpenMP not found, CPU path runs on one thread (MPS_ENABLE_OPENMP)")
  endif()
endif()

# --- HDF5 (C API) ----------------------------------------------------------------------
# Serial HDF5 is enough: the ranks of a decomposed run gather their particles to rank 0,
# which writes. With a parallel HDF5 (Debian: libhdf5-openmpi-dev, beside libhdf5-dev)
# and MPI, every rank writes its own particles into the one snapshot file instead.
# MPS_HDF5_PARALLEL: AUTO prefers a parallel HDF5 and uses it where found, ON requires
# it, OFF keeps the serial library (and the gather) even where a parallel one exists.
set(MPS_HDF5_PARALLEL AUTO CACHE STRING "Parallel HDF5 snapshots of decomposed runs: AUTO, ON or OFF")
set_property(CACHE MPS_HDF5_PARALLEL PROPERTY STRINGS AUTO ON OFF)
if(NOT DEFINED HDF5_PREFER_PARALLEL AND MPS_ENABLE_MPI AND NOT MPS_HDF5_PARALLEL STREQUAL "OFF")
  set(HDF5_PREFER_PARALLEL TRUE)
endif()
find_package(HDF5 REQUIRED COMPONENTS C)

# --- toml++ (case files): Debian's libtomlplusplus-dev, used header-only -------------
# .deps/include is where a machine without the package (the GPU machines) takes a copy
# of the same headers.
find_path(MPS_TOMLPLUSPLUS_INCLUDE toml++/toml.h HINTS ${CMAKE_SOURCE_DIR}/.deps/include)
if(NOT MPS_TOMLPLUSPLUS_INCLUDE)
  message(FATAL_ERROR "mpsflow: toml++ not found (Debian: apt-get install libtomlplusplus-dev)")
endif()

# --- MPI ----------------------------------------------------------------------------
set(MPS_HAVE_MPI OFF)
if(MPS_ENABLE_MPI)
  find_package(MPI COMPONENTS CXX)
  if(MPI_CXX_FOUND)
    set(MPS_HAVE_MPI ON)
  else()
    message(WARNING "mpsflow: MPI not found, multi-rank runs disabled (MPS_ENABLE_MPI)")
  endif()
endif()

# Parallel HDF5 output needs both MPI and a parallel library (HDF5_IS_PARALLEL).
set(MPS_HAVE_PARALLEL_HDF5 OFF)
if(MPS_HAVE_MPI AND HDF5_IS_PARALLEL AND NOT MPS_HDF5_PARALLEL STREQUAL "OFF")
  set(MPS_HAVE_PARALLEL_HDF5 ON)
elseif(MPS_HDF5_PARALLEL STREQUAL "ON")
  message(FATAL_ERROR "mpsflow: MPS_HDF5_PARALLEL=ON needs MPI (MPI=${MPS_HAVE_MPI}) and a "
                      "parallel HDF5 (found ${HDF5_C_INCLUDE_DIRS}, HDF5_IS_PARALLEL="
                      "${HDF5_IS_PARALLEL}; Debian: apt-get install libhdf5-openmpi-dev)")
endif()

set(MPS_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)

# --- core library: physics, case files, CPU path, I/O -------------------------------
file(GLOB MPS_CORE_SOURCES CONFIGURE_DEPENDS
     src/physics/*.cpp src/neighbour/*.cpp src/case/*.cpp src/geometry/*.cpp src/cpu/*.cpp src/io/*.cpp src/solver/*.cpp
     src/motion/*.cpp)
# The version and commit in one generated source, so that a new commit recompiles it alone;
# written at every build (tools/build_info.cmake), so a binary names the commit it was
# built from, "+dirty" with uncommitted changes.
set(MPS_BUILD_INFO ${CMAKE_BINARY_DIR}/generated/build_info.cpp)
set(MPS_BUILD_INFO_ARGS -DIN=${CMAKE_SOURCE_DIR}/src/build_info.cpp.in -DOUT=${MPS_BUILD_INFO}
    -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DPROJECT_VERSION=${PROJECT_VERSION})
execute_process(COMMAND ${CMAKE_COMMAND} ${MPS_BUILD_INFO_ARGS} -P
                        ${CMAKE_SOURCE_DIR}/tools/build_info.cmake)
add_custom_target(mps_build_info
  COMMAND ${CMAKE_COMMAND} ${MPS_BUILD_INFO_ARGS} -P ${CMAKE_SOURCE_DIR}/tools/build_info.cmake
  BYPRODUCTS ${MPS_BUILD_INFO} COMMENT "build_info.cpp: the commit of this build" VERBATIM)
add_library(mps_core STATIC ${MPS_CORE_SOURCES} ${MPS_BUILD_INFO})
add_dependencies(mps_core mps_build_info)
target_include_directories(mps_core PUBLIC include PRIVATE src)
target_include_directories(mps_core SYSTEM PRIVATE ${MPS_TOMLPLUSPLUS_INCLUDE})
# -fno-math-errno lets sqrt vectorise in the SIMD density loop.
target_compile_options(mps_core PRIVATE ${MPS_WARNINGS} -fno-math-errno
                                        $<$<BOOL:${MPS_NATIVE}>:-march=native>)
target_link_libraries(mps_core PUBLIC HDF5::HDF5)
# The SIMD passes (density; viscosity, collision, gradient: src/cpu/*_simd.cpp):
# approximate reciprocal and square root with a Newton step (-mrecip under -ffast-math; float accuracy, checked against brute force), which lets
# the masked vector loop skip the division and square-root units: about 5x per candidate.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/cpu/number_density_simd.cpp src/cpu/momentum_simd.cpp PROPERTIES
    COMPILE_OPTIONS "-ffast-math;-fno-finite-math-only;-mrecip")
endif()
if(MPS_DOUBLE)
  target_compile_definitions(mps_core PUBLIC MPS_DOUBLE)
endif()
if(MPS_HAVE_PARALLEL_HDF5)
  # hdf5.h includes mpi.h; the case reader accepts output.parallel_hdf5 = true.
  target_link_libraries(mps_core PUBLIC MPI::MPI_CXX)
  target_compile_definitions(mps_core PUBLIC MPS_HAVE_PARALLEL_HDF5)
endif()
if(MPS_HAVE_OPENMP)
  target_link_libraries(mps_core PUBLIC OpenMP::OpenMP_CXX)
endif()
find_package(Threads REQUIRED)
target_link_libraries(mps_core PUBLIC Threads::Threads)

# --- CUDA backend -------------------------------------------------------------------
if(MPS_HAVE_CUDA)
  file(GLOB MPS_CUDA_SOURCES CONFIGURE_DEPENDS cuda/*.cu cuda/*.cpp)
endif()
if(MPS_HAVE_CUDA AND NOT MPS_CUDA_SOURCES)
  set(MPS_HAVE_CUDA OFF)
endif()
if(MPS_HAVE_CUDA)
  add_library(mps_cuda STATIC ${MPS_CUDA_SOURCES})
  target_include_directories(mps_cuda PUBLIC include PRIVATE cuda src)
  target_link_libraries(mps_cuda PUBLIC mps_core CUDA::cudart)
  target_compile_options(mps_cuda PRIVATE
    $<$<COMPILE_LANGUAGE:CUDA>:--expt-relaxed-constexpr -Xcompiler=-Wall,-Wextra --extended-lambda -lineinfo>
    $<$<COMPILE_LANGUAGE:CXX>:${MPS_WARNINGS}>)
  target_compile_definitions(mps_core PUBLIC MPS_HAVE_CUDA)
endif()

# --- backend choice: make_solver() over the CPU and (when built) CUDA solvers ---------
add_library(mps_backends STATIC src/backends.cpp)
target_compile_options(mps_backends PRIVATE ${MPS_WARNINGS})
target_include_directories(mps_backends PRIVATE src)
target_link_libraries(mps_backends PUBLIC mps_core)
if(MPS_HAVE_CUDA)
  target_link_libraries(mps_backends PUBLIC mps_cuda)
endif()

# --- MPI decomposition --------------------------------------------------------------
if(MPS_HAVE_MPI)
  file(GLOB MPS_MPI_SOURCES CONFIGURE_DEPENDS src/mpi/*.cpp)
  if(MPS_MPI_SOURCES)
    add_library(mps_mpi STATIC ${MPS_MPI_SOURCES})
    target_include_directories(mps_mpi PUBLIC include PRIVATE src)
    target_compile_options(mps_mpi PRIVATE ${MPS_WARNINGS})
    # Below the application layer: mps_app (the run driver) links mps_mpi, never back.
    target_link_libraries(mps_mpi PUBLIC mps_backends MPI::MPI_CXX)
    target_compile_definitions(mps_mpi PUBLIC MPS_HAVE_MPI)
  else()
    set(MPS_HAVE_MPI OFF)
  endif()
endif()

# --- application layer: backend choice and the run driver ---------------------------
file(GLOB MPS_APP_SOURCES CONFIGURE_DEPENDS src/app/*.cpp)
add_library(mps_app STATIC ${MPS_APP_SOURCES})
target_include_directories(mps_app PUBLIC include src)
target_compile_options(mps_app PRIVATE ${MPS_WARNINGS})
target_link_libraries(mps_app PUBLIC mps_backends)
if(MPS_HAVE_MPI)
  target_link_libraries(mps_app PUBLIC mps_mpi)
endif()

add_executable(mpsflow src/main.cpp)
target_compile_options(mpsflow PRIVATE ${MPS_WARNINGS})
target_link_libraries(mpsflow PRIVATE mps_app)

# --- benchmarks -----------------------------------------------------------------
if(EXISTS ${CMAKE_SOURCE_DIR}/profiling/CMakeLists.txt)
  add_subdirectory(profiling)
endif()

# --- tests --------------------------------------------------------------------------
if(MPS_ENABLE_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

message(STATUS "mpsflow: CUDA=${MPS_HAVE_CUDA} OpenMP=${MPS_HAVE_OPENMP} MPI=${MPS_HAVE_MPI} "
               "parallel HDF5=${MPS_HAVE_PARALLEL_HDF5} double=${MPS_DOUBLE}")
