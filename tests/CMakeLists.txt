find_package(GTest REQUIRED)
include(GoogleTest)

# Where tests find fixtures and Debian's mricron-data (skipped with a message if absent).
set(SURFWRAP_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)

# One GoogleTest executable per folder; every *.cpp in it is part of the suite.
function(surfwrap_test_suite name dir)
  cmake_parse_arguments(T "" "" "LIBS;LABELS;LOCK" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
  if(NOT srcs)
    return()
  endif()
  add_executable(${name} ${srcs})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
  target_compile_definitions(${name} PRIVATE
    SURFWRAP_TEST_DATA_DIR="${SURFWRAP_TEST_DATA_DIR}"
    SURFWRAP_CLI_PATH="$<TARGET_FILE:surfwrap>"
    SURFWRAP_BINARY_DIR="${CMAKE_BINARY_DIR}")
  surfwrap_warnings(${name})
  # PRE_TEST discovery: GUI suites need the X server of the test run, not of the build.
  # LOCK: tests sharing one X display run one at a time (a window of one test process would
  # otherwise take the keyboard focus, and with it the shortcuts, from another).
  set(props LABELS "${T_LABELS}")
  if(T_LOCK)
    list(APPEND props RESOURCE_LOCK "${T_LOCK}")
  endif()
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
    PROPERTIES ${props})
endfunction()

surfwrap_test_suite(core_tests core LIBS surfwrap_core LABELS core)
surfwrap_test_suite(painter_tests painter LIBS surfwrap_painter LABELS painter)
surfwrap_test_suite(deform_tests deform LIBS surfwrap_deform surfwrap_painter LABELS deform)
surfwrap_test_suite(io_tests io LIBS surfwrap_io surfwrap_cli LABELS io)
surfwrap_test_suite(drape_tests drape LIBS surfwrap_io surfwrap_deform surfwrap_cli LABELS drape)
surfwrap_test_suite(cli_tests cli LIBS surfwrap_cli LABELS cli)
if(SURFWRAP_BUILD_GUI)
  # Imported Qt targets are directory-scoped: app/gui's find_package is not visible here.
  find_package(Qt6 REQUIRED COMPONENTS Widgets Test)
  surfwrap_test_suite(gui_tests gui LIBS surfwrap_gui_lib Qt6::Test LABELS gui LOCK x_display)
  # tests/gui/crash_recovery_test.cpp starts the real application as a child process.
  add_dependencies(gui_tests surfwrap-gui)
  target_compile_definitions(gui_tests PRIVATE SURFWRAP_GUI_PATH="$<TARGET_FILE:surfwrap-gui>")
endif()

if(SURFWRAP_BUILD_BENCH)
  add_subdirectory(bench)
endif()

if(SURFWRAP_FUZZ)
  add_subdirectory(fuzz)
endif()
