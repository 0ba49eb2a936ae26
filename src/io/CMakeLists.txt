find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel IOXML IOPLY IOGeometry IOLegacy)
# Debian's segyio-config.cmake has no Release location: find the library directly.
find_library(SEGYIO_LIBRARY NAMES segyio REQUIRED)
find_path(SEGYIO_INCLUDE_DIR segyio/segy.h REQUIRED)
find_package(GDCM REQUIRED)
list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
find_package(OpenVDB REQUIRED)

surfwrap_layer(surfwrap_io
  PUBLIC_LIBS surfwrap_core surfwrap_painter
  PRIVATE_LIBS ${VTK_LIBRARIES} ${SEGYIO_LIBRARY} gdcmMSFF gdcmDSED OpenVDB::openvdb ZLIB::ZLIB)
target_include_directories(surfwrap_io SYSTEM PRIVATE ${GDCM_INCLUDE_DIRS} ${SEGYIO_INCLUDE_DIR})
