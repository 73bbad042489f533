# A tiny downstream project: find_package(locus) against an install tree.
cmake_minimum_required(VERSION 3.16)
project(locus_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(locus REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE locus::locus)
