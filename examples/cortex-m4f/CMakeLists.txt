# Bare-metal Cortex-M4F example: the harness core and the generated code in a firmware that
# replays recorded control cycles under QEMU (mps2-an386), and a benchmark of each generated
# function. It builds for the Cortex-M4F with harness/cmake/cortex-m4f.cmake (the default
# toolchain file), or with TRICEPT_M4F_HOST=ON the same replay for this machine, to compare outputs:
#
#   cmake -S examples/cortex-m4f -B build-m4f                      # -DTRICEPT_REAL=double for double
#   cmake -S examples/cortex-m4f -B build-host -DTRICEPT_M4F_HOST=ON
#
# tricept/bench/mcu.py (tricept bench --target cortex-m4f, tests/bench/test_mcu.py) drives both.
cmake_minimum_required(VERSION 3.16)

option(TRICEPT_M4F_HOST "build the replay for this machine instead of the Cortex-M4F" OFF)
if(NOT TRICEPT_M4F_HOST AND NOT CMAKE_TOOLCHAIN_FILE)
  set(CMAKE_TOOLCHAIN_FILE "${CMAKE_CURRENT_SOURCE_DIR}/../../harness/cmake/cortex-m4f.cmake" CACHE FILEPATH
      "toolchain file")
endif()
project(tricept_cortex_m4f C)
if(NOT TRICEPT_M4F_HOST AND NOT CMAKE_CROSSCOMPILING)
  message(FATAL_ERROR "the toolchain file ${CMAKE_TOOLCHAIN_FILE} does not cross-compile; "
                      "for a host build set TRICEPT_M4F_HOST=ON")
endif()

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "build type (Release: -O2 -fno-math-errno on the target)" FORCE)
endif()
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

set(TRICEPT_HARNESS_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../../harness" CACHE PATH "the harness's CMake project")
set(TRICEPT_REAL "float" CACHE STRING "scalar type: float (the M4F's FPU) or double (in software)")
set(TRICEPT_M4F_FNBENCH_TABLE "" CACHE FILEPATH "fnbench_table.h written by tricept.bench.mcu; empty: no fnbench")
set(TRICEPT_M4F_STACK_SIZE "65536" CACHE STRING "bytes of main stack in the firmware")

option(TRICEPT_M4F_STACK_USAGE "compile with -fstack-usage (a .su file beside each object)" ON)
if(TRICEPT_M4F_STACK_USAGE)
  add_compile_options(-fstack-usage)
endif()

# A host build is for comparing numbers with the target's: the Cortex-M4F fuses a float product
# and add into one vfma.f32 wherever the generated code says TRICEPT_FMA (the compiler defines
# __FP_FAST_FMAF there), so the host's float build fuses the same ones with fmaf (correctly
# rounded, hence bit-identical), whatever its own FMA hardware.
if(NOT CMAKE_CROSSCOMPILING AND TRICEPT_REAL STREQUAL "float")
  add_compile_definitions(FP_FAST_FMAF=1)
endif()

# The harness's core and generated code as libraries tricept_core and tricept_generated; the
# define casadi_real=${TRICEPT_REAL} comes with them.
set(TRICEPT_CORE_ONLY ON CACHE BOOL "only the core and the generated code" FORCE)
add_subdirectory("${TRICEPT_HARNESS_DIR}" harness)
if(CMAKE_CROSSCOMPILING)
  # Position-independent code only costs on a firmware that is linked at a fixed address.
  set_target_properties(tricept_core tricept_generated PROPERTIES POSITION_INDEPENDENT_CODE OFF)
endif()

set(WARNINGS -Wall -Wextra -pedantic)
if(TRICEPT_REAL STREQUAL "float")
  list(APPEND WARNINGS -Wdouble-promotion -Wfloat-conversion)
endif()

# An object library: its objects (the vector table among them) are linked as they are.
add_library(replay_platform OBJECT platform_common.c)
if(CMAKE_CROSSCOMPILING)
  target_sources(replay_platform PRIVATE platform_m4f.c semihosting.c startup.c)
else()
  target_sources(replay_platform PRIVATE platform_host.c)
endif()
target_compile_options(replay_platform PRIVATE ${WARNINGS})
target_include_directories(replay_platform PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")

function(tricept_firmware name)
  add_executable(${name} ${ARGN})
  target_compile_options(${name} PRIVATE ${WARNINGS})
  target_link_libraries(${name} PRIVATE replay_platform tricept_core)
  if(CMAKE_CROSSCOMPILING)
    set_target_properties(${name} PROPERTIES SUFFIX ".elf")
    # Own startup (startup.c), no heap, no system calls: semihosting.c does the I/O.
    target_link_options(${name} PRIVATE -nostartfiles --specs=nano.specs
                        "-T${CMAKE_CURRENT_SOURCE_DIR}/mps2_an386.ld"
                        "-Wl,--defsym=STACK_SIZE=${TRICEPT_M4F_STACK_SIZE}"
                        "-Wl,-Map=$<TARGET_FILE_DIR:${name}>/${name}.map" -Wl,--print-memory-usage)
    target_link_libraries(${name} PRIVATE m)
  endif()
endfunction()

tricept_firmware(replay replay.c)

if(TRICEPT_M4F_FNBENCH_TABLE)
  get_filename_component(table_dir "${TRICEPT_M4F_FNBENCH_TABLE}" DIRECTORY)
  tricept_firmware(fnbench fnbench.c)
  target_include_directories(fnbench PRIVATE "${table_dir}")
endif()
