cmake_minimum_required(VERSION 3.16)
project(tricept_harness C)

# Which model's generated code to build against: the shipped one by default.
set(TRICEPT_GENERATED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../generated_c" CACHE PATH "folder written by tricept generate")
set(TRICEPT_MODEL_NAME "tricept" CACHE STRING "the model's name (prefix of every generated symbol)")
option(TRICEPT_WERROR "treat warnings as errors" ON)
option(TRICEPT_SANITIZE "build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

add_compile_options(-Wall -Wextra -pedantic)
if(TRICEPT_WERROR)
  add_compile_options(-Werror)
endif()
if(TRICEPT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

if(NOT EXISTS "${TRICEPT_GENERATED_DIR}/${TRICEPT_MODEL_NAME}.h")
  message(FATAL_ERROR "${TRICEPT_GENERATED_DIR}/${TRICEPT_MODEL_NAME}.h not found: run tricept generate")
endif()
string(TOUPPER "${TRICEPT_MODEL_NAME}" TRICEPT_MODEL_NAME_UPPER)
configure_file(include/tricept_model.h.in "${CMAKE_CURRENT_BINARY_DIR}/tricept_model.h" @ONLY)

file(GLOB TRICEPT_GENERATED_SOURCES CONFIGURE_DEPENDS "${TRICEPT_GENERATED_DIR}/*.c")
add_library(tricept_generated STATIC ${TRICEPT_GENERATED_SOURCES})
target_include_directories(tricept_generated PUBLIC "${TRICEPT_GENERATED_DIR}" "${CMAKE_CURRENT_BINARY_DIR}"
                           "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(tricept_generated PUBLIC m)

# The core: no heap, no global state (checked by the tests' link map and by ASan builds).
add_library(tricept_core STATIC src/status.c src/th_model.c src/cldk.c src/path.c src/controller.c)
target_include_directories(tricept_core PUBLIC include src)
target_link_libraries(tricept_core PUBLIC tricept_generated)

# Simulation only: plant, environment, closed loop.
add_library(tricept_sim STATIC src/plant.c src/sim.c)
target_link_libraries(tricept_sim PUBLIC tricept_core)

# One shared library for the command line (ctypes), with the whole harness and model.
add_library(tricept_harness SHARED src/status.c src/th_model.c src/cldk.c src/path.c src/controller.c
            src/plant.c src/sim.c ${TRICEPT_GENERATED_SOURCES})
target_include_directories(tricept_harness PRIVATE include src "${TRICEPT_GENERATED_DIR}" "${CMAKE_CURRENT_BINARY_DIR}")
target_link_libraries(tricept_harness PRIVATE m)

enable_testing()
add_executable(test_generated tests/test_generated.c)
target_link_libraries(test_generated tricept_generated)
add_test(NAME generated COMMAND test_generated)
add_executable(sim_check apps/sim_check.c)
target_link_libraries(sim_check tricept_sim)
add_test(NAME sim_check COMMAND sim_check)

foreach(t math cldk controller contract)
  add_executable(test_${t} tests/test_${t}.c)
  target_link_libraries(test_${t} tricept_sim)
  add_test(NAME ${t} COMMAND test_${t})
endforeach()
