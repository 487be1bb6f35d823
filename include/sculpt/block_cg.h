// The linear solve of the implicit step: conjugate gradients on a sparse
// symmetric positive definite system with 3x3 blocks, matrix-free.
//
// The preconditioner is block-Jacobi plus, when the caller gives a coarse
// level, a rigid-body coarse correction (coarse_space.h), which carries the
// slow modes of whole pieces.
//
// The system is A x = rhs with
//   A = D + sum over connections c of  C_c on the pattern [[+1, -1], [-1, +1]]
// where D is a symmetric 3x3 block per object (mass, drag, floor, point
// springs) and C_c one per connection (the connection's stiffness and damping
// times the step). A x is one pass over the connections, in ascending
// order: u_c = C_c (x_a - x_b) is added to a's sum and subtracted from b's,
// then (A x)_i = D_i x_i + that sum. Each object's sum thus takes its
// connections in ascending order, as a gather over its adjacency would,
// without a per-connection buffer or a second pass over the connections.
// On several workers each takes a range of objects (whole chunks) and
// scans the connections (those of the span that holds its own, found by
// the solve's first product), computing those with an end in its range and
// adding only into its own objects: the same terms in the same order, so
// the same bits, for any thread count. Objects that are not active
// (immovable) keep x_i = 0.
//
// Why a CG of our own rather than Eigen's ConjugateGradient: Eigen's solve()
// allocates its work vectors on every call (the step must not allocate once
// warmed up), runs its products and dot products on one thread, and its
// reductions are not split in a way we control. Here every dot product is a
// sum of fixed chunks of objects (kChunk, independent of the thread count)
// added in chunk order, so the result is bit-identical for any number of
// workers, and the work vectors live as long as the solver.
#pragma once

#include <sculpt/types.h>
#include <sculpt/worker_pool.h>

#include <cstdint>
#include <memory>
#include <vector>

namespace sculpt {

class CoarseSpace;
struct CoarseLevel;

/// A symmetric 3x3 matrix stored by its six distinct entries.
struct Sym3 {
  double xx = 0, yy = 0, zz = 0, xy = 0, xz = 0, yz = 0;

  /// This matrix times v.
  Vec3 operator*(const Vec3& v) const {
    return Vec3(xx * v.x() + xy * v.y() + xz * v.z(), xy * v.x() + yy * v.y() + yz * v.z(),
                xz * v.x() + yz * v.y() + zz * v.z());
  }
  /// Adds s times the identity.
  void add_identity(double s) {
    xx += s;
    yy += s;
    zz += s;
  }
  /// Adds s n n^T.
  void add_outer(double s, const Vec3& n) {
    xx += s * n.x() * n.x();
    yy += s * n.y() * n.y();
    zz += s * n.z() * n.z();
    xy += s * n.x() * n.y();
    xz += s * n.x() * n.z();
    yz += s * n.y() * n.z();
  }
  /// Adds another matrix.
  Sym3& operator+=(const Sym3& o) {
    xx += o.xx;
    yy += o.yy;
    zz += o.zz;
    xy += o.xy;
    xz += o.xz;
    yz += o.yz;
    return *this;
  }
  /// The inverse (the matrix must be positive definite).
  Sym3 inverse() const;
};

/// A connection's block, C = s I + t n n^T with n the connection's unit
/// direction: every block of the implicit step has this form (stiffness,
/// damping and frozen viscous friction, docs/model.md), so it is kept as
/// five numbers rather than a Sym3's six, and its product takes fewer
/// operations. s >= 0 and s + t >= 0 (C is positive semi-definite).
struct ConnectionBlock {
  Vec3 n = Vec3::Zero();
  double s = 0.0;
  double t = 0.0;

