# The Python package dvlinit (import dvlinit): dvlinit/__init__.py over the compiled _dvlinit
# (module.cpp, pybind11), for Debian's /usr/bin/python3. The build tree's package is
# build/python/dvlinit (PYTHONPATH=build/python); cmake --install puts it into
# <prefix>/${DVLINIT_PYTHON_INSTALL_DIR}, next to the installed data (share/dvlinit).
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)  # the first python3 on PATH may be another one
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG)
if(NOT pybind11_FOUND OR NOT Python_FOUND)
  message(WARNING "pybind11-dev or python3-dev not found: no Python module (scripts/setup.sh installs them)")
  return()
endif()

set(DVLINIT_PYTHON_BUILD_DIR ${PROJECT_BINARY_DIR}/python/dvlinit)
pybind11_add_module(dvlinit_python MODULE module.cpp)
set_target_properties(dvlinit_python PROPERTIES OUTPUT_NAME _dvlinit
                      LIBRARY_OUTPUT_DIRECTORY ${DVLINIT_PYTHON_BUILD_DIR})
target_link_libraries(dvlinit_python PRIVATE dvlinit::neural dvlinit::parameter_files dvlinit::logs)
dvlinit_set_warnings(dvlinit_python)
dvlinit_relative_file_macros(dvlinit_python)
dvlinit_test_target(dvlinit_python)
# The pure-Python half beside it, and (build tree only) the file naming the data folder.
add_custom_command(TARGET dvlinit_python POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/dvlinit/__init__.py
          ${DVLINIT_PYTHON_BUILD_DIR}/__init__.py)
file(CONFIGURE OUTPUT ${DVLINIT_PYTHON_BUILD_DIR}/${DVLINIT_BUILD_DATA_FILE}
     CONTENT "${PROJECT_SOURCE_DIR}\n")

install(TARGETS dvlinit_python LIBRARY DESTINATION ${DVLINIT_PYTHON_INSTALL_DIR}/dvlinit)
install(FILES dvlinit/__init__.py DESTINATION ${DVLINIT_PYTHON_INSTALL_DIR}/dvlinit)
