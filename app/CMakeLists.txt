# Command-line tool: every command lives in its own cmd_*.cpp file.
file(GLOB cli_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
list(FILTER cli_srcs EXCLUDE REGEX ".*/main\\.cpp$")
add_library(surfwrap_cli STATIC ${cli_srcs})
target_include_directories(surfwrap_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cli)
target_link_libraries(surfwrap_cli PUBLIC surfwrap_io surfwrap_deform surfwrap_painter surfwrap_core)
surfwrap_warnings(surfwrap_cli)

add_executable(surfwrap cli/main.cpp)
target_link_libraries(surfwrap PRIVATE surfwrap_cli)
surfwrap_warnings(surfwrap)

if(SURFWRAP_BUILD_GUI)
  add_subdirectory(gui)
endif()
