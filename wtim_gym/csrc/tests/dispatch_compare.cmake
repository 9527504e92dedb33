# ctest's dispatch check (cmake -DCLONES=... -DPLAIN=... -P this file): run dispatch_check built
# against the library with its CPU-dispatched clones and against the baseline-only copy
# (-DWTIM__HOT=), and require the same digest of every output bit.
foreach(exe CLONES PLAIN)
  execute_process(COMMAND ${${exe}} RESULT_VARIABLE rc OUTPUT_VARIABLE out_${exe})
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${${exe}} failed (${rc}):\n${out_${exe}}")
  endif()
endforeach()
if(NOT out_CLONES STREQUAL out_PLAIN)
  message(FATAL_ERROR "the dispatched clones and the baseline build differ:\n"
                      "clones:   ${out_CLONES}baseline: ${out_PLAIN}")
endif()
message(STATUS "dispatched clones and baseline agree: ${out_CLONES}")
