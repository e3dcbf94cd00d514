# cmake -DPLIANT=... -DSCENE=... -DSTEPS=... -DREFERENCE=... -DTOL=... -DOUT=... -P this
execute_process(COMMAND ${PLIANT} run ${SCENE} --steps ${STEPS} --quiet --dump-state ${OUT}
  RESULT_VARIABLE run_result)
if(NOT run_result EQUAL 0)
  message(FATAL_ERROR "pliant run ${SCENE} exited with ${run_result}")
endif()
execute_process(COMMAND ${PLIANT} compare-state ${REFERENCE} ${OUT} --tol ${TOL}
  RESULT_VARIABLE compare_result)
if(NOT compare_result EQUAL 0)
  message(FATAL_ERROR "state of ${SCENE} after ${STEPS} steps differs from ${REFERENCE}")
endif()
