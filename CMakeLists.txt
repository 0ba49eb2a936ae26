cmake_minimum_required(VERSION 3.22)
# C is enabled because VTK's find module runs an MPI check in C.
project(SurfaceWrapping VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SURFWRAP_BUILD_GUI "Build the Qt6 application surfwrap-gui" ON)
option(SURFWRAP_BUILD_TESTS "Build the unit and GUI tests" ON)
option(SURFWRAP_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(SURFWRAP_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(SURFWRAP_FUZZ "Build libFuzzer targets (clang only)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(SurfwrapWarnings)

if(SURFWRAP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(glm REQUIRED)
find_package(TBB REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(src/core)
add_subdirectory(src/painter)
add_subdirectory(src/deform)
add_subdirectory(src/io)
add_subdirectory(app)

if(SURFWRAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
