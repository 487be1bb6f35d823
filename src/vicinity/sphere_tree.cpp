// BSP sphere tree: build by out-of-place three-way partition, self-join by node.
//
// Build. A node owns a range of spheres (as the caller's indices). From the
// box of their centres (and their largest radius) it picks the split plane
// (axis cycling with depth; an axis along which all centres agree is skipped)
// and distributes the range in one branch-free pass: spanning spheres go
// straight to their final place in m_ids, left and right ones to the two ends
// of the same range in the other ping-pong index buffer, where the children
// pick them up. Only 4-byte indices move; the packed spheres (m_spheres) are
// written once, when a node's own set is final. Left spheres end at least a
// slack before the plane (c + r <= split - slack), right ones start a slack
// after it, so no left sphere can intersect a right one even with the
// rounding of the intersection test. In m_spheres every subtree is one
// contiguous range: the node's own spheres, then its left, then its right
// subtree.
//
// Pairs. For every node: the pairs among its own spheres, then its own
// spheres against the two subtrees. The own spheres go down a subtree in
// groups of up to 64, one bit each: at every node the group is filtered by
// the node's box and by the box of the node's own spheres, the node's spheres
// by the box of the group, and the survivors of both sides are tested; a
// small subtree is scanned flat instead of descended. A pair is thus found at
// the highest node holding one of its spheres, and only there. Large own sets
// are sorted along one axis so that a query scans a window. Every loop that
// tests spheres is branch-free: the hit is written to a buffer on the stack
// and the count advances by the test's result; with SSE2 the tests go two
// at a time, one per lane, bit for bit the scalar test.
//
// Leaves hold up to 32 spheres by default (SphereTreeParams): a leaf's
// all-pairs loop costs less than the two or three levels of partition and
// group filtering below it (docs/benchmarks.md, "Issue 14").
#include <sculpt/sphere_tree.h>

#include <algorithm>
#include <bit>
#if defined(__SSE2__)
#include <emmintrin.h>  // baseline on x86-64: no -march flag needed
#endif
#include <cassert>
#include <cmath>
#include <limits>

