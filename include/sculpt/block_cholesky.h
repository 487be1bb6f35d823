// A sparse Cholesky factor A = L L^T of a symmetric positive definite matrix
// of dense 6x6 blocks: the implicit solve's coarse operator (coarse_space.h),
// whose unknowns come six to an aggregate (a translation and a rotation).
//
// Why not a scalar sparse factor (Eigen's SimplicialLDLT, used until
// December 2026): the coarse operator of a lattice fills in to dense-ish
// columns (about 290 nonzeros in each of 3,072 columns for a cube of 10,648
// objects), and a scalar triangular solve walks them one entry, one index and
// one dependent update at a time. Here an entry is a 6x6 block: one index per
// 36 numbers, and each update is a fixed-size matrix-vector product the
// compiler vectorizes, so the two solves of every CG iteration are several
// times faster on the same factor. The ordering is Eigen's (approximate
// minimum degree over the block pattern).
//
// Everything runs on the calling thread in a fixed order, so the factor and
// the solves do not depend on the number of workers. Analysis and
// factorization reuse their arrays, so a refactorization of a pattern of the
// same size allocates nothing; the solve never allocates.
#pragma once

#include <sculpt/types.h>

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace sculpt {

class BlockCholesky {
 public:
  using Mat6 = Eigen::Matrix<double, 6, 6, Eigen::RowMajor>;
  using Vec6 = Eigen::Matrix<double, 6, 1>;

  /// The lower triangle of A in block CSR: block row r holds the blocks
  /// (r, column[k]) for k in [row_offset[r], row_offset[r + 1]), columns
  /// ascending, the diagonal (full, symmetric) last; blocks are 36 doubles,
  /// row-major. Computes the ordering and the pattern of L.
  void analyze(const std::vector<Index>& row_offset, const std::vector<Index>& column);

  /// Factors the matrix of analyze()'s pattern with these block values.
  /// False if it is not positive definite (then solve() must not be called).
  bool factorize(const std::vector<double>& block);

  /// x = A^-1 b, both of 6 x blocks() numbers (x may be b).
  void solve(const double* b, double* x);

  /// The trees of the factor's elimination forest (one per independent part
  /// of A, such as a piece of clay touching no other): each is solved by
  /// itself. solve_trees(first, last, b, x) solves the unknowns of trees
  /// [first, last) only, reading b and writing x at those unknowns alone,
  /// with the same arithmetic as solve(); calls on disjoint ranges may run
  /// at once (on different threads), and together they are solve().
  Index trees() const { return m_tree_start.empty() ? 0 : static_cast<Index>(m_tree_start.size() - 1); }
  void solve_trees(Index first, Index last, const double* b, double* x);
  /// A factor of one tree is split (when that pays): its top (the
  /// separators above everything) and two groups of the subtrees below.
  /// solve() is then forward_group(0), forward_group(1), solve_top() (which
  /// writes x of the top's rows), backward_group(0), backward_group(1), and
  /// the two groups' calls may run at once (as may the two backward ones); the top's rows get each group's sum of updates
  /// (group 0's, then 1's), so this is a different rounding from one sweep,
  /// but the same for any thread count.
  bool split() const { return m_split; }
  void forward_group(int g, const double* b);
  void solve_top(const double* b, double* x);
  void backward_group(int g, double* x);
  /// The block rows (original numbering) of group g (0, 1) or of the top (2).
  Index group_size(int g) const {
    return g == 2 ? static_cast<Index>(m_top_column.size()) : m_group_start[g + 1] - m_group_start[g];
  }
  Index group_row(int g, Index k) const {
    return m_old_of_new[g == 2 ? m_top_column[k] : m_group_column[m_group_start[g] + k]];
  }

  /// A measure of the solve's work in trees [0, t): block rows plus blocks of L.
  std::size_t tree_work(Index t) const { return m_tree_work[t]; }
  /// The block rows (aggregates, original numbering) of tree t.
  Index tree_size(Index t) const { return m_tree_start[t + 1] - m_tree_start[t]; }
  Index tree_row(Index t, Index k) const { return m_old_of_new[m_tree_column[m_tree_start[t] + k]]; }

  /// Block rows (aggregates) and the blocks of L below its diagonal.
  Index blocks() const { return m_n; }
  std::size_t factor_blocks() const { return m_row.size(); }

 private:
  Index m_n = 0;
  std::vector<Index> m_new_of_old, m_old_of_new;  // the ordering
  // A in the new order, column by column (lower part): row, the block's slot
  // in the caller's array, and whether it is stored transposed there.
  std::vector<Index> m_a_start, m_a_row, m_a_slot;
  std::vector<std::uint8_t> m_a_transposed;
  std::vector<Index> m_a_diagonal_slot;
  // L below the diagonal, column by column, rows ascending; the inverses of
  // the diagonal blocks' Cholesky factors.
  std::vector<Index> m_start, m_row;
  std::vector<Mat6> m_l;
  std::vector<Mat6> m_inverse_diagonal;
  // Factorization work: a dense column of blocks, and per column the cursor
  // of the next row to use (left-looking), and per row the columns that have it.
  std::vector<Mat6> m_work;
  std::vector<Index> m_cursor, m_row_start, m_row_column, m_row_fill;
  std::vector<Vec6> m_y;
  // The elimination forest: per tree (CSR) its columns, ascending, and the
  // running sum of the trees' work.
  std::vector<Index> m_tree_start, m_tree_column;
  std::vector<std::size_t> m_tree_work;
  // The split of a one-tree factor (plan_split): per column whether it is in
  // the top; the two groups' columns (CSR, ascending) and the top's; each
  // group's sums of updates to the top's rows, and a top column's slot there.
  void plan_split();
  bool m_split = false;
  std::vector<std::uint8_t> m_in_top;
  std::vector<Index> m_group_start, m_group_column, m_top_column, m_top_slot;
  std::vector<Vec6> m_top_sum;
};

}  // namespace sculpt
