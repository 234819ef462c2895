# Per-configuration flags of the Cortex-M4F toolchain (cortex-m4f.cmake), read by CMake after
# its compiler defaults so that they replace them. Release optimises for speed: at -O2 one
# control cycle (th_cldk_step, th_path_eval, th_ctrl_step) runs 0.87 of the instructions it runs
# at -Os, for 12 % more flash in the generated code and 23 % in the core, and -fno-math-errno makes sqrtf one VSQRT.F32 (the library checks
# its inputs and never reads errno). MinSizeRel optimises for size.
set(CMAKE_C_FLAGS_RELEASE_INIT "-O2 -fno-math-errno -DNDEBUG")
set(CMAKE_C_FLAGS_MINSIZEREL_INIT "-Os -DNDEBUG")
set(CMAKE_C_FLAGS_RELWITHDEBINFO_INIT "-O2 -g -DNDEBUG")
set(CMAKE_C_FLAGS_DEBUG_INIT "-Og -g")
set(CMAKE_CXX_FLAGS_RELEASE_INIT "-O2 -fno-math-errno -DNDEBUG")
set(CMAKE_CXX_FLAGS_MINSIZEREL_INIT "-Os -DNDEBUG")
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO_INIT "-O2 -g -DNDEBUG")
set(CMAKE_CXX_FLAGS_DEBUG_INIT "-Og -g")
