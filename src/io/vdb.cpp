// OpenVDB .vdb reader: one float (or double) grid, its active-voxel bounding box made
// dense. OpenVDB headers stay in this file (they are heavy to compile).
#include <algorithm>
#include <climits>
#include <filesystem>
#include <map>
#include <mutex>
#include <sstream>

#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "formats.h"
#include "mapped_file.h"
#include "vdb_check.h"
#include "volume_cache.h"

// OpenVDB 10's LeafBuffer::doLoad (delayed loading) leaves a buffer half-switched when
// decoding a corrupt leaf throws: the values are allocated but the buffer still says "out
// of core", so its destructor deletes the value array as file info (a crash on a corrupt
// file, found by VdbTest.RandomHeaderCorruptionsGiveTypedErrors). LeafBuffer names
// ::TestLeaf (OpenVDB's unit test) as a friend; this is the one place we use that access,
// to mark such a buffer in core again so it is freed as the value array it is.
class TestLeaf {
public:
  // Where an out-of-core buffer's values are in the file (nullptr once in core).
  template <class Buffer> static const typename Buffer::FileInfo* fileInfo(const Buffer& buffer) {
    return buffer.isOutOfCore() ? buffer.mFileInfo : nullptr;
  }
  template <class Buffer> static void load(Buffer& buffer) {
    try {
      buffer.loadValues();  // from the mapped file, if still out of core
    } catch (...) {
      if (buffer.isOutOfCore() && buffer.mData != nullptr) buffer.setOutOfCore(false);
      throw;
    }
  }
};

namespace surfwrap::detail {
namespace {

std::string where(const std::string& path) { return "OpenVDB '" + path + "': "; }

void initializeOpenVdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

// OpenVDB 10's bloscFromStream / unzipFromStream allocate the 64-bit byte count in front
// of a leaf's values without checking it. A corrupt compressed size in the delayed-load
// metadata misplaces the topology read's seeks, and with them the file position of every
// later leaf: one such leaf asked new[] for 140 TB (VdbTest.RandomHeaderCorruptionsGive-
// TypedErrors). So before a leaf is loaded, the header OpenVDB is about to trust is read
// from where it will read it (Compression.h readCompressedValues: flag byte, inactive
// values, selection mask, then the chunk) and a count no leaf can hold is refused. Plain
// preads: no allocation per leaf (a tree has up to millions).
class LeafChunkChecker {
public:
  explicit LeafChunkChecker(const std::string& path) : path_(path) {}
  ~LeafChunkChecker() {
    if (fd_ >= 0) ::close(fd_);
  }
  LeafChunkChecker(const LeafChunkChecker&) = delete;
  LeafChunkChecker& operator=(const LeafChunkChecker&) = delete;

