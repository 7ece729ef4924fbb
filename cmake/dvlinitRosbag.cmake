# ROS 1 bags from Debian's packages (librosbag-storage-dev, libgeometry-msgs-dev, libnav-msgs-dev,
# libsensor-msgs-dev, libtf2-msgs-dev; no ROS master, no catkin): an imported target that states
# what they need.
# rosbag/bag.h includes pluginlib/class_loader.hpp from Debian's pluginlib-dev (ROS 2's pluginlib),
# whose headers, and those it includes, sit one folder deeper than they are included
# (../shared/ROS1_BAGS.md); Debian's rosbag_storage.pc requires a pluginlib.pc that does not exist.
find_path(DVLINIT_ROSBAG_INCLUDE rosbag/bag.h)
find_path(DVLINIT_TF2_MSGS_INCLUDE tf2_msgs/TFMessage.h)  # /tf_static (libtf2-msgs-dev)
find_path(DVLINIT_PLUGINLIB_INCLUDE pluginlib/class_loader.hpp PATH_SUFFIXES pluginlib)
find_library(DVLINIT_ROSBAG_STORAGE rosbag_storage)
find_library(DVLINIT_ROSCPP_SERIALIZATION roscpp_serialization)
find_library(DVLINIT_ROSTIME rostime)
find_library(DVLINIT_CPP_COMMON cpp_common)
find_library(DVLINIT_CONSOLE_BRIDGE console_bridge)
find_library(DVLINIT_CLASS_LOADER class_loader)
find_library(DVLINIT_AMENT_INDEX ament_index_cpp)
find_library(DVLINIT_BOOST_FILESYSTEM boost_filesystem)
set(_dvlinit_rosbag_vars DVLINIT_ROSBAG_INCLUDE DVLINIT_TF2_MSGS_INCLUDE DVLINIT_PLUGINLIB_INCLUDE
    DVLINIT_ROSBAG_STORAGE
    DVLINIT_ROSCPP_SERIALIZATION DVLINIT_ROSTIME DVLINIT_CPP_COMMON DVLINIT_CONSOLE_BRIDGE
    DVLINIT_CLASS_LOADER DVLINIT_AMENT_INDEX DVLINIT_BOOST_FILESYSTEM)
set(DVLINIT_HAVE_ROSBAG ON)
foreach(v ${_dvlinit_rosbag_vars})
  if(NOT ${v})
    set(DVLINIT_HAVE_ROSBAG OFF)
    message(STATUS "dvlinit: ROS bag support off (${v} not found; scripts/setup.sh installs the packages)")
    break()
  endif()
endforeach()
# As variables (paths), so that a library can use them privately and still be exported.
set(DVLINIT_ROSBAG_INCLUDE_DIRS ${DVLINIT_ROSBAG_INCLUDE} ${DVLINIT_PLUGINLIB_INCLUDE}
    /usr/include/class_loader /usr/include/rcpputils /usr/include/rcutils /usr/include/ament_index_cpp)
set(DVLINIT_ROSBAG_LIBRARIES ${DVLINIT_ROSBAG_STORAGE} ${DVLINIT_ROSCPP_SERIALIZATION} ${DVLINIT_ROSTIME}
    ${DVLINIT_CPP_COMMON} ${DVLINIT_CONSOLE_BRIDGE} ${DVLINIT_CLASS_LOADER} ${DVLINIT_AMENT_INDEX}
    ${DVLINIT_BOOST_FILESYSTEM})
