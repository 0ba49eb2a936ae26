# The Qt6 application. Debian's VTK Qt widget is built for Qt5, so VTK::GUISupportQt is
# never linked: the 3D view embeds a vtkRenderWindow in a native Qt6 child window.
find_package(Qt6 REQUIRED COMPONENTS Core Gui Widgets Test)
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel RenderingCore RenderingOpenGL2
  InteractionStyle RenderingFreeType RenderingAnnotation InteractionWidgets FiltersCore FiltersSources
  FiltersGeneral ImagingCore RenderingImage)

set(CMAKE_AUTOMOC ON)
set(CMAKE_AUTORCC ON)
file(GLOB_RECURSE gui_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
list(FILTER gui_srcs EXCLUDE REGEX ".*/main\\.cpp$")
add_library(surfwrap_gui_lib STATIC ${gui_srcs} ${PROJECT_SOURCE_DIR}/resources/resources.qrc)
target_include_directories(surfwrap_gui_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(surfwrap_gui_lib PUBLIC Qt6::Widgets Qt6::Gui Qt6::Core ${VTK_LIBRARIES}
  surfwrap_io surfwrap_deform surfwrap_painter surfwrap_core)
surfwrap_warnings(surfwrap_gui_lib)
vtk_module_autoinit(TARGETS surfwrap_gui_lib MODULES ${VTK_LIBRARIES})

add_executable(surfwrap-gui main.cpp)
# Qt6::Test for QSignalSpy in --scrub-timing.
target_link_libraries(surfwrap-gui PRIVATE surfwrap_gui_lib Qt6::Test)
surfwrap_warnings(surfwrap-gui)