namespace sculpt {

namespace {

// The build recursion is at most this deep; a balanced tree of 10^9 spheres
// is 30 deep.
constexpr int kMaxDepth = 128;
// Own sphere sets larger than this are sorted for windowed queries. Below
// it, the branch-free all-pairs loops beat the sort plus the windows' binary
// searches and scans (measured: 64 beats 16 and 256 on the aggregates).
constexpr Index kSortThreshold = 64;
// A subtree of at most this many spheres is tested flat (its spheres
// filtered by the group's box, no descent): cheaper than filtering the group
// at each of its nodes (measured with leaves of 4: 16 beats 0, 4, 8 and 32;
// with the leaves of 32 of issue 14, 32 and 64 beat 16 by 4 %).
constexpr Index kFlatSize = 32;
// Relative rounding allowance: a sphere within this fraction of the scene's
// coordinate scale of a split plane counts as spanning it, and boxes are grown
// by as much, so that no filter drops a pair that the exact test
// (distance^2 < (ra + rb)^2 in doubles) would accept. ~4500 ulps: far above
// the few ulps of rounding, far below any sphere size that matters.
constexpr double kSlack = SphereTree::kRelativeSlack;

// Pairs are collected on the stack as tree positions and appended to the
// caller's vector in bulk, translated to the caller's indices and ordered
// (i < j) only then: the test loops store unconditionally and advance the
// count by the result of the test (no branch on it), and do no more work
// for the ~90% of tests that miss.
constexpr unsigned kBufferSize = 1024;
constexpr Index kBlock = 256;  // most tests between two room checks (< kBufferSize)

struct PairBuffer {
  // Hits are (a, b): a a position in the group's tree, b in the searched
  // tree (the same tree for a self-search); ids and offsets translate them
  // to the caller's indices.
  PairBuffer(std::vector<SpherePair>& o, const Index* ia, Index oa, const Index* ib, Index ob)
      : out(o), ids_a(ia), ids_b(ib), offset_a(oa), offset_b(ob) {}
  ~PairBuffer() { flush(); }
  // Makes room for `k` <= kBlock more pairs.
  void room(Index k) {
    if (n + k > kBufferSize) flush();
  }
  void flush() {
    const std::size_t old = out.size();
    out.resize(old + n);
    SpherePair* dst = out.data() + old;
    for (unsigned k = 0; k < n; ++k) {
      const Index a = ids_a[buf[k].a] + offset_a, b = ids_b[buf[k].b] + offset_b;
      // min/max by masks: a compare-and-branch would be mispredicted half
      // of the time.
      const Index less = Index{0} - static_cast<Index>(a < b);
      const Index lo = (a & less) | (b & ~less);
      dst[k] = SpherePair(lo, a ^ b ^ lo);
    }
    n = 0;
  }
  struct Hit {
    Index a, b;  // positions in the tree order
  };
  std::vector<SpherePair>& out;
  const Index* ids_a;
  const Index* ids_b;
  Index offset_a, offset_b;
  unsigned n = 0;
  Hit buf[kBufferSize];
};

inline bool intersect(const double* ca, double ra, const double* cb, double rb) {
  // The formula of spheres_intersect() (same operations, same rounding).
  const double dx = ca[0] - cb[0], dy = ca[1] - cb[1], dz = ca[2] - cb[2];
  const double s = ra + rb;
  return dx * dx + dy * dy + dz * dz < s * s;
}

#if defined(__SSE2__)
// intersect() of one sphere against two at once, one in each lane of the
// SSE2 registers: per lane the same operations in the same order, so the
// same result bit for bit. Bit 0 of hits() is the first sphere, bit 1 the
// second.
struct PairTest2 {
  template <class SphereT>
  explicit PairTest2(const SphereT& s)
      : x(_mm_set1_pd(s.c[0])), y(_mm_set1_pd(s.c[1])), z(_mm_set1_pd(s.c[2])), r(_mm_set1_pd(s.r)) {}
  template <class SphereT>
  int hits(const SphereT& t0, const SphereT& t1) const {
    const __m128d xy0 = _mm_loadu_pd(t0.c), zr0 = _mm_loadu_pd(t0.c + 2);
    const __m128d xy1 = _mm_loadu_pd(t1.c), zr1 = _mm_loadu_pd(t1.c + 2);
    const __m128d dx = _mm_sub_pd(x, _mm_unpacklo_pd(xy0, xy1));
    const __m128d dy = _mm_sub_pd(y, _mm_unpackhi_pd(xy0, xy1));
    const __m128d dz = _mm_sub_pd(z, _mm_unpacklo_pd(zr0, zr1));
    const __m128d sr = _mm_add_pd(r, _mm_unpackhi_pd(zr0, zr1));
    const __m128d d2 = _mm_add_pd(_mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dy, dy)), _mm_mul_pd(dz, dz));
    return _mm_movemask_pd(_mm_cmplt_pd(d2, _mm_mul_pd(sr, sr)));
  }
  __m128d x, y, z, r;
};
#endif

// Does a sphere reach the box |c - mid| < half (on every axis)? With SSE2,
// x and y in one register and z in another (whose second lane, the radius
// against an infinite half extent, always passes): the same comparisons as
// the scalar version, in half the instructions.
template <class SphereT>
struct BoxTest {
#if defined(__SSE2__)
  BoxTest(const double* mid, const double* half)
      : mid_xy(_mm_loadu_pd(mid)), mid_z(_mm_set_pd(0.0, mid[2])), half_xy(_mm_loadu_pd(half)),
        half_z(_mm_set_pd(std::numeric_limits<double>::infinity(), half[2])) {}
  bool reaches(const SphereT& s) const {
    const __m128d abs_mask = _mm_castsi128_pd(_mm_set1_epi64x(0x7fffffffffffffff));
    const __m128d xy = _mm_loadu_pd(s.c), zr = _mm_loadu_pd(s.c + 2);
    const __m128d r = _mm_unpackhi_pd(zr, zr);
    const __m128d in_xy = _mm_cmplt_pd(_mm_and_pd(_mm_sub_pd(xy, mid_xy), abs_mask),
                                       _mm_add_pd(half_xy, r));
    const __m128d in_z = _mm_cmplt_pd(_mm_and_pd(_mm_sub_pd(zr, mid_z), abs_mask),
                                      _mm_add_pd(half_z, r));
    return _mm_movemask_pd(_mm_and_pd(in_xy, in_z)) == 3;
  }
  __m128d mid_xy, mid_z, half_xy, half_z;
#else
  BoxTest(const double* m, const double* h) : mid{m[0], m[1], m[2]}, half{h[0], h[1], h[2]} {}
  bool reaches(const SphereT& s) const {
    return (std::abs(s.c[0] - mid[0]) < half[0] + s.r) &
           (std::abs(s.c[1] - mid[1]) < half[1] + s.r) &
           (std::abs(s.c[2] - mid[2]) < half[2] + s.r);
  }
  double mid[3], half[3];
#endif
};

}  // namespace

