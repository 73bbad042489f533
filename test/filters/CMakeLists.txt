add_executable(explore_outliers explore_outliers.cpp)
target_link_libraries(explore_outliers PRIVATE locus::filters locus::synth)
