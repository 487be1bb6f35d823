// Preconditioned conjugate gradients (block_cg.h explains why it is our
// own). Each iteration is three passes over the pool: A p (connection
// products summed into their objects, then D p and the dot product, per
// worker), the x/r/z update with its dot product, the new direction; with
// the coarse level, its coarse solve in between (whole trees of its factor
// per task), whose correction the direction pass adds, r . z coming from
// the coarse unknowns. Dot products are summed per fixed chunk of objects
// and the chunk sums added in order, so nothing depends on the thread count.
#include <sculpt/block_cg.h>

#include <sculpt/coarse_space.h>
#include <sculpt/world.h>

#include <algorithm>
#include <cmath>

namespace sculpt {

Sym3 Sym3::inverse() const {
  // Cofactors of a symmetric matrix; the inverse is symmetric too.
  const double c_xx = yy * zz - yz * yz;
  const double c_xy = xz * yz - xy * zz;
  const double c_xz = xy * yz - xz * yy;
  const double c_yy = xx * zz - xz * xz;
  const double c_yz = xy * xz - xx * yz;
  const double c_zz = xx * yy - xy * xy;
  const double det = xx * c_xx + xy * c_xy + xz * c_xz;
  const double s = 1.0 / det;
  Sym3 inv;
  inv.xx = c_xx * s;
  inv.yy = c_yy * s;
  inv.zz = c_zz * s;
  inv.xy = c_xy * s;
  inv.xz = c_xz * s;
  inv.yz = c_yz * s;
  return inv;
}

BlockCG::BlockCG() = default;
BlockCG::~BlockCG() = default;
BlockCG::BlockCG(BlockCG&&) noexcept = default;
BlockCG& BlockCG::operator=(BlockCG&&) noexcept = default;

void BlockCG::resize(const BlockSystem& s) {
  const std::size_t n = s.object_count;
  if (m_r.size() != n) {
    m_r.assign(n, Vec3::Zero());
    m_z.assign(n, Vec3::Zero());
    m_p.assign(n, Vec3::Zero());
    m_q.assign(n, Vec3::Zero());
    m_inverse.assign(n, Sym3{});
    m_chunks = static_cast<Index>((n + kChunk - 1) / kChunk);
    m_partial.assign(3 * static_cast<std::size_t>(m_chunks), 0.0);
  }
}

double BlockCG::sum_chunks(int which) const {
  double sum = 0.0;
  const double* part = m_partial.data() + static_cast<std::size_t>(which) * m_chunks;
  for (Index c = 0; c < m_chunks; ++c) sum += part[c];
  return sum;
}

template <class F>
void BlockCG::products(WorkerPool& pool, const BlockSystem& s, const Vec3* v, Vec3* out, bool find_spans, F&& f) {
  const Index nc = s.connection_count;
  const int parts = m_serial ? 1 : std::min<int>(pool.thread_count(), static_cast<int>(m_chunks));
  run(pool, parts, [&](int part) {
    const Index first_chunk = static_cast<Index>(static_cast<std::size_t>(m_chunks) * part / parts);
    const Index last_chunk = static_cast<Index>(static_cast<std::size_t>(m_chunks) * (part + 1) / parts);
    const Index lo = first_chunk * kChunk;
    const Index hi = std::min<Index>(s.object_count, last_chunk * kChunk);
    const Index span = hi - lo;
    for (Index i = lo; i < hi; ++i) out[i].setZero();
    // Consecutive connections mostly share their first object: its sum stays
    // in registers (`held`) until a connection of another one comes, instead
    // of a store and a reload per connection (the same additions in the same
    // order).
    const Index* const first = s.a;
    const Index* const second = s.b;
    const ConnectionBlock* const block = s.connection_block;
    Index current = kNoIndex;
    Vec3 held = Vec3::Zero();
    // A connection with both ends in the range (whole), or any (connection,
    // which returns how many of its ends are in the range). Written out
    // twice on purpose: one body with the range test compiled in or out
    // (a generic lambda) gave the same bits but a 5% slower solve on the 64
    // bars (2 threads, 22 December 2026).
    const auto whole = [&](Index c) {
      const Index a = first[c], b = second[c];
      const Vec3 u = block[c] * (v[a] - v[b]);
      if (a != current) {
        if (current != kNoIndex) out[current] = held;
        current = a;
        held = out[a];
      }
      held += u;
      if (b == current) {
        held -= u;
      } else {
        out[b] -= u;
      }
    };
    const auto connection = [&](Index c) {
      const Index a = first[c], b = second[c];
      const bool in_a = a - lo < span, in_b = b - lo < span;  // (unsigned: wraps below lo)
      if (!in_a && !in_b) return 0;
      const Vec3 u = block[c] * (v[a] - v[b]);
      if (in_a) {
        if (a != current) {
          if (current != kNoIndex) out[current] = held;
          current = a;
          held = out[a];
        }
        held += u;
      }
      if (in_b) {
        if (b == current) {
          held -= u;
        } else {
          out[b] -= u;
        }
      }
      return in_a && in_b ? 2 : 1;
    };
    PartSpan& mine = m_spans[static_cast<std::size_t>(part)];
    if (parts == 1) {
      // Every connection has both ends in the range: no range tests (the
      // same operations in the same order).
      for (Index c = 0; c < nc; ++c) whole(c);
    } else if (find_spans) {
      // All connections; the part's first and last with an end in its range,
      // the longest run between them with none (a part's connections are
      // mostly one run of the lattice's, and a few contacts at the end), and
      // the longest run with both ends in it.
      Index seen = kNoIndex, gap_begin = 0, gap_end = 0;
      Index run = kNoIndex, inner_begin = 0, inner_end = 0;
      for (Index c = 0; c < nc; ++c) {
        const int ends = connection(c);
        if (ends != 2 && run != kNoIndex) {
          if (c - run > inner_end - inner_begin) {
            inner_begin = run;
            inner_end = c;
          }
          run = kNoIndex;
        }
        if (ends == 0) continue;
        if (ends == 2 && run == kNoIndex) run = c;
        if (seen == kNoIndex) {
          mine.begin = c;
        } else if (c - seen - 1 > gap_end - gap_begin) {
          gap_begin = seen + 1;
          gap_end = c;
        }
        seen = c;
      }
      if (run != kNoIndex && nc - run > inner_end - inner_begin) {
        inner_begin = run;
        inner_end = nc;
      }
      mine.gap_begin = gap_begin;
      mine.gap_end = gap_end;
      mine.inner_begin = inner_begin;
      mine.inner_end = inner_end;
      mine.end = seen == kNoIndex ? 0 : seen + 1;
      if (seen == kNoIndex) mine.begin = 0;
    } else {
      // The same connections in the same order, without the ones that have
      // no end in the range, and without the range tests in the run that
      // has both ends of each in it.
      const auto connections = [&](Index from, Index to) {
        if (from >= to) return;
        const Index x0 = std::clamp(mine.inner_begin, from, to), x1 = std::clamp(mine.inner_end, from, to);
        for (Index c = from; c < x0; ++c) connection(c);
        for (Index c = x0; c < x1; ++c) whole(c);
        for (Index c = x1; c < to; ++c) connection(c);
      };
      connections(mine.begin, mine.gap_begin);
      connections(std::max(mine.gap_end, mine.begin), mine.end);
    }
    if (current != kNoIndex) out[current] = held;
    for (Index chunk = first_chunk; chunk < last_chunk; ++chunk) f(static_cast<int>(chunk));
  });
}

SolveStats BlockCG::solve(WorkerPool& pool, const BlockSystem& s, std::vector<Vec3>& x,
                          double tolerance, int max_iterations, CoarseLevel* level) {
  resize(s);
  m_serial = s.connection_count < kParallelMinimum;
  if (m_spans.size() < static_cast<std::size_t>(pool.thread_count())) m_spans.resize(static_cast<std::size_t>(pool.thread_count()));
  const Index n = s.object_count;
  const auto chunk_range = [&](int chunk) {
    const Index begin = static_cast<Index>(chunk) * kChunk;
    return std::pair<Index, Index>(begin, std::min<Index>(n, begin + kChunk));
  };
  double* const part_a = m_partial.data();
  double* const part_b = m_partial.data() + m_chunks;
  double* const part_m = m_partial.data() + 2 * static_cast<std::size_t>(m_chunks);

  // Preconditioner (inverse diagonal blocks of A) and the initial guess's
  // inactive entries zeroed.
  run(pool, static_cast<int>(m_chunks), [&](int chunk) {
    const auto [begin, end] = chunk_range(chunk);
    double mass = 0.0;
    for (Index i = begin; i < end; ++i) {
      if (s.inv_mass[i] == 0.0) {
        m_inverse[i] = Sym3{};
        x[i].setZero();
        continue;
      }
      mass += 1.0 / s.inv_mass[i];
      Sym3 block = s.diagonal[i];
      for (Index k = s.adj_offset[i]; k < s.adj_end[i]; ++k) {
        s.connection_block[s.adj[k] & kAdjIndexMask].add_to(block);
      }
      m_inverse[i] = block.inverse();
    }
    part_m[chunk] = mass;
  });
  const double mass = sum_chunks(2);

  // The coarse level: rebuilt when it does not fit this system or when the
  // last solve took far more iterations than the first one after its build.
  SolveStats stats;
  bool coarse = false;
  if (level != nullptr && s.position != nullptr) {
    const bool fits = level->aggregate.size() == n && level->aggregates() > 0;
    const bool served = level->fresh_iterations < 0 ||
                        level->last_iterations <= kRebuildFactor * level->fresh_iterations + kRebuildSlack;
    if (!m_coarse) m_coarse = std::make_unique<CoarseSpace>();
    if (!fits || !served || !m_coarse->prepare(s, *level)) {
      CoarseSpace::build(s, *level);
      stats.coarse_built = true;
    }
    coarse = m_coarse->prepare(s, *level);
  }
  // The coarse solve of r; returns r . z for z = J^-1 r + P x_c, given
  // rj = r . J^-1 r: r . P x_c = (P^T r) . x_c, a sum over the aggregates,
  // so no pass over the objects is needed for it. z itself is never stored
  // with its coarse part: the direction update adds it (next_direction).
  const auto coarse_solve = [&](double rj_now) {
    const int coarse_tasks = m_serial ? 1 : m_coarse->coarse_tasks(pool.thread_count());
    if (coarse_tasks == 1) {
      m_coarse->solve_coarse(s, *level, m_r.data());
    } else if (m_coarse->split()) {
      // One piece: its factor's two groups at once, the top between.
      pool.run(2, [&](int group) { m_coarse->coarse_forward(s, *level, m_r.data(), group); });
      m_coarse->coarse_top(s, *level, m_r.data());
      pool.run(2, [&](int group) { m_coarse->coarse_backward(group); });
    } else {
      pool.run(coarse_tasks, [&](int task) { m_coarse->solve_coarse(s, *level, m_r.data(), task, coarse_tasks); });
    }
    return rj_now + m_coarse->coarse_dot();
  };
  // p = z + beta p, z = J^-1 r (m_z) plus the coarse correction (if any);
  // beta 0 the first time (p = z).
  const auto next_direction = [&](double beta, bool first) {
    run(pool, static_cast<int>(m_chunks), [&](int chunk) {
      const auto [begin, end] = chunk_range(chunk);
      for (Index i = begin; i < end; ++i) {
        if (s.inv_mass[i] == 0.0) {
          if (first) m_p[i] = m_z[i];
          continue;
        }
        const Vec3 z = coarse ? Vec3(m_z[i] + m_coarse->correction(*level, i)) : m_z[i];
        m_p[i] = first ? z : Vec3(z + beta * m_p[i]);
      }
    });
  };
  const auto finish = [&]() {
    if (coarse) {
      if (level->fresh_iterations < 0) level->fresh_iterations = stats.iterations;
      level->last_iterations = stats.iterations;
    }
    return stats;
  };

  // r = rhs - A x, z = P r, p = z. The stopping test uses the block-Jacobi
  // weighted residual r . J^{-1} r (rj below), whatever the preconditioner.
  products(pool, s, x.data(), m_q.data(), true, [&](int chunk) {
    const auto [begin, end] = chunk_range(chunk);
    double rz = 0.0, bb = 0.0;
    for (Index i = begin; i < end; ++i) {
      if (s.inv_mass[i] == 0.0) {
        m_r[i].setZero();
        m_z[i].setZero();
        m_p[i].setZero();
        continue;
      }
      const Vec3 ax = s.diagonal[i] * x[i] + m_q[i];
      m_r[i] = s.rhs[i] - ax;
      m_z[i] = m_inverse[i] * m_r[i];
      rz += m_r[i].dot(m_z[i]);
      bb += s.rhs[i].dot(m_inverse[i] * s.rhs[i]);
    }
    part_a[chunk] = rz;
    part_b[chunk] = bb;
  });
  double rj = sum_chunks(0);
  const double bb = sum_chunks(1);
  // Relative to the right-hand side, but never finer than a velocity error
  // of tolerance x kVelocityScale over the moving mass: near rest the
  // right-hand side vanishes, and a relative goal alone would chase rounding.
  const double floor_velocity = tolerance * kVelocityScale;
  const double goal = std::max(tolerance * tolerance * bb, mass * floor_velocity * floor_velocity);
  if (!(bb > 0.0) || rj <= goal) {
    stats.converged = true;
    stats.residual = bb > 0.0 ? std::sqrt(rj / bb) : 0.0;
    return finish();
  }
  double rz = coarse ? coarse_solve(rj) : rj;
  next_direction(0.0, true);

  for (int it = 1; it <= max_iterations; ++it) {
    // q = A p, and p . q.
    products(pool, s, m_p.data(), m_q.data(), false, [&](int chunk) {
      const auto [begin, end] = chunk_range(chunk);
      double pq = 0.0;
      for (Index i = begin; i < end; ++i) {
        if (s.inv_mass[i] == 0.0) continue;
        m_q[i] = s.diagonal[i] * m_p[i] + m_q[i];
        pq += m_p[i].dot(m_q[i]);
      }
      part_a[chunk] = pq;
    });
    const double pq = sum_chunks(0);
    if (!(pq > 0.0)) break;  // A is positive definite; a zero direction means done
    const double alpha = rz / pq;

    // x += alpha p, r -= alpha q, z = J^{-1} r, and r . z.
    run(pool, static_cast<int>(m_chunks), [&](int chunk) {
      const auto [begin, end] = chunk_range(chunk);
      double sum = 0.0;
      for (Index i = begin; i < end; ++i) {
        if (s.inv_mass[i] == 0.0) continue;
        x[i] += alpha * m_p[i];
        m_r[i] -= alpha * m_q[i];
        m_z[i] = m_inverse[i] * m_r[i];
        sum += m_r[i].dot(m_z[i]);
      }
      part_a[chunk] = sum;
    });
    rj = sum_chunks(0);
    stats.iterations = it;
    stats.residual = std::sqrt(std::max(rj, 0.0) / bb);
    if (rj <= goal) {
      stats.converged = true;
      return finish();
    }

    // p = z + beta p.
    const double rz_next = coarse ? coarse_solve(rj) : rj;
    const double beta = rz_next / rz;
    rz = rz_next;
    next_direction(beta, false);
  }
  return finish();
}

}  // namespace sculpt
