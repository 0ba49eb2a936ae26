#pragma once
// Block-sparse bit grid of painted cells (thesis 3.5.1: the painted region is a set of
// discrete cubic cells). Cell (a,b,c) covers voxels a*C .. a*C+C-1 along each axis (the
// last cell per axis may be partial). Memory: a 4-byte table entry per 8x8x8-cell block
// plus 64 bytes per block that holds paint, so an unpainted 1000^3 survey at C=1 costs
// ~8 MB and paint costs 1 bit per cell.
#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "surfwrap/core/volume.h"

namespace surfwrap::painter {

/// Inclusive box of cells (empty when any lo > hi).
struct CellBox {
  std::int64_t lo[3] = {0, 0, 0};
  std::int64_t hi[3] = {-1, -1, -1};
  bool empty() const { return lo[0] > hi[0] || lo[1] > hi[1] || lo[2] > hi[2]; }
  /// Grows the box to include cell (a,b,c).
  void include(std::int64_t a, std::int64_t b, std::int64_t c);
  void include(const CellBox& other);
  bool operator==(const CellBox&) const = default;
};

class CellGrid {
 public:
  static constexpr int kBlockBits = 3;  ///< blocks are 8x8x8 cells
  static constexpr int kBlockSide = 1 << kBlockBits;
  /// One block: word z holds the 8x8 cells of layer z, bit = x + 8*y.
  using Block = std::array<std::uint64_t, kBlockSide>;

  CellGrid() = default;
  /// A grid of `cellDims` cells, all unpainted. Throws ValueError for non-positive dims.
  explicit CellGrid(Dims cellDims);
  /// The cell grid covering a volume of `voxelDims` at cell size `cellSize` (ceil division).
  static CellGrid forVolume(Dims voxelDims, int cellSize);

  const Dims& dims() const { return dims_; }
  bool contains(std::int64_t a, std::int64_t b, std::int64_t c) const {
    return a >= 0 && b >= 0 && c >= 0 && a < dims_.nx && b < dims_.ny && c < dims_.nz;
  }
  /// Painted? Cells outside the grid are unpainted.
  bool get(std::int64_t a, std::int64_t b, std::int64_t c) const;
  /// Sets one cell; throws ValueError outside the grid.
  void set(std::int64_t a, std::int64_t b, std::int64_t c, bool painted);
  /// Number of painted cells (kept up to date incrementally).
  std::int64_t count() const { return count_; }
  bool empty() const { return count_ == 0; }
  void clear();
  /// Bounding box of painted cells (empty box when nothing is painted).
  CellBox bounds() const;
  /// Bytes used by the table and the allocated blocks.
  std::size_t memoryBytes() const;
  /// Same dims and same painted cells.
  bool operator==(const CellGrid& other) const;

  // ---- block-level access (used by the tools and the mesh builder) ----
  std::int64_t blocksX() const { return bx_; }
  std::int64_t blocksY() const { return by_; }
  std::int64_t blocksZ() const { return bz_; }
  /// The block at block coordinates, or nullptr if none is allocated (all unpainted).
  const Block* block(std::int64_t bx, std::int64_t by, std::int64_t bz) const;
  /// Combines masks into a block: painted = (painted & ~clearMask) | setMask, restricted to
  /// cells inside the grid. If `oldBits` is given it receives the bits before the change.
  /// Returns the change in painted count.
  std::int64_t applyBlock(std::int64_t bx, std::int64_t by, std::int64_t bz, const Block& setMask,
                          const Block& clearMask, Block* oldBits = nullptr);
  /// XORs `bits` into the block with the given linear block index (used by undo/redo).
  void xorBlock(std::int64_t blockLinear, const Block& bits);
  std::int64_t blockLinear(std::int64_t bx, std::int64_t by, std::int64_t bz) const {
    return bx + bx_ * (by + by_ * bz);
  }
  /// Copy of a block's bits (zeros when not allocated).
  Block blockBits(std::int64_t blockLinear) const;
  /// Calls f(bx, by, bz, const Block&) for every allocated block with paint.
  void forEachBlock(const std::function<void(std::int64_t, std::int64_t, std::int64_t, const Block&)>& f) const;
  /// Mask of cells inside the grid for a block (zero bits beyond the grid's far faces).
  Block insideMask(std::int64_t bx, std::int64_t by, std::int64_t bz) const;

 private:
  std::uint64_t* blockWords(std::int64_t linear, bool allocate);

  Dims dims_;
  std::int64_t bx_ = 0, by_ = 0, bz_ = 0;
  std::vector<std::uint32_t> table_;  ///< 0 = no block, else index+1 into pool_
  std::vector<Block> pool_;
  std::vector<std::uint32_t> free_;
  std::int64_t count_ = 0;
};

}  // namespace surfwrap::painter