// ---------------------------------------------------------------- build

namespace {

// Centre box and largest radius of spheres given by a list of the caller's
// indices (not the boxes of the spheres: the node box grows the centre box
// by the largest radius, which is all the group filter needs).
template <class BoundsT>
void gather_bounds(const Vec3* centers, const double* radii, const Index* ids, Index count,
                   BoundsT& b) {
#if defined(__SSE2__)
  // x and y in one register, z and r in another: 4 min/max per sphere
  // instead of 7 (min/max are exact, so the result is the same).
  auto load_zr = [&](Index i) {
    return _mm_unpacklo_pd(_mm_load_sd(centers[i].data() + 2), _mm_load_sd(radii + i));
  };
  __m128d lo_xy = _mm_loadu_pd(centers[ids[0]].data()), hi_xy = lo_xy;
  __m128d lo_zr = load_zr(ids[0]), hi_zr = lo_zr;
  for (Index k = 1; k < count; ++k) {
    const __m128d xy = _mm_loadu_pd(centers[ids[k]].data()), zr = load_zr(ids[k]);
    lo_xy = _mm_min_pd(lo_xy, xy);
    hi_xy = _mm_max_pd(hi_xy, xy);
    lo_zr = _mm_min_pd(lo_zr, zr);
    hi_zr = _mm_max_pd(hi_zr, zr);
  }
  _mm_storeu_pd(b.lo, lo_xy);
  _mm_storeu_pd(b.hi, hi_xy);
  _mm_store_sd(b.lo + 2, lo_zr);
  _mm_store_sd(b.hi + 2, hi_zr);
  _mm_storeh_pd(&b.rmax, hi_zr);
#else
  double lo0 = centers[ids[0]].x(), lo1 = centers[ids[0]].y(), lo2 = centers[ids[0]].z();
  double hi0 = lo0, hi1 = lo1, hi2 = lo2, rmax = radii[ids[0]];
  for (Index k = 1; k < count; ++k) {
    const Vec3& c = centers[ids[k]];
    lo0 = std::min(lo0, c.x());
    hi0 = std::max(hi0, c.x());
    lo1 = std::min(lo1, c.y());
    hi1 = std::max(hi1, c.y());
    lo2 = std::min(lo2, c.z());
    hi2 = std::max(hi2, c.z());
    rmax = std::max(rmax, radii[ids[k]]);
  }
  b.lo[0] = lo0, b.lo[1] = lo1, b.lo[2] = lo2;
  b.hi[0] = hi0, b.hi[1] = hi1, b.hi[2] = hi2;
  b.rmax = rmax;
#endif
}

// The same for a contiguous array of packed spheres.
template <class SphereT, class BoundsT>
void range_bounds(const SphereT* s, Index count, BoundsT& b) {
  double lo0 = s[0].c[0], lo1 = s[0].c[1], lo2 = s[0].c[2];
  double hi0 = lo0, hi1 = lo1, hi2 = lo2, rmax = s[0].r;
  for (Index k = 1; k < count; ++k) {
    lo0 = std::min(lo0, s[k].c[0]);
    hi0 = std::max(hi0, s[k].c[0]);
    lo1 = std::min(lo1, s[k].c[1]);
    hi1 = std::max(hi1, s[k].c[1]);
    lo2 = std::min(lo2, s[k].c[2]);
    hi2 = std::max(hi2, s[k].c[2]);
    rmax = std::max(rmax, s[k].r);
  }
  b.lo[0] = lo0, b.lo[1] = lo1, b.lo[2] = lo2;
  b.hi[0] = hi0, b.hi[1] = hi1, b.hi[2] = hi2;
  b.rmax = rmax;
}

}  // namespace

