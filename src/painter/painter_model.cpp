// The Mesh Painter model (thesis 3.5.1, 3.5.2; C.3). See painter_model.h for the rules.
#include "surfwrap/painter/painter_model.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <deque>
#include <string>
#include <unordered_map>

namespace surfwrap::painter {

const char* orientationName(Orientation o) {
  switch (o) {
    case Orientation::Inline:
      return "Inline";
    case Orientation::Crossline:
      return "Crossline";
    case Orientation::Time:
      break;
  }
  return "Time/Depth";
}
int normalAxis(Orientation o) { return int(o); }
int uAxis(Orientation o) { return o == Orientation::Inline ? 1 : 0; }
int vAxis(Orientation o) { return o == Orientation::Time ? 1 : 2; }

std::int64_t SliceMask::countNonZero() const {
  return std::int64_t(std::count_if(values.begin(), values.end(), [](std::uint8_t v) { return v != 0; }));
}

namespace {
std::int64_t dimAlong(const Dims& d, int axis) { return axis == 0 ? d.nx : axis == 1 ? d.ny : d.nz; }
}  // namespace

// ---- internal state ----------------------------------------------------------------------

struct PainterModel::Stroke {
  Tool tool = Tool::Brush;
  bool hasLast = false;
  Orientation lastOrientation = Orientation::Time;
  double lastU = 0, lastV = 0;
  std::unordered_map<std::int64_t, CellGrid::Block> original;  // block bits before the stroke
  CellBox dirty;
};

// One undo step: XOR of the cell bits before and after, only the changed 64-bit words kept.
struct Delta {
  std::vector<std::uint32_t> blocks;
  std::vector<std::uint8_t> wordMasks;
  std::vector<std::uint64_t> words;
  CellBox dirty;
  std::size_t bytes() const {
    return blocks.size() * sizeof(std::uint32_t) + wordMasks.size() + words.size() * sizeof(std::uint64_t) +
           sizeof(Delta);
  }
  void applyTo(CellGrid& cells) const {
    std::size_t wi = 0;
    for (std::size_t b = 0; b < blocks.size(); ++b) {
      CellGrid::Block x{};
      for (int z = 0; z < 8; ++z)
        if ((wordMasks[b] >> z) & 1) x[std::size_t(z)] = words[wi++];
      cells.xorBlock(blocks[b], x);
    }
  }
};

struct PainterModel::History {
  std::deque<Delta> undo, redo;
  std::size_t bytes = 0;
};

struct PainterModel::OnionState {
  bool valid = false;
  SlabRange range;
  std::vector<std::uint32_t> counts;  // slices of the slab with a target voxel at (u,v)
  SliceMask mask;
};

// ---- construction --------------------------------------------------------------------------

PainterModel::PainterModel(const Volume& target, int cellSize) : PainterModel(target, PainterOptions{cellSize}) {}

PainterModel::PainterModel(const Volume& target, const PainterOptions& options)
    : target_(target), display_(target), options_(options), cellSize_(options.cellSize) {
  if (target.empty()) throw ValueError("the Mesh Painter needs a target volume");
  if (cellSize_ < 1) throw ValueError("cell size must be at least 1, got " + std::to_string(cellSize_));
  cells_ = CellGrid::forVolume(target.dims(), cellSize_);
  history_ = std::make_unique<History>();
  for (auto& o : onion_) o = std::make_unique<OnionState>();
  resetRanges();
}

PainterModel::~PainterModel() = default;

void PainterModel::resetRanges() {
  for (int o = 0; o < 3; ++o) range_[o] = SlabRange{0, sliceCount(Orientation(o)) - 1};
}

void PainterModel::notify(std::uint32_t flags, const CellBox& dirty) {
  ++version_;
  const Change change{flags, dirty};
  const auto listeners = listeners_;  // a listener may remove itself
  for (const auto& [id, fn] : listeners) fn(change);
}

int PainterModel::addListener(ChangeListener listener) {
  listeners_.emplace_back(nextListenerId_, std::move(listener));
  return nextListenerId_++;
}

void PainterModel::removeListener(int id) {
  std::erase_if(listeners_, [&](const auto& p) { return p.first == id; });
}

// ---- orientation, slices ---------------------------------------------------------------

void PainterModel::setOrientation(Orientation o) {
  if (o == orientation_) return;
  orientation_ = o;
  notify(ChangeSlice);
}

int PainterModel::sliceCount(Orientation o) const { return int(dimAlong(dims(), normalAxis(o))); }
std::int64_t PainterModel::sliceWidth(Orientation o) const { return dimAlong(dims(), uAxis(o)); }
std::int64_t PainterModel::sliceHeight(Orientation o) const { return dimAlong(dims(), vAxis(o)); }
std::int64_t PainterModel::cellLayers(Orientation o) const { return dimAlong(cells_.dims(), normalAxis(o)); }

int PainterModel::setCurrentSlice(Orientation o, int slice) {
  slice = std::clamp(slice, 0, sliceCount(o) - 1);
  if (current_[int(o)] != slice) {
    current_[int(o)] = slice;
    notify(ChangeSlice);
  }
  return slice;
}

// ---- slab range (thesis 3.5.2.1) ----------------------------------------------------------

namespace {
// Valid bounds: lower = a*C, upper = min((b+1)*C - 1, n - 1) for cell layers a, b.
int lowerOf(std::int64_t layer, int C) { return int(layer * C); }
int upperOf(std::int64_t layer, int C, int n) { return int(std::min<std::int64_t>((layer + 1) * C - 1, n - 1)); }
}  // namespace

int PainterModel::snapBound(Orientation o, Bound which, double slice) const {
  const int n = sliceCount(o);
  const std::int64_t L = cellLayers(o);
  const int C = cellSize_;
  if (!std::isfinite(slice)) throw ValueError("slice bound is not a finite number");
  auto value = [&](std::int64_t layer) { return which == Bound::Lower ? lowerOf(layer, C) : upperOf(layer, C, n); };
  const double guess = which == Bound::Lower ? slice / C : (slice + 1) / C - 1;
  const std::int64_t base = std::clamp<std::int64_t>(std::int64_t(std::floor(guess)), 0, L - 1);
  std::int64_t best = base;
  for (std::int64_t cand : {base - 1, base + 1})
    if (cand >= 0 && cand < L && std::abs(value(cand) - slice) < std::abs(value(best) - slice)) best = cand;
  return value(best);
}

SlabRange PainterModel::setRange(Orientation o, double lower, double upper) {
  if (!(lower <= upper))
    throw ValueError("inverted slab range: lower bound " + std::to_string(lower) + " is above upper bound " +
                     std::to_string(upper));
  SlabRange r{snapBound(o, Bound::Lower, lower), snapBound(o, Bound::Upper, upper)};
  if (r.upper < r.lower) r.upper = upperOf(r.lower / cellSize_, cellSize_, sliceCount(o));
  if (!(r == range_[int(o)])) {
    range_[int(o)] = r;
    notify(ChangeRange);
  }
  return r;
}

SlabRange PainterModel::setBound(Orientation o, Bound which, double slice) {
  SlabRange r = range_[int(o)];
  const int C = cellSize_, n = sliceCount(o);
  if (which == Bound::Lower) {
    r.lower = std::min(snapBound(o, Bound::Lower, slice), lowerOf(r.upper / C, C));
  } else {
    r.upper = std::max(snapBound(o, Bound::Upper, slice), upperOf(r.lower / C, C, n));
  }
  if (!(r == range_[int(o)])) {
    range_[int(o)] = r;
    notify(ChangeRange);
  }
  return r;
}

SlabRange PainterModel::stepBound(Orientation o, Bound which, int cells) {
  SlabRange r = range_[int(o)];
  const int C = cellSize_, n = sliceCount(o);
  const std::int64_t la = r.lower / C, lb = r.upper / C;
  if (which == Bound::Lower) {
    r.lower = lowerOf(std::clamp<std::int64_t>(la + cells, 0, lb), C);
  } else {
    r.upper = upperOf(std::clamp<std::int64_t>(lb + cells, la, cellLayers(o) - 1), C, n);
  }
  if (!(r == range_[int(o)])) {
    range_[int(o)] = r;
    notify(ChangeRange);
  }
  return r;
}

SlabRange PainterModel::shiftRange(Orientation o, int cells) {
  SlabRange r = range_[int(o)];
  const int C = cellSize_, n = sliceCount(o);
  const std::int64_t la = r.lower / C, lb = r.upper / C;
  const std::int64_t delta = std::clamp<std::int64_t>(cells, -la, cellLayers(o) - 1 - lb);
  r = SlabRange{lowerOf(la + delta, C), upperOf(lb + delta, C, n)};
  if (!(r == range_[int(o)])) {
    range_[int(o)] = r;
    notify(ChangeRange);
  }
  return r;
}

std::pair<std::int64_t, std::int64_t> PainterModel::slabCells(Orientation o) const {
  return {range_[int(o)].lower / cellSize_, range_[int(o)].upper / cellSize_};
}

double PainterModel::surveyNumber(Orientation o, double slice) const {
  return target_.axes()[std::size_t(normalAxis(o))].toSurvey(slice);
}

double PainterModel::sliceFromSurvey(Orientation o, double survey) const {
  return target_.axes()[std::size_t(normalAxis(o))].toIndex(survey);
}

std::string PainterModel::sliceLabel(Orientation o, int slice) const {
  const AxisNumbering& ax = target_.axes()[std::size_t(normalAxis(o))];
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3f", ax.toSurvey(slice));
  std::string s = buf;
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  if (s == "-0") s = "0";
  if (!ax.unit.empty()) s += " " + ax.unit;
  return s;
}

// ---- resolution ----------------------------------------------------------------------------

void PainterModel::setCellSize(int cellSize) {
  const std::int64_t maxDim = std::max({dims().nx, dims().ny, dims().nz});
  if (cellSize < 1 || cellSize > maxDim)
    throw ValueError("cell size must be between 1 and " + std::to_string(maxDim) + ", got " + std::to_string(cellSize));
  if (stroke_) stroke_.reset();
  const CellBox old = cells_.bounds();
  cellSize_ = cellSize;
  cells_ = CellGrid::forVolume(dims(), cellSize_);
  clearHistory();
  for (int o = 0; o < 3; ++o) {
    const SlabRange r = range_[o];
    range_[o] =
        SlabRange{snapBound(Orientation(o), Bound::Lower, r.lower), snapBound(Orientation(o), Bound::Upper, r.upper)};
    if (range_[o].upper < range_[o].lower)
      range_[o].upper = upperOf(range_[o].lower / cellSize_, cellSize_, sliceCount(Orientation(o)));
    onion_[o]->valid = false;
  }
  notify(ChangeCellSize | ChangePaint | ChangeRange | ChangeHistory, old);
}

void PainterModel::setCells(const CellGrid& cells) {
  if (!(cells.dims() == cells_.dims()))
    throw ValueError("the painted cells have a different grid than the model at cell size " +
                     std::to_string(cellSize_));
  if (stroke_) endStroke();
  auto stroke = std::make_unique<Stroke>();
  const std::int64_t nb = cells_.blocksX() * cells_.blocksY() * cells_.blocksZ();
  for (std::int64_t lin = 0; lin < nb; ++lin) {
    const CellGrid::Block a = cells_.blockBits(lin), b = cells.blockBits(lin);
    if (a == b) continue;
    CellGrid::Block x;
    for (int z = 0; z < 8; ++z) x[std::size_t(z)] = a[std::size_t(z)] ^ b[std::size_t(z)];
    stroke->original.emplace(lin, a);
    cells_.xorBlock(lin, x);
  }
  stroke->dirty = cells.bounds();
  stroke->dirty.include(cells_.bounds());
  const CellBox dirty = stroke->dirty;
  recordDelta(std::move(stroke));
  notify(ChangePaint | ChangeHistory, dirty);
}

// ---- tools -----------------------------------------------------------------------------------

void PainterModel::beginStroke(Tool tool) {
  if (stroke_) endStroke();
  stroke_ = std::make_unique<Stroke>();
  stroke_->tool = tool;
}

void PainterModel::endStroke() {
  if (!stroke_) return;
  recordDelta(std::move(stroke_));
  stroke_.reset();
  notify(ChangeHistory);
}

void PainterModel::recordDelta(std::unique_ptr<Stroke> stroke) {
  Delta d;
  d.dirty = stroke->dirty;
  std::vector<std::int64_t> keys;
  keys.reserve(stroke->original.size());
  for (const auto& kv : stroke->original) keys.push_back(kv.first);
  std::sort(keys.begin(), keys.end());
  for (std::int64_t lin : keys) {
    const CellGrid::Block& before = stroke->original.at(lin);
    const CellGrid::Block now = cells_.blockBits(lin);
    std::uint8_t mask = 0;
    for (int z = 0; z < 8; ++z)
      if (before[std::size_t(z)] != now[std::size_t(z)]) mask |= std::uint8_t(1u << z);
    if (!mask) continue;
    d.blocks.push_back(std::uint32_t(lin));
    d.wordMasks.push_back(mask);
    for (int z = 0; z < 8; ++z)
      if ((mask >> z) & 1) d.words.push_back(before[std::size_t(z)] ^ now[std::size_t(z)]);
  }
  if (d.blocks.empty()) return;
  History& h = *history_;
  for (const Delta& r : h.redo) h.bytes -= r.bytes();
  h.redo.clear();
  h.bytes += d.bytes();
  h.undo.push_back(std::move(d));
  // Memory cap (ITK-SNAP style): forget the oldest steps first.
  while (!h.undo.empty() && (h.bytes > options_.undoMemoryLimit || h.undo.size() > options_.undoMaxSteps)) {
    h.bytes -= h.undo.front().bytes();
    h.undo.pop_front();
  }
}

EditResult PainterModel::dab(Orientation o, double u, double v, double radius) {
  EditResult res;
  if (!isInRange(o)) {
    res.outOfRange = true;
    res.reason = "slice " + sliceLabel(o, currentSlice(o)) + " is outside the brush range " +
                 sliceLabel(o, range_[int(o)].lower) + " to " + sliceLabel(o, range_[int(o)].upper);
    if (stroke_) stroke_->hasLast = false;
    return res;
  }
  if (!std::isfinite(u) || !std::isfinite(v) || !std::isfinite(radius))
    throw ValueError("brush position and radius must be finite numbers");
  const bool ownStroke = !stroke_;
  if (ownStroke) beginStroke(Tool::Brush);
  Stroke& st = *stroke_;
  const int C = cellSize_;
  const int ua = uAxis(o), va = vAxis(o), na = normalAxis(o);
  const std::int64_t ncu = dimAlong(cells_.dims(), ua), ncv = dimAlong(cells_.dims(), va);
  const double u0 = (st.hasLast && st.lastOrientation == o) ? st.lastU : u;
  const double v0 = (st.hasLast && st.lastOrientation == o) ? st.lastV : v;
  st.hasLast = true, st.lastOrientation = o, st.lastU = u, st.lastV = v;

  // Swept disc: cells whose centre lies within r of the segment (u0,v0)-(u,v).
  const double r = std::max(radius, 0.5 * C);
  const double half = 0.5 * (C - 1);  // cell centre = a*C + half
  const std::int64_t a0 = std::max<std::int64_t>(0, std::int64_t(std::floor((std::min(u0, u) - r) / C)) - 1);
  const std::int64_t a1 = std::min<std::int64_t>(ncu - 1, std::int64_t(std::floor((std::max(u0, u) + r) / C)) + 1);
  const std::int64_t b0 = std::max<std::int64_t>(0, std::int64_t(std::floor((std::min(v0, v) - r) / C)) - 1);
  const std::int64_t b1 = std::min<std::int64_t>(ncv - 1, std::int64_t(std::floor((std::max(v0, v) + r) / C)) + 1);
  if (a0 > a1 || b0 > b1) {
    res.reason = "the brush is outside the slice";
    if (ownStroke) endStroke();
    return res;
  }
  const std::int64_t fw = a1 - a0 + 1, fh = b1 - b0 + 1;
  std::vector<std::uint8_t> foot(std::size_t(fw * fh), 0);
  const double du = u - u0, dv = v - v0, len2 = du * du + dv * dv;
  for (std::int64_t b = b0; b <= b1; ++b)
    for (std::int64_t a = a0; a <= a1; ++a) {
      const double cu = double(a * C) + half, cv = double(b * C) + half;
      double t = len2 > 0 ? ((cu - u0) * du + (cv - v0) * dv) / len2 : 0.0;
      t = std::clamp(t, 0.0, 1.0);
      const double eu = cu - (u0 + t * du), ev = cv - (v0 + t * dv);
      if (eu * eu + ev * ev <= r * r) foot[std::size_t((a - a0) + fw * (b - b0))] = 1;
    }
  // The cell under the cursor is always covered, however small the brush.
  auto cellUnder = [&](double x) { return std::int64_t(std::floor(x + 0.5)) / C; };
  for (auto [pu, pv] : {std::pair{u, v}, std::pair{u0, v0}}) {
    const std::int64_t a = cellUnder(pu), b = cellUnder(pv);
    if (a >= a0 && a <= a1 && b >= b0 && b <= b1 && pu >= -0.5 && pv >= -0.5)
      foot[std::size_t((a - a0) + fw * (b - b0))] = 1;
  }
  const auto [w0, w1] = slabCells(o);

  // Visit the blocks of the (u,v,w) cell box and combine the footprint into each.
  std::int64_t lo[3], hi[3];
  lo[ua] = a0, hi[ua] = a1, lo[va] = b0, hi[va] = b1, lo[na] = w0, hi[na] = w1;
  std::int64_t delta = 0;
  for (std::int64_t bz = lo[2] >> 3; bz <= hi[2] >> 3; ++bz)
    for (std::int64_t by = lo[1] >> 3; by <= hi[1] >> 3; ++by)
      for (std::int64_t bx = lo[0] >> 3; bx <= hi[0] >> 3; ++bx) {
        CellGrid::Block mask{};
        bool any = false;
        for (int z = 0; z < 8; ++z) {
          const std::int64_t c = bz * 8 + z;
          if (c < lo[2] || c > hi[2]) continue;
          std::uint64_t word = 0;
          for (int y = 0; y < 8; ++y) {
            const std::int64_t b = by * 8 + y;
            if (b < lo[1] || b > hi[1]) continue;
            for (int x = 0; x < 8; ++x) {
              const std::int64_t a = bx * 8 + x;
              if (a < lo[0] || a > hi[0]) continue;
              const std::int64_t p[3] = {a, b, c};
              if (foot[std::size_t((p[ua] - a0) + fw * (p[va] - b0))]) word |= std::uint64_t(1) << (x + 8 * y);
            }
          }
          mask[std::size_t(z)] = word;
          any |= word != 0;
        }
        if (!any) continue;
        const std::int64_t lin = cells_.blockLinear(bx, by, bz);
        CellGrid::Block old;
        const std::int64_t d = st.tool == Tool::Brush ? cells_.applyBlock(bx, by, bz, mask, CellGrid::Block{}, &old)
                                                      : cells_.applyBlock(bx, by, bz, CellGrid::Block{}, mask, &old);
        if (d != 0) st.original.try_emplace(lin, old);
        delta += d;
      }
  res.applied = true;
  res.cellsChanged = delta < 0 ? -delta : delta;
  for (int k = 0; k < 3; ++k) res.dirty.lo[k] = lo[k], res.dirty.hi[k] = hi[k];
  st.dirty.include(res.dirty);
  if (res.cellsChanged) notify(ChangePaint, res.dirty);
  if (ownStroke) endStroke();
  return res;
}

EditResult PainterModel::floodFill(Orientation o, double u, double v, Progress* progress) {
  EditResult res;
  if (!isInRange(o)) {
    res.outOfRange = true;
    res.reason = "slice " + sliceLabel(o, currentSlice(o)) + " is outside the brush range " +
                 sliceLabel(o, range_[int(o)].lower) + " to " + sliceLabel(o, range_[int(o)].upper);
    return res;
  }
  const int C = cellSize_;
  const int ua = uAxis(o), va = vAxis(o), na = normalAxis(o);
  const std::int64_t ncu = dimAlong(cells_.dims(), ua), ncv = dimAlong(cells_.dims(), va);
  const std::int64_t iu = std::int64_t(std::floor(u + 0.5)), iv = std::int64_t(std::floor(v + 0.5));
  if (!std::isfinite(u) || !std::isfinite(v) || iu < 0 || iv < 0 || iu >= sliceWidth(o) || iv >= sliceHeight(o)) {
    res.reason = "the click is outside the slice";
    return res;
  }
  // Plain locals, not a structured binding: the lambdas below capture them (clang 14, the
  // fuzz build's compiler, cannot capture structured bindings).
  const auto slab = slabCells(o);
  const std::int64_t w0 = slab.first, w1 = slab.second;
  const std::int64_t sa = iu / C, sb = iv / C, sw = currentSlice(o) / C;
  auto cellAt = [&](std::int64_t a, std::int64_t b, std::int64_t w) {
    std::int64_t p[3];
    p[ua] = a, p[va] = b, p[na] = w;
    return cells_.get(p[0], p[1], p[2]);
  };
  if (cellAt(sa, sb, sw)) {
    res.reason = "the click is on paint: flood fill starts in an unpainted region";
    return res;
  }
  const std::int64_t nw = w1 - w0 + 1;
  checkAllocation(std::uint64_t(ncu * ncv * nw / 8 + 1), "the flood fill region");
  std::vector<std::uint64_t> visited(std::size_t((ncu * ncv * nw + 63) / 64), 0);
  auto vidx = [&](std::int64_t a, std::int64_t b, std::int64_t w) { return a + ncu * (b + ncv * (w - w0)); };
  auto isVisited = [&](std::int64_t i) { return (visited[std::size_t(i >> 6)] >> (i & 63)) & 1; };
  auto fillable = [&](std::int64_t a, std::int64_t b, std::int64_t w) {
    return !isVisited(vidx(a, b, w)) && !cellAt(a, b, w);
  };
  struct Span {
    std::int64_t a0, a1, b, w;
  };
  std::vector<Span> spans;
  std::vector<std::array<std::int64_t, 3>> seeds{{sa, sb, sw}};
  const std::string leak =
      "the region is open: it reaches the border of the slice, so nothing was filled "
      "(close it with the brush first)";
  std::int64_t filled = 0;
  while (!seeds.empty()) {
    auto [a, b, w] = seeds.back();
    seeds.pop_back();
    if (!fillable(a, b, w)) continue;
    // Scanline fill along u (thesis C.3.2: flood fill works in 3D inside the slab).
    std::int64_t l = a, rr = a;
    while (l > 0 && fillable(l - 1, b, w)) --l;
    while (rr < ncu - 1 && fillable(rr + 1, b, w)) ++rr;
    if (l == 0 || rr == ncu - 1 || b == 0 || b == ncv - 1) {
      res.reason = leak;
      return res;
    }
    for (std::int64_t x = l; x <= rr; ++x) {
      const std::int64_t i = vidx(x, b, w);
      visited[std::size_t(i >> 6)] |= std::uint64_t(1) << (i & 63);
    }
    filled += rr - l + 1;
    spans.push_back(Span{l, rr, b, w});
    if ((spans.size() & 0xFFF) == 0) reportProgress(progress, 0.5, "flood fill");
    const std::int64_t nb[4][2] = {{b - 1, w}, {b + 1, w}, {b, w - 1}, {b, w + 1}};
    for (const auto& n : nb) {
      if (n[1] < w0 || n[1] > w1) continue;  // the slab ends bound the fill
      bool inRun = false;
      for (std::int64_t x = l; x <= rr; ++x) {
        const bool f = fillable(x, n[0], n[1]);
        if (f && !inRun) seeds.push_back({x, n[0], n[1]});
        inRun = f;
      }
    }
  }
  // Apply as one undo step.
  if (stroke_) endStroke();
  beginStroke(Tool::Brush);
  std::unordered_map<std::int64_t, CellGrid::Block> masks;
  for (const Span& s : spans)
    for (std::int64_t x = s.a0; x <= s.a1; ++x) {
      std::int64_t p[3];
      p[ua] = x, p[va] = s.b, p[na] = s.w;
      auto& m = masks[cells_.blockLinear(p[0] >> 3, p[1] >> 3, p[2] >> 3)];
      m[std::size_t(p[2] & 7)] |= std::uint64_t(1) << ((p[0] & 7) + 8 * (p[1] & 7));
      res.dirty.include(p[0], p[1], p[2]);
    }
  const std::int64_t bxN = cells_.blocksX(), byN = cells_.blocksY();
  for (const auto& [lin, m] : masks) {
    CellGrid::Block old;
    const std::int64_t bx = lin % bxN, by = (lin / bxN) % byN, bz = lin / (bxN * byN);
    cells_.applyBlock(bx, by, bz, m, CellGrid::Block{}, &old);
    stroke_->original.try_emplace(lin, old);
  }
  stroke_->dirty = res.dirty;
  res.applied = true;
  res.cellsChanged = filled;
  notify(ChangePaint, res.dirty);
  endStroke();
  return res;
}

// ---- undo / redo -----------------------------------------------------------------------------

bool PainterModel::canUndo() const { return !history_->undo.empty() || (stroke_ && !stroke_->original.empty()); }
bool PainterModel::canRedo() const { return !history_->redo.empty(); }
std::size_t PainterModel::undoSteps() const { return history_->undo.size(); }
std::size_t PainterModel::undoMemoryBytes() const { return history_->bytes; }

void PainterModel::setUndoMemoryLimit(std::size_t bytes) {
  options_.undoMemoryLimit = bytes;
  History& h = *history_;
  while (!h.undo.empty() && h.bytes > bytes) {
    h.bytes -= h.undo.front().bytes();
    h.undo.pop_front();
  }
  notify(ChangeHistory);
}

void PainterModel::clearHistory() {
  history_->undo.clear();
  history_->redo.clear();
  history_->bytes = 0;
}

bool PainterModel::undo() {
  if (stroke_) endStroke();
  History& h = *history_;
  if (h.undo.empty()) return false;
  Delta d = std::move(h.undo.back());
  h.undo.pop_back();
  d.applyTo(cells_);  // XOR deltas are their own inverse
  const CellBox dirty = d.dirty;
  h.redo.push_back(std::move(d));
  notify(ChangePaint | ChangeHistory, dirty);
  return true;
}

bool PainterModel::redo() {
  if (stroke_) endStroke();
  History& h = *history_;
  if (h.redo.empty()) return false;
  Delta d = std::move(h.redo.back());
  h.redo.pop_back();
  d.applyTo(cells_);
  const CellBox dirty = d.dirty;
  h.undo.push_back(std::move(d));
  notify(ChangePaint | ChangeHistory, dirty);
  return true;
}

// ---- target voxels, onion skin -------------------------------------------------------------

void PainterModel::setClassifier(const Classifier& classifier) {
  classifier_ = classifier;
  for (auto& s : onion_) s->valid = false;
  notify(ChangeClassifier);
}

void PainterModel::clearClassifier() {
  classifier_.reset();
  for (auto& s : onion_) s->valid = false;
  notify(ChangeClassifier);
}

namespace {
// Calls f(u, v, value, columnValid) for every voxel of a slice, in native voxel type.
template <class F>
void forSlice(const Volume& vol, Orientation o, int slice, F&& f) {
  const std::int64_t nx = vol.nx(), ny = vol.ny();
  const int ua = uAxis(o), va = vAxis(o), na = normalAxis(o);
  const std::int64_t W = dimAlong(vol.dims(), ua), H = dimAlong(vol.dims(), va);
  const std::int64_t stride[3] = {1, nx, nx * ny};
  vol.visit([&](const auto* vox) {
    const auto* base = vox + std::int64_t(slice) * stride[na];
    for (std::int64_t v = 0; v < H; ++v) {
      const auto* row = base + v * stride[va];
      for (std::int64_t u = 0; u < W; ++u) {
        std::int64_t p[3];
        p[ua] = u, p[va] = v, p[na] = slice;
        f(u, v, double(row[u * stride[ua]]), vol.columnValid(p[0], p[1]));
      }
    }
  });
}
}  // namespace

SliceMask PainterModel::sliceTargets(Orientation o, int slice) const {
  if (slice < 0 || slice >= sliceCount(o))
    throw ValueError("slice " + std::to_string(slice) + " is outside the volume");
  SliceMask m{sliceWidth(o), sliceHeight(o), {}};
  m.values.assign(std::size_t(m.width * m.height), 0);
  if (!classifier_) return m;
  const Classifier& cl = *classifier_;
  forSlice(target_, o, slice, [&](std::int64_t u, std::int64_t v, double val, bool valid) {
    if (valid) m.values[std::size_t(u + m.width * v)] = cl.rangeOf(val);
  });
  return m;
}

SliceMask PainterModel::onionSkinRecomputed(Orientation o) const {
  SliceMask m{sliceWidth(o), sliceHeight(o), {}};
  m.values.assign(std::size_t(m.width * m.height), 0);
  if (!classifier_) return m;
  const Classifier& cl = *classifier_;
  const SlabRange r = range_[int(o)];
  for (int s = r.lower; s <= r.upper; ++s)
    forSlice(target_, o, s, [&](std::int64_t u, std::int64_t v, double val, bool valid) {
      if (valid && cl.isTarget(val)) m.values[std::size_t(u + m.width * v)] = 1;
    });
  return m;
}

const SliceMask& PainterModel::onionSkin(Orientation o) {
  OnionState& st = *onion_[int(o)];
  const SlabRange want = range_[int(o)];
  const std::int64_t W = sliceWidth(o), H = sliceHeight(o);
  auto addSlice = [&](int s, int sign) {
    if (!classifier_) return;
    const Classifier& cl = *classifier_;
    forSlice(target_, o, s, [&](std::int64_t u, std::int64_t v, double val, bool valid) {
      if (!valid || !cl.isTarget(val)) return;
      const std::size_t i = std::size_t(u + W * v);
      st.counts[i] += std::uint32_t(sign);
      st.mask.values[i] = st.counts[i] != 0;
    });
  };
  const bool overlap = st.valid && want.lower <= st.range.upper && st.range.lower <= want.upper;
  const int changedSlices = std::abs(want.lower - st.range.lower) + std::abs(want.upper - st.range.upper);
  if (!overlap || changedSlices > want.sliceCount()) {
    st.counts.assign(std::size_t(W * H), 0);
    st.mask = SliceMask{W, H, std::vector<std::uint8_t>(std::size_t(W * H), 0)};
    for (int s = want.lower; s <= want.upper; ++s) addSlice(s, +1);
  } else {
    // Incremental (C.3.1.2 notes the composite is costly): only the slices that entered or left.
    for (int s = want.lower; s < st.range.lower; ++s) addSlice(s, +1);
    for (int s = st.range.upper + 1; s <= want.upper; ++s) addSlice(s, +1);
    for (int s = st.range.lower; s < want.lower; ++s) addSlice(s, -1);
    for (int s = want.upper + 1; s <= st.range.upper; ++s) addSlice(s, -1);
  }
  st.range = want;
  st.valid = true;
  return st.mask;
}

// ---- display volume ---------------------------------------------------------------------

void PainterModel::setDisplayVolume(const Volume& display) {
  if (display.empty()) throw ValueError("the display volume is empty");
  if (!(display.dims() == target_.dims()))
    throw ValueError("the display volume is " + std::to_string(display.nx()) + "x" + std::to_string(display.ny()) +
                     "x" + std::to_string(display.nz()) + " but the target volume is " + std::to_string(dims().nx) +
                     "x" + std::to_string(dims().ny) + "x" + std::to_string(dims().nz) +
                     "; the display volume must have the same dimensions");
  display_ = display;
  notify(ChangeDisplay);
}

void PainterModel::resetDisplayVolume() {
  display_ = target_;
  notify(ChangeDisplay);
}

std::vector<float> PainterModel::displaySlice(Orientation o, int slice) const {
  if (slice < 0 || slice >= sliceCount(o))
    throw ValueError("slice " + std::to_string(slice) + " is outside the volume");
  const std::int64_t W = sliceWidth(o);
  std::vector<float> out(std::size_t(W * sliceHeight(o)));
  forSlice(display_, o, slice,
           [&](std::int64_t u, std::int64_t v, double val, bool) { out[std::size_t(u + W * v)] = float(val); });
  return out;
}

// ---- output --------------------------------------------------------------------------------

SliceMask PainterModel::sliceCells(Orientation o, int slice) const {
  if (slice < 0 || slice >= sliceCount(o))
    throw ValueError("slice " + std::to_string(slice) + " is outside the volume");
  const int ua = uAxis(o), va = vAxis(o), na = normalAxis(o);
  SliceMask m{sliceWidth(o), sliceHeight(o), {}};
  m.values.assign(std::size_t(m.width * m.height), 0);
  const int C = cellSize_;
  const std::int64_t nb[3] = {cells_.blocksX(), cells_.blocksY(), cells_.blocksZ()};
  const std::int64_t layer = slice / C;
  // Walk the blocks of the cell layer (repainted on every dab, so no per-cell table lookups).
  std::int64_t bc[3];
  bc[na] = layer >> 3;
  for (bc[va] = 0; bc[va] < nb[va]; ++bc[va])
    for (bc[ua] = 0; bc[ua] < nb[ua]; ++bc[ua]) {
      const CellGrid::Block* blk = cells_.block(bc[0], bc[1], bc[2]);
      if (!blk) continue;
      for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 8; ++x) {
          int local[3];
          local[ua] = x, local[va] = y, local[na] = int(layer & 7);
          if (!(((*blk)[std::size_t(local[2])] >> (local[0] + 8 * local[1])) & 1)) continue;
          const std::int64_t a = bc[ua] * 8 + x, b = bc[va] * 8 + y;
          for (std::int64_t v = b * C; v < std::min<std::int64_t>((b + 1) * C, m.height); ++v)
            for (std::int64_t u = a * C; u < std::min<std::int64_t>((a + 1) * C, m.width); ++u)
              m.values[std::size_t(u + m.width * v)] = 1;
        }
    }
  return m;
}

