# A tiny downstream project: proves that an installed dvlinit is usable with
# find_package(dvlinit) and namespaced targets, the Torch side too when the
# package was built with it (DVLINIT_WITH_TORCH, set by dvlinitConfig.cmake).
cmake_minimum_required(VERSION 3.18)
project(dvlinit_consumer LANGUAGES CXX)
find_package(dvlinit REQUIRED)
message(STATUS "dvlinit data folder: ${dvlinit_DATA_DIR}")
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE dvlinit::pipeline)
if(DVLINIT_WITH_TORCH)
  add_executable(consumer_neural neural.cpp)
  # dvlinit::models: the raw TorchScript outputs of --models-io (compare_models.py).
  target_link_libraries(consumer_neural PRIVATE dvlinit::neural dvlinit::parameter_files dvlinit::trainer
                                                dvlinit::models)
endif()
