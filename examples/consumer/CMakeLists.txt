# A firmware-style consumer of the installed C package: cmake -DCMAKE_PREFIX_PATH=<prefix>.
cmake_minimum_required(VERSION 3.16)
project(tricept_consumer C)
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

find_package(tricept 0.2 CONFIG REQUIRED)
message(STATUS "tricept ${tricept_VERSION}: model ${tricept_MODEL_NAME}, ${tricept_REAL}")

add_executable(consumer main.c)
target_compile_options(consumer PRIVATE -Wall -Wextra -pedantic -Werror)
target_link_libraries(consumer PRIVATE tricept::core tricept::generated)
