# The Python module deeplsd_vk (docs/python.md): the pybind11 extension _core plus the pure
# Python package, assembled in <build>/python/deeplsd_vk so that PYTHONPATH=<build>/python
# imports it, and installed under DLSD_INSTALL_PYTHONDIR.
# The first python3 (PATH, then Debian's) that has numpy, which the module's tests and users
# need: a python3 earlier in PATH without it (pyenv, a bare venv) would build an unusable module.
# -DPython3_EXECUTABLE=... chooses explicitly (setup.py passes pip's interpreter).
if(NOT Python3_EXECUTABLE)
  find_program(_dlsd_path_python python3)
  foreach(_py ${_dlsd_path_python} /usr/bin/python3)
    execute_process(COMMAND ${_py} -c "import numpy" RESULT_VARIABLE _rc OUTPUT_QUIET ERROR_QUIET)
    if(_rc EQUAL 0)
      set(Python3_EXECUTABLE ${_py} CACHE FILEPATH "The Python the module is built for")
      break()
    endif()
  endforeach()
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)  # Debian: pybind11-dev

set(DLSD_PY_PKG ${PROJECT_BINARY_DIR}/python/deeplsd_vk)
pybind11_add_module(dlsd_python MODULE NO_EXTRAS module.cpp)
target_link_libraries(dlsd_python PRIVATE dlsd dlsd_io dlsd_lsd dlsd_refine dlsd_fields opencv_core opencv_imgproc)
set_target_properties(dlsd_python PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY ${DLSD_PY_PKG}
  CXX_VISIBILITY_PRESET hidden)
dlsd_enable_warnings(dlsd_python)

# The pure-Python files and the model (where default_model_path() looks from _core.so).
file(GLOB _dlsd_py_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/deeplsd_vk/*.py
     ${CMAKE_CURRENT_SOURCE_DIR}/deeplsd_vk/*.pyi ${CMAKE_CURRENT_SOURCE_DIR}/deeplsd_vk/py.typed)
foreach(f ${_dlsd_py_files})
  get_filename_component(_n ${f} NAME)
  configure_file(${f} ${DLSD_PY_PKG}/${_n} COPYONLY)
endforeach()
set(_dlsd_py_model ${PROJECT_SOURCE_DIR}/models/deeplsd.dlsd)
if(EXISTS ${_dlsd_py_model})
  configure_file(${_dlsd_py_model} ${DLSD_PY_PKG}/share/deeplsd-vk/deeplsd.dlsd COPYONLY)
endif()

if(NOT DLSD_INSTALL_PYTHONDIR)
  # The platform's site-packages path relative to the prefix (lib/python3.X/site-packages).
  execute_process(COMMAND ${Python3_EXECUTABLE} -c
    "import os, sysconfig; print(os.path.relpath(sysconfig.get_path('platlib', 'posix_prefix', vars={'platbase': '/p', 'base': '/p'}), '/p'))"
    OUTPUT_VARIABLE _dlsd_pydir OUTPUT_STRIP_TRAILING_WHITESPACE)
  set(DLSD_INSTALL_PYTHONDIR ${_dlsd_pydir} CACHE STRING "Where deeplsd_vk is installed, relative to the prefix")
endif()
if(DLSD_INSTALL)
  install(TARGETS dlsd_python LIBRARY DESTINATION ${DLSD_INSTALL_PYTHONDIR}/deeplsd_vk)
  install(FILES ${_dlsd_py_files} DESTINATION ${DLSD_INSTALL_PYTHONDIR}/deeplsd_vk)
  if(EXISTS ${_dlsd_py_model})
    install(FILES ${_dlsd_py_model} DESTINATION ${DLSD_INSTALL_PYTHONDIR}/deeplsd_vk/share/deeplsd-vk)
  endif()
endif()
