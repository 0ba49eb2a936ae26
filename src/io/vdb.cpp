// OpenVDB .vdb reader: one float (or double) grid, its active-voxel bounding box made
// dense. OpenVDB headers stay in this file (they are heavy to compile).
#include <algorithm>
#include <climits>
#include <filesystem>
#include <mutex>
#include <sstream>

#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include "formats.h"

namespace surfwrap::detail {
namespace {

std::string where(const std::string& path) { return "OpenVDB '" + path + "': "; }

void initializeOpenVdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

// Inactive voxels read as the background even where the tree stores another inactive
// value: only active values (voxels and tiles) are copied.
template <class GridT>
Volume densify(const GridT& grid, const openvdb::CoordBBox& box, Progress* progress) {
  const openvdb::Coord dim = box.dim();
  Volume vol(Dims{dim.x(), dim.y(), dim.z()}, VoxelType::Float32);
  float* out = vol.data<float>();
  const auto background = float(grid.background());
  std::fill(out, out + vol.voxelCount(), background);
  const std::int64_t nx = dim.x(), ny = dim.y();
  const openvdb::Coord lo = box.min();
  auto at = [&](const openvdb::Coord& c) { return (c.x() - lo.x()) + nx * ((c.y() - lo.y()) + ny * std::int64_t(c.z() - lo.z())); };
  std::int64_t seen = 0, iterations = 0;
  const auto total = std::int64_t(grid.activeVoxelCount());
  for (auto it = grid.cbeginValueOn(); it; ++it) {
    const auto v = float(*it);
    if (it.isVoxelValue()) {
      out[at(it.getCoord())] = v;
      ++seen;
    } else {
      openvdb::CoordBBox tile;
      it.getBoundingBox(tile);
      tile.intersect(box);
      for (int z = tile.min().z(); z <= tile.max().z(); ++z)
        for (int y = tile.min().y(); y <= tile.max().y(); ++y)
          for (int x = tile.min().x(); x <= tile.max().x(); ++x) out[at(openvdb::Coord(x, y, z))] = v;
      seen += std::int64_t(tile.volume());
    }
    if ((++iterations & 0xffff) == 0 && total > 0) reportProgress(progress, 0.2 + 0.8 * double(seen) / double(total), "Reading OpenVDB grid");
  }
  return vol;
}

}  // namespace

Volume readVdb(const std::string& path, const VolumeReadOptions& options, Progress* progress) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw IoError(where(path) + "no such file");
  initializeOpenVdb();
  reportProgress(progress, 0.0, "Reading OpenVDB grid");
  try {
    openvdb::io::File file(path);
    file.open(false);  // no delayed loading: we copy everything into a dense volume anyway
    const openvdb::GridPtrVecPtr grids = file.readAllGridMetadata();
    if (!grids || grids->empty()) throw FormatError(where(path) + "the file holds no grids");

    std::string name;
    bool found = false;
    std::ostringstream list;  // for error messages: every grid with its value type
    for (const auto& g : *grids) {
      list << (list.tellp() > 0 ? ", " : "") << "'" << g->getName() << "' (" << g->valueType() << ")";
      const bool floating = g->isType<openvdb::FloatGrid>() || g->isType<openvdb::DoubleGrid>();
      if (!options.vdbGridName.empty()) {
        if (g->getName() != options.vdbGridName) continue;
        if (!floating)
          throw UnsupportedError(where(path) + "grid '" + g->getName() + "' holds " + g->valueType() +
                                 " values; only float and double grids can be read");
        name = g->getName();
        found = true;
        break;
      }
      if (floating) {
        name = g->getName();
        found = true;
        break;
      }
    }
    if (!found) {
      if (!options.vdbGridName.empty())
        throw ValueError(where(path) + "no grid named '" + options.vdbGridName + "'; the file holds " + list.str());
      throw UnsupportedError(where(path) + "no float grid; the file holds " + list.str());
    }

    const openvdb::GridBase::Ptr base = file.readGrid(name);
    file.close();
    const openvdb::math::Transform& xf = base->transform();
    if (!xf.isLinear())
      throw UnsupportedError(where(path) + "grid '" + name + "' has a non-linear (" + xf.mapType() +
                             ") transform; only linear transforms are supported");
    const openvdb::CoordBBox box = base->evalActiveVoxelBoundingBox();
    if (box.empty()) throw FormatError(where(path) + "grid '" + name + "' has no active voxels");
    // Extents in 64 bits: a box spanning the int32 range does not fit openvdb::Coord.
    const std::int64_t ex = std::int64_t(box.max().x()) - box.min().x() + 1,
                       ey = std::int64_t(box.max().y()) - box.min().y() + 1,
                       ez = std::int64_t(box.max().z()) - box.min().z() + 1;
    if (ex > INT32_MAX || ey > INT32_MAX || ez > INT32_MAX)
      throw ResourceError(where(path) + "grid '" + name + "' spans " + std::to_string(ex) + " x " + std::to_string(ey) +
                          " x " + std::to_string(ez) + " voxels; cannot be made dense");
    const openvdb::Coord dim = box.dim();
    // A tiny corrupt file can decode into a few voxels at absurd coordinates: refuse a
    // dense box over 16M voxels that is more than 1000x the active voxel count.
    const double dense = double(dim.x()) * double(dim.y()) * double(dim.z());
    const double active = double(base->activeVoxelCount());
    if (dense > 16.0 * 1024 * 1024 && dense > 1000.0 * active)
      throw FormatError(where(path) + "grid '" + name + "' has " + std::to_string(std::uint64_t(active)) +
                        " active voxels spread over a " + std::to_string(dim.x()) + " x " + std::to_string(dim.y()) +
                        " x " + std::to_string(dim.z()) + " box; refusing to make that dense (corrupt file?)");
    checkAllocation(std::uint64_t(dim.x()) * std::uint64_t(dim.y()) * std::uint64_t(dim.z()) * sizeof(float),
                    "dense copy of OpenVDB grid '" + name + "' (" + std::to_string(dim.x()) + " x " +
                        std::to_string(dim.y()) + " x " + std::to_string(dim.z()) + " voxels)");
    reportProgress(progress, 0.2, "Reading OpenVDB grid");

    Volume vol = base->isType<openvdb::FloatGrid>()
                     ? densify(*openvdb::gridPtrCast<openvdb::FloatGrid>(base), box, progress)
                     : densify(*openvdb::gridPtrCast<openvdb::DoubleGrid>(base), box, progress);

    // OpenVDB maps row vectors (world = index * M, translation in row 3) and, like us,
    // puts voxel centres at integer index coordinates. Our index 0 is the bbox minimum.
    const openvdb::math::Mat4d m = xf.baseMap()->getAffineMap()->getMat4();
    glm::dmat4 vdbToWorld(1.0);
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) vdbToWorld[c][r] = m(c, r);
    glm::dmat4 offset(1.0);
    offset[3] = glm::dvec4(box.min().x(), box.min().y(), box.min().z(), 1.0);
    vol.setIndexToWorld(vdbToWorld * offset);
    auto& axes = vol.axes();
    axes[0] = AxisNumbering{double(box.min().x()), 1.0, "X", ""};
    axes[1] = AxisNumbering{double(box.min().y()), 1.0, "Y", ""};
    axes[2] = AxisNumbering{double(box.min().z()), 1.0, "Z", ""};
    vol.format = "OpenVDB";
    vol.sourcePath = path;
    reportProgress(progress, 1.0, "Reading OpenVDB grid");
    return vol;
  } catch (const openvdb::IoError& e) {
    throw FormatError(where(path) + "not a readable .vdb file (" + e.what() + ")");
  } catch (const openvdb::Exception& e) {
    throw FormatError(where(path) + e.what());
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw ResourceError(where(path) + "out of memory while reading the grid (corrupt sizes?)");
  } catch (const std::exception& e) {  // std::ios_base::failure on truncated streams, ...
    throw FormatError(where(path) + "truncated or corrupt (" + e.what() + ")");
  }
}

Volume readVdb(const std::string& path, Progress* progress) { return readVdb(path, VolumeReadOptions{}, progress); }

}  // namespace surfwrap::detail