  template <class Buffer> void check(const Buffer& buffer) {
    const auto* info = ::TestLeaf::fileInfo(buffer);
    if (info == nullptr || !info->mapping || !info->meta) return;  // in core: nothing to read
    if (fd_ < 0) open(info->mapping->filename());
    bufpos_ = info->bufpos;
    using ValueT = typename Buffer::ValueType;
    using namespace openvdb::io;
    std::uint64_t mask[8];  // the leaf's value mask (512 bits)
    readAt(info->maskpos, mask, sizeof mask, "value mask");
    const std::uint32_t version = info->meta->fileVersion(), compression = info->meta->compression();
    const bool maskFlag = version >= openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION;
    std::int64_t pos = info->bufpos;
    std::int8_t flag = NO_MASK_AND_ALL_VALS;
    if (maskFlag) readAt(pos++, &flag, 1, "mask compression flag");
    if (flag < NO_MASK_OR_INACTIVE_VALS || flag > NO_MASK_AND_ALL_VALS)
      fail("have an unknown mask compression flag " + std::to_string(int(flag)));
    if (flag == NO_MASK_AND_ONE_INACTIVE_VAL || flag == MASK_AND_ONE_INACTIVE_VAL) pos += sizeof(ValueT);
    if (flag == MASK_AND_TWO_INACTIVE_VALS) pos += 2 * sizeof(ValueT);
    if (flag == MASK_AND_NO_INACTIVE_VALS || flag == MASK_AND_ONE_INACTIVE_VAL || flag == MASK_AND_TWO_INACTIVE_VALS)
      pos += sizeof mask;  // the selection mask
    std::uint64_t count = Buffer::SIZE;  // only the active values with mask compression
    if ((compression & COMPRESS_ACTIVE_MASK) && flag != NO_MASK_AND_ALL_VALS && maskFlag) {
      count = 0;
      for (const std::uint64_t w : mask) count += std::uint64_t(__builtin_popcountll(w));
    }
    const std::uint64_t expected = count * (info->meta->halfFloat() ? 2 : sizeof(ValueT));
    const auto values = [&] { return std::to_string(count) + " values (" + std::to_string(expected) + " bytes)"; };
    char last;
    if (!(compression & (COMPRESS_BLOSC | COMPRESS_ZIP))) {
      if (expected > 0) readAt(pos + std::int64_t(expected) - 1, &last, 1, "values");
      return;
    }
    std::int64_t n = 0;
    readAt(pos, &n, 8, "chunk size");
    pos += 8;
    if (n <= 0) {  // stored uncompressed: exactly the values (OpenVDB reads -n bytes into them)
      if (n == INT64_MIN || std::uint64_t(-n) != expected)
        fail("claim " + std::to_string(n == INT64_MIN ? UINT64_MAX : std::uint64_t(-n)) + " uncompressed bytes for " +
             values());
      if (expected > 0) readAt(pos + std::int64_t(expected) - 1, &last, 1, "values");
      return;
    }
    // Blosc never grows data by more than its 16-byte header; OpenVDB stores a zip chunk
    // only when it is smaller than the values.
    const bool blosc = compression & COMPRESS_BLOSC;
    const std::uint64_t most = expected + (blosc ? 16 : 0);
    if (std::uint64_t(n) > most)
      fail("claim a " + std::to_string(n) + "-byte compressed chunk for " + values() + "; at most " +
           std::to_string(most) + " bytes are possible");
    readAt(pos + n - 1, &last, 1, "compressed chunk");
    if (blosc) {
      // The blosc header: blosc_decompress trusts its byte counts (nbytes at 4, cbytes at 12).
      if (n < 16) fail("hold a " + std::to_string(n) + "-byte blosc chunk, shorter than its header");
      std::uint8_t header[16];
      readAt(pos, header, 16, "blosc header");
      std::uint32_t nbytes, cbytes;
      std::memcpy(&nbytes, header + 4, 4);
      std::memcpy(&cbytes, header + 12, 4);
      if (nbytes != expected || cbytes > std::uint64_t(n))
        fail("hold a blosc chunk of " + std::to_string(cbytes) + " bytes unpacking to " + std::to_string(nbytes) +
             " in " + std::to_string(n) + " bytes, for " + values());
    }
  }

private:
  [[noreturn]] void fail(const std::string& what) const {
    throw FormatError(where(path_) + "corrupt file: the leaf values at byte " + std::to_string(bufpos_) + " " + what);
  }
  void open(const std::string& file) {
    fd_ = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) throw IoError(where(path_) + "cannot open: " + std::strerror(errno));
    const off_t end = ::lseek(fd_, 0, SEEK_END);
    size_ = end > 0 ? std::int64_t(end) : 0;
  }
  void readAt(std::int64_t at, void* out, std::int64_t n, const char* what) const {
    if (at < 0 || at > size_ || n > size_ - at)
      fail(std::string("have their ") + what + " at byte " + std::to_string(at) + ", past the end of the " +
           std::to_string(size_) + "-byte file");
    if (::pread(fd_, out, std::size_t(n), off_t(at)) != ssize_t(n))
      fail(std::string("have an unreadable ") + what + " at byte " + std::to_string(at));
  }

