// listVdbGrids: the grids of an OpenVDB file from their metadata, for choosing which one
// to read (the GUI asks when a file holds several float grids). vdb.cpp reads the grid.
#include <filesystem>

#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include "surfwrap/core/error.h"
#include "surfwrap/io/volume_io.h"
#include "vdb_check.h"

namespace surfwrap {

std::vector<VdbGridInfo> listVdbGrids(const std::string& path) {
  const std::string where = "OpenVDB '" + path + "': ";
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw IoError(where + "no such file");
  // Every length and offset checked before OpenVDB trusts them (and OpenVDB initialized).
  detail::checkVdbStructure(path);
  try {
    openvdb::io::File file(path);
    file.setCopyMaxBytes(0);  // no private copy in $TMPDIR just to read metadata
    file.open(true);
    const openvdb::GridPtrVecPtr grids = file.readAllGridMetadata();
    file.close();
    if (!grids || grids->empty()) throw FormatError(where + "the file holds no grids");
    std::vector<VdbGridInfo> out;
    out.reserve(grids->size());
    for (const auto& g : *grids) {
      VdbGridInfo info;
      info.name = g->getName();
      info.valueType = g->valueType();
      info.readable = g->isType<openvdb::FloatGrid>() || g->isType<openvdb::DoubleGrid>();
      const auto count = g->getMetadata<openvdb::Int64Metadata>(openvdb::GridBase::META_FILE_VOXEL_COUNT);
      const auto lo = g->getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MIN);
      const auto hi = g->getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MAX);
      if (count && count->value() >= 0) info.activeVoxels = count->value();
      if (lo && hi)
        for (int a = 0; a < 3; ++a) {
          info.bboxMin[std::size_t(a)] = lo->value()[a];
          info.bboxMax[std::size_t(a)] = hi->value()[a];
        }
      out.push_back(std::move(info));
    }
    return out;
  } catch (const openvdb::IoError& e) {
    throw FormatError(where + "not a readable .vdb file (" + e.what() + ")");
  } catch (const openvdb::Exception& e) {
    throw FormatError(where + e.what());
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw ResourceError(where + "out of memory while reading the grid metadata (corrupt sizes?)");
  } catch (const std::exception& e) {
    throw FormatError(where + "truncated or corrupt (" + e.what() + ")");
  }
}

}  // namespace surfwrap