void SphereTree::build(std::span<const Vec3> centers, std::span<const double> radii,
                       Index first_id) {
  assert(centers.size() == radii.size());
  m_first_id = first_id;
  const std::size_t n = centers.size();
  prepare_buffers(n);
  Index* ids = m_work[0].data();
  for (std::size_t i = 0; i < n; ++i) ids[i] = static_cast<Index>(i);
  build_from_work(centers.data(), radii.data(), n);
}

void SphereTree::build(std::span<const Vec3> centers, std::span<const double> radii,
                       std::span<const Index> subset) {
  assert(centers.size() == radii.size());
  m_first_id = 0;
  const std::size_t n = subset.size();
  prepare_buffers(n);
  std::copy(subset.begin(), subset.end(), m_work[0].begin());
  build_from_work(centers.data(), radii.data(), n);
}

void SphereTree::prepare_buffers(std::size_t n) {
  // Grow only: resize() down and up again would rewrite every element.
  auto grow = [n](auto& v) {
    if (v.size() < n) v.resize(n);
  };
  grow(m_spheres);
  grow(m_ids);
  for (auto& work : m_work) grow(work);
  if (m_params.split == SplitRule::kMedian) grow(m_select);
  m_count = n;
  m_nodes.clear();
  m_depth = 0;
}

void SphereTree::build_from_work(const Vec3* centers, const double* radii, std::size_t n) {
  if (n == 0) return;
  // The partition moves 4-byte indices and reads the caller's arrays; the
  // packed spheres are written once, when a node's own set is final.
  m_in_centers = centers;
  m_in_radii = radii;
  const Index* ids = m_work[0].data();
  Bounds bounds;
  gather_bounds(m_in_centers, m_in_radii, ids, static_cast<Index>(n), bounds);
  double scale = 0.0;
  for (int a = 0; a < 3; ++a) {
    scale = std::max({scale, std::abs(bounds.lo[a]), std::abs(bounds.hi[a])});
  }
  m_slack = kSlack * (scale + bounds.rmax);
  build_node(0, 0, static_cast<Index>(n), 0, 0, bounds);
  m_in_centers = nullptr;
  m_in_radii = nullptr;
}