  std::string path_;
  int fd_ = -1;
  std::int64_t size_ = 0, bufpos_ = 0;
};

// Inactive voxels read as the background even where the tree stores another inactive
// value: only active values (leaf voxels and tiles) are copied. Fills the dense planes
// z = zLo..zHi of `box` (out holds nx*ny*(zHi-zLo+1) values, x fastest); the in-memory read
// is one slab over the whole box, the cache conversion several.
//
// The grid is read with delayed loading: its leaf buffers stay in the mapped file until a
// value is touched. A leaf no later slab needs (it ends at or below zHi) has its buffer
// released after the copy, so memory is the topology plus the leaves of one slab (plus
// the row of leaves straddling the slab's upper boundary), not the whole tree.
template <class GridT>
void densifySlab(GridT& grid, const openvdb::CoordBBox& box, int zLo, int zHi, float* out, Progress* progress,
                 double p0, double p1, LeafChunkChecker& leafCheck) {
  const openvdb::Coord dim = box.dim();
  const std::int64_t nx = dim.x(), ny = dim.y();
  const auto background = float(grid.background());
  std::fill(out, out + nx * ny * (std::int64_t(zHi) - zLo + 1), background);
  const openvdb::Coord lo = box.min();
  auto at = [&](const openvdb::Coord& c) {
    return (c.x() - lo.x()) + nx * ((c.y() - lo.y()) + ny * std::int64_t(c.z() - zLo));
  };
  const openvdb::CoordBBox slab(openvdb::Coord(lo.x(), lo.y(), zLo), openvdb::Coord(box.max().x(), box.max().y(), zHi));
  const auto leafCount = std::int64_t(grid.tree().leafCount());
  std::int64_t leaves = 0;
  constexpr int leafDim = int(GridT::TreeType::LeafNodeType::DIM);
  for (auto leaf = grid.tree().beginLeaf(); leaf; ++leaf, ++leaves) {
    if ((leaves & 0x3fff) == 0 && leafCount > 0)
      reportProgress(progress, p0 + (p1 - p0) * double(leaves) / double(leafCount), "Reading OpenVDB grid");
    const openvdb::Coord o = leaf->origin();
    if (o.z() > zHi || o.z() + leafDim - 1 < zLo) continue;
    const auto& node = *leaf;
    leafCheck.check(leaf->buffer());  // before OpenVDB allocates what its header says
    ::TestLeaf::load(leaf->buffer());
    for (auto v = node.cbeginValueOn(); v; ++v) {
      const openvdb::Coord c = v.getCoord();
      if (c.z() >= zLo && c.z() <= zHi) out[at(c)] = float(*v);
    }
    if (o.z() + leafDim - 1 <= zHi) {  // never touched again: free its values (swap in an unallocated buffer)
      typename GridT::TreeType::LeafNodeType::Buffer none(openvdb::PartialCreate(), grid.background());
      leaf->buffer().swap(none);
    }
  }
  // Active tiles above the leaf level (a tile covers 8^3 .. 4096^3 voxels of one value).
  auto tile = grid.tree().cbeginValueOn();
  tile.setMaxDepth(GridT::TreeType::ValueOnCIter::LEAF_DEPTH - 1);
  for (; tile; ++tile) {
    openvdb::CoordBBox b;
    tile.getBoundingBox(b);
    b.intersect(slab);
    if (b.empty()) continue;
    const auto v = float(*tile);
    for (int z = b.min().z(); z <= b.max().z(); ++z)
      for (int y = b.min().y(); y <= b.max().y(); ++y)
        for (int x = b.min().x(); x <= b.max().x(); ++x) out[at(openvdb::Coord(x, y, z))] = v;
  }
}

// OpenVDB trusts the lengths in a file: a corrupt 32-bit string length in a metadata
// entry makes MetaMap::readMeta allocate up to 4 GB before it notices the file is short
// (fuzz_vdb, robustness finding 10). Walk the header, the file metadata, the grid
// descriptors and each grid's metadata first and check every length, count and offset
// against the file size. File versions 220..224 (OpenVDB 2..12) are walked; others are
// refused.
class VdbWalker {
public:
  VdbWalker(const std::string& path, const std::string& prefix) : prefix_(prefix) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) throw IoError(prefix + "cannot open: " + std::strerror(errno));
    const off_t end = ::lseek(fd_, 0, SEEK_END);
    size_ = end > 0 ? std::uint64_t(end) : 0;
  }
  ~VdbWalker() { ::close(fd_); }
  VdbWalker(const VdbWalker&) = delete;
  VdbWalker& operator=(const VdbWalker&) = delete;

  void walk() {
    if (size_ < 8 || u64() != 0x56444220ull) return;  // not VDB: OpenVDB says so
    const std::uint32_t version = u32();
    // Older layouts differ in ways OpenVDB reads without checks (a version-0 header sent it
    // into a 4 GB string); files before OpenVDB 2.0 (2013) are not worth that risk.
    if (version < 220)
      throw UnsupportedError(prefix_ + "file format version " + std::to_string(version) +
                             " is older than OpenVDB 2.0 files (220) and not supported");
    // OpenVDB 10 does not refuse newer versions itself; it reads on (version 0xf60000e0
    // took it into an 84 MB grid type name).
    if (version > 224)
      throw UnsupportedError(prefix_ + "file format version " + std::to_string(version) +
                             " is newer than this OpenVDB reads (224)");
    u32(), u32();     // library major, minor
    const bool offsets = u8() != 0;
    if (version < 222) u8();  // whole-file compression flag of versions 220-221
    skip(36, "file UUID");
    metaMap(size_, "file metadata");
    const std::int32_t grids = i32();
    // Each grid is a descriptor (three string lengths, three 64-bit offsets) and its data.
    if (grids < 0 || std::uint64_t(grids) * 36 > left())
      fail("the file claims " + std::to_string(grids) + " grids in " + std::to_string(left()) + " bytes");
    for (std::int32_t g = 0; g < grids; ++g) {
      const std::string name = str("grid name");
      const std::string gridType = str("grid type");
      str("grid instance parent");
      std::int64_t gridPos = i64(), blockPos = i64(), endPos = i64();
      if (!offsets) {
        // Grids stored back to back (no offsets): the first one follows its descriptor; the
        // next can only be found by reading the tree, so the walk stops after it.
        gridPos = std::int64_t(pos_), blockPos = endPos = std::int64_t(size_);
      }
      if (gridPos < 0 || blockPos < gridPos || endPos < blockPos || std::uint64_t(endPos) > size_)
        fail("grid '" + name + "' claims bytes " + std::to_string(gridPos) + ".." + std::to_string(endPos) +
             " of a " + std::to_string(size_) + "-byte file (truncated?)");
      pos_ = std::uint64_t(gridPos);
      if (version >= 222) u32();  // per-grid compression flags
      grid_ = name;
      leafValueBytes_ = gridType == "Tree_float_5_4_3" ? 4 : gridType == "Tree_double_5_4_3" ? 8 : 0;
      metaMap(std::uint64_t(blockPos), "metadata of grid '" + name + "'");
      // The transform follows: its map type name (a corrupt length here made OpenVDB build
      // a gigabyte string for minutes).
      const std::uint64_t saved = size_;
      size_ = std::uint64_t(blockPos);
      topology(str("transform type"), name, gridType);
      size_ = saved;
      grid_.clear();
      if (!offsets) return;
      pos_ = std::uint64_t(endPos);  // the next descriptor follows this grid's data
    }
  }

  /// Leaf counts from each grid's `__delayedload` metadata (grids without it are absent):
  /// with delayed loading, what the tree costs before its leaf values are touched.
  const std::map<std::string, std::uint64_t>& leafCounts() const { return leafCounts_; }

