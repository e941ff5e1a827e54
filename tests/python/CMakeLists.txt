# The pytest suite on the built package (python/); the README's ctest command runs it.
if(NOT TARGET dlsd_python)
  return()
endif()
add_test(NAME python_test COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(python_test PROPERTIES LABELS python TIMEOUT 900 ENVIRONMENT
  "PYTHONPATH=${PROJECT_BINARY_DIR}/python;DLSD_TEST_BINARY_DIR=${PROJECT_BINARY_DIR};DLSD_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
# pip install --no-build-isolation . offline into a venv (slow: builds the module again).
add_test(NAME python_pip_install_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/pip_install_test.sh
  ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR})
set_tests_properties(python_pip_install_test PROPERTIES LABELS "python;slow" TIMEOUT 3600)