// Builds the subtree of the spheres m_work[buf][lo, hi) (the caller's
// indices), whose final place is [fin, fin + hi - lo) of m_spheres and m_ids;
// `bounds` are those of the range. The range [lo, hi) of the other two work
// buffers is free: the pending data of the ancestors lies in other ranges.
Index SphereTree::build_node(int buf, Index lo, Index hi, Index fin, int depth,
                             const Bounds& bounds) {
  const Index id = static_cast<Index>(m_nodes.size());
  m_depth = std::max(m_depth, depth + 1);
  const Index count = hi - lo;
  {
    Node node;  // every field is set here or by finish_own()
    for (int a = 0; a < 3; ++a) {
      node.mid[a] = 0.5 * (bounds.lo[a] + bounds.hi[a]);
      node.half[a] = 0.5 * (bounds.hi[a] - bounds.lo[a]) + bounds.rmax + m_slack;
    }
    node.begin = fin;
    node.end = fin + count;
    node.own_end = node.end;
    node.left = node.right = kNoIndex;
    m_nodes.push_back(node);
  }
  const Index* src = m_work[buf].data();
  const Vec3* centers = m_in_centers;
  const double* radii = m_in_radii;

  // The split axis: cycle with depth, skipping axes along which all centres
  // agree. A leaf: few spheres, the depth limit, or all centres at one point.
  int axis = depth % 3;
  int tries = 0;
  while (!(bounds.hi[axis] > bounds.lo[axis]) && tries < 3) {
    axis = (axis + 1) % 3;
    ++tries;
  }
  const bool leaf = count <= static_cast<Index>(std::max(m_params.leaf_size, 1)) ||
                    depth + 1 >= std::clamp(m_params.max_depth, 1, kMaxDepth) || tries == 3;
  if (leaf) {
    std::copy(src + lo, src + hi, m_ids.begin() + fin);
    finish_own(m_nodes[id], -1);
    return id;
  }

  // The split plane.
  double split;
  if (m_params.split == SplitRule::kHalf) {
    split = 0.5 * (bounds.lo[axis] + bounds.hi[axis]);
  } else {
    double* values = m_select.data() + lo;
    for (Index k = 0; k < count; ++k) values[k] = centers[src[lo + k]](axis);
    std::nth_element(values, values + count / 2, values + count);
    split = values[count / 2];
  }

  // Distribute: own spheres to m_ids[fin...], left ones to the front of
  // [lo, hi) in the next work buffer, right ones to the back of it in the one
  // after (in reverse order). Every sphere is stored at all three next slots
  // and only the counter of its class advances, so the other two stores are
  // overwritten later (by the next sphere of that class, or by the children's
  // output): no branch, no select. The range [lo, hi) of every buffer belongs
  // to this node alone until its children run.
  const int left_buf = (buf + 1) % 3, right_buf = (buf + 2) % 3;
  Index* const left_begin = m_work[left_buf].data() + lo;
  Index* const right_last = m_work[right_buf].data() + hi - 1;
  Index* const own_begin = m_ids.data() + fin;
  Index *own = own_begin, *to_left = left_begin, *to_right = right_last;
  const double left_limit = split - m_slack, right_limit = split + m_slack;
  static_assert(sizeof(Vec3) == 3 * sizeof(double));
  const double* coord = centers[0].data() + axis;  // centre i along the axis: coord[3 * i]
  for (const Index* in = src + lo; in != src + hi; ++in) {
    const Index i = *in;
    const double c = coord[3 * static_cast<std::size_t>(i)], r = radii[i];
    const bool is_left = c + r <= left_limit;
    const bool is_right = c - r >= right_limit;
    *own = i;
    *to_left = i;
    *to_right = i;
    own += !(is_left | is_right);
    to_left += is_left;
    to_right -= is_right;
  }
  const Index n_own = static_cast<Index>(own - own_begin);
  const Index n_left = static_cast<Index>(to_left - left_begin);
  const Index n_right = static_cast<Index>(right_last - to_right);
  m_nodes[id].own_end = fin + n_own;
  finish_own(m_nodes[id], axis);

  if (n_left > 0) {
    Bounds b;
    gather_bounds(centers, radii, left_begin, n_left, b);
    const Index left = build_node(left_buf, lo, lo + n_left, fin + n_own, depth + 1, b);
    m_nodes[id].left = left;
  }
  if (n_right > 0) {
    Bounds b;
    gather_bounds(centers, radii, to_right + 1, n_right, b);
    const Index right =
        build_node(right_buf, hi - n_right, hi, fin + n_own + n_left, depth + 1, b);
    m_nodes[id].right = right;
  }
  return id;
}

