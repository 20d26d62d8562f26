# Writes the generated build_info.cpp (src/build_info.cpp.in) with the commit the tree is
# at when the build runs, not when CMake configured it: "abc1234", "abc1234+dirty" where
# tracked files differ from it, or MPS_COMMIT from the environment (copies of a tree
# without its .git). configure_file leaves the file alone while the text is the same, so
# only a new commit recompiles it.
#   cmake -DIN=... -DOUT=... -DSOURCE_DIR=... -DPROJECT_VERSION=... -P tools/build_info.cmake
if(DEFINED ENV{MPS_COMMIT})
  set(MPS_GIT_COMMIT $ENV{MPS_COMMIT})
else()
  execute_process(COMMAND git rev-parse --short HEAD WORKING_DIRECTORY ${SOURCE_DIR}
                  OUTPUT_VARIABLE MPS_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(MPS_GIT_COMMIT)
    execute_process(COMMAND git diff --quiet HEAD -- WORKING_DIRECTORY ${SOURCE_DIR}
                    RESULT_VARIABLE dirty ERROR_QUIET)
    if(NOT dirty EQUAL 0)
      string(APPEND MPS_GIT_COMMIT "+dirty")
    endif()
  endif()
endif()
if(NOT MPS_GIT_COMMIT)
  set(MPS_GIT_COMMIT unknown)
endif()
configure_file(${IN} ${OUT} @ONLY)
