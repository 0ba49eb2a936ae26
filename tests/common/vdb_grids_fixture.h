#pragma once
// An OpenVDB file with mixed grids for the tests: "density" float (3 active voxels along x,
// values 1..3), "flags" int32 (unreadable for us), and unless `withTemperature` is false,
// "temperature" double (a 2x2x2 block at 4..5, value 20 + x).
#include <string>

#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

namespace testfixtures {

inline void writeMixedVdbGrids(const std::string& path, bool withTemperature = true) {
  openvdb::initialize();
  auto density = openvdb::FloatGrid::create(0.0f);
  density->setName("density");
  for (int x = 0; x < 3; ++x) density->tree().setValue(openvdb::Coord(x, 1, 2), 1.0f + float(x));
  auto flags = openvdb::Int32Grid::create(0);
  flags->setName("flags");
  flags->tree().setValue(openvdb::Coord(0), 7);
  openvdb::GridPtrVec grids{density, flags};
  if (withTemperature) {
    auto temperature = openvdb::DoubleGrid::create(-1.0);
    temperature->setName("temperature");
    for (int z = 4; z < 6; ++z)
      for (int y = 4; y < 6; ++y)
        for (int x = 4; x < 6; ++x) temperature->tree().setValue(openvdb::Coord(x, y, z), 20.0 + x);
    grids.push_back(temperature);
  }
  openvdb::io::File f(path);
  f.write(grids);
  f.close();
}

}  // namespace testfixtures
