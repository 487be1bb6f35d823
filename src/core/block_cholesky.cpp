// Sparse Cholesky of 6x6 blocks (block_cholesky.h explains why).
#include <sculpt/block_cholesky.h>

#include <Eigen/Cholesky>
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCore>

#include <algorithm>

namespace sculpt {

void BlockCholesky::analyze(const std::vector<Index>& row_offset, const std::vector<Index>& column) {
  const Index n = row_offset.empty() ? 0 : static_cast<Index>(row_offset.size() - 1);
  m_n = n;

  // The ordering: minimum degree over the block pattern (one entry a block).
  {
    std::vector<Eigen::Triplet<double, int>> entries;
    entries.reserve(column.size());
    for (Index r = 0; r < n; ++r) {
      for (Index k = row_offset[r]; k < row_offset[r + 1]; ++k) {
        entries.emplace_back(static_cast<int>(r), static_cast<int>(column[k]), 1.0);
      }
    }
    Eigen::SparseMatrix<double, Eigen::ColMajor, int> pattern(static_cast<int>(n), static_cast<int>(n));
    pattern.setFromTriplets(entries.begin(), entries.end());
    Eigen::AMDOrdering<int>::PermutationType order;
    Eigen::AMDOrdering<int>()(pattern.selfadjointView<Eigen::Lower>(), order);
    m_old_of_new.assign(n, 0);
    m_new_of_old.assign(n, 0);
    for (Index k = 0; k < n; ++k) {
      const Index old = static_cast<Index>(order.indices()[static_cast<int>(k)]);
      m_old_of_new[k] = old;
      m_new_of_old[old] = k;
    }
  }

  // A's lower part in the new order, by column.
  m_a_start.assign(static_cast<std::size_t>(n) + 1, 0);
  m_a_diagonal_slot.assign(n, 0);
  for (Index r = 0; r < n; ++r) {
    for (Index k = row_offset[r]; k < row_offset[r + 1]; ++k) {
      const Index c = column[k];
      if (c == r) {
        m_a_diagonal_slot[m_new_of_old[r]] = k;
        continue;
      }
      ++m_a_start[std::min(m_new_of_old[r], m_new_of_old[c]) + 1];
    }
  }
  for (Index j = 0; j < n; ++j) m_a_start[j + 1] += m_a_start[j];
  const std::size_t a_count = m_a_start[n];
  m_a_row.assign(a_count, 0);
  m_a_slot.assign(a_count, 0);
  m_a_transposed.assign(a_count, 0);
  m_cursor.assign(m_a_start.begin(), m_a_start.end() - 1);
  for (Index r = 0; r < n; ++r) {
    for (Index k = row_offset[r]; k < row_offset[r + 1]; ++k) {
      const Index c = column[k];
      if (c == r) continue;
      const Index i = m_new_of_old[r], j = m_new_of_old[c];
      // Block (r, c) of A is A'(i, j); below the diagonal as is, else transposed.
      const Index col = std::min(i, j);
      const Index at = m_cursor[col]++;
      m_a_row[at] = std::max(i, j);
      m_a_slot[at] = k;
      m_a_transposed[at] = i < j ? 1 : 0;
    }
  }

  // L's pattern, column by column: A's rows below the diagonal and the rows
  // of the children (in the elimination tree) below it; a column's parent is
  // its first row.
  std::vector<Index> mark(n, kNoIndex);
  m_start.assign(static_cast<std::size_t>(n) + 1, 0);
  m_row.clear();
  std::vector<std::vector<Index>> kids(n);
  for (Index j = 0; j < n; ++j) {
    const std::size_t first = m_row.size();
    mark[j] = j;
    for (Index at = m_a_start[j]; at < m_a_start[j + 1]; ++at) {
      const Index i = m_a_row[at];
      if (mark[i] != j) {
        mark[i] = j;
        m_row.push_back(i);
      }
    }
    for (const Index c : kids[j]) {
      for (Index at = m_start[c]; at < m_start[c + 1]; ++at) {
        const Index i = m_row[at];
        if (mark[i] != j) {
          mark[i] = j;
          m_row.push_back(i);
        }
      }
    }
    std::sort(m_row.begin() + static_cast<std::ptrdiff_t>(first), m_row.end());
    m_start[j + 1] = static_cast<Index>(m_row.size());
    if (m_row.size() > first) kids[m_row[first]].push_back(j);  // its parent
  }

  // Per row, the columns that hold it (the left-looking updates of that
  // column), in ascending column order.
  m_row_start.assign(static_cast<std::size_t>(n) + 1, 0);
  for (const Index i : m_row) ++m_row_start[i + 1];
  for (Index i = 0; i < n; ++i) m_row_start[i + 1] += m_row_start[i];
  m_row_column.assign(m_row.size(), 0);
  m_row_fill.assign(m_row_start.begin(), m_row_start.end() - 1);
  for (Index j = 0; j < n; ++j) {
    for (Index at = m_start[j]; at < m_start[j + 1]; ++at) m_row_column[m_row_fill[m_row[at]]++] = j;
  }

  // The elimination forest's trees: a column's updates (forward) and reads
  // (backward) reach only its ancestors, so each tree solves by itself, with
  // every row's operations in the same order as one sweep over all columns.
  // Trees in the order of their first column, each tree's columns ascending.
  {
    std::vector<Index>& root = mark;  // (no longer needed)
    for (Index j = n; j-- > 0;) root[j] = m_start[j + 1] > m_start[j] ? root[m_row[m_start[j]]] : j;
    std::vector<Index>& tree_of_root = m_cursor;  // (work array, sized n)
    tree_of_root.assign(n, kNoIndex);
    Index trees = 0;
    m_tree_start.assign(1, 0);
    for (Index j = 0; j < n; ++j) {
      if (tree_of_root[root[j]] == kNoIndex) {
        tree_of_root[root[j]] = trees++;
        m_tree_start.push_back(0);
      }
      ++m_tree_start[tree_of_root[root[j]] + 1];
    }
    m_tree_work.assign(static_cast<std::size_t>(trees) + 1, 0);
    for (Index t = 0; t < trees; ++t) m_tree_start[t + 1] += m_tree_start[t];
    m_tree_column.assign(n, 0);
    std::vector<Index> fill(m_tree_start.begin(), m_tree_start.end() - 1);
    for (Index j = 0; j < n; ++j) {
      const Index t = tree_of_root[root[j]];
      m_tree_column[fill[t]++] = j;
      m_tree_work[t + 1] += 1 + (m_start[j + 1] - m_start[j]);
    }
    for (Index t = 0; t < trees; ++t) m_tree_work[t + 1] += m_tree_work[t];
  }
  plan_split();
  m_l.resize(m_row.size());
  m_inverse_diagonal.resize(n);
  m_work.resize(n);
  m_y.resize(n);
}

bool BlockCholesky::factorize(const std::vector<double>& block) {
  const Index n = m_n;
  const auto a_block = [&](Index slot) { return Eigen::Map<const Mat6>(block.data() + 36 * static_cast<std::size_t>(slot)); };
  // m_cursor[k]: the position in column k of its first row not yet reached.
  m_cursor.assign(m_start.begin(), m_start.end() - 1);
  for (Index j = 0; j < n; ++j) {
    // The column's A blocks into the work column (rows j and below).
    m_work[j] = a_block(m_a_diagonal_slot[j]);
    for (Index at = m_start[j]; at < m_start[j + 1]; ++at) m_work[m_row[at]].setZero();
    for (Index at = m_a_start[j]; at < m_a_start[j + 1]; ++at) {
      if (m_a_transposed[at]) {
        m_work[m_a_row[at]] += a_block(m_a_slot[at]).transpose();
      } else {
        m_work[m_a_row[at]] += a_block(m_a_slot[at]);
      }
    }
    // Less L_ik L_jk^T of every earlier column k with row j, rows i >= j.
    for (Index r = m_row_start[j]; r < m_row_start[j + 1]; ++r) {
      const Index k = m_row_column[r];
      const Index at_j = m_cursor[k]++;  // row j in column k
      const Mat6 l_jk_t = m_l[at_j].transpose();
      m_work[j].noalias() -= m_l[at_j] * l_jk_t;
      for (Index at = at_j + 1; at < m_start[k + 1]; ++at) m_work[m_row[at]].noalias() -= m_l[at] * l_jk_t;
    }
    Eigen::LLT<Mat6> llt(m_work[j]);
    if (llt.info() != Eigen::Success) return false;
    const Mat6 lower = llt.matrixL();
    if (!(lower.diagonal().array() > 0.0).all()) return false;
    m_inverse_diagonal[j] = lower.triangularView<Eigen::Lower>().solve(Mat6::Identity());
    const Mat6 inverse_t = m_inverse_diagonal[j].transpose();
    for (Index at = m_start[j]; at < m_start[j + 1]; ++at) m_l[at].noalias() = m_work[m_row[at]] * inverse_t;
  }
  return true;
}

void BlockCholesky::plan_split() {
  // One tree (one piece): its top, the chain of separators every column
  // updates, is cut off, and the subtrees below it are dealt into two groups
  // of about equal work (a subtree's rows outside itself are all in the
  // top). Expanded while one subtree holds most of what is left.
  const Index n = m_n;
  m_split = false;
  m_in_top.assign(n, 0);
  m_group_start.assign(3, 0);
  m_group_column.clear();
  m_top_column.clear();
  if (trees() != 1 || n < 2) return;
  std::vector<Index> parent(n, kNoIndex), work(n, 0), child_start(static_cast<std::size_t>(n) + 1, 0), child(n, 0);
  for (Index j = 0; j < n; ++j) {
    work[j] += 1 + (m_start[j + 1] - m_start[j]);
    if (m_start[j + 1] > m_start[j]) {
      parent[j] = m_row[m_start[j]];
      work[parent[j]] += work[j];  // children before parents: subtree sums
      ++child_start[parent[j] + 1];
    }
  }
  for (Index j = 0; j < n; ++j) child_start[j + 1] += child_start[j];
  {
    std::vector<Index> fill(child_start.begin(), child_start.end() - 1);
    for (Index j = 0; j < n; ++j) {
      if (parent[j] != kNoIndex) child[fill[parent[j]]++] = j;
    }
  }
  const Index root = n - 1;  // the one tree's root is the last column
  std::vector<Index> candidates;
  m_in_top[root] = 1;
  for (Index k = child_start[root]; k < child_start[root + 1]; ++k) candidates.push_back(child[k]);
  while (!candidates.empty()) {
    std::size_t big = 0, total = 0;
    for (std::size_t k = 0; k < candidates.size(); ++k) {
      total += work[candidates[k]];
      if (work[candidates[k]] > work[candidates[big]]) big = k;
    }
    if (10 * static_cast<std::size_t>(work[candidates[big]]) <= 6 * total) break;  // balanced enough
    const Index c = candidates[big];
    candidates.erase(candidates.begin() + static_cast<std::ptrdiff_t>(big));
    m_in_top[c] = 1;
    for (Index k = child_start[c]; k < child_start[c + 1]; ++k) candidates.push_back(child[k]);
  }
  // Largest first into the lighter group.
  std::sort(candidates.begin(), candidates.end(), [&](Index p, Index q) { return work[p] != work[q] ? work[p] > work[q] : p < q; });
  std::size_t group_work[2] = {0, 0};
  std::vector<std::uint8_t> group(n, 2);  // 2: top
  for (const Index c : candidates) {
    const int g = group_work[1] < group_work[0] ? 1 : 0;
    group_work[g] += work[c];
    group[c] = static_cast<std::uint8_t>(g);
  }
  std::size_t top_work = 0;
  for (Index j = 0; j < n; ++j) {
    if (m_in_top[j]) top_work += 1 + (m_start[j + 1] - m_start[j]);
  }
  // Worth it only when the groups hold most of the work, evenly.
  if (group_work[1] * 4 < (group_work[0] + group_work[1] + top_work)) {
    m_in_top.assign(n, 0);
    return;
  }
  // A column's group is its subtree root's (columns descend from parents to children).
  for (Index j = n; j-- > 0;) {
    if (!m_in_top[j] && group[j] == 2) group[j] = group[parent[j]];
  }
  for (Index j = 0; j < n; ++j) {
    if (m_in_top[j]) m_top_column.push_back(j);
    else ++m_group_start[group[j] + 1];
  }
  m_group_start[2] += m_group_start[1];
  m_group_column.assign(m_group_start[2], 0);
  Index fill[2] = {m_group_start[0], m_group_start[1]};
  for (Index j = 0; j < n; ++j) {
    if (!m_in_top[j]) m_group_column[fill[group[j]]++] = j;
  }
  m_top_sum.assign(2 * m_top_column.size(), Vec6::Zero());
  m_top_slot.assign(n, kNoIndex);
  for (std::size_t k = 0; k < m_top_column.size(); ++k) m_top_slot[m_top_column[k]] = static_cast<Index>(k);
  m_split = true;
}

void BlockCholesky::forward_group(int g, const double* b) {
  Vec6* const sum = m_top_sum.data() + static_cast<std::size_t>(g) * m_top_column.size();
  for (std::size_t k = 0; k < m_top_column.size(); ++k) sum[k].setZero();
  const Index* const begin = m_group_column.data() + m_group_start[g];
  const Index* const end = m_group_column.data() + m_group_start[g + 1];
  for (const Index* j = begin; j != end; ++j) m_y[*j] = Eigen::Map<const Vec6>(b + 6 * static_cast<std::size_t>(m_old_of_new[*j]));
  // L u = y over the group's columns; what they give the top's rows is
  // summed apart, per group.
  for (const Index* k = begin; k != end; ++k) {
    const Index j = *k;
    const Vec6 u = m_inverse_diagonal[j] * m_y[j];
    m_y[j] = u;
    for (Index at = m_start[j]; at < m_start[j + 1]; ++at) {
      const Index r = m_row[at];
      if (m_in_top[r]) {
        sum[m_top_slot[r]].noalias() -= m_l[at] * u;
      } else {
        m_y[r].noalias() -= m_l[at] * u;
      }
    }
  }
}

void BlockCholesky::solve_top(const double* b, double* x) {
  const std::size_t top = m_top_column.size();
  for (std::size_t k = 0; k < top; ++k) {
    const Index j = m_top_column[k];
    m_y[j] = Eigen::Map<const Vec6>(b + 6 * static_cast<std::size_t>(m_old_of_new[j]));
    m_y[j] += m_top_sum[k];
    m_y[j] += m_top_sum[top + k];
  }
  for (std::size_t k = 0; k < top; ++k) {
    const Index j = m_top_column[k];
    const Vec6 u = m_inverse_diagonal[j] * m_y[j];
    m_y[j] = u;
    for (Index at = m_start[j]; at < m_start[j + 1]; ++at) m_y[m_row[at]].noalias() -= m_l[at] * u;
  }
  for (std::size_t k = top; k-- > 0;) {
    const Index j = m_top_column[k];
    Vec6 s = m_y[j];
    for (Index at = m_start[j]; at < m_start[j + 1]; ++at) s.noalias() -= m_l[at].transpose() * m_y[m_row[at]];
    m_y[j] = m_inverse_diagonal[j].transpose() * s;
  }
  for (const Index j : m_top_column) Eigen::Map<Vec6>(x + 6 * static_cast<std::size_t>(m_old_of_new[j])) = m_y[j];
}

void BlockCholesky::backward_group(int g, double* x) {
  const Index* const begin = m_group_column.data() + m_group_start[g];
  const Index* const end = m_group_column.data() + m_group_start[g + 1];
  for (const Index* k = end; k-- != begin;) {
    const Index j = *k;
    Vec6 s = m_y[j];
    for (Index at = m_start[j]; at < m_start[j + 1]; ++at) s.noalias() -= m_l[at].transpose() * m_y[m_row[at]];
    m_y[j] = m_inverse_diagonal[j].transpose() * s;
  }
  for (const Index* j = begin; j != end; ++j) Eigen::Map<Vec6>(x + 6 * static_cast<std::size_t>(m_old_of_new[*j])) = m_y[*j];
}

void BlockCholesky::solve(const double* b, double* x) {
  if (m_split) {
    forward_group(0, b);
    forward_group(1, b);
    solve_top(b, x);
    backward_group(0, x);
    backward_group(1, x);
    return;
  }
  // One sweep over all columns (solve_trees' arithmetic, without its lists).
  const Index n = m_n;
  for (Index i = 0; i < n; ++i) m_y[m_new_of_old[i]] = Eigen::Map<const Vec6>(b + 6 * static_cast<std::size_t>(i));
  // L u = y, column by column.
  for (Index j = 0; j < n; ++j) {
    const Vec6 u = m_inverse_diagonal[j] * m_y[j];
    m_y[j] = u;
    for (Index at = m_start[j]; at < m_start[j + 1]; ++at) m_y[m_row[at]].noalias() -= m_l[at] * u;
  }
  // L^T x = u, from the last column back.
  for (Index j = n; j-- > 0;) {
    Vec6 s = m_y[j];
    for (Index at = m_start[j]; at < m_start[j + 1]; ++at) s.noalias() -= m_l[at].transpose() * m_y[m_row[at]];
    m_y[j] = m_inverse_diagonal[j].transpose() * s;
  }
  for (Index i = 0; i < n; ++i) Eigen::Map<Vec6>(x + 6 * static_cast<std::size_t>(i)) = m_y[m_new_of_old[i]];
}

void BlockCholesky::solve_trees(Index first, Index last, const double* b, double* x) {
  for (Index t = first; t < last; ++t) {
    const Index* const begin = m_tree_column.data() + m_tree_start[t];
    const Index* const end = m_tree_column.data() + m_tree_start[t + 1];
    for (const Index* j = begin; j != end; ++j) {
      m_y[*j] = Eigen::Map<const Vec6>(b + 6 * static_cast<std::size_t>(m_old_of_new[*j]));
    }
    // L u = y, column by column.
    for (const Index* k = begin; k != end; ++k) {
      const Index j = *k;
      const Vec6 u = m_inverse_diagonal[j] * m_y[j];
      m_y[j] = u;
      for (Index at = m_start[j]; at < m_start[j + 1]; ++at) m_y[m_row[at]].noalias() -= m_l[at] * u;
    }
    // L^T x = u, from the last column back.
    for (const Index* k = end; k-- != begin;) {
      const Index j = *k;
      Vec6 s = m_y[j];
      for (Index at = m_start[j]; at < m_start[j + 1]; ++at) s.noalias() -= m_l[at].transpose() * m_y[m_row[at]];
      m_y[j] = m_inverse_diagonal[j].transpose() * s;
    }
    for (const Index* j = begin; j != end; ++j) {
      Eigen::Map<Vec6>(x + 6 * static_cast<std::size_t>(m_old_of_new[*j])) = m_y[*j];
    }
  }
}

}  // namespace sculpt
