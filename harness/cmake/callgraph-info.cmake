# Call graphs for the worst-case stack analysis (tricept/bench/stack.py, docs/embedding.md, "Stack"):
# GCC writes beside every object a .ci file (-fcallgraph-info=su: each function's frame and its
# calls) and a .su file (-fstack-usage). Included after the harness's project() by
#
#   cmake ... -DCMAKE_PROJECT_tricept_INCLUDE=<this file>
#
# (tricept bench --target cortex-m4f does), so that it applies to tricept_core and
# tricept_generated only; the compiled code does not change. Needs GCC 10 or later.
if(CMAKE_C_COMPILER_ID STREQUAL "GNU" AND CMAKE_C_COMPILER_VERSION VERSION_GREATER_EQUAL 10)
  add_compile_options(-fstack-usage -fcallgraph-info=su)
else()
  message(WARNING "callgraph-info.cmake: ${CMAKE_C_COMPILER_ID} ${CMAKE_C_COMPILER_VERSION} has no -fcallgraph-info")
endif()