private:
  [[noreturn]] void fail(const std::string& what) const {
    throw FormatError(prefix_ + "corrupt file: " + what);
  }
  std::uint64_t left() const { return pos_ <= size_ ? size_ - pos_ : 0; }
  void read(void* out, std::uint64_t n, const char* what) {
    if (n > left()) fail(std::string(what) + " at byte " + std::to_string(pos_) + " runs past the end of the file");
    if (::pread(fd_, out, std::size_t(n), off_t(pos_)) != ssize_t(n))
      fail(std::string("cannot read the ") + what + " at byte " + std::to_string(pos_));
    pos_ += n;
  }
  void skip(std::uint64_t n, const std::string& what) {
    if (n > left())
      fail(what + " of " + std::to_string(n) + " bytes at byte " + std::to_string(pos_) + ", but only " +
           std::to_string(left()) + " bytes remain");
    pos_ += n;
  }
  template <class T> T pod(const char* what) {
    T v;
    read(&v, sizeof v, what);
    return v;  // VDB files are little-endian; so is every host we build for
  }
  std::uint8_t u8() { return pod<std::uint8_t>("header"); }
  std::uint32_t u32() { return pod<std::uint32_t>("header"); }
  std::int32_t i32() { return pod<std::int32_t>("count"); }
  std::uint64_t u64() { return pod<std::uint64_t>("header"); }
  std::int64_t i64() { return pod<std::int64_t>("offset"); }
  std::string str(const char* what) {
    const std::uint32_t n = pod<std::uint32_t>(what);
    if (n > 4096 || n > left())  // names and type names; OpenVDB's are short
      fail(std::string(what) + " of " + std::to_string(n) + " bytes at byte " + std::to_string(pos_ - 4) +
           ", but only " + std::to_string(left()) + " bytes remain");
    std::string s(n, '\0');
    read(s.data(), n, what);
    return s;
  }
  // MetaMap: count, then per entry name, type name, value size and value; all within `end`.
  void metaMap(std::uint64_t end, const std::string& what) {
    const std::uint64_t saved = size_;
    size_ = std::min(size_, end);
    const std::int32_t count = i32();
    if (count < 0 || std::uint64_t(count) * 12 > left())
      fail(what + " claims " + std::to_string(count) + " entries in " + std::to_string(left()) + " bytes");
    for (std::int32_t m = 0; m < count; ++m) {
      const std::string name = str("metadata name");
      const std::string type = str("metadata type");
      const std::uint32_t bytes = pod<std::uint32_t>("metadata size");
      const std::uint64_t start = pos_;
      skip(bytes, what + " entry '" + name + "'");
      // OpenVDB reads a fixed-size value (vec3i, int64, ...) by its type, ignoring the
      // stored size: a wrong size shifts every later length (a 40 s, gigabyte string).
      if (type != "string" && type != "__delayedload" && openvdb::Metadata::isRegisteredType(type)) {
        const openvdb::Index32 expected = openvdb::Metadata::createMetadata(type)->size();
        if (expected > 0 && bytes != expected)
          fail(what + " entry '" + name + "' of type " + type + " holds " + std::to_string(bytes) + " bytes, not " +
               std::to_string(expected));
      }
      if (type == "__delayedload" && bytes > 0) {
        const std::uint64_t outer = size_;
        pos_ = start;
        size_ = start + bytes;
        delayedLoad(what + " entry '" + name + "'", outer);
        pos_ = size_;
        size_ = outer;
      }
    }
    size_ = saved;
  }

  // After the transform's type name: its map (fixed size for the linear maps), then the
  // tree topology: buffer count, root background, tile and child counts. OpenVDB loops
  // over those counts without checking the stream (a corrupt count: minutes of reading
  // nothing). A tile takes at least 14 bytes (coordinates, value, active flag) and a
  // child at least 28 (coordinates and two masks); both must fit before the leaf data.
  void topology(const std::string& mapType, const std::string& grid, const std::string& gridType) {
    // Only the value types we read (float/double, full precision): the background's size.
    std::uint64_t valueBytes = 0;
    if (gridType == "Tree_float_5_4_3") valueBytes = 4;
    else if (gridType == "Tree_double_5_4_3") valueBytes = 8;
    else return;
    std::uint64_t mapBytes = 0;
    if (mapType == "AffineMap" || mapType == "UnitaryMap") mapBytes = 128;
    else if (mapType == "ScaleMap" || mapType == "UniformScaleMap") mapBytes = 120;
    else if (mapType == "ScaleTranslateMap" || mapType == "UniformScaleTranslateMap") mapBytes = 144;
    else if (mapType == "TranslationMap") mapBytes = 24;
    else return;  // frustum and unknown maps: not walked further
    skip(mapBytes, "transform of grid '" + grid + "'");
    i32();  // buffer count (OpenVDB only warns when it is not 1)
    skip(valueBytes, "background of grid '" + grid + "'");
    const std::uint32_t tiles = pod<std::uint32_t>("tile count"), children = pod<std::uint32_t>("child count");
    if (double(tiles) * 14 + double(children) * 28 > double(left()))
      fail("grid '" + grid + "' claims " + std::to_string(tiles) + " root tiles and " + std::to_string(children) +
           " child nodes in " + std::to_string(left()) + " bytes of topology");
  }

  // OpenVDB's DelayedLoadMetadata: a leaf count, then a mask byte per leaf and optionally
  // a 64-bit compressed size per leaf, each raw or as a blosc buffer. OpenVDB allocates
  // count entries and the blosc header's uncompressed size without checking either.
  void delayedLoad(const std::string& what, std::uint64_t fileSize) {
    const std::uint32_t count = pod<std::uint32_t>("delayed-load count");
    // Each leaf costs at least its 64-byte value mask in the file: a count beyond the
    // file's size is corrupt (and would allocate gigabytes).
    if (count > fileSize)
      fail(what + " claims " + std::to_string(count) + " leaf nodes in a " + std::to_string(fileSize) + "-byte file");
    if (!grid_.empty()) leafCounts_[grid_] = count;
    const auto buffer = [&](std::uint64_t elementBytes, const char* part) {
      const std::uint32_t bytes = pod<std::uint32_t>("delayed-load buffer size");
      if (bytes == UINT32_MAX && elementBytes == 8) return;  // no compressed sizes stored
      if (bytes == 0 && elementBytes == 8) {
        compressedSizes(count, what, fileSize);
        return;
      }
      if (bytes == 0) {
        skip(std::uint64_t(count) * elementBytes, what + " " + part);
        return;
      }
      if (bytes < 16) fail(what + " " + part + ": a " + std::to_string(bytes) + "-byte blosc buffer");
      const std::uint64_t at = pos_;
      pos_ += 4;
      const std::uint32_t nbytes = pod<std::uint32_t>("blosc header");
      if (std::uint64_t(nbytes) > std::uint64_t(count) * elementBytes + 64)
        fail(what + " " + part + " unpacks to " + std::to_string(nbytes) + " bytes for " + std::to_string(count) +
             " leaf nodes");
      pos_ = at;
      skip(bytes, what + " " + part);
    };
    buffer(1, "masks");
    buffer(8, "compressed sizes");
  }

  // The stored size of each leaf's values chunk (its 8-byte count and the blosc or zip
  // bytes): OpenVDB seeks by them while reading the topology, so a wrong one misplaces
  // every later leaf (and loading such a leaf trusted whatever count it found: a 140 TB
  // new[]). A leaf holds at most 512 values, blosc adds at most 16 bytes; each leaf also
  // costs its 64-byte value mask in the file.
  void compressedSizes(std::uint32_t count, const std::string& what, std::uint64_t fileSize) {
    const std::uint64_t most = leafValueBytes_ > 0 ? 8 + 512 * leafValueBytes_ + 16 : fileSize;
    std::uint64_t total = std::uint64_t(count) * 64;
    std::int64_t sizes[1024];
    for (std::uint32_t i = 0; i < count;) {
      const std::uint32_t n = std::min<std::uint32_t>(count - i, 1024);
      read(sizes, std::uint64_t(n) * 8, "delayed-load compressed sizes");
      for (std::uint32_t j = 0; j < n; ++j, ++i) {
        if (sizes[j] < 0 || std::uint64_t(sizes[j]) > most)
          fail(what + ": the compressed size of leaf " + std::to_string(i) + " is " + std::to_string(sizes[j]) +
               " bytes, but a leaf's values take at most " + std::to_string(most) + " bytes");
        total += std::uint64_t(sizes[j]);
      }
    }
    if (total > fileSize)
      fail(what + ": " + std::to_string(count) + " leaf nodes claim " + std::to_string(total) + " bytes of a " +
           std::to_string(fileSize) + "-byte file");
  }

  int fd_ = -1;
  std::uint64_t leafValueBytes_ = 0;  // 4 or 8 for the float/double trees walked, else 0
  std::uint64_t size_ = 0, pos_ = 0;
  std::string prefix_;
  std::string grid_;  // the grid whose metadata is being walked ("" = file metadata)
  std::map<std::string, std::uint64_t> leafCounts_;
};

