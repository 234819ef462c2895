# Per-configuration flags of the Cortex-M4F toolchain (cortex-m4f.cmake), read by CMake after
# its compiler defaults so that they replace them. Release and MinSizeRel optimise for size:
# on a microcontroller flash and instruction fetch usually dominate.
set(CMAKE_C_FLAGS_RELEASE_INIT "-Os -DNDEBUG")
set(CMAKE_C_FLAGS_MINSIZEREL_INIT "-Os -DNDEBUG")
set(CMAKE_C_FLAGS_RELWITHDEBINFO_INIT "-O2 -g -DNDEBUG")
set(CMAKE_C_FLAGS_DEBUG_INIT "-Og -g")
set(CMAKE_CXX_FLAGS_RELEASE_INIT "-Os -DNDEBUG")
set(CMAKE_CXX_FLAGS_MINSIZEREL_INIT "-Os -DNDEBUG")
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO_INIT "-O2 -g -DNDEBUG")
set(CMAKE_CXX_FLAGS_DEBUG_INIT "-Og -g")