// The node's own set is final in m_ids: writes the packed spheres, their box,
// and sorts a larger set.
void SphereTree::finish_own(Node& node, int split_axis) {
  Index* ids = m_ids.data() + node.begin;
  Sphere* own = m_spheres.data() + node.begin;
  const Index count = node.own_end - node.begin;
  node.sorted = false;
  node.sort_axis = 0;
  if (count == 0) {
    // No own spheres: a box that nothing reaches.
    for (int a = 0; a < 3; ++a) node.own_mid[a] = node.own_half[a] = 0.0;
    node.own_half[0] = -std::numeric_limits<double>::infinity();
    node.own_rmax = 0.0;
    return;
  }
  if (count > kSortThreshold) {
    // Sort along the widest axis of the node other than its split axis
    // (spanning spheres lie in a slab across the split axis), so that a
    // query only scans a window. Ties are broken by index: the order depends
    // only on the input.
    int best = -1;
    for (int a = 0; a < 3; ++a) {
      if (a == split_axis) continue;
      if (best < 0 || node.half[a] > node.half[best]) best = a;
    }
    node.sorted = true;
    node.sort_axis = static_cast<std::uint8_t>(best);
    if (m_keys.size() < count) m_keys.resize(std::max<std::size_t>(count, m_count));
    for (Index k = 0; k < count; ++k) m_keys[k] = {m_in_centers[ids[k]](best), ids[k]};
    std::sort(m_keys.begin(), m_keys.begin() + count);
    for (Index k = 0; k < count; ++k) ids[k] = m_keys[k].second;
  }
  for (Index k = 0; k < count; ++k) {
    const Vec3& c = m_in_centers[ids[k]];
    own[k] = Sphere{{c.x(), c.y(), c.z()}, m_in_radii[ids[k]]};
  }
  Bounds b;
  range_bounds(own, count, b);
  for (int a = 0; a < 3; ++a) {
    node.own_mid[a] = 0.5 * (b.lo[a] + b.hi[a]);
    node.own_half[a] = 0.5 * (b.hi[a] - b.lo[a]) + b.rmax + m_slack;
  }
  node.own_rmax = b.rmax;
}

// ---------------------------------------------------------------- search

struct SphereTree::Search {
  const Node* nodes;      // the searched tree
  const Sphere* spheres;  // its spheres
  const Sphere* group;    // the spheres the groups come from (== spheres in a self-search)
  double slack;
  PairBuffer& out;
  // Box of the current group (all of it, not only the bits still set):
  // |c - group_mid| < group_half for every member, grown by its largest radius.
  double group_mid[3], group_half[3];

  // Box of the group members {base + k : bit k of mask}.
  void set_group(Index base, Index count) {
    Bounds b;
    range_bounds(group + base, count, b);
    for (int a = 0; a < 3; ++a) {
      group_mid[a] = 0.5 * (b.lo[a] + b.hi[a]);
      group_half[a] = 0.5 * (b.hi[a] - b.lo[a]) + b.rmax + slack;
    }
  }

  // Writes the spheres of [first, last) that reach the group's box to `list`;
  // returns their number.
  Index near_group(Index first, Index last, Index* list) const {
    const BoxTest<Sphere> box(group_mid, group_half);
    Index n = 0;
    for (Index j = first; j < last; ++j) {
      list[n] = j;
      n += box.reaches(spheres[j]);
    }
    return n;
  }

  // Group sphere k against the spheres list[0, count), count <= kBlock.
  void test_list(Index k, const Index* list, Index count) {
    const Sphere s = group[k];
    out.room(count);
    PairBuffer::Hit* buf = out.buf + out.n;
    unsigned n = 0;
    Index q = 0;
#if defined(__SSE2__)
    const PairTest2 test(s);
    for (; q + 1 < count; q += 2) {
      const Index j0 = list[q], j1 = list[q + 1];
      const int m = test.hits(spheres[j0], spheres[j1]);
      buf[n] = {k, j0};
      n += m & 1;
      buf[n] = {k, j1};
      n += m >> 1;
    }
#endif
    for (; q < count; ++q) {
      const Index j = list[q];
      const Sphere& t = spheres[j];
      buf[n] = {k, j};
      n += intersect(s.c, s.r, t.c, t.r);
    }
    out.n += n;
  }

  // Group sphere k against the spheres [first, last).
  void test_range(Index k, Index first, Index last) {
    const Sphere s = group[k];
#if defined(__SSE2__)
    const PairTest2 test(s);
#endif
    while (first < last) {
      const Index stop = std::min(last, first + kBlock);
      out.room(stop - first);
      PairBuffer::Hit* buf = out.buf + out.n;
      unsigned n = 0;
      Index j = first;
#if defined(__SSE2__)
      for (; j + 1 < stop; j += 2) {
        const int m = test.hits(spheres[j], spheres[j + 1]);
        buf[n] = {k, j};
        n += m & 1;
        buf[n] = {k, j + 1};
        n += m >> 1;
      }
#endif
      for (; j < stop; ++j) {
        const Sphere& t = spheres[j];
        buf[n] = {k, j};
        n += intersect(s.c, s.r, t.c, t.r);
      }
      out.n += n;
      first = stop;
    }
  }

