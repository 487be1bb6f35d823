// The coarse level's sparse Cholesky of 6x6 blocks (block_cholesky.h): solves
// against a dense factor of the same matrix, a refactorization on the same
// pattern, a matrix that is not positive definite, the factor's fill
// against the dense one, two pieces solved tree by tree, and one piece's
// factor split in two groups solved at once.
#include <sculpt/block_cholesky.h>

#include "check.h"

#include <Eigen/Cholesky>

#include <cstdint>
#include <algorithm>
#include <random>
#include <thread>
#include <vector>

using namespace sculpt;

namespace {

using Mat6 = BlockCholesky::Mat6;

// A block-sparse SPD matrix like a coarse operator: blocks on a grid of
// nx x ny x nz aggregates, each joined to its 26 neighbours by a random
// positive semi-definite coupling C (adding C to both diagonals and -C off
// them, as a spring does), plus a random positive diagonal (the masses).
struct Problem {
  std::vector<Index> row_offset, column;
  std::vector<double> block;
  Eigen::MatrixXd dense;
};

Problem grid_problem(int nx, int ny, int nz, std::uint32_t seed, double diagonal = 1.0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int n = nx * ny * nz;
  // Numbered in a scrambled order, so the ordering has work to do.
  std::vector<int> id(n);
  for (int i = 0; i < n; ++i) id[i] = (i * 37) % n;
  const auto at = [&](int x, int y, int z) { return id[(z * ny + y) * nx + x]; };
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(6 * n, 6 * n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix<double, 6, 6> r = Eigen::Matrix<double, 6, 6>::NullaryExpr([&] { return u(rng); });
    a.block<6, 6>(6 * i, 6 * i) += diagonal * (r * r.transpose() + 0.1 * Eigen::Matrix<double, 6, 6>::Identity());
  }
  for (int z = 0; z < nz; ++z) {
    for (int y = 0; y < ny; ++y) {
      for (int x = 0; x < nx; ++x) {
        for (int dz = 0; dz <= 1; ++dz) {
          for (int dy = -1; dy <= 1; ++dy) {
            for (int dx = -1; dx <= 1; ++dx) {
              if (dz == 0 && (dy < 0 || (dy == 0 && dx <= 0))) continue;  // each neighbour pair once
              const int X = x + dx, Y = y + dy, Z = z + dz;
              if (X < 0 || Y < 0 || X >= nx || Y >= ny || Z >= nz) continue;
              const int p = at(x, y, z), q = at(X, Y, Z);
              const Eigen::Matrix<double, 6, 6> r = Eigen::Matrix<double, 6, 6>::NullaryExpr([&] { return u(rng); });
              const Eigen::Matrix<double, 6, 6> c = r * r.transpose();
              a.block<6, 6>(6 * p, 6 * p) += c;
              a.block<6, 6>(6 * q, 6 * q) += c;
              a.block<6, 6>(6 * p, 6 * q) -= c;
              a.block<6, 6>(6 * q, 6 * p) -= c;
            }
          }
        }
      }
    }
  }
  Problem pr;
  pr.dense = a;
  pr.row_offset.push_back(0);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c <= r; ++c) {
      if (c != r && a.block<6, 6>(6 * r, 6 * c).isZero(0.0)) continue;
      pr.column.push_back(static_cast<Index>(c));
      const Mat6 b = a.block<6, 6>(6 * r, 6 * c);
      pr.block.insert(pr.block.end(), b.data(), b.data() + 36);
    }
    pr.row_offset.push_back(static_cast<Index>(pr.column.size()));
  }
  return pr;
}

double relative_error(const Eigen::VectorXd& x, const Eigen::VectorXd& exact) { return (x - exact).norm() / exact.norm(); }

void solves_like_a_dense_factor() {
  const Problem p = grid_problem(6, 5, 4, 1);
  BlockCholesky f;
  f.analyze(p.row_offset, p.column);
  CHECK(f.blocks() == 120);
  CHECK(f.factorize(p.block));
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  const Eigen::VectorXd b = Eigen::VectorXd::NullaryExpr(6 * 120, [&] { return g(rng); });
  const Eigen::VectorXd exact = p.dense.llt().solve(b);
  Eigen::VectorXd x(b.size());
  f.solve(b.data(), x.data());
  const double error = relative_error(x, exact);
  // The residual of the block factor's solution, against the matrix itself.
  const double residual = (p.dense * x - b).norm() / b.norm();
  std::printf("120 blocks: %zu blocks in L below the diagonal (dense: %d); error %.3g, residual %.3g\n",
              f.factor_blocks(), 120 * 119 / 2, error, residual);
  CHECK(error < 1e-10);
  CHECK(residual < 1e-12);
  // The ordering keeps the factor well below dense.
  CHECK(f.factor_blocks() < 120 * 119 / 2 / 2);
  // In place (x = b) gives the same numbers.
  Eigen::VectorXd y = b;
  f.solve(y.data(), y.data());
  CHECK(y == x);
}

void refactors_on_the_same_pattern() {
  const Problem p = grid_problem(5, 4, 3, 2);
  Problem q = grid_problem(5, 4, 3, 3, 4.0);  // same pattern, other values
  CHECK(q.column == p.column);
  BlockCholesky f;
  f.analyze(p.row_offset, p.column);
  CHECK(f.factorize(p.block));
  CHECK(f.factorize(q.block));
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(6 * 60, -1.0, 2.0);
  Eigen::VectorXd x(b.size());
  f.solve(b.data(), x.data());
  CHECK(relative_error(x, q.dense.llt().solve(b)) < 1e-10);
}