  /// This matrix times v: s v + t (n . v) n.
  Vec3 operator*(const Vec3& v) const {
    const double tn = t * n.dot(v);
    return Vec3(s * v.x() + tn * n.x(), s * v.y() + tn * n.y(), s * v.z() + tn * n.z());
  }
  /// Adds this matrix to m.
  void add_to(Sym3& m) const {
    m.add_identity(s);
    m.add_outer(t, n);
  }
};

/// Adjacency entries (Stepper's CSR lists): a connection index with flags.
inline constexpr Index kAdjSecond = Index{1} << 31;   ///< the object is the connection's b
inline constexpr Index kAdjContact = Index{1} << 30;  ///< the connection is a contact
inline constexpr Index kAdjIndexMask = kAdjContact - 1;

/// What the solver reads; every array is borrowed for the duration of solve().
struct BlockSystem {
  Index object_count = 0;
  Index connection_count = 0;
  const Index* a = nullptr;             ///< (connections) first object
  const Index* b = nullptr;             ///< (connections) second object
  const ConnectionBlock* connection_block = nullptr;  ///< (connections) C_c
  const Sym3* diagonal = nullptr;       ///< (objects) D_i
  const double* inv_mass = nullptr;     ///< (objects) 0 marks an inactive object
  const Index* adj_offset = nullptr;    ///< (objects) first entry of each object's list
  const Index* adj_end = nullptr;       ///< (objects) end of each object's list (slack may follow)
  const Index* adj = nullptr;           ///< the lists' entries (kAdjSecond flag, index)
  const Vec3* rhs = nullptr;            ///< (objects) right-hand side
  const Vec3* position = nullptr;       ///< (objects) positions (the coarse level's rotations)
};

/// Outcome of a solve.
struct SolveStats {
  int iterations = 0;        ///< CG iterations taken
  bool coarse_built = false; ///< the coarse level was rebuilt for this solve
  double residual = 0.0;     ///< final preconditioned residual relative to the rhs's
  bool converged = false;    ///< residual <= tolerance
};

/// Preconditioned conjugate gradients over the worker pool.
class BlockCG {
 public:
  BlockCG();
  ~BlockCG();
  BlockCG(BlockCG&&) noexcept;
  BlockCG& operator=(BlockCG&&) noexcept;

  /// Objects per reduction chunk: fixed, so sums do not depend on the threads.
  static constexpr Index kChunk = 512;
  /// Fewer connections than this: the solve runs on the calling thread (each
  /// hand-off to the pool costs more than its share of the work; the chunks,
  /// and so the results, are the same either way).
  static constexpr Index kParallelMinimum = 16384;
  /// m/s: the solve also stops once its error is below tolerance times this
  /// speed (rms over the moving mass): 1e-8 m/s at the default tolerance.
  static constexpr double kVelocityScale = 1e-5;

  /// A coarse level is rebuilt when a solve takes more than this many times
  /// the iterations of the first solve after its build (plus kRebuildSlack).
  static constexpr int kRebuildFactor = 2;
  static constexpr int kRebuildSlack = 2;

  /// Solves A x = rhs. x holds the initial guess (its inactive entries are
  /// zeroed) and receives the solution. Stops when the block-Jacobi weighted
  /// residual is below `tolerance` times the rhs's, or after max_iterations.
  /// With `coarse` (and system.position) the coarse correction is used: the
  /// level is rebuilt from the system when it no longer fits or no longer
  /// serves, and its iteration counts updated.
  SolveStats solve(WorkerPool& pool, const BlockSystem& system, std::vector<Vec3>& x,
                   double tolerance, int max_iterations, CoarseLevel* coarse = nullptr);

 private:
  void resize(const BlockSystem& system);
  double sum_chunks(int which) const;
  // out_i = the signed sum of C_c (v_a - v_b) over i's connections, in
  // connection order, for the objects of each worker's chunks; then f(chunk)
  // for each of those chunks, on the same worker. With find_spans each part
  // scans every connection and records where its own lie (m_spans), which
  // the calls without it then scan instead (the first call of a solve finds
  // them: the connections do not change within a solve).
  template <class F>
  void products(WorkerPool& pool, const BlockSystem& s, const Vec3* v, Vec3* out, bool find_spans, F&& f);
  // The pool's run, or the same tasks in order on this thread (m_serial).
  template <class F>
  void run(WorkerPool& pool, int tasks, F&& f) {
    if (m_serial) {
      for (int t = 0; t < tasks; ++t) f(t);
    } else {
      pool.run(tasks, f);
    }
  }

  std::vector<Vec3> m_r, m_z, m_p, m_q;  // (objects) residual, preconditioned, direction, A p
  std::vector<Sym3> m_inverse;           // (objects) inverse diagonal blocks of A
  std::vector<double> m_partial;         // (3 x chunks) per-chunk partial sums
  // Per part of products(): the connections [begin, end) hold all those with
  // an end in its objects, [gap_begin, gap_end) none of them, and those of
  // [inner_begin, inner_end) have both ends in them.
  struct PartSpan {
    Index begin = 0, gap_begin = 0, gap_end = 0, inner_begin = 0, inner_end = 0, end = 0;
  };
  std::vector<PartSpan> m_spans;
  Index m_chunks = 0;
  bool m_serial = false;                 // this solve runs on the calling thread
  std::unique_ptr<CoarseSpace> m_coarse;  // the coarse level's factor
};

}  // namespace sculpt