  // Sphere k against the sorted own spheres of `node`: only those whose
  // centre lies within s.r + own_rmax (+ slack) of its own along the sort axis.
  void test_window(Index k, const Node& node) {
    const int u = node.sort_axis;
    const Sphere& s = group[k];
    const double reach = s.r + node.own_rmax + slack;
    const double from = s.c[u] - reach, to = s.c[u] + reach;
    // Branch-free lower bound: the first own sphere with centre > from.
    const Sphere* base = spheres + node.begin;
    Index len = node.own_end - node.begin;
    while (len > 1) {
      const Index half = len / 2;
      base = base[half - 1].c[u] <= from ? base + half : base;
      len -= half;
    }
    Index first = static_cast<Index>(base - spheres) + (len == 1 && base->c[u] <= from);
    Index last = first;
    while (last < node.own_end && spheres[last].c[u] < to) ++last;
    test_range(k, first, last);
  }

  // The pairs among the node's own spheres (a sweep when they are sorted);
  // self-search only.
  void own_pairs(const Node& node) {
    if (!node.sorted) {
      for (Index i = node.begin; i + 1 < node.own_end; ++i) test_range(i, i + 1, node.own_end);
      return;
    }
    const int u = node.sort_axis;
    for (Index i = node.begin; i + 1 < node.own_end; ++i) {
      const double to = spheres[i].c[u] + spheres[i].r + node.own_rmax + slack;
      Index last = i + 1;
      while (last < node.own_end && spheres[last].c[u] < to) ++last;
      test_range(i, i + 1, last);
    }
  }

  // The members of the group {base + k : bit k of mask} that reach the box
  // |c - mid| < half.
  std::uint64_t filter(Index base, std::uint64_t mask, const double* mid,
                       const double* half) const {
    const BoxTest<Sphere> box(mid, half);
    std::uint64_t keep = 0;
    for (std::uint64_t m = mask; m != 0; m &= m - 1) {
      const int k = std::countr_zero(m);
      keep |= static_cast<std::uint64_t>(box.reaches(group[base + k])) << k;
    }
    return keep;
  }

  // The group {base + k : bit k of mask} (own spheres of an ancestor) against
  // the subtree of node `index`.
  void cross(Index index, Index base, std::uint64_t mask) {
    const Node& node = nodes[index];
    // The whole group misses the subtree's box: nothing to filter.
    if (!(std::abs(node.mid[0] - group_mid[0]) < node.half[0] + group_half[0]) ||
        !(std::abs(node.mid[1] - group_mid[1]) < node.half[1] + group_half[1]) ||
        !(std::abs(node.mid[2] - group_mid[2]) < node.half[2] + group_half[2])) {
      return;
    }
    const std::uint64_t keep = filter(base, mask, node.mid, node.half);
    if (keep == 0) return;
    // Both sides are filtered: the members by the node's box, the node's
    // spheres by the group's box (the group is a slab across an ancestor's
    // plane, so only the node's spheres near that plane remain).
    Index list[std::max(kFlatSize, kSortThreshold)];
    if (node.end - node.begin <= kFlatSize) {
      const Index count = near_group(node.begin, node.end, list);
      if (count == 0) return;
      for (std::uint64_t m = keep; m != 0; m &= m - 1) {
        test_list(base + std::countr_zero(m), list, count);
      }
      return;
    }
    // The own spheres are a slab across the node's plane: most of the group
    // misses their box.
    const std::uint64_t own_keep = filter(base, keep, node.own_mid, node.own_half);
    if (own_keep != 0) {
      if (node.sorted) {
        for (std::uint64_t m = own_keep; m != 0; m &= m - 1) {
          test_window(base + std::countr_zero(m), node);
        }
      } else {
        const Index count = near_group(node.begin, node.own_end, list);
        for (std::uint64_t m = count == 0 ? 0 : own_keep; m != 0; m &= m - 1) {
          test_list(base + std::countr_zero(m), list, count);
        }
      }
    }
    if (node.left != kNoIndex) cross(node.left, base, keep);
    if (node.right != kNoIndex) cross(node.right, base, keep);
  }
};

