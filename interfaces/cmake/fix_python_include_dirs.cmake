# The ROS 2 Jazzy wheels on PyPI were built in a manylinux container: their exported
# CMake targets (e.g. geometry_msgs::geometry_msgs__rosidl_generator_py) name the
# container's Python headers, /opt/python/cp311-cp311/include/python3.11, in
# INTERFACE_INCLUDE_DIRECTORIES, and the container's NumPy headers
# (/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include). Those folders do not exist on the machine that installs
# the wheels, and CMake refuses to generate against a non-existent imported include path.
#
# ppp_fix_python_include_dirs() rewrites, on every imported target of this directory,
# each include directory that does not exist and looks like a Python include folder
# (".../include/python3.X") to the Python headers found here, and each one that looks
# like a NumPy include folder (".../numpy/.../include") to the NumPy headers found here. On a regular ROS install
# (apt, colcon) every path exists and nothing is changed.
function(ppp_fix_python_include_dirs)
  if(CMAKE_VERSION VERSION_LESS 3.21)
    return()  # no IMPORTED_TARGETS property; real ROS installs are not affected anyway
  endif()
  if(NOT Python3_INCLUDE_DIRS OR NOT Python3_NumPy_INCLUDE_DIRS)
    message(FATAL_ERROR "ppp_fix_python_include_dirs: call "
      "find_package(Python3 COMPONENTS Interpreter Development.Module NumPy) first")
  endif()
  get_directory_property(_targets IMPORTED_TARGETS)
  set(_fixed 0)
  foreach(_target IN LISTS _targets)
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _dirs)
      continue()
    endif()
    set(_new_dirs "")
    set(_changed FALSE)
    foreach(_dir IN LISTS _dirs)
      if(_dir MATCHES "\\$<" OR EXISTS "${_dir}")
        list(APPEND _new_dirs "${_dir}")
      elseif(_dir MATCHES "/include/python3\\.[0-9]+$")
        list(APPEND _new_dirs ${Python3_INCLUDE_DIRS})
        set(_changed TRUE)
      elseif(_dir MATCHES "/numpy/.*include$")
        list(APPEND _new_dirs ${Python3_NumPy_INCLUDE_DIRS})
        set(_changed TRUE)
      else()
        list(APPEND _new_dirs "${_dir}")
      endif()
    endforeach()
    if(_changed)
      list(REMOVE_DUPLICATES _new_dirs)
      set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_new_dirs}")
      math(EXPR _fixed "${_fixed} + 1")
    endif()
  endforeach()
  if(_fixed GREATER 0)
    message(STATUS "Pointed ${_fixed} imported target(s) at the local Python/NumPy headers: "
    "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
  endif()
endfunction()