Volume PainterModel::cellsToMask() const {
  Volume mask = target_.sameGrid(VoxelType::UInt8);
  std::uint8_t* out = mask.data<std::uint8_t>();
  const int C = cellSize_;
  const Dims d = dims();
  cells_.forEachBlock([&](std::int64_t bx, std::int64_t by, std::int64_t bz, const CellGrid::Block& blk) {
    for (int z = 0; z < 8; ++z) {
      std::uint64_t w = blk[std::size_t(z)];
      while (w) {
        const int bit = std::countr_zero(w);
        w &= w - 1;
        const std::int64_t a = bx * 8 + (bit & 7), b = by * 8 + (bit >> 3), c = bz * 8 + z;
        for (std::int64_t k = c * C; k < std::min<std::int64_t>((c + 1) * C, d.nz); ++k)
          for (std::int64_t j = b * C; j < std::min<std::int64_t>((b + 1) * C, d.ny); ++j)
            for (std::int64_t i = a * C; i < std::min<std::int64_t>((a + 1) * C, d.nx); ++i)
              out[mask.linearIndex(i, j, k)] = 1;
      }
    }
  });
  return mask;
}

TriMesh PainterModel::buildBasisMesh(BasisMeshReport* report, Progress* progress) const {
  return painter::buildBasisMesh(cells_, cellSize_, report, dims(), progress);
}

}  // namespace surfwrap::painter
