# CMake toolchain file: bare-metal Arm Cortex-M4F (Armv7E-M, single-precision FPU, hard-float ABI)
# with the GNU Arm Embedded toolchain (Debian: apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi).
#
#   cmake -S examples/cortex-m4f -B build-m4f   # examples/cortex-m4f uses this file by default
#   cmake -S my_firmware -B build -DCMAKE_TOOLCHAIN_FILE=$PWD/harness/cmake/cortex-m4f.cmake
#
# The target flags are CMAKE_C_FLAGS_INIT: add your own flags with add_compile_options() or
# CMAKE_C_FLAGS_<CONFIG>, not by setting CMAKE_C_FLAGS, which would replace them.
# Set TRICEPT_ARM_PREFIX (cache or environment) to use a toolchain that is not on PATH, e.g.
# /opt/arm-gnu-toolchain/bin/arm-none-eabi-. Release is -O2 -fno-math-errno (speed: the control
# cycle's instructions; cortex-m4f-flags.cmake says why), MinSizeRel -Os, RelWithDebInfo -O2 -g.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_CROSSCOMPILING ON)

if(NOT TRICEPT_ARM_PREFIX)
  if(DEFINED ENV{TRICEPT_ARM_PREFIX})
    set(TRICEPT_ARM_PREFIX "$ENV{TRICEPT_ARM_PREFIX}")
  else()
    set(TRICEPT_ARM_PREFIX "arm-none-eabi-")
  endif()
endif()
set(TRICEPT_ARM_PREFIX "${TRICEPT_ARM_PREFIX}" CACHE STRING "prefix of the arm-none-eabi tools")

set(CMAKE_C_COMPILER "${TRICEPT_ARM_PREFIX}gcc")
set(CMAKE_CXX_COMPILER "${TRICEPT_ARM_PREFIX}g++")
set(CMAKE_ASM_COMPILER "${TRICEPT_ARM_PREFIX}gcc")
set(CMAKE_AR "${TRICEPT_ARM_PREFIX}ar" CACHE FILEPATH "archiver")
set(CMAKE_RANLIB "${TRICEPT_ARM_PREFIX}ranlib" CACHE FILEPATH "ranlib")
set(CMAKE_OBJCOPY "${TRICEPT_ARM_PREFIX}objcopy" CACHE FILEPATH "objcopy")
set(CMAKE_SIZE "${TRICEPT_ARM_PREFIX}size" CACHE FILEPATH "size")

# No operating system to link test programs against: compiler checks build a static library.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(TRICEPT_M4F_FLAGS "-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16")
# -ffunction-sections/-fdata-sections with --gc-sections drop the generated files' unused
# helpers (work sizes, sparsity, names) from a firmware image.
set(CMAKE_C_FLAGS_INIT "${TRICEPT_M4F_FLAGS} -ffunction-sections -fdata-sections")
set(CMAKE_CXX_FLAGS_INIT "${TRICEPT_M4F_FLAGS} -ffunction-sections -fdata-sections")
set(CMAKE_ASM_FLAGS_INIT "${TRICEPT_M4F_FLAGS}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${TRICEPT_M4F_FLAGS} -Wl,--gc-sections")

# CMake's GNU compiler module appends its own defaults (Release: -O3) to the *_INIT values a
# toolchain file sets, and the last -O wins; the per-configuration flags are therefore set in a
# rules-override file, which CMake reads after those defaults.
set(CMAKE_USER_MAKE_RULES_OVERRIDE "${CMAKE_CURRENT_LIST_DIR}/cortex-m4f-flags.cmake")

# Headers and libraries come from the toolchain's sysroot only; programs (cmake, python) from the host.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
