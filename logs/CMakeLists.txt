# Vehicle logs: every format dvlinit reads and writes, and the streams they are read into.
# Two libraries, so that the estimator can take streams without linking any reader:
#   streams: the in-memory streams, valid spans, resampling, calibration windows and axes
#            conventions (no file, no format);
#   logs:    the readers and writers of every format (A-KIT folders, CSV and column maps, ROS 1
#            bags), through one read_log. Only this library links rosbag (and the ROS 2 storage
#            and compression libraries).
# ROS 2 storage (MCAP, rosbag2 SQLite) and CDR: dvlinit::ros2, linked privately by dvlinit::logs.
add_subdirectory(ros2)

dvlinit_library(streams
  SOURCES src/frames.cpp src/streams.cpp src/vehicle_log.cpp
  PUBLIC_LIBS dvlinit::core)
dvlinit_sanitize(dvlinit_streams)

dvlinit_library(logs
  SOURCES src/akit.cpp src/read.cpp src/csv_map.cpp src/ros2_log.cpp src/tf_chain.cpp
    src/log_trajectory.cpp
  PUBLIC_LIBS dvlinit::streams
  PRIVATE_LIBS dvlinit::toml dvlinit::ros2)
dvlinit_sanitize(dvlinit_logs)
# ROS 1 bags (ros1.hpp), when Debian's rosbag_storage is installed (cmake/dvlinitRosbag.cmake).
if(DVLINIT_HAVE_ROSBAG)
  target_sources(dvlinit_logs PRIVATE src/ros1.cpp)
  target_link_libraries(dvlinit_logs PRIVATE ${DVLINIT_ROSBAG_LIBRARIES})
  target_include_directories(dvlinit_logs SYSTEM PRIVATE ${DVLINIT_ROSBAG_INCLUDE_DIRS})
  target_compile_definitions(dvlinit_logs PUBLIC DVLINIT_WITH_ROS1=1)
endif()

# The readers' speed (scripts/bench.sh --only logs): a mission MCAP written, and any log read
# through read_log; bench/ itself is built with LibTorch only.
add_executable(log_bench tools/log_bench.cpp)
target_link_libraries(log_bench PRIVATE dvlinit::logs dvlinit::ros2)
dvlinit_set_warnings(log_bench)
dvlinit_sanitize(log_bench)
dvlinit_test_target(log_bench)  # tests write their MCAP missions with it