void SphereTree::find_pairs(std::vector<SpherePair>& pairs) const {
  find_pairs(pairs, 0, m_nodes.size());
}

void SphereTree::find_pairs(std::vector<SpherePair>& pairs, std::size_t first_node,
                            std::size_t last_node) const {
  PairBuffer buffer(pairs, m_ids.data(), m_first_id, m_ids.data(), m_first_id);
  Search search{m_nodes.data(), m_spheres.data(), m_spheres.data(), m_slack, buffer, {}, {}};
  last_node = std::min(last_node, m_nodes.size());
  for (std::size_t index = first_node; index < last_node; ++index) {
    const Node& node = m_nodes[index];
    search.own_pairs(node);
    if (node.left == kNoIndex && node.right == kNoIndex) continue;
    // The own spheres, in groups of up to 64, against each subtree.
    for (Index base = node.begin; base < node.own_end; base += 64) {
      const Index count = std::min<Index>(64, node.own_end - base);
      const std::uint64_t mask = count == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << count) - 1;
      search.set_group(base, count);
      if (node.left != kNoIndex) search.cross(node.left, base, mask);
      if (node.right != kNoIndex) search.cross(node.right, base, mask);
    }
  }
}

void SphereTree::find_pairs_with(const SphereTree& other, std::vector<SpherePair>& pairs) const {
  find_pairs_with(other, pairs, 0, m_count);
}

void SphereTree::find_pairs_with(const SphereTree& other, std::vector<SpherePair>& pairs, std::size_t first,
                                 std::size_t last) const {
  last = std::min(last, m_count);
  if (m_nodes.empty() || other.m_nodes.empty() || first >= last) return;
  // This tree's spheres, in tree order (so a group of 64 is compact in
  // space), as groups searched down the other tree from its root.
  PairBuffer buffer(pairs, m_ids.data(), m_first_id, other.m_ids.data(), other.m_first_id);
  Search search{other.m_nodes.data(), other.m_spheres.data(), m_spheres.data(),
                std::max(m_slack, other.m_slack), buffer, {}, {}};
  const Index n = static_cast<Index>(last);
  for (Index base = static_cast<Index>(first); base < n; base += 64) {
    const Index count = std::min<Index>(64, n - base);
    const std::uint64_t mask = count == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << count) - 1;
    search.set_group(base, count);
    search.cross(0, base, mask);
  }
}

void SphereTree::split_work(std::size_t parts, std::vector<std::size_t>& bounds) const {
  // Estimated work of a node: its own spheres, each searched down a subtree
  // of depth ~ log2(size), plus the all-pairs among them when they are few.
  bounds.clear();
  bounds.push_back(0);
  const std::size_t n = m_nodes.size();
  if (parts <= 1 || n == 0) {
    bounds.push_back(n);
    return;
  }
  const auto work = [&](const Node& node) {
    const double own = static_cast<double>(node.own_end - node.begin);
    const double below = static_cast<double>(node.end - node.own_end);
    return own * (4.0 + std::log2(2.0 + below)) + std::min(own, 64.0) * own * 0.5;
  };
  double total = 0.0;
  for (const Node& node : m_nodes) total += work(node);
  double sum = 0.0;
  std::size_t part = 1;
  for (std::size_t i = 0; i < n && part < parts; ++i) {
    sum += work(m_nodes[i]);
    if (sum >= total * static_cast<double>(part) / static_cast<double>(parts)) {
      bounds.push_back(i + 1);
      ++part;
    }
  }
  while (bounds.size() < parts + 1) bounds.push_back(n);
  bounds.back() = n;
}

void brute_force_pairs(std::span<const Vec3> centers, std::span<const double> radii,
                       std::vector<SpherePair>& pairs) {
  const std::size_t n = centers.size();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      if (spheres_intersect(centers[i], radii[i], centers[j], radii[j])) {
        pairs.emplace_back(static_cast<Index>(i), static_cast<Index>(j));
      }
    }
  }
}

}  // namespace sculpt
