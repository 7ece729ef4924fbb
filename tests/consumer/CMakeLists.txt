# A tiny downstream project: proves that an installed dvlinit is usable with
# find_package(dvlinit) and namespaced targets.
cmake_minimum_required(VERSION 3.18)
project(dvlinit_consumer LANGUAGES CXX)
find_package(dvlinit REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE dvlinit::pipeline)
