find_package(benchmark REQUIRED)
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel FiltersCore FiltersGeneral ImagingCore)
# One benchmark program per *_bench.cpp; each measures its VTK baseline in the same run.
file(GLOB benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(src ${benches})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE surfwrap_io surfwrap_deform surfwrap_painter surfwrap_core
    ${VTK_LIBRARIES} benchmark::benchmark)
  vtk_module_autoinit(TARGETS ${name} MODULES ${VTK_LIBRARIES})
  surfwrap_warnings(${name})
endforeach()
