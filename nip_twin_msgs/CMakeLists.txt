cmake_minimum_required(VERSION 3.16)
project(nip_twin_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/NipState.msg"
  "msg/NipStateBatch.msg"
  "msg/OperatingPoint.msg"
  "msg/VibrationStatus.msg"
  "srv/Kick.srv"
  DEPENDENCIES std_msgs
)

# ROS 2 Jazzy wheels from PyPI were built in a manylinux container: their exported
# `<pkg>::<pkg>__rosidl_generator_py` targets list include directories under
# /opt/python/cp311-cp311/... that do not exist on the machine that installs them, and
# CMake's generate step then fails with "Imported target ... includes non-existent path".
# Our own Python extension gets the Python and numpy include directories from
# rosidl_generator_py's own FindPython3 lookup, so those stale entries carry nothing we need:
# drop the entries that do not exist. On a normal (apt) ROS install every entry exists, and
# this loop changes nothing. (IMPORTED_TARGETS needs CMake >= 3.21; older CMake skips it.)
if(NOT CMAKE_VERSION VERSION_LESS 3.21)
  get_property(_nip_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
  foreach(_tgt IN LISTS _nip_imported)
    if(_tgt MATCHES "__rosidl_generator_py$")
      get_target_property(_dirs ${_tgt} INTERFACE_INCLUDE_DIRECTORIES)
      if(_dirs)
        set(_kept "")
        foreach(_d IN LISTS _dirs)
          if(EXISTS "${_d}" OR _d MATCHES "^\\$<")
            list(APPEND _kept "${_d}")
          endif()
        endforeach()
        if(NOT "${_kept}" STREQUAL "${_dirs}")
          set_target_properties(${_tgt} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
        endif()
      endif()
    endif()
  endforeach()
endif()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
