cmake_minimum_required(VERSION 3.25)
# C: the SNN policy exported as C99 (services/snn_core, deploy/mcu; docs/onboard.md) is built and
# tested on the host too.
project(spikeservo VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  # Optimised with symbols: benchmarks and the lockstep targets need -O2, debugging needs -g.
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(SPIKESERVO_WERROR "Treat compiler warnings as errors" OFF)
option(SPIKESERVO_BUILD_TESTS "Build unit and multi-process tests" ON)
option(SPIKESERVO_BUILD_BENCHMARKS "Build Google Benchmark programs" ON)
option(SPIKESERVO_BUILD_PYTHON "Build the Python module (build/python/spikeservo)" ON)
# Debian's interpreter: the one python3-numpy, python3-pytest and python3-torch are installed for
# (a python3 earlier on PATH, e.g. pyenv's, has none of them).
set(SPIKESERVO_PYTHON /usr/bin/python3 CACHE FILEPATH "Python the module is built and tested for")

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(SpikeservoTargets)

# --- Dependencies: all from Debian 12 packages (deploy/setup.sh installs them) -----------------
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# Double-precision Bullet: plain find_package(Bullet) yields the float libraries (docs/dependencies.md).
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs aruco)
find_program(FASTDDSGEN fastddsgen REQUIRED)
# The Python environments step their closed loops on a oneTBB arena (OpenCV links oneTBB too).
find_package(TBB REQUIRED)
if(SPIKESERVO_BUILD_PYTHON)
  set(Python_EXECUTABLE ${SPIKESERVO_PYTHON})
  set(PYBIND11_FINDPYTHON ON)
  find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 2.10 REQUIRED CONFIG)
endif()

if(SPIKESERVO_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(SPIKESERVO_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# Where binaries find the shipped configs and DDS profiles when no flag or env var says otherwise.
set(SPIKESERVO_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})

add_subdirectory(idl)
add_subdirectory(common)
add_subdirectory(services)
if(SPIKESERVO_BUILD_TESTS)
  add_subdirectory(tests)
endif()
