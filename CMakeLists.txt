cmake_minimum_required(VERSION 3.25)
project(deeplsd_vk VERSION 0.1.0 LANGUAGES CXX)

# --- options ---------------------------------------------------------------
set(DLSD_TOP_LEVEL OFF)
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(DLSD_TOP_LEVEL ON)
endif()
option(DLSD_BUILD_TESTS "Build the GoogleTest suite" ${DLSD_TOP_LEVEL})
option(DLSD_BUILD_BENCH "Build the benchmarks in bench/" ${DLSD_TOP_LEVEL})
option(DLSD_WERROR "Treat compiler warnings as errors" OFF)
option(DLSD_FORCE_ASSERTS "Keep assert() active in release builds" OFF)
set(DLSD_SANITIZE "" CACHE STRING "Sanitizers, e.g. address;undefined")
# Packaging (docs/install.md). Every option is a cache variable, so a parent project that
# add_subdirectory()s this one sets them before it, e.g. set(DLSD_INSTALL OFF).
option(DLSD_BUILD_CLI "Build the deeplsd executable" ON)
option(DLSD_BUILD_SHARED "Build the shared library libdeeplsd-vk (target DeepLSDVK::dlsd)" ON)
option(DLSD_BUILD_PYTHON "Build the Python module deeplsd_vk (pybind11)" ${DLSD_TOP_LEVEL})
option(DLSD_INSTALL "Generate install rules" ${DLSD_TOP_LEVEL})

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Only a top-level build picks its own build type: a parent project's choice is left alone.
if(DLSD_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
# The static module libraries go into libdeeplsd-vk.so and the Python extension.
# -fno-semantic-interposition keeps the inlining (and speed) of the non-PIC build: nothing
# interposes the libraries' own symbols.
if(DLSD_BUILD_SHARED OR DLSD_BUILD_PYTHON)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-fno-semantic-interposition)
  endif()
endif()
# The executable lands at build/deeplsd (README promise); directory-scoped, so a parent's
# settings are untouched.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
include(GNUInstallDirs)

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(DlsdWarnings)
include(DlsdSanitizers)
include(DlsdShaders)

# --- dependencies (all from Debian 12) --------------------------------------
find_package(Threads REQUIRED)
find_package(Vulkan REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs line_descriptor)
find_package(Ceres 2 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

# --- modules, in dependency order ------------------------------------------
add_subdirectory(src/core)
add_subdirectory(shaders)
add_subdirectory(src/runtime)
foreach(mod lsd refine gt net vknet cpu eval train detector)
  if(EXISTS ${PROJECT_SOURCE_DIR}/src/${mod}/CMakeLists.txt)
    add_subdirectory(src/${mod})
  endif()
endforeach()
if(DLSD_BUILD_CLI)
  add_subdirectory(apps/cli)
endif()
if(DLSD_BUILD_PYTHON AND EXISTS ${PROJECT_SOURCE_DIR}/python/CMakeLists.txt)
  add_subdirectory(python)
endif()
include(DlsdPackage)  # the bundled model in the build tree, libdeeplsd-vk, install rules
if(TARGET dlsd_shared)
  add_subdirectory(examples)
endif()

if(DLSD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DLSD_BUILD_BENCH AND EXISTS ${PROJECT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
