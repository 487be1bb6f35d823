// The coarse level of the implicit solve's preconditioner: rigid-body modes of
// aggregates of objects (the idea of smoothed-aggregation multigrid, on two
// levels and without the smoothing of the prolongator).
//
// Block-Jacobi alone reaches one neighbour per CG iteration, so the slow
// modes of a soft piece (bending and twisting as a whole) take about as many
// iterations as the piece is objects long. The coarse level carries those
// modes. The active objects are grouped into aggregates, a root and its
// neighbours over the connections (greedy, in object order; an object left
// over joins a neighbouring root's aggregate). Each aggregate may translate
// and rotate as one body, six unknowns: an object at offset o from its
// aggregate's centre moves by v = t + theta x o (P, the prolongation). The
// coarse operator is the Galerkin product A_c = P^T A P, assembled from the
// same 3x3 blocks the CG multiplies with, and factored exactly (a sparse
// Cholesky factor of 6x6 blocks, block_cholesky.h). The preconditioner is additive:
//   z = J^{-1} r + P A_c^{-1} P^T r,   J the block diagonal of A.
//
// Rotations are what a coarse level of translations alone lacks (tried, and
// no fewer iterations): a cell that can only translate cannot bend without
// shearing its bonds, so its coarse stiffness is far above the bending
// mode's.
//
// The level (aggregates, offsets, A_c) is data of the world (CoarseLevel in
// world.h); this class holds its factor, recomputed whenever the level's
// blocks differ from the ones it factored (a rebuild, a loaded or undone
// world). Everything here runs in object and connection order, on the
// calling thread, except the coarse solve, which may be split by trees of
// the factor's elimination forest with the same arithmetic: nothing depends
// on the number of workers.
#pragma once

#include <sculpt/block_cg.h>
#include <sculpt/types.h>
#include <sculpt/world.h>

#include <sculpt/block_cholesky.h>

#include <Eigen/Geometry>

#include <cstdint>
#include <vector>

namespace sculpt {

class CoarseSpace {
 public:
  /// Aggregates the active objects of s and assembles A_c = P^T A P into
  /// `level` (its iteration counts reset).
  static void build(const BlockSystem& s, CoarseLevel& level);

  /// Makes the factor that of `level`'s operator (a no-op when it already
  /// is). False if the level does not fit s or cannot be factored.
  bool prepare(const BlockSystem& s, const CoarseLevel& level);

  /// Solves the coarse system A_c x_c = P^T r; then correction(level, i) is
  /// object i's part of P x_c, to add to z_i (each worker for its own
  /// objects). In `tasks` parts that may run at once, solve_coarse(..., t,
  /// tasks) for t in [0, tasks): each takes whole trees of the factor's
  /// elimination forest (independent parts of A_c: pieces that do not
  /// touch), sums P^T r over their aggregates' members in object order and
  /// solves them. The arithmetic is that of one serial solve for any split.
  void solve_coarse(const BlockSystem& s, const CoarseLevel& level, const Vec3* r, int task = 0, int tasks = 1);

  /// (P^T r) . x_c of the last solve_coarse, summed in aggregate order:
  /// r . (P x_c), the coarse part of the CG's r . z.
  double coarse_dot() const {
    double sum = 0.0;
    for (std::size_t k = 0; k < m_rc.size(); ++k) sum += m_rc[k] * m_xc[k];
    return sum;
  }

  /// The coarse solve of a one-tree factor in two groups that may run at
  /// once (BlockCholesky::split): coarse_forward(0) and (1), then
  /// coarse_top(), then coarse_backward(0) and (1) are solve_coarse().
  bool split() const { return m_factor.split(); }
  void coarse_forward(const BlockSystem& s, const CoarseLevel& level, const Vec3* r, int group);
  void coarse_top(const BlockSystem& s, const CoarseLevel& level, const Vec3* r);
  void coarse_backward(int group) { m_factor.backward_group(group, m_xc.data()); }

  /// Parts worth running at once for up to `threads` workers (1 when the
  /// factor is one tree, or too little work to share).
  int coarse_tasks(int threads);

  /// (P x_c)_i of the last solve_coarse for an active object i (zero for one
  /// outside every aggregate).
  Vec3 correction(const CoarseLevel& level, Index i) const {
    const std::int32_t g = level.aggregate[i];
    if (g < 0) return Vec3::Zero();
    const double* xc = m_xc.data() + 6 * static_cast<std::size_t>(g);
    const Vec3 t(xc[0], xc[1], xc[2]);
    const Vec3 theta(xc[3], xc[4], xc[5]);
    return t + theta.cross(level.offset[i]);
  }

 private:
  // P^T r of aggregate g, over its members in object order.
  void restrict_aggregate(const BlockSystem& s, const CoarseLevel& level, const Vec3* r, Index g);

  BlockCholesky m_factor;
  bool m_analysed = false;
  bool m_factored = false;
  // What the factor was computed from (compared on every prepare).
  std::vector<Index> m_row_offset, m_column;
  std::vector<double> m_block;
  std::vector<double> m_rc, m_xc;  // coarse right-hand side and solution, 6 an aggregate
  // Each aggregate's objects in object order (CSR), of the aggregates the
  // factor was made for.
  std::vector<std::int32_t> m_aggregate;
  std::vector<Index> m_member_offset, m_member;
  // The trees of task t of m_split_tasks: [m_split[t], m_split[t + 1]).
  int m_split_tasks = 0;
  std::vector<Index> m_split;
};

}  // namespace sculpt
