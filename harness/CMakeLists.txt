cmake_minimum_required(VERSION 3.16)

# Which model's generated code to build against: the shipped one by default. The version is
# the toolchain's that generated it (stamped in the generated header).
set(TRICEPT_GENERATED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../generated_c" CACHE PATH "folder written by tricept generate")
file(GLOB _tricept_binding "${TRICEPT_GENERATED_DIR}/tricept-model.h")
if(NOT _tricept_binding)
  # tricept generate writes the binding header next to the model's code: nothing to configure.
  message(FATAL_ERROR "${TRICEPT_GENERATED_DIR}/tricept-model.h not found: run tricept generate --out ${TRICEPT_GENERATED_DIR}")
endif()
file(STRINGS "${TRICEPT_GENERATED_DIR}/tricept-model.h" _tricept_include REGEX "^#include \"[a-z][a-z0-9_]*\\.h\"$")
string(REGEX REPLACE "^#include \"([a-z0-9_]+)\\.h\"$" "\\1" TRICEPT_MODEL_NAME "${_tricept_include}")
string(TOUPPER "${TRICEPT_MODEL_NAME}" _tricept_upper)
file(STRINGS "${TRICEPT_GENERATED_DIR}/${TRICEPT_MODEL_NAME}.h" _tricept_version
     REGEX "^#define ${_tricept_upper}_TRICEPT_VERSION \"[0-9.]+\"$")
string(REGEX REPLACE ".*\"([0-9.]+)\"$" "\\1" _tricept_version "${_tricept_version}")
project(tricept VERSION ${_tricept_version} LANGUAGES C)

set(TRICEPT_REAL "double" CACHE STRING "scalar type of the generated code and the harness: double or float")
set_property(CACHE TRICEPT_REAL PROPERTY STRINGS double float)
option(TRICEPT_CORE_ONLY "build only the core and the generated code (no simulation, tests or apps): for cross builds" OFF)
option(TRICEPT_WERROR "treat warnings as errors" ON)
option(TRICEPT_SANITIZE "build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TRICEPT_FUZZ "build only the libFuzzer targets of fuzz/ (needs clang): everything instrumented with ASan and UBSan" OFF)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT TRICEPT_CORE_ONLY)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

if(NOT TRICEPT_REAL STREQUAL "double" AND NOT TRICEPT_REAL STREQUAL "float")
  message(FATAL_ERROR "TRICEPT_REAL must be double or float, got '${TRICEPT_REAL}'")
endif()

add_compile_options(-Wall -Wextra -pedantic)
if(TRICEPT_REAL STREQUAL "float")
  # Any double that slips into a float build is an error: on a single-precision FPU it runs in software.
  add_compile_options(-Wdouble-promotion -Wfloat-conversion)
endif()
if(TRICEPT_WERROR)
  add_compile_options(-Werror)
endif()
if(TRICEPT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(TRICEPT_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "TRICEPT_FUZZ needs clang for libFuzzer (CC=clang), got ${CMAKE_C_COMPILER_ID}")
  endif()
  # Coverage for the fuzzer in every object, and any undefined behaviour or bad access a crash.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

file(GLOB TRICEPT_GENERATED_SOURCES CONFIGURE_DEPENDS "${TRICEPT_GENERATED_DIR}/*.c")
file(GLOB TRICEPT_GENERATED_HEADERS CONFIGURE_DEPENDS "${TRICEPT_GENERATED_DIR}/*.h")
include(GNUInstallDirs)
set(TRICEPT_INSTALL_INCLUDEDIR "${CMAKE_INSTALL_INCLUDEDIR}/tricept")
add_library(tricept_generated STATIC ${TRICEPT_GENERATED_SOURCES})
add_library(tricept::generated ALIAS tricept_generated)
set_target_properties(tricept_generated PROPERTIES EXPORT_NAME generated)
target_include_directories(tricept_generated PUBLIC "$<BUILD_INTERFACE:${TRICEPT_GENERATED_DIR}>"
                           "$<INSTALL_INTERFACE:${TRICEPT_INSTALL_INCLUDEDIR}>")
target_link_libraries(tricept_generated PUBLIC m)
# The one switch: casadi_real is th_real, in the library and in everything that links it.
target_compile_definitions(tricept_generated PUBLIC casadi_real=${TRICEPT_REAL})

# The core: no heap, no global state (checked by the tests' link map and by ASan builds).
add_library(tricept_core STATIC src/status.c src/th_model.c src/cldk.c src/dk.c src/path.c src/controller.c src/ctrl_fused.c src/ctrl_separate.c
            src/monitor.c)
add_library(tricept::core ALIAS tricept_core)
set_target_properties(tricept_core PROPERTIES EXPORT_NAME core)
target_include_directories(tricept_core PUBLIC "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>"
                           "$<INSTALL_INTERFACE:${TRICEPT_INSTALL_INCLUDEDIR}>"
                           PRIVATE src)
target_link_libraries(tricept_core PUBLIC tricept_generated)
set(TRICEPT_INSTALL_TARGETS tricept_generated tricept_core)
set(TRICEPT_CORE_HEADERS include/th_status.h include/th_dk.h include/th_cldk.h include/th_path.h include/th_ctrl.h
    include/th_monitor.h)

if(NOT TRICEPT_CORE_ONLY)
  # Simulation only: plant, environment, closed loop.
  add_library(tricept_sim STATIC src/plant.c src/sim.c src/faults.c src/workspace.c)
  add_library(tricept::sim ALIAS tricept_sim)
  set_target_properties(tricept_sim PROPERTIES EXPORT_NAME sim)
  target_include_directories(tricept_sim PRIVATE src)
  target_link_libraries(tricept_sim PUBLIC tricept_core)
  list(APPEND TRICEPT_INSTALL_TARGETS tricept_sim)
  list(APPEND TRICEPT_CORE_HEADERS include/th_sim.h include/th_workspace.h include/th.h)
endif()

# The C package: cmake --install gives headers, static libraries, find_package(tricept CONFIG)
# (tricept::core, tricept::generated, tricept::sim) and tricept.pc for pkg-config.
install(TARGETS ${TRICEPT_INSTALL_TARGETS} EXPORT tricept-targets
        ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}")
install(FILES ${TRICEPT_CORE_HEADERS} ${TRICEPT_GENERATED_HEADERS} DESTINATION "${TRICEPT_INSTALL_INCLUDEDIR}")
install(EXPORT tricept-targets NAMESPACE tricept:: DESTINATION "${CMAKE_INSTALL_LIBDIR}/cmake/tricept")
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/tricept-config.cmake.in "${CMAKE_CURRENT_BINARY_DIR}/tricept-config.cmake"
                              INSTALL_DESTINATION "${CMAKE_INSTALL_LIBDIR}/cmake/tricept")
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/tricept-config-version.cmake"
                                 COMPATIBILITY SameMinorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/tricept-config.cmake" "${CMAKE_CURRENT_BINARY_DIR}/tricept-config-version.cmake"
        DESTINATION "${CMAKE_INSTALL_LIBDIR}/cmake/tricept")
set(TRICEPT_PC_LIBS "-ltricept_core -ltricept_generated -lm")
if(NOT TRICEPT_CORE_ONLY)
  set(TRICEPT_PC_LIBS "-ltricept_sim ${TRICEPT_PC_LIBS}")
endif()
configure_file(cmake/tricept.pc.in "${CMAKE_CURRENT_BINARY_DIR}/tricept.pc" @ONLY)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/tricept.pc" DESTINATION "${CMAKE_INSTALL_LIBDIR}/pkgconfig")

if(TRICEPT_CORE_ONLY)
  return()
endif()

if(TRICEPT_FUZZ)
  # docs/reliability.md, "Fuzzing": one libFuzzer executable per public entry point fuzzed.
  foreach(t dk cldk ctrl workspace base_params)
    add_executable(fuzz_${t} fuzz/fuzz_${t}.c)
    target_include_directories(fuzz_${t} PRIVATE src)
    target_link_libraries(fuzz_${t} tricept_sim)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  endforeach()
  return()
endif()

if(TRICEPT_REAL STREQUAL "double")
  # One shared library for the command line (ctypes mirrors the structs in double).
  add_library(tricept_harness SHARED src/status.c src/th_model.c src/cldk.c src/dk.c src/path.c src/controller.c src/ctrl_fused.c src/ctrl_separate.c
              src/monitor.c src/plant.c src/sim.c src/faults.c src/workspace.c ${TRICEPT_GENERATED_SOURCES})
  target_include_directories(tricept_harness PRIVATE include src "${TRICEPT_GENERATED_DIR}")
  target_compile_definitions(tricept_harness PRIVATE casadi_real=double)
  target_link_libraries(tricept_harness PRIVATE m)
endif()

enable_testing()
add_executable(test_generated tests/test_generated.c)
target_link_libraries(test_generated tricept_generated)
add_test(NAME generated COMMAND test_generated)
add_executable(sim_check apps/sim_check.c)
target_include_directories(sim_check PRIVATE src)
target_link_libraries(sim_check tricept_sim)
add_test(NAME sim_check COMMAND sim_check)

foreach(t math cldk dk controller contract workspace calibration monitor)
  add_executable(test_${t} tests/test_${t}.c)
  target_include_directories(test_${t} PRIVATE src)
  target_link_libraries(test_${t} tricept_sim)
  add_test(NAME ${t} COMMAND test_${t})
endforeach()
