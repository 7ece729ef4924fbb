# ROS 2 logs without ROS 2 (dvlinit::ros2): MCAP files (own reader and writer, after the public
# MCAP specification), rosbag2 SQLite folders and .db3 files, and the CDR of the message types
# dvlinit reads (DVL twists, odometry, /tf_static) and writes (TwistWithCovarianceStamped).
# Debian's libzstd, liblz4, libsqlite3 and yaml-cpp, found as paths (as cmake/dvlinitRosbag.cmake
# does) so that the library links them privately and is still exported; no ROS package.
find_path(DVLINIT_ZSTD_INCLUDE zstd.h)
find_library(DVLINIT_ZSTD_LIB zstd)
find_path(DVLINIT_LZ4_INCLUDE lz4frame.h)
find_library(DVLINIT_LZ4_LIB lz4)
find_path(DVLINIT_SQLITE_INCLUDE sqlite3.h)
find_library(DVLINIT_SQLITE_LIB sqlite3)
find_path(DVLINIT_YAML_INCLUDE yaml-cpp/yaml.h)
find_library(DVLINIT_YAML_LIB yaml-cpp)
foreach(v DVLINIT_ZSTD_INCLUDE DVLINIT_ZSTD_LIB DVLINIT_LZ4_INCLUDE DVLINIT_LZ4_LIB
          DVLINIT_SQLITE_INCLUDE DVLINIT_SQLITE_LIB DVLINIT_YAML_INCLUDE DVLINIT_YAML_LIB)
  if(NOT ${v})
    message(FATAL_ERROR "dvlinit::ros2 needs ${v} (libzstd-dev liblz4-dev libsqlite3-dev "
                        "libyaml-cpp-dev; scripts/setup.sh installs them)")
  endif()
endforeach()

dvlinit_library(ros2
  SOURCES src/crc32.cpp src/mapped_file.cpp src/chunk_codec.cpp src/mcap_reader.cpp
          src/mcap_summary.cpp src/mcap_writer.cpp src/cdr.cpp src/msgdef.cpp src/messages.cpp
          src/db3_reader.cpp src/db3_writer.cpp src/log.cpp src/log_read.cpp src/log_decode.cpp
  PUBLIC_LIBS dvlinit::core
  PRIVATE_LIBS ${DVLINIT_ZSTD_LIB} ${DVLINIT_LZ4_LIB} ${DVLINIT_SQLITE_LIB} ${DVLINIT_YAML_LIB})
target_include_directories(dvlinit_ros2 SYSTEM PRIVATE ${DVLINIT_ZSTD_INCLUDE} ${DVLINIT_LZ4_INCLUDE}
                           ${DVLINIT_SQLITE_INCLUDE} ${DVLINIT_YAML_INCLUDE})
dvlinit_sanitize(dvlinit_ros2)