// The grid's own statistics (written by OpenVDB by default), for refusing before the tree
// is read: active bounding box and the tree's in-memory size. Absent -> false.
bool gridStats(const openvdb::GridBase& g, openvdb::CoordBBox& box, std::uint64_t& memBytes) {
  const auto lo = g.getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MIN);
  const auto hi = g.getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MAX);
  const auto mem = g.getMetadata<openvdb::Int64Metadata>(openvdb::GridBase::META_FILE_MEM_BYTES);
  if (!lo || !hi || !mem || mem->value() < 0) return false;
  box = openvdb::CoordBBox(openvdb::Coord(lo->value()), openvdb::Coord(hi->value()));
  memBytes = std::uint64_t(mem->value());
  return !box.empty();
}

double boxVoxels(const openvdb::CoordBBox& box) {
  return (double(box.max().x()) - box.min().x() + 1) * (double(box.max().y()) - box.min().y() + 1) *
         (double(box.max().z()) - box.min().z() + 1);
}

std::string cacheTag(const std::string& grid) { return "vdb-cache-1 grid " + grid; }

}  // namespace

Volume readVdb(const std::string& path, const VolumeReadOptions& options, Progress* progress) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw IoError(where(path) + "no such file");
  // A dense copy already converted from this very file: just map it.
  const bool useCache = options.volumeCacheMinBytes != UINT64_MAX;
  std::string cacheFolder;
  VolumeCacheKey cacheKey;
  if (useCache) {
    cacheFolder = volumeCacheFolder(options);
    cacheKey = volumeCacheKey(path, cacheTag(options.vdbGridName));
    if (Volume cached = openVolumeCache(cacheFolder, cacheKey, path); !cached.empty()) {
      reportProgress(progress, 1.0, "Reading OpenVDB grid");
      return cached;
    }
  }
  initializeOpenVdb();  // the walk asks OpenVDB for the sizes of its metadata types
  VdbWalker walker(path, where(path));
  walker.walk();  // lengths and offsets checked before OpenVDB allocates them
  reportProgress(progress, 0.0, "Reading OpenVDB grid");
  try {
    openvdb::io::File file(path);
    // Delayed loading (Debian's OpenVDB 10 is built with it: Boost iostreams mapped files):
    // readGrid builds the topology and leaves each leaf's values in the mapped file until
    // densifySlab touches them, so a tree bigger than memory can still be read slab by
    // slab. No private copy of the file (OpenVDB copies files under 500 MB to $TMPDIR so
    // they may change on disk meanwhile): the file is only mapped for this call.
    file.setCopyMaxBytes(0);
    file.open(true);
    const openvdb::GridPtrVecPtr grids = file.readAllGridMetadata();
    if (!grids || grids->empty()) throw FormatError(where(path) + "the file holds no grids");

    std::string name;
    openvdb::GridBase::Ptr chosen;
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
        chosen = g;
        break;
      }
      if (floating) {
        name = g->getName();
        chosen = g;
        break;
      }
    }
    if (!chosen) {
      if (!options.vdbGridName.empty())
        throw ValueError(where(path) + "no grid named '" + options.vdbGridName + "'; the file holds " + list.str());
      throw UnsupportedError(where(path) + "no float grid; the file holds " + list.str());
    }

    // A tiny corrupt file can decode into a few voxels at absurd coordinates: refuse a
    // dense box over 16M voxels that is more than 1000x the active voxel count.
    const auto checkSparse = [&](const openvdb::CoordBBox& box, double active) {
      const double dense = boxVoxels(box);
      if (dense > 16.0 * 1024 * 1024 && dense > 1000.0 * active) {
        std::ostringstream msg;
        msg << where(path) << "grid '" << name << "' has " << std::uint64_t(active) << " active voxels spread over a "
            << (double(box.max().x()) - box.min().x() + 1) << " x " << (double(box.max().y()) - box.min().y() + 1)
            << " x " << (double(box.max().z()) - box.min().z() + 1)
            << " box; refusing to make that dense (corrupt file?)";
        throw FormatError(msg.str());
      }
    };
    const std::uint64_t slabBudget =
        std::max<std::uint64_t>(1, std::min<std::uint64_t>(options.volumeCacheSlabBytes, availableMemoryBytes() / 4));
    const auto cacheProblemFor = [&](double denseBytes) -> std::string {
      if (!useCache || denseBytes < double(options.volumeCacheMinBytes)) return "not wanted";
      if (denseBytes > 9e18) return "too big";
      return volumeCacheProblem(cacheFolder, std::uint64_t(denseBytes) + (1u << 20));
    };
    // Before the tree is read: the grid statistics OpenVDB writes (active box, in-memory
    // size) and the leaf count of its delayed-load metadata tell whether the topology (the
    // tree without its leaf values, which stay on disk) plus the dense copy, or plus one
    // cache slab, fit. Only that is refused: the dense volume itself goes to disk.
    openvdb::CoordBBox statBox;
    std::uint64_t treeBytes = 0;
    if (gridStats(*chosen, statBox, treeBytes)) {
      if (const auto count = chosen->getMetadata<openvdb::Int64Metadata>(openvdb::GridBase::META_FILE_VOXEL_COUNT))
        checkSparse(statBox, double(count->value()));
      // A delay-loaded leaf keeps its node (masks, origin) and a file reference in place of
      // its 512 values; without the leaf count (files before OpenVDB 6) or with delayed
      // loading switched off ($OPENVDB_DISABLE_DELAYED_LOAD) the whole tree counts.
      std::uint64_t topologyBytes = treeBytes;
      bool delayed = false;
      if (const auto leaves = walker.leafCounts().find(name);
          leaves != walker.leafCounts().end() && openvdb::io::Archive::isDelayedLoadingEnabled()) {
        const std::uint64_t valueBytes = chosen->isType<openvdb::DoubleGrid>() ? 8 : 4;
        const double values = double(leaves->second) * 512.0 * double(valueBytes);
        delayed = values < double(treeBytes);
        if (delayed) topologyBytes = treeBytes - std::uint64_t(values) + leaves->second * 96;
      }
      const double denseBytes = boxVoxels(statBox) * sizeof(float);
      const std::string problem = cacheProblemFor(denseBytes);
      // Per pass: the slab, plus the leaves straddling its upper boundary (kept loaded for
      // the next pass, at most 8 planes' worth).
      const double planeBytes = denseBytes / (double(statBox.max().z()) - statBox.min().z() + 1);
      const double dense =
          problem.empty() ? std::min(double(slabBudget), denseBytes) + std::min(8 * planeBytes, denseBytes) : denseBytes;
      const std::uint64_t avail = availableMemoryBytes();
      if (double(topologyBytes) + dense > double(avail / 10 * 9)) {
        std::ostringstream msg;
        msg << where(path) << "grid '" << name << "' (" << (double(statBox.max().x()) - statBox.min().x() + 1) << " x "
            << (double(statBox.max().y()) - statBox.min().y() + 1) << " x "
            << (double(statBox.max().z()) - statBox.min().z() + 1) << " voxels) needs " << formatByteCount(topologyBytes)
            << " for OpenVDB's tree" << (delayed ? " (leaf values stay on disk)" : "") << " plus "
            << (dense < 9e18 ? formatByteCount(std::uint64_t(dense)) : std::string("exabytes"))
            << (problem.empty() ? " per conversion pass" : " for the dense copy") << " but only "
            << formatByteCount(avail) << " of memory is available";
        if (!problem.empty() && problem != "not wanted") msg << " (no disk cache: " << problem << ")";
        throw ResourceError(msg.str());
      }
    }

    const openvdb::GridBase::Ptr base = file.readGrid(name);  // topology only; leaves stay mapped
    file.close();  // the leaves hold the mapping until they are loaded or destroyed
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
    checkSparse(box, double(base->activeVoxelCount()));
    const std::uint64_t denseBytes = std::uint64_t(dim.x()) * std::uint64_t(dim.y()) * std::uint64_t(dim.z()) * sizeof(float);
    const std::string problem = cacheProblemFor(double(denseBytes));
    const bool toCache = problem.empty();
    const std::string what = "dense copy of OpenVDB grid '" + name + "' (" + std::to_string(dim.x()) + " x " +
                             std::to_string(dim.y()) + " x " + std::to_string(dim.z()) + " voxels)";
    if (!toCache) {
      if (problem != "not wanted" && denseBytes > availableMemoryBytes() / 10 * 9)
        throw ResourceError(where(path) + what + " needs " + formatByteCount(denseBytes) + " but only " +
                            formatByteCount(availableMemoryBytes()) + " of memory is available, and it cannot be cached on disk: " + problem);
      checkAllocation(denseBytes, what);
    }
    reportProgress(progress, 0.2, "Reading OpenVDB grid");

    // OpenVDB maps row vectors (world = index * M, translation in row 3) and, like us,
    // puts voxel centres at integer index coordinates. Our index 0 is the bbox minimum.
    VolumeHeader hdr;
    hdr.dims = Dims{dim.x(), dim.y(), dim.z()};
    hdr.type = VoxelType::Float32;
    const openvdb::math::Mat4d m = xf.baseMap()->getAffineMap()->getMat4();
    glm::dmat4 vdbToWorld(1.0);
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) vdbToWorld[c][r] = m(c, r);
    glm::dmat4 offset(1.0);
    offset[3] = glm::dvec4(box.min().x(), box.min().y(), box.min().z(), 1.0);
    hdr.indexToWorld = vdbToWorld * offset;
    hdr.axes[0] = AxisNumbering{double(box.min().x()), 1.0, "X", ""};
    hdr.axes[1] = AxisNumbering{double(box.min().y()), 1.0, "Y", ""};
    hdr.axes[2] = AxisNumbering{double(box.min().z()), 1.0, "Z", ""};
    hdr.format = "OpenVDB";

    LeafChunkChecker leafCheck(path);
    const auto fill = [&](int zLo, int zHi, float* out, double p0, double p1) {
      if (base->isType<openvdb::FloatGrid>())
        densifySlab(*openvdb::gridPtrCast<openvdb::FloatGrid>(base), box, zLo, zHi, out, progress, p0, p1, leafCheck);
      else
        densifySlab(*openvdb::gridPtrCast<openvdb::DoubleGrid>(base), box, zLo, zHi, out, progress, p0, p1, leafCheck);
    };
    if (toCache) {
      // Slabs of whole z planes: memory = the topology plus one slab, however big the box.
      VolumeCacheWriter writer(cacheFolder, cacheKey, hdr, volumeCacheMaxBytes(options));
      const std::uint64_t planeBytes = std::uint64_t(dim.x()) * std::uint64_t(dim.y()) * sizeof(float);
      const int planes = int(std::clamp<std::uint64_t>(slabBudget / planeBytes, 1, std::uint64_t(dim.z())));
      checkAllocation(planes * planeBytes, "OpenVDB conversion buffer (" + std::to_string(planes) + " planes)");
      ScratchBuffer<float> slab(std::size_t(planes * planeBytes / sizeof(float)));
      const int passes = (dim.z() + planes - 1) / planes;
      for (int pass = 0; pass < passes; ++pass) {
        const int k0 = pass * planes, k1 = std::min(dim.z(), k0 + planes);
        fill(box.min().z() + k0, box.min().z() + k1 - 1, slab.data(), 0.2 + 0.8 * pass / passes,
             0.2 + 0.8 * (pass + 1) / passes);
        writer.write(std::uint64_t(k0) * planeBytes, slab.data(), std::size_t(std::uint64_t(k1 - k0) * planeBytes));
      }
      Volume vol = writer.commit(path);
      reportProgress(progress, 1.0, "Reading OpenVDB grid");
      return vol;
    }

    Volume vol(hdr.dims, VoxelType::Float32);
    fill(box.min().z(), box.max().z(), vol.data<float>(), 0.2, 1.0);
    vol.setIndexToWorld(hdr.indexToWorld);
    vol.axes() = hdr.axes;
    vol.format = hdr.format;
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

void checkVdbStructure(const std::string& path) {
  initializeOpenVdb();  // the walk asks OpenVDB for the sizes of its metadata types
  VdbWalker(path, where(path)).walk();
}

Volume readVdb(const std::string& path, Progress* progress) { return readVdb(path, VolumeReadOptions{}, progress); }

}  // namespace surfwrap::detail
