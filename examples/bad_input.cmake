# Every example must refuse a missing file and a malformed one: a non-zero
# exit and one line on stderr that starts with "error:".
# Variables: DIR (the examples' folder), NAMES (comma-separated), WORK_DIR.
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")
file(WRITE "${WORK_DIR}/malformed.xyz" "0 0 0\n1 one 0\n")
string(REPLACE "," ";" names "${NAMES}")
foreach(name IN LISTS names)
  foreach(input "${WORK_DIR}/missing.pcd" "${WORK_DIR}/malformed.xyz")
    execute_process(COMMAND "${DIR}/example_${name}" "${input}"
                    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
    string(STRIP "${err}" line)
    if(rc EQUAL 0 OR NOT line MATCHES "^error: [^\n]+$")
      message(FATAL_ERROR "example_${name} ${input}: exit ${rc}, stderr:\n${err}")
    endif()
  endforeach()
endforeach()
message(STATUS "every example refused bad input")
