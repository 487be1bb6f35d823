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

namespace sculpt {

namespace {

// The query stack holds at most depth + 1 nodes; 128 levels is far more than
// any real input reaches (a balanced tree of 10^9 spheres is 30 deep).
constexpr int kMaxDepth = 128;

inline bool intersect(const double* ca, double ra, const double* cb, double rb) {
  const double dx = ca[0] - cb[0], dy = ca[1] - cb[1], dz = ca[2] - cb[2];
  const double s = ra + rb;
  return dx * dx + dy * dy + dz * dz < s * s;
}

inline void emit(Index i, Index j, std::vector<SpherePair>& out) {
  out.emplace_back(std::min(i, j), std::max(i, j));
}

}  // namespace

void SphereTree::build(std::span<const Vec3> centers, std::span<const double> radii) {
  assert(centers.size() == radii.size());
  const std::size_t n = centers.size();
  m_spheres.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    m_spheres[i] = Sphere{{centers[i].x(), centers[i].y(), centers[i].z()}, radii[i],
                          static_cast<Index>(i)};
  }
  if (m_params.split == SplitRule::kMedian) m_select.resize(n);
  m_nodes.clear();
  m_depth = 0;
  if (n > 0) build_node(0, static_cast<Index>(n), 0);
}

Index SphereTree::build_node(Index begin, Index end, int depth) {
  const Index id = static_cast<Index>(m_nodes.size());
  m_nodes.emplace_back();
  m_depth = std::max(m_depth, depth + 1);

  // Boxes of the spheres and of their centres.
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  double clo[3] = {1e300, 1e300, 1e300}, chi[3] = {-1e300, -1e300, -1e300};
  for (Index k = begin; k < end; ++k) {
    const Sphere& s = m_spheres[k];
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], s.c[a] - s.r);
      hi[a] = std::max(hi[a], s.c[a] + s.r);
      clo[a] = std::min(clo[a], s.c[a]);
      chi[a] = std::max(chi[a], s.c[a]);
    }
  }
  {
    Node& node = m_nodes[id];
    for (int a = 0; a < 3; ++a) {
      node.lo[a] = lo[a];
      node.hi[a] = hi[a];
    }
    node.begin = begin;
    node.end = end;
    node.span_end = end;
    node.left = node.right = kNoIndex;
    node.axis = 0;
    node.split = 0.0;
  }

  // A leaf: few spheres, the depth limit, or all centres at one point.
  if (end - begin <= static_cast<Index>(std::max(m_params.leaf_size, 1)) ||
      depth + 1 >= std::clamp(m_params.max_depth, 1, kMaxDepth)) {
    return id;
  }
  int axis = depth % 3;
  int tries = 0;
  while (!(chi[axis] > clo[axis]) && tries < 3) {
    axis = (axis + 1) % 3;
    ++tries;
  }
  if (tries == 3) return id;

  // The split plane.
  double split;
  if (m_params.split == SplitRule::kHalf) {
    split = 0.5 * (clo[axis] + chi[axis]);
  } else {
    const Index count = end - begin;
    double* values = m_select.data() + begin;
    for (Index k = 0; k < count; ++k) values[k] = m_spheres[begin + k].c[axis];
    std::nth_element(values, values + count / 2, values + count);
    split = values[count / 2];
  }

  // Three-way partition into [spanning | left | right] (Dutch national flag).
  Index span_end = begin, scan = begin, right_begin = end;
  while (scan < right_begin) {
    const Sphere& s = m_spheres[scan];
    if (s.c[axis] + s.r <= split) {
      ++scan;  // left
    } else if (s.c[axis] - s.r >= split) {
      std::swap(m_spheres[scan], m_spheres[--right_begin]);  // right
    } else {
      std::swap(m_spheres[scan++], m_spheres[span_end++]);  // spanning
    }
  }

  {
    Node& node = m_nodes[id];
    node.axis = static_cast<std::uint8_t>(axis);
    node.split = split;
    node.span_end = span_end;
  }
  if (right_begin > span_end) {
    const Index left = build_node(span_end, right_begin, depth + 1);
    m_nodes[id].left = left;
  }
  if (end > right_begin) {
    const Index right = build_node(right_begin, end, depth + 1);
    m_nodes[id].right = right;
  }
  return id;
}

void SphereTree::query_subtree(Index node_index, const Sphere& s,
                               std::vector<SpherePair>& out) const {
  Index stack[kMaxDepth + 2];
  int top = 0;
  stack[top++] = node_index;
  while (top > 0) {
    const Node& node = m_nodes[stack[--top]];
    bool apart = false;
    for (int a = 0; a < 3; ++a) {
      apart = apart || s.c[a] + s.r <= node.lo[a] || s.c[a] - s.r >= node.hi[a];
    }
    if (apart) continue;
    for (Index k = node.begin; k < node.span_end; ++k) {
      const Sphere& t = m_spheres[k];
      if (intersect(s.c, s.r, t.c, t.r)) emit(s.id, t.id, out);
    }
    if (node.right != kNoIndex && s.c[node.axis] + s.r > node.split) stack[top++] = node.right;
    if (node.left != kNoIndex && s.c[node.axis] - s.r < node.split) stack[top++] = node.left;
  }
}

void SphereTree::find_pairs(std::vector<SpherePair>& pairs) const {
  for (const Node& node : m_nodes) {
    // Pairs among the node's own spheres.
    for (Index i = node.begin; i < node.span_end; ++i) {
      const Sphere& s = m_spheres[i];
      for (Index j = i + 1; j < node.span_end; ++j) {
        const Sphere& t = m_spheres[j];
        if (intersect(s.c, s.r, t.c, t.r)) emit(s.id, t.id, pairs);
      }
    }
    // Each own sphere against the subtrees.
    for (Index i = node.begin; i < node.span_end; ++i) {
      const Sphere& s = m_spheres[i];
      if (node.left != kNoIndex && s.c[node.axis] - s.r < node.split) {
        query_subtree(node.left, s, pairs);
      }
      if (node.right != kNoIndex && s.c[node.axis] + s.r > node.split) {
        query_subtree(node.right, s, pairs);
      }
    }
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
