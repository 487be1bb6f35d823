// BSP sphere tree: build by three-way partition, self-join by node.
//
// Build. A node owns the range [begin, end) of the packed sphere array. It
// computes the box of its spheres and of their centres, picks the split
// plane (axis cycling with depth; an axis along which all centres agree is
// skipped), and partitions its range into [spanning | left | right] in one
// pass. Left spheres satisfy c + r <= split, right ones c - r >= split, so
// no left sphere can strictly intersect a right one. The children are built
// on the left and right sub-ranges.
//
// Pairs. For every node: the pairs among its own spheres, then each own
// sphere against the two subtrees (descending only where its extent reaches
// across the child planes and boxes). A pair is thus found at the highest
// node holding one of its spheres, and only there.
#include <sculpt/sphere_tree.h>

#include <algorithm>
#include <cassert>
#include <limits>

namespace sculpt {

namespace {

// The query stack holds at most depth + 1 nodes; 128 levels is far more than
// any real input reaches (a balanced tree of 10^9 spheres is 30 deep).
constexpr int kMaxDepth = 128;
// Own sphere sets larger than this are sorted for windowed queries.
constexpr Index kSortThreshold = 8;

inline bool intersect(const double* ca, double ra, const double* cb, double rb) {
  const double dx = ca[0] - cb[0], dy = ca[1] - cb[1], dz = ca[2] - cb[2];
  const double s = ra + rb;
  return dx * dx + dy * dy + dz * dz < s * s;
}

inline void emit(Index i, Index j, std::vector<SpherePair>& out) {
  out.emplace_back(std::min(i, j), std::max(i, j));
}

}  // namespace

void SphereTree::Bounds::clear() {
  for (int a = 0; a < 3; ++a) {
    lo[a] = clo[a] = std::numeric_limits<double>::infinity();
    hi[a] = chi[a] = -std::numeric_limits<double>::infinity();
  }
}

void SphereTree::Bounds::add(const Sphere& s) {
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::min(lo[a], s.c[a] - s.r);
    hi[a] = std::max(hi[a], s.c[a] + s.r);
    clo[a] = std::min(clo[a], s.c[a]);
    chi[a] = std::max(chi[a], s.c[a]);
  }
}

void SphereTree::build(std::span<const Vec3> centers, std::span<const double> radii) {
  assert(centers.size() == radii.size());
  const std::size_t n = centers.size();
  m_spheres.resize(n);
  Bounds bounds;
  bounds.clear();
  for (std::size_t i = 0; i < n; ++i) {
    m_spheres[i] = Sphere{{centers[i].x(), centers[i].y(), centers[i].z()}, radii[i],
                          static_cast<Index>(i)};
    bounds.add(m_spheres[i]);
  }
  if (m_params.split == SplitRule::kMedian) m_select.resize(n);
  m_nodes.clear();
  m_depth = 0;
  if (n > 0) build_node(0, static_cast<Index>(n), 0, bounds);
}

Index SphereTree::build_node(Index begin, Index end, int depth, const Bounds& bounds) {
  const Index id = static_cast<Index>(m_nodes.size());
  m_nodes.emplace_back();
  m_depth = std::max(m_depth, depth + 1);
  {
    Node& node = m_nodes[id];
    for (int a = 0; a < 3; ++a) {
      node.lo[a] = bounds.lo[a];
      node.hi[a] = bounds.hi[a];
    }
    node.begin = begin;
    node.end = end;
    node.span_end = end;
    node.left = node.right = kNoIndex;
    node.axis = 0;
    node.split = 0.0;
  }

  // The split axis: cycle with depth, skipping axes along which all centres
  // agree. A leaf: few spheres, the depth limit, or all centres at one point.
  int axis = depth % 3;
  int tries = 0;
  while (!(bounds.chi[axis] > bounds.clo[axis]) && tries < 3) {
    axis = (axis + 1) % 3;
    ++tries;
  }
  const bool leaf = end - begin <= static_cast<Index>(std::max(m_params.leaf_size, 1)) ||
                    depth + 1 >= std::clamp(m_params.max_depth, 1, kMaxDepth) || tries == 3;
  if (leaf) {
    finish_own(id);
    return id;
  }

  // The split plane.
  double split;
  if (m_params.split == SplitRule::kHalf) {
    split = 0.5 * (bounds.clo[axis] + bounds.chi[axis]);
  } else {
    const Index count = end - begin;
    double* values = m_select.data() + begin;
    for (Index k = 0; k < count; ++k) values[k] = m_spheres[begin + k].c[axis];
    std::nth_element(values, values + count / 2, values + count);
    split = values[count / 2];
  }

  // Three-way partition into [spanning | left | right] (Dutch national
  // flag), collecting the children's bounds on the way.
  Bounds left_bounds, right_bounds;
  left_bounds.clear();
  right_bounds.clear();
  Index span_end = begin, scan = begin, right_begin = end;
  while (scan < right_begin) {
    const Sphere& s = m_spheres[scan];
    if (s.c[axis] + s.r <= split) {
      left_bounds.add(s);
      ++scan;
    } else if (s.c[axis] - s.r >= split) {
      right_bounds.add(s);
      std::swap(m_spheres[scan], m_spheres[--right_begin]);
    } else {
      std::swap(m_spheres[scan++], m_spheres[span_end++]);
    }
  }

  {
    Node& node = m_nodes[id];
    node.axis = static_cast<std::uint8_t>(axis);
    node.split = split;
    node.span_end = span_end;
  }
  finish_own(id);
  if (right_begin > span_end) {
    const Index left = build_node(span_end, right_begin, depth + 1, left_bounds);
    m_nodes[id].left = left;
  }
  if (end > right_begin) {
    const Index right = build_node(right_begin, end, depth + 1, right_bounds);
    m_nodes[id].right = right;
  }
  return id;
}

