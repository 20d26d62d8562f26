// What this build is: the project version and the commit it was configured from
// (src/build_info.cpp.in, written by CMake; only that file recompiles when they change).
#pragma once

namespace mps {

const char* version();
const char* git_commit();

}  // namespace mps
