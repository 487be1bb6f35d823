// Rigid-body coarse level of the implicit solve (coarse_space.h explains it).
#include <sculpt/coarse_space.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

namespace sculpt {

namespace {

using Mat6 = Eigen::Matrix<double, 6, 6, Eigen::RowMajor>;

// The object at the other end of adjacency entry `entry`.
inline Index other_end(const BlockSystem& s, Index entry) {
  const Index c = entry & kAdjIndexMask;
  return (entry & kAdjSecond) ? s.a[c] : s.b[c];
}

inline bool active(const BlockSystem& s, Index i) { return s.inv_mass[i] != 0.0; }

// Adds an object's part of P^T r to its aggregate's six sums: the force r
// and its moment about the aggregate's centre (offset o).
inline void add_restriction(double* rc, const Vec3& o, const Vec3& r) {
  const Vec3 moment = o.cross(r);
  for (int d = 0; d < 3; ++d) {
    rc[d] += r[d];
    rc[3 + d] += moment[d];
  }
}

inline Mat3 dense(const ConnectionBlock& c) {
  Mat3 d = c.t * (c.n * c.n.transpose());
  d.diagonal().array() += c.s;
  return d;
}

inline Mat3 dense(const Sym3& m) {
  Mat3 d;
  d << m.xx, m.xy, m.xz, m.xy, m.yy, m.yz, m.xz, m.yz, m.zz;
  return d;
}

// S with S theta = theta x o: an object's motion from its aggregate's rotation.
inline Mat3 rotation_columns(const Vec3& o) {
  Mat3 s;
  s << 0.0, o.z(), -o.y(), -o.z(), 0.0, o.x(), o.y(), -o.x(), 0.0;
  return s;
}

// Greedy aggregation: roots whose active neighbours are all free take them;
// an object left over joins a neighbouring root's aggregate or starts one.
std::int32_t aggregate(const BlockSystem& s, std::vector<std::int32_t>& of) {
  const Index n = s.object_count;
  of.assign(n, -1);
  std::int32_t count = 0;
  for (Index i = 0; i < n; ++i) {
    if (!active(s, i) || of[i] >= 0) continue;
    bool free = true;
    for (Index k = s.adj_offset[i]; k < s.adj_end[i] && free; ++k) {
      const Index j = other_end(s, s.adj[k]);
      free = !active(s, j) || of[j] < 0;
    }
    if (!free) continue;
    of[i] = count;
    for (Index k = s.adj_offset[i]; k < s.adj_end[i]; ++k) {
      const Index j = other_end(s, s.adj[k]);
      if (active(s, j)) of[j] = count;
    }
    ++count;
  }
  const std::int32_t roots = count;
  for (Index i = 0; i < n; ++i) {
    if (!active(s, i) || of[i] >= 0) continue;
    for (Index k = s.adj_offset[i]; k < s.adj_end[i]; ++k) {
      const Index j = other_end(s, s.adj[k]);
      if (active(s, j) && of[j] >= 0 && of[j] < roots) {
        of[i] = of[j];
        break;
      }
    }
    if (of[i] < 0) of[i] = count++;
  }
  return count;
}

// The slot of block (row, col), row >= col, in the level's CSR.
inline Index slot(const CoarseLevel& level, Index row, Index col) {
  const auto begin = level.column.begin() + level.row_offset[row];
  const auto end = level.column.begin() + level.row_offset[row + 1];
  return static_cast<Index>(std::lower_bound(begin, end, col) - level.column.begin());
}

inline Eigen::Map<Mat6> block_at(CoarseLevel& level, Index k) { return Eigen::Map<Mat6>(level.block.data() + 36 * k); }

}  // namespace

void CoarseSpace::build(const BlockSystem& s, CoarseLevel& level) {
  const Index n = s.object_count;
  const std::int32_t count = aggregate(s, level.aggregate);
  const std::vector<std::int32_t>& of = level.aggregate;
  level.fresh_iterations = -1;  // set by the first solve with it
  level.last_iterations = 0;
  if (count == 0) {  // nothing movable: an empty level, built again (cheaply, without allocating) next solve
    level.offset.assign(n, Vec3::Zero());
    level.row_offset.clear();
    level.column.clear();
    level.block.clear();
    return;
  }

  // Centres, and offsets in units of each aggregate's rms size, so that the
  // rotation unknowns are of the translations' magnitude.
  std::vector<Vec3> centre(static_cast<std::size_t>(count), Vec3::Zero());
  std::vector<double> size(static_cast<std::size_t>(count), 0.0);
  std::vector<std::int32_t> members(static_cast<std::size_t>(count), 0);
  for (Index i = 0; i < n; ++i) {
    if (of[i] < 0) continue;
    centre[of[i]] += s.position[i];
    ++members[of[i]];
  }
  for (std::int32_t g = 0; g < count; ++g) centre[g] /= static_cast<double>(members[g]);
  for (Index i = 0; i < n; ++i) {
    if (of[i] >= 0) size[of[i]] += (s.position[i] - centre[of[i]]).squaredNorm();
  }
  for (std::int32_t g = 0; g < count; ++g) {
    const double rms = std::sqrt(size[g] / members[g]);
    size[g] = rms > 0.0 ? rms : 1.0;
  }
  level.offset.resize(n);
  for (Index i = 0; i < n; ++i) {
    level.offset[i] = of[i] < 0 ? Vec3::Zero() : Vec3((s.position[i] - centre[of[i]]) / size[of[i]]);
  }

  // The pattern: a block per pair of aggregates joined by a connection.
  std::vector<std::int64_t> pairs;
  pairs.reserve(s.connection_count);
  for (Index c = 0; c < s.connection_count; ++c) {
    const std::int32_t p = of[s.a[c]], q = of[s.b[c]];
    if (p < 0 || q < 0 || p == q) continue;
    pairs.push_back(static_cast<std::int64_t>(std::max(p, q)) << 32 | std::min(p, q));
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  level.row_offset.assign(static_cast<std::size_t>(count) + 1, 0);
  level.column.clear();
  std::size_t k = 0;
  for (std::int32_t row = 0; row < count; ++row) {
    level.row_offset[row] = static_cast<Index>(level.column.size());
    for (; k < pairs.size() && (pairs[k] >> 32) == row; ++k) level.column.push_back(static_cast<Index>(pairs[k] & 0xffffffff));
    level.column.push_back(static_cast<Index>(row));
  }
  level.row_offset[count] = static_cast<Index>(level.column.size());
  level.block.assign(36 * level.column.size(), 0.0);

  // P^T A P = sum_i P_i^T D_i P_i + sum_c (P_a - P_b)^T C_c (P_a - P_b), with
  // P_i = [I, S_i]. A connection inside one aggregate moves its ends apart
  // only by a rotation (P_a - P_b = [0, S(o_a - o_b)]): a 3x3 term. One
  // between two aggregates adds C_c to each end's own diagonal (gathered per
  // object first) and -P_a^T C_c P_b off the diagonal.
  std::vector<Mat3> diagonal(n);
  for (Index i = 0; i < n; ++i) diagonal[i] = dense(s.diagonal[i]);
  for (Index c = 0; c < s.connection_count; ++c) {
    const Index a = s.a[c], b = s.b[c];
    const std::int32_t p = of[a], q = of[b];
    if (p < 0 && q < 0) continue;
    const Mat3 block = dense(s.connection_block[c]);
    if (p == q) {
      const Mat3 sd = rotation_columns(level.offset[a] - level.offset[b]);
      block_at(level, slot(level, p, p)).bottomRightCorner<3, 3>() += sd.transpose() * block * sd;
      continue;
    }
    if (p >= 0) diagonal[a] += block;
    if (q >= 0) diagonal[b] += block;
    if (p < 0 || q < 0) continue;
    const Index hi = p > q ? a : b, lo = p > q ? b : a;  // the objects of the block's row and column
    const Mat3 s_lo = rotation_columns(level.offset[lo]);
    const Mat3 s_hi_t = rotation_columns(level.offset[hi]).transpose();
    const Mat3 c_s = block * s_lo;
    auto g = block_at(level, slot(level, of[hi], of[lo]));
    g.topLeftCorner<3, 3>() -= block;
    g.topRightCorner<3, 3>() -= c_s;
    g.bottomLeftCorner<3, 3>() -= s_hi_t * block;
    g.bottomRightCorner<3, 3>() -= s_hi_t * c_s;
  }
  for (Index i = 0; i < n; ++i) {
    if (of[i] < 0) continue;
    const Mat3& d = diagonal[i];
    const Mat3 si = rotation_columns(level.offset[i]);
    const Mat3 d_si = d * si;
    auto g = block_at(level, slot(level, of[i], of[i]));
    g.topLeftCorner<3, 3>() += d;
    g.topRightCorner<3, 3>() += d_si;
    g.bottomLeftCorner<3, 3>() += d_si.transpose();
    g.bottomRightCorner<3, 3>() += si.transpose() * d_si;
  }
  // A rotation an aggregate cannot express (one member, or members on a
  // line) has a zero row: a millionth of the translational stiffness keeps
  // A_c definite, and P maps that unknown to no motion anyway.
  for (std::int32_t g = 0; g < count; ++g) {
    auto d = block_at(level, level.row_offset[g + 1] - 1);
    const double shift = 1e-6 * d.topLeftCorner<3, 3>().trace() / 3.0;
    for (int r = 3; r < 6; ++r) d(r, r) += shift;
  }
}

bool CoarseSpace::prepare(const BlockSystem& s, const CoarseLevel& level) {
  if (level.aggregate.size() != s.object_count || level.offset.size() != s.object_count || level.aggregates() == 0) return false;
  const Index count = level.aggregates();
  for (Index i = 0; i < s.object_count; ++i) {
    if (level.aggregate[i] >= static_cast<std::int32_t>(count)) return false;
  }
  if (level.aggregate != m_aggregate) {
    // The members of each aggregate, for the sums of P^T r.
    m_aggregate = level.aggregate;
    m_member_offset.assign(static_cast<std::size_t>(count) + 1, 0);
    for (Index i = 0; i < s.object_count; ++i) {
      if (level.aggregate[i] >= 0) ++m_member_offset[static_cast<std::size_t>(level.aggregate[i]) + 1];
    }
    for (Index g = 0; g < count; ++g) m_member_offset[g + 1] += m_member_offset[g];
    m_member.resize(m_member_offset[count]);
    std::vector<Index> fill(m_member_offset.begin(), m_member_offset.end() - 1);
    for (Index i = 0; i < s.object_count; ++i) {
      if (level.aggregate[i] >= 0) m_member[fill[static_cast<std::size_t>(level.aggregate[i])]++] = i;
    }
  }
  if (m_factored && level.row_offset == m_row_offset && level.column == m_column && level.block == m_block) return true;
  m_split_tasks = 0;
  m_factored = false;
  const bool same_pattern = level.row_offset == m_row_offset && level.column == m_column;
  if (!same_pattern || !m_analysed) m_factor.analyze(level.row_offset, level.column);
  m_analysed = true;
  m_row_offset = level.row_offset;
  m_column = level.column;
  m_block = level.block;
  m_rc.assign(6 * static_cast<std::size_t>(count), 0.0);
  m_xc.assign(6 * static_cast<std::size_t>(count), 0.0);
  // A level from a file holds finite numbers but perhaps not a definite
  // operator: refused here, and rebuilt.
  m_factored = m_factor.factorize(level.block);
  return m_factored;
}

int CoarseSpace::coarse_tasks(int threads) {
  const Index trees = m_factor.trees();
  // Below this much work (block rows plus blocks of L) a hand-off costs more
  // than the share it saves.
  constexpr std::size_t kShareMinimum = 2000;
  if (threads <= 1 || trees == 0 || m_factor.tree_work(trees) < kShareMinimum) return 1;
  if (m_factor.split()) return 2;
  if (trees == 1) return 1;
  const int tasks = static_cast<int>(std::min<Index>(static_cast<Index>(threads), trees));
  if (m_split_tasks != tasks) {
    // Runs of trees of about equal work.
    m_split.resize(static_cast<std::size_t>(tasks) + 1);
    const double total = static_cast<double>(m_factor.tree_work(trees));
    Index t = 0;
    m_split[0] = 0;
    for (int k = 1; k < tasks; ++k) {
      const double goal = total * k / tasks;
      while (t < trees && static_cast<double>(m_factor.tree_work(t + 1)) <= goal) ++t;
      m_split[static_cast<std::size_t>(k)] = t;
    }
    m_split[static_cast<std::size_t>(tasks)] = trees;
    m_split_tasks = tasks;
  }
  return tasks;
}

void CoarseSpace::solve_coarse(const BlockSystem& s, const CoarseLevel& level, const Vec3* r, int task, int tasks) {
  if (tasks == 1) {
    // One pass over the objects and one sweep of the factor: the same sums
    // in the same order as the trees' below.
    std::fill(m_rc.begin(), m_rc.end(), 0.0);
    for (Index i = 0; i < s.object_count; ++i) {
      const std::int32_t g = level.aggregate[i];
      if (g < 0 || !active(s, i)) continue;
      add_restriction(m_rc.data() + 6 * static_cast<std::size_t>(g), level.offset[i], r[i]);
    }
    m_factor.solve(m_rc.data(), m_xc.data());
    return;
  }
  const Index first = m_split[static_cast<std::size_t>(task)];
  const Index last = m_split[static_cast<std::size_t>(task) + 1];
  for (Index t = first; t < last; ++t) {
    // P^T r of the tree's aggregates.
    for (Index k = 0; k < m_factor.tree_size(t); ++k) restrict_aggregate(s, level, r, m_factor.tree_row(t, k));
    m_factor.solve_trees(t, t + 1, m_rc.data(), m_xc.data());
  }
}

void CoarseSpace::restrict_aggregate(const BlockSystem& s, const CoarseLevel& level, const Vec3* r, Index g) {
  double* rc = m_rc.data() + 6 * static_cast<std::size_t>(g);
  for (int d = 0; d < 6; ++d) rc[d] = 0.0;
  for (Index at = m_member_offset[g]; at < m_member_offset[g + 1]; ++at) {
    const Index i = m_member[at];
    if (active(s, i)) add_restriction(rc, level.offset[i], r[i]);
  }
}

void CoarseSpace::coarse_forward(const BlockSystem& s, const CoarseLevel& level, const Vec3* r, int group) {
  for (Index k = 0; k < m_factor.group_size(group); ++k) restrict_aggregate(s, level, r, m_factor.group_row(group, k));
  m_factor.forward_group(group, m_rc.data());
}

void CoarseSpace::coarse_top(const BlockSystem& s, const CoarseLevel& level, const Vec3* r) {
  for (Index k = 0; k < m_factor.group_size(2); ++k) restrict_aggregate(s, level, r, m_factor.group_row(2, k));
  m_factor.solve_top(m_rc.data(), m_xc.data());
}

}  // namespace sculpt
