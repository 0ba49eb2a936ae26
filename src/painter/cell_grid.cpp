#include "surfwrap/painter/cell_grid.h"

#include <algorithm>
#include <bit>
#include <string>

namespace surfwrap::painter {

void CellBox::include(std::int64_t a, std::int64_t b, std::int64_t c) {
  const std::int64_t p[3] = {a, b, c};
  if (empty()) {
    for (int d = 0; d < 3; ++d) lo[d] = hi[d] = p[d];
    return;
  }
  for (int d = 0; d < 3; ++d) {
    lo[d] = std::min(lo[d], p[d]);
    hi[d] = std::max(hi[d], p[d]);
  }
}

void CellBox::include(const CellBox& other) {
  if (other.empty()) return;
  include(other.lo[0], other.lo[1], other.lo[2]);
  include(other.hi[0], other.hi[1], other.hi[2]);
}

CellGrid::CellGrid(Dims cellDims) : dims_(cellDims) {
  if (cellDims.nx <= 0 || cellDims.ny <= 0 || cellDims.nz <= 0)
    throw ValueError("cell grid dimensions must be positive");
  bx_ = (dims_.nx + kBlockSide - 1) >> kBlockBits;
  by_ = (dims_.ny + kBlockSide - 1) >> kBlockBits;
  bz_ = (dims_.nz + kBlockSide - 1) >> kBlockBits;
  checkAllocation(std::uint64_t(bx_ * by_ * bz_) * sizeof(std::uint32_t), "the painted cell table");
  table_.assign(std::size_t(bx_ * by_ * bz_), 0u);
}

CellGrid CellGrid::forVolume(Dims voxelDims, int cellSize) {
  if (cellSize < 1) throw ValueError("cell size must be at least 1, got " + std::to_string(cellSize));
  auto up = [&](std::int64_t n) { return (n + cellSize - 1) / cellSize; };
  return CellGrid(Dims{up(voxelDims.nx), up(voxelDims.ny), up(voxelDims.nz)});
}

bool CellGrid::get(std::int64_t a, std::int64_t b, std::int64_t c) const {
  if (!contains(a, b, c)) return false;
  const std::uint32_t slot = table_[std::size_t(blockLinear(a >> kBlockBits, b >> kBlockBits, c >> kBlockBits))];
  if (!slot) return false;
  const std::uint64_t w = pool_[slot - 1][std::size_t(c & 7)];
  return (w >> ((a & 7) + 8 * (b & 7))) & 1u;
}

std::uint64_t* CellGrid::blockWords(std::int64_t linear, bool allocate) {
  std::uint32_t& slot = table_[std::size_t(linear)];
  if (!slot) {
    if (!allocate) return nullptr;
    if (!free_.empty()) {
      slot = free_.back() + 1;
      free_.pop_back();
      pool_[slot - 1].fill(0);
    } else {
      pool_.push_back(Block{});
      slot = std::uint32_t(pool_.size());
    }
  }
  return pool_[slot - 1].data();
}

void CellGrid::set(std::int64_t a, std::int64_t b, std::int64_t c, bool painted) {
  if (!contains(a, b, c))
    throw ValueError("cell (" + std::to_string(a) + "," + std::to_string(b) + "," + std::to_string(c) +
                     ") is outside the cell grid");
  const std::int64_t lin = blockLinear(a >> kBlockBits, b >> kBlockBits, c >> kBlockBits);
  std::uint64_t* w = blockWords(lin, painted);
  if (!w) return;
  const std::uint64_t bit = std::uint64_t(1) << ((a & 7) + 8 * (b & 7));
  std::uint64_t& word = w[c & 7];
  const bool was = word & bit;
  if (was == painted) return;
  word ^= bit;
  count_ += painted ? 1 : -1;
}

void CellGrid::clear() {
  std::fill(table_.begin(), table_.end(), 0u);
  pool_.clear();
  free_.clear();
  count_ = 0;
}

CellBox CellGrid::bounds() const {
  CellBox box;
  forEachBlock([&](std::int64_t bx, std::int64_t by, std::int64_t bz, const Block& blk) {
    for (int z = 0; z < kBlockSide; ++z) {
      std::uint64_t w = blk[std::size_t(z)];
      while (w) {
        const int bit = std::countr_zero(w);
        w &= w - 1;
        box.include(bx * 8 + (bit & 7), by * 8 + (bit >> 3), bz * 8 + z);
      }
    }
  });
  return box;
}

std::size_t CellGrid::memoryBytes() const {
  return table_.capacity() * sizeof(std::uint32_t) + pool_.capacity() * sizeof(Block) +
         free_.capacity() * sizeof(std::uint32_t);
}

bool CellGrid::operator==(const CellGrid& other) const {
  if (!(dims_ == other.dims_) || count_ != other.count_) return false;
  for (std::size_t i = 0; i < table_.size(); ++i) {
    if (blockBits(std::int64_t(i)) != other.blockBits(std::int64_t(i))) return false;
  }
  return true;
}

const CellGrid::Block* CellGrid::block(std::int64_t bx, std::int64_t by, std::int64_t bz) const {
  if (bx < 0 || by < 0 || bz < 0 || bx >= bx_ || by >= by_ || bz >= bz_) return nullptr;
  const std::uint32_t slot = table_[std::size_t(blockLinear(bx, by, bz))];
  return slot ? &pool_[slot - 1] : nullptr;
}

CellGrid::Block CellGrid::blockBits(std::int64_t linear) const {
  const std::uint32_t slot = table_[std::size_t(linear)];
  return slot ? pool_[slot - 1] : Block{};
}

CellGrid::Block CellGrid::insideMask(std::int64_t bx, std::int64_t by, std::int64_t bz) const {
  const int xs = int(std::min<std::int64_t>(8, dims_.nx - bx * 8));
  const int ys = int(std::min<std::int64_t>(8, dims_.ny - by * 8));
  const int zs = int(std::min<std::int64_t>(8, dims_.nz - bz * 8));
  std::uint64_t row = xs >= 8 ? 0xFFu : ((1u << xs) - 1u);
  std::uint64_t layer = 0;
  for (int y = 0; y < ys; ++y) layer |= row << (8 * y);
  Block m{};
  for (int z = 0; z < zs; ++z) m[std::size_t(z)] = layer;
  return m;
}

std::int64_t CellGrid::applyBlock(std::int64_t bx, std::int64_t by, std::int64_t bz, const Block& setMask,
                                  const Block& clearMask, Block* oldBits) {
  const std::int64_t lin = blockLinear(bx, by, bz);
  bool anySet = false;
  for (auto w : setMask) anySet |= w != 0;
  std::uint64_t* w = blockWords(lin, anySet);
  if (!w) {
    if (oldBits) oldBits->fill(0);
    return 0;
  }
  const Block inside = (bx == bx_ - 1 || by == by_ - 1 || bz == bz_ - 1) ? insideMask(bx, by, bz) : Block{};
  const bool edge = bx == bx_ - 1 || by == by_ - 1 || bz == bz_ - 1;
  std::int64_t delta = 0;
  bool anyLeft = false;
  for (int z = 0; z < kBlockSide; ++z) {
    const std::uint64_t old = w[z];
    if (oldBits) (*oldBits)[std::size_t(z)] = old;
    std::uint64_t nw = (old & ~clearMask[std::size_t(z)]) | setMask[std::size_t(z)];
    if (edge) nw &= inside[std::size_t(z)];
    delta += std::popcount(nw) - std::popcount(old);
    w[z] = nw;
    anyLeft |= nw != 0;
  }
  count_ += delta;
  if (!anyLeft) {  // give empty blocks back so erased regions cost no memory
    std::uint32_t& slot = table_[std::size_t(lin)];
    free_.push_back(slot - 1);
    slot = 0;
  }
  return delta;
}

void CellGrid::xorBlock(std::int64_t linear, const Block& bits) {
  std::uint64_t* w = blockWords(linear, true);
  std::int64_t delta = 0;
  bool anyLeft = false;
  for (int z = 0; z < kBlockSide; ++z) {
    const std::uint64_t nw = w[z] ^ bits[std::size_t(z)];
    delta += std::popcount(nw) - std::popcount(w[z]);
    w[z] = nw;
    anyLeft |= nw != 0;
  }
  count_ += delta;
  if (!anyLeft) {
    std::uint32_t& slot = table_[std::size_t(linear)];
    free_.push_back(slot - 1);
    slot = 0;
  }
}

void CellGrid::forEachBlock(
    const std::function<void(std::int64_t, std::int64_t, std::int64_t, const Block&)>& f) const {
  for (std::int64_t bz = 0; bz < bz_; ++bz)
    for (std::int64_t by = 0; by < by_; ++by)
      for (std::int64_t bx = 0; bx < bx_; ++bx) {
        const std::uint32_t slot = table_[std::size_t(blockLinear(bx, by, bz))];
        if (slot) f(bx, by, bz, pool_[slot - 1]);
      }
}

}  // namespace surfwrap::painter