void SphereTree::finish_own(Index id) {
  // A larger set of own spheres is sorted along the widest axis of the node
  // other than its split axis (spanning spheres lie in a slab across the
  // split axis), so that a query only scans a window of it.
  Node& node = m_nodes[id];
  double rmax = 0.0;
  for (Index k = node.begin; k < node.span_end; ++k) rmax = std::max(rmax, m_spheres[k].r);
  node.own_rmax = rmax;
  node.sorted = node.span_end - node.begin > kSortThreshold;
  node.sort_axis = 0;
  if (!node.sorted) return;
  const bool is_leaf = node.span_end == node.end;
  int best = -1;
  for (int a = 0; a < 3; ++a) {
    if (!is_leaf && a == node.axis) continue;
    if (best < 0 || node.hi[a] - node.lo[a] > node.hi[best] - node.lo[best]) best = a;
  }
  node.sort_axis = static_cast<std::uint8_t>(best);
  std::sort(m_spheres.begin() + node.begin, m_spheres.begin() + node.span_end,
            [best](const Sphere& x, const Sphere& y) {
              return x.c[best] < y.c[best] || (x.c[best] == y.c[best] && x.id < y.id);
            });
}

void SphereTree::query_own(const Node& node, const Sphere& s, std::vector<SpherePair>& out) const {
  Index k = node.begin;
  Index stop = node.span_end;
  if (node.sorted) {
    // Only spheres whose centre lies within s.r + own_rmax along the sort axis.
    const int u = node.sort_axis;
    const double lo = s.c[u] - s.r - node.own_rmax;
    const double hi = s.c[u] + s.r + node.own_rmax;
    k = static_cast<Index>(
        std::partition_point(m_spheres.begin() + node.begin, m_spheres.begin() + node.span_end,
                             [&](const Sphere& t) { return t.c[u] <= lo; }) -
        m_spheres.begin());
    for (; k < stop; ++k) {
      const Sphere& t = m_spheres[k];
      if (t.c[u] >= hi) break;
      if (intersect(s.c, s.r, t.c, t.r)) emit(s.id, t.id, out);
    }
    return;
  }
  for (; k < stop; ++k) {
    const Sphere& t = m_spheres[k];
    if (intersect(s.c, s.r, t.c, t.r)) emit(s.id, t.id, out);
  }
}

void SphereTree::query_group(Index node_index, const Index* group, Index count, Index* scratch,
                             std::vector<SpherePair>& out) const {
  // The members of `group` (indices into m_spheres) whose box reaches this
  // node's box are tested against its own spheres and carried on to its
  // children; `scratch` has room for the filtered lists of every level below.
  const Node& node = m_nodes[node_index];
  Index kept = 0;
  for (Index g = 0; g < count; ++g) {
    const Sphere& s = m_spheres[group[g]];
    const bool apart = s.c[0] + s.r <= node.lo[0] || s.c[0] - s.r >= node.hi[0] ||
                       s.c[1] + s.r <= node.lo[1] || s.c[1] - s.r >= node.hi[1] ||
                       s.c[2] + s.r <= node.lo[2] || s.c[2] - s.r >= node.hi[2];
    if (!apart) scratch[kept++] = group[g];
  }
  if (kept == 0) return;
  for (Index g = 0; g < kept; ++g) query_own(node, m_spheres[scratch[g]], out);
  if (node.left != kNoIndex) query_group(node.left, scratch, kept, scratch + kept, out);
  if (node.right != kNoIndex) query_group(node.right, scratch, kept, scratch + kept, out);
}

void SphereTree::find_pairs(std::vector<SpherePair>& pairs) const {
  // Room for one filtered group per level below the largest own set.
  Index largest = 0;
  for (const Node& node : m_nodes) largest = std::max(largest, node.span_end - node.begin);
  const std::size_t need = static_cast<std::size_t>(largest) * static_cast<std::size_t>(m_depth + 1) * 2;
  if (m_group.size() < need) m_group.resize(need);

  for (const Node& node : m_nodes) {
    // Pairs among the node's own spheres (a sweep when they are sorted).
    const int u = node.sort_axis;
    for (Index i = node.begin; i < node.span_end; ++i) {
      const Sphere& s = m_spheres[i];
      const double reach = s.c[u] + s.r + node.own_rmax;
      for (Index j = i + 1; j < node.span_end; ++j) {
        const Sphere& t = m_spheres[j];
        if (node.sorted && t.c[u] >= reach) break;
        if (intersect(s.c, s.r, t.c, t.r)) emit(s.id, t.id, pairs);
      }
    }
    if (node.left == kNoIndex && node.right == kNoIndex) continue;
    // The own spheres, as one group, against each subtree.
    const Index count = node.span_end - node.begin;
    Index* group = m_group.data();
    for (Index k = 0; k < count; ++k) group[k] = node.begin + k;
    if (node.left != kNoIndex) query_group(node.left, group, count, group + count, pairs);
    if (node.right != kNoIndex) query_group(node.right, group, count, group + count, pairs);
  }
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
