# find_package(locus) from an install tree, in a separate project: every stage
# class in one PCL pipeline (run_consumer.cmake).
add_test(NAME consumer_project
         COMMAND "${CMAKE_COMMAND}" -DBINARY_DIR=${PROJECT_BINARY_DIR}
                 -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work
                 -DGENERATOR=${CMAKE_GENERATOR}
                 -DVERSION=${PROJECT_VERSION}
                 -DTOOL=${LOCUS_BUILD_APPS}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
set_tests_properties(consumer_project PROPERTIES LABELS install TIMEOUT 600)