void refuses_a_matrix_that_is_not_definite() {
  Problem p = grid_problem(4, 3, 2, 4);
  BlockCholesky f;
  f.analyze(p.row_offset, p.column);
  // Row 3 of the last diagonal block negated on its diagonal entry, far below what the couplings give.
  const std::size_t last = 36 * (p.column.size() - 1);
  p.block[last + 3 * 6 + 3] = -1e3;
  CHECK(!f.factorize(p.block));
}

// Two pieces that do not touch (a block-diagonal matrix, as the coarse
// operator of two separate pieces of clay) give separate trees of the
// elimination forest; solving the trees one by one, in any order and on
// other threads, gives the bits of one solve().
void solves_trees_apart() {
  const Problem p = grid_problem(4, 3, 3, 5);
  const Problem q = grid_problem(3, 3, 2, 6, 2.0);
  const Index np = static_cast<Index>(p.row_offset.size() - 1), nq = static_cast<Index>(q.row_offset.size() - 1);
  Problem both;
  both.row_offset = p.row_offset;
  both.column = p.column;
  both.block = p.block;
  for (Index r = 0; r < nq; ++r) {
    for (Index k = q.row_offset[r]; k < q.row_offset[r + 1]; ++k) both.column.push_back(q.column[k] + np);
    both.row_offset.push_back(static_cast<Index>(both.column.size()));
  }
  both.block.insert(both.block.end(), q.block.begin(), q.block.end());
  BlockCholesky f;
  f.analyze(both.row_offset, both.column);
  CHECK(f.factorize(both.block));
  std::printf("two pieces of %u and %u blocks: %u trees, work %zu\n", np, nq, f.trees(), f.tree_work(f.trees()));
  CHECK(f.trees() == 2);
  // Each tree holds the rows of one piece.
  for (Index t = 0; t < f.trees(); ++t) {
    const bool first_piece = f.tree_row(t, 0) < np;
    CHECK(f.tree_size(t) == (first_piece ? np : nq));
    for (Index k = 0; k < f.tree_size(t); ++k) CHECK((f.tree_row(t, k) < np) == first_piece);
  }
  std::mt19937 rng(8);
  std::normal_distribution<double> g;
  const Index n = np + nq;
  const Eigen::VectorXd b = Eigen::VectorXd::NullaryExpr(6 * n, [&] { return g(rng); });
  Eigen::VectorXd whole(b.size());
  f.solve(b.data(), whole.data());
  Eigen::VectorXd apart = Eigen::VectorXd::Zero(b.size());
  std::thread other([&] { f.solve_trees(1, 2, b.data(), apart.data()); });
  other.join();
  f.solve_trees(0, 1, b.data(), apart.data());
  CHECK(apart == whole);
  Eigen::VectorXd in_order = Eigen::VectorXd::Zero(b.size());
  f.solve_trees(0, f.trees(), b.data(), in_order.data());
  CHECK(in_order == whole);
  CHECK(relative_error(whole.head(6 * np), p.dense.llt().solve(b.head(6 * np))) < 1e-10);
  CHECK(relative_error(whole.tail(6 * nq), q.dense.llt().solve(b.tail(6 * nq))) < 1e-10);
}

// One piece (one tree): its top and two groups of subtrees, the groups
// solved at once on two threads, give solve()'s bits, and solve() the
// dense factor's solution.
void splits_one_piece() {
  const Problem p = grid_problem(8, 8, 6, 9);
  const Index n = static_cast<Index>(p.row_offset.size() - 1);
  BlockCholesky f;
  f.analyze(p.row_offset, p.column);
  CHECK(f.factorize(p.block));
  CHECK(f.trees() == 1);
  CHECK(f.split());
  std::printf("%u blocks: top %u, groups %u and %u\n", n, f.group_size(2), f.group_size(0), f.group_size(1));
  CHECK(f.group_size(0) + f.group_size(1) + f.group_size(2) == n);
  CHECK(f.group_size(1) > f.group_size(2));
  std::vector<int> seen(n, 0);
  for (int g = 0; g < 3; ++g) {
    for (Index k = 0; k < f.group_size(g); ++k) ++seen[f.group_row(g, k)];
  }
  CHECK(std::count(seen.begin(), seen.end(), 1) == static_cast<std::ptrdiff_t>(n));
  std::mt19937 rng(10);
  std::normal_distribution<double> g;
  const Eigen::VectorXd b = Eigen::VectorXd::NullaryExpr(6 * n, [&] { return g(rng); });
  Eigen::VectorXd whole(b.size());
  f.solve(b.data(), whole.data());
  CHECK(relative_error(whole, p.dense.llt().solve(b)) < 1e-10);
  Eigen::VectorXd apart = Eigen::VectorXd::Zero(b.size());
  std::thread forward([&] { f.forward_group(1, b.data()); });
  f.forward_group(0, b.data());
  forward.join();
  f.solve_top(b.data(), apart.data());
  std::thread backward([&] { f.backward_group(0, apart.data()); });
  f.backward_group(1, apart.data());
  backward.join();
  CHECK(apart == whole);
}

}  // namespace

int main() {
  RUN_TEST(solves_like_a_dense_factor);
  RUN_TEST(refactors_on_the_same_pattern);
  RUN_TEST(refuses_a_matrix_that_is_not_definite);
  RUN_TEST(solves_trees_apart);
  RUN_TEST(splits_one_piece);
  return check_exit_code();
}
